/* smc run CONFIG [--out DIR] [--set k=v ...]: simulate the protocol, write
 * timeseries.csv, shapes.csv, summary.json and PNG plots into DIR. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "smc/metrics.h"
#include "smc/protocol.h"
#include "studies/report.h"
#include "util/io_impl.h"
#include "studies/warn.h"
#include "smc/simulate.h"

#define MAX_SHAPES 64
#define SHAPE_CYCLES ((MAX_SHAPES - 1) / 3) /* cycles "auto" samples: 3 times each */

static int shape_times_auto(const smc_params *p)
{
    return !strcmp(p->output.shape_times_s, "auto");
}

/* "auto": start, mid-heating, end of heating and end of each cycle (of
 * SHAPE_CYCLES cycles at most: the first, the last and the one before it, so
 * that the start of the last cycle is a shape time too). */
static int shape_times(const smc_params *p, const smc_protocol *pr, double *t, size_t *n)
{
    *n = 0;
    if (!shape_times_auto(p)) {
        char buf[sizeof p->output.shape_times_s], *save = NULL;
        memcpy(buf, p->output.shape_times_s, sizeof buf);
        buf[sizeof buf - 1] = '\0';
        for (char *tok = strtok_r(buf, ", ", &save); tok; tok = strtok_r(NULL, ", ", &save)) {
            char *end;
            double v = strtod(tok, &end);
            if (*end || !isfinite(v) || *n == MAX_SHAPES)
                return smc_cli_usage("run", "output.shape_times_s = '%s': expected 'auto' or up to %d "
                                     "comma-separated times in s", p->output.shape_times_s, MAX_SHAPES);
            t[(*n)++] = v;
        }
        return SMC_EXIT_OK;
    }
    /* more cycles than fit: SHAPE_CYCLES - 1 of them spread evenly from the
     * first to the last but one, and the last */
    int nc = pr->cycles < SHAPE_CYCLES ? pr->cycles : SHAPE_CYCLES;
    t[(*n)++] = pr->t[0];
    for (int j = 0; j < nc; j++) {
        int c = nc == pr->cycles ? j : j == nc - 1 ? pr->cycles - 1 : (int)lround((double)j * (pr->cycles - 2) / (nc - 2));
        double t0 = pr->cycle_start[c], th = pr->cycle_heat_end[c];
        double t1 = c + 1 < pr->cycles ? pr->cycle_start[c + 1] : smc_protocol_t_end(pr);
        t[(*n)++] = 0.5 * (t0 + th);
        t[(*n)++] = th;
        t[(*n)++] = t1;
    }
    return SMC_EXIT_OK;
}

/* Cycle (from 1) of time t: a cycle's end belongs to it, the start to cycle 1. */
static int cycle_at(const smc_protocol *pr, double t)
{
    int c = 1;
    while (c < pr->cycles && t > pr->cycle_start[c] + 1e-9 * (1 + fabs(t)))
        c++;
    return c;
}

/* Where time t lies in its cycle c (from 1): 1 heating starts, 2 heating
 * ends, 3 cooling ends (the cycle's end), 0 elsewhere. */
static int place_at(const smc_protocol *pr, int c, double t)
{
    double t1 = c < pr->cycles ? pr->cycle_start[c] : smc_protocol_t_end(pr), tol = 1e-9 * (1 + fabs(t));
    return fabs(t - pr->cycle_start[c - 1]) <= tol    ? 1
           : fabs(t - pr->cycle_heat_end[c - 1]) <= tol ? 2
           : fabs(t - t1) <= tol                        ? 3
                                                        : 0;
}

/* The plots; shapes.gp and thermal_map.gp get cycle_of, the cycle of each
 * shape time, and for output.shape_times_s = auto place_of, where it lies in
 * its cycle (see plots/shape_blocks.gpi: they draw the first and the last
 * cycle); the thermal map also the SMP cell grid. */
static void plot(const char *out, const smc_params *p, const smc_protocol *pr, const smc_trajectory *tr,
                 int cycle_plot)
{
    char vars[MAX_SHAPES * 16 + 256] = "", cyc[MAX_SHAPES * 12], place[MAX_SHAPES * 3];
    size_t nc = 0, np = 0;
    for (size_t k = 0; k < tr->nshape && k < MAX_SHAPES; k++) {
        int c = cycle_at(pr, tr->shape_t[k]);
        nc += (size_t)snprintf(cyc + nc, sizeof cyc - nc, "%s%d", k ? " " : "", c);
        np += (size_t)snprintf(place + np, sizeof place - np, "%s%d", k ? " " : "", place_at(pr, c, tr->shape_t[k]));
    }
    cyc[nc] = place[np] = '\0';
    snprintf(vars, sizeof vars, "cycle_of='%s'; place_of='%s'", cyc, shape_times_auto(p) ? place : "");
    smc_cli_plot("run", out, "deflection", "");
    smc_cli_plot("run", out, "shapes", vars);
    if (cycle_plot)
        smc_cli_plot("run", out, "cycles", "");
    if (p->thermal.model == SMC_THERMAL_CONDUCTION) {
        size_t n = strlen(vars);
        snprintf(vars + n, sizeof vars - n, "; ny=%d; nz=%d; width_mm=%.9g; thickness_mm=%.9g",
                 p->section.smp_width_cells, p->section.smp_thickness_cells, p->geometry.width_mm,
                 p->geometry.thickness_mm);
        smc_cli_plot("run", out, "thermal_map", vars);
    }
}

/* Progress of a run: the cycle and the simulated time. */
typedef struct {
    smc_cli_progress pg;
    const smc_protocol *pr;
} run_progress;

static void progress(void *user, double t, double te)
{
    run_progress *rp = user;
    char what[96];
    snprintf(what, sizeof what, "cycle %d/%d, t = %.1f / %.1f s", cycle_at(rp->pr, t), rp->pr->cycles, t, te);
    smc_cli_progress_show(&rp->pg, te > 0 ? t / te : 1, -1, what);
}

/* One smc run or smc cycles: the command line, the effective parameters and
 * the output folder. */
typedef struct {
    const smc_cli_args *a;
    const smc_params *p;
    const char *out;
    int verbose, cycle_plot;
    smc_warnings *warnings; /* the inputs' so far; the run's are added */
} run_job;

/* Simulate p over pr (shape times st) into *res; a progress line unless verbose. */
static int simulate_drive(const run_job *j, const smc_protocol *pr, const double *st, size_t ns, smc_result **res)
{
    smc_error err = {0, ""};
    run_progress rp = {.pr = pr};
    int ex = j->verbose ? SMC_EXIT_OK : smc_cli_progress_init(&rp.pg, j->a->cmd);
    if (ex)
        return ex;
    smc_logger lg = smc_cli_logger(j->a->cmd, SMC_LOG_DEBUG);
    smc_sim_opts o = smc_sim_opts_default();
    o.protocol = pr;
    o.shape_times = st;
    o.nshape_times = ns;
    o.log = j->verbose ? &lg : NULL;
    o.progress = j->verbose ? NULL : progress;
    o.progress_user = &rp;
    int rc = smc_simulate(j->p, &o, res, &err);
    if (!j->verbose)
        smc_cli_progress_end(&rp.pg);
    return rc ? smc_cli_fail(j->a->cmd, &err, smc_cli_exit_code(rc)) : SMC_EXIT_OK;
}

/* config.ini (text ini) and the report's files, committed together. */
static int write_outputs(const run_job *j, const smc_trajectory *tr, const smc_metrics *mt, const char *ini)
{
    smc_error err = {0, ""};
    smc_cli_out o;
    int ex = smc_cli_config_open(j->a->cmd, j->out, ini, &o);
    if (ex)
        return ex;
    smc_report_info info = {j->a->pos[0], j->p, smc_cli_trace(j->a), j->warnings};
    int rc = smc_report_write(j->out, tr, mt, &info, &err);
    ex = smc_cli_out_close(j->a->cmd, &o, rc == SMC_OK);
    return rc ? smc_cli_fail(j->a->cmd, &err, smc_cli_exit_code(rc)) : ex;
}

static void print_results(const run_job *j, const smc_trajectory *tr, const smc_metrics *mt)
{
    printf("max_deflection_mm = %.4f\nsettled_deflection_mm = %.4f\n", mt->max_deflection_mm,
           mt->settled_deflection_mm);
    if (j->cycle_plot && mt->periodic_from_cycle)
        printf("periodic_from_cycle = %d\nlimit_stroke_mm = %.4f\n", mt->periodic_from_cycle, mt->limit_stroke_mm);
    else if (j->cycle_plot && mt->cycles < 2)
        printf("periodic_from_cycle = none (one cycle: no later stroke to compare)\n");
    else if (j->cycle_plot)
        printf("periodic_from_cycle = none (stroke still changes by >= %g mm after %d cycles)\n",
               j->p->cycles.periodic_tol_mm, mt->cycles);
    printf("wall_time_s = %.4f\nout = %s\n", tr->stats.wall_s, j->out);
}

/* Simulate, write the outputs with config.ini, plot, print the results. */
static int simulate(const run_job *j, const char *ini)
{
    smc_error err = {0, ""};
    smc_protocol *pr = NULL;
    smc_result *res = NULL;
    double st[MAX_SHAPES];
    size_t ns;
    int rc = smc_protocol_alloc(j->p, &pr, &err); /* first: the shape times are the drive's */
    if (rc)
        return smc_cli_fail(j->a->cmd, &err, smc_cli_exit_code(rc));
    int ex = shape_times(j->p, pr, st, &ns);
    if (!ex)
        ex = simulate_drive(j, pr, st, ns, &res);
    if (!ex) { /* the run's limits before anything is written: --strict writes nothing */
        smc_warn_run(j->p, &res->metrics, j->warnings);
        ex = smc_cli_warnings(j->a, j->warnings, SMC_EXIT_RUNTIME);
    }
    if (!ex)
        ex = write_outputs(j, res->trajectory, &res->metrics, ini);
    if (!ex) {
        plot(j->out, j->p, pr, res->trajectory, j->cycle_plot);
        print_results(j, res->trajectory, &res->metrics);
    }
    smc_result_free(res);
    smc_protocol_free(pr);
    return ex;
}

static const char *const RERUN_NOTE = "smc run config.ini --out DIR reproduces these results (timeseries.csv "
                                      "byte for byte)";

/* An output folder that cannot be made, or a set config.ini cannot carry,
 * fails now, not after the run. */
static int run_job_start(const run_job *j)
{
    smc_error err = {0, ""};
    char *ini = NULL;
    if (smc_mkdir_p(j->out, &err))
        return smc_cli_fail(j->a->cmd, &err, SMC_EXIT_IO);
    int ex = smc_cli_config_text(j->a, j->a->pos[0], RERUN_NOTE, j->p, &ini);
    if (!ex)
        ex = simulate(j, ini);
    free(ini);
    return ex;
}

/* smc cycles: --cycles N, else protocol.cycles of the config, except that a
 * config of one cycle (every config of the paper) runs STUDY_CYCLES. */
#define STUDY_CYCLES 5

static int study_cycles(const smc_cli_args *a, const char *ncyc, smc_params *p)
{
    double n = p->protocol.cycles > 1 ? p->protocol.cycles : STUDY_CYCLES;
    int ex = ncyc ? smc_cli_number(a->cmd, "--cycles", ncyc, 1, 100000, &n) : SMC_EXIT_OK;
    if (ex)
        return ex;
    if (n != floor(n))
        return smc_cli_usage(a->cmd, "--cycles %s is not a whole number", ncyc);
    if (!ncyc && p->protocol.cycles == 1) {
        char msg[SMC_PATH_LEN + 128];
        snprintf(msg, sizeof msg, "%s has protocol.cycles = 1: running %d cycles (--cycles N to choose)",
                 a->pos[0], STUDY_CYCLES);
        smc_cli_log((void *)a->cmd, SMC_LOG_INFO, msg);
    }
    p->protocol.cycles = (int)n;
    return SMC_EXIT_OK;
}

/* smc run and smc cycles: the same simulation; cycles sets the cycle count
 * and adds the per-cycle plot and verdict. */
static int run_or_cycles(int argc, char **argv, int cycles)
{
    smc_cli_args a;
    const char *verbose = NULL, *ncyc = NULL;
    const smc_cli_opt opts[] = {{"--verbose", 0, &verbose}, {"--cycles", 1, &ncyc}};
    int rc = smc_cli_parse(argc, argv, SMC_CLI_SET | SMC_CLI_OUT | SMC_CLI_STRICT, opts, cycles ? 2 : 1, &a);
    if (rc)
        return rc;
    if (a.npos != 1)
        return smc_cli_usage(a.cmd, "expected one CONFIG file, got %d arguments", a.npos);
    smc_params p;
    smc_warnings w;
    smc_warnings_clear(&w);
    if ((rc = smc_cli_load(&a, a.pos[0], &p)) || (cycles && (rc = study_cycles(&a, ncyc, &p))) ||
        (rc = smc_cli_check_inputs(&a, &p, &w)))
        return rc;
    run_job j = {&a, &p, a.out ? a.out : (cycles ? "out/cycles" : "out/run"), verbose != NULL, cycles, &w};
    return run_job_start(&j);
}

int smc_cmd_run(int argc, char **argv)
{
    return run_or_cycles(argc, argv, 0);
}

int smc_cmd_cycles(int argc, char **argv)
{
    return run_or_cycles(argc, argv, 1);
}
