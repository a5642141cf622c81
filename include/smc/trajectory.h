/* Advanced tier: what a simulation returns, samples of the cycle
 * (deflection, temperature, phase fractions, heat flows), the kept shapes,
 * the SMP cells' temperature maps, forward sensitivities and the solver's
 * counters; the metrics and the measured-data writer take it. */
#ifndef SMC_TRAJECTORY_H
#define SMC_TRAJECTORY_H

#include <stddef.h>
#include "smc/common.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

/** Temperatures and heat flows at one time (isothermal: the uniform T, no flows). */
typedef struct smc_thermal_sample {
    double T_wire_C, T_smp_min_C, T_smp_mean_C, T_smp_max_C, T_top_C;
    double rubbery_fraction; /* SMP area share with zeta_g < 0.5 */
    double power_W, loss_W, latent_W, stored_J; /* whole strip */
} smc_thermal_sample;

typedef struct smc_sample {
    double t_s, T_C, deflection_mm, kappa_mid_per_mm, xi_mean, zeta_mean;
    double current_A;
    double true_deflection_mm; /* before the measurement effect (= deflection_mm when off) */
    smc_thermal_sample heat;
} smc_sample;

typedef struct smc_solver_stats {
    long steps, res_evals, jac_evals, nonlin_iters, nonlin_fails, err_fails;
    long root_events, breakpoints, mode_changes;
    double wall_s;
} smc_solver_stats;

typedef struct smc_trajectory {
    size_t n;            /* samples */
    smc_sample *s;
    size_t nshape, npts; /* shapes and points per shape */
    double *shape_t, *shape_s, *shape_x, *shape_y; /* shape_x[k*npts + j] */
    smc_solver_stats stats;
    size_t nstates;      /* unknowns of the DAE */
    size_t nsens;        /* forward sensitivities (smc_solve_opts.sens_offsets) */
    double *ddefl_dp;    /* [n * nsens]: d deflection_mm / d parameter j at sample k (k * nsens + j) */
    size_t ncell;        /* SMP cells of the cross-section map */
    double *cell_y, *cell_z, *cell_T; /* cell_T[k*ncell + c] at shape k */
} smc_trajectory;

/** Free a trajectory from smc_solve with its samples, shapes and maps (NULL is a no-op). */
void smc_trajectory_free(smc_trajectory *tr);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
