#!/bin/sh
# Runs every cargo-fuzz target in turn, one process each (they share the machine):
#   fuzz/run.sh [SECONDS_PER_TARGET] [TARGET...]      (default 300 s; recipe image obj gltf)
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`). Each target starts
# from fuzz/seeds/<target> and fuzz/regressions/<target> and grows fuzz/corpus/<target>;
# crashing or hanging inputs land in fuzz/artifacts/<target>/ (copy them to
# fuzz/regressions/<target>/ once fixed: tests/hostile.rs replays them on stable).
# A line per target goes to fuzz/logs/summary.txt: executions, seconds, outcome.
set -u
cd "$(dirname "$0")"
secs=${1:-300}
[ $# -gt 0 ] && shift
targets=${*:-recipe image obj gltf}
cargo +nightly fuzz build -O || exit 1
mkdir -p logs
status=0
for t in $targets; do
    mkdir -p "corpus/$t" "artifacts/$t" "regressions/$t"
    log="logs/$t.log"
    start=$(date +%s)
    cargo +nightly fuzz run -O "$t" "corpus/$t" "seeds/$t" "regressions/$t" -- \
        -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=2048 \
        -artifact_prefix="artifacts/$t/" -print_final_stats=1 >"$log" 2>&1
    rc=$?
    end=$(date +%s)
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    if [ $rc -eq 0 ]; then outcome=clean; else outcome="FOUND (exit $rc, see $log)"; status=1; fi
    line="$(date -u +%Y-%m-%dT%H:%MZ) $t: ${runs:-?} executions in $((end - start)) s, $outcome"
    echo "$line" | tee -a logs/summary.txt
done
exit $status
