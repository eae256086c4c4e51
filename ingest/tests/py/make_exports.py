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

KINECT_V2 = [
    "SpineBase", "SpineMid", "Neck", "Head", "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight", "HipLeft", "KneeLeft", "AnkleLeft", "FootLeft",
    "HipRight", "KneeRight", "AnkleRight", "FootRight", "SpineShoulder", "HandTipLeft", "ThumbLeft",
    "HandTipRight", "ThumbRight",
]
KINECT_V2_CANONICAL = [
    "spine_base", "spine_mid", "neck", "head", "left_shoulder", "left_elbow", "left_wrist", "left_hand",
    "right_shoulder", "right_elbow", "right_wrist", "right_hand", "left_hip", "left_knee", "left_ankle", "left_foot",
    "right_hip", "right_knee", "right_ankle", "right_foot", "spine_shoulder", "left_hand_tip", "left_thumb",
    "right_hand_tip", "right_thumb",
]
# The Azure Kinect SDK's names, with the old misspelling SPINE_NAVAL that early SDKs wrote.
AZURE = [
    "PELVIS", "SPINE_NAVAL", "SPINE_CHEST", "NECK", "CLAVICLE_LEFT", "SHOULDER_LEFT", "ELBOW_LEFT", "WRIST_LEFT",
    "HAND_LEFT", "HANDTIP_LEFT", "THUMB_LEFT", "CLAVICLE_RIGHT", "SHOULDER_RIGHT", "ELBOW_RIGHT", "WRIST_RIGHT",
    "HAND_RIGHT", "HANDTIP_RIGHT", "THUMB_RIGHT", "HIP_LEFT", "KNEE_LEFT", "ANKLE_LEFT", "FOOT_LEFT", "HIP_RIGHT",
    "KNEE_RIGHT", "ANKLE_RIGHT", "FOOT_RIGHT", "HEAD", "NOSE", "EYE_LEFT", "EAR_LEFT", "EYE_RIGHT", "EAR_RIGHT",
]
AZURE_CANONICAL = [
    "pelvis", "spine_navel", "spine_chest", "neck", "left_clavicle", "left_shoulder", "left_elbow", "left_wrist",
    "left_hand", "left_hand_tip", "left_thumb", "right_clavicle", "right_shoulder", "right_elbow", "right_wrist",
    "right_hand", "right_hand_tip", "right_thumb", "left_hip", "left_knee", "left_ankle", "left_foot", "right_hip",
    "right_knee", "right_ankle", "right_foot", "head", "nose", "left_eye", "left_ear", "right_eye", "right_ear",
]


class Expected:
    """Expected tracks: "<joint>|<user>" -> [[stamp_ns, x, y, z] or [stamp_ns, null]], in sample order."""

    def __init__(self):
        self.tracks = {}

    def add(self, joint, user, stamp_ns, p, tracked=True):
        lost = not tracked or all(v == 0.0 for v in p) or not all(np.isfinite(p))
        sample = [int(stamp_ns), None] if lost else [int(stamp_ns), float(p[0]), float(p[1]), float(p[2])]
        self.tracks.setdefault(f"{joint}|{'' if user is None else user}", []).append(sample)


def kinect_csv(out, expected):
    """Rows per (frame, body), columns shuffled, tracking states, empty cells, NaN, an unrelated column."""
    joints = ["HandRight", "ElbowRight", "WristRight", "SpineBase"]
    columns = ["body", "timestamp", "note", "Lean_X"]
    for j in joints:
        columns += [f"{j}_X", f"{j}_Y", f"{j}_Z", f"{j}_State"]
    order = list(rng.permutation(len(columns)))
    columns = [columns[i] for i in order]
    exp = Expected()
    rows = []
    pos = {b: rng.normal(0.0, 0.3, (len(joints), 3)) + [0.1, 0.2, 2.0] for b in ("72057594037931101", "72057594037931102")}
    for frame in range(40):
        t = frame / 30.0 + rng.normal(0.0, 0.002) + 3.0
        for body, p in pos.items():
            p += rng.normal(0.0, 0.01, p.shape)
            row = {"body": body, "timestamp": repr(t), "note": "ok", "Lean_X": repr(float(rng.normal()))}
            stamp = int(round(t * 1e9))
            for k, j in enumerate(joints):
                state = int(rng.choice([0, 1, 2, 2, 2, 2]))
                x, y, z = (float(v) for v in p[k])
                if frame == 7 and k == 0:
                    row.update({f"{j}_X": "", f"{j}_Y": "", f"{j}_Z": "", f"{j}_State": "2"})
                    exp.add(KINECT_V2_CANONICAL[KINECT_V2.index(j)], body, stamp, [0.0, 0.0, 0.0])
                    continue
                if frame == 9 and k == 1:
                    x = float("nan")
                row.update({f"{j}_X": repr(x), f"{j}_Y": repr(y), f"{j}_Z": repr(z), f"{j}_State": str(state)})
                exp.add(KINECT_V2_CANONICAL[KINECT_V2.index(j)], body, stamp, [x, y, z], tracked=state != 0)
            rows.append(row)
    with open(out / "session.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns)
        w.writeheader()
        w.writerows(rows)
    expected["session.csv"] = exp.tracks

    # A single person, microsecond stamps, canonical joint names with `.` before the axis, no state column.
    exp = Expected()
    with open(out / "usec.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["right_hand.x", "right_hand.y", "right_hand.z", "time_usec"])
        for frame in range(25):
            us = 1_000_000 + frame * 33_333 + int(rng.integers(-2000, 2000))
            p = [float(v) for v in rng.normal(0.0, 1.0, 3)]
            w.writerow([repr(p[0]), repr(p[1]), repr(p[2]), us])
            exp.add("right_hand", None, us * 1000, p)
    expected["usec.csv"] = exp.tracks


def ntu_skeleton(out, expected):
    """NTU RGB+D layout: frames with zero, one or two bodies, 25 joints each, some untracked joints."""
    exp = Expected()
    lines = []
    n_frames = 20
    lines.append(str(n_frames))
    ids = ["72057594037944738", "72057594037944739"]
    for frame in range(n_frames):
        bodies = [] if frame in (4, 5) else ids[: 1 + (frame % 3 == 0)]
        lines.append(str(len(bodies)))
        for body in bodies:
            lines.append(f"{body} 0 1 1 1 1 0 {rng.normal():.6f} {rng.normal():.6f} 2")
            lines.append("25")
            for j in range(25):
                p = [float(v) for v in rng.normal([0.0, 0.2, 3.0], 0.4)]
                state = int(rng.choice([0, 1, 2, 2, 2]))
                extra = " ".join(f"{v:.4f}" for v in rng.normal(200.0, 50.0, 4))
                quat = " ".join(f"{v:.7f}" for v in rng.normal(0.0, 0.5, 4))
                lines.append(f"{repr(p[0])} {repr(p[1])} {repr(p[2])} {extra} {quat} {state}")
                exp.add(KINECT_V2_CANONICAL[j], body, frame * 1_000_000_000 // 30, p, tracked=state != 0)
    (out / "S001C001P001R001A001.skeleton").write_text("\n".join(lines) + "\n")
    expected["S001C001P001R001A001.skeleton"] = exp.tracks


def azure_json(out, expected):
    """offline_processor layout, keys in its (sorted) order, positions in millimetres."""
    exp = Expected()
    frames = []
    for frame in range(15):
        usec = 500_000 + frame * 33_333
        bodies = []
        for body_id in ([1, 2] if frame % 4 else [1]):
            pos = rng.normal([0.0, -300.0, 2000.0], 400.0, (32, 3))
            quats = rng.normal(0.0, 0.5, (32, 4))
            bodies.append({"body_id": body_id, "joint_orientations": quats.tolist(), "joint_positions": pos.tolist()})
            for j in range(32):
                exp.add(AZURE_CANONICAL[j], str(body_id), usec * 1000, [float(v) / 1000.0 for v in pos[j]])
        frames.append({"bodies": bodies, "frame_id": frame, "num_bodies": len(bodies), "timestamp_usec": usec})
    doc = {
        "bone_list": [["SPINE_CHEST", "SPINE_NAVAL"], ["SPINE_NAVAL", "PELVIS"]],
        "frames": frames,
        "joint_names": AZURE,
        "k4abt_sdk_version": "1.1.2",
        "source_file": "body.mkv",
        "start_offset_usec": 500_000,
    }
    (out / "body.json").write_text(json.dumps(doc, indent=1))
    expected["body.json"] = exp.tracks


def skeletons(out):
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    expected = {}
    kinect_csv(out, expected)
    ntu_skeleton(out, expected)
    azure_json(out, expected)
    (out / "expected.json").write_text(json.dumps(expected))


if __name__ == "__main__":
    command, target = sys.argv[1], sys.argv[2]
    {"lasa": lasa, "savemat": savemat, "skeletons": skeletons}[command](target)
