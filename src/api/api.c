/* Embedding API (smc/api.h): an actuator object over the registry and the
 * simulation driver (smc/simulate.h). */
#include "smc/api.h"

#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "api/api_metric.h"
#include "util/config_suggest.h"
#include "util/internal.h"
#include "smc/config.h"
#include "smc/simulate.h"

struct smc_actuator {
    smc_params p;
    smc_logger log;
    smc_result *res; /* last run, NULL before */
    double wall_s;
    size_t kmax, klast_max; /* samples of the max deflection, overall and in the last cycle */
    smc_params run_p;       /* the parameters of the run of tr */
    int stale;              /* p differs from run_p: tr's results are refused */
};

static int new_actuator(const smc_params *p, smc_actuator **out, smc_error *err)
{
    smc_actuator *a = NULL;
    int rc = smc_alloc(&a, 1, sizeof *a, err, "actuator");
    if (rc)
        return rc;
    a->p = *p;
    *out = a;
    return SMC_OK;
}

int smc_actuator_alloc(smc_actuator **out, smc_error *err)
{
    smc_params p;
    smc_params_default(&p);
    return new_actuator(&p, out, err);
}

int smc_actuator_alloc_file(const char *path, smc_actuator **out, smc_error *err)
{
    smc_params p;
    int rc = smc_config_load(path, &p, err);
    return rc ? rc : new_actuator(&p, out, err);
}

int smc_actuator_alloc_string(const char *ini, smc_actuator **out, smc_error *err)
{
    smc_params p;
    int rc = smc_config_load_string(ini, &p, err);
    return rc ? rc : new_actuator(&p, out, err);
}

int smc_actuator_clone(const smc_actuator *a, smc_actuator **out, smc_error *err)
{
    int rc = new_actuator(&a->p, out, err);
    if (rc)
        return rc;
    (*out)->log = a->log;
    return SMC_OK;
}

/* Do p and q hold the same value for every registry key (by config text,
 * which for doubles is exact: %.17g)? */
static int same_params(const smc_params *p, const smc_params *q)
{
    char tp[SMC_PATH_LEN + 1], tq[SMC_PATH_LEN + 1];
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    for (size_t i = 0; i < n; i++) {
        smc_param_get_text(p, &t[i], tp, sizeof tp);
        smc_param_get_text(q, &t[i], tq, sizeof tq);
        if (strcmp(tp, tq))
            return 0;
    }
    return 1;
}

static void drop_result(smc_actuator *a)
{
    smc_result_free(a->res);
    a->res = NULL;
    a->stale = 0;
}

void smc_actuator_adopt_result(smc_actuator *a, smc_actuator *from)
{
    smc_result *res = from->res;
    if (!res)
        return;
    drop_result(a);
    smc_trajectory *tr = res->trajectory;
    free(tr->ddefl_dp); /* the sensitivities of from's keys, not of a's request */
    tr->ddefl_dp = NULL;
    tr->nsens = 0;
    a->res = res;
    a->wall_s = from->wall_s;
    a->kmax = from->kmax;
    a->klast_max = from->klast_max;
    a->run_p = from->run_p;
    a->stale = !same_params(&a->p, &a->run_p);
    from->res = NULL;
}

void smc_actuator_free(smc_actuator *a)
{
    if (!a)
        return;
    drop_result(a);
    free(a);
}

void smc_actuator_set_logger(smc_actuator *a, const smc_logger *lg)
{
    smc_logger none = {NULL, NULL, 0};
    a->log = lg ? *lg : none;
}

/* ---- parameters ---- */

static const smc_param_info *find(const char *key, smc_error *err)
{
    const smc_param_info *pi = key ? smc_param_find(key, NULL) : NULL;
    char hint[160] = "";
    if (pi)
        return pi;
    if (key)
        smc_config_suggest_name(key, hint, sizeof hint);
    smc_error_set(err, SMC_EKEY, "unknown parameter '%s' (section.key, see smc_param_name)%s", key ? key : "(null)",
                  hint);
    return NULL;
}

/* Set key pi from its config text; the last run's results are stale while
 * the parameters differ from that run's (setting a value back revives them). */
static int set_text(smc_actuator *a, const smc_param_info *pi, const char *text, smc_error *err)
{
    int rc = smc_param_set_text(&a->p, pi, text, err);
    if (rc)
        return rc;
    if (a->res)
        a->stale = !same_params(&a->p, &a->run_p);
    return SMC_OK;
}

/* SMC_OK when the last run's results stand for the current parameters. */
static int check_result(const smc_actuator *a, const char *what, const char *name, smc_error *err)
{
    if (!a->res)
        return smc_error_set(err, SMC_EINVAL, "%s %s: no run yet (smc_actuator_run)", what, name);
    if (a->stale)
        return smc_error_set(err, SMC_ESTALE, "%s %s: the parameters changed since the last run "
                             "(smc_actuator_set after smc_actuator_run): run again", what, name);
    return SMC_OK;
}

/* The config text of a number for key pi: enumerations by name, booleans on/off. */
static int number_text(const smc_param_info *pi, const char *key, double v, char *buf, size_t len, smc_error *err)
{
    if (pi->type == SMC_PT_STRING)
        return smc_error_set(err, SMC_EINVAL, "%s is a text parameter: use smc_actuator_set_text", key);
    if (!isfinite(v) || (pi->type != SMC_PT_DOUBLE && v != floor(v)))
        return smc_error_set(err, SMC_ERANGE, "%s = %g: needs a finite%s value", key, v,
                             pi->type == SMC_PT_DOUBLE ? "" : " integral");
    if (pi->type == SMC_PT_ENUM) {
        const char *c = pi->choices;
        for (long i = 0; c && i < (long)v; i++)
            c = strchr(c, '|') ? strchr(c, '|') + 1 : NULL;
        if (v < 0 || !c)
            return smc_error_set(err, SMC_ERANGE, "%s = %g: index outside one of %s", key, v, pi->choices);
        snprintf(buf, len, "%.*s", (int)strcspn(c, "|"), c);
    } else if (pi->type == SMC_PT_BOOL) {
        if (v != 0 && v != 1)
            return smc_error_set(err, SMC_ERANGE, "%s = %g: a boolean is 0 or 1", key, v);
        snprintf(buf, len, "%s", v ? "on" : "off");
    } else {
        snprintf(buf, len, "%.17g", v);
    }
    return SMC_OK;
}

int smc_actuator_set(smc_actuator *a, const char *key, double value, smc_error *err)
{
    const smc_param_info *pi = find(key, err);
    char buf[64];
    if (!pi)
        return SMC_EKEY;
    int rc = number_text(pi, key, value, buf, sizeof buf, err);
    return rc ? rc : set_text(a, pi, buf, err);
}

int smc_actuator_set_text(smc_actuator *a, const char *key, const char *text, smc_error *err)
{
    const smc_param_info *pi = find(key, err);
    return pi ? set_text(a, pi, text, err) : SMC_EKEY;
}

int smc_actuator_get(const smc_actuator *a, const char *key, double *value, smc_error *err)
{
    const smc_param_info *pi = find(key, err);
    if (!pi)
        return SMC_EKEY;
    if (pi->type == SMC_PT_STRING)
        return smc_error_set(err, SMC_EINVAL, "%s is a text parameter: use smc_actuator_get_text", key);
    *value = smc_param_get_number(&a->p, pi);
    return SMC_OK;
}

int smc_actuator_get_text(const smc_actuator *a, const char *key, char *buf, size_t len, smc_error *err)
{
    const smc_param_info *pi = find(key, err);
    if (!pi)
        return SMC_EKEY;
    size_t n = smc_param_get_text(&a->p, pi, buf, len);
    if (n >= len)
        return smc_error_set(err, SMC_ERANGE, "%s: the text needs %zu bytes, the buffer has %zu (cut to fit)", key,
                             n + 1, len);
    return SMC_OK;
}

const smc_params *smc_actuator_params(const smc_actuator *a)
{
    return &a->p;
}

static const smc_param_info *info_at(size_t i)
{
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    return i < n ? &t[i] : NULL;
}

size_t smc_param_count(void)
{
    size_t n;
    smc_param_table(&n);
    return n;
}

const char *smc_param_name(size_t i, char *buf, size_t len)
{
    const smc_param_info *pi = info_at(i);
    snprintf(buf, len, "%s%s%s", pi ? pi->section : "", pi ? "." : "", pi ? pi->key : "");
    return buf;
}

const char *smc_param_unit(size_t i) { return info_at(i) ? info_at(i)->unit : ""; }
int smc_param_kind(size_t i) { return info_at(i) ? info_at(i)->type : -1; }
const char *smc_param_choices(size_t i) { return info_at(i) && info_at(i)->choices ? info_at(i)->choices : ""; }
const char *smc_param_doc(size_t i) { return info_at(i) ? info_at(i)->doc : ""; }

int smc_param_bounds(size_t i, double *lo, double *hi)
{
    const smc_param_info *pi = info_at(i);
    if (!pi || pi->type == SMC_PT_STRING)
        return SMC_EINVAL;
    if (pi->type == SMC_PT_ENUM) {
        size_t k = 0;
        for (const char *c = pi->choices; c && *c; c++)
            k += *c == '|';
        *lo = 0;
        *hi = (double)k;
    } else if (pi->type == SMC_PT_BOOL) {
        *lo = 0;
        *hi = 1;
    } else {
        *lo = pi->min;
        *hi = pi->max;
    }
    return SMC_OK;
}

/* ---- runs ---- */

/* Samples of the overall and the last cycle's max (as smc_metrics_compute
 * assigns samples to cycles). */
static void argmax_samples(smc_actuator *a)
{
    const smc_trajectory *tr = a->res->trajectory;
    const smc_protocol *pr = a->res->protocol;
    int nc = pr->cycles, c = 0;
    double tol = 1e-9 * (1 + smc_protocol_t_end(pr)), best = -INFINITY, last = -INFINITY;
    for (size_t k = 0; k < tr->n; k++) {
        while (c + 1 < nc && tr->s[k].t_s > pr->cycle_start[c + 1] + tol)
            c++;
        double d = tr->s[k].deflection_mm;
        if (d > best)
            best = d, a->kmax = k;
        if (c == nc - 1 && d > last)
            last = d, a->klast_max = k;
    }
}

int smc_actuator_run_sens(smc_actuator *a, const char *const *keys, size_t ns, smc_error *err)
{
    double t0 = smc_now_s();
    smc_result *res = NULL;
    smc_sim_opts o = smc_sim_opts_default();
    o.log = a->log.fn ? &a->log : NULL;
    o.sens_keys = keys;
    o.nsens = ns;
    int rc = smc_config_finish(&a->p, err);
    if (rc || (rc = smc_simulate(&a->p, &o, &res, err)))
        return rc;
    drop_result(a);
    a->res = res;
    a->run_p = a->p;
    argmax_samples(a);
    a->wall_s = smc_now_s() - t0;
    return SMC_OK;
}

int smc_actuator_run(smc_actuator *a, smc_error *err)
{
    return smc_actuator_run_sens(a, NULL, 0, err);
}

int smc_metric_sens_index(const char *name)
{
    static const char *const names[] = {"max_deflection_mm", "settled_deflection_mm", "stroke_mm", "limit_stroke_mm"};
    for (int i = 0; name && i < 4; i++)
        if (!strcmp(name, names[i]))
            return i;
    return -1;
}

int smc_actuator_metric_sens(const smc_actuator *a, const char *name, double *d, smc_error *err)
{
    int which = smc_metric_sens_index(name);
    if (which < 0)
        return smc_error_set(err, SMC_EINVAL, "metric %s has no derivative (" SMC_METRIC_SENS_NAMES ")",
                             name ? name : "(NULL)");
    int rc = check_result(a, "metric", name, err);
    if (rc)
        return rc;
    const smc_trajectory *tr = a->res->trajectory;
    if (!tr->nsens)
        return smc_error_set(err, SMC_EINVAL, "metric %s: no run with sensitivities", name);
    size_t ns = tr->nsens, last = tr->n - 1;
    for (size_t i = 0; i < ns; i++) {
        double dmax = tr->ddefl_dp[a->kmax * ns + i], dset = tr->ddefl_dp[last * ns + i];
        double dlast = tr->ddefl_dp[a->klast_max * ns + i];
        double v[4] = {dmax, dset, dmax - dset, dlast - dset};
        d[i] = v[which];
    }
    return SMC_OK;
}

size_t smc_actuator_samples(const smc_actuator *a)
{
    return a->res ? a->res->trajectory->n : 0;
}

static const struct { const char *name; size_t off; } columns[] = {
    {"time_s", offsetof(smc_sample, t_s)},
    {"temperature_C", offsetof(smc_sample, T_C)},
    {"deflection_mm", offsetof(smc_sample, deflection_mm)},
    {"true_deflection_mm", offsetof(smc_sample, true_deflection_mm)},
    {"curvature_mid_per_mm", offsetof(smc_sample, kappa_mid_per_mm)},
    {"sma_xi_mean", offsetof(smc_sample, xi_mean)},
    {"smp_zeta_g_mean", offsetof(smc_sample, zeta_mean)},
    {"current_A", offsetof(smc_sample, current_A)},
    {"wire_temperature_C", offsetof(smc_sample, heat.T_wire_C)},
};

int smc_actuator_series(const smc_actuator *a, const char *column, double *out, size_t n, smc_error *err)
{
    if (!column)
        return smc_error_set(err, SMC_EKEY, "series: NULL column name");
    int rc = check_result(a, "series", column, err);
    if (rc)
        return rc;
    const smc_trajectory *tr = a->res->trajectory;
    if (n != tr->n)
        return smc_error_set(err, SMC_EINVAL, "series %s: the run has %zu samples, not %zu", column, tr->n, n);
    for (size_t c = 0; c < sizeof columns / sizeof columns[0]; c++)
        if (!strcmp(columns[c].name, column)) {
            for (size_t k = 0; k < n; k++)
                out[k] = *(const double *)((const char *)&tr->s[k] + columns[c].off);
            return SMC_OK;
        }
    return smc_error_set(err, SMC_EKEY, "unknown series '%s' (time_s, deflection_mm, temperature_C, ...)", column);
}

int smc_actuator_metric(const smc_actuator *a, const char *name, double *value, smc_error *err)
{
    if (!name)
        return smc_error_set(err, SMC_EKEY, "metric: NULL name");
    int rc = check_result(a, "metric", name, err);
    if (rc)
        return rc;
    const smc_metrics *m = &a->res->metrics;
    if (!strcmp(name, "max_deflection_mm"))
        *value = m->max_deflection_mm;
    else if (!strcmp(name, "settled_deflection_mm"))
        *value = m->settled_deflection_mm;
    else if (!strcmp(name, "stroke_mm"))
        *value = m->max_deflection_mm - m->settled_deflection_mm;
    else if (!strcmp(name, "limit_stroke_mm"))
        *value = m->limit_stroke_mm;
    else if (!strcmp(name, "periodic_from_cycle"))
        *value = m->periodic_from_cycle;
    else if (!strcmp(name, "wall_time_s"))
        *value = a->wall_s;
    else
        return smc_error_set(err, SMC_EKEY, "unknown metric '%s' (max_deflection_mm, settled_deflection_mm, stroke_mm, "
                             "limit_stroke_mm, periodic_from_cycle, wall_time_s)", name);
    return SMC_OK;
}
