"""Reads a cdsp model.mcap with the independent Python `mcap` reader and prints a JSON summary:
the model attachment (parsed), the cdsp.learn metadata, the progress channel and the demo channels."""
import json
import sys

from mcap.reader import make_reader

path = sys.argv[1]
with open(path, "rb") as f:
    reader = make_reader(f)
    summary = reader.get_summary()
    attachments = {}
    for a in reader.iter_attachments():
        attachments[a.name] = {"media_type": a.media_type, "model": json.loads(a.data)}
    profile = reader.get_header().profile
    metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    progress = []
    topics = {}
    for schema, channel, message in reader.iter_messages():
        topics[channel.topic] = topics.get(channel.topic, 0) + 1
        if channel.topic == "/cdsp/learn/progress":
            assert channel.message_encoding == "json", channel.message_encoding
            assert schema.encoding == "jsonschema", schema.encoding
            progress.append(json.loads(message.data))
print(json.dumps({
    "profile": profile,
    "attachments": attachments,
    "metadata": metadata,
    "progress": progress,
    "topics": topics,
}))
