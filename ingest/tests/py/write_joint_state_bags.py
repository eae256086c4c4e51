"""Writes small `sensor_msgs/JointState` recordings for ingest's joint-space tests with Python `rosbags` (an
implementation independent of cdsp), each as a ROS 1 bag and as rosbag2 bags in MCAP and sqlite3 storage,
together with what cdsp must make of them.

Usage: write_joint_state_bags.py VARIANT OUT_DIR     (VARIANT `all` writes every variant)

OUT_DIR receives, per variant,
  VARIANT.bag  VARIANT_mcap/  VARIANT_sqlite3/     the same messages in the three formats
  VARIANT.json                                     what ingest must find (see below)

Variants (a generic arm `j1`..`j6` on /joint_states unless said otherwise; 100 Hz, 3 reaches from rest to
one goal configuration, each followed by a return stroke to the next start; encoder-like noise):
  six_joint         the plain case: positions only (empty velocity and effort), joints always in order
  baxter            Baxter's /robot/joint_states: 17 joints in Baxter's order with velocity and effort, the
                    grippers in their own 10 Hz messages on the same topic; the right arm moves (`--arm
                    right`); ROS 1 chunks bz2-compressed, MCAP chunks zstd-compressed
  shuffled          the samples of six_joint, but every message lists the joints in its own order
  missing           single messages now and then lack one or two chosen joints, and a few carry an extra
                    joint `gripper` (no sample, not a gap: the holes are 10 ms, far below --max-gap)
  nan               single messages now and then carry NaN for a chosen joint's position, and others NaN
                    only in velocity (which ingest must not look at)
  duplicate_stamps  some messages are recorded twice, identical (as merged bags have them): dropped, counted
  conflicting_stamps  one message repeats its predecessor's stamp with different positions: an error
  backwards_stamps  one message's header stamp is 30 ms before its predecessor's: an error
  not_joint_state   /joint_states carries std_msgs/Float64MultiArray; the JointState is on /arm/joint_states
  no_motion         none of j1..j6 moves (only noise); a seventh joint `gripper` opens and closes
  spread            the three reaches end in configurations 0.5 rad or more apart
  wrap              j6 is a continuous joint reported in (-pi, pi]: every reach takes it across +-pi, so
                    ingest must unwrap it (continuous from the first sample, as numpy.unwrap)
  still_joint       j4 never moves (constant up to noise) in any demonstration: not an error

VARIANT.json holds
  "variant", "description", "files" ({"ros1", "mcap", "sqlite3"}: names in OUT_DIR),
  "topics" ({topic: {"type" (ROS 1 spelling; rosbag2 has `/msg/` in it), "messages"}}),
  "topic", "joint_names" (the topic's joints in first-seen order, as --list shows them),
  "joints" (the chosen joints, in order), "args" (the cdsp-ingest options choosing them),
  "units", "samples" ({"messages": JointState messages on the topic, "complete": with every chosen joint
  finite, "lacking": without some chosen joint, "nan": with a NaN position of one, "duplicates": identical
  repeats}) and "lacking_stamps_ns", "nan_stamps_ns": the stamps of the incomplete ones,
  "windows_s" (each reach as [start, end] in seconds since the topic's first stamp, with 0.2 s of rest
  on either side),
  "expect": either {"demos", "goal", "reaches" ([{"start_stamp_ns", "end_stamp_ns", "start", "end"}], the
  noise-free configurations in "joints" order), "still_joints", and for `wrap` "unwrapped"} or
  {"error": KIND, "needles": [strings the message must contain], ...details}.
"""

import json
import math
import random
import sys
from pathlib import Path

import numpy as np
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_typestore

TS1 = get_typestore(Stores.ROS1_NOETIC)
TS2 = get_typestore(Stores.ROS2_HUMBLE)
BASE_NS = 1_700_000_000 * 10**9
RATE_HZ = 100.0
ENCODER_STEP = 2.0 * math.pi / 2**14
ENCODER_NOISE = 1e-4
REACHES = 3

SIX = ["j1", "j2", "j3", "j4", "j5", "j6"]
SIX_GOAL = [0.30, -0.80, 1.20, -0.40, 0.90, 0.10]
SIX_STARTS = [
    [-0.45, 0.40, -0.50, 0.30, -0.35, 0.40],
    [0.40, 0.55, -0.30, -0.45, -0.50, -0.20],
    [-0.20, -0.50, 0.45, 0.40, 0.30, -0.45],
]
SIX_FINAL = [-0.50, 0.60, -0.60, 0.10, -0.20, 0.20]

BAXTER = [
    "head_nod", "head_pan",
    "left_e0", "left_e1", "left_s0", "left_s1", "left_w0", "left_w1", "left_w2",
    "right_e0", "right_e1", "right_s0", "right_s1", "right_w0", "right_w1", "right_w2",
    "torso_t0",
]  # fmt: skip
RIGHT = ["right_s0", "right_s1", "right_e0", "right_e1", "right_w0", "right_w1", "right_w2"]
RIGHT_GOAL = [0.42, -0.38, 0.28, 1.48, -0.35, 0.62, -0.21]
RIGHT_STARTS = [
    [-0.55, 0.45, -0.30, -0.60, 0.25, 0.40, 0.20],
    [-0.75, 0.20, 0.25, -0.85, 0.45, 0.10, -0.30],
    [-0.40, 0.60, -0.45, -0.35, -0.20, 0.55, 0.10],
]
RIGHT_FINAL = [-0.90, 0.60, -0.10, -1.00, 0.10, 0.30, 0.0]
GRIPPERS = [["l_gripper_l_finger_joint", "l_gripper_r_finger_joint"], ["r_gripper_l_finger_joint", "r_gripper_r_finger_joint"]]


def min_jerk(s):
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def encoder(angle, rng):
    return round((angle + rng.gauss(0.0, ENCODER_NOISE)) / ENCODER_STEP) * ENCODER_STEP


def secs(ns):
    """A stamp as ingest's errors print it."""
    return f"{ns // 10**9}.{ns % 10**9:09d}"


def wrapped(angle):
    """The angle in (-pi, pi], as a driver reports a continuous joint."""
    a = math.fmod(angle + math.pi, 2 * math.pi)
    if a <= 0.0:
        a += 2 * math.pi
    return a - math.pi


class Plan:
    """Rest, then per reach: reach, rest, return stroke to the next start, rest. Times in s from 0."""

    def __init__(self, rng, goal, starts, final, ends=None):
        self.phases = []  # (kind, ta, tb, qa, qb)
        t, q = 0.0, list(starts[0])
        self.phases.append(("rest", t, t + 1.0, q, q))
        t += 1.0
        for k in range(len(starts)):
            end = list(ends[k]) if ends else list(goal)
            for kind, target, dur in [("reach", end, rng.uniform(1.2, 1.6)), ("return", starts[k + 1] if k + 1 < len(starts) else final, rng.uniform(1.2, 1.6))]:
                self.phases.append((kind, t, t + dur, q, list(target)))
                t += dur
                q = list(target)
                self.phases.append(("rest", t, t + 1.0, q, q))
                t += 1.0
        self.duration = t

    def at(self, t):
        for kind, ta, tb, qa, qb in self.phases:
            if t <= tb:
                s = min_jerk((t - ta) / (tb - ta))
                return [a + (b - a) * s for a, b in zip(qa, qb)]
        return list(self.phases[-1][4])

    def reaches(self):
        return [p for p in self.phases if p[0] == "reach"]


def message(topic, bag_ns, stamp_ns, names, position, velocity=(), effort=(), kind="joint_state"):
    return {"topic": topic, "kind": kind, "bag_ns": bag_ns, "stamp_ns": stamp_ns, "names": list(names), "position": list(position), "velocity": list(velocity), "effort": list(effort)}


def arm_messages(rng, plan, topic, joints, to_reported=None):
    """One message per 10 ms, stamps with 0.2 ms jitter, bag time 1 ms later; positions through an encoder."""
    n = int(plan.duration * RATE_HZ) + 1
    out, last = [], -1
    for i in range(n):
        t = i / RATE_HZ
        stamp = BASE_NS + int(round(t * 1e9)) + int(rng.gauss(0.0, 200_000))
        stamp = max(stamp, last + 1_000_000)
        last = stamp
        q = plan.at(t)
        pos = [encoder(v, rng) for v in q]
        if to_reported:
            pos = to_reported(pos)
        out.append(message(topic, stamp + 1_000_000, stamp, joints, pos))
    return out


def rows_of(plan):
    return [{"start_stamp_ns": BASE_NS + int(round(ta * 1e9)), "end_stamp_ns": BASE_NS + int(round(tb * 1e9)), "start": [round(v, 9) for v in qa], "end": [round(v, 9) for v in qb]} for _, ta, tb, qa, qb in plan.reaches()]


def windows_of(plan, first_ns):
    return [[round(ta - 0.2 - (first_ns - BASE_NS) / 1e9, 6), round(tb + 0.2 - (first_ns - BASE_NS) / 1e9, 6)] for _, ta, tb, _, _ in plan.reaches()]


class Variant:
    def __init__(self, name, description, topic, joints, args, messages, plan, expect, units="rad", compressed=False):
        self.name, self.description, self.topic, self.joints, self.args = name, description, topic, joints, args
        self.messages, self.plan, self.expect, self.units, self.compressed = messages, plan, expect, units, compressed


def six_joint_base(seed=1):
    rng = random.Random(seed)
    plan = Plan(rng, SIX_GOAL, [[g + o for g, o in zip(SIX_GOAL, s)] for s in SIX_STARTS], [g + o for g, o in zip(SIX_GOAL, SIX_FINAL)])
    return rng, plan, arm_messages(rng, plan, "/joint_states", SIX)


def ok(plan, joints, still=(), **extra):
    return {"demos": REACHES, "goal": [round(v, 9) for v in plan.reaches()[0][4]], "reaches": rows_of(plan), "still_joints": list(still), **extra}


SIX_ARGS = ["--joint-state", "/joint_states", "--joints", ",".join(SIX)]


def v_six_joint():
    _, plan, msgs = six_joint_base()
    return Variant("six_joint", "generic 6-joint arm on /joint_states, positions only, joints in order", "/joint_states", SIX, SIX_ARGS, msgs, plan, ok(plan, SIX))


def v_baxter():
    rng = random.Random(2)
    plan = Plan(rng, RIGHT_GOAL, [[g + o for g, o in zip(RIGHT_GOAL, s)] for s in RIGHT_STARTS], [g + o for g, o in zip(RIGHT_GOAL, RIGHT_FINAL)])
    n = int(plan.duration * RATE_HZ) + 1
    left = {"left_s0": -0.08, "left_s1": -0.62, "left_e0": -1.18, "left_e1": 1.94, "left_w0": 0.67, "left_w1": 1.03, "left_w2": -0.50, "head_pan": 0.02}
    msgs, last = [], -1
    for i in range(n):
        t = i / RATE_HZ
        stamp = max(BASE_NS + int(round(t * 1e9)) + int(rng.gauss(0.0, 200_000)), last + 1_000_000)
        last = stamp
        q = dict(zip(RIGHT, plan.at(t)))
        for k, (j, v) in enumerate(left.items()):
            q[j] = v + 0.01 * math.sin(2 * math.pi * t / (9.0 + 2.0 * k) + k)
        pos = [0.0 if j == "head_nod" else -12.565987 if j == "torso_t0" else encoder(q[j], rng) for j in BAXTER]
        vel = [round(rng.gauss(0.0, 0.004), 3) for _ in BAXTER]
        eff = [round(rng.gauss(0.0, 0.05), 2) for _ in BAXTER]
        msgs.append(message("/robot/joint_states", stamp + 1_000_000, stamp, BAXTER, pos, vel, eff))
    for k in range(int(plan.duration * 10) + 1):
        for g, offset in zip(GRIPPERS, [3_100_000, 5_700_000]):
            stamp = BASE_NS + k * 100_000_000 + offset
            msgs.append(message("/robot/joint_states", stamp + 800_000, stamp, g, [0.020833, -0.020833], [0.0, 0.0], [0.0, 0.0]))
    msgs.sort(key=lambda m: m["bag_ns"])
    return Variant(
        "baxter",
        "Baxter /robot/joint_states: 17 joints in Baxter's order with velocity and effort, 10 Hz gripper messages listing only the finger joints, the right arm reaching",
        "/robot/joint_states", RIGHT, ["--joint-state", "/robot/joint_states", "--arm", "right"], msgs, plan, ok(plan, RIGHT), compressed=True,
    )


def v_shuffled():
    _, plan, msgs = six_joint_base()
    rng = random.Random(11)
    for m in msgs:
        order = list(range(len(SIX)))
        rng.shuffle(order)
        m["names"] = [m["names"][i] for i in order]
        m["position"] = [m["position"][i] for i in order]
        # Velocities too, so a reader that pairs names with the wrong array gets caught.
        m["velocity"] = [0.001 * (int(n[1:])) for n in m["names"]]
    return Variant("shuffled", "the samples of six_joint, each message listing the joints in its own order", "/joint_states", SIX, SIX_ARGS, msgs, plan, ok(plan, SIX, same_demos_as="six_joint"))


def v_missing():
    _, plan, msgs = six_joint_base()
    rng = random.Random(12)
    for i in range(5, len(msgs) - 5, 13):
        i += rng.randrange(0, 4)
        m = msgs[i]
        drop = set(rng.sample(SIX, rng.choice([1, 2])))
        keep = [k for k, n in enumerate(m["names"]) if n not in drop]
        m["names"] = [m["names"][k] for k in keep]
        m["position"] = [m["position"][k] for k in keep]
    for i in range(9, len(msgs), 97):
        msgs[i]["names"].append("gripper")
        msgs[i]["position"].append(0.01)
    return Variant("missing", "six_joint with single messages lacking one or two chosen joints (no sample), and some carrying an extra joint `gripper`", "/joint_states", SIX, SIX_ARGS, msgs, plan, ok(plan, SIX))


def v_nan():
    _, plan, msgs = six_joint_base()
    rng = random.Random(13)
    for i in range(7, len(msgs) - 5, 17):
        i += rng.randrange(0, 5)
        k = rng.randrange(len(SIX))
        msgs[i]["position"][k] = float("nan")
    for i in range(3, len(msgs), 23):
        if not any(math.isnan(p) for p in msgs[i]["position"]):
            msgs[i]["velocity"] = [float("nan")] * len(SIX)
    return Variant("nan", "six_joint with NaN positions of a chosen joint in single messages (no sample), and NaN velocities in others (ignored)", "/joint_states", SIX, SIX_ARGS, msgs, plan, ok(plan, SIX))


def v_duplicate_stamps():
    _, plan, msgs = six_joint_base()
    out, dups = [], 0
    for i, m in enumerate(msgs):
        out.append(m)
        if i % 50 == 25:
            out.append(dict(m, bag_ns=m["bag_ns"] + 100_000))
            dups += 1
    v = Variant("duplicate_stamps", "six_joint with every 50th message recorded twice, identical (dropped and counted)", "/joint_states", SIX, SIX_ARGS, out, plan, ok(plan, SIX, duplicates=dups))
    v.duplicates = dups
    return v


def v_conflicting_stamps():
    _, plan, msgs = six_joint_base()
    i = 300
    msgs[i]["stamp_ns"] = msgs[i - 1]["stamp_ns"]
    msgs[i]["position"] = [p + 0.01 for p in msgs[i - 1]["position"]]
    expect = {"error": "conflicting_duplicate", "index": i, "stamp_ns": msgs[i]["stamp_ns"], "needles": ["duplicate stamps", secs(msgs[i]["stamp_ns"])]}
    return Variant("conflicting_stamps", "six_joint where message 300 repeats message 299's stamp with different positions", "/joint_states", SIX, SIX_ARGS, msgs, plan, expect)


def v_backwards_stamps():
    _, plan, msgs = six_joint_base()
    i = 420
    msgs[i]["stamp_ns"] = msgs[i - 1]["stamp_ns"] - 30_000_000
    expect = {"error": "backwards_stamp", "index": i, "stamp_ns": msgs[i]["stamp_ns"], "previous_ns": msgs[i - 1]["stamp_ns"], "needles": ["go backwards", secs(msgs[i]["stamp_ns"]), secs(msgs[i - 1]["stamp_ns"])]}
    return Variant("backwards_stamps", "six_joint where message 420's header stamp is 30 ms before message 419's (bag time still increasing)", "/joint_states", SIX, SIX_ARGS, msgs, plan, expect)


def v_not_joint_state():
    _, plan, msgs = six_joint_base()
    out = []
    for m in msgs:
        out.append(dict(m, topic="/arm/joint_states"))
        out.append(message("/joint_states", m["bag_ns"] + 50_000, m["stamp_ns"], [], m["position"], kind="float64_multi_array"))
    expect = {"error": "not_joint_state", "type": "std_msgs/Float64MultiArray", "joint_state_topics": ["/arm/joint_states"], "needles": ["/joint_states", "Float64MultiArray"]}
    return Variant("not_joint_state", "/joint_states is std_msgs/Float64MultiArray (the positions as data); the JointState messages are on /arm/joint_states", "/joint_states", SIX, SIX_ARGS, out, plan, expect)


def v_no_motion():
    rng = random.Random(5)
    still = [g + o for g, o in zip(SIX_GOAL, SIX_STARTS[0])]
    plan = Plan(rng, still, [still] * REACHES, still)
    msgs = arm_messages(rng, plan, "/joint_states", SIX)
    for i, m in enumerate(msgs):
        t = i / RATE_HZ
        # The gripper opens and closes every 3 s (0-0.04 m); it is not chosen.
        m["names"].append("gripper")
        m["position"].append(0.02 - 0.02 * math.cos(2 * math.pi * t / 3.0))
    expect = {"error": "no_motion", "needles": []}
    return Variant("no_motion", "j1..j6 stand still (encoder noise only) for the whole recording; an unchosen joint `gripper` opens and closes", "/joint_states", SIX, SIX_ARGS, msgs, plan, expect)


def v_spread():
    rng = random.Random(6)
    ends = [SIX_GOAL, [g + o for g, o in zip(SIX_GOAL, [0.4, 0.3, -0.3, 0.0, 0.2, 0.0])], [g + o for g, o in zip(SIX_GOAL, [-0.3, 0.0, 0.3, 0.4, 0.0, -0.3])]]
    plan = Plan(rng, SIX_GOAL, [[g + o for g, o in zip(SIX_GOAL, s)] for s in SIX_STARTS], [g + o for g, o in zip(SIX_GOAL, SIX_FINAL)], ends=ends)
    msgs = arm_messages(rng, plan, "/joint_states", SIX)
    d = min(math.dist(a, b) for i, a in enumerate(ends) for b in ends[i + 1 :])
    expect = {
        "error": "spread",
        "ends": [[round(v, 9) for v in e] for e in ends],
        "min_pairwise_distance_rad": round(d, 6),
        "reaches": rows_of(plan),
        "needles": [],
        "note": "with the default --goal-radius 0.1 no two reaches end together; kept all (--keep-all or windows_s), the demonstrations end in different configurations",
    }
    return Variant("spread", "three reaches that end in configurations 0.5 rad or more apart", "/joint_states", SIX, SIX_ARGS, msgs, plan, expect)


def v_wrap():
    rng = random.Random(7)
    # j6 around pi: starts at 2.5-2.8 rad, the goal at 3.6 rad (reported as 3.6 - 2 pi = -2.68).
    goal = SIX_GOAL[:5] + [3.6]
    starts = [[g + o for g, o in zip(goal[:5], s[:5])] + [j6] for s, j6 in zip(SIX_STARTS, [2.55, 2.75, 2.45])]
    final = [g + o for g, o in zip(goal[:5], SIX_FINAL[:5])] + [2.65]
    plan = Plan(rng, goal, starts, final)

    def report(pos):
        return pos[:5] + [wrapped(pos[5])]

    msgs = arm_messages(rng, plan, "/joint_states", SIX, to_reported=report)
    expect = ok(plan, SIX, unwrapped={"joints": ["j6"], "convention": "continuous from the first sample (numpy.unwrap)", "goal_reported": round(wrapped(3.6), 9)})
    return Variant("wrap", "six_joint whose j6 is a continuous joint reported in (-pi, pi]; every reach takes it from ~2.6 across pi to 3.6 rad", "/joint_states", SIX, SIX_ARGS, msgs, plan, expect)


def v_still_joint():
    rng = random.Random(8)
    starts = [[g + (o if j != 3 else 0.0) for j, (g, o) in enumerate(zip(SIX_GOAL, s))] for s in SIX_STARTS]
    final = [g + (o if j != 3 else 0.0) for j, (g, o) in enumerate(zip(SIX_GOAL, SIX_FINAL))]
    plan = Plan(rng, SIX_GOAL, starts, final)
    msgs = arm_messages(rng, plan, "/joint_states", SIX)
    return Variant("still_joint", "six_joint whose j4 never moves (constant -0.4 rad up to noise)", "/joint_states", SIX, SIX_ARGS, msgs, plan, ok(plan, SIX, still=["j4"]))


VARIANTS = {
    "six_joint": v_six_joint,
    "baxter": v_baxter,
    "shuffled": v_shuffled,
    "missing": v_missing,
    "nan": v_nan,
    "duplicate_stamps": v_duplicate_stamps,
    "conflicting_stamps": v_conflicting_stamps,
    "backwards_stamps": v_backwards_stamps,
    "not_joint_state": v_not_joint_state,
    "no_motion": v_no_motion,
    "spread": v_spread,
    "wrap": v_wrap,
    "still_joint": v_still_joint,
}


def ros_message(ts, m, seq, ros1):
    T = ts.types
    stamp = m["stamp_ns"]
    if m["kind"] == "float64_multi_array":
        typ = "std_msgs/msg/Float64MultiArray"
        layout = T["std_msgs/msg/MultiArrayLayout"](dim=[T["std_msgs/msg/MultiArrayDimension"](label="joints", size=len(m["position"]), stride=len(m["position"]))], data_offset=0)
        return typ, T[typ](layout=layout, data=np.array(m["position"], dtype=np.float64))
    typ = "sensor_msgs/msg/JointState"
    header = dict(stamp=T["builtin_interfaces/msg/Time"](sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id="")
    if ros1:
        header["seq"] = seq
    return typ, T[typ](
        header=T["std_msgs/msg/Header"](**header),
        name=m["names"],
        position=np.array(m["position"], dtype=np.float64),
        velocity=np.array(m["velocity"], dtype=np.float64),
        effort=np.array(m["effort"], dtype=np.float64),
    )


def write_ros1(path, v):
    w = Writer1(path)
    if v.compressed:
        w.set_compression(Writer1.CompressionFormat.BZ2)
    # Small chunks, so that every bag has several.
    w.chunk_threshold = 64 * 1024
    w.open()
    conns, seqs = {}, {}
    for m in v.messages:
        seq = seqs.get(m["topic"], 0)
        seqs[m["topic"]] = seq + 1
        typ, msg = ros_message(TS1, m, seq, True)
        if m["topic"] not in conns:
            conns[m["topic"]] = w.add_connection(m["topic"], typ, typestore=TS1)
        w.write(conns[m["topic"]], m["bag_ns"], TS1.serialize_ros1(msg, typ))
    w.close()


def write_ros2(path, v, plugin):
    w = Writer2(path, version=9, storage_plugin=plugin)
    if v.compressed and plugin == StoragePlugin.MCAP:
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with w:
        conns = {}
        for m in v.messages:
            typ, msg = ros_message(TS2, m, 0, False)
            if m["topic"] not in conns:
                conns[m["topic"]] = w.add_connection(m["topic"], typ, typestore=TS2)
            w.write(conns[m["topic"]], m["bag_ns"], TS2.serialize_cdr(msg, typ))


def expectations(v):
    topics = {}
    for m in v.messages:
        typ = "sensor_msgs/JointState" if m["kind"] == "joint_state" else "std_msgs/Float64MultiArray"
        topics.setdefault(m["topic"], {"type": typ, "messages": 0})["messages"] += 1
    on_topic = [m for m in v.messages if m["topic"] == v.topic and m["kind"] == "joint_state"]
    names = []
    for m in on_topic:
        names += [n for n in m["names"] if n not in names]
    lacking = [m for m in on_topic if not all(j in m["names"] for j in v.joints)]
    nan = [m for m in on_topic if all(j in m["names"] for j in v.joints) and not all(math.isfinite(m["position"][m["names"].index(j)]) for j in v.joints)]
    first_ns = min(m["stamp_ns"] for m in v.messages if m["topic"] == v.topic)
    return {
        "variant": v.name,
        "description": v.description,
        "files": {"ros1": f"{v.name}.bag", "mcap": f"{v.name}_mcap", "sqlite3": f"{v.name}_sqlite3"},
        "compressed": v.compressed,
        "topics": topics,
        "topic": v.topic,
        "joint_names": names,
        "joints": v.joints,
        "args": v.args,
        "units": v.units,
        "samples": {
            "messages": len(on_topic),
            "complete": len(on_topic) - len(lacking) - len(nan),
            "lacking": len(lacking),
            "nan": len(nan),
            "duplicates": getattr(v, "duplicates", 0),
        },
        # The stamps of the messages cdsp must take as no sample (the grippers' own messages in `baxter`).
        "lacking_stamps_ns": [m["stamp_ns"] for m in lacking],
        "nan_stamps_ns": [m["stamp_ns"] for m in nan],
        "first_stamp_ns": first_ns,
        "windows_s": windows_of(v.plan, first_ns),
        "expect": v.expect,
    }


def write(name, out):
    v = VARIANTS[name]()
    for suffix in [".bag", "_mcap", "_sqlite3"]:
        target = out / f"{name}{suffix}"
        if target.exists():
            raise SystemExit(f"{target} exists already; give an empty OUT_DIR")
    write_ros1(out / f"{name}.bag", v)
    write_ros2(out / f"{name}_mcap", v, StoragePlugin.MCAP)
    write_ros2(out / f"{name}_sqlite3", v, StoragePlugin.SQLITE3)
    (out / f"{name}.json").write_text(json.dumps(expectations(v), indent=1) + "\n")


def main():
    if len(sys.argv) != 3 or (sys.argv[1] not in VARIANTS and sys.argv[1] != "all"):
        raise SystemExit(f"usage: write_joint_state_bags.py VARIANT OUT_DIR, VARIANT one of: all, {', '.join(VARIANTS)}")
    out = Path(sys.argv[2])
    out.mkdir(parents=True, exist_ok=True)
    for name in VARIANTS if sys.argv[1] == "all" else [sys.argv[1]]:
        write(name, out)


if __name__ == "__main__":
    main()
