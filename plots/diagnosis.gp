# Data vs nominal vs corrected model per run (reads dir/series.csv, one gnuplot index per run).
set terminal pngcairo noenhanced size 1000,560 font ",11"
set output out
set datafile separator ","
set key top right
set xlabel "time (s)"
set ylabel "deflection (mm)"
set grid
stats dir."/series.csv" using 3 nooutput
runs = STATS_blocks
# ntrain (smc diagnose passes it): the runs after the first ntrain are held out
if (!exists("ntrain")) ntrain = runs
label(i) = i < ntrain ? sprintf("training run %d", i+1) : sprintf("held-out run %d", i+1-ntrain)
plot for [i=0:runs-1] dir."/series.csv" index i using 3:4 every 3 with points pt 7 ps 0.3 lc i+1 title "data, ".label(i), \
     for [i=0:runs-1] "" index i using 3:5 with lines lw 2 dt 2 lc i+1 title "nominal, ".label(i), \
     for [i=0:runs-1] "" index i using 3:6 with lines lw 2 lc i+1 title "corrected, ".label(i)
