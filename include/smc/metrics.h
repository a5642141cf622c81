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
} smc_metrics;

int smc_metrics_compute(const smc_trajectory *tr, const smc_protocol *pr, smc_metrics *m,
                        smc_error *err);
void smc_metrics_release(smc_metrics *m);

#endif
