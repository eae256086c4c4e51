"""The last point of every rollout, as read by two independent readers: from rollouts.mcap with the
Python `mcap` / `mcap-ros2-support` packages (topic /cdsp/rollouts/<k>/position), and from the .rrd
with rerun-sdk's RrdReader (the last non-empty trail strip of rollout k, and the heads' last row).

usage: check_rrd_rollout_ends.py ROLLOUTS.mcap RUN.rrd   -> JSON {"mcap": [...], "trail": [...], "heads": [...]}
"""

import json
import re
import sys

from mcap_ros2.reader import read_ros2_messages
from rerun.experimental import RrdReader


def mcap_ends(path):
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        channels = make_reader(f).get_summary().channels.values()
    topics = [c.topic for c in channels if re.fullmatch(r"/cdsp/rollouts/(\d+)/position", c.topic)]
    ends = {}
    for m in read_ros2_messages(path, topics=topics):
        match = re.fullmatch(r"/cdsp/rollouts/(\d+)/position", m.channel.topic)
        if match:
            p = m.ros_msg.point
            ends[int(match.group(1))] = [p.x, p.y, p.z]
    return [ends[k] for k in sorted(ends)]


def rrd_ends(path):
    reader = RrdReader(path)
    pieces = {}
    heads = None
    for chunk in reader.stream():
        batch = chunk.to_record_batch()
        if chunk.entity_path.startswith("/world/rollouts/trail/"):
            for row in range(batch.num_rows):
                pieces[chunk.entity_path] = batch.column("LineStrips3D:strips")[row].as_py()
        elif chunk.entity_path == "/world/rollouts/heads" and "Points3D:positions" in batch.schema.names:
            steps = batch.column("step").to_pylist()
            last = max(range(len(steps)), key=lambda i: steps[i])
            if heads is None or steps[last] > heads[0]:
                heads = (steps[last], batch.column("Points3D:positions")[last].as_py())
    trail = {}
    for name in sorted(pieces):
        for k, strip in enumerate(pieces[name]):
            if strip:
                trail[k] = strip[-1]
    return [trail[k] for k in sorted(trail)], heads[1] if heads else []


def main():
    trail, heads = rrd_ends(sys.argv[2])
    print(json.dumps({"mcap": mcap_ends(sys.argv[1]), "trail": trail, "heads": heads}))


if __name__ == "__main__":
    main()
