#!/bin/sh
# Regenerate the README figures in docs/ (needs build/smc and gnuplot).
set -e
cd "$(dirname "$0")/.."
smc=build/smc
out=out/figures
$smc run configs/paper.ini --out $out/constH >/dev/null
$smc run configs/paper.ini --set sma.H_model=stress --set sma.sigma_crit_MPa=0 --out $out/hcur0 >/dev/null
$smc run configs/paper.ini --set sma.H_model=stress --set sma.sigma_crit_MPa=300 --out $out/hcur300 >/dev/null
cp $out/constH/deflection.png docs/paper-deflection.png
cp $out/hcur300/shapes.png docs/paper-shapes-self-accommodated.png
gnuplot -e "o='$out'" - <<'GP'
set terminal pngcairo size 900,520 font ",11"
set output "docs/paper-martensite-variants.png"
set datafile separator ","
set key center left
set xlabel "time (s)"
set ylabel "mid-span deflection (mm)"
set grid
plot o."/constH/timeseries.csv" using 1:3 with lines lw 2 title "constant H (paper): detwinned on cooling", \
     o."/hcur0/timeseries.csv" using 1:3 with lines lw 2 dt 2 title "H_{cur}({/Symbol s}), {/Symbol s}_{crit} = 0", \
     o."/hcur300/timeseries.csv" using 1:3 with lines lw 2 title "H_{cur}({/Symbol s}), {/Symbol s}_{crit} = 300 MPa: self-accommodated"
GP
echo "figures written to docs/"
