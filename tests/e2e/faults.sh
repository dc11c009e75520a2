#!/usr/bin/env bash
# faults.sh - what a user gets when the world fails under ripwatch: the
# message (one line naming the file or device), the exit status, the
# recovery, and that the outputs of before the fault are complete and
# readable and that no half-written file ever replaces a good one.
#
# Most faults are injected at the system-call boundary by
# build/fault_inject.so (tests/support/fault_inject.c, LD_PRELOAD): it
# SIMULATES the operating system failing a read, write, fsync, rename,
# open, mkdir or allocation with a chosen errno (a full disk, a failing
# drive, memory exhausted), because this machine cannot make those happen
# for real without root. The rest is real: truncated and mis-sized videos,
# SIGKILL, a serial link (socat pty pair) frozen with SIGSTOP.
# Covered elsewhere, not repeated here: a camera that disappears, stalls and
# returns (build/tests/test_v4l2: simulated V4L2 device), a serial line that
# drops or sends garbage and out-of-range Modbus writes (tests/e2e/modbus.sh),
# SIGTERM and SIGHUP in live mode (tests/e2e/live.sh). docs/reliability.md
# lists them all.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
PIDS=""
cleanup() {
    for p in $PIDS; do kill -CONT "$p" 2>/dev/null; kill "$p" 2>/dev/null; done
    wait 2>/dev/null
    rm -rf "$T"
}
trap cleanup EXIT
echo "faults end to end in $T"
FI="$PWD/$B/fault_inject.so"
RW="$PWD/$B/ripwatch"
[ -e "$FI" ] || { echo "  FAIL: $FI missing (make $B/fault_inject.so)"; exit 1; }

# inject SPEC CMD...: run CMD (at most 60 s) with the injector and RW_FAULT=SPEC;
# only CMD itself is preloaded (not timeout, not a shell).
inject() {
    local spec=$1
    shift
    timeout 60 bash -c 'export RW_FAULT="$1" RW_FAULT_LOG="$2" LD_PRELOAD="$3"; shift 3; exec "$@"' \
        _ "$spec" "$T/fault.log" "$FI" "$@"
}
# outputs_ok DIR W H [FRAMES]: every output present is complete and
# parseable (PGM header and exact size; PNG chunks with good CRCs, IHDR
# size, IDAT inflating to the image, IEND last; the JSON files load), no
# temporary is left; prints what it saw. FRAMES: rips.json's frame count.
cat > "$T/outputs_ok.py" <<'PY'
import json, os, struct, sys, zlib
d, W, H = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
frames = int(sys.argv[4]) if len(sys.argv) > 4 else None
bad = []
def pgm(p):
    raw = open(p, 'rb').read()
    parts = raw.split(maxsplit=4)
    if parts[0] != b'P5' or (int(parts[1]), int(parts[2]), int(parts[3])) != (W, H, 255):
        return 'bad header %r' % parts[:4]
    if len(parts[4]) != W * H:
        return 'body %d bytes, expected %d' % (len(parts[4]), W * H)
def png(p):
    b = open(p, 'rb').read()
    if b[:8] != b'\x89PNG\r\n\x1a\n':
        return 'no PNG signature'
    pos, idat, last, ihdr = 8, b'', None, None
    while pos < len(b):
        if pos + 12 > len(b):
            return 'cut chunk'
        n, t = struct.unpack('>I4s', b[pos:pos + 8])
        data = b[pos + 8:pos + 8 + n]
        if len(data) != n or struct.unpack('>I', b[pos + 8 + n:pos + 12 + n])[0] != zlib.crc32(t + data):
            return 'chunk %r cut or bad CRC' % t
        if t == b'IHDR':
            ihdr = struct.unpack('>II', data[:8])
        if t == b'IDAT':
            idat += data
        last, pos = t, pos + 12 + n
    if last != b'IEND' or ihdr != (W, H):
        return 'last chunk %r, size %r' % (last, ihdr)
    if len(zlib.decompress(idat)) != H * (1 + 3 * W):
        return 'image data of the wrong size'
def js(p):
    d = json.load(open(p))
    if p.endswith('rips.json'):
        if (d['input']['width'], d['input']['height']) != (W, H):
            return 'input size %r' % ((d['input']['width'], d['input']['height']),)
        if frames is not None and d['input']['frames'] != frames:
            return '%d frames, expected %d' % (d['input']['frames'], frames)
        assert isinstance(d['regions'], list)
seen = []
for f in sorted(os.listdir(d)):
    p = os.path.join(d, f)
    if '.tmp.' in f:
        bad.append(f + ': temporary left')
        continue
    check = {'.pgm': pgm, '.png': png, '.json': js, '.geojson': js}.get(os.path.splitext(f)[1])
    if not check:
        continue
    try:
        why = check(p)
    except Exception as e:
        why = '%s: %s' % (type(e).__name__, e)
    if why:
        bad.append('%s: %s' % (f, why))
    seen.append(f)
print('    %s: %s%s' % (os.path.basename(d), ' '.join(seen) or 'no files', ''.join('\n    BAD ' + b for b in bad)))
sys.exit(1 if bad else 0)
PY
outputs_ok() { python3 "$T/outputs_ok.py" "$@"; }
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
# same_files A B: the output files of A and B byte for byte
same_files() {
    for f in likelihood.pgm glare.pgm heatmap.png current.png drifters.png timex.png rips.json rips.geojson; do
        [ -e "$1/$f" ] || [ -e "$2/$f" ] || continue
        cmp -s "$1/$f" "$2/$f" || { echo "    $f differs"; return 1; }
    done
}
# the regions of two rips.json, the input part aside
same_regions() {
    python3 - "$1" "$2" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
sys.exit(0 if a['regions'] == b['regions'] and len(a['regions']) > 0 else 1)
PY
}
one_line() { # LOG PATTERN: exactly one line matches, and it names the thing
    [ "$(grep -cE "$2" "$1")" -eq 1 ]
}

"$B/ripwatch-synth" --scene one-rip --seed 7 --frames 40 --out "$T/c" >/dev/null
CLIP="$T/c/video.y4m"
# The 40-frame clip is read with the share of frames, which holds regions
# after a few frames, so that the outputs to keep or compare are not empty
# (the mean current has evidence only after fusion.min_watch_s, 10 s).
POSE="$T/c/pose_share.ini"
{ cat "$T/c/pose.ini"; printf '\n[fusion]\nmode = share\n'; } > "$POSE"
FRAME=$((6 + 480 * 270 * 3 / 2))
mkfifo "$T/tiny.fifo"
HDR=$(($(head -1 "$CLIP" | wc -c)))

# ---- 1. The video: truncated mid-frame, a read error, wrong frame sizes ----
head -c $((HDR + 20 * FRAME + FRAME / 2)) "$CLIP" > "$T/trunc.y4m"
"$RW" replay "$T/trunc.y4m" --config "$POSE" --no-srt --out "$T/trunc" --quiet 2>"$T/trunc.log"
rc=$?
"$RW" replay "$CLIP" --config "$POSE" --no-srt --max-frames 20 --out "$T/first20" --quiet 2>/dev/null
echo "  truncated: $(head -1 "$T/trunc.log")"
check "video truncated mid-frame: exit 3, one line naming the file, the frame and the bytes" \
    bash -c "[ $rc -eq 3 ] && grep -qE '^ripwatch: .*trunc.y4m: frame 21: file ends in the middle of the frame \(got [0-9]+ of 194400 bytes\)$' '$T/trunc.log'"
check "video truncated: the 20 frames before are in complete outputs" outputs_ok "$T/trunc" 480 270 20
check "video truncated: likelihood.pgm and heatmap.png = those of a clean 20-frame run" \
    bash -c "cmp -s '$T/trunc/likelihood.pgm' '$T/first20/likelihood.pgm' && cmp -s '$T/trunc/heatmap.png' '$T/first20/heatmap.png'"
check "video truncated: rips.json keeps the regions found (= the clean run's), marked incomplete" \
    bash -c "$(declare -f same_regions); same_regions '$T/trunc/rips.json' '$T/first20/rips.json' && [ \"\$(python3 -c \"import json; d=json.load(open('$T/trunc/rips.json')); print(d['input']['complete'], d['input']['error'] is not None)\")\" = 'False True' ]"

# a read error from the drive (EIO), simulated after 12 reads of the video
inject "read:EIO:path=video.y4m:after=12" "$RW" replay "$CLIP" --config "$POSE" --no-srt \
    --out "$T/eio" --quiet 2>"$T/eio.log"
rc=$?
echo "  read error: $(head -1 "$T/eio.log")"
K=$(sed -nE 's/.*video.y4m: frame ([0-9]+): read error.*/\1/p' "$T/eio.log" | head -1)
check "read error (EIO): exit 3, one line naming the file, the frame and the error" \
    bash -c "[ $rc -eq 3 ] && [ -n '$K' ] && one_line() { [ \"\$(grep -cE \"\$2\" \"\$1\")\" -eq 1 ]; }; one_line '$T/eio.log' 'video.y4m: frame [0-9]+: read error: Input/output error$'"
"$RW" replay "$CLIP" --config "$POSE" --no-srt --max-frames $((${K:-2} - 1)) --out "$T/beforeK" --quiet 2>/dev/null
check "read error: outputs of the $((${K:-2} - 1)) frames before it, complete and = a clean run's" \
    bash -c "python3 '$T/outputs_ok.py' '$T/eio' 480 270 $((${K:-2} - 1)) && cmp -s '$T/eio/likelihood.pgm' '$T/beforeK/likelihood.pgm'"

# frames shorter / longer than the header says (size mismatch inside the file)
python3 - "$CLIP" "$T" <<'PY'
import sys
d = open(sys.argv[1], 'rb').read()
head, body = d.split(b'\n', 1)
n = 6 + 480 * 270 * 3 // 2
fr = [body[i:i + n] for i in range(0, len(body), n)]
open(sys.argv[2] + '/short.y4m', 'wb').write(head + b'\n' + b''.join(fr[:20]) + b''.join(f[:-1000] for f in fr[20:]))
open(sys.argv[2] + '/long.y4m', 'wb').write(head + b'\n' + b''.join(fr[:20]) + b''.join(f + b'\x80' * 480 for f in fr[20:]))
PY
for k in short long; do
    "$RW" replay "$T/$k.y4m" --out "$T/$k" --quiet 2>"$T/$k.log"
    rc=$?
    check "frames $k""er than the header: exit 3, one line naming the file and the frame" \
        bash -c "[ $rc -eq 3 ] && [ \$(grep -cE '$k.y4m: frame 22: bad frame marker .*size or colour space does not match' '$T/$k.log') -eq 1 ]"
    check "frames $k""er than the header: outputs of the frames before, complete" outputs_ok "$T/$k" 480 270 21
done
echo "  wrong size: $(head -1 "$T/short.log")"
# the same in live mode: the stream ends with status 1 and a last snapshot
"$RW" run --source "$T/short.y4m" --out "$T/shortrun" 2>"$T/shortrun.log"
rc=$?
check "live mode, mis-sized frame: status 1, the error logged once, a complete last snapshot" \
    bash -c "[ $rc -eq 1 ] && [ \$(grep -c 'error: .*short.y4m: frame 22: bad frame marker' '$T/shortrun.log') -eq 1 ] && python3 '$T/outputs_ok.py' '$T/shortrun' 480 270 21"
# a saved lookup table for another frame size
"$B/ripwatch-lut" --config "$POSE" --out "$T/c.lut" >/dev/null 2>&1
"$B/ripwatch-synth" --scene one-rip --seed 7 --frames 10 --width 320 --height 180 --out "$T/small" >/dev/null
"$RW" replay "$T/small/video.y4m" --lut "$T/c.lut" --out "$T/lut" --quiet 2>"$T/lut.log"
rc=$?
echo "  table for another size: $(cat "$T/lut.log")"
check "lookup table of another frame size: exit 1, one line naming the table and both sizes" \
    bash -c "[ $rc -eq 1 ] && [ \$(wc -l < '$T/lut.log') -eq 1 ] && grep -q 'c.lut: table is for 480x270 frames, the video gives 320x180' '$T/lut.log'"
"$RW" run --source "$T/small/video.y4m" --lut "$T/c.lut" --out "$T/lutrun" 2>"$T/lutrun.log"
check "... in live mode: status 2, the same line" \
    bash -c "[ $? -eq 2 ] && grep -q 'error: .*c.lut: table is for 480x270 frames, the video gives 320x180' '$T/lutrun.log'"

# the stream's writer stalls (ffmpeg waiting on its camera): every frame it
# sent is processed while it is silent, none held in ripwatch's read buffer
"$B/ripwatch-synth" --scene one-rip --seed 7 --frames 20 --width 64 --height 36 --out "$T/tiny" >/dev/null
"$B/support/y4mloop" "$T/tiny/video.y4m:30" --hold > "$T/tiny.fifo" 2>/dev/null &
LOOPP=$!
PIDS="$PIDS $LOOPP"
"$RW" run --source - --out "$T/stallin" --set live.snapshot_s=0.2 < "$T/tiny.fifo" 2>"$T/stallin.log" &
RUNP=$!
sleep 1.5
nst=$(json "$T/stallin/status.json" "d['frames']" 2>/dev/null)
kill -TERM $LOOPP
wait $RUNP
rc=$?
check "stream writer stalls after 30 small frames: all 30 processed while it is silent ($nst), status 0 at its end" \
    bash -c "[ '$nst' = 30 ] && [ $rc -eq 0 ]"

# an alert raised before the input fails is still served over Modbus
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
# (30 s, cut at 27 s: the mean current's alert comes after fusion.min_watch_s)
"$B/ripwatch-synth" --scene one-rip --seed 11 --frames 450 --out "$T/c2" >/dev/null
head -c $(( $(stat -c %s "$T/c2/video.y4m") * 9 / 10 )) "$T/c2/video.y4m" > "$T/c2/cut.y4m"
timeout 60 "$RW" replay "$T/c2/cut.y4m" --config "$T/c2/pose.ini" --no-srt --quiet --out "$T/cut" \
    --modbus "tcp:127.0.0.1:$PORT" --hold 6 2>"$T/cut.log" &
RUNP=$!
PIDS="$PIDS $RUNP"
for _ in $(seq 300); do grep -q "serving the final state" "$T/cut.log" && break; sleep 0.1; done
timeout 10 "$B/support/mbprobe" --port "tcp:127.0.0.1:$PORT" --status > "$T/cut.status" 2>&1
kill -TERM $RUNP 2>/dev/null
wait $RUNP
rc=$?
echo "  cut clip with Modbus: $(grep -o '[0-9]* alerts\? raised' "$T/cut.log"), status: $(tr '\n' ' ' < "$T/cut.status")"
check "input error with --modbus: exit 3, the alert raised before it is still served (state 4 = input error)" \
    bash -c "[ $rc -eq 3 ] && grep -qx 'state 4' '$T/cut.status' && [ \$(sed -n 's/^active //p' '$T/cut.status') -ge 1 ] && grep -q '[1-9][0-9]* alerts\? raised' '$T/cut.log'"

# ---- 2. A full disk (ENOSPC), a failing disk, a read-only one ------------
# run 1 writes good outputs; run 2 (other frames, so other bytes) fails.
"$RW" replay "$CLIP" --config "$POSE" --no-srt --max-frames 30 --out "$T/d/out" --quiet 2>/dev/null
cp -r "$T/d/out" "$T/d/run1"
"$RW" replay "$CLIP" --config "$POSE" --no-srt --out "$T/d/run2" --quiet 2>/dev/null
check "the two runs' outputs differ (so a mix would show)" bash -c "! cmp -s '$T/d/run1/likelihood.pgm' '$T/d/run2/likelihood.pgm' && ! cmp -s '$T/d/run1/rips.json' '$T/d/run2/rips.json'"
# fault_case NAME SPEC PATTERN: run 2 under SPEC must exit 4 with one line
# matching PATTERN, leave run 1's files byte-identical and no temporary.
fault_case() {
    inject "$2" "$RW" replay "$CLIP" --config "$POSE" --no-srt --out "$T/d/out" --quiet 2>"$T/d/$1.log"
    local rc=$?
    echo "  $1: $(grep -v ' frames (' "$T/d/$1.log" | head -1)"
    check "$1: exit 4, one line naming the file and the cause" \
        bash -c "[ $rc -eq 4 ] && [ \$(grep -cE '$3' '$T/d/$1.log') -eq 1 ] && grep -q 'NOT all written' '$T/d/$1.log'"
    check "$1: the previous outputs are untouched, no temporary left" \
        bash -c "$(declare -f same_files); same_files '$T/d/out' '$T/d/run1' && ! ls '$T/d/out' | grep -q tmp"
}
fault_case "disk full" "write:ENOSPC:path=/d/out/" \
    "^ripwatch: .*/d/out/likelihood.pgm: No space left on device; not written either: glare.pgm, heatmap.png, current.png, drifters.png, timex.png, rips.geojson, rips.json$"
fault_case "disk full after a short write" "write:ENOSPC:path=/d/out/:short" \
    "/d/out/likelihood.pgm: No space left on device"
fault_case "fsync fails (EIO)" "fsync:EIO:path=/d/out/" "/d/out/likelihood.pgm: Input/output error"
# (after=1: the first open and close in the directory are the check made
# before the first frame, which is let through; the disk fails later)
fault_case "quota exceeded at close" "close:EDQUOT:path=/d/out/:after=1" "/d/out/likelihood.pgm: Disk quota exceeded"
fault_case "rename refused" "rename:EACCES:path=/d/out/" "/d/out/likelihood.pgm: Permission denied"
fault_case "read-only file system" "open:EROFS:path=/d/out/:after=1" "/d/out/likelihood.pgm: Read-only file system"
# An output directory that cannot be written is found before the first
# frame: one line naming it, the status of a bad argument (2), no frame read.
inject "mkdir:EACCES:path=/d/new" "$RW" replay "$CLIP" --no-srt --out "$T/d/new/out" 2>"$T/d/mkdir.log"
rc=$?
check "output directory cannot be created: exit 2 before the first frame, one line naming it" \
    bash -c "[ $rc -eq 2 ] && [ \$(wc -l < '$T/d/mkdir.log') -eq 1 ] && grep -qE '^ripwatch: .*/d/new/out: cannot create output directory: Permission denied$' '$T/d/mkdir.log'"
inject "open:EROFS:path=/d/out/" "$RW" replay "$CLIP" --config "$POSE" --no-srt --out "$T/d/out" 2>"$T/d/rofs.log"
rc=$?
echo "  read-only output directory: $(cat "$T/d/rofs.log")"
check "read-only output directory: exit 2 before the first frame, one line naming it, old outputs kept" \
    bash -c "$(declare -f same_files); [ $rc -eq 2 ] && [ \$(wc -l < '$T/d/rofs.log') -eq 1 ] && grep -qE '^ripwatch: .*/d/out: cannot write in the output directory: Read-only file system$' '$T/d/rofs.log' && same_files '$T/d/out' '$T/d/run1' && ! ls -A '$T/d/out' | grep -q tmp"
# for real: /proc takes no new directory, not even from root
"$RW" replay "$CLIP" --no-srt --out /proc/ro 2>"$T/d/proc.log"
rc=$?
echo "  --out /proc/ro: $(cat "$T/d/proc.log")"
check "--out /proc/ro: exit 2 before the first frame, one line naming it" \
    bash -c "[ $rc -eq 2 ] && [ \$(wc -l < '$T/d/proc.log') -eq 1 ] && grep -qE '^ripwatch: /proc/ro: cannot create output directory: ' '$T/d/proc.log'"
"$RW" run --source "$CLIP" --out /proc/ro/live 2>"$T/d/procrun.log"
rc=$?
check "run --out /proc/ro/live: exit 2 before the first frame, one error line naming it" \
    bash -c "[ $rc -eq 2 ] && [ \$(wc -l < '$T/d/procrun.log') -eq 1 ] && grep -qE '^ripwatch: error: /proc/ro/live: cannot create output directory: ' '$T/d/procrun.log'"
# The disk fills part-way: every file is then the old version or the
# complete new one, never a part. (one write per file: after=K lets K files through)
mixed=0
for k in 1 2 3; do
    rm -rf "$T/d/out" && cp -r "$T/d/run1" "$T/d/out"
    inject "write:ENOSPC:path=/d/out/:after=$k" "$RW" replay "$CLIP" --config "$POSE" --no-srt \
        --out "$T/d/out" --quiet 2>/dev/null
    rc=$?
    python3 - "$T/d" <<'PY' || mixed=1
import filecmp, os, sys
d = sys.argv[1]
for f in os.listdir(d + '/out'):
    if '.tmp.' in f or not any(filecmp.cmp(d + '/out/' + f, d + '/' + r + '/' + f, shallow=False)
                               for r in ('run1', 'run2')):
        print('    %s is neither the old nor the new version' % f); sys.exit(1)
PY
    [ $rc -eq 4 ] || mixed=1
done
check "disk full part-way (after 1, 2, 3 files): exit 4, each file old or new, none partial" [ $mixed -eq 0 ]
# Only likelihood.pgm fails: the rest, above all rips.json with the rips, is written.
rm -rf "$T/d/out" && cp -r "$T/d/run1" "$T/d/out"
inject "write:ENOSPC:path=likelihood.pgm" "$RW" replay "$CLIP" --config "$POSE" --no-srt \
    --out "$T/d/out" --quiet 2>"$T/d/one.log"
rc=$?
check "one file fails: exit 4, that file keeps its old version, the others are new (rips.json with its rips)" \
    bash -c "[ $rc -eq 4 ] && grep -q 'likelihood.pgm: No space left on device$' '$T/d/one.log' && cmp -s '$T/d/out/likelihood.pgm' '$T/d/run1/likelihood.pgm' && cmp -s '$T/d/out/rips.json' '$T/d/run2/rips.json' && cmp -s '$T/d/out/rips.geojson' '$T/d/run2/rips.geojson' && cmp -s '$T/d/out/heatmap.png' '$T/d/run2/heatmap.png' && cmp -s '$T/d/out/current.png' '$T/d/run2/current.png'"

# Live mode: the disk is full for a while, then has room again. One log
# line for the episode (not one per snapshot), one when it is over, the
# run carries on and ends with complete outputs and status 0.
cat > "$T/feed.py" <<'PY'
import sys, time
fps, rep, path = float(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
data = open(path, 'rb').read()
head, body = data.split(b'\n', 1)
n = 6 + 480 * 270 * 3 // 2
fr = [body[i:i + n] for i in range(0, len(body), n)]
out = sys.stdout.buffer
try:
    out.write(head + b'\n')
    t0, k = time.monotonic(), 0
    for _ in range(rep):
        for f in fr:
            out.write(f); out.flush(); k += 1
            d = t0 + k / fps - time.monotonic()
            if d > 0:
                time.sleep(d)
except BrokenPipeError:
    pass
PY
python3 "$T/feed.py" 60 5 "$CLIP" | inject "write:ENOSPC:path=/lfull/:after=8:count=25" \
    "$RW" run --source - --out "$T/lfull" --set live.snapshot_s=0.2 2>"$T/lfull.log"
rc=$?
nerr=$(grep -c "No space left on device" "$T/lfull.log")
echo "  live, disk full then free: $(grep -m1 'No space' "$T/lfull.log")"
echo "    $(grep -m1 'written again' "$T/lfull.log")"
check "live, disk full for a while: logged once ($nerr line), named, then 'written again'" \
    bash -c "[ $nerr -eq 1 ] && grep -qE 'ripwatch: error: .*/lfull/[a-z.]+: No space left on device.*snapshot not written' '$T/lfull.log' && grep -q 'info: .*lfull: snapshots written again' '$T/lfull.log'"
check "live, disk full for a while: status 0, complete outputs of all 200 frames" \
    bash -c "[ $rc -eq 0 ] && python3 '$T/outputs_ok.py' '$T/lfull' 480 270 200 && [ \$(python3 -c \"import json; print(json.load(open('$T/lfull/status.json'))['frames'])\") -eq 200 ]"
python3 "$T/feed.py" 60 1 "$CLIP" | inject "write:ENOSPC:path=/lstuck/:after=4" \
    "$RW" run --source - --out "$T/lstuck" --set live.snapshot_s=0.2 2>"$T/lstuck.log"
rc=$?
check "live, disk full at the end: status 4, the stop line says the last snapshot was not written" \
    bash -c "[ $rc -eq 4 ] && grep -q 'error: run: stopped .*the last snapshot could NOT be written to .*lstuck' '$T/lstuck.log' && python3 '$T/outputs_ok.py' '$T/lstuck' 480 270"

# ---- 3. Allocation failures at start-up and at output time ----------------
# Every allocation ripwatch's own code makes (malloc, calloc, realloc) in a
# replay with a pose, failed one at a time: never a crash, one line that
# says memory, a status that says where (1 input, 2 set-up, 4 outputs).
rm -f "$T/fault.log"
inject "malloc:ENOMEM:from=main:after=1000000" "$RW" replay "$CLIP" --config "$POSE" --no-srt \
    --out "$T/m/count" --quiet 2>/dev/null
NM=$(sed -n 's/^rule 1 malloc: \([0-9]*\) matching.*/\1/p' "$T/fault.log")
sweep_bad=0
sweep_runs=0
for call in malloc calloc realloc; do
    for i in $(seq 1 "${NM:-0}"); do
        rm -rf "$T/m/out"
        rm -f "$T/fault.log"
        inject "$call:ENOMEM:from=main:nth=$i" "$RW" replay "$CLIP" --config "$POSE" --no-srt \
            --out "$T/m/out" --quiet 2>"$T/m/err"
        rc=$?
        grep -q "^fault" "$T/fault.log" 2>/dev/null || break # past the last call
        sweep_runs=$((sweep_runs + 1))
        line=$(grep -v ' frames (' "$T/m/err" | head -1)
        if [ $rc -lt 1 ] || [ $rc -gt 4 ] || ! echo "$line" | grep -qE '^ripwatch: .*(out of memory|not enough memory|cannot allocate)' ||
            { [ -d "$T/m/out" ] && ! python3 "$T/outputs_ok.py" "$T/m/out" 480 270 >/dev/null; }; then
            echo "    $call #$i: status $rc: $line"
            sweep_bad=$((sweep_bad + 1))
        fi
        [ "$i" -le 3 ] && [ "$call" = malloc ] && echo "  $call #$i fails: status $rc: $line"
    done
done
echo "  $sweep_runs allocations failed one at a time ($NM malloc calls in a replay)"
check "every failed allocation: no crash, one 'memory' line, status 1-4, outputs present complete" \
    bash -c "[ $sweep_runs -ge 20 ] && [ $sweep_bad -eq 0 ]"
inject "malloc:ENOMEM:min=10000000" "$RW" replay "$CLIP" --config "$POSE" --no-srt --out "$T/m/big" --quiet 2>"$T/m/big.log"
check "the pipeline's block cannot be had: exit 1, one line with the size asked" \
    bash -c "[ $? -eq 1 ] && [ \$(wc -l < '$T/m/big.log') -eq 1 ] && grep -qE 'video.y4m: cannot allocate [0-9]+ bytes for 480x270 frames' '$T/m/big.log'"
inject "malloc:ENOMEM:min=10000000" "$RW" run --source "$CLIP" --config "$POSE" --out "$T/m/bigrun" 2>"$T/m/bigrun.log"
check "... in live mode: status 2, one error line" \
    bash -c "[ $? -eq 2 ] && [ \$(grep -c '^ripwatch: error: cannot allocate [0-9]* bytes for 480x270 frames' '$T/m/bigrun.log') -eq 1 ]"
# live mode with Modbus: the start-up allocations one at a time
bad=0
for i in $(seq 1 14); do
    rm -rf "$T/m/run"
    inject "malloc:ENOMEM:from=main:nth=$i" "$RW" run --source "$CLIP" --config "$POSE" --out "$T/m/run" \
        --modbus "tcp:127.0.0.1:$PORT" --set live.snapshot_s=0.2 2>"$T/m/run.log"
    rc=$?
    if [ $rc -ne 0 ] && ! grep -qE '^ripwatch: error: .*(out of memory|not enough memory|cannot allocate)' "$T/m/run.log" || [ $rc -gt 4 ]; then
        echo "    run, malloc #$i: status $rc: $(grep error "$T/m/run.log" | head -1)"
        bad=$((bad + 1))
    fi
done
check "live mode with Modbus, first 14 allocations failed one at a time: no crash, an error line that says memory" [ $bad -eq 0 ]

# ---- 4. SIGKILL in the middle of writing the snapshots -------------------
# fsync is slowed to 60 ms on the output directory (a slow SD card). Every
# other kill waits until a temporary is there (a file being written: the
# 60 ms leave time to see it), so at least half land mid-write whatever the
# machine's load; the others come at a random moment. Every time, every
# output file present must be complete and parseable.
killbad=0
midwrite=0
for i in $(seq 1 16); do
    rm -f "$T"/k/*.tmp.* # the last kill's temporaries: only this run's count (and are polled for)
    (python3 "$T/feed.py" 100 10 "$CLIP" |
        timeout 60 bash -c 'export RW_FAULT="fsync:0:path=/k/:sleep=60" LD_PRELOAD="$1"; exec "$2" run --source - --out "$3" --set live.snapshot_s=0.2 2>/dev/null' \
            _ "$FI" "$RW" "$T/k") 2>/dev/null &
    if [ $((i % 2)) -eq 1 ]; then
        for _ in $(seq 1 500); do # up to about 5 s
            ls "$T/k" 2>/dev/null | grep -q '\.tmp\.' && break
            sleep 0.01
        done
    else
        sleep 0.$((RANDOM % 6 + 3))$((RANDOM % 10))
    fi
    pid=$(pgrep -f -n "^$RW run --source - --out $T/k")
    [ -n "$pid" ] && kill -KILL "$pid"
    wait
    ls "$T/k" 2>/dev/null | grep -q '\.tmp\.' && midwrite=$((midwrite + 1))
    # the check must not count the temporaries of the killed writer as outputs
    mkdir -p "$T/kview" && rm -f "$T/kview"/* && for f in "$T"/k/*; do
        case "$f" in *.tmp.*) ;; *) [ -e "$f" ] && cp "$f" "$T/kview/" ;; esac; done
    python3 "$T/outputs_ok.py" "$T/kview" 480 270 >"$T/kview.txt" || { killbad=$((killbad + 1)); cat "$T/kview.txt"; }
done
echo "  SIGKILL: 16 kills, $midwrite of them in the middle of a write (a temporary left behind)"
check "SIGKILL mid-write, 16 times: every output present complete and parseable" [ $killbad -eq 0 ]
check "SIGKILL: at least half the kills really landed mid-write ($midwrite of 16)" [ $midwrite -ge 8 ]
python3 "$T/feed.py" 200 1 "$CLIP" | "$RW" run --source - --out "$T/k" --set live.snapshot_s=0.2 2>/dev/null
check "after the kills, the next start removes the dead writers' temporaries; outputs complete" \
    outputs_ok "$T/k" 480 270 40

# ---- 5. The serial link stalls (socat frozen with SIGSTOP, then SIGCONT) ---
if command -v socat >/dev/null; then
    socat pty,raw,echo=0,link="$T/ttyA" pty,raw,echo=0,link="$T/ttyB" 2>/dev/null &
    SOCAT=$!
    PIDS="$PIDS $SOCAT"
    for _ in $(seq 50); do [ -e "$T/ttyA" ] && [ -e "$T/ttyB" ] && break; sleep 0.1; done
    timeout 60 "$B/ripwatch-base" --port "$T/ttyB" --out "$T/stall/base" --timeout 0.5 >"$T/stall.base.log" 2>&1 &
    BASE=$!
    PIDS="$PIDS $BASE"
    python3 "$T/feed.py" 40 1 "$T/c2/video.y4m" > /dev/null # warm the page cache
    python3 "$T/feed.py" 40 1 "$T/c2/video.y4m" |
        timeout 60 "$RW" replay - --config "$T/c2/pose.ini" --no-srt --quiet --out "$T/stall/out" \
        --modbus "$T/ttyA" --hold 6 2>"$T/stall.rw.log" &
    RUNP=$!
    for _ in $(seq 100); do grep -q "connected: ripwatch" "$T/stall.base.log" && break; sleep 0.1; done
    sleep 0.5
    # (--hold 6: ripwatch keeps serving 6 s after the clip, so on a loaded
    # machine, where the clip may end inside the stall, the base station still
    # has time to read the alerts once the link is back)
    kill -STOP $SOCAT # the radio link freezes ...
    sleep 3
    kill -CONT $SOCAT # ... and comes back
    wait $RUNP
    rc=$?
    sleep 0.3
    kill -TERM $BASE 2>/dev/null
    wait $BASE 2>/dev/null
    kill $SOCAT 2>/dev/null
    python3 "$T/feed.py" 1000 1 "$T/c2/video.y4m" |
        "$RW" replay - --config "$T/c2/pose.ini" --no-srt --quiet --out "$T/stall/ref" 2>/dev/null
    grep -E "lost|restored|stopped" "$T/stall.base.log" | sed 's/^/    /'
    check "serial link stalls 3 s: the base station reports the loss and the return" \
        bash -c "grep -q 'link lost' '$T/stall.base.log' && grep -q 'link restored' '$T/stall.base.log'"
    check "serial link stall: the base station holds the alert afterwards" \
        grep -q "stopped; [0-9]* events\?, 1 alert active" "$T/stall.base.log"
    check "serial link stall: ripwatch exits 0, detection output = a run without the link" \
        bash -c "[ $rc -eq 0 ] && cmp -s '$T/stall/out/likelihood.pgm' '$T/stall/ref/likelihood.pgm' && $(declare -f same_regions); same_regions '$T/stall/out/rips.json' '$T/stall/ref/rips.json'"
else
    bad "socat is missing (make deps installs it)"
fi
finish
