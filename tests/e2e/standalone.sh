#!/usr/bin/env bash
# standalone.sh - the repository tests itself with nothing beside it: a user
# clones it alone, with no ../shared (or any other folder) next to it.
#  1. No line of the build, the tests, the tools or the fuzz scripts reads
#     ../shared (comments aside).
#  2. A git clone of HEAD into an empty folder (so only committed files, and
#     nothing beside the clone) has every data file the tests read: the unit
#     tests that read real data (those that include tests/test_data.h) run
#     there with RW_DATA unset, and so do the Duck pictures and one
#     Middlebury row of tools/middlebury.sh. The programs are this build's;
#     what is checked is that the data they read is in the clone.
set -u
B=${1:-build}
B=$(cd "$B" && pwd)
. "$(dirname "$0")/lib.sh"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
unset RW_DATA RW_SHARED

refs=$(grep -rnE '\.\./shared' Makefile .ci tests tools fuzz 2>/dev/null |
       grep -vE '^(tests/data/|tests/e2e/standalone.sh:)' | grep -vE '^[^:]+:[0-9]+:[[:space:]]*(#|\*|/\*|//)' || true)
check "no build, test, tool or fuzz line reads ../shared" [ -z "$refs" ]
[ -n "$refs" ] && echo "$refs" | head -5 | sed 's/^/    /'

if ! git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
    echo "  skipped: not a git work tree, so there is no HEAD to clone (the checks above still ran)"
    finish
    exit $?
fi
mkdir -p "$T/empty"
git clone -q "$(git rev-parse --show-toplevel)" "$T/empty/ripwatch" 2>"$T/clone.err"
check "git clone of HEAD into an empty folder" [ -d "$T/empty/ripwatch/tests" ]
C=$T/empty/ripwatch
check "the clone has no ../shared beside it" [ ! -e "$T/empty/shared" ]
untracked=$(git ls-files --others --exclude-standard -- tests/data)
check "every file under tests/data is committed" [ -z "$untracked" ]
[ -n "$untracked" ] && echo "$untracked" | head -5 | sed 's/^/    untracked: /'

for src in tests/test_*.c; do
    grep -q '#include "test_data.h"' "$src" || continue
    n=$(basename "$src" .c)
    (cd "$C" && "$B/tests/$n") >"$T/$n.log" 2>&1
    rc=$?
    check "$n passes from the clone alone" [ $rc -eq 0 ]
    [ $rc -eq 0 ] || grep -E 'FAIL|ERROR|error' "$T/$n.log" | head -5 | sed 's/^/    /'
done
(cd "$C" && B="$B" bash tests/e2e/pictures.sh "$B") >"$T/pictures.log" 2>&1
check "tests/e2e/pictures.sh passes from the clone alone" [ $? -eq 0 ]
(cd "$C" && for s in RubberWhale Venus Dimetrodon; do
    "$B/ripwatch-flow" tests/data/middlebury/$s/frame10.png tests/data/middlebury/$s/frame11.png \
        --truth tests/data/middlebury/$s/flow10.flo || exit 1; done) >"$T/mb.log" 2>&1
check "the Middlebury pairs of tools/middlebury.sh are in the clone" [ $? -eq 0 ]
finish
