"""Writes the seed corpus of every fuzz target into fuzz/corpus-seeds/<target>/, from real fixtures and
from files written by implementations independent of cdsp (Python `rosbags`, `scipy.io.savemat`), kept
small so that the fuzzer mutates them quickly (a few KiB each).

Usage: make_seeds.py BIN_DIR     (BIN_DIR holds the built cdsp-ingest and cdsp-learn, e.g. target/debug)

demos_mcap and model_json seeds are written by the cdsp tools themselves (there is no independent writer
of cdsp's own files). Everything is seeded, so reruns write the same files.
"""

import io
import json
import shutil
import struct
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import scipy.io
from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "ingest/tests/py"))
import make_bags  # noqa: E402  (the fixture writers of ingest/tests/bags.rs)
import make_cli_inputs  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.typesys import get_types_from_msg  # noqa: E402

SEEDS = ROOT / "fuzz/corpus-seeds"
TS1, TS2 = make_bags.TS1, make_bags.TS2


def target(name):
    d = SEEDS / name
    if d.exists():
        shutil.rmtree(d)
    d.mkdir(parents=True)
    return d


def small_openni(n_messages=40):
    content = make_bags.openni_content(slash=False)
    content.messages = content.messages[:n_messages]
    return content


def ros1_bag():
    d = target("ros1_bag")
    for compression in [None, "bz2", "lz4"]:
        path = d / f"openni_{compression or 'none'}.bag"
        make_bags.write_ros1(path, small_openni(), compression and getattr(make_bags.Writer1.CompressionFormat, compression.upper()), "tf2_msgs/msg/TFMessage")
    # openni_tracker style, one transform per message, with a reach of the right hand.
    make_cli_inputs.write(d / "reach.bag", make_cli_inputs.session(12))


def messages(ros1):
    """(kind index, serialized bytes) for each message kind of make_bags' content."""
    ts = TS1 if ros1 else TS2
    out = []
    for topic, kind, _bag_ns, payload in small_openni(200).messages:
        typ, msg = make_bags.ros_message(ts, kind, payload, "tf2_msgs/msg/TFMessage", ros1=ros1)
        data = ts.serialize_ros1(msg, typ) if ros1 else ts.serialize_cdr(msg, typ)
        out.append((kind, typ, data))
    return out


def ros1_messages():
    d = target("ros1_messages")
    selector = {"tf": 0, "point": 1, "pose": 2, "transform": 3}
    seen = set()
    for kind, _typ, data in messages(ros1=True):
        if kind not in seen or (kind == "tf" and len(data) > 200 and "tf_many" not in seen):
            if kind == "tf" and len(data) > 200:
                seen.add("tf_many")
            seen.add(kind)
            (d / f"{kind}_{len(seen)}").write_bytes(bytes([selector[kind]]) + data)


def cdr_messages():
    d = target("cdr_messages")
    T = TS2.types
    header = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=2), frame_id="base")
    point = T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=3.0)
    quat = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    selector = {
        "geometry_msgs/msg/PointStamped": 0, "geometry_msgs/msg/Vector3Stamped": 1,
        "geometry_msgs/msg/PoseStamped": 2, "geometry_msgs/msg/TransformStamped": 3,
        "tf2_msgs/msg/TFMessage": 4,
    }
    for kind, typ, data in messages(ros1=False):
        name = f"{kind}_{typ.split('/')[-1]}"
        if not (d / name).exists():
            (d / name).write_bytes(bytes([selector[typ]]) + data)
    extra = {
        1: ("geometry_msgs/msg/Vector3Stamped", T["geometry_msgs/msg/Vector3Stamped"](header=header, vector=T["geometry_msgs/msg/Vector3"](x=0.5, y=-0.5, z=0.0))),
        5: ("sensor_msgs/msg/JointState", T["sensor_msgs/msg/JointState"](header=header, name=["left_s0", "left_s1"], position=np.array([0.1, -0.55]), velocity=np.array([0.0, 0.0]), effort=np.array([], dtype=np.float64))),
        6: ("std_msgs/msg/String", T["std_msgs/msg/String"](data="<robot name=\"baxter\"/>")),
    }
    marker = T["visualization_msgs/msg/Marker"](
        header=header, ns="obstacles", id=3, type=2, action=0,
        pose=T["geometry_msgs/msg/Pose"](position=point, orientation=quat),
        scale=T["geometry_msgs/msg/Vector3"](x=0.1, y=0.1, z=0.1),
        color=T["std_msgs/msg/ColorRGBA"](r=1.0, g=0.0, b=0.0, a=0.5),
        lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
        points=[point], colors=[], texture_resource="", texture=T["sensor_msgs/msg/CompressedImage"](header=header, format="", data=np.array([], dtype=np.uint8)),
        uv_coordinates=[], text="ball", mesh_resource="",
        mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.array([], dtype=np.uint8)), mesh_use_embedded_materials=False,
    ) if "visualization_msgs/msg/MeshFile" in T else None
    # cdsp's own types, registered from the .msg files the Rust code embeds.
    for name in ["TrainingProgress", "ReplayEvent"]:
        typ = f"cdsp_msgs/msg/{name}"
        if typ not in TS2.types:
            TS2.register(get_types_from_msg((ROOT / f"contract/msg/{name}.msg").read_text(), typ))
    T = TS2.types
    extra[9] = ("cdsp_msgs/msg/TrainingProgress", T["cdsp_msgs/msg/TrainingProgress"](
        phase="step", iteration=12, objective=0.25, data_error=0.5, constraint_margin=-2e-6, step_size=1e-3,
        trust_radius=float("nan"), accepted=True))
    extra[10] = ("cdsp_msgs/msg/ReplayEvent", T["cdsp_msgs/msg/ReplayEvent"](
        rollout=3, label="start 3", kind=0, sample=51, start_s=0.5, end_s=0.5, delta=np.array([0.1, -0.2, 0.0])))
    for sel, (typ, msg) in extra.items():
        (d / f"extra_{typ.split('/')[-1]}").write_bytes(bytes([sel]) + TS2.serialize_cdr(msg, typ))
    if marker is not None:
        (d / "extra_Marker").write_bytes(bytes([7]) + TS2.serialize_cdr(marker, "visualization_msgs/msg/Marker"))
        array = T["visualization_msgs/msg/MarkerArray"](markers=[marker, marker])
        (d / "extra_MarkerArray").write_bytes(bytes([8]) + TS2.serialize_cdr(array, "visualization_msgs/msg/MarkerArray"))


def rosbag2(plugin, suffix, name):
    d = target(name)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bag"
        make_bags.write_ros2(bag, small_openni(), plugin)
        (storage,) = bag.glob(f"*.{suffix}")
        shutil.copy(storage, d / f"openni.{suffix}")


def rosbag2_sqlite_rows():
    d = target("rosbag2_sqlite_rows")
    selector = {"tf2_msgs/msg/TFMessage": 0, "geometry_msgs/msg/PointStamped": 1, "geometry_msgs/msg/PoseStamped": 2, "geometry_msgs/msg/TransformStamped": 3}
    rows = {}
    for _kind, typ, data in messages(ros1=False):
        rows.setdefault(typ, []).append(data)
    for typ, datas in rows.items():
        seed = bytes([selector[typ]]) + b"".join(bytes([k % 200]) + struct.pack("<H", len(x)) + x for k, x in enumerate(datas[:12]))
        (d / typ.split("/")[-1]).write_bytes(seed)


def exports():
    fixtures = ROOT / "ingest/tests/fixtures"
    for name, ext in [("kinect_csv", "csv"), ("azure_json", "json"), ("ntu_skeleton", "skeleton")]:
        d = target(name)
        for f in sorted(fixtures.glob(f"*.{ext}")):
            shutil.copy(f, d / f.name)
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, str(ROOT / "ingest/tests/py/make_exports.py"), "skeletons", tmp], check=True)
        for f in Path(tmp).iterdir():
            ext = f.suffix[1:]
            dest = {"csv": "kinect_csv", "json": "azure_json", "skeleton": "ntu_skeleton"}.get(ext)
            if dest and f.name != "expected.json":
                # Keep the head only: enough frames to pass the parsers, small enough to mutate fast.
                text = f.read_text()
                if ext == "json":
                    doc = json.loads(text)
                    doc["frames"] = doc["frames"][:3]
                    text = json.dumps(doc)
                elif ext == "csv":
                    text = "\n".join(text.splitlines()[:6]) + "\n"
                else:
                    text = text[:6000]
                (SEEDS / dest / f"generated_{f.name}").write_text(text)


def mat_files():
    rng = np.random.default_rng(3)
    files = {}
    for compress in [False, True]:
        demos = np.empty((1, 2), dtype=object)
        for k in range(2):
            n = 12
            t = np.linspace(0.0, 0.5, n)
            pos = rng.normal(0.0, 10.0, (2, n)).cumsum(axis=1)
            pos -= pos[:, -1:]
            demos[0, k] = {"pos": pos, "t": t.reshape(1, n), "vel": np.gradient(pos, axis=1), "acc": np.zeros((2, n)), "dt": np.array([[0.04]])}
        buf = io.BytesIO()
        scipy.io.savemat(buf, {"demos": demos}, do_compression=compress)
        files[f"lasa_like_{'zlib' if compress else 'plain'}.mat"] = buf.getvalue()
    buf = io.BytesIO()
    scipy.io.savemat(buf, {"x": np.arange(6.0).reshape(2, 3), "s": "text", "c": np.array([[1 + 2j]])})
    files["mixed.mat"] = buf.getvalue()
    for name in ["matfile", "lasa_mat"]:
        d = target(name)
        for f, data in files.items():
            (d / f).write_bytes(data)


def pipeline():
    d = target("pipeline")

    def sample(flags, step_tenth_ms, p):
        return struct.pack("<BH3f", flags, step_tenth_ms, *p)

    for settings, dim in [(0b00001, 3), (0b00000, 2), (0b01011, 3), (0b00110, 2)]:
        out = bytearray([settings])
        for i in range(60):
            s = min(max((i - 15) / 30, 0.0), 1.0)
            m = 10 * s**3 - 15 * s**4 + 6 * s**5
            p = (2.0 - 0.4 * m, -0.3 + 0.1 * m, 0.8 + 0.1 * m if dim == 3 else 0.0)
            out += sample(1 if i == 20 else 0, 333, p)
        (d / f"reach_{settings:05b}").write_bytes(bytes(out))


def tool_outputs(bin_dir):
    """demos.mcap and model.mcap seeds, written by the cdsp tools from a small ROS 1 bag."""
    dd, dm = target("demos_mcap"), target("model_json")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        make_cli_inputs.write(tmp / "reach.bag", make_cli_inputs.session(60))
        subprocess.run([bin_dir / "cdsp-ingest", tmp / "reach.bag", "-o", tmp / "demos.mcap"], check=True, capture_output=True)
        shutil.copy(tmp / "demos.mcap", dd / "reach_demos.mcap")
        for flags, name in [([], "certified"), (["--unconstrained"], "unconstrained")]:
            out = tmp / f"{name}.mcap"
            subprocess.run([bin_dir / "cdsp-learn", tmp / "demos.mcap", "-o", out, "--model", "paper", "--hidden", "3", "--iterations", "3", "--restarts", "1"] + flags, check=True, capture_output=True)
            with open(out, "rb") as f:
                for attachment in make_reader(f).iter_attachments():
                    if attachment.name == "cdsp-model.json":
                        (dm / f"{name}.json").write_bytes(attachment.data)
            if name == "certified":
                shutil.copy(out, dd / "model.mcap")


def toml_files():
    d = target("scene_toml")
    for f in sorted((ROOT / "sample_logs/scenes").glob("*.toml")):
        shutil.copy(f, d / f.name)
    d = target("task_toml")
    shutil.copy(ROOT / "sample_logs/pick_place.toml", d / "pick_place.toml")
    (d / "planar.toml").write_text('name = "planar"\n[home]\nleft = [0.0, 10.0]\n[[segment]]\narm = "left"\ngoal = [1.0, 2.0]\ndwell_s = 0.2\n')


def main():
    bin_dir = Path(sys.argv[1]).resolve()
    ros1_bag()
    ros1_messages()
    cdr_messages()
    rosbag2(StoragePlugin.MCAP, "mcap", "rosbag2_mcap")
    rosbag2(StoragePlugin.SQLITE3, "db3", "rosbag2_sqlite_file")
    rosbag2_sqlite_rows()
    exports()
    mat_files()
    pipeline()
    tool_outputs(bin_dir)
    toml_files()
    for d in sorted(SEEDS.iterdir()):
        files = list(d.iterdir())
        print(f"{d.name:22} {len(files):3} seeds, {sum(f.stat().st_size for f in files):8} bytes")


if __name__ == "__main__":
    main()
