#!/usr/bin/env bash
# soak_short.sh - the soak of tests/soak/soak.sh (make soak: 24 h of frames)
# shortened to 1.5 h of frames at 30 frames/s (162,000 frames, about 30 s):
# memory, descriptors and CPU per frame flat, the sliding window right at
# both ends, the Modbus client answered throughout.
exec bash "$(dirname "$0")/../soak/soak.sh" "${1:-build}" 1.5
