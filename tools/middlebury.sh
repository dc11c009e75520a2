#!/bin/sh
# middlebury.sh - the accuracy table of docs/flow.md: mean end-point error
# on the Middlebury training pairs in tests/data/middlebury (RubberWhale,
# Venus, Dimetrodon; unknown entries left out) for every ripwatch method and
# for OpenCV's Farneback and DIS, all through build/ripwatch-flow, with the
# fastest of 3 runs (one thread). Prints a Markdown table.
#
#   sh tools/middlebury.sh [BUILD_DIR] [DATA_DIR]
set -eu
B=${1:-build}
D=${2:-${RW_DATA:-tests/data}/middlebury}
SEQS="RubberWhale Venus Dimetrodon"
row() { # label, options...
    label=$1
    shift
    line="| $label |"
    for s in $SEQS; do
        out=$("$B/ripwatch-flow" --repeat 3 "$@" "$D/$s/frame10.png" "$D/$s/frame11.png" \
              --truth "$D/$s/flow10.flo")
        line="$line $(echo "$out" | python3 -c 'import json,sys; d=json.load(sys.stdin); print("%.3f | %.0f" % (d["epe"], d["ms"]))') |"
    done
    echo "$line"
}
echo "| method (ripwatch-flow options) | RubberWhale EPE | ms | Venus EPE | ms | Dimetrodon EPE | ms |"
echo "| --- | --- | --- | --- | --- | --- | --- |"
row "hs (the two-frame preset: 2 warps of 10 SOR iterations, robust smoothness, gradient constancy)"
row "hs, the preset with 3 warps (--warps 3)" --warps 3
row "hs, the preset with brightness constancy only (--gradient 0 --warps 3)" --gradient 0 --warps 3
row "hs, ... and quadratic smoothness (--robust 0 --alpha 14)" --gradient 0 --warps 3 --robust 0 --alpha 14
row "hs, ... and 80 Jacobi iterations (--omega 0 --iterations 80)" --gradient 0 --warps 3 --robust 0 --alpha 14 --omega 0 --iterations 80
row "hs, 4 levels x 2 warps x 5 SOR it, robust 0.01, alpha 30 (the bench's cold pair)" --levels 4 --warps 2 --iterations 5 --omega 1.9 --robust 0.01 --alpha 30 --gradient 0
row "hs, the same with quadratic smoothness, alpha 14 (the bench's second row)" --levels 4 --warps 2 --iterations 5 --omega 1.9 --robust 0 --alpha 14 --gradient 0
row "hs, single level, 30 Jacobi it (the old streaming default)" --levels 1 --warps 1 --iterations 30 --alpha 6 --median 0 --presmooth 1 --omega 0 --robust 0 --gradient 0
row "hor-hs (--alpha 5 --beta 12)" --method hor-hs --alpha 5 --beta 12
row "lk (--lk-radius 3 --lk-min-eig 0.5)" --method lk --lk-radius 3 --lk-min-eig 0.5
row "hor-lk (--alpha 3 --beta 8)" --method hor-lk --alpha 3 --beta 8
row "OpenCV Farneback" --method farneback
row "OpenCV DIS ULTRAFAST" --method dis-ultrafast
row "OpenCV DIS FAST" --method dis-fast
row "OpenCV DIS MEDIUM" --method dis-medium
