/* Calibration of the SMP law to DMA data and of the SMA law to isobaric
 * cycles (calibrate.h). */
#include "smc/calibrate.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "smc/config.h"
#include "util/config_impl.h"
#include "smc/sma.h"
#include "engine/sma_impl.h"
#include "smc/smp.h"
#include "engine/smp_impl.h"
#include "studies/instrument_impl.h"
#include "util/internal.h"

#define LEVEL_TOL_MPa 5.0 /* sets whose mean stresses differ less are one stress level */
#define TEMP_BOX_C 60.0   /* SMA temperatures: fit bounds around the tangent-construction start */
#define TEMP_SPREAD 0.05  /* and multi-start spread (of the 120 degC box) */
#define THIN_C 1.5        /* multi-start stage: rows at least this far apart in temperature */
#define EXPLORE_ITER 60   /* and its iteration limit per start (the polish has the fit default) */
#define POLISH_KEEP 3     /* distinct solutions of the exploration polished on the full data */

/* ---- the parameter list ----------------------------------------------------- */

static double *field(smc_params *p, const smc_param_info *info)
{
    return (double *)((char *)p + info->offset);
}

/* One parameter of a calibration: role, start or held value, bounds (clipped
 * to the registry's), mapping, multi-start spread and a note. */
typedef struct pdef {
    const char *key;
    int role;
    double value, lo, hi;
    int log_scale;
    double spread;
    const char *note;
    int group;
} pdef;

static void add_param(smc_calibration *c, pdef d)
{
    smc_cal_param *q = &c->par[c->npar++];
    q->info = smc_param_find(d.key, NULL);
    snprintf(q->key, sizeof q->key, "%s", d.key);
    q->role = d.role;
    q->lo = fmax(d.lo, q->info->min);
    q->hi = fmin(d.hi, q->info->max);
    q->value = fmin(fmax(d.value, q->lo), q->hi);
    q->log_scale = d.log_scale && q->lo > 0;
    q->spread = d.spread;
    q->group = d.group;
    snprintf(q->note, sizeof q->note, "%s", d.note ? d.note : "");
}

static double base_value(const smc_params *base, const smc_cal_param *q)
{
    return *field((smc_params *)base, q->info);
}

/* Index of key among c's parameters, or an SMC_EKEY error naming opt. */
static int find_param(const smc_calibration *c, const char *key, const char *opt, const char *law,
                      size_t *idx, smc_error *err)
{
    const char *names[SMC_CAL_MAX_PARAMS];
    char list[SMC_CAL_MAX_PARAMS * 24] = "";
    for (size_t j = 0; j < c->npar; j++) {
        if (!strcmp(c->par[j].key, key)) {
            *idx = j;
            return SMC_OK;
        }
        names[j] = c->par[j].key;
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", j ? ", " : "", names[j]);
    }
    int near = smc_config_nearest(key, names, c->npar);
    return smc_error_set(err, SMC_EKEY, "%s %s: not a parameter of the %s calibration%s%s%s (parameters: %s)", opt,
                         key, law, near >= 0 ? "; did you mean " : "", near >= 0 ? names[near] : "",
                         near >= 0 ? "?" : "", list);
}

/* opts.fix holds listed parameters at the base value; opts.free fits them. */
static int apply_roles(smc_calibration *c, const smc_params *base, const smc_cal_opts *o, const char *law,
                       smc_error *err)
{
    size_t j;
    int rc = SMC_OK;
    for (size_t i = 0; i < o->nfix; i++) {
        SMC_TRY(find_param(c, o->fix[i], "--fix", law, &j, err));
        c->par[j].role = SMC_CAL_FIXED;
        c->par[j].value = base_value(base, &c->par[j]);
        snprintf(c->par[j].note, sizeof c->par[j].note, "at the base config's value (--fix)");
    }
    for (size_t i = 0; i < o->nfree; i++) {
        SMC_TRY(find_param(c, o->free_keys[i], "--free", law, &j, err));
        for (size_t k = 0; k < o->nfix; k++)
            SMC_CHECK(strcmp(o->fix[k], o->free_keys[i]), err, SMC_EINVAL, "%s is given to both --fix and --free",
                      o->free_keys[i]);
        c->par[j].role = SMC_CAL_FREE;
        c->par[j].value = fmin(fmax(c->par[j].value, c->par[j].lo), c->par[j].hi);
        snprintf(c->par[j].note, sizeof c->par[j].note, "fitted (--free)");
    }
done:
    return rc;
}

/* ---- the generic fit of a calibration ----------------------------------------- */

typedef struct cal_ctx cal_ctx;

struct cal_ctx {
    smc_params p;                 /* working parameter set */
    const smc_calibration *c;
    int (*predict)(cal_ctx *k, double *m); /* model values at the data points */
    int (*feasible)(const smc_params *p);   /* may the law be evaluated at p? */
    const void *data;
    size_t nsets, n;
    const double *obs;            /* observations at the data points */
    int (*adjust)(double *x, void *user); /* multi-start draws (fit.h), may be NULL */
    double band_t[4];             /* SMA: zero-stress tangent temperatures M_s, M_f, A_s, A_f */
    int keep;                     /* solutions to keep for a polish (fit.h) */
};

static int cal_residuals(const double *x, double *r, void *user)
{
    cal_ctx *k = user;
    for (size_t j = 0; j < k->c->npar; j++)
        *field(&k->p, k->c->par[j].info) = x[j];
    if (!k->feasible(&k->p))
        return SMC_EINVAL; /* e.g. M_f above M_s: the fit steps back */
    int rc = k->predict(k, r);
    for (size_t i = 0; rc == SMC_OK && i < k->n; i++)
        r[i] -= k->obs[i];
    return rc;
}

static size_t count_free(const smc_calibration *c, char *list, size_t len)
{
    size_t nfree = 0;
    list[0] = '\0';
    for (size_t j = 0; j < c->npar; j++)
        if (c->par[j].role == SMC_CAL_FREE) {
            size_t l = strlen(list);
            snprintf(list + l, len - l, "%s%s", nfree ? ", " : "", c->par[j].key);
            nfree++;
        }
    return nfree;
}

/* Values of every role into c->params (held and data values before the fit). */
static void place_values(smc_calibration *c, const double *x)
{
    for (size_t j = 0; j < c->npar; j++) {
        c->par[j].value = x ? x[j] : c->par[j].value;
        *field(&c->params, c->par[j].info) = c->par[j].value;
    }
}

/* Enough data rows for the free parameters? */
static int check_count(const smc_calibration *c, size_t n, const char *what, smc_error *err)
{
    char list[SMC_CAL_MAX_PARAMS * 24];
    size_t nfree = count_free(c, list, sizeof list);
    if (n <= nfree)
        return smc_error_set(err, SMC_EINVAL, "%s: %zu data rows for %zu fitted parameters (%s): need at least %zu",
                             what, n, nfree, list, nfree + 1);
    return SMC_OK;
}

/* Fit from the current values of c->par; replaces an earlier result. */
static int cal_run(smc_calibration *c, cal_ctx *k, const smc_cal_opts *o, smc_error *err)
{
    smc_fit_param fp[SMC_CAL_MAX_PARAMS];
    smc_calibration_clear(c);
    for (size_t j = 0; j < c->npar; j++)
        fp[j] = (smc_fit_param){c->par[j].key, c->par[j].value, c->par[j].lo, c->par[j].hi,
                                c->par[j].role != SMC_CAL_FREE, c->par[j].log_scale, c->par[j].spread,
                                c->par[j].group};
    place_values(c, NULL);
    k->p = c->params;
    k->c = c;
    smc_fit_opts fo = smc_fit_opts_default();
    fo.starts = o->starts;
    fo.seed = o->seed;
    fo.max_iter = o->max_iter;
    fo.log = o->log;
    fo.adjust_start = k->adjust;
    fo.keep = k->keep;
    int rc = SMC_OK;
    SMC_TRY(smc_fit_run(fp, c->npar, k->n, cal_residuals, k, &fo, &c->fit, err));
    place_values(c, c->fit.x);
    c->n = k->n;
    SMC_TRY(smc_alloc(&c->model, k->n, sizeof *c->model, err, "calibration"));
    for (size_t i = 0; i < k->n; i++)
        c->model[i] = c->fit.r[i] + k->obs[i];
    rc = smc_params_validate(&c->params, err);
done:
    return rc;
}

void smc_calibration_clear(smc_calibration *c)
{
    if (!c)
        return;
    smc_fit_result_clear(&c->fit);
    free(c->model);
    c->model = NULL;
}

static void cal_init(smc_calibration *c, const smc_params *base)
{
    memset(c, 0, sizeof *c);
    c->params = *base;
}

/* ---- SMP from DMA ------------------------------------------------------------------ */

static void range(const double *v, size_t n, double *lo, double *hi)
{
    *lo = *hi = v[0];
    for (size_t i = 1; i < n; i++) {
        *lo = fmin(*lo, v[i]);
        *hi = fmax(*hi, v[i]);
    }
}

/* Temperature where log10 E' first falls below the middle of its range. */
static double half_point(const smc_dma *d, double Elo, double Ehi)
{
    double mid = 0.5 * (log10(Elo) + log10(Ehi));
    for (size_t i = 1; i < d->n; i++)
        if (log10(d->storage_MPa[i]) <= mid && log10(d->storage_MPa[i - 1]) > mid)
            return d->T_C[i];
    return d->T_C[d->n / 2];
}

static int smp_feasible(const smc_params *p)
{
    return smc_params_validate(p, NULL) == SMC_OK;
}

static int smp_predict(cal_ctx *k, double *m)
{
    const smc_dma *d = k->data;
    for (size_t i = 0; i < d->n; i++)
        m[i] = log10(smc_smp_modulus(&k->p.smp, smc_smp_zeta(&k->p.smp, d->T_C[i])));
    return SMC_OK;
}

static void smp_setup(smc_calibration *c, const smc_params *base, const smc_dma *d)
{
    double Tlo, Thi, Elo, Ehi, Tg, peak;
    range(d->T_C, d->n, &Tlo, &Thi);
    range(d->storage_MPa, d->n, &Elo, &Ehi);
    int has_tg = smc_dma_tan_delta_peak(d, &Tg, &peak, NULL) == SMC_OK;
    Tg = has_tg ? Tg : base->smp.Tg_C;
    /* zeta_g = 1/2 near u T_g / v: start the transition where E' halves in log */
    double v0 = 0.15, u0 = Tg > 0 ? v0 * half_point(d, Elo, Ehi) / Tg : base->smp.u_per_C;
    add_param(c, (pdef){"smp.u_per_C", SMC_CAL_FREE, u0, 1e-4, 10, 1, 0, NULL, 0});
    add_param(c, (pdef){"smp.v_per_C", SMC_CAL_FREE, v0, 1e-3, 5, 1, 0, NULL, 0});
    add_param(c, (pdef){"smp.Tg_C", has_tg ? SMC_CAL_DATA : SMC_CAL_FIXED, Tg, Tlo, Thi, 0, 0,
                        has_tg ? "tan delta peak (zeta_g sees u and T_g only as u T_g)"
                               : "at the base config's value: the file has no tan delta", 0});
    add_param(c, (pdef){"smp.Th_C", SMC_CAL_DATA, Thi, Tlo + 1, Thi + 50, 0, 0, "highest temperature of the data", 0});
    add_param(c, (pdef){"smp.Tl_C", SMC_CAL_DATA, Tlo, Tlo - 50, Thi - 1, 0, 0, "lowest temperature of the data", 0});
    add_param(c, (pdef){"smp.E_g_MPa", SMC_CAL_FREE, Ehi, Ehi / 10, Ehi * 10, 1, 0, NULL, 0});
    add_param(c, (pdef){"smp.E_r_MPa", SMC_CAL_FREE, Elo, Elo / 10, Elo * 10, 1, 0, NULL, 0});
}

int smc_calibrate_smp(const smc_params *base, const smc_dma *d, int mixture, const smc_cal_opts *o,
                      smc_calibration *c, smc_error *err)
{
    cal_ctx k = {.predict = smp_predict, .feasible = smp_feasible, .data = d, .nsets = 1, .n = d->n};
    double *obs = NULL;
    int rc = SMC_OK;
    cal_init(c, base);
    c->params.smp.mixture = mixture;
    smp_setup(c, base, d);
    SMC_TRY(apply_roles(c, base, o, "smp", err));
    SMC_TRY(smc_alloc(&obs, d->n, sizeof *obs, err, "calibration"));
    for (size_t i = 0; i < d->n; i++)
        obs[i] = log10(d->storage_MPa[i]);
    k.obs = obs;
    SMC_TRY(check_count(c, d->n, d->path, err));
    SMC_TRY(cal_run(c, &k, o, err));
done:
    free(obs);
    return rc;
}

/* ---- SMA from isobaric cycles ------------------------------------------------------ */

/* Oriented martensite at sigma (heating first) or austenite. */
static smc_sma_state start_state(const smc_sma_params *p, double sigma, int heating_first)
{
    double h = smc_sma_hcur(p, sigma);
    return heating_first ? (smc_sma_state){1.0, sigma < 0 ? -h : h} : (smc_sma_state){0.0, 0.0};
}

/* Advance s along the path at stress sig[i * stride] (stride 0: one
 * stress); strain relative to the hottest row. */
static int run_path(const smc_sma_params *p, smc_sma_state *s, const double *sig, size_t stride, const double *T_C,
                    size_t n, double *strain, smc_error *err)
{
    smc_sma_result r;
    size_t hot = 0;
    for (size_t i = 0; i < n; i++) {
        int rc = smc_sma_update_stress(p, s, sig[i * stride], 0.0, T_C[i], &r, err);
        if (rc)
            return rc;
        strain[i] = r.eps;
        hot = T_C[i] > T_C[hot] ? i : hot;
    }
    double ref = strain[hot];
    for (size_t i = 0; i < n; i++)
        strain[i] -= ref;
    return SMC_OK;
}

int smc_isobaric_simulate(const smc_sma_params *p, double stress_MPa, const double *T_C, size_t n,
                          int heating_first, double *strain, smc_error *err)
{
    smc_sma_state s = start_state(p, stress_MPa, heating_first);
    return n ? run_path(p, &s, &stress_MPa, 0, T_C, n, strain, err) : SMC_OK;
}

int smc_isobaric_simulate_path(const smc_sma_params *p, const double *stress_MPa, const double *T_C, size_t n,
                               int heating_first, double *strain, smc_error *err)
{
    if (!n)
        return SMC_OK;
    smc_sma_state s = start_state(p, stress_MPa[0], heating_first);
    int rc = heating_first ? run_path(p, &s, stress_MPa, 1, T_C, n, strain, err) : SMC_OK; /* the cycle before */
    return rc ? rc : run_path(p, &s, stress_MPa, 1, T_C, n, strain, err);
}

/* The model of test d at its own stress: the column when it is followed,
 * else its mean. */
static int simulate_test(const smc_sma_params *p, const smc_isobaric *d, double *strain, smc_error *err)
{
    return d->stress_followed ? smc_isobaric_simulate_path(p, d->stress_MPa, d->T_C, d->n, d->heating_first, strain, err)
                              : smc_isobaric_simulate(p, d->stress_mean_MPa, d->T_C, d->n, d->heating_first, strain, err);
}

/* The law needs ordered bands and H_min <= H_sat; the registry's hysteresis
 * rules (M_s < A_f, M_f < A_s) are checked on the result only, so that a
 * path of the fit may cross them. */
static int sma_feasible(const smc_params *p)
{
    return smc_params_validate(p, NULL) == SMC_OK;
}

static int sma_predict(cal_ctx *k, double *m)
{
    const smc_isobaric *s = k->data;
    for (size_t j = 0, off = 0; j < k->nsets; off += s[j].n, j++) {
        int rc = simulate_test(&k->p.sma, &s[j], m + off, NULL);
        if (rc)
            return rc;
    }
    return SMC_OK;
}

static size_t stress_levels(const smc_isobaric *s, size_t n)
{
    size_t levels = 0;
    for (size_t j = 0; j < n; j++) {
        size_t i = 0;
        while (i < j && fabs(s[i].stress_mean_MPa - s[j].stress_mean_MPa) >= LEVEL_TOL_MPa)
            i++;
        levels += i == j;
    }
    return levels;
}

/* Zero-stress temperature and stress coefficient from the per-set tangent
 * temperatures T_j at stresses s_j: least squares T = T0 + |s| / C. */
static void stress_line(const double *T, const double *s, size_t n, double C_base, double *T0, double *C)
{
    double ms = 0, mT = 0, sxx = 0, sxy = 0;
    for (size_t j = 0; j < n; j++) {
        ms += fabs(s[j]) / n;
        mT += T[j] / n;
    }
    for (size_t j = 0; j < n; j++) {
        sxx += (fabs(s[j]) - ms) * (fabs(s[j]) - ms);
        sxy += (fabs(s[j]) - ms) * (T[j] - mT);
    }
    double slope = sxx > 0 ? sxy / sxx : 0;
    *C = slope > 1.0 / 50 && slope < 1.0 / 2 ? 1.0 / slope : C_base;
    *T0 = mT - ms / *C;
}

/* Where the steepest tangent of a smooth-hardening band with exponents
 * (na, nb) meets xi = 0 and xi = 1, as fractions tau0 < tau1 of the band
 * from its xi = 0 edge (M_s forward, A_f reverse). */
static void tangent_fractions(const smc_sma_params *b, int reverse, double na, double nb, double *tau0, double *tau1)
{
    enum { N = 400 };
    smc_sma_params u = *b; /* unit band: the xi = 0 edge at 1, the xi = 1 edge at 0 */
    if (reverse)
        u.Af_C = 1, u.As_C = 0, u.n3 = na, u.n4 = nb;
    else
        u.Ms_C = 1, u.Mf_C = 0, u.n1 = na, u.n2 = nb;
    double best = 0, xm = 0.5, tm = 0.5, prev = 0;
    for (int k = 1; k <= N; k++) {
        double xi = (double)k / N, tau = 1.0 - (reverse ? smc_sma_surface_rev(&u, xi) : smc_sma_surface_fwd(&u, xi));
        double s = tau > prev ? (1.0 / N) / (tau - prev) : 0;
        if (s > best)
            best = s, xm = xi - 0.5 / N, tm = 0.5 * (tau + prev);
        prev = tau;
    }
    *tau0 = best > 0 ? tm - xm / best : 0;
    *tau1 = best > 0 ? tm + (1 - xm) / best : 1;
}

/* Band edges e0 (xi = 0 side) and e1 whose law has its tangent points at
 * t0 and t1; -1 if the exponents leave no usable tangent. */
static int matched_band(const smc_sma_params *b, int reverse, double na, double nb, double t0, double t1, double *e0,
                        double *e1)
{
    double tau0, tau1;
    tangent_fractions(b, reverse, na, nb, &tau0, &tau1);
    if (!(tau1 - tau0 > 1e-3))
        return -1;
    double w = (t0 - t1) / (tau1 - tau0);
    *e0 = t0 + tau0 * w;
    *e1 = *e0 - w;
    return 0;
}

static size_t par_index(const smc_calibration *c, const char *key)
{
    size_t j = 0;
    while (j < c->npar && strcmp(c->par[j].key, key))
        j++;
    return j;
}

/* Multi-start hook: band edges matched to the data's tangent temperatures
 * for the drawn exponents (a band is moved only when both its edges are fitted). */
static int sma_adjust(double *x, void *user)
{
    cal_ctx *k = user;
    const smc_calibration *c = k->c;
    static const char *const keys[2][4] = {{"sma.Ms_C", "sma.Mf_C", "sma.n1", "sma.n2"},
                                           {"sma.Af_C", "sma.As_C", "sma.n3", "sma.n4"}};
    for (int rev = 0; rev < 2; rev++) {
        size_t e0 = par_index(c, keys[rev][0]), e1 = par_index(c, keys[rev][1]);
        size_t na = par_index(c, keys[rev][2]), nb = par_index(c, keys[rev][3]);
        if (c->par[e0].role != SMC_CAL_FREE || c->par[e1].role != SMC_CAL_FREE)
            continue;
        double t0 = rev ? k->band_t[3] : k->band_t[0], t1 = rev ? k->band_t[2] : k->band_t[1];
        if (matched_band(&k->p.sma, rev, x[na], x[nb], t0, t1, &x[e0], &x[e1]))
            return -1;
    }
    return 0;
}

typedef struct sma_guess {
    double T0[4], C_M, C_A; /* Ms, Mf, As, Af at zero stress */
    double H_sat;
} sma_guess;

/* Start values from the tangent construction on each set (and the DSC). */
static int sma_guess_from_data(const smc_params *base, const smc_isobaric *s, size_t n, const smc_ttemps *dsc,
                               sma_guess *g, smc_error *err)
{
    double T[4][SMC_CAL_MAX_SETS], sig[SMC_CAL_MAX_SETS], C[4];
    size_t m = n < SMC_CAL_MAX_SETS ? n : SMC_CAL_MAX_SETS;
    const double Cb[4] = {base->sma.CM_MPa_per_C, base->sma.CM_MPa_per_C, base->sma.CA_MPa_per_C, base->sma.CA_MPa_per_C};
    g->H_sat = 0;
    for (size_t j = 0; j < m; j++) {
        smc_ttemps t;
        smc_error e;
        if (smc_tangent_temps_cycle(s[j].T_C, s[j].strain, s[j].n, s[j].turn, s[j].heating_first, &t, &e))
            return smc_error_set(err, SMC_EINVAL, "%s: %s", s[j].path, e.msg);
        T[0][j] = t.Ms_C, T[1][j] = t.Mf_C, T[2][j] = t.As_C, T[3][j] = t.Af_C;
        sig[j] = s[j].stress_mean_MPa;
        double amp = fabs(s[j].strain[s[j].heating_first ? 0 : s[j].n - 1] - s[j].strain[s[j].turn]);
        g->H_sat = fmax(g->H_sat, amp);
    }
    const double Td[4] = {dsc ? dsc->Ms_C : 0, dsc ? dsc->Mf_C : 0, dsc ? dsc->As_C : 0, dsc ? dsc->Af_C : 0};
    for (int q = 0; q < 4; q++) {
        stress_line(T[q], sig, m, Cb[q], &g->T0[q], &C[q]);
        if (dsc) { /* the DSC fixes the intercept: C from the shift of the mean */
            double shift = 0, ms = 0;
            for (size_t j = 0; j < m; j++)
                shift += (T[q][j] - Td[q]) / m, ms += fabs(sig[j]) / m;
            C[q] = shift > ms / 50 && shift < ms / 2 ? ms / shift : Cb[q];
            g->T0[q] = Td[q];
        } else if (stress_levels(s, n) < 2) {
            C[q] = Cb[q];
            g->T0[q] = T[q][0] - fabs(sig[0]) / C[q];
        }
    }
    g->C_M = 2.0 / (1.0 / C[0] + 1.0 / C[1]);
    g->C_A = 2.0 / (1.0 / C[2] + 1.0 / C[3]);
    return SMC_OK;
}

/* Start band edges: matched to the tangent temperatures for the base
 * exponents (or, from a DSC run, its tangent temperatures as the paper used them). */
static void sma_setup_temps(smc_calibration *c, const smc_params *base, const sma_guess *g, int from_dsc)
{
    static const char *const keys[4] = {"sma.Ms_C", "sma.Mf_C", "sma.As_C", "sma.Af_C"};
    const smc_sma_params *b = &base->sma;
    double T[4] = {g->T0[0], g->T0[1], g->T0[2], g->T0[3]};
    if (!from_dsc && (matched_band(b, 0, b->n1, b->n2, g->T0[0], g->T0[1], &T[0], &T[1]) ||
                      matched_band(b, 1, b->n3, b->n4, g->T0[3], g->T0[2], &T[3], &T[2])))
        memcpy(T, g->T0, sizeof T);
    for (int q = 0; q < 4; q++)
        add_param(c, (pdef){keys[q], from_dsc ? SMC_CAL_DATA : SMC_CAL_FREE, T[q], g->T0[q] - TEMP_BOX_C,
                            g->T0[q] + TEMP_BOX_C, 0, TEMP_SPREAD, from_dsc ? "DSC tangent construction (zero stress)" : NULL, 0});
}

/* The transformation-strain parameters: H_cur(sigma) (stress model) with as
 * many of H_sat, k_t, H_min as there are stress levels, or the constant H. */
static void sma_setup_h(smc_calibration *c, const smc_sma_params *b, double h0, size_t levels)
{
    int st = b->H_model == SMC_H_STRESS;
    const char *unused = st ? "unused: sma.H_model = stress" : "unused: sma.H_model = constant";
    add_param(c, (pdef){"sma.H", st ? SMC_CAL_FIXED : SMC_CAL_FREE, st ? b->H : h0, 0.002, 0.2, 0, 0, st ? unused : NULL, 0});
    add_param(c, (pdef){"sma.H_sat", st ? SMC_CAL_FREE : SMC_CAL_FIXED, st ? h0 : b->H_sat, 0.002, 0.2, 0, 0,
                        st ? NULL : unused, 0});
    add_param(c, (pdef){"sma.k_t_per_MPa", st && levels >= 2 ? SMC_CAL_FREE : SMC_CAL_FIXED, b->k_t_per_MPa, 1e-4, 1, 1, 0,
                        !st ? unused : levels >= 2 ? NULL : "at the base config's value: one stress level gives one H_cur", 0});
    add_param(c, (pdef){"sma.H_min", st && levels >= 3 ? SMC_CAL_FREE : SMC_CAL_FIXED, b->H_min, 0, 0.2, 0, 0,
                        !st ? unused : levels >= 3 ? NULL : "at the base config's value: fewer than 3 stress levels", 0});
    add_param(c, (pdef){"sma.sigma_crit_MPa", SMC_CAL_FIXED, b->sigma_crit_MPa, 0, 500, 0, 0,
                        st ? "at the base config's value" : unused, 0});
}

static void sma_setup(smc_calibration *c, const smc_params *base, const sma_guess *g, size_t levels, int from_dsc)
{
    const smc_sma_params *b = &base->sma;
    int fit_C = levels >= 2 || from_dsc;
    const char *one = "at the base config's value: one stress level and no DSC cannot separate it from the "
                      "transformation temperatures";
    const char *moduli = "at the base config's value: strain from the hot state sees the moduli only through "
                         "xi (1/E_M - 1/E_A) sigma, which H absorbs";
    sma_setup_temps(c, base, g, from_dsc);
    add_param(c, (pdef){"sma.CM_MPa_per_C", fit_C ? SMC_CAL_FREE : SMC_CAL_FIXED, fit_C ? g->C_M : b->CM_MPa_per_C,
                        1, 60, 1, 0, fit_C ? NULL : one, 0});
    add_param(c, (pdef){"sma.CA_MPa_per_C", fit_C ? SMC_CAL_FREE : SMC_CAL_FIXED, fit_C ? g->C_A : b->CA_MPa_per_C,
                        1, 60, 1, 0, fit_C ? NULL : one, 0});
    sma_setup_h(c, b, fmin(fmax(g->H_sat, 0.005), 0.2), levels);
    add_param(c, (pdef){"sma.E_A_MPa", SMC_CAL_FIXED, b->E_A_MPa, 1e4, 2e5, 1, 0, moduli, 0});
    add_param(c, (pdef){"sma.E_M_MPa", SMC_CAL_FIXED, b->E_M_MPa, 1e4, 2e5, 1, 0, moduli, 0});
    static const char *const n[4] = {"sma.n1", "sma.n2", "sma.n3", "sma.n4"};
    const double nv[4] = {b->n1, b->n2, b->n3, b->n4};
    for (int q = 0; q < 4; q++) /* shape: multi-starts draw one common level over the whole range */
        add_param(c, (pdef){n[q], SMC_CAL_FREE, nv[q], 0.05, 10, 1, 1.0, NULL, 1});
}

/* The sets' paths, for messages. */
static void set_names(const smc_isobaric *s, size_t n, char *buf, size_t len)
{
    buf[0] = '\0';
    for (size_t j = 0; j < n; j++)
        snprintf(buf + strlen(buf), len - strlen(buf), "%s%s", j ? " + " : "", s[j].path);
}

/* The strains of the nsets sets one after the other into *obs (*n values). */
static int concat_strains(const smc_isobaric *s, size_t nsets, double **obs, size_t *n, smc_error *err)
{
    *n = 0;
    for (size_t j = 0; j < nsets; j++)
        *n += s[j].n;
    int rc = smc_alloc(obs, *n, sizeof **obs, err, "calibration");
    for (size_t j = 0, off = 0; rc == SMC_OK && j < nsets; off += s[j].n, j++)
        memcpy(*obs + off, s[j].strain, s[j].n * sizeof **obs);
    return rc;
}

/* The rows of s at least THIN_C apart in temperature (and the first, the
 * turning and the last row): the same law path, several times cheaper. */
static int thin_set(const smc_isobaric *s, smc_isobaric *t, smc_error *err)
{
    int rc = SMC_OK;
    *t = (smc_isobaric){.n = 0, .stress_mean_MPa = s->stress_mean_MPa, .stress_min_MPa = s->stress_min_MPa,
                        .stress_max_MPa = s->stress_max_MPa, .stress_followed = s->stress_followed,
                        .heating_first = s->heating_first};
    SMC_TRY(smc_alloc(&t->T_C, s->n, sizeof *t->T_C, err, "calibration"));
    SMC_TRY(smc_alloc(&t->strain, s->n, sizeof *t->strain, err, "calibration"));
    SMC_TRY(smc_alloc(&t->stress_MPa, s->n, sizeof *t->stress_MPa, err, "calibration"));
    for (size_t i = 0; i < s->n; i++) {
        int keep = i == 0 || i == s->turn || i + 1 == s->n || fabs(s->T_C[i] - t->T_C[t->n - 1]) >= THIN_C;
        if (!keep)
            continue;
        t->turn = i == s->turn ? t->n : t->turn;
        t->T_C[t->n] = s->T_C[i];
        t->stress_MPa[t->n] = s->stress_MPa[i];
        t->strain[t->n++] = s->strain[i];
    }
done:
    return rc;
}

/* Polish each kept solution of the exploration on the full data; the best
 * polish is the result. */
static int polish(smc_calibration *c, cal_ctx *k, size_t ncand, const double *cand, const smc_cal_opts *o,
                  smc_error *err)
{
    smc_calibration best = {0};
    smc_cal_opts one = *o;
    one.starts = 1;
    int rc = SMC_ESOLVER, have = 0;
    for (size_t i = 0; i < ncand; i++) {
        for (size_t j = 0; j < c->npar; j++)
            c->par[j].value = cand[i * c->npar + j];
        int r = cal_run(c, k, &one, err);
        if (r == SMC_OK && (!have || c->fit.rss < best.fit.rss)) {
            smc_calibration_clear(&best);
            best = *c; /* takes over the result's buffers */
            memset(&c->fit, 0, sizeof c->fit);
            c->model = NULL;
            have = 1;
            rc = SMC_OK;
        } else if (!have) {
            rc = r;
        }
    }
    if (have) {
        smc_calibration_clear(c);
        *c = best;
    }
    return rc;
}

/* The multi-start on k1's thinned paths, then its kept solutions polished on
 * k2's full data. */
static int explore_and_polish(smc_calibration *c, cal_ctx *k1, cal_ctx *k2, const smc_cal_opts *o, smc_error *err)
{
    smc_cal_opts explore = *o;
    double *cand = NULL;
    size_t ncand;
    int rc = SMC_OK;
    explore.max_iter = o->max_iter > 0 ? o->max_iter : EXPLORE_ITER;
    SMC_TRY(cal_run(c, k1, &explore, err));
    ncand = c->fit.ncand;
    if (ncand) {
        SMC_TRY(smc_alloc(&cand, ncand * c->npar, sizeof *cand, err, "calibration"));
        memcpy(cand, c->fit.cand_x, ncand * c->npar * sizeof *cand);
    }
    SMC_TRY(polish(c, k2, ncand, cand, o, err));
done:
    free(cand);
    return rc;
}

/* Multi-start on thinned paths (EXPLORE_ITER iterations each), then the best
 * POLISH_KEEP distinct solutions fitted again on the full data. */
static int sma_fit(smc_calibration *c, const smc_isobaric *sets, size_t nsets, const sma_guess *g,
                   const smc_cal_opts *o, smc_error *err)
{
    smc_isobaric thin[SMC_CAL_MAX_SETS];
    size_t n = 0, nt = 0;
    double *obs = NULL, *obst = NULL;
    cal_ctx k1 = {.predict = sma_predict, .feasible = sma_feasible, .data = thin, .nsets = nsets,
                  .adjust = sma_adjust, .keep = POLISH_KEEP};
    cal_ctx k2 = {.predict = sma_predict, .feasible = sma_feasible, .data = sets, .nsets = nsets,
                  .adjust = sma_adjust};
    int rc = SMC_OK;
    memset(thin, 0, sizeof thin); /* each freed below, also those a failure leaves unfilled */
    memcpy(k1.band_t, g->T0, sizeof k1.band_t);
    memcpy(k2.band_t, g->T0, sizeof k2.band_t);
    SMC_TRY(concat_strains(sets, nsets, &obs, &n, err));
    for (size_t j = 0; j < nsets; j++)
        SMC_TRY(thin_set(&sets[j], &thin[j], err));
    SMC_TRY(concat_strains(thin, nsets, &obst, &nt, err));
    k1.n = nt;
    k1.obs = obst;
    k2.n = n;
    k2.obs = obs;
    if (o->starts > 1 && nt >= 3 * c->npar && nt < n) /* thinning leaves enough rows: two stages */
        SMC_TRY(explore_and_polish(c, &k1, &k2, o, err));
    else
        SMC_TRY(cal_run(c, &k2, o, err));
done:
    for (size_t j = 0; j < nsets; j++)
        smc_isobaric_clear(&thin[j]);
    free(obs);
    free(obst);
    return rc;
}

int smc_calibrate_sma(const smc_params *base, const smc_isobaric *sets, size_t nsets,
                      const smc_ttemps *dsc, const smc_cal_opts *o, smc_calibration *c,
                      smc_error *err)
{
    sma_guess g = {{0, 0, 0, 0}, 0, 0, 0};
    cal_init(c, base);
    if (nsets == 0 || nsets > SMC_CAL_MAX_SETS)
        return smc_error_set(err, SMC_EINVAL, "SMA calibration takes 1 to %d isobaric data sets, not %zu",
                             SMC_CAL_MAX_SETS, nsets);
    size_t levels = stress_levels(sets, nsets);
    if (levels >= 2 && base->sma.H_model != SMC_H_STRESS) {
        snprintf(c->note, sizeof c->note, "sma.H_model set to stress (the base has constant): %zu stress levels "
                 "determine H_cur(sigma)", levels);
        c->params.sma.H_model = SMC_H_STRESS;
    }
    char what[4 * SMC_PATH_LEN];
    size_t n = 0;
    int rc = SMC_OK;
    SMC_TRY(sma_guess_from_data(&c->params, sets, nsets, dsc, &g, err));
    sma_setup(c, &c->params, &g, levels, dsc != NULL);
    SMC_TRY(apply_roles(c, &c->params, o, "sma", err));
    set_names(sets, nsets, what, sizeof what);
    for (size_t j = 0; j < nsets; j++)
        n += sets[j].n;
    SMC_TRY(check_count(c, n, what, err));
    SMC_TRY(sma_fit(c, sets, nsets, &g, o, err));
done:
    return rc;
}

/* The model along d's temperature path at stress sig[i * stride] against
 * d's strain; what names the stress in messages. */
static int compare_along(const smc_sma_params *p, const double *sig, size_t stride, const char *what,
                         const smc_isobaric *d, smc_isobaric_cmp *out, smc_error *err)
{
    if (!d->n)
        return smc_error_set(err, SMC_EINVAL, "%s: no samples to compare", d->path);
    double *m = NULL, ss = 0;
    smc_error e;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&m, d->n, sizeof *m, err, "comparison"));
    rc = stride ? smc_isobaric_simulate_path(p, sig, d->T_C, d->n, d->heating_first, m, err)
                : smc_isobaric_simulate(p, sig[0], d->T_C, d->n, d->heating_first, m, err);
    for (size_t i = 0; rc == SMC_OK && i < d->n; i++)
        ss += (m[i] - d->strain[i]) * (m[i] - d->strain[i]);
    out->n = d->n;
    out->rms_strain = rc == SMC_OK ? sqrt(ss / (double)d->n) : NAN; /* no 0 from a failed run */
    SMC_TRY(rc);
    SMC_CHECK(!smc_tangent_temps_cycle(d->T_C, d->strain, d->n, d->turn, d->heating_first, &out->measured, &e), err,
              SMC_EINVAL, "%s (measured): %s", d->path, e.msg);
    SMC_CHECK(!smc_tangent_temps_cycle(d->T_C, m, d->n, d->turn, d->heating_first, &out->model, &e), err, SMC_EINVAL,
              "model %s along %s: %s", what, d->path, e.msg);
done:
    free(m);
    return rc;
}

int smc_isobaric_compare(const smc_sma_params *p, double stress_MPa, const smc_isobaric *d,
                         smc_isobaric_cmp *out, smc_error *err)
{
    char what[48];
    snprintf(what, sizeof what, "at %g MPa", stress_MPa);
    return compare_along(p, &stress_MPa, 0, what, d, out, err);
}

int smc_isobaric_compare_test(const smc_sma_params *p, const smc_isobaric *d, smc_isobaric_cmp *out, smc_error *err)
{
    if (!d->stress_followed)
        return smc_isobaric_compare(p, d->stress_mean_MPa, d, out, err);
    return compare_along(p, d->stress_MPa, 1, "at the file's stress column", d, out, err);
}

smc_cal_opts smc_cal_opts_default(void)
{
    return (smc_cal_opts){.starts = 1, .seed = 0, .max_iter = 0, .fix = NULL, .nfix = 0, .free_keys = NULL,
                          .nfree = 0, .log = NULL};
}
