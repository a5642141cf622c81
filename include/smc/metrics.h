/* Advanced tier: the metrics of a simulated run: per-cycle maximum and
 * settled deflection and the stroke (max - settled), and per-cycle diagnostics (the wire's
 * temperature range, the martensite fraction reached, whether the
 * transformation completed), from the sampled trajectory. */
#ifndef SMC_METRICS_H
#define SMC_METRICS_H

#include "smc/common.h"
#include "smc/protocol.h"
#include "smc/trajectory.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

typedef struct smc_metrics {
    int cycles;
    double max_deflection_mm;     /* over the whole run */
    double settled_deflection_mm; /* at the end of the run */
    double *cycle_max_mm, *cycle_settled_mm, *cycle_stroke_mm; /* [cycles] */
    int periodic_from_cycle;  /* first cycle (1-based) from which every later
                                 stroke changes by less than the tolerance; 0: not
                                 settled within the run (or a single cycle) */
    double limit_stroke_mm;   /* stroke of the last cycle */
    /* per cycle, over its samples [cycles]: the wire's hottest temperature
     * and its coldest after that (what the cooling reached); xi (the wire's
     * section-mean martensite fraction) at its lowest (the austenite reached
     * on heating) and at its highest after that (the martensite recovered on
     * cooling); complete: 1 when xi_min <=
     * SMC_XI_DONE_LO and xi_max >= SMC_XI_DONE_HI, 0 when not, -1 without a
     * wire (xi NAN) */
    double *cycle_wire_T_min_C, *cycle_wire_T_max_C, *cycle_xi_min, *cycle_xi_max;
    int *cycle_complete;
    double wire_T_max_C, smp_T_max_C; /* over the whole run (SMP: its hottest cell) */
} smc_metrics;

/** Thresholds of a complete transformation: the wire's mean martensite
 * fraction down to 0.05 on heating and back up to 0.95 on cooling. */
#define SMC_XI_DONE_LO 0.05
#define SMC_XI_DONE_HI 0.95

/** periodic_tol_mm: the stroke change below which the cycle counts as periodic. */
int smc_metrics_compute(const smc_trajectory *tr, const smc_protocol *pr, double periodic_tol_mm,
                        smc_metrics *m, smc_error *err);
/** Free the per-cycle arrays of m and zero it (m itself is the caller's; NULL is a no-op). */
void smc_metrics_clear(smc_metrics *m);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
