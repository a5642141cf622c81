/* Physical-limit warnings (the registry's plausible bands, the run's
 * temperatures, an incomplete transformation), --strict, and the per-cycle
 * diagnostics of cycles.csv and sweep.csv.  The runs are the paper's ramp
 * (35 ms a cycle) and the Joule-heated experiment shortened to 100 s cycles. */
#include <criterion/criterion.h>
#include <math.h>

#include "fixtures.h"
#include "smc/config.h"
#include "studies/warn.h"

static char dir[FX_DIR];
static void setup(void) { fx_mkdtemp(dir); }
static void teardown(void) { fx_rmtree(dir); }
TestSuite(warn, .init = setup, .fini = teardown);
TestSuite(diag, .init = setup, .fini = teardown);

/* The experiment, cooled for 60 s only: the wire stays near 80 degC and
 * above (M_f 45.67 degC), so no martensite forms again. */
#define SHORT_COOL "protocol.cool_time_s=60"

static char *slurp_at(const char *d, const char *name)
{
    char p[2 * FX_PATH];
    snprintf(p, sizeof p, "%s/%s", d, name);
    return fx_slurp(p);
}

/* smc args in dir; its exit code, its stderr into *err (caller frees). */
static int smc(const char *const *args, char **err)
{
    int rc = fx_run_smc(dir, args);
    *err = slurp_at(dir, "stderr.txt");
    cr_assert(*err);
    return rc;
}

static int count(const char *text, const char *what)
{
    int n = 0;
    for (const char *p = text; (p = strstr(p, what)); p += strlen(what))
        n++;
    return n;
}

/* A CSV with a header as columns of numbers: rows[r * ncol + c]. */
typedef struct {
    char head[64][48];
    int ncol, nrow;
    double v[20000];
} table;

static void read_table(const char *path, table *t)
{
    char *text = fx_slurp(path), *save = NULL;
    cr_assert(text, "cannot read %s", path);
    memset(t, 0, sizeof *t);
    char *line = strtok_r(text, "\n", &save);
    for (char *c = line, *e; c && t->ncol < 64; c = e ? e + 1 : NULL, t->ncol++) {
        e = strchr(c, ',');
        snprintf(t->head[t->ncol], sizeof t->head[0], "%.*s", e ? (int)(e - c) : (int)strlen(c), c);
    }
    while ((line = strtok_r(NULL, "\n", &save))) {
        char *c = line;
        for (int k = 0; k < t->ncol; k++) {
            cr_assert_lt((size_t)(t->nrow * t->ncol + k), sizeof t->v / sizeof t->v[0]);
            t->v[t->nrow * t->ncol + k] = strtod(c, &c);
            c += *c == ',';
        }
        t->nrow++;
    }
    free(text);
}

static double col(const table *t, int row, const char *name)
{
    for (int k = 0; k < t->ncol; k++)
        if (!strcmp(t->head[k], name))
            return t->v[row * t->ncol + k];
    cr_assert_fail("no column %s", name);
    return NAN;
}

static void table_of(const char *out, const char *name, table *t)
{
    char p[2 * FX_PATH];
    snprintf(p, sizeof p, "%s/%s", out, name);
    read_table(p, t);
}

/* ---- the plausible bands ------------------------------------------------ */

Test(warn, no_shipped_config_is_outside_a_plausible_band)
{
    static const char *const cfgs[] = {"configs/paper.ini", "configs/paper-1.2mm.ini", "configs/paper-experiment.ini",
                                       "configs/paper-self-accommodated.ini"};
    smc_params p;
    smc_error e = {0, ""};
    smc_warnings w;
    smc_params_default(&p);
    smc_warnings_clear(&w);
    smc_warn_params(&p, &w);
    cr_expect_eq(smc_warnings_count(&w), 0, "registry defaults: %s", w.msg[0]);
    for (size_t i = 0; i < sizeof cfgs / sizeof cfgs[0]; i++) {
        cr_assert_eq(smc_config_load(cfgs[i], &p, &e), SMC_OK, "%s", e.msg);
        smc_warnings_clear(&w);
        smc_warn_params(&p, &w);
        cr_expect_eq(smc_warnings_count(&w), 0, "%s: %s", cfgs[i], w.msg[0]);
    }
}

Test(warn, modulus_typed_in_gpa_names_key_band_source_and_the_slip)
{
    smc_params p;
    smc_warnings w;
    smc_params_default(&p);
    p.smp.E_g_MPa = 1.668;
    smc_warnings_clear(&w);
    smc_warn_params(&p, &w);
    cr_assert_eq(smc_warnings_count(&w), 1);
    const char *m = w.msg[0];
    cr_expect(strstr(m, "smp.E_g_MPa = 1.668 MPa") && strstr(m, "[500, 5000] MPa") && strstr(m, "in GPa? 1668 MPa") &&
                  strstr(m, "Table 1"), "%s", m);
    p.smp.E_g_MPa = 5000; /* the band is inclusive */
    smc_warnings_clear(&w);
    smc_warn_params(&p, &w);
    cr_expect_eq(smc_warnings_count(&w), 0);
}

Test(warn, every_band_lies_inside_the_hard_range_and_has_a_source)
{
    size_t n, banded = 0;
    const smc_param_info *t = smc_param_table(&n);
    for (size_t i = 0; i < n; i++) {
        if (!t[i].warn_source)
            continue;
        banded++;
        cr_expect_eq(t[i].type, SMC_PT_DOUBLE, "%s.%s", t[i].section, t[i].key);
        cr_expect(t[i].warn_min < t[i].warn_max, "%s.%s", t[i].section, t[i].key);
        cr_expect(t[i].warn_min <= t[i].max && t[i].warn_max >= t[i].min && strlen(t[i].warn_source) > 20,
                  "%s.%s", t[i].section, t[i].key);
        smc_params p;
        smc_params_default(&p);
        double d = smc_param_get_number(&p, &t[i]);
        cr_expect(d >= t[i].warn_min && d <= t[i].warn_max, "%s.%s default %g outside its band", t[i].section,
                  t[i].key, d);
    }
    cr_expect_geq(banded, 20);
}

static void count_line(void *user, int level, const char *msg)
{
    (void)level;
    (void)msg;
    ++*(int *)user;
}

Test(warn, messages_past_the_limit_are_counted_and_logged_once)
{
    smc_warnings w;
    int lines = 0;
    smc_logger lg = {count_line, &lines, SMC_LOG_WARN};
    smc_warnings_clear(&w);
    for (int i = 0; i < SMC_WARN_MAX + 3; i++)
        smc_warn_add(&w, "w%d", i);
    cr_expect_eq(w.n, SMC_WARN_MAX);
    cr_expect_eq(smc_warnings_count(&w), SMC_WARN_MAX + 3);
    smc_warnings_log(&w, &lg);
    cr_expect_eq(lines, SMC_WARN_MAX + 1, "the kept messages and one line counting the 3 dropped");
    smc_warnings_log(&w, &lg);
    cr_expect_eq(lines, SMC_WARN_MAX + 1, "nothing new: nothing logged again");
}

/* ---- the CLI: a runaway current, a modulus in GPa, --strict ------------- */

Test(warn, runaway_current_warns_in_stderr_and_summary_json, .timeout = 60)
{
    char out[FX_PATH], *err;
    snprintf(out, sizeof out, "%s/o", dir);
    const char *a[] = {"run", "configs/paper-experiment.ini", "--set", "protocol.current_A=22", "--out", out, NULL};
    cr_assert_eq(smc(a, &err), 0, "%s", err);
    cr_expect(strstr(err, "warning: protocol.current_A = 22 A is outside its plausible range <= 5 A"), "%s", err);
    cr_expect(strstr(err, "warning: the wire reached") && strstr(err, "above 400 degC"), "%s", err);
    cr_expect(strstr(err, "warning: the SMP reached") && strstr(err, "above 250 degC"), "%s", err);
    char *js = slurp_at(out, "summary.json");
    cr_assert(js);
    cr_expect(strstr(js, "\"warnings\": [\"protocol.current_A = 22 A") && strstr(js, "the wire reached"), "%s", js);
    table cy;
    table_of(out, "cycles.csv", &cy);
    cr_expect_gt(col(&cy, 0, "wire_T_max_C"), 1000, "a 22 A wire runs away");
    free(js);
    free(err);
}

Test(warn, strict_refuses_a_runaway_current_before_writing_anything, .timeout = 60)
{
    char out[FX_PATH], *err;
    snprintf(out, sizeof out, "%s/o", dir);
    const char *a[] = {"run", "configs/paper-experiment.ini", "--set", "protocol.current_A=22", "--strict", "--out", out, NULL};
    cr_expect_eq(smc(a, &err), 2, "%s", err);
    cr_expect(strstr(err, "--strict: 1 physical-limit warning, an error: nothing written"), "%s", err);
    cr_expect(!fx_exists(out), "%s was made", out);
    free(err);
}

Test(warn, strict_refuses_a_modulus_in_gpa_and_plain_run_only_warns, .timeout = 60)
{
    char out[FX_PATH], *err;
    snprintf(out, sizeof out, "%s/o", dir);
    const char *strict[] = {"cycles", "configs/paper.ini", "--set", "smp.E_g_MPa=1.668", "--strict", "--out", out, NULL};
    cr_expect_eq(smc(strict, &err), 2, "%s", err);
    cr_expect(strstr(err, "smp.E_g_MPa = 1.668 MPa") && strstr(err, "--strict"), "%s", err);
    cr_expect(!fx_exists(out));
    free(err);
    const char *plain[] = {"run", "configs/paper.ini", "--set", "smp.E_g_MPa=1.668", "--out", out, NULL};
    cr_expect_eq(smc(plain, &err), 0, "%s", err);
    cr_expect_eq(count(err, "warning:"), 1, "%s", err);
    cr_expect(fx_exists(out));
    free(err);
}

/* Inputs in their bands, but 5 A for 40 s heats the wire past 400 degC:
 * the run's own check fails under --strict (exit 1) with nothing written. */
Test(warn, strict_refuses_a_run_that_overheats_and_writes_nothing, .timeout = 60)
{
    char out[FX_PATH], *err;
    snprintf(out, sizeof out, "%s/o", dir);
    const char *a[] = {"run", "configs/paper-experiment.ini", "--set", "protocol.current_A=5", "--set", SHORT_COOL,
                       "--strict", "--out", out, NULL};
    cr_expect_eq(smc(a, &err), 1, "%s", err);
    cr_expect(!strstr(err, "outside its plausible range"), "%s", err);
    cr_expect(strstr(err, "the wire reached") && strstr(err, "nothing written"), "%s", err);
    cr_expect_eq(fx_count(out, ""), 0, "files in %s", out);
    free(err);
}

Test(warn, strict_sweep_refuses_an_axis_outside_its_band_before_any_point)
{
    char cwd[256], text[512], sw[FX_PATH], out[FX_PATH], *err;
    cr_assert(getcwd(cwd, sizeof cwd));
    snprintf(text, sizeof text, "[sweep]\nbase = %s/configs/paper.ini\nsmp.E_g_MPa = 1.668, 1668.1, 2000\n", cwd);
    cr_assert_eq(fx_write(dir, "s.ini", text, sw), 0);
    snprintf(out, sizeof out, "%s/o", dir);
    const char *a[] = {"sweep", sw, "--strict", "--out", out, NULL};
    cr_expect_eq(smc(a, &err), 2, "%s", err);
    cr_expect(strstr(err, "sweep axis smp.E_g_MPa: 1 of 3 values outside its plausible range [500, 5000] MPa "
                          "(the first: 1.668)"), "%s", err);
    cr_expect(!fx_exists(out));
    free(err);
}

/* ---- per-cycle diagnostics ---------------------------------------------- */

/* cycles.csv's xi_min, xi_max and wire temperatures recomputed from
 * timeseries.csv: per cycle (period_s long) the lowest xi and the highest
 * after it, the hottest wire and the coldest after it. */
static void expect_cycles_match_timeseries(const char *out, double period_s)
{
    table cy, ts;
    table_of(out, "cycles.csv", &cy);
    table_of(out, "timeseries.csv", &ts);
    for (int c = 0; c < cy.nrow; c++) {
        double xlo = INFINITY, xhi = -INFINITY, thi = -INFINITY, tlo = INFINITY;
        for (int k = 0; k < ts.nrow; k++) {
            double t = col(&ts, k, "time_s"), xi = col(&ts, k, "sma_xi_mean"), T = col(&ts, k, "wire_temperature_C");
            if (!(k == 0 ? c == 0 : t > c * period_s + 1e-6 && t <= (c + 1) * period_s + 1e-6))
                continue;
            xhi = xi < xlo ? xi : fmax(xhi, xi);
            xlo = fmin(xlo, xi);
            tlo = T > thi ? T : fmin(tlo, T);
            thi = fmax(thi, T);
        }
        cr_expect(fabs(col(&cy, c, "xi_min") - xlo) <= 1e-8 && fabs(col(&cy, c, "xi_max") - xhi) <= 1e-8,
                  "cycle %d: xi %g-%g in cycles.csv, %g-%g in timeseries.csv", c + 1, col(&cy, c, "xi_min"),
                  col(&cy, c, "xi_max"), xlo, xhi);
        cr_expect(fabs(col(&cy, c, "wire_T_max_C") - thi) <= 1e-6 * thi &&
                      fabs(col(&cy, c, "wire_T_min_C") - tlo) <= 1e-6 * thi,
                  "cycle %d: wire %g-%g in cycles.csv, %g-%g in timeseries.csv", c + 1, col(&cy, c, "wire_T_min_C"),
                  col(&cy, c, "wire_T_max_C"), tlo, thi);
    }
}

/* The paper's ramp 26 -> 100 -> 26 degC (isothermal: the wire is at the
 * protocol's temperature) transforms fully each cycle; no warning. */
Test(diag, a_paper_cycle_reports_a_complete_transformation, .timeout = 60)
{
    char out[FX_PATH], *err;
    snprintf(out, sizeof out, "%s/o", dir);
    const char *a[] = {"cycles", "configs/paper.ini", "--cycles", "2", "--strict", "--out", out, NULL};
    cr_assert_eq(smc(a, &err), 0, "%s", err);
    cr_expect(!strstr(err, "warning"), "%s", err);
    table cy;
    table_of(out, "cycles.csv", &cy);
    cr_assert_eq(cy.nrow, 2);
    for (int c = 0; c < 2; c++) {
        cr_expect_eq(col(&cy, c, "transformation_complete"), 1, "cycle %d", c + 1);
        cr_expect_eq(col(&cy, c, "wire_T_max_C"), 100);
        cr_expect_eq(col(&cy, c, "wire_T_min_C"), 26);
        cr_expect(col(&cy, c, "xi_min") <= 0.05 && col(&cy, c, "xi_max") >= 0.95, "xi %g-%g", col(&cy, c, "xi_min"),
                  col(&cy, c, "xi_max"));
    }
    expect_cycles_match_timeseries(out, 120);
    free(err);
}

/* Cooled for 60 s the wire never gets below M_f: every cycle is incomplete,
 * xi never returns above 0.95, and one warning says so (not one per cycle). */
Test(diag, a_wire_that_never_cools_below_mf_reports_an_incomplete_transformation_once, .timeout = 60)
{
    char out[FX_PATH], *err;
    snprintf(out, sizeof out, "%s/o", dir);
    const char *a[] = {"cycles", "configs/paper-experiment.ini", "--cycles", "3", "--set", SHORT_COOL, "--out", out, NULL};
    cr_assert_eq(smc(a, &err), 0, "%s", err);
    cr_expect_eq(count(err, "transformation incomplete"), 1, "%s", err);
    cr_expect(strstr(err, "cycle 1 and 2 more of 3: transformation incomplete") &&
                  strstr(err, "the wire did not cool below M_f") && strstr(err, "M_f 45.7"), "%s", err);
    table cy;
    table_of(out, "cycles.csv", &cy);
    cr_assert_eq(cy.nrow, 3);
    for (int c = 0; c < 3; c++) {
        cr_expect_eq(col(&cy, c, "transformation_complete"), 0, "cycle %d", c + 1);
        cr_expect_gt(col(&cy, c, "wire_T_min_C"), 45.67, "cycle %d cooled to %g", c + 1, col(&cy, c, "wire_T_min_C"));
        cr_expect_lt(col(&cy, c, "xi_max") - col(&cy, c, "xi_min"), 0.95, "cycle %d", c + 1);
        cr_expect_lt(col(&cy, c, "xi_max"), 0.95);
    }
    char *js = slurp_at(out, "summary.json");
    cr_expect(js && strstr(js, "transformation incomplete"), "summary.json lacks the warning");
    expect_cycles_match_timeseries(out, 100);
    free(js);
    free(err);
}

/* sweep.csv: a ramp to 60 degC stays below A_s (56.99 degC shifted up by
 * the stress) and leaves the wire martensitic; to 100 degC it completes.  The
 * limit cycle of one cycle is the whole run. */
Test(diag, sweep_csv_reports_the_limit_cycle, .timeout = 60)
{
    char cwd[256], text[512], sw[FX_PATH], out[FX_PATH], *err;
    cr_assert(getcwd(cwd, sizeof cwd));
    snprintf(text, sizeof text, "[sweep]\nbase = %s/configs/paper.ini\nprotocol.T_max_C = 60, 100\n", cwd);
    cr_assert_eq(fx_write(dir, "s.ini", text, sw), 0);
    snprintf(out, sizeof out, "%s/o", dir);
    const char *a[] = {"sweep", sw, "--threads", "1", "--out", out, NULL};
    cr_assert_eq(smc(a, &err), 0, "%s", err);
    cr_expect(strstr(err, "warning: 1 of 2 points: transformation incomplete"), "%s", err);
    table t;
    table_of(out, "sweep.csv", &t);
    cr_assert_eq(t.nrow, 2);
    cr_expect_eq(col(&t, 0, "transformation_complete"), 0);
    cr_expect_gt(col(&t, 0, "xi_min"), 0.5);
    cr_expect_eq(col(&t, 1, "transformation_complete"), 1);
    for (int r = 0; r < 2; r++) {
        cr_expect_eq(col(&t, r, "limit_max_deflection_mm"), col(&t, r, "max_deflection_mm"));
        cr_expect_eq(col(&t, r, "limit_settled_deflection_mm"), col(&t, r, "settled_deflection_mm"));
        cr_expect_eq(col(&t, r, "wire_T_max_C"), r ? 100 : 60);
        cr_expect_eq(col(&t, r, "wire_T_min_C"), 26);
    }
    free(err);
}
