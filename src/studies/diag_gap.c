/* The "where" of the diagnosis: a run's drive, the model evaluated at the
 * data's times, cycle phases from the model's own state, features, and the
 * gap statistics (smc/diagnose.h). */
#include "studies/diag.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "smc/config.h"
#include "engine/effects.h"
#include "studies/diagnose_impl.h"
#include "studies/simulate_offsets.h"
#include "util/internal.h"

static const char *const phase_names[SMC_DIAG_NPHASE] = {
    "heating_below_As", "sma_reverse", "hot_hold", "cooling_above_Ms", "sma_forward", "smp_glass_transition",
    "cold_settle"};
static const char *const feature_names[SMC_DIAG_NFEAT] = {"max_deflection_mm", "settled_deflection_mm",
                                                          "rise_time_s", "fall_time_s", "onset_temperature_C"};

const char *smc_diag_phase_name(int phase)
{
    return phase >= 0 && phase < SMC_DIAG_NPHASE ? phase_names[phase] : "?";
}

const char *smc_diag_feature_name(int feat)
{
    return feat >= 0 && feat < SMC_DIAG_NFEAT ? feature_names[feat] : "?";
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

double smc_diag_noise(const double *y, size_t n)
{
    if (n < 5)
        return 0.0;
    size_t m = n - 2, keep = m - m / 20;
    double *d = malloc(m * sizeof *d), s = 0;
    if (!d)
        return NAN;
    for (size_t k = 1; k + 1 < n; k++) {
        double v = y[k + 1] - 2 * y[k] + y[k - 1];
        d[k - 1] = v * v;
    }
    qsort(d, m, sizeof *d, cmp_double);
    for (size_t k = 0; k < keep; k++)
        s += d[k];
    free(d);
    /* var(second difference) = 6 sigma^2; the mean of the lower 95 % of
     * squared normal deviates is 0.7590 of the full mean (drops kinks) */
    return sqrt(s / (double)keep / (6.0 * 0.7590));
}

double smc_diag_shrink_pct(double rms_before, double rms_after, double noise)
{
    double b = rms_before * rms_before - noise * noise, a = rms_after * rms_after - noise * noise;
    if (!(b > 0))
        return NAN;
    return 100.0 * (1.0 - sqrt(a > 0 ? a : 0) / sqrt(b));
}

/* Ramer-Douglas-Peucker thinning of (t, v): keep[] marks the knots whose
 * piecewise-linear interpolant stays within tol of every sample. */
static int thin_knots(const double *t, const double *v, size_t n, double tol, char *keep, smc_error *err)
{
    size_t *stack = NULL, top = 0;
    int rc = smc_alloc(&stack, 2 * n, sizeof *stack, err, "diagnosis");
    if (rc)
        return rc;
    memset(keep, 0, n);
    keep[0] = keep[n - 1] = 1;
    stack[top++] = 0;
    stack[top++] = n - 1;
    while (top) {
        size_t b = stack[--top], a = stack[--top], worst = a;
        double dmax = 0;
        for (size_t k = a + 1; k < b; k++) {
            double w = (t[k] - t[a]) / (t[b] - t[a]), dv = fabs(v[k] - (v[a] + w * (v[b] - v[a])));
            if (dv > dmax)
                dmax = dv, worst = k;
        }
        if (dmax > tol) {
            keep[worst] = 1;
            stack[top++] = a;
            stack[top++] = worst;
            stack[top++] = worst;
            stack[top++] = b;
        }
    }
    free(stack);
    return SMC_OK;
}

/* Knots of a measured column: thinned temperatures, or the changes of a
 * piecewise-constant current. */
static int drive_from_column(const smc_measured *r, const double *col, int current, double room_C,
                             smc_protocol **out, smc_error *err)
{
    size_t n = r->n, m = 0;
    double *t = NULL;
    char *keep = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&t, 2 * n, sizeof *t, err, "diagnosis"));
    SMC_TRY(smc_alloc(&keep, n, 1, err, "diagnosis"));
    if (!current)
        SMC_TRY(thin_knots(r->t_s, col, n, 0.02, keep, err));
    for (size_t k = 0; k < n; k++)
        if (current ? (k == 0 || k == n - 1 || fabs(col[k] - col[k - 1]) > 1e-9) : keep[k]) {
            t[m] = r->t_s[k];
            t[n + m++] = col[k];
        }
    SMC_TRY(smc_protocol_alloc_knots(t, t + n, m, out, err));
    if (current) {
        (*out)->is_current = 1;
        (*out)->step = 1;
        (*out)->room_C = room_C;
    }
done:
    free(t);
    free(keep);
    return rc;
}

int smc_diag_drive(const smc_params *p, const smc_measured *r, smc_protocol **out, smc_error *err)
{
    if (p->thermal.model == SMC_THERMAL_CONDUCTION && r->current_A)
        return drive_from_column(r, r->current_A, 1, p->protocol.room_temperature_C, out, err);
    if (p->thermal.model == SMC_THERMAL_ISOTHERMAL && r->temperature_C)
        return drive_from_column(r, r->temperature_C, 0, p->protocol.room_temperature_C, out, err);
    return smc_protocol_alloc(p, out, err);
}

/* The trajectory's segment [k, k + 1] holding time t (k: search hint, moved
 * on) and the weight of its end, in [0, 1]. */
static double segment_at(const smc_trajectory *tr, double t, size_t *k)
{
    while (*k + 2 < tr->n && tr->s[*k + 1].t_s <= t)
        (*k)++;
    const smc_sample *a = &tr->s[*k], *b = &tr->s[*k + 1 < tr->n ? *k + 1 : *k];
    if (b->t_s <= a->t_s)
        return 0;
    double w = (t - a->t_s) / (b->t_s - a->t_s);
    return w < 0 ? 0 : (w > 1 ? 1 : w);
}

/* Linear interpolation of a trajectory column at time t (k: search hint). */
static double interp(const smc_trajectory *tr, size_t off, double t, size_t *k)
{
    double w = segment_at(tr, t, k);
    const smc_sample *a = &tr->s[*k], *b = &tr->s[*k + 1 < tr->n ? *k + 1 : *k];
    double va = *(const double *)((const char *)a + off), vb = *(const double *)((const char *)b + off);
    return va + w * (vb - va);
}

/* The deflection's sensitivities at time t, interpolated as the deflection. */
static void interp_sens(const smc_trajectory *tr, double t, size_t *k, double *dy)
{
    double w = segment_at(tr, t, k);
    size_t a = *k, b = *k + 1 < tr->n ? *k + 1 : *k, ns = tr->nsens;
    for (size_t j = 0; j < ns; j++)
        dy[j] = (1 - w) * tr->ddefl_dp[a * ns + j] + w * tr->ddefl_dp[b * ns + j];
}

/* Phase of sample k from the model's wire temperature, martensite and
 * glassy fractions (central differences over the neighbours). */
static int classify(const smc_params *p, const double *T, const double *xi, const double *ze, size_t n, size_t k)
{
    size_t a = k > 0 ? k - 1 : k, b = k + 1 < n ? k + 1 : k;
    double dT = T[b] - T[a], dxi = xi[b] - xi[a], dze = ze[b] - ze[a];
    int heating = dT > 1e-3, cooling = dT < -1e-3;
    if (dxi < -1e-4)
        return SMC_PH_SMA_REVERSE;
    if (dxi > 1e-4)
        return SMC_PH_SMA_FORWARD;
    if (cooling && fabs(dze) > 1e-4)
        return SMC_PH_GLASS_TRANSITION;
    if (heating)
        return xi[k] > 0.5 ? SMC_PH_HEAT_BELOW_AS : SMC_PH_HOT_HOLD;
    if (cooling)
        return xi[k] < 0.5 ? SMC_PH_COOL_ABOVE_MS : SMC_PH_COLD_SETTLE;
    return xi[k] < 0.5 || T[k] > p->sma.As_C ? SMC_PH_HOT_HOLD : SMC_PH_COLD_SETTLE;
}

/* The run tr at the data's times: deflection, its sensitivities and (o->T
 * set) the wire temperature, xi and zeta. */
static void sample_at_data(const smc_trajectory *tr, const smc_measured *r, smc_diag_eval_out *o)
{
    for (size_t k = 0, h = 0; k < r->n; k++) {
        double t = r->t_s[k];
        size_t h0 = h;
        o->y[k] = interp(tr, offsetof(smc_sample, true_deflection_mm), t, &h);
        if (o->nsens) {
            h = h0;
            interp_sens(tr, t, &h, o->dy + k * o->nsens);
        }
        if (o->T) {
            h = h0;
            o->T[k] = interp(tr, offsetof(smc_sample, heat.T_wire_C), t, &h);
            h = h0;
            o->xi[k] = interp(tr, offsetof(smc_sample, xi_mean), t, &h);
            h = h0;
            o->zeta[k] = interp(tr, offsetof(smc_sample, zeta_mean), t, &h);
        }
    }
}

int smc_diag_eval(const smc_params *p, const smc_measured *r, smc_diag_eval_out *o, smc_error *err)
{
    smc_protocol *pr = NULL;
    smc_result *res = NULL;
    smc_sim_opts so = smc_sim_opts_default();
    so.samples = r->n < 200 ? 200 : r->n;
    so.progress = o->progress;
    so.progress_user = o->progress_user;
    so.metrics = 0; /* a measured run's drive has no cycles of the protocol's */
    int rc = SMC_OK;
    SMC_TRY(smc_diag_drive(p, r, &pr, err));
    so.protocol = pr;
    SMC_TRY(smc_simulate_offsets(p, &so, o->sens_off, o->nsens, &res, err));
    sample_at_data(res->trajectory, r, o);
    if (o->phase)
        for (size_t k = 0; k < r->n; k++)
            o->phase[k] = classify(p, o->T, o->xi, o->zeta, r->n, k);
done:
    smc_result_free(res);
    smc_protocol_free(pr);
    return rc;
}

/* Five-sample moving mean (features of noisy data). */
static double smooth_at(const double *y, size_t n, size_t k)
{
    size_t a = k >= 2 ? k - 2 : 0, b = k + 2 < n ? k + 2 : n - 1;
    double s = 0;
    for (size_t j = a; j <= b; j++)
        s += y[j];
    return s / (double)(b - a + 1);
}

void smc_diag_features(const double *t, const double *y, const double *T, size_t n, double f[SMC_DIAG_NFEAT])
{
    size_t kmax = 0, tail = n / 50 < 3 ? 3 : n / 50;
    double ymax = -INFINITY, settled = 0;
    for (size_t k = 0; k < n; k++) {
        double v = smooth_at(y, n, k);
        if (v > ymax)
            ymax = v, kmax = k;
    }
    for (size_t k = n > tail ? n - tail : 0; k < n; k++)
        settled += y[k] / (double)(n > tail ? tail : n);
    f[SMC_FT_MAX] = ymax;
    f[SMC_FT_SETTLED] = settled;
    f[SMC_FT_RISE] = f[SMC_FT_FALL] = f[SMC_FT_ONSET] = NAN;
    for (size_t k = 0; k < n; k++)
        if (smooth_at(y, n, k) >= 0.1 * ymax && isnan(f[SMC_FT_ONSET]))
            f[SMC_FT_ONSET] = T[k];
    for (size_t k = 0; k < n; k++)
        if (smooth_at(y, n, k) >= 0.5 * ymax) {
            f[SMC_FT_RISE] = t[k];
            break;
        }
    for (size_t k = kmax; k < n; k++)
        if (smooth_at(y, n, k) <= settled + 0.5 * (ymax - settled)) {
            f[SMC_FT_FALL] = t[k];
            break;
        }
}

void smc_diag_gap_add(smc_diag_gap *g, const double *t, const double *data, const double *model, const double *T,
                      const int *phase, size_t n)
{
    double fm[SMC_DIAG_NFEAT], fd[SMC_DIAG_NFEAT], Tmin = INFINITY, Tmax = -INFINITY;
    for (size_t k = 0; k < n; k++) {
        double e = model[k] - data[k];
        if (k > 0)
            g->lag1 += e * (model[k - 1] - data[k - 1]); /* sums until smc_diag_gap_finish */
        g->n++;
        g->bias_mm += e; /* sums until smc_diag_gap_finish */
        g->rms_mm += e * e;
        g->ph_n[phase[k]]++;
        g->ph_bias_mm[phase[k]] += e;
        g->ph_rms_mm[phase[k]] += e * e;
        Tmin = fmin(Tmin, T[k]);
        Tmax = fmax(Tmax, T[k]);
    }
    smc_diag_features(t, model, T, n, fm);
    smc_diag_features(t, data, T, n, fd);
    double scale[SMC_DIAG_NFEAT] = {fabs(fd[SMC_FT_MAX]), fabs(fd[SMC_FT_MAX]), t[n - 1] - t[0], t[n - 1] - t[0],
                                    Tmax - Tmin};
    g->nruns++;
    for (int f = 0; f < SMC_DIAG_NFEAT; f++) {
        double e = fm[f] - fd[f];
        g->ft_model[f] += fm[f];
        g->ft_data[f] += fd[f];
        g->ft_err[f] += isfinite(e) ? e * e : 0;
        g->ft_rel[f] += isfinite(e) && scale[f] > 0 ? (e / scale[f]) * (e / scale[f]) : 0;
    }
}

void smc_diag_gap_finish(smc_diag_gap *g)
{
    double sse = g->rms_mm, best = -1, bestf = -1;
    g->bias_mm = g->n ? g->bias_mm / (double)g->n : NAN;
    g->rms_mm = g->n ? sqrt(sse / (double)g->n) : NAN;
    g->lag1 = sse > 0 ? g->lag1 / sse : NAN;
    g->dominant_phase = g->dominant_feature = -1;
    for (int ph = 0; ph < SMC_DIAG_NPHASE; ph++) {
        double s = g->ph_rms_mm[ph];
        g->ph_share[ph] = sse > 0 ? s / sse : 0;
        g->ph_bias_mm[ph] = g->ph_n[ph] ? g->ph_bias_mm[ph] / (double)g->ph_n[ph] : NAN;
        g->ph_rms_mm[ph] = g->ph_n[ph] ? sqrt(s / (double)g->ph_n[ph]) : NAN;
        if (g->ph_n[ph] && g->ph_share[ph] > best)
            best = g->ph_share[ph], g->dominant_phase = ph;
    }
    double nr = g->nruns ? (double)g->nruns : 1;
    for (int f = 0; f < SMC_DIAG_NFEAT; f++) {
        g->ft_model[f] /= nr;
        g->ft_data[f] /= nr;
        g->ft_err[f] = sqrt(g->ft_err[f] / nr);
        g->ft_rel[f] = sqrt(g->ft_rel[f] / nr);
        if (g->ft_rel[f] > bestf)
            bestf = g->ft_rel[f], g->dominant_feature = f;
    }
}
