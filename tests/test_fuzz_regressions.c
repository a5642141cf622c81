/* Hardening (issue 10): what the fuzzers (make fuzz, tests/fuzz/) found in
 * the config and sweep parsers, each a regression test.  On the tiny model of
 * support/hardening.h. */
#include <criterion/logging.h>
#include <math.h>

#include "support/hardening.h"
#include "smc/config.h"
#include "smc/sweep.h"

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
