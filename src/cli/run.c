/* smc run CONFIG [--out DIR] [--set k=v ...]: simulate the protocol, write
 * timeseries.csv, shapes.csv, summary.json and PNG plots into DIR. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "commands.h"
#include "smc/metrics.h"
#include "smc/model.h"
#include "smc/protocol.h"
#include "smc/report.h"
#include "smc/solver.h"

#define MAX_SHAPES 64
#define SHAPE_CYCLES ((MAX_SHAPES - 1) / 3) /* cycles "auto" samples: 3 times each */

/* "auto": start, mid-heating, end of heating and end of each cycle (of
 * SHAPE_CYCLES cycles at most, the first and the last among them). */
static int shape_times(const smc_params *p, const smc_protocol *pr, double *t, size_t *n)
{
    *n = 0;
    if (strcmp(p->output.shape_times_s, "auto")) {
        char buf[SMC_PATH_LEN], *save = NULL;
        snprintf(buf, sizeof buf, "%s", p->output.shape_times_s);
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
    /* more cycles than fit: SHAPE_CYCLES of them spread evenly from the first to the last */
    int nc = pr->cycles < SHAPE_CYCLES ? pr->cycles : SHAPE_CYCLES;
    t[(*n)++] = pr->t[0];
    for (int j = 0; j < nc; j++) {
        int c = nc == pr->cycles ? j : (int)lround((double)j * (pr->cycles - 1) / (nc - 1));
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

/* The plots; shapes.gp and thermal_map.gp get cycle_of, the cycle of each
 * shape time (they draw the first and the last cycle), the thermal map also
 * the SMP cell grid. */
static void plot(const char *out, const smc_params *p, const smc_protocol *pr, const smc_trajectory *tr,
                 int cycle_plot)
{
    char vars[MAX_SHAPES * 8 + 256] = "cycle_of='";
    size_t n = strlen(vars);
    for (size_t k = 0; k < tr->nshape && k < MAX_SHAPES; k++)
        n += (size_t)snprintf(vars + n, sizeof vars - n, "%s%d", k ? " " : "", cycle_at(pr, tr->shape_t[k]));
    snprintf(vars + n, sizeof vars - n, "'");
    smc_cli_plot("run", out, "deflection", "");
    smc_cli_plot("run", out, "shapes", vars);
    if (cycle_plot)
        smc_cli_plot("run", out, "cycles", "");
    if (p->thermal.model == SMC_THERMAL_CONDUCTION) {
        n = strlen(vars);
        snprintf(vars + n, sizeof vars - n, "; ny=%d; nz=%d; width_mm=%.9g; thickness_mm=%.9g",
                 p->section.smp_width_cells, p->section.smp_thickness_cells, p->geometry.width_mm,
                 p->geometry.thickness_mm);
        smc_cli_plot("run", out, "thermal_map", vars);
    }
}

static void progress(void *user, double t, double te)
{
    int *last = user;
    int pct = te > 0 ? (int)(100.0 * t / te) : 100;
    if (pct / 5 != *last / 5 || pct == 100) {
        fprintf(stderr, "\rsmc run: t = %.1f / %.1f s (%d %%)%s", t, te, pct, pct >= 100 ? "\n" : "");
        *last = pct;
    }
}

static int simulate(const char *config, const smc_params *p, const char *out, int verbose,
                    int cycle_plot)
{
    smc_error err = {0, ""};
    smc_model *m = NULL;
    smc_protocol *pr = NULL;
    smc_trajectory *tr = NULL;
    smc_metrics mt = {0};
    double st[MAX_SHAPES];
    size_t ns;
    /* An output folder that cannot be made fails now, not after the run. */
    int last = -1, rc = smc_mkdir_p(out, &err);
    if (rc)
        return smc_cli_fail("run", &err, SMC_EXIT_IO);
    rc = smc_protocol_alloc(p, &pr, &err);
    if (rc)
        return smc_cli_fail("run", &err, smc_cli_exit_code(rc));
    int ex = shape_times(p, pr, st, &ns);
    if (!ex && (rc = smc_model_alloc(p, &m, &err)) == SMC_OK) {
        smc_logger lg = smc_cli_logger("run", SMC_LOG_DEBUG);
        smc_solve_opts o = {.samples = (size_t)p->output.samples_per_cycle * (size_t)pr->cycles,
                            .shape_times = st, .nshape_times = ns, .log = verbose ? &lg : NULL,
                            .progress = isatty(2) && !verbose ? progress : NULL, .progress_user = &last};
        rc = smc_solve(m, pr, &o, &tr, &err);
    }
    if (!ex && !rc)
        rc = smc_metrics_compute(tr, pr, p->cycles.periodic_tol_mm, &mt, &err);
    if (!ex && !rc) {
        smc_report_info info = {config, p};
        rc = smc_report_write(out, tr, &mt, &info, &err);
    }
    if (!ex && rc)
        ex = smc_cli_fail("run", &err, smc_cli_exit_code(rc));
    if (!ex) {
        plot(out, p, pr, tr, cycle_plot);
        printf("max_deflection_mm = %.4f\nsettled_deflection_mm = %.4f\n", mt.max_deflection_mm,
               mt.settled_deflection_mm);
        if (cycle_plot && mt.periodic_from_cycle)
            printf("periodic_from_cycle = %d\nlimit_stroke_mm = %.4f\n", mt.periodic_from_cycle, mt.limit_stroke_mm);
        else if (cycle_plot)
            printf("periodic_from_cycle = none (stroke still changes by >= %g mm after %d cycles)\n",
                   p->cycles.periodic_tol_mm, mt.cycles);
        printf("wall_time_s = %.4f\nout = %s\n", tr->stats.wall_s, out);
    }
    smc_metrics_release(&mt);
    smc_trajectory_free(tr);
    smc_model_free(m);
    smc_protocol_free(pr);
    return ex;
}

/* smc run and smc cycles: the same simulation; cycles sets the cycle count
 * and adds the per-cycle plot and verdict. */
static int run_or_cycles(int argc, char **argv, int cycles)
{
    smc_cli_args a;
    const char *verbose = NULL, *ncyc = NULL;
    const smc_cli_opt opts[] = {{"--verbose", 0, &verbose}, {"--cycles", 1, &ncyc}};
    int rc = smc_cli_parse(argc, argv, SMC_CLI_SET | SMC_CLI_OUT, opts, cycles ? 2 : 1, &a);
    if (rc)
        return rc;
    if (a.npos != 1)
        return smc_cli_usage(a.cmd, "expected one CONFIG file, got %d arguments", a.npos);
    smc_params p;
    if ((rc = smc_cli_load(&a, a.pos[0], &p)))
        return rc;
    if (cycles) {
        double n = 5;
        if (ncyc && (rc = smc_cli_number(a.cmd, "--cycles", ncyc, 1, 100000, &n)))
            return rc;
        if (n != floor(n))
            return smc_cli_usage(a.cmd, "--cycles %s is not a whole number", ncyc);
        p.protocol.cycles = (int)n;
    }
    return simulate(a.pos[0], &p, a.out ? a.out : (cycles ? "out/cycles" : "out/run"), verbose != NULL, cycles);
}

int smc_cmd_run(int argc, char **argv)
{
    return run_or_cycles(argc, argv, 0);
}

int smc_cmd_cycles(int argc, char **argv)
{
    return run_or_cycles(argc, argv, 1);
}
