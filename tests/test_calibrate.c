/* Calibration from characterisation tests (fit.h, instrument.h, calibrate.h,
 * smc calibrate, smc material --compare):
 *  - the generic fit: known parameters, bounds, parameters without effect;
 *  - synthetic data made by our own SMP and SMA laws (noise, seeded RNG) are
 *    recovered within 3 reported standard errors;
 *  - the shared MM4520 DMA data (log10 RMS of Reuss and Voigt) and the shared
 *    Flexinol 100/200 MPa isobaric cycles (fit, cross-prediction) -- the
 *    numbers are logged (criterion --verbose) and quoted in docs/calibration.md;
 *  - DSC tangent construction on peaks of known inflection points;
 *  - bad instrument files stop with FILE:LINE and the column, exit 2, and
 *    write nothing. */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>
#include <math.h>

#include "fixtures.h"
#include "smc/calibrate.h"
#include "smc/config.h"
#include "smc/fit.h"
#include "smc/diagnose.h"
#include "smc/instrument.h"
#include "smc/metrics.h"
#include "smc/sma.h"
#include "engine/sma_impl.h"
#include "smc/smp.h"
#include "engine/smp_impl.h"
#include "smc/sweep.h"

#define DMA_FILE "../shared/data/dma/mm4520_dma_q800_1Hz_3Cmin.csv"
#define ISO_100 "../shared/data/isobaric/flexinol_isobaric_100MPa.csv"
#define ISO_200 "../shared/data/isobaric/flexinol_isobaric_200MPa.csv"

static char dir[FX_DIR];
/* The library never touches GSL's error handler; a program (smc's main, this
 * test) switches the aborting default off. */
static void setup(void)
{
    gsl_set_error_handler_off();
    fx_mkdtemp(dir);
}
static void teardown(void) { fx_rmtree(dir); }
TestSuite(calibrate, .init = setup, .fini = teardown);

static const smc_cal_opts OPTS = {.starts = 4, .seed = 1};

/* Every fitted parameter of c within k standard errors of truth (registry keys). */
static void expect_recovered(const smc_calibration *c, const smc_params *truth, double k)
{
    for (size_t j = 0; j < c->npar; j++) {
        if (c->par[j].role != SMC_CAL_FREE)
            continue;
        double t = smc_param_get_number(truth, c->par[j].info), x = c->fit.x[j], se = c->fit.se[j];
        cr_log_info("%-20s true %-10.6g fit %-12.6g se %.3g (%.2f se)", c->par[j].key, t, x, se, fabs(x - t) / se);
        cr_expect(isfinite(se) && se > 0, "%s: no standard error (flags %d)", c->par[j].key, c->fit.flags[j]);
        cr_expect(fabs(x - t) <= k * se, "%s = %g, true %g: %.2f standard errors (%g) off", c->par[j].key, x, t,
                  fabs(x - t) / se, se);
    }
}

/* ---- the generic fit ------------------------------------------------------------- */

typedef struct expo {
    double t[40], y[40];
} expo;

/* y = A exp(-k t) + c; x = {A, k, c, unused} */
static int expo_residuals(const double *x, double *r, void *user)
{
    const expo *e = user;
    for (int i = 0; i < 40; i++)
        r[i] = x[0] * exp(-x[1] * e->t[i]) + x[2] - e->y[i];
    return SMC_OK;
}

static void make_expo(expo *e, double A, double k, double c, double noise)
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 7);
    for (int i = 0; i < 40; i++) {
        e->t[i] = 0.25 * i;
        e->y[i] = A * exp(-k * e->t[i]) + c + gsl_ran_gaussian(rng, noise);
    }
    gsl_rng_free(rng);
}

Test(calibrate, fit_recovers_exponential_within_standard_errors_and_flags_no_effect_parameter)
{
    expo e;
    make_expo(&e, 2.0, 0.7, 0.5, 0.01);
    smc_fit_param par[4] = {{"A", 1.0, 0.1, 10, 0, 1, 0, 0}, {"k", 0.3, 0.01, 5, 0, 0, 0, 0},
                            {"c", 0.0, -INFINITY, INFINITY, 0, 0, 0, 0}, {"unused", 1.0, 0, 2, 0, 0, 0, 0}};
    smc_fit_opts o = {.starts = 3, .seed = 1};
    smc_fit_result r;
    smc_error err = {0, ""};
    cr_assert_eq(smc_fit_run(par, 4, 40, expo_residuals, &e, &o, &r, &err), SMC_OK, "%s", err.msg);
    const double truth[3] = {2.0, 0.7, 0.5};
    for (int j = 0; j < 3; j++)
        cr_expect(fabs(r.x[j] - truth[j]) <= 3 * r.se[j], "%s = %g +- %g, true %g", par[j].name, r.x[j], r.se[j], truth[j]);
    cr_expect(fabs(r.rms - 0.01) < 0.004, "rms %g for noise 0.01", r.rms);
    cr_expect(r.flags[3] & SMC_FIT_NO_EFFECT, "a parameter the residuals ignore must be flagged");
    cr_expect_not(r.identifiable);
    cr_expect(fabs(r.corr[0 * 4 + 1]) <= 1.0 && r.corr[0] == 1.0);
    smc_fit_result_clear(&r);
}

/* The caller's Jacobian (smc_fit_opts.jacobian) for some columns, the rest
 * by differences: the same fit as differences alone (values to 1e-6 of
 * their standard error, standard errors to 1e-4 relative: the analytic
 * columns are exact, the differences' are good to about 1e-6), with fewer
 * residual calls; one that refuses every point falls back to differences
 * (the very same fit). */
typedef struct expo_counted {
    expo e;
    int calls, refuse;
} expo_counted;

static int expo_counted_residuals(const double *x, double *r, void *user)
{
    expo_counted *c = user;
    c->calls++;
    return expo_residuals(x, r, &c->e);
}

/* d r / d A and d r / d k only (c left to differences). */
static int expo_jacobian(const double *x, const int *want, int central, double *J, int *have, void *user)
{
    (void)central;
    const expo_counted *c = user;
    if (c->refuse)
        return SMC_ESOLVER;
    for (int i = 0; i < 40; i++) {
        double g = exp(-x[1] * c->e.t[i]);
        J[i * 4 + 0] = g;
        J[i * 4 + 1] = -x[0] * c->e.t[i] * g;
    }
    have[0] = want[0];
    have[1] = want[1];
    return SMC_OK;
}

Test(calibrate, fit_takes_the_callers_jacobian_columns_and_differences_for_the_rest)
{
    smc_fit_param par[4] = {{"A", 1.0, 0.1, 10, 0, 1, 0, 0}, {"k", 0.3, 0.01, 5, 0, 0, 0, 0},
                            {"c", 0.0, -INFINITY, INFINITY, 0, 0, 0, 0}, {"fixed", 1.0, 0, 2, 1, 0, 0, 0}};
    smc_fit_result r[3];
    int calls[3];
    smc_error err = {0, ""};
    for (int m = 0; m < 3; m++) {
        expo_counted c = {.refuse = m == 2};
        make_expo(&c.e, 2.0, 0.7, 0.5, 0.01);
        smc_fit_opts o = {.starts = 1, .seed = 1, .jacobian = m ? expo_jacobian : NULL};
        cr_assert_eq(smc_fit_run(par, 4, 40, expo_counted_residuals, &c, &o, &r[m], &err), SMC_OK, "%s", err.msg);
        calls[m] = c.calls;
    }
    for (int j = 0; j < 3; j++) {
        cr_log_info("%s: differences %.9g +- %.6g, with the Jacobian %.9g +- %.6g", par[j].name, r[0].x[j], r[0].se[j],
                    r[1].x[j], r[1].se[j]);
        cr_expect(fabs(r[1].x[j] - r[0].x[j]) < 1e-6 * r[0].se[j], "%s", par[j].name);
        cr_expect(fabs(r[1].se[j] / r[0].se[j] - 1) < 1e-4, "%s", par[j].name);
        cr_expect_eq(r[2].x[j], r[0].x[j], "a refusing Jacobian: differences, the same fit");
    }
    cr_log_info("residual calls: differences %d, with the Jacobian %d, refusing %d", calls[0], calls[1], calls[2]);
    cr_expect_lt(calls[1], calls[0]);
    cr_expect_eq(calls[2], calls[0]);
    for (int m = 0; m < 3; m++)
        smc_fit_result_clear(&r[m]);
}

Test(calibrate, fit_reports_a_parameter_pushed_onto_its_bound)
{
    expo e;
    make_expo(&e, 2.0, 0.7, 0.5, 0.001);
    smc_fit_param par[3] = {{"A", 1.0, 0.1, 10, 0, 1, 0, 0}, {"k", 0.3, 0.01, 0.5, 0, 0, 0, 0},
                            {"c", 0.0, -1, 1, 0, 0, 0, 0}}; /* true k = 0.7 lies above the bound */
    smc_fit_opts o = {.starts = 2, .seed = 1};
    smc_fit_result r;
    smc_error err = {0, ""};
    cr_assert_eq(smc_fit_run(par, 3, 40, expo_residuals, &e, &o, &r, &err), SMC_OK, "%s", err.msg);
    cr_expect(r.flags[1] & SMC_FIT_AT_BOUND, "k = %g should sit on its bound 0.5 (flags %d)", r.x[1], r.flags[1]);
    cr_expect(isnan(r.se[1]));
    cr_expect(r.x[1] <= 0.5);
    smc_fit_result_clear(&r);
}

Test(calibrate, fit_refuses_fewer_points_than_free_parameters)
{
    expo e;
    make_expo(&e, 2.0, 0.7, 0.5, 0.0);
    smc_fit_param par[3] = {{"A", 1.0, 0.1, 10, 0, 0, 0, 0}, {"k", 0.3, 0.01, 5, 0, 0, 0, 0}, {"c", 0, -1, 1, 0, 0, 0, 0}};
    smc_fit_opts o = {.starts = 1, .seed = 1};
    smc_fit_result r;
    smc_error err = {0, ""};
    cr_expect_eq(smc_fit_run(par, 3, 3, expo_residuals, &e, &o, &r, &err), SMC_EINVAL);
    cr_expect(strstr(err.msg, "3 data points for 3 fitted parameters"), "%s", err.msg);
    smc_fit_result_clear(&r);
}

/* ---- SMP: synthetic DMA ------------------------------------------------------------ */

/* A DMA sweep of our law on [T_l, T_h] with log10-normal noise and a tan
 * delta parabola peaking at T_g. */
static void write_dma(const smc_smp_params *q, double noise, const char *name, char path[FX_PATH])
{
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, 42);
    snprintf(path, FX_PATH, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    cr_assert(f);
    fprintf(f, "time_min,temperature_C,storage_modulus_MPa,tan_delta\n");
    for (int i = 0; i <= 240; i++) {
        double T = q->Tl_C + (q->Th_C - q->Tl_C) * i / 240.0;
        double E = smc_smp_modulus(q, smc_smp_zeta(q, T)) * pow(10.0, gsl_ran_gaussian(rng, noise));
        fprintf(f, "%.6f,%.12g,%.12g,%.12g\n", 0.2 * i, T, E, fmax(0.02, 0.5 - 4e-4 * (T - q->Tg_C) * (T - q->Tg_C)));
    }
    fclose(f);
    gsl_rng_free(rng);
}

static void recover_smp(int mixture)
{
    smc_params truth, base;
    smc_params_default(&truth);
    smc_params_default(&base);
    truth.smp = (smc_smp_params){.mixture = mixture, .E_g_MPa = 2000, .E_r_MPa = 8, .Tg_C = 45, .u_per_C = 0.12,
                                 .v_per_C = 0.1, .Th_C = 110, .Tl_C = 0, .density_g_per_cm3 = 1.2};
    char path[FX_PATH];
    write_dma(&truth.smp, 0.01, "synthetic_dma.csv", path);
    smc_dma d;
    smc_calibration c;
    smc_error err = {0, ""};
    cr_assert_eq(smc_dma_read(path, &d, &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_calibrate_smp(&base, &d, mixture, &OPTS, &c, &err), SMC_OK, "%s", err.msg);
    cr_log_info("synthetic DMA (%s): rms %.5f log10 for noise 0.01", mixture ? "voigt" : "reuss", c.fit.rms);
    cr_expect(fabs(c.fit.rms - 0.01) < 0.002, "rms %g for noise 0.01", c.fit.rms);
    cr_expect(c.fit.identifiable);
    cr_expect(fabs(c.params.smp.Tg_C - 45) < 1e-3, "T_g from the tan delta peak: %g", c.params.smp.Tg_C);
    expect_recovered(&c, &truth, 3.0);
    smc_calibration_clear(&c);
    smc_dma_clear(&d);
}

Test(calibrate, smp_fit_recovers_synthetic_reuss_law_within_standard_errors)
{
    recover_smp(SMC_MIX_REUSS);
}

Test(calibrate, smp_fit_recovers_synthetic_voigt_law_within_standard_errors)
{
    recover_smp(SMC_MIX_VOIGT);
}

Test(calibrate, smp_fit_reports_u_and_Tg_as_not_identifiable_together)
{
    smc_params base;
    smc_params_default(&base);
    smc_dma d;
    smc_calibration c;
    smc_error err = {0, ""};
    const char *free_tg[] = {"smp.Tg_C"};
    smc_cal_opts o = OPTS;
    o.free_keys = free_tg;
    o.nfree = 1;
    cr_assert_eq(smc_dma_read(DMA_FILE, &d, &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_calibrate_smp(&base, &d, SMC_MIX_REUSS, &o, &c, &err), SMC_OK, "%s", err.msg);
    cr_log_info("u and T_g both free: cond(J^T J) = %.3g", c.fit.cond);
    cr_expect_not(c.fit.identifiable);
    cr_expect(c.fit.cond > 1e10, "cond %g", c.fit.cond);
    cr_expect(c.fit.flags[0] & SMC_FIT_UNDETERMINED, "smp.u_per_C flags %d", c.fit.flags[0]);
    cr_expect(c.fit.flags[2] & SMC_FIT_UNDETERMINED, "smp.Tg_C flags %d", c.fit.flags[2]);
    smc_calibration_clear(&c);
    smc_dma_clear(&d);
}

/* ---- SMP: the shared MM4520 DMA ------------------------------------------------------- */

Test(calibrate, shared_mm4520_dma_reuss_and_voigt_log10_rms)
{
    smc_params base;
    smc_params_default(&base);
    smc_dma d;
    smc_calibration c[2];
    smc_error err = {0, ""};
    double Tp, peak;
    cr_assert_eq(smc_dma_read(DMA_FILE, &d, &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_dma_tan_delta_peak(&d, &Tp, &peak, &err), SMC_OK);
    cr_log_info("MM4520: tan delta peak %.4f at %.3f degC", peak, Tp);
    cr_expect(fabs(Tp - 51.2) < 0.3 && fabs(peak - 0.53) < 0.01, "peak %g at %g (data README: 0.53 at 51.2)", peak, Tp);
    for (int k = 0; k < 2; k++) {
        cr_assert_eq(smc_calibrate_smp(&base, &d, k, &OPTS, &c[k], &err), SMC_OK, "%s", err.msg);
        const smc_smp_params *q = &c[k].params.smp;
        cr_log_info("MM4520 %s: rms %.5f log10, u %.5g v %.5g E_g %.5g E_r %.5g MPa, cond %.3g", k ? "voigt" : "reuss",
                    c[k].fit.rms, q->u_per_C, q->v_per_C, q->E_g_MPa, q->E_r_MPa, c[k].fit.cond);
        cr_expect(c[k].fit.rms < 0.07, "rms %g log10", c[k].fit.rms);
        cr_expect(c[k].fit.identifiable);
    }
    /* in [T_l, T_h] both mixtures are Moebius functions of exp(2 v T) with the
     * same end values: the same curve family, so the same optimum */
    cr_expect(fabs(c[0].fit.rms - c[1].fit.rms) < 1e-6, "reuss %g vs voigt %g", c[0].fit.rms, c[1].fit.rms);
    cr_expect(fabs(c[0].params.smp.v_per_C - c[1].params.smp.v_per_C) < 1e-5);
    cr_expect(c[0].params.smp.u_per_C > 1.5 * c[1].params.smp.u_per_C, "the mixtures differ in zeta_g (u)");
    for (int k = 0; k < 2; k++)
        smc_calibration_clear(&c[k]);
    smc_dma_clear(&d);
}

/* ---- SMA: synthetic isobaric cycles -------------------------------------------------- */

/* Heat 20 -> 130 -> 20 degC in 0.5 degC steps at stress, our law plus noise. */
static void write_isobaric(const smc_sma_params *a, double stress, double noise, unsigned long seed,
                           const char *name, char path[FX_PATH])
{
    enum { N = 441 };
    double T[N], e[N];
    smc_error err = {0, ""};
    for (int i = 0; i < N; i++)
        T[i] = i <= 220 ? 20 + 0.5 * i : 130 - 0.5 * (i - 220);
    cr_assert_eq(smc_isobaric_simulate(a, stress, T, N, 1, e, &err), SMC_OK, "%s", err.msg);
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, seed);
    snprintf(path, FX_PATH, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    cr_assert(f);
    fprintf(f, "temperature_C,strain,stress_MPa\n");
    for (int i = 0; i < N; i++)
        fprintf(f, "%.6f,%.10g,%.6f\n", T[i], e[i] + gsl_ran_gaussian(rng, noise), stress);
    fclose(f);
    gsl_rng_free(rng);
}

Test(calibrate, sma_fit_recovers_synthetic_law_at_two_stresses_within_standard_errors)
{
    smc_params truth, base;
    smc_params_default(&truth);
    smc_params_default(&base);
    smc_sma_params *a = &truth.sma;
    a->H_model = SMC_H_STRESS;
    a->Ms_C = 70, a->Mf_C = 55, a->As_C = 65, a->Af_C = 85, a->CM_MPa_per_C = 8, a->CA_MPa_per_C = 9;
    /* exponents >= 1: a sharp band onset.  Below 1 the onset is soft (dxi/dT -> 0
     * at M_s) and the data fix it only to the noise level: M_s and n1 then trade
     * off along a curved valley a local standard error cannot show (docs/calibration.md). */
    a->H_sat = 0.045, a->k_t_per_MPa = 0.02, a->n1 = 1.2, a->n2 = 2.0, a->n3 = 1.5, a->n4 = 3.0;
    char p1[FX_PATH], p2[FX_PATH];
    write_isobaric(a, 50, 2e-4, 1, "iso50.csv", p1);
    write_isobaric(a, 150, 2e-4, 2, "iso150.csv", p2);
    smc_isobaric s[2];
    smc_calibration c;
    smc_error err = {0, ""};
    cr_assert_eq(smc_isobaric_read(p1, &s[0], &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_isobaric_read(p2, &s[1], &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_calibrate_sma(&base, s, 2, NULL, &OPTS, &c, &err), SMC_OK, "%s", err.msg);
    cr_log_info("synthetic isobaric: rms %.3g strain for noise 2e-4, cond %.3g", c.fit.rms, c.fit.cond);
    cr_expect(fabs(c.fit.rms - 2e-4) < 3e-5, "rms %g for noise 2e-4", c.fit.rms);
    cr_expect(c.params.sma.H_model == SMC_H_STRESS && c.note[0], "two stress levels: H_cur(sigma), said so");
    cr_expect(c.fit.identifiable, "flags or cond %g", c.fit.cond);
    expect_recovered(&c, &truth, 3.0);
    smc_calibration_clear(&c);
    smc_isobaric_clear(&s[0]);
    smc_isobaric_clear(&s[1]);
}

/* ---- SMA: a varying stress (bias spring) ------------------------------------------------ */

/* The law of the two-stress test above at one level: C_M, C_A and k_t are
 * held at the base, so truth and base share them. */
static void bias_truth(smc_params *truth)
{
    smc_params_default(truth);
    smc_sma_params *a = &truth->sma;
    a->H_model = SMC_H_STRESS;
    a->Ms_C = 70, a->Mf_C = 55, a->As_C = 65, a->Af_C = 85, a->CM_MPa_per_C = 8, a->CA_MPa_per_C = 9;
    a->H_sat = 0.045, a->k_t_per_MPa = 0.02, a->n1 = 1.2, a->n2 = 2.0, a->n3 = 1.5, a->n4 = 3.0;
}

#define BIAS_SIGMA0_MPa 36.55/* spring preload */
#define BIAS_K_MPa 945.0     /* spring rate per unit wire strain: 37 -> 66 MPa over the cycle */

/* The wire's stress under the spring sigma = sigma0 + k eps from state *s
 * at T (damped fixed point on our material-point law); *s advances. */
static double spring_step(const smc_sma_params *a, smc_sma_state *s, double T, double sigma, double *eps)
{
    smc_sma_result r = {0};
    smc_sma_state c = *s;
    smc_error err = {0, ""};
    for (int it = 0; it < 2000; it++) {
        c = *s;
        cr_assert_eq(smc_sma_update_stress(a, &c, sigma, 0.0, T, &r, &err), SMC_OK, "%s", err.msg);
        double next = 0.5 * sigma + 0.5 * (BIAS_SIGMA0_MPa + BIAS_K_MPa * r.eps);
        if (fabs(next - sigma) < 1e-11)
            break;
        sigma = next;
    }
    *s = c;
    *eps = r.eps;
    return sigma;
}

/* A bias-spring thermal cycle: heat 20 -> 130 -> 20 degC in 0.5 degC steps,
 * the second of two from oriented martensite (the wire as the spring's own
 * cooling leaves it); each row's stress solved from the spring by
 * smc_sma_update_stress itself (not the calibration's path model); the
 * strain from the hottest row plus noise (seeded); the stress column exact. */
static void write_bias_spring(const smc_sma_params *a, double noise, unsigned long seed, char path[FX_PATH])
{
    enum { N = 441 };
    double T[N], e[N], sig[N], sigma = BIAS_SIGMA0_MPa;
    for (int it = 0; it < 200; it++) /* the start: sigma = sigma0 + k (S_M sigma + H_cur(sigma)) */
        sigma = BIAS_SIGMA0_MPa + BIAS_K_MPa * (smc_sma_compliance(a, 1.0) * sigma + smc_sma_hcur(a, sigma));
    smc_sma_state s = {1.0, smc_sma_hcur(a, sigma)};
    size_t hot = 0;
    for (int pass = 0; pass < 2; pass++)
        for (int i = 0; i < N; i++) {
            T[i] = i <= 220 ? 20 + 0.5 * i : 130 - 0.5 * (i - 220);
            sig[i] = sigma = spring_step(a, &s, T[i], sigma, &e[i]);
            hot = T[i] > T[hot] ? (size_t)i : hot;
        }
    gsl_rng *rng = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(rng, seed);
    snprintf(path, FX_PATH, "%s/bias%lu.csv", dir, seed);
    FILE *f = fopen(path, "w");
    cr_assert(f);
    fprintf(f, "temperature_C,strain,stress_MPa\n");
    for (int i = 0; i < N; i++)
        fprintf(f, "%.6f,%.10g,%.10g\n", T[i], e[i] - e[hot] + gsl_ran_gaussian(rng, noise), sig[i]);
    fclose(f);
    gsl_rng_free(rng);
}

/* How far a fit is from the truth: the worst band edge (degC), H_sat and
 * exponent (relative), and the free parameters within 3 standard errors. */
typedef struct recovery {
    double rms, band_C, hsat_rel, n_rel;
    int within_3se, nfree;
} recovery;

static recovery recovery_of(const smc_calibration *c, const smc_params *truth)
{
    const smc_sma_params *f = &c->params.sma, *t = &truth->sma;
    recovery r = {c->fit.rms, 0, fabs(f->H_sat / t->H_sat - 1), 0, 0, 0};
    r.band_C = fmax(fmax(fabs(f->Ms_C - t->Ms_C), fabs(f->Mf_C - t->Mf_C)), fmax(fabs(f->As_C - t->As_C), fabs(f->Af_C - t->Af_C)));
    const double n[4][2] = {{f->n1, t->n1}, {f->n2, t->n2}, {f->n3, t->n3}, {f->n4, t->n4}};
    for (int q = 0; q < 4; q++)
        r.n_rel = fmax(r.n_rel, fabs(n[q][0] / n[q][1] - 1));
    for (size_t j = 0; j < c->npar; j++)
        if (c->par[j].role == SMC_CAL_FREE) {
            r.nfree++;
            r.within_3se += fabs(c->fit.x[j] - smc_param_get_number(truth, c->par[j].info)) <= 3 * c->fit.se[j];
        }
    return r;
}

/* Tolerances, measured over seeds 1..20 (noise 2e-4): followed, the worst
 * band edge was 0.38 degC, H_sat 1.0e-3, an exponent 0.33 (relative), the
 * RMS 1.90-2.09e-4; at the mean stress 1.74-1.90 degC and +2.2-2.3 % at
 * the same RMS (to 1 %): the constant assumption hides a wrong law. */
#define BIAS_BAND_TOL_C 0.5
#define BIAS_HSAT_TOL 2e-3
#define BIAS_N_TOL 0.5

/* One seeded run: the fit along the stress column and at its mean stress. */
static void bias_fit(const smc_params *truth, unsigned long seed, recovery *follow, recovery *mean)
{
    char path[FX_PATH];
    write_bias_spring(&truth->sma, 2e-4, seed, path);
    smc_isobaric s, m;
    smc_calibration c;
    smc_isobaric_cmp k;
    smc_error err = {0, ""};
    cr_assert_eq(smc_isobaric_read(path, &s, &err), SMC_OK, "%s", err.msg);
    cr_expect(s.stress_followed, "a %g -> %g MPa stress is followed", s.stress_min_MPa, s.stress_max_MPa);
    cr_expect(fabs(s.stress_min_MPa - 37) < 0.5 && fabs(s.stress_max_MPa - 66) < 0.5, "%g-%g MPa", s.stress_min_MPa,
              s.stress_max_MPa);
    cr_assert_eq(smc_calibrate_sma(truth, &s, 1, NULL, &OPTS, &c, &err), SMC_OK, "%s", err.msg);
    *follow = recovery_of(&c, truth);
    cr_assert_eq(smc_isobaric_compare_test(&truth->sma, &s, &k, &err), SMC_OK, "%s", err.msg);
    cr_expect(c.fit.rms <= k.rms_strain, "seed %lu: the fit (rms %g) stops short of the true law's %g", seed, c.fit.rms,
              k.rms_strain);
    smc_calibration_clear(&c);
    m = s;
    m.stress_followed = 0; /* the constant-stress assumption */
    cr_assert_eq(smc_calibrate_sma(truth, &m, 1, NULL, &OPTS, &c, &err), SMC_OK, "%s", err.msg);
    *mean = recovery_of(&c, truth);
    smc_calibration_clear(&c);
    smc_isobaric_clear(&s);
}

/* Ten bias-spring runs (37 -> 66 MPa) of a known law: the loader follows
 * their stress, the fit along it recovers the law to the measured
 * tolerances at the noise level, and the same data at their mean stress
 * (the constant-stress assumption) fit as closely with band edges and H_sat
 * several tolerances off. */
Test(calibrate, sma_fit_follows_a_varying_stress_and_recovers_the_law_the_constant_assumption_does_not, .timeout = 60)
{
    smc_params truth;
    bias_truth(&truth);
    int within = 0, nfree = 0;
    for (unsigned long seed = 1; seed <= 10; seed++) {
        recovery f, m;
        bias_fit(&truth, seed, &f, &m);
        cr_log_info("seed %2lu followed: rms %.3g band %.3f degC H_sat %.1e n %.3f (%d/%d within 3 se) | at the mean: "
                    "rms %.3g band %.3f degC H_sat %+.1f %%", seed, f.rms, f.band_C, f.hsat_rel, f.n_rel, f.within_3se,
                    f.nfree, m.rms, m.band_C, 100 * m.hsat_rel);
        cr_expect(fabs(f.rms - 2e-4) < 3e-5, "seed %lu: rms %g for noise 2e-4", seed, f.rms);
        cr_expect(f.band_C < BIAS_BAND_TOL_C && f.hsat_rel < BIAS_HSAT_TOL && f.n_rel < BIAS_N_TOL,
                  "seed %lu: band %g degC, H_sat %g, n %g", seed, f.band_C, f.hsat_rel, f.n_rel);
        cr_expect(m.band_C > 3 * BIAS_BAND_TOL_C && m.hsat_rel > 5 * BIAS_HSAT_TOL,
                  "seed %lu: at the mean stress band %g degC, H_sat %g", seed, m.band_C, m.hsat_rel);
        within += f.within_3se;
        nfree += f.nfree;
    }
    /* linearised errors understate the curved (M_s, n1, n2) valley */
    cr_log_info("followed: %d of %d fitted values within 3 standard errors", within, nfree);
    cr_expect(within >= 0.9 * nfree, "%d of %d within 3 se", within, nfree);
}

/* A constant stress path is the constant-stress model to round-off, and
 * the shared dead-weight runs (stress noise of 21 MPa peak to peak) are not
 * followed: their calibration is the one before the feature. */
Test(calibrate, constant_stress_path_is_the_constant_model_and_dead_weight_runs_are_not_followed)
{
    smc_params p;
    bias_truth(&p);
    smc_isobaric s[2];
    smc_error err = {0, ""};
    cr_assert_eq(smc_isobaric_read(ISO_100, &s[0], &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_isobaric_read(ISO_200, &s[1], &err), SMC_OK, "%s", err.msg);
    for (int j = 0; j < 2; j++) {
        cr_log_info("%s: stress %.2f-%.2f MPa, followed %d", s[j].path, s[j].stress_min_MPa, s[j].stress_max_MPa,
                    s[j].stress_followed);
        cr_expect_not(s[j].stress_followed, "%s: a dead weight's noise is not a varying stress", s[j].path);
        cr_expect(s[j].stress_max_MPa - s[j].stress_min_MPa > SMC_ISOBARIC_VARYING_MPa, "the raw column's noise spans more");
    }
    size_t n = s[0].n;
    double *sig = malloc(n * sizeof *sig), *a = malloc(n * sizeof *a), *b = malloc(n * sizeof *b);
    cr_assert(sig && a && b);
    for (size_t i = 0; i < n; i++)
        sig[i] = s[0].stress_mean_MPa;
    cr_assert_eq(smc_isobaric_simulate(&p.sma, s[0].stress_mean_MPa, s[0].T_C, n, s[0].heating_first, a, &err), SMC_OK);
    cr_assert_eq(smc_isobaric_simulate_path(&p.sma, sig, s[0].T_C, n, s[0].heating_first, b, &err), SMC_OK);
    double worst = 0;
    for (size_t i = 0; i < n; i++)
        worst = fmax(worst, fabs(a[i] - b[i]));
    cr_log_info("constant path vs constant model: %.3g strain at most", worst);
    cr_expect(worst <= 1e-12, "a constant path differs by %g", worst);
    free(sig);
    free(a);
    free(b);
    smc_isobaric_clear(&s[0]);
    smc_isobaric_clear(&s[1]);
}

/* ---- SMA: the shared Flexinol cycles, fit and cross-prediction --------------------------- */

static void log_cmp(const char *what, const smc_isobaric_cmp *k)
{
    cr_log_info("%s: strain rms %.3g; tangent temperatures model - measured: M_s %+.2f M_f %+.2f A_s %+.2f A_f %+.2f "
                "degC", what, k->rms_strain, k->model.Ms_C - k->measured.Ms_C, k->model.Mf_C - k->measured.Mf_C,
                k->model.As_C - k->measured.As_C, k->model.Af_C - k->measured.Af_C);
}

static double max_temp_error(const smc_isobaric_cmp *k)
{
    return fmax(fmax(fabs(k->model.Ms_C - k->measured.Ms_C), fabs(k->model.Mf_C - k->measured.Mf_C)),
                fmax(fabs(k->model.As_C - k->measured.As_C), fabs(k->model.Af_C - k->measured.Af_C)));
}

Test(calibrate, shared_flexinol_isobaric_fit_and_cross_prediction_100_200MPa, .timeout = 30)
{
    const smc_cal_opts o8 = {.starts = 8, .seed = 1}; /* the command's default */
    smc_params base;
    smc_params_default(&base);
    smc_isobaric s[2];
    smc_calibration both, one[2];
    smc_isobaric_cmp k;
    smc_error err = {0, ""};
    cr_assert_eq(smc_isobaric_read(ISO_100, &s[0], &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_isobaric_read(ISO_200, &s[1], &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_calibrate_sma(&base, s, 2, NULL, &o8, &both, &err), SMC_OK, "%s", err.msg);
    cr_log_info("Flexinol 100+200 MPa: strain rms %.3g", both.fit.rms);
    cr_expect(both.fit.rms < 1e-3, "rms %g", both.fit.rms);
    for (int j = 0; j < 2; j++) {
        cr_assert_eq(smc_isobaric_compare(&both.params.sma, s[j].stress_mean_MPa, &s[j], &k, &err), SMC_OK, "%s", err.msg);
        log_cmp(j ? "  200 MPa in the joint fit" : "  100 MPa in the joint fit", &k);
        cr_expect(max_temp_error(&k) < 2.5, "tangent temperatures of the joint fit off by %g degC", max_temp_error(&k));
    }
    for (int j = 0; j < 2; j++) { /* fit one stress level, predict the other */
        cr_assert_eq(smc_calibrate_sma(&base, &s[j], 1, NULL, &o8, &one[j], &err), SMC_OK, "%s", err.msg);
        cr_assert_eq(smc_isobaric_compare(&one[j].params.sma, s[1 - j].stress_mean_MPa, &s[1 - j], &k, &err), SMC_OK,
                     "%s", err.msg);
        log_cmp(j ? "fit 200 MPa, predict 100 MPa" : "fit 100 MPa, predict 200 MPa", &k);
        cr_expect(one[j].fit.rms < 1e-3, "own rms %g", one[j].fit.rms);
        cr_expect(k.rms_strain < 5e-3 && max_temp_error(&k) < 6.0, "cross-prediction rms %g, temperatures %g degC",
                  k.rms_strain, max_temp_error(&k));
        smc_calibration_clear(&one[j]);
    }
    smc_calibration_clear(&both);
    smc_isobaric_clear(&s[0]);
    smc_isobaric_clear(&s[1]);
}

/* ---- DSC -------------------------------------------------------------------------------- */

/* Heat 20 -> 120 and cool back in 0.25 degC steps; a sloped baseline, an
 * endothermic Gaussian on heating (mean 80, sd 4) and an exothermic one of
 * the other sign on cooling (60, 3).  The tangent at a Gaussian's inflection
 * meets the baseline at mean -+ 2 sd. */
static void write_dsc(const char *name, int with_heating_col, char path[FX_PATH])
{
    snprintf(path, FX_PATH, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    cr_assert(f);
    fprintf(f, "time_s,temperature_C,heat_flow_W_per_g%s\n", with_heating_col ? ",heating" : "");
    for (int i = 0; i <= 800; i++) {
        int heat = i <= 400;
        double T = heat ? 20 + 0.25 * i : 120 - 0.25 * (i - 400);
        double q = 0.1 + 0.001 * T + (heat ? 0.5 * exp(-0.5 * pow((T - 80) / 4, 2)) : -0.4 * exp(-0.5 * pow((T - 60) / 3, 2)));
        fprintf(f, "%d,%.4f,%.8g", 6 * i, T, q);
        if (with_heating_col)
            fprintf(f, ",%d", heat);
        fputc('\n', f);
    }
    fclose(f);
}

static void expect_dsc_temps(const char *name, int with_heating_col)
{
    char path[FX_PATH];
    smc_dsc d;
    smc_ttemps t;
    smc_error err = {0, ""};
    write_dsc(name, with_heating_col, path);
    cr_assert_eq(smc_dsc_read(path, &d, &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_dsc_temps(&d, &t, &err), SMC_OK, "%s", err.msg);
    cr_log_info("DSC tangents: A_s %.3f A_f %.3f M_s %.3f M_f %.3f (exact 72 88 66 54)", t.As_C, t.Af_C, t.Ms_C, t.Mf_C);
    cr_expect(fabs(t.As_C - 72) < 0.3 && fabs(t.Af_C - 88) < 0.3, "A_s %g A_f %g", t.As_C, t.Af_C);
    cr_expect(fabs(t.Ms_C - 66) < 0.3 && fabs(t.Mf_C - 54) < 0.3, "M_s %g M_f %g", t.Ms_C, t.Mf_C);
    smc_dsc_clear(&d);
}

/* A comparison against a cycle without samples is refused (it divided by
 * zero), naming the file. */
Test(calibrate, isobaric_compare_refuses_an_empty_cycle)
{
    smc_params p;
    smc_params_default(&p);
    smc_isobaric d = {.path = "empty.csv", .n = 0};
    smc_isobaric_cmp k;
    smc_error err = {0, ""};
    cr_expect_eq(smc_isobaric_compare(&p.sma, 100.0, &d, &k, &err), SMC_EINVAL);
    cr_expect(strstr(err.msg, "empty.csv: no samples"), "%s", err.msg);
}

Test(calibrate, dsc_tangent_construction_meets_baseline_at_mean_plus_minus_two_sd)
{
    expect_dsc_temps("dsc_trend.csv", 0);
    expect_dsc_temps("dsc_column.csv", 1);
}

Test(calibrate, sma_fit_with_dsc_holds_its_zero_stress_temperatures_and_fits_C_from_one_level)
{
    char path[FX_PATH];
    smc_params base;
    smc_params_default(&base);
    smc_dsc d;
    smc_ttemps t;
    smc_isobaric s;
    smc_calibration c;
    smc_error err = {0, ""};
    write_dsc("dsc.csv", 0, path);
    cr_assert_eq(smc_dsc_read(path, &d, &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_dsc_temps(&d, &t, &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_isobaric_read(ISO_100, &s, &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_calibrate_sma(&base, &s, 1, &t, &OPTS, &c, &err), SMC_OK, "%s", err.msg);
    cr_expect(c.params.sma.Ms_C == t.Ms_C && c.params.sma.Af_C == t.Af_C, "DSC temperatures held");
    for (size_t j = 0; j < c.npar; j++)
        if (strstr(c.par[j].key, "_MPa_per_C"))
            cr_expect_eq(c.par[j].role, SMC_CAL_FREE, "%s: one stress level plus a DSC determine C", c.par[j].key);
    cr_log_info("100 MPa + DSC: rms %.3g, C_M %.3g C_A %.3g MPa/degC", c.fit.rms, c.params.sma.CM_MPa_per_C,
                c.params.sma.CA_MPa_per_C);
    smc_calibration_clear(&c);
    smc_isobaric_clear(&s);
    smc_dsc_clear(&d);
}

/* ---- the smc program ----------------------------------------------------------------------- */

static char *run_text(const char *const *args, int want, const char *stream)
{
    char path[FX_PATH];
    int rc = fx_run_smc(dir, args);
    snprintf(path, sizeof path, "%s/%s.txt", dir, stream);
    char *text = fx_slurp(path);
    cr_assert(text);
    cr_assert_eq(rc, want, "exit %d, %s: %s", rc, stream, text);
    return text;
}

Test(calibrate, cli_calibrate_smp_writes_loadable_ini_json_csv_and_keeps_the_nominal_mixture)
{
    char out[FX_PATH], ini[FX_PATH + 32], json[FX_PATH + 32];
    snprintf(out, sizeof out, "%s/smp", dir);
    const char *args[] = {"calibrate", "smp", "--dma", DMA_FILE, "--out", out, "--starts", "3", NULL};
    free(run_text(args, 0, "stdout"));
    snprintf(ini, sizeof ini, "%s/calibration.ini", out);
    snprintf(json, sizeof json, "%s/calibration.json", out);
    smc_params p;
    smc_error err = {0, ""};
    cr_assert_eq(smc_config_load(ini, &p, &err), SMC_OK, "%s", err.msg);
    cr_expect_eq(p.smp.mixture, SMC_MIX_REUSS, "the nominal (base) mixture is kept");
    cr_expect(fabs(p.smp.Tg_C - 51.25) < 0.1, "T_g %g", p.smp.Tg_C);
    char *j = fx_slurp(json);
    cr_assert(j);
    cr_expect(strstr(j, "\"residual_rms_log10\"") && strstr(j, "\"mixture\": \"voigt\"") &&
              strstr(j, "\"std_errors\"") && strstr(j, "\"correlations\"") && strstr(j, "\"aic\""), "%s", j);
    free(j);
    snprintf(ini, sizeof ini, "%s/calibration.csv", out);
    cr_expect(fx_exists(ini));
}

Test(calibrate, cli_calibrate_smp_mixture_voigt_is_written_only_when_asked)
{
    char out[FX_PATH], ini[FX_PATH + 32];
    snprintf(out, sizeof out, "%s/smpv", dir);
    const char *args[] = {"calibrate", "smp", "--dma", DMA_FILE, "--mixture", "voigt", "--out", out, "--starts", "2", NULL};
    free(run_text(args, 0, "stdout"));
    snprintf(ini, sizeof ini, "%s/calibration.ini", out);
    smc_params p;
    smc_error err = {0, ""};
    cr_assert_eq(smc_config_load(ini, &p, &err), SMC_OK, "%s", err.msg);
    cr_expect_eq(p.smp.mixture, SMC_MIX_VOIGT);
}

Test(calibrate, cli_calibrate_sma_then_material_compare_prints_rms_and_temperature_errors)
{
    char out[FX_PATH], ini[FX_PATH + 32];
    snprintf(out, sizeof out, "%s/sma", dir);
    snprintf(ini, sizeof ini, "%s/calibration.ini", out);
    const char *cal[] = {"calibrate", "sma", "--isobaric", ISO_100, "--out", out, "--starts", "2", NULL};
    char *text = run_text(cal, 0, "stdout");
    cr_expect(strstr(text, "strain rms") && strstr(text, "tangent, measured"), "%s", text);
    free(text);
    const char *pred[] = {"material", "sma", ini, "--test", "actuation", "--stress-MPa", "200", "--compare", ISO_200, NULL};
    text = run_text(pred, 0, "stderr");
    cr_log_info("%s", text);
    cr_expect(strstr(text, "strain rms error =") && strstr(text, "M_s") && strstr(text, "A_f"), "%s", text);
    free(text);
    const char *wrong[] = {"material", "sma", ini, "--test", "pseudoelastic", "--compare", ISO_200, NULL};
    free(run_text(wrong, 2, "stderr"));
}

/* smc calibrate sma on a bias-spring run says it followed the stress (its
 * range) and recovers the law; smc material --compare of the result on that
 * run follows the column too and reports an RMS at the noise level. */
Test(calibrate, cli_calibrate_and_compare_follow_a_varying_stress_column, .timeout = 60)
{
    smc_params truth, p;
    bias_truth(&truth);
    char path[FX_PATH], out[FX_PATH], ini[FX_PATH + 32];
    write_bias_spring(&truth.sma, 2e-4, 1, path);
    snprintf(out, sizeof out, "%s/bias", dir);
    snprintf(ini, sizeof ini, "%s/calibration.ini", out);
    const char *cal[] = {"calibrate", "sma", "--isobaric", path, "--set", "sma.H_model=stress", "--set",
                         "sma.k_t_per_MPa=0.02", "--set", "sma.CM_MPa_per_C=8", "--set", "sma.CA_MPa_per_C=9",
                         "--out", out, "--starts", "4", NULL};
    char *text = run_text(cal, 0, "stdout");
    cr_expect(strstr(text, "stress followed, 37.00-65.80 MPa"), "%s", text);
    free(text);
    smc_error err = {0, ""};
    cr_assert_eq(smc_config_load(ini, &p, &err), SMC_OK, "%s", err.msg);
    smc_calibration c = {.params = p};
    recovery r = recovery_of(&c, &truth);
    cr_log_info("smc calibrate sma on the bias-spring run: band %.3f degC, H_sat %.1e", r.band_C, r.hsat_rel);
    cr_expect(r.band_C < BIAS_BAND_TOL_C && r.hsat_rel < BIAS_HSAT_TOL, "band %g degC, H_sat %g", r.band_C, r.hsat_rel);
    snprintf(ini, sizeof ini, "%s/calibration.json", out);
    text = fx_slurp(ini);
    cr_assert(text);
    cr_expect(strstr(text, "\"stress_followed\": true"), "%s", text);
    free(text);
    snprintf(ini, sizeof ini, "%s/calibration.ini", out);
    const char *cmp[] = {"material", "sma", ini, "--test", "actuation", "--compare", path, NULL};
    text = run_text(cmp, 0, "stderr");
    double rms = NAN;
    const char *at = strstr(text, "strain rms error = ");
    cr_assert(at && sscanf(at, "strain rms error = %lf", &rms) == 1, "%s", text);
    cr_log_info("smc material --compare on the bias-spring run: strain rms %.4g (noise 2e-4)", rms);
    cr_expect(strstr(text, "stress column followed, 37.00-65.80 MPa"), "%s", text);
    cr_expect(fabs(rms - 2e-4) < 3e-5, "rms %g for noise 2e-4", rms);
    free(text);
}

/* ---- bad instrument files ------------------------------------------------------------------ */

typedef struct bad_file {
    const char *opt, *name, *text;
    const char *expect[3];
} bad_file;

static const bad_file bad_files[] = {
    {"--dma", "units.csv", "time_min,temperature_C,storage_modulus_GPa\n0,0,2.5\n1,3,2.4\n2,6,2.3\n",
     {"units.csv:1:", "'storage_modulus_GPa' (column 3) is not in the expected unit", "storage_modulus_MPa"}},
    {"--dma", "columns.csv", "temperature_C,modulus\n0,2500\n3,2400\n6,2300\n",
     {"columns.csv:1:", "missing column storage_modulus_MPa", "header: temperature_C,modulus"}},
    {"--dma", "time.csv", "# exported\ntime_min,temperature_C,storage_modulus_MPa\n0,0,2500\n1,3,2400\n0.5,6,2300\n",
     {"time.csv:5:", "column 'time_min' (column 1)", "non-monotone time"}},
    {"--dma", "few.csv", "temperature_C,storage_modulus_MPa,tan_delta\n0,2500,0.04\n30,2000,0.1\n60,100,0.5\n90,10,0.2\n",
     {"few.csv: 4 data rows for 4 fitted parameters", "need at least 5", NULL}},
    {"--dma", "negative.csv", "temperature_C,storage_modulus_MPa\n0,2500\n3,-5\n6,2300\n",
     {"negative.csv:3:", "column 'storage_modulus_MPa' (column 2)", "must be positive"}},
    {"--dma", "text.csv", "temperature_C,storage_modulus_MPa\n0,2500\n3,abc\n",
     {"text.csv:3:", "column 'storage_modulus_MPa' (column 2)", "not a number"}},
    {"--isobaric", "percent.csv", "temperature_C,strain,stress_MPa\n30,4.4,100\n",
     {"percent.csv:2:", "column 'strain' (column 2)", "not a strain"}},
    {"--isobaric", "kelvin.csv", "temperature_K,strain,stress_MPa\n300,0.04,100\n",
     {"kelvin.csv:1:", "'temperature_K' (column 1) is not in the expected unit", "temperature_C"}},
    {"--isobaric", "short.csv", "temperature_C,strain,stress_MPa\n30,0.04,100\n60,0.04,100\n90,0.01,100\n",
     {"short.csv: 3 data rows", "needs at least 10", NULL}},
};

#define NBAD (sizeof bad_files / sizeof bad_files[0])

static void expect_bad_file(const bad_file *b)
{
    char path[FX_PATH], out[FX_PATH];
    cr_assert_eq(fx_write(dir, b->name, b->text, path), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *args[] = {"calibrate", !strcmp(b->opt, "--dma") ? "smp" : "sma", b->opt, path, "--out", out, NULL};
    char *err = run_text(args, 2, "stderr");
    for (int i = 0; i < 3 && b->expect[i]; i++)
        cr_expect(strstr(err, b->expect[i]), "%s: missing '%s' in: %s", b->name, b->expect[i], err);
    free(err);
    cr_expect_not(fx_exists(out), "%s: output written despite the error", b->name);
}

Test(calibrate, bad_instrument_files_exit_2_naming_file_line_column_and_write_nothing)
{
    for (size_t i = 0; i < NBAD; i++)
        expect_bad_file(&bad_files[i]);
}

/* A varying stress that changes sign is refused (a followed stress keeps one
 * sign); a bad DSC beside good isobaric data stops too. */
Test(calibrate, stress_changing_sign_and_bad_dsc_exit_2_and_write_nothing)
{
    char iso[FX_PATH], dsc[FX_PATH], out[FX_PATH];
    FILE *f;
    snprintf(iso, sizeof iso, "%s/ramp.csv", dir);
    cr_assert((f = fopen(iso, "w")));
    fprintf(f, "temperature_C,strain,stress_MPa\n");
    for (int i = 0; i < 40; i++)
        fprintf(f, "%d,%g,%d\n", i < 20 ? 30 + 5 * i : 225 - 5 * i, i < 20 ? 0.04 - 0.002 * i : 0.002 * (i - 20), 10 * i - 100);
    fclose(f);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *a1[] = {"calibrate", "sma", "--isobaric", iso, "--out", out, NULL};
    char *err = run_text(a1, 2, "stderr");
    cr_expect(strstr(err, "ramp.csv: column 'stress_MPa' varies from -100 (line 2) to 290 (line 41)") &&
              strstr(err, "changes sign: a followed stress must keep one sign"), "%s", err);
    free(err);
    cr_assert_eq(fx_write(dir, "dsc.csv", "temperature_C,heat_flow_mW\n20,0.1\n", dsc), 0);
    const char *a2[] = {"calibrate", "sma", "--isobaric", ISO_100, "--dsc", dsc, "--out", out, NULL};
    err = run_text(a2, 2, "stderr");
    cr_expect(strstr(err, "dsc.csv:1: column 'heat_flow_mW' (column 2) is not in the expected unit"), "%s", err);
    free(err);
    cr_expect_not(fx_exists(out));
}

Test(calibrate, cli_fix_or_free_of_an_unknown_key_exits_2_with_did_you_mean)
{
    char out[FX_PATH];
    snprintf(out, sizeof out, "%s/out", dir);
    const char *args[] = {"calibrate", "smp", "--dma", DMA_FILE, "--free", "smp.Tg", "--out", out, NULL};
    char *err = run_text(args, 2, "stderr");
    cr_expect(strstr(err, "--free smp.Tg: not a parameter of the smp calibration; did you mean smp.Tg_C?"), "%s", err);
    free(err);
    cr_expect_not(fx_exists(out));
}

/* One convention each (issue 20): the options' defaults are explicit, and
 * every free or clear takes NULL. */
Test(calibrate, opts_defaults_are_explicit_and_every_clear_accepts_null)
{
    smc_cal_opts co = smc_cal_opts_default();
    cr_assert_eq(co.starts, 1);
    cr_assert_eq(co.max_iter, 0, "each stage's own limit");
    cr_assert(co.nfix == 0 && co.nfree == 0 && !co.log);
    smc_diag_opts dopt = smc_diag_opts_default();
    cr_assert(dopt.starts == 2 && dopt.max_iter == 15 && dopt.threads == 1 && dopt.progress_s == 10.0);
    cr_assert(!dopt.no_pairs && !dopt.only && !dopt.log);
    smc_sweep_best_opts bo = smc_sweep_best_opts_default();
    cr_assert(bo.top == 5 && !bo.best && !bo.where);
    smc_calibration_clear(NULL);
    smc_dma_clear(NULL);
    smc_isobaric_clear(NULL);
    smc_dsc_clear(NULL);
    smc_metrics_clear(NULL);
    smc_fit_result_clear(NULL);
}
