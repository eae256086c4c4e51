"""Writes the binary inputs of the bad-input corpus (tests/corpus/cases.toml) into OUT_DIR.

Usage: make_corpus.py OUT_DIR BIN_DIR     (BIN_DIR holds the built cdsp-ingest and cdsp-learn)

Broken files are derived from good ones: the bundled sample bag and its rosbag2 copy, files written by
independent implementations (Python `rosbags`, `mcap`, `scipy.io.savemat`, sqlite3), and the demos/model
files the cdsp tools write from the sample bag. Each damage is made at a place found by parsing the
good file here (record offsets, MAT-file element tags), so it hits what it claims to hit. Small text
cases are committed files in tests/corpus/files/. Deterministic: the same tools write the same corpus.
"""

import io
import json
import sqlite3
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import scipy.io
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter

ROOT = Path(__file__).resolve().parents[2]
SAMPLE_BAG = ROOT / "sample_logs/kinect_reach.bag"
SAMPLE_MCAP = ROOT / "sample_logs/kinect_reach_ros2/kinect_reach_ros2.mcap"
TF_SCHEMA = b"geometry_msgs/TransformStamped[] transforms\n"


# ---- ROS 1 bag structure -------------------------------------------------------------------------------

def bag_records(data):
    """(offset, header_len, fields, data_offset, data_len) of every top-level record of a bag."""
    pos, out = 13, []
    while pos + 4 <= len(data):
        hlen = struct.unpack_from("<I", data, pos)[0]
        h = data[pos + 4:pos + 4 + hlen]
        fields, i = {}, 0
        while i < len(h):
            flen = struct.unpack_from("<I", h, i)[0]
            name, _, value = h[i + 4:i + 4 + flen].partition(b"=")
            fields[name] = value
            i += 4 + flen
        dlen = struct.unpack_from("<I", data, pos + 4 + hlen)[0]
        out.append((pos, hlen, fields, pos + 8 + hlen, dlen))
        pos += 8 + hlen + dlen
    return out


def first(records, op):
    return next(r for r in records if r[2][b"op"] == bytes([op]))


def bag_cases(out):
    data = SAMPLE_BAG.read_bytes()
    records = bag_records(data)
    n = len(data)
    # Truncated at many offsets: inside the magic, the bag header, the first chunk, the index, the last byte.
    chunk = first(records, 0x05)
    for name, at in [("magic", 7), ("header", 40), ("first_chunk", chunk[0] + 30), ("quarter", n // 4), ("half", n // 2),
                     ("three_quarters", 3 * n // 4), ("last_chunk_info", n - 40), ("last_byte", n - 1)]:
        (out / f"truncated_{name}.bag").write_bytes(data[:at])
    # A chunk whose data length claims 4 GB (0xFFFFFFF0 bytes) in a 1.5 MB file.
    b = bytearray(data)
    struct.pack_into("<I", b, chunk[3] - 4, 0xFFFFFFF0)
    (out / "chunk_claims_4gb.bag").write_bytes(b)
    # A record header length of 4 GB.
    b = bytearray(data)
    struct.pack_into("<I", b, chunk[0], 0xFFFFFFF0)
    (out / "header_claims_4gb.bag").write_bytes(b)
    # The chunk's `size` field (its uncompressed size) claims 4 GB: must not size a buffer from it.
    b = bytearray(data)
    size_at = data.index(b"size=", chunk[0], chunk[3]) + 5
    struct.pack_into("<I", b, size_at, 0xFFFFFFFF)
    (out / "chunk_size_4gb.bag").write_bytes(b)
    # Flipped bytes inside the first chunk's records (every 97th byte of its first 2 KiB inverted).
    b = bytearray(data)
    for i in range(chunk[3], chunk[3] + 2048, 97):
        b[i] ^= 0xFF
    (out / "flipped_chunk.bag").write_bytes(b)
    # An unknown chunk compression.
    b = bytearray(data)
    comp_at = data.index(b"compression=", chunk[0], chunk[3]) + len(b"compression=")
    clen = len(chunk[2][b"compression"])
    b[comp_at:comp_at + clen] = b"zst!"[:clen].ljust(clen, b"!")
    (out / "unknown_compression.bag").write_bytes(b)
    # A bag that was never closed: index_pos 0 in the bag header.
    header = records[0]
    b = bytearray(data)
    index_at = data.index(b"index_pos=", header[0], header[3]) + len(b"index_pos=")
    struct.pack_into("<Q", b, index_at, 0)
    (out / "unindexed.bag").write_bytes(b)
    # The index past the end of the file.
    b = bytearray(data)
    struct.pack_into("<Q", b, index_at, n + 10_000)
    (out / "index_past_end.bag").write_bytes(b)


def ros1_tf_claiming_2_32(out):
    """A valid bag (written by rosbags) whose one /tf message claims 2^32 - 1 transforms."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
    path = out / "tf_claims_2_32_transforms.bag"
    path.unlink(missing_ok=True)
    w = Writer(path)
    w.open()
    conn = w.add_connection("/tf", "tf2_msgs/msg/TFMessage", typestore=ts)
    w.write(conn, 1_000_000_000, struct.pack("<I", 0xFFFFFFFF) + b"\0" * 16)
    w.close()


# ---- MCAP ---------------------------------------------------------------------------------------------

def copy_mcap(src, dst, attachment=None, drop_topics=(), drop_metadata=()):
    """Rewrites `src` record by record with Python mcap: `attachment(name, data) -> data | None` edits or
    drops attachments; messages on `drop_topics` are left out while their channels stay."""
    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages = list(reader.iter_messages(log_time_order=False))
        metadata = list(reader.iter_metadata())
        attachments = list(reader.iter_attachments())
        header = reader.get_header()
    with open(dst, "wb") as f:
        w = McapWriter(f)
        w.start(profile=header.profile, library="tests/corpus/make_corpus.py")
        schema_ids = {s.id: w.register_schema(s.name, s.encoding, s.data) for s in summary.schemas.values()}
        channel_ids = {c.id: w.register_channel(c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), dict(c.metadata))
                       for c in sorted(summary.channels.values(), key=lambda c: c.id)}
        for _schema, channel, m in messages:
            if channel.topic not in drop_topics:
                w.add_message(channel_ids[channel.id], m.log_time, m.data, m.publish_time, m.sequence)
        for m in metadata:
            if m.name not in drop_metadata:
                w.add_metadata(m.name, dict(m.metadata))
        for a in attachments:
            data = attachment(a.name, a.data) if attachment else a.data
            if data is not None:
                w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, data)
        w.finish()


def edit_model(src, dst, edit):
    """Rewrites the model attachment's JSON with `edit(doc) -> doc | bytes`."""
    def attachment(name, data):
        if name != "cdsp-model.json":
            return data
        result = edit(json.loads(data))
        return result if isinstance(result, bytes) else json.dumps(result).encode()
    copy_mcap(src, dst, attachment)


def mcap_cases(out, work):
    # A valid MCAP that is not a cdsp file: Python mcap's own writer, one JSON channel.
    with open(out / "not_cdsp.mcap", "wb") as f:
        w = McapWriter(f)
        w.start(profile="", library="tests/corpus/make_corpus.py")
        schema = w.register_schema("Weather", "jsonschema", b'{"type":"object"}')
        channel = w.register_channel("/weather", "json", schema)
        for k in range(5):
            w.add_message(channel, k * 1000, json.dumps({"t": k}).encode(), k * 1000)
        w.finish()
    # A rosbag2 MCAP whose /tf message claims 2^32 - 1 transforms (CDR sequence length).
    with open(out / "cdr_claims_2_32.mcap", "wb") as f:
        w = McapWriter(f)
        w.start(profile="ros2", library="tests/corpus/make_corpus.py")
        schema = w.register_schema("tf2_msgs/msg/TFMessage", "ros2msg", TF_SCHEMA)
        channel = w.register_channel("/tf", "cdr", schema)
        w.add_message(channel, 1, b"\x00\x01\x00\x00" + struct.pack("<I", 0xFFFFFFFF) + b"\0" * 16, 1)
        w.finish()
    # A header.frame_id string claiming 2^32 - 1 bytes.
    with open(out / "cdr_string_4gb.mcap", "wb") as f:
        w = McapWriter(f)
        w.start(profile="ros2", library="tests/corpus/make_corpus.py")
        schema = w.register_schema("tf2_msgs/msg/TFMessage", "ros2msg", TF_SCHEMA)
        channel = w.register_channel("/tf", "cdr", schema)
        # One transform (the sequence length fits the bytes that follow), whose frame_id claims 4 GB.
        w.add_message(channel, 1, b"\x00\x01\x00\x00" + struct.pack("<IiII", 1, 1, 0, 0xFFFFFFFF) + b"\0" * 120, 1)
        w.finish()
    data = SAMPLE_MCAP.read_bytes()
    (out / "truncated_half.mcap").write_bytes(data[: len(data) // 2])
    (out / "truncated_magic.mcap").write_bytes(data[:5])
    # A chunk record whose length claims 4 GB: the first record after the header.
    b = bytearray(data)
    pos = 8
    pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]  # skip the header record
    while data[pos] != 0x06:
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    struct.pack_into("<Q", b, pos + 1, 0xFFFFFFF0)
    (out / "chunk_claims_4gb.mcap").write_bytes(b)

    demos, model, umodel = work / "demos.mcap", work / "model.mcap", work / "umodel.mcap"
    dd = demos.read_bytes()
    (out / "demos_truncated.mcap").write_bytes(dd[: len(dd) * 2 // 3])
    copy_mcap(demos, out / "demos_empty_demo.mcap", drop_topics={"/cdsp/demos/1/position", "/cdsp/demos/1/velocity"})
    copy_mcap(demos, out / "demos_no_record.mcap", drop_metadata={"cdsp.ingest"})
    copy_mcap(demos, out / "demos_no_velocity.mcap", drop_topics={"/cdsp/demos/2/velocity"})

    def no_certificate(doc):
        doc["certificate"] = None
        return doc

    def broken_certificate(doc):
        # An indefinite metric: the certificate must not verify.
        n = doc["dim"]
        doc["certificate"]["metric"] = [(-1.0 if i == j else 0.0) for i in range(n) for j in range(n)]
        return doc

    def certificate_nan(doc):
        doc["certificate"]["rate"] = "NaN"
        return doc

    def newer(doc):
        doc["format_version"] = 99
        return doc

    def no_version(doc):
        del doc["format_version"]
        return doc

    def wrong_dim(doc):
        doc["goal"] = doc["goal"] + [0.0, 0.0]
        return doc

    def negative_scale(doc):
        doc["scale"] = -1.0
        return doc

    edit_model(model, out / "model_no_certificate.mcap", no_certificate)
    edit_model(model, out / "model_broken_certificate.mcap", broken_certificate)
    edit_model(model, out / "model_certificate_nan.mcap", certificate_nan)
    edit_model(model, out / "model_newer_version.mcap", newer)
    edit_model(model, out / "model_no_version.mcap", no_version)
    edit_model(model, out / "model_wrong_dim.mcap", wrong_dim)
    edit_model(model, out / "model_negative_scale.mcap", negative_scale)
    edit_model(model, out / "model_not_json.mcap", lambda doc: b"{\"format_version\": 1, \"dim\": ")
    copy_mcap(model, out / "model_no_attachment.mcap", lambda name, data: None)
    md = model.read_bytes()
    (out / "model_truncated.mcap").write_bytes(md[: len(md) - 100])
    (out / "model_unconstrained.mcap").write_bytes(umodel.read_bytes())


# ---- rosbag2 sqlite3 ----------------------------------------------------------------------------------

def sqlite_cases(out):
    def db(path, rows, topic_type="tf2_msgs/msg/TFMessage", serialization="cdr"):
        path.unlink(missing_ok=True)
        c = sqlite3.connect(path)
        c.executescript(
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);"
            "CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL);")
        c.execute("INSERT INTO topics VALUES (1, '/tf', ?, ?, '')", (topic_type, serialization))
        c.executemany("INSERT INTO messages(topic_id, timestamp, data) VALUES (1, ?, ?)", rows)
        c.commit()
        c.close()

    claim = b"\x00\x01\x00\x00" + struct.pack("<I", 0xFFFFFFFF) + b"\0" * 16
    db(out / "row_claims_2_32.db3", [(1000, claim)])
    db(out / "row_negative_time.db3", [(-5, b"\x00\x01\x00\x00" + struct.pack("<I", 0))])
    db(out / "row_not_cdr.db3", [(1, b"{}")], serialization="json")
    db(out / "row_truncated_cdr.db3", [(1, b"\x00\x01\x00\x00" + struct.pack("<I", 1) + b"\x01\x00")])
    good = out / "row_truncated_cdr.db3"
    data = good.read_bytes()
    (out / "truncated.db3").write_bytes(data[: len(data) // 2])
    (out / "garbage.db3").write_bytes(b"SQLite format 3\0" + bytes(range(256)) * 8)


# ---- MAT-files ----------------------------------------------------------------------------------------

def mat_cases(out):
    rng = np.random.default_rng(5)
    demos = np.empty((1, 2), dtype=object)
    for k in range(2):
        n = 20
        pos = rng.normal(0.0, 10.0, (2, n)).cumsum(axis=1)
        demos[0, k] = {"pos": pos, "t": np.linspace(0, 1, n).reshape(1, n), "dt": np.array([[0.05]])}
    buf = io.BytesIO()
    scipy.io.savemat(buf, {"demos": demos})
    data = buf.getvalue()
    # The first miMATRIX element starts at byte 128: tag (8), array flags (16), dimensions tag (8) + dims.
    assert struct.unpack_from("<I", data, 128)[0] == 14, "first element is a miMATRIX"
    assert struct.unpack_from("<II", data, 152) == (5, 8), "dimensions are two int32"
    b = bytearray(data)
    struct.pack_into("<ii", b, 160, 0x7FFFFFFF, 0x7FFFFFFF)
    (out / "dims_2_31.mat").write_bytes(b)
    b = bytearray(data)
    struct.pack_into("<I", b, 132, 0xFFFFFFF0)
    (out / "element_claims_4gb.mat").write_bytes(b)
    (out / "truncated.mat").write_bytes(data[: len(data) // 2])
    (out / "header_only.mat").write_bytes(data[:128])
    buf = io.BytesIO()
    scipy.io.savemat(buf, {"demos": np.arange(4.0)})
    (out / "demos_not_cell.mat").write_bytes(buf.getvalue())
    buf = io.BytesIO()
    nan = demos.copy()
    nan[0, 1] = dict(nan[0, 1])
    nan[0, 1]["pos"] = nan[0, 1]["pos"].copy()
    nan[0, 1]["pos"][0, 5] = np.nan
    scipy.io.savemat(buf, {"demos": nan})
    (out / "nan_position.mat").write_bytes(buf.getvalue())


def misc_cases(out):
    (out / "empty.bag").write_bytes(b"")
    (out / "empty.mcap").write_bytes(b"")
    (out / "empty.mat").write_bytes(b"")
    # A PNG (signature, IHDR) renamed .bag and .mcap.
    png = b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + struct.pack(">IIBBBBB", 1, 1, 8, 6, 0, 0, 0) + b"\0" * 4
    (out / "image.bag").write_bytes(png)
    (out / "image.mcap").write_bytes(png)


def main():
    out, bin_dir = Path(sys.argv[1]), Path(sys.argv[2]).resolve()
    out.mkdir(parents=True, exist_ok=True)
    work = out / "work"
    work.mkdir(exist_ok=True)
    run = lambda *args: subprocess.run([str(a) for a in args], check=True, capture_output=True)
    run(bin_dir / "cdsp-ingest", SAMPLE_BAG, "-o", work / "demos.mcap")
    run(bin_dir / "cdsp-learn", work / "demos.mcap", "-o", work / "model.mcap")
    run(bin_dir / "cdsp-learn", work / "demos.mcap", "-o", work / "umodel.mcap", "--model", "paper", "--unconstrained", "--hidden", "3", "--restarts", "1")
    bag_cases(out)
    ros1_tf_claiming_2_32(out)
    mcap_cases(out, work)
    sqlite_cases(out)
    mat_cases(out)
    misc_cases(out)


if __name__ == "__main__":
    main()
