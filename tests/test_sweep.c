/* smc sweep: rows equal single runs, thread-count independence, resume after
 * a torn journal and after kill -9, and bad sweep files refused before work. */
#include <criterion/criterion.h>
#include <math.h>
#include <signal.h>
#include <time.h>

#include "fixtures.h"
#include "smc/config.h"
#include "smc/sweep.h"

/* A sweep file in dir with base = the absolute paper config and the given axes. */
static void sweep_file(const char *dir, const char *axes, char path[FX_PATH])
{
    char cwd[256], text[1024];
    cr_assert(getcwd(cwd, sizeof cwd));
    snprintf(text, sizeof text, "[sweep]\nbase = %s/configs/paper.ini\n%s", cwd, axes);
    cr_assert_eq(fx_write(dir, "s.ini", text, path), 0);
}

static int run_sweep(const char *dir, const char *sweep, const char *out, const char *threads)
{
    const char *args[] = {"sweep", sweep, "--out", out, "--threads", threads, NULL};
    return fx_run_smc(dir, args);
}

static char *slurp2(const char *dir, const char *name)
{
    char p[FX_PATH + 64];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return fx_slurp(p);
}

/* Each row's metrics equal a direct evaluation of the same settings (to the
 * 10 digits sweep.csv prints). */
Test(sweep, rows_equal_single_runs_at_the_same_settings, .timeout = 60)
{
    char dir[FX_DIR], sw[FX_PATH], out[FX_PATH];
    fx_mkdtemp(dir);
    sweep_file(dir, "sma.wire_count = 1:2\ngeometry.thickness_mm = 1.6, 2\n", sw);
    snprintf(out, sizeof out, "%s/o", dir);
    cr_assert_eq(run_sweep(dir, sw, out, "2"), 0);
    char *csv = slurp2(out, "sweep.csv");
    cr_assert(csv);
    char *line = strchr(csv, '\n') + 1;
    const char *wires[4] = {"1", "1", "2", "2"}, *th[4] = {"1.6", "2", "1.6", "2"};
    for (int i = 0; i < 4; i++) {
        int pt;
        double w, h, vr, mx, st;
        cr_assert_eq(sscanf(line, "%d,%lf,%lf,%lf,%lf,%lf", &pt, &w, &h, &vr, &mx, &st), 6, "row %s", line);
        smc_params p;
        smc_error e = {0, ""};
        char a1[64], a2[64];
        snprintf(a1, sizeof a1, "sma.wire_count=%s", wires[i]);
        snprintf(a2, sizeof a2, "geometry.thickness_mm=%s", th[i]);
        cr_assert_eq(smc_config_load("configs/paper.ini", &p, &e), SMC_OK);
        cr_assert_eq(smc_config_apply_set(&p, a1, &e) || smc_config_apply_set(&p, a2, &e), SMC_OK);
        smc_point_result r;
        smc_point_evaluate(&p, p.cycles.periodic_tol_mm, &r);
        cr_expect_eq(r.status, SMC_OK);
        cr_expect(fabs(mx - r.max_mm) <= 1e-9 * fabs(r.max_mm), "point %d: max %.12g vs %.12g", i, mx, r.max_mm);
        cr_expect(fabs(st - r.settled_mm) <= 1e-9 * fabs(r.max_mm), "point %d: settled %.12g vs %.12g", i, st, r.settled_mm);
        cr_expect(fabs(vr - smc_sma_volume_ratio(&p)) < 1e-9, "point %d: volume ratio", i);
        line = strchr(line, '\n') + 1;
    }
    free(csv);
    fx_rmtree(dir);
}

Test(sweep, one_and_two_threads_give_the_same_file, .timeout = 60)
{
    char dir[FX_DIR], sw[FX_PATH], o1[FX_PATH], o2[FX_PATH];
    fx_mkdtemp(dir);
    sweep_file(dir, "mode = lhs\nsamples = 6\nseed = 7\nsmp.Tg_C = 38:46\nsma.CM_MPa_per_C = 6:12\n", sw);
    snprintf(o1, sizeof o1, "%s/one", dir);
    snprintf(o2, sizeof o2, "%s/two", dir);
    cr_assert_eq(run_sweep(dir, sw, o1, "1"), 0);
    cr_assert_eq(run_sweep(dir, sw, o2, "2"), 0);
    char *a = slurp2(o1, "sweep.csv"), *b = slurp2(o2, "sweep.csv");
    cr_assert(a && b);
    cr_expect_str_eq(a, b);
    free(a);
    free(b);
    fx_rmtree(dir);
}

/* Cut the journal to its header + k rows and a torn half row. */
static void tear_journal(const char *out, int k)
{
    char p[FX_PATH + 64];
    snprintf(p, sizeof p, "%s/sweep.journal", out);
    char *j = fx_slurp(p);
    cr_assert(j);
    char *c = j;
    for (int n = 0; n <= k && c; n++)
        c = strchr(c, '\n') ? strchr(c, '\n') + 1 : NULL;
    cr_assert(c);
    size_t keep = (size_t)(c - j);
    FILE *f = fopen(p, "w");
    fwrite(j, 1, keep, f);
    fputs("3,0,17.8", f); /* torn write */
    fclose(f);
    free(j);
}

Test(sweep, resume_after_a_torn_journal_computes_only_missing_points, .timeout = 60)
{
    char dir[FX_DIR], sw[FX_PATH], out[FX_PATH], so[FX_PATH + 16];
    fx_mkdtemp(dir);
    sweep_file(dir, "sma.wire_count = 1:4\n", sw);
    snprintf(out, sizeof out, "%s/o", dir);
    cr_assert_eq(run_sweep(dir, sw, out, "2"), 0);
    char *full = slurp2(out, "sweep.csv");
    tear_journal(out, 2);
    cr_assert_eq(run_sweep(dir, sw, out, "2"), 0);
    snprintf(so, sizeof so, "%s/stdout.txt", dir);
    char *msg = fx_slurp(so), *again = slurp2(out, "sweep.csv");
    cr_expect(msg && strstr(msg, "computed 2, resumed 2"), "stdout: %s", msg ? msg : "");
    cr_expect_str_eq(again, full);
    free(full);
    free(msg);
    free(again);
    fx_rmtree(dir);
}

Test(sweep, kill_9_then_rerun_gives_the_uninterrupted_result, .timeout = 90)
{
    char dir[FX_DIR], sw[FX_PATH], ref[FX_PATH], out[FX_PATH], so[FX_PATH + 16];
    fx_mkdtemp(dir);
    sweep_file(dir, "sma.wire_count = 1:3\ngeometry.thickness_mm = 1.6, 1.8, 2\n", sw);
    snprintf(ref, sizeof ref, "%s/ref", dir);
    snprintf(out, sizeof out, "%s/o", dir);
    cr_assert_eq(run_sweep(dir, sw, ref, "1"), 0);
    const char *bin = getenv("SMC_BIN") ? getenv("SMC_BIN") : "build/smc";
    pid_t pid = fork();
    if (pid == 0) {
        int fd = open("/dev/null", O_WRONLY);
        dup2(fd, 1);
        dup2(fd, 2);
        execl(bin, bin, "sweep", sw, "--out", out, "--threads", "1", (char *)NULL);
        _exit(127);
    }
    struct timespec ts = {0, 150000000}; /* a few of the 9 points */
    nanosleep(&ts, NULL);
    kill(pid, SIGKILL);
    waitpid(pid, NULL, 0);
    cr_assert_eq(run_sweep(dir, sw, out, "2"), 0);
    snprintf(so, sizeof so, "%s/stdout.txt", dir);
    char *msg = fx_slurp(so), *a = slurp2(ref, "sweep.csv"), *b = slurp2(out, "sweep.csv");
    size_t computed = 0, resumed = 0;
    cr_assert(msg && sscanf(strstr(msg, "computed"), "computed %zu, resumed %zu", &computed, &resumed) == 2);
    cr_log_info("after kill -9: resumed %zu, computed %zu of 9", resumed, computed);
    cr_expect_eq(computed + resumed, 9);
    cr_expect_str_eq(a, b);
    free(msg);
    free(a);
    free(b);
    fx_rmtree(dir);
}

/* Bad sweep files: exit 2, the message names file:line and the problem, and
 * nothing is created in the output directory. */
Test(sweep, bad_specs_fail_before_any_work)
{
    static const struct { const char *axes, *expect; } bad[] = {
        {"sma.wire_cnt = 1:3\n", "did you mean 'sma.wire_count'"},
        {"sma.wire_count = 5:1\n", "empty range"},
        {"geometry.thickness_mm = 1.2:-0.2:2.4\n", "wrong sign"},
        {"geometry.thickness_mm = 1.2:0:2.4\n", "step is zero"},
        {"sma.wire_count = 1, 99\n", "allowed"},
        {"mode = zip\nsma.wire_count = 1:3\nsmp.Tg_C = 40, 42\n", "equal lengths"},
        {"mode = lhs\nsmp.Tg_C = 38:46\n", "samples"},
        {"smp.Tg_C = 38, , 40\n", "empty list entry"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        char dir[FX_DIR], sw[FX_PATH], out[FX_PATH], se[FX_PATH + 16];
        fx_mkdtemp(dir);
        sweep_file(dir, bad[k].axes, sw);
        snprintf(out, sizeof out, "%s/o", dir);
        cr_expect_eq(run_sweep(dir, sw, out, "1"), 2, "case %zu", k);
        snprintf(se, sizeof se, "%s/stderr.txt", dir);
        char *msg = fx_slurp(se);
        cr_expect(msg && strstr(msg, bad[k].expect) && strstr(msg, "s.ini:"), "case %zu: %s", k, msg ? msg : "");
        cr_expect(!fx_exists(out), "case %zu: output directory created", k);
        free(msg);
        fx_rmtree(dir);
    }
}

/* A failed point keeps its error text through a resume (the journal row's last
 * field runs to the end of the line). */
Test(sweep, resume_keeps_the_error_of_a_failed_point, .timeout = 60)
{
    char dir[FX_DIR], sw[FX_PATH], out[FX_PATH];
    fx_mkdtemp(dir);
    sweep_file(dir, "solver.max_steps = 10, 100000\n", sw);
    snprintf(out, sizeof out, "%s/o", dir);
    cr_assert_eq(run_sweep(dir, sw, out, "1"), 0);
    char *first = slurp2(out, "sweep.csv");
    cr_assert_eq(run_sweep(dir, sw, out, "1"), 0); /* everything resumed from the journal */
    char *again = slurp2(out, "sweep.csv");
    cr_assert(first && again);
    cr_expect(strstr(first, "failed,\"") && strstr(first, "IDA failed"), "%s", first);
    cr_expect_str_eq(again, first);
    free(first);
    free(again);
    fx_rmtree(dir);
}
