/* Gradient benchmark (make bench): the cost of d metric / d key by IDAS
 * forward sensitivities in one run, against one plain run (median of 5
 * each), on the self-accommodated strip: law constants (the residual reads
 * them: F_p in place), then the continuous design parameters (geometry,
 * wire layout, drive temperatures: F_p across twin models, plus T_g).
 * Target: all continuous design parameters for less than 3x one run. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include <gsl/gsl_errno.h>

#include "smc/api.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Median wall time of 9 calls: nk = 0 a plain run, else the gradient of nm
 * metrics (limit stroke first) along nk keys. */
static double median_time_m(smc_actuator *a, size_t nm, const char *const *keys, size_t nk, int threads, double *g,
                            smc_error *e)
{
    static const char *const metrics[2] = {"limit_stroke_mm", "settled_deflection_mm"};
    double t[9];
    for (int r = 0; r < 9; r++) {
        double t0 = now_s();
        int rc = nk ? smc_actuator_gradients(a, metrics, nm, keys, nk, 0, threads, g, e) : smc_actuator_run(a, e);
        if (rc)
            return -1;
        t[r] = now_s() - t0;
    }
    qsort(t, 9, sizeof *t, cmp);
    return t[4];
}

static double median_time(smc_actuator *a, const char *const *keys, size_t nk, int threads, double *g, smc_error *e)
{
    return median_time_m(a, 1, keys, nk, threads, g, e);
}

static const char *const law_keys[] = {"smp.E_r_MPa", "smp.E_g_MPa", "smp.Tg_C", "sma.E_A_MPa",
                                       "sma.E_M_MPa", "sma.Ms_C",    "sma.As_C", "sma.H_sat"};
static const char *const design_keys[] = {"geometry.thickness_mm", "geometry.width_mm",        "geometry.length_mm",
                                          "sma.wire_diameter_mm",  "sma.wire_offset_z_mm",     "sma.shape_set_radius_mm",
                                          "smp.Tg_C",              "protocol.T_max_C",         "protocol.room_temperature_C"};

/* One line per thread count and key count of a key set. */
static int report(smc_actuator *a, const char *name, const char *const *keys, const size_t *counts, size_t nc,
                  double run, smc_error *e)
{
    double g[32];
    for (int th = 1; th <= 2; th++)
        for (size_t i = 0; i < nc; i++) {
            double t = median_time(a, keys, counts[i], th, g, e);
            if (t < 0)
                return 1;
            printf("  %s, %zu keys, %d thread%s: %.1f ms = %.2fx one run (target < 3x)\n", name, counts[i], th,
                   th > 1 ? "s" : "", 1e3 * t, t / run);
        }
    return 0;
}

int main(void)
{
    gsl_set_error_handler_off();
    smc_actuator *a;
    smc_error e = {0, ""};
    double g[32];
    if (smc_actuator_alloc_file("configs/paper-self-accommodated.ini", &a, &e)) {
        fprintf(stderr, "bench_gradient: %s\n", e.msg);
        return 1;
    }
    double run = median_time(a, law_keys, 0, 1, g, &e);
    printf("gradient of limit_stroke_mm (self-accommodated cycle, IDAS forward sensitivities); one run %.1f ms\n",
           1e3 * run);
    static const size_t law_counts[] = {1, 2, 4, 8}, design_counts[] = {3, 6, 9};
    int rc = report(a, "law constants", law_keys, law_counts, 4, run, &e) ||
             report(a, "design parameters", design_keys, design_counts, 3, run, &e);
    /* examples/optimise.c's gradient: both metrics along thickness and T_g */
    static const char *const opt_keys[2] = {"geometry.thickness_mm", "smp.Tg_C"};
    for (int th = 1; !rc && th <= 2; th++) {
        double t = median_time_m(a, 2, opt_keys, 2, th, g, &e);
        rc = t < 0;
        if (!rc)
            printf("  the optimiser's gradient (limit stroke and settled along thickness and T_g), %d thread%s: "
                   "%.1f ms = %.2fx one run (target < 3x)\n", th, th > 1 ? "s" : "", 1e3 * t, t / run);
    }
    if (rc)
        fprintf(stderr, "bench_gradient: %s\n", e.msg);
    smc_actuator_free(a);
    return rc;
}
