#!/usr/bin/env bash
# base_web.sh - the base station's map page in a real browser: headless
# Chromium driven by Selenium (Debian's chromium, chromium-driver,
# python3-selenium), against a real `ripwatch replay --modbus tcp:...` of a
# synthetic rip clip and a real `ripwatch-base --http`. The checks are in
# base_web.py: the rip's marker on the map within seconds of the alert, at
# the alert's position and near the clip's truth; the drone and its
# footprint; the alarm (banner and tones); acknowledge (and its row in the
# history); the settings written from the page with the token (refused
# without it); a reload keeps the state; the link-down banner when ripwatch is
# killed, gone when it is back. The screenshot is build/e2e/base-page.png.
set -u
B=${1:-build}
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "base station page in headless Chromium, in $T"
for c in chromium chromedriver; do
    command -v "$c" >/dev/null || { echo "  FAIL: $c is missing (make deps installs chromium chromium-driver)"; exit 1; }
done
"$B/ripwatch-synth" --scene one-rip --seed 11 --frames 450 --out "$T/c" >/dev/null
read -r TLAT TLON <<<"$(rip_truth "$T/c/scene.json")"
mkdir -p "$B/e2e"
/usr/bin/python3 "$(dirname "$0")/base_web.py" "$B" "$T" "$TLAT" "$TLON" "$B/e2e/base-page.png"
