#!/usr/bin/env python3
"""Writes robot/urdf/baxter.urdf: a kinematic Baxter written for cdsp from the facts in DESIGN section 6
(joint origins, axes, limits and mounts taken from Rethink's published URDF, baxter_common, BSD-3).

Why a generator: every link carries primitive geometry (a cylinder from its own origin to the next joint, a
joint housing along its axis) so the model renders without meshes, and that geometry is derived from the
joint origins. Writing it by hand would copy each origin twice. The kinematics (origins, axes, limits) are
listed once, below; the Rust tests check the result against the DH table, not against this script.

Run from the workspace root: python3 robot/urdf/make_baxter_urdf.py > robot/urdf/baxter.urdf
"""
import math

HALF_PI = "1.5707963267948966"

# (joint, origin xyz, origin rpy, lower, upper, velocity, effort, child link, link radius)
# Limits as printed in Rethink's URDF (DESIGN's table rounds s0/e0 to 5 decimals).
ARM = [
    ("s0", (0.055695, 0, 0.011038), ("0", "0", "0"), -1.70167993878, 1.70167993878, 1.5, 50.0, "upper_shoulder", 0.065),
    ("s1", (0.069, 0, 0.27035), ("-" + HALF_PI, "0", "0"), -2.147, 1.047, 1.5, 100.0, "lower_shoulder", 0.06),
    ("e0", (0.102, 0, 0), (HALF_PI, "0", HALF_PI), -3.05417993878, 3.05417993878, 1.5, 50.0, "upper_elbow", 0.055),
    ("e1", (0.069, 0, 0.26242), ("-" + HALF_PI, "-" + HALF_PI, "0"), -0.05, 2.618, 1.5, 50.0, "lower_elbow", 0.05),
    ("w0", (0.10359, 0, 0), (HALF_PI, "0", HALF_PI), -3.059, 3.059, 4.0, 15.0, "upper_forearm", 0.045),
    ("w1", (0.01, 0, 0.2707), ("-" + HALF_PI, "-" + HALF_PI, "0"), -1.57079632679, 2.094, 4.0, 15.0, "lower_forearm", 0.042),
    ("w2", (0.115975, 0, 0), (HALF_PI, "0", HALF_PI), -3.059, 3.059, 4.0, 15.0, "wrist", 0.04),
]
HAND = (0, 0, 0.11355)  # wrist -> hand (fixed)
GRIPPER = (0, 0, 0.025)  # gripper_base (= hand) -> gripper (fixed)
MOUNTS = {"left": ((0.024645, 0.219645, 0.118588), "0.7854"), "right": ((0.024645, -0.219645, 0.118588), "-0.7854")}


def fmt(v):
    return " ".join(f"{x:g}" if isinstance(x, (int, float)) else x for x in v)


def segment(radius, vec, material):
    """A cylinder from the link origin to `vec` (the next joint), rotated so its z axis points along vec."""
    length = math.sqrt(sum(c * c for c in vec))
    ux, uy, uz = (c / length for c in vec)
    pitch = math.atan2(math.hypot(ux, uy), uz)
    yaw = math.atan2(uy, ux)
    mid = tuple(c / 2 for c in vec)
    return (f'    <visual>\n      <origin xyz="{mid[0]:.9g} {mid[1]:.9g} {mid[2]:.9g}" rpy="0 {pitch:.17g} {yaw:.17g}"/>\n'
            f'      <geometry><cylinder radius="{radius:g}" length="{length:.9g}"/></geometry>\n'
            f'      <material name="{material}"/>\n    </visual>\n')


def housing(radius, material):
    """The joint housing: a short cylinder along the joint axis (z of the link frame)."""
    return (f'    <visual>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
            f'      <geometry><cylinder radius="{radius * 1.1:g}" length="{radius * 2.2:g}"/></geometry>\n'
            f'      <material name="{material}"/>\n    </visual>\n')


def link(name, visuals=""):
    return f'  <link name="{name}">\n{visuals}  </link>\n' if visuals else f'  <link name="{name}"/>\n'


def fixed(name, parent, child, xyz, rpy=("0", "0", "0")):
    return (f'  <joint name="{name}" type="fixed">\n    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>\n'
            f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n  </joint>\n')


def arm(side):
    out = []
    mount_xyz, mount_yaw = MOUNTS[side]
    out.append(link(f"{side}_arm_mount", segment(0.03, ARM[0][1], "darkgray")))
    out.append(fixed(f"{side}_torso_arm_mount", "torso", f"{side}_arm_mount", mount_xyz, ("0", "0", mount_yaw)))
    parent = f"{side}_arm_mount"
    for k, (joint, xyz, rpy, lower, upper, vel, effort, child, radius) in enumerate(ARM):
        nxt = ARM[k + 1][1] if k + 1 < len(ARM) else HAND
        material = "red" if k % 2 == 0 else "darkred"
        out.append(link(f"{side}_{child}", housing(radius, material) + segment(radius * 0.8, nxt, material)))
        out.append(f'  <joint name="{side}_{joint}" type="revolute">\n    <origin xyz="{fmt(xyz)}" rpy="{fmt(rpy)}"/>\n'
                   f'    <axis xyz="0 0 1"/>\n    <parent link="{parent}"/>\n    <child link="{side}_{child}"/>\n'
                   f'    <limit lower="{lower!r}" upper="{upper!r}" effort="{effort:g}" velocity="{vel:g}"/>\n  </joint>\n')
        parent = f"{side}_{child}"
    hand_body = ('    <visual>\n      <origin xyz="0 0 -0.02" rpy="0 0 0"/>\n'
                 '      <geometry><box size="0.05 0.09 0.04"/></geometry>\n      <material name="black"/>\n    </visual>\n')
    out.append(link(f"{side}_hand", hand_body))
    out.append(fixed(f"{side}_hand", f"{side}_wrist", f"{side}_hand", HAND))
    fingers = "".join(
        f'    <visual>\n      <origin xyz="0 {y:g} 0.0125" rpy="0 0 0"/>\n'
        f'      <geometry><box size="0.02 0.01 0.045"/></geometry>\n      <material name="silver"/>\n    </visual>\n'
        for y in (-0.03, 0.03))
    out.append(link(f"{side}_gripper_base", fingers))
    out.append(fixed(f"{side}_gripper_base", f"{side}_hand", f"{side}_gripper_base", (0, 0, 0)))
    out.append(link(f"{side}_gripper"))
    out.append(fixed(f"{side}_endpoint", f"{side}_gripper_base", f"{side}_gripper", GRIPPER))
    return "".join(out)


def main():
    print('<?xml version="1.0"?>')
    print("<!-- Kinematic Baxter for cdsp, generated by robot/urdf/make_baxter_urdf.py from DESIGN section 6.")
    print("     Joint origins, axes, limits and mounts follow Rethink Robotics' baxter_common URDF (BSD-3);")
    print("     geometry is primitive (cylinders and boxes) so the model renders without meshes. -->")
    print('<robot name="baxter">')
    for name, rgba in [("red", ".7 .12 .12 1"), ("darkred", ".45 .08 .08 1"), ("darkgray", ".25 .25 .25 1"),
                       ("black", ".08 .08 .08 1"), ("silver", ".7 .7 .72 1")]:
        print(f'  <material name="{name}"><color rgba="{rgba}"/></material>')
    torso = ('    <visual>\n      <origin xyz="-0.05 0 0.25" rpy="0 0 0"/>\n'
             '      <geometry><box size="0.3 0.36 0.6"/></geometry>\n      <material name="darkgray"/>\n    </visual>\n')
    pedestal = ('    <visual>\n      <origin xyz="-0.05 0 -0.45" rpy="0 0 0"/>\n'
                '      <geometry><cylinder radius="0.12" length="0.8"/></geometry>\n      <material name="black"/>\n    </visual>\n')
    head = ('    <visual>\n      <origin xyz="0.06 0 0.1" rpy="0 0 0"/>\n'
            '      <geometry><box size="0.04 0.26 0.18"/></geometry>\n      <material name="darkred"/>\n    </visual>\n')
    print(link("base"), end="")
    print(link("torso", torso + pedestal), end="")
    print(fixed("torso_t0", "base", "torso", (0, 0, 0)), end="")
    print(link("head", head), end="")
    print(fixed("head_fixed", "torso", "head", (0.06, 0, 0.686)), end="")
    print(arm("left"), end="")
    print(arm("right"), end="")
    print("</robot>")


main()
