/* Gradient benchmark (make bench): the cost of d metric / d key for the
 * continuous law constants of the self-accommodated strip, by IDAS forward
 * sensitivities in one run, against one plain run (median of 5 each).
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

/* Median wall time of 5 calls: nk = 0 a plain run, else a gradient of nk keys. */
static double median_time(smc_actuator *a, const char *const *keys, size_t nk, int threads, double *g, smc_error *e)
{
    double t[5];
    for (int r = 0; r < 5; r++) {
        double t0 = now_s();
        int rc = nk ? smc_actuator_gradient(a, "limit_stroke_mm", keys, nk, 0, threads, g, e) : smc_actuator_run(a, e);
        if (rc)
            return -1;
        t[r] = now_s() - t0;
    }
    qsort(t, 5, sizeof *t, cmp);
    return t[2];
}

int main(void)
{
    gsl_set_error_handler_off();
    static const char *const keys[] = {"smp.E_r_MPa", "smp.E_g_MPa", "smp.Tg_C", "sma.E_A_MPa", "sma.E_M_MPa",
                                       "sma.Ms_C", "sma.As_C", "sma.H_sat"};
    smc_actuator *a;
    smc_error e = {0, ""};
    double g[8];
    if (smc_actuator_alloc_file("configs/paper-self-accommodated.ini", &a, &e)) {
        fprintf(stderr, "bench_gradient: %s\n", e.msg);
        return 1;
    }
    double run = median_time(a, keys, 0, 1, g, &e);
    printf("gradient of limit_stroke_mm (self-accommodated cycle, IDAS forward sensitivities); one run %.1f ms\n",
           1e3 * run);
    const size_t counts[] = {1, 2, 4, 8};
    for (int th = 1; th <= 2; th++)
        for (size_t i = 0; i < 4; i++) {
            double t = median_time(a, keys, counts[i], th, g, &e);
            if (t < 0) {
                fprintf(stderr, "bench_gradient: %s\n", e.msg);
                return 1;
            }
            printf("  %zu keys, %d thread%s: %.1f ms = %.2fx one run (target < 3x)\n", counts[i], th, th > 1 ? "s" : "",
                   1e3 * t, t / run);
        }
    smc_actuator_free(a);
    return 0;
}
