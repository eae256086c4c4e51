"""Dumps the recording(s) in an .rrd file as JSON, read with rerun-sdk's own reader
(rerun.experimental.RrdReader): per entity, its static components, and its temporal rows with their
timelines and component values (rows sorted by the first timeline), and its application id, recording
id and name. Rust tests compare the dump with what they logged.

usage: check_rrd_dump.py FILE [ENTITY_PREFIX]
"""

import json
import math
import sys

from rerun.experimental import RrdReader

DROP = {"rerun.controls.RowId", "log_time", "log_tick"}


def clean(v):
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    if isinstance(v, list):
        return [clean(x) for x in v]
    if isinstance(v, dict):
        return {k: clean(x) for k, x in v.items()}
    return v


def main() -> None:
    path = sys.argv[1]
    prefix = sys.argv[2] if len(sys.argv) > 2 else ""
    reader = RrdReader(path)
    out = {"recordings": [], "blueprints": [b.application_id for b in reader.blueprints()]}
    for store in reader.recordings():
        entities: dict = {}
        for chunk in reader.stream(store=store):
            ep = chunk.entity_path
            if not ep.startswith(prefix):
                continue
            batch = chunk.to_record_batch()
            e = entities.setdefault(ep, {"static": {}, "rows": []})
            timelines = [n for n in chunk.timeline_names if n not in DROP]
            for row in range(batch.num_rows):
                comps = {}
                for name in batch.schema.names:
                    if name in DROP or name in timelines:
                        continue
                    value = batch.column(name)[row].as_py()
                    if value is not None:
                        comps[name] = clean(value)
                if chunk.is_static:
                    e["static"].update(comps)
                else:
                    times = {t: batch.column(t)[row].value if hasattr(batch.column(t)[row], "value") else batch.column(t)[row].as_py() for t in timelines}
                    e["rows"].append({"times": times, "components": comps})
        for e in entities.values():
            e["rows"].sort(key=lambda r: sorted(r["times"].items()))
        # The recording's name is a property: the viewer lists the recording by it.
        name = entities.get("/__properties", {}).get("static", {}).get("RecordingInfo:name")
        out["recordings"].append(
            {
                "application_id": store.application_id,
                "recording_id": store.recording_id,
                "name": name[0] if name else None,
                "entities": entities,
            }
        )
    print(json.dumps(out))


if __name__ == "__main__":
    main()
