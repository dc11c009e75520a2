#!/usr/bin/env bash
# detection.sh - detection on a clip ripwatch did not make, and its control
# (docs/detection.md has every scene; this keeps two of them in make test):
#   straight (ripwatch-surf, seed 1: 960x540 at 30 frames/s, 30 s, 60 m up,
#   one rip of 0.63 m/s peak through a channel in the bar), replayed with its
#   pose at the defaults (fusion.mode = current):
#     - one region, on the rip (centroid within 20 px of the true mask), no
#       region off it; an alert on the rip, raised by 16 s (measured 13.5 s);
#     - its evidence at least 9 (measured 12.7) over 150 effective samples at
#       the best cell (measured 153), its aspect across the shore above 1.2
#       (measured 1.35);
#     - area under the PR curve at least 0.34 (measured 0.38);
#     - the paper's share of frames (fusion.mode = share) on the same clip
#       finds no region (its likelihood stays near chance): the comparison
#       the default rests on;
#   the control: the same scene with --rip-scale 0 (the channel, no current):
#     no region and no alert.
# About 2 minutes (two renders of 900 frames, three replays).
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "detection on the independent renderer's straight scene in $T"
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

"$B/ripwatch-surf" --scene straight --seed 1 --out "$T/s" 2>/dev/null
check "ripwatch-surf renders straight" [ -s "$T/s/video.y4m" ]
"$B/ripwatch" replay "$T/s/video.y4m" --config "$T/s/pose.ini" --out "$T/cur" --quiet 2>"$T/cur.log"
check "replay exits 0" [ $? -eq 0 ]
echo "  $(tail -1 "$T/cur.log")"
python3 - "$T/cur/rips.json" "$T/s/truth_rip.pgm" > "$T/on.txt" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
raw = open(sys.argv[2], "rb").read()
p = raw.split(maxsplit=4)
w, h = int(p[1]), int(p[2])
pix = raw[len(raw) - w * h:]
pts = [(i % w, i // w) for i in range(w * h) if pix[i] >= 128]
def on(x, y):
    return any((px - x) ** 2 + (py - y) ** 2 <= 400 for px, py in pts)
regs = [(on(*r["centroid_px"]), r) for r in d["regions"]]
al = [(on(*a["at_raise"]["centroid_px"]), a) for a in d["alerts"]["list"]]
first = min((a["raised_s"] for o, a in al if o), default=None)
best = max((r for o, r in regs if o), key=lambda r: r["evidence_peak"], default=None)
print(sum(o for o, _ in regs), sum(not o for o, _ in regs), sum(o for o, _ in al),
      sum(not o for o, _ in al), first if first is not None else -1,
      best["evidence_peak"] if best else -1, best["effective_samples"] if best else -1,
      best["aspect"] if best else -1)
PY
read -r RON ROFF AON AOFF FIRST EV NEFF ASP < "$T/on.txt"
echo "  regions on/off the rip $RON/$ROFF, alerts on/off $AON/$AOFF, first alert at $FIRST s," \
     "evidence $EV, effective samples $NEFF, aspect $ASP"
check "one region, on the rip; none off it" [ "$RON:$ROFF" = "1:0" ]
check "an alert on the rip by 16 s, none off it" python3 -c "import sys; sys.exit(0 if $AON >= 1 and $AOFF == 0 and 0 <= $FIRST <= 16 else 1)"
check "the region's evidence >= 9, effective samples >= 150, aspect >= 1.2" \
    python3 -c "import sys; sys.exit(0 if $EV >= 9 and $NEFF >= 150 and $ASP >= 1.2 else 1)"
"$B/ripwatch-eval" --likelihood "$T/cur/likelihood.pgm" --truth "$T/s/truth_rip.pgm" \
    --water "$T/s/truth_water.pgm" > "$T/eval.json"
AUC=$(json "$T/eval.json" "d['auc_pr']")
echo "  area under the PR curve $AUC"
check "area under the PR curve >= 0.34" python3 -c "import sys; sys.exit(0 if $AUC >= 0.34 else 1)"
"$B/ripwatch" replay "$T/s/video.y4m" --config "$T/s/pose.ini" --out "$T/share" --quiet \
    --set fusion.mode=share 2>/dev/null
check "the paper's share of frames on the same clip: no region" \
    [ "$(json "$T/share/rips.json" "len(d['regions'])")" = 0 ]
rm -f "$T/s/video.y4m"

"$B/ripwatch-surf" --scene straight --seed 1 --rip-scale 0 --out "$T/c" 2>/dev/null
"$B/ripwatch" replay "$T/c/video.y4m" --config "$T/c/pose.ini" --out "$T/ctl" --quiet 2>"$T/ctl.log"
check "control (the channel, no current): replay exits 0" [ $? -eq 0 ]
check "control: no region and no alert" \
    [ "$(json "$T/ctl/rips.json" "(len(d['regions']), d['alerts']['raised'])")" = "(0, 0)" ]
finish
