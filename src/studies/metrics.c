/* Per-cycle deflection metrics. */
#include "smc/metrics.h"
#include "util/internal.h"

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

/* The per-cycle arrays of m (nc cycles), extremes at their neutral start. */
static int alloc_cycles(smc_metrics *m, int nc, smc_error *err)
{
    enum { NARR = 7 };
    double *a = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&a, NARR * (size_t)nc, sizeof *a, err, "metrics"));
    SMC_TRY(smc_alloc(&m->cycle_complete, (size_t)nc, sizeof *m->cycle_complete, err, "metrics"));
    double **arr[NARR] = {&m->cycle_max_mm, &m->cycle_settled_mm, &m->cycle_stroke_mm, &m->cycle_wire_T_min_C,
                          &m->cycle_wire_T_max_C, &m->cycle_xi_min, &m->cycle_xi_max};
    for (int j = 0; j < NARR; j++)
        *arr[j] = a + j * nc;
    for (int c = 0; c < nc; c++) {
        m->cycle_max_mm[c] = m->cycle_wire_T_max_C[c] = -INFINITY;
        m->cycle_wire_T_min_C[c] = m->cycle_xi_min[c] = INFINITY;
        m->cycle_xi_max[c] = -INFINITY;
    }
    m->max_deflection_mm = m->wire_T_max_C = m->smp_T_max_C = -INFINITY;
    a = NULL; /* m's now, freed through cycle_max_mm */
done:
    free(a);
    return rc;
}

/* Sample s into cycle c of m. */
static void add_sample(smc_metrics *m, int c, const smc_sample *s)
{
    double d = s->deflection_mm, T = s->heat.T_wire_C, xi = s->xi_mean;
    m->cycle_max_mm[c] = fmax(m->cycle_max_mm[c], d);
    m->cycle_settled_mm[c] = d;
    m->max_deflection_mm = fmax(m->max_deflection_mm, d);
    if (T > m->cycle_wire_T_max_C[c]) /* a new peak: the cooling is counted from here */
        m->cycle_wire_T_max_C[c] = m->cycle_wire_T_min_C[c] = T;
    else
        m->cycle_wire_T_min_C[c] = fmin(m->cycle_wire_T_min_C[c], T);
    m->wire_T_max_C = fmax(m->wire_T_max_C, T);
    m->smp_T_max_C = fmax(m->smp_T_max_C, s->heat.T_smp_max_C);
    if (xi < m->cycle_xi_min[c]) /* a new low: the recovery is counted from here */
        m->cycle_xi_min[c] = m->cycle_xi_max[c] = xi;
    else
        m->cycle_xi_max[c] = fmax(m->cycle_xi_max[c], xi);
}

/* Strokes and the transformation verdict of every cycle. */
static void close_cycles(smc_metrics *m)
{
    for (int c = 0; c < m->cycles; c++) {
        m->cycle_stroke_mm[c] = m->cycle_max_mm[c] - m->cycle_settled_mm[c];
        if (!isfinite(m->cycle_xi_min[c])) { /* no wire: xi is NAN */
            m->cycle_xi_min[c] = m->cycle_xi_max[c] = NAN;
            m->cycle_complete[c] = -1;
        } else {
            m->cycle_complete[c] = m->cycle_xi_min[c] <= SMC_XI_DONE_LO && m->cycle_xi_max[c] >= SMC_XI_DONE_HI;
        }
    }
}

int smc_metrics_compute(const smc_trajectory *tr, const smc_protocol *pr, double periodic_tol_mm,
                        smc_metrics *m, smc_error *err)
{
    memset(m, 0, sizeof *m);
    if (tr->n == 0)
        return smc_error_set(err, SMC_EINVAL, "metrics: empty trajectory");
    int nc = pr->cycles;
    m->cycles = nc;
    int rc = alloc_cycles(m, nc, err);
    if (rc)
        return rc;
    int c = 0;
    double tol = 1e-9 * (1 + smc_protocol_t_end(pr));
    for (size_t k = 0; k < tr->n; k++) {
        /* a sample on a cycle boundary closes the cycle before it */
        while (c + 1 < nc && tr->s[k].t_s > pr->cycle_start[c + 1] + tol)
            c++;
        add_sample(m, c, &tr->s[k]);
    }
    close_cycles(m);
    m->settled_deflection_mm = tr->s[tr->n - 1].deflection_mm;
    m->limit_stroke_mm = m->cycle_stroke_mm[nc - 1];
    m->periodic_from_cycle = periodic_from(m->cycle_stroke_mm, nc, periodic_tol_mm);
    return SMC_OK;
}

void smc_metrics_clear(smc_metrics *m)
{
    if (!m)
        return;
    free(m->cycle_max_mm);
    free(m->cycle_complete);
    memset(m, 0, sizeof *m);
}
