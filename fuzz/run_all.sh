#!/usr/bin/env bash
# Runs every cargo-fuzz target (or the ones named after SECONDS) for SECONDS each and prints one summary
# line per target: runs, coverage, corpus size, and OK or the crashing input saved under fuzz/artifacts/.
#
#   fuzz/run_all.sh 600                 # the long run: 10 minutes per target
#   fuzz/run_all.sh 60 ros1_bag matfile # a short run of two targets
#
# Needs `cargo install cargo-fuzz`. cargo-fuzz passes nightly-only compiler flags; RUSTC_BOOTSTRAP=1 lets
# the stable toolchain accept them. Sanitizer: none (the targets are safe Rust; ASan would only slow them
# down), with debug assertions on, so that integer overflow on hostile lengths is a crash too.
# New corpus entries go to fuzz/corpus/<target>/ (not committed); seeds are read from fuzz/corpus-seeds/.
set -uo pipefail
cd "$(dirname "$0")"
seconds=${1:?usage: run_all.sh SECONDS [TARGET...]}
shift
export RUSTC_BOOTSTRAP=1
flags=(-s none --debug-assertions)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  mapfile -t targets < <(cargo fuzz list)
fi
cargo fuzz build "${flags[@]}" || exit 2
bin=target/x86_64-unknown-linux-gnu/release
mkdir -p logs
failed=0
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t"
  log="logs/$t.log"
  # The binaries built above run directly: `cargo fuzz run` would rebuild a target whenever the workspace
  # sources change during a long run, so the run would no longer test the code that was built.
  mkdir -p "artifacts/$t"
  "$bin/$t" -artifact_prefix="artifacts/$t/" "corpus/$t" "corpus-seeds/$t" \
    -max_total_time="$seconds" -timeout=20 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 >"$log" 2>&1
  rc=$?
  runs=$(grep -a -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  cov=$(grep -a -o 'cov: [0-9]*' "$log" | tail -1)
  corp=$(grep -a -o 'corp: [0-9]*' "$log" | tail -1)
  if [ $rc -eq 0 ]; then
    verdict=OK
  else
    failed=1
    artifact=$(grep -a -o 'artifacts/[^ ]*' "$log" | tail -1)
    verdict="CRASH (exit $rc) ${artifact:-see fuzz/$log}"
  fi
  printf '%-22s %4ss  runs %-10s %-10s %-10s %s\n' "$t" "$seconds" "${runs:-?}" "${cov:-cov: ?}" "${corp:-corp: ?}" "$verdict"
done
exit $failed
