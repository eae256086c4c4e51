"""The Python side of scripts/perf_side_by_side.sh: makes the inputs, times cdsp's tools and the Python
libraries on the same work, checks that both did the same work, and prints the comparison.

  perf_side_by_side.py generate-bag OUT.bag --mb 200 [--layout openni|grouped]
      A ROS 1 bag (Python rosbags) of /tf at 30 Hz in one of LAYOUTS: `openni` is openni_tracker, 6 people
      x 15 joints, one transform per message as openni_tracker sends them; `grouped` is 3 people x 15
      joints in one TFMessage per frame. Every person's right hand reaches from a varied rest position to
      a common goal and back, again and again, so that cdsp-ingest finds demonstrations in it.
  perf_side_by_side.py ingest-cdsp BAG --layout L --bin-dir DIR --work DIR
      Times `cdsp-ingest BAG --list` (read and decode every message) and `cdsp-ingest BAG -o demos.mcap`
      (the whole tool, with its peak memory); prints one JSON object.
  perf_side_by_side.py ingest-python BAG --cdsp-json FILE
      Times Python rosbags reading and deserialising the same /tf messages (scripts/bench_ingest.py read),
      checks that it saw the messages cdsp saw, and prints FILE's object with its timing added.
  perf_side_by_side.py write-mcap --messages N --rust-json FILE --work DIR
      Writes the same N messages as contract/benches/mcap_write.rs with Python mcap + mcap-ros2-support,
      checks that both files hold byte-identical messages, and prints one JSON object with both timings.
  perf_side_by_side.py table OPENNI.json GROUPED.json WRITE.json MACHINE.txt
      Prints the side-by-side table with throughputs, ratios and the targets of issue 15.
"""

import argparse
import json
import math
import random
import subprocess
import sys
import time
from pathlib import Path

from mcap.reader import make_reader
from mcap_ros2.writer import Writer as Ros2Writer
from rosbags.rosbag1 import Writer as BagWriter

SCRIPTS = Path(__file__).resolve().parent
sys.path.insert(0, str(SCRIPTS))
sys.path.insert(0, str(SCRIPTS.parent / "sample_logs"))
import bench_ingest  # noqa: E402  (its /tf type store and its rosbags reader are the Python side)
from make_sample import BODY, JOINTS, PARENT, min_jerk  # noqa: E402  (the sample's body and reach profile)

RATE_HZ = 30
# The bag layouts timed: (people, one TFMessage per frame holding all of them). `openni` is openni_tracker,
# one transform per message; `grouped` is a tracker that sends every joint of a frame in one TFMessage.
LAYOUTS = {"openni": (6, False), "grouped": (3, True)}
T0_NS = 1_448_928_000 * 1_000_000_000
GOAL = (1.60, -0.20, 0.90)
# The one joint the sample's body has no fixed place for besides the hand (it follows the hand there).
ELBOW = (2.0, -0.22, 1.14)
# The messages of contract/benches/mcap_write.rs, which must match the Rust side exactly.
WRITE_START_NS = 1_700_000_000_000_000_000
WRITE_STEP_NS = 33_333_333
POSITION, VELOCITY = "/cdsp/bench/position", "/cdsp/bench/velocity"
WRITE_FRAME = "openni_depth_frame"
HEADER_DEPS = (
    "================================================================================\n"
    "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
    "================================================================================\n"
    "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
)
POINT_STAMPED = (
    "std_msgs/Header header\ngeometry_msgs/Point point\n" + HEADER_DEPS
    + "================================================================================\n"
    "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
)
VECTOR3_STAMPED = (
    "std_msgs/Header header\ngeometry_msgs/Vector3 vector\n" + HEADER_DEPS
    + "================================================================================\n"
    "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
)


def hand_path(rng):
    """An endless right-hand path: (t0, t1, from, to) reaches and returns with rests between them."""
    t, pos = 0.0, (1.95, -0.30, 0.60)
    while True:
        t += rng.uniform(0.6, 1.0)  # rest at the start
        goal = tuple(g + rng.gauss(0.0, 0.004) for g in GOAL)
        dur = rng.uniform(1.0, 1.5)
        yield t, t + dur, pos, goal
        t += dur + rng.uniform(0.7, 1.0)  # reach, then rest at the goal
        nxt = (rng.uniform(1.85, 2.0), rng.uniform(-0.55, -0.05), rng.uniform(0.6, 1.15))
        dur = rng.uniform(0.9, 1.2)
        yield t, t + dur, goal, nxt
        t += dur
        pos = nxt


class Hand:
    """Samples one person's hand path at increasing times."""

    def __init__(self, rng):
        self.moves = hand_path(rng)
        self.move = next(self.moves)
        self.rest = self.move[2]

    def at(self, t):
        while t > self.move[1]:
            self.rest = self.move[3]
            self.move = next(self.moves)
        t0, t1, a, b = self.move
        if t < t0:
            return self.rest
        s = min_jerk((t - t0) / (t1 - t0))
        return tuple(pa + (pb - pa) * s for pa, pb in zip(a, b))


def generate_bag(out, megabytes, layout):
    """`layout` is one of LAYOUTS: how many people, and whether each transform is its own message."""
    people, grouped = LAYOUTS[layout]
    ts = bench_ingest.typestore()
    T = ts.types
    rng = random.Random(20151028)
    hands = [Hand(random.Random(user)) for user in range(people)]
    writer = BagWriter(out)
    writer.open()
    conn = writer.add_connection("/tf", bench_ingest.TF, typestore=ts, callerid="/openni_tracker")
    rotation = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=1.0, w=0.0)
    written, frame = 0, 0
    while written < megabytes * 1_000_000:
        t = frame / RATE_HZ
        frame_ns = T0_NS + frame * 33_333_333
        transforms = []
        for user in range(people):
            # People stand side by side, 0.8 m apart.
            shift = 0.8 * (user - people // 2)
            hand = hands[user].at(t)
            for k, joint in enumerate(JOINTS):
                # openni_tracker sends joint after joint; a grouped tracker stamps a whole frame at once.
                ns = frame_ns if grouped else frame_ns + (user * len(JOINTS) + k) * 40_000
                p = hand if joint == "right_hand" else BODY.get(joint, ELBOW)
                translation = T["geometry_msgs/msg/Vector3"](
                    x=p[0] + rng.gauss(0.0, 0.002), y=p[1] + shift + rng.gauss(0.0, 0.002), z=p[2] + rng.gauss(0.0, 0.002)
                )
                header = T["std_msgs/msg/Header"](
                    seq=frame, stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=PARENT
                )
                transforms.append(T["geometry_msgs/msg/TransformStamped"](
                    header=header,
                    child_frame_id=f"{joint}_{user + 1}",
                    transform=T["geometry_msgs/msg/Transform"](translation=translation, rotation=rotation),
                ))
                if not grouped:
                    written += write_tf(writer, conn, ts, transforms, ns + 1_000_000)
                    transforms = []
        if grouped:
            written += write_tf(writer, conn, ts, transforms, frame_ns + 1_000_000)
        frame += 1
    writer.close()
    print(json.dumps({"path": str(out), "bytes": Path(out).stat().st_size, "frames": frame}))


def write_tf(writer, conn, ts, transforms, bag_ns):
    """Writes one TFMessage; returns what it costs in the bag (payload plus the record header)."""
    data = ts.serialize_ros1(ts.types[bench_ingest.TF](transforms=transforms), bench_ingest.TF)
    writer.write(conn, bag_ns, data)
    return len(data) + 50


def timed(cmd):
    """(seconds, stdout) of running `cmd`."""
    start = time.perf_counter()
    proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seconds = time.perf_counter() - start
    if proc.returncode != 0:
        sys.exit(f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stderr}")
    return seconds, proc.stdout


# Linux carries a process's peak memory over exec into the program it runs, so a command forked by this
# interpreter (tens of MB) would report at least that much. A fresh interpreter without imports (a few MB)
# forks it instead and writes the command's peak resident memory (kB) into the file argv[1].
SPAWN = """import os, sys
pid = os.fork()
if pid == 0:
    os.execv(sys.argv[2], sys.argv[2:])
_, status, usage = os.wait4(pid, 0)
open(sys.argv[1], "w").write(str(usage.ru_maxrss))
sys.exit(os.waitstatus_to_exitcode(status))
"""


def peak_memory(cmd, work):
    """Peak resident memory (bytes) of running `cmd` (untimed)."""
    report = Path(work) / "peak_kb.txt"
    timed([sys.executable, "-S", "-c", SPAWN, report, *map(str, cmd)])
    return int(report.read_text()) * 1024


def ingest_cdsp(bag, layout, bin_dir, work, runs):
    exe = Path(bin_dir) / "cdsp-ingest"
    demos = Path(work) / "demos.mcap"
    listing, full = [], []
    for _ in range(runs):
        seconds, out = timed([exe, bag, "--list", "--json"])
        listing.append(seconds)
        demos.unlink(missing_ok=True)
        seconds, summary = timed([exe, bag, "-o", demos, "--json"])
        full.append(seconds)
    demos.unlink()
    peak = peak_memory([exe, bag, "-o", demos], work)
    print(json.dumps({
        "layout": layout,
        "bag_bytes": Path(bag).stat().st_size,
        "messages": json.loads(out)["topics"]["/tf"]["messages"],
        "cdsp_list_seconds": sorted(listing),
        "cdsp_ingest_seconds": sorted(full),
        "cdsp_ingest_peak_bytes": peak,
        "demonstrations": len(json.loads(summary)["report"]["demos"]),
    }))


def ingest_python(bag, cdsp_json):
    cdsp = json.loads(Path(cdsp_json).read_text())
    _, py_out = timed([sys.executable, SCRIPTS / "bench_ingest.py", "read", bag])
    py = json.loads(py_out)
    if py["messages"] != cdsp["messages"]:
        sys.exit(f"cdsp saw {cdsp['messages']} /tf messages, rosbags {py['messages']}: not the same work")
    print(json.dumps({**cdsp, "transforms": py["transforms"], "python_rosbags_seconds": py["seconds"]}))


def write_python(path, messages):
    start = time.perf_counter()
    with open(path, "wb") as f:
        writer = Ros2Writer(f)
        position = writer.register_msgdef("geometry_msgs/msg/PointStamped", POINT_STAMPED)
        velocity = writer.register_msgdef("geometry_msgs/msg/Vector3Stamped", VECTOR3_STAMPED)
        sequence = {POSITION: 0, VELOCITY: 0}
        for i in range(messages):
            k = i // 2
            stamp = WRITE_START_NS + k * WRITE_STEP_NS
            phase = 0.001 * k
            header = {"stamp": {"sec": stamp // 10**9, "nanosec": stamp % 10**9}, "frame_id": WRITE_FRAME}
            if i % 2 == 0:
                topic, schema = POSITION, position
                msg = {"header": header, "point": {"x": math.sin(phase), "y": math.cos(phase), "z": 0.5 + 1e-6 * k}}
            else:
                topic, schema = VELOCITY, velocity
                msg = {"header": header, "vector": {"x": math.cos(phase), "y": -math.sin(phase), "z": 1e-6}}
            writer.write_message(topic, schema, msg, log_time=stamp, publish_time=stamp, sequence=sequence[topic])
            sequence[topic] += 1
        writer.finish()
    return time.perf_counter() - start


def messages_of(path):
    """(topic, log time, sequence, CDR bytes) of every message, in file order."""
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            yield channel.topic, message.log_time, message.sequence, message.data


def write_mcap(messages, rust_json, work):
    rust = json.loads(Path(rust_json).read_text())
    py_path = Path(work) / "python.mcap"
    seconds = write_python(py_path, messages)
    # Same messages, same bytes: the comparison is of two writers doing identical work.
    count = 0
    for a, b in zip(messages_of(rust["path"]), messages_of(py_path), strict=True):
        if a != b:
            sys.exit(f"message {count} differs between the two files: {a} vs {b}")
        count += 1
    if count != messages or rust["messages"] != messages:
        sys.exit(f"expected {messages} messages, the files hold {count}")
    print(json.dumps({
        "messages": messages,
        "cdsp_seconds": rust["seconds"],
        "cdsp_bytes": rust["bytes"],
        "python_seconds": seconds,
        "python_bytes": py_path.stat().st_size,
    }))


# The targets of issue 15 (quiet machine): ratios to the Python libraries, and peak memory per bag byte.
TARGET_LIST, TARGET_INGEST, TARGET_WRITE, TARGET_MEMORY = 80, 50, 25, 1.5
LAYOUT_TEXT = {
    "openni": "openni_tracker: 6 people x 15 joints, one transform per message",
    "grouped": "3 people x 15 joints in one TFMessage per frame",
}


def table(ingest_jsons, write_json, machine):
    print(Path(machine).read_text().rstrip())
    for part, ingest_json in zip("ab", ingest_jsons):
        ing = json.loads(Path(ingest_json).read_text())
        mb = ing["bag_bytes"] / 1e6
        n = ing["messages"]
        print()
        print(f"({part}) ROS 1 bag, {LAYOUT_TEXT[ing['layout']]}, 30 Hz: {mb:.1f} MB, {n} /tf messages, "
              f"{ing['transforms']} transforms")
        print(f"{'':<48} {'seconds':>8} {'MB/s':>8} {'msg/s':>10} {'target':>7} {'vs rosbags':>11}")
        py = ing["python_rosbags_seconds"]
        rows = [
            ("cdsp-ingest --list (read all, median)", median(ing["cdsp_list_seconds"]), f">={TARGET_LIST}x"),
            ("cdsp-ingest -o demos.mcap (whole tool, median)", median(ing["cdsp_ingest_seconds"]),
             f">={TARGET_INGEST}x"),
            ("Python rosbags read + deserialise", py, ""),
        ]
        for name, s, target in rows:
            print(f"{name:<48} {s:>8.3f} {mb / s:>8.1f} {n / s:>10.0f} {target:>7} {py / s:>10.1f}x")
        peak = ing["cdsp_ingest_peak_bytes"]
        print(f"cdsp-ingest kept {ing['demonstrations']} demonstrations of the chosen hand; peak memory "
              f"{peak / 1e6:.0f} MB = {peak / ing['bag_bytes']:.2f} of the bag (target <= {TARGET_MEMORY})")
    wr = json.loads(Path(write_json).read_text())
    m = wr["messages"]
    print()
    print(f"(c) MCAP writing: {m} messages (PointStamped + Vector3Stamped, CDR, zstd 1 MiB chunks), same bytes")
    print(f"{'':<48} {'seconds':>8} {'msg/s':>10} {'MB':>8} {'target':>7} {'vs Python':>11}")
    pw = wr["python_seconds"]
    for name, s, b, target in [
        ("cdsp contract::Ros2McapWriter", wr["cdsp_seconds"], wr["cdsp_bytes"], f">={TARGET_WRITE}x"),
        ("Python mcap + mcap-ros2-support", pw, wr["python_bytes"], ""),
    ]:
        print(f"{name:<48} {s:>8.3f} {m / s:>10.0f} {b / 1e6:>8.1f} {target:>7} {pw / s:>10.1f}x")


def median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    g = sub.add_parser("generate-bag", help="write a large openni /tf bag with reaching motions")
    g.add_argument("out", type=Path)
    g.add_argument("--mb", type=float, default=200, help="minimum size in megabytes (default 200)")
    g.add_argument("--layout", choices=sorted(LAYOUTS), default="openni", help="see LAYOUTS (default openni)")
    i = sub.add_parser("ingest-cdsp", help="time cdsp-ingest on a bag")
    i.add_argument("bag", type=Path)
    i.add_argument("--layout", choices=sorted(LAYOUTS), required=True, help="the bag's layout (for the table)")
    i.add_argument("--bin-dir", type=Path, required=True, help="directory holding cdsp-ingest")
    i.add_argument("--work", type=Path, required=True, help="scratch directory for demos.mcap")
    i.add_argument("--runs", type=int, default=3, help="cdsp runs (the median is reported)")
    r = sub.add_parser("ingest-python", help="time Python rosbags on a bag ingest-cdsp timed")
    r.add_argument("bag", type=Path)
    r.add_argument("--cdsp-json", type=Path, required=True, help="what ingest-cdsp printed for this bag")
    w = sub.add_parser("write-mcap", help="time Python mcap writing what the Rust bench wrote")
    w.add_argument("--messages", type=int, required=True)
    w.add_argument("--rust-json", type=Path, required=True, help="the Rust bench's JSON line plus its path")
    w.add_argument("--work", type=Path, required=True)
    t = sub.add_parser("table", help="print the comparison")
    t.add_argument("openni_json", type=Path)
    t.add_argument("grouped_json", type=Path)
    t.add_argument("write_json", type=Path)
    t.add_argument("machine", type=Path)
    a = p.parse_args()
    if a.command == "generate-bag":
        generate_bag(a.out, a.mb, a.layout)
    elif a.command == "ingest-cdsp":
        ingest_cdsp(a.bag, a.layout, a.bin_dir, a.work, a.runs)
    elif a.command == "ingest-python":
        ingest_python(a.bag, a.cdsp_json)
    elif a.command == "write-mcap":
        write_mcap(a.messages, a.rust_json, a.work)
    else:
        table([a.openni_json, a.grouped_json], a.write_json, a.machine)


if __name__ == "__main__":
    sys.exit(main())
