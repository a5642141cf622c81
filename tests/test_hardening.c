/* Hardening (issue 10): regressions of what the fuzzers and reviews found,
 * forced failures through the CLI (absurd parameters, a step budget, a table
 * with a jump, NaN in the residual, unwritable outputs; alone and as sweep
 * points), SIGKILL at random moments of smc run / sweep / diagnose, and a
 * table of bad inputs with their messages and exit codes.
 *
 * Everything runs on a tiny model (2 elements, 4 + 4 fibre layers, 5 s + 5 s
 * ramp, 20 samples): one run is a few milliseconds. */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <sys/prctl.h>
#include <time.h>

#include <gsl/gsl_errno.h>

#include "fixtures.h"
#include "smc/config.h"
#include "smc/diagnose.h"
#include "smc/instrument.h"
#include "smc/measured.h"
#include "smc/sweep.h"

#define TINY "[beam]\nelements = 2\n[section]\nsma_cells = 4\nsmp_thickness_cells = 4\n" \
             "[protocol]\nheat_time_s = 5\ncool_time_s = 5\n[output]\nsamples_per_cycle = 20\n"

/* ---- helpers --------------------------------------------------------------------- */

static char *slurp_at(const char *dir, const char *name)
{
    char p[FX_PATH + 64];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return fx_slurp(p);
}

/* Every needle must be in hay (NULL-terminated list). */
static void expect_in(const char *what, const char *hay, const char *const *needles)
{
    for (size_t k = 0; needles[k]; k++)
        cr_expect(hay && strstr(hay, needles[k]), "%s lacks '%s':\n%s", what, needles[k], hay ? hay : "(none)");
}

/* Run smc (args NULL-terminated) in dir, expect exit code ex and every needle
 * in its stderr. */
static void expect_smc(const char *dir, const char *const *args, int ex, const char *const *needles)
{
    int rc = fx_run_smc(dir, args);
    char *err = slurp_at(dir, "stderr.txt");
    cr_expect_eq(rc, ex, "smc %s ...: exit %d, expected %d; stderr:\n%s", args[0], rc, ex, err ? err : "");
    expect_in("stderr", err, needles);
    free(err);
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* ---- fuzz and review regressions ------------------------------------------------ */

/* fuzz_config: a table_file path longer than inih's 200-character line loaded
 * through --set or a short relative name in a deep directory, but the file
 * smc_config_write wrote (calibration.ini is written that way) could not be
 * read back ("line longer than 198 characters").  Long key lines are now read
 * by the config reader itself. */
Test(fuzz_regressions, config_with_a_long_table_file_reads_back_after_write)
{
    /* the crashing input, byte for byte (a relative table_file resolved against
     * the memfd's directory came out longer than inih's line) */
    static const unsigned char crash[] =
        "\000\000\000\000\020\223kness= 4\n[protocol]]he\377\377\377\377\377\377\377\377\377cycles\377\377\377\n"
        "kind = table\ntable_file = t.csv*********'************************************************"
        "jjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjjj"
        "*********************************************************\n";
    char dir[FX_DIR], in[FX_PATH], back[FX_PATH], deep[FX_PATH];
    fx_mkdtemp(dir);
    snprintf(in, sizeof in, "%s/crash.ini", dir);
    FILE *f = fopen(in, "wb");
    cr_assert(f);
    fwrite(crash, 1, sizeof crash - 1, f);
    fclose(f);
    /* the same in a clean form: a 300-character path, comment after it */
    char text[1200], path[400];
    memset(path, 'p', 300);
    path[0] = '/';
    path[300] = '\0';
    snprintf(text, sizeof text, "[protocol]\nkind = table\ntable_file = %s ; a comment\n[sma]\nMs_C = 60\n", path);
    cr_assert_eq(fx_write(dir, "long.ini", text, deep), 0);
    const char *inputs[2] = {in, deep};
    for (int k = 0; k < 2; k++) {
        smc_params p, q;
        smc_error e = {0, ""};
        cr_assert_eq(smc_config_load(inputs[k], &p, &e), SMC_OK, "%s: %s", inputs[k], e.msg);
        if (k == 1) {
            cr_expect_str_eq(p.protocol.table_file, path);
            cr_expect_eq(p.sma.Ms_C, 60);
        }
        snprintf(back, sizeof back, "%s/back%d.ini", dir, k);
        f = fopen(back, "w");
        cr_assert(f);
        cr_assert_eq(smc_config_write(&p, f, &e), SMC_OK, "%s", e.msg);
        fclose(f);
        cr_assert_eq(smc_config_load(back, &q, &e), SMC_OK, "written config does not read back: %s", e.msg);
        cr_expect_str_eq(q.protocol.table_file, p.protocol.table_file);
    }
    /* still refused: a key line over 1024 characters, and long non-key lines */
    char huge[1200];
    memset(huge, 'x', 1100);
    huge[1100] = '\0';
    snprintf(text, sizeof text, "[protocol]\ntable_file = %.1000s%s\n", huge, "yyyyyyyyyyyyyyyyyyyyyyyyyyyyyyyyyyyyyyy");
    cr_assert_eq(fx_write(dir, "huge.ini", text, back), 0);
    smc_params p;
    smc_error e = {0, ""};
    cr_expect_eq(smc_config_load(back, &p, &e), SMC_EPARSE);
    cr_expect(strstr(e.msg, "huge.ini:2: line longer than 1024 characters"), "%s", e.msg);
    snprintf(text, sizeof text, "[sma]\n%.300s\n", huge);
    cr_assert_eq(fx_write(dir, "junk.ini", text, back), 0);
    cr_expect_eq(smc_config_load(back, &p, &e), SMC_EPARSE);
    cr_expect(strstr(e.msg, "junk.ini:2: line longer than 198 characters"), "%s", e.msg);
    fx_rmtree(dir);
}

/* fuzz_sweep (UBSan: nan is outside the range of int): a text key
 * (output.shape_times_s, protocol.table_file) accepted as an axis held NaN
 * values, cast to int for every point, and the key was never set.  Text keys
 * cannot be swept. */
Test(fuzz_regressions, sweep_of_a_text_key_is_refused)
{
    static const char crash[] = "[sweep]\nbase = base.ini\ngeometry.thickness_mm= 4.3:.1:52.20\n"
                                "output.shape_times_s= square_shape = square, rpe_t\n";
    char dir[FX_DIR], base[FX_PATH], sw[FX_PATH];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "base.ini", TINY, base), 0);
    const char *texts[] = {crash, "[sweep]\nbase = base.ini\nprotocol.table_file = a.csv, b.csv\n"};
    const char *want[] = {"s.ini:4: output.shape_times_s is a text key and cannot be swept",
                          "s.ini:3: protocol.table_file is a text key and cannot be swept"};
    for (int k = 0; k < 2; k++) {
        cr_assert_eq(fx_write(dir, "s.ini", texts[k], sw), 0);
        smc_sweep *s = NULL;
        smc_error e = {0, ""};
        cr_expect_eq(smc_sweep_load(sw, &s, &e), SMC_EINVAL, "case %d loaded", k);
        cr_expect(strstr(e.msg, want[k]), "case %d: %s", k, e.msg);
        smc_sweep_free(s);
    }
    fx_rmtree(dir);
}

/* fuzz_sweep (a loaded sweep of 0 points): axes were parsed in file order
 * with the mode of that moment, so "mode = lhs" (or zip) after an axis line
 * left the axis as the wrong kind: an lhs draw over a range never set put
 * every point at 0 (a wrong sweep that ran without a word), a zip over an
 * lhs range had no points.  The axes are parsed after the whole file. */
Test(fuzz_regressions, mode_after_the_axes_applies_to_them)
{
    static const char crash[] = "[sweep]\nbase= i\nmode = lhs\n\nsma.CM_MPa_per_C = 5:12\n[sweep]\nbase =base.ini\nmode= zip";
    char dir[FX_DIR], base[FX_PATH], sw[FX_PATH];
    smc_sweep *s = NULL;
    smc_error e = {0, ""};
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "base.ini", TINY, base), 0);
    cr_assert_eq(fx_write(dir, "s.ini", crash, sw), 0);
    cr_assert_eq(smc_sweep_load(sw, &s, &e), SMC_OK, "%s", e.msg);
    cr_expect_eq(s->mode, SMC_SWEEP_ZIP);
    cr_expect_eq(s->npoints, 8, "%zu points", s->npoints);
    smc_sweep_free(s);
    cr_assert_eq(fx_write(dir, "s.ini", "[sweep]\nbase = base.ini\nsmp.Tg_C = 38:46\nmode = lhs\nsamples = 3\n", sw), 0);
    cr_assert_eq(smc_sweep_load(sw, &s, &e), SMC_OK, "%s", e.msg);
    cr_expect_eq(s->npoints, 3);
    for (size_t i = 0; i < s->npoints; i++) {
        smc_params p;
        double in[SMC_SWEEP_MAX_AXES];
        cr_assert_eq(smc_sweep_point(s, i, &p, in, &e), SMC_OK, "%s", e.msg);
        cr_expect(p.smp.Tg_C >= 38 && p.smp.Tg_C <= 46, "point %zu: Tg %g", i, p.smp.Tg_C);
    }
    smc_sweep_free(s);
    fx_rmtree(dir);
}

/* Review of the sweep parser (UBSan's float-cast-overflow under clang): a
 * range bound or step of nan/inf made the value count NaN, the cast to long
 * undefined, and the sweep loaded with 0 points (smc sweep exit 0, an empty
 * sweep.csv).  Ranges take finite numbers only. */
Test(fuzz_regressions, sweep_range_with_nan_or_inf_is_refused)
{
    char dir[FX_DIR], base[FX_PATH], sw[FX_PATH];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "base.ini", TINY, base), 0);
    const char *specs[] = {"nan:1", "0:nan:1", "0:inf", "-inf:0", "0:1e308:inf"};
    for (size_t k = 0; k < sizeof specs / sizeof specs[0]; k++) {
        char text[256];
        snprintf(text, sizeof text, "[sweep]\nbase = base.ini\nsmp.Tg_C = %s\n", specs[k]);
        cr_assert_eq(fx_write(dir, "s.ini", text, sw), 0);
        smc_sweep *s = NULL;
        smc_error e = {0, ""};
        cr_expect_eq(smc_sweep_load(sw, &s, &e), SMC_EPARSE, "'%s' loaded (%zu points)", specs[k], s ? s->npoints : 0);
        cr_expect(strstr(e.msg, "s.ini:3: smp.Tg_C") && strstr(e.msg, "a range is a:b or a:step:b with numbers"),
                  "'%s': %s", specs[k], e.msg);
        smc_sweep_free(s);
    }
    fx_rmtree(dir);
}

/* fuzz_sweep (a timeout under ASan): every value of a range cost a
 * reallocation and a full registry default set, so a million-value axis took
 * 3 s to load (and more than 10 minutes under ASan, quadratic).  Now 0.3 s. */
Test(fuzz_regressions, million_value_sweep_axis_loads_quickly, .timeout = 120)
{
    char dir[FX_DIR], base[FX_PATH], sw[FX_PATH];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "base.ini", TINY, base), 0);
    cr_assert_eq(fx_write(dir, "s.ini", "[sweep]\nbase = base.ini\nsmp.Tg_C = 0:0.0001:100\n", sw), 0);
    smc_sweep *s = NULL;
    smc_error e = {0, ""};
    double t0 = now_s();
    cr_assert_eq(smc_sweep_load(sw, &s, &e), SMC_OK, "%s", e.msg);
    double dt = now_s() - t0;
    cr_expect_eq(s->npoints, 1000001);
    cr_expect(fabs(s->axes[0].values[1000000] - 100) < 1e-9 && fabs(s->axes[0].values[123457] - 12.3457) < 1e-12,
              "values %.17g %.17g", s->axes[0].values[1000000], s->axes[0].values[123457]);
    cr_log_info("million-value axis loaded in %.2f s", dt);
    cr_expect(dt < 30, "load took %.1f s", dt); /* 0.3 s; the limit leaves room for sanitizers */
    smc_sweep_free(s);
    fx_rmtree(dir);
}

/* Review of the measured-run reader: a "# set" override longer than its
 * 319-character slot was cut short and applied (a different number or path,
 * silently), and a 65th one was dropped; the metadata lines were read with a
 * 1024-byte fgets, so after a longer line every line number was off.  Now
 * both are errors naming file and line, and line numbers count real lines. */
Test(review_regressions, measured_set_lines_that_do_not_fit_are_errors)
{
    char dir[FX_DIR], path[FX_PATH], text[8192];
    smc_measured *m = NULL;
    smc_error e = {0, ""};
    fx_mkdtemp(dir);
    int n = snprintf(text, sizeof text, "# set protocol.heat_time_s = 5.");
    memset(text + n, '0', 330);
    snprintf(text + n + 330, sizeof text - (size_t)n - 330, "1\ntime_s,deflection_mm\n0,0\n1,1\n");
    cr_assert_eq(fx_write(dir, "long.csv", text, path), 0);
    cr_expect_eq(smc_measured_read(path, &m, &e), SMC_EPARSE);
    cr_expect(strstr(e.msg, "long.csv:1: '# set' override longer than 319 characters"), "%s", e.msg);
    n = 0;
    for (int k = 0; k < 65; k++)
        n += snprintf(text + n, sizeof text - (size_t)n, "# set protocol.cycles = %d\n", k % 3 + 1);
    snprintf(text + n, sizeof text - (size_t)n, "time_s,deflection_mm\n0,0\n1,1\n");
    cr_assert_eq(fx_write(dir, "many.csv", text, path), 0);
    cr_expect_eq(smc_measured_read(path, &m, &e), SMC_EPARSE);
    cr_expect(strstr(e.msg, "many.csv:65: more than 64 '# set' lines"), "%s", e.msg);
    /* a 2000-character comment before a bad override: the line number is right */
    n = snprintf(text, sizeof text, "# ");
    memset(text + n, 'c', 2000);
    snprintf(text + n + 2000, sizeof text - (size_t)n - 2000, "\n# set sma.Ms_CC = 3\ntime_s,deflection_mm\n0,0\n1,1\n");
    cr_assert_eq(fx_write(dir, "comment.csv", text, path), 0);
    cr_assert_eq(smc_measured_read(path, &m, &e), SMC_OK, "%s", e.msg);
    smc_params p;
    smc_params_default(&p);
    cr_expect_eq(smc_measured_apply_sets(m, &p, &e), SMC_EKEY);
    cr_expect(strstr(e.msg, "comment.csv:2: --set sma.Ms_CC=3: unknown key"), "%s", e.msg);
    smc_measured_free(m);
    fx_rmtree(dir);
}

/* Review of --set: a value longer than 511 characters (or a key longer than
 * 129) was refused as "expected section.key=value"; now the message says
 * what is wrong. */
Test(review_regressions, long_set_value_says_it_is_too_long)
{
    char a[700];
    smc_params p;
    smc_error e = {0, ""};
    smc_params_default(&p);
    int n = snprintf(a, sizeof a, "protocol.table_file=");
    memset(a + n, 'a', 600);
    a[n + 600] = '\0';
    cr_expect_eq(smc_config_apply_set(&p, a, &e), SMC_ERANGE);
    cr_expect(strstr(e.msg, "value longer than 511 characters"), "%s", e.msg);
    memset(a, 's', 200);
    snprintf(a + 200, sizeof a - 200, ".key=1");
    cr_expect_eq(smc_config_apply_set(&p, a, &e), SMC_EKEY);
    cr_expect(strstr(e.msg, "key longer than 129 characters"), "%s", e.msg);
}

/* Review of smc calibrate: calibration.ini is smc_config_write's output,
 * whose failure (a text value INI cannot carry, e.g. a table_file with " ;")
 * was ignored: the file was committed cut short after protocol.cycles (every
 * later section missing, so their defaults would silently apply) with exit 0.
 * Now exit 2 naming the key, and no file. */
Test(review_regressions, calibration_ini_is_never_cut_short, .timeout = 60)
{
    char dir[FX_DIR], dma[FX_PATH], out[FX_PATH], text[4096];
    fx_mkdtemp(dir);
    int n = snprintf(text, sizeof text, "temperature_C,storage_modulus_MPa,tan_delta\n");
    for (int k = 0; k < 20; k++) { /* a glass transition around 45 degC */
        double T = 5 * k, E = 10 + 2500 / (1 + exp((T - 45) / 4)), td = 0.05 + 0.5 * exp(-pow((T - 50) / 8, 2));
        n += snprintf(text + n, sizeof text - (size_t)n, "%g,%.6g,%.6g\n", T, E, td);
    }
    cr_assert_eq(fx_write(dir, "dma.csv", text, dma), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *args[] = {"calibrate", "smp", "--dma", dma, "--set", "protocol.table_file=/tmp/a ;b", "--out", out, NULL};
    const char *want[] = {"protocol.table_file = '/tmp/a ;b' cannot be written to an INI file", NULL};
    expect_smc(dir, args, 2, want);
    cr_expect_eq(fx_count(out, ""), 0, "files in %s", out);
    const char *ok[] = {"calibrate", "smp", "--dma", dma, "--out", out, NULL};
    cr_assert_eq(fx_run_smc(dir, ok), 0);
    char *ini = slurp_at(out, "calibration.ini");
    cr_expect(ini && strstr(ini, "[effects]") && strstr(ini, "bond_stiffness_N_per_mm2 = "), "calibration.ini incomplete");
    free(ini);
    fx_rmtree(dir);
}

/* Review of smc sweep: sweep.json printed the sweep and base paths raw, so a
 * quote or backslash in a folder name made it invalid JSON.  Now escaped. */
Test(review_regressions, sweep_json_escapes_its_paths, .timeout = 60)
{
    char dir[FX_DIR], sub[FX_DIR + 16], cfg[FX_PATH], sw[FX_PATH], out[FX_PATH + 8];
    fx_mkdtemp(dir);
    snprintf(sub, sizeof sub, "%s/q\"u\\ote", dir);
    cr_assert_eq(mkdir(sub, 0755), 0);
    cr_assert_eq(fx_write(sub, "tiny.ini", TINY, cfg), 0);
    cr_assert_eq(fx_write(sub, "s.ini", "[sweep]\nbase = tiny.ini\nsmp.Tg_C = 40, 44\n", sw), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *args[] = {"sweep", sw, "--out", out, "--threads", "1", NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    char *js = slurp_at(out, "sweep.json");
    cr_expect(js && strstr(js, "q\\\"u\\\\ote/s.ini\"") && strstr(js, "q\\\"u\\\\ote/tiny.ini\""),
              "sweep.json: %s", js ? js : "");
    free(js);
    fx_rmtree(sub);
    fx_rmtree(dir);
}

/* ---- forced failures ------------------------------------------------------------ */

/* smc run TINY --set each of sets (NULL-terminated) --out DIR/out: expect exit
 * ex, every needle in stderr, and no file at all in the output folder. */
static void forced_run(const char *const *sets, int ex, const char *const *needles)
{
    char dir[FX_DIR], cfg[FX_PATH], out[FX_PATH];
    const char *args[32] = {"run", cfg, "--out", out};
    int n = 4;
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    for (size_t k = 0; sets[k] && n < 30; k++) {
        args[n++] = "--set";
        args[n++] = sets[k];
    }
    args[n] = NULL;
    expect_smc(dir, args, ex, needles);
    cr_expect_eq(fx_count(out, ""), 0, "files in %s after a failed run", out);
    fx_rmtree(dir);
}

/* Every modulus at its lower bound and the strip's own weight: no equilibrium
 * at the start.  (The SMP moduli alone at their bounds still run: the wire
 * carries the strip; see the next test.) */
Test(forced, moduli_near_zero_under_self_weight_fail_at_t0)
{
    const char *sets[] = {"smp.E_g_MPa=1e-3", "smp.E_r_MPa=1e-4", "sma.E_A_MPa=1", "sma.E_M_MPa=1",
                          "effects.self_weight=on", "beam.elements=16", NULL};
    const char *want[] = {"smc run: equilibrium correction did not converge at t = 0 s", NULL};
    forced_run(sets, 1, want);
}

Test(forced, smp_moduli_at_their_lower_bounds_still_give_complete_results)
{
    char dir[FX_DIR], cfg[FX_PATH], out[FX_PATH];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *args[] = {"run", cfg, "--set", "smp.E_g_MPa=1e-3", "--set", "smp.E_r_MPa=1e-4", "--out", out, NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    char *js = slurp_at(out, "summary.json"), *ts = slurp_at(out, "timeseries.csv");
    cr_assert(js && ts);
    double mx = NAN;
    const char *k = strstr(js, "\"max_deflection_mm\": ");
    cr_assert(k && sscanf(k + 21, "%lf", &mx) == 1);
    cr_expect(isfinite(mx) && fabs(mx) < 80, "max deflection %g", mx);
    cr_expect(!strstr(ts, "nan") && !strstr(ts, "inf"), "non-finite values in timeseries.csv");
    free(js);
    free(ts);
    fx_rmtree(dir);
}

/* rtol = 1e-16 is outside the registry's range: a config error, nothing run. */
Test(forced, tolerance_1e_16_is_refused_as_out_of_range)
{
    const char *sets[] = {"solver.rtol=1e-16", NULL};
    const char *want[] = {"--set solver.rtol=1e-16", "out of range", "allowed: [1e-12, 0.1]", NULL};
    forced_run(sets, 2, want);
}

/* atol = 1e-16 (its lower bound) with rtol 1e-12: IDA cannot meet it. */
Test(forced, tolerances_at_their_bounds_fail_naming_the_time)
{
    const char *sets[] = {"solver.rtol=1e-12", "solver.atol=1e-16", NULL};
    const char *want[] = {"smc run: IDA failed at t = ", NULL};
    forced_run(sets, 1, want);
}

Test(forced, step_budget_of_10_fails_naming_the_time)
{
    const char *sets[] = {"solver.max_steps=10", NULL};
    const char *want[] = {"smc run: IDA failed at t = ", "IDA_TOO_MUCH_WORK", "mxstep", NULL};
    forced_run(sets, 1, want);
}

/* A temperature table that jumps: at one instant (two rows with one time)
 * it is bad data naming file and row; over 1e-12 s the solver cannot follow
 * and says where. */
Test(forced, temperature_table_with_a_jump)
{
    char dir[FX_DIR], cfg[FX_PATH], tab[FX_PATH], set[FX_PATH + 32], out[FX_PATH];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    cr_assert_eq(fx_write(dir, "jump0.csv", "time_s,temperature_C\n0,26\n2,26\n2,100\n6,100\n10,26\n", tab), 0);
    snprintf(set, sizeof set, "protocol.table_file=%s", tab);
    const char *args[] = {"run", cfg, "--set", "protocol.kind=table", "--set", set, "--out", out, NULL};
    const char *want0[] = {"jump0.csv: temperature table row 3: time_s 2 not after 2", NULL};
    expect_smc(dir, args, 2, want0);
    cr_expect_eq(fx_count(out, ""), 0);
    cr_assert_eq(fx_write(dir, "jump.csv", "time_s,temperature_C\n0,26\n2,26\n2.000000000001,100\n6,100\n10,26\n", tab), 0);
    snprintf(set, sizeof set, "protocol.table_file=%s", tab);
    const char *want1[] = {"smc run: ", "at t = 2 s", NULL};
    expect_smc(dir, args, 1, want1);
    cr_expect_eq(fx_count(out, ""), 0);
    fx_rmtree(dir);
}

/* NaN produced inside the residual, three ways through the public config:
 *  - u T_g = 3000 makes the glassy fraction's tanh differences 0/0 at every
 *    temperature (smp.c falls back to tanh(a) - tanh(b) beyond |a| = 300):
 *    caught at the start;
 *  - the same 0/0 only at and below 0 degC (u T_g = 300, v = 1, T_l = -10)
 *    under a table that cools to exactly 0 degC at its first breakpoint
 *    (t = 5 s) and warms again: NaN at the first restart, the consistent
 *    rates' residuals.  (sma.H = 0 with thermal expansion and
 *    viscoelasticity did this until a fibre whose reverse T_eff is +inf,
 *    past A_f, no longer enters the reverse branch there);
 *  - the same 0/0 under a table that cools to -20 degC: the residual is NaN from
 *    t = 9.1667 s on.  IDA cuts its step towards that time until the step
 *    budget is spent; the solver keeps the earliest non-finite residual past
 *    the time reached and names it (before, the message was IDA's
 *    IDA_TOO_MUCH_WORK alone). */
Test(forced, nan_in_the_residual_at_the_start)
{
    const char *sets[] = {"smp.u_per_C=10", "smp.Tg_C=300", NULL};
    const char *want[] = {"smc run: non-finite residual at t = 0 s", NULL};
    forced_run(sets, 1, want);
}

Test(forced, nan_in_the_residual_at_the_first_restart)
{
    char dir[FX_DIR], tab[FX_PATH], set[FX_PATH + 32];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "zero.csv", "time_s,temperature_C\n0,26\n5,0\n10,26\n", tab), 0);
    snprintf(set, sizeof set, "protocol.table_file=%s", tab);
    const char *sets[] = {"protocol.kind=table", set, "smp.u_per_C=1", "smp.Tg_C=300", "smp.v_per_C=1",
                          "smp.Tl_C=-10", NULL};
    const char *want[] = {"smc run: non-finite residual at t = 5 s (restart)", NULL};
    forced_run(sets, 1, want);
    fx_rmtree(dir);
}

Test(forced, nan_in_the_residual_mid_run)
{
    char dir[FX_DIR], tab[FX_PATH], set[FX_PATH + 32];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "cold.csv", "time_s,temperature_C\n0,26\n5,100\n10,-20\n", tab), 0);
    snprintf(set, sizeof set, "protocol.table_file=%s", tab);
    const char *sets[] = {"protocol.kind=table", set, "smp.u_per_C=1", "smp.Tg_C=300", "smp.v_per_C=1",
                          "smp.Tl_C=-10", NULL};
    const char *want[] = {"smc run: non-finite residual at t = 9.1666", "IDA stopped at t = 9.1666",
                          "IDA_TOO_MUCH_WORK", NULL};
    forced_run(sets, 1, want);
    fx_rmtree(dir);
}

/* An output folder that cannot exist (its parent is a regular file; /proc
 * takes no new directories, even from root): exit 3 naming the folder, before
 * any simulation, for run, synth, sweep and diagnose. */
Test(forced, unwritable_output_folder)
{
    char dir[FX_DIR], cfg[FX_PATH], file[FX_PATH], bad[FX_PATH + 16], badcsv[FX_PATH + 16], sw[FX_PATH], data[FX_PATH];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    cr_assert_eq(fx_write(dir, "afile", "not a directory\n", file), 0);
    cr_assert_eq(fx_write(dir, "s.ini", "[sweep]\nbase = tiny.ini\nsmp.Tg_C = 40, 44\n", sw), 0);
    snprintf(bad, sizeof bad, "%s/out", file);
    snprintf(badcsv, sizeof badcsv, "%s/out/data.csv", file);
    const char *want[] = {"cannot create directory", "afile", "exists and is not a directory", NULL};
    const char *run[] = {"run", cfg, "--out", bad, NULL};
    expect_smc(dir, run, 3, want);
    const char *runp[] = {"run", cfg, "--out", "/proc/forbidden/out", NULL};
    const char *wantp[] = {"cannot create directory '/proc/forbidden'", NULL};
    expect_smc(dir, runp, 3, wantp);
    const char *synth[] = {"synth", cfg, "--out", badcsv, NULL};
    expect_smc(dir, synth, 3, want);
    const char *sweep[] = {"sweep", sw, "--out", bad, "--threads", "1", NULL};
    expect_smc(dir, sweep, 3, want);
    snprintf(data, sizeof data, "%s/data.csv", dir);
    const char *mk[] = {"synth", cfg, "--out", data, NULL};
    cr_assert_eq(fx_run_smc(dir, mk), 0);
    const char *diag[] = {"diagnose", cfg, data, "--only", "measurement", "--threads", "1", "--quiet", "--out", bad, NULL};
    const char *wantd[] = {"afile", NULL};
    expect_smc(dir, diag, 3, wantd);
    cr_expect(fx_exists(file) && fx_count(dir, "") == 6, "unexpected files in %s", dir); /* tiny, afile, s, data, std* */
    fx_rmtree(dir);
}

/* The same failures as sweep points: each failed row records its error, the
 * others are computed, the sweep ends with exit 0; a resumed run keeps the
 * errors (from the journal). */
Test(forced, failing_points_record_their_error_and_the_sweep_goes_on, .timeout = 60)
{
    char dir[FX_DIR], cfg[FX_PATH], sw[FX_PATH], out[FX_PATH];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    /* points: 0 nominal, 1 step budget 10, 2 NaN at t = 0, 3 tolerances at
     * their bounds, 4 moduli at their bounds under self weight, 5 nominal */
    cr_assert_eq(fx_write(dir, "s.ini",
                          "[sweep]\nbase = tiny.ini\nmode = zip\n"
                          "solver.max_steps = 100000, 10, 100000, 100000, 100000, 100000\n"
                          "smp.u_per_C = 0.1975, 0.1975, 10, 0.1975, 0.1975, 0.1975\n"
                          "smp.Tg_C = 44.59, 44.59, 300, 44.59, 44.59, 44.59\n"
                          "solver.rtol = 1e-6, 1e-6, 1e-6, 1e-12, 1e-6, 1e-6\n"
                          "solver.atol = 1e-8, 1e-8, 1e-8, 1e-16, 1e-8, 1e-8\n"
                          "smp.E_g_MPa = 1668.1, 1668.1, 1668.1, 1668.1, 1e-3, 1668.1\n"
                          "smp.E_r_MPa = 1.64715, 1.64715, 1.64715, 1.64715, 1e-4, 1.64715\n"
                          "sma.E_A_MPa = 78000, 78000, 78000, 78000, 1, 78000\n"
                          "sma.E_M_MPa = 28000, 28000, 28000, 28000, 1, 28000\n"
                          "effects.self_weight = off, off, off, off, on, off\n"
                          "beam.elements = 2, 2, 2, 2, 16, 2\n",
                          sw),
                 0);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *args[] = {"sweep", sw, "--out", out, "--threads", "2", NULL};
    const char *want[] = {NULL};
    for (int pass = 0; pass < 2; pass++) {
        expect_smc(dir, args, 0, want);
        char *csv = slurp_at(out, "sweep.csv"), *so = slurp_at(dir, "stdout.txt");
        cr_assert(csv);
        cr_expect(so && strstr(so, pass ? "computed 0, resumed 6, failed 4" : "computed 6, resumed 0, failed 4"),
                  "stdout: %s", so ? so : "");
        const char *status[6] = {",ok,\"\"", ",failed,\"IDA failed at t = ", ",failed,\"non-finite residual at t = 0 s",
                                 ",failed,\"IDA failed at t = ", ",failed,\"equilibrium correction did not converge at t = 0 s",
                                 ",ok,\"\""};
        const char *line = strchr(csv, '\n');
        cr_assert(line && !strncmp(csv, "point,solver.max_steps,smp.u_per_C", 34));
        for (int i = 0; i < 6; i++) {
            cr_assert(line);
            line++;
            const char *eol = strchr(line, '\n');
            char row[1024];
            snprintf(row, sizeof row, "%.*s", eol ? (int)(eol - line) : (int)strlen(line), line);
            cr_expect(strstr(row, status[i]), "row %d: %s (expected %s)", i, row, status[i]);
            cr_expect(i == 0 || i == 5 ? !strstr(row, "nan") : strstr(row, ",nan,nan,nan,nan,0,") != NULL,
                      "row %d metrics: %s", i, row);
            line = eol;
        }
        free(csv);
        free(so);
    }
    fx_rmtree(dir);
}

/* ---- nothing lost: SIGKILL at random moments ------------------------------------ */

/* Start $SMC_BIN with args (stdout, stderr to /dev/null); returns the pid. */
static pid_t spawn_smc(const char *const *args)
{
    const char *bin = getenv("SMC_BIN") ? getenv("SMC_BIN") : "build/smc";
    const char *argv[32] = {bin};
    int n = 1;
    for (; args[n - 1] && n < 31; n++)
        argv[n] = args[n - 1];
    argv[n] = NULL;
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        int fd = open("/dev/null", O_WRONLY);
        if (fd < 0 || dup2(fd, 1) < 0 || dup2(fd, 2) < 0)
            _exit(126);
        execv(bin, (char *const *)argv);
        _exit(127);
    }
    return pid;
}

/* Run args to the end; wall time in *dt.  Returns the exit status. */
static int run_timed(const char *const *args, double *dt)
{
    double t0 = now_s();
    int st;
    pid_t pid = spawn_smc(args);
    cr_assert(pid > 0 && waitpid(pid, &st, 0) == pid);
    *dt = now_s() - t0;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* Seeded uniform in [0, 1) (a private LCG: the kill moments repeat). */
static double lcg(unsigned long long *s)
{
    *s = *s * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(*s >> 11) / 9007199254740992.0;
}

/* Start args, SIGKILL after delay_s; 1 if it was still running then. */
static int kill_after(const char *const *args, double delay_s)
{
    int st;
    pid_t pid = spawn_smc(args);
    cr_assert(pid > 0);
    struct timespec ts = {(time_t)delay_s, (long)((delay_s - floor(delay_s)) * 1e9)};
    nanosleep(&ts, NULL);
    int killed = kill(pid, SIGKILL) == 0;
    cr_assert_eq(waitpid(pid, &st, 0), pid);
    return killed && WIFSIGNALED(st);
}

/* text without the number after each `key` (a wall time, a count). */
static char *mask_after(char *text, const char *const *keys)
{
    for (size_t k = 0; text && keys[k]; k++)
        for (char *s = strstr(text, keys[k]); s; s = strstr(s + 1, keys[k])) {
            char *v = s + strlen(keys[k]), *e = v;
            while (*e && (isdigit((unsigned char)*e) || strchr(".-+e", *e)))
                e++;
            memmove(v, e, strlen(e) + 1);
        }
    return text;
}

static const char *const wall_keys[] = {"\"wall_time_s\": ", "\"wall_s\": ", "Wall time ", "\"computed\": ",
                                        "\"resumed\": ", NULL};

/* text without the rest of the line after each `key` (the command line,
 * which names the output folder: out or ref). */
static char *mask_line(char *text, const char *key)
{
    for (char *s = text ? strstr(text, key) : NULL; s; s = strstr(s + 1, key)) {
        char *v = s + strlen(key);
        memmove(v, v + strcspn(v, "\n"), strlen(v + strcspn(v, "\n")) + 1);
    }
    return text;
}

/* Each output file of out is absent or equal to the one in ref (text files,
 * wall times masked; PNGs complete); other entries are only temporaries. */
static void check_outputs(const char *out, const char *ref, const char *const *names, int iter, int *present)
{
    for (size_t k = 0; names[k]; k++) {
        char p[FX_PATH + 64];
        snprintf(p, sizeof p, "%s/%s", out, names[k]);
        if (!fx_exists(p))
            continue;
        (*present)++;
        if (strstr(names[k], ".png")) {
            cr_expect(fx_png_complete(p), "kill %d: %s is not a complete PNG", iter, p);
            continue;
        }
        char *a = mask_line(mask_after(slurp_at(out, names[k]), wall_keys), "\"command_line\": "),
             *b = mask_line(mask_after(slurp_at(ref, names[k]), wall_keys), "\"command_line\": ");
        cr_expect(a && b && !strcmp(a, b), "kill %d: %s differs from the uninterrupted run's", iter, p);
        free(a);
        free(b);
    }
}

/* Entries of dir that are neither one of names nor a temporary file (".tmp."
 * in the name: an atomic file's or a plot's, of a killed run); *tmps counts
 * those. */
static int strangers(const char *dir, const char *const *names, int *tmps)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    int n = 0;
    if (!d)
        return 0;
    while ((e = readdir(d))) {
        int known = !strcmp(e->d_name, ".") || !strcmp(e->d_name, "..");
        for (size_t k = 0; !known && names[k]; k++)
            known = !strcmp(e->d_name, names[k]);
        if (!known && strstr(e->d_name, ".tmp.")) {
            (*tmps)++;
            known = 1;
        }
        n += !known;
    }
    closedir(d);
    return n;
}

#define KILLS 20

/* Kill args KILLS times at seeded random moments in [0, T) (T: the
 * uninterrupted run's wall time), checking after each kill that out holds
 * only files of `allowed` (and temporaries) and that each of `compared` is
 * absent or equal to ref's. */
static void kill_loop(const char *what, const char *const *args, const char *out, const char *ref,
                      const char *const *allowed, const char *const *compared, double t_ref,
                      unsigned long long seed)
{
    int killed = 0, present = 0, tmps = 0;
    double t0 = now_s();
    /* a killed smc leaves its gnuplot running: adopt such orphans so that
     * they can be waited for below */
    prctl(PR_SET_CHILD_SUBREAPER, 1);
    for (int i = 0; i < KILLS; i++) {
        killed += kill_after(args, t_ref * lcg(&seed));
        check_outputs(out, ref, compared, i, &present);
        cr_expect_eq(strangers(out, allowed, &tmps), 0, "kill %d: unexpected files in %s", i, out);
    }
    cr_log_info("%s: %d kills at seeded random moments in [0, %.3f s), %d of them mid-run; %d complete output "
                "files and %d temporaries seen after them; %.1f s", what, KILLS, t_ref, killed, present, tmps,
                now_s() - t0);
    /* orphaned gnuplots of killed runs may still be drawing into their own
     * temporaries: let them finish before the run that must clean up */
    while (waitpid(-1, NULL, 0) > 0)
        ;
}

/* The run after the kills completes, matches ref and leaves no temporary. */
static void final_run(const char *const *args, const char *out, const char *ref, const char *const *allowed,
                      const char *const *compared)
{
    double t;
    int present = 0, tmps = 0, n = 0;
    cr_assert_eq(run_timed(args, &t), 0);
    check_outputs(out, ref, compared, KILLS, &present);
    cr_expect_eq(strangers(out, allowed, &tmps), 0);
    cr_expect_eq(tmps, 0, "%d stale temporaries left in %s after a complete run", tmps, out);
    while (compared[n])
        n++;
    cr_expect_eq(present, n, "%d of %d files after a complete run", present, n);
}

Test(killed, run_outputs_are_absent_or_complete, .timeout = 120)
{
    static const char *const names[] = {"timeseries.csv", "shapes.csv",     "cycles.csv", "thermal_map.csv",
                                        "summary.json",   "deflection.png", "shapes.png", "config.ini", NULL};
    char dir[FX_DIR], cfg[FX_PATH], out[FX_PATH], ref[FX_PATH];
    double t_ref;
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(ref, sizeof ref, "%s/ref", dir);
    const char *rargs[] = {"run", cfg, "--out", ref, NULL}, *args[] = {"run", cfg, "--out", out, NULL};
    cr_assert_eq(run_timed(rargs, &t_ref), 0);
    kill_loop("smc run", args, out, ref, names, names, t_ref, 2026);
    final_run(args, out, ref, names, names);
    fx_rmtree(dir);
}

/* sweep.csv is written once, at the end; the journal carries the finished
 * points from one killed run to the next. */
Test(killed, sweep_resumes_to_the_uninterrupted_sweep_csv, .timeout = 120)
{
    static const char *const names[] = {"sweep.csv", "sweep.json", "sweep.png", "sweep.journal", "config.ini", NULL};
    static const char *const compared[] = {"sweep.csv", "sweep.json", "sweep.png", "config.ini", NULL};
    char dir[FX_DIR], cfg[FX_PATH], sw[FX_PATH], out[FX_PATH], ref[FX_PATH];
    double t_ref;
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    cr_assert_eq(fx_write(dir, "s.ini", "[sweep]\nbase = tiny.ini\nsma.wire_count = 1:3\nsmp.Tg_C = 40, 44.59, 48\n", sw), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(ref, sizeof ref, "%s/ref", dir);
    const char *rargs[] = {"sweep", sw, "--out", ref, "--threads", "2", NULL};
    const char *args[] = {"sweep", sw, "--out", out, "--threads", "2", NULL};
    cr_assert_eq(run_timed(rargs, &t_ref), 0);
    kill_loop("smc sweep", args, out, ref, names, compared, t_ref, 7);
    final_run(args, out, ref, names, compared);
    char *a = slurp_at(out, "sweep.csv"), *b = slurp_at(ref, "sweep.csv");
    cr_expect(a && b && !strcmp(a, b), "resumed sweep.csv differs:\n%s\nuninterrupted:\n%s", a ? a : "", b ? b : "");
    free(a);
    free(b);
    fx_rmtree(dir);
}

Test(killed, diagnose_outputs_are_absent_or_complete, .timeout = 120)
{
    static const char *const names[] = {"series.csv", "phases.csv", "report.md", "diagnosis.json", "diagnosis.png",
                                        "diagnosis_phases.png", "config.ini", NULL};
    char dir[FX_DIR], cfg[FX_PATH], data[FX_PATH], out[FX_PATH], ref[FX_PATH];
    double t_ref;
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    snprintf(data, sizeof data, "%s/data.csv", dir);
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(ref, sizeof ref, "%s/ref", dir);
    const char *mk[] = {"synth", cfg, "--set", "effects.measurement=on", "--set", "effects.measurement_offset_mm=0.5",
                        "--noise-mm", "0.05", "--seed", "3", "--out", data, NULL};
    cr_assert_eq(fx_run_smc(dir, mk), 0);
    const char *rargs[] = {"diagnose", cfg, data, "--only", "measurement", "--threads", "2", "--quiet", "--out", ref, NULL};
    const char *args[] = {"diagnose", cfg, data, "--only", "measurement", "--threads", "2", "--quiet", "--out", out, NULL};
    cr_assert_eq(run_timed(rargs, &t_ref), 0);
    kill_loop("smc diagnose", args, out, ref, names, names, t_ref, 99);
    final_run(args, out, ref, names, names);
    fx_rmtree(dir);
}

/* ---- threads (also run under ThreadSanitizer by make check-mem) ------------------ */

static void gsl_off(void) { gsl_set_error_handler_off(); }
TestSuite(threads, .init = gsl_off);

static void count_progress(void *user, size_t done, size_t failed, size_t total, double eta)
{
    (void)done, (void)failed, (void)total, (void)eta;
    ++*(int *)user; /* called under the pool's lock */
}

/* The thread pool in this process: failing and good points mixed, 2 threads
 * against 1, the same sweep.csv. */
Test(threads, sweep_with_failing_points_two_threads_equal_one, .timeout = 120)
{
    char dir[FX_DIR], cfg[FX_PATH], sw[FX_PATH], o[2][FX_PATH];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    cr_assert_eq(fx_write(dir, "s.ini",
                          "[sweep]\nbase = tiny.ini\nsolver.max_steps = 10, 100000\nsmp.Tg_C = 40, 44.59, 300\n"
                          "smp.u_per_C = 0.1975, 10\n",
                          sw),
                 0);
    smc_sweep *s = NULL;
    smc_error e = {0, ""};
    cr_assert_eq(smc_sweep_load(sw, &s, &e), SMC_OK, "%s", e.msg);
    for (int k = 0; k < 2; k++) {
        int calls = 0;
        smc_sweep_run_opts opt = {.threads = k + 1, .progress = count_progress, .user = &calls};
        smc_sweep_stats st;
        snprintf(o[k], sizeof o[k], "%s/t%d", dir, k + 1);
        cr_assert_eq(smc_sweep_run(s, o[k], &opt, &st, &e), SMC_OK, "%s", e.msg);
        cr_expect_eq(st.computed, 12);
        cr_expect_eq(st.failed, 9, "failed %zu", st.failed); /* max_steps 10 (6), u T_g = 3000 (3) */
        cr_expect_eq(calls, 12);
    }
    char *a = slurp_at(o[0], "sweep.csv"), *b = slurp_at(o[1], "sweep.csv");
    cr_expect(a && b && !strcmp(a, b), "1 and 2 threads differ");
    free(a);
    free(b);
    smc_sweep_free(s);
    fx_rmtree(dir);
}

/* The diagnosis runs candidates on threads: 2 threads give what 1 gives. */
Test(threads, diagnose_two_threads_equal_one, .timeout = 240)
{
    char dir[FX_DIR], cfg[FX_PATH], data[FX_PATH];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    snprintf(data, sizeof data, "%s/data.csv", dir);
    const char *mk[] = {"synth", cfg, "--set", "effects.measurement=on", "--set", "effects.measurement_offset_mm=0.5",
                        "--noise-mm", "0.05", "--seed", "3", "--out", data, NULL};
    cr_assert_eq(fx_run_smc(dir, mk), 0);
    smc_params p;
    smc_measured *m = NULL;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load(cfg, &p, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_measured_read(data, &m, &e), SMC_OK, "%s", e.msg);
    smc_diagnosis *d[2];
    for (int k = 0; k < 2; k++) {
        smc_diag_opts o = {.threads = k + 1, .seed = 5, .starts = 1, .no_pairs = 1,
                           .only = "measurement,self_weight,print_prestrain"};
        cr_assert_eq(smc_diagnose(&p, &m, 1, NULL, 0, &o, &d[k], &e), SMC_OK, "%s", e.msg);
    }
    cr_assert_eq(d[0]->ncand, d[1]->ncand);
    for (size_t i = 0; i < d[0]->ncand; i++) {
        cr_expect_str_eq(d[0]->cand[i].name, d[1]->cand[i].name);
        cr_expect(d[0]->cand[i].status == d[1]->cand[i].status &&
                      (d[0]->cand[i].status || d[0]->cand[i].after.rms_mm == d[1]->cand[i].after.rms_mm),
                  "%s: %g vs %g", d[0]->cand[i].name, d[0]->cand[i].after.rms_mm, d[1]->cand[i].after.rms_mm);
    }
    cr_expect_eq(d[0]->best, d[1]->best);
    cr_log_info("diagnosis on 1 and 2 threads: %zu candidates, %.2f s and %.2f s", d[0]->ncand, d[0]->wall_s,
                d[1]->wall_s);
    smc_diagnosis_free(d[0]);
    smc_diagnosis_free(d[1]);
    smc_measured_free(m);
    fx_rmtree(dir);
}

/* The same through the program (under make check-tsan: the ThreadSanitizer
 * build of smc): sweep and diagnose on 1 and 2 threads, the same files. */
Test(threads, cli_sweep_and_diagnose_two_threads_equal_one, .timeout = 240)
{
    char dir[FX_DIR], cfg[FX_PATH], sw[FX_PATH], data[FX_PATH], o[4][FX_PATH];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    cr_assert_eq(fx_write(dir, "s.ini",
                          "[sweep]\nbase = tiny.ini\nmode = lhs\nsamples = 6\nseed = 3\nsmp.Tg_C = 38:300\n"
                          "smp.u_per_C = 0.15:1.5\n",
                          sw),
                 0);
    snprintf(data, sizeof data, "%s/data.csv", dir);
    const char *mk[] = {"synth", cfg, "--set", "effects.measurement=on", "--set", "effects.measurement_offset_mm=0.5",
                        "--noise-mm", "0.05", "--seed", "3", "--out", data, NULL};
    cr_assert_eq(fx_run_smc(dir, mk), 0);
    for (int k = 0; k < 2; k++) {
        const char *th = k ? "2" : "1";
        snprintf(o[k], sizeof o[k], "%s/sweep%s", dir, th);
        snprintf(o[2 + k], sizeof o[2 + k], "%s/diag%s", dir, th);
        const char *sweep[] = {"sweep", sw, "--out", o[k], "--threads", th, NULL};
        cr_assert_eq(fx_run_smc(dir, sweep), 0);
        const char *diag[] = {"diagnose", cfg, data, "--only", "measurement,self_weight,print_prestrain", "--starts", "1",
                              "--no-pairs", "--threads", th, "--quiet", "--out", o[2 + k], NULL};
        cr_assert_eq(fx_run_smc(dir, diag), 0);
    }
    const char *files[][2] = {{"sweep.csv", ""}, {"diagnosis.json", ""}, {"series.csv", ""}};
    for (int f = 0; f < 3; f++) {
        int at = f ? 2 : 0;
        char *a = mask_after(slurp_at(o[at], files[f][0]), wall_keys);
        char *b = mask_after(slurp_at(o[at + 1], files[f][0]), wall_keys);
        cr_expect(a && b && !strcmp(a, b), "%s differs between 1 and 2 threads", files[f][0]);
        free(a);
        free(b);
    }
    fx_rmtree(dir);
}

/* ---- bad inputs: one table, every kind of file ------------------------------------ */

enum bad_kind {
    B_CONFIG,   /* text is bad.ini: smc run bad.ini */
    B_SET,      /* arg is an assignment: smc run tiny.ini --set ARG */
    B_SWEEP,    /* text is bad.ini, a sweep over tiny.ini: smc sweep bad.ini */
    B_MEASURED, /* text is bad.csv, a measured run: smc diagnose tiny.ini bad.csv */
    B_DMA,      /* text is bad.csv: smc calibrate smp --dma bad.csv */
    B_ISOBARIC, /* text is bad.csv: smc calibrate sma --isobaric bad.csv */
    B_DSC,      /* text is bad.csv: smc calibrate sma --isobaric (shared data) --dsc bad.csv */
    B_TABLE     /* text is bad.csv: smc run tiny.ini with protocol.kind = table, table_file = bad.csv */
};

typedef struct bad_input {
    int kind;
    const char *text; /* the file (NULL: it does not exist) */
    const char *arg;  /* B_SET: the assignment */
    int exit;
    const char *expect[4];
} bad_input;

#define ISO_HEAD "temperature_C,strain,stress_MPa\n"
#define CYCLE10 "30,0.044,100\n50,0.044,100\n70,0.03,100\n90,0.005,100\n110,0,100\n" \
                "110,0,100\n90,0.002,100\n70,0.02,100\n50,0.04,100\n30,0.044,100\n"

static const bad_input bad_inputs[] = {
    /* configs beyond fx_bad_config's ten (added below) */
    {B_CONFIG, "Ms_C = 60\n[sma]\n", NULL, 2, {"bad.ini:1:", "key 'Ms_C' before any [section]"}},
    {B_CONFIG, "[sma]\nMs_C = 60\n  Mf_C = 40\n", NULL, 2, {"bad.ini:3:", "indented line", "continuation of [sma] Ms_C"}},
    {B_CONFIG, "[sma]\nwire_shape = hexagon\n", NULL, 2, {"bad.ini:2: [sma] wire_shape = 'hexagon'", "does not parse", "square|round"}},
    {B_CONFIG, "[beam]\nelements = 2.5\n", NULL, 2, {"bad.ini:2: [beam] elements = '2.5'", "does not parse", "integer in [1, 4096]"}},
    {B_CONFIG, "[protocol]\nkind = table\n", NULL, 2, {"bad.ini: inconsistent parameters", "protocol.kind = table needs protocol.table_file"}},
    {B_CONFIG, "[sma]\nMs_C = 6000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000"
               "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000\n",
     NULL, 2, {"bad.ini:2:", "line longer than 198 characters"}},
    {B_CONFIG, NULL, NULL, 3, {"cannot open config", "bad.ini", "No such file"}},
    /* --set */
    {B_SET, NULL, "sma.Ms_CC=60", 2, {"--set sma.Ms_CC=60", "unknown key 'Ms_CC' in [sma]", "did you mean 'sma.Ms_C'?"}},
    {B_SET, NULL, "Ms_C=60", 2, {"--set Ms_C=60", "expected section.key=value", "did you mean 'sma.Ms_C'?"}},
    {B_SET, NULL, "sma.Ms_C", 2, {"--set sma.Ms_C", "expected section.key=value"}},
    {B_SET, NULL, "sma.Ms_C=500", 2, {"--set sma.Ms_C=500", "out of range", "allowed: [-200, 400] degC"}},
    {B_SET, NULL, "sma.Mf_C=70", 2, {"with --set: inconsistent parameters", "sma.Mf_C = 70 must be below sma.Ms_C"}},
    {B_SET, NULL, "effects.self_weight=maybe", 2, {"--set effects.self_weight=maybe", "does not parse", "off|on"}},
    /* sweep files */
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsmp.Tg = 38:46\n", NULL, 2, {"bad.ini:3:", "unknown key 'smp.Tg' in [sweep]", "did you mean 'smp.Tg_C'?"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsma.Ms_C = 70:60\n", NULL, 2, {"bad.ini:3: sma.Ms_C = '70:60'", "empty range"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsmp.Tg_C = 38:0:46\n", NULL, 2, {"bad.ini:3: smp.Tg_C", "step is zero"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsmp.Tg_C = 38:-1:46\n", NULL, 2, {"bad.ini:3: smp.Tg_C", "step -1 has the wrong sign"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\n\nsmp.Tg_C = 290:5:310\n", NULL, 2, {"bad.ini:4: smp.Tg_C", "value 305", "out of range"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nmode = zip\nsmp.Tg_C = 35, 40\nsma.Ms_C = 60, 62, 64\n", NULL, 2,
     {"bad.ini:5:", "zip needs equal lengths", "Ms_C has 3 values, smp.Tg_C 2"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nmode = lhs\nsmp.Tg_C = 38:46\n", NULL, 2, {"bad.ini:", "mode = lhs needs samples = N"}},
    {B_SWEEP, "[sweeps]\nbase = tiny.ini\n", NULL, 2, {"bad.ini:1:", "unknown section [sweeps]"}},
    {B_SWEEP, "[sweep]\nsmp.Tg_C = 38:46\n", NULL, 2, {"bad.ini:", "[sweep] needs base = CONFIG"}},
    /* some points invalid run as such (tests/test_sweep.c); all of them is an error */
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsma.Mf_C = 57:70\n", NULL, 2,
     {"every point of the sweep is invalid", "bad.ini:3: point 0 (sma.Mf_C = 57)", "sma.Mf_C = 57 must be below sma.As_C"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsmp.Tg_C = 38, 40\nsmp.Tg_C = 41\n", NULL, 2, {"bad.ini:4:", "swept twice (first on line 3)"}},
    {B_SWEEP, "[sweep]\nbase = none.ini\nsmp.Tg_C = 38:46\n", NULL, 3, {"cannot open config", "none.ini"}},
    /* measured runs */
    {B_MEASURED, "time_s,deflection_mm\n0,0\n1,abc\n", NULL, 2, {"bad.csv:3:", "column 'deflection_mm' (column 2)", "'abc' is not a number"}},
    {B_MEASURED, "time_s,deflection_mm\n0,0\n1,nan\n", NULL, 2, {"bad.csv:3:", "column 'deflection_mm'", "not a finite number"}},
    {B_MEASURED, "time_s,deflection\n0,0\n1,1\n", NULL, 2, {"bad.csv:1:", "missing column 'deflection_mm'", "header: time_s,deflection"}},
    {B_MEASURED, "# a comment\ntime_s,deflection_mm\n0,0\n1,0.5\n1,0.7\n", NULL, 2, {"bad.csv:5:", "time_s = 1 does not increase"}},
    {B_MEASURED, "time_s,deflection_mm\n0,0\n1,0.5,7\n", NULL, 2, {"bad.csv:3:", "3 fields, the header has 2"}},
    {B_MEASURED, "time_s,deflection_mm\n0,0\n", NULL, 2, {"bad.csv", "needs at least 2 data rows"}},
    {B_MEASURED, "# set sma.Ms_CC = 3\ntime_s,deflection_mm\n0,0\n1,1\n", NULL, 2, {"bad.csv:1:", "unknown key 'Ms_CC' in [sma]"}},
    {B_MEASURED, NULL, NULL, 3, {"cannot open", "bad.csv"}},
    /* DMA */
    {B_DMA, "temperature_C,storage_modulus_GPa\n20,2\n40,1\n60,0.05\n", NULL, 2,
     {"bad.csv:1:", "column 'storage_modulus_GPa' (column 2) is not in the expected unit", "storage_modulus_MPa"}},
    {B_DMA, "temperature_C,storage_modulus_MPa\n20,2000\n40,-1\n60,50\n", NULL, 2,
     {"bad.csv:3:", "column 'storage_modulus_MPa' (column 2)", "must be positive"}},
    {B_DMA, "time_s,temperature_C,storage_modulus_MPa\n0,20,2000\n1,40,1000\n1,60,50\n", NULL, 2,
     {"bad.csv:4:", "column 'time_s' (column 1)", "non-monotone time"}},
    {B_DMA, "T,storage_modulus_MPa\n20,2000\n40,1000\n60,50\n", NULL, 2, {"bad.csv:1:", "missing column temperature_C", "header: T,storage_modulus_MPa"}},
    {B_DMA, "temperature_C,storage_modulus_MPa\n20,2000\n40,1000\n", NULL, 2, {"bad.csv", "2 data rows", "at least 3"}},
    /* isobaric */
    {B_ISOBARIC, "temperature_C,strain_percent,stress_MPa\n30,4.4,100\n", NULL, 2,
     {"bad.csv:1:", "column 'strain_percent' (column 2) is not in the expected unit"}},
    {B_ISOBARIC, ISO_HEAD "30,4.4,100\n", NULL, 2, {"bad.csv:2:", "column 'strain' (column 2)", "is not a strain"}},
    {B_ISOBARIC, ISO_HEAD "30,0.044,100\n50,0.044,100\n70,0.03,100\n90,0.005,100\n110,0,100\n"
                 "110,0,100\n90,0.002,100\n70,0.02,100\n50,0.04,100\n30,0.044,-300\n", NULL, 2,
     {"bad.csv", "column 'stress_MPa' varies from -300 (line 11) to 100 (line 2)", "changes sign"}},
    {B_ISOBARIC, ISO_HEAD "30,0.044,100\n40,0.044,100\n50,0.04,100\n60,0.03,100\n70,0.02,100\n"
                 "80,0.01,100\n90,0.005,100\n100,0.002,100\n110,0,100\n120,0,100\n", NULL, 2,
     {"bad.csv", "not a thermal cycle"}},
    /* DSC (after a valid isobaric file) */
    {B_DSC, "temperature_C,heat_flow_W_per_g,heating\n20,0.1,2\n", NULL, 2, {"bad.csv:2:", "column 'heating' (column 3)", "expected 1 (heating) or 0 (cooling)"}},
    {B_DSC, "temperature_K,heat_flow_W_per_g\n300,0.1\n", NULL, 2, {"bad.csv:1:", "column 'temperature_K' (column 1) is not in the expected unit"}},
    {B_DSC, "temperature_C,heat_flow_W_per_g\n20,0.1\n30,0.2\n", NULL, 2, {"bad.csv", "2 data rows", "needs at least 20"}},
    /* temperature table of the protocol */
    {B_TABLE, "time_s,temp_C\n0,26\n10,100\n", NULL, 2, {"bad.csv:1:", "missing column 'temperature_C' (header: time_s,temp_C)"}},
    {B_TABLE, "time_s,temperature_C\n0,26\n10,1e999\n", NULL, 2,
     {"bad.csv:3:", "column 'temperature_C' (column 2)", "'1e999' is not a finite number"}},
    {B_TABLE, "time_s,temperature_C\n0,26\n10,100\n5,26\n", NULL, 2, {"bad.csv", "row 3", "not after"}},
};

/* Run one bad input; out is where outputs would go (must stay empty). */
static void run_bad(const bad_input *b, const char *dir, const char *label)
{
    char cfg[FX_PATH], file[FX_PATH], out[FX_PATH], set[FX_PATH + 32], cwd[256];
    const char *args[16];
    int n = 0;
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    const char *name = b->kind == B_CONFIG || b->kind == B_SWEEP ? "bad.ini" : "bad.csv";
    snprintf(file, sizeof file, "%s/%s", dir, name);
    unlink(file);
    if (b->text)
        cr_assert_eq(fx_write(dir, name, b->text, file), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    cr_assert(getcwd(cwd, sizeof cwd));
    static char iso[512];
    snprintf(iso, sizeof iso, "%s/../shared/data/isobaric/flexinol_isobaric_100MPa.csv", cwd);
    switch (b->kind) {
    case B_CONFIG: args[n++] = "run"; args[n++] = file; break;
    case B_SET: args[n++] = "run"; args[n++] = cfg; args[n++] = "--set"; args[n++] = b->arg; break;
    case B_SWEEP: args[n++] = "sweep"; args[n++] = file; args[n++] = "--threads"; args[n++] = "1"; break;
    case B_MEASURED:
        args[n++] = "diagnose"; args[n++] = cfg; args[n++] = file; args[n++] = "--only"; args[n++] = "measurement";
        args[n++] = "--quiet";
        break;
    case B_DMA: args[n++] = "calibrate"; args[n++] = "smp"; args[n++] = "--dma"; args[n++] = file; break;
    case B_ISOBARIC: args[n++] = "calibrate"; args[n++] = "sma"; args[n++] = "--isobaric"; args[n++] = file; break;
    case B_DSC:
        args[n++] = "calibrate"; args[n++] = "sma"; args[n++] = "--isobaric"; args[n++] = iso; args[n++] = "--dsc";
        args[n++] = file;
        break;
    default:
        snprintf(set, sizeof set, "protocol.table_file=%s", file);
        args[n++] = "run"; args[n++] = cfg; args[n++] = "--set"; args[n++] = "protocol.kind=table"; args[n++] = "--set";
        args[n++] = set;
    }
    args[n++] = "--out";
    args[n++] = out;
    args[n] = NULL;
    int rc = fx_run_smc(dir, args);
    char *err = slurp_at(dir, "stderr.txt");
    cr_expect_eq(rc, b->exit, "%s: exit %d, expected %d; stderr:\n%s", label, rc, b->exit, err ? err : "");
    for (size_t k = 0; k < 4 && b->expect[k]; k++)
        cr_expect(err && strstr(err, b->expect[k]), "%s: stderr lacks '%s':\n%s", label, b->expect[k], err ? err : "");
    cr_expect_eq(fx_count(out, ""), 0, "%s: output written despite the bad input", label);
    free(err);
}

Test(bad_input, table_of_bad_configs_overrides_sweeps_and_data_files, .timeout = 120)
{
    char dir[FX_DIR], label[64];
    size_t nt = sizeof bad_inputs / sizeof bad_inputs[0], total = 0;
    fx_mkdtemp(dir);
    for (int i = 0; i < FX_NBAD; i++) { /* the ten config cases the config tests use */
        const fx_bad *fb = fx_bad_config(i);
        bad_input b = {B_CONFIG, fb->ini, NULL, 2, {fb->expect[0], fb->expect[1], fb->expect[2], NULL}};
        snprintf(label, sizeof label, "fx_bad_config(%d)", i);
        run_bad(&b, dir, label);
        total++;
    }
    for (size_t i = 0; i < nt; i++) {
        snprintf(label, sizeof label, "bad_inputs[%zu]", i);
        run_bad(&bad_inputs[i], dir, label);
        total++;
    }
    cr_log_info("%zu bad inputs: each exit code and message as expected, nothing written", total);
    cr_expect_geq(total, 30);
    fx_rmtree(dir);
}
