"""Reads a rollouts.mcap written by cdsp-replay with the independent Python `mcap` and
`mcap-ros2-support` packages, decodes every message from its embedded ros2msg schema and checks it
against an expectation file written by the Rust test. Prints "ok <messages>" on success."""

import json
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def main(path, expected_path):
    with open(expected_path) as f:
        expected = json.load(f)
    counts = {}
    firsts, lasts = {}, {}
    markers = {}
    events = []
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2", header.profile
        summary = reader.get_summary()
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            assert channel.message_encoding == "cdr", (channel.topic, channel.message_encoding)
            assert schema.encoding == "ros2msg", (channel.topic, schema.encoding)
        n = 0
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            n += 1
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            if schema.name == "geometry_msgs/msg/PointStamped":
                stamp = decoded.header.stamp.sec * 1_000_000_000 + decoded.header.stamp.nanosec
                assert stamp == message.log_time, (topic, stamp, message.log_time)
                p = [decoded.point.x, decoded.point.y, decoded.point.z]
                firsts.setdefault(topic, p)
                lasts[topic] = p
            elif schema.name == "visualization_msgs/msg/MarkerArray":
                markers[topic] = [
                    {"type": m.type, "ns": m.ns, "scale": [m.scale.x, m.scale.y, m.scale.z],
                     "position": [m.pose.position.x, m.pose.position.y, m.pose.position.z], "text": m.text}
                    for m in decoded.markers
                ]
            elif schema.name == "cdsp_msgs/msg/ReplayEvent":
                # mcap-ros2-support decodes fields only, not the .msg constants: PERTURBATION=0, DWELL=1.
                assert decoded.kind in (0, 1), decoded.kind
                events.append(decoded)
            else:
                raise AssertionError(f"unexpected schema {schema.name} on {topic}")
        metadata = {}
        for record in reader.iter_metadata():
            metadata[record.name] = {k: json.loads(v) for k, v in record.metadata.items()}

    assert counts == expected["counts"], (counts, expected["counts"])
    for topic, point in expected["firsts"].items():
        assert firsts[topic] == point, (topic, firsts[topic], point)
    for topic, point in expected["lasts"].items():
        assert lasts[topic] == point, (topic, lasts[topic], point)
    assert markers == expected["markers"], (markers, expected["markers"])
    assert len(events) == expected["events"], (len(events), expected["events"])
    record = metadata["cdsp.replay"]
    assert record["summary"] == expected["summary"], (record["summary"], expected["summary"])
    assert record["certified"] == expected["certified"]
    assert len(record["rollouts"]) == len(expected["lasts"]) - expected["demos"]
    for key in ("settings", "lineage", "model_sha256", "tool_version", "scene"):
        assert key in record, key
    print("ok", n)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
