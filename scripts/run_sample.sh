#!/usr/bin/env bash
# The README's main job: set up, build, and run ingest → learn → replay on the bundled sample recording.
# Everything lands in out/sample/: demos.mcap, model.mcap, rollouts.mcap, replay.png, and a Rerun recording of each
# stage (demos.rrd, train.rrd, replay.rrd); then the Python package runs a 100 Hz closed loop with the model
# (closed_loop.rrd, examples/python/closed_loop.py).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# The test profile (dependencies at opt-level 2, see Cargo.toml): the sample is small, and scripts/test.sh then
# reuses this build instead of compiling the Rerun SDK a second time in release.
cargo build --locked -p cdsp-ingest -p cdsp-learn -p cdsp-replay -p cdsp-rerun-importer
bin=target/debug
out=out/sample
mkdir -p "$out"

echo "== ingest: the right hand's reaches from the Kinect bag"
"$bin/cdsp-ingest" sample_logs/kinect_reach.bag -o "$out/demos.mcap" --rrd "$out/demos.rrd"
echo "== learn: the default certified model (a flow, chosen on held-out demonstrations)"
"$bin/cdsp-learn" "$out/demos.mcap" -o "$out/model.mcap" --rrd "$out/train.rrd"
"$bin/cdsp-learn" certify "$out/model.mcap"
echo "== replay: rollouts from the demonstrations' starts and 50 random starts"
"$bin/cdsp-replay" "$out/model.mcap" --starts random:50 --seed 7 -o "$out/rollouts.mcap" \
  --plot "$out/replay.png" --rrd "$out/replay.rrd"
echo "== python: the cdsp package drives a 100 Hz closed loop towards a moved goal"
.venv/bin/python examples/python/closed_loop.py "$out/model.mcap" --rrd "$out/closed_loop.rrd"
echo
echo "Done. Look at the results with:"
echo "  .venv/bin/rerun $out/replay.rrd            # Rerun viewer (rerun-sdk 0.36.3), replay layout embedded"
echo "  .venv/bin/rerun $out/demos.rrd $out/train.rrd  # what ingest saw, how training went"
echo "  $out/rollouts.mcap                         # open in Foxglove, or: .venv/bin/rerun $out/rollouts.mcap"
echo "  $out/replay.png                            # a picture, no viewer needed"
echo "  .venv/bin/rerun $out/closed_loop.rrd       # the Python closed loop (import cdsp works in .venv)"
