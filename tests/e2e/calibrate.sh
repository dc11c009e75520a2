#!/usr/bin/env bash
# calibrate.sh - ripwatch run's start-up calibration of the working size
# (a few seconds): on a Y4M pipe and a file of a 960x540 clip, the log line
# gives the time per frame at each size tried and the choice; the choice is
# a candidate, consistent with the times printed (the rule holds for the
# chosen one and fails for every larger one tried, the smallest when none
# fits); status.json and rips.json record it; the calibration's frames are
# the run's first (no frame lost); an explicit input.max_side, [run]
# calibrate = 0 and replay calibrate nothing; a reload keeps the calibrated
# size unless the file sets input.max_side. No check depends on how fast
# this machine is.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
"$B/ripwatch-synth" --scene one-rip --seed 3 --width 960 --height 540 --frames 24 \
    --out "$T/clip" >/dev/null

# consistent LOG OUT: the calibration line against the rule and the outputs;
# prints what it saw, fails with the reason.
cat > "$T/consistent.py" <<'PY'
import json, re, sys
log, out = open(sys.argv[1]).read(), sys.argv[2]
lines = [l for l in log.splitlines() if 'run: calibration (' in l]
if len(lines) != 1:
    sys.exit("%d calibration lines" % len(lines))
line = lines[0]
m = re.search(r'budget ([\d.]+) ms = (\d+) % of 1/([\d.]+) s\): (.*); (chose|none within the '
              r'budget: chose the smallest,) max_side (\d+) \((\d+)x(\d+)\)', line)
if not m:
    sys.exit("unparsed: " + line)
budget, tried_txt, fits = float(m.group(1)), m.group(4), m.group(5) == 'chose'
chosen, cw, ch = int(m.group(6)), int(m.group(7)), int(m.group(8))
# each size: its time per frame, ms (the push + one region update over the
# alerts.update_frames frames between updates)
parts = re.findall(r'max_side (\d+) \((\d+)x(\d+)\) ([\d.]+) ms \(([\d.]+) \+ ([\d.]+) / (\d+)\)',
                   tried_txt)
tried = [(int(a), int(b), int(c), float(d)) for a, b, c, d, _, _, _ in parts]
print("  budget %.2f ms; tried %s; chose %d (%dx%d)%s" %
      (budget, ", ".join("%d: %.2f ms" % (t[0], t[3]) for t in tried), chosen, cw, ch,
       "" if fits else " (none fits)"))
sizes = [t[0] for t in tried]
bad = []
if len(parts) != tried_txt.count('max_side'):
    bad.append("a size without its push and region update: " + tried_txt)
for a, _, _, d, push, reg, frames in parts:
    if int(frames) != 15 or not float(reg) > 0 or \
            abs(float(push) + float(reg) / int(frames) - float(d)) > 0.011:
        bad.append("max_side %s: %s ms is not %s + %s / %s (the default 15 frames, a region "
                   "update that took time)" % (a, d, push, reg, frames))
if not set(sizes) <= {960, 720, 480, 360, 240} or sizes != sorted(sizes, reverse=True):
    bad.append("tried sizes %s: not candidates, largest first" % sizes)
if chosen not in sizes or chosen != sizes[-1]:
    bad.append("the chosen %d is not the last tried" % chosen)
for s, w, h, ms in tried:
    if s > chosen and ms <= budget:
        bad.append("%d fits (%.2f <= %.2f) but is larger than the chosen" % (s, ms, budget))
    if s == chosen and fits != (ms <= budget):
        bad.append("the chosen %d: %.2f ms against %.2f ms, yet fits=%s" % (s, ms, budget, fits))
    if s == chosen and not fits and s != min(sizes):
        bad.append("none fits but %d is not the smallest" % s)
if [t for t in tried if t[0] == chosen][0][1:3] != (cw, ch):
    bad.append("the chosen size's working size differs from its try")
st, rj = json.load(open(out + '/status.json')), json.load(open(out + '/rips.json'))
for name, d in (('status.json', st), ('rips.json', rj)):
    wk = d['working']
    c = wk.get('calibration') or {}
    if (wk['width'], wk['height'], wk['max_side'], wk['chosen']) != (cw, ch, chosen, 'calibration'):
        bad.append("%s working %s" % (name, wk))
    if [t['max_side'] for t in c.get('tried', [])] != sizes or c.get('fits') != fits or \
            abs(c.get('budget_ms', -1) - budget) > 0.01:
        bad.append("%s calibration %s" % (name, c))
    for t, (_, _, _, d, push, reg, _) in zip(c.get('tried', []), parts):
        if abs(t.get('ms', -1) - float(d)) > 0.006 or abs(t.get('push_ms', -1) - float(push)) > 0.006 \
                or abs(t.get('region_update_ms', -1) - float(reg)) > 0.006:
            bad.append("%s: try %s against the log's %s + %s" % (name, t, push, reg))
if rj['parameters']['input']['max_side'] != chosen:
    bad.append("rips.json's parameters say max_side %s" % rj['parameters']['input']['max_side'])
if bad:
    sys.exit("; ".join(bad))
PY
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

# 1. A Y4M pipe at the clip's own rate (15 fps: a 46.7 ms budget).
cat "$T/clip/video.y4m" | "$B/ripwatch" run --source - --out "$T/p" 2>"$T/p.log"
check "pipe: run ends with status 0" [ $? -eq 0 ]
check "pipe: one calibration line, its choice consistent with its times and recorded" \
    python3 "$T/consistent.py" "$T/p.log" "$T/p"
check "pipe: the calibration's frames are the run's first: all 24 processed" \
    [ "$(json "$T/p/rips.json" "d['input']['frames']")" = 24 ]
check "pipe: the start line's working size is the chosen one" \
    grep -qE "working $(json "$T/p/status.json" "'%dx%d' % (d['working']['width'], d['working']['height'])")," "$T/p.log"
#    and every size from 960 down on the pipe's frames (a budget none meets)
cat "$T/clip/video.y4m" | "$B/ripwatch" run --source - --out "$T/q" --set run.calibrate_max_side=960 \
    --set run.calibrate_fps=1000 2>"$T/q.log"
check "pipe, calibrate_max_side 960, 1000 fps: consistent and recorded, five sizes tried, all 24 frames processed" \
    bash -c 'python3 "$1" "$2/q.log" "$2/q" && grep -qE "max_side 960 .*max_side 720 .*max_side 480 .*max_side 360 .*max_side 240" "$2/q.log" &&
             [ "$(python3 -c "import json; print(json.load(open(\"$2/q/rips.json\"))[\"input\"][\"frames\"])")" = 24 ]' _ "$T/consistent.py" "$T"

# 2. A budget nothing meets (1000 frames/s, 70 %: 0.7 ms): every candidate
#    from the default's largest (480, the size the detection is evaluated at)
#    down is tried, the smallest is chosen, and the line says so as a
#    warning; with calibrate_max_side 960, every one from 960.
"$B/ripwatch" run --source "$T/clip/video.y4m" --out "$T/f" --set run.calibrate_fps=1000 \
    2>"$T/f.log"
check "file, 1000 fps: run ends with status 0" [ $? -eq 0 ]
check "file, 1000 fps: consistent and recorded" python3 "$T/consistent.py" "$T/f.log" "$T/f"
check "file, 1000 fps: 480 tried first (the default), then 360 and 240, the smallest chosen, as a warning" \
    grep -qE "warning: run: calibration .*\): max_side 480 \(480x270\) [0-9.]+ ms \([^)]*\), max_side 360 .*max_side 240 .*none within the budget: chose the smallest, max_side 240 \(240x135\)" "$T/f.log"
"$B/ripwatch" run --source "$T/clip/video.y4m" --out "$T/g" --set run.calibrate_fps=1000 \
    --set run.calibrate_max_side=960 2>"$T/g.log"
check "file, 1000 fps, calibrate_max_side 960: consistent and recorded" \
    python3 "$T/consistent.py" "$T/g.log" "$T/g"
check "file, 1000 fps, calibrate_max_side 960: every candidate tried, the smallest chosen" \
    grep -qE "warning: run: calibration .*max_side 960 .*max_side 720 .*max_side 480 .*max_side 360 .*max_side 240 .*none within the budget: chose the smallest, max_side 240 \(240x135\)" "$T/g.log"

# 3. A bound: calibrate_max_side 500 tries 500 first, never 720 or 960.
"$B/ripwatch" run --source "$T/clip/video.y4m" --out "$T/m" --set run.calibrate_max_side=500 \
    --set run.calibrate_fps=1000 2>"$T/m.log"
check "calibrate_max_side 500: 500 is the first tried, nothing larger" \
    grep -qE "calibration .*\): max_side 500 \(500x281\) [0-9.]+ ms \([^)]*\), max_side 480 " "$T/m.log"

# 4. input.max_side set (on the command line, or in the file even at its
#    default's value): no calibration, the size obeyed.
"$B/ripwatch" run --source "$T/clip/video.y4m" --out "$T/x" --set input.max_side=720 2>"$T/x.log"
check "--set input.max_side=720: no calibration line" bash -c "! grep -q calibration '$T/x.log'"
check "--set input.max_side=720: working 720x405, recorded as configured" \
    [ "$(json "$T/x/status.json" "d['working']")" = "{'width': 720, 'height': 405, 'max_side': 720, 'chosen': 'config'}" ]
printf '[input]\nmax_side = 480\n' > "$T/c.ini"
"$B/ripwatch" run --config "$T/c.ini" --source "$T/clip/video.y4m" --out "$T/y" 2>"$T/y.log"
check "max_side = 480 in the file: no calibration, working 480x270" \
    bash -c "! grep -q calibration '$T/y.log' && grep -q 'working 480x270,' '$T/y.log'"

# 5. [run] calibrate = 0: the default working size, no calibration.
"$B/ripwatch" run --source "$T/clip/video.y4m" --out "$T/o" --set run.calibrate=0 2>"$T/o.log"
check "run.calibrate=0: no calibration line, working 480x270 (input.max_side's default)" \
    bash -c "! grep -q calibration '$T/o.log' && grep -q 'working 480x270,' '$T/o.log'"

# 6. replay is never calibrated.
"$B/ripwatch" replay "$T/clip/video.y4m" --no-srt --out "$T/r" 2>"$T/r.log"
check "replay: no calibration, rips.json's working as configured" \
    bash -c "! grep -q calibration '$T/r.log' && [ \"\$(python3 -c \"import json; print(json.load(open('$T/r/rips.json'))['working'])\")\" = \"{'width': 480, 'height': 270, 'max_side': 480, 'chosen': 'config'}\" ]"
# 7. A reload keeps the calibrated size (720: calibrate_max_side 720 at a
#    2 frames/s budget, which it meets, not the default 480); a file that
#    sets input.max_side applies its size (and status.json no longer says
#    calibration).
cat > "$T/feed.py" <<'PY'
import sys, time
data = open(sys.argv[1], 'rb').read()
head, body = data.split(b'\n', 1)
n = 6 + 960 * 540 * 3 // 2
frames = [body[i:i + n] for i in range(0, len(body), n)]
out = sys.stdout.buffer
try:
    out.write(head + b'\n')
    for k in range(int(sys.argv[2])):
        out.write(frames[k % len(frames)])
        out.flush()
        time.sleep(1 / 30)
except BrokenPipeError:
    pass
PY
st() { python3 -c "import json,sys; w=json.load(open(sys.argv[1]))['working']; print(w['width'], w['chosen'])" "$T/h/status.json" 2>/dev/null; }
printf '[fusion]\nwindow_s = 30\n' > "$T/h.ini"
python3 "$T/feed.py" "$T/clip/video.y4m" 600 |
    "$B/ripwatch" run --config "$T/h.ini" --source - --out "$T/h" --set live.snapshot_s=0.2 \
        --set run.calibrate_max_side=720 --set run.calibrate_fps=2 2>"$T/h.log" &
RUN=$!
trap 'kill $RUN 2>/dev/null; rm -rf "$T"' EXIT
wait_for "$T/h.log" "run: calibration (" 20
sleep 1
before=$(st)
printf '[fusion]\nwindow_s = 20\n' > "$T/h.ini"
kill -HUP $RUN
wait_for "$T/h.log" "pipeline rebuilt" 10
sleep 1
kept=$(st)
printf '[fusion]\nwindow_s = 20\n[input]\nmax_side = 240\n' > "$T/h.ini"
kill -HUP $RUN
for _ in $(seq 50); do [ "$(st)" = "240 config" ] && break; sleep 0.1; done
set_=$(st)
kill -TERM $RUN
wait $RUN
echo "  reloads: working $before, after a window change $kept, after max_side = 240 $set_"
reload_ok() { [ "$before" = "720 calibration" ] && [ "$kept" = "$before" ] &&
    [ "$set_" = "240 config" ]; }
check "reload: the calibrated size is kept, max_side in the file is applied" reload_ok
finish
