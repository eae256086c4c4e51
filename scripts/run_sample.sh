#!/usr/bin/env bash
# The README's main job: set up, build, and run ingest → learn → replay on the bundled sample recording.
# Everything lands in out/sample/: demos.mcap, model.mcap, rollouts.mcap, replay.png and replay.rrd.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
cargo build --release --locked -p cdsp-ingest -p cdsp-learn -p cdsp-replay
bin=target/release
out=out/sample
mkdir -p "$out"

echo "== ingest: the right hand's reaches from the Kinect bag"
"$bin/cdsp-ingest" sample_logs/kinect_reach.bag -o "$out/demos.mcap"
echo "== learn: a certified contracting model (h = 6, as in the paper)"
"$bin/cdsp-learn" "$out/demos.mcap" -o "$out/model.mcap"
"$bin/cdsp-learn" certify "$out/model.mcap"
echo "== replay: rollouts from the demonstrations' starts and 50 random starts"
"$bin/cdsp-replay" "$out/model.mcap" --starts random:50 --seed 7 -o "$out/rollouts.mcap" \
  --plot "$out/replay.png"
echo "== Rerun: the rollouts as a recording (Rerun's own MCAP importer, from rerun-sdk 0.36.3)"
# cdsp's native Rerun logging (--rrd) is not wired into the tools yet (docs/rerun.md); the rollouts MCAP is a rosbag2
# file, so Rerun's importer turns it into an .rrd.
rm -f "$out/replay.rrd"
.venv/bin/rerun mcap convert "$out/rollouts.mcap" -o "$out/replay.rrd.partial"
mv "$out/replay.rrd.partial" "$out/replay.rrd"
echo
echo "Done. Look at the results with:"
echo "  .venv/bin/rerun $out/replay.rrd            # Rerun viewer (rerun-sdk 0.36.3)"
echo "  $out/rollouts.mcap                         # open in Foxglove, or: .venv/bin/rerun $out/rollouts.mcap"
echo "  $out/replay.png                            # a picture, no viewer needed"
