/* The decision of the diagnosis: the evidence of every fitted candidate,
 * tempered to the effective sample size of correlated residuals, the
 * ranking, the winner against nominal_refit (the nuisance constants alone),
 * the margin to the best rival explanation, the verdict and its confidence
 * (smc/diagnose.h). */
#include "studies/diag.h"
#include "studies/diagnose_impl.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int usable(const smc_diag_candidate *c)
{
    return c->status == SMC_OK && !c->no_signature;
}

static int is_refit(const smc_diag_candidate *c)
{
    return !strcmp(c->name, "nominal_refit");
}

/* Effective sample size: what the best fit leaves unexplained is correlated
 * (model-form error, coloured noise), and n samples of an AR(1) residual
 * with lag-1 autocorrelation rho carry the information of
 * n (1 - rho) / (1 + rho) independent ones. */
static void effective_samples(smc_diagnosis *r, const diag_ctx *d)
{
    const smc_diag_candidate *best = NULL;
    for (size_t i = 0; i < r->ncand; i++)
        if (usable(&r->cand[i]) && (!best || r->cand[i].rss < best->rss))
            best = &r->cand[i];
    double rho = best ? best->after.lag1 : r->before.lag1;
    rho = isfinite(rho) ? fmin(fmax(rho, 0.0), 0.999) : 0.0;
    r->rho_eff = rho;
    r->n_eff = fmax(2.0, (double)d->ntot * (1 - rho) / (1 + rho));
}

/* -2 ln of the held-out runs' predictive likelihood at the fitted
 * parameters (the same tempered, profiled form; 0 without held-out runs):
 * p(train, held out) = p(train) p(held out | train), so a candidate that
 * only the training run cannot tell from another is told by how it
 * predicts a run at another drive. */
static double holdout_term(const smc_diagnosis *r, double rss_hold)
{
    if (!r->hold_before.n || !(rss_hold > 0))
        return 0;
    double nh = (double)r->hold_before.n, neff = fmax(2.0, nh * (1 - r->rho_eff) / (1 + r->rho_eff));
    return neff * log(rss_hold / nh);
}

/* -2 ln evidence: the tempered Gaussian likelihood profiled over the
 * residual variance, a BIC-type Occam term per fitted parameter, the
 * nuisances' Gaussian priors and the held-out runs' predictive term. */
static double evidence(const smc_diagnosis *r, const diag_ctx *d, const smc_diag_candidate *c)
{
    double n = (double)d->ntot, e = r->n_eff * log(c->rss / n) + holdout_term(r, c->rss_hold);
    for (size_t j = 0; j < c->np; j++) {
        e += log(r->n_eff);
        if (c->nuisance[j]) {
            double z = (c->x[j] - c->prior_mean[j]) / c->prior_sd[j];
            e += z * z;
        }
    }
    return e;
}

/* Do "a+b" and "b" name a common effect? */
static int shares_effect(const char *x, const char *y)
{
    char a[96], *save = NULL;
    snprintf(a, sizeof a, "%s", x);
    for (char *tok = strtok_r(a, "+", &save); tok; tok = strtok_r(NULL, "+", &save)) {
        size_t l = strlen(tok);
        for (const char *s = y; (s = strstr(s, tok)); s += l)
            if ((s == y || s[-1] == '+') && (s[l] == '+' || s[l] == '\0'))
                return 1;
    }
    return 0;
}

const smc_diag_candidate *smc_diag_find(const smc_diagnosis *r, const char *name)
{
    for (size_t i = 0; i < r->ncand; i++)
        if (!strcmp(r->cand[i].name, name))
            return &r->cand[i];
    return NULL;
}

/* A pair must bring the gap to the noise (two causes are named only when
 * together they explain the data: off-model, a second effect's partial gain
 * is model-form error it absorbs) and beat each of its parts significantly;
 * else the simpler one stands. */
static void mark_pairs(smc_diagnosis *r, const diag_ctx *d)
{
    for (size_t i = 0; i < r->ncand; i++) {
        smc_diag_candidate *c = &r->cand[i];
        char a[96], *plus;
        snprintf(a, sizeof a, "%s", c->name);
        if (!(plus = strchr(a, '+')))
            continue;
        *plus = '\0';
        const smc_diag_candidate *pa = smc_diag_find(r, a), *pb = smc_diag_find(r, plus + 1);
        double parts = fmin(pa && usable(pa) ? pa->evidence : INFINITY, pb && usable(pb) ? pb->evidence : INFINITY);
        c->not_over_parts = !(c->evidence < parts - BIC_SIGNIFICANT) || c->after.rms_mm > NOISE_FACTOR * d->noise_mm;
    }
}

static int by_evidence(const void *a, const void *b)
{
    const smc_diag_candidate *x = a, *y = b;
    int fx = x->status != SMC_OK, fy = y->status != SMC_OK;
    if (fx != fy)
        return fx - fy;
    return (x->evidence > y->evidence) - (x->evidence < y->evidence);
}

static void score_all(smc_diagnosis *r, const diag_ctx *d)
{
    effective_samples(r, d);
    double rss_nom_hold = r->hold_before.rms_mm * r->hold_before.rms_mm * (double)r->hold_before.n;
    double n = (double)d->ntot, e_nom = r->n_eff * log(d->rss_nom / n) + holdout_term(r, rss_nom_hold);
    const smc_diag_candidate *refit = smc_diag_find(r, "nominal_refit");
    double rms_refit = refit && refit->status == SMC_OK ? refit->after.rms_mm : r->before.rms_mm;
    for (size_t i = 0; i < r->ncand; i++) {
        smc_diag_candidate *c = &r->cand[i];
        if (c->status != SMC_OK)
            continue;
        c->evidence = evidence(r, d, c);
        c->bic = n * log(c->rss / n) + (double)c->np * log(n);
        c->aic = n * log(c->rss / n) + 2.0 * (double)c->np;
        c->delta_bic = c->evidence - e_nom;
        c->shrink_pct = smc_diag_shrink_pct(r->before.rms_mm, c->after.rms_mm, d->noise_mm);
        c->shrink_refit_pct = smc_diag_shrink_pct(rms_refit, c->after.rms_mm, d->noise_mm);
    }
    double e_refit = refit && refit->status == SMC_OK ? refit->evidence : e_nom;
    for (size_t i = 0; i < r->ncand; i++)
        r->cand[i].delta_refit = r->cand[i].evidence - e_refit;
    mark_pairs(r, d);
    qsort(r->cand, r->ncand, sizeof *r->cand, by_evidence);
}

/* The best added effect (single, or a pair better than its parts). */
static int best_effect(const smc_diagnosis *r)
{
    for (size_t i = 0; i < r->ncand; i++)
        if (usable(&r->cand[i]) && !is_refit(&r->cand[i]) && !r->cand[i].not_over_parts)
            return (int)i;
    return -1;
}

/* The best-ranked explanation that shares no effect with the winner. */
static int best_rival(const smc_diagnosis *r, int w)
{
    for (size_t i = 0; i < r->ncand; i++)
        if ((int)i != w && usable(&r->cand[i]) && !r->cand[i].not_over_parts &&
            !shares_effect(r->cand[w].name, r->cand[i].name))
            return (int)i;
    return -1;
}

static void add_reason(smc_diagnosis *r, const char *why)
{
    size_t l = strlen(r->downgrade);
    snprintf(r->downgrade + l, sizeof r->downgrade - l, "%s%s", l ? "; " : "", why);
}

/* Move the winner to rank 0 (ranking[0] is the winner), keeping the order of the rest. */
static void winner_first(smc_diagnosis *r)
{
    if (r->best <= 0)
        return;
    smc_diag_candidate w = r->cand[r->best];
    memmove(r->cand + 1, r->cand, (size_t)r->best * sizeof *r->cand);
    r->cand[0] = w;
    if (r->rival >= 0 && r->rival < r->best)
        r->rival++;
    r->best = 0;
}

int smc_diag_gap_beyond_noise(double rss, double n, double noise)
{
    double s2 = noise * noise;
    return !(s2 > 0) || rss / s2 - n > 3 * sqrt(2 * n);
}

/* Does nominal_refit leave a gap beyond the noise on the training runs? */
static int refit_gap_significant(const smc_diagnosis *r, const diag_ctx *d)
{
    const smc_diag_candidate *refit = smc_diag_find(r, "nominal_refit");
    return !refit || !usable(refit) || smc_diag_gap_beyond_noise(refit->rss, (double)d->ntot, d->noise_mm);
}

/* The share guard is against an effect that absorbs model-form error: where
 * nominal_refit leaves no significant gap there is none to absorb (its
 * "half of the gap" would be half of the noise), and the evidence (with the
 * held-out runs) decides alone. */
static int winner(const smc_diagnosis *r, const diag_ctx *d)
{
    int e = best_effect(r);
    const smc_diag_candidate *c = e >= 0 ? &r->cand[e] : NULL;
    int share_ok = c && (c->shrink_refit_pct >= MIN_SHRINK_PCT || !refit_gap_significant(r, d));
    if (c && c->delta_refit < -BIC_SIGNIFICANT && share_ok)
        return e;
    if (c && c->delta_refit < -BIC_SIGNIFICANT)
        return -1; /* an effect matters beyond the nuisances but explains too little: no winner */
    for (size_t i = 0; i < r->ncand; i++)
        if (is_refit(&r->cand[i]) && usable(&r->cand[i]) && r->cand[i].delta_bic < -BIC_SIGNIFICANT)
            return (int)i;
    return -1;
}

void smc_diag_rank(smc_diagnosis *r, const diag_ctx *d)
{
    score_all(r, d);
    r->best = r->rival = -1;
    r->margin_bic = NAN;
    r->low_confidence = 0;
    r->confidence = "low";
    r->downgrade[0] = '\0';
    r->verdict = SMC_DIAG_UNEXPLAINED;
    if (r->before.rms_mm <= NOISE_FACTOR * d->noise_mm) {
        r->verdict = SMC_DIAG_NO_GAP;
        return;
    }
    int w = winner(r, d);
    if (w < 0)
        return;
    const smc_diag_candidate *c = &r->cand[w];
    if (c->after.rms_mm <= NOISE_FACTOR * d->noise_mm && c->after.lag1 < 3.0 / sqrt((double)c->after.n))
        r->verdict = SMC_DIAG_EXPLAINED;
    else if (c->shrink_pct >= 50.0)
        r->verdict = SMC_DIAG_PARTLY;
    else
        return;
    r->best = w;
    r->rival = best_rival(r, w);
    r->margin_bic = r->rival >= 0 ? r->cand[r->rival].evidence - c->evidence : INFINITY;
    r->low_confidence = r->margin_bic < BIC_CONFIDENT;
    if (r->low_confidence)
        add_reason(r, "small margin to the best rival");
    if (c->effect_on_bound)
        add_reason(r, "a fitted effect parameter sits on its bound");
    if (r->downgrade[0] && r->verdict == SMC_DIAG_EXPLAINED)
        r->verdict = SMC_DIAG_PARTLY;
    r->confidence = r->low_confidence ? "low" : (r->downgrade[0] || r->margin_bic < BIC_SIGNIFICANT ? "medium" : "high");
    winner_first(r);
}

/* Cycle boundaries of a run: the upward crossings of the mid temperature. */
static size_t cycle_starts(const double *T, size_t n, size_t *start, size_t max)
{
    double lo = INFINITY, hi = -INFINITY;
    for (size_t k = 0; k < n; k++)
        lo = fmin(lo, T[k]), hi = fmax(hi, T[k]);
    size_t m = 0;
    start[m++] = 0;
    for (size_t k = 1; k < n && m < max; k++)
        if (T[k - 1] < 0.5 * (lo + hi) && T[k] >= 0.5 * (lo + hi) && k > start[m - 1] + 2)
            start[m++] = k;
    if (m > 1 && start[1] < 3) /* a run that starts hot: its first crossing is no cycle */
        start[1] = 0, m--;
    return m;
}

/* The maximum over [a, b) of y smoothed over 5 samples. */
static double cycle_max(const double *y, size_t a, size_t b)
{
    double ymax = -INFINITY;
    for (size_t k = a; k < b; k++) {
        size_t lo = k >= a + 2 ? k - 2 : a, hi = k + 2 < b ? k + 2 : b - 1;
        double s = 0;
        for (size_t j = lo; j <= hi; j++)
            s += y[j];
        ymax = fmax(ymax, s / (double)(hi - lo + 1));
    }
    return ymax;
}

double smc_diag_cycle_drift(const diag_ctx *d, const double *y, double *stroke_mm)
{
    double drift = 0, lo = INFINITY, hi = -INFINITY;
    size_t off = 0;
    for (size_t i = 0; i < d->ntrain; i++) {
        const smc_measured *r = d->runs[i];
        size_t st[65], m = cycle_starts(d->T[i], r->n, st, 64);
        st[m] = r->n;
        double d2 = NAN, m2 = NAN; /* the second cycle's maxima: data, model */
        for (size_t c = 1; c < m; c++) { /* the cycles after the first */
            double dm = cycle_max(r->deflection_mm, st[c], st[c + 1]), mm = cycle_max(y + off, st[c], st[c + 1]);
            if (c == 1)
                d2 = dm, m2 = mm;
            double dd = dm - d2, dmod = mm - m2;
            if (fabs(dd - dmod) > 0.5 * fabs(dd)) /* the model follows less than half of it */
                drift = fmax(drift, fabs(dd));
        }
        for (size_t k = 0; k < r->n; k++)
            lo = fmin(lo, r->deflection_mm[k]), hi = fmax(hi, r->deflection_mm[k]);
        off += r->n;
    }
    *stroke_mm = hi - lo;
    return drift;
}
