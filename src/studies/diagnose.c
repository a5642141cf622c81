/* The "which" and "how far" of the diagnosis: candidates switched on and
 * fitted, ranked by BIC, pairs when no single one explains the gap, the
 * verdict and the held-out check (smc/diagnose.h). */
#include "studies/diag.h"
#include "util/pool.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "smc/config.h"
#include "engine/effects.h"
#include "smc/fit.h"
#include "studies/diagnose_impl.h"

#define OUTLIER_SIGMA 6.0    /* a sample this far from its neighbours' mean (in noise sd) is a spike */
#define DRIFT_STROKE 0.05    /* a cycle-to-cycle change of the data's peak above this fraction of the stroke */

/* Fit ranges: what an effect's parameters plausibly are in a printed strip
 * (sources in engine/effects.h).  wire_offset and strip_thickness are
 * fabrication tolerances of the nominal geometry, not switches. */
static const smc_diag_candidate_info table[] = {
    {"self_weight", "", {{0}}, 0, 0, 0, 1},    /* pin-roller under its weight, 16 elements */
    {"ground_contact", "", {{0}}, 0, 0, 0, 1}, /* free on a rigid ground under its weight, 16 elements */
    {"thermal_expansion", "", {{"effects.alpha_smp_g_per_K", 0, 5e-4, 0, 0}, {"effects.alpha_smp_r_per_K", 0, 1e-3, 0, 0}}, 2, 0, 0, 0},
    {"viscoelastic", "", {{"effects.visco_modulus_MPa", 1, 3000, 1, 0}, {"effects.visco_tau_s", 0.1, 1000, 1, 0}}, 2, 0, 0, 0},
    {"print_prestrain", "", {{"effects.prestrain", -0.01, 0.01, 0, 0}, {"effects.prestrain_gradient_per_mm", -0.01, 0.01, 0, 0}}, 2, 0, 0, 0},
    /* lag and offset; the scale is the config's: a scale error has no signature
     * of its own (every effect that changes the stroke mimics it) */
    {"measurement", "", {{"effects.measurement_lag_s", 0, 10, 0, 0}, {"effects.measurement_offset_mm", -3, 3, 0, 0}}, 2, 0, 0, 0},
    /* as a series interface compliance: the shear-lag slip has no signature on
     * a centred wire (no axial wire force in bending; on the development
     * set's bond case it left the refit's RMS unchanged at every stiffness) */
    {"imperfect_bond", "effects.bond_model=series", {{"effects.bond_strain_ratio", 0.1, 1, 0, 0}}, 1, 0, 0, 0},
    /* the convection, the conduction and the heat input (pseudo_keys[]) */
    {"heat_transfer", "", {{"thermal.h_top_W_per_m2K", 2, 60, 1, 0}, {"thermal.k_smp_W_per_mK", 0.05, 1, 1, 0},
                           {"thermal.resistivity_scale", 0.5, 2, 0, 0}}, 3, 1, 0, 0},
    {"wire_offset", "", {{"sma.wire_offset_z_mm", -0.7, 0.7, 0, 0}}, 1, 0, 0, 0},
    {"strip_thickness", "", {{"geometry.thickness_mm", -0.3, 0.3, 0, 1}}, 1, 0, 0, 0},
    {"stress_free_temps", "", {{0}}, 0, 0, 0, 0},
    {"stress_dependent_H", "", {{"sma.H_sat", 0.02, 0.12, 0, 0}, {"sma.sigma_crit_MPa", 0, 400, 0, 0}}, 2, 0, 0, 0},
    {"nominal_refit", "", {{0}}, 0, 0, 0, 0}, /* the nuisance constants alone */
};

/* The uncertain nominal constants, fitted with every candidate under a
 * Gaussian prior about the nominal value: a kinetics or material mismatch is
 * then shared by all candidates instead of being absorbed by whichever has
 * the most freedom.  An SMA band's shift moves both of its ends together,
 * its width change them apart, half each (the band stays ordered: the
 * nominal widths are 17.5 and 20.8 degC); the kinetics law itself is never
 * a fitted choice. */
typedef struct {
    const char *key;       /* registry key or pseudo-key (pseudo_keys[]) */
    double half_range, sd; /* bounds nominal +- half_range; prior sd (degC) */
} nuisance_info;

static const nuisance_info nuisances[] = {
    {"smp.Tg_C", 30, 15},
    {"sma.reverse_shift_C", 15, 6},
    {"sma.forward_shift_C", 15, 6},
    {"sma.reverse_width_C", 10, 5},
    {"sma.forward_width_C", 10, 5},
};
#define NNUIS (sizeof nuisances / sizeof nuisances[0])

/* Fitted parameters that move two registry keys together, from p's values:
 * by ca v and cb v (an SMA band's shift and width, which then compose), or
 * multiplying both by v (the heat a current puts into the wire, I^2 rho /
 * A, uncertain by more than its nominal resistivities say: 76-100 uOhm cm
 * between the phases; a round 0.31 mm wire has 21 % less area than the
 * square the mechanics use, so 27 % more heat per length; contact
 * resistance). */
typedef struct {
    const char *key, *key_a, *key_b;
    double ca, cb;
    int multiply;
} pseudo_key;

static const pseudo_key pseudo_keys[] = {
    {"sma.reverse_shift_C", "sma.As_C", "sma.Af_C", 1, 1, 0},
    {"sma.forward_shift_C", "sma.Ms_C", "sma.Mf_C", 1, 1, 0},
    {"sma.reverse_width_C", "sma.As_C", "sma.Af_C", -0.5, 0.5, 0},
    {"sma.forward_width_C", "sma.Mf_C", "sma.Ms_C", -0.5, 0.5, 0},
    {"thermal.resistivity_scale", "thermal.resistivity_M_uohm_cm", "thermal.resistivity_A_uohm_cm", 1, 1, 1},
};

static const pseudo_key *find_pseudo(const char *key)
{
    for (size_t i = 0; i < sizeof pseudo_keys / sizeof pseudo_keys[0]; i++)
        if (!strcmp(pseudo_keys[i].key, key))
            return &pseudo_keys[i];
    return NULL;
}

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

/* A fitted parameter's value in p (a pseudo-key's: 0 added, or 1 times). */
static double diag_param_value(const smc_params *p, const char *key)
{
    const pseudo_key *pk = find_pseudo(key);
    return pk ? (pk->multiply ? 1.0 : 0.0) : get_number(p, key);
}

int smc_diag_set_param(smc_params *p, const char *key, double v, smc_error *err)
{
    const pseudo_key *pk = find_pseudo(key);
    if (!pk)
        return set_number(p, key, v, err);
    const char *k[2] = {pk->key_a, pk->key_b};
    const double c[2] = {pk->ca, pk->cb};
    for (size_t i = 0; i < 2; i++) {
        double old = get_number(p, k[i]);
        int rc = set_number(p, k[i], pk->multiply ? old * c[i] * v : old + c[i] * v, err);
        if (rc)
            return rc;
    }
    return SMC_OK;
}

size_t smc_diag_param_fields(const char *key, size_t off[2], double coef[2])
{
    const pseudo_key *pk = find_pseudo(key);
    if (pk && pk->multiply) /* not linear in the fields' offsets: no fixed coefficients */
        return 0;
    const char *k[2] = {pk ? pk->key_a : key, pk ? pk->key_b : NULL};
    const double c[2] = {pk ? pk->ca : 1.0, pk ? pk->cb : 0.0};
    size_t n = 0;
    for (size_t i = 0; i < 2 && k[i]; i++) {
        const smc_param_info *pi = smc_param_find(k[i], NULL);
        if (!pi)
            return 0;
        off[n] = pi->offset;
        coef[n++] = c[i];
    }
    return n;
}

/* ---- candidate set ---- */

/* Switch settings of an effect: its switch and its requirements ("" for a
 * candidate that only moves nominal constants). */
static void effect_sets(const char *name, char *buf, size_t len)
{
    size_t n;
    const smc_effect_info *t = smc_effect_table(&n);
    buf[0] = '\0';
    for (size_t i = 0; i < n; i++)
        if (!strcmp(t[i].name, name))
            snprintf(buf, len, "%s=%s %s", t[i].switch_key, t[i].on_value, t[i].requires);
}

static void append(char *buf, size_t len, const char *text)
{
    size_t l = strlen(buf);
    snprintf(buf + l, len - l, "%s%s", l ? " " : "", text);
}

/* The discretisation a candidate's physics needs, whatever the nominal
 * config's: a distributed load at least 16 beam elements (a pin-roller
 * strip without load bends uniformly and is exact on 2; with its weight it
 * is not), heat transfer the width resolved (20 x 8 cells, 0.5 x 0.25 mm, as
 * configs/paper-experiment.ini; coarser width grids fail to converge on the
 * SMA forward band here) and the wire-matrix conductance at most 3e4
 * W/m^2/K (1e5 and above stall IDA; 3e3 -> 3e4 moves the first heating's
 * peak by 0.06 mm). */
static void discretise(const diag_ctx *d, smc_diag_candidate *cd)
{
    char note[160] = "";
    int load = !!strstr(cd->name, "self_weight") || !!strstr(cd->name, "ground_contact");
    if (load && d->nominal->beam.elements < 16)
        append(note, sizeof note, "beam.elements=16");
    if (strstr(cd->name, "heat_transfer")) {
        if (d->nominal->section.smp_width_cells < 20)
            append(note, sizeof note, "section.smp_width_cells=20 section.smp_thickness_cells=8");
        if (d->nominal->thermal.contact_W_per_m2K > 3e4)
            append(note, sizeof note, "thermal.contact_W_per_m2K=3e4");
    }
    snprintf(cd->discretisation, sizeof cd->discretisation, "%s", note);
    if (note[0])
        append(cd->sets, sizeof cd->sets, note);
}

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

/* The wire must stay inside the strip: |z| + d/2 <= t/2 (less 0.02 mm). */
static double wire_offset_limit(const smc_params *p)
{
    return 0.5 * p->geometry.thickness_mm - 0.5 * p->sma.wire_diameter_mm - 0.02;
}

static void add_param(smc_diag_candidate *cd, const char *key, double lo, double hi, double start)
{
    size_t j = cd->np++;
    snprintf(cd->key[j], sizeof cd->key[j], "%s", key);
    cd->lo[j] = lo;
    cd->hi[j] = hi;
    cd->x[j] = fmin(fmax(start, lo), hi);
    cd->se[j] = NAN;
}

/* The nuisance constants, starting at start (NULL: the nominal values). */
static void add_nuisances(const diag_ctx *d, smc_diag_candidate *cd, const double *start)
{
    for (size_t i = 0; i < NNUIS; i++) {
        const nuisance_info *nu = &nuisances[i];
        double v = diag_param_value(d->nominal, nu->key);
        add_param(cd, nu->key, v - nu->half_range, v + nu->half_range, start ? start[i] : v);
        cd->nuisance[cd->np - 1] = 1;
        cd->prior_mean[cd->np - 1] = v;
        cd->prior_sd[cd->np - 1] = nu->sd;
    }
}

/* A single candidate from its table entry, its effect parameters at the
 * nominal values and the nuisances at start. */
static int init_single(const diag_ctx *d, const smc_diag_candidate_info *ci, const double *start, smc_diag_candidate *cd)
{
    memset(cd, 0, sizeof *cd);
    snprintf(cd->name, sizeof cd->name, "%s", ci->name);
    cd->evaluate_only = ci->evaluate_only;
    cd->costly = ci->evaluate_only || ci->needs_current;
    effect_sets(ci->name, cd->sets, sizeof cd->sets);
    if (ci->extra_sets[0])
        append(cd->sets, sizeof cd->sets, ci->extra_sets);
    for (size_t j = 0; j < ci->np; j++) {
        const smc_diag_param_info *pi = &ci->par[j];
        double v = diag_param_value(d->nominal, pi->key), lo = pi->relative ? v + pi->lo : pi->lo,
               hi = pi->relative ? v + pi->hi : pi->hi;
        if (!strcmp(pi->key, "sma.wire_offset_z_mm"))
            lo = fmax(lo, -wire_offset_limit(d->nominal)), hi = fmin(hi, wire_offset_limit(d->nominal));
        add_param(cd, pi->key, lo, hi, v);
    }
    add_nuisances(d, cd, start);
    discretise(d, cd);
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

/* The pair a + b: both switches and effect parameters, starting where each
 * fitted, and one set of nuisances (a's fitted values). */
static int init_pair(const diag_ctx *d, const smc_diag_candidate *a, const smc_diag_candidate *b, smc_diag_candidate *cd)
{
    memset(cd, 0, sizeof *cd);
    snprintf(cd->name, sizeof cd->name, "%.47s+%.47s", a->name, b->name);
    cd->evaluate_only = a->evaluate_only || b->evaluate_only;
    cd->costly = a->costly || b->costly;
    effect_sets(a->name, cd->sets, sizeof cd->sets);
    char sb[512];
    effect_sets(b->name, sb, sizeof sb);
    append(cd->sets, sizeof cd->sets, sb);
    double start[NNUIS];
    const smc_diag_candidate *src[2] = {a, b};
    for (int s = 0; s < 2; s++)
        for (size_t j = 0; j < src[s]->np; j++) {
            if (src[s]->nuisance[j]) {
                if (s == 0)
                    start[j - (src[s]->np - NNUIS)] = src[s]->x[j];
                continue;
            }
            if (cd->np + NNUIS >= SMC_DIAG_MAX_PAR)
                return 0;
            add_param(cd, src[s]->key[j], src[s]->lo[j], src[s]->hi[j], src[s]->x[j]);
        }
    add_nuisances(d, cd, start);
    discretise(d, cd);
    return 1;
}

/* ---- parallel evaluation ---- */

typedef struct {
    const diag_ctx *d;
    smc_diag_candidate *c;
    const size_t *idx; /* NULL: c[0..n) */
    int polish;
} cand_jobs;

static void cand_job(size_t i, void *user)
{
    cand_jobs *j = user;
    smc_diag_candidate *c = &j->c[j->idx ? j->idx[i] : i];
    if (c->status == SMC_OK)
        smc_diag_run_candidate(j->d, c, j->polish);
}

static void run_all(const diag_ctx *d, smc_diag_candidate *c, const size_t *idx, size_t n, int polish)
{
    cand_jobs j = {d, c, idx, polish};
    smc_pool_run(n, d->o->threads, cand_job, &j);
}

/* The finalists: the FINALISTS best-ranked fitted effects get their
 * nuisances re-fitted with their own parameters. */
#define FINALISTS 3
static void polish_finalists(const diag_ctx *d, smc_diagnosis *r)
{
    size_t idx[FINALISTS], n = 0;
    for (size_t i = 0; i < r->ncand && n < FINALISTS; i++) {
        const smc_diag_candidate *c = &r->cand[i];
        if (c->status == SMC_OK && !c->no_signature && !c->costly && !c->polished &&
            strcmp(c->name, "nominal_refit"))
            idx[n++] = i;
    }
    run_all(d, r->cand, idx, n, 1);
}

/* ---- the diagnosis ---- */

static void ctx_clear(diag_ctx *d, size_t nruns)
{
    for (size_t i = 0; i < nruns; i++) { /* any of the three may be missing after a failed allocation */
        if (d->y_nom)
            free(d->y_nom[i]);
        if (d->phase)
            free(d->phase[i]);
        if (d->T)
            free(d->T[i]);
    }
    free(d->y_nom);
    free(d->phase);
    free(d->T);
    free(d->J_nuis);
}

/* The nominal model on every run: deflection, drive temperature and phases. */
static int nominal_runs(diag_ctx *d, size_t nruns, smc_error *err)
{
    const char *what = "diagnosis";
    double *xi = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&d->y_nom, nruns, sizeof *d->y_nom, err, what));
    SMC_TRY(smc_alloc(&d->phase, nruns, sizeof *d->phase, err, what));
    SMC_TRY(smc_alloc(&d->T, nruns, sizeof *d->T, err, what));
    for (size_t i = 0; i < nruns; i++) {
        const smc_measured *r = d->runs[i];
        smc_params p = *d->nominal;
        SMC_TRY(smc_measured_apply_sets(r, &p, err));
        SMC_TRY(smc_config_finish(&p, err));
        SMC_TRY(smc_alloc(&d->y_nom[i], r->n, sizeof *d->y_nom[i], err, what));
        SMC_TRY(smc_alloc(&d->T[i], r->n, sizeof *d->T[i], err, what));
        SMC_TRY(smc_alloc(&d->phase[i], r->n, sizeof *d->phase[i], err, what));
        SMC_TRY(smc_alloc(&xi, 2 * r->n, sizeof *xi, err, what));
        smc_diag_eval_out o = {.y = d->y_nom[i], .T = d->T[i], .xi = xi, .zeta = xi + r->n, .phase = d->phase[i]};
        rc = smc_diag_eval(&p, r, &o, err);
        free(xi);
        xi = NULL;
        if (rc) {
            smc_error inner = *err;
            SMC_TRY(smc_error_set(err, rc, "nominal model on %s: %s", r->path, inner.msg));
        }
    }
done:
    free(xi);
    return rc;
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

/* Pooled noise of runs [r0, r0 + nr), from the second differences of data
 * less the nominal model: the model takes out the signal's own curvature
 * (fast transformations at the sampling interval would inflate it), the gap
 * left is smooth on that scale. */
static double pooled_noise(const diag_ctx *d, size_t r0, size_t nr)
{
    double s = 0;
    for (size_t i = r0; i < r0 + nr; i++) {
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
    return sqrt(s / (double)nr);
}

/* Spikes: a sample of data less nominal further than OUTLIER_SIGMA noise sd
 * from its neighbours' mean (white noise: that difference has sd
 * sqrt(1.5) sigma) is replaced by the mean of the neighbours' data. */
static size_t replace_spikes(smc_measured *r, const double *y_nom, double noise)
{
    size_t n = 0;
    double lim = OUTLIER_SIGMA * sqrt(1.5) * noise;
    for (size_t k = 1; k + 1 < r->n && noise > 0; k++) {
        double e0 = r->deflection_mm[k - 1] - y_nom[k - 1], e1 = r->deflection_mm[k] - y_nom[k],
               e2 = r->deflection_mm[k + 1] - y_nom[k + 1];
        if (fabs(e1 - 0.5 * (e0 + e2)) > lim) {
            r->deflection_mm[k] = y_nom[k] + 0.5 * (e0 + e2);
            n++;
        }
    }
    return n;
}

/* The weight of a prior row.  The likelihood of n correlated samples is
 * tempered to n_eff = n (1 - rho) / (1 + rho) independent ones (rho: lag-1
 * autocorrelation of the nominal residual), so in least-squares units a
 * prior (x - m)^2 / sd^2 costs s^2 n / n_eff with s^2 the nominal residual
 * variance. */
static double prior_weight(const smc_diag_gap *g)
{
    double rho = fmin(fmax(g->lag1, 0.0), 0.99);
    return g->rms_mm * sqrt((1 + rho) / (1 - rho));
}

/* d deflection / d nuisance of the nominal model at nominal_refit's fit,
 * by forward differences of 0.5 degC (for the evaluated-only candidates). */
static int nuisance_jacobian(diag_ctx *d, const smc_diag_candidate *refit, smc_error *err)
{
    size_t n = d->ntot, m = refit->np;
    double *y0 = NULL, *y1 = NULL;
    int rc = SMC_OK;
    d->nnuis = m;
    SMC_TRY(smc_alloc(&y0, n, sizeof *y0, err, "diagnosis"));
    SMC_TRY(smc_alloc(&y1, n, sizeof *y1, err, "diagnosis"));
    SMC_TRY(smc_alloc(&d->J_nuis, n * m, sizeof *d->J_nuis, err, "diagnosis"));
    SMC_TRY(smc_diag_predict(d, refit, d->ntrain, y0, err));
    for (size_t j = 0; j < m; j++) {
        smc_diag_candidate t = *refit;
        double h = t.x[j] + 0.5 <= t.hi[j] ? 0.5 : -0.5;
        t.x[j] += h;
        SMC_TRY(smc_diag_predict(d, &t, d->ntrain, y1, err));
        for (size_t k = 0; k < n; k++)
            d->J_nuis[k * m + j] = (y1[k] - y0[k]) / h;
    }
done:
    free(y0);
    free(y1);
    return rc;
}

/* ---- stage 1: nominal_refit from several starts ---- */

/* T_g may be off by tens of degrees (a wrong SMP grade) and the gap is flat
 * or multimodal in it: on a T_g 23 degC above the nominal the nominal value
 * is a local minimum (RMS 0.78 mm there, 0.33 mm at the truth's T_g).  So
 * the refit starts from the nominal values and from the best points of a
 * scan of T_g over its box (SMA bands at nominal); starts and scan run in
 * parallel, the lowest objective (data RSS + priors) wins, the earlier
 * start on a tie: the result does not depend on the thread count. */
#define TG_SCAN 7

/* A fitted candidate's objective (data RSS + prior rows); INFINITY when it
 * failed, so that it loses every comparison. */
static double fitted_cost(const diag_ctx *d, const smc_diag_candidate *cd)
{
    return cd->status == SMC_OK ? cd->rss + smc_diag_prior_cost(d, cd) : INFINITY;
}

typedef struct {
    const diag_ctx *d;
    smc_diag_candidate *c;
    double *cost;
} scan_jobs;

static void scan_job(size_t i, void *user)
{
    scan_jobs *j = user;
    j->cost[i] = j->c[i].status == SMC_OK ? smc_diag_objective(j->d, &j->c[i]) : NAN;
}

static size_t key_index(const smc_diag_candidate *cd, const char *key)
{
    for (size_t j = 0; j < cd->np; j++)
        if (!strcmp(cd->key[j], key))
            return j;
    return cd->np;
}

/* The scan's points into s[0..TG_SCAN) (from c0) and their objectives; the
 * starts into st: c0 first, then the best scan points other than c0's T_g.
 * Returns the number of starts. */
static size_t refit_starts(const diag_ctx *d, const smc_diag_candidate *c0, smc_diag_candidate *s, smc_diag_candidate *st,
                           size_t nstart, long *runs)
{
    size_t g = key_index(c0, "smp.Tg_C"), ns = 1;
    double cost[TG_SCAN];
    st[0] = *c0;
    if (g == c0->np)
        return 1;
    for (size_t i = 0; i < TG_SCAN; i++) {
        s[i] = *c0;
        s[i].x[g] = c0->lo[g] + (c0->hi[g] - c0->lo[g]) * (double)i / (TG_SCAN - 1);
        if (fabs(s[i].x[g] - c0->x[g]) <= 1e-9)
            s[i].status = SMC_EINVAL; /* c0's own T_g: the first start already, not scanned */
    }
    scan_jobs j = {d, s, cost};
    smc_pool_run(TG_SCAN, d->o->threads, scan_job, &j);
    for (size_t i = 0; i < TG_SCAN; i++)
        *runs += s[i].model_runs;
    while (ns < nstart) {
        size_t b = TG_SCAN;
        for (size_t i = 0; i < TG_SCAN; i++)
            if (isfinite(cost[i]) && (b == TG_SCAN || cost[i] < cost[b]))
                b = i;
        if (b == TG_SCAN)
            break;
        st[ns] = s[b];
        st[ns++].model_runs = 0;
        cost[b] = NAN;
    }
    return ns;
}

static void refit_multistart(const diag_ctx *d, smc_diag_candidate *c0)
{
    double t0 = smc_now_s();
    size_t nstart = d->o->starts > 0 ? (size_t)d->o->starts : 2, best = 0;
    nstart = nstart < TG_SCAN ? nstart : TG_SCAN;
    long runs = 0;
    smc_diag_candidate *s;
    smc_error e = {0, ""};
    if (smc_alloc(&s, TG_SCAN + nstart, sizeof *s, &e, "diagnosis")) {
        c0->status = SMC_ENOMEM;
        snprintf(c0->msg, sizeof c0->msg, "%.*s", (int)sizeof c0->msg - 1, e.msg);
        return;
    }
    size_t ns = refit_starts(d, c0, s, s + TG_SCAN, nstart, &runs);
    smc_diag_candidate *st = s + TG_SCAN;
    run_all(d, st, NULL, ns, 0);
    for (size_t i = 0; i < ns; i++) {
        runs += st[i].model_runs;
        if (fitted_cost(d, &st[i]) < fitted_cost(d, &st[best]))
            best = i;
    }
    *c0 = st[best];
    c0->model_runs = runs;
    c0->wall_s = smc_now_s() - t0;
    free(s);
}

/* ---- stage 2: the candidates from the refit's nuisances (and the nominal's) ---- */

/* Did the refit move a nuisance by more than one prior sd? */
static int refit_moved(const smc_diag_candidate *r)
{
    for (size_t j = 0; j < r->np; j++)
        if (r->nuisance[j] && fabs(r->x[j] - r->prior_mean[j]) > r->prior_sd[j])
            return 1;
    return 0;
}

/* The n candidates c fitted with their nuisances held at the refit's values;
 * when the refit moved a nuisance far (a T_g shift also delays the return on
 * cooling as a viscoelastic SMP does, so the refit's basin can be another
 * effect's), each fitted candidate also from the nominal nuisances, keeping
 * the lower objective (the refit's basin on a tie). */
static int run_singles(const diag_ctx *d, smc_diag_candidate *c, size_t n, const smc_diag_candidate *refit,
                       smc_error *err)
{
    if (!refit_moved(refit)) {
        run_all(d, c, NULL, n, 0);
        return SMC_OK;
    }
    smc_diag_candidate *all;
    if (smc_alloc(&all, 2 * n, sizeof *all, err, "diagnosis"))
        return SMC_ENOMEM;
    for (size_t i = 0; i < n; i++) {
        all[i] = all[n + i] = c[i];
        for (size_t j = 0; j < c[i].np; j++)
            if (c[i].nuisance[j])
                all[n + i].x[j] = c[i].prior_mean[j];
        if (c[i].evaluate_only)
            all[n + i].status = SMC_EINVAL; /* not run: their nuisances come from the refit */
    }
    run_all(d, all, NULL, 2 * n, 0);
    for (size_t i = 0; i < n; i++) {
        smc_diag_candidate *a = &all[i], *b = &all[n + i];
        c[i] = fitted_cost(d, b) < fitted_cost(d, a) ? *b : *a;
        if (b->status == SMC_OK) {
            c[i].model_runs = a->model_runs + b->model_runs;
            c[i].wall_s = a->wall_s + b->wall_s;
        }
    }
    free(all);
    return SMC_OK;
}

/* Stage 1: the nuisance constants alone (nominal_refit); stage 2: every
 * other candidate with the nuisances starting where stage 1 left them. */
static int singles(diag_ctx *d, smc_diag_candidate **out, size_t *n, smc_error *err)
{
    size_t nt, refit = 0;
    const smc_diag_candidate_info *t = smc_diag_candidate_table(&nt);
    while (refit + 1 < nt && strcmp(t[refit].name, "nominal_refit"))
        refit++;
    smc_diag_candidate *c = NULL;
    double start[NNUIS];
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&c, nt + 3, sizeof *c, err, "diagnosis")); /* room for the three pairs of the best three */
    init_single(d, &t[refit], NULL, &c[0]);
    refit_multistart(d, &c[0]);
    d->rms_refit = c[0].status == SMC_OK ? c[0].after.rms_mm : 0;
    for (size_t i = 0; i < NNUIS; i++)
        start[i] = c[0].status == SMC_OK ? c[0].x[i] : c[0].prior_mean[i];
    if (c[0].status == SMC_OK)
        SMC_TRY(nuisance_jacobian(d, &c[0], err));
    *n = 1;
    for (size_t i = 0; i < nt; i++)
        if (i != refit && (t[i].on_request ? d->o->only && wanted(d->o->only, t[i].name) : wanted(d->o->only, t[i].name)))
            init_single(d, &t[i], start, &c[(*n)++]);
    SMC_TRY(run_singles(d, c + 1, *n - 1, &c[0], err));
    *out = c;
    c = NULL;
done:
    free(c);
    return rc;
}

/* Pairs among the three best effects that help beyond the nuisances. */
static size_t add_pairs(const diag_ctx *d, smc_diag_candidate *c, size_t n)
{
    const smc_diag_candidate *top[3];
    size_t nt = 0, np = 0;
    for (size_t i = 0; i < n && nt < 3; i++)
        if (c[i].status == SMC_OK && !c[i].no_signature && strcmp(c[i].name, "nominal_refit") &&
            c[i].delta_refit < -BIC_SIGNIFICANT)
            top[nt++] = &c[i];
    for (size_t a = 0; a < nt; a++)
        for (size_t b = a + 1; b < nt; b++)
            np += init_pair(d, top[a], top[b], &c[n + np]);
    return np;
}

/* The held-out check and the plotted series: nominal and the winner (or the
 * top-ranked candidate when unexplained) on every run. */
static int predict(smc_diagnosis *r, const diag_ctx *d, smc_error *err)
{
    size_t nr = d->ntrain + d->nhold, ns = 0;
    const smc_diag_candidate *w = r->best >= 0 ? &r->cand[r->best] : (r->ncand && r->cand[0].status == SMC_OK ? &r->cand[0] : NULL);
    for (size_t i = 0; i < nr; i++)
        ns += d->runs[i]->n;
    double *y = NULL;
    size_t off = 0;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&y, ns, sizeof *y, err, "diagnosis"));
    if (w)
        SMC_TRY(smc_diag_predict(d, w, nr, y, err));
    memset(&r->hold_after, 0, sizeof r->hold_after);
    for (size_t i = 0; i < nr; i++) {
        const smc_measured *m = d->runs[i];
        smc_diag_series *s = &r->series[i];
        snprintf(s->path, sizeof s->path, "%s", m->path);
        s->n = m->n;
        SMC_TRY(smc_alloc(&s->t_s, 5 * m->n, sizeof *s->t_s, err, "diagnosis"));
        SMC_TRY(smc_alloc(&s->phase, m->n, sizeof *s->phase, err, "diagnosis"));
        s->data_mm = s->t_s + m->n;
        s->nominal_mm = s->data_mm + m->n;
        s->corrected_mm = s->nominal_mm + m->n;
        s->T_C = s->corrected_mm + m->n;
        for (size_t k = 0; k < m->n; k++) {
            s->t_s[k] = m->t_s[k];
            s->data_mm[k] = m->deflection_mm[k];
            s->nominal_mm[k] = d->y_nom[i][k];
            s->corrected_mm[k] = w && r->best >= 0 ? y[off + k] : NAN;
            s->T_C[k] = d->T[i][k];
            s->phase[k] = d->phase[i][k];
        }
        if (w && i >= d->ntrain)
            smc_diag_gap_add(&r->hold_after, m->t_s, m->deflection_mm, y + off, d->T[i], d->phase[i], m->n);
        off += m->n;
    }
    smc_diag_gap_finish(&r->hold_after);
    if (d->nhold) {
        r->hold_noise_mm = pooled_noise(d, d->ntrain, d->nhold);
        r->hold_shrink_pct = w ? smc_diag_shrink_pct(r->hold_before.rms_mm, r->hold_after.rms_mm, r->hold_noise_mm) : NAN;
        r->hold_not_transferred = w && r->hold_shrink_pct < 0.5 * w->shrink_pct;
    }
done:
    free(y);
    return rc;
}

/* The winner's drift over the cycles: the model at its fitted x against the
 * training data. */
static int winner_drift(smc_diagnosis *r, const diag_ctx *d, smc_error *err)
{
    if (r->best < 0)
        return SMC_OK;
    double *y = NULL, stroke = 0;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&y, d->ntot, sizeof *y, err, "diagnosis"));
    SMC_TRY(smc_diag_predict(d, &r->cand[r->best], d->ntrain, y, err));
    r->cycle_drift_mm = smc_diag_cycle_drift(d, y, &stroke);
    r->cycle_drift = r->cycle_drift_mm > DRIFT_STROKE * stroke && r->cycle_drift_mm > 3 * d->noise_mm;
done:
    free(y);
    return rc;
}

static int diagnose(smc_diagnosis *r, diag_ctx *d, smc_error *err)
{
    double noise;
    int rc = SMC_OK;
    SMC_TRY(nominal_runs(d, d->ntrain + d->nhold, err));
    noise = pooled_noise(d, 0, d->ntrain);
    for (size_t i = 0; i < d->ntrain + d->nhold; i++)
        r->noutliers += replace_spikes(d->runs[i], d->y_nom[i], noise);
    nominal_gap(d, 0, d->ntrain, &r->before);
    if (d->nhold) /* the ranking's held-out term needs it */
        nominal_gap(d, d->ntrain, d->nhold, &r->hold_before);
    r->noise_mm = d->noise_mm = pooled_noise(d, 0, d->ntrain);
    d->rss_nom = r->before.rms_mm * r->before.rms_mm * (double)d->ntot;
    d->prior_w = prior_weight(&r->before);
    smc_log(d->o->log, SMC_LOG_INFO, "nominal gap %.4f mm RMS over %zu samples (noise %.4f mm, %zu spikes replaced), dominant phase %s",
            r->before.rms_mm, d->ntot, d->noise_mm, r->noutliers, smc_diag_phase_name(r->before.dominant_phase));
    SMC_TRY(singles(d, &r->cand, &r->ncand, err));
    smc_diag_rank(r, d);
    polish_finalists(d, r);
    smc_diag_rank(r, d);
    if (r->verdict != SMC_DIAG_EXPLAINED && r->verdict != SMC_DIAG_NO_GAP && !d->o->no_pairs) {
        size_t np = add_pairs(d, r->cand, r->ncand);
        run_all(d, r->cand + r->ncand, NULL, np, 0);
        r->ncand += np;
        smc_diag_rank(r, d);
    }
    SMC_TRY(winner_drift(r, d, err));
    if (r->cycle_drift) {
        snprintf(r->downgrade, sizeof r->downgrade, "the data's peak deflection changes by %.2f mm from cycle to "
                 "cycle and %s does not follow it", r->cycle_drift_mm, r->cand[r->best].name);
        r->best = -1;
        r->verdict = SMC_DIAG_UNEXPLAINED;
    }
    SMC_TRY(predict(r, d, err));
    if (r->hold_not_transferred && r->best >= 0) {
        size_t l = strlen(r->downgrade);
        snprintf(r->downgrade + l, sizeof r->downgrade - l, "%sthe held-out runs do not confirm it", l ? "; " : "");
        if (r->verdict == SMC_DIAG_EXPLAINED)
            r->verdict = SMC_DIAG_PARTLY;
        r->confidence = "low";
    }
    smc_diag_log_ranking(r, d->o->log);
done:
    return rc;
}

static void free_copies(smc_measured **c, size_t n)
{
    for (size_t i = 0; c && i < n && c[i]; i++) {
        free(c[i]->deflection_mm);
        free(c[i]);
    }
    free(c);
}

/* Copies of the runs whose deflection the spike check may change (each
 * shares its other columns with the original). */
static int copy_runs(smc_measured *const *train, size_t ntrain, smc_measured *const *hold, size_t nhold,
                     smc_measured ***out, smc_error *err)
{
    size_t n = ntrain + nhold;
    smc_measured **c = NULL;
    double *y = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&c, n, sizeof *c, err, "diagnosis"));
    for (size_t i = 0; i < n; i++) {
        const smc_measured *src = i < ntrain ? train[i] : hold[i - ntrain];
        SMC_TRY(smc_alloc(&y, src->n, sizeof *y, err, "diagnosis"));
        SMC_TRY(smc_alloc(&c[i], 1, sizeof *c[i], err, "diagnosis"));
        *c[i] = *src;
        memcpy(y, src->deflection_mm, src->n * sizeof *y);
        c[i]->deflection_mm = y;
        y = NULL;
    }
    *out = c;
    c = NULL;
done:
    free(y);
    free_copies(c, n);
    return rc;
}

int smc_diagnose(const smc_params *p, smc_measured *const *train, size_t ntrain, smc_measured *const *hold,
                 size_t nhold, const smc_diag_opts *opts, smc_diagnosis **out, smc_error *err)
{
    double t0 = smc_now_s();
    smc_diag_opts o0 = smc_diag_opts_default();
    smc_diagnosis *r = NULL;
    smc_measured **runs = NULL;
    diag_ctx d = {.nominal = p, .ntrain = ntrain, .nhold = nhold, .o = opts ? opts : &o0};
    int rc = SMC_OK;
    *out = NULL;
    SMC_CHECK(ntrain >= 1, err, SMC_EINVAL, "diagnosis: at least one training run is needed");
    SMC_TRY(smc_alloc(&r, 1, sizeof *r, err, "diagnosis"));
    SMC_TRY(smc_alloc(&r->series, ntrain + nhold, sizeof *r->series, err, "diagnosis"));
    SMC_TRY(copy_runs(train, ntrain, hold, nhold, &runs, err));
    d.runs = runs;
    r->ntrain = ntrain;
    r->nhold = nhold;
    r->rival = -1;
    r->confidence = "low";
    for (size_t i = 0; i < ntrain; i++)
        d.ntot += train[i]->n;
    rc = diagnose(r, &d, err);
    r->wall_s = smc_now_s() - t0;
    if (rc == SMC_OK) {
        *out = r;
        r = NULL;
    }
done:
    ctx_clear(&d, ntrain + nhold);
    free_copies(runs, ntrain + nhold);
    smc_diagnosis_free(r);
    return rc;
}

smc_diag_opts smc_diag_opts_default(void)
{
    return (smc_diag_opts){.starts = 2, .max_iter = 15, .threads = 1, .seed = 0, .no_pairs = 0, .only = NULL,
                           .log = NULL, .progress_s = 10.0};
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
