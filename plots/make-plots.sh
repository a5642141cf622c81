#!/bin/sh
# make plots: re-render the PNGs of a finished run directory (default out/paper)
# from its CSVs with the gnuplot scripts of this directory.
set -e
dir=${1:-out/paper}
here=$(dirname "$0")
[ -f "$dir/timeseries.csv" ] || { echo "make plots: $dir/timeseries.csv not found (run 'make run' first)" >&2; exit 2; }
for name in deflection shapes; do
    gnuplot -e "dir='$dir'; out='$dir/.$name.png.tmp'" "$here/$name.gp"
    mv "$dir/.$name.png.tmp" "$dir/$name.png"
done
echo "plots written to $dir"
