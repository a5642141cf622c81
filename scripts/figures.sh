#!/bin/sh
# Regenerate the README and docs/ figures in docs/img/ (needs build/smc and gnuplot).
set -e
cd "$(dirname "$0")/.."
smc=build/smc
out=out/figures
$smc run configs/paper.ini --out $out/constH >/dev/null
$smc run configs/paper.ini --set sma.H_model=stress --set sma.sigma_crit_MPa=0 --out $out/hcur0 >/dev/null
$smc run configs/paper.ini --set sma.H_model=stress --set sma.sigma_crit_MPa=300 --out $out/hcur300 >/dev/null
cp $out/constH/deflection.png docs/img/paper-deflection.png
cp $out/hcur300/shapes.png docs/img/paper-shapes-self-accommodated.png
gnuplot -e "o='$out'" - <<'GP'
set terminal pngcairo size 900,520 font ",11"
set output "docs/img/paper-martensite-variants.png"
set datafile separator ","
set key center left
set xlabel "time (s)"
set ylabel "mid-span deflection (mm)"
set grid
plot o."/constH/timeseries.csv" using 1:3 with lines lw 2 title "constant H (paper): detwinned on cooling", \
     o."/hcur0/timeseries.csv" using 1:3 with lines lw 2 dt 2 title "H_{cur}({/Symbol s}), {/Symbol s}_{crit} = 0", \
     o."/hcur300/timeseries.csv" using 1:3 with lines lw 2 title "H_{cur}({/Symbol s}), {/Symbol s}_{crit} = 300 MPa: self-accommodated"
GP
echo "figures written to docs/img/"
# Figure 11 and 12 analogues
$smc cycles configs/paper.ini --cycles 5 --out $out/cycles-constH >/dev/null
$smc cycles configs/paper-self-accommodated.ini --cycles 5 --out $out/cycles-sa >/dev/null
cp $out/cycles-sa/cycles.png docs/img/cycles-self-accommodated.png
$smc sweep configs/sweep-volume-ratio.ini --out $out/sweep-vr >/dev/null
$smc sweep configs/sweep-volume-ratio-self-accommodated.ini --out $out/sweep-vr-sa >/dev/null
gnuplot -e "o='$out'" - <<'GP'
set terminal pngcairo size 900,520 font ",11"
set output "docs/img/sweep-volume-ratio.png"
set datafile separator ","
set datafile columnheaders
set key bottom right
set xlabel "SMA volume ratio"
set ylabel "deflection after one cycle (mm)"
set grid
set yrange [0:22]
plot o."/sweep-vr/sweep.csv" using (column("sma_volume_ratio")):(column("max_deflection_mm")) with linespoints lw 2 pt 7 title "max (both martensite models)", \
     o."/sweep-vr/sweep.csv" using (column("sma_volume_ratio")):(column("settled_deflection_mm")) with linespoints lw 2 pt 5 title "settled, constant H (paper)", \
     o."/sweep-vr-sa/sweep.csv" using (column("sma_volume_ratio")):(column("settled_deflection_mm")) with linespoints lw 2 pt 9 title "settled, self-accommodated"
GP
echo "cycle and sweep figures written to docs/img/"
# heat transfer: the paper's 2.2 A experiment
$smc run configs/paper-experiment.ini --out $out/experiment >/dev/null
cp $out/experiment/thermal_map.png docs/img/paper-experiment-thermal-map.png
cp $out/experiment/deflection.png docs/img/paper-experiment-deflection.png
