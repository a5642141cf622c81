# Cross-section temperature maps at the shape times (reads dir/thermal_map.csv, writes out).
set terminal pngcairo size 1000,700 font ",10"
set output out
set datafile separator ","
f = dir."/thermal_map.csv"
stats f using 1 nooutput
n = STATS_blocks
array T[n]
do for [k=1:n] { stats f index (k-1) using 1 nooutput; T[k] = STATS_min }
set palette defined (0 "navy", 1 "blue", 2 "cyan", 3 "yellow", 4 "red", 5 "dark-red")
set cblabel "temperature (°C)"
set xlabel "y across the width (mm)"
set ylabel "z (mm)"
rows = (n + 1) / 2
set multiplot layout rows, 2
do for [k=1:n] {
    set title sprintf("t = %.1f s", T[k])
    plot f index (k-1) using 2:3:4 with points pt 5 ps 2.2 lc palette notitle
}
unset multiplot
