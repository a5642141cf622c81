/* The generic fit (include/smc/fit.h, src/studies/fit.c) on problems with
 * known answers: the closed-form straight-line least squares (values,
 * standard errors, correlation, the summary statistics), a log-scaled
 * parameter found from a far start by the stratified multi-start,
 * parameters only their sum determines, and every refused input with its
 * message (through include/smc/fit.h only: smc_fit_flags_text is private).  (test_calibrate.c holds the exponential within its standard
 * errors, a parameter without effect, one pushed onto its bound, the
 * caller's Jacobian and too few points.)  Each fit takes milliseconds. */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <gsl/gsl_errno.h>
#include <math.h>
#include <string.h>

#include "smc/fit.h"

static void gsl_off(void) { gsl_set_error_handler_off(); }
TestSuite(fit, .init = gsl_off);

#define NPT 30

typedef struct data {
    double t[NPT], y[NPT];
} data;

/* Deterministic "noise" (no RNG: the expected numbers are closed forms of
 * these very data). */
static double wiggle(int i, double amp) { return amp * sin(2.3 * i + 0.4); }

/* ---- a straight line ------------------------------------------------------------ */

/* y = a + b t + c, x = {a, b, c} */
static int line_residuals(const double *x, double *r, void *user)
{
    const data *d = user;
    for (int i = 0; i < NPT; i++)
        r[i] = x[0] + x[1] * d->t[i] + x[2] - d->y[i];
    return SMC_OK;
}

/* Unbounded a and b (x = z), c held at 0: the fit is ordinary least squares,
 * so every number it reports has a closed form: b = Sty/Stt, a = ybar - b
 * tbar, s^2 = RSS/(n - 2), se_b = s/sqrt(Stt), se_a = s sqrt(1/n +
 * tbar^2/Stt), corr(a, b) = -sum t / sqrt(n sum t^2).  Measured: values
 * 1.2e-11 relative off (the solver's xtol 1e-9 on the steps), standard errors
 * and correlation 1.0e-11 (central differences of a linear function); held
 * to 1e-9 and 1e-6. */
Test(fit, straight_line_matches_the_closed_form_least_squares)
{
    data d;
    double st = 0, sy = 0, stt0 = 0;
    for (int i = 0; i < NPT; i++) {
        d.t[i] = 0.5 * i;
        d.y[i] = 1.5 - 0.8 * d.t[i] + wiggle(i, 0.05);
        st += d.t[i];
        sy += d.y[i];
        stt0 += d.t[i] * d.t[i];
    }
    const double tbar = st / NPT, ybar = sy / NPT;
    double Stt = 0, Sty = 0;
    for (int i = 0; i < NPT; i++) {
        Stt += (d.t[i] - tbar) * (d.t[i] - tbar);
        Sty += (d.t[i] - tbar) * (d.y[i] - ybar);
    }
    const double b = Sty / Stt, a = ybar - b * tbar;
    double rss = 0;
    for (int i = 0; i < NPT; i++)
        rss += pow(a + b * d.t[i] - d.y[i], 2);
    const double s = sqrt(rss / (NPT - 2)), se_a = s * sqrt(1.0 / NPT + tbar * tbar / Stt), se_b = s / sqrt(Stt);
    const double corr = -st / sqrt(NPT * stt0);

    smc_fit_param par[3] = {{"a", 0.0, -INFINITY, INFINITY, 0, 0, 0, 0},
                            {"b", 0.0, -INFINITY, INFINITY, 0, 0, 0, 0},
                            {"c", 0.0, -1, 1, 1, 0, 0, 0}};
    smc_fit_opts o = {.starts = 1, .seed = 1};
    smc_fit_result r;
    smc_error err = {0, ""};
    cr_assert_eq(smc_fit_run(par, 3, NPT, line_residuals, &d, &o, &r, &err), SMC_OK, "%s", err.msg);
    cr_log_info("a %.3g, b %.3g relative off; se %.3g, %.3g; corr %.3g", fabs(r.x[0] / a - 1), fabs(r.x[1] / b - 1),
                fabs(r.se[0] / se_a - 1), fabs(r.se[1] / se_b - 1), fabs(r.corr[1] / corr - 1));
    cr_expect(fabs(r.x[0] / a - 1) < 1e-9, "a = %.17g, closed form %.17g", r.x[0], a);
    cr_expect(fabs(r.x[1] / b - 1) < 1e-9, "b = %.17g, closed form %.17g", r.x[1], b);
    cr_expect(fabs(r.se[0] / se_a - 1) < 1e-6, "se_a = %.9g, closed form %.9g", r.se[0], se_a);
    cr_expect(fabs(r.se[1] / se_b - 1) < 1e-6, "se_b = %.9g, closed form %.9g", r.se[1], se_b);
    cr_expect(fabs(r.corr[0 * 3 + 1] / corr - 1) < 1e-6 && r.corr[1 * 3 + 0] == r.corr[0 * 3 + 1],
              "corr(a, b) = %.9g, closed form %.9g", r.corr[1], corr);
    cr_expect(r.corr[0] == 1.0 && r.corr[4] == 1.0);
    /* the held parameter */
    cr_expect_eq(r.x[2], 0.0);
    cr_expect(isnan(r.se[2]) && isnan(r.corr[2]) && (r.flags[2] & SMC_FIT_FIXED), "held c: se %g flags %d", r.se[2],
              r.flags[2]);
    /* the summary statistics */
    cr_expect(r.n == NPT && r.np == 3 && r.nfree == 2, "n %zu np %zu nfree %zu", r.n, r.np, r.nfree);
    cr_expect(fabs(r.rss / rss - 1) < 1e-9, "rss %.17g vs %.17g", r.rss, rss);
    cr_expect(fabs(r.rms - sqrt(r.rss / NPT)) <= 1e-15 * r.rms && fabs(r.s / s - 1) < 1e-9);
    cr_expect(fabs(r.aic - (NPT * log(r.rss / NPT) + 4)) < 1e-9, "aic %.17g", r.aic);
    for (int i = 0; i < NPT; i++)
        cr_expect(fabs(r.r[i] - (r.x[0] + r.x[1] * d.t[i] - d.y[i])) < 1e-14, "residual %d", i);
    cr_expect(r.identifiable && r.flags[0] == 0 && r.flags[1] == 0 && isfinite(r.cond), "flags %d %d cond %g",
              r.flags[0], r.flags[1], r.cond);
    cr_expect(r.starts == 1 && r.converged == 1 && r.best_start == 0 && r.iterations >= 1);
    smc_fit_result_clear(&r);
}

/* ---- a log-scaled time constant from far away ---------------------------------- */

/* y = A exp(-t / tau), x = {A, tau} */
static int decay_residuals(const double *x, double *r, void *user)
{
    const data *d = user;
    for (int i = 0; i < NPT; i++)
        r[i] = x[0] * exp(-d->t[i] / x[1]) - d->y[i];
    return SMC_OK;
}

/* tau = 0.4 s on [1e-3, 1e3] s (log scale) from a start at 300 s, where the
 * the model hardly depends on tau: the given start ends elsewhere, the
 * stratified draws (spread >= 1: one per slice of the log range) reach the
 * minimum.  Measured (noise 1e-3): tau 0.399959 +- 0.00014 s, A 2.00018 +-
 * 0.00046, best of start 3 of 8, 2 distinct minima kept; held to 10 standard
 * errors and 1e-3, and the same seed gives the same fit bit for bit.
 * keep = 3: the best runs' solutions, best first. */
Test(fit, log_scaled_time_constant_is_found_from_a_far_start)
{
    data d;
    for (int i = 0; i < NPT; i++) {
        d.t[i] = 0.05 * i;
        d.y[i] = 2.0 * exp(-d.t[i] / 0.4) + wiggle(i, 1e-3);
    }
    smc_fit_param par[2] = {{"A", 1.0, 0.1, 10, 0, 0, 0, 0}, {"tau", 300.0, 1e-3, 1e3, 0, 1, 1.0, 0}};
    smc_fit_opts o = {.starts = 8, .seed = 3, .keep = 3};
    smc_fit_result r[2];
    smc_error err = {0, ""};
    for (int k = 0; k < 2; k++)
        cr_assert_eq(smc_fit_run(par, 2, NPT, decay_residuals, &d, &o, &r[k], &err), SMC_OK, "%s", err.msg);
    cr_log_info("A %.6g +- %.2g, tau %.6g +- %.2g s; best start %d of %d (%d converged), %zu kept",
                r[0].x[0], r[0].se[0], r[0].x[1], r[0].se[1], r[0].best_start, r[0].starts, r[0].converged, r[0].ncand);
    cr_expect(fabs(r[0].x[1] - 0.4) < 10 * r[0].se[1] && fabs(r[0].x[1] - 0.4) < 1e-3, "tau = %g +- %g", r[0].x[1],
              r[0].se[1]);
    cr_expect(fabs(r[0].x[0] - 2.0) < 10 * r[0].se[0] && fabs(r[0].x[0] - 2.0) < 1e-3, "A = %g +- %g", r[0].x[0],
              r[0].se[0]);
    cr_expect(r[0].best_start != 0, "the flat start cannot be the best run");
    cr_expect(r[0].starts == 8 && r[0].converged >= 1);
    cr_expect(r[0].ncand >= 1 && r[0].ncand <= 3, "%zu kept", r[0].ncand);
    /* the first kept solution is the result's minimum (the first run to reach
     * it: a later run within 1e-9 of its rss is not kept again) */
    cr_expect(fabs(r[0].cand_x[0] / r[0].x[0] - 1) < 1e-6 && fabs(r[0].cand_x[1] / r[0].x[1] - 1) < 1e-6 &&
                  fabs(r[0].cand_rss[0] / r[0].rss - 1) < 1e-8,
              "first kept (%.9g, %.9g; rss %.9g) is not the result (%.9g, %.9g; rss %.9g)", r[0].cand_x[0],
              r[0].cand_x[1], r[0].cand_rss[0], r[0].x[0], r[0].x[1], r[0].rss);
    for (size_t c = 1; c < r[0].ncand; c++)
        cr_expect_geq(r[0].cand_rss[c], r[0].cand_rss[c - 1], "kept solutions not best first at %zu", c);
    cr_expect(r[0].x[0] == r[1].x[0] && r[0].x[1] == r[1].x[1] && r[0].rss == r[1].rss, "the same seed, another fit");
    smc_fit_result_clear(&r[0]);
    smc_fit_result_clear(&r[1]);
}

/* ---- parameters only their sum determines -------------------------------------- */

/* y = (a + b) t, x = {a, b} */
static int sum_residuals(const double *x, double *r, void *user)
{
    const data *d = user;
    for (int i = 0; i < NPT; i++)
        r[i] = (x[0] + x[1]) * d->t[i] - d->y[i];
    return SMC_OK;
}

/* J has rank 1: both parameters lie in its null direction and are flagged,
 * their standard errors NAN, the fit not identifiable; the sum itself is
 * still fitted (measured 1.5e-14 relative off, cond 3.1e24; held to 1e-9
 * and cond above cond_max's default 1e10). */
Test(fit, parameters_seen_only_as_a_sum_are_undetermined)
{
    data d;
    for (int i = 0; i < NPT; i++) {
        d.t[i] = 0.1 * (i + 1);
        d.y[i] = 3.0 * d.t[i] + wiggle(i, 0.01);
    }
    double sty = 0, stt = 0;
    for (int i = 0; i < NPT; i++) {
        sty += d.t[i] * d.y[i];
        stt += d.t[i] * d.t[i];
    }
    smc_fit_param par[2] = {{"a", 1.0, -10, 10, 0, 0, 0, 0}, {"b", 1.0, -10, 10, 0, 0, 0, 0}};
    smc_fit_opts o = {.starts = 1, .seed = 1};
    smc_fit_result r;
    smc_error err = {0, ""};
    cr_assert_eq(smc_fit_run(par, 2, NPT, sum_residuals, &d, &o, &r, &err), SMC_OK, "%s", err.msg);
    cr_log_info("a + b = %.17g (least squares %.17g); flags %d, %d; cond %g", r.x[0] + r.x[1], sty / stt, r.flags[0],
                r.flags[1], r.cond);
    cr_expect(fabs((r.x[0] + r.x[1]) / (sty / stt) - 1) < 1e-9);
    for (int j = 0; j < 2; j++)
        cr_expect((r.flags[j] & SMC_FIT_UNDETERMINED) && isnan(r.se[j]), "%s: flags %d se %g", par[j].name,
                  r.flags[j], r.se[j]);
    cr_expect_not(r.identifiable);
    cr_expect(!(r.cond <= 1e10), "cond %g of a rank-1 problem", r.cond);
    smc_fit_result_clear(&r);
}

/* ---- refused inputs -------------------------------------------------------------- */

static int refuse_all(const double *x, double *r, void *user)
{
    (void)x, (void)r, (void)user;
    return SMC_EINVAL;
}

static int nan_residuals(const double *x, double *r, void *user)
{
    (void)x, (void)user;
    for (int i = 0; i < NPT; i++)
        r[i] = NAN;
    return SMC_OK;
}

typedef struct bad_fit {
    smc_fit_param par[2];
    size_t n;
    smc_fit_fn fn;
    const char *expect;
} bad_fit;

/* Every refusal is SMC_EINVAL with a message naming what is wrong, and the
 * result can be freed after it. */
Test(fit, bad_inputs_are_refused_with_a_message)
{
    const bad_fit cases[] = {
        {{{"k", 1, 2, 2, 0, 0, 0, 0}, {"c", 0, -1, 1, 1, 0, 0, 0}}, NPT, line_residuals,
         "fit parameter k: bounds [2, 2] are empty"},
        {{{"k", 1, NAN, 2, 0, 0, 0, 0}, {"c", 0, -1, 1, 1, 0, 0, 0}}, NPT, line_residuals,
         "fit parameter k: bounds [nan, 2] are empty"},
        {{{"k", 5, 0, 2, 0, 0, 0, 0}, {"c", 0, -1, 1, 1, 0, 0, 0}}, NPT, line_residuals,
         "fit parameter k: start 5 is outside [0, 2]"},
        {{{"k", 1, 0, 2, 0, 1, 0, 0}, {"c", 0, -1, 1, 1, 0, 0, 0}}, NPT, line_residuals,
         "fit parameter k: log scale needs finite positive bounds"},
        {{{"k", 1, 0.5, INFINITY, 0, 1, 0, 0}, {"c", 0, -1, 1, 1, 0, 0, 0}}, NPT, line_residuals,
         "fit parameter k: log scale needs finite positive bounds"},
        {{{"k", 1, 0, 2, 1, 0, 0, 0}, {"c", 0, -1, 1, 1, 0, 0, 0}}, NPT, line_residuals, "no free parameter to fit"},
        {{{"k", 1, 0, 2, 0, 0, 0, 0}, {"c", 0, -1, 1, 0, 0, 0, 0}}, 2, line_residuals,
         "2 data points for 2 fitted parameters: need at least 3"},
        {{{"k", 1, 0, 2, 0, 0, 0, 0}, {"c", 0, -1, 1, 1, 0, 0, 0}}, NPT, refuse_all, "the model refuses the start values"},
        {{{"k", 1, 0, 2, 0, 0, 0, 0}, {"c", 0, -1, 1, 1, 0, 0, 0}}, NPT, nan_residuals,
         "or gives non-finite residuals"},
    };
    data d = {{0}, {0}};
    smc_fit_opts o = {.starts = 2, .seed = 1};
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        /* three parameters for line_residuals: the two of the case and a held 0 */
        smc_fit_param par[3] = {cases[k].par[0], cases[k].par[1], {"z", 0, -1, 1, 1, 0, 0, 0}};
        smc_fit_result r;
        smc_error err = {0, ""};
        cr_expect_eq(smc_fit_run(par, 3, cases[k].n, cases[k].fn, &d, &o, &r, &err), SMC_EINVAL, "case %zu: %s", k,
                     err.msg);
        cr_expect(strstr(err.msg, cases[k].expect), "case %zu: '%s' lacks '%s'", k, err.msg, cases[k].expect);
        smc_fit_result_clear(&r);
    }
    smc_fit_result_clear(NULL);
}
