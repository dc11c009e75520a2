#!/usr/bin/env bash
# base_multi.sh - one base station, two ripwatch units, one MQTT broker:
# two `ripwatch replay --modbus tcp:...` of one synthetic rip clip (two
# drones over the same rip) polled by one `ripwatch-base --port ... --unit
# north --port ... --unit south --mqtt ...`, with a real mosquitto broker
# started here and mosquitto_sub as the independent reader:
#   1. both units' alerts of the rip are merged into one rip (the same R key
#      on both lines), and the history keeps both sources (two units' rows
#      under one rip);
#   2. the broker receives every event on ripwatch/<unit>/alerts as a GeoJSON
#      Feature whose point is within 10 m of the clip's true rip;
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
echo "two units, one base station, an MQTT broker, in $T"
command -v mosquitto >/dev/null || command -v /usr/sbin/mosquitto >/dev/null ||
    { echo "  FAIL: mosquitto is missing (make deps installs mosquitto mosquitto-clients)"; exit 1; }
MOSQ=$(command -v mosquitto || echo /usr/sbin/mosquitto)
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
wait_for() { # FILE PATTERN SECONDS
    for _ in $(seq $(($3 * 10))); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
    return 1
}
"$B/ripwatch-synth" --scene one-rip --seed 11 --frames 450 --out "$T/c" >/dev/null
read -r TLAT TLON <<<"$(rip_truth "$T/c/scene.json")"
MQ=$(free_port)
printf 'listener %s 127.0.0.1\nallow_anonymous true\npersistence false\n' "$MQ" >"$T/mosq.conf"
"$MOSQ" -c "$T/mosq.conf" >"$T/mosq.log" 2>&1 &
PIDS="$PIDS $!"
for _ in $(seq 50); do mosquitto_sub -h 127.0.0.1 -p "$MQ" -t x -W 1 -C 1 2>&1 | grep -q refused || break; sleep 0.1; done
mosquitto_sub -h 127.0.0.1 -p "$MQ" -t 'ripwatch/+/alerts' -v >"$T/sub.log" 2>"$T/sub.err" &
SUB=$!; PIDS="$PIDS $SUB"
P1=$(free_port); P2=$(free_port)
for p in $P1 $P2; do
    timeout 90 "$B/ripwatch" replay "$T/c/video.y4m" --config "$T/c/pose.ini" --no-srt --quiet \
        --out "$T/out$p" --modbus "tcp:127.0.0.1:$p" --hold 20 2>"$T/rw$p.log" &
    PIDS="$PIDS $!"
done
timeout 80 "$B/ripwatch-base" --port "tcp:127.0.0.1:$P1" --unit north --port "tcp:127.0.0.1:$P2" \
    --unit south --out "$T/base" --mqtt "127.0.0.1:$MQ" >"$T/base.log" 2>"$T/base.err" &
BASE=$!; PIDS="$PIDS $BASE"
check "both units serve their final state" bash -c "$(declare -f wait_for); wait_for '$T/rw$P1.log' 'serving the final state' 70 && wait_for '$T/rw$P2.log' 'serving the final state' 70"
sleep 2
kill -TERM "$BASE"; wait "$BASE" 2>/dev/null
sleep 0.5
kill "$SUB" 2>/dev/null
grep " NEW " "$T/base.log" | sed 's/^/  /' | cut -c1-110
check "north raised the rip" grep -q "\[north\] NEW" "$T/base.log"
check "south raised it too" grep -q "\[south\] NEW" "$T/base.log"
check "both are one rip (the same R key)" bash -c \
    "[ \$(grep ' NEW ' '$T/base.log' | grep -o '(R[0-9]*)' | sort -u | wc -l) -eq 1 ]"
check "the history keeps both sources under one rip" python3 - "$T/base/history.gpkg" <<'PY'
import sqlite3, sys
rows = sqlite3.connect(sys.argv[1]).execute(
    "SELECT rip, count(DISTINCT unit) FROM rip_events WHERE event = 'raised' GROUP BY rip").fetchall()
print("  raised rows by rip:", rows)
assert len(rows) == 1 and rows[0][1] == 2, rows
PY
check "alerts.csv names the unit of each line" bash -c \
    "head -1 '$T/base/alerts.csv' | grep -q ',unit\$' && grep -q ',north\$' '$T/base/alerts.csv' && grep -q ',south\$' '$T/base/alerts.csv'"
N=$(($(wc -l <"$T/base/alerts.csv") - 1))
check "the broker got every event as a GeoJSON Feature near the true rip ($N events)" \
    python3 - "$T/sub.log" "$N" "$TLAT" "$TLON" <<'PY'
import json, math, sys
msgs = [l.rstrip("\n").split(" ", 1) for l in open(sys.argv[1]) if l.strip()]
n, tlat, tlon = int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
topics = {t for t, _ in msgs}
feats = [json.loads(p) for _, p in msgs]
print("  %d messages on %s" % (len(feats), sorted(topics)))
assert topics == {"ripwatch/north/alerts", "ripwatch/south/alerts"}, topics
assert len(feats) >= n, (len(feats), n)
for f in feats:
    assert f["type"] == "Feature" and f["properties"]["event"] in ("raised", "changed", "cleared")
raised = [f for f in feats if f["properties"]["event"] == "raised"]
for f in raised:
    lon, lat = f["geometry"]["coordinates"]
    d = math.hypot((lat - tlat) * 111320, (lon - tlon) * 111320 * math.cos(math.radians(lat)))
    print("  %s raised %s %.1f m from the truth" % (f["properties"]["unit"], f["properties"]["rip"], d))
    assert d <= 10, d
assert len({f["properties"]["rip"] for f in raised}) == 1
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
