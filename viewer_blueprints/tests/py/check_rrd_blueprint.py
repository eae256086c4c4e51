"""Prints the canonical form of the blueprint stored in an .rbl or .rrd file, read with rerun-sdk's
own reader (rerun.experimental.RrdReader), as JSON.

A blueprint's bytes differ between runs (random view/container/store ids, row ids, log times), so
the canonical form drops row ids and log times and renames every view/container id by its position
in a depth-first walk from the viewport's root container. Two blueprints describe the same layout
exactly when their canonical forms are equal.

usage: check_rrd_blueprint.py FILE [APPLICATION_ID]
"""

import json
import re
import sys
import uuid

from rerun.experimental import RrdReader

DROP = {"rerun.controls.RowId", "log_time"}
UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


def main() -> None:
    path = sys.argv[1]
    app = sys.argv[2] if len(sys.argv) > 2 else None
    reader = RrdReader(path)
    stores = [b for b in reader.blueprints() if app is None or b.application_id == app]
    if len(stores) != 1:
        sys.exit(f"{path}: expected one blueprint store (application {app}), found {reader.blueprints()}")
    store = stores[0]

    entities: dict[str, dict] = {}
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        for row in range(batch.num_rows):
            comps = entities.setdefault(chunk.entity_path.lstrip("/"), {})
            for name in batch.schema.names:
                if name in DROP:
                    continue
                value = batch.column(name)[row].as_py()
                if value is not None:
                    comps[name] = value

    # Name ids by a depth-first walk from the root container.
    names: dict[str, str] = {}
    root = entities.get("viewport", {}).get("ViewportBlueprint:root_container")
    if root is None:
        sys.exit(f"{path}: blueprint has no viewport root container")
    root_id = str(uuid.UUID(bytes=bytes(root[0])))

    def walk(kind: str, ident: str) -> None:
        names[ident] = f"{kind}{len(names)}"
        for child in entities.get(f"container/{ident}", {}).get("ContainerBlueprint:contents", []):
            child_kind, child_id = child.lstrip("/").split("/", 1)
            walk(child_kind, child_id)

    walk("container", root_id)

    def rename(value):
        if isinstance(value, str):
            return UUID.sub(lambda m: names.get(m.group(0), "UNREACHABLE"), value)
        if isinstance(value, list):
            if len(value) == 16 and all(isinstance(b, int) for b in value):
                ident = str(uuid.UUID(bytes=bytes(value)))
                if ident in names:
                    return names[ident]
            return [rename(v) for v in value]
        if isinstance(value, dict):
            return {k: rename(v) for k, v in value.items()}
        return value

    canonical = {rename(path): rename(comps) for path, comps in entities.items()}
    print(json.dumps({"application_id": store.application_id, "entities": canonical}, sort_keys=True, indent=1))


if __name__ == "__main__":
    main()
