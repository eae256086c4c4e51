"""The closed-loop example runs headless on the sample model and its Rerun recording holds the run: read
back with rerun-sdk's RrdReader, the hand is logged at every one of the 100 Hz ticks and ends at the goal."""

import sys

import numpy as np
from rerun.experimental import RrdReader

import cdsp
from conftest import ROOT, run_within


def test_closed_loop_example_reaches_the_moved_goal(sample, tmp_path):
    rrd = tmp_path / "closed_loop.rrd"
    done = run_within(
        [sys.executable, str(ROOT / "examples/python/closed_loop.py"), str(sample.model), "--rrd", str(rrd),
         "--seconds", "4"],
    )
    assert done.returncode == 0, done.stderr
    assert "certified at rate" in done.stdout
    hand = {}
    for chunk in RrdReader(str(rrd)).stream():
        if chunk.entity_path == "/world/hand":
            batch = chunk.to_record_batch()
            if "Points3D:positions" in batch.schema.names:
                for t, p in zip(batch.column("time").to_pylist(), batch.column("Points3D:positions").to_pylist()):
                    hand[t] = p[0]
    assert len(hand) == 401  # ticks 0..400 at 100 Hz
    path = np.array([hand[t] for t in sorted(hand)])
    model = cdsp.Model.open(sample.model)
    second_goal = model.training_goal + np.array([-0.05, 0.10, 0.0])
    assert np.linalg.norm(path[-1] - second_goal) < 2e-3
    np.testing.assert_allclose(path[0], cdsp.read_demos(sample.model)[0].position[0], atol=1e-6)
