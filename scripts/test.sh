#!/usr/bin/env bash
# The README's test command: installs what the tests drive besides cargo when it is missing
# (tmux, Slurm and munge: scripts/test-deps.sh), then runs every test. Arguments go to
# `cargo test` (a test name, `--test drive`).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/test-deps.sh
exec cargo test --locked "$@"
