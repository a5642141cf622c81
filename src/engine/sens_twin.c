/* Twin models: F_p for parameters the model builds in at allocation. */
#include "engine/sens_twin.h"
#include "util/params_impl.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

/* Parameter i has two twins, 2i at p - h and 2i + 1 at p + h (one of them
 * NULL at a bound or where the step fails validation: the base model
 * stands in, a one-sided difference).
 * Central differences matter: the flat start holds the wire's memory strain
 * in eps_t, so a geometry step moves F_p and F_y s by large, opposite
 * amounts, and a one-sided O(h) error is a spurious moment that the
 * softening strip turns into deflection (the paper's wire diameter before
 * the transformation, where the truth is 0: 4.7e-4 mm/mm one-sided at a
 * relative step of 1e-6, 1.5e-7 central at 1e-5); and the wire offset's
 * residual bends sharply at a centred wire (one-sided: 3.7e-3 relative
 * error in d max / d offset at 1e-6; central: 2e-6). */
#define TWIN_REL_STEP 1e-5

struct smc_twins {
    size_t ns, n, nr;
    smc_model **m;     /* [2 ns] twins or NULL */
    smc_protocol **pr; /* [2 ns] a twin's own drive, or NULL (it shares the base one) */
    double *dp;        /* [2 ns] each twin's step (0: none) */
    double *y0;        /* [2 ns * n] twin initial states (the base's where none) */
    double *F, *g;     /* [2 n], [2 nr] scratch */
    double *yps;       /* [n] a twin's rates */
};

void smc_twins_free(smc_twins *tw)
{
    if (!tw)
        return;
    for (size_t j = 0; j < 2 * tw->ns; j++) { /* either array may be missing after a failed alloc */
        if (tw->m)
            smc_model_free(tw->m[j]);
        if (tw->pr)
            smc_protocol_free(tw->pr[j]);
    }
    free(tw->m);
    free(tw->pr);
    free(tw->dp);
    free(tw->y0);
    free(tw->F);
    free(tw->yps);
    free(tw);
}

static int is_drive(size_t off)
{
    return off >= offsetof(smc_params, protocol) && off < offsetof(smc_params, protocol) + sizeof(((smc_params *)0)->protocol);
}

/* Same knot times: the twin's drive may change values, never breakpoints. */
static int same_breaks(const smc_protocol *a, const smc_protocol *b)
{
    if (a->n != b->n || a->is_current != b->is_current)
        return 0;
    for (size_t k = 0; k < a->n; k++)
        if (fabs(a->t[k] - b->t[k]) > 1e-12 * (1 + fabs(a->t[k])))
            return 0;
    return 1;
}

/* Twin j at p + dp: SMC_OK, SMC_EINVAL with no twin (the step fails
 * validation: a bound), or another error. */
static int twin_at_step(smc_twins *tw, const smc_model *m, const smc_protocol *pr, size_t j, size_t off, double dp,
                        smc_error *err)
{
    smc_params q = *smc_model_params(m);
    *(double *)((char *)&q + off) += dp;
    smc_error e = {0, ""};
    int rc = smc_model_alloc(&q, &tw->m[j], &e);
    if (rc)
        return rc == SMC_EINVAL ? rc : smc_error_set(err, rc, "sensitivity twin: %s", e.msg);
    tw->dp[j] = dp;
    if (is_drive(off) && (rc = smc_protocol_alloc(&q, &tw->pr[j], &e))) {
        smc_model_free(tw->m[j]); /* a drive the step makes invalid: a bound too */
        tw->m[j] = NULL;
        tw->dp[j] = 0;
        return rc == SMC_EINVAL ? rc : smc_error_set(err, rc, "sensitivity twin: %s", e.msg);
    }
    const smc_protocol *tpr = tw->pr[j] ? tw->pr[j] : pr;
    if (!same_breaks(tpr, pr) || smc_model_size(tw->m[j]) != tw->n || smc_model_nroots(tw->m[j]) != tw->nr ||
        smc_model_copy_modes(tw->m[j], m))
        return smc_error_set(err, SMC_ESOLVER, "sensitivity twin: a step of this parameter changes the model's "
                             "structure or the drive's breakpoints (use differences)");
    smc_model_set_temperature(tw->m[j], tpr, 0.0);
    smc_model_initial_state(tw->m[j], tw->y0 + j * tw->n);
    return SMC_OK;
}

/* The twins of parameter i at p -/+ h: h = 1e-5 |p| (at p = 0, 1e-5 of the
 * smaller of 1 and 1e-2 of the key's range: the centred wire's offset at
 * 1e-6 mm met round-off, 57 failed sensitivity corrections against 8 at
 * 1e-5), a side that leaves the key's registry bounds or fails validation
 * dropped (one-sided). */
static int twin_pair(smc_twins *tw, const smc_model *m, const smc_protocol *pr, const double *y0, size_t i,
                     size_t off, smc_error *err)
{
    const smc_param_info *pi = smc_param_by_offset(off);
    double p0 = smc_param_get_number(smc_model_params(m), pi);
    double h = p0 != 0 ? TWIN_REL_STEP * fabs(p0) : TWIN_REL_STEP * fmin(1.0, 1e-2 * (pi->max - pi->min));
    for (size_t s = 0; s < 2; s++) {
        size_t j = 2 * i + s;
        double dp = s ? h : -h;
        int rc = p0 + dp < pi->min || p0 + dp > pi->max ? SMC_EINVAL : twin_at_step(tw, m, pr, j, off, dp, err);
        if (rc && rc != SMC_EINVAL)
            return rc;
        if (rc) /* no twin on this side: the base stands in */
            memcpy(tw->y0 + j * tw->n, y0, tw->n * sizeof *y0);
    }
    if (!tw->m[2 * i] && !tw->m[2 * i + 1])
        return smc_error_set(err, SMC_EINVAL, "sensitivity twin: no room for a step of %s.%s between its bounds",
                             pi->section, pi->key);
    return SMC_OK;
}

int smc_twins_alloc(const smc_model *m, const smc_protocol *pr, const double *y0, const size_t *offsets,
                    size_t ns, smc_twins **out, smc_error *err)
{
    const char *what = "sensitivity twins";
    smc_twins *tw = NULL;
    int rc = SMC_OK;
    *out = NULL;
    SMC_TRY(smc_alloc(&tw, 1, sizeof *tw, err, what));
    tw->ns = ns;
    tw->n = smc_model_size(m);
    tw->nr = smc_model_nroots(m);
    SMC_TRY(smc_alloc(&tw->m, 2 * ns + 1, sizeof *tw->m, err, what));
    SMC_TRY(smc_alloc(&tw->pr, 2 * ns + 1, sizeof *tw->pr, err, what));
    SMC_TRY(smc_alloc(&tw->dp, 2 * ns + 1, sizeof *tw->dp, err, what));
    SMC_TRY(smc_alloc(&tw->y0, 2 * ns * tw->n + 1, sizeof *tw->y0, err, what));
    SMC_TRY(smc_alloc(&tw->F, 2 * (tw->n + tw->nr) + 1, sizeof *tw->F, err, what));
    SMC_TRY(smc_alloc(&tw->yps, tw->n + 1, sizeof *tw->yps, err, what));
    tw->g = tw->F + 2 * tw->n;
    for (size_t i = 0; i < ns; i++)
        if (smc_model_param_sens_kind(offsets[i]) == SMC_SENS_TWIN)
            SMC_TRY(twin_pair(tw, m, pr, y0, i, offsets[i], err));
    *out = tw;
    tw = NULL;
done:
    smc_twins_free(tw);
    return rc;
}

int smc_twins_has(const smc_twins *tw, size_t i)
{
    return tw && i < tw->ns && (tw->m[2 * i] || tw->m[2 * i + 1]);
}

/* A model function of the twins of parameter i into lo and hi (n values
 * each), each twin at the rates yp + dp sp (sp NULL: yp) and on m's active
 * set, f0 for a missing twin; returns the step between them. */
typedef void (*twin_fn)(smc_model *m, double t, const double *y, const double *yp, double *out);

static double twin_diff(smc_twins *tw, const smc_model *m, size_t i, twin_fn f, double t, const double *y,
                        const double *yp, const double *spv, const double *f0, double *lo, double *hi, size_t n)
{
    for (size_t s = 0; s < 2; s++) {
        size_t j = 2 * i + s;
        double *out = s ? hi : lo;
        if (!tw->m[j]) {
            memcpy(out, f0, n * sizeof *f0);
            continue;
        }
        for (size_t k = 0; spv && k < tw->n; k++)
            tw->yps[k] = yp[k] + tw->dp[j] * spv[k];
        smc_model_copy_modes(tw->m[j], m);
        f(tw->m[j], t, y, spv ? tw->yps : yp, out);
    }
    return tw->dp[2 * i + 1] - tw->dp[2 * i];
}

static void residual_fn(smc_model *m, double t, const double *y, const double *yp, double *out)
{
    smc_model_residual(m, t, y, yp, out); /* non-finite values reach the caller's sum */
}

int smc_twins_add_residual(smc_twins *tw, const smc_model *m, size_t i, double t, const double *y,
                           const double *yp, const double *spv, const double *F, double *out)
{
    double *lo = tw->F, *hi = tw->F + tw->n;
    double h = twin_diff(tw, m, i, residual_fn, t, y, yp, spv, F, lo, hi, tw->n);
    int bad = 0;
    for (size_t k = 0; k < tw->n; k++) {
        out[k] += (hi[k] - lo[k]) / h;
        bad |= !isfinite(out[k]);
    }
    return bad;
}

double smc_twins_root_dp(smc_twins *tw, const smc_model *m, size_t i, double t, const double *y,
                         const double *yp, const double *g0, size_t r)
{
    double *lo = tw->g, *hi = tw->g + tw->nr;
    double h = twin_diff(tw, m, i, smc_model_roots, t, y, yp, NULL, g0, lo, hi, tw->nr);
    return (hi[r] - lo[r]) / h;
}

void smc_twins_initial(smc_twins *tw, size_t i, const double *id, double *s)
{
    const double *lo = tw->y0 + 2 * i * tw->n, *hi = lo + tw->n;
    double h = tw->dp[2 * i + 1] - tw->dp[2 * i];
    for (size_t k = 0; k < tw->n; k++)
        s[k] = id[k] > 0 ? (hi[k] - lo[k]) / h : 0.0;
}

int smc_twins_probe(const smc_params *p, size_t offset)
{
    smc_protocol *pr = NULL;
    smc_model *m = NULL;
    smc_twins *tw = NULL;
    smc_error e = {0, ""};
    double *y0 = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_protocol_alloc(p, &pr, &e));
    SMC_TRY(smc_model_alloc(p, &m, &e));
    SMC_TRY(smc_alloc(&y0, smc_model_size(m) + 1, sizeof *y0, &e, "sensitivity twins"));
    smc_model_set_temperature(m, pr, 0.0);
    smc_model_initial_state(m, y0);
    SMC_TRY(smc_twins_alloc(m, pr, y0, &offset, 1, &tw, &e));
done:
    smc_twins_free(tw);
    free(y0);
    smc_model_free(m);
    smc_protocol_free(pr);
    return rc;
}
