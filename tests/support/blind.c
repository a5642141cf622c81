/* Blind validation of the gap diagnosis (blind.h). */
#include "blind.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include <gsl/gsl_rng.h>

#include "../../bench/timer.h"
#include "smc/config.h"
#include "smc/diagnose.h"
#include "engine/effects.h"
#include "smc/measured.h"
#include "engine/model.h"
#include "engine/solver.h"

#define NOISE_MM 0.2
#define MIN_SIGNATURE_MM 0.1 /* RMS change of the noise-free training run the hidden effect must make */
#define BASE_CONFIG "configs/paper-self-accommodated.ini"

/* Candidates with a signature in this design (the draws are kept as they were:
 * a regression test; the diagnosis now fits imperfect_bond as a series
 * compliance, which has one).  The shear-lag imperfect_bond and
 * thermal_expansion have none: the wire lies on the mid-plane, so neither a
 * slipping interface nor a thermal mismatch bends the strip (0.010 mm RMS
 * for thermal expansion after 20 draws; docs/diagnosis.md).  The design already has
 * H_cur(sigma), and the runs are temperature-driven, so heat transfer is
 * tested on its own (tests/test_diagnose.c). */
static const char *const labels[BLIND_NLABEL] = {"self_weight", "viscoelastic", "print_prestrain", "measurement",
                                                 "stress_free_temps", "nominal_refit"};

/* The nominal model's numerical settings (the config's gauss sections, 2 wire +
 * 4 SMP cells, and coarse output keep a case near 20 s). */
static const char *const model_sets = "output.samples_per_cycle=120";
/* Training and held-out drives: 30 s + 30 s to 100 degC, and a faster, cooler 15 s + 15 s to 90 degC. */
static const char *const drives[2] = {"protocol.heat_time_s=30 protocol.cool_time_s=30 protocol.T_max_C=100 protocol.cycles=2",
                                      "protocol.heat_time_s=15 protocol.cool_time_s=15 protocol.T_max_C=90 protocol.cycles=2"};

const char *blind_label(int i)
{
    return i >= 0 && i < BLIND_NLABEL ? labels[i] : (i == BLIND_NLABEL ? "unexplained" : "other");
}

static double uni(gsl_rng *r, double a, double b) { return a + (b - a) * gsl_rng_uniform(r); }
static double logu(gsl_rng *r, double a, double b) { return exp(uni(r, log(a), log(b))); }
static double sgn(gsl_rng *r) { return gsl_rng_uniform(r) < 0.5 ? -1.0 : 1.0; }

/* The hidden truth of a case: its effect with random parameters (and T_g off). */
static void truth(int label, int off, const smc_params *nom, gsl_rng *r, char *buf, size_t len)
{
    switch (label) {
    case 0: /* on the 16 elements a distributed load needs, at the nominal densities: the
             * candidate evaluates the load the modeller knows and fits no density (the
             * draw is kept so the other cases' parameters stay as they were) */
        (void)uni(r, 0.9, 1.5);
        snprintf(buf, len, "effects.self_weight=on beam.elements=16");
        break;
    case 1:
        snprintf(buf, len, "effects.viscoelastic=on effects.visco_modulus_MPa=%.4g effects.visco_tau_s=%.4g",
                 logu(r, 100, 1000), logu(r, 1, 30));
        break;
    case 2:
        snprintf(buf, len, "effects.print_prestrain=on effects.prestrain=%.4g effects.prestrain_gradient_per_mm=%.4g",
                 sgn(r) * uni(r, 1e-3, 4e-3), sgn(r) * uni(r, 0.5e-3, 2e-3));
        break;
    case 3:
        /* lag and offset: a scale error is no candidate (it has no signature of its own) */
        snprintf(buf, len, "effects.measurement=on effects.measurement_lag_s=%.4g effects.measurement_offset_mm=%.4g",
                 uni(r, 0.5, 3), sgn(r) * uni(r, 0.2, 1));
        break;
    case 4: snprintf(buf, len, "sma.stress_dependent_temps=off"); break;
    default:
        snprintf(buf, len, "smp.Tg_C=%.4g sma.As_C=%.4g", nom->smp.Tg_C + sgn(r) * uni(r, 1.5, 4),
                 nom->sma.As_C + sgn(r) * uni(r, 1.5, 4));
    }
    if (off && label != 5)
        snprintf(buf + strlen(buf), len - strlen(buf), " smp.Tg_C=%.4g", nom->smp.Tg_C + sgn(r) * uni(r, 0.7, 1.5));
}

static int apply(smc_params *p, const char *sets)
{
    smc_error e = {0, ""};
    return smc_config_apply_sets(p, sets, &e) || smc_config_finish(p, &e) ? -1 : 0;
}

/* The full model with the hidden settings on a drive. */
static int simulate(const smc_params *nom, const char *hidden, int drive, smc_trajectory **tr)
{
    smc_params p = *nom;
    if (apply(&p, drives[drive]) || apply(&p, hidden))
        return -1;
    smc_error e = {0, ""};
    smc_model *m = NULL;
    smc_protocol *pr = NULL;
    smc_solve_opts so = {.samples = (size_t)p.output.samples_per_cycle * (size_t)p.protocol.cycles};
    int rc = smc_protocol_alloc(&p, &pr, &e);
    if (!rc && !(rc = smc_model_alloc(&p, &m, &e)))
        rc = smc_solve(m, pr, &so, tr, &e);
    if (!rc)
        rc = smc_measurement_apply(&p, *tr, &e);
    smc_model_free(m);
    smc_protocol_free(pr);
    return rc;
}

/* RMS of the hidden effect's noise-free change of the training run (mm). */
static double signature(const smc_params *nom, const char *hidden)
{
    smc_trajectory *a = NULL, *b = NULL;
    double s = NAN;
    if (!simulate(nom, hidden, 0, &a) && !simulate(nom, "", 0, &b) && a->n == b->n) {
        s = 0;
        for (size_t k = 0; k < a->n; k++)
            s += (a->s[k].deflection_mm - b->s[k].deflection_mm) * (a->s[k].deflection_mm - b->s[k].deflection_mm);
        s = sqrt(s / (double)a->n);
    }
    smc_trajectory_free(a);
    smc_trajectory_free(b);
    return s;
}

/* One run written as measured data: only the drive is told. */
static int write_run(const smc_params *nom, const char *hidden, int drive, unsigned long seed, const char *path)
{
    smc_trajectory *tr = NULL;
    int rc = simulate(nom, hidden, drive, &tr);
    FILE *f = rc ? NULL : fopen(path, "w");
    if (f) {
        char buf[512], *save = NULL;
        snprintf(buf, sizeof buf, "%s", drives[drive]);
        fprintf(f, "# blind case run (truth withheld)\n");
        for (char *t = strtok_r(buf, " ", &save); t; t = strtok_r(NULL, " ", &save)) {
            char *eq = strchr(t, '=');
            *eq = '\0';
            fprintf(f, "# set %s = %s\n", t, eq + 1);
        }
        rc = smc_measured_write_rows(f, tr, 0, NOISE_MM, seed);
        rc = fclose(f) || rc;
    } else if (!rc) {
        rc = -1;
    }
    smc_trajectory_free(tr);
    return rc;
}

/* Column of the confusion matrix for a named winner: the hidden label when
 * it is among the named effects, else the first named effect that is not
 * the refit (which may only accompany), else the refit, else "other". */
static int named_column(const char *name, int label)
{
    if (!strcmp(name, "unexplained"))
        return BLIND_NLABEL;
    char buf[96], *save = NULL;
    int first = -1, refit = -1;
    snprintf(buf, sizeof buf, "%s", name);
    for (char *t = strtok_r(buf, "+", &save); t; t = strtok_r(NULL, "+", &save))
        for (int i = 0; i < BLIND_NLABEL; i++) {
            if (strcmp(t, labels[i]))
                continue;
            if (i == label)
                return i;
            if (i == 5)
                refit = i;
            else if (first < 0)
                first = i;
        }
    return first >= 0 ? first : (refit >= 0 ? refit : BLIND_NLABEL + 1);
}

/* The development set's scoring rules, as ../shared/tools/score-blind.py
 * codes them, on one answer: a claim is a verdict other than "unexplained"
 * or "no significant gap" with a name (nominal_refit counts as a name
 * here, but not as an added effect).  A strong effect (signature >= 1 mm)
 * is right when named; a weak one also when nothing is claimed (so a
 * refit-only answer with a claim verdict is a miss); the nominal constants'
 * case (label 5, scored as the set's "none") when no added effect is
 * claimed.  A spurious partner is a right answer naming another added
 * effect; a wrong claim a miss that claims, or a spurious partner;
 * confidently wrong a wrong claim with the verdict "explained". */
typedef struct {
    int right, spurious, wrong, confident;
} rules_score;

static rules_score score_by_rules(const char *name, int verdict, int label, double sig)
{
    char buf[96], *save = NULL;
    int added = 0, hit = 0, named = strcmp(name, "unexplained") != 0;
    snprintf(buf, sizeof buf, "%s", name);
    for (char *t = strtok_r(buf, "+", &save); named && t; t = strtok_r(NULL, "+", &save)) {
        if (!strcmp(t, "nominal_refit"))
            continue;
        added++;
        hit += label < 5 && !strcmp(t, labels[label]);
    }
    int claims = verdict != SMC_DIAG_UNEXPLAINED && verdict != SMC_DIAG_NO_GAP && named;
    rules_score r = {0, 0, 0, 0};
    if (label == 5)
        r.right = !(claims && added);
    else if (claims && hit)
        r.right = 1, r.spurious = added > hit;
    else
        r.right = sig < 1.0 && !claims;
    r.wrong = (claims && !r.right) || r.spurious;
    r.confident = r.wrong && verdict == SMC_DIAG_EXPLAINED;
    return r;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static int one_case(const blind_opts *o, const smc_params *nom, int c, blind_result *res, double *shrink, int *nshrink)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, o->seed + 7919u * (unsigned long)c);
    int label = c % BLIND_NLABEL, off = c % 3 == 2, draws = 0;
    char hidden[1024], dir[512], paths[2][600];
    double sig;
    do /* an effect below half the noise is no effect to name: redraw */
        truth(label, off, nom, r, hidden, sizeof hidden);
    while (!((sig = signature(nom, hidden)) >= MIN_SIGNATURE_MM) && ++draws < 20);
    unsigned long s0 = gsl_rng_get(r);
    gsl_rng_free(r);
    snprintf(dir, sizeof dir, "%s/case_%02d", o->dir, c);
    mkdir(o->dir, 0777);
    mkdir(dir, 0777);
    for (int k = 0; k < 2; k++) {
        snprintf(paths[k], sizeof paths[k], "%s/%s.csv", dir, k ? "holdout" : "train");
        if (write_run(nom, hidden, k, s0 + (unsigned long)k, paths[k]))
            return -1;
    }
    /* ---- from here on the diagnosis sees only the files ---- */
    smc_measured *m[2] = {NULL, NULL};
    smc_diagnosis *d = NULL;
    smc_error e = {0, ""};
    smc_diag_opts dop = {.threads = o->threads, .seed = o->seed};
    int rc = smc_measured_read(paths[0], &m[0], &e) || smc_measured_read(paths[1], &m[1], &e) ||
             smc_diagnose(nom, &m[0], 1, &m[1], 1, &dop, &d, &e);
    const char *name = !rc && d->best >= 0 ? d->cand[d->best].name : "unexplained";
    int col = rc ? BLIND_NLABEL + 1 : named_column(name, label);
    rules_score rs = rc ? (rules_score){0, 0, 0, 0} : score_by_rules(name, d->verdict, label, sig);
    res->cases++;
    res->failed += rc != 0;
    res->confusion[label][col]++;
    res->rules_right += rs.right;
    res->spurious += rs.spurious;
    res->wrong_claims += rs.wrong;
    res->confidently_wrong += rs.confident;
    if (col == label) {
        res->correct++;
        shrink[(*nshrink)++] = d->hold_shrink_pct;
    }
    if (o->log)
        fprintf(o->log, "case %02d  hidden %-18s named %-34s %s %-16s %-12s  signature %.3f mm  train shrink %5.1f %%  "
                "held-out %5.1f %%  %4.0f s  [%s]%s%s\n", c, labels[label], name, col == label ? "ok   " : "WRONG",
                rc ? "-" : smc_diag_verdict_name(d->verdict),
                rs.right ? (rs.spurious ? "rules: OK+" : "rules: OK") : (rs.wrong ? "rules: CLAIM" : "rules: MISS"), sig,
                rc ? NAN : (d->best >= 0 ? d->cand[d->best].shrink_pct : NAN), rc ? NAN : d->hold_shrink_pct,
                rc ? NAN : d->wall_s, hidden, rc ? "  error: " : "", rc ? e.msg : "");
    smc_diagnosis_free(d);
    smc_measured_free(m[0]);
    smc_measured_free(m[1]);
    return 0;
}

int blind_run(const blind_opts *o, blind_result *res)
{
    double t0 = bench_now_s();
    memset(res, 0, sizeof *res);
    smc_params nom;
    smc_error e = {0, ""};
    if (smc_config_load(BASE_CONFIG, &nom, &e) || apply(&nom, model_sets))
        return -1;
    double *shrink = calloc((size_t)o->cases + 1, sizeof *shrink);
    int ns = 0, rc = shrink ? 0 : -1;
    for (int c = o->first; !rc && c < o->first + o->cases; c++)
        rc = one_case(o, &nom, c, res, shrink, &ns);
    if (ns) {
        qsort(shrink, (size_t)ns, sizeof *shrink, cmp_double);
        res->median_hold_shrink_pct = ns % 2 ? shrink[ns / 2] : 0.5 * (shrink[ns / 2 - 1] + shrink[ns / 2]);
    } else {
        res->median_hold_shrink_pct = NAN;
    }
    free(shrink);
    res->wall_s = bench_now_s() - t0;
    return rc;
}

void blind_print(const blind_result *r, FILE *f)
{
    fprintf(f, "\nconfusion matrix (rows: hidden effect; columns: named)\n%-18s", "");
    for (int j = 0; j < BLIND_NLABEL + 2; j++)
        fprintf(f, " %5.5s", blind_label(j));
    fputc('\n', f);
    for (int i = 0; i < BLIND_NLABEL; i++) {
        fprintf(f, "%-18s", labels[i]);
        for (int j = 0; j < BLIND_NLABEL + 2; j++)
            fprintf(f, " %5d", r->confusion[i][j]);
        fputc('\n', f);
    }
    fprintf(f, "\nidentified %d of %d (%.1f %%), %d failed; median held-out shrink of the identified %.1f %%; %.0f s\n",
            r->correct, r->cases, 100.0 * r->correct / (r->cases ? r->cases : 1), r->failed, r->median_hold_shrink_pct,
            r->wall_s);
    fprintf(f, "by the development set's rules (score-blind.py): %d of %d right (%.1f %%, %d with a spurious partner), "
            "%d wrong claims, %d confidently wrong\n", r->rules_right, r->cases,
            100.0 * r->rules_right / (r->cases ? r->cases : 1), r->spurious, r->wrong_claims, r->confidently_wrong);
}
