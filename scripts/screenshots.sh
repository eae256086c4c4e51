#!/usr/bin/env bash
# Screenshots of the real Rerun viewer (the `rerun` binary of rerun-sdk 0.36.3 in .venv) for the README:
#   docs/img/rerun_replay.png  a replay recording (rollouts from 50 random starts) with its embedded blueprint
#   docs/img/rerun_baxter.png  the Baxter pick-and-place run (the baxter blueprint, opened at the run's end)
#
# Headless: the viewer runs under Xvfb and renders with Mesa's software rasteriser (llvmpipe, via Vulkan), and
# `--screenshot-to` saves the window after the recording has loaded. The virtual screen is larger than the window so
# that Xvfb's pointer (at the screen's centre) is outside it and no hover tooltip lands in the picture. Not part of the test run: it takes about a
# minute per picture on two cores. Installs its Debian packages if they are missing (needs root for apt-get).
#
# usage: scripts/screenshots.sh [OUT_DIR]   (default docs/img)
set -euo pipefail
cd "$(dirname "$0")/.."
out_img=${1:-docs/img}
size=1600x1000

packages=(xvfb xauth libgl1-mesa-dri mesa-vulkan-drivers)
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "== installing ${missing[*]}"
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q "${missing[@]}"
fi
rerun=.venv/bin/rerun
[ -x "$rerun" ] || scripts/setup.sh

# The workspace's dev profile is optimised; no release build needed for pictures.
cargo build --locked -p cdsp-ingest -p cdsp-learn -p cdsp-replay
bin=target/debug
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

echo "== the sample pipeline: ingest, learn, replay (50 random starts), Baxter pick and place"
"$bin/cdsp-ingest" sample_logs/kinect_reach.bag -o "$work/demos.mcap"
"$bin/cdsp-learn" "$work/demos.mcap" -o "$work/model.mcap"
"$bin/cdsp-replay" "$work/model.mcap" --starts random:50 --seed 7 --rrd "$work/replay.rrd"
"$bin/cdsp-replay" "$work/model.mcap" --robot baxter --task sample_logs/pick_place.toml \
  -o "$work/baxter.mcap" --rrd "$work/baxter.rrd"

# The viewer exits after saving the screenshot (0.36.3 then panics while shutting down: "Failed to take store hub
# from the Viewer"), so its exit status is ignored and the file is checked instead.
shot() {
  local rrd=$1 png=$2
  rm -f "$png"
  XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$work} timeout 300 \
    xvfb-run -a -s "-screen 0 3400x2200x24" "$rerun" "$rrd" --screenshot-to "$png" --window-size "$size" \
    >"$work/viewer.log" 2>&1 || true
  if [ ! -s "$png" ]; then
    cat "$work/viewer.log" >&2
    echo "no screenshot written to $png" >&2
    exit 1
  fi
  # The viewer renders at twice the window size; halve it for the README (pillow comes with rerun-sdk).
  .venv/bin/python - "$png" <<'PY'
import sys
from PIL import Image
path = sys.argv[1]
img = Image.open(path).convert("RGB")
img.resize((img.width // 2, img.height // 2), Image.LANCZOS).save(path, optimize=True)
PY
  echo "wrote $png"
}
mkdir -p "$out_img"
shot "$work/replay.rrd" "$out_img/rerun_replay.png"
shot "$work/baxter.rrd" "$out_img/rerun_baxter.png"
