#!/usr/bin/env bash
# cdsp beside the Python libraries it is tested against, in one go on this machine:
#   (a) cdsp-ingest (release) on a large openni_tracker ROS 1 bag vs Python rosbags reading and deserialising
#       the same /tf messages;
#   (b) cdsp's MCAP writing (contract::Ros2McapWriter, contract/benches/mcap_write.rs) vs Python mcap +
#       mcap-ros2-support writing the same messages (the script checks both files hold identical messages).
# It prints the machine, times, throughputs and ratios; the README's performance section quotes its output.
#
#   scripts/perf_side_by_side.sh                 # 200 MB bag, 1 000 000 messages (several minutes)
#   scripts/perf_side_by_side.sh --smoke         # 3 MB bag, 20 000 messages: checks the script still works
#   options: --mb N (bag size), --messages N, --bin-dir DIR (use these cdsp binaries instead of building
#            target/release), --work DIR (scratch; default /tmp/cdsp-perf, the big bag is kept there and reused)
#
# A benchmark, not a test: it is not part of scripts/test.sh (corpus/tests/perf_smoke.rs runs --smoke).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
mb=200
messages=1000000
runs=3
bin_dir=""
work=/tmp/cdsp-perf
while [[ $# -gt 0 ]]; do
  case "$1" in
    --smoke) mb=3; messages=20000; runs=1 ;;
    --mb) mb="$2"; shift ;;
    --messages) messages="$2"; shift ;;
    --bin-dir) bin_dir="$2"; shift ;;
    --work) work="$2"; shift ;;
    -h|--help) sed -n '2,14p' "$0"; exit 0 ;;
    *) echo "unknown option $1 (try --help)" >&2; exit 2 ;;
  esac
  shift
done

python="${CDSP_PYTHON:-$root/.venv/bin/python}"
if [[ ! -x "$python" ]]; then
  echo "$python is missing: run scripts/setup.sh first" >&2
  exit 1
fi
helper="$root/scripts/perf_side_by_side.py"
mkdir -p "$work"
cd "$root"

if [[ -z "$bin_dir" ]]; then
  cargo build --release --locked -p cdsp-ingest >&2
  bin_dir="$root/target/release"
fi

machine="$work/machine.txt"
{
  echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), $(nproc) cores," \
    "$(awk '/MemTotal/ {printf "%.0f GB", $2 / 1048576}' /proc/meminfo) RAM, load average $(cut -d' ' -f1-3 /proc/loadavg)"
  echo "software: $(rustc --version), Python $("$python" -c 'import platform; print(platform.python_version())')," \
    "$("$python" -c 'from importlib.metadata import version as v; print(", ".join(f"{p} {v(p)}" for p in ["rosbags", "mcap", "mcap-ros2-support"]))')"
  echo "cdsp binaries: $bin_dir"
} >"$machine"

# (a) The bag is made once per size and kept: writing it with rosbags takes about a minute per 200 MB.
bag="$work/openni_reaches_${mb}mb.bag"
if [[ ! -f "$bag" ]]; then
  echo "generating $bag with Python rosbags ..." >&2
  "$python" "$helper" generate-bag "$bag.partial" --mb "$mb" >&2
  mv "$bag.partial" "$bag"
fi
echo "timing cdsp-ingest ($runs runs) and Python rosbags on $bag ..." >&2
"$python" "$helper" ingest "$bag" --bin-dir "$bin_dir" --work "$work" --runs "$runs" >"$work/ingest.json"

# (b) The Rust side prints {"seconds","messages","bytes"}; the path is added for the Python side's check.
echo "timing MCAP writing of $messages messages ..." >&2
rust_mcap="$work/cdsp.mcap"
cargo bench --locked -q -p cdsp-contract --bench mcap_write -- --messages "$messages" --out "$rust_mcap" \
  | tail -n1 | "$python" -c 'import json, sys; d = json.load(sys.stdin); d["path"] = sys.argv[1]; print(json.dumps(d))' \
    "$rust_mcap" >"$work/rust_write.json"
"$python" "$helper" write-mcap --messages "$messages" --rust-json "$work/rust_write.json" --work "$work" \
  >"$work/write.json"

"$python" "$helper" table "$work/ingest.json" "$work/write.json" "$machine"
