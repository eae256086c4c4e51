"""Reads a joint-space demos.mcap written by `cdsp-ingest --joint-state` with the Python `mcap` reader and
`mcap-ros2-support` CDR decoder (implementations independent of cdsp), checks it against the channel contract
(docs/contract.md), and prints what it read as JSON for the Rust test to compare with cdsp's own reader.

Usage: check_joint_demos_mcap.py DEMOS.MCAP

Checks: profile ros2; every channel is /cdsp/demos/<k>/joint_state (sensor_msgs/msg/JointState, schema
encoding ros2msg, message encoding cdr); every message names the joints of the cdsp.ingest record's `space`
in its order, with as many positions and velocities and no effort; log and publish time equal the header
stamp, stamps strictly increase; velocities equal numpy's second-order finite differences on the uneven
stamps (np.gradient, edge_order=2) of the positions; the record's `dim` is the number of joints, and its
summary has one entry per demonstration whose sample count and end match the channel.
"""

import json
import re
import sys
from collections import defaultdict

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def fail(msg):
    sys.exit(f"check_joint_demos_mcap: {msg}")


def main():
    with open(sys.argv[1], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        if reader.get_header().profile != "ros2":
            fail("profile is not ros2")
        record = None
        for m in reader.iter_metadata():
            if m.name == "cdsp.ingest":
                record = {k: json.loads(v) for k, v in m.metadata.items()}
        if record is None:
            fail("no cdsp.ingest record")
        space = record.get("space")
        if not space or space.get("kind") != "joints":
            fail(f"the record's space is {space!r}, not joints")
        names = [j["name"] for j in space["joints"]]
        if record["dim"] != len(names):
            fail(f"dim {record['dim']} but {len(names)} joints")
        demos = defaultdict(lambda: {"stamps": [], "positions": [], "velocities": []})
        for schema, channel, message, ros in reader.iter_decoded_messages():
            m = re.fullmatch(r"/cdsp/demos/(\d+)/joint_state", channel.topic)
            if not m:
                fail(f"unexpected channel {channel.topic}")
            if schema.name != "sensor_msgs/msg/JointState" or schema.encoding != "ros2msg" or channel.message_encoding != "cdr":
                fail(f"{channel.topic}: {schema.name} {schema.encoding} {channel.message_encoding}")
            stamp = ros.header.stamp.sec * 10**9 + ros.header.stamp.nanosec
            if message.log_time != stamp or message.publish_time != stamp:
                fail(f"{channel.topic}: log/publish time differs from the stamp {stamp}")
            if list(ros.name) != names or len(ros.position) != len(names) or len(ros.velocity) != len(names) or len(ros.effort) != 0:
                fail(f"{channel.topic} at {stamp}: names {list(ros.name)}, {len(ros.position)} positions, {len(ros.velocity)} velocities")
            d = demos[int(m.group(1))]
            d["stamps"].append(stamp)
            d["positions"].append(list(ros.position))
            d["velocities"].append(list(ros.velocity))
    summary = record["summary"]["demos"]
    if sorted(demos) != list(range(len(summary))):
        fail(f"demonstrations {sorted(demos)} but {len(summary)} in the summary")
    for k, d in sorted(demos.items()):
        t = np.array(d["stamps"], dtype=np.int64)
        if np.any(np.diff(t) <= 0):
            fail(f"demo {k}: stamps do not increase")
        x = np.array(d["positions"])
        v = np.gradient(x, (t - t[0]) * 1e-9, axis=0, edge_order=2)
        if not np.allclose(v, np.array(d["velocities"]), rtol=1e-9, atol=1e-9):
            fail(f"demo {k}: velocities are not the finite differences of the positions")
        s = summary[k]
        if s["samples"] != len(t) or not np.allclose(s["end"], x[-1], atol=1e-12):
            fail(f"demo {k}: the summary's samples/end do not match the channel")
    print(json.dumps({"joints": names, "demos": [demos[k] for k in sorted(demos)]}))


if __name__ == "__main__":
    main()
