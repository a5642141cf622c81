/* Hardening (issue 10): what reviews found in the measured-run reader,
 * --set, smc calibrate and smc sweep, each a regression test.  On the tiny
 * model of support/hardening.h. */
#include <math.h>

#include "support/hardening.h"
#include "smc/config.h"
#include "smc/measured.h"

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
