#!/usr/bin/env bash
# base_storm.sh - the base station's map page server (tools/base/http.c,
# libmicrohttpd) under a storm of malformed requests: random bytes, broken
# request lines, bad methods and versions, huge and countless headers, long
# URLs, path traversal (plain, encoded, NUL), bad tiles and grids, bad
# acknowledges (no header, bad fields, big, chunked, lying Content-Length,
# multipart), settings writes (no header, wrong or long token, bad values),
# pipelining, slowloris, event streams opened and dropped,
# connections closed mid-response. A real `ripwatch-base --http` with a small
# MBTiles file (--tiles), a settings token (--settings-token-file) and a unit
# port nobody listens on. The checks are in
# base_storm.py: no crash, no hang, only 4xx answers to bad requests and no
# file outside the fixed table, threads and memory back to the warm-up's,
# the per-address limit, SIGTERM within 3 s with event streams open.
# STORM_BASE=PATH runs another build of the program (under AddressSanitizer
# the resident memory is not compared; LeakSanitizer reports at its exit),
# STORM_S the storm's seconds (8), STORM_RSS_MB the memory slack (4).
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "base station page server under a storm of bad requests, in $T"
[ -r /usr/share/javascript/leaflet/leaflet.js ] ||
    { echo "  FAIL: Leaflet is missing (make deps installs libjs-leaflet)"; exit 1; }
/usr/bin/python3 "$(dirname "$0")/base_storm.py" "$B" "$T"
rc=$?
[ $rc -eq 0 ] || { echo "  the server's log:"; tail -n 20 "$T/base.err" | sed 's/^/    /'; }
exit $rc
