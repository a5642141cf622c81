#!/bin/sh
# Gradient cost in instructions (make bench): callgrind counts what one plain
# run and one gradient execute (bench_gradient --count, by difference of
# stages), on every thread.  Unlike wall time it does not drift with the VM.
# Run from the repository root (bench_gradient reads configs/).
# Usage: scripts/bench-ir.sh BENCH_GRADIENT_BINARY
set -eu
bin=${1:?usage: scripts/bench-ir.sh build/bench_gradient}
if ! command -v valgrind >/dev/null; then
    echo "bench-ir: valgrind not installed (apt-get install valgrind); skipped" >&2
    exit 0
fi
log=$(mktemp)
trap 'rm -f "$log"' EXIT
# SET THREADS STAGES -> the instructions executed; empty when the run failed
count() {
    if valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" --count "$1" "$2" "$3" >"$log" 2>&1; then
        sed -n 's/.*Collected : \([0-9]*\).*/\1/p' "$log"
    else
        echo "bench-ir: '$bin --count $1 $2 $3' failed:" >&2
        grep -v "^==" "$log" | tail -n 3 >&2
    fi
}
echo "gradient cost in instructions (callgrind; all threads), relative to one plain run:"
for set in optimiser design; do
    i0=$(count "$set" 1 0)
    i1=$(count "$set" 1 1) # stages 0 and 1 do not use the threads
    for th in 1 2; do
        i2=$(count "$set" "$th" 2)
        if [ -z "$i0" ] || [ -z "$i1" ] || [ -z "$i2" ]; then
            exit 1
        fi
        awk -v s="$set" -v t="$th" -v a="$i0" -v b="$i1" -v c="$i2" 'BEGIN {
            if (b <= a || c <= b) { print "bench-ir: instruction counts do not grow with the stages" > "/dev/stderr"; exit 1 }
            name = s == "design" ? "9 geometry and drive keys" : "the optimiser example (thickness, T_g)"
            printf "  %s, both metrics, %d thread%s: %.2fx (run %.0f M, gradient %.0f M instructions)\n",
                   name, t, (t > 1 ? "s" : ""), (c - b) / (b - a), (b - a) / 1e6, (c - b) / 1e6 }'
    done
done
