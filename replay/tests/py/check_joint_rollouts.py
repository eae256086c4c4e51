#!/usr/bin/env python3
"""Independent check of a joint-space model's rollouts.mcap: reads it with the Python `mcap` and
`mcap-ros2-support` packages (CDR decoded from the embedded ros2msg schemas), takes every
`/cdsp/rollouts/<k>/joint_state` (sensor_msgs/msg/JointState), and recomputes the gripper position of every
sample with the numpy DH forward kinematics of robot/tests/py/fk_check.py (no code shared with the Rust crates).

    check_joint_rollouts.py ROLLOUTS.mcap EXPECTED.json [--tol 1e-9]

EXPECTED.json (written by the Rust test from its own replay and its own FK):
    {"names": [...], "counts": {"<k>": samples}, "lasts": {"<k>": {"position": [...], "velocity": [...]}},
     "tips": {"<k>": [[x, y, z], ...]}, "side": "right"}
Prints a JSON summary; exits 1 on any difference (names, counts, stamps, last states, or a tip further than
--tol metres from the Rust FK's).
"""
import argparse
import json
import os
import re
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "..", "robot", "tests", "py"))
from fk_check import arm_configuration, tip_pose  # noqa: E402

import numpy as np  # noqa: E402

TOPIC = re.compile(r"^/cdsp/rollouts/(\d+)/joint_state$")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("mcap", help="rollouts.mcap of a joint-space model")
    parser.add_argument("expected", help="JSON expectations written by the Rust test")
    parser.add_argument("--tol", type=float, default=1e-9, help="largest allowed tip distance (m)")
    args = parser.parse_args()
    with open(args.expected) as f:
        expected = json.load(f)
    side = expected["side"]
    rollouts = {}
    with open(args.mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages():
            m = TOPIC.match(channel.topic)
            if m is None:
                continue
            if schema.name != "sensor_msgs/msg/JointState":
                raise SystemExit(f"{channel.topic} is {schema.name}")
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            if stamp != message.log_time:
                raise SystemExit(f"{channel.topic}: stamp {stamp} != log time {message.log_time}")
            if list(msg.name) != expected["names"]:
                raise SystemExit(f"{channel.topic}: names {list(msg.name)}, expected {expected['names']}")
            if len(msg.position) != len(msg.name) or len(msg.velocity) != len(msg.name):
                raise SystemExit(f"{channel.topic}: {len(msg.position)} positions, {len(msg.velocity)} velocities")
            rollouts.setdefault(m.group(1), []).append((list(msg.position), list(msg.velocity)))
    counts = {k: len(v) for k, v in rollouts.items()}
    if counts != expected["counts"]:
        raise SystemExit(f"counts {counts}, expected {expected['counts']}")
    for k, last in expected["lasts"].items():
        position, velocity = rollouts[k][-1]
        if position != last["position"] or velocity != last["velocity"]:
            raise SystemExit(f"rollout {k}: last state {position} {velocity}, expected {last}")
    worst, checked = 0.0, 0
    for k, tips in expected["tips"].items():
        for (position, _), tip in zip(rollouts[k], tips):
            q = arm_configuration(side, expected["names"], position)
            got = tip_pose(side, q, "gripper")[:3, 3]
            worst = max(worst, float(np.linalg.norm(got - np.asarray(tip))))
            checked += 1
    print(json.dumps({"rollouts": len(rollouts), "checked": checked, "max_error": worst, "tol": args.tol}))
    if checked == 0 or worst > args.tol:
        sys.exit(1)


if __name__ == "__main__":
    main()
