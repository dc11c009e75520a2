#!/usr/bin/env bash
# conditions.sh - the field conditions of the robustness work, end to end:
# each synthetic condition clip replayed with its pose and flight log, and
# what the measure for it must achieve (docs/evaluation.md has the full
# table from `make evaluate`; these are its floors, with margin).
#   drift     camera motion compensated: AUC >= 0.95 (measured 0.967), the
#             camera's path and offset reported, no loss against no
#             compensation
#   jitter    1.5 px gimbal jitter: AUC >= 0.95 compensated (0.970), and
#             compensation gains >= 0.15 (0.770 without)
#   jetty     a rip along a jetty: AUC >= 0.96 with structures not coast
#             (0.979), < 0.55 with every land edge as coast (0.493)
#   overcast  AUC >= 0.96 (0.981); with the saturation floor at 0.12 the
#             motion cue decides and still finds it (AUC >= 0.94; 0.960)
#   oblique   no rip, strong longshore current: < 0.5 % of the water
#             flagged at likelihood 0.3 (0.26 %)
#   high      100 m, 30 fps: flow accumulation chosen (about 1 s), AUC >=
#             0.78 (0.806)
# The clips and the replays are deterministic (the same figures on every
# run and machine: integer arithmetic), so the floors sit about 0.02 below.
# These are the measures of the paper's share of frames (fusion.mode =
# share) on the 10 s clips they were made for; the mean current's evidence
# needs longer watching and is measured in docs/detection.md.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "field conditions end to end in $T"

run() { # scene seed outdir [--set ...]
    local s=$1 seed=$2 o=$3
    shift 3
    [ -d "$T/$s" ] || "$B/ripwatch-synth" --scene "$s" --seed "$seed" --out "$T/$s" >/dev/null
    "$B/ripwatch" replay "$T/$s/video.y4m" --config "$T/$s/pose.ini" --out "$o" --quiet \
        --set fusion.mode=share "$@" 2>/dev/null
}
ev() { # scene outdir -> JSON
    "$B/ripwatch-eval" --likelihood "$2/likelihood.pgm" --truth "$T/$1/truth_rip.pgm" \
        --water "$T/$1/truth_water.pgm"
}
val() { python3 -c "import json,sys; d=json.loads(sys.argv[1]); v=d['$2']; print(v if v is not None else 0)" "$1"; }
ge() { python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) >= float(sys.argv[2]) else 1)" "$1" "$2"; }
lt() { python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) < float(sys.argv[2]) else 1)" "$1" "$2"; }

run drift 17 "$T/d1"
a=$(val "$(ev drift "$T/d1")" auc_pr)
run drift 17 "$T/d0" --set motion.compensate=0
a0=$(val "$(ev drift "$T/d0")" auc_pr)
echo "  drift: AUC $a compensated, $a0 without"
check "drift: AUC >= 0.95 with camera-motion compensation" ge "$a" 0.95
check "drift: compensation does not lose (>= without - 0.02)" ge "$a" "$(python3 -c "print($a0 - 0.02)")"
check "drift: rips.json reports the camera's path (> 8 px) and offset" python3 - "$T/d1/rips.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))["camera_motion"]
assert m["compensated"] and m["path_px"] > 8 and abs(m["offset_px"][0]) >= 5, m
assert m["land_frames"] >= 0.9 * m["frames"], m
PY

run jitter 13 "$T/t1"
a=$(val "$(ev jitter "$T/t1")" auc_pr)
run jitter 13 "$T/t0" --set motion.compensate=0
a0=$(val "$(ev jitter "$T/t0")" auc_pr)
echo "  jitter: AUC $a compensated, $a0 without"
check "jitter: AUC >= 0.95 with compensation" ge "$a" 0.95
check "jitter: compensation gains at least 0.15 AUC" ge "$a" "$(python3 -c "print($a0 + 0.15)")"

run jetty 29 "$T/j1"
a=$(val "$(ev jetty "$T/j1")" auc_pr)
run jetty 29 "$T/j0" --set shore.structure_m=0
a0=$(val "$(ev jetty "$T/j0")" auc_pr)
echo "  jetty: AUC $a with structures not coast, $a0 with every land edge as coast"
check "jetty: the rip along the jetty is found (AUC >= 0.96)" ge "$a" 0.96
check "jetty: with the jetty as coast it is not (AUC < 0.55)" lt "$a0" 0.55
check "jetty: structure cells reported" python3 -c "import json,sys; assert json.load(open(sys.argv[1]))['shore']['structure_cells'] > 0" "$T/j1/rips.json"

run overcast 23 "$T/o1"
a=$(val "$(ev overcast "$T/o1")" auc_pr)
run overcast 23 "$T/o0" --set mask.water_sat_min=0.12
a0=$(val "$(ev overcast "$T/o0")" auc_pr)
echo "  overcast: AUC $a; with the saturation floor at 0.12 $a0"
check "overcast: AUC >= 0.96" ge "$a" 0.96
check "overcast, saturation floor 0.12: the motion cue decides and finds the rip (AUC >= 0.94)" bash -c \
    "python3 -c \"import json,sys; w=json.load(open(sys.argv[1]))['water_cue']; assert w['decided_last']=='motion' and w['motion_frames']>100, w\" '$T/o0/rips.json' && python3 -c 'import sys; sys.exit(0 if float(sys.argv[1]) >= 0.94 else 1)' '$a0'"
check "overcast, saturation floor 0.12, colour only: no water, nothing found" bash -c \
    "'$B/ripwatch' replay '$T/overcast/video.y4m' --config '$T/overcast/pose.ini' --out '$T/oc' --quiet --set mask.water_sat_min=0.12 --set mask.cue=colour 2>/dev/null; python3 -c \"import json,sys; assert json.load(open(sys.argv[1]))['regions']==[]\" '$T/oc/rips.json'"

run oblique 11 "$T/b1"
f=$(val "$(ev oblique "$T/b1")" flagged_fraction_0.3)
echo "  oblique no-rip: $f of the water flagged at 0.3"
check "oblique, strong longshore current, no rip: < 0.5 % of the water flagged at 0.3" lt "$f" 0.005

run high 19 "$T/h1"
a=$(val "$(ev high "$T/h1")" auc_pr)
echo "  high: AUC $a"
check "high: flow accumulation chosen from the GSD (0.5-2 s)" python3 -c \
    "import json,sys; m=json.load(open(sys.argv[1]))['flow_step']['flow_memory_s']; assert 0.5 <= m <= 2, m" "$T/h1/rips.json"
check "high: AUC >= 0.78" ge "$a" 0.78
finish
