#!/bin/sh
# Rerun the worked examples of docs/*.md and copy the plots they show into
# docs/img/ (needs build/smc, build/optimise and gnuplot; about a minute on
# the 2-core machine).  Each block is the page's command lines as printed there.
set -e
cd "$(dirname "$0")/.."
smc=build/smc
out=out/docs
rm -rf $out; mkdir -p $out docs/img

# docs/cycle-study.md: the Joule-heated strip with 10 s on, 60 s off, 8 cycles
$smc cycles configs/paper-experiment.ini --cycles 8 \
    --set protocol.heat_time_s=10 --set protocol.cool_time_s=60 \
    --set output.samples_per_cycle=60 --out $out/cycles-heat
$smc cycles configs/paper-self-accommodated.ini --cycles 3 \
    --set section.sma_cells=4 --set section.smp_thickness_cells=8 \
    --set output.samples_per_cycle=60 --out $out/cycles-iso
cp $out/cycles-heat/cycles.png docs/img/cycle-study-heat-cycles.png
cp $out/cycles-heat/deflection.png docs/img/cycle-study-heat-deflection.png

# docs/design-sweep.md: wire count x strip thickness at coarse sections
$smc sweep docs/examples/sweep-wires-thickness.ini --out $out/sweep --threads 2
cp $out/sweep/sweep.png docs/img/design-sweep-wires-thickness.png

# docs/diagnosis.md: a camera lag and offset, a training and a held-out run
coarse="--set section.sma_cells=4 --set section.smp_thickness_cells=8 --set output.samples_per_cycle=60"
camera="--set effects.measurement=on --set effects.measurement_lag_s=1 --set effects.measurement_offset_mm=0.8"
$smc synth configs/paper-self-accommodated.ini $coarse $camera --set protocol.cycles=2 \
    --noise-mm 0.2 --seed 1 --out $out/diag/run1.csv
$smc synth configs/paper-self-accommodated.ini $coarse $camera --set protocol.cycles=2 \
    --set protocol.heat_time_s=30 --set protocol.cool_time_s=30 --noise-mm 0.2 --seed 2 --out $out/diag/run2.csv
$smc diagnose configs/paper-self-accommodated.ini $out/diag/run1.csv --holdout $out/diag/run2.csv \
    $coarse --only measurement,nominal_refit,stress_free_temps,viscoelastic --threads 2 --out $out/diag/result
cp $out/diag/result/diagnosis.png docs/img/diagnosis-camera.png

# docs/embedding.md: the optimiser example and the landscape it searches
build/optimise configs/paper-self-accommodated.ini
$smc sweep docs/examples/sweep-optimiser-landscape.ini --out $out/landscape --threads 2
cp $out/landscape/sweep.png docs/img/embedding-landscape.png
echo "worked-example figures written to docs/img/"
