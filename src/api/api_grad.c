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

#define MAX_SENS 64 /* keys one sensitivity run carries (more: differences) */

/* The metrics asked for: values or derivatives of one run come out as
 * out[m] (or out[m * stride]) for metric m. */
typedef struct {
    const char *const *name;
    size_t n;
} metric_list;

static int run_metrics(const smc_actuator *a, const metric_list *ml, double *out, smc_error *err)
{
    int rc = SMC_OK;
    for (size_t m = 0; !rc && m < ml->n; m++)
        rc = smc_actuator_metric(a, ml->name[m], &out[m], err);
    return rc;
}

/* ---- central differences ---------------------------------------------- */

typedef struct {
    smc_actuator *a; /* clone with the key perturbed */
    double *value;   /* [metrics] of its run */
    int rc;
    smc_error err;
} grad_job;

typedef struct {
    grad_job *jobs;
    const metric_list *ml;
} grad_jobs;

static void grad_one(size_t i, void *user)
{
    grad_jobs *g = user;
    grad_job *j = &g->jobs[i];
    j->rc = smc_actuator_run(j->a, &j->err);
    if (!j->rc)
        j->rc = run_metrics(j->a, g->ml, j->value, &j->err);
}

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

static int prepare(smc_actuator *a, const char *const *keys, size_t nk, double rel, grad_job *jobs, double *h,
                   smc_error *err)
{
    for (size_t k = 0; k < nk; k++) {
        double x, hm, hp;
        int rc = steps(a, keys[k], rel, &x, &hm, &hp, err);
        for (int s = 0; !rc && s < 2; s++) {
            grad_job *j = &jobs[2 * k + (size_t)s];
            double v = s ? x + hp : x - hm;
            if (!(rc = smc_actuator_clone(a, &j->a, err)))
                rc = smc_actuator_set(j->a, keys[k], v, err);
        }
        if (rc)
            return rc;
        h[2 * k] = hm;
        h[2 * k + 1] = hp;
    }
    return SMC_OK;
}

/* Central differences of the keys: grad[m * stride + idx[k]].  When base
 * holds no run yet, the unperturbed run goes on it alongside the others. */
static int fd_gradient(smc_actuator *a, const metric_list *ml, const char *const *keys, const size_t *idx, size_t nk,
                       double rel_step, int threads, double *grad, size_t stride, smc_actuator *base, smc_error *err)
{
    size_t nj = 2 * nk + (smc_actuator_samples(base) == 0);
    grad_job *jobs = calloc(2 * nk + 1, sizeof *jobs);
    double *h = calloc(2 * nk + 1, sizeof *h), *vals = calloc(2 * nk * ml->n + 1, sizeof *vals);
    int rc = jobs && h && vals ? SMC_OK : smc_error_set(err, SMC_ENOMEM, "gradient: out of memory");
    double *centre = calloc(ml->n + 1, sizeof *centre);
    if (!rc && !centre)
        rc = smc_error_set(err, SMC_ENOMEM, "gradient: out of memory");
    for (size_t i = 0; !rc && i < 2 * nk; i++)
        jobs[i].value = vals + i * ml->n;
    if (!rc)
        rc = prepare(a, keys, nk, rel_step > 0 ? rel_step : 1e-3, jobs, h, err);
    if (!rc) {
        jobs[2 * nk].a = base;
        jobs[2 * nk].value = centre;
        grad_jobs g = {jobs, ml};
        smc_pool_run(nj, threads > 1 ? threads : 1, grad_one, &g);
        if (nj > 2 * nk && jobs[2 * nk].rc)
            rc = smc_error_set(err, jobs[2 * nk].rc, "gradient: the run at the point: %s", jobs[2 * nk].err.msg);
    }
    for (size_t k = 0; !rc && k < nk; k++) {
        const grad_job *lo = &jobs[2 * k], *hi = &jobs[2 * k + 1];
        if (lo->rc || hi->rc) {
            const grad_job *bad = lo->rc ? lo : hi;
            rc = smc_error_set(err, bad->rc, "gradient along %s: %s", keys[k], bad->err.msg);
            break;
        }
        for (size_t m = 0; m < ml->n; m++)
            grad[m * stride + idx[k]] = (hi->value[m] - lo->value[m]) / (h[2 * k] + h[2 * k + 1]);
    }
    for (size_t i = 0; jobs && i < 2 * nk; i++)
        smc_actuator_free(jobs[i].a);
    free(jobs);
    free(h);
    free(vals);
    free(centre);
    return rc;
}

/* ---- sensitivities ------------------------------------------------------ */

/* One group of keys: a sensitivity run on its own clone. */
typedef struct {
    smc_actuator *a;
    const char *key[MAX_SENS];
    size_t idx[MAX_SENS], ns;
    double *d; /* [metrics][ns] */
    int rc;
    smc_error err;
} sens_group;

typedef struct {
    sens_group *g;
    const metric_list *ml;
} sens_jobs;

static void sens_one(size_t i, void *user)
{
    sens_jobs *j = user;
    sens_group *g = &j->g[i];
    g->rc = smc_actuator_run_sens(g->a, g->key, g->ns, &g->err);
    for (size_t m = 0; !g->rc && m < j->ml->n; m++)
        g->rc = smc_actuator_metric_sens(g->a, j->ml->name[m], g->d + m * g->ns, &g->err);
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
    sens_group *g = calloc(ng, sizeof *g);
    double *d = calloc(nl * ml->n + 1, sizeof *d);
    int rc = g && d ? SMC_OK : smc_error_set(err, SMC_ENOMEM, "gradient: out of memory");
    for (size_t k = 0, j = 0; !rc && k < nk; k++)
        if (sens[k]) {
            sens_group *q = &g[j++ % ng];
            q->key[q->ns] = keys[k];
            q->idx[q->ns++] = k;
        }
    for (size_t i = 0, used = 0; !rc && i < ng; used += ml->n * g[i].ns, i++) {
        g[i].d = d + used;
        rc = smc_actuator_clone(a, &g[i].a, err);
    }
    if (!rc) {
        sens_jobs jobs = {g, ml};
        smc_pool_run(ng, (int)ng, sens_one, &jobs);
    }
    for (size_t i = 0; !rc && i < ng; i++) {
        if (g[i].rc)
            rc = smc_error_set(err, g[i].rc, "gradient: %s", g[i].err.msg);
        for (size_t m = 0; !rc && m < ml->n; m++)
            for (size_t j = 0; j < g[i].ns; j++)
                grad[m * nk + g[i].idx[j]] = g[i].d[m * g[i].ns + j];
    }
    if (!rc)
        smc_actuator_adopt_result(base, g[0].a); /* the run at the point, for smc_actuator_metric */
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
    int *sens = calloc(nk + 1, sizeof *sens);
    const char **fd = calloc(nk + 1, sizeof *fd);
    size_t nfd = 0, nsens = 0, *fdi = calloc(nk + 1, sizeof *fdi);
    int rc = sens && fd && fdi ? check_metrics(&ml, err) : smc_error_set(err, SMC_ENOMEM, "gradient: out of memory");
    for (size_t k = 0; !rc && k < nk; k++) {
        double lo, hi;
        if ((rc = key_bounds(keys[k], &lo, &hi, err)))
            break;
        sens[k] = nsens < MAX_SENS * (size_t)(threads > 1 ? threads : 1) && by_sens(a, keys[k]);
        nsens += sens[k] != 0;
        if (!sens[k]) {
            fdi[nfd] = k;
            fd[nfd++] = keys[k];
        }
    }
    for (size_t k = 0; !rc && how && k < nk; k++)
        how[k] = sens[k] ? SMC_GRAD_SENSITIVITY : SMC_GRAD_DIFFERENCES;
    smc_actuator *base = NULL; /* the run at the point, handed to a on success */
    if (!rc)
        rc = smc_actuator_clone(a, &base, err);
    if (!rc)
        rc = sens_part(a, &ml, keys, sens, nk, threads, grad, base, err);
    if (!rc && (nfd || !smc_actuator_samples(base)))
        rc = fd_gradient(a, &ml, fd, fdi, nfd, rel_step, threads, grad, nk, base, err);
    if (!rc)
        smc_actuator_adopt_result(a, base);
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
