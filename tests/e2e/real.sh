#!/usr/bin/env bash
# real.sh - the loop on real drone frames over a rip channel (tests/data/real/
# cinderpe1t-nadir: eleven 1920x1080 nadir frames, 10 frames/s, about 0.1 m
# per pixel, the drone moving at about 5 m/s; no labels exist). What can be
# checked on them without labels:
#  - the image sequence is read from its first number (2000) at --fps 10;
#  - the camera's own motion: the drone's speed from the image registration
#    against the speed the author states (about 5 m/s);
#  - 1.1 s of footage is far too short for a mean current (the evidence needs
#    fusion.min_watch_s of watching): no rip region and no alert, where the
#    paper's share of frames (fusion.mode = share) marks foam edges;
#  - no sun glitter where the moving drone sees foam lace (the glint test
#    compares each pixel with where it was a frame before; unshifted, 6 %
#    of the sea would read as glitter);
#  - the pictures are written.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
SEQ="${RW_DATA:-tests/data}/real/cinderpe1t-nadir/gimbal0_%04d.jpg"
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

"$B/ripwatch" replay "$SEQ" --fps 10 --out "$T/cur" --quiet --set fusion.mode=current 2>"$T/cur.log"
check "real frames: replay exits 0" [ $? -eq 0 ]
echo "  $(tail -1 "$T/cur.log")"
check "real frames: 11 frames read from number 2000, complete" \
    [ "$(json "$T/cur/rips.json" "(d['input']['frames'], d['input']['start_number'], d['input']['complete'])")" = "(11, 2000, True)" ]
# 480 working px across 1920 at 0.1 m/px: 0.4 m per working px; 10 frame pairs in 1.0 s
v=$(json "$T/cur/rips.json" "round(d['camera_motion']['path_px'] * 0.4 / 1.0, 2)")
echo "  drone speed from the image registration: $v m/s (the author: about 5 m/s)"
check "real frames: the drone's speed from the registration is 4-6.5 m/s" \
    python3 -c "import sys; sys.exit(0 if 4 <= $v <= 6.5 else 1)"
check "real frames: no rip region and no alert from 1.1 s (mode current)" \
    [ "$(json "$T/cur/rips.json" "(len(d['regions']), d['alerts']['raised'])")" = "(0, 0)" ]
# sun glitter: none here, but the drone moves 1.3 px a frame over foam lace;
# compared with the last frame where it was, the lace is not glitter
g=$(json "$T/cur/rips.json" "d['glare']['sea_fraction']")
"$B/ripwatch" replay "$SEQ" --fps 10 --out "$T/still" --quiet --set motion.compensate=0 2>/dev/null
g0=$(json "$T/still/rips.json" "d['glare']['sea_fraction']")
echo "  sea under sun glitter: $g (the frames compared unshifted: $g0)"
check "real frames: no sun glitter on the moving foam (under 0.03 of the sea), no warning" \
    bash -c "python3 -c 'import sys; sys.exit(0 if $g < 0.03 else 1)' && ! grep -q 'sun glitter' '$T/cur.log'"
check "real frames: ... which needs the camera's motion (unshifted: over 0.045)" \
    python3 -c "import sys; sys.exit(0 if $g0 > 0.045 else 1)"
for f in heatmap current drifters timex; do
    check "real frames: $f.png written" [ -s "$T/cur/$f.png" ]
done
"$B/ripwatch" replay "$SEQ" --fps 10 --out "$T/share" --quiet --set fusion.mode=share 2>/dev/null
n=$(json "$T/share/rips.json" "len(d['regions'])")
echo "  the paper's share of frames on the same 11 frames: $n region(s)"
check "real frames: the share of frames marks regions on 1.1 s (what mode current refuses to)" [ "$n" -ge 1 ]
finish
