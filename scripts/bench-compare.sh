#!/bin/sh
# make bench: the working tree against a pinned reference commit, in one run.
#
#   scripts/bench-compare.sh [REF]     (default: $BENCH_REF, else 8cdafdf,
#                                       the tree before issue 21)
#
# Builds REF in a git worktree (out/bench-ref, kept between runs and rebuilt
# only when REF changes), then for each build runs, with that tree's own
# configs: the paper cycle, the 5-cycle study, the Joule-heated experiment
# (smc run; the solver's wall_time_s from summary.json, median of 5, and its
# IDA steps per cycle), a 1000-point one-cycle Latin-hypercube sweep on 1 and
# 2 threads (smc sweep; its wall_time_s) and the diagnosis benchmark
# (bench_diagnose; its wall time).  With valgrind installed, callgrind counts
# the instructions of one `smc run` of each single-run case (the whole
# process: config, solve, outputs; gnuplot is not traced).  Ratios are
# new / reference.  Run from the repository root after `make all`.
set -eu
ref=${1:-${BENCH_REF:-8cdafdf}}
root=$(pwd)
wt=$root/out/bench-ref
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export SMC_PLOTS_DIR="$tmp/no-plots" # no plots: the solver is what is timed

refsha=$(git rev-parse --verify "$ref^{commit}")
if [ ! -f "$wt/.bench-ref" ] || [ "$(cat "$wt/.bench-ref")" != "$refsha" ]; then
    git worktree remove --force "$wt" 2>/dev/null || rm -rf "$wt"
    git worktree add --detach "$wt" "$refsha" >/dev/null
    echo "bench-compare: building $ref in $wt ..." >&2
    make -C "$wt" -j2 all build/bench_diagnose >"$tmp/build.log" 2>&1 || {
        tail -n 20 "$tmp/build.log" >&2
        exit 1
    }
    echo "$refsha" >"$wt/.bench-ref"
fi
make -s build/bench_diagnose >/dev/null

# TREE NAME ARGS...: "median_wall_ms steps_per_cycle" of smc run
run_case() {
    tree=$1
    shift
    for i in 1 2 3 4 5; do
        (cd "$tree" && build/smc run "$@" --out "$tmp/run" >/dev/null 2>&1)
        python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); print(d["wall_time_s"] * 1e3, d["solver"]["steps"] / d["cycles"])' \
            "$tmp/run/summary.json"
    done | sort -n | sed -n 3p
}

# TREE ARGS...: instructions of one smc run (empty without valgrind)
run_ir() {
    tree=$1
    shift
    command -v valgrind >/dev/null || return 0
    (cd "$tree" && valgrind --tool=callgrind --callgrind-out-file=/dev/null build/smc run "$@" --out "$tmp/ir" 2>&1 |
        sed -n 's/.*Collected : \([0-9]*\).*/\1/p')
}

# TREE THREADS: wall seconds of the 1000-point sweep
sweep_case() {
    printf '[sweep]\nbase = %s/configs/paper.ini\nmode = lhs\nsamples = 1000\nseed = 3\nsmp.Tg_C = 38:46\ngeometry.thickness_mm = 1.2:2.4\n' \
        "$1" >"$tmp/s.ini"
    rm -rf "$tmp/sweep"
    (cd "$1" && build/smc sweep "$tmp/s.ini" --threads "$2" --out "$tmp/sweep" 2>/dev/null | sed -n 's/^wall_time_s = //p')
}

diag_case() {
    (cd "$1" && build/bench_diagnose | sed -n 's/.*: \([0-9.]*\) s wall.*/\1/p')
}

ratio() { awk -v a="$1" -v b="$2" 'BEGIN { if (a > 0 && b != "") printf "%.2f", b / a; else printf "-" }'; }

printf 'bench-compare: reference %s (%s) vs the working tree, 2-core machine\n' "$ref" "$(git log -1 --format=%cd --date=short "$refsha")"
printf '%-28s %10s %10s %6s %9s %9s %10s %10s %6s\n' case ref_ms new_ms ratio ref_steps new_steps ref_M_Ir new_M_Ir ratio
for c in "paper cycle|configs/paper.ini" "5-cycle study|configs/paper.ini --set protocol.cycles=5" \
    "experiment cycle|configs/paper-experiment.ini"; do
    name=${c%%|*}
    args=${c#*|}
    # shellcheck disable=SC2086 # args are words
    set -- $(run_case "$wt" $args) $(run_case "$root" $args)
    ir0=$(run_ir "$wt" $args)
    ir1=$(run_ir "$root" $args)
    printf '%-28s %10.1f %10.1f %6s %9.0f %9.0f %10s %10s %6s\n' "$name" "$1" "$3" "$(ratio "$1" "$3")" "$2" "$4" \
        "$(awk -v i="$ir0" 'BEGIN { if (i != "") printf "%.0f", i / 1e6; else printf "-" }')" \
        "$(awk -v i="$ir1" 'BEGIN { if (i != "") printf "%.0f", i / 1e6; else printf "-" }')" "$(ratio "$ir0" "$ir1")"
done
for th in 1 2; do
    a=$(sweep_case "$wt" "$th")
    b=$(sweep_case "$root" "$th")
    printf '%-28s %10.0f %10.0f %6s\n' "1000-point sweep, $th thread$([ "$th" = 2 ] && echo s)" \
        "$(awk -v x="$a" 'BEGIN { print x * 1e3 }')" "$(awk -v x="$b" 'BEGIN { print x * 1e3 }')" "$(ratio "$a" "$b")"
done
a=$(diag_case "$wt")
b=$(diag_case "$root")
printf '%-28s %10.0f %10.0f %6s\n' "diagnosis (bench_diagnose)" "$(awk -v x="$a" 'BEGIN { print x * 1e3 }')" \
    "$(awk -v x="$b" 'BEGIN { print x * 1e3 }')" "$(ratio "$a" "$b")"
