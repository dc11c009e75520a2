#!/usr/bin/env bash
# synth.sh - ripwatch-synth end to end: the files it writes and their sizes,
# the Y4M frame count, the DJI-style video.srt (one block per frame, the pose
# of pose.ini), determinism (same seed -> same bytes, other seed -> other
# bytes), the truth masks (no rip on no-rip, two blobs on two-rips), the
# scene description (the truth centroid east/north of the nadir recomputed
# here from the mask and the camera), and one-line messages with exit 2 for
# bad arguments. The later conditions: drift (offsets growing to 10-20 px,
# the shift between frame 0 and the last frame measured on the sand, no
# clamped border, the gimbal of each frame in video.srt, the truth in frame
# 0's pixels), high (< 0.15 px/frame), overcast (saturation and value of
# water and sand on the rendered frame), jetty (the structure mask, the rip
# along one side and past the tip), curved (the shoreline's bend and the rip
# along the local shore normal), each deterministic. Also ripwatch-eval on
# the synthetic truth.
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
s = json.load(open(os.path.join(d, "scene.json")))
pgms = ["truth_rip.pgm", "truth_water.pgm"]
if s["scene"] == "jetty":
    pgms.append("truth_structure.pgm")
elif os.path.exists(os.path.join(d, "truth_structure.pgm")):
    fail("truth_structure.pgm written for a scene without structures")
for f in pgms:
    if not os.path.isfile(os.path.join(d, f)):
        fail(f + " missing")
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
# drift: the gimbal angles of each frame are listed in scene.json (5 decimals)
drift = s.get("camera_drift")
tol = 1e-5 if drift else 1e-6
if drift and (len(drift["gb_yaw_deg"]) != n or len(drift["gb_pitch_deg"]) != n):
    fail("scene.json camera_drift lists %d yaws, %d pitches for %d frames" %
         (len(drift["gb_yaw_deg"]), len(drift["gb_pitch_deg"]), n))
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
    if drift:
        want["gb_yaw"] = (drift["gb_yaw_deg"][k] + 180.0) % 360.0 - 180.0
        want["gb_pitch"] = drift["gb_pitch_deg"][k]
        if k == 0 and (abs(want["gb_yaw"] - gy) > 1e-6 or abs(want["gb_pitch"] - float(pose["pitch_deg"])) > 1e-6):
            fail("video.srt: frame 0's gimbal is not the pose of pose.ini")
    for key, v in want.items():
        if key not in vals or abs(vals[key] - v) > tol:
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

# Shared by the checks of the later scenes: the frames of a Y4M (luma and
# 4:2:0 chroma planes), PGM masks, HSV as OpenCV defines it.
cat >"$T/synthlib.py" <<'PY'
import json, math, os
def pgm(path):
    raw = open(path, "rb").read()
    p = raw.split(maxsplit=4)
    w, h = int(p[1]), int(p[2])
    return w, h, raw[-w * h:]
def y4m_frame(path, k):
    v = open(path, "rb").read()
    hl = v.index(b"\n") + 1
    head = v[:hl].split()
    w = int([x for x in head if x.startswith(b"W")][0][1:])
    h = int([x for x in head if x.startswith(b"H")][0][1:])
    cw, ch = (w + 1) // 2, (h + 1) // 2
    fs = w * h + 2 * cw * ch
    o = hl + k * (fs + 6) + 6
    return w, h, v[o:o + w * h], v[o + w * h:o + w * h + cw * ch], v[o + w * h + cw * ch:o + fs]
def hsv_blocks(d, k, mask):
    """(S, V) of each 2x2 block of frame k whose 4 pixels are all inside mask
    (a predicate on the pixel index): the block's mean luma and its chroma
    turned back into RGB (BT.601 studio range), S = (max-min)/max, V = max."""
    w, h, Y, U, V = y4m_frame(os.path.join(d, "video.y4m"), k)
    cw = (w + 1) // 2
    out = []
    for j in range(h // 2):
        for i in range(w // 2):
            idx = (2 * j * w + 2 * i, 2 * j * w + 2 * i + 1, (2 * j + 1) * w + 2 * i, (2 * j + 1) * w + 2 * i + 1)
            if not all(mask(q) for q in idx):
                continue
            y = (sum(Y[q] for q in idx) / 4.0 - 16.0) / 219.0
            cb, cr = (U[j * cw + i] - 128.0) / 224.0, (V[j * cw + i] - 128.0) / 224.0
            rgb = [min(1.0, max(0.0, c)) for c in (y + 1.402 * cr, y - 0.344136 * cb - 0.714136 * cr, y + 1.772 * cb)]
            mx, mn = max(rgb), min(rgb)
            out.append(((mx - mn) / mx if mx > 0 else 0.0, mx))
    return out
def components(w, h, pix, minsize=20):
    """8-connected components of pixels >= 128, each a list of indices."""
    seen = bytearray(w * h)
    comps = []
    for s0 in range(w * h):
        if pix[s0] < 128 or seen[s0]:
            continue
        seen[s0] = 1
        stack, comp = [s0], []
        while stack:
            i = stack.pop()
            comp.append(i)
            x, y = i % w, i // w
            for dy in (-1, 0, 1):
                for dx in (-1, 0, 1):
                    xx, yy = x + dx, y + dy
                    if 0 <= xx < w and 0 <= yy < h:
                        j = yy * w + xx
                        if pix[j] >= 128 and not seen[j]:
                            seen[j] = 1
                            stack.append(j)
        if len(comp) >= minsize:
            comps.append(comp)
    return comps
def camera(s):
    """pixel -> ground point on the plane z = 0 of scene.json's camera (no roll)."""
    c = s["camera"]
    w, h = s["width"], s["height"]
    p, f = math.radians(c["pitch_deg"]), c["focal_px"]
    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    X0, Y0 = c["ground_m"]
    fwd, down = (0.0, math.cos(p), math.sin(p)), (0.0, math.sin(p), -math.cos(p))
    def ground(u, v):
        dd = [fwd[i] * f + (1.0 if i == 0 else 0.0) * (u - cx) + down[i] * (v - cy) for i in range(3)]
        t = -c["height_m"] / dd[2]
        return X0 + t * dd[0], Y0 + t * dd[1]
    return ground
PY
export PYTHONPATH="$T"

# drift: the offsets, the image shift between frame 0 and the last frame
# measured on the (static) sand, no clamped border, the gimbal angles of the
# flight log, the truth in frame 0's pixels. DIR ONE_RIP_DIR_SAME_SEED
drift_checks() {
    python3 - "$@" <<'PY'
import sys, os, json, math
from synthlib import *
d, one = sys.argv[1], sys.argv[2]
s = json.load(open(os.path.join(d, "scene.json")))
def fail(msg):
    print("    " + msg); sys.exit(1)
off, jit, cd = s["camera_offsets_px"], s["jitter_offsets_px"], s["camera_drift"]
n, fps = s["frames"], s["fps_num"] / s["fps_den"]
if off[0] != [0.0, 0.0]:
    fail("frame 0 offset %s, want [0, 0] (the reference)" % off[0])
tot = math.hypot(*off[-1])
if not 10.0 <= tot <= 20.0:
    fail("offset at the last frame %s: |%.2f| px, want 10..20" % (off[-1], tot))
mags = [abs(off[k][0]) for k in (0, n // 4, n // 2, 3 * n // 4, n - 1)]
if mags != sorted(mags):
    fail("horizontal offset does not grow steadily: %s" % mags)
if max(max(abs(a), abs(b)) for a, b in jit) > 1.0 + 1e-9:
    fail("jitter part over 1 px")
w2 = 2 * math.pi / cd["variation_period_s"]
for k in range(n):
    t = k / fps
    g = t + cd["rate_variation"] / w2 * (math.cos(cd["variation_phase_rad"]) - math.cos(w2 * t + cd["variation_phase_rad"]))
    for a in range(2):
        if abs(off[k][a] - (cd["rate_px_s"][a] * g + jit[k][a])) > 2e-3:
            fail("frame %d: offset %s is not drift + jitter" % (k, off[k]))
# the shift between frame 0 and the last frame, on the sand (a brute-force
# SSD search over integer shifts between 0 and the listed offset, then a
# parabola through the best and its neighbours): last(u, v) = frame0(u + dx, v + dy)
w, h, Y0, _, _ = y4m_frame(os.path.join(d, "video.y4m"), 0)
_, _, Y1, _, _ = y4m_frame(os.path.join(d, "video.y4m"), n - 1)
_, _, water = pgm(os.path.join(d, "truth_water.pgm"))
ex, ey = off[-1]
rows = [v for v in range(h) if all(water[v * w + u] == 0 for u in range(w))]
r0, r1 = min(rows) + 10, max(rows) - 10  # sand rows, kept clear of the frame by the vertical search range
c0, c1 = 40, w - 40
def ssd(sx, sy):
    t = 0
    for v in range(r0, r1):
        a = Y1[v * w + c0:v * w + c1]
        b = Y0[(v + sy) * w + c0 + sx:(v + sy) * w + c1 + sx]
        t += sum((p - q) * (p - q) for p, q in zip(a, b))
    return t
xs = range(int(math.floor(min(0.0, ex))) - 2, int(math.ceil(max(0.0, ex))) + 3)
ys = range(max(int(math.floor(min(0.0, ey))) - 2, min(rows) - r0), min(int(math.ceil(max(0.0, ey))) + 3, max(rows) - r1 + 1))
tab = dict(((sx, sy), ssd(sx, sy)) for sx in xs for sy in ys)
bx, by = min(tab, key=tab.get)
def para(m, z, p):
    den = m - 2 * z + p
    return 0.0 if den <= 0 else 0.5 * (m - p) / den
if (bx - 1, by) not in tab or (bx + 1, by) not in tab or (bx, by - 1) not in tab or (bx, by + 1) not in tab:
    fail("shift search: best (%d, %d) at the edge of the range" % (bx, by))
mx = bx + para(tab[(bx - 1, by)], tab[(bx, by)], tab[(bx + 1, by)])
my = by + para(tab[(bx, by - 1)], tab[(bx, by)], tab[(bx, by + 1)])
print("    measured shift frame 0 -> %d: (%.2f, %.2f) px; scene.json: (%.2f, %.2f)" % (n - 1, mx, my, ex, ey))
if abs(mx - ex) > 0.35 or abs(my - ey) > 0.35:
    fail("measured shift differs from scene.json's offset")
# no clamped border: next to each edge of the last frame, neighbouring
# columns (rows) differ about as much as they do at that edge of frame 0 (a
# clamped border would repeat one column or row over the offset's width)
def coldiff(Y, c):
    return sum(abs(Y[v * w + c] - Y[v * w + c + 1]) for v in range(h)) / h
def rowdiff(Y, r):
    return sum(abs(Y[r * w + u] - Y[(r + 1) * w + u]) for u in range(w)) / w
for name, f in (("left", lambda Y: coldiff(Y, 0)), ("right", lambda Y: coldiff(Y, w - 2)),
                ("top", lambda Y: rowdiff(Y, 0)), ("bottom", lambda Y: rowdiff(Y, h - 2))):
    if f(Y1) < 0.3 * f(Y0):
        fail("the %s border of the last frame looks clamped: neighbour difference %.2f, frame 0 %.2f" % (name, f(Y1), f(Y0)))
# the gimbal yaw that shifts the centre by dx: about atan(dx / (f cos pitch))
c = s["camera"]
want = math.degrees(math.atan(ex / (c["focal_px"] * math.cos(math.radians(c["pitch_deg"])))))
got = cd["gb_yaw_deg"][-1] - c["yaw_deg"]
if abs(got - want) > 0.05 * abs(want) + 0.01:
    fail("gimbal yaw change %.3f deg for %.2f px, want ~%.3f" % (got, ex, want))
# truth in frame 0's pixels: the static one-rip view of the same seed
for f in ("truth_rip.pgm", "truth_water.pgm"):
    if open(os.path.join(d, f), "rb").read() != open(os.path.join(one, f), "rb").read():
        fail(f + " differs from one-rip's (same seed)")
PY
}

# overcast: low saturation of water and sand, measured on the rendered frame
# through the truth masks, against one-rip of the same seed. DIR ONE_RIP_DIR
overcast_checks() {
    python3 - "$@" <<'PY'
import sys, os
from synthlib import *
def fail(msg):
    print("    " + msg); sys.exit(1)
res = {}
for d in sys.argv[1:3]:
    w, h, wat = pgm(os.path.join(d, "truth_water.pgm"))
    water = hsv_blocks(d, 0, lambda q: wat[q] != 0)
    sand = hsv_blocks(d, 0, lambda q: wat[q] == 0)
    m = lambda l, i: sum(x[i] for x in l) / len(l)
    vs = sorted(x[1] for x in water)
    res[d] = (m(water, 0), m(water, 1), m(sand, 0), m(sand, 1), vs[int(0.99 * len(vs))])
    print("    %s: water S %.3f V %.3f, sand S %.3f V %.3f, water V 99th pct %.3f" % ((d,) + res[d]))
ws, wv, ss, sv, w99 = res[sys.argv[1]]
if not (ws < 0.12 and ss < 0.20 and abs(sv - wv) < 0.2 and 0.35 < wv < 0.75 and 0.35 < sv < 0.75):
    fail("overcast colours out of bounds")
if not (0.7 < w99 < 0.9):
    fail("overcast foam: 99th percentile of water value %.3f, want 0.7..0.9" % w99)
if not res[sys.argv[2]][0] > 0.3:
    fail("one-rip's water is not saturated: the check would not tell the palettes apart")
PY
}

# jetty: the structure mask (a jetty joined to the beach, a detached
# breakwater), no water or rip on it, the rip on one side of the jetty and
# past its tip, scene.json's structures against the masks. DIR
jetty_checks() {
    python3 - "$@" <<'PY'
import sys, os, json
from synthlib import *
d = sys.argv[1]
def fail(msg):
    print("    " + msg); sys.exit(1)
s = json.load(open(os.path.join(d, "scene.json")))
w, h, st = pgm(os.path.join(d, "truth_structure.pgm"))
_, _, wat = pgm(os.path.join(d, "truth_water.pgm"))
_, _, rip = pgm(os.path.join(d, "truth_rip.pgm"))
if any(st[i] and (wat[i] or rip[i]) for i in range(w * h)):
    fail("water or rip on structure pixels")
comps = components(w, h, st)
if len(comps) != 2:
    fail("truth_structure has %d components, want 2" % len(comps))
def outside_neighbours(comp):
    cs = set(comp)
    out = set()
    for i in comp:
        x, y = i % w, i // w
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            xx, yy = x + dx, y + dy
            if 0 <= xx < w and 0 <= yy < h and (yy * w + xx) not in cs:
                out.add(yy * w + xx)
    return out
kinds = []
for comp in comps:
    nb = outside_neighbours(comp)
    land = sum(1 for i in nb if not wat[i])
    kinds.append("jetty" if land > 0 else "breakwater")
    if land == 0 and not all(wat[i] for i in nb):
        fail("breakwater touches something other than water")
if sorted(kinds) != ["breakwater", "jetty"]:
    fail("components: %s, want one joined to land and one surrounded by water" % kinds)
js = dict((t["type"], t) for t in s["structures"])
for comp, kind in zip(comps, kinds):
    if js[kind]["pixels"] != len(comp):
        fail("%s: %d pixels in the mask, scene.json says %d" % (kind, len(comp), js[kind]["pixels"]))
j, b = js["jetty"], js["breakwater"]
if not (4 <= j["width_m"] <= 6 and 50 <= j["length_m"] <= 70 and j["connected_to_land"] and j["y_m"][0] < 0):
    fail("jetty size %s" % j)
if not (4 <= b["y_m"][1] - b["y_m"][0] <= 6 and 20 <= b["length_m"] <= 30 and 60 <= b["y_m"][0] and b["y_m"][1] <= 90
        and not b["connected_to_land"]):
    fail("breakwater size/place %s" % b)
# the rip: beside the jetty, axis one sigma off its edge, and on one side only
# in the rows of the jetty; its head past the tip
r = s["rips"][0]
side = 1 if j["rip_side"] == "+x" else -1
edge = j["x_m"][1] if side > 0 else j["x_m"][0]
if abs(r["shore"]["ground_m"][0] - (edge + side * r["sigma_m"])) > 1e-2:
    fail("rip axis %.3f m, jetty edge %.3f m, sigma %.3f" % (r["shore"]["ground_m"][0], edge, r["sigma_m"]))
if not r["y_head_m"] > j["length_m"] + 5:
    fail("rip head %.1f m, jetty tip %.1f m: the jet does not run past the tip" % (r["y_head_m"], j["length_m"]))
jc = [i for i in comps[kinds.index("jetty")]]
top = min(i // w for i in jc)
wrong = 0
for v in range(top, h):
    cols = [i % w for i in jc if i // w == v]
    if not cols:
        continue
    lo, hi = min(cols), max(cols)
    for u in range(w):
        if rip[v * w + u] and (u > hi if side < 0 else u < lo):
            wrong += 1
if wrong:
    fail("%d rip pixels on the far side of the jetty" % wrong)
ground = camera(s)
# along the jetty the jet hugs it: the rip pixel nearest to the jetty is
# 0.5-2.5 m off its edge (the current falls to 0 at the wall, within 2 m)
gaps = []
for v in range(top, h):
    y = ground(w / 2.0, v)[1]
    if not 5.0 < y < j["length_m"] - 5.0:
        continue
    xs = [ground(u, v)[0] for u in range(w) if rip[v * w + u]]
    if xs:
        gaps.append(min(abs(x - edge) for x in xs))
gaps.sort()
if not gaps or not 0.5 <= gaps[len(gaps) // 2] <= 2.5:
    fail("median gap between the jetty's edge and the rip %s m, want 0.5..2.5" % (gaps[len(gaps) // 2] if gaps else None))
far = [i for i in range(w * h) if rip[i] and ground(i % w, i // w)[1] > j["length_m"] + 2]
if len(far) < 50:
    fail("only %d rip pixels beyond the jetty's tip" % len(far))
PY
}

# curved: the shoreline in truth_water lies on scene.json's circle and bends
# (its row varies; the shore normal on the ground is ~0 at the centre and
# >= 20 deg at the frame edges, on the circle and by a straight-line fit to
# the mask alone); the rip starts on the shoreline and its truth centroid and
# mean current deviate from the local normal exactly as one-rip's (same
# seed: same bend, feeders and drift) deviate from the straight shore's.
# DIR ONE_RIP_DIR_SAME_SEED
curved_checks() {
    python3 - "$@" <<'PY'
import sys, os, json, math
from synthlib import *
d, one = sys.argv[1], sys.argv[2]
def fail(msg):
    print("    " + msg); sys.exit(1)
s = json.load(open(os.path.join(d, "scene.json")))
so = json.load(open(os.path.join(one, "scene.json")))
w, h, wat = pgm(os.path.join(d, "truth_water.pgm"))
ground = camera(s)
R = s["shoreline"]["radius_m"]
rowof = {}
for u in range(w):
    v = h - 1
    while v >= 0 and not wat[v * w + u]:
        v -= 1
    if 0 <= v < h - 1:
        rowof[u] = v + 0.5  # the boundary between the lowest water pixel and the sand below
if len(rowof) < 0.9 * w:
    fail("shoreline found in %d of %d columns" % (len(rowof), w))
rs = list(rowof.values())
if max(rs) - min(rs) < 25:
    fail("shoreline row varies by %.1f px only" % (max(rs) - min(rs)))
pts = dict((u, ground(u, v)) for u, v in rowof.items())
off = max(abs(math.hypot(x, y + R) - R) for x, y in pts.values())
if off > 0.5:
    fail("shoreline of the mask is up to %.2f m off the circle of scene.json" % off)
ua, ub = min(pts), max(pts)
na, nb = (math.degrees(math.atan2(pts[u][0], pts[u][1] + R)) for u in (ua, ub))
def fit(us):
    """least-squares line through the mask's shoreline points of columns us: its normal's angle off the y axis"""
    q = [pts[u] for u in us if u in pts]
    mx, my = sum(p[0] for p in q) / len(q), sum(p[1] for p in q) / len(q)
    sxy, sxx = sum((p[0] - mx) * (p[1] - my) for p in q), sum((p[0] - mx) ** 2 for p in q)
    return -math.degrees(math.atan2(sxy, sxx))
fl, fm, fr = fit(range(0, 24)), fit(range(w // 2 - 12, w // 2 + 12)), fit(range(w - 24, w))
print("    shore normal at the outermost shoreline pixels %.1f / %.1f deg (scene.json %.1f); line fits: left %.1f, centre %.1f, right %.1f deg" %
      (na, nb, s["shoreline"]["normal_angle_at_frame_edges_deg"], fl, fm, fr))
if not (na <= -20 and nb >= 20 and fl <= -18 and fr >= 18 and abs(fm) < 2):
    fail("the shore does not turn by >= 20 deg toward the frame edges")
if abs(abs(na) - s["shoreline"]["normal_angle_at_frame_edges_deg"]) > 1 or abs(abs(nb) - s["shoreline"]["normal_angle_at_frame_edges_deg"]) > 1:
    fail("edge angles differ from scene.json's")
r, ro = s["rips"][0], so["rips"][0]
th = r["shore_normal_deg"]
X0, Y0 = r["shore"]["ground_m"]
if abs(math.degrees(math.atan2(X0, Y0 + R)) - th) > 0.01 or abs(math.hypot(X0, Y0 + R) - R) > 0.01:
    fail("rip shore point %s is not on the shoreline at %.2f deg" % ((X0, Y0), th))
if not 6 <= abs(th) <= 14:
    fail("rip shore normal %.1f deg, want 6..14 off vertical" % th)
def cdir(r):
    X0, Y0 = r["shore"]["ground_m"]
    cx, cy = r["truth_centroid_ground_m"]
    return math.degrees(math.atan2(cx - X0, cy - Y0))
dc, do = cdir(r) - th, cdir(ro)
hc, ho = r["truth_heading_deg"] - s["camera"]["yaw_deg"] - th, ro["truth_heading_deg"] - so["camera"]["yaw_deg"]
print("    rip at the shore normal %.1f deg: truth centroid %.2f deg off it (one-rip %.2f off vertical), mean current %.2f (one-rip %.2f)" %
      (th, dc, do, hc, ho))
if abs(dc - do) > 1.0 or abs(hc - ho) > 1.5:
    fail("the rip does not follow the local shore normal")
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

# 2b. The later conditions: drift, high, overcast, jetty, curved (seed 5;
# one-rip seed 5 beside them, the same beach with a static clear-day camera).
"$SYNTH" --scene one-rip --seed 5 --out "$T/one5" --frames 4 >/dev/null
t0=$(date +%s.%N)
"$SYNTH" --scene drift --seed 5 --out "$T/drift" >/dev/null
rc=$?
t1=$(date +%s.%N)
check "drift (150 frames) exits 0" [ $rc -eq 0 ]
check "drift: files and sizes, the gimbal of each frame in video.srt" check_clip 480 270 150 "$T/drift"
echo "  drift 480x270x150 rendered in $(python3 -c "print('%.2f s' % ($t1 - $t0))")"
check "drift: offsets grow to 10-20 px, frame 0 -> last shifted by that much, no clamped border, truth = one-rip's" \
    drift_checks "$T/drift" "$T/one5"
check "drift: truth has one blob" [ "$(blobs "$T/drift/truth_rip.pgm")" = 1 ]
"$SYNTH" --scene drift --seed 5 --out "$T/drift12" --frames 12 >/dev/null
check "drift: frames do not depend on the clip length (12 = first 12 of 150)" \
    cmp -s -n $(($(head -1 "$T/drift/video.y4m" | wc -c) + 12 * (480 * 270 * 3 / 2 + 6))) "$T/drift12/video.y4m" "$T/drift/video.y4m"
for sc in high overcast jetty curved; do
    "$SYNTH" --scene $sc --seed 5 --out "$T/$sc" --frames 4 >/dev/null
    check "$sc exits 0, files and sizes" check_clip 480 270 4 "$T/$sc"
    check "$sc: truth has one blob" [ "$(blobs "$T/$sc/truth_rip.pgm")" = 1 ]
    check "$sc: truth centroid east/north of the nadir, mean offshore speed and heading" rip_stats "$T/$sc"
done
check "high: 100 m up at 30 fps, the rip's peak moves < 0.15 px/frame" python3 -c "
import json,sys; d=json.load(open('$T/high/scene.json')); r=d['rips'][0]
print('    peak %.4f px/frame, truth median %.4f, GSD %.3f m/px' % (r['speed_px_per_frame_at_peak'], r['truth_px_per_frame']['median'], d['gsd_m_per_px']))
sys.exit(0 if d['camera']['height_m']==100 and d['fps']==30 and 0.02<r['speed_px_per_frame_at_peak']<0.15 and r['truth_px_per_frame']['max']<0.15 else 1)"
check "high: shoreline at the same row as one-rip's" python3 -c "
import json,sys; a=json.load(open('$T/high/scene.json')); b=json.load(open('$T/one5/scene.json'))
sys.exit(0 if abs(a['shoreline']['pixel_row_at_centre_column']-b['shoreline']['pixel_row_at_centre_column'])<0.01 else 1)"
check "overcast: water and sand of low saturation and similar value (frame 0 through the masks)" \
    overcast_checks "$T/overcast" "$T/one5"
check "jetty: structure mask (jetty joined to land, detached breakwater), no flow/rip on it, rip along one side and past the tip" \
    jetty_checks "$T/jetty"
check "curved: shoreline bends, shore normal >= 20 deg at the edges, rip along the local normal" \
    curved_checks "$T/curved" "$T/one5"
for seed in 2 3; do
    "$SYNTH" --scene jetty --seed $seed --out "$T/jetty$seed" --frames 1 >/dev/null
    check "jetty seed $seed: structure mask and rip" jetty_checks "$T/jetty$seed"
    "$SYNTH" --scene curved --seed $seed --out "$T/curved$seed" --frames 1 >/dev/null
    "$SYNTH" --scene one-rip --seed $seed --out "$T/one$seed" --frames 1 >/dev/null
    check "curved seed $seed: curved shoreline and rip" curved_checks "$T/curved$seed" "$T/one$seed"
done

# 3. Determinism.
"$SYNTH" --scene one-rip --seed 7 --out "$T/a" --frames 12 >/dev/null
"$SYNTH" --scene one-rip --seed 7 --out "$T/b" --frames 12 >/dev/null
"$SYNTH" --scene one-rip --seed 8 --out "$T/c" --frames 12 >/dev/null
check "same seed: identical video.y4m md5" [ "$(md5 "$T/a/video.y4m")" = "$(md5 "$T/b/video.y4m")" ]
check "same seed: identical truth, pose and flight log" \
    sh -c "cmp -s '$T/a/truth_rip.pgm' '$T/b/truth_rip.pgm' && cmp -s '$T/a/pose.ini' '$T/b/pose.ini' && cmp -s '$T/a/video.srt' '$T/b/video.srt'"
check "different seed: different video.y4m" [ "$(md5 "$T/a/video.y4m")" != "$(md5 "$T/c/video.y4m")" ]
same_bytes() { # DIR_A DIR_B: every file equal, scene.json but for render_seconds
    local f
    for f in "$1"/*; do
        if [ "$(basename "$f")" = scene.json ]; then
            cmp -s <(grep -v render_seconds "$f") <(grep -v render_seconds "$2/scene.json") || return 1
        else
            cmp -s "$f" "$2/$(basename "$f")" || return 1
        fi
    done
    [ "$(ls "$1")" = "$(ls "$2")" ]
}
for sc in drift high overcast jetty curved; do
    "$SYNTH" --scene $sc --seed 9 --out "$T/d1_$sc" --frames 6 >/dev/null
    "$SYNTH" --scene $sc --seed 9 --out "$T/d2_$sc" --frames 6 >/dev/null
    "$SYNTH" --scene $sc --seed 10 --out "$T/d3_$sc" --frames 6 >/dev/null
    check "$sc: same seed, same bytes (every file); another seed, another video" \
        bash -c "$(declare -f same_bytes); same_bytes '$T/d1_$sc' '$T/d2_$sc' && ! cmp -s '$T/d1_$sc/video.y4m' '$T/d3_$sc/video.y4m'"
done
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
check "unknown scene -> exit 2, the scenes listed" \
    bad_args "unknown scene 'beach' (one-rip, two-rips, no-rip, jitter, oblique, nadir, drift, high, overcast, jetty, curved)" \
    --scene beach --seed 1 --out "$T/x"
check "missing --out -> exit 2" bad_args "--out DIR is required" --scene one-rip --seed 1
check "bad width -> exit 2" bad_args "--width" --scene one-rip --out "$T/x" --width abc
check "zero frames -> exit 2" bad_args "--frames" --out "$T/x" --frames 0
check "bad fps -> exit 2" bad_args "--fps" --out "$T/x" --fps 0
check "negative seed -> exit 2" bad_args "--seed" --out "$T/x" --seed -3
check "unknown option -> exit 2" bad_args "unknown option '--colour'" --out "$T/x" --colour red
check "option without value -> exit 2" bad_args "--seed needs a value" --out "$T/x" --seed
check "drift over 1000 px -> exit 2" bad_args "--frames: the drift scene's camera would drift" --scene drift --frames 100000 --out "$T/x"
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
