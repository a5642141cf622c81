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
#include "engine/model.h"
#include "smc/trajectory.h"
#include "smc/protocol.h"

#ifdef __cplusplus
extern "C" {
#endif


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

/** Static equilibrium of a model without differential states (elastic beam
 * verification) by Newton with load continuation 0 -> 1 in nsteps; y holds
 * the start and returns the solution. */
int smc_static_solve(smc_model *m, int nsteps, double *y, smc_error *err);

#ifdef __cplusplus
}
#endif

#endif
