#!/usr/bin/env bash
# mavlink.sh - MAVLink end to end against an independent peer: pymavlink
# (build/venv) plays the autopilot (tests/e2e/mav_autopilot.py: HEARTBEAT,
# GLOBAL_POSITION_INT, ATTITUDE, GIMBAL_DEVICE_ATTITUDE_STATUS, SYSTEM_TIME,
# answers to TIMESYNC and SET_MESSAGE_INTERVAL) on loopback UDP and on a
# pseudo-terminal pair, while `ripwatch run --mavlink` reads a synthetic clip
# as its camera (no camera or autopilot on this machine: both are simulated
# at their boundary, the clip file and the MAVLink link).
#   - the pose from the link: the rip's centroid within 10 m of the truth (as
#     with the flight log), the lookup table rebuilt after a yaw turn, the
#     STATUSTEXT alert decoded by pymavlink with a position within 10 m;
#   - a pose that stops: status.json says stale, alerts carry no position,
#     the Modbus ground block none either; a pose that stops before the
#     camera's first frame: the run starts at the last position, stale;
#   - garbage, a dropped link, a vehicle reboot: survived, counted, pose back;
#   - a serial port that appears late: retried until it is there;
#   - a .tlog written by pymavlink from the clip's .SRT: replay --tlog gives
#     the same rip positions as the .SRT and serves the log's pose in the
#     Modbus ground block; ripwatch pose reads it.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
HERE=$(cd "$(dirname "$0")" && pwd)
PY="$B/venv/bin/python"
T=$(mktemp -d)
PIDS=""
trap 'for p in $PIDS; do kill $p 2>/dev/null; done; rm -rf "$T"' EXIT
echo "MAVLink end to end in $T"
if [ ! -x "$PY" ] || ! "$PY" -c "import pymavlink" 2>/dev/null; then
    bad "pymavlink in $B/venv (make deps installs it)"
    finish
    exit
fi

"$B/ripwatch-synth" --scene one-rip --seed 11 --frames 450 --out "$T/c" >/dev/null
# the camera only: the pose comes from the link
grep -vE '^(lat_deg|lon_deg|height_m|yaw_deg|pitch_deg|roll_deg) ' "$T/c/pose.ini" >"$T/cam.ini"

read -r TLAT TLON <<<"$(rip_truth "$T/c/scene.json")"
echo "  true rip centroid $TLAT $TLON"
dist() { # LAT LON -> metres from the true centroid (GeodSolve)
    echo "$TLAT $TLON $1 $2" | GeodSolve -i -p 6 | awk '{print $3}'
}
region_dist() { # rips.json -> metres of the largest region's centroid from the truth
    read -r la lo <<<"$(python3 -c "import json,sys; d=json.load(open(sys.argv[1])); r=max(d['regions'], key=lambda r: r['area_m2']) if d['regions'] else None; print(r['centroid_lat'], r['centroid_lon']) if r else print('nan nan')" "$1")"
    [ "$la" = nan ] && { echo inf; return; }
    dist "$la" "$lo"
}
le() { python3 -c "import sys; sys.exit(0 if float(sys.argv[1]) <= float(sys.argv[2]) else 1)" "$1" "$2"; }
port() { python3 -c "import socket; s=socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])"; }

# camera: the clip as a camera delivers it, one frame every 1/15 s on the
# wall clock (the peer's events are timed in seconds; a file read as fast as
# the machine allows would end before them).
# CAMERA_LATE="S N": the header at once (ripwatch opens the source, then the
# link), the first of N frames S seconds later.
camera() {
    set -- ${CAMERA_LATE:-0 450}
    "$B/support/y4mloop" "$T/c/video.y4m:$2" --fps 15 --first-after "$1"
}

# run NAME PEER_ARGS -- RIPWATCH_ARGS: the peer first (it sends first), then
# ripwatch on the clip; the peer's JSON log in $T/NAME.jsonl.
run() {
    local name=$1
    shift
    local peer=()
    while [ "$1" != -- ]; do peer+=("$1"); shift; done
    shift
    "$PY" "$HERE/mav_autopilot.py" --srt "$T/c/video.srt" --fps 15 --log "$T/$name.jsonl" \
        --boot-ms 42000 "${peer[@]}" >"$T/$name.peer.log" 2>&1 &
    local pp=$!
    PIDS="$PIDS $pp"
    sleep 0.5
    camera | "$B/ripwatch" run --config "$T/cam.ini" --source - --out "$T/$name" \
        --set live.snapshot_s=1 "$@" >"$T/$name.log" 2>&1
    RC=${PIPESTATUS[1]}
    kill "$pp" 2>/dev/null
    wait "$pp" 2>/dev/null
    if [ "$RC" -ne 0 ]; then # the run's and the peer's last words, for the log of a failure
        echo "  $name: ripwatch run exited $RC; its last lines:"
        tail -n 8 "$T/$name.log" | sed 's/^/    | /'
        echo "  $name: the autopilot peer's last lines:"
        tail -n 4 "$T/$name.peer.log" | sed 's/^/    | /'
    fi
}
js() { python3 -c "import json,sys; d=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

# 1. The pose from the link over UDP, a 1-degree yaw turn of the gimbal and
#    the vehicle 3 s into the run.
P=$(port)
run udp --connect "udpout:127.0.0.1:$P" --duration 40 --yaw-turn-at 3.5 --yaw-turn-deg 1 -- \
    --mavlink "udp:127.0.0.1:$P"
check "udp: ripwatch run exits 0" [ "$RC" -eq 0 ]
check "udp: the pose came from the autopilot" grep -q "mavlink: udp:127.0.0.1:$P: pose from the autopilot: 26.79343[0-9] -80.03163[0-9], 45.0 m above the water, yaw 90.0 pitch -50.0 (gimbal)" "$T/udp.log"
D=$(region_dist "$T/udp/rips.json")
DUDP=$D
echo "  pose from MAVLink: centroid $D m from the true rip"
check "udp: the rip's centroid within 10 m of the truth" le "$D" 10
check "udp: status.json: connected, TIMESYNC clock, the table rebuilt after the turn" python3 - "$T/udp/status.json" "$T/udp/rips.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))["mavlink"]
p = json.load(open(sys.argv[2]))["pose"]
assert m["connected"] and m["sysid"] == 1 and m["pose"] == "ok" and m["clock"] == "timesync", m
assert m["gimbal"] == "GIMBAL_DEVICE_ATTITUDE_STATUS" and not m["gimbal_setpoint"], m
assert m["lut_rebuilds"] >= 1 and abs(p["yaw_deg"] - 91.0) < 0.05, (m, p)
assert m["bad_crc"] == 0 and m["reboots"] == 0, m
PY
check "udp: the peer saw HEARTBEATs of an onboard controller (191) and the rate requests" python3 - "$T/udp.jsonl" <<'PY'
import json, sys
ev = [json.loads(l) for l in open(sys.argv[1])]
hb = [e for e in ev if e["event"] == "heartbeat" and e["src"] == [1, 191]]
assert len(hb) >= 3 and all(e["type"] == 18 and e["autopilot"] == 8 for e in hb), hb[:2]
req = {e["msg_id"]: e["interval_us"] for e in ev if e["event"] == "set_message_interval"}
assert req.get(33) == 100000 and req.get(30) == 100000 and req.get(285) == 100000 and req.get(2) == 1000000, req
PY
read -r SLAT SLON SSEV <<<"$(python3 - "$T/udp.jsonl" <<'PY'
import json, re, sys
for l in open(sys.argv[1]):
    e = json.loads(l)
    if e["event"] == "statustext" and e["text"].startswith("RIP"):
        m = re.match(r"RIP\d+ (-?[0-9.]+) (-?[0-9.]+) [0-9.]+m/s$", e["text"])
        print(m.group(1), m.group(2), e["severity"]) if m else print("nan nan", e["severity"])
        break
else:
    print("nan nan -1")
PY
)"
if [ "$SLAT" != nan ]; then SD=$(dist "$SLAT" "$SLON"); else SD=inf; fi
echo "  STATUSTEXT alert at $SLAT $SLON (severity $SSEV): $SD m from the true rip"
check "udp: a CRITICAL STATUSTEXT 'RIPn LAT LON m/s' within 10 m of the truth" \
    bash -c "[ '$SSEV' = 2 ] && python3 -c 'import sys; sys.exit(0 if float(\"$SD\") <= 10 else 1)'"
check "udp: each alert sent once" python3 -c "
import json, sys, collections
c = collections.Counter(json.loads(l)['text'] for l in open('$T/udp.jsonl') if json.loads(l)['event'] == 'statustext')
assert c and max(c.values()) == 1, c"

# 2. The pose stops 1.5 s in: stale after [mavlink] stale_s, alerts without a position.
P=$(port)
MP=$(python3 -c "import socket; s=socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])")
(sleep 5; "$B/support/mbprobe" --port "tcp:127.0.0.1:$MP" --status >"$T/stale.mb" 2>&1) &
PIDS="$PIDS $!"
run stale --connect "udpout:127.0.0.1:$P" --duration 40 --stop-pose-at 1.5 -- \
    --mavlink "udp:127.0.0.1:$P" --set mavlink.stale_s=0.5 --modbus "tcp:127.0.0.1:$MP"
check "stale: ripwatch run exits 0" [ "$RC" -eq 0 ]
check "stale: logged once, status.json says stale" bash -c "[ \$(grep -c 'no position from the autopilot' '$T/stale.log') -eq 1 ] && python3 -c \"import json; m=json.load(open('$T/stale/status.json'))['mavlink']; assert m['pose']=='stale' and m['frames_without_position']>0, m\""
check "stale: the Modbus status says stale (pose 2, its age)" bash -c "grep -qx 'pose 2' '$T/stale.mb' && [ \$(sed -n 's/^pose_age_ds //p' '$T/stale.mb') -ge 5 ]"
check "stale: the Modbus ground block has no position (flags 0, all 0)" bash -c \
    "grep -qx 'ground_flags 0' '$T/stale.mb' && grep -qx 'ground_lat 0.0000000' '$T/stale.mb'"
check "stale: alerts carry no position (rips.json and STATUSTEXT), the pilot told" python3 - "$T/stale/rips.json" "$T/stale.jsonl" <<'PY'
import json, sys
a = json.load(open(sys.argv[1]))["alerts"]["list"]
assert a and all(r["at_raise"]["lat"] is None and r["at_raise"].get("position_stale") for r in a), a
t = [(e["severity"], e["text"]) for e in map(json.loads, open(sys.argv[2])) if e["event"] == "statustext"]
assert (4, "ripwatch: pose stale, rips without position") in t, t
rips = [x for s, x in t if x.startswith("RIP")]
assert rips and all("no position" in x for x in rips), t
PY

# 2b. The pose stops before the camera's first frame (the pose stops 2.5 s
#     after ripwatch starts, the first frame comes 2.5 s later): the table
#     starts at the link's newest position, and the frames say stale from the
#     first. (wait_s: a run that had no pose by then would not wait forever.)
P=$(port)
CAMERA_LATE="5 45" run stale0 --connect "udpout:127.0.0.1:$P" --duration 20 \
    --stop-pose-at 3.0 -- --mavlink "udp:127.0.0.1:$P" --set mavlink.stale_s=0.5 \
    --set mavlink.wait_s=10
check "stale before the first frame: ripwatch run exits 0" [ "$RC" -eq 0 ]
check "stale before the first frame: on the ground at the link's position, logged once, every frame stale" \
    python3 - "$T/stale0.log" "$T/stale0/status.json" "$T/stale0/rips.json" <<'PY'
import json, sys
log = open(sys.argv[1]).read()
assert log.count("no position from the autopilot") == 1, log
m = json.load(open(sys.argv[2]))["mavlink"]
assert m["pose"] == "stale" and m["frames_without_position"] >= 40, m
r = json.load(open(sys.argv[3]))
p = r["pose"]
assert r["coordinates"] == "ground" and abs(p["lat_deg"] - 26.793436) < 1e-5 and abs(p["lon_deg"] + 80.031638) < 1e-5, (r["coordinates"], p)
PY

# 3. Garbage every 0.5 s, the link dropped for 1.5 s, the vehicle rebooted;
#    this time ripwatch sends first (udpout) and the peer listens.
P=$(port)
run faults --connect "udpin:127.0.0.1:$P" --duration 40 --garbage --drop-at 1.5 --drop-for 1.5 \
    --reboot-at 4 -- --mavlink "udpout:127.0.0.1:$P"
check "faults: ripwatch run exits 0" [ "$RC" -eq 0 ]
check "faults: bad frames counted, the reboot followed, the pose fresh at the end" python3 - "$T/faults/status.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))["mavlink"]
assert m["bad_crc"] > 0 and m["bad_bytes"] > 0 and m["reboots"] == 1, m
assert m["pose"] == "ok" and m["connected"] and m["pose_age_s"] < 1, m
PY
D=$(region_dist "$T/faults/rips.json")
check "faults: the rip still within 10 m of the truth ($D m)" le "$D" 10

# 4. Serial: a port that appears 2 s after ripwatch starts (a pseudo-terminal
#    pair from socat; the peer on the other end at 921600 baud).
if command -v socat >/dev/null; then
    # (the camera's frames wait in the pipe until the pose has come)
    camera | "$B/ripwatch" run --config "$T/cam.ini" --source - --out "$T/ser" \
        --set live.snapshot_s=1 --set live.reconnect_max_s=0.5 --mavlink "serial:$T/ttyA:921600" --duration 60 \
        >"$T/ser.log" 2>&1 &
    RP=$!
    PIDS="$PIDS $RP"
    sleep 2
    socat "pty,raw,echo=0,link=$T/ttyA" "pty,raw,echo=0,link=$T/ttyB" 2>/dev/null &
    SP=$!
    PIDS="$PIDS $SP"
    for _ in 1 2 3 4 5 6 7 8 9 10; do [ -e "$T/ttyB" ] && break; sleep 0.1; done
    "$PY" "$HERE/mav_autopilot.py" --srt "$T/c/video.srt" --fps 15 --log "$T/ser.jsonl" \
        --connect "serial:$T/ttyB:921600" --duration 45 >"$T/ser.peer.log" 2>&1 &
    PP=$!
    PIDS="$PIDS $PP"
    wait "$RP"
    RC=$?
    kill "$PP" "$SP" 2>/dev/null
    wait "$PP" "$SP" 2>/dev/null
    check "serial: ripwatch run exits 0" [ "$RC" -eq 0 ]
    check "serial: waited for the missing port, then the pose came" bash -c "grep -q 'waiting for the autopilot.s pose (no autopilot yet; 0 messages); .*ttyA: cannot open: No such file or directory' '$T/ser.log' && grep -q 'pose from the autopilot' '$T/ser.log'"
    D=$(region_dist "$T/ser/rips.json")
    check "serial: the rip within 10 m of the truth ($D m)" le "$D" 10
    check "serial: the STATUSTEXT alert arrived" grep -q '"event": "statustext".*"text": "RIP1 ' "$T/ser.jsonl"
else
    bad "socat for the serial test (make deps installs it)"
fi

# 5. A telemetry log written by pymavlink from the clip's .SRT: the same rip
#    positions as the .SRT itself.
"$PY" "$(dirname "$0")/../../tools/srt2tlog.py" "$T/c/video.srt" --fps 15 --out "$T/c.tlog" --camera-captured >/dev/null
"$B/ripwatch" replay "$T/c/video.y4m" --config "$T/c/pose.ini" --out "$T/r_srt" --quiet 2>/dev/null
# (serving Modbus until mbprobe has read the ground block)
MP=$(python3 -c "import socket; s=socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])")
timeout 60 "$B/ripwatch" replay "$T/c/video.y4m" --config "$T/cam.ini" --tlog "$T/c.tlog" --out "$T/r_tlog" \
    --quiet --modbus "tcp:127.0.0.1:$MP" --hold 30 2>"$T/r_tlog.log" &
RP=$!
timeout 30 "$B/support/mbprobe" --port "tcp:127.0.0.1:$MP" --ground >"$T/r_tlog.mb" 2>&1
kill -TERM "$RP" 2>/dev/null
wait "$RP"
check "tlog: replay --tlog exits 0 and names the log" bash -c "[ $? -eq 0 ] && grep -q 'pose from telemetry log .*c.tlog' '$T/r_tlog.log'"
check "tlog: the Modbus ground block: the log's position and angles, a footprint" bash -c \
    "grep -qx 'flags 3' '$T/r_tlog.mb' && grep -qx 'lat 26.7934360' '$T/r_tlog.mb' && grep -qx 'lon -80.0316380' '$T/r_tlog.mb' && grep -qx 'heading_deg 90.0' '$T/r_tlog.mb' && grep -qx 'pitch_deg -50.0' '$T/r_tlog.mb' && [ \$(grep -c '^point ' '$T/r_tlog.mb') -eq 4 ]"
check "tlog: the same rip positions as the .SRT (1e-6 degree)" python3 - "$T/r_srt/rips.json" "$T/r_tlog/rips.json" <<'PY'
import json, sys
a, b = (json.load(open(f))["regions"] for f in sys.argv[1:3])
assert a and len(a) == len(b), (a, b)
for x, y in zip(a, b):
    assert abs(x["centroid_lat"] - y["centroid_lat"]) < 1e-6 and abs(x["centroid_lon"] - y["centroid_lon"]) < 1e-6, (x, y)
PY
# the same flight with the camera fixed to the vehicle (no gimbal messages;
# [pose] yaw_deg and pitch_deg are the mount: 30 degrees right of the nose, 50 down)
"$PY" "$(dirname "$0")/../../tools/srt2tlog.py" "$T/c/video.srt" --fps 15 --out "$T/fixed.tlog" --gimbal-frame none >/dev/null
printf '[pose]\nyaw_deg = 30\npitch_deg = -50\n' | cat "$T/cam.ini" - >"$T/mount.ini"
"$B/ripwatch" replay "$T/c/video.y4m" --config "$T/mount.ini" --tlog "$T/fixed.tlog" --out "$T/r_fixed" --quiet 2>/dev/null
check "tlog: a camera fixed to the vehicle: the .SRT's rip positions, no table rebuilt" python3 - "$T/r_srt/rips.json" "$T/r_fixed/rips.json" <<'PY'
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:3])
assert b["pose"]["lut_rebuilds"] == 0 and abs(b["pose"]["yaw_deg"] - 90) < 1e-6, b["pose"]
assert a["regions"] and len(a["regions"]) == len(b["regions"]), (a["regions"], b["regions"])
for x, y in zip(a["regions"], b["regions"]):
    assert abs(x["centroid_lat"] - y["centroid_lat"]) < 1e-6 and abs(x["centroid_lon"] - y["centroid_lon"]) < 1e-6, (x, y)
PY
DSRT=$(region_dist "$T/r_srt/rips.json")
echo "  replay with the .SRT: centroid $DSRT m from the true rip (live over MAVLink: $DUDP m)"
check "udp: live over MAVLink as close to the truth as the .SRT replay (+2 m)" le "$DUDP" "$(python3 -c "print($DSRT + 2)")"
"$B/ripwatch" pose "$T/c.tlog" --config "$T/cam.ini" --fps 15 >"$T/pose.csv" 2>"$T/pose.err"
check "tlog: ripwatch pose, one line per frame, the SRT's pose" python3 - "$T/pose.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert 445 <= len(rows) <= 452, len(rows)
for r in rows:
    assert abs(float(r["lat_deg"]) - 26.793436) < 1e-6 and abs(float(r["height_m"]) - 45) < 0.01, r
    assert abs(float(r["yaw_deg"]) - 90) < 0.01 and abs(float(r["pitch_deg"]) + 50) < 0.01, r
PY
head -c 3000 "$T/c.tlog" >"$T/cut.tlog"
"$B/ripwatch" pose "$T/cut.tlog" --fps 15 >/dev/null 2>"$T/cut.err"
check "tlog: a cut log is read up to the cut, with one note" bash -c "[ \$(grep -c 'the last record is cut' '$T/cut.err') -eq 1 ]"
printf 'not a telemetry log\n' >"$T/bad.tlog"
"$B/ripwatch" replay "$T/c/video.y4m" --config "$T/cam.ini" --tlog "$T/bad.tlog" --out "$T/r_bad" --quiet 2>"$T/bad.err"
check "tlog: a file that is not a log: exit 1, one line naming it" bash -c "[ $? -eq 1 ] && [ \$(wc -l < '$T/bad.err') -eq 1 ] && grep -q 'bad.tlog: not a telemetry log' '$T/bad.err'"
finish
