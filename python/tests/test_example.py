"""The examples run headless. The closed loop on the sample model: its Rerun recording, read back with rerun-sdk's
RrdReader, logs the hand at every one of the 100 Hz ticks and ends at the goal. The LASA notebook, on three
shapes: each fitted from arrays, certified and close to its demonstrations, and the grid plotted."""

import os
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


def test_lasa_example_fits_certified_shapes_from_arrays(tmp_path):
    """The LASA notebook, shortened to three shapes: each fitted, certified and close to its demonstrations."""
    png = tmp_path / "lasa.png"
    done = run_within(
        [sys.executable, str(ROOT / "examples/python/lasa.py"), "--shapes", "3", "--png", str(png)],
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    assert done.returncode == 0, done.stderr
    rows = [line.split() for line in done.stdout.splitlines() if line.endswith(("True", "False"))]
    assert [r[0] for r in rows] == ["Angle", "BendedLine", "CShape"], done.stdout
    for name, fit_s, dtwd, certified in rows:
        assert certified == "True" and float(fit_s) > 0, name
        # Millimetres on shapes some 40 mm across: a rollout that missed the shape would be tens of mm off.
        assert float(dtwd) < 5.0, (name, dtwd)
    assert png.stat().st_size > 10_000 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
