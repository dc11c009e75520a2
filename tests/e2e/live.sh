#!/usr/bin/env bash
# live.sh - `ripwatch run` fed by a Y4M stream on standard input, for a
# bounded time (about 20 s): the sliding window forgets a rip the stream
# stops showing; SIGTERM leaves complete outputs; SIGHUP with a broken file
# keeps the old configuration and a good one is applied; the systemd
# notifications arrive on NOTIFY_SOCKET; a missing camera is retried
# without flooding the log; the last status.json of a run says how it
# ended (a stream's end, a read error, a signal, --max-frames) and why.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
PIDS=""
trap 'for p in $PIDS; do kill $p 2>/dev/null; done; rm -rf "$T"' EXIT
echo "live mode end to end in $T"

json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

"$B/ripwatch-synth" --scene one-rip --seed 7 --out "$T/one" >/dev/null
"$B/ripwatch-synth" --scene no-rip --seed 5 --out "$T/none" >/dev/null

# feed.py FPS REPEAT CLIP...: one Y4M stream (the first clip's header, then
# every clip's frames, REPEAT times) paced at FPS frames per second.
cat > "$T/feed.py" <<'PY'
import sys, time
fps, rep, clips = float(sys.argv[1]), int(sys.argv[2]), sys.argv[3:]
out = sys.stdout.buffer
def frames(path):
    data = open(path, 'rb').read()
    head, body = data.split(b'\n', 1)
    parts = head.split()
    w = int([p for p in parts if p.startswith(b'W')][0][1:])
    h = int([p for p in parts if p.startswith(b'H')][0][1:])
    n = 6 + w * h + 2 * ((w + 1) // 2) * ((h + 1) // 2)
    return head, [body[i:i + n] for i in range(0, len(body), n)]
head = None
seq = []
for c in clips:
    hd, fr = frames(c)
    head = head or hd
    seq += fr
try:
    out.write(head + b'\n')
    t0 = time.monotonic()
    k = 0
    for _ in range(rep):
        for f in seq:
            out.write(f)
            out.flush()
            k += 1
            d = t0 + k / fps - time.monotonic()
            if d > 0:
                time.sleep(d)
except BrokenPipeError:
    pass
PY
# watch.py FILE SECONDS: poll a snapshot; print "frames regions largest_area" per change.
cat > "$T/watch.py" <<'PY'
import json, sys, time
path, until = sys.argv[1], time.monotonic() + float(sys.argv[2])
last = None
while time.monotonic() < until:
    try:
        d = json.load(open(path))
        row = (d['input']['frames'], len(d['regions']),
               max([r['area_px'] for r in d['regions']] or [0]))
        if row != last:
            print(*row, flush=True)
            last = row
    except (OSError, ValueError, KeyError):
        pass
    time.sleep(0.03)
PY

# 1. The window forgets: 150 frames with a rip, then 150 without, window 6 s
#    (90 frames at the stream's 15 fps) < the 10 s without. With the paper's
#    share of frames, whose window holds every frame's hits exactly (the mean
#    current has evidence only after fusion.min_watch_s, 10 s: the rip's
#    whole clip).
python3 "$T/feed.py" 100 1 "$T/one/video.y4m" "$T/none/video.y4m" |
    "$B/ripwatch" run --source - --out "$T/w" --window 6 --set live.snapshot_s=0.2 \
        --set fusion.mode=share 2>"$T/w.log" &
RUN=$!
python3 "$T/watch.py" "$T/w/rips.json" 12 > "$T/w.rows" &
WATCH=$!
PIDS="$RUN $WATCH"
wait $RUN
st=$?
kill $WATCH 2>/dev/null
wait $WATCH 2>/dev/null
check "run on a stream ends at its end with status 0" [ $st -eq 0 ]
echo "  snapshots (frames regions largest): $(tr '\n' ';' < "$T/w.rows")"
early=$(awk '$1 >= 60 && $1 <= 150 && $2 > 0 && $3 >= 2000' "$T/w.rows" | head -1)
check "an early snapshot (frame 60..150) shows the rip" [ -n "$early" ]
nf=$(json "$T/w/rips.json" "d['input']['frames']")
nr=$(json "$T/w/rips.json" "len(d['regions'])")
lf=$(json "$T/w/rips.json" "d['likelihood_frames']")
echo "  final snapshot: $nf frames, $nr regions, likelihood over $lf frames"
check "final snapshot after all 300 frames" [ "$nf" -eq 300 ]
check "final snapshot has no region (the window forgot the rip)" [ "$nr" -eq 0 ]
check "final likelihood over the 90-frame window" [ "$lf" -eq 90 ]
check "one log line per event, with a level" \
    bash -c "! grep -vqE '^ripwatch: (error|warning|info|debug): ' '$T/w.log'"
st_end=$(json "$T/w/status.json" "d['state'], d['reason'], d['error'], d['frames']")
echo "  last status.json: $st_end"
check "the stream's end: the last status.json says ended, and why" \
    [ "$st_end" = "('ended', 'end of stream after 300 frames', None, 300)" ]
check "... as the log line does" grep -q "info: -: end of stream after 300 frames" "$T/w.log"

# 2. SIGTERM mid-stream leaves complete outputs.
python3 "$T/feed.py" 60 20 "$T/one/video.y4m" |
    "$B/ripwatch" run --source - --out "$T/s" --window 4 --set live.snapshot_s=0.5 2>"$T/s.log" &
RUN=$!
PIDS="$RUN"
sleep 2.5
kill -TERM $RUN
wait $RUN
st=$?
check "SIGTERM: status 0" [ $st -eq 0 ]
check "SIGTERM: stop logged" grep -q "stopped by a signal" "$T/s.log"
python3 - "$T/s" <<'PY'
import json, os, sys
d = sys.argv[1]
r = json.load(open(os.path.join(d, 'rips.json')))
s = json.load(open(os.path.join(d, 'status.json')))
raw = open(os.path.join(d, 'likelihood.pgm'), 'rb').read()
p = raw.split(maxsplit=4)
w, h = int(p[1]), int(p[2])
png = open(os.path.join(d, 'heatmap.png'), 'rb').read()
ok = (raw[:2] == b'P5' and len(raw) >= w * h and (w, h) == (480, 270) and
      png[:8] == b'\x89PNG\r\n\x1a\n' and png[-8:-4] == b'IEND' and
      r['input']['frames'] == s['frames'] > 0 and
      not [f for f in os.listdir(d) if 'tmp' in f])
print("  after SIGTERM: %d frames, %d regions, files %s" %
      (s['frames'], len(r['regions']), sorted(os.listdir(d))))
sys.exit(0 if ok else 1)
PY
check "SIGTERM: likelihood.pgm, heatmap.png, rips.json, status.json complete, no temporaries" [ $? -eq 0 ]
check "SIGTERM: the last status.json says stopped by a signal" \
    [ "$(json "$T/s/status.json" "d['state'], d['reason']")" = "('stopped', 'stopped by a signal')" ]

# 3. SIGHUP: a broken file is refused (old kept), a good one applied; the
#    systemd notifications (READY, WATCHDOG, RELOADING, STOPPING) arrive.
cat > "$T/good.conf" <<'CONF'
[fusion]
window_s = 4
[live]
snapshot_s = 0.2
[regions]
threshold = 0.5
CONF
cat > "$T/sock.py" <<'PY'
import socket, sys, time
s = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
s.bind(sys.argv[1])
s.settimeout(0.2)
until = time.monotonic() + float(sys.argv[2])
with open(sys.argv[3], 'w') as f:
    while time.monotonic() < until:
        try:
            f.write(s.recv(4096).decode() + '\n')
            f.flush()
        except socket.timeout:
            pass
PY
python3 "$T/sock.py" "$T/notify.sock" 14 "$T/notify.log" &
SOCK=$!
sleep 0.3
python3 "$T/feed.py" 60 20 "$T/one/video.y4m" |
    NOTIFY_SOCKET="$T/notify.sock" WATCHDOG_USEC=400000 \
    "$B/ripwatch" run --config "$T/good.conf" --source - --out "$T/h" 2>"$T/h.log" &
RUN=$!
PIDS="$RUN $SOCK"
sleep 1.5
thr() { json "$T/h/rips.json" "d['parameters']['regions']['threshold']"; }
t_before=$(thr)
cp "$T/good.conf" "$T/saved.conf"
printf '[regions]\nthreshold = banana\n' > "$T/good.conf"
kill -HUP $RUN
sleep 1
t_broken=$(thr)
check "SIGHUP with a broken file: refused in the log" grep -q "reload refused" "$T/h.log"
check "SIGHUP with a broken file: still running" kill -0 $RUN
check "SIGHUP with a broken file: old threshold kept ($t_before -> $t_broken)" [ "$t_broken" = 0.5 ]
sed 's/threshold = 0.5/threshold = 0.55/' "$T/saved.conf" > "$T/good.conf"
kill -HUP $RUN
sleep 1
t_good=$(thr)
check "SIGHUP with a good file: new threshold applied ($t_good)" [ "$t_good" = 0.55 ]
check "SIGHUP with a good file: applied in place" grep -q "applied in place" "$T/h.log"
sed -i 's/window_s = 4/window_s = 3/' "$T/good.conf"
kill -HUP $RUN
sleep 1
check "SIGHUP with a new window: pipeline rebuilt and logged" grep -q "pipeline rebuilt" "$T/h.log"
wf=$(json "$T/h/status.json" "d['window_frames']")
check "SIGHUP with a new window: 45-frame window in force ($wf)" [ "$wf" -eq 45 ]
kill -TERM $RUN
wait $RUN
check "SIGHUP run: status 0 after SIGTERM" [ $? -eq 0 ]
sleep 0.5
kill $SOCK 2>/dev/null
wait $SOCK 2>/dev/null
echo "  notifications: $(sort "$T/notify.log" | cut -c1-20 | uniq -c | tr -s ' ' | tr '\n' ';')"
for m in READY=1 WATCHDOG=1 RELOADING=1 STOPPING=1 STATUS=; do
    check "sd_notify: $m received" grep -q "^$m" "$T/notify.log"
done
nwd=$(grep -c '^WATCHDOG=1' "$T/notify.log")
check "sd_notify: watchdog kept at half of 0.4 s ($nwd pings)" [ "$nwd" -ge 8 ]

# 4. A missing camera: retried with back-off, logged without a flood, and
#    libcamera with no camera says so.
"$B/ripwatch" run --source v4l2:/dev/ripwatch-no-such-video --out "$T/m" --duration 2.5 \
    2>"$T/m.log"
st=$?
nl=$(grep -c "cannot open" "$T/m.log")
echo "  missing camera: $(head -1 "$T/m.log")"
check "missing V4L2 device: named with a hint, status 1" \
    bash -c "[ $st -eq 1 ] && grep -q 'ripwatch-no-such-video: cannot open: No such file or directory (no such device' '$T/m.log'"
check "missing V4L2 device: retried but logged once ($nl lines)" [ "$nl" -eq 1 ]
"$B/ripwatch" run --source libcamera:0 --out "$T/l" --duration 1 2>"$T/l.log"
echo "  libcamera: $(head -1 "$T/l.log")"
check "libcamera without a camera: says so" grep -qE "no camera found|built without libcamera" "$T/l.log"

# 5. Finite sources: a file read to its end, a file cut mid-frame, --max-frames,
#    the real image sequence numbered from 2000 (no frame rate: assumed, and said).
"$B/ripwatch" run --source "${RW_DATA:-tests/data}/real/cinderpe1t-nadir/gimbal0_%04d.jpg" --out "$T/q" \
    2>"$T/q.log"
st=$?
check "an image sequence from 2000: status 0, 11 frames, start_number 2000, ended; the log says the rate was assumed" \
    bash -c "[ $st -eq 0 ] && grep -q 'at 30 fps (assumed: the source states no frame rate; --fps sets it)' '$T/q.log' && [ \"\$(python3 -c \"import json; r=json.load(open('$T/q/rips.json'))['input']; s=json.load(open('$T/q/status.json')); print(r['frames'], r['start_number'], r['fps_source'], s['state'])\")\" = '11 2000 default ended' ]"
"$B/ripwatch" run --source "$T/none/video.y4m" --out "$T/f" --set live.snapshot_s=0.2 2>"$T/f.log"
st=$?
check "a file read to its end: status 0, the last status.json says ended (end of stream), no error" \
    bash -c "[ $st -eq 0 ] && [ \"\$(python3 -c \"import json; d=json.load(open('$T/f/status.json')); print(d['state'], '|', d['reason'], '|', d['error'], d['frames'])\")\" = 'ended | end of stream after 150 frames | None 150' ]"
head -c $(( $(stat -c %s "$T/none/video.y4m") / 2 )) "$T/none/video.y4m" > "$T/cut.y4m"
"$B/ripwatch" run --source "$T/cut.y4m" --out "$T/c" --set live.snapshot_s=0.2 2>"$T/c.log"
st=$?
echo "  cut file: $(grep error "$T/c.log" | head -1)"
python3 - "$T/c" <<'PY'
import json, sys
s = json.load(open(sys.argv[1] + '/status.json'))
r = json.load(open(sys.argv[1] + '/rips.json'))
print("  cut file, last status.json: %s / %s / %s" % (s['state'], s['reason'], s['error']))
sys.exit(0 if s['state'] == 'ended' and s['reason'] == 'read error after %d frames' % s['frames']
         and 'cut.y4m: frame %d: file ends in the middle of the frame' % (s['frames'] + 1) in s['error']
         and r['input']['complete'] is False and r['input']['error'] == s['error'] else 1)
PY
check "a file cut mid-frame: status 1, the last status.json says ended by the read error, rips.json incomplete" \
    bash -c "[ $? -eq 0 ] && [ $st -eq 1 ]"
"$B/ripwatch" run --source "$T/none/video.y4m" --out "$T/mf" --max-frames 40 2>/dev/null
check "--max-frames: the last status.json says stopped, and why" \
    [ "$(json "$T/mf/status.json" "d['state'], d['reason'], d['frames']")" = "('stopped', '--max-frames 40 reached', 40)" ]

finish
