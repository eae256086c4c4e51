"""Writing a changed copy of a cdsp MCAP file with Python `mcap` (an independent writer): every schema,
channel, message and metadata record copied, the model attachment replaced by `edit(model_json)`."""

import json

from mcap.reader import make_reader
from mcap.writer import Writer


def rewrite_model(src, dst, edit):
    with open(src, "rb") as f_in, open(dst, "wb") as f_out:
        reader = make_reader(f_in)
        header = reader.get_header()
        summary = reader.get_summary()
        w = Writer(f_out)
        w.start(profile=header.profile, library=header.library)
        schema_ids = {
            sid: w.register_schema(name=s.name, encoding=s.encoding, data=s.data)
            for sid, s in sorted(summary.schemas.items())
        }
        channel_ids = {
            cid: w.register_channel(
                topic=c.topic,
                message_encoding=c.message_encoding,
                schema_id=schema_ids.get(c.schema_id, 0),
                metadata=c.metadata,
            )
            for cid, c in sorted(summary.channels.items())
        }
        for _, channel, message in reader.iter_messages(log_time_order=False):
            w.add_message(
                channel_id=channel_ids[channel.id],
                log_time=message.log_time,
                data=message.data,
                publish_time=message.publish_time,
                sequence=message.sequence,
            )
        for a in reader.iter_attachments():
            data = a.data
            if a.name == "cdsp-model.json":
                model = json.loads(data)
                edit(model)
                data = json.dumps(model).encode()
            w.add_attachment(
                create_time=a.create_time, log_time=a.log_time, name=a.name, media_type=a.media_type, data=data
            )
        for m in reader.iter_metadata():
            w.add_metadata(name=m.name, data=m.metadata)
        w.finish()
