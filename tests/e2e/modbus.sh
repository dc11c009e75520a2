#!/usr/bin/env bash
# modbus.sh - the link to the base station end to end, real libmodbus on
# both ends, loopback and pseudo-terminals only (socat links two ptys: a
# null-modem cable):
#   1. RTU over a pty pair: `ripwatch replay --modbus` of a synthetic rip clip
#      on one end, ripwatch-base on the other: the alert arrives within 10 m of
#      the clip's true rip (GeodSolve), the received heatmap equals
#      ripwatch's likelihood.pgm area-averaged to the 64x36 grid.
#   2. The same over Modbus TCP on 127.0.0.1, a setting written and applied,
#      the ground block read (mbprobe --ground): the configured drone
#      position, the footprint's points on the lookup table's ground
#      positions (the table ripwatch-lut saves for the same configuration),
#      the grid placed by their homography, the alert inside; an oblique
#      view whose footprint starts below the grid's top; a flight log that
#      moves the drone (the block follows the rebuilt table) and one that
#      loses the fix (the block all 0); then ripwatch restarted under the
#      running base station.
#   3. Bad traffic during a run (mbprobe): exceptions or silence as the
#      protocol says; ripwatch keeps running and rips.json / likelihood.pgm
#      are byte-identical to the run without it.
#   4. The serial link drops mid-run and comes back: both ends re-open it,
#      the base station reconnects and holds the current alerts, and the
#      detection output is again unchanged.
#   5. The no-rip clip raises no alert.
# Every wait is bounded (timeout); nothing listens beyond 127.0.0.1.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
PIDS=""
cleanup() {
    for p in $PIDS; do kill "$p" 2>/dev/null; done
    wait 2>/dev/null
    rm -rf "$T"
}
trap cleanup EXIT
echo "modbus end to end in $T"
command -v socat >/dev/null || { echo "  FAIL: socat is missing (make deps installs it)"; exit 1; }

# 30 s (450 frames): the mean current's evidence (fusion.mode = current, the
# default) needs fusion.min_watch_s (10 s) and a few seconds more
"$B/ripwatch-synth" --scene one-rip --seed 11 --frames 450 --out "$T/c" >/dev/null
read -r TLAT TLON <<<"$(rip_truth "$T/c/scene.json")"
echo "  true rip centroid $TLAT $TLON"

# socat: two linked pseudo-terminals, $T/ttyA (ripwatch) and $T/ttyB (base)
start_pty() {
    socat pty,raw,echo=0,link="$T/ttyA" pty,raw,echo=0,link="$T/ttyB" 2>/dev/null &
    SOCAT=$!
    PIDS="$PIDS $SOCAT"
    for _ in $(seq 50); do [ -e "$T/ttyA" ] && [ -e "$T/ttyB" ] && return 0; sleep 0.1; done
    return 1
}
stop_pty() { kill "$SOCAT" 2>/dev/null; wait "$SOCAT" 2>/dev/null; rm -f "$T/ttyA" "$T/ttyB"; }
# The clip on standard input at ~40 frames/s, so that the run lasts a few
# seconds and traffic or a link drop happens while frames are processed.
throttled() {
    python3 - "$T/c/video.y4m" <<'PY'
import sys, time
f = open(sys.argv[1], 'rb'); out = sys.stdout.buffer
hdr = f.readline(); out.write(hdr)
w = int(hdr.split(b' W')[1].split()[0]); h = int(hdr.split(b' H')[1].split()[0])
size = w * h * 3 // 2
while True:
    line = f.readline()
    if not line:
        break
    out.write(line + f.read(size)); out.flush(); time.sleep(0.025)
PY
}

# The alert that arrived: distance (m) of the largest one to the truth.
alert_distance() {
    python3 - "$1" "$TLAT" "$TLON" <<'PY'
import json, sys, subprocess
ev = [json.loads(l) for l in open(sys.argv[1])]
tlat, tlon = float(sys.argv[2]), float(sys.argv[3])
new = [e for e in ev if e["event"] in ("NEW", "CHANGED") and e["lat_deg"] is not None]
if not new:
    print("inf"); sys.exit()
e = max(new, key=lambda e: e["area"])
out = subprocess.run(["GeodSolve", "-i", "-p", "6"], input="%r %r %r %r\n" % (tlat, tlon, e["lat_deg"], e["lon_deg"]),
                     capture_output=True, text=True).stdout.split()
print(float(out[2]))
PY
}
# The base station's heatmap.png against ripwatch's likelihood.pgm
# area-averaged onto the grid (exact integers, as rw_regmap_downsample).
heat_matches() {
    python3 - "$1" "$2" <<'PY'
import sys, zlib, struct
def png_gray(path):
    b = open(path, 'rb').read(); assert b[:8] == b'\x89PNG\r\n\x1a\n'
    pos, idat = 8, b''
    while pos < len(b):
        n, t = struct.unpack('>I4s', b[pos:pos + 8]); d = b[pos + 8:pos + 8 + n]; pos += 12 + n
        if t == b'IHDR':
            w, h, depth, ctype = struct.unpack('>IIBB', d[:10]); assert depth == 8 and ctype == 0
        elif t == b'IDAT':
            idat += d
    raw = zlib.decompress(idat); rows, prev, p = [], [0] * w, 0
    for _ in range(h):
        ft = raw[p]; line = list(raw[p + 1:p + 1 + w]); p += 1 + w
        for x in range(w):
            a = line[x - 1] if x else 0; c = prev[x - 1] if x else 0; up = prev[x]
            if ft == 1: line[x] = (line[x] + a) & 255
            elif ft == 2: line[x] = (line[x] + up) & 255
            elif ft == 3: line[x] = (line[x] + (a + up) // 2) & 255
            elif ft == 4:
                pa, pb, pc = abs(up - c), abs(a - c), abs(a + up - 2 * c)
                pr = a if pa <= pb and pa <= pc else (up if pb <= pc else c)
                line[x] = (line[x] + pr) & 255
        rows.append(line); prev = line
    return w, h, rows
gw, gh, grid = png_gray(sys.argv[1])
raw = open(sys.argv[2], 'rb').read(); parts = raw.split(maxsplit=4)
W, H = int(parts[1]), int(parts[2]); pix = raw[len(raw) - W * H:]
worst = 0
for cy in range(gh):
    y0, y1 = cy * H, (cy + 1) * H
    for cx in range(gw):
        x0, x1 = cx * W, (cx + 1) * W; s = 0
        for y in range(y0 // gh, min(H, -(-y1 // gh))):
            wy = min((y + 1) * gh, y1) - max(y * gh, y0)
            if wy <= 0: continue
            for x in range(x0 // gw, min(W, -(-x1 // gw))):
                wx = min((x + 1) * gw, x1) - max(x * gw, x0)
                if wx > 0: s += pix[y * W + x] * wx * wy
        v = (s + W * H // 2) // (W * H)
        worst = max(worst, abs(v - grid[cy][cx]))
print("  heatmap %dx%d from %dx%d likelihood: largest cell difference %d" % (gw, gh, W, H, worst))
sys.exit(0 if worst == 0 else 1)
PY
}
# The ground block mbprobe --ground printed (LOG) against the lookup table
# TABLE that ripwatch-lut saved for the run's configuration INI (pose
# overrides KEY=VALUE after the mode: level, with an alert; oblique; moved,
# level without one): the drone at the
# configured pose; each footprint point on the table's ground position there
# (pixel centre + Jacobian, in the table's AEQD plane, GeographicLib's
# GeodesicProj); the top line the first whose both ends are on the table's
# ground; the homography of the four points at the table's pixels between
# the lines; the alerts' centroids inside the polygon.
ground_matches() { # LOG TABLE INI level|oblique|moved [KEY=VALUE]...
    python3 - "$@" <<'PY'
import struct, subprocess, sys, configparser
log, lut, ini = sys.argv[1:4]
mode = sys.argv[4]
want_oblique = mode == "oblique"
over = dict(a.split("=") for a in sys.argv[5:])
kv, pts, alerts = {}, [], []
for line in open(log):
    f = line.split()
    if not f or f[0] in ("ok:", "FAIL:"):
        continue
    if f[0] == "point":
        pts.append(tuple(map(float, f[2:6])))
    elif f[0] == "alert":
        alerts.append((float(f[2]), float(f[3])))
    else:
        kv[f[0]] = f[1:]
c = configparser.ConfigParser(); c.read(ini)
pose = {k: float(over.get(k, c["pose"][k])) for k in ("lat_deg", "lon_deg", "height_m", "yaw_deg", "pitch_deg")}
assert kv["flags"] == ["3"], kv["flags"]
# the drone: the configured pose, to the registers' resolution
assert round(float(kv["lat"][0]) * 1e7) == round(pose["lat_deg"] * 1e7), (kv["lat"], pose)
assert round(float(kv["lon"][0]) * 1e7) == round(pose["lon_deg"] * 1e7), (kv["lon"], pose)
assert abs(float(kv["height_m"][0]) - pose["height_m"]) <= 0.05
assert abs(float(kv["heading_deg"][0]) - pose["yaw_deg"] % 360) <= 0.05
assert abs(float(kv["pitch_deg"][0]) - pose["pitch_deg"]) <= 0.05
W, H = map(int, kv["grid"])
# the table ripwatch-lut saved for the same configuration (src/rw_lut.c's layout)
b = open(lut, "rb").read()
w, h = struct.unpack_from("<2i", b, 16)
q0lat, q0lon = struct.unpack_from("<2d", b, 200)
n = w * h
px = struct.unpack_from("<%di" % n, b, 256); py = struct.unpack_from("<%di" % n, b, 256 + 4 * n)
jac = struct.unpack_from("<%di" % (4 * n), b, 256 + 8 * n); cell = struct.unpack_from("<%di" % n, b, 256 + 24 * n)
def aeqd(lat_lon):
    out = subprocess.run(["GeodesicProj", "-z", repr(q0lat), repr(q0lon), "-p", "6"], capture_output=True, text=True,
                         input="".join("%r %r\n" % p for p in lat_lon)).stdout.split("\n")
    return [tuple(map(float, l.split()[:2])) for l in out if l.strip()]
def pix(x, y):
    return min(int(x), w - 1), min(int(y), h - 1)
def table_at(x, y):  # the table's position at working-pixel coordinates (x, y): centre + Jacobian
    i, j = pix(x, y); k = j * w + i
    dx, dy = x - (i + 0.5), y - (j + 0.5)
    J = jac[4 * k:4 * k + 4]
    return (px[k] / 256 + (J[0] * dx + J[1] * dy) / 65536, py[k] / 256 + (J[2] * dx + J[3] * dy) / 65536)
assert len(pts) == 4
g = aeqd([(p[2], p[3]) for p in pts])
worst = 0
for (u, v, _, _), e in zip(pts, g):
    x, y = u * w / W, v * h / H
    i, j = pix(x, y)
    assert cell[j * w + i] >= 0, ("not ground in the table", u, v)
    t = table_at(x, y)
    worst = max(worst, ((t[0] - e[0]) ** 2 + (t[1] - e[1]) ** 2) ** 0.5)
assert [p[0] for p in pts] == [0, W, W, 0] and pts[0][1] == pts[1][1] and pts[2][1] == pts[3][1]
vt, vb = pts[0][1], pts[2][1]
assert vt == int(vt) and vb == int(vb) and vt < vb
if vt > 0:  # the line above the top has an end off the table's ground
    y = (vt - 1) * h / H
    assert cell[pix(0, y)[1] * w + 0] < 0 or cell[pix(w, y)[1] * w + w - 1] < 0, "a higher line was on the ground"
assert (vt > 0) == want_oblique, vt
# the grid -> ground homography from the four points, at the table's pixels between the lines
A, rhs = [], []
for (u, v, _, _), (X, Y) in zip(pts, g):
    A.append([u, v, 1, 0, 0, 0, -u * X, -v * X]); rhs.append(X)
    A.append([0, 0, 0, u, v, 1, -u * Y, -v * Y]); rhs.append(Y)
M = [r + [q] for r, q in zip(A, rhs)]
for col in range(8):
    piv = max(range(col, 8), key=lambda r: abs(M[r][col])); M[col], M[piv] = M[piv], M[col]
    for r in range(8):
        if r != col:
            f = M[r][col] / M[col][col]; M[r] = [a - f * bb for a, bb in zip(M[r], M[col])]
hh = [M[r][8] / M[r][r] for r in range(8)]
hworst, hrel, samples = 0, 0, 0
for j in range(0, h, 9):
    for i in range(0, w, 16):
        yc = j + 0.5
        if cell[j * w + i] < 0 or yc < vt * h / H or yc > vb * h / H:
            continue
        u, v = (i + 0.5) * W / w, yc * H / h
        d = hh[6] * u + hh[7] * v + 1
        X, Y = (hh[0] * u + hh[1] * v + hh[2]) / d, (hh[3] * u + hh[4] * v + hh[5]) / d
        k = j * w + i; J = jac[4 * k:4 * k + 4]
        gsd = max((J[0] ** 2 + J[2] ** 2) ** 0.5, (J[1] ** 2 + J[3] ** 2) ** 0.5) / 65536
        err = ((X - px[k] / 256) ** 2 + (Y - py[k] / 256) ** 2) ** 0.5
        hworst, hrel = max(hworst, err), max(hrel, err / gsd); samples += 1
# the alerts' centroids inside the footprint polygon
inside = 0
for a in aeqd(alerts) if alerts else []:
    cr = [(g[(k + 1) % 4][0] - g[k][0]) * (a[1] - g[k][1]) - (g[(k + 1) % 4][1] - g[k][1]) * (a[0] - g[k][0]) for k in range(4)]
    inside += all(z > 0 for z in cr) or all(z < 0 for z in cr)
print("  footprint rows %g..%g of %d: corners %.3f m from the table's positions; homography within %.3f m (%.2f of a working pixel) at %d of its pixels; %d of %d alerts inside"
      % (vt, vb, H, worst, hworst, hrel, samples, inside, len(alerts)))
assert worst <= 0.05 and samples > 20 and hrel <= 0.1
assert inside == len(alerts) and (mode != "level" or alerts)
PY
}
# rips.json without the input's path (stdin runs read '-').
same_detection() {
    python3 - "$1/rips.json" "$2/rips.json" <<'PY' && cmp -s "$1/likelihood.pgm" "$2/likelihood.pgm"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
for d in (a, b):
    d["input"].pop("path", None)
sys.exit(0 if a == b else 1)
PY
}
rw() { timeout 60 "$B/ripwatch" replay "$@" --config "$T/c/pose.ini" --no-srt --quiet; }

# ---- 1. RTU over a pseudo-terminal pair ----------------------------------
start_pty
check "socat links two pseudo-terminals" [ -e "$T/ttyA" ]
timeout 60 "$B/ripwatch-base" --port "$T/ttyB" --out "$T/rtu/base" >"$T/rtu.base.log" 2>&1 &
BASE=$!; PIDS="$PIDS $BASE"
rw "$T/c/video.y4m" --out "$T/rtu/out" --modbus "$T/ttyA" --hold 3 2>"$T/rtu.rw.log"
check "RTU: ripwatch replay --modbus exits 0" [ $? -eq 0 ]
kill -TERM "$BASE"; wait "$BASE" 2>/dev/null
stop_pty
grep -E "NEW|CHANGED|connected" "$T/rtu.base.log" | head -3 | sed 's/^/    /'
check "RTU: ripwatch says it serves RTU" grep -q "serving Modbus RTU, slave 1, 115200 bit/s 8N1" "$T/rtu.rw.log"
check "RTU: base station connected" grep -q "connected: ripwatch" "$T/rtu.base.log"
check "RTU: a NEW alert line a person can read" grep -qE "NEW +rip #1 at 26\.79[0-9]+, -80\.03[0-9]+ +area [0-9]+ m\^2" "$T/rtu.base.log"
D=$(alert_distance "$T/rtu/base/alerts.jsonl")
echo "  RTU: alert $D m from the true rip"
check "RTU: alert within 10 m of the true rip" python3 -c "import sys; sys.exit(0 if $D <= 10 else 1)"
check "RTU: received heatmap = likelihood.pgm downsampled" heat_matches "$T/rtu/base/heatmap.png" "$T/rtu/out/likelihood.pgm"
check "RTU: alerts.csv has a header and one line per event" python3 - "$T/rtu/base/alerts.csv" "$T/rtu/base/alerts.jsonl" <<'PY'
import csv, json, sys
rows = list(csv.reader(open(sys.argv[1]))); ev = [json.loads(l) for l in open(sys.argv[2])]
assert rows[0][:5] == ["time_utc", "event", "id", "lat_deg", "lon_deg"], rows[0]
assert len(rows) - 1 == len(ev) >= 1
assert all(r[1] == e["event"] and int(r[2]) == e["id"] for r, e in zip(rows[1:], ev))
PY
check "RTU: the alert carries the mean current's evidence (>= fusion.evidence_z 3) and speed sigma" python3 - "$T/rtu/base/alerts.csv" "$T/rtu/out/rips.json" <<'PY'
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
new = [r for r in rows if r["event"] == "NEW"]
assert new and all(float(r["evidence"]) >= 3 and 0 < float(r["speed_sigma_m_s"]) < 0.5 for r in new), new
# the base station's values are the run's own: the station reads the alert
# at some update after its raise (it polls while the evidence moves on, and
# the evidence can dip between updates), so at most rips.json's strongest
# and within a tenth of its value at the raise
al = json.load(open(sys.argv[2]))["alerts"]["list"][0]
v, r0, hi = float(new[0]["evidence"]), al["at_raise"]["evidence"], al["strongest"]["evidence"]
assert v <= hi + 0.011 and abs(v - r0) <= 0.1 * r0, (new[0], al)
PY

# ---- 2. Modbus TCP on 127.0.0.1, a setting, a restart ---------------------
PORT=$(free_port)
timeout 60 "$B/ripwatch-base" --port "tcp:127.0.0.1:$PORT" --out "$T/tcp/base" >"$T/tcp.base.log" 2>&1 &
BASE=$!; PIDS="$PIDS $BASE"
rw "$T/c/video.y4m" --out "$T/tcp/out" --modbus "tcp:127.0.0.1:$PORT" --hold 4 2>"$T/tcp.rw.log" &
RW=$!
wait_for "$T/tcp.rw.log" "serving the final state" 30
timeout 20 "$B/support/mbprobe" --port "tcp:127.0.0.1:$PORT" --write 3=25 >"$T/tcp.write.log" 2>&1
check "TCP: alert persistence 2.5 s accepted, read back, applied" bash -c "[ \$(grep -c '  ok:' '$T/tcp.write.log') -eq 4 ]"
timeout 20 "$B/support/mbprobe" --port "tcp:127.0.0.1:$PORT" --ground >"$T/tcp.ground.log" 2>&1
GRC=$?
wait "$RW"
check "TCP: ripwatch exits 0" [ $? -eq 0 ]
check "TCP: ground block read whole, reads over its ends refused" [ "$GRC" -eq 0 ]
"$B/ripwatch-lut" --config "$T/c/pose.ini" --out "$T/c/table.lut" >/dev/null 2>&1
check "TCP: ground block: the configured drone, the footprint on the table's ground, the alert inside" \
    ground_matches "$T/tcp.ground.log" "$T/c/table.lut" "$T/c/pose.ini" level
# an oblique view (pitch -12 degrees): the grid's top rows are beyond
# [ground] max_range_m, the footprint starts lower
OPORT=$(free_port)
# (ripwatch holds its final state until mbprobe has read it, then SIGTERM)
held_ground() { # NAME PORT ARGS...: ripwatch replay ARGS, the ground block into $T/NAME.ground.log
    local name=$1 port=$2
    shift 2
    timeout 60 "$B/ripwatch" replay "$@" --quiet --out "$T/$name/out" \
        --modbus "tcp:127.0.0.1:$port" --hold 30 2>"$T/$name.rw.log" &
    local pid=$!
    timeout 20 "$B/support/mbprobe" --port "tcp:127.0.0.1:$port" --ground >"$T/$name.ground.log" 2>&1
    local rc=$?
    kill -TERM "$pid" 2>/dev/null
    wait "$pid" && [ "$rc" -eq 0 ]
}
check "oblique: ripwatch exits 0, ground block read" held_ground obl "$OPORT" "$T/c/video.y4m" \
    --config "$T/c/pose.ini" --no-srt --set pose.pitch_deg=-12 --max-frames 20
"$B/ripwatch-lut" --config "$T/c/pose.ini" --set pose.pitch_deg=-12 --out "$T/obl.lut" >/dev/null 2>&1
check "oblique: the footprint starts below the grid's top, on the table's ground" \
    ground_matches "$T/obl.ground.log" "$T/obl.lut" "$T/c/pose.ini" oblique pitch_deg=-12
# a flight log that moves the drone 11 m north and turns the gimbal 2 degrees
# from block 5 on (tables built in one frame a phase): the block follows the
# rebuilt table; one without a fix from block 5 on: the position is held,
# the block is all 0
srt_edit() { # IN OUT move|nofix
    python3 - "$@" <<'PY'
import re, sys
blocks = open(sys.argv[1]).read().strip("\n").split("\n\n")
for k in range(4, len(blocks)):
    b = blocks[k]
    if sys.argv[3] == "move":
        b = re.sub(r"\[latitude: ([-0-9.]+)\]", lambda m: "[latitude: %.8f]" % (float(m.group(1)) + 1e-4), b)
        b = re.sub(r"gb_yaw: ([-0-9.]+)", lambda m: "gb_yaw: %.6f" % (float(m.group(1)) + 2), b)
    else:
        b = re.sub(r"\[(latitude|longitude): [-0-9.]+\]", r"[\1: 0.000000]", b)
    blocks[k] = b
open(sys.argv[2], "w").write("\n\n".join(blocks) + "\n")
PY
}
srt_run() { # NAME: the clip with the flight log $T/NAME.srt
    held_ground "$1" "$(free_port)" "$T/c/video.y4m" --config "$T/c/pose.ini" --srt "$T/$1.srt" \
        --max-frames 30 --set ground.lut_rows_per_frame=100000
}
srt_edit "$T/c/video.srt" "$T/move.srt" move
check "flight log: replay exits 0, ground block read" srt_run move
MLAT=$(python3 -c "import configparser; c = configparser.ConfigParser(); c.read('$T/c/pose.ini'); print('%.8f' % (float(c['pose']['lat_deg']) + 1e-4))")
check "flight log: the table was rebuilt" python3 -c "import json, sys; sys.exit(0 if json.load(open('$T/move/out/rips.json'))['pose']['lut_rebuilds'] >= 1 else 1)"
"$B/ripwatch-lut" --config "$T/c/pose.ini" --set pose.lat_deg="$MLAT" --set pose.yaw_deg=92 \
    --out "$T/move.lut" >/dev/null 2>&1
check "flight log: the block follows the rebuilt table (the moved drone, its footprint)" \
    ground_matches "$T/move.ground.log" "$T/move.lut" "$T/c/pose.ini" moved lat_deg="$MLAT" yaw_deg=92
srt_edit "$T/c/video.srt" "$T/nofix.srt" nofix
check "no fix: replay exits 0, ground block read" srt_run nofix
check "no fix: the position is held, the block is all 0" python3 - "$T/nofix.ground.log" <<'PY'
import sys
v = []
for l in open(sys.argv[1]):
    f = l.split()
    if f[0] not in ("ok:", "FAIL:", "grid", "ground_seq"):
        v += [float(x) for x in f[2 if f[0] == "point" else 1:]]
assert len(v) == 6 + 4 * 4 and all(x == 0 for x in v), v
PY
D=$(alert_distance "$T/tcp/base/alerts.jsonl")
echo "  TCP: alert $D m from the true rip"
check "TCP: alert within 10 m of the true rip" python3 -c "import sys; sys.exit(0 if $D <= 10 else 1)"
check "TCP: received heatmap = likelihood.pgm downsampled" heat_matches "$T/tcp/base/heatmap.png" "$T/tcp/out/likelihood.pgm"
check "TCP: detection output equals the RTU run's" same_detection "$T/rtu/out" "$T/tcp/out"
# ripwatch restarts under the running base station
sleep 1.5
rw "$T/c/video.y4m" --out "$T/tcp/out2" --modbus "tcp:127.0.0.1:$PORT" --hold 2 2>/dev/null
sleep 0.5
kill -TERM "$BASE"; wait "$BASE" 2>/dev/null
check "TCP: base station notices the link loss" grep -q "link lost" "$T/tcp.base.log"
check "TCP: ... and the restart, and resynchronises" grep -q "ripwatch restarted" "$T/tcp.base.log"
check "TCP: the first run's alert is cleared, the new run's is NEW" python3 - "$T/tcp/base/alerts.jsonl" <<'PY'
import json, sys
ev = [(e["event"], e["id"]) for e in map(json.loads, open(sys.argv[1]))]
i = ev.index(("CLEARED", 1))
assert ("NEW", 1) in ev[:i] and ("NEW", 1) in ev[i:], ev
PY

# ---- 3. Bad traffic during a run -----------------------------------------
start_pty
throttled | timeout 60 "$B/ripwatch" replay - --config "$T/c/pose.ini" --no-srt --quiet \
    --out "$T/bad/out" --modbus "$T/ttyA" --hold 30 2>"$T/bad.rw.log" &
RW=$!
timeout 40 "$B/support/mbprobe" --port "$T/ttyB" --bad-traffic >"$T/bad.probe.log" 2>&1
PROBE=$?
# the probe may finish before or after the frames: stop ripwatch (SIGTERM,
# forwarded by timeout) once it holds the final state
wait_for "$T/bad.rw.log" "serving the final state" 30
kill -TERM "$RW" 2>/dev/null
wait "$RW"
RWRC=$?
stop_pty
grep -E "FAIL|frames processed|bad frames" "$T/bad.probe.log" | sed 's/^/  /'
echo "  $(grep -c '  ok:' "$T/bad.probe.log") protocol checks passed in mbprobe"
check "bad traffic: every exception / silence as the protocol says" [ "$PROBE" -eq 0 ]
check "bad traffic: it arrived while frames were processed" python3 - "$T/bad.probe.log" <<'PY'
import re, sys
n = [int(x) for x in re.findall(r"frames processed when the traffic starts: (\d+)", open(sys.argv[1]).read())]
sys.exit(0 if n and n[0] < 450 else 1)
PY
check "bad traffic: ripwatch kept running and exited 0" [ "$RWRC" -eq 0 ]
check "bad traffic: rips.json and likelihood.pgm unchanged" same_detection "$T/rtu/out" "$T/bad/out"

# ---- 4. The link drops mid-run and comes back ----------------------------
start_pty
timeout 60 "$B/ripwatch-base" --port "$T/ttyB" --out "$T/drop/base" --timeout 0.5 >"$T/drop.base.log" 2>&1 &
BASE=$!; PIDS="$PIDS $BASE"
throttled | rw - --out "$T/drop/out" --modbus "$T/ttyA" --hold 5 2>"$T/drop.rw.log" &
RW=$!
wait_for "$T/drop.base.log" "connected: ripwatch" 10
sleep 0.5
stop_pty           # the cable is pulled ...
sleep 2.5
start_pty          # ... and plugged in again
wait "$RW"
RWRC=$?
sleep 0.3
kill -TERM "$BASE"; wait "$BASE" 2>/dev/null
stop_pty
grep -E "lost|restored|device failed|serving Modbus" "$T/drop.base.log" "$T/drop.rw.log" | sed 's/^.*ripwatch/    ripwatch/'
check "link drop: ripwatch sees the device fail and re-opens it" bash -c "grep -q 'device failed' '$T/drop.rw.log' && [ \$(grep -c 'serving Modbus RTU' '$T/drop.rw.log') -ge 2 ]"
check "link drop: base station reports the loss and the reconnection" bash -c "grep -q 'link lost' '$T/drop.base.log' && grep -q 'link restored' '$T/drop.base.log'"
check "link drop: the base station holds the current alert afterwards" grep -q "stopped; [0-9]* events\?, 1 alert active" "$T/drop.base.log"
D=$(alert_distance "$T/drop/base/alerts.jsonl")
check "link drop: that alert is the rip (within 10 m)" python3 -c "import sys; sys.exit(0 if $D <= 10 else 1)"
check "link drop: ripwatch exits 0, detection output unchanged" bash -c "[ $RWRC -eq 0 ] && $(declare -f same_detection); same_detection '$T/rtu/out' '$T/drop/out'"

# ---- 5. No rip, no alert ------------------------------------------------
"$B/ripwatch-synth" --scene no-rip --seed 5 --out "$T/n" >/dev/null
timeout 60 "$B/ripwatch" replay "$T/n/video.y4m" --config "$T/n/pose.ini" --no-srt --quiet \
    --out "$T/n/out" --modbus "tcp:127.0.0.1:$(free_port)" --hold 0 2>"$T/n.log"
check "no-rip clip: 0 alerts raised" grep -q "ripwatch: 0 alerts raised" "$T/n.log"
# 6. Live mode serves the link too: `ripwatch run` on a Y4M stream from
#    standard input with --modbus TCP, the base station polling.
LPORT=$(free_port)
timeout 40 "$B/ripwatch-base" --port "tcp:127.0.0.1:$LPORT" --out "$T/lb" --duration 20 \
    >"$T/lb.out" 2>"$T/lb.err" &
LB=$!
PIDS="$PIDS $LB"
throttled | timeout 60 "$B/ripwatch" run --source - --config "$T/c/pose.ini" --out "$T/live" \
    --modbus "tcp:127.0.0.1:$LPORT" 2>"$T/live.log"
check "live mode with --modbus exits 0" [ $? -eq 0 ]
wait_for "$T/lb.out" NEW 10
kill "$LB" 2>/dev/null
wait "$LB" 2>/dev/null
check "live mode: the base station received the alert" grep -q "NEW     rip" "$T/lb.out"
LD=$(alert_distance "$T/lb/alerts.jsonl")
echo "  live mode: alert $LD m from the true rip"
check "live mode: the alert is the rip (within 10 m)" python3 -c "import sys; sys.exit(0 if $LD <= 10 else 1)"

finish
