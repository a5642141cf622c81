/* Per-cycle deflection metrics. */
#include "smc/metrics.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* First cycle from which every later stroke change is below tol (0: none). */
static int periodic_from(const double *stroke, int n, double tol)
{
    if (n < 2 || !(fabs(stroke[n - 1] - stroke[n - 2]) < tol))
        return 0;
    int c = n - 1;
    while (c > 1 && fabs(stroke[c - 1] - stroke[c - 2]) < tol)
        c--;
    return c;
}

int smc_metrics_compute(const smc_trajectory *tr, const smc_protocol *pr, double periodic_tol_mm,
                        smc_metrics *m, smc_error *err)
{
    memset(m, 0, sizeof *m);
    if (tr->n == 0)
        return smc_error_set(err, SMC_EINVAL, "metrics: empty trajectory");
    int nc = pr->cycles;
    m->cycles = nc;
    m->cycle_max_mm = calloc(3 * (size_t)nc, sizeof(double));
    if (!m->cycle_max_mm)
        return smc_error_set(err, SMC_ENOMEM, "metrics: out of memory");
    m->cycle_settled_mm = m->cycle_max_mm + nc;
    m->cycle_stroke_mm = m->cycle_settled_mm + nc;
    m->max_deflection_mm = -INFINITY;
    for (int c = 0; c < nc; c++)
        m->cycle_max_mm[c] = -INFINITY;
    int c = 0;
    double tol = 1e-9 * (1 + smc_protocol_t_end(pr));
    for (size_t k = 0; k < tr->n; k++) {
        double t = tr->s[k].t_s, d = tr->s[k].deflection_mm;
        /* a sample on a cycle boundary closes the cycle before it */
        while (c + 1 < nc && t > pr->cycle_start[c + 1] + tol)
            c++;
        m->cycle_max_mm[c] = fmax(m->cycle_max_mm[c], d);
        m->cycle_settled_mm[c] = d;
        m->max_deflection_mm = fmax(m->max_deflection_mm, d);
    }
    for (int j = 0; j < nc; j++)
        m->cycle_stroke_mm[j] = m->cycle_max_mm[j] - m->cycle_settled_mm[j];
    m->settled_deflection_mm = tr->s[tr->n - 1].deflection_mm;
    m->limit_stroke_mm = m->cycle_stroke_mm[nc - 1];
    m->periodic_from_cycle = periodic_from(m->cycle_stroke_mm, nc, periodic_tol_mm);
    return SMC_OK;
}

void smc_metrics_release(smc_metrics *m)
{
    free(m->cycle_max_mm);
    memset(m, 0, sizeof *m);
}
