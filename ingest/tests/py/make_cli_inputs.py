"""Writes the small ROS 1 bags that ingest/tests/cli.rs runs `cdsp-ingest` on, with Python `rosbags`
(an implementation independent of cdsp). Each is an openni_tracker-style /tf recording of one or two
users whose right hand does something a pipeline must refuse or handle.

Usage: make_cli_inputs.py OUT_DIR

  all_zero.bag        right_hand_1 reported at (0, 0, 0) in every frame (the tracker lost it)
  all_nan.bag         right_hand_1 at NaN in every frame
  backwards.bag       frame 12's stamps are earlier than frame 11's
  duplicate.bag       frame 12 repeats frame 11's stamp with a different position
  short.bag           5 frames only (shorter than the default smoothing window of 9)
  two_users.bag       users 1 (40 frames) and 2 (tracked 80 frames, reaching); no --user picks 2
  bz2.bag             a reach, bz2-compressed chunks (for the corrupt-chunk case)
  not_tf.bag          only a /camera/points topic of PointStamped, no /tf
"""

import math
import sys
from pathlib import Path

from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

TS = get_typestore(Stores.ROS1_NOETIC)
TS.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
T = TS.types
BASE_NS = 1_600_000_000 * 10**9
FRAME_NS = 33_333_333
JOINTS = ["head", "torso", "right_elbow", "right_hand"]


def time(ns):
    return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def transform(stamp, child, p):
    return T["geometry_msgs/msg/TransformStamped"](
        header=T["std_msgs/msg/Header"](seq=0, stamp=time(stamp), frame_id="openni_depth_frame"),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=p[0], y=p[1], z=p[2]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)))


def reach(i, n):
    """Rest, a minimum-jerk reach of 0.4 m, rest."""
    s = min(max((i - n * 0.25) / (n * 0.5), 0.0), 1.0)
    m = 10 * s**3 - 15 * s**4 + 6 * s**5
    return [2.0 - 0.4 * m, -0.3, 0.8 + 0.1 * m]


def write(path, frames, compression=None):
    """frames: list of (stamp_ns, {user: {joint: position}}); one TF message per joint, as openni_tracker."""
    path.unlink(missing_ok=True)
    w = Writer(path)
    if compression:
        w.set_compression(compression)
    w.chunk_threshold = 4 * 1024
    w.open()
    conn = w.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=TS)
    for stamp, users in frames:
        for user, joints in users.items():
            for joint, p in joints.items():
                msg = T["tf2_msgs/msg/TFMessage"](transforms=[transform(stamp, f"{joint}_{user}", p)])
                w.write(conn, stamp + 1_000_000, TS.serialize_ros1(msg, "tf2_msgs/msg/TFMessage"))
    w.close()


def person(i, n, hand=None):
    joints = {"head": [2.0, 0.0, 1.6], "torso": [2.0, 0.0, 1.1], "right_elbow": [2.0, -0.3, 1.1]}
    joints["right_hand"] = reach(i, n) if hand is None else hand
    return joints


def session(n, hand=lambda i, n: None):
    return [(BASE_NS + i * FRAME_NS, {1: person(i, n, hand(i, n))}) for i in range(n)]


def main():
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    write(out / "all_zero.bag", session(60, lambda i, n: [0.0, 0.0, 0.0]))
    write(out / "all_nan.bag", session(60, lambda i, n: [math.nan] * 3))
    frames = session(60)
    frames[12] = (frames[10][0] + FRAME_NS // 2, frames[12][1])
    write(out / "backwards.bag", frames)
    frames = session(60)
    frames[12] = (frames[11][0], {1: person(12, 60, [1.0, 1.0, 1.0])})
    write(out / "duplicate.bag", frames)
    write(out / "short.bag", session(5, lambda i, n: [2.0, -0.3, 0.8 + 0.001 * i]))
    frames = []
    for i in range(80):
        users = {2: person(i, 80)}
        if i < 40:
            users[1] = person(i, 40, [2.1, 0.3, 0.9])
        frames.append((BASE_NS + i * FRAME_NS, users))
    write(out / "two_users.bag", frames)
    write(out / "bz2.bag", session(90), Writer.CompressionFormat.BZ2)

    (out / "not_tf.bag").unlink(missing_ok=True)
    w = Writer(out / "not_tf.bag")
    w.open()
    conn = w.add_connection("/camera/points", "geometry_msgs/msg/PointStamped", typestore=TS)
    for i in range(10):
        msg = T["geometry_msgs/msg/PointStamped"](
            header=T["std_msgs/msg/Header"](seq=i, stamp=time(BASE_NS + i * FRAME_NS), frame_id="camera"),
            point=T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=3.0))
        w.write(conn, BASE_NS + i * FRAME_NS, TS.serialize_ros1(msg, "geometry_msgs/msg/PointStamped"))
    w.close()


if __name__ == "__main__":
    main()
