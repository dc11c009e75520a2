#!/usr/bin/env bash
# ground.sh - the Earth projection end to end: a synthetic clip made with a
# known pose, replayed with that pose (from the config, from a saved lookup
# table, from the flight log beside the video): the rip's centroid within
# 10 m of the true rip (latitude/longitude via GeographicLib's GeodSolve),
# its speed within 30 % of the clip maker's, GeoJSON written; damaged or
# mismatched tables refused.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "ground plane end to end in $T"

# 30 s (450 frames at 15 frames/s): the mean current's evidence, the
# default, needs fusion.min_watch_s (10 s) and then a few seconds more
"$B/ripwatch-synth" --scene one-rip --seed 11 --frames 450 --out "$T/c" >/dev/null
# 1. Pose from the configuration the clip maker wrote (no flight log).
"$B/ripwatch" replay "$T/c/video.y4m" --config "$T/c/pose.ini" --no-srt --out "$T/o1" --quiet 2>"$T/o1.log"
check "replay with a pose exits 0" [ $? -eq 0 ]
check "summary says ground plane" grep -q "ground plane (pose from config)" "$T/o1.log"
check "rips.geojson written" [ -s "$T/o1/rips.geojson" ]

# The true rip centroid in lat/lon: the clip maker's east/north offset from
# the nadir, through GeodSolve (direct problem).
read -r LAT0 LON0 E N SPEED <<<"$(python3 - "$T/c/scene.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
r = d["rips"][0]
print(d["camera"]["lat_deg"], d["camera"]["lon_deg"], r["truth_centroid_enu_m"][0],
      r["truth_centroid_enu_m"][1], r["truth_mean_speed_m_s"])
PY
)"
AZ=$(python3 -c "import math; print(math.degrees(math.atan2($E, $N)))")
S=$(python3 -c "import math; print(math.hypot($E, $N))")
read -r TLAT TLON _ <<<"$(echo "$LAT0 $LON0 $AZ $S" | GeodSolve -p 9)"
echo "  true rip centroid $TLAT $TLON ($E m east, $N m north of the nadir), speed $SPEED m/s"

eval_ground() { # rips.json -> "distance_m speed_ratio"
    python3 - "$1" "$TLAT" "$TLON" "$SPEED" <<'PY'
import json, sys, subprocess
d = json.load(open(sys.argv[1]))
tlat, tlon, tspeed = map(float, sys.argv[2:5])
if not d["regions"]:
    print("inf 0"); sys.exit()
r = max(d["regions"], key=lambda r: r["area_m2"])
out = subprocess.run(["GeodSolve", "-i", "-p", "6"], input="%r %r %r %r\n" % (tlat, tlon, r["centroid_lat"], r["centroid_lon"]),
                     capture_output=True, text=True).stdout.split()
print(float(out[2]), r["offshore_speed_m_s"] / tspeed)
PY
}
read -r DIST RATIO <<<"$(eval_ground "$T/o1/rips.json")"
echo "  pose from config: centroid $DIST m from the true rip, speed ratio $RATIO"
check "centroid within 10 m of the true rip" python3 -c "import sys; sys.exit(0 if $DIST <= 10 else 1)"
check "speed within 30 % of the clip maker's" python3 -c "import sys; sys.exit(0 if abs($RATIO - 1) <= 0.3 else 1)"
check "GeoJSON is a FeatureCollection of closed polygons" python3 - "$T/o1/rips.geojson" <<'PY'
import json, sys
g = json.load(open(sys.argv[1]))
assert g["type"] == "FeatureCollection" and g["features"]
for f in g["features"]:
    ring = f["geometry"]["coordinates"][0]
    assert f["geometry"]["type"] == "Polygon" and len(ring) >= 4 and ring[0] == ring[-1]
    lon, lat = ring[0]
    assert -180 <= lon <= 180 and -90 <= lat <= 90
PY

# 2. The same through a saved lookup table.
"$B/ripwatch-lut" --config "$T/c/pose.ini" --out "$T/c.lut" 2>/dev/null
check "ripwatch-lut writes a table" [ -s "$T/c.lut" ]
"$B/ripwatch" replay "$T/c/video.y4m" --lut "$T/c.lut" --no-srt --out "$T/o2" --quiet 2>/dev/null
check "replay --lut exits 0" [ $? -eq 0 ]
check "saved table gives the same regions" python3 - "$T/o1/rips.json" "$T/o2/rips.json" <<'PY'
import json, sys
a, b = (json.load(open(p))["regions"] for p in sys.argv[1:3])
assert len(a) == len(b) and all(abs(x["centroid_lat"] - y["centroid_lat"]) < 1e-7 for x, y in zip(a, b))
PY
# damaged: one byte flipped in the payload
python3 - "$T/c.lut" "$T/bad.lut" <<'PY'
import sys
b = bytearray(open(sys.argv[1], 'rb').read()); b[len(b) // 2] ^= 0x40
open(sys.argv[2], 'wb').write(b)
PY
"$B/ripwatch" replay "$T/c/video.y4m" --lut "$T/bad.lut" --no-srt --out "$T/o3" --quiet 2>"$T/bad.log"
check "damaged table refused (exit 1)" [ $? -eq 1 ]
check "damaged table: one line naming the file" bash -c "[ \$(wc -l < '$T/bad.log') -eq 1 ] && grep -q 'bad.lut: .*checksum' '$T/bad.log'"
# wrong frame size
"$B/ripwatch-lut" --config "$T/c/pose.ini" --size 640x360 --set camera.width=640 --set camera.height=360 --out "$T/big.lut" 2>/dev/null
"$B/ripwatch" replay "$T/c/video.y4m" --lut "$T/big.lut" --no-srt --out "$T/o4" --quiet 2>"$T/big.log"
check "table for another frame size refused" bash -c "grep -q 'big.lut: table is for 640x360 frames' '$T/big.log'"

# 3. Pose from the flight log beside the video (found automatically); the
#    configuration gives only the camera.
printf '[camera]\nhfov_deg = %s\n' "$(awk -F' = ' '/hfov_deg/ {print $2}' "$T/c/pose.ini")" > "$T/cam.ini"
"$B/ripwatch" replay "$T/c/video.y4m" --config "$T/cam.ini" --out "$T/o5" --quiet 2>"$T/o5.log"
check "replay with the flight log exits 0" [ $? -eq 0 ]
check "summary names the flight log" grep -q "pose from flight log .*video.srt" "$T/o5.log"
read -r DIST5 RATIO5 <<<"$(eval_ground "$T/o5/rips.json")"
echo "  pose from the flight log: centroid $DIST5 m from the true rip, speed ratio $RATIO5"
check "flight log: centroid within 10 m" python3 -c "import sys; sys.exit(0 if $DIST5 <= 10 else 1)"

# 3b. A pose that changes during the flight: the gimbal turns by 1 degree
#     half-way; the table is rebuilt (in steps, into the second slot) and
#     swapped in, and detection carries on.
mkdir -p "$T/turn"
cp "$T/c/video.y4m" "$T/turn/video.y4m"
python3 - "$T/c/video.srt" "$T/turn/video.srt" <<'PY'
import re, sys
blocks = open(sys.argv[1]).read().split("\n\n")
out = []
for k, b in enumerate(blocks):
    if k >= len(blocks) // 2:
        b = re.sub(r"gb_yaw: ([0-9.]+)", lambda m: "gb_yaw: %.6f" % (float(m.group(1)) + 1.0), b)
    out.append(b)
open(sys.argv[2], "w").write("\n\n".join(out))
PY
"$B/ripwatch" replay "$T/turn/video.y4m" --config "$T/cam.ini" --out "$T/o6" --quiet 2>/dev/null
check "turning gimbal: replay exits 0" [ $? -eq 0 ]
REB=$(python3 -c "import json; print(json.load(open('$T/o6/rips.json'))['pose']['lut_rebuilds'])")
YAW=$(python3 -c "import json; print(json.load(open('$T/o6/rips.json'))['pose']['yaw_deg'])")
echo "  turning gimbal: $REB table rebuild(s), final yaw $YAW"
check "turning gimbal: the table was rebuilt for the new pose" [ "$REB" -ge 1 ]
check "turning gimbal: the table in use has the new yaw" python3 -c "import sys; sys.exit(0 if abs($YAW - 91) < 0.01 else 1)"

# 4. ripwatch-lut queries: a pixel and back.
read -r PLAT PLON PD <<<"$("$B/ripwatch-lut" --config "$T/c/pose.ini" --pixel 100 200)"
read -r PU PV <<<"$("$B/ripwatch-lut" --config "$T/c/pose.ini" --geo "$PLAT" "$PLON" 0)"
check "--pixel then --geo returns to the pixel" python3 -c "import sys; sys.exit(0 if abs($PU-100) < 0.05 and abs($PV-200) < 0.05 else 1)"
"$B/ripwatch-lut" --config "$T/c/pose.ini" --geo 0 0 0 >/dev/null
check "--geo of a point on the other side of the Earth: not visible, exit 1" [ $? -eq 1 ]

# 5. ripwatch pose prints the log as CSV.
"$B/ripwatch" pose "$T/c/video.srt" > "$T/pose.csv"
check "ripwatch pose: header and one line per frame" bash -c "head -1 '$T/pose.csv' | grep -q '^frame,time_s,lat_deg,lon_deg,height_m,yaw_deg,pitch_deg,roll_deg$' && [ \$(wc -l < '$T/pose.csv') -eq 451 ]"

# 6. Flight logs without a position. A log whose every position is 0, 0 (a
#    drone without a fix) is refused by ripwatch pose (exit 1, one line naming
#    the file); beside a video, replay falls back to the configuration's
#    [pose], else the image plane, with a one-line note.
NOFIX=${RW_DATA:-tests/data}/dji-srt/variants/avata360_no_fix.SRT
"$B/ripwatch" pose "$NOFIX" >"$T/nofix.csv" 2>"$T/nofix.log"
check "ripwatch pose, every position 0, 0: exit 1" [ $? -eq 1 ]
check "ripwatch pose, every position 0, 0: one line naming the file, no CSV" bash -c \
    "[ \$(wc -l < '$T/nofix.log') -eq 1 ] && grep -q '^ripwatch: $NOFIX:1: no block has a GPS fix' '$T/nofix.log' && [ ! -s '$T/nofix.csv' ]"
"$B/ripwatch-synth" --scene one-rip --frames 30 --width 240 --height 136 --out "$T/z" >/dev/null
cp "$T/z/video.srt" "$T/z/log.srt"
sed -E 's/\[(latitude|longitude): [-0-9.]+\]/[\1: 0.000000]/g' "$T/z/log.srt" >"$T/z/video.srt"
"$B/ripwatch" replay "$T/z/video.y4m" --config "$T/z/pose.ini" --out "$T/z1" --quiet 2>"$T/z1.log"
check "no-fix log beside the video, [pose] in the config: replay exits 0" [ $? -eq 0 ]
check "no-fix log: one note naming the log, pose from the configuration" bash -c \
    "[ \$(grep -c 'no block has a GPS fix' '$T/z1.log') -eq 1 ] && grep -q 'video.srt:1: no block has a GPS fix (every position is 0, 0 or N/A); the pose comes from the configuration$' '$T/z1.log' && grep -q 'ground plane (pose from config)' '$T/z1.log' && [ \$(wc -l < '$T/z1.log') -eq 2 ]"
"$B/ripwatch" replay "$T/z/video.y4m" --out "$T/z2" --quiet 2>"$T/z2.log"
check "no-fix log, no config: replay exits 0" [ $? -eq 0 ]
check "no-fix log, no config: the image plane, with one note" bash -c \
    "grep -q 'video.srt:1: no block has a GPS fix (every position is 0, 0 or N/A); working in the image plane$' '$T/z2.log' && grep -q 'image-plane directions' '$T/z2.log' && [ \$(wc -l < '$T/z2.log') -eq 2 ]"

# 7. Gaps in the fix (15 fps, blocks of 66.7 ms). Blocks 10-20 without a fix
#    (0.73 s): interpolated, every frame has a position. A 90-frame clip with
#    blocks 6-70 (4.3 s) without a fix and the gimbal turned by 1 degree from
#    block 6 on: frames 5-69 (65) have no position, one note says so, and the
#    table follows the gimbal at the last position it had.
gap() { # CLIP FIRST LAST YAW_STEP: CLIP/video.srt from CLIP/log.srt
    python3 - "$1/log.srt" "$1/video.srt" "$2" "$3" "$4" <<'PY'
import re, sys
blocks = open(sys.argv[1]).read().strip("\n").split("\n\n")
a, z, dy = int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
out = []
for k, b in enumerate(blocks, start=1):
    if a <= k <= z:
        b = re.sub(r"\[(latitude|longitude): [-0-9.]+\]", r"[\1: 0.000000]", b)
    if k >= a:
        b = re.sub(r"gb_yaw: ([-0-9.]+)", lambda m: "gb_yaw: %.6f" % (float(m.group(1)) + dy), b)
    out.append(b)
open(sys.argv[2], "w").write("\n\n".join(out) + "\n")
PY
}
printf '[camera]\nhfov_deg = %s\n' "$(awk -F' = ' '/hfov_deg/ {print $2}' "$T/z/pose.ini")" > "$T/zcam.ini"
pose_field() { python3 -c "import json; print(json.load(open('$1'))['pose']['$2'])"; }
gap "$T/z" 10 20 0
"$B/ripwatch" replay "$T/z/video.y4m" --config "$T/zcam.ini" --out "$T/z3" --quiet --set fusion.mode=share 2>"$T/z3.log"
check "short gap: replay exits 0" [ $? -eq 0 ]
check "short gap: one note on the gap, interpolated" grep -q 'video.srt: no GPS fix in 11 of 30 blocks, 1 gap: blocks 10-20 (0.7 s, interpolated)' "$T/z3.log"
check "short gap: every frame has a position" [ "$(pose_field "$T/z3/rips.json" frames_without_position)" = 0 ]
"$B/ripwatch-synth" --scene one-rip --frames 90 --width 240 --height 136 --out "$T/g" >/dev/null
cp "$T/g/video.srt" "$T/g/log.srt"
gap "$T/g" 6 70 1
# (the share of frames raises the alerts of this 6 s clip within its gap)
"$B/ripwatch" replay "$T/g/video.y4m" --config "$T/zcam.ini" --out "$T/z4" --quiet --set fusion.mode=share 2>"$T/z4.log"
check "long gap: replay exits 0" [ $? -eq 0 ]
check "long gap: the log's note and one line on the frames without a position" bash -c \
    "grep -q 'blocks 6-70 (4.3 s, no position)' '$T/z4.log' && grep -q 'video.srt: 65 of 90 frames had no GPS position (no fix for more than 1 s): the lookup table kept the last position for them (angles and height from the log)$' '$T/z4.log'"
check "long gap: rips.json counts them" [ "$(pose_field "$T/z4/rips.json" frames_without_position)" = 65 ]
check "long gap: the table followed the gimbal at the last position" python3 - "$T/z4/rips.json" "$T/g/pose.ini" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))["pose"]
ini = dict(l.split(" = ") for l in open(sys.argv[2]).read().splitlines() if " = " in l)
assert p["lut_rebuilds"] >= 1 and abs(p["yaw_deg"] - 91.0) < 0.01, p
assert abs(p["lat_deg"] - float(ini["lat_deg"])) < 1e-7 and abs(p["lon_deg"] - float(ini["lon_deg"])) < 1e-7, p
assert p["last_frame_without_position"] is False
PY
check "long gap: alerts raised in the gap carry no position, later ones do" python3 - "$T/z4/rips.json" <<'PY'
import json, sys
al = json.load(open(sys.argv[1]))["alerts"]["list"]
assert al, "no alert raised"
for a in al:
    in_gap = 6 / 15 < a["raised_s"] <= 70 / 15
    r = a["at_raise"]
    if in_gap:
        assert r["lat"] is None and r.get("position_stale") is True, a
    else:
        assert r["lat"] is not None and "position_stale" not in r, a
assert any(6 / 15 < a["raised_s"] <= 70 / 15 for a in al), al
PY
finish
