# Storage modulus vs temperature: DMA data and the fitted SMP law for both
# mixtures (reads dir/calibration.csv of smc calibrate smp, writes out).
set terminal pngcairo noenhanced size 900,560 font ",11"
set output out
set datafile separator ","
set key top right
set logscale y
set format y "%g"
set xlabel "temperature (°C)"
set ylabel "storage modulus E' (MPa)"
set grid
plot dir."/calibration.csv" using 1:2 with points pt 7 ps 0.4 lc rgb "gray30" title "DMA data", \
     "" using 1:3 with lines lw 2 lc rgb "#1f77b4" title "fit, Reuss (compliance) mixture", \
     "" using 1:4 with lines lw 2 dt 2 lc rgb "#d62728" title "fit, Voigt (stiffness) mixture"
