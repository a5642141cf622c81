/* smc run end to end: result files with units in every header, summary keys,
 * a table protocol equal to the ramp it samples, and a failing solve that
 * names the simulated time and leaves no output file. */
#include <criterion/criterion.h>
#include <math.h>

#include "fixtures.h"
#include "smc/config.h"
#include "smc/metrics.h"
#include "engine/model.h"
#include "engine/solver.h"

Test(run, paper_run_writes_timeseries_shapes_summary_and_plots, .timeout = 60)
{
    char dir[FX_DIR], out[FX_PATH], p[FX_PATH + 32];
    fx_mkdtemp(dir);
    snprintf(out, sizeof out, "%s/res", dir);
    const char *args[] = {"run", "configs/paper.ini", "--out", out, NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    snprintf(p, sizeof p, "%s/timeseries.csv", out);
    char *ts = fx_slurp(p);
    const char *hdr = "time_s,temperature_C,deflection_mm,curvature_mid_per_mm,sma_xi_mean,smp_zeta_g_mean,"
                      "current_A,wire_temperature_C,smp_min_temperature_C,smp_mean_temperature_C,"
                      "smp_max_temperature_C,top_surface_temperature_C,smp_rubbery_area_fraction,electrical_power_W,"
                      "true_deflection_mm\n";
    cr_assert(ts && !strncmp(ts, hdr, strlen(hdr)), "header: %.120s", ts ? ts : "");
    snprintf(p, sizeof p, "%s/shapes.csv", out);
    char *sh = fx_slurp(p);
    cr_assert(sh && !strncmp(sh, "time_s,s_mm,x_mm,y_mm\n", 22));
    snprintf(p, sizeof p, "%s/summary.json", out);
    char *js = fx_slurp(p);
    const char *keys[] = {"\"max_deflection_mm\"", "\"settled_deflection_mm\"", "\"cycle_max_deflection_mm\"",
                          "\"cycle_settled_deflection_mm\"", "\"solver\"", "\"steps\"", "\"wall_time_s\""};
    for (size_t k = 0; k < sizeof keys / sizeof keys[0]; k++)
        cr_expect(js && strstr(js, keys[k]), "summary.json lacks %s", keys[k]);
    cr_expect_eq(fx_count(out, "."), 0, "temporary files left in %s", out);
    free(ts);
    free(sh);
    free(js);
    fx_rmtree(dir);
}

/* A step budget of 10 cannot reach the end: exit 1, the message names the time
 * reached, and no result file exists. */
Test(run, solver_failure_exits_1_naming_the_time_and_writes_nothing)
{
    char dir[FX_DIR], out[FX_PATH];
    fx_mkdtemp(dir);
    snprintf(out, sizeof out, "%s/res", dir);
    const char *args[] = {"run", "configs/paper.ini", "--set", "solver.max_steps=10", "--out", out, NULL};
    cr_assert_eq(fx_run_smc(dir, args), 1);
    char err[FX_PATH + 16];
    snprintf(err, sizeof err, "%s/stderr.txt", dir);
    char *e = fx_slurp(err);
    cr_expect(e && strstr(e, "IDA failed at t = "), "stderr: %s", e ? e : "");
    cr_expect(e && strstr(e, "IDA_TOO_MUCH_WORK"), "stderr: %s", e ? e : "");
    cr_expect_eq(fx_count(out, ""), 0, "files written despite the failure");
    free(e);
    fx_rmtree(dir);
}

/* protocol.kind = table with the ramp's own knots reproduces the ramp run
 * (same trajectory to solver tolerance: 1e-6 mm on max and settled). */
Test(run, table_protocol_matches_the_ramp_it_samples, .timeout = 60)
{
    char dir[FX_DIR], tab[FX_PATH];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "ramp.csv", "time_s,temperature_C\n0,26\n60,100\n120,26\n", tab), 0);
    smc_params p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load("configs/paper.ini", &p, &e), SMC_OK, "%s", e.msg);
    double res[2][2];
    for (int k = 0; k < 2; k++) {
        if (k) {
            p.protocol.kind = SMC_PROTOCOL_TABLE;
            snprintf(p.protocol.table_file, sizeof p.protocol.table_file, "%s", tab);
        }
        smc_model *m;
        smc_protocol *pr;
        smc_trajectory *tr;
        smc_metrics mt;
        cr_assert_eq(smc_model_alloc(&p, &m, &e), SMC_OK, "%s", e.msg);
        cr_assert_eq(smc_protocol_alloc(&p, &pr, &e), SMC_OK, "%s", e.msg);
        smc_solve_opts o = {.samples = 240};
        cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
        cr_assert_eq(smc_metrics_compute(tr, pr, p.cycles.periodic_tol_mm, &mt, &e), SMC_OK);
        res[k][0] = mt.max_deflection_mm;
        res[k][1] = mt.settled_deflection_mm;
        smc_metrics_clear(&mt);
        smc_trajectory_free(tr);
        smc_protocol_free(pr);
        smc_model_free(m);
    }
    cr_expect(fabs(res[0][0] - res[1][0]) < 1e-6, "max %g vs %g", res[0][0], res[1][0]);
    cr_expect(fabs(res[0][1] - res[1][1]) < 1e-6, "settled %g vs %g", res[0][1], res[1][1]);
    fx_rmtree(dir);
}

/* A table whose time does not increase is refused with the row named. */
Test(run, table_protocol_with_time_going_back_is_refused)
{
    char dir[FX_DIR], tab[FX_PATH];
    fx_mkdtemp(dir);
    fx_write(dir, "bad.csv", "time_s,temperature_C\n0,26\n60,100\n50,26\n", tab);
    smc_params p;
    smc_params_default(&p);
    p.protocol.kind = SMC_PROTOCOL_TABLE;
    snprintf(p.protocol.table_file, sizeof p.protocol.table_file, "%s", tab);
    smc_protocol *pr = NULL;
    smc_error e = {0, ""};
    cr_assert_neq(smc_protocol_alloc(&p, &pr, &e), SMC_OK);
    cr_expect(strstr(e.msg, "row 3") && strstr(e.msg, "bad.csv"), "message: %s", e.msg);
    fx_rmtree(dir);
}

/* smc cycles: cycles.csv has one row per cycle with units in the header, and
 * summary.json carries the periodic verdict. */
Test(run, cycles_command_writes_cycles_csv_and_verdict, .timeout = 60)
{
    char dir[FX_DIR], out[FX_PATH], p[FX_PATH + 32];
    fx_mkdtemp(dir);
    snprintf(out, sizeof out, "%s/c", dir);
    const char *args[] = {"cycles", "configs/paper.ini", "--cycles", "3", "--out", out, NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    snprintf(p, sizeof p, "%s/cycles.csv", out);
    char *cy = fx_slurp(p);
    static const char head[] = "cycle,max_deflection_mm,settled_deflection_mm,stroke_mm,wire_T_min_C,wire_T_max_C,"
                               "xi_min,xi_max,transformation_complete\n1,";
    cr_assert(cy && !strncmp(cy, head, sizeof head - 1), "%s", cy ? cy : "");
    int rows = 0;
    for (char *c = cy; (c = strchr(c, '\n')); c++)
        rows++;
    cr_expect_eq(rows, 4);
    snprintf(p, sizeof p, "%s/summary.json", out);
    char *js = fx_slurp(p);
    cr_expect(js && strstr(js, "\"periodic_from_cycle\": 1") && strstr(js, "\"limit_stroke_mm\""), "%s", js ? js : "");
    free(cy);
    free(js);
    fx_rmtree(dir);
}

Test(run, cycles_rejects_a_fractional_cycle_count)
{
    char dir[FX_DIR];
    fx_mkdtemp(dir);
    const char *args[] = {"cycles", "configs/paper.ini", "--cycles", "2.5", NULL};
    cr_expect_eq(fx_run_smc(dir, args), 2);
    fx_rmtree(dir);
}

/* smc synth: the measured-data format with the overrides as metadata; the
 * same seed gives the same file; the noise has the requested standard
 * deviation (0.2 mm, 15 % on 241 samples). */
Test(run, synth_writes_measured_data_with_seeded_noise, .timeout = 60)
{
    char dir[FX_DIR], a[FX_PATH], b[FX_PATH], c[FX_PATH];
    fx_mkdtemp(dir);
    snprintf(a, sizeof a, "%s/a.csv", dir);
    snprintf(b, sizeof b, "%s/b.csv", dir);
    snprintf(c, sizeof c, "%s/clean.csv", dir);
    const char *x1[] = {"synth", "configs/paper.ini", "--set", "effects.measurement=on", "--noise-mm", "0.2", "--seed", "3", "--out", a, NULL};
    const char *x2[] = {"synth", "configs/paper.ini", "--set", "effects.measurement=on", "--noise-mm", "0.2", "--seed", "3", "--out", b, NULL};
    const char *x3[] = {"synth", "configs/paper.ini", "--set", "effects.measurement=on", "--out", c, NULL};
    cr_assert_eq(fx_run_smc(dir, x1), 0);
    cr_assert_eq(fx_run_smc(dir, x2), 0);
    cr_assert_eq(fx_run_smc(dir, x3), 0);
    char *ta = fx_slurp(a), *tb = fx_slurp(b), *tc = fx_slurp(c);
    cr_assert(ta && tb && tc);
    cr_expect_str_eq(ta, tb);
    cr_expect(strstr(ta, "# truth.effects.measurement = on\n") && strstr(ta, "\ntime_s,deflection_mm,current_A,temperature_C\n"));
    double s2 = 0;
    int n = 0;
    char *la = strstr(ta, "\ntime_s"), *lc = strstr(tc, "\ntime_s");
    la = strchr(la + 1, '\n');
    lc = strchr(lc + 1, '\n');
    for (; la && lc && la[1] && lc[1]; n++) {
        double t1, d1, t2, d2;
        if (sscanf(la + 1, "%lf,%lf", &t1, &d1) != 2 || sscanf(lc + 1, "%lf,%lf", &t2, &d2) != 2)
            break;
        s2 += (d1 - d2) * (d1 - d2);
        la = strchr(la + 1, '\n');
        lc = strchr(lc + 1, '\n');
    }
    double sd = sqrt(s2 / n);
    cr_log_info("synth noise: %d samples, standard deviation %.4f mm (requested 0.2)", n, sd);
    cr_expect(n == 241 && fabs(sd - 0.2) < 0.03);
    free(ta);
    free(tb);
    free(tc);
    fx_rmtree(dir);
}
