#!/usr/bin/env bash
# valgrind.sh B MODE [SLOW...] - memcheck over the unit tests and the
# program's replay and live paths (make valgrind-fast / make valgrind).
#   MODE fast: every unit test but the SLOW ones, and ripwatch replay of a
#              small synthetic clip with its pose (lookup-table build,
#              ground plane) and Modbus TCP (part of make test)
#   MODE all:  every unit test, that replay, a replay with the per-frame pose
#              of the flight log, the clip cut mid-frame (the read-error
#              path, exit 3) and ripwatch run on a Y4M stream with Modbus TCP
#              and snapshots. $VG is the valgrind command line (the Makefile's VG:
# --leak-check=full --errors-for-leak-kinds=definite,indirect
# --error-exitcode=99 --suppressions=tests/valgrind.supp). Any memcheck
# error or definite/indirect leak fails (status 99 from valgrind).
set -u
B=${1:-build}
MODE=${2:-fast}
shift 2 || true
SLOW=" $* "
VG=${VG:-valgrind -q --leak-check=full --errors-for-leak-kinds=definite,indirect --error-exitcode=99 --suppressions=tests/valgrind.supp}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fails=0
passes=0
t0=$(date +%s)
run() { # NAME EXPECTED-STATUS CMD...   (EXPECTED any: any status but 99 or a signal)
    local name=$1 want=$2
    shift 2
    local s=$(date +%s)
    "$@" >"$T/out" 2>"$T/err"
    local rc=$?
    if [ "$rc" = "$want" ] || { [ "$want" = any ] && [ "$rc" -ne 99 ] && [ "$rc" -lt 128 ]; }; then
        [ "$rc" != "$want" ] && echo "  note: $name exits $rc under valgrind (a timed assertion; plain 'make unit' checks it)"
        passes=$((passes + 1))
        echo "  ok: $name under valgrind ($(($(date +%s) - s)) s)"
    else
        fails=$((fails + 1))
        echo "  FAIL: $name under valgrind: status $rc (expected $want; 99 = memcheck error or leak)"
        grep -E '^==[0-9]+==' "$T/err" | head -40 | sed 's/^/    /'
    fi
}
for t in "$B"/tests/test_*; do
    n=$(basename "$t")
    case "$SLOW" in *" $n "*) [ "$MODE" = fast ] && continue ;; esac
    # test_v4l2's live test counts frames within a run of fixed length,
    # which valgrind's slowness changes: only memcheck's verdict counts there
    want=0
    [ "$n" = test_v4l2 ] && want=any
    run "$n" $want env $VG "$t"
done

"$B/ripwatch-synth" --scene one-rip --seed 7 --width 240 --height 136 --frames 30 --out "$T/c" >/dev/null
port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
run "ripwatch replay (pose, lookup table, Modbus TCP)" 0 \
    $VG "$B/ripwatch" replay "$T/c/video.y4m" --config "$T/c/pose.ini" --out "$T/o1" \
    --modbus "tcp:127.0.0.1:$(port)" --hold 0 --quiet
if [ "$MODE" = all ]; then
run "ripwatch replay (flight log, per-frame pose)" 0 \
    $VG "$B/ripwatch" replay "$T/c/video.y4m" --config "$T/c/pose.ini" --out "$T/o2" --quiet
head -c $(( $(stat -c %s "$T/c/video.y4m") * 2 / 3 )) "$T/c/video.y4m" > "$T/cut.y4m"
run "ripwatch replay of a cut clip (read error, exit 3)" 3 \
    $VG "$B/ripwatch" replay "$T/cut.y4m" --config "$T/c/pose.ini" --no-srt --out "$T/o3" --quiet
run "ripwatch run on a stream (pose, Modbus TCP, snapshots)" 0 \
    bash -c "$VG '$B/ripwatch' run --source - --config '$T/c/pose.ini' --out '$T/o4' \
        --modbus 'tcp:127.0.0.1:$(port)' --set live.snapshot_s=0.2 < '$T/c/video.y4m'"
fi
echo "valgrind ($MODE): $passes passed, $fails failed in $(($(date +%s) - t0)) s"
[ "$fails" -eq 0 ]
