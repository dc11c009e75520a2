#!/usr/bin/env bash
# glare.sh - where sun glitter blinds the camera, on the independent
# renderer's clips (ripwatch-surf, 480x270 at 30 frames/s, 10 s each), each
# scored against its true rip mask:
#   - glint seed 4: the glitter path lies over the rip (docs/surf.md's own
#     checks fail there): glare.pgm covers at least 90 % of the true rip
#     (measured 94 %) and rips.json's glare at least 0.33 of the sea
#     (measured 0.37), with the warning line in replay; ripwatch run on the
#     same clip says it once in its log and status.json gives the share;
#   - glint seed 1: the glitter path beside the rip: at least 0.22 of the
#     sea (measured 0.25), at most 5 % of the rip (measured 0 %);
#   - straight seed 1 (no sun in view, foam on the bar and at the shore):
#     no glitter and no warning.
#   - the same over Modbus (the status block's glare register, read with
#     libmodbus) and at the base station (its /api/state and one log line);
# (The real nadir frames, foam lace under a moving drone, are in real.sh.)
# About 40 s (three renders, five replays).
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "sun glitter on the independent renderer's clips in $T"
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
# rip_share CLIP OUT: the share of the true rip mask that glare.pgm marks
# (read as tools/evaluate_rips.py reads the masks)
rip_share() {
    python3 - "$1/truth_rip.pgm" "$2/glare.pgm" "$(dirname "$0")/../../tools" <<'PY'
import sys
sys.path.insert(0, sys.argv[3])
from evaluate_rips import read_pgm
tw, th, t = read_pgm(sys.argv[1])
gw, gh, g = read_pgm(sys.argv[2])
assert (tw, th) == (gw, gh), ((tw, th), (gw, gh))
rip = [i for i in range(tw * th) if t[i] >= 128]
print("%.3f" % (sum(1 for i in rip if g[i] >= 128) / len(rip)))
PY
}
ge() { python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) >= float(sys.argv[2]) else 1)" "$1" "$2"; }
le() { python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) <= float(sys.argv[2]) else 1)" "$1" "$2"; }

for c in "glint 4" "glint 1" "straight 1"; do
    set -- $c
    "$B/ripwatch-surf" --scene "$1" --seed "$2" --frames 300 --width 480 --height 270 \
        --out "$T/$1$2" 2>/dev/null
    "$B/ripwatch" replay "$T/$1$2/video.y4m" --config "$T/$1$2/pose.ini" --out "$T/$1$2/out" \
        --quiet 2>"$T/$1$2.log"
    check "$1 $2: rendered and replayed" [ $? -eq 0 ]
done
set --

S=$(json "$T/glint4/out/rips.json" "d['glare']['sea_fraction']")
R=$(rip_share "$T/glint4" "$T/glint4/out")
echo "  glint 4: $S of the sea under glitter, $R of the true rip"
check "glint 4: the glitter covers the rip (>= 0.90 of its mask)" ge "$R" 0.90
check "glint 4: >= 0.33 of the sea, rips.json says it was warned of" \
    bash -c "python3 -c 'import sys; sys.exit(0 if $S >= 0.33 else 1)' && [ \"\$(python3 -c \"import json; print(json.load(open('$T/glint4/out/rips.json'))['glare']['warned'])\")\" = True ]"
check "glint 4: replay's one warning line names the input and the share" \
    bash -c "[ \$(grep -c 'sun glitter over [0-9]* % of the sea in view' '$T/glint4.log') -eq 1 ] && grep -q '^ripwatch: .*glint4/video.y4m: sun glitter' '$T/glint4.log'"

S=$(json "$T/glint1/out/rips.json" "d['glare']['sea_fraction']")
R=$(rip_share "$T/glint1" "$T/glint1/out")
echo "  glint 1: $S of the sea under glitter, $R of the true rip"
check "glint 1: the glitter beside the rip: >= 0.22 of the sea, <= 0.05 of the rip" \
    bash -c "python3 -c 'import sys; sys.exit(0 if $S >= 0.22 and $R <= 0.05 else 1)'"

S=$(json "$T/straight1/out/rips.json" "d['glare']['sea_fraction']")
echo "  straight 1: $S of the sea under glitter"
check "straight 1: no glitter on the foam, no warning" \
    bash -c "python3 -c 'import sys; sys.exit(0 if $S == 0 else 1)' && ! grep -q 'sun glitter' '$T/straight1.log'"

# Modbus: the status block's glare register, read by mbprobe (libmodbus) and
# by the base station, which says it on its page's state and in its log
PORT=$(free_port)
HTTP=$(free_port)
timeout 60 "$B/ripwatch" replay "$T/glint4/video.y4m" --config "$T/glint4/pose.ini" --quiet \
    --out "$T/mb" --modbus "tcp:127.0.0.1:$PORT" --hold 20 2>"$T/mb.log" &
RW=$!
timeout 40 "$B/ripwatch-base" --port "tcp:127.0.0.1:$PORT" --out "$T/base" --unit tower3 \
    --http "127.0.0.1:$HTTP" >"$T/base.log" 2>"$T/base.err" &
BASE=$!
check "Modbus: ripwatch serves its final state" wait_for "$T/mb.log" "serving the final state" 40
timeout 20 "$B/support/mbprobe" --port "tcp:127.0.0.1:$PORT" --status >"$T/mb.txt" 2>&1
G=$(sed -n 's/^glare_pm //p' "$T/mb.txt")
echo "  Modbus glare register: ${G:-none} (0.1 %)"
check "Modbus: the glare register is rips.json's share (+-0.1 %)" \
    python3 -c "import json, sys; g = json.load(open('$T/mb/rips.json'))['glare']['sea_fraction']; sys.exit(0 if '$G' and abs(int('$G') - 1000 * g) <= 1 and g >= 0.33 else 1)"
sleep 1.5 # a poll of the station after the last update
python3 - "$HTTP" >"$T/state.txt" 2>&1 <<'PY'
import json, sys, urllib.request
s = json.load(urllib.request.urlopen("http://127.0.0.1:%s/api/state" % sys.argv[1], timeout=5))
print(s["units"][0]["glare"])
PY
SG=$(cat "$T/state.txt")
kill -TERM "$BASE" "$RW" 2>/dev/null
wait "$BASE" "$RW" 2>/dev/null
echo "  the base station's state: glare $SG"
check "base station: /api/state gives the unit's glare, its log says it once" \
    bash -c "python3 -c 'import sys; sys.exit(0 if abs(float(\"$SG\") * 1000 - $G) < 1 else 1)' && [ \$(grep -c 'sun glitter over [0-9]* % of the sea in view' '$T/base.log' '$T/base.err' | awk -F: '{s += \$NF} END {print s}') -eq 1 ]"

# live: the same clip as a file source; the warning once, status.json's share
"$B/ripwatch" run --config "$T/glint4/pose.ini" --source "$T/glint4/video.y4m" --out "$T/live" \
    --set input.max_side=480 --set live.snapshot_s=2 >"$T/live.log" 2>&1
check "run: exits 0" [ $? -eq 0 ]
L=$(json "$T/live/status.json" "d['glare_sea_fraction']")
echo "  run on glint 4: status.json glare_sea_fraction $L"
check "run: status.json gives the share (>= 0.33), the log warns once" \
    bash -c "python3 -c 'import sys; sys.exit(0 if $L >= 0.33 else 1)' && [ \$(grep -c 'warning: .*sun glitter over' '$T/live.log') -eq 1 ]"
finish
