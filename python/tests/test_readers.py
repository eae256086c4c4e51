"""cdsp's readers agree with two independent ones, Python `mcap` (with `mcap-ros2-support`'s CDR decoder)
and `rosbags` (its AnyReader and ROS 2 type store), on every kind of file the sample pipeline writes."""

import json
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

import cdsp
from conftest import run


def ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def sample_of(msg):
    """(stamp, xyz, frame) of a PointStamped or Vector3Stamped."""
    v = msg.point if hasattr(msg, "point") else msg.vector
    return ns(msg.header.stamp), (v.x, v.y, v.z), msg.header.frame_id


def with_mcap(path):
    """topic -> decoded messages in file order, metadata name -> {key: json.loads(value)}, attachments."""
    topics, metadata, attachments = {}, {}, {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(log_time_order=False):
            topics.setdefault(channel.topic, []).append(msg)
        for m in reader.iter_metadata():
            metadata[m.name] = {k: json.loads(v) for k, v in m.metadata.items()}
        for a in reader.iter_attachments():
            attachments[a.name] = json.loads(a.data)
    return topics, metadata, attachments


def with_rosbags(path):
    topics = {}
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for connection, _, raw in reader.messages():
            topics.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    return topics


def check_points(messages, stamps_ns, values, frame_id=None):
    samples = [sample_of(m) for m in messages]
    assert [s for s, _, _ in samples] == stamps_ns.tolist()
    xyz = np.array([p for _, p, _ in samples])
    n = values.shape[1]
    np.testing.assert_array_equal(xyz[:, :n], values)
    assert np.all(xyz[:, n:] == 0)
    if frame_id is not None:
        assert {f for _, _, f in samples} == {frame_id}


@pytest.mark.parametrize("kind", ["demos", "model"])
def test_demonstrations_agree_with_mcap_and_rosbags(sample, kind):
    path = getattr(sample, kind)
    demos = cdsp.read_demos(path)
    topics, metadata, _ = with_mcap(path)
    assert len(demos) == len([t for t in topics if t.endswith("/position")]) >= 3
    for reader_topics in (topics, with_rosbags(path)):
        for d in demos:
            assert d.index == demos.index(d)
            check_points(reader_topics[f"/cdsp/demos/{d.index}/position"], d.stamps_ns, d.position, d.frame_id)
            check_points(reader_topics[f"/cdsp/demos/{d.index}/velocity"], d.stamps_ns, d.velocity, d.frame_id)
    record = metadata["cdsp.ingest"]
    for d in demos:
        assert d.record == record
        assert d.source == record["sources"][0] and d.source["format"] == "ros1-bag"
        assert d.dim == record["dim"] == d.position.shape[1]
        np.testing.assert_array_equal(d.t, (d.stamps_ns - d.stamps_ns[0]) * 1e-9)
        assert len(d) == len(d.t) > 10


def test_the_model_agrees_with_its_attachment_and_record(sample):
    _, metadata, attachments = with_mcap(sample.model)
    stored = attachments["cdsp-model.json"]
    info = cdsp.Model.open(sample.model).info()
    for key in ("dim", "scale", "rate", "settings", "data", "fit", "provenance", "format_version"):
        assert info[key] == stored[key], key
    assert info["training_goal"] == stored["goal"]
    assert info["sample_period_s"] == stored["sample_period_s"]
    assert info["lineage"]["cdsp.learn"] == metadata["cdsp.learn"]
    assert info["lineage"]["cdsp.ingest"] == metadata["cdsp.ingest"]


@pytest.fixture(scope="module")
def perturbed(sample, tmp_path_factory):
    """A rollouts file with events: every rollout kicked after step 20."""
    out = tmp_path_factory.mktemp("perturbed") / "rollouts.mcap"
    run("cdsp-replay", sample.model, "--starts", "random:5", "--seed", "3", "--perturb", "step=20,max=0.2",
        "-o", out, "-q")
    return out


@pytest.mark.parametrize("which", ["pipeline", "perturbed"])
def test_rollouts_agree_with_mcap_and_rosbags(sample, perturbed, which):
    path = sample.rollouts if which == "pipeline" else perturbed
    rollouts = cdsp.read_rollouts(path)
    topics, metadata, _ = with_mcap(path)
    record = metadata["cdsp.replay"]
    assert len(rollouts) == len(record["rollouts"]) == (50 if which == "pipeline" else 5)
    frame = record["frame_id"]
    events_by_rollout = {}
    for e in topics.get("/cdsp/replay/events", []):
        events_by_rollout.setdefault(e.rollout, []).append(e)
    for reader_topics in (topics, with_rosbags(path)):
        for k, r in enumerate(rollouts):
            assert r.index == k
            check_points(reader_topics[f"/cdsp/rollouts/{k}/position"], r.stamps_ns, r.position, frame)
    for k, r in enumerate(rollouts):
        row = record["rollouts"][k]
        assert r.report == row and r.label == row["label"] and r.end == row["end"]
        assert r.start.tolist() == row["start"] and r.goal.tolist() == row["goal"]
        np.testing.assert_array_equal(r.t, r.stamps_ns * 1e-9)
        expected = [
            {"kind": "dwell" if e.kind == 1 else "perturbation", "sample": e.sample, "start_s": e.start_s,
             "end_s": e.end_s, "delta": list(e.delta)}
            for e in events_by_rollout.get(k, [])
        ]
        assert r.events == expected
    if which == "perturbed":
        assert all(len(r.events) == 1 and r.events[0]["kind"] == "perturbation" for r in rollouts)
        # The kick is a jump at no time: two samples share its stamp.
        r = rollouts[0]
        s = r.events[0]["sample"]
        assert r.stamps_ns[s] == r.stamps_ns[s - 1]
        np.testing.assert_allclose(r.position[s] - r.position[s - 1], r.events[0]["delta"], atol=1e-12)
