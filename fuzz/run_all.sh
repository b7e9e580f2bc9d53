#!/usr/bin/env bash
# Builds the fuzz targets once, then runs each in turn, one process at a time at low
# priority (the machine is shared), for SECONDS each (default 600), and prints each run's
# executions from libFuzzer's final stats. Logs: fuzz/logs/<target>.log; a crash's input:
# fuzz/artifacts/<target>/.
# Usage: bash fuzz/run_all.sh [SECONDS] [TARGET...]   (nightly and cargo-fuzz needed)
set -uo pipefail
cd "$(dirname "$0")"
secs=${1:-600}
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=($(cargo +nightly fuzz list))
[ -d corpus ] || python3 make_corpus.py
target_dir=${FUZZ_TARGET_DIR:-target}
# No sanitizer: botlab is safe Rust; panics, overflow checks (on in fuzz builds) and the
# harness's allocation guard find its faults.
nice -n 10 cargo +nightly fuzz build -s none --target-dir "$target_dir" || exit 1
mkdir -p logs
failed=0
for t in "${targets[@]}"; do
    log=logs/$t.log
    mkdir -p "corpus/$t" "artifacts/$t"
    # One process (libFuzzer's default; -jobs/-workers would fork more).
    nice -n 10 "$target_dir/x86_64-unknown-linux-gnu/release/$t" "corpus/$t" \
        -artifact_prefix="artifacts/$t/" -max_total_time="$secs" -max_len=8192 \
        -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 >"$log" 2>&1
    rc=$?
    runs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}')
    echo "$t: exit $rc, ${runs:-?} executions, $(grep -E '^Done [0-9]+ runs' "$log")"
    if [ $rc -ne 0 ]; then
        failed=1
        grep -E 'panicked|ERROR|SUMMARY|Test unit written|allocation' "$log" | head -5
    fi
done
exit $failed
