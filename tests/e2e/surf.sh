#!/usr/bin/env bash
# surf.sh - ripwatch-surf (the independent clip renderer, docs/surf.md) end to
# end: --help and one-line errors with exit 2 (bad arguments) and 1 (write
# errors); every scene's files and their formats (P5 masks of 0/255, pose.ini
# keys, scene.json fields, a camera offset per frame), the truth mask
# non-empty and on water for the eight rip scenes and empty for the two
# without, its pixel count and centroid recomputed here from the PGM;
# determinism (same arguments -> same bytes, another seed -> other bytes),
# the video on standard output equal to the file; the Y4M header and frames;
# and the physics measured from the rendered frames by
# tests/e2e/surf_measure.py (its own camera model; the breaking band's gap at
# each rip, the drift in each rip's neck against the same waves without the
# current (--rip-scale 0), the wave fronts' speed) on
# straight, two and nadir at 480x270, and the drift check's control: none in
# the onset scene's neck before its rip starts.
#   bash tests/e2e/surf.sh BUILD_DIR
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
SURF="$B/ripwatch-surf"
MEASURE="$(dirname "$0")/surf_measure.py"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "ripwatch-surf end to end in $T"
SCENES="straight two oblique weak onset nadir glint overcast calm longshore"

# --help and argument errors
"$SURF" --help >"$T/help" 2>&1
check "--help exits 0" [ $? -eq 0 ]
check "--help names every scene" bash -c 'for s in '"$SCENES"'; do grep -q "^  $s " "$1" || exit 1; done' _ "$T/help"
bad_args() { # NAME EXPECTED-STATUS ARGS...: one line on stderr, that status
    local name=$1 want=$2
    shift 2
    "$SURF" "$@" >/dev/null 2>"$T/err"
    local rc=$?
    if [ "$rc" -eq "$want" ] && [ "$(wc -l <"$T/err")" -eq 1 ] && grep -q '^ripwatch-surf: ' "$T/err"; then
        ok "$name (exit $rc: $(cat "$T/err"))"
    else
        bad "$name: exit $rc, stderr: $(head -3 "$T/err")"
    fi
}
bad_args "unknown scene" 2 --scene reef --out "$T/x"
bad_args "no --out" 2 --scene straight
bad_args "odd width" 2 --scene straight --out "$T/x" --width 481
bad_args "zero frames" 2 --scene straight --out "$T/x" --frames 0
bad_args "bad fps" 2 --scene straight --out "$T/x" --fps fast
bad_args "pitch above -10" 2 --scene straight --out "$T/x" --pitch -5
bad_args "unknown option" 2 --scene straight --out "$T/x" --colour red
touch "$T/file"
bad_args "output directory under a file" 1 --scene straight --out "$T/file/sub" --frames 1 --video none
bad_args "unwritable video path" 1 --scene straight --out "$T/x" --frames 1 --video "$T/nodir/v.y4m"

# every scene's files, formats and truth (no video: the masks and scene.json
# do not depend on it)
for s in $SCENES; do
    "$SURF" --scene "$s" --seed 3 --out "$T/m_$s" --width 480 --height 270 --video none 2>/dev/null
done
check "every scene's files, pose.ini and scene.json; truth on water, non-empty with a rip, empty without; the per-pixel current and ground agree with the masks and scene.json" \
    python3 - "$T" $SCENES <<'PY'
import array, configparser, json, math, os, sys
T, scenes = sys.argv[1], sys.argv[2:]
def fail(m):
    print("    " + m); sys.exit(1)
for s in scenes:
    d = os.path.join(T, "m_" + s)
    masks = {}
    for f in ("truth_rip.pgm", "truth_water.pgm"):
        raw = open(os.path.join(d, f), "rb").read()
        head = raw.split(maxsplit=4)
        if head[:4] != [b"P5", b"480", b"270", b"255"] or len(raw) != len(b"P5\n480 270\n255\n") + 480 * 270:
            fail("%s/%s: header %r, %d bytes" % (s, f, raw[:16], len(raw)))
        px = raw[-480 * 270:]
        if not set(px) <= {0, 255}:
            fail("%s/%s has values other than 0 and 255" % (s, f))
        masks[f] = px
    rip, water = masks["truth_rip.pgm"], masks["truth_water.pgm"]
    nrip = sum(1 for v in rip if v)
    if any(r and not w for r, w in zip(rip, water)):
        fail("%s: rip pixels off the water" % s)
    if not 0.2 * len(water) < sum(1 for v in water if v) < len(water):
        fail("%s: water covers %d of %d pixels" % (s, sum(1 for v in water if v), len(water)))
    ini = configparser.ConfigParser()
    ini.read(os.path.join(d, "pose.ini"))
    for sec, keys in (("camera", ("width", "height", "hfov_deg")),
                      ("pose", ("lat_deg", "lon_deg", "height_m", "yaw_deg", "pitch_deg", "roll_deg", "takeoff_height_m"))):
        for k in keys:
            if not ini.has_option(sec, k):
                fail("%s: pose.ini lacks [%s] %s" % (s, sec, k))
    if ini["pose"]["takeoff_height_m"] != "0" or ini["camera"]["width"] != "480":
        fail("%s: pose.ini %s" % (s, dict(ini["pose"])))
    j = json.load(open(os.path.join(d, "scene.json")))
    for k in ("generator", "scene", "seed", "width", "height", "fps", "frames", "camera", "gsd_m_per_px", "enu",
              "waves", "currents", "rips", "camera_offsets_px", "truth", "bathymetry", "tracers", "texture", "light",
              "sensor"):
        if k not in j:
            fail("%s: scene.json lacks %s" % (s, k))
    if j["scene"] != s or j["seed"] != 3 or j["generator"] != "ripwatch-surf":
        fail("%s: scene.json names %s seed %s" % (s, j["scene"], j["seed"]))
    if len(j["camera_offsets_px"]) != j["frames"] or j["camera_offsets_px"][0] != [0.0, 0.0]:
        fail("%s: %d camera offsets for %d frames, the first %s" % (s, len(j["camera_offsets_px"]), j["frames"],
                                                                   j["camera_offsets_px"][0]))
    want = 0 if s in ("calm", "longshore") else (2 if s == "two" else 1)
    if len(j["rips"]) != want:
        fail("%s: %d rips" % (s, len(j["rips"])))
    if (nrip > 0) != (want > 0) or j["pixels"]["rip"] != nrip:
        fail("%s: %d rip pixels in the mask, %d in scene.json" % (s, nrip, j["pixels"]["rip"]))
    # per rip: its mask pixels (split between rips by the nearer truth centroid) recomputed here
    sums = [[0, 0.0, 0.0] for _ in j["rips"]]
    for i, v in enumerate(rip):
        if v:
            u, w = i % 480, i // 480
            k = min(range(len(j["rips"])), key=lambda n: (u - j["rips"][n]["truth_centroid_px"][0]) ** 2 +
                    (w - j["rips"][n]["truth_centroid_px"][1]) ** 2)
            sums[k][0] += 1
            sums[k][1] += u
            sums[k][2] += w
    for r, (n, su, sv) in zip(j["rips"], sums):
        for k in ("peak_speed_m_s", "width_m", "onset_s", "neck_at_shore", "truth_centroid", "truth_centroid_px",
                  "truth_mean_offshore_m_s", "shore_normal_heading_deg", "amplitude_per_frame"):
            if k not in r:
                fail("%s: rip %d lacks %s" % (s, r["id"], k))
        for k in ("ground_m", "lat_deg", "lon_deg"):
            if k not in r["neck_at_shore"] or k not in r["truth_centroid"]:
                fail("%s: rip %d position lacks %s" % (s, r["id"], k))
        if n != r["truth_pixels"] or abs(su / n - r["truth_centroid_px"][0]) > 0.01 or \
                abs(sv / n - r["truth_centroid_px"][1]) > 0.01:
            fail("%s: rip %d: %d pixels centred (%.2f, %.2f) here, scene.json %d at %s" %
                 (s, r["id"], n, su / n, sv / n, r["truth_pixels"], r["truth_centroid_px"]))
        thr = max(0.15, 0.35 * r["peak_speed_m_s"])
        if not thr <= r["truth_mean_offshore_m_s"] <= r["peak_speed_m_s"]:
            fail("%s: rip %d mean offshore %.3f outside [%.3f, %.3f]" % (s, r["id"], r["truth_mean_offshore_m_s"],
                                                                       thr, r["peak_speed_m_s"]))
    if s == "onset" and j["rips"][0]["onset_s"] != 10.0:
        fail("onset: the rip starts at %s s" % j["rips"][0]["onset_s"])
    # the per-pixel truth: PFM, 3 floats a pixel, rows bottom to top
    pfm = {}
    for f in ("truth_current.pfm", "truth_ground.pfm"):
        raw = open(os.path.join(d, f), "rb").read()
        head = b"PF\n480 270\n-1.0\n"
        if not raw.startswith(head) or len(raw) != len(head) + 12 * 480 * 270:
            fail("%s/%s: header %r, %d bytes" % (s, f, raw[:16], len(raw)))
        a = array.array("f")
        a.frombytes(raw[len(head):])
        if sys.byteorder != "little":
            a.byteswap()
        pfm[f] = [a[(269 - y) * 1440:(270 - y) * 1440] for y in range(270)]  # top row first
    cur, gnd = pfm["truth_current.pfm"], pfm["truth_ground.pfm"]
    sums = [[0.0, 0.0, 0.0] for _ in j["rips"]]
    for i in range(480 * 270):
        u, w = i % 480, i // 480
        c, g = cur[w][3 * u:3 * u + 3], gnd[w][3 * u:3 * u + 3]
        if (c[2] > 0) != bool(water[i]) or (water[i] and not (g[2] == 1 and g[1] >= 0)) or \
                (not water[i] and g[2] == 1 and g[1] >= 0) or (not water[i] and (c[0] or c[1])):
            fail("%s: pixel (%d, %d): current %s, ground %s, water %d" % (s, u, w, list(c), list(g), water[i]))
        if rip[i]:
            k = min(range(len(j["rips"])), key=lambda n: (u - j["rips"][n]["truth_centroid_px"][0]) ** 2 +
                    (w - j["rips"][n]["truth_centroid_px"][1]) ** 2)
            sums[k][0] += c[2]
            sums[k][1] += c[2] * c[0]
            sums[k][2] += c[2] * c[1]
    for r, (sa, sv, su) in zip(j["rips"], sums):
        if not sa > 0:
            fail("%s: rip %d: no ground area under its mask in the PFM" % (s, r["id"]))
        mu, mv = r["truth_mean_current_m_s"]
        if abs(sa - r["truth_area_m2"]) > 1e-3 * sa or abs(sv / sa - r["truth_mean_offshore_m_s"]) > 1e-3 or \
                abs(sv / sa - mv) > 1e-3 or abs(su / sa - mu) > 1e-3:
            fail("%s: rip %d over its mask: %.2f m^2, mean current (%.4f, %.4f) m/s in the PFM; scene.json "
                 "%.2f, (%.4f, %.4f)" % (s, r["id"], sa, su / sa, sv / sa, r["truth_area_m2"], mu, mv))
        # the ground a pixel sees, at the pixels scene.json gives for the rip's points
        for pt in ("neck_at_shore", "peak"):
            (pu, pv), (gx, gy) = r[pt]["pixel"], r[pt]["ground_m"]
            if not (0 <= pu < 479 and 0 <= pv < 269):
                continue
            u0, v0 = int(pu), int(pv)
            tu, tv = pu - u0, pv - v0
            bil = [sum(gnd[v0 + dv][3 * (u0 + du) + q] * (tu if du else 1 - tu) * (tv if dv else 1 - tv)
                       for du in (0, 1) for dv in (0, 1)) for q in (0, 1)]
            if math.hypot(bil[0] - gx, bil[1] - gy) > 0.05 * max(1.0, j["gsd_m_per_px"] * 10):
                fail("%s: rip %d %s: pixel %s sees (%.2f, %.2f) in truth_ground.pfm, scene.json (%.2f, %.2f)"
                     % (s, r["id"], pt, r[pt]["pixel"], bil[0], bil[1], gx, gy))
PY
check "every scene: this script's own camera puts the rips where scene.json says" \
    bash -c 'for s in '"$SCENES"'; do python3 "$1" "$2/m_$s" geometry >/dev/null || { echo "    $s"; exit 1; }; done' \
    _ "$MEASURE" "$T"

# determinism and the video on standard output
"$SURF" --scene straight --seed 1 --out "$T/d1" --width 480 --height 270 --frames 4 2>/dev/null
"$SURF" --scene straight --seed 1 --out "$T/d2" --width 480 --height 270 --frames 4 2>/dev/null
"$SURF" --scene straight --seed 2 --out "$T/d3" --width 480 --height 270 --frames 4 2>/dev/null
"$SURF" --scene straight --seed 1 --out "$T/d4" --width 480 --height 270 --frames 4 --video - 2>/dev/null >"$T/stdout.y4m"
check "same arguments, same bytes (video, masks, pose.ini, scene.json)" bash -c \
    'for f in video.y4m truth_rip.pgm truth_water.pgm truth_current.pfm truth_ground.pfm pose.ini scene.json; do cmp -s "$1/d1/$f" "$1/d2/$f" || exit 1; done' _ "$T"
check "another seed, other bytes" bash -c '! cmp -s "$1/d1/video.y4m" "$1/d3/video.y4m" && ! cmp -s "$1/d1/scene.json" "$1/d3/scene.json"' _ "$T"
check "--video - writes the same stream to standard output" cmp -s "$T/d1/video.y4m" "$T/stdout.y4m"
# --rip-scale: 1 is the default (same bytes); 0 keeps the channel, no rip flows, no truth
"$SURF" --scene straight --seed 1 --out "$T/r1" --width 480 --height 270 --frames 4 --rip-scale 1 2>/dev/null
"$SURF" --scene straight --seed 1 --out "$T/r0" --width 480 --height 270 --frames 4 --rip-scale 0 2>/dev/null
check "--rip-scale 1 gives the default's bytes; 0: no rip pixel in the truth, rip speed 0, other frames" python3 - "$T" <<'PY'
import filecmp, json, sys
t = sys.argv[1]
assert filecmp.cmp(t + "/d1/video.y4m", t + "/r1/video.y4m", shallow=False)
d = json.load(open(t + "/r0/scene.json"))
assert d["pixels"]["rip"] == 0 and d["rips"][0]["peak_speed_m_s"] == 0, d["pixels"]
assert not filecmp.cmp(t + "/d1/video.y4m", t + "/r0/video.y4m", shallow=False)
PY
"$SURF" --scene straight --seed 1 --out "$T/rbad" --rip-scale 4 2>"$T/rbad.log"
rc=$?
check "--rip-scale 4: exit 2, one line naming the value" bash -c '[ "$2" -eq 2 ] && [ "$(wc -l < "$1")" -eq 1 ] && grep -q "rip-scale .4. is not in 0..3" "$1"' _ "$T/rbad.log" "$rc"
check "Y4M: header, four frames of 4:2:0, studio-range luma" python3 - "$T/d1/video.y4m" <<'PY'
import sys
v = open(sys.argv[1], "rb").read()
hl = v.index(b"\n") + 1
head = v[:hl].split()
assert head[0] == b"YUV4MPEG2" and b"W480" in head and b"H270" in head and b"F30:1" in head, head
assert b"C420jpeg" in head and b"Ip" in head, head
fs = 480 * 270 + 2 * 240 * 135
assert len(v) - hl == 4 * (fs + 6), len(v)
for k in range(4):
    o = hl + k * (fs + 6)
    assert v[o:o + 6] == b"FRAME\n"
    y = v[o + 6:o + 6 + 480 * 270]
    assert 16 <= min(y) and max(y) <= 235, (min(y), max(y))
    assert max(y) - min(y) > 100  # foam and water, not a flat frame
PY

# the physics, from the frames (two wave periods; the drift against the same
# waves without the current, --rip-scale 0: the Stokes drift cancels)
for s in straight two nadir; do
    "$SURF" --scene "$s" --seed 1 --out "$T/p_$s" --width 480 --height 270 --frames 600 2>"$T/p_$s.log"
    check "$s: rendered ($(grep -o '[0-9.]* ms a frame' "$T/p_$s.log"))" [ -s "$T/p_$s/video.y4m" ]
    "$SURF" --scene "$s" --seed 1 --out "$T/p0_$s" --width 480 --height 270 --frames 600 \
        --rip-scale 0 2>/dev/null
    python3 "$MEASURE" "$T/p_$s" gap drift waves --control="$T/p0_$s" >"$T/p_$s.out"
    rc=$?
    sed 's/^/  /' "$T/p_$s.out"
    check "$s: gap at each rip, offshore drift in each neck, fronts at the phase speed" [ "$rc" -eq 0 ]
done
# the control: the same drift measurement finds nothing before a rip exists
"$SURF" --scene onset --seed 1 --out "$T/p_onset" --width 480 --height 270 --frames 300 2>/dev/null
python3 "$MEASURE" "$T/p_onset" still >"$T/p_onset.out"
rc=$?
sed 's/^/  /' "$T/p_onset.out"
check "onset: no offshore drift in the neck before the rip starts (the drift check's control)" [ "$rc" -eq 0 ]
finish
