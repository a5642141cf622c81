# Beam shapes y(x) at the sampled times (reads dir/shapes.csv, writes out).
set terminal pngcairo size 900,520 font ",11"
set output out
set datafile separator ","
set key outside right
set xlabel "x (mm)"
set ylabel "y (mm)"
set size ratio -1
set grid
f = dir."/shapes.csv"
stats f using 1 nooutput
n = STATS_blocks
array T[n]
do for [k=1:n] { stats f index (k-1) using 1 nooutput; T[k] = STATS_min }
plot for [k=1:n] f index (k-1) using 3:4 with lines lw 2 title sprintf("t = %.1f s", T[k])
