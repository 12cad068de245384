#!/usr/bin/env bash
# Runs every cargo-fuzz target for SECONDS each (default 600), JOBS at a time (default 1), from
# the seed corpora that fuzz/make-corpus.py writes from real samples. Needs a nightly toolchain
# and cargo-fuzz (`cargo install cargo-fuzz`). Crashing inputs land in fuzz/artifacts/TARGET/;
# each becomes a regression case in tests/parsers_never_panic.rs once fixed. Logs go to
# fuzz/logs/TARGET.log, with libFuzzer's final stats (runs, coverage) at the end.
#
#   bash scripts/fuzz.sh [SECONDS] [JOBS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
jobs=${2:-1}
shift $(( $# > 2 ? 2 : $# ))
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    mapfile -t targets < <(cargo +nightly fuzz list)
fi
if [ ! -d fuzz/corpus ]; then
    cargo build --release --locked
    python3 fuzz/make-corpus.py target/release/pitwall
fi
# Debug assertions on: integer overflow is a crash, as in the tests.
[ "${FUZZ_NO_BUILD:-}" = 1 ] || cargo +nightly fuzz build -a
bin=fuzz/target/x86_64-unknown-linux-gnu/release
mkdir -p fuzz/logs
run() {
    local target=$1
    mkdir -p "fuzz/artifacts/$target" "fuzz/corpus/$target"
    # Inputs past 64 KiB only slow the search; the real samples fit (the model file is cut).
    "$bin/$target" "fuzz/corpus/$target" -max_total_time="$seconds" -rss_limit_mb=2048 \
        -timeout=20 -max_len=65536 -print_final_stats=1 \
        -artifact_prefix="fuzz/artifacts/$target/" > "fuzz/logs/$target.log" 2>&1 \
        && echo "$target: no crash in ${seconds}s" \
        || echo "$target: FAILED (see fuzz/logs/$target.log and fuzz/artifacts/$target/)"
}
export -f run
export seconds bin
printf '%s\n' "${targets[@]}" | xargs -P "$jobs" -I{} bash -c 'run {}'
