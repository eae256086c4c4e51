"""The Python side of cdsp-ingest's bag throughput benchmark (ingest/benches/bag_throughput.rs runs it).

  bench_ingest.py generate OUT.bag [--mb 200] [--users 6] [--compression none|bz2|lz4]
      Writes a ROS 1 bag of openni_tracker /tf (tf2_msgs/TFMessage, one transform per message as
      openni_tracker's broadcaster sends them, 15 joints per user, 30 Hz) of at least --mb megabytes,
      with Python rosbags.
  bench_ingest.py read BAG
      Reads BAG with Python rosbags and deserializes every /tf message, touching each transform's
      translation; prints {"seconds", "messages", "transforms", "bytes"} as JSON.
"""

import argparse
import json
import math
import random
import sys
import time
from pathlib import Path

from rosbags.rosbag1 import Reader, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

JOINTS = [
    "head", "neck", "torso", "left_shoulder", "left_elbow", "left_hand", "right_shoulder", "right_elbow",
    "right_hand", "left_hip", "left_knee", "left_foot", "right_hip", "right_knee", "right_foot",
]
TF = "tf2_msgs/msg/TFMessage"


def typestore():
    ts = get_typestore(Stores.ROS1_NOETIC)
    ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", TF))
    return ts


def generate(out, megabytes, users, compression):
    ts = typestore()
    T = ts.types
    rng = random.Random(7)
    w = Writer(out)
    if compression != "none":
        w.set_compression(getattr(Writer.CompressionFormat, compression.upper()))
    w.open()
    conn = w.add_connection("/tf", TF, typestore=ts)
    target = megabytes * 1_000_000
    written, frame = 0, 0
    start = 1_700_000_000 * 10**9
    while written < target:
        stamp = start + frame * 33_333_333
        t = T["builtin_interfaces/msg/Time"](sec=stamp // 10**9, nanosec=stamp % 10**9)
        header = T["std_msgs/msg/Header"](seq=frame, stamp=t, frame_id="openni_depth_frame")
        for user in range(1, users + 1):
            for j, joint in enumerate(JOINTS):
                phase = 0.05 * frame + j + user
                translation = T["geometry_msgs/msg/Vector3"](x=math.sin(phase), y=math.cos(phase), z=2.0 + 0.1 * rng.random())
                rotation = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
                transform = T["geometry_msgs/msg/TransformStamped"](
                    header=header,
                    child_frame_id=f"{joint}_{user}",
                    transform=T["geometry_msgs/msg/Transform"](translation=translation, rotation=rotation),
                )
                data = ts.serialize_ros1(T[TF](transforms=[transform]), TF)
                w.write(conn, stamp + 1000 * (j + 1), data)
                # Payload plus the record header and length prefixes a message costs in the bag.
                written += len(data) + 50
        frame += 1
    w.close()
    print(json.dumps({"path": str(out), "bytes": Path(out).stat().st_size, "frames": frame}))


def read(path):
    ts = typestore()
    start = time.perf_counter()
    messages = transforms = 0
    checksum = 0.0
    with Reader(path) as reader:
        connections = [c for c in reader.connections if c.topic == "/tf"]
        for connection, _, raw in reader.messages(connections=connections):
            msg = ts.deserialize_ros1(raw, connection.msgtype)
            messages += 1
            for t in msg.transforms:
                transforms += 1
                checksum += t.transform.translation.x
    seconds = time.perf_counter() - start
    print(json.dumps({"seconds": seconds, "messages": messages, "transforms": transforms,
                      "bytes": Path(path).stat().st_size, "checksum": checksum}))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    g = sub.add_parser("generate", help="write a large openni /tf bag")
    g.add_argument("out", type=Path)
    g.add_argument("--mb", type=int, default=200, help="minimum size in megabytes (default 200)")
    g.add_argument("--users", type=int, default=6, help="tracked people (default 6)")
    g.add_argument("--compression", choices=["none", "bz2", "lz4"], default="none", help="chunk compression")
    r = sub.add_parser("read", help="time rosbags reading and deserializing /tf")
    r.add_argument("bag", type=Path)
    args = p.parse_args()
    if args.command == "generate":
        generate(args.out, args.mb, args.users, args.compression)
    else:
        read(args.bag)


if __name__ == "__main__":
    sys.exit(main())
