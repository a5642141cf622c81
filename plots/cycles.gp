# Per-cycle max and settled deflection (reads dir/cycles.csv, writes out): Fig. 11 analogue.
set terminal pngcairo size 900,520 font ",11"
set output out
set datafile separator ","
set key center right
set xlabel "cycle"
set ylabel "deflection (mm)"
set xtics 1
set grid
set yrange [0:*]
plot dir."/cycles.csv" using 1:2 with linespoints lw 2 pt 7 title "max deflection (heating)", \
     "" using 1:3 with linespoints lw 2 pt 5 title "settled deflection (after cooling)", \
     "" using 1:4 with linespoints lw 1 dt 2 pt 6 title "stroke"
