#!/usr/bin/env bash
# The README's main job: set up, build, and run ingest → learn → replay on the bundled sample recordings.
# The Kinect sample lands in out/sample/: demos.mcap, model.mcap, rollouts.mcap, replay.png, and a Rerun recording
# of each stage (demos.rrd, train.rrd, replay.rrd); then the Python package runs a 100 Hz closed loop with the
# model (closed_loop.rrd, examples/python/closed_loop.py). The kinesthetic Baxter sample (joint states of the
# right arm) lands in out/sample/baxter/: demos.mcap, model.mcap, and the arm driven by the joint-space model
# (run.mcap with JointState and /tf, run.rrd, joints.png).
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
echo "== joint space: Baxter's right arm taught by hand (sample_logs/baxter_teach.bag)"
joint=$out/baxter
mkdir -p "$joint"
"$bin/cdsp-ingest" sample_logs/baxter_teach.bag --joint-state /robot/joint_states --arm right -o "$joint/demos.mcap"
"$bin/cdsp-learn" "$joint/demos.mcap" -o "$joint/model.mcap"
"$bin/cdsp-replay" "$joint/model.mcap" --robot baxter -o "$joint/run.mcap" --rrd "$joint/run.rrd" \
  --plot "$joint/joints.png"
echo
echo "Done. Look at the results with:"
echo "  .venv/bin/rerun $out/replay.rrd            # Rerun viewer (rerun-sdk 0.36.3), replay layout embedded"
echo "  .venv/bin/rerun $out/demos.rrd $out/train.rrd  # what ingest saw, how training went"
echo "  $out/rollouts.mcap                         # open in Foxglove, or: .venv/bin/rerun $out/rollouts.mcap"
echo "  $out/replay.png                            # a picture, no viewer needed"
echo "  .venv/bin/rerun $out/closed_loop.rrd       # the Python closed loop (import cdsp works in .venv)"
echo "  .venv/bin/rerun $joint/run.rrd             # Baxter's arm driven by the joint-space model"
echo "  $joint/run.mcap                            # JointState rollouts and /tf, for Foxglove"
