#!/bin/sh
# make compare-builds: is every output byte-identical between a reference
# commit and the working tree?  (issue 20: a refactor must leave behaviour
# unchanged.)
#
#   scripts/compare-builds.sh [REF]    (default: $COMPARE_REF, else 55f82dc,
#                                       the commit before the refactor)
#
# Builds REF in a git worktree (out/compare-ref, kept between runs and rebuilt
# only when REF changes; its sha in out/compare-ref/.compare-ref) with
# `make -C out/compare-ref -j2 all`, and the working tree with `make -s all`.
# Then, for each tree in turn, runs the commands below with that tree's own
# build/smc and its own configs/ (copied), in one staging folder whose path is
# the same for both trees, so that the paths the outputs record (--out,
# working_directory, base_config, ...) are equal by construction and need no
# mask.  Each tree's files, stdout, stderr and exit status are kept apart and
# then compared pairwise, byte for byte (cmp) after the masks below.
#
# Commands (cwd: the staging folder; DATA = ../shared/data of the repository,
# or $COMPARE_DATA; o/ = output folders):
#   run      smc run configs/paper.ini
#   run      smc run configs/paper-self-accommodated.ini
#   run      smc run configs/paper-experiment.ini            (Joule heating)
#   cycles   smc cycles configs/paper.ini --cycles 3
#   cycles   smc cycles configs/paper-experiment.ini --cycles 3
#   sweep    smc sweep configs/sweep-volume-ratio.ini --threads 2   (6 points)
#   best     smc best o/sweep/sweep.csv --best stroke_mm --top 3
#   calibrate smp --dma DATA/dma/... --config configs/paper.ini
#   calibrate sma --isobaric DATA/isobaric/{100,200}MPa --config <the smp result>
#   material sma configs/paper.ini --test actuation --stress-MPa 100
#   material smp configs/paper.ini --test shape-memory
#   params   smc params
#   synth    the two runs of docs/diagnosis.md's worked example (camera lag
#            and offset, noise 0.2 mm, seeds 1 and 2)
#   diagnose docs/diagnosis.md's worked example on those two runs
#            (--only measurement,nominal_refit,stress_free_temps,viscoelastic)
#   diagnose DATA/blind-dev/nominal.ini DATA/blind-dev/case_08.csv --only
#            measurement, on the shipped configs' 2 + 4 gauss cells (--set
#            section.*; nominal.ini's 20 + 24 midpoint layers take 3x longer):
#            a run of the independent simulator, about 18 s CPU
# About 35 s CPU per tree and 1.5-3 minutes in all on the 2-core machine
# (longer with other jobs running alongside).
# Plots are made (PNGs from gnuplot are byte-identical from run to run; each
# build finds its own tree's plots/ through /proc/self/exe) unless
# COMPARE_PLOTS=0, which points SMC_PLOTS_DIR at a folder that does not exist.
# Progress lines are off (SMC_PROGRESS_PERIOD_S=0, diagnose --progress-s 3600).
#
# Masks (sed, on copies; the only fields that differ between two runs of the
# same build, plus the version string; nothing else is touched):
#   "wall_time_s": N       summary.json, sweep.json, diagnosis.json  (timing)
#   "wall_s": N            diagnosis.json, per candidate             (timing)
#   wall_time_s = N        stdout of run, cycles, sweep              (timing)
#   Wall time N s          diagnose's report.md                      (timing)
#   (K runs, N s)          diagnose's per-candidate stderr lines: N only (timing)
#   [N s]                  end of diagnose's last stderr line        (timing)
#   "smc_version": "V", (smc V), # smc synth V   the version string, in case
#                          the refactor bumps it (not physics)
# stderr and sweep.journal are compared after the masks with their lines
# sorted: with --threads 2, diagnose prints a line per candidate and the sweep
# appends a journal line per point in the order they finish, which varies from
# run to run of the same build (seen: two journal lines swapped); the lines
# themselves must match.  (sweep.csv is in point order and compared as is.)
#
# Prints a line per file (same / DIFFERS with the first differing lines /
# MISSING), then "N files compared, M differ"; exit status 0 when all are the
# same, 1 when any differs or exists on one side only, else 2 when a build or
# the set-up fails or a command exits non-zero in REF (then this script no
# longer fits the CLI and the check is not valid).  Runs with LC_ALL=C.  Run
# from anywhere inside the repository.
set -eu
ref=${1:-${COMPARE_REF:-55f82dc}}
root=$(git rev-parse --show-toplevel)
cd "$root"
wt=$root/out/compare-ref
data=${COMPARE_DATA:-$root/../shared/data}
plots=${COMPARE_PLOTS:-1}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export SMC_PROGRESS_PERIOD_S=0 LC_ALL=C
if [ "$plots" = 0 ]; then
    export SMC_PLOTS_DIR="$tmp/no-plots"
else
    unset SMC_PLOTS_DIR
fi

for f in dma/mm4520_dma_q800_1Hz_3Cmin.csv isobaric/flexinol_isobaric_100MPa.csv \
    isobaric/flexinol_isobaric_200MPa.csv blind-dev/nominal.ini blind-dev/case_08.csv; do
    [ -f "$data/$f" ] || { echo "compare-builds: no $data/$f (set COMPARE_DATA)" >&2; exit 2; }
done
data=$(cd "$data" && pwd)

refsha=$(git rev-parse --verify "$ref^{commit}") || { echo "compare-builds: no commit $ref" >&2; exit 2; }
if [ ! -f "$wt/.compare-ref" ] || [ "$(cat "$wt/.compare-ref")" != "$refsha" ]; then
    git worktree remove --force "$wt" 2>/dev/null || rm -rf "$wt"
    git worktree prune
    git worktree add --detach "$wt" "$refsha" >/dev/null
    echo "compare-builds: building $ref in $wt ..." >&2
    make -C "$wt" -j2 all >"$tmp/build.log" 2>&1 || {
        tail -n 20 "$tmp/build.log" >&2
        exit 2
    }
    echo "$refsha" >"$wt/.compare-ref"
fi
make -s all || exit 2

stage=$tmp/stage
# c NAME ARGS...: run build/smc ARGS in the staging folder, keep stdout,
# stderr and the exit status as NAME.{stdout,stderr,rc}
c() {
    n=$1
    shift
    set +e
    (cd "$stage" && build/smc "$@" >"r/$n.stdout" 2>"r/$n.stderr")
    echo $? >"$stage/r/$n.rc"
    set -e
}

# side TREE LABEL: every command with TREE's build and configs, into $tmp/LABEL
side() {
    rm -rf "$stage"
    mkdir -p "$stage/o" "$stage/r"
    ln -s "$1/build" "$stage/build"
    cp -R "$1/configs" "$stage/configs"
    t0=$(date +%s)
    c run-paper run configs/paper.ini --out o/run-paper
    c run-self-accommodated run configs/paper-self-accommodated.ini --out o/run-self-accommodated
    c run-experiment run configs/paper-experiment.ini --out o/run-experiment
    c cycles-paper cycles configs/paper.ini --cycles 3 --out o/cycles-paper
    c cycles-experiment cycles configs/paper-experiment.ini --cycles 3 --out o/cycles-experiment
    c sweep sweep configs/sweep-volume-ratio.ini --threads 2 --out o/sweep
    c best best o/sweep/sweep.csv --best stroke_mm --top 3
    c calibrate-smp calibrate smp --dma "$data/dma/mm4520_dma_q800_1Hz_3Cmin.csv" \
        --config configs/paper.ini --out o/cal-smp
    c calibrate-sma calibrate sma --isobaric "$data/isobaric/flexinol_isobaric_100MPa.csv" \
        "$data/isobaric/flexinol_isobaric_200MPa.csv" --config o/cal-smp/calibration.ini --out o/cal-sma
    c material-sma material sma configs/paper.ini --test actuation --stress-MPa 100
    c material-smp material smp configs/paper.ini --test shape-memory
    c params params
    c synth-train synth configs/paper-self-accommodated.ini --set output.samples_per_cycle=60 \
        --set effects.measurement=on --set effects.measurement_lag_s=1 --set effects.measurement_offset_mm=0.8 \
        --set protocol.cycles=2 --noise-mm 0.2 --seed 1 --out o/synth/run1.csv
    c synth-holdout synth configs/paper-self-accommodated.ini --set output.samples_per_cycle=60 \
        --set effects.measurement=on --set effects.measurement_lag_s=1 --set effects.measurement_offset_mm=0.8 \
        --set protocol.cycles=2 --set protocol.heat_time_s=30 --set protocol.cool_time_s=30 \
        --noise-mm 0.2 --seed 2 --out o/synth/run2.csv
    c diagnose-synth diagnose configs/paper-self-accommodated.ini o/synth/run1.csv --holdout o/synth/run2.csv \
        --set output.samples_per_cycle=60 --only measurement,nominal_refit,stress_free_temps,viscoelastic \
        --threads 2 --progress-s 3600 --out o/diagnose-synth
    c diagnose-case08 diagnose "$data/blind-dev/nominal.ini" "$data/blind-dev/case_08.csv" \
        --set section.layer_rule=gauss --set section.sma_cells=2 --set section.smp_thickness_cells=4 \
        --only measurement --threads 2 --progress-s 3600 --out o/diagnose-case08
    echo "compare-builds: $2 ran in $(($(date +%s) - t0)) s" >&2
    rm -r "$stage/build" "$stage/configs" # inputs, not outputs
    mv "$stage" "$tmp/$2"
}

side "$wt" ref
side "$root" new

# mask FILE: the file with the masked fields replaced by X (see the top)
mask() {
    sed -E \
        -e 's/("wall_time_s": )[-+0-9.eE]+/\1X/g' \
        -e 's/("wall_s": )[-+0-9.eE]+/\1X/g' \
        -e 's/^wall_time_s = [-+0-9.eE]+$/wall_time_s = X/' \
        -e 's/(Wall time )[0-9.]+ s/\1X s/g' \
        -e 's/(\([0-9]+ runs, )[0-9.]+ s\)/\1X s)/g' \
        -e 's/\[[0-9.]+ s\]$/[X s]/' \
        -e 's/("smc_version": ")[^"]*"/\1X"/' \
        -e 's/\(smc [0-9][^) ]*\)/(smc X)/' \
        -e 's/^# smc synth [0-9][^ ]*$/# smc synth X/' \
        "$1"
}

(cd "$tmp/ref" && find . -type f) >"$tmp/files"
(cd "$tmp/new" && find . -type f) >>"$tmp/files"
sort -u "$tmp/files" -o "$tmp/files"
n=0
m=0
while IFS= read -r f; do
    f=${f#./}
    n=$((n + 1))
    a=$tmp/ref/$f
    b=$tmp/new/$f
    if [ ! -f "$a" ] || [ ! -f "$b" ]; then
        m=$((m + 1))
        printf '%-48s MISSING in %s\n' "$f" "$([ -f "$a" ] && echo the working tree || echo "$ref")"
        continue
    fi
    case $f in
    *.stderr | *.journal)
        mask "$a" | sort >"$tmp/a"
        mask "$b" | sort >"$tmp/b"
        ;;
    *.png)
        cp "$a" "$tmp/a"
        cp "$b" "$tmp/b"
        ;;
    *)
        mask "$a" >"$tmp/a"
        mask "$b" >"$tmp/b"
        ;;
    esac
    if cmp -s "$tmp/a" "$tmp/b"; then
        printf '%-48s same\n' "$f"
    else
        m=$((m + 1))
        printf '%-48s DIFFERS\n' "$f"
        case $f in
        *.png) ;;
        *) diff "$tmp/a" "$tmp/b" | head -n 4 | cut -c1-200 | sed 's/^/    /' ;;
        esac
    fi
done <"$tmp/files"
echo "$n files compared, $m differ ($ref = $(git rev-parse --short "$refsha") against the working tree)"
# Every command is meant to succeed: one that fails in REF too (the files
# above compare its error) means this script no longer fits the CLI.
bad=0
for r in "$tmp"/ref/r/*.rc; do
    if [ "$(cat "$r")" != 0 ]; then
        bad=1
        echo "compare-builds: $(basename "$r" .rc) exited $(cat "$r") in $ref: this check is not valid (see its .stderr)" >&2
    fi
done
[ "$m" = 0 ] || exit 1
[ "$bad" = 0 ] || exit 2
