"""Writes the ROS bag fixtures of ingest/tests/bags.rs with Python `rosbags` (an implementation independent
of cdsp), together with the joint positions cdsp must read from them.

Usage: make_bags.py OUT_DIR

OUT_DIR receives
  openni_none.bag  openni_bz2.bag  openni_lz4.bag    ROS 1, openni_tracker /tf (tf/tfMessage with leading
                                                     `/` in the first, tf2_msgs/TFMessage in the others)
  kinect2_lz4.bag                                    ROS 1, kinect2_tracker chained /tf frames
  openni_mcap/  openni_sqlite3/  kinect2_mcap/       rosbag2 directories with the same content
  no_tf.bag                                          ROS 1 bag without /tf
  camera_tf.bag                                      ROS 1 bag whose /tf holds no skeleton frames
  expected.json                                      {bag name: {"topics": {...}, "tracks": {topic: [track...]}}}

Each track is {"joint", "user", "frame", "stamps" (ns), "positions" ([x, y, z] or null)}, sorted by
(user, joint, frame) like cdsp's Recording. Kinect2 positions are composed here, in plain Python quaternion
arithmetic, so the Rust side is checked against an independent composition.
"""

import json
import random
import sys
from pathlib import Path

from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Writer2
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

OPENNI_JOINTS = [
    "head", "neck", "torso",
    "left_shoulder", "left_elbow", "left_hand",
    "right_shoulder", "right_elbow", "right_hand",
    "left_hip", "left_knee", "left_foot",
    "right_hip", "right_knee", "right_foot",
]
# kinect2_tracker (mcgi5sr2): each joint relative to this parent; torso relative to the camera frame.
KINECT2_PARENTS = {
    "torso": None,
    "left_hip": "torso", "right_hip": "torso",
    "left_knee": "left_hip", "right_knee": "right_hip",
    "left_foot": "left_knee", "right_foot": "right_knee",
    "neck": "torso", "head": "neck",
    "left_shoulder": "torso", "right_shoulder": "torso",
    "left_elbow": "left_shoulder", "right_elbow": "right_shoulder",
    "left_hand": "left_elbow", "right_hand": "right_elbow",
}
BASE_NS = 1_700_000_000 * 10**9
FRAME_NS = 33_333_333
FRAMES = 20
# cdsp composes a chain only from parent transforms at most this much older than the child's stamp.
CHAIN_SKEW_NS = 10_000_000

TS1 = get_typestore(Stores.ROS1_NOETIC)
# The noetic store has neither tf's nor tf2_msgs' message; both have this definition.
for name in ["tf/msg/tfMessage", "tf2_msgs/msg/TFMessage"]:
    TS1.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", name))
TS2 = get_typestore(Stores.ROS2_HUMBLE)


def unit_quaternion(rng):
    q = [rng.gauss(0, 1) for _ in range(4)]
    n = sum(c * c for c in q) ** 0.5
    return [c / n for c in q]  # x, y, z, w


def qmul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return [
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ]


def rotate(q, v):
    x, y, z, w = qmul(qmul(q, [v[0], v[1], v[2], 0.0]), [-q[0], -q[1], -q[2], q[3]])
    return [x, y, z]


def vec(rng, scale):
    return [rng.uniform(-scale, scale) for _ in range(3)]


class Content:
    """Messages in bag order, independent of the bag format: (topic, kind, bag_time_ns, payload)."""

    def __init__(self):
        self.messages = []
        # The last composed pose of each (user, joint), for a parent lost in a later frame (kinect2).
        self.last = {}
        self.tracks = {}  # topic -> {(user, joint, frame): {"stamps": [], "positions": []}}

    def expect(self, topic, user, joint, frame, stamp, position):
        track = self.tracks.setdefault(topic, {}).setdefault((user, joint, frame), {"stamps": [], "positions": []})
        track["stamps"].append(stamp)
        track["positions"].append(position)

    def expected_tracks(self):
        out = {}
        for topic, tracks in self.tracks.items():
            out[topic] = [
                {"joint": j, "user": u, "frame": f, **samples}
                for (u, j, f), samples in sorted(tracks.items(), key=lambda kv: (kv[0][0] or "", kv[0][1], kv[0][2]))
            ]
        return out


def strip(frame):
    return frame[1:] if frame.startswith("/") else frame


def add_point_topics(content, rng, slash, k, stamp, bag_ns):
    """PointStamped, PoseStamped and TransformStamped topics: one track each, named after the topic."""
    frame = ("/" if slash else "") + "openni_depth_frame"
    # One zero stamp per topic: cdsp falls back to the bag time.
    s = 0 if k == 4 else stamp
    used = s if s else bag_ns + 1000
    p = vec(rng, 1.5)
    content.messages.append(("/hand_point", "point", bag_ns + 1000, (frame, s, p)))
    content.expect("/hand_point", None, "hand_point", strip(frame), used, p)
    p, q = vec(rng, 1.5), unit_quaternion(rng)
    content.messages.append(("/hand_pose", "pose", bag_ns + 2000, (frame, stamp, p, q)))
    content.expect("/hand_pose", None, "hand_pose", strip(frame), stamp, p)
    p, q = vec(rng, 1.5), unit_quaternion(rng)
    content.messages.append(("/hand_tf", "transform", bag_ns + 3000, (frame, "hand", stamp, p, q)))
    content.expect("/hand_tf", None, "hand_tf", strip(frame), stamp, p)


def openni_content(slash, seed=1):
    rng = random.Random(seed)
    c = Content()
    pre = "/" if slash else ""
    parent = pre + "openni_depth_frame"
    for k in range(FRAMES):
        stamp = BASE_NS + k * FRAME_NS + rng.randint(-3_000_000, 3_000_000)
        bag_ns = stamp + 1_000_000
        if k % 10 == 0:
            # A non-skeleton transform on /tf, which cdsp must ignore.
            c.messages.append(("/tf", "tf", bag_ns, [(pre + "camera_link", parent, stamp, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0])]))
        for user in ["1", "2"]:
            if user == "2" and 10 <= k <= 12:
                continue  # user 2 lost for three frames: no transforms at all
            transforms = []
            for j, joint in enumerate(OPENNI_JOINTS):
                p, q = vec(rng, 2.0), unit_quaternion(rng)
                s = 0 if (k == 5 and user == "1" and joint == "right_hand") else stamp
                transforms.append((parent, f"{pre}{joint}_{user}", s, p, q))
            if user == "2" and k % 7 == 3:
                # Several transforms in one message.
                bag_ns += 10_000
                c.messages.append(("/tf", "tf", bag_ns, transforms))
                for (_, child, s, p, _) in transforms:
                    c.expect("/tf", user, strip(child).rsplit("_", 1)[0], strip(parent), s or bag_ns, p)
            else:
                # openni_tracker's broadcaster: one transform per message.
                for t in transforms:
                    bag_ns += 10_000
                    c.messages.append(("/tf", "tf", bag_ns, [t]))
                    c.expect("/tf", user, strip(t[1]).rsplit("_", 1)[0], strip(parent), t[2] or bag_ns, t[3])
        add_point_topics(c, rng, slash, k, stamp, bag_ns)
    return c


def kinect2_content(seed=2):
    rng = random.Random(seed)
    c = Content()
    camera = "/camera_depth_frame"
    for k in range(FRAMES):
        frame_ns = BASE_NS + k * FRAME_NS + rng.randint(-3_000_000, 3_000_000)
        for user in ["1", "3"]:
            world = {}  # joint -> (stamp, position, rotation) in the camera frame
            for j, joint in enumerate(KINECT2_PARENTS):
                stamp = frame_ns + j * 100_000
                bag_ns = stamp + 500_000
                if user == "3" and k == 8 and joint == "right_elbow":
                    continue  # a lost joint: its children compose with a stale parent
                parent = KINECT2_PARENTS[joint]
                p, q = vec(rng, 0.4), unit_quaternion(rng)
                child = f"/kinect/user_{user}/{joint}"
                parent_frame = camera if parent is None else f"/kinect/user_{user}/{parent}"
                c.messages.append(("/tf", "tf", bag_ns, [(parent_frame, child, stamp, p, q)]))
                if parent is None:
                    world[joint] = (stamp, p, q)
                    c.expect("/tf", user, joint, strip(camera), stamp, p)
                    continue
                known = world.get(parent) or c.last.get((user, parent))
                if known is None or stamp - known[0] > CHAIN_SKEW_NS:
                    c.expect("/tf", user, joint, strip(camera), stamp, None)
                    world[joint] = None
                    continue
                _, pp, pq = known
                wp = [a + b for a, b in zip(pp, rotate(pq, p))]
                world[joint] = (stamp, wp, qmul(pq, q))
                c.expect("/tf", user, joint, strip(camera), stamp, wp)
            for joint, pose in world.items():
                c.last[(user, joint)] = pose
            # kinect2_tracker also publishes a calibration frame under the torso; not a joint.
            c.messages.append(("/tf", "tf", frame_ns + 2_000_000, [(f"/kinect/user_{user}/torso", f"/kinect/user_{user}/calibrationOrigin", frame_ns, [0.0, 0.0, 0.1], [0.0, 0.0, 0.0, 1.0])]))
        add_point_topics(c, rng, True, k, frame_ns, frame_ns + 3_000_000)
    return c


def ros_message(ts, kind, payload, tf_type, ros1):
    T = ts.types
    Time = T["builtin_interfaces/msg/Time"]

    def header(frame, stamp, seq=0):
        t = Time(sec=stamp // 10**9, nanosec=stamp % 10**9)
        if ros1:
            return T["std_msgs/msg/Header"](seq=seq, stamp=t, frame_id=frame)
        return T["std_msgs/msg/Header"](stamp=t, frame_id=frame)

    def transform(parent, child, stamp, p, q):
        return T["geometry_msgs/msg/TransformStamped"](
            header=header(parent, stamp),
            child_frame_id=child,
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=p[0], y=p[1], z=p[2]),
                rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
            ),
        )

    if kind == "tf":
        return tf_type, T[tf_type](transforms=[transform(*t) for t in payload])
    if kind == "point":
        frame, stamp, p = payload
        return "geometry_msgs/msg/PointStamped", T["geometry_msgs/msg/PointStamped"](
            header=header(frame, stamp, seq=7), point=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]))
    if kind == "pose":
        frame, stamp, p, q = payload
        return "geometry_msgs/msg/PoseStamped", T["geometry_msgs/msg/PoseStamped"](
            header=header(frame, stamp),
            pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
                orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])))
    if kind == "transform":
        return "geometry_msgs/msg/TransformStamped", transform(*payload)
    raise ValueError(kind)


def write_ros1(path, content, compression, tf_type, skip_topics=()):
    topics = {}
    w = Writer1(path)
    if compression:
        w.set_compression(compression)
    # Small chunks, so that every bag has several.
    w.chunk_threshold = 8 * 1024
    w.open()
    conns = {}
    for topic, kind, bag_ns, payload in content.messages:
        if topic in skip_topics:
            continue
        typ, msg = ros_message(TS1, kind, payload, tf_type, ros1=True)
        if topic not in conns:
            conns[topic] = w.add_connection(topic, typ, typestore=TS1)
        w.write(conns[topic], bag_ns, TS1.serialize_ros1(msg, typ))
        name = typ.replace("/msg/", "/")
        topics.setdefault(topic, {"type": name, "messages": 0})["messages"] += 1
    w.close()
    return topics


def write_ros2(path, content, plugin):
    topics = {}
    with Writer2(path, version=9, storage_plugin=plugin) as w:
        conns = {}
        for topic, kind, bag_ns, payload in content.messages:
            typ, msg = ros_message(TS2, kind, payload, "tf2_msgs/msg/TFMessage", ros1=False)
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=TS2)
            w.write(conns[topic], bag_ns, TS2.serialize_cdr(msg, typ))
            topics.setdefault(topic, {"type": typ, "messages": 0})["messages"] += 1
    return topics


def main():
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    expected = {}
    bz2 = Writer1.CompressionFormat.BZ2
    lz4 = Writer1.CompressionFormat.LZ4
    slashed, plain = openni_content(slash=True), openni_content(slash=False)
    kinect2 = kinect2_content()
    jobs = [
        ("openni_none.bag", slashed, lambda p: write_ros1(p, slashed, None, "tf/msg/tfMessage")),
        ("openni_bz2.bag", plain, lambda p: write_ros1(p, plain, bz2, "tf2_msgs/msg/TFMessage")),
        ("openni_lz4.bag", slashed, lambda p: write_ros1(p, slashed, lz4, "tf2_msgs/msg/TFMessage")),
        ("kinect2_lz4.bag", kinect2, lambda p: write_ros1(p, kinect2, lz4, "tf/msg/tfMessage")),
        ("openni_mcap", plain, lambda p: write_ros2(p, plain, StoragePlugin.MCAP)),
        ("openni_sqlite3", slashed, lambda p: write_ros2(p, slashed, StoragePlugin.SQLITE3)),
        ("kinect2_mcap", kinect2, lambda p: write_ros2(p, kinect2, StoragePlugin.MCAP)),
    ]
    for name, content, write in jobs:
        path = out / name
        topics = write(path)
        expected[name] = {"topics": topics, "tracks": content.expected_tracks()}
    topics = write_ros1(out / "no_tf.bag", plain, None, "tf2_msgs/msg/TFMessage", skip_topics=("/tf",))
    expected["no_tf.bag"] = {"topics": topics, "tracks": {}}
    camera = Content()
    for k in range(3):
        stamp = BASE_NS + k * FRAME_NS
        camera.messages.append(("/tf", "tf", stamp, [("/world", "/camera_link", stamp, [0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]),
                                                     ("/camera_link", "/openni_depth_frame", stamp, [0.0, 0.1, 0.0], [0.0, 0.0, 0.0, 1.0])]))
    topics = write_ros1(out / "camera_tf.bag", camera, None, "tf2_msgs/msg/TFMessage")
    expected["camera_tf.bag"] = {"topics": topics, "tracks": {}}
    # One joint only, and not the right hand: the pipeline's default joint is then this one.
    head = Content()
    rng = random.Random(3)
    for k in range(30):
        stamp = BASE_NS + k * FRAME_NS
        p = vec(rng, 2.0)
        head.messages.append(("/tf", "tf", stamp + 1_000_000, [("openni_depth_frame", "head_1", stamp, p, [0.0, 0.0, 0.0, 1.0])]))
        head.expect("/tf", "1", "head", "openni_depth_frame", stamp, p)
    topics = write_ros1(out / "head_only.bag", head, None, "tf2_msgs/msg/TFMessage")
    expected["head_only.bag"] = {"topics": topics, "tracks": head.expected_tracks()}
    (out / "expected.json").write_text(json.dumps(expected, indent=1, sort_keys=True))


if __name__ == "__main__":
    main()
