#!/bin/sh
# The library's layers, lowest first: src/util (common, io, params, config,
# pool) < src/engine (laws, section, beam, thermal, protocol, effects, model,
# solver, kernels) < src/studies (metrics, instrument, measured, fit,
# calibrate, diagnose, sweep, report, warn) < src/api (the embedding API).
# A file may include headers of its own layer or below, never above; public
# headers (include/smc/) belong to the layer that implements them and may not
# include a private header (src/*/), which is not installed.  src/cli,
# src/mpi, tests, bench and examples sit on top and may include anything.
#
#   scripts/check-layers.sh        (exit 1 and one line per upward include)
set -eu
rank() {
    case $1 in
    util) echo 0 ;; engine) echo 1 ;; studies) echo 2 ;; api) echo 3 ;;
    *) echo 9 ;;
    esac
}
# layer of a public header, by the layer of its implementation
public_layer() {
    case $1 in
    common | version | params | config | io) echo util ;;
    sma | smp | protocol | trajectory) echo engine ;;
    metrics | measured | instrument | fit | calibrate | diagnose | sweep | simulate) echo studies ;;
    api) echo api ;;
    *) echo unknown ;;
    esac
}
bad=0
check() { # FILE LAYER PUBLIC(0/1)
    own=$(rank "$2")
    for inc in $(sed -n 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*"\([^"]*\)".*/\1/p' "$1"); do
        case $inc in
        smc/*.h)
            name=${inc#smc/}; name=${name%.h}
            layer=$(public_layer "$name")
            if [ "$layer" = unknown ]; then
                echo "$1: includes $inc, a public header scripts/check-layers.sh does not place in a layer"; bad=1; continue
            fi ;;
        util/* | engine/* | studies/* | api/*)
            layer=${inc%%/*}
            if [ "$3" = 1 ]; then
                echo "$1: public header includes private $inc (not installed)"; bad=1; continue
            fi ;;
        *) continue ;;
        esac
        if [ "$(rank "$layer")" -gt "$own" ]; then
            echo "$1: layer $2 includes $inc of layer $layer (above it)"; bad=1
        fi
    done
}
for l in util engine studies api; do
    for f in src/$l/*.c src/$l/*.h; do
        [ -f "$f" ] && check "$f" "$l" 0
    done
done
for f in include/smc/*.h; do
    name=$(basename "$f" .h)
    layer=$(public_layer "$name")
    if [ "$layer" = unknown ]; then
        echo "$f: not placed in a layer (add it to public_layer in scripts/check-layers.sh)"; bad=1; continue
    fi
    check "$f" "$layer" 1
done
for f in src/*.c src/*.h; do
    [ -f "$f" ] && { echo "$f: library sources live in src/util, src/engine, src/studies or src/api"; bad=1; }
done
[ "$bad" = 0 ] && echo "check-layers: every include points down the layers (util < engine < studies < api)"
exit "$bad"
