# Strain vs temperature of each isobaric cycle: data (points) and the fitted
# SMA law (lines); reads dir/calibration.csv of smc calibrate sma (one data
# set per block), nsets = number of blocks, stresses = their stresses in MPa
# ("100 200"); writes out.
set terminal pngcairo noenhanced size 900,560 font ",11"
set output out
set datafile separator ","
set key top right
set xlabel "temperature (°C)"
set ylabel "strain (from the hot austenite state)"
set grid
if (!exists("nsets")) nsets = 1
if (!exists("stresses")) stresses = ""
label(i) = strlen(word(stresses, i)) ? word(stresses, i)." MPa" : sprintf("set %d", i)
f = dir."/calibration.csv"
plot for [i=0:nsets-1] f index i using 3:4 with points pt 7 ps 0.35 lc i+1 title "data, ".label(i+1), \
     for [i=0:nsets-1] f index i using 3:5 with lines lw 2 lc i+1 title "fit, ".label(i+1)
