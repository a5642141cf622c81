/* The diagnosis in words, for its reports: whether each candidate helps
 * and, if not, why; which parameters keep its fit from being identifiable;
 * the ranking as log lines (smc/diagnose.h).  Nothing here changes a
 * result: it reads a finished (or ranked) diagnosis. */
#include "studies/diag.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "smc/fit.h"
#include "studies/fit_impl.h"
#include "studies/diagnose_impl.h"

/* Append to buf (NUL-terminated, len > 0), truncating. */
static void appendf(char *buf, size_t len, const char *fmt, ...) __attribute__((format(printf, 3, 4)));
static void appendf(char *buf, size_t len, const char *fmt, ...)
{
    size_t l = strlen(buf);
    if (l + 1 >= len)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf + l, len - l, fmt, ap);
    va_end(ap);
}

/* ", most correlated A and B (r)": the pair of c's parameters with the
 * largest finite |correlation|, nothing without one. */
static void worst_pair(const smc_diag_candidate *c, char *buf, size_t len)
{
    double best = -1;
    size_t a = 0, b = 0;
    for (size_t j = 0; j < c->np; j++)
        for (size_t l = j + 1; l < c->np; l++) {
            double r = fabs(c->corr[j * c->np + l]);
            if (isfinite(r) && r > best)
                best = r, a = j, b = l;
        }
    if (best >= 0)
        appendf(buf, len, ", most correlated %s and %s (%.3f)", c->key[a], c->key[b], c->corr[a * c->np + b]);
}

size_t smc_diag_not_identifiable(const smc_diag_candidate *c, int effects_only, char *buf, size_t len)
{
    size_t n = 0;
    buf[0] = '\0';
    if (c->status != SMC_OK || c->identifiable)
        return 0;
    for (size_t j = 0; j < c->np; j++) {
        int f = c->flags[j] & ~SMC_FIT_FIXED;
        if (!f || (effects_only && c->nuisance[j]))
            continue;
        char t[160];
        smc_fit_flags_text(f, t, sizeof t);
        appendf(buf, len, "%s%s: %s", n++ ? ", " : "", c->key[j], t);
    }
    if (!n && !effects_only && c->cond > 0) { /* cond 0: never fitted (evaluated only, or no signature) */
        appendf(buf, len, "condition number %.3g", c->cond);
        worst_pair(c, buf, len);
    }
    return n;
}

int smc_diag_fits_worse(double rms, double rms_refit)
{
    return rms > rms_refit * (1 + FITS_WORSE_REL);
}

static int is_refit(const smc_diag_candidate *c)
{
    return !strcmp(c->name, "nominal_refit");
}

/* nominal_refit against the nominal model. */
static int refit_help(const smc_diag_candidate *c, char *why, size_t len)
{
    if (c->delta_bic < -BIC_SIGNIFICANT) {
        snprintf(why, len, "baseline: the nuisance constants alone, %.1f evidence units better than the nominal model",
                 -c->delta_bic);
        return SMC_DIAG_HELP_BASELINE;
    }
    snprintf(why, len, "no help: not %.0f evidence units better than the nominal model (Δ %+.1f)", BIC_SIGNIFICANT,
             c->delta_bic);
    return SMC_DIAG_HELP_NONE;
}

/* An added effect (or pair) against nominal_refit, by the rules of the
 * ranking (diag_rank.c). */
static int effect_help(const smc_diagnosis *d, const smc_diag_candidate *c, char *why, size_t len)
{
    const smc_diag_candidate *refit = smc_diag_find(d, "nominal_refit");
    int have_refit = refit && refit->status == SMC_OK;
    if (have_refit && smc_diag_fits_worse(c->after.rms_mm, refit->after.rms_mm)) {
        snprintf(why, len, "no help: fits worse than the nominal refit (%.4f mm against %.4f mm)", c->after.rms_mm,
                 refit->after.rms_mm);
        return SMC_DIAG_HELP_NONE;
    }
    if (c->not_over_parts) {
        snprintf(why, len, "no help: a pair not down to the noise or not %.0f evidence units better than each of its "
                 "parts", BIC_SIGNIFICANT);
        return SMC_DIAG_HELP_NONE;
    }
    if (!(c->delta_refit < -BIC_SIGNIFICANT)) {
        snprintf(why, len, "no help: not %.0f evidence units better than the nominal refit (Δ %+.1f)", BIC_SIGNIFICANT,
                 c->delta_refit);
        return SMC_DIAG_HELP_NONE;
    }
    if (have_refit && c->shrink_refit_pct < MIN_SHRINK_PCT &&
        smc_diag_gap_beyond_noise(refit->rss, (double)d->before.n, d->noise_mm))
        snprintf(why, len, "helps too little: removes %.0f %% of the gap the nominal refit leaves, %.0f %% needed",
                 c->shrink_refit_pct, MIN_SHRINK_PCT);
    else
        snprintf(why, len, "helps: %.1f evidence units better than the nominal refit, %.0f %% of the gap it leaves "
                 "removed", -c->delta_refit, c->shrink_refit_pct);
    return SMC_DIAG_HELP_YES;
}

/* What qualifies any evaluated candidate's result. */
static void qualify(const smc_diag_candidate *c, char *why, size_t len)
{
    if (c->evaluate_only)
        appendf(why, len, "; evaluated only (at the nominal densities, nuisances re-balanced), not fitted");
    for (size_t j = 0; c->effect_on_bound && j < c->np; j++)
        if (!c->nuisance[j] && (c->flags[j] & SMC_FIT_AT_BOUND))
            appendf(why, len, "; effect parameter %s on its bound (%.4g)", c->key[j], c->x[j]);
    char ni[512];
    smc_diag_not_identifiable(c, 0, ni, sizeof ni);
    if (ni[0])
        appendf(why, len, "; identifiable: no (%s)", ni);
    if (c->discretisation[0])
        appendf(why, len, "; on %s", c->discretisation);
}

int smc_diag_candidate_help(const smc_diagnosis *d, size_t i, char *why, size_t len)
{
    const smc_diag_candidate *c = &d->cand[i];
    int kind;
    if (c->status != SMC_OK) {
        snprintf(why, len, "failed: %s", c->msg);
        return SMC_DIAG_HELP_FAILED;
    }
    if ((int)i == d->best) {
        snprintf(why, len, "winner");
        kind = SMC_DIAG_HELP_WINNER;
    } else if (c->no_signature) {
        snprintf(why, len, "no help: no signature (switching it on hardly moves the model on these runs)");
        kind = SMC_DIAG_HELP_NONE;
    } else {
        kind = is_refit(c) ? refit_help(c, why, len) : effect_help(d, c, why, len);
    }
    qualify(c, why, len);
    return kind;
}

void smc_diag_log_ranking(const smc_diagnosis *r, const smc_logger *lg)
{
    if (!lg || !lg->fn || lg->level < SMC_LOG_INFO)
        return;
    smc_log(lg, SMC_LOG_INFO, "ranking (Δ: evidence against nominal_refit), verdict %s:", smc_diag_verdict_name(r->verdict));
    for (size_t i = 0; i < r->ncand; i++) {
        const smc_diag_candidate *c = &r->cand[i];
        char why[SMC_ERROR_LEN - 128];
        if (smc_diag_candidate_help(r, i, why, sizeof why) == SMC_DIAG_HELP_FAILED)
            smc_log(lg, SMC_LOG_INFO, "  -  %-34s %s", c->name, why);
        else
            smc_log(lg, SMC_LOG_INFO, "%3zu  %-34s rms %.4f mm, Δ %+8.1f: %s", i + 1, c->name, c->after.rms_mm,
                    c->delta_refit, why);
    }
}
