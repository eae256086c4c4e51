#!/usr/bin/env bash
# The test command of the README: sets the machine up, then runs every test of the workspace.
# Tests that compare against Python implementations use .venv (CDSP_PYTHON overrides it). Every test binary runs
# even when an earlier one fails (--no-fail-fast), so one failure does not hide the rest. Tests that compare with
# a fixture outside the repository (../shared/fixtures, beside the project's clones and in CI) print a SKIPPED
# line when it is absent; CDSP_REQUIRE_SHARED_FIXTURES=1 (set by .ci/run) makes that a failure instead.
set -euo pipefail
cd "$(dirname "$0")/.."
# Nothing here reads standard input.
exec </dev/null
# cargo caches what rustc says about the target (`rustc - --print=...`) in target/.rustc_info.json, failures too.
# On a fresh target directory that probe has been seen to fail while a build ran (twice on 25 Dec: it compiled
# text that other compiler processes had printed, and no cause was found); every later cargo command then stopped
# with the cached failure. Each command below re-probes instead (a fraction of a second).
fresh_probe() { rm -f target/.rustc_info.json; }
scripts/setup.sh
export PATH="$PWD/.venv/bin:$PATH"
# Style, lints and documentation are part of the tests (a failure here stops before the long test run).
cargo fmt --all --check
fresh_probe
cargo clippy --workspace --all-targets --locked -- -D warnings
fresh_probe
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet
# The Python module is behind a feature the workspace build leaves off (python/Cargo.toml says why): lint it apart.
fresh_probe
cargo clippy -p cdsp-python --features extension --all-targets --locked -- -D warnings
fresh_probe
RUSTDOCFLAGS="-D warnings" cargo doc -p cdsp-python --features extension --no-deps --locked --quiet
status=0
fresh_probe
cargo test --workspace --locked --no-fail-fast "$@" || status=$?
# The Python package (installed by setup.sh) against the tools and the example that cargo test has just built.
.venv/bin/python -m pytest -p no:cacheprovider python/tests || status=$?
exit $status
