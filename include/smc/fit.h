/* Advanced tier: bounded nonlinear least squares (GSL gsl_multifit_nlinear) with
 * multi-start, covariance and identifiability diagnostics.
 *
 * The model is a residual function r(x) of the parameters x in their own
 * units.  Bounded parameters are fitted through a smooth unbounded variable z:
 *   both bounds  x = lo + (hi - lo) (1 + tanh z) / 2   (log_scale: the same on ln x)
 *   lower only   x = lo + exp z,   upper only  x = hi - exp z,   none  x = z
 * so the trust-region solver (Levenberg-Marquardt; Jacobian from the caller's
 * smc_fit_jac_fn where it has a column, else by differences with an absolute
 * step in z) never leaves the box.  Errors are reported in x: the Jacobian of
 * the solver, J_z, is mapped by the chain rule J_x = J_z diag(dz/dx), and
 * Cov(x) = s^2 (J_x^T J_x)^-1 with s^2 = RSS / (n - free) (pseudo-inverse of
 * the column-scaled matrix; directions below SMC_FIT_RCOND are treated as
 * undetermined).
 *
 * A residual function may refuse a point (return a non-zero status, e.g. an
 * inconsistent parameter set): the solver then sees large residuals and
 * steps back; multi-start draws are redrawn until the function accepts them.
 *
 * Nothing here prints or allocates globals.  GSL's default error handler
 * aborts the process on some failures: programs should call
 * gsl_set_error_handler_off() once (smc's main does). */
#ifndef SMC_FIT_H
#define SMC_FIT_H

#include <stddef.h>
#include "smc/common.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

/** Residuals r[0..n-1] at parameters x[0..np-1] (fixed ones included). */
typedef int (*smc_fit_fn)(const double *x, double *r, void *user);

/** Optional Jacobian of the residuals in x: J[i * np + j] = d r_i / d x_j
 *  for the columns j with want[j] set that it can (or, by its cost, wants
 *  to) give, each marked in have[j] (zeroed by the caller); the solver
 *  takes the others by differences, all of them if it returns non-zero.
 *  central: the alternative is central differences (2 residual calls per
 *  column, at the solution for the covariance) rather than forward ones
 *  (1 call, in the iterations). */
typedef int (*smc_fit_jac_fn)(const double *x, const int *want, int central, double *J, int *have, void *user);

typedef struct smc_fit_param {
    const char *name; /* for messages, e.g. "smp.u_per_C" */
    double value;     /* start value (fitted parameters) or the held value */
    double lo, hi;    /* bounds, -INFINITY / INFINITY for none; lo < hi */
    int fixed;        /* held at value */
    int log_scale;    /* map and draw multi-starts on ln x (needs lo > 0, finite bounds) */
    double spread;    /* multi-start draws: Gaussian around the start with this fraction of the
                         mapped bound range as standard deviation (0: SMC_FIT_SPREAD);
                         >= 1: uniform over the bounds, stratified across the starts
                         (one draw per equal-probability slice, Latin-hypercube style) */
    int group;        /* > 0: parameters of one group share their stratified draw (the same
                         quantile of their ranges), e.g. exponents that move together */
} smc_fit_param;

typedef struct smc_fit_opts {
    int starts;          /* solver runs: the given start plus starts-1 draws around it (>= 1) */
    unsigned long seed;  /* of the multi-start draws (gsl_rng_mt19937) */
    int max_iter;        /* per run; 0: 200 */
    double cond_max;     /* cond(J^T J) (column-scaled) above which the fit is flagged; 0: 1e10 */
    const smc_logger *log;
    /* Optional: called with each multi-start draw x (np values, held ones
     * included) to set values that depend on the drawn ones (they are then
     * clipped to their bounds); non-zero rejects the draw. */
    int (*adjust_start)(double *x, void *user);
    int keep;            /* also return the best `keep` runs' solutions (0: 1), e.g. to polish
                            them on more data */
    double fd_step;      /* forward-difference step in z (0: 1e-7, for residuals exact to round-off;
                            residuals from an adaptive time integrator need about 1e-3) */
    double xtol;         /* converged when steps in z fall below this relative size (0: 1e-9) */
    smc_fit_jac_fn jacobian; /* optional (NULL: every column by differences), also for the covariance */
} smc_fit_opts;

/** The options with every default explicit: one start, seed 0, max_iter 200,
 * cond_max 1e10, keep 1, fd_step 1e-7, xtol 1e-9, no logger, no start
 * adjustment, no Jacobian.  (A 0 in max_iter, cond_max, keep, fd_step or
 * xtol still means that default.) */
smc_fit_opts smc_fit_opts_default(void);

/** Per-parameter diagnostics (bit flags). */
enum {
    SMC_FIT_FIXED = 1,        /* held, not fitted */
    SMC_FIT_AT_BOUND = 2,     /* ended on a bound: no standard error */
    SMC_FIT_SE_LARGE = 4,     /* standard error larger than |value| */
    SMC_FIT_UNDETERMINED = 8, /* in a (near) null direction of J: not identifiable */
    SMC_FIT_NO_EFFECT = 16    /* the residuals do not depend on it at all */
};

#define SMC_FIT_RCOND 1e-8 /* singular values below this fraction of the largest are dropped */
#define SMC_FIT_SPREAD 0.15 /* default multi-start spread (see smc_fit_param.spread) */

typedef struct smc_fit_result {
    size_t n, np, nfree;
    double *x;     /* np fitted (or held) values */
    double *se;    /* np standard errors; NAN when fixed, at a bound or undetermined */
    double *corr;  /* np x np correlations (row major); NAN where a se is NAN */
    int *flags;    /* np SMC_FIT_* bits */
    double *r;     /* n residuals at x */
    double rss;    /* sum of squared residuals */
    double rms;    /* sqrt(rss / n) */
    double s;      /* residual standard deviation sqrt(rss / (n - nfree)) */
    double aic;    /* n ln(rss/n) + 2 nfree */
    double cond;   /* condition number of the column-scaled J^T J (INFINITY if singular) */
    int identifiable;      /* no free parameter flagged and cond <= cond_max */
    int starts, converged; /* runs made, runs that met the convergence tests */
    int best_start;        /* 0: the given start */
    int iterations;        /* of the best run */
    size_t ncand;          /* solutions of the best runs, best first (opts.keep of them at most) */
    double *cand_x;        /* ncand x np */
    double *cand_rss;      /* ncand */
} smc_fit_result;

/** Fit np parameters to n residuals.  Fails (SMC_EINVAL) on bad bounds or
 * starts, n <= number of free parameters, or a start the function refuses;
 * SMC_ESOLVER when no run produced finite residuals.  res is owned by the
 * caller: release with smc_fit_result_clear (also after a failure). */
int smc_fit_run(const smc_fit_param *par, size_t np, size_t n, smc_fit_fn fn, void *user,
                const smc_fit_opts *opts, smc_fit_result *res, smc_error *err);

/** Free the arrays res holds and zero it (res itself is the caller's; NULL is a no-op). */
void smc_fit_result_clear(smc_fit_result *res);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
