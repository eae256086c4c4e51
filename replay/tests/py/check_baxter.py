#!/usr/bin/env python3
"""Independent check of cdsp-replay's Baxter output: reads the MCAP with the Python `mcap` and
`mcap-ros2-support` packages (CDR decoded from the embedded ros2msg schemas), takes every
`/robot/joint_states` message that has an IK target on `/robot/<arm>/target` at the same log time, and
recomputes that arm's gripper position with the numpy DH forward kinematics of robot/tests/py/fk_check.py
(no code shared with the Rust crates).

    check_baxter.py BAXTER.mcap [--tol 1e-3]

Prints a JSON summary; exits 1 if a gripper is further than --tol metres from its target, if the joint states
do not carry Baxter's 14 joints, or if /robot_description or /tf is missing.
"""
import argparse
import json
import os
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "..", "robot", "tests", "py"))
from fk_check import JOINTS, arm_configuration, tip_pose  # noqa: E402

import numpy as np  # noqa: E402

SIDES = ["left", "right"]
NAMES = [f"{s}_{j}" for s in SIDES for j in JOINTS]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("mcap", help="MCAP written by cdsp-replay --robot baxter")
    parser.add_argument("--tol", type=float, default=1e-3, help="largest allowed gripper-target distance (m)")
    args = parser.parse_args()
    states, targets = {}, {s: {} for s in SIDES}
    descriptions, tf_messages, tf_frames = 0, 0, set()
    with open(args.mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages(
            topics=["/robot/joint_states", "/robot/left/target", "/robot/right/target", "/robot_description", "/tf"]
        ):
            if channel.topic == "/robot/joint_states":
                if list(msg.name) != NAMES:
                    raise SystemExit(f"joint state at {message.log_time} has names {list(msg.name)}")
                states[message.log_time] = list(msg.position)
            elif channel.topic == "/robot_description":
                if "<robot" not in msg.data:
                    raise SystemExit("/robot_description is not a URDF")
                descriptions += 1
            elif channel.topic == "/tf":
                tf_messages += 1
                tf_frames.update(t.child_frame_id for t in msg.transforms)
            else:
                side = channel.topic.split("/")[2]
                targets[side][message.log_time] = [msg.point.x, msg.point.y, msg.point.z]
    if descriptions != 1 or tf_messages != len(states):
        raise SystemExit(f"{descriptions} /robot_description and {tf_messages} /tf messages for {len(states)} states")
    worst, checked, missing = 0.0, 0, 0
    for side in SIDES:
        for stamp, target in targets[side].items():
            if stamp not in states:
                missing += 1
                continue
            q = arm_configuration(side, NAMES, states[stamp])
            got = tip_pose(side, q, "gripper")[:3, 3]
            worst = max(worst, float(np.linalg.norm(got - np.asarray(target))))
            checked += 1
    summary = {
        "joint_states": len(states),
        "targets": {s: len(targets[s]) for s in SIDES},
        "checked": checked,
        "targets_without_state": missing,
        "max_error": worst,
        "tol": args.tol,
        "tf_frames": len(tf_frames),
    }
    print(json.dumps(summary))
    if checked == 0 or missing or worst > args.tol:
        sys.exit(1)


if __name__ == "__main__":
    main()
