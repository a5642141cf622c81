/* smc synth's measurement model (issue 22 item 2): AR(1) noise, spikes and a
 * finer truth; the old white-noise output unchanged; bad values refused; the
 * diagnosis' reader takes a file made with every option. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "fixtures.h"
#include "smc/config.h"
#include "smc/measured.h"
#include "smc/simulate.h"

/* The deflection column of a measured file (its rows in *n). */
static double *deflection(const char *path, size_t *n)
{
    smc_measured *m;
    smc_error e = {0, ""};
    cr_assert_eq(smc_measured_read(path, &m, &e), SMC_OK, "%s", e.msg);
    double *d = malloc(m->n * sizeof *d);
    cr_assert(d);
    memcpy(d, m->deflection_mm, m->n * sizeof *d);
    *n = m->n;
    smc_measured_free(m);
    return d;
}

/* The value of metadata key in path ("" if absent). */
static void meta(const char *path, const char *key, char *val, size_t len)
{
    smc_measured *m;
    smc_error e = {0, ""};
    cr_assert_eq(smc_measured_read(path, &m, &e), SMC_OK, "%s", e.msg);
    snprintf(val, len, "%s", "");
    for (size_t i = 0; i < m->nmeta; i++)
        if (!strcmp(m->meta_key[i], key))
            snprintf(val, len, "%s", m->meta_value[i]);
    smc_measured_free(m);
}

/* Run smc synth with args (NULL-terminated, "synth" first); the exit status. */
static int synth(const char *dir, const char *const *args)
{
    return fx_run_smc(dir, args);
}

/* Lag-1 sample autocorrelation and standard deviation of x[0..n-1]. */
static void stats(const double *x, size_t n, double *r1, double *sd)
{
    double mean = 0, c0 = 0, c1 = 0;
    for (size_t k = 0; k < n; k++)
        mean += x[k] / n;
    for (size_t k = 0; k < n; k++) {
        c0 += (x[k] - mean) * (x[k] - mean);
        if (k)
            c1 += (x[k] - mean) * (x[k - 1] - mean);
    }
    *r1 = c1 / c0;
    *sd = sqrt(c0 / (n - 1));
}

/* Tolerances of the statistics of a stationary AR(1) of n samples: the
 * lag-1 autocorrelation has standard error sqrt((1 - rho^2)/n); the sample
 * sd has relative standard error sqrt((1 + rho^2) / (2 n (1 - rho^2))).
 * Both are checked to 3 standard errors (plus 1e-12). */
static void check_ar1(const double *e, size_t n, double rho, double sd, const char *what)
{
    double r1, s;
    stats(e, n, &r1, &s);
    const double se_r = sqrt((1 - rho * rho) / n), se_s = sqrt((1 + rho * rho) / (2.0 * n * (1 - rho * rho)));
    cr_expect(fabs(r1 - rho) <= 3 * se_r + 1e-12, "%s: rho %g: lag-1 autocorrelation %.4f, 3 se = %.4f (n = %zu)", what,
              rho, r1, 3 * se_r, n);
    cr_expect(fabs(s / sd - 1) <= 3 * se_s + 1e-12, "%s: rho %g: sd %.4f, wanted %g within %.2f %% (n = %zu)", what,
              rho, s, sd, 300 * se_s, n);
    cr_log_info("%s: rho %g: r1 %.4f (3 se %.4f), sd %.4f (3 se %.2f %%), n %zu\n", what, rho, r1, 3 * se_r, s,
                300 * se_s, n);
}

/* The library's series: n = 100000 samples, several rho. */
Test(synth, ar1_series_has_its_rho_and_sd)
{
    static const double rhos[] = {0, 0.5, 0.9, 0.98};
    const size_t n = 100000;
    double *e = malloc(n * sizeof *e);
    cr_assert(e);
    for (size_t i = 0; i < sizeof rhos / sizeof rhos[0]; i++) {
        smc_noise nz = {0.2, rhos[i], 0, 0, 11};
        smc_error err = {0, ""};
        cr_assert_eq(smc_noise_series(&nz, n, e, NULL, NULL, &err), SMC_OK, "%s", err.msg);
        check_ar1(e, n, rhos[i], 0.2, "smc_noise_series");
    }
    free(e);
}

/* smc synth's noise (a noisy run minus the noiseless run of the same config):
 * 20001 samples, rho 0.7 (3 se: 0.015 on rho, 2.6 % on the sd). */
Test(synth, synth_noise_is_ar1, .timeout = 60)
{
    char dir[FX_DIR], clean[FX_PATH], noisy[FX_PATH];
    fx_mkdtemp(dir);
    snprintf(clean, sizeof clean, "%s/clean.csv", dir);
    snprintf(noisy, sizeof noisy, "%s/noisy.csv", dir);
    const char *a0[] = {"synth", "configs/paper.ini", "--set", "output.samples_per_cycle=20000", "--out", clean, NULL};
    const char *a1[] = {"synth", "configs/paper.ini", "--set", "output.samples_per_cycle=20000", "--noise-mm", "0.2",
                        "--noise-ar", "0.7", "--seed", "9", "--out", noisy, NULL};
    cr_assert_eq(synth(dir, a0), 0);
    cr_assert_eq(synth(dir, a1), 0);
    size_t n0, n1;
    double *d0 = deflection(clean, &n0), *d1 = deflection(noisy, &n1);
    cr_assert_eq(n0, n1);
    cr_assert_eq(n0, 20001);
    for (size_t k = 0; k < n0; k++)
        d1[k] -= d0[k];
    check_ar1(d1, n0, 0.7, 0.2, "smc synth");
    char v[64];
    meta(noisy, "noise_ar", v, sizeof v);
    cr_expect_str_eq(v, "0.7");
    free(d0);
    free(d1);
    fx_rmtree(dir);
}

/* The white-noise writer as it was before AR(1) and spikes (a copy of the
 * old smc_measured_write_rows). */
static void old_rows(FILE *f, const smc_trajectory *tr, double noise_mm, unsigned long seed)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    gsl_rng_set(r, seed);
    fputs("time_s,deflection_mm,current_A,temperature_C\n", f);
    for (size_t k = 0; k < tr->n; k++) {
        const smc_sample *s = &tr->s[k];
        double d = s->deflection_mm + (noise_mm > 0 ? gsl_ran_gaussian(r, noise_mm) : 0.0);
        fprintf(f, "%.9g,%.9g,%.6g,%.6g\n", s->t_s, d, s->current_A, s->T_C);
    }
    gsl_rng_free(r);
}

static char *text_of(FILE *f)
{
    long len = ftell(f);
    char *t = calloc((size_t)len + 1, 1);
    cr_assert(t);
    rewind(f);
    cr_assert_eq(fread(t, 1, (size_t)len, f), (size_t)len);
    return t;
}

/* rho = 0 and no spikes: byte for byte the old white noise, in the library
 * (against the old writer) and in smc synth (--noise-ar 0 against none). */
Test(synth, rho_zero_is_the_old_white_noise, .timeout = 60)
{
    smc_params p;
    smc_error e = {0, ""};
    smc_result *res;
    cr_assert_eq(smc_config_load("configs/paper.ini", &p, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_simulate(&p, NULL, &res, &e), SMC_OK, "%s", e.msg);
    static const double sds[] = {0, 0.2, 1.5};
    for (size_t i = 0; i < 3; i++) {
        FILE *fo = tmpfile(), *fn = tmpfile();
        cr_assert(fo && fn);
        old_rows(fo, res->trajectory, sds[i], 7 + i);
        smc_noise nz = {sds[i], 0, 0, 0, 7 + i};
        cr_assert_eq(smc_measured_write_rows_noise(fn, res->trajectory, 0, &nz, &e), SMC_OK, "%s", e.msg);
        char *to = text_of(fo), *tn = text_of(fn);
        cr_expect_str_eq(tn, to, "sd %g: the rows differ from the old writer's", sds[i]);
        free(to);
        free(tn);
        fclose(fo);
        fclose(fn);
    }
    smc_result_free(res);

    char dir[FX_DIR], a[FX_PATH], b[FX_PATH];
    fx_mkdtemp(dir);
    snprintf(a, sizeof a, "%s/a.csv", dir);
    snprintf(b, sizeof b, "%s/b.csv", dir);
    const char *a0[] = {"synth", "configs/paper.ini", "--noise-mm", "0.2", "--seed", "3", "--out", a, NULL};
    const char *a1[] = {"synth", "configs/paper.ini", "--noise-mm", "0.2", "--seed", "3", "--noise-ar", "0",
                        "--truth-refine", "1", "--out", b, NULL};
    cr_assert_eq(synth(dir, a0), 0);
    cr_assert_eq(synth(dir, a1), 0);
    char *ta = fx_slurp(a), *tb = fx_slurp(b);
    cr_assert(ta && tb);
    cr_expect_str_eq(tb, ta, "--noise-ar 0 --truth-refine 1 changed the file");
    free(ta);
    free(tb);
    fx_rmtree(dir);
}

/* Spikes: 2001 samples at P = 0.02 (expected 40.0, binomial sd 6.26; 4 sd:
 * 15..65 accepted), each exactly +-3 mm off the file without spikes, every
 * other row byte for byte the same, both signs seen, the count in the header. */
Test(synth, spikes_change_only_the_spike_samples, .timeout = 60)
{
    char dir[FX_DIR], a[FX_PATH], b[FX_PATH];
    fx_mkdtemp(dir);
    snprintf(a, sizeof a, "%s/a.csv", dir);
    snprintf(b, sizeof b, "%s/b.csv", dir);
    const char *a0[] = {"synth", "configs/paper.ini", "--set", "output.samples_per_cycle=2000", "--noise-mm", "0.2",
                        "--noise-ar", "0.5", "--seed", "5", "--out", a, NULL};
    const char *a1[] = {"synth", "configs/paper.ini", "--set", "output.samples_per_cycle=2000", "--noise-mm", "0.2",
                        "--noise-ar", "0.5", "--seed", "5", "--spike-rate", "0.02", "--spike-mm", "3", "--out", b, NULL};
    cr_assert_eq(synth(dir, a0), 0);
    cr_assert_eq(synth(dir, a1), 0);
    size_t na, nb;
    double *da = deflection(a, &na), *db = deflection(b, &nb);
    cr_assert_eq(na, 2001);
    cr_assert_eq(na, nb);
    size_t spikes = 0, up = 0, same_rows = 0;
    double worst = 0;
    for (size_t k = 0; k < na; k++) {
        double d = db[k] - da[k];
        if (d == 0)
            continue;
        spikes++;
        up += d > 0;
        worst = fmax(worst, fabs(fabs(d) - 3));
    }
    /* the rows without a spike: the same text */
    char *ta = fx_slurp(a), *tb = fx_slurp(b), *sa, *sb;
    cr_assert(ta && tb);
    char *la = strstr(ta, "time_s,"), *lb = strstr(tb, "time_s,");
    size_t diff_rows = 0, rows = 0;
    for (char *x = strtok_r(la, "\n", &sa), *y = strtok_r(lb, "\n", &sb); x && y;
         x = strtok_r(NULL, "\n", &sa), y = strtok_r(NULL, "\n", &sb), rows++)
        diff_rows += strcmp(x, y) != 0;
    same_rows = rows - diff_rows;
    free(ta);
    free(tb);
    cr_log_info("spikes: %zu of %zu (%zu up), worst | |d| - 3 | = %.3g mm\n", spikes, na, up, worst);
    cr_expect(spikes >= 15 && spikes <= 65, "%zu spike samples, expected 40 +- 25", spikes);
    cr_expect(up > 0 && up < spikes, "both signs: %zu of %zu up", up, spikes);
    cr_expect(worst < 1e-6, "a spike is %g mm off +-3 mm", worst);
    cr_expect_eq(diff_rows, spikes, "%zu rows differ, %zu spikes", diff_rows, spikes);
    cr_expect_eq(same_rows + spikes, na + 1);
    char v[64], want[64];
    meta(b, "spikes", v, sizeof v);
    snprintf(want, sizeof want, "%zu", spikes);
    cr_expect_str_eq(v, want);
    meta(b, "spike_rate", v, sizeof v);
    cr_expect_str_eq(v, "0.02");
    meta(b, "spike_mm", v, sizeof v);
    cr_expect_str_eq(v, "3");
    free(da);
    free(db);
    fx_rmtree(dir);
}

/* --truth-refine K on configs/paper.ini (2 elements, 2 + 4 gauss cells,
 * rtol 1e-6): the header records K and the refined keys; the rows equal a
 * run with those keys set by hand (so the run used them); the deflection
 * moves by a bounded amount (measured: K = 2 vs 1 max 0.267 mm at the steep
 * fall near 89.5 s, RMS 0.027 mm; K = 4 vs 2 max 0.062 mm) and converges:
 * |K4 - K2| < |K2 - K1|/2. */
Test(synth, truth_refine_is_recorded_used_and_converges, .timeout = 120)
{
    char dir[FX_DIR], p1[FX_PATH], p2[FX_PATH], p4[FX_PATH], ph[FX_PATH];
    fx_mkdtemp(dir);
    snprintf(p1, sizeof p1, "%s/k1.csv", dir);
    snprintf(p2, sizeof p2, "%s/k2.csv", dir);
    snprintf(p4, sizeof p4, "%s/k4.csv", dir);
    snprintf(ph, sizeof ph, "%s/hand.csv", dir);
    const char *a1[] = {"synth", "configs/paper.ini", "--out", p1, NULL};
    const char *a2[] = {"synth", "configs/paper.ini", "--truth-refine", "2", "--out", p2, NULL};
    const char *a4[] = {"synth", "configs/paper.ini", "--truth-refine", "4", "--out", p4, NULL};
    const char *ah[] = {"synth", "configs/paper.ini", "--set", "beam.elements=4", "--set", "section.sma_cells=4",
                        "--set", "section.smp_thickness_cells=8", "--set", "solver.rtol=1e-7", "--set",
                        "solver.atol=1e-9", "--out", ph, NULL};
    cr_assert_eq(synth(dir, a1), 0);
    cr_assert_eq(synth(dir, a2), 0);
    cr_assert_eq(synth(dir, a4), 0);
    cr_assert_eq(synth(dir, ah), 0);
    static const char *const keys[][2] = {{"truth_refine", "2"},
                                          {"truth_refine.beam.elements", "4"},
                                          {"truth_refine.section.sma_cells", "4"},
                                          {"truth_refine.section.smp_thickness_cells", "8"},
                                          {"truth_refine.solver.rtol", "1e-07"},
                                          {"truth_refine.solver.atol", "1e-09"}};
    char v[64];
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        meta(p2, keys[i][0], v, sizeof v);
        cr_expect_str_eq(v, keys[i][1], "%s", keys[i][0]);
    }
    meta(p1, "truth_refine", v, sizeof v);
    cr_expect_str_eq(v, "", "K = 1 writes no truth_refine line");
    size_t n1, n2, n4, nh;
    double *d1 = deflection(p1, &n1), *d2 = deflection(p2, &n2), *d4 = deflection(p4, &n4), *dh = deflection(ph, &nh);
    cr_assert(n1 == n2 && n2 == n4 && n4 == nh);
    double m21 = 0, m42 = 0, ss = 0, mh = 0;
    for (size_t k = 0; k < n1; k++) {
        m21 = fmax(m21, fabs(d2[k] - d1[k]));
        m42 = fmax(m42, fabs(d4[k] - d2[k]));
        mh = fmax(mh, fabs(dh[k] - d2[k]));
        ss += (d2[k] - d1[k]) * (d2[k] - d1[k]);
    }
    double rms = sqrt(ss / n1);
    cr_log_info("truth_refine: |K2-K1| max %.4f RMS %.4f mm, |K4-K2| max %.4f mm, hand %.3g\n", m21, rms, m42, mh);
    cr_expect_eq(mh, 0, "--truth-refine 2 differs from the keys set by hand by %g mm", mh);
    cr_expect(m21 > 1e-3, "refinement changed nothing (%g mm)", m21);
    cr_expect(m21 < 0.5 && rms < 0.05, "K = 2 moved the deflection by %g mm (RMS %g)", m21, rms);
    cr_expect(m42 < 0.5 * m21, "no convergence: |K4-K2| %g, |K2-K1| %g mm", m42, m21);
    free(d1);
    free(d2);
    free(d4);
    free(dh);
    fx_rmtree(dir);
}

/* Bad values: exit 2, the option and its allowed range on stderr, no file. */
Test(synth, bad_values_are_refused, .timeout = 60)
{
    static const struct { const char *opt, *val, *opt2, *val2, *expect; } bad[] = {
        {"--noise-ar", "1", NULL, NULL, "--noise-ar 1 is out of range; allowed: [0, 1)"},
        {"--noise-ar", "-0.1", NULL, NULL, "--noise-ar -0.1 is out of range; allowed: [0, 1)"},
        {"--noise-ar", "x", NULL, NULL, "--noise-ar 'x' is not a number; allowed: [0, 1)"},
        {"--spike-mm", "-1", "--spike-rate", "0.1", "--spike-mm -1 is out of range; allowed: [0, 1000]"},
        {"--spike-rate", "0.6", "--spike-mm", "1", "--spike-rate 0.6 is out of range; allowed: [0, 0.5]"},
        {"--spike-rate", "0.1", NULL, NULL, "--spike-rate P and --spike-mm A go together"},
        {"--spike-mm", "2", NULL, NULL, "--spike-rate P and --spike-mm A go together"},
        {"--truth-refine", "0", NULL, NULL, "--truth-refine 0 is out of range; allowed: [1, 8]"},
        {"--truth-refine", "9", NULL, NULL, "--truth-refine 9 is out of range; allowed: [1, 8]"},
        {"--truth-refine", "2.5", NULL, NULL, "--truth-refine 2.5 is not an integer; allowed: integers in [1, 8]"},
        {"--truth-refine", "8", NULL, NULL, "--truth-refine 8 is out of range for this config: solver.rtol"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char dir[FX_DIR], out[FX_PATH], err[FX_PATH];
        fx_mkdtemp(dir);
        snprintf(out, sizeof out, "%s/d.csv", dir);
        snprintf(err, sizeof err, "%s/stderr.txt", dir);
        const char *args[] = {"synth", "configs/paper.ini", "--noise-mm", "0.2", bad[i].opt, bad[i].val,
                              "--out", out, bad[i].opt2, bad[i].val2, NULL};
        cr_expect_eq(synth(dir, args), 2, "%s %s", bad[i].opt, bad[i].val);
        char *msg = fx_slurp(err);
        cr_expect(msg && strstr(msg, bad[i].expect), "%s %s: %s", bad[i].opt, bad[i].val, msg ? msg : "(none)");
        cr_expect(!fx_exists(out), "%s %s wrote a file", bad[i].opt, bad[i].val);
        free(msg);
        fx_rmtree(dir);
    }
    smc_noise nz = {0.2, 1, 0, 0, 1};
    smc_error e = {0, ""};
    double x[2];
    cr_expect_eq(smc_noise_series(&nz, 2, x, NULL, NULL, &e), SMC_ERANGE);
    cr_expect(strstr(e.msg, "noise_ar = 1 is out of range; allowed: [0, 1)"), "%s", e.msg);
    smc_params p;
    smc_params_default(&p);
    smc_params q = p;
    cr_expect_eq(smc_measured_refine(&p, 0, &e), SMC_ERANGE);
    cr_expect_eq(smc_measured_refine(&p, 8, &e), SMC_ERANGE, "rtol 1e-6 / 1e7 is below 1e-12");
    cr_expect(strstr(e.msg, "solver.rtol") && strstr(e.msg, "[1e-12, 0.1]"), "%s", e.msg);
    p.section.sma_cells = q.section.sma_cells = 40;
    cr_expect_eq(smc_measured_refine(&p, 6, &e), SMC_ERANGE, "240 SMA cells are above 200");
    cr_expect(strstr(e.msg, "section.sma_cells") && strstr(e.msg, "[2, 200]"), "%s", e.msg);
    cr_expect(!memcmp(&p, &q, sizeof p), "a refused refinement changed p");
    cr_expect_eq(smc_measured_refine(&p, 3, &e), SMC_OK, "%s", e.msg);
    cr_expect(p.beam.elements == 48 && p.section.sma_cells == 120 && p.section.smp_thickness_cells == 72 &&
                  fabs(p.solver.rtol / 1e-8 - 1) < 1e-12 && fabs(p.solver.atol / 1e-10 - 1) < 1e-12,
              "x3 of the defaults: %d %d %d %g %g", p.beam.elements, p.section.sma_cells, p.section.smp_thickness_cells,
              p.solver.rtol, p.solver.atol);
}

/* Every option at once: the diagnosis' reader takes the file, with its drive
 * override as the run's "set" and every new option as metadata; smc
 * diagnose runs on it (one candidate). */
Test(synth, diagnose_reads_a_file_with_every_option, .timeout = 120)
{
    char dir[FX_DIR], out[FX_PATH], res[FX_PATH];
    fx_mkdtemp(dir);
    snprintf(out, sizeof out, "%s/all.csv", dir);
    snprintf(res, sizeof res, "%s/diag", dir);
    const char *args[] = {"synth", "configs/paper.ini", "--set", "protocol.cycles=2", "--set", "output.samples_per_cycle=60",
                          "--set", "smp.Tg_C=42", "--noise-mm", "0.2", "--noise-ar", "0.8", "--spike-rate", "0.02",
                          "--spike-mm", "2", "--truth-refine", "2", "--seed", "4", "--out", out, NULL};
    cr_assert_eq(synth(dir, args), 0);
    smc_measured *m;
    smc_error e = {0, ""};
    cr_assert_eq(smc_measured_read(out, &m, &e), SMC_OK, "%s", e.msg);
    cr_expect_eq(m->n, 121);
    cr_expect_eq(m->nsets, 1);
    cr_expect_str_eq(m->sets[0], "protocol.cycles=2");
    static const char *const want[] = {"noise_mm", "seed", "noise_ar", "spike_rate", "spike_mm", "spikes",
                                       "truth_refine", "truth_refine.section.sma_cells", "truth.smp.Tg_C"};
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++) {
        int found = 0;
        for (size_t j = 0; j < m->nmeta; j++)
            found |= !strcmp(m->meta_key[j], want[i]);
        cr_expect(found, "no '# %s' line", want[i]);
    }
    smc_measured_free(m);
    const char *diag[] = {"diagnose", "configs/paper.ini", out, "--set", "output.samples_per_cycle=60", "--only",
                          "nominal_refit", "--threads", "1", "--quiet", "--out", res, NULL};
    cr_expect_eq(fx_run_smc(dir, diag), 0);
    char json[FX_PATH + 32];
    snprintf(json, sizeof json, "%s/diagnosis.json", res);
    cr_expect(fx_exists(json));
    fx_rmtree(dir);
}
