/* IDA glue: consistent initial rates, KLU on the model's fixed sparsity
 * pattern, root events and protocol breakpoints as restarts, output sampling.
 *
 * At t0, at every protocol breakpoint (a jump of T') and at every root event
 * the fibre modes are re-decided (active-set iteration) and consistent rates
 * y' are obtained by one sparse solve: differential rows of F are linear in
 * y', and the algebraic rows give d/dt g = g_y y' + g_t = 0.  IDA is then
 * restarted (IDAReInit) with the previous step size. */
#ifndef SMC_SOLVER_H
#define SMC_SOLVER_H

#include <stddef.h>
#include "smc/common.h"
#include "smc/model.h"
#include "smc/protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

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

typedef struct smc_solve_opts {
    size_t samples;            /* uniform samples over the protocol (>= 2) */
    const double *shape_times; /* extra sample times whose shapes are kept */
    size_t nshape_times;
    const smc_logger *log;     /* event diagnostics at debug level (may be NULL) */
    void (*progress)(void *user, double t_s, double t_end_s); /* per sample (may be NULL) */
    void *progress_user;
    /* forward sensitivities (IDAS) of the state with respect to nsens double
     * fields of the model's parameters, given by offsetof(smc_params, ...),
     * of a kind other than SMC_SENS_NONE (smc_model_param_sens_kind; drive
     * keys through protocol knots built from the parameters) */
    const size_t *sens_offsets;
    size_t nsens;
    /* called at every sample with the full state (may be NULL); user = progress_user */
    void (*on_sample)(void *user, const smc_model *m, double t_s, const double *y, const double *yp);
} smc_solve_opts;

/** Integrate the model over the whole protocol. */
int smc_solve(smc_model *m, const smc_protocol *pr, const smc_solve_opts *o,
              smc_trajectory **out, smc_error *err);
/** Free a trajectory from smc_solve with its samples, shapes and maps (NULL is a no-op). */
void smc_trajectory_free(smc_trajectory *tr);

/** Static equilibrium of a model without differential states (elastic beam
 * verification) by Newton with load continuation 0 -> 1 in nsteps; y holds
 * the start and returns the solution. */
int smc_static_solve(smc_model *m, int nsteps, double *y, smc_error *err);

#ifdef __cplusplus
}
#endif

#endif
