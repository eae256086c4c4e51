#!/usr/bin/env python3
"""Independent Baxter forward kinematics (numpy, standard DH table of DESIGN section 6) to check joint states.

Shares no code with the Rust `robot` crate: the DH parameters and mounts are typed in here from the design's table.
Used by robot/tests/fk_python.rs now, and later to check `sensor_msgs/JointState` read back from MCAP.

    fk_check.py SAMPLES.json [--tol 1e-9]

SAMPLES.json: {"tip": "hand" | "gripper",
               "samples": [{"name": ["left_s0", ...], "position": [...],
                            "expected": {"left": [x, y, z], "right": [x, y, z]}}]}
Each sample gives joint values by name (any order, like a JointState); `expected` holds the tip position in the
base frame per arm present. Prints a JSON summary; exits 1 if any tip is further than --tol metres from expected.
"""
import argparse
import json
import sys

import numpy as np

JOINTS = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"]
D = [0.27035, 0.0, 0.36442, 0.0, 0.37429, 0.0, 0.229525]
A = [0.069, 0.0, 0.069, 0.0, 0.010, 0.0, 0.0]
ALPHA = [-np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, -np.pi / 2, np.pi / 2, 0.0]
OFFSET = [0.0, np.pi / 2, 0.0, 0.0, 0.0, 0.0, 0.0]
MOUNT = {"left": ((0.024645, 0.219645, 0.118588), 0.7854), "right": ((0.024645, -0.219645, 0.118588), -0.7854)}
S0_ORIGIN = (0.055695, 0.0, 0.011038)  # s0 joint frame in the arm mount frame (DH frame 0)
GRIPPER = 0.025  # gripper end point along the hand's z axis


def translation(xyz):
    t = np.eye(4)
    t[:3, 3] = xyz
    return t


def rot_z(angle):
    c, s = np.cos(angle), np.sin(angle)
    t = np.eye(4)
    t[:2, :2] = [[c, -s], [s, c]]
    return t


def dh(theta, d, a, alpha):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1.0]])


def tip_pose(side, q, tip="hand"):
    """4x4 pose of the arm's hand (or gripper end point) in the base frame for joint values q (SDK order)."""
    xyz, yaw = MOUNT[side]
    t = translation(xyz) @ rot_z(yaw) @ translation(S0_ORIGIN)
    for i in range(7):
        t = t @ dh(q[i] + OFFSET[i], D[i], A[i], ALPHA[i])
    if tip == "gripper":
        t = t @ translation((0.0, 0.0, GRIPPER))
    elif tip != "hand":
        raise ValueError(f"unknown tip {tip!r}; tips are: hand, gripper")
    return t


def arm_configuration(side, names, positions):
    """The arm's joint vector from a JointState-like name/position pair, or None if the arm is absent."""
    by_name = dict(zip(names, positions))
    wanted = [f"{side}_{j}" for j in JOINTS]
    present = [n in by_name for n in wanted]
    if not any(present):
        return None
    if not all(present):
        missing = [n for n, p in zip(wanted, present) if not p]
        raise ValueError(f"joint state has part of the {side} arm; missing {missing}, has {sorted(by_name)}")
    return [by_name[n] for n in wanted]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("samples", help="JSON file of joint states and expected tip positions")
    parser.add_argument("--tol", type=float, default=1e-9, help="largest allowed tip distance (m)")
    args = parser.parse_args()
    with open(args.samples) as f:
        data = json.load(f)
    tip = data.get("tip", "hand")
    worst, checked = 0.0, 0
    for k, sample in enumerate(data["samples"]):
        if len(sample["name"]) != len(sample["position"]):
            raise SystemExit(f"sample {k}: {len(sample['name'])} names but {len(sample['position'])} positions")
        for side, expected in sample["expected"].items():
            q = arm_configuration(side, sample["name"], sample["position"])
            if q is None:
                raise SystemExit(f"sample {k}: expected a {side} tip but the joint state has no {side} joints")
            got = tip_pose(side, q, tip)[:3, 3]
            worst = max(worst, float(np.linalg.norm(got - np.asarray(expected))))
            checked += 1
    print(json.dumps({"tip": tip, "checked": checked, "max_error": worst, "tol": args.tol}))
    if checked == 0 or worst > args.tol:
        sys.exit(1)


if __name__ == "__main__":
    main()
