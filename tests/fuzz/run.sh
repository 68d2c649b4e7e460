#!/usr/bin/env bash
# run.sh — what `make fuzz` runs once the targets are built: each named target of
# tests/fuzz/targets.h for FUZZ_TIME seconds, one after the other, over a work corpus in
# build/fuzz/work/NAME/ (new inputs go there and survive between runs) and the kept one
# in tests/fuzz/corpus/NAME/ (read only). A crash, leak, timeout or out-of-memory input
# is written to tests/fuzz/crashes/NAME/, where `make test` replays it from then on.
# FUZZ_MERGE=1 afterwards adds to the kept corpus the work inputs that reach a new edge
# (libFuzzer -merge=1 -use_counters=0: not every new hit-count bucket, which would keep
# several times as many files), and nothing else.
#   usage: FUZZ_TIME=S [FUZZ_MERGE=1] tests/fuzz/run.sh NAME…
# Exit status 1 when any target found something (its log is build/fuzz/NAME.log).
set -uo pipefail

cd "$(dirname "$0")/../.." || exit 2
time_s=${FUZZ_TIME:-600}
found=()
summary=()

# the largest input worth mutating: the biggest seed of the kind with room to grow
max_len() {
    case "$1" in
        mission | geojson | vfile) echo 16384 ;;
        tlog) echo 8192 ;;
        relay_json | fuzzy) echo 4096 ;;
        nmea | mavlink) echo 2048 ;;
        *) echo 4096 ;;
    esac
}

for name in "$@"; do
    bin=build/fuzz/fuzz_$name
    corpus=tests/fuzz/corpus/$name
    work=build/fuzz/work/$name
    crashes=tests/fuzz/crashes/$name
    log=build/fuzz/$name.log
    dict=tests/fuzz/$name.dict
    [ "$name" = geojson ] && dict=tests/fuzz/mission.dict
    if [ ! -x "$bin" ] || [ ! -d "$corpus" ]; then
        echo "fuzz: $name: no $bin or no $corpus" >&2
        found+=("$name")
        continue
    fi
    mkdir -p "$work" "$crashes"
    opts=(-max_total_time="$time_s" -max_len="$(max_len "$name")" -timeout=10 -rss_limit_mb=2048
          -artifact_prefix="$crashes/" -print_final_stats=1)
    [ -f "$dict" ] && opts+=(-dict="$dict")
    echo "fuzz: $name for ${time_s} s (log $log)"
    start=$(date +%s)
    ASAN_OPTIONS=detect_leaks=1:${ASAN_OPTIONS:-} UBSAN_OPTIONS=print_stacktrace=1:${UBSAN_OPTIONS:-} \
        "$bin" "${opts[@]}" "$work" "$corpus" >"$log" 2>&1
    rc=$?
    secs=$(($(date +%s) - start))
    # the last status line: "#N DONE cov: C ft: F corp: K/S … exec/s: E …"
    last=$(grep -E '^#[0-9]+' "$log" | tail -n 1)
    execs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}')
    rate=$(grep -E '^stat::average_exec_per_sec' "$log" | awk '{print $2}')
    cov=$(sed -nE 's/.* cov: ([0-9]+).*/\1/p' <<<"$last")
    ft=$(sed -nE 's/.* ft: ([0-9]+).*/\1/p' <<<"$last")
    corp=$(sed -nE 's/.* corp: ([0-9]+\/[0-9]+[a-zA-Z]*).*/\1/p' <<<"$last")
    line="$name: ${secs} s, ${execs:-?} runs, ${rate:-?} exec/s, cov ${cov:-?}, ft ${ft:-?}, corpus ${corp:-?}"
    if [ $rc -ne 0 ]; then
        found+=("$name")
        line="$line — FOUND (exit $rc): $(grep -m1 -E 'ERROR|runtime error|broken promise|SUMMARY' "$log")"
        grep -E "^artifact_prefix|Test unit written to" "$log" | sed 's/^/  /'
    elif [ "${FUZZ_MERGE:-0}" = 1 ]; then
        "$bin" -merge=1 -use_counters=0 -max_len="$(max_len "$name")" "$corpus" "$work" >>"$log" 2>&1
        line="$line; kept corpus now $(find "$corpus" -type f | wc -l) files"
    fi
    echo "fuzz: $line"
    summary+=("$line")
done

echo "fuzz: summary"
printf '  %s\n' "${summary[@]}"
if [ ${#found[@]} -gt 0 ]; then
    echo "fuzz: found something in: ${found[*]} (reproducers in tests/fuzz/crashes/, logs in build/fuzz/)" >&2
    exit 1
fi
