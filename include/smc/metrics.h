/* Metrics of a simulated run: per-cycle maximum and settled deflection and
 * the stroke (max - settled), from the sampled trajectory. */
#ifndef SMC_METRICS_H
#define SMC_METRICS_H

#include "smc/common.h"
#include "smc/protocol.h"
#include "smc/solver.h"

typedef struct smc_metrics {
    int cycles;
    double max_deflection_mm;     /* over the whole run */
    double settled_deflection_mm; /* at the end of the run */
    double *cycle_max_mm, *cycle_settled_mm, *cycle_stroke_mm; /* [cycles] */
    int periodic_from_cycle;  /* first cycle (1-based) from which every later
                                 stroke changes by less than the tolerance; 0: not
                                 settled within the run (or a single cycle) */
    double limit_stroke_mm;   /* stroke of the last cycle */
} smc_metrics;

/** periodic_tol_mm: the stroke change below which the cycle counts as periodic. */
int smc_metrics_compute(const smc_trajectory *tr, const smc_protocol *pr, double periodic_tol_mm,
                        smc_metrics *m, smc_error *err);
/** Free the per-cycle arrays of m and zero it (m itself is the caller's, not NULL). */
void smc_metrics_release(smc_metrics *m);

#endif
