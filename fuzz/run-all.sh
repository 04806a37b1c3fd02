#!/usr/bin/env bash
# Runs every cargo fuzz target for SECS seconds (default 600), two at a time, at nice 5, each
# with its input-size and memory limits; the logs go to fuzz/logs/<target>.log.
# usage: fuzz/run-all.sh [SECS]   (from the repository root; cargo +nightly, cargo-fuzz)
set -euo pipefail
secs=${1:-600}
mkdir -p fuzz/logs
run() {
    local t=$1 len=$2
    nice -n 5 cargo +nightly fuzz run "$t" -- -max_total_time="$secs" -max_len="$len" \
        -rss_limit_mb=2048 -timeout=30 -print_final_stats=1 >"fuzz/logs/$t.log" 2>&1 || true
}
cargo +nightly fuzz build
for pair in "config 8192 scenario 4096" "model 200000 onnx 200000" "replay 250000 checkpoint 170000"; do
    set -- $pair
    run "$1" "$2" &
    run "$3" "$4" &
    wait
done
