#!/usr/bin/env bash
# base_history.sh - the base station's GeoPackage history end to end, over
# Modbus TCP on 127.0.0.1: `ripwatch replay --modbus` of a synthetic rip clip,
# ripwatch-base --out DIR --unit tower3 on the other end. GDAL (ogrinfo,
# ogr2ogr) is the independent reader of DIR/history.gpkg: it must open it
# as a layer with no conversion:
#   1. ogrinfo lists layer rip_events, Geometry Point, SRS WGS 84, one feature
#      per line of alerts.csv; the raised event's point is within 10 m of the
#      alert's lat/lon in alerts.jsonl; the unit column is tower3; ogr2ogr's
#      GeoJSON of it parses with the same count; GDAL's GeoPackage validator
#      (validate_gpkg.py of python3-gdal, which gdal-bin depends on) finds
#      no requirement broken;
#      PRAGMA integrity_check is ok.
#   2. A power cut: ripwatch-base killed with SIGKILL right after its first
#      event: the file still opens in ogrinfo and its integrity is ok.
#      Then tests/support/gpkg_writer appends events as fast as it can and is
#      killed with SIGKILL mid-write, three times on one file: each time the
#      file opens in ogrinfo, its integrity is ok, validate_gpkg finds
#      nothing, and it holds every event the writer reported committed (at
#      most one more).
#   3. A history that cannot be written (a text file): one warning line, the
#      station goes on and alerts.csv still gets its events.
#   4. --export and --daily-report: their GeoJSON and CSV parse (python3) and
#      hold the day's events and one row for tower3.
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
echo "base station history end to end in $T"
command -v ogrinfo >/dev/null || { echo "  FAIL: ogrinfo is missing (make deps installs gdal-bin)"; exit 1; }
VALIDATE=$(ls /usr/lib/python3/dist-packages/osgeo_utils/samples/validate_gpkg.py \
    /usr/share/doc/python3-gdal/examples/validate_gpkg.py 2>/dev/null | head -1)
validate() { [ -n "$VALIDATE" ] && python3 "$VALIDATE" "$1"; }
integrity_ok() { python3 -c "import sqlite3, sys; r = sqlite3.connect(sys.argv[1]).execute('PRAGMA integrity_check').fetchall(); sys.exit(0 if r == [('ok',)] else 1)" "$1"; }

"$B/ripwatch-synth" --scene one-rip --seed 11 --frames 450 --out "$T/c" >/dev/null
PORT=$(free_port)
timeout 90 "$B/ripwatch" replay "$T/c/video.y4m" --config "$T/c/pose.ini" --no-srt --quiet \
    --out "$T/out" --modbus "tcp:127.0.0.1:$PORT" --hold 20 2>"$T/rw.log" &
RW=$!; PIDS="$PIDS $RW"
timeout 60 "$B/ripwatch-base" --port "tcp:127.0.0.1:$PORT" --out "$T/base" --unit tower3 \
    >"$T/base.log" 2>"$T/base.err" &
BASE=$!; PIDS="$PIDS $BASE"
check "ripwatch serves its final state" wait_for "$T/rw.log" "serving the final state" 60
sleep 2
kill -TERM "$BASE"; wait "$BASE" 2>/dev/null
G="$T/base/history.gpkg"
N=$(($(wc -l <"$T/base/alerts.csv") - 1))
echo "  $N events in alerts.csv"
check "the base station printed events" [ "$N" -ge 1 ]

# ---- 1. GDAL reads the history ---------------------------------------------
ogrinfo -ro -al -so "$G" >"$T/so.txt" 2>&1
check "ogrinfo: layer rip_events" grep -q "^Layer name: rip_events" "$T/so.txt"
check "ogrinfo: Geometry Point" grep -q "^Geometry: Point" "$T/so.txt"
check "ogrinfo: SRS WGS 84" grep -q 'GEOGCRS\["WGS 84"' "$T/so.txt"
check "ogrinfo: feature count = alerts.csv's events ($N)" grep -q "^Feature Count: $N\$" "$T/so.txt"
ogrinfo -ro -al -q -where "event = 'raised'" "$G" >"$T/raised.txt" 2>&1
check "ogrinfo: the raised event's point within 10 m of alerts.jsonl's, unit tower3" \
    python3 - "$T/raised.txt" "$T/base/alerts.jsonl" <<'PY'
import json, math, re, sys
txt = open(sys.argv[1]).read()
m = re.search(r"POINT \(([-0-9.e]+) ([-0-9.e]+)\)", txt)
assert m, txt[:400]
lon, lat = float(m.group(1)), float(m.group(2))
assert re.search(r"unit \(String\) = tower3", txt), txt[:400]
new = [e for e in map(json.loads, open(sys.argv[2])) if e["event"] == "NEW"][0]
dn = (lat - new["lat_deg"]) * 111320.0
de = (lon - new["lon_deg"]) * 111320.0 * math.cos(math.radians(lat))
d = math.hypot(dn, de)
print("  raised point %.7f %.7f, %.3f m from alerts.jsonl's" % (lat, lon, d))
assert d <= 10, d
PY
ogr2ogr -f GeoJSON "$T/all.geojson" "$G" rip_events 2>"$T/ogr2ogr.err"
check "ogr2ogr -f GeoJSON: parses, $N features" python3 -c "import json, sys; d = json.load(open(sys.argv[1])); sys.exit(0 if d['type'] == 'FeatureCollection' and len(d['features']) == $N else 1)" "$T/all.geojson"
check "GDAL's validate_gpkg: no requirement broken" validate "$G"
check "PRAGMA integrity_check: ok" integrity_ok "$G"

# ---- 2. A power cut right after the first event ----------------------------
"$B/ripwatch-base" --port "tcp:127.0.0.1:$PORT" --out "$T/cut" --unit tower3 >"$T/cut.log" 2>/dev/null &
CUT=$!; PIDS="$PIDS $CUT"
check "power cut: the second station prints an event" wait_for "$T/cut.log" "NEW" 20
kill -KILL "$CUT"; wait "$CUT" 2>/dev/null
ogrinfo -ro -al -so "$T/cut/history.gpkg" >"$T/cut.so.txt" 2>&1
check "power cut: ogrinfo opens it (rip_events, at least one feature)" \
    grep -qE "^Feature Count: [1-9]" "$T/cut.so.txt"
check "power cut: integrity ok" integrity_ok "$T/cut/history.gpkg"
check "power cut: validate_gpkg finds nothing" validate "$T/cut/history.gpkg"

W="$T/stress.gpkg"
PREV=0 # the rows before the round: the writer counts its own events
for round in 1 2 3; do
    "$B/support/gpkg_writer" "$W" >"$T/w$round.log" 2>"$T/w$round.err" &
    WP=$!; PIDS="$PIDS $WP"
    sleep "0.$((3 + RANDOM % 7))"
    kill -KILL "$WP"; wait "$WP" 2>/dev/null
    DONE=$(tail -n 1 "$T/w$round.log"); DONE=${DONE:-0}
    ROWS=$(python3 -c "import sqlite3, sys; print(sqlite3.connect(sys.argv[1]).execute('SELECT count(*) FROM rip_events').fetchone()[0])" "$W")
    echo "  kill -9 mid-write, round $round: $DONE events committed after $PREV, $ROWS in the file"
    ogrinfo -ro -al -so "$W" >"$T/w$round.so" 2>&1
    check "kill -9 mid-write $round: ogrinfo opens it with all its features" grep -q "^Feature Count: $ROWS\$" "$T/w$round.so"
    check "kill -9 mid-write $round: integrity ok, validate_gpkg finds nothing" bash -c "$(declare -f integrity_ok validate); VALIDATE='$VALIDATE'; integrity_ok '$W' && validate '$W' >/dev/null"
    check "kill -9 mid-write $round: every committed event kept (at most one more)" \
        bash -c "[ $ROWS -ge $((PREV + DONE)) ] && [ $ROWS -le $((PREV + DONE + 1)) ] && [ $DONE -gt 0 ]"
    PREV=$ROWS
done

# ---- 3. A history that cannot be written -----------------------------------
mkdir -p "$T/bad"
echo "not a database, long enough to be more than a header of one" >"$T/bad/notes.gpkg"
timeout 20 "$B/ripwatch-base" --port "tcp:127.0.0.1:$PORT" --out "$T/bad" --history "$T/bad/notes.gpkg" \
    --duration 2 >"$T/bad.log" 2>"$T/bad.err"
check "unwritable history: exit 0" [ $? -eq 0 ]
check "unwritable history: one warning line naming the file" \
    bash -c "[ \$(grep -c 'warning: history not written: $T/bad/notes.gpkg: ' '$T/bad.err') -eq 1 ]"
check "unwritable history: alerts.csv still gets the events" \
    bash -c "[ \$(wc -l <'$T/bad/alerts.csv') -ge 2 ]"
wait "$RW"
check "ripwatch exits 0" [ $? -eq 0 ]

# ---- 4. One-shot export and daily report -------------------------------------
# the day of the first raised event (a run across midnight UTC is still one day's test)
DAY=$(python3 -c "import sqlite3, sys; print(sqlite3.connect(sys.argv[1]).execute(\"SELECT substr(time_utc, 1, 10) FROM rip_events WHERE event = 'raised' ORDER BY fid LIMIT 1\").fetchone()[0])" "$G")
FROM="${DAY}T00:00:00Z"
TO=$(date -u -d "$DAY + 1 day" +%Y-%m-%dT00:00:00Z)
"$B/ripwatch-base" --export "$FROM" "$TO" --history "$G" --out-geojson "$T/export.geojson"
check "--export: exit 0" [ $? -eq 0 ]
"$B/ripwatch-base" --daily-report "$DAY" --history "$G" --out-csv "$T/report.csv"
check "--daily-report: exit 0" [ $? -eq 0 ]
check "--export: GeoJSON parses, the day's events with points" python3 - "$T/export.geojson" "$N" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
f = d["features"]
assert d["type"] == "FeatureCollection" and 1 <= len(f) <= int(sys.argv[2]), len(f)
assert all(x["properties"]["unit"] == "tower3" for x in f)
assert any(x["geometry"] and x["geometry"]["type"] == "Point" for x in f)
PY
check "--daily-report: CSV parses, one row for tower3" python3 - "$T/report.csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert len(rows) == 1 and rows[0]["unit"] == "tower3", rows
assert int(rows[0]["rips_seen"]) >= 1 and float(rows[0]["max_speed_m_s"]) > 0, rows
assert rows[0]["rescues"] == "" and "surf_height" in rows[0], rows
PY
"$B/ripwatch-base" --daily-report "$DAY" --history "$T/bad/notes.gpkg" 2>"$T/rep.err"
check "--daily-report of a text file: exit 1, one line naming it" \
    bash -c "[ $? -eq 1 ] && [ \$(wc -l <'$T/rep.err') -eq 1 ] && grep -q 'notes.gpkg' '$T/rep.err'"
finish
