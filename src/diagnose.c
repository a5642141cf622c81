/* The "which" and "how far" of the diagnosis: candidates switched on and
 * fitted, ranked by BIC, pairs when no single one explains the gap, the
 * verdict and the held-out check (smc/diagnose.h). */
#include "diag.h"
#include "pool.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "smc/config.h"
#include "smc/effects.h"
#include "smc/fit.h"

#define BIC_SIGNIFICANT 10.0 /* "very strong" evidence (Kass & Raftery 1995) */
#define BIC_CONFIDENT 6.0    /* "strong": margin below this is low confidence */
#define NOISE_FACTOR 1.15    /* explained: the residual RMS within this factor of the noise */

/* Fit ranges: what an effect's parameters plausibly are in a printed strip
 * (sources in smc/effects.h); nominal_refit moves the uncertain nominal
 * constants by up to 6 degC. */
static const smc_diag_candidate_info table[] = {
    {"self_weight", "", {{"smp.density_g_per_cm3", 0.3, 5, 1, 0}}, 1, 0, 0},
    {"ground_contact", "", {{0}}, 0, 0, 1}, /* 16 free elements: ~40x a nominal run */
    {"thermal_expansion", "", {{"effects.alpha_smp_g_per_K", 0, 5e-4, 0, 0}, {"effects.alpha_smp_r_per_K", 0, 1e-3, 0, 0}}, 2, 0, 0},
    {"viscoelastic", "", {{"effects.visco_modulus_MPa", 1, 3000, 1, 0}, {"effects.visco_tau_s", 0.1, 1000, 1, 0}}, 2, 0, 0},
    {"print_prestrain", "", {{"effects.prestrain", -0.01, 0.01, 0, 0}, {"effects.prestrain_gradient_per_mm", -0.01, 0.01, 0, 0}}, 2, 0, 0},
    {"measurement", "",
     {{"effects.measurement_lag_s", 0, 10, 0, 0}, {"effects.measurement_offset_mm", -3, 3, 0, 0},
      {"effects.measurement_scale", 0.7, 1.4, 0, 0}}, 3, 0, 0},
    {"imperfect_bond", "", {{"effects.bond_stiffness_N_per_mm2", 0.01, 1e5, 1, 0}}, 1, 0, 0},
    {"heat_transfer", "", {{"thermal.h_top_W_per_m2K", 2, 60, 1, 0}, {"thermal.k_smp_W_per_mK", 0.05, 1, 1, 0}}, 2, 1, 0},
    {"stress_free_temps", "", {{0}}, 0, 0, 0},
    {"stress_dependent_H", "", {{"sma.H_sat", 0.02, 0.12, 0, 0}, {"sma.sigma_crit_MPa", 0, 400, 0, 0}}, 2, 0, 0},
    {"nominal_refit", "", {{"smp.Tg_C", -6, 6, 0, 1}, {"sma.As_C", -6, 6, 0, 1}, {"sma.Ms_C", -6, 6, 0, 1}}, 3, 0, 0},
};

const smc_diag_candidate_info *smc_diag_candidate_table(size_t *n)
{
    *n = sizeof table / sizeof table[0];
    return table;
}

const char *smc_diag_verdict_name(int v)
{
    static const char *const names[] = {"explained", "partly explained", "unexplained", "no significant gap"};
    return v >= 0 && v <= SMC_DIAG_NO_GAP ? names[v] : "?";
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int set_number(smc_params *p, const char *key, double v, smc_error *err)
{
    const smc_param_info *pi = smc_param_find(key, NULL);
    char buf[64];
    snprintf(buf, sizeof buf, "%.17g", v);
    if (!pi)
        return smc_error_set(err, SMC_EKEY, "diagnosis: unknown parameter %s", key);
    return smc_param_set_text(p, pi, buf, err);
}

static double get_number(const smc_params *p, const char *key)
{
    const smc_param_info *pi = smc_param_find(key, NULL);
    return pi ? smc_param_get_number(p, pi) : NAN;
}

/* ---- shared state of one diagnosis ---- */

typedef struct {
    const smc_params *nominal;
    smc_measured *const *runs; /* training then held-out */
    size_t ntrain, nhold, ntot; /* samples of the training runs */
    double **y_nom;            /* [run] nominal model at the data's times */
    int **phase;               /* [run] nominal phases */
    double **T;                /* [run] nominal drive (wire) temperature */
    double noise_mm, rss_nom;
    const smc_diag_opts *o;
} diag_ctx;

/* ---- one candidate's fit ---- */

typedef struct {
    const diag_ctx *d;
    size_t r0, nr;             /* runs evaluated: [r0, r0 + nr) */
    smc_params *base;          /* [nr]: nominal + candidate switches + run sets */
    size_t np;
    const char *keys[SMC_DIAG_MAX_PAR];
    int post[SMC_DIAG_MAX_PAR]; /* measurement parameters: applied after the model */
    int measure;               /* the measurement effect is on */
    double *cache, xc[SMC_DIAG_MAX_PAR]; /* true deflection at the last model parameters */
    int cached;
    double *y;                 /* observed model deflection, all runs */
    long runs;
    smc_error err;
} fit_ctx;

static size_t run_samples(const fit_ctx *c)
{
    size_t n = 0;
    for (size_t i = 0; i < c->nr; i++)
        n += c->d->runs[c->r0 + i]->n;
    return n;
}

/* The measurement effect on a deflection series at the data's times. */
static void apply_measurement(const smc_params *p, const smc_measured *r, double *y, double *tmp)
{
    smc_lag_filter(r->t_s, y, r->n, p->effects.measurement_lag_s, tmp);
    for (size_t k = 0; k < r->n; k++)
        y[k] = p->effects.measurement_scale * tmp[k] + p->effects.measurement_offset_mm;
}

static int same_model_params(const fit_ctx *c, const double *x)
{
    if (!c->cached)
        return 0;
    for (size_t j = 0; j < c->np; j++)
        if (!c->post[j] && x[j] != c->xc[j])
            return 0;
    return 1;
}

/* Model deflection (observed) of every run at parameters x into c->y. */
static int fit_eval(fit_ctx *c, const double *x)
{
    int reuse = same_model_params(c, x);
    size_t off = 0;
    for (size_t i = 0; i < c->nr; i++) {
        const smc_measured *r = c->d->runs[c->r0 + i];
        smc_params p = c->base[i];
        for (size_t j = 0; j < c->np; j++) {
            int rc = set_number(&p, c->keys[j], x[j], &c->err);
            if (rc)
                return rc;
        }
        if (!reuse) {
            smc_diag_eval_out o = {.y = c->cache + off};
            int rc = smc_diag_eval(&p, r, &o, &c->err);
            c->runs++;
            if (rc)
                return rc;
        }
        memcpy(c->y + off, c->cache + off, r->n * sizeof *c->y);
        if (c->measure)
            apply_measurement(&p, r, c->y + off, c->y + run_samples(c)); /* scratch after y */
        off += r->n;
    }
    memcpy(c->xc, x, c->np * sizeof *x);
    c->cached = 1;
    return SMC_OK;
}

static int fit_residual(const double *x, double *res, void *user)
{
    fit_ctx *c = user;
    int rc = fit_eval(c, x);
    if (rc)
        return rc;
    size_t off = 0;
    for (size_t i = 0; i < c->nr; i++) {
        const smc_measured *r = c->d->runs[c->r0 + i];
        for (size_t k = 0; k < r->n; k++)
            res[off + k] = c->y[off + k] - r->deflection_mm[k];
        off += r->n;
    }
    return SMC_OK;
}

/* Switch settings of an effect: its switch and its requirements. */
static int effect_sets(const char *name, char *buf, size_t len)
{
    size_t n;
    const smc_effect_info *t = smc_effect_table(&n);
    for (size_t i = 0; i < n; i++)
        if (!strcmp(t[i].name, name)) {
            snprintf(buf, len, "%s=%s %s", t[i].switch_key, t[i].on_value, t[i].requires);
            return 1;
        }
    if (!strcmp(name, "nominal_refit")) {
        buf[0] = '\0';
        return 1;
    }
    return 0;
}

static int fit_ctx_init(fit_ctx *c, const diag_ctx *d, const smc_diag_candidate *cd, size_t r0, size_t nr)
{
    memset(c, 0, sizeof *c);
    c->d = d;
    c->r0 = r0;
    c->nr = nr;
    c->np = cd->np;
    for (size_t j = 0; j < cd->np; j++) {
        c->keys[j] = cd->key[j];
        c->post[j] = !strncmp(cd->key[j], "effects.measurement", 19);
    }
    size_t n = run_samples(c);
    c->base = calloc(nr, sizeof *c->base);
    c->cache = malloc(n * sizeof *c->cache);
    c->y = malloc(2 * n * sizeof *c->y);
    if (!c->base || !c->cache || !c->y)
        return smc_error_set(&c->err, SMC_ENOMEM, "diagnosis: out of memory");
    for (size_t i = 0; i < nr; i++) {
        smc_params *p = &c->base[i];
        *p = *d->nominal;
        int rc = smc_config_apply_sets(p, cd->sets, &c->err);
        if (!rc)
            rc = smc_measured_apply_sets(d->runs[r0 + i], p, &c->err);
        if (!rc)
            rc = smc_config_finish(p, &c->err);
        if (rc)
            return rc;
        c->measure = p->effects.measurement;
    }
    return SMC_OK;
}

static void fit_ctx_free(fit_ctx *c)
{
    free(c->base);
    free(c->cache);
    free(c->y);
}

/* Residual sum of squares of the training runs at x (c->y holds the model). */
static double rss_at(fit_ctx *c, const double *x, int *rc)
{
    size_t n = run_samples(c);
    double *res = malloc(n * sizeof *res), s = 0;
    if (!res) {
        *rc = SMC_ENOMEM;
        return NAN;
    }
    *rc = fit_residual(x, res, c);
    for (size_t k = 0; !*rc && k < n; k++)
        s += res[k] * res[k];
    free(res);
    return s;
}

static double bic(double rss, size_t n, size_t k)
{
    return (double)n * log(rss / (double)n) + (double)k * log((double)n);
}

/* The gap of the current c->y against the training data, by the nominal phases. */
static void gap_of(const fit_ctx *c, smc_diag_gap *g)
{
    memset(g, 0, sizeof *g);
    size_t off = 0;
    for (size_t i = 0; i < c->nr; i++) {
        size_t ri = c->r0 + i;
        const smc_measured *r = c->d->runs[ri];
        smc_diag_gap_add(g, r->t_s, r->deflection_mm, c->y + off, c->d->T[ri], c->d->phase[ri], r->n);
        off += r->n;
    }
    smc_diag_gap_finish(g);
}

/* Does the candidate move the model at all?  Its start and the two corners
 * of its box against the nominal model, anywhere on the training runs. */
static int screen(fit_ctx *c, const smc_diag_candidate *cd, int *rc)
{
    double x[SMC_DIAG_MAX_PAR], move = 0, tol = fmax(0.01, 0.25 * c->d->noise_mm);
    for (int corner = 0; corner < 3 && !*rc; corner++) {
        for (size_t j = 0; j < cd->np; j++)
            x[j] = corner == 0 ? cd->x[j] : (corner == 1 ? cd->lo[j] : cd->hi[j]);
        if ((*rc = fit_eval(c, x)))
            return 0;
        size_t off = 0;
        for (size_t i = 0; i < c->nr; i++) {
            const smc_measured *r = c->d->runs[c->r0 + i];
            for (size_t k = 0; k < r->n; k++)
                move = fmax(move, fabs(c->y[off + k] - c->d->y_nom[c->r0 + i][k]));
            off += r->n;
        }
    }
    return move < tol;
}

static void store_fit(smc_diag_candidate *cd, const smc_fit_result *res)
{
    for (size_t j = 0; j < cd->np; j++) {
        cd->x[j] = res->x[j];
        cd->se[j] = res->se[j];
        cd->flags[j] = res->flags[j];
        for (size_t l = 0; l < cd->np; l++)
            cd->corr[j * cd->np + l] = res->corr[j * cd->np + l];
    }
    cd->cond = res->cond;
    cd->identifiable = res->identifiable;
}

static int fit_candidate(fit_ctx *c, smc_diag_candidate *cd)
{
    const smc_diag_opts *o = c->d->o;
    smc_fit_param par[SMC_DIAG_MAX_PAR];
    for (size_t j = 0; j < cd->np; j++)
        par[j] = (smc_fit_param){.name = cd->key[j], .value = cd->x[j], .lo = cd->lo[j], .hi = cd->hi[j],
                                 .log_scale = cd->lo[j] > 0 && cd->hi[j] / cd->lo[j] > 50};
    smc_fit_opts fo = {.starts = o->starts > 0 ? o->starts : 2, .xtol = 1e-4, .seed = o->seed, .max_iter = o->max_iter > 0 ? o->max_iter : 30,
                      .fd_step = 1e-3}; /* above the integrator's noise (rtol 1e-6) */
    smc_fit_result res;
    memset(&res, 0, sizeof res);
    int rc = smc_fit_run(par, cd->np, c->d->ntot, fit_residual, c, &fo, &res, &c->err);
    if (!rc)
        store_fit(cd, &res);
    smc_fit_result_free(&res);
    return rc;
}

/* Evaluate (np = 0) or fit one candidate on the training runs. */
static void run_candidate(const diag_ctx *d, smc_diag_candidate *cd)
{
    double t0 = now_s();
    fit_ctx c;
    int rc = fit_ctx_init(&c, d, cd, 0, d->ntrain);
    if (!rc && cd->np && !strchr(cd->name, '+'))
        cd->no_signature = screen(&c, cd, &rc);
    if (!rc && cd->np && !cd->no_signature)
        rc = fit_candidate(&c, cd);
    if (!rc) {
        cd->rss = rss_at(&c, cd->x, &rc);
        gap_of(&c, &cd->after);
    }
    if (!rc) {
        size_t k = cd->no_signature ? 0 : cd->np;
        cd->bic = bic(cd->rss, d->ntot, k);
        cd->aic = (double)d->ntot * log(cd->rss / (double)d->ntot) + 2.0 * (double)k;
        cd->delta_bic = cd->bic - bic(d->rss_nom, d->ntot, 0);
        cd->shrink_pct = smc_diag_shrink_pct(sqrt(d->rss_nom / (double)d->ntot), cd->after.rms_mm, d->noise_mm);
    }
    cd->status = rc;
    if (rc)
        snprintf(cd->msg, sizeof cd->msg, "%.255s", c.err.msg);
    cd->model_runs = c.runs;
    cd->wall_s = now_s() - t0;
    smc_log(d->o->log, SMC_LOG_INFO, "diagnose: %-34s %s rms %.4f mm, shrink %.1f %%, dBIC %.1f (%ld runs, %.1f s)",
            cd->name, rc ? "failed:" : (cd->no_signature ? "no signature," : "fitted,"), rc ? NAN : cd->after.rms_mm,
            cd->shrink_pct, cd->delta_bic, cd->model_runs, cd->wall_s);
    fit_ctx_free(&c);
}

/* ---- candidate set ---- */

static int already_on(const smc_params *p, const char *name)
{
    size_t n;
    const smc_effect_info *t = smc_effect_table(&n);
    for (size_t i = 0; i < n; i++)
        if (!strcmp(t[i].name, name)) {
            char v[64];
            const smc_param_info *pi = smc_param_find(t[i].switch_key, NULL);
            smc_param_get_text(p, pi, v, sizeof v);
            return !strcmp(v, t[i].on_value);
        }
    return 0;
}

static int wanted(const char *only, const char *name)
{
    if (!only || !*only)
        return 1;
    size_t l = strlen(name);
    for (const char *s = only; (s = strstr(s, name)); s += l)
        if ((s == only || s[-1] == ',') && (s[l] == ',' || s[l] == '\0'))
            return 1;
    return 0;
}

static int has_current(const smc_measured *r)
{
    for (size_t k = 0; r->current_A && k < r->n; k++)
        if (r->current_A[k] != 0)
            return 1;
    return 0;
}

/* A single candidate from its table entry, starting at the nominal values. */
static int init_single(const diag_ctx *d, const smc_diag_candidate_info *ci, smc_diag_candidate *cd)
{
    memset(cd, 0, sizeof *cd);
    snprintf(cd->name, sizeof cd->name, "%s", ci->name);
    effect_sets(ci->name, cd->sets, sizeof cd->sets);
    if (ci->extra_sets[0])
        snprintf(cd->sets + strlen(cd->sets), sizeof cd->sets - strlen(cd->sets), " %s", ci->extra_sets);
    cd->np = ci->np;
    for (size_t j = 0; j < ci->np; j++) {
        const smc_diag_param_info *pi = &ci->par[j];
        double v = get_number(d->nominal, pi->key);
        snprintf(cd->key[j], sizeof cd->key[j], "%s", pi->key);
        cd->lo[j] = pi->relative ? v + pi->lo : pi->lo;
        cd->hi[j] = pi->relative ? v + pi->hi : pi->hi;
        cd->x[j] = fmin(fmax(v, cd->lo[j]), cd->hi[j]);
        cd->se[j] = NAN;
    }
    if (already_on(d->nominal, ci->name)) {
        cd->status = SMC_EINVAL;
        snprintf(cd->msg, sizeof cd->msg, "already on in the nominal model");
    }
    for (size_t i = 0; i < d->ntrain && ci->needs_current; i++)
        if (!has_current(d->runs[i])) {
            cd->status = SMC_EINVAL;
            snprintf(cd->msg, sizeof cd->msg, "needs a current_A column with current in %.200s", d->runs[i]->path);
        }
    return cd->status == SMC_OK;
}

/* The pair a + b: both switches, both parameter sets, starting where each fitted. */
static int init_pair(const smc_diag_candidate *a, const smc_diag_candidate *b, smc_diag_candidate *cd)
{
    if (a->np + b->np > SMC_DIAG_MAX_PAR)
        return 0;
    memset(cd, 0, sizeof *cd);
    snprintf(cd->name, sizeof cd->name, "%.47s+%.47s", a->name, b->name);
    snprintf(cd->sets, sizeof cd->sets, "%.255s %.255s", a->sets, b->sets);
    const smc_diag_candidate *src[2] = {a, b};
    for (int s = 0; s < 2; s++)
        for (size_t j = 0; j < src[s]->np; j++, cd->np++) {
            snprintf(cd->key[cd->np], sizeof cd->key[0], "%s", src[s]->key[j]);
            cd->x[cd->np] = src[s]->x[j];
            cd->lo[cd->np] = src[s]->lo[j];
            cd->hi[cd->np] = src[s]->hi[j];
        }
    return 1;
}

/* ---- parallel evaluation ---- */

typedef struct {
    const diag_ctx *d;
    smc_diag_candidate *c;
} cand_jobs;

static void cand_job(size_t i, void *user)
{
    cand_jobs *j = user;
    if (j->c[i].status == SMC_OK)
        run_candidate(j->d, &j->c[i]);
}

static void run_all(const diag_ctx *d, smc_diag_candidate *c, size_t n)
{
    cand_jobs j = {d, c};
    smc_pool_run(n, d->o->threads, cand_job, &j);
}

static int by_bic(const void *a, const void *b)
{
    const smc_diag_candidate *x = a, *y = b;
    int fx = x->status != SMC_OK, fy = y->status != SMC_OK;
    if (fx != fy)
        return fx - fy;
    return (x->bic > y->bic) - (x->bic < y->bic);
}

/* ---- the diagnosis ---- */

static void ctx_free(diag_ctx *d, size_t nruns)
{
    for (size_t i = 0; i < nruns && d->y_nom; i++) {
        free(d->y_nom[i]);
        free(d->phase[i]);
        free(d->T[i]);
    }
    free(d->y_nom);
    free(d->phase);
    free(d->T);
}

/* The nominal model on every run: deflection, drive temperature and phases. */
static int nominal_runs(diag_ctx *d, size_t nruns, smc_error *err)
{
    d->y_nom = calloc(nruns, sizeof *d->y_nom);
    d->phase = calloc(nruns, sizeof *d->phase);
    d->T = calloc(nruns, sizeof *d->T);
    if (!d->y_nom || !d->phase || !d->T)
        return smc_error_set(err, SMC_ENOMEM, "diagnosis: out of memory");
    for (size_t i = 0; i < nruns; i++) {
        const smc_measured *r = d->runs[i];
        smc_params p = *d->nominal;
        int rc = smc_measured_apply_sets(r, &p, err);
        if (!rc)
            rc = smc_config_finish(&p, err);
        if (rc)
            return rc;
        d->y_nom[i] = malloc(r->n * sizeof(double));
        d->T[i] = malloc(r->n * sizeof(double));
        d->phase[i] = malloc(r->n * sizeof(int));
        double *xi = malloc(2 * r->n * sizeof *xi);
        if (!d->y_nom[i] || !d->T[i] || !d->phase[i] || !xi) {
            free(xi);
            return smc_error_set(err, SMC_ENOMEM, "diagnosis: out of memory");
        }
        smc_diag_eval_out o = {d->y_nom[i], d->T[i], xi, xi + r->n, d->phase[i]};
        rc = smc_diag_eval(&p, r, &o, err);
        free(xi);
        if (rc) {
            smc_error inner = *err;
            return smc_error_set(err, rc, "nominal model on %s: %s", r->path, inner.msg);
        }
    }
    return SMC_OK;
}

static void nominal_gap(const diag_ctx *d, size_t r0, size_t nr, smc_diag_gap *g)
{
    memset(g, 0, sizeof *g);
    for (size_t i = r0; i < r0 + nr; i++) {
        const smc_measured *r = d->runs[i];
        smc_diag_gap_add(g, r->t_s, r->deflection_mm, d->y_nom[i], d->T[i], d->phase[i], r->n);
    }
    smc_diag_gap_finish(g);
}

/* Pooled noise of the training runs, from the second differences of data
 * less the nominal model: the model takes out the signal's own curvature
 * (fast transformations at the sampling interval would inflate it), the gap
 * left is smooth on that scale. */
static double pooled_noise(const diag_ctx *d)
{
    double s = 0;
    for (size_t i = 0; i < d->ntrain; i++) {
        const smc_measured *r = d->runs[i];
        double *e = malloc(r->n * sizeof *e), v;
        if (!e)
            return NAN;
        for (size_t k = 0; k < r->n; k++)
            e[k] = r->deflection_mm[k] - d->y_nom[i][k];
        v = smc_diag_noise(e, r->n);
        free(e);
        s += v * v;
    }
    return sqrt(s / (double)d->ntrain);
}

static int singles(const diag_ctx *d, smc_diag_candidate **out, size_t *n, smc_error *err)
{
    size_t nt;
    const smc_diag_candidate_info *t = smc_diag_candidate_table(&nt);
    /* room for the pairs of the best three and nominal_refit (6) */
    smc_diag_candidate *c = calloc(nt + 6, sizeof *c);
    if (!c)
        return smc_error_set(err, SMC_ENOMEM, "diagnosis: out of memory");
    *n = 0;
    for (size_t i = 0; i < nt; i++)
        if (t[i].on_request ? d->o->only && wanted(d->o->only, t[i].name) : wanted(d->o->only, t[i].name))
            init_single(d, &t[i], &c[(*n)++]);
    *out = c;
    return SMC_OK;
}

static int helps(const smc_diag_candidate *c)
{
    return c->status == SMC_OK && !c->no_signature && c->delta_bic < -BIC_SIGNIFICANT;
}

/* Pairs among the three best helpful singles and nominal_refit. */
static size_t add_pairs(smc_diag_candidate *c, size_t n)
{
    const smc_diag_candidate *top[4];
    size_t nt = 0, np = 0;
    for (size_t i = 0; i < n && nt < 3; i++)
        if (helps(&c[i]))
            top[nt++] = &c[i];
    int have_refit = 0;
    for (size_t i = 0; i < nt; i++)
        have_refit |= !strcmp(top[i]->name, "nominal_refit");
    for (size_t i = 0; i < n && !have_refit; i++)
        if (!strcmp(c[i].name, "nominal_refit") && c[i].status == SMC_OK)
            top[nt++] = &c[i], have_refit = 1;
    for (size_t a = 0; a < nt; a++)
        for (size_t b = a + 1; b < nt; b++)
            np += init_pair(top[a], top[b], &c[n + np]);
    return np;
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

static void verdict(smc_diagnosis *r, const diag_ctx *d)
{
    r->best = -1;
    r->verdict = SMC_DIAG_UNEXPLAINED;
    if (!r->ncand || !helps(&r->cand[0])) {
        if (r->before.rms_mm <= NOISE_FACTOR * d->noise_mm)
            r->verdict = SMC_DIAG_NO_GAP;
        return;
    }
    const smc_diag_candidate *w = &r->cand[0];
    /* only noise left: small enough, and no structure (a smooth leftover
     * correlates neighbouring residuals) */
    if (w->after.rms_mm <= NOISE_FACTOR * d->noise_mm && w->after.lag1 < 3.0 / sqrt((double)w->after.n))
        r->verdict = SMC_DIAG_EXPLAINED;
    else if (w->shrink_pct >= 50.0)
        r->verdict = SMC_DIAG_PARTLY;
    else
        return;
    r->best = 0;
    r->margin_bic = INFINITY; /* to the best rival that shares no effect with the winner */
    for (size_t i = 1; i < r->ncand; i++)
        if (r->cand[i].status == SMC_OK && !shares_effect(w->name, r->cand[i].name)) {
            r->margin_bic = r->cand[i].bic - w->bic;
            break;
        }
    r->low_confidence = r->margin_bic < BIC_CONFIDENT;
}

/* The held-out check and the plotted series: nominal and the winner (or the
 * top-ranked candidate when unexplained) on every run. */
static int predict(smc_diagnosis *r, const diag_ctx *d, smc_error *err)
{
    size_t nr = d->ntrain + d->nhold;
    const smc_diag_candidate *w = r->best >= 0 ? &r->cand[r->best] : (r->ncand && r->cand[0].status == SMC_OK ? &r->cand[0] : NULL);
    fit_ctx c;
    int rc = SMC_OK;
    memset(&c, 0, sizeof c);
    if (w && (rc = fit_ctx_init(&c, d, w, 0, nr)) == SMC_OK)
        rc = fit_eval(&c, w->x);
    if (rc) {
        smc_error_set(err, rc, "diagnosis: %s on all runs: %s", w->name, c.err.msg);
        fit_ctx_free(&c);
        return rc;
    }
    size_t off = 0;
    memset(&r->hold_after, 0, sizeof r->hold_after);
    for (size_t i = 0; i < nr; i++) {
        const smc_measured *m = d->runs[i];
        smc_diag_series *s = &r->series[i];
        snprintf(s->path, sizeof s->path, "%s", m->path);
        s->n = m->n;
        s->t_s = malloc(5 * m->n * sizeof(double));
        s->phase = malloc(m->n * sizeof(int));
        if (!s->t_s || !s->phase) {
            fit_ctx_free(&c);
            return smc_error_set(err, SMC_ENOMEM, "diagnosis: out of memory");
        }
        s->data_mm = s->t_s + m->n;
        s->nominal_mm = s->data_mm + m->n;
        s->corrected_mm = s->nominal_mm + m->n;
        s->T_C = s->corrected_mm + m->n;
        for (size_t k = 0; k < m->n; k++) {
            s->t_s[k] = m->t_s[k];
            s->data_mm[k] = m->deflection_mm[k];
            s->nominal_mm[k] = d->y_nom[i][k];
            s->corrected_mm[k] = w && r->best >= 0 ? c.y[off + k] : NAN;
            s->T_C[k] = d->T[i][k];
            s->phase[k] = d->phase[i][k];
        }
        if (w && i >= d->ntrain)
            smc_diag_gap_add(&r->hold_after, m->t_s, m->deflection_mm, c.y + off, d->T[i], d->phase[i], m->n);
        off += m->n;
    }
    smc_diag_gap_finish(&r->hold_after);
    fit_ctx_free(&c);
    if (d->nhold) {
        nominal_gap(d, d->ntrain, d->nhold, &r->hold_before);
        diag_ctx h = *d; /* the held-out runs' noise, the same way */
        h.runs += d->ntrain;
        h.y_nom += d->ntrain;
        h.ntrain = d->nhold;
        r->hold_noise_mm = pooled_noise(&h);
        r->hold_shrink_pct = w ? smc_diag_shrink_pct(r->hold_before.rms_mm, r->hold_after.rms_mm, r->hold_noise_mm) : NAN;
        r->hold_not_transferred = w && r->hold_shrink_pct < 0.5 * w->shrink_pct;
    }
    return SMC_OK;
}

static int diagnose(smc_diagnosis *r, diag_ctx *d, smc_error *err)
{
    int rc = nominal_runs(d, d->ntrain + d->nhold, err);
    if (rc)
        return rc;
    nominal_gap(d, 0, d->ntrain, &r->before);
    r->noise_mm = d->noise_mm = pooled_noise(d);
    d->rss_nom = r->before.rms_mm * r->before.rms_mm * (double)d->ntot;
    smc_log(d->o->log, SMC_LOG_INFO, "diagnose: nominal gap %.4f mm RMS over %zu samples (noise %.4f mm), dominant phase %s",
            r->before.rms_mm, d->ntot, d->noise_mm, smc_diag_phase_name(r->before.dominant_phase));
    if ((rc = singles(d, &r->cand, &r->ncand, err)))
        return rc;
    run_all(d, r->cand, r->ncand);
    qsort(r->cand, r->ncand, sizeof *r->cand, by_bic);
    verdict(r, d);
    if (r->verdict != SMC_DIAG_EXPLAINED && r->verdict != SMC_DIAG_NO_GAP && !d->o->no_pairs) {
        size_t np = add_pairs(r->cand, r->ncand);
        run_all(d, r->cand + r->ncand, np);
        r->ncand += np;
        qsort(r->cand, r->ncand, sizeof *r->cand, by_bic);
        verdict(r, d);
    }
    return predict(r, d, err);
}

int smc_diagnose(const smc_params *p, smc_measured *const *train, size_t ntrain, smc_measured *const *hold,
                 size_t nhold, const smc_diag_opts *opts, smc_diagnosis **out, smc_error *err)
{
    double t0 = now_s();
    smc_diag_opts o0 = {0};
    if (!opts)
        opts = &o0;
    *out = NULL;
    if (ntrain < 1)
        return smc_error_set(err, SMC_EINVAL, "diagnosis: at least one training run is needed");
    smc_diagnosis *r = calloc(1, sizeof *r);
    smc_measured **runs = calloc(ntrain + nhold, sizeof *runs);
    if (r)
        r->series = calloc(ntrain + nhold, sizeof *r->series);
    if (!r || !runs || !r->series) {
        free(runs);
        smc_diagnosis_free(r);
        return smc_error_set(err, SMC_ENOMEM, "diagnosis: out of memory");
    }
    r->ntrain = ntrain;
    r->nhold = nhold;
    memcpy(runs, train, ntrain * sizeof *runs);
    if (nhold)
        memcpy(runs + ntrain, hold, nhold * sizeof *runs);
    diag_ctx d = {.nominal = p, .runs = runs, .ntrain = ntrain, .nhold = nhold, .o = opts};
    for (size_t i = 0; i < ntrain; i++)
        d.ntot += train[i]->n;
    int rc = diagnose(r, &d, err);
    ctx_free(&d, ntrain + nhold);
    free(runs);
    r->wall_s = now_s() - t0;
    if (rc) {
        smc_diagnosis_free(r);
        return rc;
    }
    *out = r;
    return SMC_OK;
}

void smc_diagnosis_free(smc_diagnosis *d)
{
    if (!d)
        return;
    for (size_t i = 0; d->series && i < d->ntrain + d->nhold; i++) {
        free(d->series[i].t_s);
        free(d->series[i].phase);
    }
    free(d->series);
    free(d->cand);
    free(d);
}
