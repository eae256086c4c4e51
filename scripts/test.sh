#!/usr/bin/env bash
# The test command of the README: sets the machine up, then runs every test of the workspace.
# Tests that compare against Python implementations use .venv (CDSP_PYTHON overrides it).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
export PATH="$PWD/.venv/bin:$PATH"
cargo test --workspace --locked "$@"
