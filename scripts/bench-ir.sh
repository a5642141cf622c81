#!/bin/sh
# Gradient cost in instructions (make bench): callgrind counts what one plain
# run and one gradient execute (bench_gradient --count, by difference of
# stages), on every thread.  Unlike wall time it does not drift with the VM.
# Usage: scripts/bench-ir.sh BENCH_GRADIENT_BINARY
set -eu
bin=${1:?usage: scripts/bench-ir.sh build/bench_gradient}
if ! command -v valgrind >/dev/null; then
    echo "bench-ir: valgrind not installed (apt-get install valgrind); skipped" >&2
    exit 0
fi
count() { # SET THREADS STAGES -> instructions executed
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" --count "$1" "$2" "$3" 2>&1 |
        sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}
echo "gradient cost in instructions (callgrind; all threads), relative to one plain run:"
for set in optimiser design; do
    for th in 1 2; do
        i0=$(count $set $th 0) i1=$(count $set $th 1) i2=$(count $set $th 2)
        [ -n "$i0" ] && [ -n "$i1" ] && [ -n "$i2" ] || { echo "bench-ir: callgrind failed" >&2; exit 1; }
        awk -v s=$set -v t=$th -v a=$i0 -v b=$i1 -v c=$i2 'BEGIN {
            name = s == "design" ? "9 geometry and drive keys" : "the optimiser example (thickness, T_g)"
            printf "  %s, both metrics, %d thread%s: %.2fx (run %.0f M, gradient %.0f M instructions)\n",
                   name, t, (t > 1 ? "s" : ""), (c - b) / (b - a), (b - a) / 1e6, (c - b) / 1e6 }'
    done
done
