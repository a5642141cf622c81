/* Gradient benchmark (make bench): the cost of d metric / d key by IDAS
 * forward sensitivities in one run, against one plain run, on the
 * self-accommodated strip: the optimiser example's gradient (thickness,
 * T_g; both metrics), law constants (the residual reads them: F_p in place)
 * and up to 9 geometry and drive keys (F_p across twin models, plus T_g).
 * Target: all continuous design parameters below 3x one run.  The VM's speed drifts by up to 50 %
 * within minutes, so each gradient call is timed next to a plain run and
 * the ratio taken pair by pair: the median of 9 pairs, with their range.
 * (The fastest gradient over the fastest run is no better: a drift between
 * the two sets moved it from 6.3x to 8.3x.)
 * `bench_gradient --count SET THREADS STAGES` (SET optimiser or design)
 * loads the model, then (STAGES >= 1) does one plain run and (STAGES 2) one
 * gradient, nothing else, for scripts/bench-ir.sh to count instructions
 * under callgrind by difference: a cost the drift cannot move, and with
 * threads the CPU the gradient takes, not its wall time. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_errno.h>

#include "timer.h"
#include "smc/api.h"

#define PAIRS 9

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Both metrics of the optimiser example; time_pairs takes the first nm. */
static const char *const metrics[2] = {"limit_stroke_mm", "settled_deflection_mm"};

typedef struct {
    double median, lo, hi, run_ms; /* pair ratios; the fastest plain run */
} cost;

/* PAIRS of (plain run, gradient of nm metrics along nk keys); 0 or -1. */
static int time_pairs(smc_actuator *a, size_t nm, const char *const *keys, size_t nk, int threads, cost *c,
                      smc_error *e)
{
    double ratio[PAIRS], run = 1e30, g[64];
    for (int r = 0; r < PAIRS; r++) {
        double t0 = bench_now_s();
        if (smc_actuator_run(a, e))
            return -1;
        double t1 = bench_now_s();
        if (smc_actuator_gradients(a, metrics, nm, keys, nk, 0, threads, g, e))
            return -1;
        double t2 = bench_now_s();
        ratio[r] = (t2 - t1) / (t1 - t0);
        run = t1 - t0 < run ? t1 - t0 : run;
    }
    qsort(ratio, PAIRS, sizeof *ratio, cmp);
    *c = (cost){ratio[PAIRS / 2], ratio[0], ratio[PAIRS - 1], 1e3 * run};
    return 0;
}

static void print_cost(const char *what, int threads, const cost *c, const char *note)
{
    printf("  %s, %d thread%s: %.2fx one run (median of %d pairs, %.2f-%.2f)%s\n", what, threads,
           threads > 1 ? "s" : "", c->median, PAIRS, c->lo, c->hi, note);
}

static const char *const law_keys[] = {"smp.E_r_MPa", "smp.E_g_MPa", "smp.Tg_C", "sma.E_A_MPa",
                                       "sma.E_M_MPa", "sma.Ms_C",    "sma.As_C", "sma.H_sat"};
static const char *const design_keys[] = {"geometry.thickness_mm", "geometry.width_mm",        "geometry.length_mm",
                                          "sma.wire_diameter_mm",  "sma.wire_offset_z_mm",     "sma.shape_set_radius_mm",
                                          "smp.Tg_C",              "protocol.T_max_C",         "protocol.room_temperature_C"};

/* One line per thread count and key count of a key set. */
static int report(smc_actuator *a, const char *name, const char *const *keys, const size_t *counts, size_t nc,
                  smc_error *e)
{
    for (int th = 1; th <= 2; th++)
        for (size_t i = 0; i < nc; i++) {
            cost c;
            char what[128];
            if (time_pairs(a, 1, keys, counts[i], th, &c, e))
                return 1;
            snprintf(what, sizeof what, "%s, %zu keys", name, counts[i]);
            print_cost(what, th, &c, "");
        }
    return 0;
}

static const char *const opt_keys[2] = {"geometry.thickness_mm", "smp.Tg_C"};

/* --count: one plain run (stages >= 1), then one gradient of both metrics along SET (stages 2). */
static int count_once(smc_actuator *a, const char *set, int threads, int stages, smc_error *e)
{
    int design = !strcmp(set, "design");
    if (!design && strcmp(set, "optimiser")) {
        smc_error_set(e, SMC_EINVAL, "--count: SET is optimiser or design, not '%s'", set);
        return 1;
    }
    double g[64];
    return (stages >= 1 && smc_actuator_run(a, e)) ||
           (stages >= 2 &&
            smc_actuator_gradients(a, metrics, 2, design ? design_keys : opt_keys, design ? 9 : 2, 0, threads, g, e));
}

int main(int argc, char **argv)
{
    gsl_set_error_handler_off();
    smc_actuator *a;
    smc_error e = {0, ""};
    if (argc != 1 && !(argc == 5 && !strcmp(argv[1], "--count"))) {
        fprintf(stderr, "usage: bench_gradient [--count optimiser|design THREADS STAGES]\n");
        return 2;
    }
    if (smc_actuator_alloc_file("configs/paper-self-accommodated.ini", &a, &e)) {
        fprintf(stderr, "bench_gradient: %s\n", e.msg);
        return 1;
    }
    if (argc == 5) {
        char *end1, *end2;
        long th = strtol(argv[3], &end1, 10), st = strtol(argv[4], &end2, 10);
        int rc = *end1 || *end2 || th < 1 || th > 64 || st < 0 || st > 2
                     ? smc_error_set(&e, SMC_EINVAL, "--count: THREADS is 1..64 and STAGES 0, 1 or 2, not '%s' '%s'",
                                     argv[3], argv[4])
                     : count_once(a, argv[2], (int)th, (int)st, &e);
        if (rc)
            fprintf(stderr, "bench_gradient: %s\n", e.msg);
        smc_actuator_free(a);
        return rc;
    }
    cost c0;
    int rc = time_pairs(a, 1, law_keys, 1, 1, &c0, &e);
    if (!rc)
        printf("gradient of limit_stroke_mm (self-accommodated cycle, IDAS forward sensitivities); fastest run "
               "%.1f ms\n", c0.run_ms);
    /* examples/optimise.c's gradient: both metrics along its design vector */
    for (int th = 1; !rc && th <= 2; th++) {
        cost c;
        rc = time_pairs(a, 2, opt_keys, 2, th, &c, &e);
        if (!rc)
            print_cost("the optimiser's gradient (limit stroke and settled along thickness and T_g)", th, &c,
                       c.median < 3 ? "; below 3x" : "; NOT below 3x");
    }
    static const size_t law_counts[] = {1, 2, 4, 8}, design_counts[] = {3, 6, 9};
    rc = rc || report(a, "law constants", law_keys, law_counts, 4, &e) ||
         report(a, "geometry and drive keys", design_keys, design_counts, 3, &e);
    if (!rc)
        printf("target: all continuous design parameters below 3x one run (the 9 geometry and drive keys: see "
               "above)\n");
    if (rc)
        fprintf(stderr, "bench_gradient: %s\n", e.msg);
    smc_actuator_free(a);
    return rc;
}
