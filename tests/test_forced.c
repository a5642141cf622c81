/* Hardening (issue 10): forced failures through the CLI (absurd parameters,
 * a step budget, a table with a jump, NaN in the residual, unwritable
 * outputs; alone and as sweep points), each with its message and exit code
 * and no output left behind.  On the tiny model of support/hardening.h. */
#include <math.h>

#include "support/hardening.h"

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
