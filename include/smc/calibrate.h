/* Advanced tier: `smc calibrate`, fit the fibre laws to characterisation
 * data (fit.h on the readers of instrument.h).
 *
 * SMP from DMA (spec sec. 4): storage modulus E'(T) = C_e(zeta_g(T)) with the
 * mixture asked for (smp.mixture reuss or voigt; the caller picks, nothing is
 * switched silently).  Residuals log10(E_model / E'), so every decade weighs
 * the same.  Parameters: u, v, E_g, E_r fitted; T_g from the tan-delta peak
 * (zeta_g depends on u and T_g only through u T_g, so the two cannot both be
 * fitted: freeing T_g is reported as not identifiable); T_h, T_l from the
 * data's temperature range.
 *
 * SMA from isobaric cycles (spec sec. 3): each set is driven through its own
 * temperature path by smc_sma_update_stress, at its mean stress sigma, or,
 * when its stress varies (smc_isobaric.stress_followed: a bias spring), at
 * the stress of each row; it starts in oriented martensite (xi = 1,
 * eps_t = H_cur(sigma) sgn sigma; a followed stress: as its own cooling
 * leaves it, smc_isobaric_simulate_path) when it heats first (austenite
 * when it cools first); the model strain is taken relative
 * to its value at the hottest row, as the data are.  Stress levels (below)
 * count each set at its mean stress.
 * Residuals: model minus measured strain.  Fitted by default:
 *   M_s, M_f, A_s, A_f            unless a DSC run gives them (then held at its values)
 *   C_M, C_A                      with >= 2 stress levels, or a DSC run
 *   H_cur(sigma): H_sat; k_t (>= 2 levels); H_min (>= 3 levels) -- with >= 2
 *                 levels sma.H_model is set to stress (the note says so); with one
 *                 level a constant-H base keeps its law and H is fitted
 *   n1..n4 (multi-starts draw one common level for the four over [0.05, 10])
 * Held at the base config by default: sigma_crit, and E_A, E_M (strain from
 * the hot state sees the moduli only through xi (1/E_M - 1/E_A) sigma, which
 * H_cur absorbs at every stress).  The structure of the data decides this
 * a priori; the fit's own diagnostics (fit.h) flag what it still cannot
 * determine.  opts.fix / opts.free move any listed parameter between the two.
 *
 * A parameter's value and bounds are in its registry unit. */
#ifndef SMC_CALIBRATE_H
#define SMC_CALIBRATE_H

#include <stddef.h>
#include "smc/common.h"
#include "smc/fit.h"
#include "smc/instrument.h"
#include "smc/params.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

#define SMC_CAL_MAX_PARAMS 17
#define SMC_CAL_MAX_SETS 16 /* isobaric data sets in one SMA calibration */

enum smc_cal_role {
    SMC_CAL_FREE = 0,  /* fitted */
    SMC_CAL_FIXED = 1, /* held at the base config's value */
    SMC_CAL_DATA = 2   /* set from the data (range, tan-delta peak, DSC), not fitted */
};

typedef struct smc_cal_param {
    const smc_param_info *info; /* registry entry: key, unit */
    char key[64];               /* "section.key" */
    int role;
    double value;               /* start (free) or the value used */
    double lo, hi;              /* fit bounds */
    int log_scale;
    double spread;              /* multi-start draws (smc_fit_param.spread, .group) */
    int group;
    char note[160];             /* where a held value comes from */
} smc_cal_param;

typedef struct smc_cal_opts {
    int starts;                     /* multi-start runs (>= 1) */
    unsigned long seed;
    int max_iter;                   /* 0: the fit default */
    const char *const *fix;         /* "section.key" held at the base value */
    size_t nfix;
    const char *const *free_keys;   /* "section.key" fitted although held by default */
    size_t nfree;
    const smc_logger *log;
} smc_cal_opts;

/** One start, seed 0, each stage's own iteration limit (max_iter 0: 200 per
 * fit, fewer for the SMA law's exploration on thinned paths), nothing fixed
 * or freed beyond the law's defaults, no logger. */
smc_cal_opts smc_cal_opts_default(void);

typedef struct smc_calibration {
    smc_params params;  /* the base with the fitted and data values in place */
    size_t npar;
    smc_cal_param par[SMC_CAL_MAX_PARAMS];
    smc_fit_result fit; /* indexed like par */
    size_t n;
    double *model;      /* model at the data points: log10 E' (MPa) or strain, sets in order */
    char note[256];     /* a law switch the calibration set, "" if none */
} smc_calibration;

/** Fit the SMP law (with the given enum smc_smp_mixture) to a DMA sweep. */
int smc_calibrate_smp(const smc_params *base, const smc_dma *d, int mixture, const smc_cal_opts *o,
                      smc_calibration *c, smc_error *err);

/** Fit the SMA law to isobaric cycles (nsets >= 1); dsc (may be NULL) gives
 * the zero-stress transformation temperatures. */
int smc_calibrate_sma(const smc_params *base, const smc_isobaric *sets, size_t nsets,
                      const smc_ttemps *dsc, const smc_cal_opts *o, smc_calibration *c,
                      smc_error *err);

/** Free the buffers c owns (fit result, model) and NULL them; c itself is the
 * caller's (NULL is a no-op).  Safe to call again. */
void smc_calibration_clear(smc_calibration *c);

/** Strain along a temperature path at constant stress, relative to the
 * hottest row (the isobaric model above).  strain has n entries. */
int smc_isobaric_simulate(const smc_sma_params *p, double stress_MPa, const double *T_C, size_t n,
                          int heating_first, double *strain, smc_error *err);
/** The same along a stress path, row i at stress_MPa[i] (n entries), for
 * the cycle after an identical one: heating first, the wire starts as this
 * path's own cooling leaves it (the path is run once from oriented
 * martensite at stress_MPa[0], then again from where that ends), not at
 * H_cur of the first row's stress (a spring's stress rises while martensite
 * forms).  A constant path whose cooling completes gives
 * smc_isobaric_simulate's strain to round-off. */
int smc_isobaric_simulate_path(const smc_sma_params *p, const double *stress_MPa, const double *T_C, size_t n,
                               int heating_first, double *strain, smc_error *err);

/** A law against a measured cycle: the model along the file's temperature
 * path at stress_MPa, its strain RMS error and the tangent-construction
 * temperatures of both curves. */
typedef struct smc_isobaric_cmp {
    size_t n;
    double rms_strain;
    smc_ttemps measured, model;
} smc_isobaric_cmp;

/** Fill out with the law p at stress_MPa (MPa) against cycle d (see above).
 * @return SMC_OK; SMC_ENOMEM, an smc_isobaric_simulate error (rms_strain
 *         then NAN), or SMC_EINVAL when d has no samples or either curve's
 *         tangent construction fails */
int smc_isobaric_compare(const smc_sma_params *p, double stress_MPa, const smc_isobaric *d,
                         smc_isobaric_cmp *out, smc_error *err);
/** The same at the test's own stress: d's stress column row by row when
 * d->stress_followed, else its mean (the calibration's model of d). */
int smc_isobaric_compare_test(const smc_sma_params *p, const smc_isobaric *d, smc_isobaric_cmp *out, smc_error *err);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
