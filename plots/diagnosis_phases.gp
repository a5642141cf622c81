# RMS of model - data by cycle phase, nominal and corrected (reads dir/phases.csv).
set terminal pngcairo noenhanced size 1000,520 font ",11"
set output out
set datafile separator ","
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set key top right
set ylabel "RMS of model - data (mm)"
set xtics rotate by -25
set grid ytics
set yrange [0:*]
plot dir."/phases.csv" using 4:xtic(2) title "nominal", "" using 5 title "corrected (winner)"
