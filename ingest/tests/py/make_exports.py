"""Fixtures for ingest/tests/exports.rs, written by implementations independent of cdsp.

    make_exports.py lasa OUT.json        # every LASA demo as scipy.io.loadmat reads it (pos, t)
    make_exports.py savemat DIR          # MAT-files written by scipy.io.savemat + DIR/expected.json
    make_exports.py skeletons DIR        # Kinect v2 CSV, NTU .skeleton, Azure Kinect JSON + DIR/expected.json

Floats go through JSON with Python's shortest round-trip repr, so the Rust side compares against exactly
the doubles Python read or wrote. Everything is seeded.
"""

import csv
import json
import pathlib
import subprocess
import sys

import numpy as np
import scipy.io

ROOT = pathlib.Path(__file__).resolve().parents[3]
rng = np.random.default_rng(7)


def lasa_dir():
    out = subprocess.run([sys.executable, str(ROOT / "scripts/lasa_dir.py")], check=True, capture_output=True, text=True)
    return pathlib.Path(out.stdout.strip())


def lasa(out):
    """What scipy reads from each real LASA file: per demo `pos` (2xN) and `t` (1xN)."""
    shapes = {}
    for path in sorted(lasa_dir().glob("*.mat")):
        demos = scipy.io.loadmat(path)["demos"]
        shapes[path.name] = [
            {"pos": demos[0, k]["pos"][0, 0].tolist(), "t": demos[0, k]["t"][0, 0][0].tolist()}
            for k in range(demos.shape[1])
        ]
    pathlib.Path(out).write_text(json.dumps(shapes))


def lasa_like_demos(n_demos, n):
    """A cell of structs shaped like LASA's, with random curves (scipy turns a list of dicts into a cell of structs)."""
    demos = np.empty((1, n_demos), dtype=object)
    for k in range(n_demos):
        t = np.cumsum(rng.uniform(0.001, 0.01, n)) - 0.001
        t[0] = 0.0
        pos = rng.normal(0.0, 30.0, (2, n)).cumsum(axis=1)
        demos[0, k] = {"pos": pos, "t": t.reshape(1, n), "vel": np.gradient(pos, axis=1), "acc": np.zeros((2, n)), "dt": np.array([[0.005]])}
    return demos


def expected_of(demos):
    return [{"pos": demos[0, k]["pos"].tolist(), "t": demos[0, k]["t"][0].tolist()} for k in range(demos.shape[1])]


def savemat(out):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    expected = {}
    demos = lasa_like_demos(7, 300)
    for compressed in (True, False):
        name = f"lasa_like_{'compressed' if compressed else 'plain'}.mat"
        scipy.io.savemat(out / name, {"demos": demos, "dt": 0.005}, do_compression=compressed)
        expected[name] = expected_of(demos)
    # `demos` as the field of a top-level struct.
    scipy.io.savemat(out / "nested.mat", {"data": {"demos": demos, "name": "nested"}}, do_compression=True)
    expected["nested.mat"] = expected_of(demos)
    # Many classes at once, for the generic reader; values chosen so every storage type round-trips.
    variables = {
        "int8s": np.array([[-128, 0, 127]], dtype=np.int8),
        "uint16s": np.array([[0, 65535]], dtype=np.uint16),
        "int32s": np.arange(-3, 3, dtype=np.int32).reshape(2, 3),
        "uint64s": np.array([[2**53]], dtype=np.uint64),
        "singles": np.array([[0.5, -1.25]], dtype=np.float32),
        "doubles": rng.normal(size=(3, 4)),
        "complex": np.array([[1 + 2j, -3.5 - 0.25j]]),
        "text": "pen tip",
        "empty": np.zeros((0, 0)),
    }
    for compressed in (True, False):
        name = f"classes_{'compressed' if compressed else 'plain'}.mat"
        scipy.io.savemat(out / name, variables, do_compression=compressed)
    expected["classes"] = {
        k: (
            {"dims": list(v.shape), "real": v.real.flatten(order="F").astype(float).tolist(), "imag": v.imag.flatten(order="F").tolist() if np.iscomplexobj(v) else None}
            if isinstance(v, np.ndarray)
            else {"text": v}
        )
        for k, v in variables.items()
    }
    # A LASA-shaped file whose demo has no `t`, and one whose `demos` is not a cell.
    bad = np.empty((1, 1), dtype=object)
    bad[0, 0] = {"pos": np.zeros((2, 3))}
    scipy.io.savemat(out / "no_t.mat", {"demos": bad})
    scipy.io.savemat(out / "not_a_cell.mat", {"demos": np.zeros((2, 2))})
    scipy.io.savemat(out / "no_demos.mat", {"trajectories": np.zeros((2, 2)), "label": "x"})
    # A level-4 MAT-file (scipy writes these too).
    scipy.io.savemat(out / "level4.mat", {"m": np.eye(2)}, format="4")
    (out / "expected.json").write_text(json.dumps(expected))


if __name__ == "__main__":
    command, target = sys.argv[1], sys.argv[2]
    {"lasa": lasa, "savemat": savemat}[command](target)
