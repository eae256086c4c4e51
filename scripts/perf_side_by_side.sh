#!/usr/bin/env bash
# cdsp beside the Python libraries it is tested against, in one go on this machine:
#   (a) cdsp-ingest (release) on large ROS 1 bags of two layouts vs Python rosbags reading and deserialising
#       the same /tf messages: openni_tracker (one transform per message, 6 people) and a tracker that sends
#       a whole frame in one TFMessage (3 people x 15 joints per message); with cdsp's peak memory;
#   (b) cdsp's MCAP writing (contract::Ros2McapWriter, contract/benches/mcap_write.rs) vs Python mcap +
#       mcap-ros2-support writing the same messages (the script checks both files hold identical messages).
# It prints the machine and its load average (before and after: ratios on a loaded machine differ, the
# Python side suffers more), times, throughputs, ratios beside the targets of issue 15; the README's
# performance section quotes its output.
#
#   scripts/perf_side_by_side.sh                 # 200 MB + 345 MB bags, 1 000 000 messages (a few minutes)
#   scripts/perf_side_by_side.sh --smoke         # 3 MB bags, 20 000 messages: checks the script still works
#   options: --mb N (openni bag size), --grouped-mb N (grouped bag size), --messages N, --runs N (cdsp runs,
#            the median is printed), --bin-dir DIR (use these cdsp binaries instead of building
#            target/release), --work DIR (scratch; default /tmp/cdsp-perf, the big bags are kept and reused)
#
# A benchmark, not a test: it is not part of scripts/test.sh (corpus/tests/perf_smoke.rs runs --smoke).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
mb=200
grouped_mb=345
messages=1000000
runs=5
bin_dir=""
work=/tmp/cdsp-perf
while [[ $# -gt 0 ]]; do
  case "$1" in
    --smoke) mb=3; grouped_mb=3; messages=20000; runs=1 ;;
    --mb) mb="$2"; shift ;;
    --grouped-mb) grouped_mb="$2"; shift ;;
    --messages) messages="$2"; shift ;;
    --runs) runs="$2"; shift ;;
    --bin-dir) bin_dir="$2"; shift ;;
    --work) work="$2"; shift ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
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
  # The tool links the Rerun SDK (its viewer feature): a first release build takes ~20 min of CPU.
  cargo build --release --locked -p cdsp-ingest >&2
  bin_dir="$root/target/release"
fi
# The MCAP writing bench is built before anything is timed.
cargo bench --locked -q -p cdsp-contract --bench mcap_write --no-run >&2

load() { cut -d' ' -f1-3 /proc/loadavg; }
machine="$work/machine.txt"
{
  echo "machine: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), $(nproc) cores," \
    "$(awk '/MemTotal/ {printf "%.0f GB", $2 / 1048576}' /proc/meminfo) RAM, load average $(load)"
  echo "software: $(rustc --version), Python $("$python" -c 'import platform; print(platform.python_version())')," \
    "$("$python" -c 'from importlib.metadata import version as v; print(", ".join(f"{p} {v(p)}" for p in ["rosbags", "mcap", "mcap-ros2-support"]))')"
  echo "cdsp binaries: $bin_dir"
} >"$machine"

# cdsp is timed first (both layouts, then MCAP writing), the Python libraries after: on a virtual machine
# a long Python run leaves the host busy for seconds once it ends (the memory it freed handed back), and
# cdsp runs started right after one took 30-40 % longer than a few seconds later. cdsp frees little
# memory, and each Python run lasts 15-20 s.
size_of() { [[ $1 == openni ]] && echo "$mb" || echo "$grouped_mb"; }
bag_of() { echo "$work/${1}_reaches_$(size_of "$1")mb.bag"; }
# (a) The bags are made once per layout and size and kept: rosbags writes about 200 MB a minute.
for layout in openni grouped; do
  bag="$(bag_of $layout)"
  if [[ ! -f "$bag" ]]; then
    echo "generating $bag with Python rosbags ..." >&2
    "$python" "$helper" generate-bag "$bag.partial" --mb "$(size_of $layout)" --layout "$layout" >&2
    mv "$bag.partial" "$bag"
  fi
done
for layout in openni grouped; do
  echo "timing cdsp-ingest ($runs runs) on $(bag_of $layout) ..." >&2
  "$python" "$helper" ingest-cdsp "$(bag_of $layout)" --layout "$layout" --bin-dir "$bin_dir" --work "$work" \
    --runs "$runs" >"$work/cdsp_ingest_$layout.json"
done

# (b) The Rust side prints {"seconds","messages","bytes"}; the path is added for the Python side's check.
echo "timing MCAP writing of $messages messages ..." >&2
rust_mcap="$work/cdsp.mcap"
cargo bench --locked -q -p cdsp-contract --bench mcap_write -- --messages "$messages" --out "$rust_mcap" \
  | tail -n1 | "$python" -c 'import json, sys; d = json.load(sys.stdin); d["path"] = sys.argv[1]; print(json.dumps(d))' \
    "$rust_mcap" >"$work/rust_write.json"

for layout in openni grouped; do
  echo "timing Python rosbags on $(bag_of $layout) ..." >&2
  "$python" "$helper" ingest-python "$(bag_of $layout)" --cdsp-json "$work/cdsp_ingest_$layout.json" \
    >"$work/ingest_$layout.json"
done
echo "timing Python mcap writing of $messages messages ..." >&2
"$python" "$helper" write-mcap --messages "$messages" --rust-json "$work/rust_write.json" --work "$work" \
  >"$work/write.json"

"$python" "$helper" table "$work/ingest_openni.json" "$work/ingest_grouped.json" "$work/write.json" "$machine"
echo
echo "load average at the end: $(load)"
