#!/bin/sh
# real_pictures.sh - the pictures of docs/detection.md's "Real frames"
# section, from the real nadir frames in tests/data/real/cinderpe1t-nadir
# (11 frames at 10 frames/s):
#   share-heatmap.png  the paper's share of frames (fusion.mode = share)
#   current-1s.png     the mean current after 1.1 s, with the evidence the
#                      default refuses to give that early (fusion.min_watch_s = 0)
#   timex.png          the time-averaged foam and its gaps
# each shrunk to a third (640x360) by tools/pngscale.py.
#   sh tools/real_pictures.sh [BUILD] [OUTDIR]
set -e
B=${1:-build}
OUT=${2:-docs/img/real}
SEQ="${RW_DATA:-tests/data}/real/cinderpe1t-nadir/gimbal0_%04d.jpg"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
mkdir -p "$OUT"
"$B/ripwatch" replay "$SEQ" --fps 10 --out "$T/share" --quiet --set fusion.mode=share
"$B/ripwatch" replay "$SEQ" --fps 10 --out "$T/cur0" --quiet --set fusion.min_watch_s=0
python3 tools/pngscale.py "$T/share/heatmap.png" "$OUT/share-heatmap.png" 3
python3 tools/pngscale.py "$T/cur0/current.png" "$OUT/current-1s.png" 3
python3 tools/pngscale.py "$T/cur0/timex.png" "$OUT/timex.png" 3
echo "real_pictures: $OUT/share-heatmap.png current-1s.png timex.png"
