/* Private interface between the parts of the diagnosis: diag_gap.c (drive,
 * model at the data's times, phases, features, gap statistics), diag_fit.c
 * (one candidate fitted with the nuisance constants), diag_rank.c (evidence,
 * ranking, verdict) and diagnose.c (candidate set, stages, held-out check). */
#ifndef SMC_DIAG_PRIVATE_H
#define SMC_DIAG_PRIVATE_H

#include "util/internal.h"

#include <stddef.h>
#include "smc/diagnose.h"
#include "smc/protocol.h"

/* Outputs of one model run at a measured run's n times (caller-owned arrays;
 * T, xi, zeta and phase may be NULL together). y is the true deflection. */
typedef struct smc_diag_eval_out {
    double *y, *T, *xi, *zeta;
    int *phase;
    /* optional forward sensitivities (IDAS) of y to nsens parameters given
     * by offsetof(smc_params, ...): dy[k * nsens + j]; they are of the
     * solver's deflection_mm, so p must have the measurement effect off */
    const size_t *sens_off;
    size_t nsens;
    double *dy;
    /* optional: the solver's per-sample callback (smc_solve_opts.progress) */
    void (*progress)(void *user, double t_s, double t_end_s);
    void *progress_user;
} smc_diag_eval_out;

/* The protocol that drives p against run r (see smc/diagnose.h). */
SMC_INTERNAL int smc_diag_drive(const smc_params *p, const smc_measured *r, smc_protocol **out, smc_error *err);
SMC_INTERNAL int smc_diag_eval(const smc_params *p, const smc_measured *r, smc_diag_eval_out *o, smc_error *err);

SMC_INTERNAL void smc_diag_features(const double *t, const double *y, const double *T, size_t n, double f[SMC_DIAG_NFEAT]);
/* Accumulate one run into g (zero it first), then finish once. */
SMC_INTERNAL void smc_diag_gap_add(smc_diag_gap *g, const double *t, const double *data, const double *model, const double *T,
                      const int *phase, size_t n);
SMC_INTERNAL void smc_diag_gap_finish(smc_diag_gap *g);

#define BIC_SIGNIFICANT 10.0 /* "very strong" evidence (Kass & Raftery 1995) */
#define BIC_CONFIDENT 6.0    /* "strong": margin below this is low confidence */
#define NOISE_FACTOR 1.15    /* explained: the residual RMS within this factor of the noise */
#define MIN_SHRINK_PCT 50.0  /* an effect must remove this share of the systematic gap nominal_refit leaves */

/* Shared state of one diagnosis (diagnose.c fills it). */
typedef struct diag_ctx {
    const smc_params *nominal;
    smc_measured *const *runs; /* training then held-out (spikes replaced) */
    size_t ntrain, nhold, ntot; /* ntot: samples of the training runs */
    double **y_nom;            /* [run] nominal model at the data's times */
    int **phase;               /* [run] nominal phases */
    double **T;                /* [run] nominal drive (wire) temperature */
    double noise_mm, rss_nom;
    double prior_w;            /* weight of a prior row: one prior sd costs prior_w^2 of RSS */
    double *J_nuis;            /* [ntot x nnuis] nominal model's d deflection / d nuisance at nominal_refit */
    size_t nnuis;
    double rms_refit;          /* nominal_refit's RMS once it is fitted (0 before), for the progress lines */
    const smc_diag_opts *o;
} diag_ctx;

/* A fitted parameter into p: a registry key, or a nuisance pseudo-key (an
 * SMA band's shift or width) added to p's values of both of its keys, so p
 * must start from the run's base values (diagnose.c). */
SMC_INTERNAL int smc_diag_set_param(smc_params *p, const char *key, double v, smc_error *err);
/* The registry fields a fitted parameter moves, offsetof(smc_params, ...),
 * and by how much per unit of it (a pseudo-key two, a registry key one):
 * their number, 0 for an unknown key. */
SMC_INTERNAL size_t smc_diag_param_fields(const char *key, size_t off[2], double coef[2]);
/* Fit (or, without parameters, evaluate) one candidate on the training runs:
 * its own parameters with the nuisances held, or (polish) all of them
 * together from cd->x; the outcome in cd (status, msg, x, rss, after, ...). */
SMC_INTERNAL void smc_diag_run_candidate(const diag_ctx *d, smc_diag_candidate *cd, int polish);
/* The fit's objective at cd->x (data rows' RSS + prior rows), NAN when the
 * model fails; the run is counted in cd. */
SMC_INTERNAL double smc_diag_objective(const diag_ctx *d, smc_diag_candidate *cd);
/* The prior rows' part of that objective at cd->x. */
SMC_INTERNAL double smc_diag_prior_cost(const diag_ctx *d, const smc_diag_candidate *cd);
/* The candidate at its fitted x on runs [0, nr): observed deflection into y
 * (all runs' samples in order). */
SMC_INTERNAL int smc_diag_predict(const diag_ctx *d, const smc_diag_candidate *cd, size_t nr, double *y, smc_error *err);
/* The Jacobian of the fit's residual rows (data, then priors) at cd->x in
 * J[row * np + j], for the columns the forward sensitivities give (have[j]
 * set: the free model parameters of kind SMC_SENS_LIVE, when one
 * sensitivity run costs less than the differences it replaces, central ones
 * if central; see smc_diag_sens_pays); the fit takes the others by
 * differences.  hold[j] (NULL: none) leaves column j out. */
SMC_INTERNAL int smc_diag_jacobian(const diag_ctx *d, const smc_diag_candidate *cd, const int *hold, int central,
                                   double *J, int *have, smc_error *err);
/* Is one sensitivity run for k live keys cheaper than the differences it
 * would replace (forward: k runs; central: 2 k)? */
SMC_INTERNAL int smc_diag_sens_pays(size_t k, int central);
/* Evidence, ranking (winner first), verdict, confidence and downgrades. */
SMC_INTERNAL void smc_diag_rank(smc_diagnosis *r, const diag_ctx *d);
/* Does a fit leave a gap beyond the noise on n samples?  Its RSS above the
 * white-noise expectation n noise^2 by more than three standard deviations
 * of a chi-square (sqrt(2 n)); also when the noise is not positive. */
SMC_INTERNAL int smc_diag_gap_beyond_noise(double rss, double n, double noise);
/* Does a candidate's RMS exceed nominal_refit's by more than FITS_WORSE_REL
 * of it (an equal fit, to the solver's noise, is not "worse")? */
#define FITS_WORSE_REL 1e-3
SMC_INTERNAL int smc_diag_fits_worse(double rms, double rms_refit);
/* The ranking on lg at info level, a line per candidate with its help (diag_help.c). */
SMC_INTERNAL void smc_diag_log_ranking(const smc_diagnosis *r, const smc_logger *lg);
/* Largest change of the data's per-cycle maximum deflection over the cycles
 * after the first that model y follows by less than half (mm); the data's
 * stroke into *stroke_mm. */
SMC_INTERNAL double smc_diag_cycle_drift(const diag_ctx *d, const double *y, double *stroke_mm);

#endif
