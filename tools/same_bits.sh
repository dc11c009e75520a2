#!/bin/sh
# same_bits.sh - are two builds' outputs bit for bit the same?
#
#   sh tools/same_bits.sh REF_BUILD NEW_BUILD [WORK_DIR]
#
# Runs both builds over the same inputs and compares every file they write
# with cmp (scene.json without its render time): the .flo files of
# ripwatch-flow on the Middlebury pairs for each flow method,
# ripwatch-synth's clips and truth, replays (heatmap, likelihood, rips.json
# and .geojson, the current, drifter and timex pictures) of a ripwatch-synth
# clip, an independent ripwatch-surf clip in both fusion modes and other
# flow methods, and the real frames; and the Modbus registers a replay
# serves at its end, alerts included (tests/support/mbprobe --dump).
# A refactoring that changes no behaviour leaves every one the same. Make a
# reference build (and its Modbus client) with, for example:
#   git worktree add /tmp/ref main && make -C /tmp/ref -j2 all build/support/mbprobe
#   sh tools/same_bits.sh /tmp/ref/build build
# Exit status 0 when all are the same, 1 when any differs (each named).
set -eu
[ $# -ge 2 ] || { echo "usage: sh tools/same_bits.sh REF_BUILD NEW_BUILD [WORK_DIR]" >&2; exit 2; }
A=$1
N=$2
W=${3:-$(mktemp -d)}
D=tests/data
mkdir -p "$W/a" "$W/b" "$W/in"
for b in "$A" "$N"; do
    for p in ripwatch ripwatch-flow ripwatch-synth; do
        [ -x "$b/$p" ] || { echo "same_bits: $b/$p: not built" >&2; exit 2; }
    done
done

# the Modbus client that reads the registers (either build's)
PROBE=$N/support/mbprobe
[ -x "$PROBE" ] || PROBE=$A/support/mbprobe
[ -x "$PROBE" ] || { echo "same_bits: $N/support/mbprobe: not built (make $N/support/mbprobe)" >&2; exit 2; }

# inputs both builds read: a ripwatch-surf clip (the renderer is not part of
# either build's product) and a ripwatch-synth clip from the reference
SURF=$A/ripwatch-surf
[ -x "$SURF" ] || SURF=$N/ripwatch-surf
"$SURF" --scene straight --seed 1 --width 480 --height 270 --frames 450 --fps 30 --out "$W/in/surf" >/dev/null
"$A/ripwatch-synth" --scene one-rip --seed 1 --frames 150 --out "$W/in/synth" >/dev/null
"$A/ripwatch-synth" --scene one-rip --seed 11 --frames 450 --out "$W/in/synth30" >/dev/null

run() { # side build: the same commands into $W/side
    side=$1
    b=$2
    o=$W/$side
    i=0
    for opts in "" "--warps 3" "--gradient 0 --warps 3 --robust 0 --alpha 14 --omega 0 --iterations 80" \
        "--levels 1 --warps 1 --iterations 30 --alpha 6 --median 0 --presmooth 1 --omega 0 --robust 0 --gradient 0" \
        "--levels 1 --warps 1 --iterations 10 --alpha 15 --presmooth 1 --omega 1.9 --robust 0 --gradient 0" \
        "--method hor-hs --alpha 5 --beta 12" "--method lk --lk-radius 3 --lk-min-eig 0.5" \
        "--method hor-lk --alpha 3 --beta 8"; do
        i=$((i + 1))
        for s in RubberWhale Venus Dimetrodon; do
            # shellcheck disable=SC2086
            "$b/ripwatch-flow" $opts "$D/middlebury/$s/frame10.png" "$D/middlebury/$s/frame11.png" \
                --out "$o/flow-$i-$s.flo" >/dev/null
        done
    done
    for sc in one-rip two-rips no-rip oblique jitter; do
        "$b/ripwatch-synth" --scene $sc --seed 2 --frames 40 --out "$o/synth-$sc" >/dev/null
    done
    "$b/ripwatch" replay "$W/in/synth/video.y4m" --config "$W/in/synth/pose.ini" --out "$o/replay-synth" --quiet
    "$b/ripwatch" replay "$W/in/synth/video.y4m" --out "$o/replay-synth-nopose" --quiet
    "$b/ripwatch" replay "$W/in/surf/video.y4m" --config "$W/in/surf/pose.ini" --out "$o/replay-surf" --quiet
    "$b/ripwatch" replay "$W/in/surf/video.y4m" --config "$W/in/surf/pose.ini" --set fusion.mode=share \
        --out "$o/replay-surf-share" --quiet
    "$b/ripwatch" replay "$W/in/surf/video.y4m" --config "$W/in/surf/pose.ini" --set flow.method=lk \
        --set flow.levels=2 --out "$o/replay-surf-lk" --quiet
    "$b/ripwatch" replay "$W/in/surf/video.y4m" --config "$W/in/surf/pose.ini" --set flow.omega=0 \
        --set flow.iterations=30 --set fusion.relative=1 --out "$o/replay-surf-jacobi" --quiet
    "$b/ripwatch" replay "$D/real/cinderpe1t-nadir/gimbal0_%04d.jpg" --fps 10 --out "$o/replay-real" --quiet
    # the Modbus registers a replay serves at its end (TCP on the loopback)
    port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
    "$b/ripwatch" replay "$W/in/synth30/video.y4m" --config "$W/in/synth30/pose.ini" --out "$o/replay-modbus" \
        --modbus "tcp:127.0.0.1:$port" --hold 60 --quiet 2>/dev/null &
    rp=$!
    "$PROBE" --port "tcp:127.0.0.1:$port" --dump >"$o/modbus-registers.txt"
    kill "$rp" 2>/dev/null
    wait "$rp" 2>/dev/null || true
    "$b/ripwatch" replay "$D/real/cinderpe1t-nadir/gimbal0_%04d.jpg" --fps 10 --set fusion.mode=share \
        --out "$o/replay-real-share" --quiet
}
run a "$A"
run b "$N"

# the same bytes; scene.json without the time its render took
same() {
    case $1 in
    */scene.json) [ "$(grep -v '"render_seconds"' "$W/a/$1")" = "$(grep -v '"render_seconds"' "$W/b/$1")" ] ;;
    *) cmp -s "$W/a/$1" "$W/b/$1" ;;
    esac
}
diffs=0
files=0
for f in $(cd "$W/a" && find . -type f | sort); do
    files=$((files + 1))
    if [ ! -f "$W/b/$f" ]; then
        echo "same_bits: only the reference wrote $f"
        diffs=$((diffs + 1))
    elif ! same "$f"; then
        echo "same_bits: $f differs"
        diffs=$((diffs + 1))
    fi
done
for f in $(cd "$W/b" && find . -type f | sort); do
    [ -f "$W/a/$f" ] || { echo "same_bits: only the new build wrote $f"; diffs=$((diffs + 1)); }
done
echo "same_bits: $files files from $A, $diffs differ from $N's (in $W)"
[ $diffs -eq 0 ]
