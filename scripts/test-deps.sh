#!/usr/bin/env bash
# Installs what the tests drive besides cargo: tmux (the drive screen's end-to-end test runs
# pitwall in it), and Slurm with munge (a study runs as a real array job). Debian or Ubuntu;
# needs root or sudo. `.ci/run` calls it; run it once on a new machine before `cargo test`.
set -euo pipefail
missing=()
command -v tmux >/dev/null || missing+=(tmux)
command -v sbatch >/dev/null && command -v slurmd >/dev/null || missing+=(slurm-wlm)
command -v munged >/dev/null || missing+=(munge)
if [ ${#missing[@]} -eq 0 ]; then
    exit 0
fi
if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
