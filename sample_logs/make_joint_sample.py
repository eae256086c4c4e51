"""Writes cdsp's kinesthetic-teaching sample: a simulated Baxter `/robot/joint_states` recording in which a
person moves the right arm five times from varied rest configurations to one goal configuration, as a
ROS 1 bag and as a rosbag2 MCAP bag, plus the ground truth of the motions.

The bags are written by Python `rosbags` (an implementation independent of cdsp). Everything is seeded and
uses no wall-clock time, so rerunning the script reproduces the files byte for byte.

    .venv/bin/python sample_logs/make_joint_sample.py            # writes into sample_logs/
    .venv/bin/python sample_logs/make_joint_sample.py --out DIR  # writes into DIR
    .venv/bin/python sample_logs/make_joint_sample.py --check    # reads the bags in sample_logs/ back and
                                                                 # prints the speeds ingest's smoothing sees

What is simulated (see sample_logs/README.md):
- Baxter's `/robot/joint_states` (`sensor_msgs/JointState`): the 17 joints of head, torso and both arms in
  one message at 100 Hz, in the robot's own (alphabetical) order, with position, velocity and effort; the
  electric grippers in separate 10 Hz messages on the same topic that list only their own two joints;
- five reaches of the right arm (minimum-jerk-like, 1.5-3 s, joints slightly out of step), each followed by
  a return stroke to the next rest configuration; reach 3 stops for a while part of the way;
- `right_w2` is never turned by the teacher; the left arm and the head drift a little;
- encoder noise: Gaussian noise on the angle, then 14-bit quantisation of a turn.
"""

import argparse
import json
import math
import pathlib
import shutil
import tempfile

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

SEED = 20140602
RATE_HZ = 100.0
GRIPPER_RATE_HZ = 10.0
# A fixed ROS time for the start of the recording (2014-06-02T00:00:00Z): no wall clock in the output.
T0_NS = 1_401_667_200 * 1_000_000_000
TOPIC = "/robot/joint_states"
# Baxter publishes its joints in this (alphabetical) order, not in the arm's kinematic order.
JOINTS = [
    "head_nod", "head_pan",
    "left_e0", "left_e1", "left_s0", "left_s1", "left_w0", "left_w1", "left_w2",
    "right_e0", "right_e1", "right_s0", "right_s1", "right_w0", "right_w1", "right_w2",
    "torso_t0",
]  # fmt: skip
# The right arm in kinematic order: what `cdsp-ingest --arm right` chooses.
ARM = ["right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2"]
GRIPPERS = {
    "left": ["l_gripper_l_finger_joint", "l_gripper_r_finger_joint"],
    "right": ["r_gripper_l_finger_joint", "r_gripper_r_finger_joint"],
}
# Fully open electric gripper fingers (prismatic, metres).
GRIPPER_OPEN_M = 0.020833
# The value Baxter reports for its fixed torso joint.
TORSO_T0 = -12.565987
# Baxter's arm joint encoders: 14 bits per turn.
ENCODER_STEP = 2.0 * math.pi / 2**14
ENCODER_NOISE_RAD = 1e-4
VELOCITY_NOISE = 0.004  # rad/s, on the reported (unused by ingest) velocity field
EFFORT_NOISE = 0.05  # N m

# The goal configuration, in ARM order (radians). right_w2 is the wrist the teacher never turns.
W2 = -0.21
GOAL = [0.42, -0.38, 0.28, 1.48, -0.35, 0.62, W2]
# Rest configurations before each reach and after the last one, as offsets from the goal in ARM order.
START_OFFSETS = [
    [-0.55, 0.45, -0.30, -0.60, 0.25, 0.40, 0.0],
    [-0.75, 0.20, 0.25, -0.85, 0.45, 0.10, 0.0],
    [-0.40, 0.60, -0.45, -0.35, -0.20, 0.55, 0.0],
    [-0.85, 0.35, 0.10, -0.75, 0.10, -0.20, 0.0],
    [-0.60, 0.55, -0.15, -0.95, 0.35, 0.25, 0.0],
]
FINAL_OFFSET = [-0.95, 0.70, -0.05, -1.05, 0.05, 0.30, 0.0]
# Reach 3 (index 2) stops this far along and stays still this long before going on.
PAUSED_REACH = 2
PAUSE_FRACTION = 0.42
PAUSE_S = 1.3
# Where the left arm and the head rest (they drift around these).
LEFT_REST = {"left_s0": -0.08, "left_s1": -0.62, "left_e0": -1.18, "left_e1": 1.94, "left_w0": 0.67, "left_w1": 1.03, "left_w2": -0.50}
HEAD_PAN = 0.02
# Thresholds of cdsp-ingest's rest-to-rest segmentation this recording is made for (the defaults).
THRESHOLDS = {"rest_speed": 0.05, "move_speed": 0.2, "min_duration_s": 0.3, "goal_radius": 0.1}


def min_jerk(s):
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def bump(s):
    """Zero with zero slope and curvature at both ends, 1 in the middle: a reach's sideways deviation."""
    return 64.0 * (s * (1.0 - s)) ** 3


def clip01(x):
    return 0.0 if x < 0.0 else 1.0 if x > 1.0 else x


class Stroke:
    """One arm motion from `a` to `b` between `ta` and `tb`: per joint a minimum-jerk profile, each joint
    starting a little late or finishing a little early (people do not move all joints in step), plus a
    small sideways bump. right_w2 never moves."""

    def __init__(self, kind, ta, tb, a, b, rng):
        self.kind, self.ta, self.tb, self.a, self.b = kind, ta, tb, list(a), list(b)
        dur = tb - ta
        lag = rng.uniform(0.0, 0.06 * dur, len(ARM))
        early = rng.uniform(0.0, 0.06 * dur, len(ARM))
        self.starts = [ta + float(x) for x in lag]
        self.ends = [tb - float(x) for x in early]
        self.bumps = [float(x) for x in rng.normal(0.0, 0.04, len(ARM))]
        self.bumps[ARM.index("right_w2")] = 0.0

    def at(self, t):
        s = clip01((t - self.ta) / (self.tb - self.ta))
        out = []
        for j in range(len(ARM)):
            sj = clip01((t - self.starts[j]) / (self.ends[j] - self.starts[j]))
            out.append(self.a[j] + (self.b[j] - self.a[j]) * min_jerk(sj) + self.bumps[j] * bump(s))
        return out


def plan(rng):
    """The right arm's noise-free motion: a list of rests ("rest", ta, tb, q) and Strokes."""
    starts = [[g + o + (float(rng.normal(0.0, 0.03)) if n != "right_w2" else 0.0) for g, o, n in zip(GOAL, off, ARM)] for off in START_OFFSETS]
    final = [g + o for g, o in zip(GOAL, FINAL_OFFSET)]
    phases = []
    t = 0.0
    q = starts[0]

    def rest(duration):
        nonlocal t
        phases.append(("rest", t, t + duration, q))
        t += duration

    def stroke(kind, target, duration):
        nonlocal t, q
        phases.append(Stroke(kind, t, t + duration, q, target, rng))
        t += duration
        q = target

    rest(1.6)
    for k in range(len(starts)):
        # People do not reach one configuration exactly: a few hundredths of a radian per joint.
        end = [g + (float(rng.normal(0.0, 0.012)) if n != "right_w2" else 0.0) for g, n in zip(GOAL, ARM)]
        dur = float(rng.uniform(1.5, 2.2))
        if k == PAUSED_REACH:
            via = [a + PAUSE_FRACTION * (b - a) for a, b in zip(q, end)]
            stroke("reach_before_pause", via, PAUSE_FRACTION * dur + 0.2)
            rest(PAUSE_S)
            stroke("reach", end, (1.0 - PAUSE_FRACTION) * dur + 0.2)
        else:
            stroke("reach", end, dur)
        rest(float(rng.uniform(1.2, 1.9)))
        stroke("return", starts[k + 1] if k + 1 < len(starts) else final, float(rng.uniform(1.7, 2.5)))
        rest(float(rng.uniform(1.2, 1.9)) if k + 1 < len(starts) else 2.0)
    return phases


def arm_at(phases, t):
    for p in phases:
        if isinstance(p, Stroke):
            if t <= p.tb:
                return p.at(t)
        elif t <= p[2]:
            return list(p[3])
    return list(phases[-1][3])


def encoder(angle, noise):
    """An absolute encoder of 14 bits per turn reading `angle` with Gaussian noise `noise` (radians)."""
    return round((angle + noise) / ENCODER_STEP) * ENCODER_STEP


def simulate():
    rng = np.random.default_rng(SEED)
    phases = plan(rng)
    t_end = phases[-1][2]
    n = int(t_end * RATE_HZ) + 1
    # Stamps: the robot's 100 Hz loop with a little jitter (kept strictly increasing).
    times = [i / RATE_HZ for i in range(n)]
    jitter = rng.normal(0.0, 0.0002, n)
    for i in range(1, n):
        times[i] = max(times[i] + float(jitter[i]), times[i - 1] + 0.005)
    # Slow drift of the joints nobody touches: amplitude, period, phase per joint.
    drifting = list(LEFT_REST) + ["head_pan"]
    drift = {j: (float(rng.uniform(0.004, 0.02)), float(rng.uniform(8.0, 25.0)), float(rng.uniform(0.0, 2 * math.pi))) for j in drifting}
    drift["head_pan"] = (0.05, 30.0, 0.4)
    # The teacher holds the arm: a slow sway of a couple of milliradians on the right arm (not right_w2).
    sway = {j: (0.002, float(rng.uniform(4.0, 7.0)), float(rng.uniform(0.0, 2 * math.pi))) for j in ARM if j != "right_w2"}
    # Gravity-like holding torques, N m, for the effort field.
    effort0 = {j: float(rng.uniform(-8.0, 8.0)) if j.startswith(("left_s", "left_e", "right_s", "right_e")) else float(rng.uniform(-1.0, 1.0)) for j in JOINTS}
    effort0["head_nod"] = effort0["torso_t0"] = 0.0
    noise = rng.normal(0.0, ENCODER_NOISE_RAD, (n, len(JOINTS)))
    vnoise = rng.normal(0.0, VELOCITY_NOISE, (n, len(JOINTS)))
    enoise = rng.normal(0.0, EFFORT_NOISE, (n, len(JOINTS)))
    delays = rng.uniform(0.0004, 0.0016, n)

    def truth_at(t):
        q = dict(zip(ARM, arm_at(phases, t)))
        for j, (amp, period, phase) in sway.items():
            q[j] += amp * math.sin(2 * math.pi * t / period + phase)
        for j, (amp, period, phase) in drift.items():
            q[j] = (LEFT_REST.get(j, HEAD_PAN)) + amp * math.sin(2 * math.pi * t / period + phase)
        return q

    messages = []  # (bag_ns, stamp_ns, names, positions, velocities, efforts)
    for i, t in enumerate(times):
        q = truth_at(t)
        dq = {j: (truth_at(t + 0.0005)[j] - truth_at(t - 0.0005)[j]) / 0.001 for j in q}
        pos, vel, eff = [], [], []
        for c, j in enumerate(JOINTS):
            if j == "head_nod":
                pos.append(0.0)
                vel.append(0.0)
            elif j == "torso_t0":
                pos.append(TORSO_T0)
                vel.append(0.0)
            else:
                pos.append(encoder(q[j], float(noise[i, c])))
                vel.append(round(dq[j] + float(vnoise[i, c]), 3))
            eff.append(round(effort0[j] + float(enoise[i, c]), 2) if effort0[j] else 0.0)
        stamp = stamp_ns(t)
        messages.append((stamp + int(delays[i] * 1e9), stamp, JOINTS, pos, vel, eff))
    # The grippers' own messages: 10 Hz each, only their two finger joints, fully open.
    for k in range(int(t_end * GRIPPER_RATE_HZ) + 1):
        for side, offset in [("left", 0.0031), ("right", 0.0057)]:
            stamp = stamp_ns(k / GRIPPER_RATE_HZ + offset)
            messages.append((stamp + 800_000, stamp, GRIPPERS[side], [GRIPPER_OPEN_M, -GRIPPER_OPEN_M], [0.0, 0.0], [0.0, 0.0]))
    messages.sort(key=lambda m: (m[0], m[1]))
    return phases, messages


def stamp_ns(t):
    return T0_NS + int(round(t * 1e9))


def joint_state(ts, seq, msg, ros1):
    T = ts.types
    _, stamp, names, pos, vel, eff = msg
    header_kw = dict(stamp=T["builtin_interfaces/msg/Time"](sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id="")
    if ros1:
        header_kw["seq"] = seq
    return T["sensor_msgs/msg/JointState"](
        header=T["std_msgs/msg/Header"](**header_kw),
        name=list(names),
        position=np.array(pos, dtype=np.float64),
        velocity=np.array(vel, dtype=np.float64),
        effort=np.array(eff, dtype=np.float64),
    )


def write_ros1(path, messages):
    ts = get_typestore(Stores.ROS1_NOETIC)
    typ = "sensor_msgs/msg/JointState"
    w = Writer1(path)
    w.set_compression(Writer1.CompressionFormat.BZ2)
    w.open()
    conn = w.add_connection(TOPIC, typ, typestore=ts, callerid="/robot/realtime_loop")
    for seq, m in enumerate(messages):
        w.write(conn, m[0], ts.serialize_ros1(joint_state(ts, seq, m, True), typ))
    w.close()


def write_ros2(path, messages):
    ts = get_typestore(Stores.ROS2_HUMBLE)
    typ = "sensor_msgs/msg/JointState"
    w = Writer2(path, version=9, storage_plugin=StoragePlugin.MCAP)
    # zstd-compressed MCAP chunks (as rosbag2's zstd storage presets write them): a seventh of the size;
    # metadata.yaml then names no bag-level compression.
    w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with w:
        conn = w.add_connection(TOPIC, typ, typestore=ts)
        for seq, m in enumerate(messages):
            w.write(conn, m[0], ts.serialize_cdr(joint_state(ts, seq, m, False), typ))


def rounded(q):
    return [round(float(v), 9) for v in q]


def truth(phases, messages):
    strokes = [p for p in phases if isinstance(p, Stroke)]
    reaches, returns = [], []
    for k, s in enumerate(strokes):
        if s.kind == "return":
            returns.append({"start_stamp_ns": stamp_ns(s.ta), "end_stamp_ns": stamp_ns(s.tb), "duration_s": round(s.tb - s.ta, 9), "start": rounded(s.a), "end": rounded(s.b)})
        elif s.kind == "reach":
            before = strokes[k - 1] if strokes[k - 1].kind == "reach_before_pause" else None
            first = before or s
            reach = {
                "start_stamp_ns": stamp_ns(first.ta),
                "end_stamp_ns": stamp_ns(s.tb),
                "duration_s": round(s.tb - first.ta, 9),
                "start": rounded(first.a),
                "end": rounded(s.b),
            }
            if before:
                reach["pause"] = {
                    "start_stamp_ns": stamp_ns(before.tb),
                    "end_stamp_ns": stamp_ns(s.ta),
                    "at": rounded(s.a),
                    "distance_to_goal_rad": round(math.dist(s.a, GOAL), 6),
                    "note": "the arm stands still here: rest-to-rest segmentation cuts the reach at the pause, drops the part before it (it ends away from the goal) and keeps the part after it as the demonstration",
                }
                reach["kept_start_stamp_ns"] = stamp_ns(s.ta)
                reach["kept_start"] = rounded(s.a)
            reaches.append(reach)
    arm_msgs = [m for m in messages if len(m[2]) == len(JOINTS)]
    return {
        "description": "Ground truth of sample_logs/baxter_teach.bag and baxter_teach_ros2/ (written by make_joint_sample.py)",
        "topic": TOPIC,
        "type": "sensor_msgs/JointState",
        "joint_names": JOINTS,
        "gripper_joint_names": GRIPPERS["left"] + GRIPPERS["right"],
        "arm": "right",
        "joints": ARM,
        "units": "rad",
        "goal": GOAL,
        "still_joint": {"name": "right_w2", "value": W2, "note": "the teacher never turns it: constant up to encoder noise in every demonstration"},
        "reaches": reaches,
        "returns": returns,
        "expected": {
            "demos": len(reaches),
            "dropped_away_from_goal": len(returns) + 1,
            "thresholds": THRESHOLDS,
            "smoothing": "savitzky_golay 9,3",
        },
        "rate_hz": RATE_HZ,
        "gripper_rate_hz": GRIPPER_RATE_HZ,
        "encoder_step_rad": ENCODER_STEP,
        "encoder_noise_rad": ENCODER_NOISE_RAD,
        "seed": SEED,
        "messages": len(messages),
        "joint_state_messages": len(arm_msgs),
        "gripper_messages": len(messages) - len(arm_msgs),
        "first_stamp_ns": min(m[1] for m in messages),
        "last_stamp_ns": max(m[1] for m in messages),
    }


FILES = ["baxter_teach.bag", "baxter_teach_ros2", "baxter_teach.truth.json"]


def write(out):
    phases, messages = simulate()
    out.mkdir(parents=True, exist_ok=True)
    # rosbags refuses to overwrite, and a failed run must not leave half-written files: build in a
    # temporary directory beside the output, then move into place.
    with tempfile.TemporaryDirectory(dir=out) as tmp:
        tmp = pathlib.Path(tmp)
        write_ros1(tmp / FILES[0], messages)
        write_ros2(tmp / FILES[1], messages)
        (tmp / FILES[2]).write_text(json.dumps(truth(phases, messages), indent=2) + "\n")
        for name in FILES:
            target = out / name
            if target.is_dir():
                shutil.rmtree(target)
            elif target.exists():
                target.unlink()
            (tmp / name).rename(target)
    print(f"wrote {len(messages)} {TOPIC} messages into {out}")


def read_back(path):
    """The arm's samples of a bag as rosbags reads it: (stamps_ns, positions in ARM order)."""
    from rosbags.highlevel import AnyReader

    stamps, rows = [], []
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for conn, _, raw in reader.messages(connections=[c for c in reader.connections if c.topic == TOPIC]):
            msg = reader.deserialize(raw, conn.msgtype)
            index = {n: i for i, n in enumerate(msg.name)}
            if not all(j in index for j in ARM):
                continue
            stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
            rows.append([float(msg.position[index[j]]) for j in ARM])
    return np.array(stamps, dtype=np.int64), np.array(rows)


def savgol(times, x, window=9, order=3):
    """ingest::pipeline::savgol: per sample, the least-squares polynomial over the window around it (shifted
    inwards at the ends), evaluated at the sample's own time."""
    n, half = len(times), window // 2
    out = np.empty_like(x)
    for i in range(n):
        a = min(max(i - half, 0), n - window)
        tt = times[a : a + window] - times[i]
        scale = 0.5 * (tt[-1] - tt[0])
        vander = np.vander(tt / scale, order + 1, increasing=True)
        coeffs, *_ = np.linalg.lstsq(vander, x[a : a + window], rcond=None)
        out[i] = coeffs[0]
    return out


def central(times, x):
    """ingest::pipeline::derivative at interior samples (the ends repeat their neighbour)."""
    v = np.zeros_like(x)
    h1 = (times[1:-1] - times[:-2])[:, None]
    h2 = (times[2:] - times[1:-1])[:, None]
    v[1:-1] = -h2 / (h1 * (h1 + h2)) * x[:-2] + (h2 - h1) / (h1 * h2) * x[1:-1] + h1 / (h2 * (h1 + h2)) * x[2:]
    v[0], v[-1] = v[1], v[-2]
    return v


def check(out):
    """Reads both bags back with rosbags, checks they hold the same arm samples, and prints what ingest's
    smoothing and rest-to-rest segmentation (default thresholds) should see."""
    truth_doc = json.loads((out / FILES[2]).read_text())
    s1, q1 = read_back(out / FILES[0])
    s2, q2 = read_back(out / FILES[1])
    assert np.array_equal(s1, s2) and np.array_equal(q1, q2), "the ROS 1 and rosbag2 bags differ"
    assert len(s1) == truth_doc["joint_state_messages"], (len(s1), truth_doc["joint_state_messages"])
    times = (s1 - s1[0]) / 1e9
    speed = np.linalg.norm(central(times, savgol(times, q1)), axis=1)
    th = THRESHOLDS
    moving = speed >= th["rest_speed"]
    motions, i = [], 0
    while i < len(speed):
        if not moving[i]:
            i += 1
            continue
        a = i
        while i < len(speed) and moving[i]:
            i += 1
        if speed[a:i].max() >= th["move_speed"]:
            motions.append((max(a - 1, 0), min(i, len(speed) - 1)))
    stroke_ns = [(r["start_stamp_ns"], r["end_stamp_ns"]) for r in truth_doc["reaches"] + truth_doc["returns"]]
    # Rest: 0.2 s or more away from every stroke and from the recording's ends (where the smoothing's window
    # is shifted inwards and the speed is noisier; a motion touching an end is dropped anyway).
    resting = np.array([all(not (a - 200_000_000 <= s <= b + 200_000_000) for a, b in stroke_ns) for s in s1])
    resting &= (times >= 0.2) & (times <= times[-1] - 0.2)
    if "pause" in (p := truth_doc["reaches"][PAUSED_REACH]):
        resting &= ~((s1 > p["start_stamp_ns"] - 200_000_000) & (s1 < p["pause"]["start_stamp_ns"] + 200_000_000))
    print(f"{len(s1)} arm samples, both bags identical; rest speed (0.2 s away from motion and the ends): median {np.median(speed[resting]):.4f}, p99 {np.quantile(speed[resting], 0.99):.4f}, max {speed[resting].max():.4f} rad/s")
    goal = np.array(truth_doc["goal"])
    for a, b in motions:
        t_a, t_b = (s1[a] - T0_NS) / 1e9, (s1[b] - T0_NS) / 1e9
        d = np.linalg.norm(savgol(times, q1)[b] - goal)
        kind = "at goal" if d <= th["goal_radius"] else "away"
        print(f"motion {t_a:7.2f}-{t_b:6.2f} s  peak {speed[a:b + 1].max():.3f} rad/s  end {d:.3f} rad from the goal ({kind})")
    per_joint = np.abs(central(times, savgol(times, q1))).max(axis=0)
    print("peak joint speeds (rad/s):", ", ".join(f"{j} {v:.2f}" for j, v in zip(ARM, per_joint)))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path(__file__).resolve().parent)
    parser.add_argument("--check", action="store_true", help="read the bags in --out back instead of writing them")
    args = parser.parse_args()
    if args.check:
        check(args.out)
    else:
        write(args.out)


if __name__ == "__main__":
    main()
