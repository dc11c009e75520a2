#!/usr/bin/env bash
# seeds.sh - seed corpora for the libFuzzer harnesses (docs/fuzzing.md), made
# from real files at `make fuzz` time, never committed:
#
#   fuzz/seeds.sh BUILD FUZZBUILD DATA
#
# BUILD: the normal build (ripwatch-synth, ripwatch-lut); FUZZBUILD: the fuzz
# build directory (build/fuzz); DATA: the real test data (tests/data). Writes
# FUZZBUILD/seeds/TARGET/*, replacing what was there. Small on purpose (a
# few hundred KB in all): the fuzzer grows its own corpus from these.
set -eu
B=$1 FB=$2 DATA=$3
S="$FB/seeds"
rm -rf "$S"
mkdir -p "$S"/{config,srt,y4m,lut,modbus,pnm,mavlink}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT

# A tiny clip of the project's own synthetic scene: video, flight log, pose
# and truth masks at 32x18, 3 frames.
"$B/ripwatch-synth" --scene one-rip --seed 3 --width 32 --height 18 --frames 3 --out "$T/c" >/dev/null

# ---- config: the example configuration, the clip's pose, hand-made lines --
cp deploy/ripwatch.conf "$S/config/deploy.conf"
cp "$T/c/pose.ini" "$S/config/pose.ini"
# every key at its default, as INI (from the JSON form of `ripwatch config`)
"$B/ripwatch" config | python3 -c '
import json, sys
pairs = json.JSONDecoder(object_pairs_hook=lambda kv: kv).decode(sys.stdin.read())
for sec, keys in pairs:
    print("[%s]" % sec)
    for k, v in keys:
        if v is None or v == "":
            continue
        print("%s = %s" % (k, v if not isinstance(v, str) else v))
' >"$S/config/all-keys.conf"
printf '[flow]\nmethod = hor-hs\nbeta = 4 ; comment\n[shore]\ncanny_low=10\ncanny_high = 20\n%%%%\n--set\nflow.alpha=3\n--step\n4\n--window\n12.5\n' \
    >"$S/config/with-args.conf"
printf '[modbus]\ndevice = tcp:127.0.0.1:1502\nparity = even\n[camera]\nfx = 500\nfy = 500\nwidth = 640\nheight = 480\n[pose]\nlat_deg = -33.9\nlon_deg = 151.3\nheight_m = 40\nyaw_deg = 90\npitch_deg = -60\n' \
    >"$S/config/camera.conf"

# ---- srt: every real DJI sample (those above 6 KB cut to their first 4 KB,
# which also makes them truncated logs), the variants, and the clip's log ---
for f in "$DATA"/dji-srt/*.[Ss][Rr][Tt]; do
    n=$(basename "$f")
    if [ "$(wc -c <"$f")" -gt 6144 ]; then
        head -c 4096 "$f" >"$S/srt/$n.head"
    else
        cp "$f" "$S/srt/$n"
    fi
done
head -c 2048 "$T/c/video.srt" >"$S/srt/synth.srt"
# the real-world variants (gaps in the fix, joined recordings, a change of
# style, no fix at all), each a few KB
for f in "$DATA"/dji-srt/variants/*.SRT; do
    cp "$f" "$S/srt/variant-$(basename "$f")"
done

# ---- y4m: the clip, and hand-made headers of every colour space ----------
cp "$T/c/video.y4m" "$S/y4m/synth-420.y4m"
{ printf 'YUV4MPEG2 W4 H2 F30000:1001 Ip A0:0 C444 XCOLORRANGE=FULL\n'
  for i in 1 2; do printf 'FRAME Ixyz\n'; head -c 24 /dev/zero | tr '\0' 'a'; done; } >"$S/y4m/444.y4m"
{ printf 'YUV4MPEG2 W3 H3 Cmono\n'
  printf 'FRAME\n'; printf '012345678'; printf 'FRAME\n'; printf 'abc'; } >"$S/y4m/mono-truncated.y4m"
{ printf 'YUV4MPEG2 W3 H3 C420jpeg I?\n'; printf 'FRAME\n'; printf '0123456789abcde'; } >"$S/y4m/420-odd.y4m"

# ---- lut: a real table for the clip's camera and pose (32x18 frames,
# working size 32x18), with the flags byte of fuzz_lut.c: 0 = as it is, 3 =
# CRCs recomputed by the harness, 7 = also an exact raster capacity, 15 =
# also the file length made to fit the header's sizes ----------------------
"$B/ripwatch-lut" --config "$T/c/pose.ini" --set input.max_side=32 --out "$T/c.lut" 2>/dev/null
for fl in 0 3 7 15; do
    { printf "\\x$(printf %02x $fl)"; cat "$T/c.lut"; } >"$S/lut/synth-$fl.lut"
done
{ printf '\x03'; head -c 256 "$T/c.lut"; } >"$S/lut/header-only.lut"

# ---- modbus: valid requests, flags byte of fuzz_modbus.c first -------------
# RTU (flags 0x02: the harness writes the CRC over the 2 bytes reserved at
# the end), slave 1
m() { printf "$2" >"$S/modbus/$1"; }
m rtu-read-status  '\x02\x01\x04\x00\x00\x00\x20\x00\x00'
m rtu-read-alerts  '\x02\x01\x04\x00\x64\x00\x14\x00\x00'
m rtu-read-heat    '\x02\x01\x04\x03\xe8\x00\x7d\x00\x00'
m rtu-read-hold    '\x02\x01\x03\x00\x00\x00\x06\x00\x00'
m rtu-write-one    '\x02\x01\x06\x00\x00\x01\xf4\x00\x00'
m rtu-write-many   '\x02\x01\x10\x00\x00\x00\x06\x0c\x01\xf4\x00\x64\x00\x96\x00\x1e\x00\x1e\x00\x64\x00\x00'
m rtu-server-id    '\x02\x01\x11\x00\x00'
m rtu-broadcast    '\x02\x00\x06\x00\x02\x00\x10\x00\x00'
m rtu-bad-function '\x02\x01\x2b\x0e\x01\x00\x00\x00'
m rtu-other-slave  '\x02\x07\x04\x00\x00\x00\x01\x00\x00'
# TCP (flags 0x01): MBAP transaction, protocol 0, length, unit 0xff
m tcp-read-status  '\x01\x00\x01\x00\x00\x00\x06\xff\x04\x00\x00\x00\x20'
m tcp-write-many   '\x01\x00\x02\x00\x00\x00\x0b\xff\x10\x00\x01\x00\x02\x04\x00\x32\x00\x64'
m tcp-two-requests '\x01\x00\x03\x00\x00\x00\x06\xff\x06\x00\x03\x00\x05\x00\x04\x00\x00\x00\x06\xff\x03\x00\x00\x00\x06'
m tcp-big-grid     '\x09\x00\x04\x00\x00\x00\x06\xff\x04\x7e\x00\x00\x7d'
m tcp-bad-address  '\x01\x00\x05\x00\x00\x00\x06\xff\x04\x00\x1f\x00\x02'

# ---- pnm: the clip's truth masks, hand-made P5/P6 --------------------------
cp "$T/c/truth_rip.pgm" "$S/pnm/truth_rip.pgm"
cp "$T/c/truth_water.pgm" "$S/pnm/truth_water.pgm"
{ printf 'P6\n# a comment\n2 1\n255\n'; printf 'rgbRGB'; } >"$S/pnm/tiny.ppm"
{ printf 'P5 3 2 255 '; printf 'abcdef'; } >"$S/pnm/one-line.pgm"

# ---- mavlink: a telemetry log of the clip's flight log, written by
# pymavlink (tools/srt2tlog.py, build/venv), with the mode byte of
# fuzz_mavlink.c first: 0x00 = as a .tlog, 0x21 = its packets as a stream in
# 17-byte chunks (the timestamps stripped), cut and damaged copies ----------
if [ -x "$B/venv/bin/python" ]; then
    "$B/venv/bin/python" tools/srt2tlog.py "$T/c/video.srt" --fps 15 --out "$T/c.tlog" --camera-captured >/dev/null
    { printf '\x00'; cat "$T/c.tlog"; } >"$S/mavlink/synth.tlog"
    { printf '\x00'; head -c 700 "$T/c.tlog"; } >"$S/mavlink/cut.tlog"
    python3 - "$T/c.tlog" "$S/mavlink" <<'PY'
import sys
data = open(sys.argv[1], "rb").read()
out = sys.argv[2]
# the packets alone: a live stream
pk, i = bytearray(), 0
while i + 9 <= len(data):
    n = 12 + data[i + 9] + (13 if data[i + 10] & 1 else 0) if data[i + 8] == 0xFD else 8 + data[i + 9]
    pk += data[i + 8:i + 8 + n]
    i += 8 + n
open(out + "/stream.bin", "wb").write(b"\x21" + bytes(pk))
bad = bytearray(pk)
for k in range(40, len(bad), 97):
    bad[k] ^= 0x5A
open(out + "/stream-damaged.bin", "wb").write(b"\x03" + bytes(bad))
dam = bytearray(data)
dam[300:340] = b"\xAA" * 40
open(out + "/damaged.tlog", "wb").write(b"\x00" + bytes(dam))
PY
else
    echo "fuzz seeds: no $B/venv (make deps): the mavlink harness starts from fuzz/regress only"
fi

echo "fuzz seeds: $(find "$S" -type f | wc -l) files, $(du -sk "$S" | cut -f1) KB in $S"
