/* The embedding API: parameters by key (round trips, rejections with the
 * right code), configs from text, a run's series and metrics against the
 * paper's hot equilibrium, 8 threads against serial runs, and gradients
 * against the closed-form hot equilibrium of the discrete section. */
#include <criterion/criterion.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include <gsl/gsl_errno.h>

#include "api_case.h"
#include "fixtures.h"
#include "smc/api.h"
#include "smc/config.h"
#include "engine/effects.h"
#include "smc/simulate.h"
#include "engine/model.h"
#include "engine/section.h"
#include "engine/solver.h"
#include "util/params_impl.h"

static void setup(void) { gsl_set_error_handler_off(); }
TestSuite(api, .init = setup);

/* Every numeric key: its lower and upper bound and a mid value read back
 * exactly; just outside either bound is SMC_ERANGE, names the key and
 * leaves the value as it was. */
Test(api, every_numeric_key_round_trips_and_rejects_out_of_range)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    cr_assert_eq(smc_actuator_alloc(&a, &e), SMC_OK);
    int checked = 0;
    for (size_t i = 0; i < smc_param_count(); i++) {
        char key[160];
        double lo, hi, v0, v;
        smc_param_name(i, key, sizeof key);
        if (smc_param_bounds(i, &lo, &hi) != SMC_OK)
            continue;
        cr_assert_eq(smc_actuator_get(a, key, &v0, &e), SMC_OK, "%s", e.msg);
        double mid = smc_param_kind(i) == SMC_PT_DOUBLE ? 0.5 * (lo + hi) : floor(0.5 * (lo + hi));
        if (!isfinite(mid))
            mid = v0;
        const double tries[3] = {lo, hi, mid};
        for (int t = 0; t < 3; t++) {
            if (!isfinite(tries[t]))
                continue;
            cr_expect_eq(smc_actuator_set(a, key, tries[t], &e), SMC_OK, "%s = %g: %s", key, tries[t], e.msg);
            cr_expect_eq(smc_actuator_get(a, key, &v, &e), SMC_OK);
            cr_expect(v == tries[t], "%s: set %.17g, got %.17g", key, tries[t], v);
        }
        const double outside[2] = {lo - fmax(1.0, fabs(lo)), hi + fmax(1.0, fabs(hi))};
        for (int side = 0; side < 2; side++) {
            if (!isfinite(outside[side]))
                continue;
            cr_expect_eq(smc_actuator_set(a, key, outside[side], &e), SMC_ERANGE, "%s = %g accepted", key,
                         outside[side]);
            cr_expect(strstr(e.msg, key), "message names %s: %s", key, e.msg);
            cr_expect_eq(smc_actuator_get(a, key, &v, &e), SMC_OK);
            cr_expect(v == tries[2] || !isfinite(tries[2]), "%s: the rejected %g changed it to %g", key,
                      outside[side], v);
        }
        cr_expect_eq(smc_actuator_set(a, key, v0, &e), SMC_OK, "%s back to %g: %s", key, v0, e.msg);
        checked++;
    }
    cr_log_info("%d numeric keys round-tripped", checked);
    cr_expect(checked > 100);
    cr_expect_eq(smc_actuator_set(a, "sma.wire_count", 2.5, &e), SMC_ERANGE, "an integer needs an integral value");
    cr_expect_eq(smc_actuator_set(a, "sma.no_such_key", 1, &e), SMC_EKEY);
    cr_expect_eq(smc_actuator_set(a, "nosection", 1, &e), SMC_EKEY);
    cr_expect_eq(smc_actuator_set(a, "protocol.table_file", 1, &e), SMC_EINVAL, "a text key takes text");
    cr_expect_eq(smc_actuator_set_text(a, "sma.wire_shape", "round", &e), SMC_OK);
    char buf[64];
    cr_expect_eq(smc_actuator_get_text(a, "sma.wire_shape", buf, sizeof buf, &e), SMC_OK);
    cr_expect_str_eq(buf, "round");
    cr_expect_eq(smc_actuator_get_text(a, "sma.wire_shape", buf, 3, &e), SMC_ERANGE, "a cut text is an error");
    cr_expect_str_eq(buf, "ro");
    cr_expect(strstr(e.msg, "needs 6 bytes"), "%s", e.msg);
    cr_expect_eq(smc_actuator_set_text(a, "sma.Ms_C", "warm", &e), SMC_EPARSE);
    smc_actuator_free(a);
}

/* A config as text gives the same parameters as the file; an error in the
 * text names "<string>" and its line. */
Test(api, config_text_equals_the_file)
{
    char *text = fx_slurp("configs/paper.ini");
    cr_assert(text);
    smc_actuator *a, *b;
    smc_error e = {0, ""};
    cr_assert_eq(smc_actuator_alloc_file("configs/paper.ini", &a, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_alloc_string(text, &b, &e), SMC_OK, "%s", e.msg);
    cr_expect(!memcmp(smc_actuator_params(a), smc_actuator_params(b), sizeof(smc_params)));
    smc_actuator *c = NULL;
    cr_expect_eq(smc_actuator_alloc_string("[sma]\nMs_C = 66\nnope = 1\n", &c, &e), SMC_EKEY);
    cr_expect(strstr(e.msg, "<string>:3"), "%s", e.msg);
    cr_expect(c == NULL);
    free(text);
    smc_actuator_free(a);
    smc_actuator_free(b);
}

/* The paper's cycle through the API: the hot equilibrium 17.864 mm of the
 * discrete section (docs/paper-actuator.md), series of the right length, unknown names
 * rejected. */
Test(api, a_run_gives_series_and_metrics, .timeout = 60)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    double v;
    cr_assert_eq(smc_actuator_alloc_file("configs/paper.ini", &a, &e), SMC_OK);
    cr_expect_eq(smc_actuator_metric(a, "max_deflection_mm", &v, &e), SMC_EINVAL, "no run yet");
    cr_assert_eq(smc_actuator_run(a, &e), SMC_OK, "%s", e.msg);
    cr_expect_eq(smc_actuator_metric(a, "max_deflection_mm", &v, &e), SMC_OK);
    cr_expect(fabs(v - 17.864) < 2e-3, "max %g", v);
    size_t n = smc_actuator_samples(a);
    cr_expect_eq(n, 241);
    double *d = malloc(n * sizeof *d);
    cr_expect_eq(smc_actuator_series(a, "deflection_mm", d, n, &e), SMC_OK);
    cr_expect(fabs(d[0]) < 1e-9);
    cr_expect_eq(smc_actuator_series(a, "nope", d, n, &e), SMC_EKEY);
    cr_expect_eq(smc_actuator_series(a, "time_s", d, n - 1, &e), SMC_EINVAL);
    cr_expect_eq(smc_actuator_metric(a, "nope", &v, &e), SMC_EKEY);
    cr_expect_eq(smc_actuator_metric(a, NULL, &v, &e), SMC_EKEY);
    cr_expect_eq(smc_actuator_series(a, NULL, d, n, &e), SMC_EKEY);
    cr_expect_eq(smc_actuator_metric_sens(a, NULL, &v, &e), SMC_EINVAL);
    const char *keys[1] = {"smp.E_r_MPa"}, *no_metric[1] = {NULL};
    cr_expect_eq(smc_actuator_gradients(a, no_metric, 1, keys, 1, 0, 1, &v, &e), SMC_EINVAL, "%s", e.msg);
    double mf;
    cr_assert_eq(smc_actuator_get(a, "sma.Mf_C", &mf, &e), SMC_OK);
    cr_expect_eq(smc_actuator_set(a, "sma.Mf_C", 80, &e), SMC_OK); /* above M_s: inconsistent */
    cr_expect_eq(smc_actuator_run(a, &e), SMC_EINVAL);
    cr_expect(strstr(e.msg, "sma.Mf_C"), "%s", e.msg);
    cr_expect_eq(smc_actuator_metric(a, "max_deflection_mm", &v, &e), SMC_ESTALE, "the last good result is not "
                 "the current parameters'");
    cr_expect_eq(smc_actuator_set(a, "sma.Mf_C", mf, &e), SMC_OK, "%s", e.msg); /* back to the run's value */
    cr_expect_eq(smc_actuator_metric(a, "max_deflection_mm", &v, &e), SMC_OK, "the last good result stays: %s", e.msg);
    free(d);
    smc_actuator_free(a);
}

/* The four metrics with derivatives and the deflection series of a's last run. */
#define N_MSENS 4
static const char *const msens[N_MSENS] = {"max_deflection_mm", "settled_deflection_mm", "stroke_mm",
                                           "limit_stroke_mm"};

static void result_of(const smc_actuator *a, double m[N_MSENS], double *defl, size_t n)
{
    smc_error e = {0, ""};
    for (int i = 0; i < N_MSENS; i++)
        cr_assert_eq(smc_actuator_metric(a, msens[i], &m[i], &e), SMC_OK, "%s: %s", msens[i], e.msg);
    cr_assert_eq(smc_actuator_samples(a), n);
    cr_assert_eq(smc_actuator_series(a, "deflection_mm", defl, n, &e), SMC_OK, "%s", e.msg);
}

/* Largest |difference| of the metrics and the series between a gradient
 * call's result and the plain run's. */
static double result_gap(const double *m0, const double *m, const double *d0, const double *d, size_t n)
{
    double gap = 0;
    for (int i = 0; i < N_MSENS; i++)
        gap = fmax(gap, fabs(m[i] - m0[i]));
    for (size_t k = 0; k < n; k++)
        gap = fmax(gap, fabs(d[k] - d0[k]));
    return gap;
}

/* A gradient call leaves the run at the point as the actuator's result:
 * metric and series then give the plain run's values (self-accommodated
 * strip, default tolerances), for keys by sensitivities on one thread (one
 * run carries them all) and on two (two sensitivity runs; the first one's
 * result), for a key by differences alone (the unperturbed run beside the
 * stepped ones: the plain run's code, bit-identical), and after a run at
 * another thickness and a set back.  A sensitivity run's states are not the
 * plain run's bit for bit (its corrector and event handling change IDA's
 * steps): measured 1.7e-6 mm on one and on two threads over the four metrics
 * and the deflection series on the shipped 2 + 4 gauss cells (6.5e-5 / 1.7e-4
 * mm on the former 20 + 24 midpoint layers), the integrator's
 * event-location noise; bound 2e-5 mm (10x).  A stale result (the run at 2.5
 * mm) would be more than 1e-2 mm off.  The result carries no sensitivities (they were
 * of the gradient's keys, not of a request). */
Test(api, a_gradient_call_leaves_the_runs_result, .timeout = 120)
{
    smc_actuator *a, *b;
    smc_error e = {0, ""};
    cr_assert_eq(smc_actuator_alloc_file("configs/paper-self-accommodated.ini", &a, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_run(a, &e), SMC_OK, "%s", e.msg);
    size_t n = smc_actuator_samples(a);
    double m0[N_MSENS], m[N_MSENS], *d0 = malloc(n * sizeof *d0), *d = malloc(n * sizeof *d), g[2 * N_MSENS], v;
    result_of(a, m0, d0, n);
    const char *sens_keys[2] = {"geometry.thickness_mm", "smp.E_r_MPa"}, *fd_key[1] = {"protocol.hold_hot_s"};
    const struct { const char *const *keys; size_t nk; int threads; const char *what; } calls[3] = {
        {sens_keys, 2, 1, "2 sensitivity keys, 1 thread"},
        {sens_keys, 2, 2, "2 sensitivity keys, 2 threads"},
        {fd_key, 1, 2, "1 key by differences"}};
    for (int c = 0; c < 3; c++) {
        cr_assert_eq(smc_actuator_clone(a, &b, &e), SMC_OK);
        cr_assert_eq(smc_actuator_gradients(b, msens, N_MSENS, calls[c].keys, calls[c].nk, 0, calls[c].threads, g, &e),
                     SMC_OK, "%s: %s", calls[c].what, e.msg);
        result_of(b, m, d, n);
        double gap = result_gap(m0, m, d0, d, n);
        cr_log_info("gradient call (%s): its result against the plain run's: %.3g mm", calls[c].what, gap);
        cr_expect(calls[c].keys == fd_key ? gap == 0 : gap <= 2e-5, "%s: %.3g mm", calls[c].what, gap);
        cr_expect_eq(smc_actuator_metric_sens(b, "max_deflection_mm", g, &e), SMC_EINVAL, "no sensitivities kept");
        smc_actuator_free(b);
    }
    /* after a run at another thickness, a set back and a gradient: the result is the new point's */
    cr_assert_eq(smc_actuator_clone(a, &b, &e), SMC_OK);
    cr_assert_eq(smc_actuator_set(b, "geometry.thickness_mm", 2.5, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_run(b, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_metric(b, "max_deflection_mm", &v, &e), SMC_OK);
    cr_expect(fabs(v - m0[0]) > 1e-2, "the thickness moves the max: %g against %g", v, m0[0]);
    cr_assert_eq(smc_actuator_set(b, "geometry.thickness_mm", 2.0, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_gradients(b, msens, N_MSENS, sens_keys, 2, 0, 1, g, &e), SMC_OK, "%s", e.msg);
    result_of(b, m, d, n);
    cr_expect(result_gap(m0, m, d0, d, n) <= 5e-4, "the point's result: %.3g mm", result_gap(m0, m, d0, d, n));
    smc_actuator_free(b);
    free(d0);
    free(d);
    smc_actuator_free(a);
}

/* A set that changes a parameter after a run makes that run's results stale:
 * metric, series and metric_sens return SMC_ESTALE (not the old value), with
 * a message that the parameters changed since the last run; a set to the
 * value the run had, or a set that fails, leaves the result standing, and a
 * new run brings them back.  The stale value is checked to differ from the
 * new run's (so an accessor that kept returning it would fail here). */
Test(api, a_set_after_a_run_makes_its_results_stale, .timeout = 60)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    double v0, v, x0, s[1];
    cr_assert_eq(smc_actuator_alloc_file("configs/paper.ini", &a, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_run(a, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_metric(a, "max_deflection_mm", &v0, &e), SMC_OK);
    cr_assert_eq(smc_actuator_get(a, "geometry.thickness_mm", &x0, &e), SMC_OK);
    cr_expect_eq(smc_actuator_set(a, "geometry.thickness_mm", x0, &e), SMC_OK);
    cr_expect_eq(smc_actuator_set(a, "geometry.thickness_mm", -1, &e), SMC_ERANGE, "a refused set");
    cr_expect_eq(smc_actuator_metric(a, "max_deflection_mm", &v, &e), SMC_OK, "same value, failed set: %s", e.msg);
    cr_expect_eq(smc_actuator_set(a, "geometry.thickness_mm", 1.5 * x0, &e), SMC_OK, "%s", e.msg);
    v = NAN;
    cr_expect_eq(smc_actuator_metric(a, "max_deflection_mm", &v, &e), SMC_ESTALE, "stale metric %g", v);
    cr_expect(strstr(e.msg, "parameters changed since the last run"), "%s", e.msg);
    cr_expect(strstr(e.msg, "max_deflection_mm"), "%s", e.msg);
    cr_expect(isnan(v), "no value written: %g", v);
    cr_expect_eq(smc_actuator_series(a, "deflection_mm", s, smc_actuator_samples(a), &e), SMC_ESTALE);
    cr_expect_eq(smc_actuator_metric_sens(a, "max_deflection_mm", s, &e), SMC_ESTALE);
    cr_expect_eq(smc_actuator_set_text(a, "solver.rtol", "1e-7", &e), SMC_OK, "%s", e.msg);
    cr_expect_eq(smc_actuator_metric(a, "max_deflection_mm", &v, &e), SMC_ESTALE, "set_text too");
    cr_expect_str_eq(smc_status_name(SMC_ESTALE), "SMC_ESTALE");
    cr_assert_eq(smc_actuator_run(a, &e), SMC_OK, "%s", e.msg);
    cr_expect_eq(smc_actuator_metric(a, "max_deflection_mm", &v, &e), SMC_OK, "%s", e.msg);
    cr_log_info("max deflection at %.2f mm: %.4f mm, stale value at %.2f mm: %.4f mm", 1.5 * x0, v, x0, v0);
    cr_expect(fabs(v - v0) > 0.1, "the new run's max differs from the stale one: %g against %g", v, v0);
    smc_actuator_free(a);
}

/* A key typo in set, set_text, get and get_text is SMC_EKEY with the
 * registry key it is nearest to ("did you mean"), within a section, across
 * a misspelt section and for a bare key; a word near nothing gets none. */
Test(api, key_typos_get_a_did_you_mean)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    double v;
    char buf[64];
    cr_assert_eq(smc_actuator_alloc(&a, &e), SMC_OK);
    cr_expect_eq(smc_actuator_set(a, "geometry.thicknes_mm", 2, &e), SMC_EKEY);
    cr_expect(strstr(e.msg, "did you mean 'geometry.thickness_mm'?"), "%s", e.msg);
    cr_expect_eq(smc_actuator_get(a, "sma.wire_cont", &v, &e), SMC_EKEY);
    cr_expect(strstr(e.msg, "did you mean 'sma.wire_count'?"), "%s", e.msg);
    cr_expect_eq(smc_actuator_set_text(a, "smpp.Tg_C", "40", &e), SMC_EKEY);
    cr_expect(strstr(e.msg, "did you mean 'smp.Tg_C'?"), "%s", e.msg);
    cr_expect_eq(smc_actuator_get_text(a, "wire_count", buf, sizeof buf, &e), SMC_EKEY);
    cr_expect(strstr(e.msg, "did you mean 'sma.wire_count'?"), "%s", e.msg);
    cr_expect_eq(smc_actuator_set(a, "xyzzy.plugh", 1, &e), SMC_EKEY);
    cr_expect(strstr(e.msg, "unknown parameter 'xyzzy.plugh'") && !strstr(e.msg, "did you mean"), "%s", e.msg);
    smc_actuator_free(a);
}

/* Eight threads, each its own actuator (wire count 1..4, thickness 1.6 or
 * 2 mm, self-accommodated), give bit-identical metrics to the same runs made
 * one after the other. */
Test(api, eight_threads_equal_serial_runs, .timeout = 120)
{
    api_case ser[8], par[8];
    pthread_t th[8];
    for (int k = 0; k < 8; k++) {
        ser[k] = (api_case){.k = k};
        par[k] = (api_case){.k = k};
        api_case_run(&ser[k]);
    }
    for (int k = 0; k < 8; k++)
        cr_assert_eq(pthread_create(&th[k], NULL, api_case_thread, &par[k]), 0);
    for (int k = 0; k < 8; k++)
        pthread_join(th[k], NULL);
    for (int k = 0; k < 8; k++) {
        cr_log_info("case %d: max %.6f settled %.6f mm", k, ser[k].max, ser[k].settled);
        cr_expect(ser[k].rc == 0 && par[k].rc == 0);
        cr_expect(ser[k].max == par[k].max && ser[k].settled == par[k].settled, "case %d differs", k);
    }
    cr_expect(ser[0].max != ser[1].max, "the cases differ from one another");
}

/* The hot equilibrium of the paper's strip is closed form in the discrete
 * section: kappa = kappa_0 EI_A / (EI_A + EI_r), w = (1 - cos(kappa L/2))/kappa
 * (docs/verification.md).  Its derivative along E_r (rubbery SMP modulus) and along the
 * austenite modulus E_A, by central differences of that formula, against
 * the API's gradient of the simulated max deflection: 1e-3 relative. */
static double hot_equilibrium(const smc_params *p)
{
    smc_section *s;
    smc_error e = {0, ""};
    cr_assert_eq(smc_section_alloc(p, &s, &e), SMC_OK);
    double EIA = smc_section_EI(s, SMC_MAT_SMA, p->sma.E_A_MPa), EIr = smc_section_EI(s, SMC_MAT_SMP, p->smp.E_r_MPa);
    smc_section_free(s);
    double k = EIA / (EIA + EIr) / p->sma.shape_set_radius_mm, L = p->geometry.length_mm;
    return (1 - cos(0.5 * k * L)) / k;
}

Test(api, gradient_matches_the_closed_form_hot_equilibrium, .timeout = 120)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    cr_assert_eq(smc_actuator_alloc_file("configs/paper.ini", &a, &e), SMC_OK);
    const char *keys[2] = {"smp.E_r_MPa", "sma.E_A_MPa"};
    double g[2];
    cr_assert_eq(smc_actuator_gradient(a, "max_deflection_mm", keys, 2, 0, 2, g, &e), SMC_OK, "%s", e.msg);
    for (int k = 0; k < 2; k++) {
        smc_params p = *smc_actuator_params(a), q = p;
        double x, h;
        smc_actuator_get(a, keys[k], &x, &e);
        h = 1e-4 * x;
        double *fp = k ? &p.sma.E_A_MPa : &p.smp.E_r_MPa, *fq = k ? &q.sma.E_A_MPa : &q.smp.E_r_MPa;
        *fp = x + h;
        *fq = x - h;
        double want = (hot_equilibrium(&p) - hot_equilibrium(&q)) / (2 * h);
        cr_log_info("d max / d %s: API %.6e, closed form %.6e mm/MPa (rel %.1e)", keys[k], g[k], want, fabs(g[k] / want - 1));
        cr_expect(fabs(g[k] - want) < 1e-3 * fabs(want));
    }
    const char *bad[1] = {"sma.wire_count"};
    cr_expect_eq(smc_actuator_gradient(a, "max_deflection_mm", bad, 1, 0, 1, g, &e), SMC_EINVAL);
    smc_actuator_free(a);
}

/* IDAS sensitivities against central differences of the simulated metric on
 * the self-accommodated strip: the max deflection (set at the hot
 * equilibrium, smooth) along E_r and E_A to 1e-3 (differences with 1e-3
 * and 1e-2 relative steps: the max moves only 2e-3 mm per 1e-3 of E_A, too
 * little above the integrator's noise); the settled deflection along E_r, which depends on when
 * the SMP froze, against a 1 % step (the integrator's event-location noise,
 * about 1e-4 mm, swamps smaller ones; the step's own O(h^2) error is about
 * 0.6 % here) to 2 %, and along the thickness (a twin key) likewise; and a
 * mixed call of a twin key, a key that goes by differences (the heating
 * time moves the drive's breakpoints) and a live one. */
static double metric_at(const smc_actuator *a, const char *metric, const char *key, double v)
{
    smc_actuator *b;
    smc_error e = {0, ""};
    double m = NAN;
    cr_assert_eq(smc_actuator_clone(a, &b, &e), SMC_OK);
    cr_assert_eq(smc_actuator_set(b, key, v, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_run(b, &e), SMC_OK, "%s", e.msg);
    smc_actuator_metric(b, metric, &m, &e);
    smc_actuator_free(b);
    return m;
}

static double central(const smc_actuator *a, const char *metric, const char *key, double rel)
{
    double x;
    smc_error e = {0, ""};
    smc_actuator_get(a, key, &x, &e);
    return (metric_at(a, metric, key, x * (1 + rel)) - metric_at(a, metric, key, x * (1 - rel))) / (2 * rel * x);
}

Test(api, sensitivities_agree_with_finite_differences, .timeout = 120)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    cr_assert_eq(smc_actuator_alloc_file("configs/paper-self-accommodated.ini", &a, &e), SMC_OK);
    const char *keys[2] = {"smp.E_r_MPa", "sma.E_A_MPa"}, *keys2[1] = {"geometry.thickness_mm"};
    double g[2], s[1];
    cr_assert_eq(smc_actuator_gradient(a, "max_deflection_mm", keys, 2, 0, 1, g, &e), SMC_OK, "%s", e.msg);
    for (int k = 0; k < 2; k++) {
        double fd = central(a, "max_deflection_mm", keys[k], k ? 1e-2 : 1e-3);
        cr_log_info("d max / d %s: sensitivity %.6e, differences %.6e (rel %.1e)", keys[k], g[k], fd, fabs(g[k] / fd - 1));
        cr_expect(fabs(g[k] - fd) < 1e-3 * fabs(fd));
    }
    cr_assert_eq(smc_actuator_gradient(a, "settled_deflection_mm", keys, 1, 0, 1, s, &e), SMC_OK, "%s", e.msg);
    double fd = central(a, "settled_deflection_mm", keys[0], 1e-2);
    cr_log_info("d settled / d E_r: sensitivity %.5f, 1 %% differences %.5f mm/MPa (rel %.1e)", s[0], fd, fabs(s[0] / fd - 1));
    cr_expect(fabs(s[0] - fd) < 2e-2 * fabs(fd));
    cr_assert_eq(smc_actuator_gradient(a, "settled_deflection_mm", keys2, 1, 0, 1, s, &e), SMC_OK, "%s", e.msg);
    fd = central(a, "settled_deflection_mm", keys2[0], 1e-2);
    cr_log_info("d settled / d thickness: sensitivity %.5f, 1 %% differences %.5f mm/mm (rel %.1e)", s[0], fd,
                fabs(s[0] / fd - 1));
    cr_expect(fabs(s[0] - fd) < 2e-2 * fabs(fd));
    const char *mixed[3] = {"geometry.thickness_mm", "protocol.heat_time_s", "smp.Tg_C"};
    double gm[3];
    cr_assert_eq(smc_actuator_gradient(a, "max_deflection_mm", mixed, 3, 0, 2, gm, &e), SMC_OK, "%s", e.msg);
    double fdt = central(a, "max_deflection_mm", mixed[0], 1e-3);
    cr_log_info("d max / d thickness %.5f (differences %.5f) mm/mm, d max / d heat time %.2e mm/s (differences), "
                "d max / d T_g %.3e mm/degC", gm[0], fdt, gm[1], gm[2]);
    cr_expect(fabs(gm[0] - fdt) < 1e-3 * fabs(fdt), "a twin key among the others");
    cr_expect(fabs(gm[1]) < 1e-3, "the hot equilibrium does not depend on how fast it was reached");
    cr_expect(fabs(gm[2]) < 1e-3, "nor on T_g");
    smc_actuator_free(a);
}

/* The optimiser example's gradient at its start (self-accommodated strip, 2
 * cycles): both metrics along the thickness against central differences.
 * Steps of 1 % and below meet the integrator's event-location noise (the
 * 0.5 % difference is 0.35 % off), so the reference is Richardson's
 * extrapolation of the 4 % and 2 % differences, (4 d_2 - d_4) / 3
 * (sensitivities within 9e-5 and 5e-5 of it); and the differences converge
 * to the sensitivity as h^2: their gaps to it at 4 % and 2 % in a ratio
 * near 4 (measured 3.6).  Along T_g the stroke moves at
 * the noise level: the sensitivity (-3.1e-4 mm/degC) and differences of 0.25
 * to 4 % (-6e-4 to +2.5e-4) only agree in being below 1e-3 mm/degC, against
 * 3.1 mm/mm along the thickness. */
static const char *const opt_metrics[2] = {"limit_stroke_mm", "settled_deflection_mm"};
static const char *const opt_keys[2] = {"geometry.thickness_mm", "smp.Tg_C"};

/* The sections the gradient checks against whole-run differences were
 * measured on: 20 + 24 midpoint layers.  On the shipped 2 + 4 gauss cells a
 * fibre is a quarter of the wire and whole-run differences carry event noise
 * of about 1e-3 relative (measured: d max / d offset at the top face 1.1e-3
 * off, d stroke / d thickness 1.5e-3 off the extrapolated differences, which
 * then converge only in a ratio of 1.4 instead of 4), which these checks of
 * the sensitivities cannot tell from an error. */
static void fine_sections(smc_actuator *a)
{
    smc_error e = {0, ""};
    cr_assert_eq(smc_actuator_set_text(a, "section.layer_rule", "midpoint", &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "section.sma_cells", 20, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "section.smp_thickness_cells", 24, &e), SMC_OK, "%s", e.msg);
}

/* The optimiser example's start: the self-accommodated strip, 2 cycles (on
 * fine_sections). */
static smc_actuator *optimiser_start(void)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    cr_assert_eq(smc_actuator_alloc_file("configs/paper-self-accommodated.ini", &a, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "protocol.cycles", 2, &e), SMC_OK, "%s", e.msg);
    fine_sections(a);
    return a;
}

Test(api, the_optimisers_gradient_agrees_with_extrapolated_differences, .timeout = 120)
{
    const char *const *metrics = opt_metrics, *const *keys = opt_keys;
    smc_actuator *a = optimiser_start();
    smc_error e = {0, ""};
    double g[4];
    cr_assert_eq(smc_actuator_gradients(a, metrics, 2, keys, 2, 0, 1, g, &e), SMC_OK, "%s", e.msg);
    for (int m = 0; m < 2; m++) {
        double d4 = central(a, metrics[m], keys[0], 0.04), d2 = central(a, metrics[m], keys[0], 0.02);
        double sens = g[m * 2], ref = (4 * d2 - d4) / 3, rate = (d4 - sens) / (d2 - sens);
        cr_log_info("d %s / d thickness: sensitivity %.6f, extrapolated differences %.6f mm/mm (rel %.1e; "
                    "gap to the sensitivity 4 %% : 2 %% = %.2f)", metrics[m], sens, ref, fabs(sens / ref - 1), rate);
        cr_expect(fabs(sens - ref) < 1e-3 * fabs(ref), "%s", metrics[m]);
        cr_expect(rate > 2.5 && rate < 6, "the differences converge as h^2 (ratio %.2f)", rate);
    }
    double fd = central(a, metrics[0], keys[1], 0.01);
    cr_log_info("d limit stroke / d T_g: sensitivity %.2e, 1 %% differences %.2e mm/degC", g[1], fd);
    cr_expect(fabs(g[1]) < 1e-3 && fabs(fd) < 1e-3, "both at the noise level");
    smc_actuator_free(a);
}

/* The sensitivities converge as the solver's tolerances tighten (rtol
 * 1e-6 .. 1e-9, atol 1e-2 rtol), as the state does: at large cj (small
 * steps) a sensitivity residual that is only right to O(cj h) shows here
 * first; one did (d limit stroke/d thickness 2.62 at 1e-7, -7.3e4 at 1e-8,
 * against 3.112).  Bound: 300 rtol relative to the 1e-9 value (the error
 * goes as the tolerance).  Measured (2 cycles): d limit stroke/d thickness
 * 3.1125065 / 3.1122167 / 3.1122189 / 3.1122201, i.e. 9.2e-5, 1.1e-6 and
 * 3.9e-7 relative; d settled/d thickness 3.9e-5, 1.3e-6, 2.3e-7.  The T_g
 * derivative, at the noise level by default (-3.1e-4 mm/degC), settles at
 * -4.7e-5 / -4.8e-5 at 1e-8 / 1e-9 (bound 10 %). */
Test(api, sensitivities_converge_as_the_tolerances_tighten, .timeout = 120)
{
    const char *const *metrics = opt_metrics, *const *keys = opt_keys;
    smc_actuator *a = optimiser_start();
    smc_error e = {0, ""};
    double g[4][4];
    for (int k = 0; k < 4; k++) {
        double rtol = pow(10.0, -6 - k);
        cr_assert_eq(smc_actuator_set(a, "solver.rtol", rtol, &e), SMC_OK, "%s", e.msg);
        cr_assert_eq(smc_actuator_set(a, "solver.atol", 1e-2 * rtol, &e), SMC_OK, "%s", e.msg);
        cr_assert_eq(smc_actuator_gradients(a, metrics, 2, keys, 2, 0, 1, g[k], &e), SMC_OK, "rtol %g: %s", rtol,
                     e.msg);
        cr_log_info("rtol %.0e: d stroke/d thickness %.7f, d settled/d thickness %.7f, d stroke/d T_g %.3e", rtol,
                    g[k][0], g[k][2], g[k][1]);
    }
    for (int m = 0; m < 4; m += 2) { /* the thickness derivatives of both metrics */
        double ref = g[3][m];
        for (int k = 0; k < 3; k++)
            cr_expect(fabs(g[k][m] - ref) < 300 * pow(10.0, -6 - k) * fabs(ref), "%s, rtol 1e-%d: %.7f against %.7f",
                      metrics[m / 2], 6 + k, g[k][m], ref);
        cr_expect(fabs(g[2][m] - ref) < fabs(g[0][m] - ref), "%s: no convergence", metrics[m / 2]);
    }
    cr_expect(fabs(g[2][1] - g[3][1]) < 0.1 * fabs(g[3][1]), "d stroke/d T_g settles: %.3e, %.3e", g[2][1], g[3][1]);
    smc_actuator_free(a);
}

/* The keys built into the model at allocation (geometry, wire layout) go
 * through twin models; against the same closed form, differenced with a
 * relative step of 1e-4: 1e-3 relative.  The closed form bends the section
 * about its mid-plane, so it holds only for a centred wire: the wire's
 * offset goes against central differences of the simulation (+-1e-3 mm;
 * steps of 1e-3 and 1e-4 mm agree to 2e-5) instead.  A_s and T_max do not enter the hot equilibrium: the
 * reverse transformation is complete there, and its completion resets the
 * fibres' xi and eps_t sensitivities to 0 (before that rule the sensitivity
 * along T_max carried 0.032 mm/degC through the hot plateau, against
 * differences of 2e-6).  Bound 1e-5 mm/degC: the closed form leaves out the
 * SMP's glassy fraction at T_max, whose T_max derivative differences put at
 * 2e-6 mm/degC. */
static double closed_form_derivative(const smc_params *p0, const char *key)
{
    const smc_param_info *pi = smc_param_find(key, NULL);
    smc_params p = *p0, q = *p0;
    double *fp = (double *)((char *)&p + pi->offset), *fq = (double *)((char *)&q + pi->offset);
    double h = *fp != 0 ? 1e-4 * fabs(*fp) : 1e-4;
    *fp += h;
    *fq -= h;
    return (hot_equilibrium(&p) - hot_equilibrium(&q)) / (2 * h);
}

Test(api, geometry_gradients_match_the_closed_form_hot_equilibrium, .timeout = 120)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    cr_assert_eq(smc_actuator_alloc_file("configs/paper.ini", &a, &e), SMC_OK);
    const char *keys[8] = {"geometry.thickness_mm", "geometry.width_mm",        "geometry.length_mm",
                           "sma.wire_diameter_mm",  "sma.wire_offset_z_mm",     "sma.shape_set_radius_mm",
                           "sma.As_C",              "protocol.T_max_C"};
    double g[8];
    cr_assert_eq(smc_actuator_gradient(a, "max_deflection_mm", keys, 8, 0, 2, g, &e), SMC_OK, "%s", e.msg);
    for (int k = 0; k < 6; k++) {
        const smc_param_info *pi = smc_param_find(keys[k], NULL);
        cr_expect_eq(smc_model_param_sens_kind(pi->offset), SMC_SENS_TWIN, "%s", keys[k]);
        double want = k == 4 ? (metric_at(a, "max_deflection_mm", keys[k], 1e-3) -
                                metric_at(a, "max_deflection_mm", keys[k], -1e-3)) / 2e-3
                             : closed_form_derivative(smc_actuator_params(a), keys[k]);
        cr_log_info("d max / d %s: API %.6e, reference %.6e (rel %.1e)", keys[k], g[k], want, fabs(g[k] / want - 1));
        cr_expect(fabs(g[k] - want) < 1e-3 * fabs(want), "%s", keys[k]);
    }
    cr_log_info("d max / d A_s %.2e, d max / d T_max %.2e mm/degC", g[6], g[7]);
    cr_expect(fabs(g[6]) < 1e-5 && fabs(g[7]) < 1e-5, "the completed transformation forgets A_s and T_max");
    smc_actuator_free(a);
}

/* With the measurement effect on (scale 1.5, lag 2 s, offset 0.3 mm) the
 * metrics are of the observed deflection; their sensitivities go through
 * the same linear chain: d max / d E_r against central differences (1e-3
 * relative step) to 1e-3 (before, the sensitivity was the true
 * deflection's, 1.5 times too small). */
Test(api, sensitivities_follow_the_measurement_chain, .timeout = 120)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    cr_assert_eq(smc_actuator_alloc_file("configs/paper-self-accommodated.ini", &a, &e), SMC_OK);
    cr_assert_eq(smc_actuator_set(a, "effects.measurement", 1, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "effects.measurement_scale", 1.5, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "effects.measurement_lag_s", 2, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "effects.measurement_offset_mm", 0.3, &e), SMC_OK, "%s", e.msg);
    const char *keys[1] = {"smp.E_r_MPa"};
    double g[1];
    cr_assert_eq(smc_actuator_gradient(a, "max_deflection_mm", keys, 1, 0, 1, g, &e), SMC_OK, "%s", e.msg);
    double fd = central(a, "max_deflection_mm", keys[0], 1e-3);
    cr_log_info("measured d max / d E_r: sensitivity %.6e, differences %.6e (rel %.1e)", g[0], fd, fabs(g[0] / fd - 1));
    cr_expect(fabs(g[0] - fd) < 1e-3 * fabs(fd));
    smc_actuator_free(a);
}

/* Edges of the twin path (paper strip, max deflection):
 *  - under self weight d max / d rho_SMP at 1.2 g/cm^3 against central
 *    differences (1e-3 relative step), 1e-3: a transforming fibre leaving
 *    its branch by rate reversal has a root in the rates; the jump once
 *    taken there left this 10 % off (-0.622 against -0.688);
 *  - at rho_SMP = 30, its upper bound, the +h twin is dropped: a one-sided
 *    difference, against the backward difference of the simulation (the
 *    weight is linear in the density) to 1e-3;
 *  - the wire touching the top face (offset 0.845 mm): the +h twin fails
 *    validation and is dropped; against the backward difference with a
 *    1e-3 mm step (whose O(h) error is about 1e-4 here) to 1e-3;
 *  - a key whose twins would change the fibre count goes by differences;
 *  - offsets a sensitivity cannot carry are refused with SMC_EINVAL. */
static double backward(const smc_actuator *a, const char *metric, const char *key, double h)
{
    double x;
    smc_error e = {0, ""};
    smc_actuator_get(a, key, &x, &e);
    return (metric_at(a, metric, key, x) - metric_at(a, metric, key, x - h)) / h;
}

/* d max / d key at key = v against a backward difference with step h, or
 * (h = 0) a central one with relative step 1e-3, to tol relative. */
static void max_gradient_vs(smc_actuator *a, const char *key, double v, double h, double tol, const char *what)
{
    smc_error e = {0, ""};
    double g;
    cr_assert_eq(smc_actuator_set(a, key, v, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_gradient(a, "max_deflection_mm", &key, 1, 0, 1, &g, &e), SMC_OK, "%s", e.msg);
    double want = h > 0 ? backward(a, "max_deflection_mm", key, h) : central(a, "max_deflection_mm", key, 1e-3);
    cr_log_info("%s: d max / d %s %.9e, differences %.9e (rel %.1e)", what, key, g, want, fabs(g / want - 1));
    cr_expect(fabs(g - want) <= tol * fabs(want), "%s", what);
}

Test(api, twin_keys_at_bounds_and_under_self_weight, .timeout = 120)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    cr_assert_eq(smc_actuator_alloc_file("configs/paper.ini", &a, &e), SMC_OK);
    fine_sections(a);
    /* a distributed load needs SMC_MIN_LOADED_ELEMENTS (16) elements; on
     * them the differences at the default rtol scatter by 2e-3 (event
     * location), hence rtol 1e-8 for this part */
    cr_assert_eq(smc_actuator_set(a, "beam.elements", 16, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "solver.rtol", 1e-8, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "solver.atol", 1e-10, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "effects.self_weight", 1, &e), SMC_OK, "%s", e.msg);
    max_gradient_vs(a, "smp.density_g_per_cm3", 1.2, 0, 1e-3, "self weight");
    max_gradient_vs(a, "smp.density_g_per_cm3", 30, 1e-2, 1e-3, "at the bound rho_SMP = 30");
    cr_assert_eq(smc_actuator_set(a, "effects.self_weight", 0, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "beam.elements", 2, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "solver.rtol", 1e-6, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "solver.atol", 1e-8, &e), SMC_OK, "%s", e.msg);
    max_gradient_vs(a, "sma.wire_offset_z_mm", 0.845, 1e-3, 1e-3, "wire at the top face");
    /* a step that changes the fibre count (a 0.4 mm wire on 0.1 mm wide SMP
     * cells: at 0.4 - h the cells beside it are no longer fully taken): the
     * twins cannot be built and the key goes by the differences of whole
     * runs, the computation central() makes here (measured 4e-9 apart: x +
     * h rounds differently; at 0.41 mm the sensitivity and these
     * differences part by 6e-5) */
    cr_assert_eq(smc_actuator_set(a, "section.smp_width_cells", 100, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_set(a, "sma.wire_offset_z_mm", 0, &e), SMC_OK, "%s", e.msg);
    max_gradient_vs(a, "sma.wire_diameter_mm", 0.4, 0, 1e-7, "fibre count changes with the step");
    const char *wd = "sma.wire_diameter_mm", *mx = "max_deflection_mm";
    int how = 0;
    double gw;
    cr_assert_eq(smc_actuator_gradients_how(a, &mx, 1, &wd, 1, 0, 1, &gw, &how, &e), SMC_OK, "%s", e.msg);
    cr_expect_eq(how, SMC_GRAD_DIFFERENCES, "twins that cannot be built are reported as differences");
    /* an integer key, a key no sensitivity carries, a key that does not exist */
    const char *bad[3] = {"sma.wire_count", "effects.measurement_scale", "sma.no_such_key"};
    const int bad_rc[3] = {SMC_EINVAL, SMC_EINVAL, SMC_EKEY};
    for (int k = 0; k < 3; k++) {
        cr_expect_eq(smc_actuator_run_sens(a, &bad[k], 1, &e), bad_rc[k], "%s: %s", bad[k], e.msg);
        cr_expect(strstr(e.msg, bad[k]), "the message names %s: %s", bad[k], e.msg);
    }
    smc_actuator_free(a);
}

/* Several metrics at once come from the same runs and equal one call per
 * metric (runs are deterministic: to the bit); a metric without derivative
 * is refused before any run. */
Test(api, gradients_of_several_metrics_equal_one_call_each, .timeout = 120)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    cr_assert_eq(smc_actuator_alloc_file("configs/paper.ini", &a, &e), SMC_OK);
    const char *metrics[2] = {"max_deflection_mm", "settled_deflection_mm"};
    const char *keys[3] = {"geometry.thickness_mm", "protocol.heat_time_s", "smp.E_r_MPa"};
    double both[6], one[3];
    cr_assert_eq(smc_actuator_gradients(a, metrics, 2, keys, 3, 0, 2, both, &e), SMC_OK, "%s", e.msg);
    for (int m = 0; m < 2; m++) {
        cr_assert_eq(smc_actuator_gradient(a, metrics[m], keys, 3, 0, 2, one, &e), SMC_OK, "%s", e.msg);
        for (int k = 0; k < 3; k++)
            cr_expect_eq(both[3 * m + k], one[k], "%s along %s", metrics[m], keys[k]);
    }
    /* how each key's derivative came about: a twin key and a law constant by
     * sensitivities, the drive's duration and the numerics by differences;
     * the same numbers as without the report */
    const char *keys4[4] = {"geometry.thickness_mm", "protocol.heat_time_s", "smp.E_r_MPa", "solver.rtol"};
    int how[4] = {0, 0, 0, 0};
    const int want_how[4] = {SMC_GRAD_SENSITIVITY, SMC_GRAD_DIFFERENCES, SMC_GRAD_SENSITIVITY, SMC_GRAD_DIFFERENCES};
    double g4[8];
    cr_assert_eq(smc_actuator_gradients_how(a, metrics, 2, keys4, 4, 0, 2, g4, how, &e), SMC_OK, "%s", e.msg);
    for (int k = 0; k < 4; k++) {
        cr_log_info("%s: %s", keys4[k], how[k] == SMC_GRAD_SENSITIVITY ? "sensitivity" : "differences");
        cr_expect_eq(how[k], want_how[k], "%s: how %d", keys4[k], how[k]);
    }
    for (int m = 0; m < 2; m++)
        for (int k = 0; k < 3; k++)
            cr_expect_eq(g4[4 * m + k], both[3 * m + k], "%s along %s with the report", metrics[m], keys4[k]);
    const char *bad[1] = {"wall_time_s"};
    cr_expect_eq(smc_actuator_gradients(a, bad, 1, keys, 3, 0, 1, both, &e), SMC_EINVAL);
    cr_expect(strstr(e.msg, "no derivative"), "%s", e.msg);
    smc_actuator_free(a);
}

/* One solve of p with samples every 0.5 s per cycle (240 per cycle), with
 * the sensitivity along the parameter at offset off (off = SIZE_MAX: none). */
static smc_trajectory *solve_p(smc_params p, size_t off)
{
    smc_error e = {0, ""};
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr = NULL;
    cr_assert_eq(smc_protocol_alloc(&p, &pr, &e), SMC_OK);
    cr_assert_eq(smc_model_alloc(&p, &m, &e), SMC_OK);
    smc_solve_opts o = {.samples = 240, .sens_offsets = off != SIZE_MAX ? &off : NULL, .nsens = off != SIZE_MAX};
    cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
    smc_model_free(m);
    smc_protocol_free(pr);
    return tr;
}

/* The worst |sensitivity - central difference| of the deflection over the
 * samples k0, k0 + dk, ... k1 along the parameter at offset off (step h),
 * and the largest |difference| there (logged per sample). */
static double sens_vs_differences(smc_params p, size_t off, double h, size_t k0, size_t k1, size_t dk,
                                  double *scale)
{
    smc_params a = p, b = p;
    *(double *)((char *)&a + off) += h;
    *(double *)((char *)&b + off) -= h;
    smc_trajectory *s = solve_p(p, off), *ta = solve_p(a, SIZE_MAX), *tb = solve_p(b, SIZE_MAX);
    double worst = 0;
    *scale = 0;
    for (size_t k = k0; k <= k1 && k < s->n; k += dk) {
        double fd = (ta->s[k].deflection_mm - tb->s[k].deflection_mm) / (2 * h), d = s->ddefl_dp[k];
        cr_log_info("  t = %.2f s: sensitivity %.5e, differences %.5e", s->s[k].t_s, d, fd);
        worst = fmax(worst, fabs(d - fd));
        *scale = fmax(*scale, fabs(fd));
    }
    smc_trajectory_free(s);
    smc_trajectory_free(ta);
    smc_trajectory_free(tb);
    return worst;
}

/* During the reverse transformation of the paper cycle (t = 32..38 s) the
 * deflection depends on A_s only through when each fibre entered its
 * branch: against central differences (+-0.05 degC), 1e-3 of the largest
 * (measured 1e-4 .. 5e-4). */
Test(api, sensitivities_follow_moving_transformation_onsets, .timeout = 60)
{
    smc_params p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load("configs/paper.ini", &p, &e), SMC_OK);
    double scale, worst = sens_vs_differences(p, offsetof(smc_params, sma.As_C), 0.05, 64, 76, 4, &scale);
    cr_expect(worst < 1e-3 * scale, "worst %.2e of %.2e mm/degC", worst, scale);
}

/* The drive and the thermal network through heat transfer (twin models
 * with their own drive): the experiment's current drive, on for 15 s, then
 * 60 s of cooling; the deflection over t = 15..25 s (the strip bends on
 * after the current stops and turns) along the current, the wire's
 * austenite resistivity and the top face's film coefficient, against
 * central differences (relative step 1e-3): 2e-3 of the largest (measured
 * 1.7e-5 .. 4.4e-4).  Left out: the snap flat at 26-28 s (0.35 mm to 0 in under
 * 2 s), where at t = 27.5 s the two differ by 1-4 %.
 * The forward-entry roots on cooling move by dtau/dI = 5.6 s/A; a cap on
 * |dtau/dp| once meant for grazing roots (|dtau/dp| above the band's
 * duration, units aside) dropped them and left d deflection / d I 3 % off. */
Test(api, sensitivities_of_the_drive_through_heat_transfer, .timeout = 120)
{
    smc_params p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load("configs/paper-experiment.ini", &p, &e), SMC_OK);
    /* the window above was chosen on the mechanical (square) section's timeline;
     * the round wire heats 27 % faster and snaps flat earlier */
    p.thermal.wire_section = SMC_WIRE_SECTION_MECHANICAL;
    p.protocol.heat_time_s = 15;
    p.protocol.cool_time_s = 60;
    const size_t off[3] = {offsetof(smc_params, protocol.current_A), offsetof(smc_params, thermal.resistivity_A_uohm_cm),
                           offsetof(smc_params, thermal.h_top_W_per_m2K)};
    for (int i = 0; i < 3; i++) {
        double x = *(const double *)((const char *)&p + off[i]), scale;
        cr_expect_eq(smc_model_param_sens_kind(off[i]), SMC_SENS_TWIN);
        double worst = sens_vs_differences(p, off[i], 1e-3 * x, 48, 80, 8, &scale);
        cr_log_info("%s: worst %.2e of %.2e", smc_param_by_offset(off[i])->key, worst, scale);
        cr_expect(worst < 2e-3 * scale, "%s: worst %.2e of %.2e", smc_param_by_offset(off[i])->key, worst, scale);
    }
}

/* The build tree make test runs from (make exports BUILD to the tests:
 * check-mem's is build-asan) and whether it is instrumented. */
static const char *build_dir(void)
{
    const char *b = getenv("BUILD");
    return b && *b ? b : "build";
}

static int sanitized(void)
{
    const char *f = getenv("CFLAGS");
    return f && strstr(f, "-fsanitize=address");
}

/* libsmc.so exports the API of include/smc and nothing else: every smc_
 * function in its dynamic symbol table is declared in a public header (the
 * user and advanced tiers; the private headers under src/ stay hidden, the
 * library being built with -fvisibility=hidden), and every function the
 * headers declare, but for their static inline helpers, is there: at most
 * 120 of them (103 at the header split of issue 20, from 244), and none of
 * the functions only the library calls (the model's root events and bands,
 * the Jacobian, the beam residual, the SMA law's rates). */
Test(api, the_shared_library_exports_exactly_the_public_headers, .timeout = 30)
{
    char dir[FX_DIR], cmd[2048], *out;
    fx_mkdtemp(dir);
    snprintf(cmd, sizeof cmd,
             "(nm -D --defined-only %s/libsmc.so | awk '$2 == \"T\" {print $3}' | grep '^smc_' | sort -u > %s/lib.txt && "
             "cat include/smc/*.h | grep -v 'static inline' | grep -oE '\\bsmc_[A-Za-z0-9_]+\\(' | tr -d '(' | "
             "sort -u > %s/api.txt && echo $(wc -l < %s/lib.txt) $(wc -l < %s/api.txt) && "
             "{ grep -xE 'smc_model_apply_roots|smc_model_band_time|smc_jac_add|smc_beam_residual|smc_sma_dxi_fwd' "
             "%s/lib.txt | sed 's/^/internal-only: /' || true; } && comm -3 %s/lib.txt %s/api.txt)",
             build_dir(), dir, dir, dir, dir, dir, dir, dir);
    cr_assert_eq(fx_shell(dir, cmd, &out), 0, "%s", out ? out : "");
    long exported = -1, public_n = -1;
    cr_assert_eq(sscanf(out, "%ld %ld", &exported, &public_n), 2, "%s", out);
    const char *rest = strchr(out, '\n');
    cr_log_info("%ld exported functions, %ld public", exported, public_n);
    cr_expect(public_n > 50, "the headers' functions were found: %s", out);
    cr_expect(exported <= 120, "libsmc.so exports %ld functions (at most 120)", exported);
    cr_expect(rest && !strstr(rest, "internal-only: "), "functions only the library calls are exported:\n%s",
              rest ? rest + 1 : out);
    cr_expect(rest && rest[1] == '\0', "exported but not public (left) or public but not exported (right):\n%s",
              rest ? rest + 1 : out);
    free(out);
    fx_rmtree(dir);
}

/* The version: smc_version() is the SMC_VERSION the program was compiled
 * against (one source, include/smc/version.h) and spells
 * MAJOR.MINOR.PATCH; and every public header compiles as C++ (its extern "C"
 * guards) in one translation unit that calls the library, which links (the
 * C++ compiler: skipped with a message when there is none; under ASan/UBSan
 * with the same instrumentation as the library). */
Test(api, the_version_and_the_headers_from_cpp, .timeout = 60)
{
    char want[64];
    snprintf(want, sizeof want, "%d.%d.%d", SMC_VERSION_MAJOR, SMC_VERSION_MINOR, SMC_VERSION_PATCH);
    cr_expect_str_eq(smc_version(), SMC_VERSION);
    cr_expect_str_eq(smc_version(), want);
    if (system("command -v c++ > /dev/null 2>&1") != 0) {
        cr_log_warn("no C++ compiler: the headers' extern \"C\" guards are not checked");
        return;
    }
    char dir[FX_DIR], cmd[2048], *out;
    fx_mkdtemp(dir);
    snprintf(cmd, sizeof cmd,
             "for h in include/smc/*.h; do echo \"#include \\\"smc/$(basename $h)\\\"\"; done > %s/all.cpp && "
             "printf '#include <cstdio>\\nint main() { std::printf(\"%%%%s\\\\n\", smc_version()); return 0; }\\n' >> %s/all.cpp && "
             "c++ -std=c++11 -Wall -Werror %s-Iinclude %s/all.cpp %s/libsmc.a $(pkg-config --libs gsl 2>/dev/null) "
             "-lsundials_idas -lsundials_nvecserial -lsundials_sunlinsolklu -lsundials_sunmatrixsparse -lklu -lgsl "
             "-lgslcblas -linih -lpthread -lm -o %s/all && %s/all",
             dir, dir, sanitized() ? "-fsanitize=address,undefined " : "", dir, build_dir(), dir, dir);
    int rc = fx_shell(dir, cmd, &out);
    cr_expect_eq(rc, 0, "C++ translation unit of every header: %s", out ? out : "");
    cr_expect(out && strstr(out, SMC_VERSION), "it ran: %s", out ? out : "");
    free(out);
    fx_rmtree(dir);
}

/* The optimiser example with a small budget: BFGS on thickness and T_g with
 * the API's gradients raises the limit-cycle stroke of the self-accommodated
 * strip from its start (the config's 2 mm, 44.59 degC: stroke 3.43 mm,
 * settled 14.4 mm, outside the 10 mm bound) by more than 0.5 mm and ends
 * inside the bound (quadratic penalty mu = 100 mm^-1: its slack is a few
 * hundredths of a mm). */
Test(api, the_optimiser_example_improves_the_stroke, .timeout = 180)
{
    char dir[FX_DIR], cmd[512], *out;
    fx_mkdtemp(dir);
    snprintf(cmd, sizeof cmd, "%s/optimise configs/paper-self-accommodated.ini 3 10", build_dir());
    cr_assert_eq(fx_shell(dir, cmd, &out), 0, "%s", out ? out : "");
    double th, tg, stroke, settled, bound, start;
    const char *r = strstr(out, "result:"), *first = strstr(out, "start:");
    cr_assert(r && first, "%s", out);
    cr_assert_eq(sscanf(r, "result: thickness %lf mm, T_g %lf degC -> limit-cycle stroke %lf mm, settled %lf mm (bound %lf)",
                        &th, &tg, &stroke, &settled, &bound), 5, "%s", r);
    cr_assert_eq(sscanf(first, "start: thickness %*f mm, T_g %*f degC -> limit-cycle stroke %lf", &start), 1);
    cr_log_info("optimiser: thickness %.4f mm, T_g %.3f degC, stroke %.4f mm (start %.4f), settled %.4f mm (bound %.1f)",
                th, tg, stroke, start, settled, bound);
    cr_expect(stroke > start + 0.5, "the stroke grows");
    cr_expect(settled <= bound + 0.05, "the bound holds to the penalty's slack");
    free(out);
    fx_rmtree(dir);
}

/* The Python example through ctypes: the paper's max deflection for one wire.
 * An instrumented library needs the sanitizer runtimes preloaded into
 * python3 (whose own allocations are not ours to leak-check). */
Test(api, the_python_ctypes_example_runs, .timeout = 120)
{
    char dir[FX_DIR], cmd[1024], *out;
    fx_mkdtemp(dir);
    snprintf(cmd, sizeof cmd, "%spython3 examples/ctypes_run.py %s/libsmc.so configs/paper.ini",
             sanitized() ? "LD_PRELOAD=$(cc -print-file-name=libasan.so):$(cc -print-file-name=libubsan.so) "
                           "ASAN_OPTIONS=detect_leaks=0 "
                         : "",
             build_dir());
    cr_assert_eq(fx_shell(dir, cmd, &out), 0, "%s", out ? out : "");
    cr_expect(strstr(out, "\n1,17.86"), "%s", out);
    cr_expect(strstr(out, "d max_deflection_mm / d smp.E_r_MPa = -1.41"), "%s", out);
    free(out);
    fx_rmtree(dir);
}

/* ---- the driver (smc/simulate.h) ---------------------------------------- */

TestSuite(simulate, .init = setup);

/* The pipeline the driver replaced, written out: drive, model, solve,
 * measurement chain, metrics. */
static smc_trajectory *pipeline_by_hand(const smc_params *p, const size_t *off, size_t ns, smc_metrics *mt)
{
    smc_error e = {0, ""};
    smc_protocol *pr;
    smc_model *m;
    smc_trajectory *tr;
    cr_assert_eq(smc_protocol_alloc(p, &pr, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_model_alloc(p, &m, &e), SMC_OK, "%s", e.msg);
    smc_solve_opts o = {.samples = (size_t)p->output.samples_per_cycle * (size_t)p->protocol.cycles,
                        .sens_offsets = off, .nsens = ns};
    cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_measurement_apply(p, tr, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_metrics_compute(tr, pr, p->cycles.periodic_tol_mm, mt, &e), SMC_OK, "%s", e.msg);
    smc_model_free(m);
    smc_protocol_free(pr);
    return tr;
}

/* "key": number of a summary.json (NAN when missing). */
static double json_number(const char *text, const char *key)
{
    char k[96];
    snprintf(k, sizeof k, "\"%s\": ", key);
    const char *at = text ? strstr(text, k) : NULL;
    return at ? strtod(at + strlen(k), NULL) : NAN;
}

/* smc_simulate on the paper's actuator gives what smc run writes in
 * summary.json (to its 9 digits), what the actuator's run gives, and, bit
 * for bit, what the pipeline it replaced gave (series and metrics); with the
 * measurement chain on too (applied after the solve now).  A NULL result
 * frees as nothing. */
Test(simulate, the_driver_equals_the_old_paths_and_the_cli, .timeout = 60)
{
    smc_result_free(NULL);
    smc_params p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load("configs/paper.ini", &p, &e), SMC_OK, "%s", e.msg);
    smc_result *r = NULL;
    cr_assert_eq(smc_simulate(&p, NULL, &r, &e), SMC_OK, "%s", e.msg);
    cr_assert(r && r->trajectory && r->protocol && r->own_protocol == r->protocol);
    char dir[FX_DIR], path[FX_PATH];
    fx_mkdtemp(dir);
    const char *args[] = {"run", "configs/paper.ini", "--out", dir, NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    snprintf(path, sizeof path, "%s/summary.json", dir);
    char *json = fx_slurp(path);
    const char *keys[3] = {"max_deflection_mm", "settled_deflection_mm", "limit_stroke_mm"};
    const double mine[3] = {r->metrics.max_deflection_mm, r->metrics.settled_deflection_mm, r->metrics.limit_stroke_mm};
    for (int k = 0; k < 3; k++) {
        char a[64], b[64];
        snprintf(a, sizeof a, "%.9g", mine[k]);
        snprintf(b, sizeof b, "%.9g", json_number(json, keys[k]));
        cr_log_info("%s: driver %s, smc run %s", keys[k], a, b);
        cr_expect_str_eq(a, b, "%s", keys[k]);
    }
    free(json);
    fx_rmtree(dir);
    smc_actuator *act;
    double v;
    cr_assert_eq(smc_actuator_alloc_file("configs/paper.ini", &act, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_run(act, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_actuator_metric(act, "max_deflection_mm", &v, &e), SMC_OK);
    cr_expect_eq(v, r->metrics.max_deflection_mm);
    smc_actuator_free(act);
    for (int chain = 0; chain < 2; chain++) {
        p.effects.measurement = chain;
        p.effects.measurement_lag_s = 2;
        p.effects.measurement_scale = 1.5;
        smc_result_free(r);
        cr_assert_eq(smc_simulate(&p, NULL, &r, &e), SMC_OK, "%s", e.msg);
        smc_metrics mt;
        smc_trajectory *tr = pipeline_by_hand(&p, NULL, 0, &mt);
        cr_assert_eq(tr->n, r->trajectory->n);
        for (size_t k = 0; k < tr->n; k++) {
            cr_expect_eq(tr->s[k].deflection_mm, r->trajectory->s[k].deflection_mm, "chain %d, sample %zu", chain, k);
            cr_expect_eq(tr->s[k].true_deflection_mm, r->trajectory->s[k].true_deflection_mm, "chain %d", chain);
        }
        cr_expect_eq(mt.max_deflection_mm, r->metrics.max_deflection_mm, "chain %d", chain);
        cr_expect_eq(mt.settled_deflection_mm, r->metrics.settled_deflection_mm, "chain %d", chain);
        cr_expect_eq(mt.limit_stroke_mm, r->metrics.limit_stroke_mm, "chain %d", chain);
        smc_metrics_clear(&mt);
        smc_trajectory_free(tr);
    }
    smc_result_free(r);
}

/* Sensitivities by registry key equal the solver's by offset, through the
 * measurement chain, bit for bit; a caller's drive is used and stays the
 * caller's; metrics off leaves them zero; bad keys are refused by name. */
Test(simulate, sensitivities_by_key_and_the_callers_drive, .timeout = 60)
{
    smc_params p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load("configs/paper.ini", &p, &e), SMC_OK, "%s", e.msg);
    p.effects.measurement = 1;
    p.effects.measurement_lag_s = 2;
    const char *keys[2] = {"smp.Tg_C", "geometry.thickness_mm"};
    const size_t off[2] = {offsetof(smc_params, smp.Tg_C), offsetof(smc_params, geometry.thickness_mm)};
    smc_protocol *pr;
    cr_assert_eq(smc_protocol_alloc(&p, &pr, &e), SMC_OK, "%s", e.msg);
    smc_sim_opts o = smc_sim_opts_default();
    o.sens_keys = keys;
    o.nsens = 2;
    o.protocol = pr;
    o.metrics = 0;
    smc_result *r = NULL;
    cr_assert_eq(smc_simulate(&p, &o, &r, &e), SMC_OK, "%s", e.msg);
    cr_expect(r->protocol == pr && !r->own_protocol && r->metrics.cycles == 0 && !r->metrics.cycle_max_mm);
    smc_metrics mt;
    smc_trajectory *tr = pipeline_by_hand(&p, off, 2, &mt);
    cr_assert_eq(r->trajectory->nsens, 2);
    for (size_t k = 0; k < 2 * tr->n; k++)
        cr_expect_eq(tr->ddefl_dp[k], r->trajectory->ddefl_dp[k], "entry %zu", k);
    smc_metrics_clear(&mt);
    smc_trajectory_free(tr);
    smc_result_free(r);
    smc_protocol_free(pr);
    const char *bad[3] = {"smp.no_such_key", "beam.elements", "solver.rtol"};
    const int want[3] = {SMC_EKEY, SMC_EINVAL, SMC_EINVAL};
    for (int k = 0; k < 3; k++) {
        o = smc_sim_opts_default();
        o.sens_keys = &bad[k];
        o.nsens = 1;
        r = (smc_result *)&o; /* overwritten: NULL on failure */
        cr_expect_eq(smc_simulate(&p, &o, &r, &e), want[k], "%s: %s", bad[k], e.msg);
        cr_expect(strstr(e.msg, bad[k]) && !r, "%s: %s", bad[k], e.msg);
    }
}
