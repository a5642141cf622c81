/* One candidate of the diagnosis: its switches on the nominal model, its
 * parameters and the nuisance constants fitted to the training runs (GSL
 * multifit through smc/fit.h) with the nuisances' Gaussian priors as extra
 * residual rows, and the model it predicts (smc/diagnose.h). */
#include "studies/diag.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "smc/config.h"
#include "engine/model.h"
#include "engine/effects.h"
#include "smc/fit.h"

#include <gsl/gsl_linalg.h>

typedef struct {
    const diag_ctx *d;
    size_t r0, nr;             /* runs evaluated: [r0, r0 + nr) */
    smc_params *base;          /* [nr]: nominal + candidate switches + run sets */
    size_t np, nprior;
    const char *keys[SMC_DIAG_MAX_PAR];
    int post[SMC_DIAG_MAX_PAR]; /* measurement parameters: applied after the model */
    double sd[SMC_DIAG_MAX_PAR], mean[SMC_DIAG_MAX_PAR]; /* priors (sd 0: none) */
    int measure;               /* the measurement effect is on */
    double *cache, xc[SMC_DIAG_MAX_PAR]; /* true deflection at the last model parameters */
    int cached;
    double *y;                 /* observed model deflection, all runs */
    long runs;
    smc_error err;
    /* progress lines while it runs (progress_tick) */
    const char *name;
    double t0, t_next, period, best_rss;
} fit_ctx;

static size_t run_samples(const fit_ctx *c)
{
    size_t n = 0;
    for (size_t i = 0; i < c->nr; i++)
        n += c->d->runs[c->r0 + i]->n;
    return n;
}

/* The measurement effect on a deflection series at the data's times; a
 * derivative (offset 0) goes through its linear part. */
static void measure_series(const smc_params *p, const smc_measured *r, double offset_mm, double *y, double *tmp)
{
    smc_lag_filter(r->t_s, y, r->n, p->effects.measurement_lag_s, tmp);
    for (size_t k = 0; k < r->n; k++)
        y[k] = p->effects.measurement_scale * tmp[k] + offset_mm;
}

static void apply_measurement(const smc_params *p, const smc_measured *r, double *y, double *tmp)
{
    measure_series(p, r, p->effects.measurement_offset_mm, y, tmp);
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

/* p for run i of c at x: its base values with the fitted parameters set. */
static int params_at(fit_ctx *c, size_t i, const double *x, smc_params *p)
{
    *p = c->base[i];
    for (size_t j = 0; j < c->np; j++) {
        int rc = smc_diag_set_param(p, c->keys[j], x[j], &c->err);
        if (rc)
            return rc;
    }
    return SMC_OK;
}

/* smc_solve_opts.progress: a line on the log once the period has passed
 * since the last (or since the start), so that a long candidate, even one
 * long model run, is not silent. */
static void progress_tick(void *user, double t_s, double t_end_s)
{
    fit_ctx *c = user;
    double now = smc_now_s();
    if (!(c->period > 0) || now < c->t_next)
        return;
    c->t_next = now + c->period;
    char best[64] = "";
    if (isfinite(c->best_rss))
        snprintf(best, sizeof best, ", best RMS so far %.4f mm", sqrt(c->best_rss / (double)run_samples(c)));
    smc_log(c->d->o->log, SMC_LOG_INFO, "  %s%s: running for %.0f s, model run %ld at t = %.0f of %.0f s%s", c->name,
            c->r0 >= c->d->ntrain ? " (held-out runs)" : "", now - c->t0, c->runs + 1, t_s, t_end_s, best);
}

/* Model deflection (observed) of every run at parameters x into c->y. */
static int fit_eval(fit_ctx *c, const double *x)
{
    int reuse = same_model_params(c, x);
    if (!reuse)
        c->cached = 0; /* the cache is overwritten run by run: a failed run leaves it stale */
    size_t off = 0;
    for (size_t i = 0; i < c->nr; i++) {
        const smc_measured *r = c->d->runs[c->r0 + i];
        smc_params p;
        int rc = params_at(c, i, x, &p);
        if (rc)
            return rc;
        if (!reuse) {
            smc_diag_eval_out o = {.y = c->cache + off, .progress = progress_tick, .progress_user = c};
            rc = smc_diag_eval(&p, r, &o, &c->err);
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

/* Model less data on every sample, then the priors: w (x - mean) / sd. */
static int fit_residual(const double *x, double *res, void *user)
{
    fit_ctx *c = user;
    int rc = fit_eval(c, x);
    if (rc)
        return rc;
    size_t off = 0;
    double rss = 0;
    for (size_t i = 0; i < c->nr; i++) {
        const smc_measured *r = c->d->runs[c->r0 + i];
        for (size_t k = 0; k < r->n; k++) {
            res[off + k] = c->y[off + k] - r->deflection_mm[k];
            rss += res[off + k] * res[off + k];
        }
        off += r->n;
    }
    c->best_rss = isfinite(c->best_rss) ? fmin(c->best_rss, rss) : rss;
    for (size_t j = 0; j < c->np; j++)
        if (c->sd[j] > 0)
            res[off++] = c->d->prior_w * (x[j] - c->mean[j]) / c->sd[j];
    return SMC_OK;
}

/* ---- the fit's Jacobian from forward sensitivities ---------------------- */

/* The model columns a sensitivity run gives: parameters whose fields are all
 * of kind SMC_SENS_LIVE (a twin costs two models per key) and not
 * post-processing.  The fields to carry go into off[*noff], and column j
 * takes coef[j][i] of field slot[j][i]. */
typedef struct {
    int use[SMC_DIAG_MAX_PAR];
    size_t nf[SMC_DIAG_MAX_PAR], slot[SMC_DIAG_MAX_PAR][2];
    double coef[SMC_DIAG_MAX_PAR][2];
    size_t off[2 * SMC_DIAG_MAX_PAR], noff;
    int ncol;
} sens_cols;

static size_t field_slot(sens_cols *s, size_t off)
{
    for (size_t i = 0; i < s->noff; i++)
        if (s->off[i] == off)
            return i;
    s->off[s->noff] = off;
    return s->noff++;
}

static void choose_sens_columns(const fit_ctx *c, const int *want, sens_cols *s)
{
    memset(s, 0, sizeof *s);
    for (size_t j = 0; j < c->np; j++) {
        size_t off[2], nf = want[j] && !c->post[j] ? smc_diag_param_fields(c->keys[j], off, s->coef[j]) : 0;
        int live = nf > 0;
        for (size_t i = 0; i < nf; i++)
            live &= smc_model_param_sens_kind(off[i]) == SMC_SENS_LIVE;
        if (!live)
            continue;
        s->use[j] = 1;
        s->nf[j] = nf;
        for (size_t i = 0; i < nf; i++)
            s->slot[j][i] = field_slot(s, off[i]);
        s->ncol++;
    }
}

/* Run i's rows of the chosen columns, from rows0 on: its sensitivity run
 * (the measurement chain, linear, applied to each column after it). */
static int sens_run_rows(fit_ctx *c, const sens_cols *s, size_t i, const double *x, size_t row0, double *J,
                         double *work)
{
    const smc_measured *r = c->d->runs[c->r0 + i];
    size_t n = r->n, ns = s->noff;
    double *y = work, *dy = y + n, *col = dy + n * ns, *tmp = col + n;
    smc_params p;
    int rc = params_at(c, i, x, &p);
    if (rc)
        return rc;
    smc_params q = p;
    q.effects.measurement = 0; /* the sensitivities are of the solver's (then measured) deflection */
    smc_diag_eval_out o = {.y = y, .sens_off = s->off, .nsens = ns, .dy = dy, .progress = progress_tick,
                           .progress_user = c};
    rc = smc_diag_eval(&q, r, &o, &c->err);
    c->runs++;
    SMC_TRY(rc);
    for (size_t j = 0; j < c->np; j++) {
        if (!s->use[j])
            continue;
        for (size_t k = 0; k < n; k++) {
            col[k] = 0;
            for (size_t f = 0; f < s->nf[j]; f++)
                col[k] += s->coef[j][f] * dy[k * ns + s->slot[j][f]];
        }
        if (c->measure)
            measure_series(&p, r, 0.0, col, tmp);
        for (size_t k = 0; k < n; k++)
            J[(row0 + k) * c->np + j] = col[k];
    }
done:
    return rc;
}

/* A sensitivity run for k live keys costs about 1.5 + 0.6 k plain runs on
 * a drive that follows the data's temperature column (measured on a
 * blind-same training run, 241 samples: k = 1 / 2 / 3 / 5 -> 2.4 / 2.5 /
 * 4.1 / 4.5; make bench's bench_sens_cost on a config drive: 1.9 to 2.6 /
 * 2.3 / 2.5 to 3.8 / 3.5 to 4.2).  Against central differences (2 k: the
 * covariance at the solution) that pays from k = 2.  Against the
 * iterations' forward differences (k) it would from k = 4, by 10 % of a
 * Jacobian at k = 5, and there it did not: nominal_refit and
 * stress_free_temps on a blind-same case took 1.1-1.8 s either way (3
 * repeats) along a different path, so the iterations keep differences. */
int smc_diag_sens_pays(size_t k, int central)
{
    return central && 1.5 + 0.6 * (double)k < 2.0 * (double)k;
}

/* smc_fit_jac_fn: the chosen columns of every run, then the prior rows. */
static int fit_jacobian(const double *x, const int *want, int central, double *J, int *have, void *user)
{
    fit_ctx *c = user;
    sens_cols s;
    choose_sens_columns(c, want, &s);
    if (!s.ncol || !smc_diag_sens_pays((size_t)s.ncol, central))
        return SMC_OK;
    size_t nmax = 0, row = 0;
    for (size_t i = 0; i < c->nr; i++)
        nmax = c->d->runs[c->r0 + i]->n > nmax ? c->d->runs[c->r0 + i]->n : nmax;
    double *work = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&work, nmax * (s.noff + 3), sizeof *work, &c->err, "diagnosis"));
    for (size_t i = 0; i < c->nr; row += c->d->runs[c->r0 + i]->n, i++)
        SMC_TRY(sens_run_rows(c, &s, i, x, row, J, work));
    for (size_t a = 0; a < c->np; a++) {
        if (!(c->sd[a] > 0))
            continue;
        for (size_t j = 0; j < c->np; j++)
            if (s.use[j])
                J[row * c->np + j] = j == a ? c->d->prior_w / c->sd[a] : 0.0;
        row++;
    }
    for (size_t j = 0; j < c->np; j++)
        have[j] = s.use[j];
done:
    free(work);
    return rc;
}

static int fit_ctx_init(fit_ctx *c, const diag_ctx *d, const smc_diag_candidate *cd, size_t r0, size_t nr)
{
    int rc = SMC_OK;
    memset(c, 0, sizeof *c);
    c->d = d;
    c->r0 = r0;
    c->nr = nr;
    c->np = cd->np;
    c->name = cd->name;
    c->t0 = smc_now_s();
    c->period = d->o->progress_s == 0 ? 10.0 : d->o->progress_s;
    c->t_next = c->t0 + c->period;
    c->best_rss = NAN;
    for (size_t j = 0; j < cd->np; j++) {
        c->keys[j] = cd->key[j];
        c->post[j] = !strncmp(cd->key[j], "effects.measurement", 19);
        c->sd[j] = cd->nuisance[j] ? cd->prior_sd[j] : 0;
        c->mean[j] = cd->prior_mean[j];
        c->nprior += c->sd[j] > 0;
    }
    size_t n = run_samples(c);
    SMC_TRY(smc_alloc(&c->base, nr, sizeof *c->base, &c->err, "diagnosis"));
    SMC_TRY(smc_alloc(&c->cache, n, sizeof *c->cache, &c->err, "diagnosis"));
    SMC_TRY(smc_alloc(&c->y, 2 * n, sizeof *c->y, &c->err, "diagnosis"));
    for (size_t i = 0; i < nr; i++) {
        smc_params *p = &c->base[i];
        *p = *d->nominal;
        SMC_TRY(smc_config_apply_sets(p, cd->sets, &c->err));
        SMC_TRY(smc_measured_apply_sets(d->runs[r0 + i], p, &c->err));
        SMC_TRY(smc_config_finish(p, &c->err));
        c->measure = p->effects.measurement;
    }
done:
    return rc;
}

static void fit_ctx_clear(fit_ctx *c)
{
    free(c->base);
    free(c->cache);
    free(c->y);
}

/* Residual sum of squares of the data rows at x (c->y then holds the model). */
static double rss_at(fit_ctx *c, const double *x, int *rc)
{
    size_t n = run_samples(c);
    double *res, s = 0;
    if ((*rc = smc_alloc(&res, n + c->nprior, sizeof *res, &c->err, "diagnosis")))
        return NAN;
    *rc = fit_residual(x, res, c);
    for (size_t k = 0; !*rc && k < n; k++)
        s += res[k] * res[k];
    free(res);
    return s;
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

/* Does the candidate's own effect move the model at all?  Its start and the
 * two corners of its effect parameters' box (nuisances at their start)
 * against the nominal model, anywhere on the training runs.  A corner the
 * model cannot run (a heat input twice the nominal's with the least
 * convection overheats the wire: IDA fails) is a corner the effect moves;
 * only the start must run. */
static int screen(fit_ctx *c, const smc_diag_candidate *cd, int *rc)
{
    double x[SMC_DIAG_MAX_PAR], move = 0, tol = fmax(0.01, 0.25 * c->d->noise_mm);
    for (int corner = 0; corner < 3 && !*rc; corner++) {
        for (size_t j = 0; j < cd->np; j++)
            x[j] = cd->nuisance[j] ? cd->prior_mean[j] : (corner == 0 ? cd->x[j] : corner == 1 ? cd->lo[j] : cd->hi[j]);
        if ((*rc = fit_eval(c, x)) && corner > 0) {
            *rc = SMC_OK;
            move = INFINITY;
            continue;
        }
        if (*rc)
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
        /* a bound at zero is the parameter's "none" (no lag, no expansion):
         * ending there is no sign of a fit that wants to go further */
        cd->effect_on_bound |= !cd->nuisance[j] && (res->flags[j] & SMC_FIT_AT_BOUND) &&
                               !(fabs(res->x[j]) < 1e-9 * (fabs(cd->hi[j]) + fabs(cd->lo[j])) && (cd->lo[j] == 0 || cd->hi[j] == 0));
    }
    cd->cond = res->cond;
    cd->identifiable = res->identifiable;
}

/* One least-squares fit of cd from cd->x: the parameters with hold[j] set
 * stay where they are. */
static int fit_once(fit_ctx *c, smc_diag_candidate *cd, const int *hold, int starts, int max_iter, double spread)
{
    smc_fit_param par[SMC_DIAG_MAX_PAR];
    for (size_t j = 0; j < cd->np; j++)
        par[j] = (smc_fit_param){.name = cd->key[j], .value = cd->x[j], .lo = cd->lo[j], .hi = cd->hi[j],
                                 .fixed = hold[j], .log_scale = cd->lo[j] > 0 && cd->hi[j] / cd->lo[j] > 50,
                                 .spread = spread};
    smc_fit_opts fo = smc_fit_opts_default();
    fo.starts = starts;
    fo.xtol = 1e-4;
    fo.seed = c->d->o->seed;
    fo.max_iter = max_iter;
    fo.fd_step = 1e-3; /* above the integrator's noise (rtol 1e-6) */
    fo.jacobian = fit_jacobian;
    smc_fit_result res;
    int rc = SMC_OK;
    memset(&res, 0, sizeof res);
    SMC_TRY(smc_fit_run(par, cd->np, c->d->ntot + c->nprior, fit_residual, c, &fo, &res, &c->err));
    store_fit(cd, &res);
done:
    smc_fit_result_clear(&res);
    return rc;
}

/* Without polish: the candidate's own parameters, the nuisances held where
 * the nuisance-only fit left them (multi-start: the effects' ranges are
 * wide; a pair one start, from its parts' fits; a switch without
 * parameters re-fits the nuisances with it on).  With polish: everything
 * together from cd->x (one start, a few iterations: the nuisances only
 * re-balance).  nominal_refit (nuisances alone): one start from cd->x, the
 * stage runs it from several (diagnose.c). */
static int fit_candidate(fit_ctx *c, smc_diag_candidate *cd, int polish)
{
    const smc_diag_opts *o = c->d->o;
    int hold[SMC_DIAG_MAX_PAR], none[SMC_DIAG_MAX_PAR] = {0}, own = 0;
    int starts = o->starts > 0 ? o->starts : 2, iter = o->max_iter > 0 ? o->max_iter : 15;
    if (cd->evaluate_only)
        starts = 1;
    for (size_t j = 0; j < cd->np; j++)
        hold[j] = cd->nuisance[j], own += !cd->nuisance[j];
    if (!strcmp(cd->name, "nominal_refit")) /* one start: the stage starts it from several scan points */
        return fit_once(c, cd, none, 1, iter, 0);
    if (own == (int)cd->np)
        return fit_once(c, cd, none, starts, iter, 0);
    if (polish)
        return fit_once(c, cd, none, 1, 6, 0);
    if (strchr(cd->name, '+')) /* a pair starts where each part's own fit ended: one start */
        starts = 1;
    if (!own) /* a switch without parameters: the nuisances re-fitted with it on */
        return fit_once(c, cd, none, 1, iter, 0);
    return fit_once(c, cd, hold, own > 1 ? starts : 1, iter, 0);
}

/* An evaluated-only candidate's measurement-chain parameters (in a pair):
 * fitted on the one costly model run they post-process (fit_eval's cache). */
static int fit_post(fit_ctx *c, smc_diag_candidate *cd)
{
    int hold[SMC_DIAG_MAX_PAR], any = 0;
    for (size_t j = 0; j < cd->np; j++) {
        hold[j] = cd->nuisance[j] || !c->post[j];
        any |= !hold[j];
    }
    return any ? fit_once(c, cd, hold, 1, 15, 0) : SMC_OK;
}

/* Prior part of the objective at x: sum of (w (x - mean) / sd)^2 over the
 * parameters with a prior (sd > 0). */
static double prior_sum(double w, size_t np, const double *x, const double *mean, const double *sd)
{
    double s = 0;
    for (size_t j = 0; j < np; j++)
        if (sd[j] > 0) {
            double z = w * (x[j] - mean[j]) / sd[j];
            s += z * z;
        }
    return s;
}

static double prior_cost(const fit_ctx *c, const double *x)
{
    return prior_sum(c->d->prior_w, c->np, x, c->mean, c->sd);
}

double smc_diag_prior_cost(const diag_ctx *d, const smc_diag_candidate *cd)
{
    double sd[SMC_DIAG_MAX_PAR];
    for (size_t j = 0; j < cd->np; j++)
        sd[j] = cd->nuisance[j] ? cd->prior_sd[j] : 0;
    return prior_sum(d->prior_w, cd->np, cd->x, cd->prior_mean, sd);
}

/* An evaluated-only candidate's nuisances re-balanced by Gauss-Newton steps
 * that borrow the nuisance Jacobian of the cheap nominal model (d->J_nuis,
 * at nominal_refit's values): a costly run is made only to check each step.
 * The nuisances are the candidate's last NNUIS parameters. */
#define MAX_NUIS 8
static int rebalance(fit_ctx *c, smc_diag_candidate *cd)
{
    size_t n = run_samples(c), m = c->d->nnuis, j0 = cd->np - m;
    double x[SMC_DIAG_MAX_PAR], best;
    int rc = SMC_OK;
    if (!c->d->J_nuis || m == 0 || m > MAX_NUIS)
        return SMC_OK;
    memcpy(x, cd->x, cd->np * sizeof *x);
    best = rss_at(c, x, &rc) + prior_cost(c, x);
    for (int it = 0; it < 2 && !rc; it++) {
        double A[MAX_NUIS * MAX_NUIS] = {0}, b[MAX_NUIS] = {0}, dx[MAX_NUIS];
        for (size_t k = 0, i = 0, k0 = 0; k < n; k++) {
            while (k - k0 >= c->d->runs[c->r0 + i]->n)
                k0 += c->d->runs[c->r0 + i++]->n;
            double r = c->y[k] - c->d->runs[c->r0 + i]->deflection_mm[k - k0];
            for (size_t a = 0; a < m; a++) {
                b[a] -= c->d->J_nuis[k * m + a] * r;
                for (size_t e = 0; e < m; e++)
                    A[a * m + e] += c->d->J_nuis[k * m + a] * c->d->J_nuis[k * m + e];
            }
        }
        for (size_t a = 0; a < m; a++) {
            double w = c->d->prior_w / c->sd[j0 + a];
            A[a * m + a] += w * w;
            b[a] -= w * w * (x[j0 + a] - c->mean[j0 + a]);
        }
        gsl_matrix_view Av = gsl_matrix_view_array(A, m, m);
        gsl_vector_view bv = gsl_vector_view_array(b, m), xv = gsl_vector_view_array(dx, m);
        if (gsl_linalg_cholesky_decomp1(&Av.matrix) || gsl_linalg_cholesky_solve(&Av.matrix, &bv.vector, &xv.vector))
            break;
        double xt[SMC_DIAG_MAX_PAR];
        memcpy(xt, x, cd->np * sizeof *xt);
        for (size_t a = 0; a < m; a++)
            xt[j0 + a] = fmin(fmax(x[j0 + a] + dx[a], cd->lo[j0 + a]), cd->hi[j0 + a]);
        double cost = rss_at(c, xt, &rc) + prior_cost(c, xt);
        if (rc || !(cost < best))
            break;
        best = cost;
        memcpy(x, xt, cd->np * sizeof *x);
    }
    memcpy(cd->x, x, cd->np * sizeof *x);
    return rc;
}

/* The held-out runs predicted at cd->x, parameters unchanged: their RSS. */
static int holdout_rss(const diag_ctx *d, smc_diag_candidate *cd, smc_error *err)
{
    fit_ctx h;
    int rc = SMC_OK;
    SMC_TRY(fit_ctx_init(&h, d, cd, d->ntrain, d->nhold));
    cd->rss_hold = rss_at(&h, cd->x, &rc);
done:
    if (rc)
        smc_error_set(err, rc, "held-out runs: %s", h.err.msg);
    cd->model_runs += h.runs;
    fit_ctx_clear(&h);
    return rc;
}

/* The candidate's line on the log: what was done, its RMS, and "no help"
 * when it fits worse than nominal_refit already did (the ranking says the
 * rest, smc_diag_candidate_help). */
static void log_candidate(const diag_ctx *d, const smc_diag_candidate *cd, int polish, long runs, double t0)
{
    double dt = smc_now_s() - t0;
    if (cd->status) {
        smc_log(d->o->log, SMC_LOG_INFO, "%-34s failed (%ld runs, %.1f s): %s", cd->name, runs, dt, cd->msg);
        return;
    }
    const char *what = cd->no_signature ? "no signature (no help)," : cd->evaluate_only ? "evaluated (not fitted),"
                       : polish ? "polished," : "fitted,";
    char note[96] = "";
    if (!cd->no_signature && d->rms_refit > 0 && smc_diag_fits_worse(cd->after.rms_mm, d->rms_refit) &&
        strcmp(cd->name, "nominal_refit"))
        snprintf(note, sizeof note, "; no help: fits worse than the nominal refit (%.4f mm)", d->rms_refit);
    smc_log(d->o->log, SMC_LOG_INFO, "%-34s %s rms %.4f mm (%ld runs, %.1f s)%s", cd->name, what, cd->after.rms_mm,
            runs, dt, note);
}

void smc_diag_run_candidate(const diag_ctx *d, smc_diag_candidate *cd, int polish)
{
    double t0 = smc_now_s();
    fit_ctx c;
    size_t neffect = 0;
    int rc = SMC_OK;
    for (size_t j = 0; j < cd->np; j++)
        neffect += !cd->nuisance[j];
    SMC_TRY(fit_ctx_init(&c, d, cd, 0, d->ntrain)); /* c is freeable even when this fails */
    if (neffect && !strchr(cd->name, '+') && !polish) {
        cd->no_signature = screen(&c, cd, &rc);
        SMC_TRY(rc);
    }
    if (cd->np && !cd->no_signature && !cd->evaluate_only)
        SMC_TRY(fit_candidate(&c, cd, polish));
    if (cd->evaluate_only) {
        SMC_TRY(fit_post(&c, cd));
        SMC_TRY(rebalance(&c, cd));
    }
    cd->rss = rss_at(&c, cd->x, &rc);
    gap_of(&c, &cd->after);
    SMC_TRY(rc);
    if (d->nhold)
        SMC_TRY(holdout_rss(d, cd, &c.err));
done:
    cd->polished |= polish;
    cd->status = rc;
    if (rc)
        snprintf(cd->msg, sizeof cd->msg, "%.255s", c.err.msg);
    cd->model_runs += c.runs;
    cd->wall_s += smc_now_s() - t0;
    log_candidate(d, cd, polish, c.runs, t0);
    fit_ctx_clear(&c);
}

double smc_diag_objective(const diag_ctx *d, smc_diag_candidate *cd)
{
    double t0 = smc_now_s(), cost = NAN;
    fit_ctx c;
    int rc = SMC_OK;
    SMC_TRY(fit_ctx_init(&c, d, cd, 0, d->ntrain));
    cost = rss_at(&c, cd->x, &rc) + smc_diag_prior_cost(d, cd);
done:
    cd->model_runs += c.runs;
    cd->wall_s += smc_now_s() - t0;
    fit_ctx_clear(&c);
    return rc ? NAN : cost;
}

int smc_diag_predict(const diag_ctx *d, const smc_diag_candidate *cd, size_t nr, double *y, smc_error *err)
{
    fit_ctx c;
    int rc = SMC_OK;
    SMC_TRY(fit_ctx_init(&c, d, cd, 0, nr));
    SMC_TRY(fit_eval(&c, cd->x));
    memcpy(y, c.y, run_samples(&c) * sizeof *y);
done:
    if (rc)
        smc_error_set(err, rc, "diagnosis: %s on all runs: %s", cd->name, c.err.msg);
    fit_ctx_clear(&c);
    return rc;
}

int smc_diag_jacobian(const diag_ctx *d, const smc_diag_candidate *cd, const int *hold, int central, double *J,
                      int *have, smc_error *err)
{
    fit_ctx c;
    int want[SMC_DIAG_MAX_PAR];
    int rc = SMC_OK;
    for (size_t j = 0; j < cd->np; j++)
        want[j] = !(hold && hold[j]), have[j] = 0;
    SMC_TRY(fit_ctx_init(&c, d, cd, 0, d->ntrain));
    SMC_TRY(fit_jacobian(cd->x, want, central, J, have, &c));
done:
    if (rc)
        smc_error_set(err, rc, "diagnosis: %s: %s", cd->name, c.err.msg);
    fit_ctx_clear(&c);
    return rc;
}
