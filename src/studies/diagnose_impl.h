/* Private (studies): the diagnosis' candidate table and the helpers its
 * parts and `smc diagnose`'s report share -- a candidate by name, what it
 * does for the gap in words, the parameters behind a fit that is not
 * identifiable, the shrink of the systematic gap and the noise estimate. */
#ifndef SMC_DIAGNOSE_IMPL_H
#define SMC_DIAGNOSE_IMPL_H

#include <stddef.h>
#include "smc/diagnose.h"

#ifdef __cplusplus
extern "C" {
#endif

/** A candidate the diagnosis can switch on: an effect of engine/effects.h (or
 * the nominal refit) with the parameters it fits and their bounds. */
typedef struct smc_diag_param_info {
    const char *key;
    double lo, hi;
    int log_scale;
    int relative;            /* lo, hi are offsets from the nominal value */
} smc_diag_param_info;

typedef struct smc_diag_candidate_info {
    const char *name;        /* effect name of smc_effect_table(), or "nominal_refit" */
    const char *extra_sets;  /* beyond the effect's switch and requirements */
    smc_diag_param_info par[4];
    size_t np;
    int needs_current;       /* driven by the runs' current_A (heat transfer) */
    int on_request;          /* costly: tried only when named in opts.only */
    int evaluate_only;       /* not fitted: evaluated once at the nominal values and the nuisances of
                                nominal_refit (a known load on a 16-element beam, 30-40 nominal runs) */
} smc_diag_candidate_info;

/** The built-in candidates (static, not to be freed); their count into *n. */
const smc_diag_candidate_info *smc_diag_candidate_table(size_t *n);

/** The candidate of d named name ("nominal_refit", "a+b", ...; NULL: none). */
const smc_diag_candidate *smc_diag_find(const smc_diagnosis *d, const char *name);

/** What a candidate of a diagnosis does for the gap (smc_diag_candidate_help). */
enum smc_diag_help {
    SMC_DIAG_HELP_WINNER = 0, /* the answer (d->best) */
    SMC_DIAG_HELP_YES,        /* beats nominal_refit by 10 evidence units, yet is not the answer */
    SMC_DIAG_HELP_BASELINE,   /* nominal_refit beating the nominal model, not the answer */
    SMC_DIAG_HELP_NONE,       /* no help: the text says why */
    SMC_DIAG_HELP_FAILED      /* could not be evaluated (its msg) */
};

/** Candidate i of d in words into why (len > 0): "winner", "helps (...)",
 * "baseline (...)", "no help: fits worse than the nominal refit (...)",
 * "no help: no signature ...", "failed: ...", followed by what qualifies it
 * ("; evaluated only ...", "; effect parameter KEY on its bound",
 * "; identifiable: no (KEY: FLAGS)").  Returns its enum smc_diag_help. */
int smc_diag_candidate_help(const smc_diagnosis *d, size_t i, char *why, size_t len);

/** The parameters behind a fitted candidate's identifiable == 0 into buf
 * (len > 0): "KEY: FLAGS, ..." for each free parameter with fit flags
 * (smc_fit_flags_text; effects_only: only its effect parameters, not the
 * nuisances), or, with none flagged and not effects_only, the condition
 * number and the most correlated pair; "" when identifiable or never fitted.
 * Returns the number of parameters named. */
size_t smc_diag_not_identifiable(const smc_diag_candidate *c, int effects_only, char *buf, size_t len);

/** Shrink of the systematic gap, 100 (1 - g_after / g_before) with
 * g = sqrt(max(rms^2 - noise^2, 0)): noise no model can remove is left out
 * (NAN when the gap before is within the noise). */
double smc_diag_shrink_pct(double rms_before, double rms_after, double noise);

/** Noise of a series from its second differences: their mean square over
 * the lower 95 % (which drops the few kinks of a smooth gap), corrected for
 * the trimming and divided by 6, the variance of a second difference of
 * white noise (mm). */
double smc_diag_noise(const double *y, size_t n);

#ifdef __cplusplus
}
#endif

#endif
