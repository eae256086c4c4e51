#!/usr/bin/env python3
"""Loads a URDF with Rerun's own URDF importer (rerun-sdk, `log_file_from_path`), saves an .rrd, reads it back with
`rerun rrd print -v` and checks that every <visual> of the URDF became a primitive (Boxes3D / Cylinders3D /
Spheres3D) entity of the same kind: the model renders in Rerun without meshes.

    rerun_urdf.py ROBOT.urdf OUT.rrd

Prints a JSON summary; exits 1 on any mismatch.
"""
import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import rerun as rr

KIND = {"box": "Boxes3D", "cylinder": "Cylinders3D", "sphere": "Spheres3D"}


def expected_visuals(urdf):
    """{(link, index): archetype} from the XML itself (independent of any URDF library)."""
    out = {}
    for link in ET.parse(urdf).getroot().iter("link"):
        for i, visual in enumerate(link.findall("visual")):
            (shape,) = list(visual.find("geometry"))
            out[(link.get("name"), i)] = KIND.get(shape.tag, shape.tag)
    return out


def main():
    urdf, rrd = sys.argv[1], sys.argv[2]
    rr.init("cdsp_robot_urdf_check", recording_id="urdf-check")
    rr.save(rrd)
    rr.log_file_from_path(urdf)
    rr.disconnect()
    rerun_bin = Path(sys.executable).with_name("rerun")
    printed = subprocess.run([str(rerun_bin), "rrd", "print", "-v", rrd], capture_output=True, text=True, check=True)
    found = {}
    pattern = re.compile(r" - (/\S*?/visual_geometries/(\S+?)/visual_(\d+)) - data columns: \[(.*)\]")
    for line in printed.stdout.splitlines():
        m = pattern.search(line)
        if not m:
            continue
        for kind in ("Boxes3D", "Cylinders3D", "Spheres3D", "Mesh3D", "Asset3D"):
            if f"@{kind}:" in m.group(4):
                found[(m.group(2), int(m.group(3)))] = kind
    expected = expected_visuals(urdf)
    problems = [f"{k}: expected {v}, rerun has {found.get(k)}" for k, v in expected.items() if found.get(k) != v]
    problems += [f"{k}: unexpected {v}" for k, v in found.items() if k not in expected]
    print(json.dumps({"visuals": len(expected), "rendered": len(found), "problems": problems[:10]}))
    if problems or not expected:
        sys.exit(1)


if __name__ == "__main__":
    main()
