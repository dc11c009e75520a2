#!/usr/bin/env bash
# pictures.sh - ripwatch-pictures on a real UAV frame (CIRN Duck, read from
# tests/data/cirn-duck): three PNGs at the working resolution and a summary line;
# a missing image is one clear line and exit 1.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
IMG=${RW_DATA:-tests/data}/cirn-duck/00001000.jpg
"$B/ripwatch-pictures" --image "$IMG" --out "$T/p" > "$T/out.txt" 2>&1
check "pictures of a real frame: exit 0" [ $? -eq 0 ]
echo "  $(tail -1 "$T/out.txt")"
for f in water foam shoreline; do
    check "$f.png is a 480x270 PNG" python3 - "$T/p/$f.png" <<'PY'
import struct, sys
b = open(sys.argv[1], 'rb').read(32)
assert b[:8] == b'\x89PNG\r\n\x1a\n'
w, h = struct.unpack('>II', b[16:24])
assert (w, h) == (480, 270), (w, h)
PY
done
# the water a person sees on this overcast frame is about two thirds of it
# (docs/masks.md); the old saturation floor found 4.7 %
check "Duck frame: water 50-85 % of the frame" python3 - "$T/out.txt" <<'PY'
import re, sys
m = re.search(r'water ([0-9.]+) %', open(sys.argv[1]).read())
assert m and 50 <= float(m.group(1)) <= 85, m and m.group(1)
PY
IMG2=${RW_DATA:-tests/data}/cirn-duck/00001005.jpg
"$B/ripwatch-pictures" --image "$IMG" --image "$IMG2" --out "$T/p2" > "$T/out2.txt" 2>&1
check "two Duck frames through the pipeline: exit 0" [ $? -eq 0 ]
echo "  $(tail -1 "$T/out2.txt")"
check "two frames: the cue that decided and the camera motion are reported" \
    grep -q 'water decided by the colour cue.*camera moved' "$T/out2.txt"
"$B/ripwatch-pictures" --image "$T/nope.jpg" --out "$T/q" 2>"$T/err.txt"
check "missing image: exit 1 with the file named" bash -c "[ $? -eq 1 ] && grep -q 'nope.jpg' '$T/err.txt'"
finish
