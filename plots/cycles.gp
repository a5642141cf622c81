# Per-cycle max and settled deflection and stroke (reads dir/cycles.csv, writes
# out): Fig. 11 analogue.  Whole cycle numbers, at most about 12 labelled; the
# key below the plot.
set terminal pngcairo noenhanced size 900,560 font ",11"
set output out
set datafile separator ","
f = dir."/cycles.csv"
stats f using 1 nooutput
n = int(STATS_max)
# tick step: 1, 2 or 5 times a power of ten, so that at most 12 cycles are labelled
raw = n <= 12 ? 1 : ceil(n / 12.0)
mag = 10 ** int(floor(log10(raw)))
step = mag * (raw <= mag ? 1 : raw <= 2 * mag ? 2 : raw <= 5 * mag ? 5 : 10)
set xtics step format "%.0f"
if (step > 1) { set mxtics step <= 10 ? step : 5 }
set xrange [0.5 : n + 0.5]
pint = n <= 40 ? 1 : ceil(n / 40.0) # a marker on every pint-th cycle
set bmargin 6
set key at screen 0.5, 0.02 center bottom horizontal width 2
set xlabel "cycle"
set ylabel "mm (max: while heating; settled: after cooling)"
set grid
plot f using 1:2 with linespoints lw 2 pt 7 pi pint title "max_deflection_mm", \
     "" using 1:3 with linespoints lw 2 pt 5 pi pint title "settled_deflection_mm", \
     "" using 1:4 with linespoints lw 1 dt 2 pt 6 pi pint title "stroke_mm"
