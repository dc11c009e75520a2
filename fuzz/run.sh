#!/usr/bin/env bash
# run.sh - run one libFuzzer harness (docs/fuzzing.md); used by fuzz/fuzz.mk.
#
#   fuzz/run.sh fuzz BUILD TARGET SECONDS RSS_MB   fuzz for SECONDS into BUILD/corpus/TARGET,
#                                                 seeded by BUILD/seeds/TARGET and fuzz/regress/TARGET
#   fuzz/run.sh regress BUILD TARGET              run every seed and regression input once
#
# BUILD is the fuzz build directory (build/fuzz). One summary line per run;
# on a crash, leak, timeout, out-of-memory or sanitizer report the end of
# the log and the saved input are shown and the exit status is 1. The full
# log is BUILD/logs/TARGET.log.
set -u
mode=$1 B=$2 t=$3
bin="$B/fuzz_$t"
[ -x "$bin" ] || { echo "fuzz: $bin is not built (make fuzz-build)"; exit 1; }
mkdir -p "$B/logs" "$B/corpus/$t" "$B/artifacts/$t" "$B/seeds/$t"
log="$B/logs/$t.log"
mark="$B/logs/$t.start"
touch "$mark"
dirs=("$B/seeds/$t")
[ -d "fuzz/regress/$t" ] && dirs+=("fuzz/regress/$t")
dict=()
[ -f "fuzz/$t.dict" ] && dict=("-dict=fuzz/$t.dict")
# leaks are reports too; a report stops the run (no recovery)
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:allocator_may_return_null=0${ASAN_OPTIONS:+:$ASAN_OPTIONS}"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1${UBSAN_OPTIONS:+:$UBSAN_OPTIONS}"

fail() {
    echo "fuzz_$t: FAILED ($1); last lines of $log:"
    tail -n 40 "$log" | sed 's/^/  | /'
    find "$B/artifacts/$t" -type f -newer "$mark" | while read -r a; do
        echo "  saved input: $a (reproduce: $bin $a)"
    done
    exit 1
}

case $mode in
fuzz)
    secs=$4 rss=$5
    start=$(date +%s)
    "$bin" -max_total_time="$secs" -rss_limit_mb="$rss" -timeout=10 -print_final_stats=1 \
        -artifact_prefix="$B/artifacts/$t/" "${dict[@]}" "$B/corpus/$t" "${dirs[@]}" >"$log" 2>&1
    rc=$?
    end=$(date +%s)
    [ $rc -eq 0 ] || fail "exit status $rc"
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    last=$(grep -E '^#[0-9]+' "$log" | tail -n 1)
    cov=$(sed -n 's/.* cov: \([0-9]*\) ft: \([0-9]*\) corp: \([0-9]*\).*/cov \1 ft \2 corpus \3/p' <<<"$last")
    echo "fuzz_$t: ${runs:-?} runs in $((end - start)) s, ${cov:-no coverage line}; no crash, leak or report"
    ;;
regress)
    inputs=0
    for d in "${dirs[@]}"; do inputs=$((inputs + $(find "$d" -type f | wc -l))); done
    [ "$inputs" -gt 0 ] || { echo "fuzz_$t: no seed or regression input (fuzz/seeds.sh)"; exit 1; }
    "$bin" -runs=0 -rss_limit_mb=2048 -timeout=10 -artifact_prefix="$B/artifacts/$t/" "${dirs[@]}" >"$log" 2>&1 ||
        fail "exit status $?"
    echo "fuzz_$t: $inputs seed and regression inputs, no crash, leak or report"
    ;;
*)
    echo "usage: fuzz/run.sh fuzz|regress BUILD TARGET [SECONDS RSS_MB]"
    exit 2
    ;;
esac
