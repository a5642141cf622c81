/* Bounded nonlinear least squares with multi-start and covariance (fit.h). */
#include "smc/fit.h"
#include "studies/fit_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_blas.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_linalg.h>
#include <gsl/gsl_multifit_nlinear.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "util/internal.h"

#define PENALTY_FACTOR 1e3 /* refused points: residuals this many start RMS */
#define MAX_DRAWS 100      /* redraws of a refused multi-start point */
#define BOUND_TOL 1e-4     /* distance to a bound, in parts of the mapped range, that counts as "at" it */
#define NULL_PART 0.3      /* |V_jk| above which parameter j takes part in direction k */
#define FD_STEP_FWD 1e-7   /* Jacobian steps in z (times max(1, |z|)): forward differences in */
#define FD_STEP_CTR 1e-5   /* the iterations, central ones for the covariance */
#define MAX_ITER 200       /* smc_fit_opts defaults (smc_fit_opts_default; also for a 0 there) */
#define COND_MAX 1e10
#define XTOL 1e-9
#define KEEP 1

/* ---- parameter transforms ------------------------------------------------ */

enum { MAP_NONE, MAP_LO, MAP_HI, MAP_BOTH };

static int map_kind(const smc_fit_param *p)
{
    int lo = isfinite(p->lo), hi = isfinite(p->hi);
    return lo && hi ? MAP_BOTH : lo ? MAP_LO : hi ? MAP_HI : MAP_NONE;
}

/* Bounds of the mapped coordinate (ln x for log_scale). */
static void mapped_bounds(const smc_fit_param *p, double *a, double *b)
{
    *a = p->log_scale ? log(p->lo) : p->lo;
    *b = p->log_scale ? log(p->hi) : p->hi;
}

static double to_x_raw(const smc_fit_param *p, double z)
{
    double a, b;
    switch (map_kind(p)) {
    case MAP_BOTH:
        mapped_bounds(p, &a, &b);
        a += (b - a) * 0.5 * (1.0 + tanh(z));
        return p->log_scale ? exp(a) : a;
    case MAP_LO: return p->lo + exp(z);
    case MAP_HI: return p->hi - exp(z);
    default: return z;
    }
}

/* x(z), kept inside the bounds against round-off (exp(ln hi) may exceed hi). */
static double to_x(const smc_fit_param *p, double z)
{
    return fmin(fmax(to_x_raw(p, z), p->lo), p->hi);
}

/* dx/dz at z (the chain-rule factor). */
static double dx_dz(const smc_fit_param *p, double z)
{
    double a, b, t = tanh(z);
    switch (map_kind(p)) {
    case MAP_BOTH:
        mapped_bounds(p, &a, &b);
        return 0.5 * (b - a) * (1.0 - t * t) * (p->log_scale ? to_x(p, z) : 1.0);
    case MAP_LO: return exp(z);
    case MAP_HI: return -exp(z);
    default: return 1.0;
    }
}

/* The mapped coordinate of x (ln x for log_scale) and the mapped bounds. */
static double mapped_x(const smc_fit_param *p, double x, double *a, double *b)
{
    mapped_bounds(p, a, b);
    return p->log_scale ? log(x) : x;
}

/* Distances of x to its lower and upper bound (in the mapped coordinate
 * when both are finite; INFINITY for none) and the length they are measured
 * in: the mapped range, or max(1, |bound|) for a one-sided one. */
typedef struct bound_gap {
    double lo, hi, unit;
} bound_gap;

static bound_gap gaps(const smc_fit_param *p, double x)
{
    double a, b, m;
    switch (map_kind(p)) {
    case MAP_BOTH:
        m = mapped_x(p, x, &a, &b);
        return (bound_gap){.lo = m - a, .hi = b - m, .unit = b - a};
    case MAP_LO: return (bound_gap){.lo = x - p->lo, .hi = INFINITY, .unit = fmax(1.0, fabs(p->lo))};
    case MAP_HI: return (bound_gap){.lo = INFINITY, .hi = p->hi - x, .unit = fmax(1.0, fabs(p->hi))};
    default: return (bound_gap){.lo = INFINITY, .hi = INFINITY, .unit = 1.0};
    }
}

/* Inverse map; x is first pulled a little inside the bounds. */
static double to_z(const smc_fit_param *p, double x)
{
    double a, b, m;
    bound_gap g = gaps(p, x);
    switch (map_kind(p)) {
    case MAP_BOTH:
        m = mapped_x(p, x, &a, &b);
        m = fmin(fmax(m, a + 1e-9 * (b - a)), b - 1e-9 * (b - a));
        return atanh(2.0 * (m - a) / (b - a) - 1.0);
    case MAP_LO: return log(fmax(g.lo, 1e-12 * g.unit));
    case MAP_HI: return log(fmax(g.hi, 1e-12 * g.unit));
    default: return x;
    }
}

static int at_bound(const smc_fit_param *p, double x)
{
    bound_gap g = gaps(p, x);
    return g.lo <= BOUND_TOL * g.unit || g.hi <= BOUND_TOL * g.unit;
}

static int check_params(const smc_fit_param *par, size_t np, size_t n, size_t *nfree, smc_error *err)
{
    *nfree = 0;
    for (size_t j = 0; j < np; j++) {
        const smc_fit_param *p = &par[j];
        if (p->fixed)
            continue;
        (*nfree)++;
        if (!(p->lo < p->hi) || isnan(p->lo) || isnan(p->hi))
            return smc_error_set(err, SMC_EINVAL, "fit parameter %s: bounds [%g, %g] are empty", p->name, p->lo, p->hi);
        if (!isfinite(p->value) || p->value < p->lo || p->value > p->hi)
            return smc_error_set(err, SMC_EINVAL, "fit parameter %s: start %g is outside [%g, %g]", p->name,
                                 p->value, p->lo, p->hi);
        if (p->log_scale && (map_kind(p) != MAP_BOTH || p->lo <= 0))
            return smc_error_set(err, SMC_EINVAL, "fit parameter %s: log scale needs finite positive bounds", p->name);
    }
    if (*nfree == 0)
        return smc_error_set(err, SMC_EINVAL, "no free parameter to fit");
    if (n <= *nfree)
        return smc_error_set(err, SMC_EINVAL, "%zu data points for %zu fitted parameters: need at least %zu",
                             n, *nfree, *nfree + 1);
    return SMC_OK;
}

/* ---- residual wrapper ------------------------------------------------------ */

typedef struct fit_ctx {
    const smc_fit_param *par;
    size_t np, n, nfree;
    smc_fit_fn fn;
    void *user;
    double penalty; /* residual value of a refused point */
    int (*adjust)(double *x, void *user);
    int have_last;         /* zlast, flast hold an evaluation */
    double h_fwd, h_ctr;   /* difference steps in z */
    double xtol;           /* step-size convergence test */
    smc_fit_jac_fn jac;    /* the caller's Jacobian (NULL: differences only) */
    /* scratch arrays, carved from one block (scratch_alloc; free(scratch)) */
    void *scratch;
    double *x;             /* np: full parameter vector (fixed values in place) */
    double *zt, *fp, *fm;  /* Jacobian work: nfree, n, n */
    double *zlast, *flast; /* the last residual evaluation (nfree, n) */
    double *Jx;            /* n x np values of the caller's Jacobian in x (NULL without one) */
    size_t *idx;           /* nfree: free parameter k is par[idx[k]] */
    int *want, *have;      /* np: columns asked for, columns it filled */
} fit_ctx;

/* The scratch arrays of c in one zeroed block: the doubles first, then the
 * size_t and int arrays, so that each starts at its type's alignment. */
static int scratch_alloc(fit_ctx *c, smc_error *err)
{
    size_t nJ = c->jac ? c->n * c->np : 0, nd = c->np + 2 * c->nfree + 3 * c->n + nJ;
    int rc = smc_alloc(&c->scratch, 1, nd * sizeof(double) + c->nfree * sizeof(size_t) + 2 * c->np * sizeof(int) + 1,
                       err, "fit");
    if (rc)
        return rc;
    c->x = c->scratch;
    c->zt = c->x + c->np;
    c->zlast = c->zt + c->nfree;
    c->fp = c->zlast + c->nfree;
    c->fm = c->fp + c->n;
    c->flast = c->fm + c->n;
    c->Jx = c->jac ? c->flast + c->n : NULL;
    c->idx = (size_t *)(c->flast + c->n + nJ);
    c->want = (int *)(c->idx + c->nfree);
    c->have = c->want + c->np;
    return SMC_OK;
}

static void z_to_full(fit_ctx *c, const double *z)
{
    for (size_t k = 0; k < c->nfree; k++)
        c->x[c->idx[k]] = to_x(&c->par[c->idx[k]], z[k]);
}

/* User residuals at the current c->x; 0 if accepted and finite. */
static int eval_user(fit_ctx *c, double *r)
{
    if (c->fn(c->x, r, c->user) != SMC_OK)
        return -1;
    for (size_t i = 0; i < c->n; i++)
        if (!isfinite(r[i]))
            return -1;
    return 0;
}

static int gsl_f(const gsl_vector *z, void *vc, gsl_vector *f)
{
    fit_ctx *c = vc;
    z_to_full(c, z->data);
    if (eval_user(c, f->data) != 0)
        gsl_vector_set_all(f, c->penalty);
    memcpy(c->zlast, z->data, c->nfree * sizeof *c->zlast);
    memcpy(c->flast, f->data, c->n * sizeof *c->flast);
    c->have_last = 1;
    return GSL_SUCCESS;
}

/* f at z into out, reusing the last evaluation when it was at z (the trust
 * region evaluates f at a point just before its Jacobian). */
static void f_at(fit_ctx *c, const gsl_vector *z, double *out)
{
    if (c->have_last && !memcmp(c->zlast, z->data, c->nfree * sizeof *c->zlast)) {
        memcpy(out, c->flast, c->n * sizeof *out);
        return;
    }
    gsl_vector_view o = gsl_vector_view_array(out, c->n);
    gsl_f(z, c, &o.vector);
}

/* Column k of the Jacobian by differences in z with an absolute step (GSL's
 * own step is relative to |z| and vanishes at z = 0, the centre of a
 * bounded range): central (fm holds f(z - h)) or forward (fm holds f(z)). */
static void jac_column(fit_ctx *c, const gsl_vector *z, size_t k, int central, gsl_matrix *J)
{
    gsl_vector_view zt = gsl_vector_view_array(c->zt, c->nfree), fp = gsl_vector_view_array(c->fp, c->n);
    gsl_vector_view fm = gsl_vector_view_array(c->fm, c->n);
    double zk = gsl_vector_get(z, k), h = (central ? c->h_ctr : c->h_fwd) * fmax(1.0, fabs(zk));
    gsl_vector_memcpy(&zt.vector, z);
    c->zt[k] = zk + h;
    gsl_f(&zt.vector, c, &fp.vector);
    if (central) {
        c->zt[k] = zk - h;
        gsl_f(&zt.vector, c, &fm.vector);
    }
    for (size_t i = 0; i < c->n; i++)
        gsl_matrix_set(J, i, k, (c->fp[i] - c->fm[i]) / (central ? 2.0 * h : h));
}

/* The columns of J (in z) that the caller's Jacobian gives at z, by the
 * chain rule J_z = J_x dx/dz; c->have[j] marks them (none without one, or
 * when it refuses the point or gives a non-finite value). */
static void user_columns(fit_ctx *c, const gsl_vector *z, int central, gsl_matrix *J)
{
    memset(c->have, 0, c->np * sizeof *c->have);
    if (!c->jac)
        return;
    z_to_full(c, z->data);
    for (size_t j = 0; j < c->np; j++)
        c->want[j] = !c->par[j].fixed;
    if (c->jac(c->x, c->want, central, c->Jx, c->have, c->user) != SMC_OK) {
        memset(c->have, 0, c->np * sizeof *c->have);
        return;
    }
    for (size_t k = 0; k < c->nfree; k++) {
        size_t j = c->idx[k];
        double d = dx_dz(&c->par[j], gsl_vector_get(z, k));
        for (size_t i = 0; c->have[j] && i < c->n; i++)
            c->have[j] = isfinite(c->Jx[i * c->np + j]);
        for (size_t i = 0; c->have[j] && i < c->n; i++)
            gsl_matrix_set(J, i, k, c->Jx[i * c->np + j] * d);
    }
}

/* The columns the caller's Jacobian left by differences: forward in the
 * iterations (they only need a descent model), central at the solution
 * (the covariance). */
static int difference_columns(fit_ctx *c, const gsl_vector *z, int central, gsl_matrix *J)
{
    double *f0 = NULL;
    for (size_t k = 0; k < c->nfree; k++) {
        if (c->have[c->idx[k]])
            continue;
        if (!central && !f0) {
            if (!(f0 = malloc(c->n * sizeof *f0)))
                return GSL_ENOMEM;
            f_at(c, z, f0);
        }
        if (!central)
            memcpy(c->fm, f0, c->n * sizeof *f0);
        jac_column(c, z, k, central, J);
    }
    free(f0);
    return GSL_SUCCESS;
}

static int gsl_df(const gsl_vector *z, void *vc, gsl_matrix *J)
{
    fit_ctx *c = vc;
    user_columns(c, z, 0, J);
    return difference_columns(c, z, 0, J);
}

static void central_jacobian(fit_ctx *c, const gsl_vector *z, gsl_matrix *J)
{
    user_columns(c, z, 1, J);
    difference_columns(c, z, 1, J);
}

/* ---- one solver run -------------------------------------------------------- */

typedef struct run_out {
    double rss;
    int status, iterations;
    gsl_vector *z; /* final z */
    gsl_matrix *J; /* Jacobian in z at z */
} run_out;

static int solve_once(fit_ctx *c, gsl_multifit_nlinear_workspace *w, const double *z0, int max_iter,
                      run_out *o)
{
    gsl_multifit_nlinear_fdf fdf = {.f = gsl_f, .df = gsl_df, .fvv = NULL, .n = c->n, .p = c->nfree, .params = c};
    gsl_vector_const_view zv = gsl_vector_const_view_array(z0, c->nfree);
    int info = 0;
    if (gsl_multifit_nlinear_init(&zv.vector, &fdf, w) != GSL_SUCCESS)
        return -1;
    o->status = gsl_multifit_nlinear_driver((size_t)max_iter, c->xtol, 1e-12, 0.0, NULL, NULL, &info, w);
    gsl_vector *f = gsl_multifit_nlinear_residual(w);
    gsl_blas_ddot(f, f, &o->rss);
    o->iterations = (int)gsl_multifit_nlinear_niter(w);
    gsl_vector_memcpy(o->z, gsl_multifit_nlinear_position(w));
    gsl_matrix_memcpy(o->J, gsl_multifit_nlinear_jac(w));
    return isfinite(o->rss) ? 0 : -1;
}

/* A random value for p: uniform over the bounds at quantile q (spread >= 1),
 * else Gaussian around its start in the mapped coordinate (x or ln x) with
 * p->spread of the bound range (of |x| + 1 when unbounded) as standard
 * deviation; clipped to the bounds. */
static double draw_value(const smc_fit_param *p, gsl_rng *rng, double q)
{
    double a, b, x, w = p->spread > 0 ? p->spread : SMC_FIT_SPREAD;
    if (map_kind(p) != MAP_BOTH) {
        x = p->value + gsl_ran_gaussian(rng, w * (fabs(p->value) + 1.0));
        return fmin(fmax(x, p->lo), p->hi);
    }
    mapped_bounds(p, &a, &b);
    if (w >= 1)
        x = a + (b - a) * q;
    else
        x = fmin(fmax((p->log_scale ? log(p->value) : p->value) + gsl_ran_gaussian(rng, w * (b - a)), a), b);
    return p->log_scale ? exp(x) : x;
}

/* Start s (1..ns-1) of the multi-start, redrawn while the model refuses it:
 * the first attempt uses the stratified quantiles q[k * (ns - 1) + s - 1],
 * redraws fresh uniform ones. */
static int draw_start(fit_ctx *c, gsl_rng *rng, const double *q, int s, int ns, double *z, double *r)
{
    for (int d = 0; d < MAX_DRAWS; d++) {
        for (size_t k = 0; k < c->nfree; k++) {
            double qk = d == 0 ? q[k * (size_t)(ns - 1) + (size_t)(s - 1)] : gsl_rng_uniform_pos(rng);
            c->x[c->idx[k]] = draw_value(&c->par[c->idx[k]], rng, qk);
        }
        if (c->adjust && c->adjust(c->x, c->user) != 0)
            continue;
        for (size_t k = 0; k < c->nfree; k++)
            z[k] = to_z(&c->par[c->idx[k]], c->x[c->idx[k]]);
        z_to_full(c, z);
        if (eval_user(c, r) == 0)
            return 0;
    }
    return -1;
}

/* Stratified quantiles: for each free parameter a random permutation of the
 * ns - 1 slices, a random point in each; a group shares its first member's. */
static void stratify(const fit_ctx *c, gsl_rng *rng, int ns, double *q)
{
    size_t m = (size_t)(ns - 1);
    for (size_t k = 0; k < c->nfree; k++) {
        const smc_fit_param *p = &c->par[c->idx[k]];
        size_t lead = k;
        for (size_t j = 0; j < k && p->group > 0 && lead == k; j++)
            lead = c->par[c->idx[j]].group == p->group ? j : k;
        if (lead != k) {
            memcpy(q + k * m, q + lead * m, m * sizeof *q);
            continue;
        }
        for (size_t s = 0; s < m; s++)
            q[k * m + s] = (double)s;
        gsl_ran_shuffle(rng, q + k * m, m, sizeof *q);
        for (size_t s = 0; s < m; s++)
            q[k * m + s] = (q[k * m + s] + gsl_rng_uniform_pos(rng)) / (double)m;
    }
}

/* ---- covariance and diagnostics ------------------------------------------ */

/* Free parameters that take part in the covariance: not at a bound, with an
 * effect on the residuals.  Fills the column-scaled Jacobian in x. */
static size_t cov_columns(const fit_ctx *c, const run_out *best, smc_fit_result *res, size_t *col,
                          double *scale, gsl_matrix *Js)
{
    size_t m = 0;
    for (size_t k = 0; k < c->nfree; k++) {
        size_t j = c->idx[k];
        double zk = gsl_vector_get(best->z, k), g = dx_dz(&c->par[j], zk);
        gsl_vector_const_view jz = gsl_matrix_const_column(best->J, k);
        double nz = gsl_blas_dnrm2(&jz.vector);
        if (at_bound(&c->par[j], res->x[j]) || g == 0.0) {
            res->flags[j] |= SMC_FIT_AT_BOUND;
            continue;
        }
        if (nz == 0.0) {
            res->flags[j] |= SMC_FIT_NO_EFFECT | SMC_FIT_UNDETERMINED;
            continue;
        }
        /* chain rule: dr/dx = dr/dz / (dx/dz); column scaled to unit norm */
        scale[m] = nz / fabs(g);
        gsl_vector_view dst = gsl_matrix_column(Js, m);
        gsl_vector_memcpy(&dst.vector, &jz.vector);
        gsl_vector_scale(&dst.vector, 1.0 / nz * (g > 0 ? 1.0 : -1.0));
        col[m++] = j;
    }
    return m;
}

/* Flag parameters that take part in directions with singular value <= lim. */
static void flag_null_directions(const gsl_matrix *V, const gsl_vector *S, size_t m, double lim,
                                 const size_t *col, smc_fit_result *res)
{
    for (size_t k = 0; k < m; k++) {
        if (gsl_vector_get(S, k) > lim)
            continue;
        for (size_t i = 0; i < m; i++)
            if (fabs(gsl_matrix_get(V, i, k)) >= NULL_PART)
                res->flags[col[i]] |= SMC_FIT_UNDETERMINED;
    }
}

/* Cov = s^2 D^-1 V S^-2 V^T D^-1 over the retained singular directions. */
static void fill_covariance(const gsl_matrix *V, const gsl_vector *S, size_t m, const size_t *col,
                            const double *scale, double s2, smc_fit_result *res, double *cov)
{
    double smax = gsl_vector_get(S, 0);
    for (size_t a = 0; a < m; a++)
        for (size_t b = 0; b < m; b++) {
            double sum = 0;
            for (size_t k = 0; k < m; k++) {
                double sk = gsl_vector_get(S, k);
                if (sk > SMC_FIT_RCOND * smax)
                    sum += gsl_matrix_get(V, a, k) * gsl_matrix_get(V, b, k) / (sk * sk);
            }
            cov[a * m + b] = s2 * sum / (scale[a] * scale[b]);
        }
    /* a parameter in a dropped direction has no finite standard error */
    for (size_t a = 0; a < m; a++) {
        int dropped = 0;
        for (size_t k = 0; k < m; k++)
            dropped |= gsl_vector_get(S, k) <= SMC_FIT_RCOND * smax && fabs(gsl_matrix_get(V, a, k)) >= NULL_PART;
        res->se[col[a]] = dropped ? NAN : sqrt(cov[a * m + a]);
    }
}

static void fill_correlations(size_t m, const size_t *col, const double *cov, smc_fit_result *res)
{
    for (size_t a = 0; a < m; a++)
        for (size_t b = 0; b < m; b++) {
            size_t i = col[a], j = col[b];
            if (isfinite(res->se[i]) && isfinite(res->se[j]) && res->se[i] > 0 && res->se[j] > 0)
                res->corr[i * res->np + j] = cov[a * m + b] / sqrt(cov[a * m + a] * cov[b * m + b]);
        }
}

static int covariance(const fit_ctx *c, const run_out *best, double cond_max, smc_fit_result *res,
                      smc_error *err)
{
    size_t nf = c->nfree, *col = NULL;
    double *scale = NULL, *cov = NULL;
    gsl_matrix *Js = NULL, *V = NULL;
    gsl_vector *S = NULL, *work = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&col, nf, sizeof *col, err, "fit"));
    SMC_TRY(smc_alloc(&scale, nf, sizeof *scale, err, "fit"));
    SMC_TRY(smc_alloc(&cov, nf * nf, sizeof *cov, err, "fit"));
    SMC_TRY(smc_alloc_check(Js = gsl_matrix_alloc(c->n, nf), c->n * nf, sizeof(double), err, "fit"));
    SMC_TRY(smc_alloc_check(V = gsl_matrix_alloc(nf, nf), nf * nf, sizeof(double), err, "fit"));
    SMC_TRY(smc_alloc_check(S = gsl_vector_alloc(nf), nf, sizeof(double), err, "fit"));
    SMC_TRY(smc_alloc_check(work = gsl_vector_alloc(nf), nf, sizeof(double), err, "fit"));
    size_t m = cov_columns(c, best, res, col, scale, Js);
    res->cond = m ? INFINITY : NAN;
    if (m > 0) {
        gsl_matrix_view A = gsl_matrix_submatrix(Js, 0, 0, c->n, m);
        gsl_matrix_view Vm = gsl_matrix_submatrix(V, 0, 0, m, m);
        gsl_vector_view Sm = gsl_vector_subvector(S, 0, m), wm = gsl_vector_subvector(work, 0, m);
        SMC_CHECK(gsl_linalg_SV_decomp(&A.matrix, &Vm.matrix, &Sm.vector, &wm.vector) == GSL_SUCCESS, err,
                  SMC_ENUMERIC, "fit: SVD of the Jacobian failed");
        double smax = gsl_vector_get(&Sm.vector, 0), smin = gsl_vector_get(&Sm.vector, m - 1);
        res->cond = smin > 0 ? (smax / smin) * (smax / smin) : INFINITY;
        flag_null_directions(&Vm.matrix, &Sm.vector, m, SMC_FIT_RCOND * smax, col, res);
        if (res->cond > cond_max)
            flag_null_directions(&Vm.matrix, &Sm.vector, m, smin, col, res);
        fill_covariance(&Vm.matrix, &Sm.vector, m, col, scale, res->s * res->s, res, cov);
        fill_correlations(m, col, cov, res);
    }
done:
    free(col);
    free(scale);
    free(cov);
    gsl_matrix_free(Js);
    gsl_matrix_free(V);
    gsl_vector_free(S);
    gsl_vector_free(work);
    return rc;
}

static void summarise(const smc_fit_param *par, double cond_max, smc_fit_result *res)
{
    res->identifiable = isfinite(res->cond) && res->cond <= cond_max;
    for (size_t j = 0; j < res->np; j++) {
        if (par[j].fixed) {
            res->flags[j] = SMC_FIT_FIXED;
            continue;
        }
        if (isfinite(res->se[j]) && res->se[j] > fabs(res->x[j]))
            res->flags[j] |= SMC_FIT_SE_LARGE;
        if (res->flags[j])
            res->identifiable = 0;
    }
}

/* ---- driver ------------------------------------------------------------------ */

/* res's arrays (the caller clears res also on failure). */
static int alloc_result(smc_fit_result *res, size_t np, size_t n, size_t nfree, smc_error *err)
{
    memset(res, 0, sizeof *res);
    res->n = n;
    res->np = np;
    res->nfree = nfree;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&res->x, np, sizeof *res->x, err, "fit"));
    SMC_TRY(smc_alloc(&res->se, np, sizeof *res->se, err, "fit"));
    SMC_TRY(smc_alloc(&res->corr, np * np, sizeof *res->corr, err, "fit"));
    SMC_TRY(smc_alloc(&res->flags, np, sizeof *res->flags, err, "fit"));
    SMC_TRY(smc_alloc(&res->r, n, sizeof *res->r, err, "fit"));
    for (size_t j = 0; j < np; j++)
        res->se[j] = NAN;
    for (size_t j = 0; j < np * np; j++)
        res->corr[j] = j % (np + 1) == 0 ? 1.0 : NAN;
done:
    return rc;
}

void smc_fit_result_clear(smc_fit_result *res)
{
    if (!res)
        return;
    free(res->x);
    free(res->se);
    free(res->corr);
    free(res->flags);
    free(res->r);
    free(res->cand_x);
    free(res->cand_rss);
    memset(res, 0, sizeof *res);
}

typedef struct fit_work {
    gsl_multifit_nlinear_workspace *w;
    gsl_rng *rng;
    double *z0;
    run_out cur, best;
} fit_work;

/* Free what k holds (k itself is the caller's). */
static void work_clear(fit_work *k)
{
    gsl_multifit_nlinear_free(k->w);
    gsl_rng_free(k->rng);
    free(k->z0);
    gsl_vector_free(k->cur.z);
    gsl_matrix_free(k->cur.J);
    gsl_vector_free(k->best.z);
    gsl_matrix_free(k->best.J);
}

/* The solver's workspace, the draws' generator and two runs' buffers
 * (work_clear frees them, also after a failure). */
static int work_alloc(fit_work *k, const fit_ctx *c, unsigned long seed, smc_error *err)
{
    gsl_multifit_nlinear_parameters fp = gsl_multifit_nlinear_default_parameters();
    size_t n = c->n, nf = c->nfree;
    int rc = SMC_OK;
    memset(k, 0, sizeof *k);
    k->best.rss = INFINITY;
    SMC_TRY(smc_alloc_check(k->w = gsl_multifit_nlinear_alloc(gsl_multifit_nlinear_trust, &fp, n, nf), n * nf,
                            sizeof(double), err, "fit"));
    SMC_TRY(smc_alloc_check(k->rng = gsl_rng_alloc(gsl_rng_mt19937), 1, gsl_rng_mt19937->size, err, "fit"));
    gsl_rng_set(k->rng, seed);
    SMC_TRY(smc_alloc(&k->z0, nf, sizeof *k->z0, err, "fit"));
    SMC_TRY(smc_alloc_check(k->cur.z = gsl_vector_alloc(nf), nf, sizeof(double), err, "fit"));
    SMC_TRY(smc_alloc_check(k->best.z = gsl_vector_alloc(nf), nf, sizeof(double), err, "fit"));
    SMC_TRY(smc_alloc_check(k->cur.J = gsl_matrix_alloc(n, nf), n * nf, sizeof(double), err, "fit"));
    SMC_TRY(smc_alloc_check(k->best.J = gsl_matrix_alloc(n, nf), n * nf, sizeof(double), err, "fit"));
done:
    return rc;
}

/* Insert the current run among the kept solutions (best first); a run that
 * ends in a minimum already kept (same rss to 1e-9) is not kept twice. */
static void keep_candidate(const fit_ctx *c, const run_out *cur, size_t keep, smc_fit_result *res)
{
    size_t np = c->np, i;
    for (i = 0; i < res->ncand; i++)
        if (fabs(res->cand_rss[i] - cur->rss) <= 1e-9 * cur->rss)
            return;
    if (res->ncand == keep && !(cur->rss < res->cand_rss[keep - 1]))
        return;
    for (i = res->ncand < keep ? res->ncand++ : keep - 1; i > 0 && res->cand_rss[i - 1] > cur->rss; i--) {
        res->cand_rss[i] = res->cand_rss[i - 1];
        memcpy(res->cand_x + i * np, res->cand_x + (i - 1) * np, np * sizeof *res->cand_x);
    }
    res->cand_rss[i] = cur->rss;
    for (size_t j = 0; j < np; j++)
        res->cand_x[i * np + j] = c->par[j].value;
    for (size_t q = 0; q < c->nfree; q++)
        res->cand_x[i * np + c->idx[q]] = to_x(&c->par[c->idx[q]], gsl_vector_get(cur->z, q));
}

/* Keep the current run if it beats the best so far (the buffers swap). */
static void keep_if_better(fit_work *k)
{
    if (!(k->cur.rss < k->best.rss))
        return;
    run_out t = k->best;
    k->best = k->cur;
    k->cur = t;
}

/* The solutions smc_fit_result keeps (opts.keep, at least 1). */
static size_t kept_runs(const smc_fit_opts *o)
{
    return o->keep > 0 ? (size_t)o->keep : KEEP;
}

/* All runs; the best one ends in k->best.  Returns the number of runs made. */
static int multistart(fit_ctx *c, fit_work *k, const smc_fit_opts *o, smc_fit_result *res)
{
    size_t keep = kept_runs(o);
    int runs = 0, max_iter = o->max_iter > 0 ? o->max_iter : MAX_ITER, ns = o->starts > 0 ? o->starts : 1;
    double *q = ns > 1 ? malloc(c->nfree * (size_t)(ns - 1) * sizeof *q) : NULL;
    if (ns > 1 && !q)
        return 0;
    if (q)
        stratify(c, k->rng, ns, q);
    for (int s = 0; s < ns; s++) {
        if (s > 0 && draw_start(c, k->rng, q, s, ns, k->z0, res->r) != 0) {
            smc_log(o->log, SMC_LOG_DEBUG, "start %d: no acceptable draw, skipped", s);
            continue;
        }
        if (solve_once(c, k->w, k->z0, max_iter, &k->cur) != 0)
            continue;
        runs++;
        res->converged += k->cur.status == GSL_SUCCESS;
        smc_log(o->log, SMC_LOG_DEBUG, "start %d: rss %.6g after %d iterations (%s)", s, k->cur.rss,
                k->cur.iterations, gsl_strerror(k->cur.status));
        if (k->cur.rss < k->best.rss)
            res->best_start = s;
        keep_candidate(c, &k->cur, keep, res);
        keep_if_better(k);
    }
    free(q);
    return runs;
}

static int start_point(fit_ctx *c, double *z0, double *r, smc_error *err)
{
    for (size_t k = 0; k < c->nfree; k++)
        z0[k] = to_z(&c->par[c->idx[k]], c->par[c->idx[k]].value);
    z_to_full(c, z0);
    if (eval_user(c, r) != 0)
        return smc_error_set(err, SMC_EINVAL, "fit: the model refuses the start values (or gives non-finite residuals)");
    double rss = 0;
    for (size_t i = 0; i < c->n; i++)
        rss += r[i] * r[i];
    c->penalty = PENALTY_FACTOR * fmax(sqrt(rss / c->n), 1e-12);
    return SMC_OK;
}

static void finish(fit_ctx *c, const fit_work *k, smc_fit_result *res)
{
    for (size_t j = 0; j < c->np; j++)
        res->x[j] = c->par[j].value;
    for (size_t q = 0; q < c->nfree; q++)
        res->x[c->idx[q]] = to_x(&c->par[c->idx[q]], gsl_vector_get(k->best.z, q));
    memcpy(c->x, res->x, c->np * sizeof *c->x);
    if (eval_user(c, res->r) != 0)
        for (size_t i = 0; i < c->n; i++)
            res->r[i] = NAN;
    res->rss = 0;
    for (size_t i = 0; i < c->n; i++)
        res->rss += res->r[i] * res->r[i];
    res->rms = sqrt(res->rss / c->n);
    res->s = sqrt(res->rss / (double)(c->n - c->nfree));
    res->aic = c->n * log(fmax(res->rss, 1e-300) / c->n) + 2.0 * c->nfree;
    res->iterations = k->best.iterations;
}

/* The full parameter vector at the start values, and where the free ones are. */
static void index_params(fit_ctx *c)
{
    for (size_t j = 0, q = 0; j < c->np; j++) {
        c->x[j] = c->par[j].value;
        if (!c->par[j].fixed)
            c->idx[q++] = j;
    }
}

static int alloc_candidates(smc_fit_result *res, size_t keep, size_t np, smc_error *err)
{
    int rc = smc_alloc(&res->cand_x, keep * np, sizeof *res->cand_x, err, "fit");
    return rc ? rc : smc_alloc(&res->cand_rss, keep, sizeof *res->cand_rss, err, "fit");
}

/* The multi-start runs, then the best one's residuals, statistics,
 * covariance and flags. */
static int fit_best(fit_ctx *c, fit_work *k, const smc_fit_opts *opts, smc_fit_result *res, smc_error *err)
{
    res->starts = multistart(c, k, opts, res);
    if (res->starts == 0 || !isfinite(k->best.rss))
        return smc_error_set(err, SMC_ESOLVER, "fit: no solver run produced finite residuals");
    finish(c, k, res);
    central_jacobian(c, k->best.z, k->best.J);
    double cond_max = opts->cond_max > 0 ? opts->cond_max : COND_MAX;
    int rc = covariance(c, &k->best, cond_max, res, err);
    if (rc)
        return rc;
    summarise(c->par, cond_max, res);
    return SMC_OK;
}

static double fd_step_fwd(const smc_fit_opts *opts)
{
    return opts->fd_step > 0 ? opts->fd_step : FD_STEP_FWD;
}

int smc_fit_run(const smc_fit_param *par, size_t np, size_t n, smc_fit_fn fn, void *user,
                const smc_fit_opts *opts, smc_fit_result *res, smc_error *err)
{
    fit_ctx c = {
        .par = par,
        .np = np,
        .n = n,
        .fn = fn,
        .user = user,
        .adjust = opts->adjust_start,
        .h_fwd = fd_step_fwd(opts),
        .h_ctr = fmax(fd_step_fwd(opts), FD_STEP_CTR),
        .xtol = opts->xtol > 0 ? opts->xtol : XTOL,
        .jac = opts->jacobian,
    };
    fit_work k = {.w = NULL};
    int rc = SMC_OK;
    SMC_TRY(alloc_result(res, np, n, 0, err));
    SMC_TRY(check_params(par, np, n, &c.nfree, err));
    res->nfree = c.nfree;
    SMC_TRY(scratch_alloc(&c, err));
    SMC_TRY(work_alloc(&k, &c, opts->seed, err));
    index_params(&c);
    SMC_TRY(start_point(&c, k.z0, res->r, err));
    SMC_TRY(alloc_candidates(res, kept_runs(opts), np, err));
    SMC_TRY(fit_best(&c, &k, opts, res, err));
done:
    work_clear(&k);
    free(c.scratch);
    return rc;
}

smc_fit_opts smc_fit_opts_default(void)
{
    return (smc_fit_opts){.starts = 1,
                          .seed = 0,
                          .max_iter = MAX_ITER,
                          .cond_max = COND_MAX,
                          .log = NULL,
                          .adjust_start = NULL,
                          .keep = KEEP,
                          .fd_step = FD_STEP_FWD,
                          .xtol = XTOL,
                          .jacobian = NULL};
}

void smc_fit_flags_text(int flags, char *buf, size_t len)
{
    static const struct { int bit; const char *text; } names[] = {
        {SMC_FIT_FIXED, "fixed"},
        {SMC_FIT_AT_BOUND, "at bound"},
        {SMC_FIT_NO_EFFECT, "no effect on the data"},
        {SMC_FIT_UNDETERMINED, "not identifiable"},
        {SMC_FIT_SE_LARGE, "se > |value|"},
    };
    size_t used = 0;
    buf[0] = '\0';
    for (size_t i = 0; i < sizeof names / sizeof names[0] && used < len; i++)
        if (flags & names[i].bit) {
            int k = snprintf(buf + used, len - used, "%s%s", used ? ", " : "", names[i].text);
            used += k > 0 ? (size_t)k : 0;
        }
}
