#!/usr/bin/env bash
# base_multi.sh - one base station, two ripwatch units, one MQTT broker:
# three `ripwatch replay --modbus tcp:...` polled by one `ripwatch-base
# --port ... --unit north --port ... --unit south --port ... --unit far
# --mqtt ...`, with a real mosquitto broker
# started here and mosquitto_sub as the independent reader. North and
# south watch the same rip (two clips of it, south's with camera jitter),
# far a rip 111 m further north (the same clip, its pose moved):
#   1. north's and south's alerts are merged into one rip (the same R key on
#      both lines), far's is another; the history keeps both sources (two
#      units' rows under one rip);
#   2. the broker receives every event on ripwatch/<unit>/alerts as a GeoJSON
#      Feature; each raised one carries the rip key and the point the station
#      printed, and north's last (its final state) is within 10 m of the
#      clip's true rip (measured 3.1 m; its first, seen while the region
#      still grows, lies 4-11 m off, by when the station polls);
#   3. a broker that is down holds nothing up: the station prints its events
#      and stops within 3 s of SIGTERM.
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
echo "three units, one base station, an MQTT broker, in $T"
command -v mosquitto >/dev/null || command -v /usr/sbin/mosquitto >/dev/null ||
    { echo "  FAIL: mosquitto is missing (make deps installs mosquitto mosquitto-clients)"; exit 1; }
MOSQ=$(command -v mosquitto || echo /usr/sbin/mosquitto)
"$B/ripwatch-synth" --scene one-rip --seed 11 --frames 450 --out "$T/c" >/dev/null
"$B/ripwatch-synth" --scene jitter --seed 11 --frames 450 --out "$T/j" >/dev/null
read -r TLAT TLON <<<"$(rip_truth "$T/c/scene.json")"
# a third drone 111 m further north: its rip is another one
sed 's/^lat_deg = .*/lat_deg = 26.794436/' "$T/c/pose.ini" >"$T/far.ini"
grep -q "lat_deg = 26.794436" "$T/far.ini" || { echo "  FAIL: pose.ini has no lat_deg line to move"; exit 1; }
MQ=$(free_port)
printf 'listener %s 127.0.0.1\nallow_anonymous true\npersistence false\n' "$MQ" >"$T/mosq.conf"
"$MOSQ" -c "$T/mosq.conf" >"$T/mosq.log" 2>&1 &
PIDS="$PIDS $!"
for _ in $(seq 50); do mosquitto_sub -h 127.0.0.1 -p "$MQ" -t x -W 1 -C 1 2>&1 | grep -q refused || break; sleep 0.1; done
mosquitto_sub -h 127.0.0.1 -p "$MQ" -t 'ripwatch/+/alerts' -v >"$T/sub.log" 2>"$T/sub.err" &
SUB=$!; PIDS="$PIDS $SUB"
P1=$(free_port); P2=$(free_port); P3=$(free_port)
replay() { # CLIP CONFIG PORT
    timeout 120 "$B/ripwatch" replay "$1/video.y4m" --config "$2" --no-srt --quiet \
        --out "$T/out$3" --modbus "tcp:127.0.0.1:$3" --hold 25 2>"$T/rw$3.log" &
    PIDS="$PIDS $!"
}
replay "$T/c" "$T/c/pose.ini" "$P1"
replay "$T/j" "$T/j/pose.ini" "$P2"
replay "$T/c" "$T/far.ini" "$P3"
timeout 110 "$B/ripwatch-base" --port "tcp:127.0.0.1:$P1" --unit north --port "tcp:127.0.0.1:$P2" \
    --unit south --port "tcp:127.0.0.1:$P3" --unit far --out "$T/base" --mqtt "127.0.0.1:$MQ" \
    >"$T/base.log" 2>"$T/base.err" &
BASE=$!; PIDS="$PIDS $BASE"
check "the three units serve their final state" bash -c "$(declare -f wait_for); wait_for '$T/rw$P1.log' 'serving the final state' 100 && wait_for '$T/rw$P2.log' 'serving the final state' 100 && wait_for '$T/rw$P3.log' 'serving the final state' 100"
sleep 2
kill -TERM "$BASE"; wait "$BASE" 2>/dev/null
sleep 0.5
kill "$SUB" 2>/dev/null
grep " NEW " "$T/base.log" | sed 's/^/  /' | cut -c1-110
check "north raised the rip" grep -q "\[north\] NEW" "$T/base.log"
check "south (another clip of it, with camera jitter) raised it too" grep -q "\[south\] NEW" "$T/base.log"
KN=$(grep '\[north\] NEW' "$T/base.log" | head -1 | grep -o '(R[0-9]*)')
check "north's and south's alerts are one rip ($KN)" bash -c \
    "[ -n '$KN' ] && grep '\[south\] NEW' '$T/base.log' | head -1 | grep -qF '$KN'"
check "far's rip, 111 m away, is another" bash -c \
    "grep '\[far\] NEW' '$T/base.log' | head -1 | grep -q '(R' && ! grep '\[far\] NEW' '$T/base.log' | grep -qF '$KN'"
check "the history keeps both sources under one rip, far's under its own" python3 - "$T/base/history.gpkg" <<'PY'
import sqlite3, sys
rows = sqlite3.connect(sys.argv[1]).execute(
    "SELECT rip, group_concat(DISTINCT unit) FROM rip_events WHERE event = 'raised' GROUP BY rip ORDER BY rip").fetchall()
print("  raised rows by rip:", rows)
units = sorted(sorted(u.split(",")) for _, u in rows)
assert units == [["far"], ["north", "south"]], rows
PY
check "alerts.csv names the unit of each line" bash -c \
    "head -1 '$T/base/alerts.csv' | grep -q ',unit\$' && grep -q ',north\$' '$T/base/alerts.csv' && grep -q ',south\$' '$T/base/alerts.csv'"
N=$(($(wc -l <"$T/base/alerts.csv") - 1))
check "the broker got every event as a GeoJSON Feature near the true rip ($N events)" \
    python3 - "$T/sub.log" "$N" "$TLAT" "$TLON" "$T/base.log" <<'PY'
import json, math, re, sys
msgs = [l.rstrip("\n").split(" ", 1) for l in open(sys.argv[1]) if l.strip()]
n, tlat, tlon = int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
topics = {t for t, _ in msgs}
feats = [json.loads(p) for _, p in msgs]
print("  %d messages on %s" % (len(feats), sorted(topics)))
assert topics == {"ripwatch/north/alerts", "ripwatch/south/alerts", "ripwatch/far/alerts"}, topics
assert len(feats) >= n, (len(feats), n)
for f in feats:
    assert f["type"] == "Feature" and f["properties"]["event"] in ("raised", "changed", "cleared")
# each raised event's point is the one the station printed for that unit's alert
printed = {}
for l in open(sys.argv[5]):
    m = re.match(r"\S+ \[(\w+)\] NEW +rip #(\d+) \((R\d+)\) at ([-0-9.]+), ([-0-9.]+)", l)
    if m:
        printed[(m.group(1), int(m.group(2)))] = (m.group(3), float(m.group(4)), float(m.group(5)))
raised = [f for f in feats if f["properties"]["event"] == "raised"]
assert len(raised) == len(printed), (len(raised), printed)
for f in raised:
    p = f["properties"]
    lon, lat = f["geometry"]["coordinates"]
    rip, plat, plon = printed[(p["unit"], p["alert_id"])]
    assert rip == p["rip"] and abs(lat - plat) < 2e-7 and abs(lon - plon) < 2e-7, (p, printed)
# north's last event is the final state the unit serves (--hold): where
# it is first seen depends on when the station polls the growing region
north = [f for f in feats if f["properties"]["unit"] == "north"][-1]
lon, lat = north["geometry"]["coordinates"]
d = math.hypot((lat - tlat) * 111320, (lon - tlon) * 111320 * math.cos(math.radians(lat)))
print("  %d raised events as printed; north's rip at its last event %.1f m from the truth"
      % (len(raised), d))
assert d <= 10, d
PY

# a broker that is down: nothing waits for it
DEAD=$(free_port)
timeout 30 "$B/ripwatch-base" --port "tcp:127.0.0.1:$P1" --unit north --mqtt "127.0.0.1:$DEAD" \
    >"$T/dead.log" 2>"$T/dead.err" &
DB=$!; PIDS="$PIDS $DB"
check "broker down: the station still prints the rip" wait_for "$T/dead.log" " NEW " 10
check "broker down: said on standard error" wait_for "$T/dead.err" "mqtt: broker 127.0.0.1:$DEAD down" 5
T0=$(date +%s.%N)
kill -TERM "$DB"; wait "$DB" 2>/dev/null
check "broker down: stops within 3 s of SIGTERM" python3 -c "import sys, time; sys.exit(0 if time.time() - $T0 < 3 else 1)"
finish
