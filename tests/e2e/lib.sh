# lib.sh - tiny helpers for the end-to-end scripts: check NAME CMD... counts
# passes and failures; finish prints "N passed, M failed" and sets the status.
PASS=0
FAIL=0
ok() { PASS=$((PASS + 1)); echo "  ok: $1"; }
bad() { FAIL=$((FAIL + 1)); echo "  FAIL: $1"; }
check() {
    local name=$1
    shift
    if "$@"; then ok "$name"; else bad "$name"; fi
}
# free_port: a TCP port on 127.0.0.1 nobody listens on now.
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }
# wait_for FILE PATTERN SECONDS: 0 once FILE has a line matching PATTERN.
wait_for() {
    for _ in $(seq $(($3 * 20))); do grep -q -- "$2" "$1" 2>/dev/null && return 0; sleep 0.05; done
    return 1
}
finish() {
    echo "$PASS passed, $FAIL failed"
    [ "$FAIL" -eq 0 ]
}
# rip_truth SCENE_JSON: "LAT LON" of the first rip's true centroid, from the
# clip maker's east/north offset from the nadir through GeodSolve (direct
# problem).
rip_truth() {
    local lat0 lon0 e n az s
    read -r lat0 lon0 e n <<<"$(python3 -c "import json,sys; d=json.load(open(sys.argv[1])); r=d['rips'][0]; print(d['camera']['lat_deg'], d['camera']['lon_deg'], r['truth_centroid_enu_m'][0], r['truth_centroid_enu_m'][1])" "$1")"
    az=$(python3 -c "import math; print(math.degrees(math.atan2($e, $n)))")
    s=$(python3 -c "import math; print(math.hypot($e, $n))")
    echo "$lat0 $lon0 $az $s" | GeodSolve -p 9 | awk '{print $1, $2}'
}
