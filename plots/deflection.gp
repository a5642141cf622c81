# Mid-span deflection and wire temperature vs time (reads dir/timeseries.csv,
# writes out); the key below the plot.
set terminal pngcairo noenhanced size 900,520 font ",11"
set output out
set datafile separator ","
set bmargin 6
set key at screen 0.5, 0.02 center bottom horizontal
set xlabel "time (s)"
set ylabel "mid-span deflection (mm)"
set y2label "wire temperature (°C)"
set ytics nomirror
set y2tics
set grid
plot dir."/timeseries.csv" using 1:3 with lines lw 2 title "deflection_mm", \
     "" using 1:8 axes x1y2 with lines dt 2 lc rgb "gray40" title "wire_temperature_C"
