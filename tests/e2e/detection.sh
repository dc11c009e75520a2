#!/usr/bin/env bash
# detection.sh - detection on a clip ripwatch did not make, and its control
# (docs/detection.md has every scene at 960x540; this keeps two of them in
# make test, rendered at 480x270, the working size, to keep the time down):
#   straight (ripwatch-surf, seed 1: 480x270 at 30 frames/s, 60 s, 60 m up,
#   one rip of 0.63 m/s peak through a channel in the bar), replayed with its
#   pose at the defaults (fusion.mode = current, relative to the water
#   along the shore, the texture frame's box of radius 4 that goes with it):
#     - a region on the rip (centroid within 20 px of the true mask, in the
#       input's pixels scaled to 960 wide), none off it; an alert on it
#       within 50 s (measured 43.5 s), none off it;
#     - its evidence at least 11.5 (measured 12.34) over 900 effective
#       samples at the best cell (measured 960), its aspect across the
#       shore above 2.0 (measured 2.15);
#     - its mean offshore current within 0.05 m/s of the truth over the
#       region's own pixels less the water along the shore as the default
#       takes it (the renderer's truth_current.pfm and truth_ground.pfm):
#       measured 0.53 +- 0.09 m/s against 0.51 (0.44 over its pixels alone,
#       the flanks' return flow reading 0.08 onshore);
#     - area under the PR curve at least 0.69 (measured 0.72);
#     - the absolute evidence (fusion.relative = 0) on the same clip: its
#       best region's evidence under the default's (measured 10.52 against
#       12.34: the sea beside the rip reads onshore);
#     - the paper's share of frames (fusion.mode = share) on the same clip
#       finds no region (its likelihood stays near chance): the comparison
#       the default rests on;
#   the control: the same scene with --rip-scale 0 (the channel, no current):
#     no region and no alert.
# About 2 minutes (two renders of 1800 frames, four replays).
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "detection on the independent renderer's straight scene in $T"
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

"$B/ripwatch-surf" --scene straight --seed 1 --frames 1800 --width 480 --height 270 --out "$T/s" 2>/dev/null
check "ripwatch-surf renders straight" [ -s "$T/s/video.y4m" ]
"$B/ripwatch" replay "$T/s/video.y4m" --config "$T/s/pose.ini" --out "$T/cur" --quiet 2>"$T/cur.log"
check "replay exits 0" [ $? -eq 0 ]
echo "  $(tail -1 "$T/cur.log")"
# scored as docs/detection.md scores it (tools/evaluate_rips.py: on the rip
# when the centroid is within 20 px of the true mask)
python3 - "$B" "$T/s" "$T/cur" "$(dirname "$0")/../../tools" > "$T/on.txt" <<'PY'
import json, sys
sys.path.insert(0, sys.argv[4])
import evaluate_rips
r = evaluate_rips.score(sys.argv[1], sys.argv[2], sys.argv[3],
                        json.load(open(sys.argv[2] + "/scene.json")))
b = r.get("best_region") or {}
c = r.get("current") or {}
first = r["first_alert_after_onset_s"]
tr, te = c.get("truth_region_m_s"), c.get("truth_excess_m_s")
print(r["regions_on"], r["regions_off"], r["alerts_on"], r["alerts_off"],
      first if first is not None else -1, b.get("evidence_peak", -1),
      b.get("effective_samples", -1), b.get("aspect", -1), r["auc"],
      c.get("measured_m_s", -1), c.get("sigma_m_s", -1),
      -9 if tr is None else round(tr, 3), -9 if te is None else round(te, 3))
PY
read -r RON ROFF AON AOFF FIRST EV NEFF ASP AUC CUR SIG TREG TEXC < "$T/on.txt"
echo "  regions on/off the rip $RON/$ROFF, alerts on/off $AON/$AOFF, first alert at $FIRST s," \
     "evidence $EV, effective samples $NEFF, aspect $ASP, current $CUR +- $SIG m/s" \
     "(the truth over its pixels $TREG m/s, less the water along the shore $TEXC)"
check "a region on the rip; none off it" python3 -c "import sys; sys.exit(0 if $RON >= 1 and $ROFF == 0 else 1)"
check "an alert on the rip within 50 s; none off it" \
    python3 -c "import sys; sys.exit(0 if $AON >= 1 and 0 <= $FIRST <= 50 and $AOFF == 0 else 1)"
check "the region's evidence >= 11.5, effective samples >= 900, aspect >= 2.0" \
    python3 -c "import sys; sys.exit(0 if $EV >= 11.5 and $NEFF >= 900 and $ASP >= 2.0 else 1)"
check "its mean offshore current within 0.05 m/s of the truth over its pixels less the water along the shore" \
    python3 -c "import sys; sys.exit(0 if $TEXC > 0 and abs($CUR - $TEXC) <= 0.05 else 1)"
echo "  area under the PR curve $AUC"
check "area under the PR curve >= 0.69" python3 -c "import sys; sys.exit(0 if $AUC >= 0.69 else 1)"
"$B/ripwatch" replay "$T/s/video.y4m" --config "$T/s/pose.ini" --out "$T/abs" --quiet \
    --set fusion.relative=0 2>/dev/null
ABS=$(json "$T/abs/rips.json" "max([r['evidence_peak'] for r in d['regions']] + [0])")
echo "  the absolute evidence (fusion.relative = 0): best region $ABS"
check "the absolute evidence's best region is under the default's" \
    python3 -c "import sys; sys.exit(0 if $ABS < $EV else 1)"
"$B/ripwatch" replay "$T/s/video.y4m" --config "$T/s/pose.ini" --out "$T/share" --quiet \
    --set fusion.mode=share 2>/dev/null
check "the paper's share of frames on the same clip: no region" \
    [ "$(json "$T/share/rips.json" "len(d['regions'])")" = 0 ]
rm -f "$T/s/video.y4m"

"$B/ripwatch-surf" --scene straight --seed 1 --frames 1800 --width 480 --height 270 --rip-scale 0 \
    --out "$T/c" 2>/dev/null
"$B/ripwatch" replay "$T/c/video.y4m" --config "$T/c/pose.ini" --out "$T/ctl" --quiet 2>"$T/ctl.log"
check "control (the channel, no current): replay exits 0" [ $? -eq 0 ]
check "control: no region and no alert" \
    [ "$(json "$T/ctl/rips.json" "(len(d['regions']), d['alerts']['raised'])")" = "(0, 0)" ]
finish
