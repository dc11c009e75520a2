#!/usr/bin/env bash
# soak.sh B HOURS - accelerated soak of `ripwatch run` (make soak; a short
# one, tests/e2e/soak_short.sh, runs in make test).
#
# HOURS of frames at 30 frames/s (the camera rate of deploy/ripwatch.conf,
# [v4l2] fps = 30: the rate a deployment processes; 24 h = 2,592,000
# frames) are fed as fast as ripwatch takes them: one Y4M stream on
# standard input (tests/support/y4mloop) made of a synthetic rip clip looped
# for 2 minutes of stream, the no-rip clip of the same beach for the bulk,
# and the rip clip again for the last 2 minutes. The frames are 64x36 so
# that a day of them takes minutes (the per-frame work is the same loop at
# any size; memory and descriptors do not depend on it). Settings: window
# 60 s (1800 frames), snapshots every second, Modbus TCP on 127.0.0.1 with a
# client (mbprobe --poll) reading the status block every 20 ms throughout.
# Sampled every second: VmRSS (/proc/PID/status), open descriptors
# (/proc/PID/fd) and status.json (frames, regions, frame_ms, frame_cpu_ms:
# processing time per frame since the previous snapshot, wall and thread
# CPU). It fails if, from the start (5 % of the frames) to the end:
#   - resident memory grows by more than max(1 MiB, 2 %), or ever exceeds that;
#   - the number of open descriptors at rest changes, or ever exceeds it by
#     more than the one file a snapshot has open while it writes;
#   - CPU time per frame grows by more than 50 % (CPU, not wall time: the
#     machine is shared; both are reported);
#   - the sliding window is wrong: a region or an alert while only the
#     no-rip clip has been in the window, no region at the end where the
#     rip is (within 4 px of a plain replay of the rip clip), or the
#     likelihood not over exactly 1800 frames;
#   - the Modbus client ever got no answer, or waited more than 1 s.
# Prints the figures (docs/reliability.md quotes them) and writes them to
# B/soak-HOURS.txt.
set -u
B=${1:-build}
HOURS=${2:-24}
. "$(dirname "$0")/../e2e/lib.sh"
T=$(mktemp -d)
PIDS=""
cleanup() {
    for p in $PIDS; do kill "$p" 2>/dev/null; done
    wait 2>/dev/null
    rm -rf "$T"
}
trap cleanup EXIT
[ -n "${SOAK_KEEP:-}" ] && trap "for p in \$PIDS; do kill \$p 2>/dev/null; done" EXIT
FPS=30
N=$(python3 -c "print(int(round($HOURS * 3600 * $FPS)))")
EDGE=3600 # 2 minutes of rip at each end
[ "$N" -ge $((3 * EDGE)) ] || { echo "soak: $HOURS h is too short (at least $((3 * EDGE)) frames)"; exit 2; }
MID=$((N - 2 * EDGE))
echo "soak: $HOURS h at $FPS frames/s = $N frames of 64x36 (rip $EDGE, no rip $MID, rip $EDGE) in $T"
for sc in one-rip no-rip; do
    "$B/ripwatch-synth" --scene $sc --seed 1 --width 64 --height 36 --fps $FPS --frames 300 \
        --altitude 12 --out "$T/$sc" >/dev/null || exit 1
done
# The paper's share of frames (fusion.mode = share): its window is exact (one
# bit plane a frame), which the window checks below count on; and a 10 s clip
# looped for hours is no stationary sea for the mean current (the loop's seam
# jumps every 10 s, and a bias of the loop's own never averages out).
SET=(--window 60 --set regions.min_area_px=20 --set fusion.speed_min=0.02 --set live.snapshot_s=1
     --set fusion.mode=share)
# where the rip is: a plain replay of the rip clip looped for the same 2 minutes
"$B/support/y4mloop" "$T/one-rip/video.y4m:$EDGE" |
    "$B/ripwatch" replay - "${SET[@]}" --out "$T/ref" --quiet 2>/dev/null
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
mkfifo "$T/stream"
"$B/support/y4mloop" "$T/one-rip/video.y4m:$EDGE" "$T/no-rip/video.y4m:$MID" "$T/one-rip/video.y4m:$EDGE" \
    --hold > "$T/stream" &
LOOP=$!
PIDS="$LOOP"
"$B/ripwatch" run --source - --out "$T/out" "${SET[@]}" --modbus "tcp:127.0.0.1:$PORT" \
    < "$T/stream" 2>"$T/run.log" &
RWP=$!
PIDS="$PIDS $RWP"
"$B/support/mbprobe" --port "tcp:127.0.0.1:$PORT" --poll "$T/poll.log" > "$T/poll.out" 2>&1 &
POLL=$!
PIDS="$PIDS $POLL"
t0=$(date +%s)
BUDGET=$((N / 1500 + 120)) # seconds: far more than a healthy run needs
echo "t frames rss_kb fds frame_ms frame_cpu_ms regions" > "$T/samples"
frames=0
while :; do
    sleep 1
    kill -0 $RWP 2>/dev/null || { echo "  ripwatch ended early: $(tail -2 "$T/run.log")"; break; }
    rss=$(awk '/^VmRSS/ {print $2}' /proc/$RWP/status 2>/dev/null)
    fds=$(ls /proc/$RWP/fd 2>/dev/null | wc -l)
    row=$(python3 -c "import json; d=json.load(open('$T/out/status.json')); print(d['frames'], d['frame_ms'], d['frame_cpu_ms'], d['regions'])" 2>/dev/null) || continue
    set -- $row
    frames=$1
    echo "$(($(date +%s) - t0)) $1 $rss $fds $2 $3 $4" >> "$T/samples"
    [ "$frames" -ge "$N" ] && break
    [ $(($(date +%s) - t0)) -gt $BUDGET ] && { echo "  soak: over its time budget of $BUDGET s"; break; }
done
wall=$(($(date +%s) - t0))
cp "$T/out/rips.json" "$T/final.json" 2>/dev/null
kill -TERM $POLL 2>/dev/null
wait $POLL
poll_rc=$?
kill -TERM $LOOP 2>/dev/null # end of stream: ripwatch writes its last snapshot and exits
wait $RWP
rw_rc=$?
wait $LOOP 2>/dev/null
check "ripwatch processed all $N frames and exited 0 at the end of the stream" \
    bash -c "[ $frames -ge $N ] && [ $rw_rc -eq 0 ] && grep -q 'end of stream after $N frames' '$T/run.log'"
python3 - "$T" "$N" "$EDGE" "$HOURS" "$wall" "$B/soak-$HOURS.txt" <<'PY'
import json, statistics, sys
T, N, EDGE, HOURS, wall, outp = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], int(sys.argv[5]), sys.argv[6]
rows = [l.split() for l in open(T + '/samples')][1:]
s = [dict(t=int(r[0]), frames=int(r[1]), rss=int(r[2]), fds=int(r[3]), ms=float(r[4]), cpu=float(r[5]), reg=int(r[6])) for r in rows if len(r) == 7]
busy = [x for x in s if x['ms'] > 0]
start = [x for x in busy if x['frames'] >= 0.05 * N][:5]
end = [x for x in busy if x['frames'] >= 0.8 * N][-5:]
fails = []
def med(v, k):
    return statistics.median(x[k] for x in v)
if len(start) < 2 or len(end) < 2:
    fails.append('too few samples (%d at the start, %d at the end)' % (len(start), len(end)))
    print('\n'.join('  FAIL: ' + f for f in fails)); sys.exit(1)
rss0, rss1 = med(start, 'rss'), med(end, 'rss')
tol = max(1024, 0.02 * rss0)
after = [x for x in s if x['frames'] >= start[0]['frames']]
peak = max(x['rss'] for x in after)
# a sample taken during a snapshot sees the file being written (and the
# directory scan) open: compare the idle counts, bound the busy ones
fd0, fd1 = min(x['fds'] for x in start), min(x['fds'] for x in end)
fdset = sorted(set(x['fds'] for x in after))
ms0, ms1 = med(start, 'ms'), med(end, 'ms')
# CPU per frame: the least over a fifth of the run at the start and at the
# end. A shared machine only ever adds time (other work, a slower phase of a
# virtual CPU, as seen for seconds at a time), so the minimum is the loop's
# own cost; a real growth (work that grows with the frames seen) raises it.
cstart = [x['cpu'] for x in busy if 0.05 * N <= x['frames'] <= 0.25 * N] or [x['cpu'] for x in start]
cend = [x['cpu'] for x in busy if x['frames'] >= 0.8 * N] or [x['cpu'] for x in end]
cpu0, cpu1 = min(cstart), min(cend)
# the window: only no-rip frames in it from EDGE + 1800 (+ 300 for the alert to clear) to N - EDGE
mid = [x for x in s if EDGE + 1800 + 300 <= x['frames'] <= N - EDGE]
mid_regions = [x for x in mid if x['reg'] > 0]
final = json.load(open(T + '/final.json'))
ref = json.load(open(T + '/ref/rips.json'))
def near(a, b):
    return abs(a['centroid_px'][0] - b['centroid_px'][0]) <= 4 and abs(a['centroid_px'][1] - b['centroid_px'][1]) <= 4
final_ok = final['regions'] and ref['regions'] and any(near(f, ref['regions'][0]) for f in final['regions'])
# the Modbus client's log: "t frames active state"
plog = [l.split() for l in open(T + '/poll.log')]
trace = [(int(r[1]), int(r[2])) for r in plog if len(r) == 4]
unans = [l for l in plog if len(l) > 1 and l[1] == 'unanswered:']
pout = dict(l.split() for l in open(T + '/poll.out') if len(l.split()) == 2)
early_alert = any(a >= 1 for f, a in trace if f <= EDGE + 300)
mid_alerts = [(f, a) for f, a in trace if EDGE + 1800 + 300 <= f <= N - EDGE and a > 0]
mid_seen = [(f, a) for f, a in trace if EDGE + 1800 + 300 <= f <= N - EDGE]
end_alert = trace and trace[-1][1] >= 1
lines = [
    'soak %s h: %d frames of 64x36 at 30 frames/s of stream, %d s wall (%.0f frames/s)' % (HOURS, N, wall, N / max(wall, 1)),
    'resident memory (VmRSS): %d kB at the start (%d frames), %d kB at the end (%d frames), peak %d kB after the start' % (rss0, start[0]['frames'], rss1, end[-1]['frames'], peak),
    'open descriptors: %d at the start, %d at the end (values seen: %s)' % (fd0, fd1, fdset),
    'processing per frame: %.4f ms wall (median) / %.4f ms CPU (least) at the start, %.4f ms wall / %.4f ms CPU at the end' % (ms0, cpu0, ms1, cpu1),
    'window: %d snapshots with only no-rip frames in the window, %d of them with a region; final: %d region(s), likelihood over %d frames' % (len(mid), len(mid_regions), len(final['regions']), final['likelihood_frames']),
    'modbus client: %s polls, %s answered, %s unanswered, longest gap %s s; active alerts early %s, in the middle %s (of %d readings), at the end %s' % (
        pout.get('polls'), pout.get('answered'), pout.get('unanswered'), pout.get('longest_gap_s'),
        'yes' if early_alert else 'no', len(mid_alerts), len(mid_seen), trace[-1][1] if trace else '?'),
]
checks = [
    ('resident memory flat: +%d kB end, +%d kB peak (limit %d kB)' % (rss1 - rss0, peak - rss0, tol), rss1 - rss0 <= tol and peak - rss0 <= tol),
    ('open descriptors flat: %d at the start, %d at the end, at most %d (one more while a snapshot file is open)' % (fd0, fd1, max(fdset)), fd1 == fd0 and max(fdset) <= fd0 + 1),
    ('CPU per frame flat: %.4f -> %.4f ms (limit +50 %%)' % (cpu0, cpu1), cpu1 <= 1.5 * cpu0),
    ('window forgets the early rip: no region in %d snapshots, no alert in %d readings' % (len(mid), len(mid_seen)), len(mid) >= 1 and not mid_regions and len(mid_seen) >= 1 and not mid_alerts),
    ('window reports the late rip where it is (final regions %s, replay %s)' % ([r['centroid_px'] for r in final['regions']], [r['centroid_px'] for r in ref['regions'][:1]]), bool(final_ok)),
    ('likelihood over exactly the 1800-frame window', final['likelihood_frames'] == 1800),
    ('alerts raised early and at the end over Modbus', early_alert and end_alert),
    ('the Modbus client always got an answer (%s polls, longest gap %s s)' % (pout.get('polls'), pout.get('longest_gap_s')),
     not unans and pout.get('unanswered') == '0' and float(pout.get('longest_gap_s', 9)) <= 1.0 and int(pout.get('answered', 0)) >= wall * 10),
]
open(outp, 'w').write('\n'.join(lines) + '\n')
for l in lines:
    print('  ' + l)
bad = 0
for name, ok in checks:
    print('  %s: %s' % ('ok' if ok else 'FAIL', name))
    bad += not ok
print('%d passed, %d failed' % (len(checks) - bad, bad))
sys.exit(1 if bad else 0)
PY
py=$?
check "soak figures within their limits" [ $py -eq 0 ]
check "the Modbus client exited 0 (every request answered)" [ $poll_rc -eq 0 ]
finish
