#!/usr/bin/env bash
# soak_short.sh - the soak of tests/soak/soak.sh (make soak: 24 h of frames)
# shortened to 45 min of frames at 30 frames/s (81,000 frames, about 20 s):
# memory, descriptors and CPU per frame flat, the sliding window right at
# both ends, the Modbus client answered throughout.
exec bash "$(dirname "$0")/../soak/soak.sh" "${1:-build}" 0.75
