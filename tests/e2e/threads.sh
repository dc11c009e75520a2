#!/usr/bin/env bash
# threads.sh - the outputs do not depend on the frame loop's threads: a
# synthetic 960x540 one-rip clip replayed with run.threads = 1, 2, 3, 4 and
# 7, at the default working size (480x270) and at input.max_side = 960 (and
# with the clip's camera pose: the ground plane), every output file compared
# byte for byte with the one thread's.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
# a 960x540 clip: area-downscaled to 480x270 by default, at its own size with max_side 960
"$B/ripwatch-synth" --scene one-rip --seed 3 --width 960 --height 540 --frames 90 \
    --out "$T/clip" >/dev/null
replay() { # NAME THREADS ARGS...
    local name=$1 n=$2
    shift 2
    "$B/ripwatch" replay "$T/clip/video.y4m" --no-srt --set "run.threads=$n" --out "$T/$name.$n" \
        --quiet "$@" 2>"$T/$name.$n.err"
}
same() { # NAME THREADS: every file of run THREADS equals the one thread's
    local a="$T/$1.1" b="$T/$1.$2" f
    [ -n "$(ls "$a")" ] || return 1
    [ "$(ls "$a")" = "$(ls "$b")" ] || return 1
    for f in "$a"/*; do cmp -s "$f" "$b/$(basename "$f")" || { echo "    differs: $(basename "$f")"; return 1; }; done
}
for size in 480 960; do
    for n in 1 2 3 4 7; do
        replay "s$size" "$n" --set "input.max_side=$size"
        check "max_side $size, $n threads: replay ran" [ $? -eq 0 ]
    done
    for n in 2 3 4 7; do
        check "max_side $size, $n threads: every output the same bytes as 1 thread's" same "s$size" "$n"
    done
done
# the ground plane (a camera pose), 40 frames
for n in 1 3; do
    replay pose "$n" --config "$T/clip/pose.ini" --max-frames 40
    check "with a pose, $n threads: replay ran" [ $? -eq 0 ]
done
check "with a pose, 3 threads: every output the same bytes as 1 thread's" same pose 3
working() { python3 -c "import json,sys; w=json.load(open(sys.argv[1]))['working']; print('%dx%d' % (w['width'], w['height']))" "$1"; }
check "the working sizes are 480x270 and 960x540" \
    [ "$(working "$T/s480.1/rips.json")" = 480x270 -a "$(working "$T/s960.1/rips.json")" = 960x540 ]
check "rips.json lists the configuration without run.threads" \
    bash -c "grep -q '\"flow\"' '$T/s480.1/rips.json' && ! grep -q '\"threads\"' '$T/s480.1/rips.json'"
finish
