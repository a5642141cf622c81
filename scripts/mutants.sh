#!/bin/sh
# make mutants: apply each scripts/mutants/*.patch, one at a time, to a
# temporary copy of the tree (tracked files as they are in the work tree, and
# the build directory, so only the mutated files rebuild), build the test
# program the patch names and run the tests it names.  A mutant is killed when
# that run fails; one that passes survived, and the target fails.  The tree
# itself is never modified.
#
# Arguments: the patches to try (default: all).  Each patch starts with the
# lines (before the diff):
#   must-fail: build/test_NAME
#   filter: SUITE/TEST-GLOB
#   why: the physics the mutant breaks
set -u
cd "$(dirname "$0")/.."
root=$(pwd)
build=${BUILD:-build}
survivors=0
killed=0
patches=${*:-scripts/mutants/*.patch}
for p in $patches; do
    [ -f "$p" ] || continue
    bin=$(sed -n 's/^must-fail: *//p' "$p" | head -1)
    filter=$(sed -n 's/^filter: *//p' "$p" | head -1)
    why=$(sed -n 's/^why: *//p' "$p" | head -1)
    if [ -z "$bin" ] || [ -z "$filter" ]; then
        echo "mutants: $p names no 'must-fail:' program or 'filter:'" >&2
        exit 2
    fi
    tmp=$(mktemp -d /tmp/smc-mutant-XXXXXX)
    git ls-files -z | (cd "$root" && xargs -0 cp --parents -t "$tmp")
    [ -d "$build" ] && cp -a "$build" "$tmp/$build"
    if ! (cd "$tmp" && git apply --unsafe-paths -p1 "$root/$p" 2>"$tmp/apply.log"); then
        echo "mutants: $p does not apply:" >&2
        cat "$tmp/apply.log" >&2
        rm -rf "$tmp"
        exit 2
    fi
    if ! (cd "$tmp" && make -s BUILD="$build" "$bin" "$build/smc" >"$tmp/build.log" 2>&1); then
        echo "mutants: $p does not build:" >&2
        tail -20 "$tmp/build.log" >&2
        rm -rf "$tmp"
        exit 2
    fi
    if (cd "$tmp" && SMC_BIN="$build/smc" "./$bin" --filter "$filter" --jobs 2 >"$tmp/test.log" 2>&1); then
        echo "SURVIVED $(basename "$p"): $bin --filter '$filter' passes ($why)"
        survivors=$((survivors + 1))
    else
        echo "killed   $(basename "$p"): $bin --filter '$filter' fails ($why)"
        killed=$((killed + 1))
    fi
    rm -rf "$tmp"
done
echo "mutants: $killed killed, $survivors survived"
[ "$survivors" -eq 0 ]
