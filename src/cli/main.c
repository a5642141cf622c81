/* smc: the command table, top-level help and dispatch. */
#include <stdio.h>
#include <string.h>

#include <gsl/gsl_errno.h>

#include "commands.h"
#include "smc/config.h"
#include "util/config_impl.h"

typedef struct command {
    const char *name;
    int (*fn)(int argc, char **argv);
    const char *summary;
    const char *help; /* printed by "smc help NAME" and "smc NAME --help" */
} command;

static const command commands[] = {
    {"run", smc_cmd_run, "simulate the actuator over the protocol of a config",
     "usage: smc run CONFIG [--set section.key=value ...] [--out DIR] [--verbose] [--strict]\n"
     "\n"
     "Simulate the composite strip of CONFIG over its protocol (geometrically exact\n"
     "beam, layered SMA/SMP section, SUNDIALS IDA) and write into DIR (default\n"
     "out/run), each file atomically and only if the whole run succeeded:\n"
     "  timeseries.csv   time_s,temperature_C,deflection_mm,curvature_mid_per_mm,\n"
     "                   sma_xi_mean,smp_zeta_g_mean\n"
     "  shapes.csv       time_s,s_mm,x_mm,y_mm (one block per output.shape_times_s)\n"
     "  summary.json     max/settled deflection, per-cycle arrays, solver statistics,\n"
     "                   command_line, overrides (the --set list), working_directory,\n"
     "                   warnings (the physical-limit warnings, below)\n"
     "  cycles.csv       per cycle: cycle,max_deflection_mm,settled_deflection_mm,\n"
     "                   stroke_mm,wire_T_min_C,wire_T_max_C,xi_min,xi_max,\n"
     "                   transformation_complete (xi down to 0.05 and back to 0.95)\n"
     "  config.ini       the parameter set of the run: CONFIG with every --set\n"
     "                   applied, every registry key; smc run DIR/config.ini --out DIR2\n"
     "                   reproduces the run (timeseries.csv byte for byte)\n"
     "  deflection.png, shapes.png (the first and the last cycle; of several, where\n"
     "                   heating starts, heating ends and cooling ends) and, with\n"
     "                   thermal.model = conduction, thermal_map.png (gnuplot,\n"
     "                   with the scripts of $SMC_PLOTS_DIR, else of plots/ beside\n"
     "                   build/ or share/smc/plots beside bin/ (make install); a\n"
     "                   plot that fails is a warning naming the cause, for\n"
     "                   missing scripts where smc looked; the other files stand)\n"
     "Progress goes to stderr: on a terminal one line (cycle, simulated time, ETA)\n"
     "updated in place; otherwise (a log, nohup) a plain line every 10 s\n"
     "(SMC_PROGRESS_PERIOD_S sets the period in s, 0: none).  --verbose logs every\n"
     "solver event (mode switches, restarts) to stderr instead.\n"
     "Physical-limit warnings (stderr and summary.json): a key outside its plausible\n"
     "band (smc params), the wire above 400 degC or the SMP above 250 degC, cycles\n"
     "whose transformation did not complete.  --strict makes them errors: nothing\n"
     "is written, exit 2 (inputs) or 1 (the run's).\n"
     "Exit status: 0 ok, 1 solver or model failure, 2 bad config or arguments,\n"
     "3 file i/o.\n"},
    {"cycles", smc_cmd_cycles, "multi-cycle stability study: per-cycle max, settled, stroke",
     "usage: smc cycles CONFIG [--cycles N] [--set section.key=value ...] [--out DIR] [--verbose] [--strict]\n"
     "\n"
     "Run N heating/cooling cycles of CONFIG's protocol in one continuous\n"
     "simulation (state carried over) and write into DIR (default out/cycles)\n"
     "everything smc run writes (cycles.csv: a row per cycle, with the wire's\n"
     "temperatures, the xi range and transformation_complete) and cycles.png.\n"
     "N is --cycles N, else protocol.cycles of CONFIG (after --set), except that a\n"
     "config of one cycle (as every configs/paper*.ini) runs 5: one cycle is no\n"
     "stability study (a note on stderr says so; --cycles 1 runs one).\n"
     "config.ini records N as protocol.cycles: smc run DIR/config.ini, or smc\n"
     "cycles DIR/config.ini (with --cycles 1 if N was 1), runs the study again.\n"
     "summary.json gives periodic_from_cycle: the first cycle from which every later\n"
     "stroke changes by less than cycles.periodic_tol_mm (0: not settled within N),\n"
     "and limit_stroke_mm, the stroke of the last cycle.  Progress, warnings and\n"
     "--strict as for smc run.\n"},
    {"sweep", smc_cmd_sweep, "parameter sweep over a base config (threads, resumable)",
     "usage: smc sweep SWEEP.ini [--set section.key=value ...] [--out DIR] [--threads N]\n"
     "                 [--strict] [--best [-]COLUMN] [--where EXPR] [--top N]\n"
     "\n"
     "SWEEP.ini has one [sweep] section: base = CONFIG (relative to the sweep\n"
     "file), mode = factorial|zip|lhs, samples and seed (lhs), and one line per\n"
     "axis: section.key = a:b | a:step:b | v1, v2, ...  An axis of one value is a\n"
     "constant in every mode (zip repeats it, lhs draws nothing for it).  --set\n"
     "applies to the base, so to every point (a swept key cannot be set); the\n"
     "overrides are recorded in sweep.json and config.ini.  Every point runs the\n"
     "base protocol; DIR/sweep.csv (default out/sweep) has one row per point in a\n"
     "fixed order: its inputs, sma_volume_ratio, max_deflection_mm,\n"
     "settled_deflection_mm, stroke_mm, limit_stroke_mm, periodic_from_cycle, the\n"
     "last cycle's limit_max_deflection_mm, limit_settled_deflection_mm,\n"
     "wire_T_min_C, wire_T_max_C, xi_min, xi_max, transformation_complete, status\n"
     "and error.  A point whose parameter set is inconsistent (a wire thicker than\n"
     "the strip) is status invalid, one whose run fails is failed; both carry the\n"
     "message in error and the sweep goes on (exit 0; only a sweep with no valid\n"
     "point is refused).  Base and axis values outside a key's plausible band are\n"
     "warned about before any point runs (--strict: an error, exit 2, nothing\n"
     "written); points whose last cycle did not complete or took the wire above\n"
     "400 degC are counted in a warning after the sweep.  --best, --where and --top\n"
     "print the best rows of sweep.csv after the sweep, as smc best does.\n"
     "Finished points are journaled in DIR/sweep.journal as they complete, so an\n"
     "interrupted sweep resumes with the same command and computes only the\n"
     "missing points.  SIGINT (Ctrl-C) or SIGTERM starts no new point, lets the\n"
     "running ones finish, prints \"interrupted: N of M points journaled ...;\n"
     "rerun the same command to resume\", writes no sweep.csv and exits 130; a\n"
     "second signal ends it at once (kill -9 also loses only the running points).\n"
     "--threads N (default: number of CPUs)\n"
     "gives the same sweep.csv as --threads 1.  DIR/sweep.json records the paths,\n"
     "the point counts, command_line, overrides and working_directory; DIR/config.ini is the\n"
     "base parameter set (every registry key): smc run DIR/config.ini --set KEY=V\n"
     "with a point's inputs from sweep.csv runs that point.  Progress (points done,\n"
     "failures, ETA) goes to stderr: on a terminal one line updated in place,\n"
     "otherwise a plain line at most every 10 s as points finish\n"
     "(SMC_PROGRESS_PERIOD_S sets the period in s, 0: none).\n"
     "Exit status: 0 ok (also with failed or invalid points), 1 runtime failure,\n"
     "2 bad sweep file or arguments, 3 file i/o, 130 interrupted.\n"},
    {"best", smc_cmd_best, "the best rows of a sweep.csv under a constraint",
     "usage: smc best SWEEP.csv [--best [-]COLUMN] [--where EXPR] [--top N]\n"
     "\n"
     "Print the header of SWEEP.csv and its best rows, verbatim, to stdout; a line\n"
     "on stderr counts the rows, those of status ok and those matching.  Only rows\n"
     "of status ok are ranked.  --best COLUMN ranks by that column, largest first;\n"
     "--best -COLUMN smallest first (without --best: point order).  --where keeps\n"
     "the rows that pass every clause COLUMN OP NUMBER, joined by 'and', OP one of\n"
     "< <= > >= == != (a cell that is not a number passes none), e.g.\n"
     "  smc best out/sweep/sweep.csv --best stroke_mm --where 'settled_deflection_mm < 3'\n"
     "COLUMN is a header name of the file; an unknown one is an error with the\n"
     "nearest name.  --top N rows (default 5).  Ties keep point order.\n"
     "Exit status: 0 ok (also when no row matches), 2 bad arguments, file or\n"
     "expression, 3 file i/o.\n"},
    {"effects", smc_cmd_effects, "list the switchable physical effects, their parameters and sources",
     "usage: smc effects\n"
     "\n"
     "Print every effect beyond the paper's model that a config can switch on\n"
     "(--set KEY=VALUE), what it models, its parameters with unit, default and\n"
     "allowed range, and where typical values come from.  The sim-to-real\n"
     "diagnosis uses this list as its candidates.\n"},
    {"synth", smc_cmd_synth, "a synthetic measured run (measured-data CSV) from the full model",
     "usage: smc synth CONFIG [--set section.key=value ...] [--noise-mm S] [--noise-ar RHO]\n"
     "                 [--spike-rate P --spike-mm A] [--truth-refine K] [--seed N] [--blind] [--strict]\n"
     "                 --out DATA.csv\n"
     "\n"
     "Simulate CONFIG with the given overrides (e.g. --set effects.viscoelastic=on) and\n"
     "write DATA.csv atomically in the measured-data format: '#' metadata lines\n"
     "(config, noise, seed; per override '# set key = value' for protocol.* keys,\n"
     "which a diagnosis applies as the run's drive, and '# truth.key = value' for\n"
     "the rest, which it ignores; --blind omits the truth lines), then\n"
     "time_s,deflection_mm,current_A,temperature_C with Gaussian noise of standard\n"
     "deviation S mm (default 0; GSL MT19937 seeded with N, default 1) on the\n"
     "deflection.  temperature_C is the uniform temperature, or with heat transfer\n"
     "the upper-surface mean.  A key outside its plausible band (smc params) is a\n"
     "warning; --strict makes it an error (exit 2, nothing written).\n"
     "What real data have besides white noise:\n"
     "  --noise-ar RHO   AR(1) noise, RHO in [0, 1) (default 0: white):\n"
     "                   e_0 = g_0, e_k = RHO e_(k-1) + sqrt(1 - RHO^2) g_k, g_k the\n"
     "                   white noise of the seed, so the standard deviation stays S mm\n"
     "                   and RHO is the lag-1 autocorrelation ('# noise_ar = RHO').\n"
     "  --spike-rate P   outliers: each sample is a spike with probability P in\n"
     "  --spike-mm A     [0, 0.5], which adds +A or -A mm (A in [0, 1000], sign\n"
     "                   50:50) on top of the noise; drawn from a second generator\n"
     "                   (GSL taus2 seeded with N), so the noise of a seed is the same\n"
     "                   with or without spikes; both or neither ('# spike_rate',\n"
     "                   '# spike_mm', '# spikes' = the number of spike samples).\n"
     "  --truth-refine K a finer truth than CONFIG: beam.elements, section.sma_cells\n"
     "                   and section.smp_thickness_cells times K, solver.rtol and\n"
     "                   solver.atol divided by 10^(K-1), after the --set overrides;\n"
     "                   K an integer in [1, 8] (default 1: as configured), every\n"
     "                   refined value within its registry range ('# truth_refine =\n"
     "                   K' and, without --blind, '# truth_refine.KEY = VALUE').\n"
     "At the defaults (RHO 0, no spikes, K 1) the file is byte for byte the one\n"
     "without these options.  A bad value is an error naming the option and its\n"
     "range (exit 2, nothing written).\n"},
    {"diagnose", smc_cmd_diagnose, "sim-to-real gap: where model and data part, which effect explains it",
     "usage: smc diagnose CONFIG DATA.csv [DATA2.csv ...] [--holdout DATAk.csv ...] [--out DIR]\n"
     "                    [--set section.key=value ...] [--threads N] [--starts N] [--seed N]\n"
     "                    [--only NAME[,NAME]] [--no-pairs] [--quiet] [--progress-s S] [--strict]\n"
     "\n"
     "Run the nominal model of CONFIG against measured runs (measured-data CSV:\n"
     "time_s,deflection_mm and optional current_A, temperature_C; '# set key = value'\n"
     "lines override the config per run).  An isothermal model follows a run's\n"
     "temperature_C, a heat-transfer model its current_A.  Reports where the gap\n"
     "lies (by cycle phase, from the model's own temperature and transformation\n"
     "state, and by feature), then fits the nuisance constants alone (nominal_refit:\n"
     "T_g within 30 degC, the SMA reverse and forward bands shifted within 15 degC\n"
     "and widened or narrowed within 10 degC, Gaussian priors; T_g from a scan) and\n"
     "every candidate (each effect of smc effects with a fit range, the wire height\n"
     "and the strip thickness) together with them (GSL\n"
     "multifit, --starts multi-starts), ranks by an evidence tempered to the\n"
     "effective sample size of correlated residuals, tries pairs when no single\n"
     "candidate brings the gap to the noise, names an effect only when it beats\n"
     "nominal_refit clearly, gives the confidence against the best different\n"
     "explanation, and says \"unexplained\" when none helps or the error drifts\n"
     "from cycle to cycle.  Held-out runs are predicted with the fitted\n"
     "parameters unchanged and that prediction counts in the evidence.  Writes into DIR (default out/diagnose), each file\n"
     "atomically and only on success: diagnosis.json, report.md, series.csv\n"
     "(data, nominal, corrected per run), phases.csv, diagnosis.png,\n"
     "diagnosis_phases.png, config.ini (CONFIG with the --set overrides).  report.md opens with the answer in two\n"
     "sentences and says of every candidate whether it helps and, if not, why (fits worse than\n"
     "nominal_refit, no signature, ...), naming the parameters behind a fit that\n"
     "is not identifiable.  --only restricts the candidates; --threads (default:\n"
     "CPUs) runs candidates in parallel; unless --quiet, stderr gets a line per\n"
     "candidate, a line at least every --progress-s seconds (default 10) while one\n"
     "runs, and the ranking with what each candidate does for the gap.  A key of\n"
     "CONFIG (after --set) outside its plausible band is a warning; --strict makes\n"
     "it an error (exit 2) before any data is read.\n"
     "SIGINT or SIGTERM ends a diagnosis at once with exit status 130: it keeps\n"
     "no journal and writes its outputs only at the end, so nothing is kept and\n"
     "a rerun starts again (once the outputs are being written, it finishes).\n"},
    {"material", smc_cmd_material, "material-point tests of the SMA or SMP law, as CSV",
     "usage: smc material sma|smp CONFIG --test TEST [options] [--set section.key=value ...]\n"
     "                    [--out FILE.csv] [--compare MEASURED.csv]\n"
     "\n"
     "Drive one fibre of the SMA or SMP law of CONFIG through a standard test and\n"
     "print the path as CSV (units in the column names) to stdout, or write it to\n"
     "FILE.csv (atomically; nothing is written on failure).\n"
     "\n"
     "Tests (the SMA wire is straight: its memorised shape is the reference):\n"
     "  sma dsc            stress-free (or --stress-MPa) cooling from austenite\n"
     "                     20 degC above the band to 20 degC below it, then heating\n"
     "                     back; columns step,temperature_C,stress_MPa,strain,xi,eps_t\n"
     "  sma actuation      the same loop at constant stress (default 100 MPa)\n"
     "  sma pseudoelastic  isothermal at --temperature-C (default A_f + 20): load to\n"
     "                     --strain (default 0.06) under strain control, unload to\n"
     "                     zero stress under stress control\n"
     "  smp shape-memory   at T_h load to --strain (default 0.05), cool to T_l holding\n"
     "                     the strain, unload, reheat free to T_h; columns\n"
     "                     step,stage,temperature_C,stress_MPa,strain,eps_in,zeta_g;\n"
     "                     shape fixity and recovery are printed to stderr\n"
     "\n"
     "Options:\n"
     "  --test TEST           one of the tests above\n"
     "  --stress-MPa S        stress of dsc (default 0) and actuation (default 100)\n"
     "  --temperature-C T     temperature of pseudoelastic\n"
     "  --strain E            peak strain of pseudoelastic and shape-memory\n"
     "  --step-C DT           temperature step of sweeps (default 0.1)\n"
     "  --compare FILE.csv    actuation: also run the law along the temperature path of\n"
     "                        a measured isobaric cycle (temperature_C,strain,stress_MPa)\n"
     "                        at --stress-MPa, or along its stress column when that\n"
     "                        varies (as smc calibrate sma), and print to stderr the\n"
     "                        strain RMS error and the error of M_s, M_f, A_s, A_f\n"
     "                        (tangent construction on both curves)\n"
     "  --set section.key=v   override a config key (repeatable)\n"
     "  --out FILE.csv        write the CSV to FILE.csv instead of stdout\n"},
    {"calibrate", smc_cmd_calibrate, "fit the SMP law to DMA data or the SMA law to isobaric/DSC data",
     "usage: smc calibrate smp --dma FILE.csv [--mixture reuss|voigt] [options]\n"
     "       smc calibrate sma --isobaric FILE.csv [FILE2.csv ...] [--dsc FILE.csv] [options]\n"
     "\n"
     "Fit a fibre law to characterisation data (bounded nonlinear least squares,\n"
     "GSL, multi-start) and write into DIR (default out/calibrate), atomically and\n"
     "only when every input is valid and the fit succeeded:\n"
     "  calibration.ini   the base config with the fitted values in place (use it\n"
     "                    with every smc command)\n"
     "  calibration.json  values, standard errors, roles, flags, correlations,\n"
     "                    residual RMS, AIC, condition number\n"
     "  calibration.csv   data and fitted curve; calibrate-smp.png / calibrate-sma.png\n"
     "\n"
     "smp: storage modulus vs temperature (columns temperature_C,\n"
     "  storage_modulus_MPa; optional tan_delta or loss_modulus_MPa, time_s|time_min).\n"
     "  Fits u, v, E_g, E_r in log10 units; T_g from the tan delta peak, T_h and T_l\n"
     "  from the data range.  Both mixtures are fitted and reported; calibration.ini\n"
     "  gets the base config's smp.mixture unless --mixture says otherwise.\n"
     "sma: thermal cycles under load (temperature_C,strain,stress_MPa; strain\n"
     "  from the hot austenite state; rows in time order, heating then cooling or\n"
     "  the reverse), several stress levels at once.  A constant stress (a dead\n"
     "  weight) is taken at its mean; one that varies (a bias spring: its moving\n"
     "  average over 21 rows spans more than 5 MPa) is followed row by row, said\n"
     "  so with its range, and must keep one sign.  Fits M_s, M_f, A_s, A_f, C_M,\n"
     "  C_A (>= 2 stress levels), H_cur (H_sat; k_t with >= 2, H_min with >= 3\n"
     "  levels; with one level and a constant-H base, H) and n1..n4.  --dsc FILE.csv\n"
     "  (temperature_C,heat_flow_W_per_g; optional heating = 1/0 per row, else the\n"
     "  direction of the temperature; either heat-flow sign) gives the zero-stress\n"
     "  temperatures by the tangent construction and holds them.\n"
     "\n"
     "Options:\n"
     "  --config BASE.ini     base parameter set (default: registry defaults)\n"
     "  --set section.key=v   override a base key (repeatable)\n"
     "  --fix KEY[,KEY]       hold parameters at the base value\n"
     "  --free KEY[,KEY]      fit parameters held by default (e.g. smp.Tg_C)\n"
     "  --starts N            multi-start runs (default 8); --seed S (default 1)\n"
     "  --out DIR             output directory\n"
     "Parameters that the data cannot determine are reported (condition number,\n"
     "standard error above the value, value on a bound).  Bad files stop with\n"
     "FILE:LINE and the column, exit status 2, and nothing written.\n"},
    {"params", smc_cmd_params, "list every config key with unit, default, range and doc",
     "usage: smc params [--markdown]\n"
     "\n"
     "List every key of the parameter registry: section, key, unit, default,\n"
     "allowed range and a doc line.  --markdown prints a Markdown table (the key\n"
     "table of configs/README.md is generated this way).\n"},
};

#define NCOMMANDS (sizeof commands / sizeof commands[0])

static void general_help(FILE *f)
{
    fprintf(f, "usage: smc COMMAND [ARGS]   (smc help COMMAND for details)\n"
               "       smc --help | --version\n\n"
               "Shape-memory composite actuator simulator.\n\nCommands:\n");
    for (size_t i = 0; i < NCOMMANDS; i++)
        fprintf(f, "  %-10s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\nExit status: 0 ok, 1 runtime failure, 2 bad usage/config/data, 3 i/o error,\n"
               "130 interrupted by SIGINT/SIGTERM (sweep, diagnose).\n");
}

/* The named command, or NULL after "unknown command ...; did you mean ...". */
static const command *find_command(const char *name)
{
    const char *names[NCOMMANDS];
    for (size_t i = 0; i < NCOMMANDS; i++) {
        if (!strcmp(commands[i].name, name))
            return &commands[i];
        names[i] = commands[i].name;
    }
    int near = smc_config_nearest(name, names, NCOMMANDS);
    fprintf(stderr, "smc: unknown command '%s'", name);
    if (near >= 0)
        fprintf(stderr, "; did you mean '%s'?", names[near]);
    fprintf(stderr, "\nTry 'smc --help'.\n");
    return NULL;
}

static int wants_help(int argc, char **argv)
{
    for (int i = 1; i < argc && strcmp(argv[i], "--"); i++)
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h"))
            return 1;
    return 0;
}

static int help_command(int argc, char **argv)
{
    if (argc < 3) {
        general_help(stdout);
        return SMC_EXIT_OK;
    }
    const command *c = find_command(argv[2]);
    if (!c)
        return SMC_EXIT_USAGE;
    fputs(c->help, stdout);
    return SMC_EXIT_OK;
}

int main(int argc, char **argv)
{
    gsl_set_error_handler_off(); /* library code checks every GSL status itself */
    if (argc < 2) {
        general_help(stderr);
        return SMC_EXIT_USAGE;
    }
    if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
        general_help(stdout);
        return SMC_EXIT_OK;
    }
    if (!strcmp(argv[1], "--version")) {
        printf("smc %s\n", SMC_VERSION);
        return SMC_EXIT_OK;
    }
    if (!strcmp(argv[1], "help"))
        return help_command(argc, argv);
    const command *c = find_command(argv[1]);
    if (!c)
        return SMC_EXIT_USAGE;
    if (wants_help(argc - 1, argv + 1)) {
        fputs(c->help, stdout);
        return SMC_EXIT_OK;
    }
    return c->fn(argc - 1, argv + 1);
}
