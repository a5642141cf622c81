/* Advanced tier: the sim-to-real gap diagnosis (`smc diagnose`): where in
 * the cycle a nominal model and measured runs part, which switchable effect
 * (`smc effects` lists them) explains the gap, and how
 * far the gap shrinks once that effect is switched on and fitted.
 *
 * Drive: each run drives the model as a user would: an isothermal model
 * follows the run's temperature_C column as its uniform temperature (knots
 * thinned to 0.02 degC), a heat-transfer model its current_A column; a run
 * without the column uses the config's protocol.  A run's "# set" lines apply
 * on top of the nominal parameters.
 *
 * Where: the nominal model's residual (model - data, at the data's times) is
 * split by cycle phase, classified from the model's own temperature,
 * martensite fraction and glassy fraction at each sample, and by feature
 * (max and settled deflection, rise and fall time, onset temperature).
 *
 * Which: the nuisance constants (T_g within 30 degC, the SMA reverse and
 * forward bands shifted within 15 degC, Gaussian priors of 15 and 6 degC)
 * are fitted alone first (nominal_refit, which names no added effect), then
 * with every candidate (smc/fit.h: gsl_multifit_nlinear with multi-start):
 * its own parameters with the nuisances held at nominal_refit's values, and
 * for the three best a joint polish, so that a mismatch of the nominal
 * constants (or of the kinetics law) is shared by all candidates.  Each
 * candidate runs on the discretisation its physics needs (distributed loads:
 * 16 elements, evaluated once at the nominal densities with the nuisances
 * re-balanced by Gauss-Newton steps on the nominal model's Jacobian; heat
 * transfer: a 20 x 8 cell grid).  Evidence: -2 ln of a Gaussian likelihood
 * tempered to the effective sample size n (1 - rho) / (1 + rho) (rho: lag-1
 * autocorrelation of the best fit's residual), plus ln n_eff per parameter
 * and the nuisance priors.  An added effect wins when it beats nominal_refit
 * by 10 and removes half the systematic gap nominal_refit leaves; else
 * nominal_refit when it beats the nominal model by 10; else "unexplained".
 * Pairs of the three best effects are tried when no single one reaches the
 * noise, and a pair must beat both of its parts by 10.  The margin is taken
 * to the best candidate sharing no effect with the winner.  "explained":
 * the winner leaves an RMS within 1.15x the noise and no structure;
 * "partly explained": it removes at least half of the nominal model's
 * systematic gap (smc_diag_shrink_pct); the verdict is downgraded (explained
 * -> partly) for a small margin, an effect parameter on its bound or a
 * held-out failure, and becomes "unexplained" when the winner's per-cycle
 * error of the maximum drifts over the cycles after the first by more than
 * 5 % of the stroke (and 3 noise sd): a cycle-to-cycle change no candidate
 * follows.  The noise is estimated from the data itself (second differences
 * of data less the nominal model, smc_diag_noise); samples further than 6
 * noise sd from their neighbours' mean are replaced by it (spikes).
 *
 * Held out: the winner's fitted parameters predict the held-out runs
 * unchanged; a gain that does not transfer (held-out shrink below half the
 * training shrink) is flagged and lowers the confidence.
 *
 * Thread-safe: no globals; candidates run in parallel on opts.threads. */
#ifndef SMC_DIAGNOSE_H
#define SMC_DIAGNOSE_H

#include <stddef.h>
#include "smc/common.h"
#include "smc/measured.h"
#include "smc/params.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

enum smc_diag_phase {
    SMC_PH_HEAT_BELOW_AS = 0, /* heating, no SMA transformation yet */
    SMC_PH_SMA_REVERSE,       /* martensite -> austenite */
    SMC_PH_HOT_HOLD,          /* hot, nothing transforming */
    SMC_PH_COOL_ABOVE_MS,     /* cooling, no SMA transformation yet */
    SMC_PH_SMA_FORWARD,       /* austenite -> martensite */
    SMC_PH_GLASS_TRANSITION,  /* the SMP freezes (cooling) below the SMA bands */
    SMC_PH_COLD_SETTLE,       /* cold, nothing changing */
    SMC_DIAG_NPHASE
};

enum smc_diag_feature {
    SMC_FT_MAX = 0,     /* max deflection (mm) */
    SMC_FT_SETTLED,     /* deflection at the end of the run (mm) */
    SMC_FT_RISE,        /* time of the first 50 % crossing of the max (s) */
    SMC_FT_FALL,        /* time after the max at which the deflection falls half-way to settled (s) */
    SMC_FT_ONSET,       /* drive temperature at 10 % of the max (degC) */
    SMC_DIAG_NFEAT
};

/** Name of an enum smc_diag_phase ("heating_below_As", ...; "?" out of range). */
const char *smc_diag_phase_name(int phase);
/** Name of an enum smc_diag_feature ("max_deflection_mm", ...; "?" out of range). */
const char *smc_diag_feature_name(int feat);

/** A gap between model and data over a set of runs. */
typedef struct smc_diag_gap {
    size_t n, nruns;         /* samples, runs */
    double rms_mm, bias_mm;  /* bias = mean(model - data) */
    double lag1;             /* lag-1 autocorrelation of model - data (white noise: 0 +- 1/sqrt(n)) */
    size_t ph_n[SMC_DIAG_NPHASE];
    double ph_bias_mm[SMC_DIAG_NPHASE], ph_rms_mm[SMC_DIAG_NPHASE];
    double ph_share[SMC_DIAG_NPHASE]; /* share of the total squared error */
    int dominant_phase;
    /* features: mean over runs of model and data, RMS over runs of the error,
     * and that error relative to its scale (max deflection, run duration,
     * drive temperature span) */
    double ft_model[SMC_DIAG_NFEAT], ft_data[SMC_DIAG_NFEAT], ft_err[SMC_DIAG_NFEAT], ft_rel[SMC_DIAG_NFEAT];
    int dominant_feature;
} smc_diag_gap;

#define SMC_DIAG_MAX_PAR 12

typedef struct smc_diag_candidate {
    char name[96];           /* effect name, "nominal_refit", or "a+b" for a pair */
    char sets[512];          /* switch settings applied, space separated key=value */
    int status;              /* SMC_OK, or why it could not be evaluated (msg) */
    char msg[256];
    int no_signature;        /* switching it on moves the model less than 0.05 mm anywhere */
    size_t np;
    char key[SMC_DIAG_MAX_PAR][64];
    double x[SMC_DIAG_MAX_PAR], se[SMC_DIAG_MAX_PAR], lo[SMC_DIAG_MAX_PAR], hi[SMC_DIAG_MAX_PAR];
    int flags[SMC_DIAG_MAX_PAR];               /* SMC_FIT_* */
    int nuisance[SMC_DIAG_MAX_PAR];            /* 1: a nuisance constant (shared by every candidate, Gaussian prior) */
    double prior_sd[SMC_DIAG_MAX_PAR], prior_mean[SMC_DIAG_MAX_PAR]; /* nuisance priors */
    double corr[SMC_DIAG_MAX_PAR * SMC_DIAG_MAX_PAR];
    double cond;
    int identifiable;
    double rss, aic, bic, delta_bic;           /* raw BIC (independent samples); delta against the nominal model */
    double evidence;                           /* -2 ln(evidence), tempered to the effective sample size,
                                                  with the held-out runs' predictive term */
    double rss_hold;                           /* held-out runs' RSS at x, parameters unchanged (0 without) */
    double delta_refit;                        /* evidence against nominal_refit (the nuisance constants alone) */
    double shrink_refit_pct;                   /* of nominal_refit's systematic gap */
    int effect_on_bound;                       /* an effect parameter (not a nuisance) ended on its bound */
    int evaluate_only;                         /* evaluated once at the nominal values, not fitted */
    int polished;                              /* a finalist: nuisances re-fitted with its own parameters */
    int costly;                                /* a run costs 10-40 nominal runs: never polished */
    int not_over_parts;                        /* a pair no better than its better part: never the winner */
    char discretisation[160];                  /* numerical settings its physics needs, beyond the nominal's */
    double shrink_pct;                         /* of the systematic gap, smc_diag_shrink_pct */
    smc_diag_gap after;
    long model_runs;
    double wall_s;
} smc_diag_candidate;

/** One run's series, for plots: data, nominal and corrected (the winner,
 * NAN when there is none) at the data's times, the drive temperature and
 * the nominal model's phase. */
typedef struct smc_diag_series {
    char path[SMC_PATH_LEN];
    size_t n;
    double *t_s, *data_mm, *nominal_mm, *corrected_mm, *T_C;
    int *phase;
} smc_diag_series;

enum smc_diag_verdict {
    SMC_DIAG_EXPLAINED = 0,   /* the winner leaves only noise */
    SMC_DIAG_PARTLY = 1,      /* the winner removes at least half the systematic gap */
    SMC_DIAG_UNEXPLAINED = 2, /* no candidate does: no winner */
    SMC_DIAG_NO_GAP = 3       /* the nominal model is already within the noise */
};
/** Name of an enum smc_diag_verdict ("explained", "partly explained", ...;
 * "?" out of range). */
const char *smc_diag_verdict_name(int verdict);

typedef struct smc_diagnosis {
    size_t ntrain, nhold;
    double noise_mm;            /* estimated from the data */
    smc_diag_gap before;        /* nominal model on the training runs */
    size_t ncand;
    smc_diag_candidate *cand;   /* ranked: best BIC first, failed ones last */
    int best;                   /* index into cand of the winner, -1 when unexplained */
    int verdict;                /* enum smc_diag_verdict */
    double margin_bic;          /* evidence of the best rival explanation minus the winner's (confidence) */
    int low_confidence;         /* margin_bic < 6 */
    int rival;                  /* index into cand of that rival (-1: none) */
    double n_eff;               /* effective sample size of the evidence (lag-1 autocorrelation of the best fit) */
    double rho_eff;             /* that autocorrelation */
    const char *confidence;     /* "high", "medium", "low" (static text) */
    char downgrade[256];        /* why the verdict is weaker than the fit alone says ("" none) */
    size_t noutliers;           /* samples replaced by their neighbours' mean (spikes above 6 sigma) */
    double cycle_drift_mm;      /* the winner's largest cycle-to-cycle drift of its per-cycle error */
    int cycle_drift;            /* that drift exceeds what any candidate follows: unexplained */
    /* held out: nominal and the winner (or, when unexplained, the top ranked) */
    smc_diag_gap hold_before, hold_after;
    double hold_shrink_pct, hold_noise_mm;
    int hold_not_transferred;   /* held-out shrink < half the training shrink */
    smc_diag_series *series;    /* ntrain + nhold, training first */
    double wall_s;
} smc_diagnosis;

typedef struct smc_diag_opts {
    int starts;              /* multi-starts per fit (0: 3) */
    int max_iter;            /* per fit run (0: 30) */
    int threads;             /* candidates in parallel (0: 1) */
    unsigned long seed;
    int no_pairs;            /* 1: single candidates only */
    const char *only;        /* comma-separated candidate names to try (NULL: all) */
    const smc_logger *log;   /* progress lines at info level (one per candidate, the ranking at the end) */
    double progress_s;       /* while a candidate runs, a line on log at least this often (0: 10 s; < 0: none) */
} smc_diag_opts;

/** The options smc_diagnose uses for opts == NULL: 2 starts, 15 iterations
 * per fit, 1 thread, seed 0, pairs tried, every candidate, no logger, a
 * progress line every 10 s.  (A 0 in starts, max_iter, threads or
 * progress_s still means that default.) */
smc_diag_opts smc_diag_opts_default(void);

/** Diagnose the gap of the nominal model p on the training runs (ntrain >= 1),
 * and check the winner on the held-out runs (nhold >= 0). */
int smc_diagnose(const smc_params *p, smc_measured *const *train, size_t ntrain, smc_measured *const *hold,
                 size_t nhold, const smc_diag_opts *opts, smc_diagnosis **out, smc_error *err);
/** Free a diagnosis from smc_diagnose with its candidates and series (NULL is a no-op). */
void smc_diagnosis_free(smc_diagnosis *d);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
