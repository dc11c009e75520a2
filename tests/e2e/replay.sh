#!/usr/bin/env bash
# replay.sh - the whole program on synthetic clips made by ripwatch-synth:
# detection quality (area under the PR curve, the rip region found, none on
# the no-rip clip), the output files, and the one-line messages and exit
# codes for broken inputs and configurations; encoded video as it comes (a
# container that states more frames than it holds, a cut one, FFmpeg's own
# log kept off the terminal); the real nadir frames as an image sequence
# numbered from 2000; the frame rate of inputs that state none.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "replay end to end in $T"

json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

# 1. One rip, 30 s (mode current): AUC >= 0.89 (measured 0.910; the clip and
#    the replay are deterministic, so the floor is 0.02 below it) and the
#    region found where the truth is.
"$B/ripwatch-synth" --scene one-rip --seed 7 --frames 450 --out "$T/one" >/dev/null
"$B/ripwatch" replay "$T/one/video.y4m" --out "$T/one/out" --quiet 2>"$T/one.log"
check "replay one-rip exits 0" [ $? -eq 0 ]
check "likelihood.pgm heatmap.png rips.json written" \
    [ -s "$T/one/out/likelihood.pgm" -a -s "$T/one/out/heatmap.png" -a -s "$T/one/out/rips.json" ]
"$B/ripwatch-eval" --likelihood "$T/one/out/likelihood.pgm" --truth "$T/one/truth_rip.pgm" \
    --water "$T/one/truth_water.pgm" > "$T/one/eval.json"
auc=$(json "$T/one/eval.json" "d['auc_pr']")
echo "  one-rip: auc_pr $auc, $(grep -o 'ripwatch: [^;]*;[^;]*' "$T/one.log" | head -1)"
check "one-rip auc_pr >= 0.89" python3 -c "import sys; sys.exit(0 if $auc >= 0.89 else 1)"
# The largest region's centroid lies inside the true rip mask.
python3 - "$T/one/out/rips.json" "$T/one/truth_rip.pgm" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
raw = open(sys.argv[2], 'rb').read()
parts = raw.split(maxsplit=4)
w, h = int(parts[1]), int(parts[2])
pix = parts[4][1:] if len(parts[4]) > w * h else parts[4]
pix = raw[len(raw) - w * h:]
regs = d["regions"]
if not regs:
    print("  no region found"); sys.exit(1)
x, y = regs[0]["centroid_px"]
inside = pix[int(round(y)) * w + int(round(x))] >= 128
# or within 10 px of a truth pixel
near = any(pix[yy * w + xx] >= 128 for yy in range(max(0, int(y) - 10), min(h, int(y) + 11))
           for xx in range(max(0, int(x) - 10), min(w, int(x) + 11)))
print("  largest region centroid (%.0f, %.0f), in truth: %s, near: %s" % (x, y, inside, near))
sys.exit(0 if near else 1)
PY
check "one-rip: largest region at the true rip" [ $? -eq 0 ]

# 2. Two rips: both found (two regions), AUC >= 0.87 (measured 0.893).
"$B/ripwatch-synth" --scene two-rips --seed 3 --frames 450 --out "$T/two" >/dev/null
"$B/ripwatch" replay "$T/two/video.y4m" --out "$T/two/out" --quiet 2>/dev/null
"$B/ripwatch-eval" --likelihood "$T/two/out/likelihood.pgm" --truth "$T/two/truth_rip.pgm" \
    --water "$T/two/truth_water.pgm" > "$T/two/eval.json"
auc2=$(json "$T/two/eval.json" "d['auc_pr']")
n2=$(json "$T/two/out/rips.json" "len(d['regions'])")
echo "  two-rips: auc_pr $auc2, regions $n2"
check "two-rips auc_pr >= 0.87" python3 -c "import sys; sys.exit(0 if $auc2 >= 0.87 else 1)"
check "two-rips: at least two regions" [ "$n2" -ge 2 ]

# 3. No rip: no region.
"$B/ripwatch-synth" --scene no-rip --seed 5 --out "$T/none" >/dev/null
"$B/ripwatch" replay "$T/none/video.y4m" --out "$T/none/out" --quiet 2>/dev/null
n0=$(json "$T/none/out/rips.json" "len(d['regions'])")
"$B/ripwatch-eval" --likelihood "$T/none/out/likelihood.pgm" --truth "$T/none/truth_rip.pgm" \
    --water "$T/none/truth_water.pgm" > "$T/none/eval.json"
echo "  no-rip: regions $n0, $(cat "$T/none/eval.json")"
check "no-rip: no region" [ "$n0" -eq 0 ]

# 4. A truncated clip: one line naming the file and frame, outputs still written, exit 3.
head -c $(( $(stat -c %s "$T/one/video.y4m") / 2 )) "$T/one/video.y4m" > "$T/trunc.y4m"
"$B/ripwatch" replay "$T/trunc.y4m" --out "$T/trunc" --quiet 2>"$T/trunc.log"
rc=$?
check "truncated clip exits 3" [ $rc -eq 3 ]
check "truncated clip: message names file and frame" grep -qE "trunc.y4m: frame [0-9]+: .*(ends|truncated)" "$T/trunc.log"
check "truncated clip: outputs so far written" [ -s "$T/trunc/likelihood.pgm" -a -s "$T/trunc/rips.json" ]
check "truncated clip: rips.json says incomplete" [ "$(json "$T/trunc/rips.json" "d['input']['complete']")" = False ]

# 5. Not a video at all.
echo "hello" > "$T/junk.y4m"
"$B/ripwatch" replay "$T/junk.y4m" --out "$T/junk" --quiet 2>"$T/junk.log"
rc=$?
check "garbage .y4m exits 1" [ $rc -eq 1 ]
check "garbage .y4m: the message names the file" grep -q "junk.y4m: not a Y4M file" "$T/junk.log"
check "garbage .y4m: one line" [ "$(wc -l < "$T/junk.log")" -eq 1 ]
"$B/ripwatch" replay "$T/missing.mp4" --out "$T/missing" --quiet 2>"$T/missing.log"
check "missing file exits 1" [ $? -eq 1 ]
check "missing file message" grep -q "missing.mp4" "$T/missing.log"

# 6. Configuration errors: file:line: message, exit 2.
printf '[flow]\nalpha = 5\niterations = -3\n' > "$T/bad.conf"
"$B/ripwatch" replay "$T/one/video.y4m" --config "$T/bad.conf" --out "$T/x" 2>"$T/conf.log"
check "bad config exits 2" [ $? -eq 2 ]
check "bad config names file:line" grep -q "bad.conf:3: \[flow\] iterations must be an integer from 1 to 2000, got '-3'" "$T/conf.log"
"$B/ripwatch" replay "$T/one/video.y4m" --set flow.nope=1 --out "$T/x" 2>"$T/set.log"
check "bad --set exits 2" [ $? -eq 2 ]
"$B/ripwatch" replay 2>/dev/null
check "replay without input exits 2" [ $? -eq 2 ]

# 7. Standard input and --max-frames.
"$B/ripwatch" replay - --max-frames 20 --out "$T/stdin" --quiet < "$T/one/video.y4m" 2>/dev/null
check "Y4M on standard input" [ "$(json "$T/stdin/rips.json" "d['input']['frames']")" -eq 20 ]

# 8. A real encoded video decoded by OpenCV/FFmpeg: the same clip as
#    Motion-JPEG AVI gives a comparable result (mode share, 10 s: AUC >= 0.95,
#    measured 0.977); a truncated copy is reported
#    with the frame number and still leaves outputs.
"$B/ripwatch-synth" --scene one-rip --seed 7 --avi --out "$T/avi" >/dev/null
"$B/ripwatch" replay "$T/avi/video.avi" --out "$T/avi/out" --quiet --set fusion.mode=share 2>/dev/null
check "AVI replay exits 0" [ $? -eq 0 ]
"$B/ripwatch-eval" --likelihood "$T/avi/out/likelihood.pgm" --truth "$T/avi/truth_rip.pgm" \
    --water "$T/avi/truth_water.pgm" > "$T/avi/eval.json"
auca=$(json "$T/avi/eval.json" "d['auc_pr']")
echo "  one-rip as MJPEG AVI: auc_pr $auca"
check "AVI auc_pr >= 0.95 (the share of frames on the 10 s clip)" python3 -c "import sys; sys.exit(0 if $auca >= 0.95 else 1)"
head -c $(( $(stat -c %s "$T/avi/video.avi") * 6 / 10 )) "$T/avi/video.avi" > "$T/cut.avi"
"$B/ripwatch" replay "$T/cut.avi" --out "$T/cut" --quiet 2>"$T/cut.log"
rc=$?
echo "  truncated AVI: exit $rc: $(grep -v '^ripwatch: .*frames (' "$T/cut.log" | head -1)"
check "truncated AVI: exit 3, one line naming the file, the frame and FFmpeg's error" \
    bash -c "[ $rc -eq 3 ] && [ \$(grep -cE '^ripwatch: .*cut.avi: frame [0-9]+: video ends early or is corrupt \(FFmpeg: .+; [0-9]+ decoder errors?, [0-9]+ frames decoded\)$' '$T/cut.log') -eq 1 ]"
check "truncated AVI: nothing but ripwatch's two lines (the error, the summary)" \
    bash -c "[ \$(wc -l < '$T/cut.log') -eq 2 ] && ! grep -v '^ripwatch: ' '$T/cut.log'"
check "truncated AVI: outputs written, rips.json says incomplete" \
    bash -c "[ -s '$T/cut/likelihood.pgm' ] && [ \"\$(python3 -c \"import json; d=json.load(open('$T/cut/rips.json'))['input']; print(d['complete'], d['error'] is not None)\")\" = 'False True' ]"

# ... and damaged in the middle (4000 bytes of noise): every frame is decoded,
# FFmpeg's errors on the way make it an error all the same
python3 - "$T/avi/video.avi" "$T/noise.avi" <<'PY'
import random, sys
b = bytearray(open(sys.argv[1], 'rb').read())
r = random.Random(1)
for i in range(len(b) // 2, len(b) // 2 + 4000):
    b[i] = r.randrange(256)
open(sys.argv[2], 'wb').write(b)
PY
"$B/ripwatch" replay "$T/noise.avi" --out "$T/noise" --quiet 2>"$T/noise.log"
rc=$?
echo "  damaged AVI: exit $rc: $(head -1 "$T/noise.log")"
check "AVI damaged mid-file: exit 3, one line naming the frame of the first decoder error" \
    bash -c "[ $rc -eq 3 ] && [ \$(wc -l < '$T/noise.log') -eq 2 ] && grep -qE '^ripwatch: .*noise.avi: frame ([1-9]|[1-9][0-9]|1[0-4][0-9]): video ends early or is corrupt \(FFmpeg: ' '$T/noise.log'"

# 9. A container that states more frames than it holds: the AVI's headers
#    (avih dwTotalFrames, the video strh dwLength, OpenDML dmlh) say 225 for
#    the 150 frames in it. The decoder ends cleanly: the end of the video.
cat > "$T/avi_frames.py" <<'PY'
import struct, sys
src, dst, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
b = bytearray(open(src, 'rb').read())
done = []
def walk(off, end):
    while off + 8 <= end:
        cid, size = bytes(b[off:off + 4]), struct.unpack('<I', b[off + 4:off + 8])[0]
        body = off + 8
        if cid in (b'RIFF', b'LIST'):
            if b[body:body + 4] != b'movi':
                walk(body + 4, body + size)
        elif cid == b'avih':
            struct.pack_into('<I', b, body + 16, n); done.append(cid)
        elif cid == b'strh' and b[body:body + 4] == b'vids':
            struct.pack_into('<I', b, body + 32, n); done.append(cid)
        elif cid == b'dmlh':
            struct.pack_into('<I', b, body, n); done.append(cid)
        off = body + size + (size & 1)
walk(0, len(b))
open(dst, 'wb').write(b)
sys.exit(0 if b'avih' in done and b'strh' in done else 1)
PY
python3 "$T/avi_frames.py" "$T/avi/video.avi" "$T/over.avi" 225
check "AVI headers patched to state 225 frames" [ $? -eq 0 ]
"$B/ripwatch" replay "$T/over.avi" --out "$T/over" --set fusion.mode=share 2>"$T/over.log"
rc=$?
echo "  AVI stating 225 of 150 frames: exit $rc, $(grep -o 'replay: frame [0-9]* (the input stated [0-9]*)' "$T/over.log" | tail -1)"
check "AVI stating more frames than it holds: OpenCV's count is the header's 225 (progress line)" \
    grep -q 'replay: frame 150 (the input stated 225)' "$T/over.log"
check "... exit 0, complete, no error, 150 frames" \
    bash -c "[ $rc -eq 0 ] && [ \"\$(python3 -c \"import json; d=json.load(open('$T/over/rips.json'))['input']; print(d['complete'], d['error'], d['frames'])\")\" = 'True None 150' ]"
check "... the same likelihood as the unpatched AVI" cmp -s "$T/over/likelihood.pgm" "$T/avi/out/likelihood.pgm"
check "... no error line" bash -c "! grep -qE 'error|corrupt|early' '$T/over.log'"

# 10. FFmpeg's own log stays off the terminal: an MP4 without its index
#     ("moov atom not found") is one line of ripwatch's; --verbose shows
#     FFmpeg's line through ripwatch's log.
printf '\000\000\000\030ftypisom\000\000\002\000isommp41\000\000\000\010free\000\000\000\020mdat12345678' > "$T/nomoov.mp4"
"$B/ripwatch" replay "$T/nomoov.mp4" --out "$T/nomoov" 2>"$T/nomoov.log"
rc=$?
echo "  MP4 without moov: exit $rc: $(cat "$T/nomoov.log")"
check "MP4 without its index: exit 1, exactly one line, ripwatch's" \
    bash -c "[ $rc -eq 1 ] && [ \$(wc -l < '$T/nomoov.log') -eq 1 ] && grep -q '^ripwatch: .*nomoov.mp4: cannot open as video' '$T/nomoov.log'"
"$B/ripwatch" replay "$T/nomoov.mp4" --out "$T/nomoov" --verbose 2>"$T/nomoov.v.log"
check "... with --verbose, FFmpeg's line comes as ripwatch's debug line" \
    bash -c "grep -q '^ripwatch: debug: ffmpeg: .*moov atom not found$' '$T/nomoov.v.log' && ! grep -v '^ripwatch: ' '$T/nomoov.v.log'"

# 11. The real nadir frames as an image sequence numbered from 2000
#     (gimbal0_2000.jpg .. gimbal0_2010.jpg): the first number is found, the
#     frame rate (the sequence has none) assumed and said so.
DATA=${RW_DATA:-tests/data}
SEQ="$DATA/real/cinderpe1t-nadir/gimbal0_%04d.jpg"
"$B/ripwatch" replay "$SEQ" --out "$T/seq" --quiet 2>"$T/seq.log"
rc=$?
echo "  $(tail -1 "$T/seq.log")"
check "image sequence from 2000: exit 0, 11 frames, start_number 2000, complete" \
    bash -c "[ $rc -eq 0 ] && [ \"\$(python3 -c \"import json; d=json.load(open('$T/seq/rips.json'))['input']; print(d['frames'], d['start_number'], d['complete'], d['width'], d['height'])\")\" = '11 2000 True 1920 1080' ]"
check "... the summary line says the frame rate was assumed; rips.json fps 30 from the default" \
    bash -c "grep -q '11 frames .*; frame rate 30 fps assumed (the image sequence states none; --fps sets it); ' '$T/seq.log' && [ \"\$(python3 -c \"import json; d=json.load(open('$T/seq/rips.json'))['input']; print(d['fps'], d['fps_source'])\")\" = '30 default' ]"
"$B/ripwatch" replay "$SEQ" --start-number 2004 --fps 10 --out "$T/seq4" --quiet 2>"$T/seq4.log"
check "--start-number 2004 --fps 10: 7 frames from 2004 at 10 fps (from the option)" \
    bash -c "[ $? -eq 0 ] && [ \"\$(python3 -c \"import json; d=json.load(open('$T/seq4/rips.json'))['input']; print(d['frames'], d['start_number'], d['fps'], d['fps_source'])\")\" = '7 2004 10 config' ] && grep -q 'frame rate 10 fps from --fps' '$T/seq4.log'"
"$B/ripwatch" replay "$DATA/real/cinderpe1t-nadir/nadir_%04d.jpg" --out "$T/noseq" 2>"$T/noseq.log"
rc=$?
echo "  missing sequence: exit $rc: $(cat "$T/noseq.log")"
check "a sequence with no file: exit 1, one line naming the pattern and the folder" \
    bash -c "[ $rc -eq 1 ] && [ \$(wc -l < '$T/noseq.log') -eq 1 ] && grep -q 'nadir_%04d.jpg: no such file (no file in .*cinderpe1t-nadir matches it)$' '$T/noseq.log'"
"$B/ripwatch" replay "$SEQ" --start-number 1990 --out "$T/noseq" 2>"$T/start.log"
check "--start-number with no such image: exit 1, one line naming the file" \
    bash -c "[ $? -eq 1 ] && [ \$(wc -l < '$T/start.log') -eq 1 ] && grep -q 'gimbal0_1990.jpg (start number 1990)$' '$T/start.log'"
"$B/ripwatch" replay "$T/one/video.y4m" --start-number 5 --out "$T/x" 2>"$T/start2.log"
check "--start-number on a video: exit 2, one line" \
    bash -c "[ $? -eq 2 ] && [ \$(wc -l < '$T/start2.log') -eq 1 ]"

# 12. --fps for an input that states a rate (the Y4M's 15): it overrides, with a note.
"$B/ripwatch" replay "$T/one/video.y4m" --fps 30 --max-frames 20 --out "$T/fps" --quiet 2>"$T/fps.log"
check "--fps 30 on a 15 fps clip: used, the summary line says the input states 15" \
    bash -c "[ $? -eq 0 ] && grep -q 'frame rate 30 fps from --fps / \[input\] fps (the input states 15)' '$T/fps.log' && [ \"\$(python3 -c \"import json; d=json.load(open('$T/fps/rips.json'))['input']; print(d['fps'], d['fps_source'])\")\" = '30 config' ]"
"$B/ripwatch" replay "$T/one/video.y4m" --max-frames 20 --out "$T/fps2" --quiet 2>"$T/fps2.log"
check "without --fps the clip's own 15 fps, and no note" \
    bash -c "! grep -q 'frame rate' '$T/fps2.log' && [ \"\$(python3 -c \"import json; d=json.load(open('$T/fps2/rips.json'))['input']; print(d['fps'], d['fps_source'])\")\" = '15 input' ]"
"$B/ripwatch" replay "$T/one/video.y4m" --fps 0.001 --out "$T/x" 2>"$T/fps3.log"
check "--fps out of range: exit 2, one line" bash -c "[ $? -eq 2 ] && [ \$(wc -l < '$T/fps3.log') -eq 1 ]"
finish
