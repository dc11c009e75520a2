#!/usr/bin/env bash
# no_alloc.sh - the frame loop allocates nothing: count every malloc, calloc,
# realloc and free of a real `ripwatch replay` (LD_PRELOAD probe
# build/malloc_count.so) inside the frame loop, for a short and a long run
# of the same clip (and with the loop on 4 threads), and of `ripwatch run`
# on it with its start-up calibration. The count must not grow with the
# number of frames.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
"$B/ripwatch-synth" --scene one-rip --seed 2 --frames 80 --out "$T/clip" >/dev/null
count() {
    RW_MALLOC_COUNT_OUT="$T/count.$1" LD_PRELOAD="$PWD/$B/malloc_count.so" \
        "$B/ripwatch" replay "$T/clip/video.y4m" --max-frames "$1" --out "$T/out$1" --quiet 2>/dev/null
    awk '/^loop/ {print $2}' "$T/count.$1"
}
after() { awk '/^phase2/ {print $2}' "$T/count.$1"; }
after_run() { awk '/^phase2/ {print $2}' "$T/run.$1"; }
c10=$(count 10)
c80=$(count 80)
echo "  allocation calls inside the frame loop: $c10 for 10 frames, $c80 for 80 frames"
check "probe ran" [ -n "$c10" -a -n "$c80" ]
# The probe really splits the phases: writing the outputs after the loop
# allocates (PNG encoding), so a count of 0 in the loop is not an accident.
check "probe sees the allocations after the loop" [ "$(after 80)" -gt 0 ]
check "allocations do not grow with frames" [ "$c10" = "$c80" ]
check "the Y4M frame loop allocates nothing" [ "$c80" = 0 ]
# The same with the frame loop on 4 threads: the pool is started before the
# loop, and a run hands out bands and waits without allocating.
count4() {
    RW_MALLOC_COUNT_OUT="$T/count4.$1" LD_PRELOAD="$PWD/$B/malloc_count.so" \
        "$B/ripwatch" replay "$T/clip/video.y4m" --set run.threads=4 --max-frames "$1" \
        --out "$T/out4.$1" --quiet 2>/dev/null
    awk '/^loop/ {print $2}' "$T/count4.$1"
}
d10=$(count4 10)
d80=$(count4 80)
echo "  with run.threads=4: $d10 for 10 frames, $d80 for 80 frames"
check "4 threads: probe ran" [ -n "$d10" -a -n "$d80" ]
check "4 threads: the Y4M frame loop allocates nothing" [ "$d10" = 0 -a "$d80" = 0 ]
# `ripwatch run` on the same clip as a file source, with its start-up
# calibration of the working size (pipelines built, timed and freed before
# the loop, the calibration's frames fed to the run's first): the loop from
# the first frame to the last allocates nothing either (no snapshot falls
# inside it: [live] snapshot_s 600; the last one is written after it).
countrun() {
    RW_MALLOC_COUNT_OUT="$T/run.$1" LD_PRELOAD="$PWD/$B/malloc_count.so" \
        "$B/ripwatch" run --source "$T/clip/video.y4m" --max-frames "$1" --out "$T/run$1" \
        --set live.snapshot_s=600 2>"$T/run$1.log"
    awk '/^loop/ {print $2}' "$T/run.$1"
}
r10=$(countrun 10)
r80=$(countrun 80)
echo "  ripwatch run, calibrated: $r10 for 10 frames, $r80 for 80 frames"
check "run: the calibration ran" grep -q "run: calibration (" "$T/run80.log"
check "run: the probe sees the allocations after the loop" [ "$(after_run 80)" -gt 0 ]
check "run: the frame loop allocates nothing" [ "$r10" = 0 -a "$r80" = 0 ]
# The same with a camera pose (ground plane, lookup table) and the Modbus
# server running in its thread: the count must not grow with the frames
# (the server thread's own start-up may land in the loop phase, so the
# count need not be 0).
PORT=$(python3 -c "import socket; s=socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])")
countmb() {
    RW_MALLOC_COUNT_OUT="$T/mb.$1" LD_PRELOAD="$PWD/$B/malloc_count.so" \
        timeout 60 "$B/ripwatch" replay "$T/clip/video.y4m" --config "$T/clip/pose.ini" --no-srt \
        --max-frames "$1" --modbus "tcp:127.0.0.1:$PORT" --hold 0 --out "$T/mb$1" --quiet 2>/dev/null
    awk '/^loop/ {print $2}' "$T/mb.$1"
}
m10=$(countmb 10)
m80=$(countmb 80)
echo "  with pose and Modbus: $m10 for 10 frames, $m80 for 80 frames"
# 70 more frames: per-frame allocations would add at least 70; allow the
# few of the server thread's start-up that may fall either side of the mark.
flat() { [ -n "$1" ] && [ -n "$2" ] && [ "$2" -le $(($1 + 10)) ] && [ "$1" -le $(($2 + 10)) ]; }
check "ground plane + Modbus: allocations do not grow with frames" flat "$m10" "$m80"
# the pose of every frame from a telemetry log (written by pymavlink's
# tools/srt2tlog.py from the clip's flight log)
if [ -x "$B/venv/bin/python" ]; then
    "$B/venv/bin/python" tools/srt2tlog.py "$T/clip/video.srt" --fps 15 --out "$T/clip.tlog" >/dev/null
    counttl() {
        RW_MALLOC_COUNT_OUT="$T/tl.$1" LD_PRELOAD="$PWD/$B/malloc_count.so" \
            "$B/ripwatch" replay "$T/clip/video.y4m" --config "$T/clip/pose.ini" --tlog "$T/clip.tlog" \
            --max-frames "$1" --out "$T/tl$1" --quiet 2>/dev/null
        awk '/^loop/ {print $2}' "$T/tl.$1"
    }
    t10=$(counttl 10)
    t80=$(counttl 80)
    echo "  with the pose from a telemetry log: $t10 for 10 frames, $t80 for 80 frames"
    check "telemetry-log pose: the frame loop allocates nothing" [ "$t10" = 0 -a "$t80" = 0 ]
else
    bad "pymavlink in $B/venv for the telemetry-log case (make deps)"
fi
finish
