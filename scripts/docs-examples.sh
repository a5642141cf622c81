#!/bin/sh
# Run the command lines of the workflow guides as their ```sh blocks print
# them, and copy the plots the guides show into docs/img/.
#
#   scripts/docs-examples.sh          run them in out/docs-examples/smc (made
#                                     afresh and kept: configs/, docs/,
#                                     examples/, build/ and plots/ of the tree
#                                     linked in, ../shared beside it), then copy
#                                     the figures listed below into docs/img/
#   scripts/docs-examples.sh --check  the same in a temporary folder, removed
#                                     after; nothing is copied, each figure
#                                     must have been written
#
# Exit status 1 if a line failed (each is named as FILE:LINE with its exit
# status and the end of its stderr) or a figure is missing; 2 on bad usage.
# The last line of the output counts the lines run, skipped and failed.
#
# The guides are docs/paper-actuator.md, cycle-study.md, design-sweep.md,
# calibration.md, diagnosis.md and embedding.md, run in that order (a line
# may read what an earlier one wrote).  A command is a line of a ```sh block
# with its \ continuations, # comments dropped.  Run: build/smc ... and
# smc ... (the program: $SMC_BIN if set, else build/smc), python3 ... (if
# python3 is installed), build/optimise ... (not with --check: it takes 7 s
# and api/the_optimiser_example_improves_the_stroke runs it).  Skipped, and
# listed: make ... (builds: run `make all examples` first), mpirun ... (MPI:
# tests/test_mpi.c), a usage synopsis (a line with [...]), any other program,
# and lines that read ../shared/ when the tree has no ../shared.
#
# The guides' commands run as printed, with the settings the guides give:
# where the shipped sections are slow, the guide's command is coarse and the
# guide says so; nothing is added to them.  tests/test_docs.c
# (docs/guide_commands_run) runs --check: 21 lines, about 35 s CPU and 40 s
# wall on the 2-core machine (the default mode also runs build/optimise:
# about 45 s).  Needs build/smc and gnuplot.
set -e
repo=$(cd "$(dirname "$0")/.." && pwd)
check=0
case ${1:-} in
--check) check=1 ;;
"") ;;
*) echo "usage: scripts/docs-examples.sh [--check]" >&2; exit 2 ;;
esac
pages="paper-actuator cycle-study design-sweep calibration diagnosis embedding"
smc=${SMC_BIN:-build/smc}
case $smc in /*) ;; *) smc=$repo/$smc ;; esac
[ -x "$smc" ] || { echo "docs-examples: $smc not found (make all)" >&2; exit 1; }

# The figures the guides show: where a guide's command writes it, its name in docs/img/.
figures="out/docs/cycles-heat/cycles.png cycle-study-heat-cycles.png
out/docs/cycles-heat/deflection.png cycle-study-heat-deflection.png
out/docs/cycles-50/shapes.png cycle-study-50-shapes.png
out/docs/cycles-50/cycles.png cycle-study-50-cycles.png
out/docs/cycles-50/thermal_map.png cycle-study-50-thermal-map.png
out/docs/sweep-tg/sweep.png design-sweep-tg.png
out/docs/sweep/sweep.png design-sweep-wires-thickness.png
out/docs/sweep-3axes/sweep.png design-sweep-three-axes.png
out/docs/diag/result/diagnosis.png diagnosis-camera.png
out/docs/landscape/sweep.png embedding-landscape.png"

if [ $check = 1 ]; then
    base=$(mktemp -d "${TMPDIR:-/tmp}/smc-docs-XXXXXX")
    trap 'rm -rf "$base"' EXIT
else
    base=$repo/out/docs-examples
    rm -rf "$base"
fi
root=$base/smc
mkdir -p "$root"
for d in configs docs examples build plots; do ln -s "$repo/$d" "$root/$d"; done
[ -d "$repo/../shared" ] && ln -s "$(cd "$repo/.." && pwd)/shared" "$base/shared"

# FILE:LINE<tab>command, one a line, the guides in order
list=$base/commands.txt
for p in $pages; do
    awk -v file="docs/$p.md" '
        /^ *```/ { insh = !insh && $0 ~ /^ *```sh *$/; next }
        !insh { next }
        {
            line = $0
            sub(/^ *#.*$/, "", line)          # a comment line
            sub(/[ \t]+#.*$/, "", line)       # a comment after the command
            sub(/[ \t]+$/, "", line)
            more = line ~ /\\$/
            if (more) sub(/[ \t]*\\$/, "", line)
            sub(/^[ \t]+/, "", line)
            if (cmd == "" && line != "") start = FNR
            if (line != "") cmd = cmd == "" ? line : cmd " " line
            if (!more && cmd != "") { print file ":" start "\t" cmd; cmd = "" }
        }' "$repo/docs/$p.md"
done >"$list"

tab=$(printf '\t')
run=0 skipped=0 failed=0 n=0
while IFS=$tab read -r where cmd; do
    n=$((n + 1))
    first=${cmd%% *}
    rest=${cmd#"$first"}
    why=
    case $first in
    build/smc | smc) line="\"$smc\"$rest" ;;
    python3) line=$cmd; command -v python3 >/dev/null 2>&1 || why="python3 is not installed" ;;
    build/optimise) line=$cmd; [ $check = 0 ] || why="--check: api/the_optimiser_example_improves_the_stroke runs it" ;;
    make) why="a build step" ;;
    mpirun) why="needs MPI" ;;
    *) why="not a command of this tree" ;;
    esac
    case $cmd in *\[*\]*) why="a usage synopsis" ;; esac
    case $cmd in *../shared/*) [ -d "$base/shared" ] || why="no ../shared beside the tree" ;; esac
    if [ -n "$why" ]; then
        echo "docs-examples: $where: skipped ($why): $cmd"
        skipped=$((skipped + 1))
        continue
    fi
    t0=$(date +%s.%N)
    st=0
    (cd "$root" && sh -c "$line") </dev/null >"$base/$n.out" 2>"$base/$n.err" || st=$?
    t=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
    run=$((run + 1))
    if [ $st = 0 ]; then
        echo "docs-examples: $where: ok (${t} s): $cmd"
    else
        failed=$((failed + 1))
        echo "docs-examples: $where: FAILED (exit $st, ${t} s): $cmd"
        tail -n 5 "$base/$n.err" | sed 's/^/    /'
    fi
done <"$list"

missing=0
while read -r from to; do
    if [ ! -s "$root/$from" ]; then
        echo "docs-examples: $from (docs/img/$to) was not written"
        missing=$((missing + 1))
    elif [ $check = 0 ]; then
        cp "$root/$from" "$repo/docs/img/$to"
    fi
done <<EOF
$figures
EOF
[ $check = 1 ] || [ $missing != 0 ] || echo "docs-examples: figures copied to docs/img/; outputs in $root"
echo "docs-examples: $run lines run, $skipped skipped, $failed failed; $missing figures missing"
[ $failed = 0 ] && [ $missing = 0 ]
