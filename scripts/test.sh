#!/usr/bin/env bash
# The test command of the README: sets the machine up, then runs every test of the workspace.
# Tests that compare against Python implementations use .venv (CDSP_PYTHON overrides it). Every test binary runs
# even when an earlier one fails (--no-fail-fast), so one failure does not hide the rest. Tests that compare with
# a fixture outside the repository (../shared/fixtures, beside the project's clones and in CI) print a SKIPPED
# line when it is absent; CDSP_REQUIRE_SHARED_FIXTURES=1 (set by .ci/run) makes that a failure instead.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# Nothing below reads standard input (set after setup.sh, which makes sure /dev/null is the null device).
exec </dev/null
export PATH="$PWD/.venv/bin:$PATH"
# Style, lints and documentation are part of the tests (a failure here stops before the long test run).
cargo fmt --all --check
cargo clippy --workspace --all-targets --locked -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --locked --quiet
# learn without its SDP solver is what the Python wheel fits with (learn/Cargo.toml, feature `sdp`): lint that build too.
cargo clippy -p cdsp-learn --no-default-features --all-targets --locked -- -D warnings
# The Python module is behind a feature the workspace build leaves off (python/Cargo.toml says why): lint it apart.
cargo clippy -p cdsp-python --features extension --all-targets --locked -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc -p cdsp-python --features extension --no-deps --locked --quiet
status=0
cargo test --workspace --locked --no-fail-fast "$@" || status=$?
# The Python package (installed by setup.sh) against the tools and the example that cargo test has just built.
.venv/bin/python -m pytest -p no:cacheprovider python/tests || status=$?
exit $status
