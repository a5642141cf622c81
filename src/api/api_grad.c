/* Metric gradients of the embedding API (smc_actuator_gradients): IDAS
 * sensitivity runs for the keys they can carry, central differences of whole
 * runs for the rest; every run on its own clone, in parallel. */
#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

#include "api/api_metric.h"
#include "util/pool.h"
#include "engine/sens_twin.h"
#include "smc/api.h"
#include "engine/model.h"
#include "smc/params.h"
#include "util/internal.h"

#define MAX_SENS 64 /* keys one sensitivity run carries (more: differences) */

/* The metrics asked for: values or derivatives of one run come out as
 * out[m] (or out[m * stride]) for metric m. */
typedef struct {
    const char *const *name;
    size_t n;
} metric_list;

static int run_metrics(const smc_actuator *a, const metric_list *ml, double *out, smc_error *err)
{
    for (size_t m = 0; m < ml->n; m++) {
        int rc = smc_actuator_metric(a, ml->name[m], &out[m], err);
        if (rc)
            return rc;
    }
    return SMC_OK;
}

static int sens_metrics(const smc_actuator *a, const metric_list *ml, size_t ns, double *out, smc_error *err)
{
    for (size_t m = 0; m < ml->n; m++) {
        int rc = smc_actuator_metric_sens(a, ml->name[m], out + m * ns, err);
        if (rc)
            return rc;
    }
    return SMC_OK;
}

/* ---- runs on clones, in parallel ------------------------------------------ */

/* One run on its own clone: a plain one (ns 0: out[m] the metrics' values)
 * or a sensitivity run of ns keys (out[m * ns + j] their derivatives). */
typedef struct {
    smc_actuator *a;
    const char *key[MAX_SENS];
    size_t idx[MAX_SENS], ns; /* idx: the keys' columns of the gradient */
    double *out;
    int rc;
    smc_error err;
} clone_run;

typedef struct {
    clone_run *run;
    const metric_list *ml;
} run_set;

static void run_one(size_t i, void *user)
{
    const run_set *set = user;
    clone_run *r = &set->run[i];
    r->rc = smc_actuator_run_sens(r->a, r->ns ? r->key : NULL, r->ns, &r->err);
    if (r->rc)
        return;
    r->rc = r->ns ? sens_metrics(r->a, set->ml, r->ns, r->out, &r->err) : run_metrics(r->a, set->ml, r->out, &r->err);
}

/* The n runs on the library's pool with at most `threads` at a time. */
static void run_clones(clone_run *run, size_t n, int threads, const metric_list *ml)
{
    run_set set = {run, ml};
    smc_pool_run(n, threads > 1 ? threads : 1, run_one, &set);
}

/* ---- central differences ---------------------------------------------- */

/* The registry entry of a double key and its bounds. */
static int key_bounds(const char *key, double *lo, double *hi, smc_error *err)
{
    const smc_param_info *pi = smc_param_find(key, NULL);
    if (!pi)
        return smc_error_set(err, SMC_EKEY, "gradient: unknown parameter '%s'", key);
    if (pi->type != SMC_PT_DOUBLE)
        return smc_error_set(err, SMC_EINVAL, "gradient: %s is not a continuous parameter", key);
    *lo = pi->min;
    *hi = pi->max;
    return SMC_OK;
}

/* Steps of key k: x - hm and x + hp inside the bounds (one of them may be 0). */
static int steps(const smc_actuator *a, const char *key, double rel, double *x, double *hm, double *hp, smc_error *err)
{
    double lo, hi;
    int rc = key_bounds(key, &lo, &hi, err);
    if (rc || (rc = smc_actuator_get(a, key, x, err)))
        return rc;
    double range = isfinite(hi - lo) ? hi - lo : 0, h = rel * fmax(fabs(*x), range * 1e-4);
    if (!(h > 0))
        h = rel;
    *hp = fmin(h, hi - *x);
    *hm = fmin(h, *x - lo);
    if (!(*hp > 0) && !(*hm > 0))
        return smc_error_set(err, SMC_EINVAL, "gradient: %s has no room between its bounds", key);
    return SMC_OK;
}

/* The clones of a at x - hm and x + hp of each key (runs 2k, 2k + 1; h the steps). */
static int prepare(smc_actuator *a, const char *const *keys, size_t nk, double rel, clone_run *runs, double *h,
                   smc_error *err)
{
    for (size_t k = 0; k < nk; k++) {
        double x, hm, hp;
        int rc = steps(a, keys[k], rel, &x, &hm, &hp, err);
        for (int s = 0; !rc && s < 2; s++) {
            clone_run *r = &runs[2 * k + (size_t)s];
            rc = smc_actuator_clone(a, &r->a, err);
            if (!rc)
                rc = smc_actuator_set(r->a, keys[k], s ? x + hp : x - hm, err);
        }
        if (rc)
            return rc;
        h[2 * k] = hm;
        h[2 * k + 1] = hp;
    }
    return SMC_OK;
}

/* The differences of the runs into grad[m * stride + idx[k]], or the first failure. */
static int differences(const clone_run *runs, const double *h, const metric_list *ml, const char *const *keys,
                       const size_t *idx, size_t nk, double *grad, size_t stride, smc_error *err)
{
    for (size_t k = 0; k < nk; k++) {
        const clone_run *lo = &runs[2 * k], *hi = &runs[2 * k + 1];
        if (lo->rc || hi->rc) {
            const clone_run *bad = lo->rc ? lo : hi;
            return smc_error_set(err, bad->rc, "gradient along %s: %s", keys[k], bad->err.msg);
        }
        for (size_t m = 0; m < ml->n; m++)
            grad[m * stride + idx[k]] = (hi->out[m] - lo->out[m]) / (h[2 * k] + h[2 * k + 1]);
    }
    return SMC_OK;
}

/* Central differences of the keys: grad[m * stride + idx[k]].  When base
 * holds no run yet, the unperturbed run goes on it alongside the others. */
static int fd_gradient(smc_actuator *a, const metric_list *ml, const char *const *keys, const size_t *idx, size_t nk,
                       double rel_step, int threads, double *grad, size_t stride, smc_actuator *base, smc_error *err)
{
    size_t nj = 2 * nk + (smc_actuator_samples(base) == 0);
    clone_run *runs = NULL;
    double *h = NULL, *vals = NULL, *centre = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&runs, 2 * nk + 1, sizeof *runs, err, "gradient"));
    SMC_TRY(smc_alloc(&h, 2 * nk + 1, sizeof *h, err, "gradient"));
    SMC_TRY(smc_alloc(&vals, 2 * nk * ml->n + 1, sizeof *vals, err, "gradient"));
    SMC_TRY(smc_alloc(&centre, ml->n + 1, sizeof *centre, err, "gradient"));
    for (size_t i = 0; i < 2 * nk; i++)
        runs[i].out = vals + i * ml->n;
    SMC_TRY(prepare(a, keys, nk, rel_step > 0 ? rel_step : 1e-3, runs, h, err));
    runs[2 * nk].a = base;
    runs[2 * nk].out = centre;
    run_clones(runs, nj, threads, ml);
    SMC_CHECK(nj == 2 * nk || !runs[2 * nk].rc, err, runs[2 * nk].rc, "gradient: the run at the point: %s",
              runs[2 * nk].err.msg);
    SMC_TRY(differences(runs, h, ml, keys, idx, nk, grad, stride, err));
done:
    for (size_t i = 0; runs && i < 2 * nk; i++)
        smc_actuator_free(runs[i].a);
    free(runs);
    free(h);
    free(vals);
    free(centre);
    return rc;
}

/* ---- sensitivities ------------------------------------------------------ */

/* The keys with sens[k] set dealt round-robin to the ng groups. */
static void deal_keys(clone_run *g, size_t ng, const char *const *keys, const int *sens, size_t nk)
{
    for (size_t k = 0, j = 0; k < nk; k++)
        if (sens[k]) {
            clone_run *q = &g[j++ % ng];
            q->key[q->ns] = keys[k];
            q->idx[q->ns++] = k;
        }
}

/* The groups' derivatives into grad[m * nk + idx], or the first failure. */
static int gather_sens(const clone_run *g, size_t ng, const metric_list *ml, size_t nk, double *grad,
                       smc_error *err)
{
    for (size_t i = 0; i < ng; i++) {
        if (g[i].rc)
            return smc_error_set(err, g[i].rc, "gradient: %s", g[i].err.msg);
        for (size_t m = 0; m < ml->n; m++)
            for (size_t j = 0; j < g[i].ns; j++)
                grad[m * nk + g[i].idx[j]] = g[i].out[m * g[i].ns + j];
    }
    return SMC_OK;
}

/* The keys' derivatives by sensitivities (sens[k] set), split into one group
 * per thread (each key adds about 0.3-0.6 of a run, so groups in parallel
 * cut the wall time), each a sensitivity run on a clone; the first group's
 * run goes to base. */
static int sens_part(smc_actuator *a, const metric_list *ml, const char *const *keys, const int *sens, size_t nk,
                     int threads, double *grad, smc_actuator *base, smc_error *err)
{
    size_t nl = 0, nt = (size_t)(threads > 1 ? threads : 1);
    for (size_t k = 0; k < nk; k++)
        nl += sens[k] != 0;
    size_t ng = nl < nt ? nl : nt;
    if (!ng)
        return SMC_OK;
    clone_run *g = NULL;
    double *d = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&g, ng, sizeof *g, err, "gradient"));
    SMC_TRY(smc_alloc(&d, nl * ml->n + 1, sizeof *d, err, "gradient"));
    deal_keys(g, ng, keys, sens, nk);
    for (size_t i = 0, used = 0; i < ng; used += ml->n * g[i].ns, i++) {
        g[i].out = d + used;
        SMC_TRY(smc_actuator_clone(a, &g[i].a, err));
    }
    run_clones(g, ng, (int)ng, ml);
    SMC_TRY(gather_sens(g, ng, ml, nk, grad, err));
    smc_actuator_adopt_result(base, g[0].a); /* the run at the point, for smc_actuator_metric */
done:
    for (size_t i = 0; g && i < ng; i++)
        smc_actuator_free(g[i].a);
    free(g);
    free(d);
    return rc;
}

/* ---- entry points -------------------------------------------------------- */

/* The metrics must all have derivatives (checked before any run). */
static int check_metrics(const metric_list *ml, smc_error *err)
{
    for (size_t m = 0; m < ml->n; m++)
        if (smc_metric_sens_index(ml->name[m]) < 0)
            return smc_error_set(err, SMC_EINVAL, "metric %s has no derivative (" SMC_METRIC_SENS_NAMES ")",
                                 ml->name[m] ? ml->name[m] : "(NULL)");
    return SMC_OK;
}

/* Can a sensitivity run carry the key?  Not if its kind is NONE, nor if its
 * twins cannot be built here (a step that changes the model's structure or
 * the drive's breakpoints, or no room between the bounds): differences then. */
static int by_sens(const smc_actuator *a, const char *key)
{
    size_t off = smc_param_find(key, NULL)->offset;
    int kind = smc_model_param_sens_kind(off);
    return kind == SMC_SENS_LIVE || (kind == SMC_SENS_TWIN && smc_twins_probe(smc_actuator_params(a), off) == SMC_OK);
}

int smc_actuator_gradients_how(smc_actuator *a, const char *const *metrics, size_t nm, const char *const *keys,
                               size_t nk, double rel_step, int threads, double *grad, int *how, smc_error *err)
{
    metric_list ml = {metrics, nm};
    int *sens = NULL;
    const char **fd = NULL;
    size_t nfd = 0, nsens = 0, *fdi = NULL;
    smc_actuator *base = NULL; /* the run at the point, handed to a on success */
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&sens, nk + 1, sizeof *sens, err, "gradient"));
    SMC_TRY(smc_alloc(&fd, nk + 1, sizeof *fd, err, "gradient"));
    SMC_TRY(smc_alloc(&fdi, nk + 1, sizeof *fdi, err, "gradient"));
    SMC_TRY(check_metrics(&ml, err));
    for (size_t k = 0; k < nk; k++) {
        double lo, hi;
        SMC_TRY(key_bounds(keys[k], &lo, &hi, err));
        sens[k] = nsens < MAX_SENS * (size_t)(threads > 1 ? threads : 1) && by_sens(a, keys[k]);
        nsens += sens[k] != 0;
        if (!sens[k]) {
            fdi[nfd] = k;
            fd[nfd++] = keys[k];
        }
    }
    for (size_t k = 0; how && k < nk; k++)
        how[k] = sens[k] ? SMC_GRAD_SENSITIVITY : SMC_GRAD_DIFFERENCES;
    SMC_TRY(smc_actuator_clone(a, &base, err));
    SMC_TRY(sens_part(a, &ml, keys, sens, nk, threads, grad, base, err));
    if (nfd || !smc_actuator_samples(base))
        SMC_TRY(fd_gradient(a, &ml, fd, fdi, nfd, rel_step, threads, grad, nk, base, err));
    smc_actuator_adopt_result(a, base);
done:
    smc_actuator_free(base);
    free(sens);
    free(fd);
    free(fdi);
    return rc;
}

int smc_actuator_gradients(smc_actuator *a, const char *const *metrics, size_t nm, const char *const *keys,
                           size_t nk, double rel_step, int threads, double *grad, smc_error *err)
{
    return smc_actuator_gradients_how(a, metrics, nm, keys, nk, rel_step, threads, grad, NULL, err);
}

int smc_actuator_gradient(smc_actuator *a, const char *metric, const char *const *keys, size_t nk,
                          double rel_step, int threads, double *grad, smc_error *err)
{
    return smc_actuator_gradients(a, &metric, 1, keys, nk, rel_step, threads, grad, err);
}
