/* The simulation driver: one call from a parameter set to a simulated run,
 * in the manner of GSL's gsl_odeiv2_driver over step/evolve.  It builds the
 * drive (smc/protocol.h) unless the caller gives one, the model, integrates
 * it (SUNDIALS IDAS), applies the measurement chain (effects.measurement:
 * lag filter, scale and offset on what is observed, after the solve) and
 * computes the metrics (smc/metrics.h).  Every simulation of smc goes
 * through it: smc run and smc cycles, the sweeps (threads and MPI), smc
 * synth, the diagnosis and the embedding API (smc/api.h), whose actuator is
 * the simpler interface for a design optimiser.
 *
 *   smc_sim_opts o = smc_sim_opts_default();
 *   smc_result *r;
 *   if (smc_simulate(&p, &o, &r, &err) == SMC_OK)
 *       printf("%g mm\n", r->metrics.max_deflection_mm);
 *   smc_result_free(r);
 *
 * Nothing is global and nothing prints: runs in different threads never
 * interact (each builds its own model and solver workspace). */
#ifndef SMC_SIMULATE_H
#define SMC_SIMULATE_H

#include <stddef.h>
#include "smc/common.h"
#include "smc/metrics.h"
#include "smc/params.h"
#include "smc/protocol.h"
#include "smc/trajectory.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

/** What to simulate beyond the parameter set; start from
 *  smc_sim_opts_default() and change the fields needed. */
typedef struct smc_sim_opts {
    /** uniform samples over the drive; 0 (default): output.samples_per_cycle
     *  times protocol.cycles */
    size_t samples;
    /** extra sample times whose beam shapes the trajectory keeps (s; may be NULL) */
    const double *shape_times;
    size_t nshape_times;
    /** the drive; NULL (default): smc_protocol_alloc of the parameters.  The
     *  caller's stays the caller's and must outlive the result. */
    const smc_protocol *protocol;
    /** the solver's events at debug level (NULL, default: none) */
    const smc_logger *log;
    /** called at every sample (NULL, default: none) */
    void (*progress)(void *user, double t_s, double t_end_s);
    void *progress_user;
    /** IDAS forward sensitivities of the deflection with respect to nsens
     *  double registry keys ("smp.Tg_C"): trajectory->ddefl_dp[k * nsens + j];
     *  SMC_EKEY for an unknown key, SMC_EINVAL for one no sensitivity can
     *  carry (the numerics, the drive's durations, the measurement chain) */
    const char *const *sens_keys;
    size_t nsens;
    /** 1 (default): compute the metrics; 0: leave result->metrics zero (a
     *  drive whose cycles the metrics do not follow, e.g. a measured run's) */
    int metrics;
    /** the stroke change below which a cycle counts as periodic (mm); < 0
     *  (default): cycles.periodic_tol_mm of the parameters */
    double periodic_tol_mm;
} smc_sim_opts;

/** The defaults documented at each field of smc_sim_opts. */
smc_sim_opts smc_sim_opts_default(void);

/** A simulated run (free with smc_result_free). */
typedef struct smc_result {
    smc_trajectory *trajectory; /**< the sampled series, shapes, solver statistics (stats.wall_s: the solve's) */
    smc_metrics metrics;        /**< zero when smc_sim_opts.metrics was 0 */
    const smc_protocol *protocol; /**< the drive it ran: the caller's, or its own */
    smc_protocol *own_protocol;   /**< private: the drive it built (NULL when the caller gave one) */
} smc_result;

/** Simulate p (validated by the caller: smc_config_finish or
 *  smc_params_validate) under o (NULL: the defaults).
 *  @param out receives the result on success (NULL on failure)
 *  @return SMC_OK; SMC_EKEY, SMC_EINVAL (a sensitivity key), SMC_ESOLVER
 *          (with the simulated time reached), SMC_ENUMERIC, SMC_ENOMEM, or
 *          the model's or the drive's error */
int smc_simulate(const smc_params *p, const smc_sim_opts *o, smc_result **out, smc_error *err);

/** Free a result (NULL is ignored). */
void smc_result_free(smc_result *r);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
