/* Metric gradients of the embedding API (smc_actuator_gradient): central
 * differences, every perturbed run on its own clone, in parallel. */
#include <math.h>
#include <stdlib.h>
#include <stdio.h>
#include <string.h>

#include "pool.h"
#include "smc/api.h"
#include "smc/model.h"
#include "smc/params.h"

typedef struct {
    smc_actuator *a;    /* clone with the key perturbed */
    double value;       /* metric of its run */
    int rc;
    smc_error err;
} grad_job;

typedef struct {
    grad_job *jobs;
    const char *metric;
} grad_jobs;

static void grad_one(size_t i, void *user)
{
    grad_jobs *g = user;
    grad_job *j = &g->jobs[i];
    j->rc = smc_actuator_run(j->a, &j->err);
    if (!j->rc)
        j->rc = smc_actuator_metric(j->a, g->metric, &j->value, &j->err);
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

static void run_jobs(grad_job *jobs, size_t n, const char *metric, int threads)
{
    grad_jobs g = {jobs, metric};
    smc_pool_run(n, threads, grad_one, &g);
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

/* Central differences of the keys (none of them live). */
static int fd_gradient(smc_actuator *a, const char *metric, const char *const *keys, size_t nk, double rel_step,
                       int threads, double *grad, smc_error *err)
{
    grad_job *jobs = calloc(2 * nk + 1, sizeof *jobs);
    double *h = calloc(2 * nk + 1, sizeof *h);
    int rc = jobs && h ? SMC_OK : smc_error_set(err, SMC_ENOMEM, "gradient: out of memory");
    if (!rc)
        rc = prepare(a, keys, nk, rel_step > 0 ? rel_step : 1e-4, jobs, h, err);
    if (!rc)
        run_jobs(jobs, 2 * nk, metric, threads > 1 ? threads : 1);
    for (size_t k = 0; !rc && k < nk; k++) {
        const grad_job *m = &jobs[2 * k], *p = &jobs[2 * k + 1];
        if (m->rc || p->rc) {
            const grad_job *bad = m->rc ? m : p;
            rc = smc_error_set(err, bad->rc, "gradient of %s along %s: %s", metric, keys[k], bad->err.msg);
        } else {
            grad[k] = (p->value - m->value) / (h[2 * k] + h[2 * k + 1]);
        }
    }
    for (size_t i = 0; jobs && i < 2 * nk; i++)
        smc_actuator_free(jobs[i].a);
    free(jobs);
    free(h);
    return rc;
}

/* The registry offset of a key (checked by key_bounds first). */
static size_t key_offset(const char *key)
{
    const smc_param_info *pi = smc_param_find(key, NULL);
    return pi ? pi->offset : (size_t)-1;
}

/* One group of live keys: a sensitivity run on its own clone. */
typedef struct {
    smc_actuator *a;
    size_t off[64], idx[64], ns;
    double d[64];
    int rc;
    smc_error err;
} sens_group;

typedef struct {
    sens_group *g;
    const char *metric;
} sens_jobs;

static void sens_one(size_t i, void *user)
{
    sens_jobs *j = user;
    sens_group *g = &j->g[i];
    g->rc = smc_actuator_run_sens(g->a, g->off, g->ns, &g->err);
    if (!g->rc)
        g->rc = smc_actuator_metric_sens(g->a, j->metric, g->d, &g->err);
}

/* The live keys' derivatives: split into one group per thread (a
 * sensitivity costs about 0.4 run, so groups in parallel cut the wall
 * time), each a sensitivity run on a clone. */
static int sens_part(smc_actuator *a, const char *metric, const char *const *keys, const int *live, size_t nk,
                     int threads, double *grad, smc_error *err)
{
    size_t nl = 0;
    for (size_t k = 0; k < nk; k++)
        nl += live[k] != 0;
    size_t ng = nl < (size_t)(threads > 1 ? threads : 1) ? nl : (size_t)(threads > 1 ? threads : 1);
    if (!ng)
        return SMC_OK;
    sens_group *g = calloc(ng, sizeof *g);
    int rc = g ? SMC_OK : smc_error_set(err, SMC_ENOMEM, "gradient: out of memory");
    for (size_t k = 0, j = 0; !rc && k < nk; k++)
        if (live[k]) {
            sens_group *q = &g[j++ % ng];
            q->off[q->ns] = key_offset(keys[k]);
            q->idx[q->ns++] = k;
        }
    for (size_t i = 0; !rc && i < ng; i++)
        rc = smc_actuator_clone(a, &g[i].a, err);
    if (!rc) {
        sens_jobs jobs = {g, metric};
        smc_pool_run(ng, (int)ng, sens_one, &jobs);
    }
    for (size_t i = 0; !rc && i < ng; i++) {
        if (g[i].rc)
            rc = smc_error_set(err, g[i].rc, "gradient of %s: %s", metric, g[i].err.msg);
        for (size_t j = 0; !rc && j < g[i].ns; j++)
            grad[g[i].idx[j]] = g[i].d[j];
    }
    for (size_t i = 0; g && i < ng; i++)
        smc_actuator_free(g[i].a);
    free(g);
    return rc;
}

int smc_actuator_gradient(smc_actuator *a, const char *metric, const char *const *keys, size_t nk,
                          double rel_step, int threads, double *grad, smc_error *err)
{
    int *live = calloc(nk + 1, sizeof *live);
    const char **fd = calloc(nk + 1, sizeof *fd);
    size_t nfd = 0, *fdi = calloc(nk + 1, sizeof *fdi);
    double *g = calloc(nk + 1, sizeof *g);
    int rc = live && fd && fdi && g ? SMC_OK : smc_error_set(err, SMC_ENOMEM, "gradient: out of memory");
    for (size_t k = 0; !rc && k < nk; k++) {
        double lo, hi;
        if ((rc = key_bounds(keys[k], &lo, &hi, err)))
            break;
        live[k] = nk <= 64 && smc_model_param_sens_kind(key_offset(keys[k])) != SMC_SENS_NONE;
        if (!live[k]) {
            fdi[nfd] = k;
            fd[nfd++] = keys[k];
        }
    }
    if (!rc)
        rc = sens_part(a, metric, keys, live, nk, threads, grad, err);
    if (!rc && nfd)
        rc = fd_gradient(a, metric, fd, nfd, rel_step > 0 ? rel_step : 1e-3, threads, g, err);
    for (size_t j = 0; !rc && j < nfd; j++)
        grad[fdi[j]] = g[j];
    free(live);
    free(fd);
    free(fdi);
    free(g);
    return rc;
}
