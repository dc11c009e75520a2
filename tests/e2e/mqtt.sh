#!/usr/bin/env bash
# mqtt.sh - the MQTT publisher (platform/rw_mqtt.c) against a real broker:
# mosquitto on a free port of 127.0.0.1, started and killed by this script;
# mosquitto_sub is the independent reader (QoS 1, a persistent session the
# broker keeps in its database, so it misses nothing while it reconnects);
# tests/support/mqtt_pub drives the adapter from a FIFO.
#   1. Messages published while the broker is not yet started: publish
#      returns at once, the state line says the broker is down; once it
#      starts, all arrive.
#   2. A stream, 10 ms apart; in the middle of it the broker stops (SIGSTOP:
#      the messages in flight are never acknowledged), is killed (SIGKILL)
#      and started again 1 s later: no publish call takes 50 ms, the state
#      line says down then connected, the stats count every message delivered
#      and none dropped, and the reader has every one (those in flight at the
#      kill were sent again).
#   3. 1200 messages while the broker is down (the queue holds 1000): the
#      stats count 200 dropped; the reader gets the newest 1000, none of the
#      200 oldest.
#   4. 4 threads publishing 250 each at once: all 1000 arrive.
#   5. A topic with '+' or '#' or an empty one: one line each on stderr, the
#      driver goes on; a bad broker spec: one line, exit status 2.
#   6. close() with no broker listening returns after its timeout,
#      counting what was not delivered; an IPv6 spec is named in brackets.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
BROKER=""
SUBLOOP=""
DRIVER=""
cleanup() {
    exec 3>&- 2>/dev/null
    [ -n "$BROKER" ] && kill -KILL "$BROKER" 2>/dev/null
    [ -n "$SUBLOOP" ] && kill "$SUBLOOP" 2>/dev/null
    [ -f "$T/sub.pid" ] && kill "$(cat "$T/sub.pid")" 2>/dev/null
    [ -n "$DRIVER" ] && kill "$DRIVER" 2>/dev/null
    wait 2>/dev/null
    rm -rf "$T"
}
trap cleanup EXIT
echo "MQTT publisher against mosquitto in $T"
MOSQ=$(command -v mosquitto || echo /usr/sbin/mosquitto)
if [ ! -x "$MOSQ" ] || ! command -v mosquitto_sub >/dev/null; then
    echo "  FAIL: mosquitto or mosquitto_sub is missing (make deps installs mosquitto, mosquitto-clients)"
    exit 1
fi
PORT=$(free_port)
mkdir "$T/db"
# (user: the broker stays this script's user, so it can write $T/db; run as
# root it would otherwise become user mosquitto)
cat >"$T/broker.conf" <<EOF
user $(id -un)
listener $PORT 127.0.0.1
allow_anonymous true
persistence true
persistence_location $T/db/
autosave_interval 3600
max_queued_messages 5000
EOF
listening() { python3 -c 'import socket, sys; socket.create_connection(("127.0.0.1", int(sys.argv[1])), 0.2)' "$PORT" 2>/dev/null; }
broker_start() {
    "$MOSQ" -c "$T/broker.conf" >>"$T/broker.log" 2>&1 3>&- & # (not holding the FIFO open)
    BROKER=$!
    for _ in $(seq 100); do listening && return 0; sleep 0.05; done
    return 1
}
broker_stop() { # SIGNAL
    kill -"$1" "$BROKER"
    wait "$BROKER" 2>/dev/null
    BROKER=""
}
# got FROM TO: how many distinct events n = FROM..TO the reader has
got() {
    python3 - "$T/sub.txt" "$1" "$2" <<'PY'
import json, sys
lo, hi = int(sys.argv[2]), int(sys.argv[3])
seen = set()
for line in open(sys.argv[1]):
    topic, _, payload = line.rstrip("\n").partition(" ")
    if topic != "ripwatch/test/alerts":
        continue
    n = json.loads(payload)["properties"]["n"]
    if lo <= n <= hi:
        seen.add(n)
print(len(seen))
PY
}
wait_got() { # FROM TO COUNT SECONDS
    for _ in $(seq $(($4 * 10))); do [ "$(got "$1" "$2")" -ge "$3" ] && return 0; sleep 0.1; done
    return 1
}
# stats K: the K-th stats line of the driver (waits for it)
stats() {
    for _ in $(seq 400); do
        local l
        l=$(grep '^stats ' "$T/pub.out" | sed -n "${1}p")
        [ -n "$l" ] && { echo "$l"; return 0; }
        sleep 0.05
    done
    echo "stats (no line $1)"
}
field() { echo "$1" | awk -v k="$2" '{for (i = 1; i < NF; i++) if ($i == k) print $(i + 1)}'; }

# The reader's persistent session, saved by a clean stop of the broker.
: >"$T/sub.txt"
(while :; do
    mosquitto_sub -h 127.0.0.1 -p "$PORT" -i rw-e2e-sub -c -q 1 -t 'ripwatch/#' -v \
        >>"$T/sub.txt" 2>>"$T/sub.err" &
    echo $! >"$T/sub.pid"
    wait $!
    sleep 0.2
done) &
SUBLOOP=$!
check "the broker starts on 127.0.0.1:$PORT" broker_start
for i in $(seq 50); do
    mosquitto_pub -h 127.0.0.1 -p "$PORT" -q 1 -t ripwatch/probe -m "probe$i" 2>/dev/null
    grep -q "^ripwatch/probe probe" "$T/sub.txt" && break
    sleep 0.2
done
check "mosquitto_sub is subscribed" grep -q "^ripwatch/probe probe" "$T/sub.txt"
broker_stop TERM
check "the broker saved the reader's session" [ -s "$T/db/mosquitto.db" ]

# ---- 1. Published before the broker starts ----------------------------------
mkfifo "$T/in"
"$B/support/mqtt_pub" "127.0.0.1:$PORT" rw-e2e-pub 5 <"$T/in" >"$T/pub.out" 2>"$T/pub.err" &
DRIVER=$!
exec 3>"$T/in"
echo '!stream 1 20 0' >&3
echo '!stats' >&3
S=$(stats 1)
echo "  broker not started: $S"
check "broker down: 20 published, none delivered, 20 queued" \
    [ "$(field "$S" published)/$(field "$S" delivered)/$(field "$S" queued)" = 20/0/20 ]
check "broker down: each publish returned in under 50 ms" [ "$(field "$S" max_publish_us)" -lt 50000 ]
check "the state line: broker 127.0.0.1:$PORT down" \
    wait_for "$T/pub.out" "^status: broker 127.0.0.1:$PORT down: .*; retrying$" 5
check "the broker starts again" broker_start
check "all 20 arrive once it is up" wait_got 1 20 20 10
echo '!wait 10' >&3
echo '!stats' >&3
S=$(stats 2)
echo "  after the start: $S"
check "20 delivered, none queued, connected" \
    [ "$(field "$S" delivered)/$(field "$S" queued)/$(field "$S" connected)" = 20/0/1 ]
check "the state line: connected to 127.0.0.1:$PORT" \
    grep -q "^status: connected to 127.0.0.1:$PORT\$" "$T/pub.out"

# ---- 2. The broker killed in the middle of a stream --------------------------
echo '!stream 21 320 10' >&3
echo '!wait 15' >&3
echo '!stats' >&3
sleep 1
kill -STOP "$BROKER" # (what it has read, it acknowledged; the rest stays in its socket)
sleep 0.5
broker_stop KILL
sleep 1
check "the broker starts after SIGKILL" broker_start
S=$(stats 3)
echo "  stream across the kill: $S"
check "stream: no publish call took 50 ms" [ "$(field "$S" max_publish_us)" -lt 50000 ]
check "stream: 320 published, 320 delivered, 0 dropped, 0 queued" \
    [ "$(field "$S" published)/$(field "$S" delivered)/$(field "$S" dropped)/$(field "$S" queued)" = 320/320/0/0 ]
N=$(got 21 320)
echo "  the reader has $N of the stream's 300"
check "stream: the reader has all 300 (what the stats say: none lost)" [ "$N" -eq 300 ]
check "stream: the state line said down, then connected again" \
    python3 -c "import sys; s = [l for l in open(sys.argv[1]) if l.startswith('status: ')]; sys.exit(0 if len(s) >= 4 and 'down' in s[-2] and 'connected' in s[-1] else 1)" "$T/pub.out"

# ---- 3. Overflow: the oldest dropped -----------------------------------------
broker_stop KILL
check "the adapter sees the broker go" \
    python3 -c "import sys, time
for _ in range(100):
    s = [l for l in open(sys.argv[1]) if l.startswith('status: ')]
    if 'down' in s[-1]: sys.exit(0)
    time.sleep(0.05)
sys.exit(1)" "$T/pub.out"
echo '!stream 1001 2200 0' >&3
echo '!stats' >&3
S=$(stats 4)
echo "  1200 while down: $S"
check "overflow: 200 dropped, 1000 queued" \
    [ "$(field "$S" dropped)/$(field "$S" queued)" = 200/1000 ]
check "overflow: each publish returned in under 50 ms" [ "$(field "$S" max_publish_us)" -lt 50000 ]
check "the broker starts" broker_start
echo '!wait 15' >&3
echo '!stats' >&3
S=$(stats 5)
echo "  after the start: $S"
check "overflow: 1320 delivered, 200 dropped, 0 queued" \
    [ "$(field "$S" delivered)/$(field "$S" dropped)/$(field "$S" queued)" = 1320/200/0 ]
wait_got 1201 2200 1000 5
check "overflow: the reader has the newest 1000" [ "$(got 1201 2200)" -eq 1000 ]
check "overflow: and none of the 200 oldest" [ "$(got 1001 1200)" -eq 0 ]

# ---- 4. Four threads at once -------------------------------------------------
echo '!threads 4 250 3001' >&3
echo '!wait 10' >&3
echo '!stats' >&3
S=$(stats 6)
echo "  4 threads: $S"
check "threads: 2520 published, 2320 delivered, 0 queued" \
    [ "$(field "$S" published)/$(field "$S" delivered)/$(field "$S" queued)" = 2520/2320/0 ]
wait_got 3001 4000 1000 5
check "threads: the reader has all 1000" [ "$(got 3001 4000)" -eq 1000 ]

# ---- 5. Bad topics, bad specs ------------------------------------------------
printf 'ripwatch/a+b/alerts\tx\nripwatch/#\tx\n\tx\n' >&3
echo '!stats' >&3
stats 7 >/dev/null
exec 3>&-
for _ in $(seq 100); do kill -0 "$DRIVER" 2>/dev/null || break; sleep 0.1; done
kill "$DRIVER" 2>/dev/null # (only if it did not end at the end of its input)
wait "$DRIVER"
RC=$?
DRIVER=""
cat "$T/pub.err" | sed 's/^/  stderr: /'
check "bad topics: one line each" [ "$(wc -l <"$T/pub.err")" -eq 3 ]
check "bad topics: '+' and '#' named" grep -q "'ripwatch/a+b/alerts': '+' and '#'" "$T/pub.err"
check "bad topics: the empty one named" grep -q "line 1[0-9]*: MQTT topic is empty" "$T/pub.err"
check "bad topics: the driver went on, nothing left at close, exit status 1" \
    bash -c "grep -q '^closed undelivered 0\$' '$T/pub.out' && [ $RC -eq 1 ]"
check "the broker received nothing from the bad topics" bash -c "! grep -qE '^ripwatch/(a|#)' '$T/sub.txt' && ! grep -q '^ x' '$T/sub.txt'"
for spec in "127.0.0.1:99999" "127.0.0.1:" ":1883" "[::1" "::1" "host:12ab"; do
    "$B/support/mqtt_pub" "$spec" </dev/null >/dev/null 2>"$T/spec.err"
    rc=$?
    echo "  '$spec': $(cat "$T/spec.err")"
    check "bad spec '$spec': one line, exit status 2" \
        bash -c "[ $rc -eq 2 ] && [ \$(wc -l <'$T/spec.err') -eq 1 ] && grep -q \"MQTT broker '\" '$T/spec.err'"
done

# ---- 6. close() with no broker listening -------------------------------------
DEAD=$(free_port)
t0=$(date +%s.%N)
printf 'ripwatch/test/alerts\tx\n!sleep 300\n' |
    "$B/support/mqtt_pub" "[::1]:$DEAD" rw-e2e-dead 1 >"$T/dead.out" 2>&1
t1=$(date +%s.%N)
cat "$T/dead.out" | sed 's/^/  /'
check "close(1 s) with no broker: returns in under 3 s" python3 -c "import sys; sys.exit(0 if $t1 - $t0 < 3 else 1)"
check "close: counts the 1 message undelivered" grep -q "^closed undelivered 1\$" "$T/dead.out"
check "the state line names [::1]:$DEAD" grep -q "^status: broker \[::1\]:$DEAD down: " "$T/dead.out"

finish
