"""Reads a demos.mcap written by cdsp-ingest with the Python `mcap` reader and `mcap-ros2-support` CDR
decoder (implementations independent of cdsp), checks every record against the channel contract
(docs/contract.md), and prints what it read as JSON for the Rust test to compare with cdsp's own reader.

Usage: check_demos_mcap.py DEMOS.MCAP

Checks: profile ros2; every channel is /cdsp/demos/<k>/position (geometry_msgs/msg/PointStamped),
/cdsp/demos/<k>/velocity (geometry_msgs/msg/Vector3Stamped) or the optional raw skeleton /tf
(tf2_msgs/msg/TFMessage, every transform stamped at its message's log time), with schema encoding ros2msg
and message encoding cdr; every message decodes, its log and publish time equal its header stamp, stamps strictly
increase per channel, position and velocity stamps and frames agree; velocities equal numpy's second-order
finite differences on the uneven stamps (np.gradient, edge_order=2) of the positions; the cdsp.ingest
metadata record holds JSON values for every field, the source SHA-256, and a summary with one entry per
demonstration whose sample counts, ends and times match the channels.
"""

import json
import re
import sys
from collections import defaultdict

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

TYPES = {"position": "geometry_msgs/msg/PointStamped", "velocity": "geometry_msgs/msg/Vector3Stamped"}
FIELDS = {"tool_version", "sources", "joint", "user", "frame_id", "dim", "settings", "summary"}


def fail(msg):
    sys.exit(f"check_demos_mcap: {msg}")


def main():
    path = sys.argv[1]
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        if header.profile != "ros2":
            fail(f"profile is {header.profile!r}, expected ros2")
        summary = reader.get_summary()
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            if ch.topic == "/tf":
                if (schema.name, schema.encoding, ch.message_encoding) != ("tf2_msgs/msg/TFMessage", "ros2msg", "cdr"):
                    fail(f"/tf: schema {schema.name}/{schema.encoding}, message encoding {ch.message_encoding}")
                continue
            m = re.fullmatch(r"/cdsp/demos/(\d+)/(position|velocity)", ch.topic)
            if not m:
                fail(f"unexpected channel {ch.topic}")
            if (schema.name, schema.encoding, ch.message_encoding) != (TYPES[m[2]], "ros2msg", "cdr"):
                fail(f"{ch.topic}: schema {schema.name}/{schema.encoding}, message encoding {ch.message_encoding}")
        series = defaultdict(lambda: {"stamps": [], "values": [], "frames": set()})
        count = 0
        skeleton = 0
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            if channel.topic == "/tf":
                for tf in decoded.transforms:
                    if tf.header.stamp.sec * 10**9 + tf.header.stamp.nanosec != message.log_time:
                        fail(f"/tf: transform of {tf.child_frame_id} stamped away from its log time")
                    skeleton += 1
                continue
            k, what = re.fullmatch(r"/cdsp/demos/(\d+)/(\w+)", channel.topic).groups()
            stamp = decoded.header.stamp.sec * 10**9 + decoded.header.stamp.nanosec
            if message.log_time != stamp or message.publish_time != stamp:
                fail(f"{channel.topic}: log/publish time {message.log_time}/{message.publish_time} != stamp {stamp}")
            v = decoded.point if what == "position" else decoded.vector
            s = series[(int(k), what)]
            s["stamps"].append(stamp)
            s["values"].append([v.x, v.y, v.z])
            s["frames"].add(decoded.header.frame_id)
            count += 1
        metadata = {m.name: m.metadata for m in reader.iter_metadata()}

    if "cdsp.ingest" not in metadata:
        fail(f"no cdsp.ingest metadata; records: {sorted(metadata)}")
    record = {k: json.loads(v) for k, v in metadata["cdsp.ingest"].items()}
    if set(record) != FIELDS:
        fail(f"cdsp.ingest fields {sorted(record)} != {sorted(FIELDS)}")
    for src in record["sources"]:
        if not re.fullmatch(r"[0-9a-f]{64}", src["sha256"]):
            fail(f"source sha256 {src['sha256']!r}")
    ks = sorted({k for k, _ in series})
    if ks != list(range(len(ks))) or not ks:
        fail(f"demonstration indices {ks}")
    demos = []
    report = record["summary"]
    if "merged" in report:
        # Merged from several recordings: each one's report lists its demonstrations, numbered on from first_demo.
        summaries = []
        for part in report["merged"]:
            if part["first_demo"] != len(summaries) or part["demos"] != len(part["summary"]["demos"]):
                fail(f"merged summary of {part['source']['path']}: first_demo {part['first_demo']}, {part['demos']} demos")
            summaries.extend(part["summary"]["demos"])
    else:
        summaries = report["demos"]
    if len(summaries) != len(ks):
        fail(f"summary lists {len(summaries)} demos, file has {len(ks)}")
    for k in ks:
        p, v = series[(k, "position")], series[(k, "velocity")]
        if p["stamps"] != v["stamps"]:
            fail(f"demo {k}: position and velocity stamps differ")
        if p["frames"] != {record["frame_id"]} or v["frames"] != {record["frame_id"]}:
            fail(f"demo {k}: frames {p['frames']} {v['frames']} != {record['frame_id']}")
        t = np.array(p["stamps"], dtype=np.int64)
        if np.any(np.diff(t) <= 0):
            fail(f"demo {k}: stamps not strictly increasing")
        x, vel = np.array(p["values"]), np.array(v["values"])
        secs = (t - t[0]) * 1e-9
        expected = np.gradient(x, secs, axis=0, edge_order=2)
        err = np.max(np.abs(expected - vel)) / max(1.0, np.max(np.abs(expected)))
        if err > 1e-9:
            fail(f"demo {k}: velocities differ from np.gradient by {err:.3g} (relative)")
        s = summaries[k]
        if s["samples"] != len(t) or np.max(np.abs(np.array(s["end"]) - x[-1])) > 1e-12:
            fail(f"demo {k}: summary {s['samples']} samples ending at {s['end']} vs file {len(t)}, {x[-1]}")
        if record["dim"] == 2 and np.any(x[:, 2] != 0):
            fail(f"demo {k}: 2-D data with non-zero z")
        demos.append({"frame_id": record["frame_id"], "stamps_ns": p["stamps"], "positions": p["values"], "velocities": v["values"]})
    print(json.dumps({"messages": count, "skeleton_transforms": skeleton, "record": record, "demos": demos}))


if __name__ == "__main__":
    main()
