"""Reads a cdsp model.mcap with the independent Python `mcap` reader and prints a JSON summary:
the model attachment (parsed), the cdsp.learn metadata (each value parsed as JSON), the progress channel (ROS 2 messages decoded by
`mcap-ros2-support` from the definition in the file; NaN, "absent", printed as null) and the demo channels."""
import json
import math
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

PROGRESS_FIELDS = ["phase", "iteration", "objective", "data_error", "constraint_margin", "step_size",
                   "trust_radius", "accepted"]


def plain(v):
    return None if isinstance(v, float) and math.isnan(v) else v

path = sys.argv[1]
with open(path, "rb") as f:
    reader = make_reader(f, decoder_factories=[DecoderFactory()])
    summary = reader.get_summary()
    attachments = {}
    for a in reader.iter_attachments():
        attachments[a.name] = {"media_type": a.media_type, "model": json.loads(a.data)}
    profile = reader.get_header().profile
    # docs/contract.md: every metadata value is JSON text; json.loads fails the check if one is not.
    metadata = {m.name: {k: json.loads(v) for k, v in m.metadata.items()} for m in reader.iter_metadata()}
    progress = []
    topics = {}
    for schema, channel, message, decoded in reader.iter_decoded_messages():
        topics[channel.topic] = topics.get(channel.topic, 0) + 1
        if channel.topic == "/cdsp/learn/progress":
            assert channel.message_encoding == "cdr", channel.message_encoding
            assert schema.encoding == "ros2msg", schema.encoding
            assert schema.name == "cdsp_msgs/msg/TrainingProgress", schema.name
            assert message.log_time == len(progress), (message.log_time, len(progress))
            progress.append({k: plain(getattr(decoded, k)) for k in PROGRESS_FIELDS})
print(json.dumps({
    "profile": profile,
    "attachments": attachments,
    "metadata": metadata,
    "progress": progress,
    "topics": topics,
}))
