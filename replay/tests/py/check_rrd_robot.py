"""Reads a Baxter recording (.rrd) with rerun-sdk's own reader and composes the robot's link frames
through the entity tree with numpy, independently of the Rust kinematics.

For every entity below world/robot that carries a Transform3D it takes the latest value (the last
temporal row, or the static one), and composes parent -> child from the first link below
world/robot down to each link. Prints JSON:
  links:     {entity path: {"translation": [x, y, z], "rows": n}} -- the link's pose in the base frame
             at the last state, and how many temporal transform rows it has;
  root:      world/robot's own transform (translation, quaternion xyzw, scale) -- base in the world;
  joints:    {series entity: {"times_ns": [...], "values": [...]}} for robot/joints/<joint>;
  limits:    {joint: [[lower, upper], ...]} per row of robot/joints/<joint>/limits;
  entities:  every entity path in the recording.

usage: check_rrd_robot.py FILE.rrd
"""

import json
import sys

import numpy as np
from rerun.experimental import RrdReader

ROBOT = "/world/robot"


def quat_matrix(q):
    x, y, z, w = q
    n = np.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def homogeneous(translation, quaternion):
    m = np.eye(4)
    if quaternion is not None:
        m[:3, :3] = quat_matrix(quaternion)
    if translation is not None:
        m[:3, 3] = translation
    return m


def main() -> None:
    reader = RrdReader(sys.argv[1])
    # entity -> list of (time, translation, quaternion, scale); static rows use time None.
    transforms: dict = {}
    series: dict = {}
    limits: dict = {}
    entities = set()
    for store in reader.recordings():
        for chunk in reader.stream(store=store):
            ep = chunk.entity_path
            entities.add(ep)
            batch = chunk.to_record_batch()
            names = batch.schema.names
            time_col = "robot_time" if "robot_time" in names else None
            for row in range(batch.num_rows):
                t = None
                if time_col is not None:
                    t = batch.column(time_col)[row].value
                if ep.startswith(ROBOT) and "Transform3D:translation" in names:
                    # Every component is a batch (a list); a transform has one instance.
                    def one(name):
                        if name not in names:
                            return None
                        v = batch.column(name)[row].as_py()
                        return v[0] if v else None

                    tr = one("Transform3D:translation")
                    q = one("Transform3D:quaternion")
                    s = one("Transform3D:scale")
                    if tr is not None:
                        transforms.setdefault(ep, []).append((t, tr, q, s))
                if ep.startswith("/robot/joints/") and "Scalars:scalars" in names:
                    v = batch.column("Scalars:scalars")[row].as_py()
                    if v is None:
                        continue
                    if ep.endswith("/limits"):
                        limits.setdefault(ep.split("/")[3], []).append(v)
                    else:
                        e = series.setdefault(ep, {"times_ns": [], "values": []})
                        e["times_ns"].append(t)
                        e["values"].append(v[0])

    def latest(ep):
        rows = transforms[ep]
        static = [r for r in rows if r[0] is None]
        if static:
            return static[-1]
        return max(rows, key=lambda r: r[0])

    links = {}
    for ep in transforms:
        if ep == ROBOT:
            continue
        parts = ep[len(ROBOT) + 1 :].split("/")
        m = np.eye(4)
        for k in range(1, len(parts) + 1):
            anc = ROBOT + "/" + "/".join(parts[:k])
            if anc in transforms:
                _, tr, q, _ = latest(anc)
                m = m @ homogeneous(tr, q)
        rows = sum(1 for r in transforms[ep] if r[0] is not None)
        links[ep] = {"translation": m[:3, 3].tolist(), "rows": rows}
    for e in series.values():
        order = np.argsort(e["times_ns"], kind="stable")
        e["times_ns"] = [e["times_ns"][i] for i in order]
        e["values"] = [e["values"][i] for i in order]
    root = None
    if ROBOT in transforms:
        _, tr, q, s = latest(ROBOT)
        root = {"translation": tr, "quaternion": q, "scale": s}
    print(
        json.dumps(
            {"links": links, "root": root, "joints": series, "limits": limits, "entities": sorted(entities)}
        )
    )


if __name__ == "__main__":
    main()
