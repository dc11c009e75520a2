#!/usr/bin/env bash
# synth.sh - ripwatch-synth end to end: the files it writes and their sizes,
# the Y4M frame count, the DJI-style video.srt (one block per frame, the pose
# of pose.ini), determinism (same seed -> same bytes, other seed -> other
# bytes), the truth masks (no rip on no-rip, two blobs on two-rips), the
# scene description (the truth centroid east/north of the nadir recomputed
# here from the mask and the camera), and one-line messages with exit 2 for
# bad arguments. Also ripwatch-eval on the synthetic truth.
#   bash tests/e2e/synth.sh BUILD_DIR
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
SYNTH="$B/ripwatch-synth"
EVAL="$B/ripwatch-eval"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "ripwatch-synth end to end in $T"

# Files, sizes and frame count of one clip: W H FRAMES DIR
check_clip() {
    python3 - "$@" <<'PY'
import sys, os, json, configparser
w, h, n, d = int(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
def fail(msg):
    print("    " + d + ": " + msg); sys.exit(1)
for f in ("video.y4m", "truth_rip.pgm", "truth_water.pgm", "pose.ini", "scene.json", "video.srt"):
    if not os.path.isfile(os.path.join(d, f)) or os.path.getsize(os.path.join(d, f)) == 0:
        fail(f + " missing or empty")
for f in ("truth_rip.pgm", "truth_water.pgm"):
    raw = open(os.path.join(d, f), "rb").read()
    parts = raw.split(maxsplit=4)
    if parts[0] != b"P5" or int(parts[1]) != w or int(parts[2]) != h or int(parts[3]) != 255:
        fail("%s header %r, want P5 %d %d 255" % (f, raw[:20], w, h))
    if len(raw) != len(b"P5\n%d %d\n255\n" % (w, h)) + w * h:
        fail("%s has %d bytes" % (f, len(raw)))
    vals = set(raw[-w * h:])
    if not vals <= {0, 255}:
        fail("%s has values other than 0/255: %s" % (f, sorted(vals)[:8]))
v = open(os.path.join(d, "video.y4m"), "rb").read()
hl = v.index(b"\n") + 1
head = v[:hl].split()
if head[0] != b"YUV4MPEG2" or b"W%d" % w not in head or b"H%d" % h not in head or b"C420mpeg2" not in head:
    fail("y4m header %r" % v[:hl])
fs = w * h + 2 * ((w + 1) // 2) * ((h + 1) // 2)
if (len(v) - hl) % (fs + 6) != 0:
    fail("y4m body %d bytes is not a whole number of %d-byte frames" % (len(v) - hl, fs + 6))
frames = (len(v) - hl) // (fs + 6)
if frames != n:
    fail("y4m has %d frames, want %d" % (frames, n))
if v[hl:hl + 6] != b"FRAME\n":
    fail("first frame header %r" % v[hl:hl + 6])
# studio range: luma within 16..235
y0 = v[hl + 6:hl + 6 + w * h]
if min(y0) < 16 or max(y0) > 235:
    fail("luma outside 16..235: %d..%d" % (min(y0), max(y0)))
ini = configparser.ConfigParser()
ini.read(os.path.join(d, "pose.ini"))
for sec, keys in (("camera", ("width", "height", "hfov_deg")),
                  ("pose", ("lat_deg", "lon_deg", "height_m", "yaw_deg", "pitch_deg", "roll_deg",
                            "takeoff_height_m"))):
    for k in keys:
        if not ini.has_option(sec, k):
            fail("pose.ini lacks [%s] %s" % (sec, k))
if int(ini["camera"]["width"]) != w or int(ini["camera"]["height"]) != h:
    fail("pose.ini size")
if not -90.0 <= float(ini["pose"]["pitch_deg"]) < 0.0:
    fail("pose.ini pitch %s" % ini["pose"]["pitch_deg"])
s = json.load(open(os.path.join(d, "scene.json")))
if s["width"] != w or s["height"] != h or s["frames"] != n:
    fail("scene.json size/frames")
if not 0.1 <= s["gsd_m_per_px"] <= 0.5:
    fail("scene.json gsd_m_per_px %s" % s["gsd_m_per_px"])
if float(ini["pose"]["takeoff_height_m"]) != 0.0:
    fail("pose.ini takeoff_height_m %s" % ini["pose"]["takeoff_height_m"])
# video.srt: DJI bracket style, one block per frame, FrameCnt = frame + 1,
# times at the clip's rate (ms, rounded), the pose of pose.ini in every block
import re
text = open(os.path.join(d, "video.srt"), encoding="utf-8").read()
blocks = [b for b in text.split("\n\n") if b.strip()]
if len(blocks) != n:
    fail("video.srt has %d blocks, want %d" % (len(blocks), n))
pose = ini["pose"]
gy = (float(pose["yaw_deg"]) + 180.0) % 360.0 - 180.0
for k, b in enumerate(blocks):
    lines = b.strip("\n").split("\n")
    if lines[0] != str(k + 1):
        fail("video.srt block %d numbered %r" % (k + 1, lines[0]))
    t = re.fullmatch(r"(\d\d):(\d\d):(\d\d),(\d\d\d) --> (\d\d):(\d\d):(\d\d),(\d\d\d)", lines[1])
    if not t:
        fail("video.srt block %d time line %r" % (k + 1, lines[1]))
    g = [int(x) for x in t.groups()]
    ms0 = ((g[0] * 60 + g[1]) * 60 + g[2]) * 1000 + g[3]
    ms1 = ((g[4] * 60 + g[5]) * 60 + g[6]) * 1000 + g[7]
    want0 = (2000 * k * s["fps_den"] + s["fps_num"]) // (2 * s["fps_num"])
    want1 = (2000 * (k + 1) * s["fps_den"] + s["fps_num"]) // (2 * s["fps_num"])
    if (ms0, ms1) != (want0, want1):
        fail("video.srt block %d at %d-%d ms, want %d-%d" % (k + 1, ms0, ms1, want0, want1))
    body = " ".join(lines[2:])
    if "FrameCnt: %d," % (k + 1) not in body:
        fail("video.srt block %d lacks FrameCnt: %d" % (k + 1, k + 1))
    vals = dict((m.group(1), float(m.group(2))) for m in re.finditer(r"(\w+): (-?[0-9.]+)", body))
    want = {"latitude": float(pose["lat_deg"]), "longitude": float(pose["lon_deg"]),
            "rel_alt": float(pose["height_m"]), "abs_alt": float(pose["height_m"]) + 10.0,
            "gb_yaw": gy, "gb_pitch": float(pose["pitch_deg"]), "gb_roll": float(pose["roll_deg"])}
    for key, v in want.items():
        if key not in vals or abs(vals[key] - v) > 1e-6:
            fail("video.srt block %d: %s = %s, want %s" % (k + 1, key, vals.get(key), v))
if s["srt"]["blocks"] != n or s["nadir_enu_m"] != [0.0, 0.0] or s["nadir_ground_m"] != s["camera"]["ground_m"]:
    fail("scene.json srt/nadir entries")
PY
}

# scene.json's per-rip truth statistics against the truth mask, recomputed
# here: each truth pixel weighted by the ground area of its corners, the
# centroid turned into east/north of the nadir with the heading yaw. DIR
rip_stats() {
    python3 - "$1" <<'PY'
import sys, os, json, math
d = sys.argv[1]
s = json.load(open(os.path.join(d, "scene.json")))
c = s["camera"]
w, h = s["width"], s["height"]
raw = open(os.path.join(d, "truth_rip.pgm"), "rb").read()[-w * h:]
p, yw, f = math.radians(c["pitch_deg"]), math.radians(c["yaw_deg"]), c["focal_px"]
assert c["roll_deg"] == 0.0
cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
X0, Y0 = c["ground_m"]
fwd, down = (0.0, math.cos(p), math.sin(p)), (0.0, math.sin(p), -math.cos(p))
def ground(u, v):
    dd = [fwd[i] * f + (1.0 if i == 0 else 0.0) * (u - cx) + down[i] * (v - cy) for i in range(3)]
    t = -c["height_m"] / dd[2]
    return X0 + t * dd[0], Y0 + t * dd[1]
A = SX = SY = 0.0
for i in range(w * h):
    if raw[i] < 128:
        continue
    u, v = i % w, i // w
    q = [ground(u + a, v + b) for a, b in ((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5))]
    a = 0.5 * abs(sum(q[k][0] * q[(k + 1) % 4][1] - q[(k + 1) % 4][0] * q[k][1] for k in range(4)))
    x, y = ground(u, v)
    A += a; SX += a * x; SY += a * y
dx, dy = SX / A - X0, SY / A - Y0
east, north = dx * math.cos(yw) + dy * math.sin(yw), -dx * math.sin(yw) + dy * math.cos(yw)
r = s["rips"][0]
e2, n2 = r["truth_centroid_enu_m"]
ok = abs(A - r["truth_area_m2"]) < 0.01 * A and abs(east - e2) < 0.05 and abs(north - n2) < 0.05
ok = ok and 0.3 <= r["truth_mean_speed_m_s"] <= 1.0 and abs(r["truth_heading_deg"] - c["yaw_deg"]) < 20.0
if not ok:
    print("    area %.2f m2 centroid E %.3f N %.3f; scene.json: %s" % (A, east, north, r))
    sys.exit(1)
PY
}

# Number of 8-connected blobs of >= 50 pixels in a PGM: PGM
blobs() {
    python3 - "$1" <<'PY'
import sys
raw = open(sys.argv[1], "rb").read()
p = raw.split(maxsplit=4)
w, h = int(p[1]), int(p[2])
pix = raw[-w * h:]
seen = bytearray(w * h)
count = 0
for s in range(w * h):
    if pix[s] < 128 or seen[s]:
        continue
    seen[s] = 1
    stack, size = [s], 0
    while stack:
        i = stack.pop()
        size += 1
        x, y = i % w, i // w
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                xx, yy = x + dx, y + dy
                if 0 <= xx < w and 0 <= yy < h:
                    j = yy * w + xx
                    if pix[j] >= 128 and not seen[j]:
                        seen[j] = 1
                        stack.append(j)
    if size >= 50:
        count += 1
print(count)
PY
}

md5() { md5sum "$1" | cut -d' ' -f1; }
json() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

# 1. The default clip: 480x270, 150 frames, and how long it takes.
t0=$(date +%s.%N)
"$SYNTH" --scene one-rip --seed 7 --out "$T/one" >/dev/null
rc=$?
t1=$(date +%s.%N)
check "one-rip (defaults) exits 0" [ $rc -eq 0 ]
echo "  one-rip 480x270x150 rendered in $(python3 -c "print('%.2f s' % ($t1 - $t0))")"
check "one-rip files, sizes, 150 frames" check_clip 480 270 150 "$T/one"
check "one-rip: truth has one blob" [ "$(blobs "$T/one/truth_rip.pgm")" = 1 ]
check "one-rip: scene.json lists one rip moving 0.1..0.6 px/frame" python3 -c "
import json,sys; d=json.load(open('$T/one/scene.json')); r=d['rips']
sys.exit(0 if len(r)==1 and 0.1<=r[0]['speed_px_per_frame_at_peak']<=0.6 and r[0]['truth_pixels']>500 else 1)"
check "one-rip: truth centroid east/north of the nadir, mean offshore speed and heading" rip_stats "$T/one"

# 2. Two rips and no rip (short clips), at another size.
"$SYNTH" --scene two-rips --seed 7 --out "$T/two" --frames 12 >/dev/null
check "two-rips exits 0" [ $? -eq 0 ]
check "two-rips files, sizes, 12 frames" check_clip 480 270 12 "$T/two"
check "two-rips: truth has two blobs" [ "$(blobs "$T/two/truth_rip.pgm")" = 2 ]
"$SYNTH" --scene no-rip --seed 7 --out "$T/none" --frames 12 --width 322 --height 181 >/dev/null
check "no-rip (322x181, odd size) exits 0" [ $? -eq 0 ]
check "no-rip files, sizes, 12 frames" check_clip 322 181 12 "$T/none"
check "no-rip: truth_rip is all zero" python3 -c "
import sys; raw=open('$T/none/truth_rip.pgm','rb').read(); sys.exit(0 if max(raw[-322*181:])==0 else 1)"
check "no-rip: truth_water has water and land" python3 -c "
import sys; raw=open('$T/none/truth_water.pgm','rb').read()[-322*181:]; f=sum(1 for b in raw if b)/len(raw); sys.exit(0 if 0.3<f<0.95 else 1)"
for sc in jitter oblique nadir; do
    "$SYNTH" --scene $sc --seed 3 --out "$T/$sc" --frames 4 >/dev/null
    check "$sc exits 0, files and sizes" check_clip 480 270 4 "$T/$sc"
done
check "nadir (camera offshore of the rip's shore end): truth centroid recomputed" rip_stats "$T/nadir"
"$SYNTH" --scene one-rip --seed 3 --out "$T/ntsc" --frames 40 --fps 30000/1001 >/dev/null
check "one-rip at 30000/1001 fps: video.srt times at 33.367 ms steps" check_clip 480 270 40 "$T/ntsc"
check "oblique: no rip in the truth" [ "$(blobs "$T/oblique/truth_rip.pgm")" = 0 ]

# 3. Determinism.
"$SYNTH" --scene one-rip --seed 7 --out "$T/a" --frames 12 >/dev/null
"$SYNTH" --scene one-rip --seed 7 --out "$T/b" --frames 12 >/dev/null
"$SYNTH" --scene one-rip --seed 8 --out "$T/c" --frames 12 >/dev/null
check "same seed: identical video.y4m md5" [ "$(md5 "$T/a/video.y4m")" = "$(md5 "$T/b/video.y4m")" ]
check "same seed: identical truth, pose and flight log" \
    sh -c "cmp -s '$T/a/truth_rip.pgm' '$T/b/truth_rip.pgm' && cmp -s '$T/a/pose.ini' '$T/b/pose.ini' && cmp -s '$T/a/video.srt' '$T/b/video.srt'"
check "different seed: different video.y4m" [ "$(md5 "$T/a/video.y4m")" != "$(md5 "$T/c/video.y4m")" ]
hl=$(head -1 "$T/a/video.y4m" | wc -c)
fb=$((480 * 270 * 3 / 2 + 6))
check "frames do not depend on the clip length (12 = first 12 of 150)" \
    cmp -s -n $((hl + 12 * fb)) "$T/a/video.y4m" "$T/one/video.y4m"

# 4. Bad arguments: exit 2 and one line naming the problem.
bad_args() {
    local want=$1
    shift
    "$SYNTH" "$@" >"$T/out.txt" 2>"$T/err.txt"
    local rc=$?
    [ $rc -eq 2 ] && [ "$(wc -l <"$T/err.txt")" -eq 1 ] && grep -q -- "$want" "$T/err.txt" && [ ! -s "$T/out.txt" ] ||
        { echo "    rc=$rc stderr: $(cat "$T/err.txt")"; return 1; }
}
check "unknown scene -> exit 2" bad_args "unknown scene 'beach'" --scene beach --seed 1 --out "$T/x"
check "missing --out -> exit 2" bad_args "--out DIR is required" --scene one-rip --seed 1
check "bad width -> exit 2" bad_args "--width" --scene one-rip --out "$T/x" --width abc
check "zero frames -> exit 2" bad_args "--frames" --out "$T/x" --frames 0
check "bad fps -> exit 2" bad_args "--fps" --out "$T/x" --fps 0
check "negative seed -> exit 2" bad_args "--seed" --out "$T/x" --seed -3
check "unknown option -> exit 2" bad_args "unknown option '--colour'" --out "$T/x" --colour red
check "option without value -> exit 2" bad_args "--seed needs a value" --out "$T/x" --seed
check "nothing written on bad arguments" [ ! -e "$T/x" ]
check "--help exits 0 and shows usage" sh -c "'$SYNTH' --help | grep -q 'usage: ripwatch-synth'"

# 5. ripwatch-eval on the synthetic truth.
"$EVAL" --likelihood "$T/one/truth_rip.pgm" --truth "$T/one/truth_rip.pgm" \
    --water "$T/one/truth_water.pgm" --curve "$T/curve.csv" >"$T/e1.json"
check "eval: truth against itself scores 1" python3 -c "
import json,sys; d=json.load(open('$T/e1.json'))
sys.exit(0 if d['auc_pr']==1 and d['ap']==1 and d['best_f1']==1 and d['iou_at_best_f1']==1 and d['positives']>0 else 1)"
check "eval: curve CSV header and 255 rows" \
    sh -c "head -1 '$T/curve.csv' | grep -qx 'threshold,precision,recall,f1,iou' && [ \$(wc -l <'$T/curve.csv') -eq 256 ]"
"$EVAL" --likelihood "$T/none/truth_water.pgm" --truth "$T/none/truth_rip.pgm" \
    --water "$T/none/truth_water.pgm" >"$T/e2.json"
check "eval: no-rip truth gives positives 0, nulls and flagged_fraction_0.3" python3 -c "
import json,sys; d=json.load(open('$T/e2.json'))
sys.exit(0 if d['positives']==0 and d['auc_pr'] is None and d['best_f1'] is None and d['flagged_fraction_0.3']==1 else 1)"
"$EVAL" --likelihood "$T/none/truth_rip.pgm" --truth "$T/one/truth_rip.pgm" >/dev/null 2>"$T/err.txt"
check "eval: size mismatch -> exit 2 naming both files" \
    sh -c "[ $? -eq 2 ] && grep -q 'none/truth_rip.pgm is 322x181 but .*one/truth_rip.pgm is 480x270' '$T/err.txt'"
"$EVAL" --likelihood "$T/one/video.y4m" --truth "$T/one/truth_rip.pgm" >/dev/null 2>"$T/err.txt"
check "eval: not a PGM -> exit 2 naming the file" \
    sh -c "[ $? -eq 2 ] && grep -q 'one/video.y4m (likelihood): cannot read' '$T/err.txt'"

finish
