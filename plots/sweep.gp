# Max and settled deflection vs one swept input (reads dir/sweep.csv, column xcol;
# writes out): with sma.wire_count swept, against the SMA volume ratio (Fig. 12 analogue).
set terminal pngcairo size 900,520 font ",11"
set output out
set datafile separator ","
set datafile columnheaders
set key top left
set xlabel xcol
set ylabel "deflection (mm)"
set grid
set yrange [0:*]
plot dir."/sweep.csv" using (column(xcol)):(column("max_deflection_mm")) with linespoints lw 2 pt 7 title "max deflection", \
     "" using (column(xcol)):(column("settled_deflection_mm")) with linespoints lw 2 pt 5 title "settled deflection"
