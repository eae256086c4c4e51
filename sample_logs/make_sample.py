"""Writes cdsp's sample recordings: a simulated openni_tracker session of one person reaching with the
right hand, as a ROS 1 bag and as a rosbag2 MCAP bag, plus the ground truth of the motions.

The bags are written by Python `rosbags` (an implementation independent of cdsp). Everything is seeded and
uses no wall-clock time, so rerunning the script reproduces the files byte for byte.

    .venv/bin/python sample_logs/make_sample.py            # writes into sample_logs/
    .venv/bin/python sample_logs/make_sample.py --out DIR  # writes into DIR

What is simulated (see sample_logs/README.md):
- openni_tracker `/tf`: 15 joints `<joint>_1` of user 1, parent `openni_depth_frame` (x forward from the
  camera, y left, z up, metres), one transform per message as openni_tracker sends them, ~30 Hz with
  timestamp jitter, Gaussian noise of a few millimetres on every joint;
- five reaches of `right_hand_1` from varied rest positions to a common goal (minimum-jerk profiles with a
  slight arc, 1.0-1.5 s, rests in between), each followed by a return stroke to the next start;
- one tracking dropout (no frames for ~0.3 s) and a few frames where the hand is reported at (0, 0, 0).
"""

import argparse
import json
import math
import pathlib
import shutil
import tempfile

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

SEED = 20151028
RATE_HZ = 30.0
# A fixed ROS time for the start of the recording (2015-12-01T00:00:00Z): no wall clock in the output.
T0_NS = 1_448_928_000 * 1_000_000_000
PARENT = "openni_depth_frame"
USER = 1
NOISE_SIGMA_M = 0.003
GOAL = np.array([1.60, -0.20, 0.90])
# Rest positions of the right hand before each reach, 0.4-0.5 m from the goal.
STARTS = np.array(
    [
        [1.95, -0.30, 0.60],
        [1.90, -0.55, 0.95],
        [1.95, -0.05, 1.15],
        [1.85, -0.50, 0.68],
        [2.00, -0.35, 0.85],
    ]
)
# Where the hand goes after the last reach (the person lowers the arm).
FINAL_REST = np.array([2.00, -0.28, 0.72])

# The body: the person stands ~2 m in front of the camera, facing it. openni_tracker mirrors left and
# right, so its `right_*` joints are on the camera's right (negative y).
BODY = {
    "head": [2.02, 0.00, 1.62],
    "neck": [2.02, 0.00, 1.45],
    "torso": [2.02, 0.00, 1.20],
    "left_shoulder": [2.02, 0.19, 1.42],
    "left_elbow": [2.03, 0.22, 1.14],
    "left_hand": [2.00, 0.23, 0.88],
    "right_shoulder": [2.02, -0.19, 1.42],
    "left_hip": [2.02, 0.10, 0.95],
    "left_knee": [2.02, 0.11, 0.52],
    "left_foot": [2.06, 0.12, 0.08],
    "right_hip": [2.02, -0.10, 0.95],
    "right_knee": [2.02, -0.11, 0.52],
    "right_foot": [2.06, -0.12, 0.08],
}
# openni_tracker's order of sendTransform calls.
JOINTS = [
    "head",
    "neck",
    "torso",
    "left_shoulder",
    "left_elbow",
    "left_hand",
    "right_shoulder",
    "right_elbow",
    "right_hand",
    "left_hip",
    "left_knee",
    "left_foot",
    "right_hip",
    "right_knee",
    "right_foot",
]
UPPER_ARM_M = 0.30
FOREARM_M = 0.33

TF2_MSG_ROS1 = "geometry_msgs/TransformStamped[] transforms\n"


def min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def plan(rng):
    """The right hand's noise-free path as phases: (kind, t_start, t_end, p_start, p_end, arc)."""
    phases = []
    t = 0.0
    pos = STARTS[0]
    for k in range(len(STARTS)):
        rest = rng.uniform(0.6, 1.0)
        phases.append(("rest", t, t + rest, pos, pos, 0.0))
        t += rest
        end = GOAL + rng.normal(0.0, 0.004, 3)  # people do not hit the same point exactly
        dur = rng.uniform(1.0, 1.5)
        phases.append(("reach", t, t + dur, pos, end, rng.uniform(0.03, 0.06)))
        t += dur
        pos = end
        rest = rng.uniform(0.7, 1.0)
        phases.append(("rest", t, t + rest, pos, pos, 0.0))
        t += rest
        nxt = STARTS[k + 1] if k + 1 < len(STARTS) else FINAL_REST
        dur = rng.uniform(0.9, 1.2)
        phases.append(("return", t, t + dur, pos, nxt, rng.uniform(0.02, 0.05)))
        t += dur
        pos = nxt
    phases.append(("rest", t, t + 0.8, pos, pos, 0.0))
    return phases


def hand_at(phases, t):
    for kind, ta, tb, pa, pb, arc in phases:
        if t <= tb:
            s = min(max((t - ta) / (tb - ta), 0.0), 1.0)
            p = pa + (pb - pa) * min_jerk(s)
            # A slight upward arc, zero at both ends, as human reaches are not straight lines.
            return p + np.array([0.0, 0.0, arc * np.sin(np.pi * s)])
    return phases[-1][4]


def dot(a, b):
    """a · b in a fixed order of float operations: numpy's `@` and `linalg.norm` call BLAS, whose kernels
    (chosen per CPU) round differently, and the files must be the same bytes on every machine."""
    return float(a[0]) * float(b[0]) + float(a[1]) * float(b[1]) + float(a[2]) * float(b[2])


def norm(v):
    return math.sqrt(dot(v, v))


def elbow_for(shoulder, hand):
    """Two-link arm: elbow on the circle of solutions, placed below the shoulder-hand line."""
    d = hand - shoulder
    dist = min(norm(d), UPPER_ARM_M + FOREARM_M - 1e-3)
    u = d / norm(d)
    a = (UPPER_ARM_M**2 - FOREARM_M**2 + dist**2) / (2 * dist)
    h = np.sqrt(max(UPPER_ARM_M**2 - a**2, 0.0))
    down = np.array([0.0, 0.0, -1.0])
    perp = down - u * dot(down, u)
    if norm(perp) < 1e-6:
        perp = np.array([0.0, -1.0, 0.0])
    perp /= norm(perp)
    return shoulder + u * a + perp * h


def simulate():
    rng = np.random.default_rng(SEED)
    phases = plan(rng)
    t_end = phases[-1][2]
    n = int(t_end * RATE_HZ)
    # Frame times: nominal 30 Hz plus jitter, and now and then a late frame, kept strictly increasing.
    nominal = np.arange(n) / RATE_HZ
    jitter = rng.normal(0.0, 0.003, n) + (rng.random(n) < 0.05) * rng.uniform(0.005, 0.015, n)
    times = nominal + jitter
    times[0] = 0.0
    for i in range(1, n):
        times[i] = max(times[i], times[i - 1] + 0.005)

    reaches = [p for p in phases if p[0] == "reach"]
    returns = [p for p in phases if p[0] == "return"]
    # Tracking dropout: no frames for 0.3 s during the rest after the second reach, into its return stroke.
    drop_start = phases[phases.index(returns[1])][1] - 0.15
    dropout = (drop_start, drop_start + 0.3)
    # A few frames where the tracker reports the hand at the origin, during the rest before reach 4.
    zero_start = reaches[3][1] - 0.4
    zero_frames = [i for i in range(n) if zero_start <= times[i]][:3]

    frames = []
    for i, t in enumerate(times):
        if dropout[0] <= t < dropout[1]:
            continue
        sway = 0.004 * np.array([np.sin(0.7 * t), np.sin(0.45 * t + 1.0), 0.3 * np.sin(1.1 * t)])
        true = {j: np.array(p) + sway for j, p in BODY.items()}
        true["right_hand"] = hand_at(phases, t)
        true["right_elbow"] = elbow_for(true["right_shoulder"], true["right_hand"])
        measured = {j: p + rng.normal(0.0, NOISE_SIGMA_M, 3) for j, p in true.items()}
        if i in zero_frames:
            measured["right_hand"] = np.zeros(3)
        frames.append((i, t, measured, true["right_hand"]))
    return phases, frames, dropout, [times[i] for i in zero_frames]


def stamp_ns(t):
    return T0_NS + int(round(t * 1e9))


def transforms(frame, ts):
    """One TransformStamped per joint; openni_tracker stamps each with its own `now()`, a few µs apart."""
    TransformStamped = ts.types["geometry_msgs/msg/TransformStamped"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    Transform = ts.types["geometry_msgs/msg/Transform"]
    Vector3 = ts.types["geometry_msgs/msg/Vector3"]
    Quaternion = ts.types["geometry_msgs/msg/Quaternion"]
    i, t, measured, _ = frame
    out = []
    for k, joint in enumerate(JOINTS):
        ns = stamp_ns(t) + k * 40_000
        header_kw = dict(stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id=PARENT)
        if "seq" in Header.__dataclass_fields__:
            header_kw["seq"] = i * len(JOINTS) + k
        p = measured[joint]
        # The person faces the camera: every joint frame is turned by pi about z.
        tf = Transform(
            translation=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
            rotation=Quaternion(x=0.0, y=0.0, z=1.0, w=0.0),
        )
        out.append((ns, TransformStamped(header=Header(**header_kw), child_frame_id=f"{joint}_{USER}", transform=tf)))
    return out


def write_ros1(path, frames):
    ts = get_typestore(Stores.ROS1_NOETIC)
    ts.register(get_types_from_msg(TF2_MSG_ROS1, "tf2_msgs/msg/TFMessage"))
    TFMessage = ts.types["tf2_msgs/msg/TFMessage"]
    with Writer1(path) as writer:
        conn = writer.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=ts, callerid="/openni_tracker")
        for frame in frames:
            for ns, tf in transforms(frame, ts):
                # Bag time: the header stamp plus ~1 ms of transport delay.
                writer.write(conn, ns + 1_000_000, ts.serialize_ros1(TFMessage(transforms=[tf]), TFMessage.__msgtype__))


def write_ros2(path, frames):
    ts = get_typestore(Stores.ROS2_HUMBLE)
    TFMessage = ts.types["tf2_msgs/msg/TFMessage"]
    with Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/tf", TFMessage.__msgtype__, typestore=ts)
        for frame in frames:
            for ns, tf in transforms(frame, ts):
                writer.write(conn, ns + 1_000_000, ts.serialize_cdr(TFMessage(transforms=[tf]), TFMessage.__msgtype__))


def truth(phases, frames, dropout, zero_times):
    def interval(p):
        kind, ta, tb, pa, pb, _ = p
        return {
            "start_stamp_ns": stamp_ns(ta),
            "end_stamp_ns": stamp_ns(tb),
            "duration_s": round(tb - ta, 9),
            "start": [round(float(v), 9) for v in pa],
            "end": [round(float(v), 9) for v in pb],
        }

    return {
        "description": "Ground truth of sample_logs/kinect_reach.bag and kinect_reach_ros2/ (written by make_sample.py)",
        "frame_id": PARENT,
        "joint": "right_hand",
        "user": str(USER),
        "child_frame": f"right_hand_{USER}",
        "rate_hz": RATE_HZ,
        "noise_sigma_m": NOISE_SIGMA_M,
        "seed": SEED,
        "goal": GOAL.tolist(),
        "reaches": [interval(p) for p in phases if p[0] == "reach"],
        "returns": [interval(p) for p in phases if p[0] == "return"],
        "dropout": {"start_stamp_ns": stamp_ns(dropout[0]), "end_stamp_ns": stamp_ns(dropout[1])},
        "zero_position_stamps_ns": [stamp_ns(t) + JOINTS.index("right_hand") * 40_000 for t in zero_times],
        "frames": len(frames),
        "messages": len(frames) * len(JOINTS),
        "joints": [f"{j}_{USER}" for j in JOINTS],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path(__file__).resolve().parent)
    args = parser.parse_args()
    phases, frames, dropout, zero_times = simulate()
    args.out.mkdir(parents=True, exist_ok=True)
    # rosbags refuses to overwrite, and a failed run must not leave half-written files: build in a
    # temporary directory beside the output, then move into place.
    with tempfile.TemporaryDirectory(dir=args.out) as tmp:
        tmp = pathlib.Path(tmp)
        write_ros1(tmp / "kinect_reach.bag", frames)
        write_ros2(tmp / "kinect_reach_ros2", frames)
        (tmp / "kinect_reach.truth.json").write_text(json.dumps(truth(phases, frames, dropout, zero_times), indent=2) + "\n")
        for name in ["kinect_reach.bag", "kinect_reach_ros2", "kinect_reach.truth.json"]:
            target = args.out / name
            if target.is_dir():
                shutil.rmtree(target)
            elif target.exists():
                target.unlink()
            (tmp / name).rename(target)
    print(f"wrote {len(frames)} frames ({len(frames) * len(JOINTS)} /tf messages) into {args.out}")


if __name__ == "__main__":
    main()
