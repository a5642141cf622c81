/* Hardening (issue 10): the thread pool of the sweep and the diagnosis,
 * in this process and through the program, give on 2 threads what they give
 * on 1 (also run under ThreadSanitizer by make check-tsan).  On the tiny
 * model of support/hardening.h. */
#include <criterion/logging.h>

#include <gsl/gsl_errno.h>

#include "support/hardening.h"
#include "smc/config.h"
#include "smc/diagnose.h"
#include "smc/measured.h"
#include "smc/sweep.h"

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
        char *a = mask_wall(slurp_at(o[at], files[f][0]));
        char *b = mask_wall(slurp_at(o[at + 1], files[f][0]));
        cr_expect(a && b && !strcmp(a, b), "%s differs between 1 and 2 threads", files[f][0]);
        free(a);
        free(b);
    }
    fx_rmtree(dir);
}
