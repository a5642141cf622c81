/* smc sweep: rows equal single runs, thread-count independence, resume after
 * a torn journal and after kill -9, and bad sweep files refused before work. */
#include <criterion/criterion.h>
#include <math.h>
#include <signal.h>
#include <time.h>

#include "fixtures.h"
#include "smc/config.h"
#include "smc/sweep.h"
#include "studies/sweep_impl.h"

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

/* ---- issue 19: --set, constant axes, invalid points, --best/--where ---- */

/* A sweep file in dir with base = configs/NAME (absolute) and the given axes. */
static void sweep_file_on(const char *dir, const char *config, const char *axes, char path[FX_PATH])
{
    char cwd[256], text[1024];
    cr_assert(getcwd(cwd, sizeof cwd));
    snprintf(text, sizeof text, "[sweep]\nbase = %s/configs/%s\n%s", cwd, config, axes);
    cr_assert_eq(fx_write(dir, "s.ini", text, path), 0);
}

/* Field k of a CSV line without quotes inside fields (sweep.csv cleans its
 * error texts of commas) into buf. */
static const char *field(const char *line, int k, char *buf, size_t len)
{
    for (; k > 0 && line; k--)
        line = strchr(line, ',') ? strchr(line, ',') + 1 : NULL;
    cr_assert(line, "no field");
    snprintf(buf, len, "%.*s", (int)strcspn(line, ",\n"), line);
    return buf;
}

/* Index of the header column name in the first line of csv. */
static int column(const char *csv, const char *name)
{
    char buf[128];
    for (int k = 0; k < 64; k++)
        if (!strcmp(field(csv, k, buf, sizeof buf), name))
            return k;
    cr_assert_fail("no column %s", name);
    return -1;
}

/* The 1.5 mm wire does not fit a 1.2 mm strip: that point is status invalid
 * with the validation message, the other three run and are ok, exit 0. */
Test(sweep, infeasible_point_is_recorded_invalid_and_the_rest_run, .timeout = 60)
{
    char dir[FX_DIR], sw[FX_PATH], out[FX_PATH];
    fx_mkdtemp(dir);
    sweep_file_on(dir, "paper.ini", "sma.wire_diameter_mm = 0.5, 1.5\ngeometry.thickness_mm = 1.2, 2\n", sw);
    snprintf(out, sizeof out, "%s/o", dir);
    const char *args[] = {"sweep", sw, "--out", out, "--threads", "2", "--set", "output.samples_per_cycle=60", NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    char *csv = slurp2(out, "sweep.csv"), *so = slurp2(dir, "stdout.txt"), *js = slurp2(out, "sweep.json");
    cr_assert(csv && so && js);
    cr_expect(strstr(so, "failed 0, invalid 1)"), "%s", so);
    cr_expect(strstr(js, "\"invalid\": 1"), "%s", js);
    int st = column(csv, "status"), er = column(csv, "error"), mx = column(csv, "max_deflection_mm");
    const char *line = strchr(csv, '\n') + 1;
    for (int i = 0; i < 4; i++, line = strchr(line, '\n') + 1) {
        char s[32], e[256], m[64];
        field(line, st, s, sizeof s);
        field(line, er, e, sizeof e);
        double max = strtod(field(line, mx, m, sizeof m), NULL);
        if (i == 2) { /* 1.5 mm wire, 1.2 mm strip */
            cr_expect_str_eq(s, "invalid");
            cr_expect(strstr(e, "does not fit in geometry.thickness_mm = 1.2"), "row 2 error: %s", e);
            cr_expect(isnan(max));
        } else {
            cr_expect_str_eq(s, "ok", "row %d", i);
            cr_expect(max > 10 && max < 25, "row %d: max %g mm", i, max);
        }
    }
    free(csv);
    free(so);
    free(js);
    fx_rmtree(dir);
}

/* A sweep whose every point is invalid is refused before any work. */
Test(sweep, sweep_of_only_invalid_points_is_refused)
{
    char dir[FX_DIR], sw[FX_PATH], out[FX_PATH];
    fx_mkdtemp(dir);
    sweep_file_on(dir, "paper.ini", "sma.wire_diameter_mm = 1.5, 1.6\ngeometry.thickness_mm = 1.2\n", sw);
    snprintf(out, sizeof out, "%s/o", dir);
    cr_expect_eq(run_sweep(dir, sw, out, "1"), 2);
    char *se = slurp2(dir, "stderr.txt");
    cr_expect(se && strstr(se, "every point of the sweep is invalid") && strstr(se, "s.ini:4: point 0"), "%s", se);
    cr_expect(!fx_exists(out));
    free(se);
    fx_rmtree(dir);
}

/* --set reaches every point (each row equals a run with the overrides), it
 * changes the result (against the sweep without it), and sweep.json and
 * config.ini record it; a --set of a swept key is refused. */
Test(sweep, set_applies_to_every_point_and_is_recorded, .timeout = 60)
{
    char dir[FX_DIR], sw[FX_PATH], out[FX_PATH], plain[FX_PATH];
    fx_mkdtemp(dir);
    sweep_file(dir, "smp.Tg_C = 40, 46\n", sw);
    snprintf(out, sizeof out, "%s/o", dir);
    snprintf(plain, sizeof plain, "%s/plain", dir);
    const char *sets[2] = {"sma.wire_count=3", "output.samples_per_cycle=60"};
    const char *args[] = {"sweep", sw, "--out", out, "--set", sets[0], "--set", sets[1], NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    const char *args_plain[] = {"sweep", sw, "--out", plain, "--set", sets[1], NULL};
    cr_assert_eq(fx_run_smc(dir, args_plain), 0);
    char *csv = slurp2(out, "sweep.csv"), *csv_plain = slurp2(plain, "sweep.csv"), *js = slurp2(out, "sweep.json"),
         *ini = slurp2(out, "config.ini");
    cr_assert(csv && csv_plain && js && ini);
    cr_expect(strstr(js, "\"overrides\": [\"sma.wire_count=3\", \"output.samples_per_cycle=60\"]"), "%s", js);
    cr_expect(strstr(ini, "--set sma.wire_count=3") && strstr(ini, "wire_count = 3"), "%s", ini);
    int mx = column(csv, "max_deflection_mm");
    const char *line = strchr(csv, '\n') + 1, *lp = strchr(csv_plain, '\n') + 1;
    const char *tg[2] = {"smp.Tg_C=40", "smp.Tg_C=46"};
    for (int i = 0; i < 2; i++, line = strchr(line, '\n') + 1, lp = strchr(lp, '\n') + 1) {
        smc_params p;
        smc_error e = {0, ""};
        char m[64];
        cr_assert_eq(smc_config_load("configs/paper.ini", &p, &e), SMC_OK);
        cr_assert_eq(smc_config_apply_set(&p, sets[0], &e) || smc_config_apply_set(&p, sets[1], &e) ||
                         smc_config_apply_set(&p, tg[i], &e), SMC_OK);
        smc_point_result r;
        smc_point_evaluate(&p, p.cycles.periodic_tol_mm, &r);
        double got = strtod(field(line, mx, m, sizeof m), NULL), without = strtod(field(lp, mx, m, sizeof m), NULL);
        cr_expect(fabs(got - r.max_mm) <= 1e-9 * fabs(r.max_mm), "point %d: %.12g vs %.12g", i, got, r.max_mm);
        cr_expect(fabs(got - without) > 0.1, "point %d: 3 wires %.6g mm, 1 wire %.6g mm", i, got, without);
    }
    const char *bad[] = {"sweep", sw, "--out", out, "--set", "smp.Tg_C=50", NULL};
    cr_expect_eq(fx_run_smc(dir, bad), 2);
    char *se = slurp2(dir, "stderr.txt");
    cr_expect(se && strstr(se, "smp.Tg_C is an axis of") && strstr(se, "(line 3)"), "%s", se ? se : "");
    free(se);
    free(csv);
    free(csv_plain);
    free(js);
    free(ini);
    fx_rmtree(dir);
}

/* Load the sweep file text written into dir (base: the paper config). */
static smc_sweep *load_text(const char *dir, const char *axes)
{
    char sw[FX_PATH];
    smc_sweep *s = NULL;
    smc_error e = {0, ""};
    sweep_file(dir, axes, sw);
    cr_assert_eq(smc_sweep_load(sw, &s, &e), SMC_OK, "%s: %s", axes, e.msg);
    return s;
}

/* An axis of one value is a constant in lhs (a list of one and a:a alike,
 * drawing nothing: the other axes are those of the sweep without it) and in
 * zip (repeated at every point), and smc sweep runs such an lhs. */
Test(sweep, constant_axes_are_accepted_in_every_mode, .timeout = 60)
{
    char dir[FX_DIR], sw[FX_PATH], out[FX_PATH];
    fx_mkdtemp(dir);
    const char *lhs = "mode = lhs\nsamples = 5\nseed = 3\nsmp.Tg_C = 38:46\n";
    char with_list[256], with_range[256];
    snprintf(with_list, sizeof with_list, "%ssma.wire_count = 2\nsma.CM_MPa_per_C = 6:12\n", lhs);
    snprintf(with_range, sizeof with_range, "%ssma.wire_count = 2:2\nsma.CM_MPa_per_C = 6:12\n", lhs);
    char without[256];
    snprintf(without, sizeof without, "%ssma.CM_MPa_per_C = 6:12\n", lhs);
    smc_sweep *a = load_text(dir, with_list), *b = load_text(dir, with_range), *c = load_text(dir, without);
    for (size_t i = 0; i < 5; i++) {
        smc_params pa, pb, pc;
        double in[SMC_SWEEP_MAX_AXES];
        cr_assert_eq(smc_sweep_point(a, i, &pa, in, NULL) || smc_sweep_point(b, i, &pb, in, NULL) ||
                         smc_sweep_point(c, i, &pc, in, NULL), SMC_OK);
        cr_expect(pa.sma.wire_count == 2 && pb.sma.wire_count == 2 && pc.sma.wire_count == 1, "point %zu", i);
        cr_expect(pa.smp.Tg_C == pc.smp.Tg_C && pb.smp.Tg_C == pc.smp.Tg_C, "point %zu: Tg %g %g %g", i, pa.smp.Tg_C,
                  pb.smp.Tg_C, pc.smp.Tg_C);
        cr_expect(pa.sma.CM_MPa_per_C == pc.sma.CM_MPa_per_C, "point %zu: C_M", i);
        cr_expect(pa.smp.Tg_C >= 38 && pa.smp.Tg_C <= 46);
    }
    smc_sweep *z = load_text(dir, "mode = zip\nsmp.Tg_C = 38, 42, 46\nsma.wire_count = 2\n");
    cr_expect_eq(z->npoints, 3);
    for (size_t i = 0; i < z->npoints; i++) {
        smc_params p;
        double in[SMC_SWEEP_MAX_AXES];
        cr_assert_eq(smc_sweep_point(z, i, &p, in, NULL), SMC_OK);
        cr_expect(p.sma.wire_count == 2 && p.smp.Tg_C == 38 + 4.0 * (double)i, "zip point %zu", i);
    }
    smc_sweep_free(a);
    smc_sweep_free(b);
    smc_sweep_free(c);
    smc_sweep_free(z);
    snprintf(with_list + strlen(with_list), sizeof with_list - strlen(with_list), "output.samples_per_cycle = 60\n");
    sweep_file(dir, with_list, sw);
    snprintf(out, sizeof out, "%s/o", dir);
    cr_expect_eq(run_sweep(dir, sw, out, "2"), 0);
    cr_expect(fx_exists(out) && fx_count(out, "sweep.csv") == 1);
    sweep_file(dir, "mode = lhs\nsamples = 3\nsmp.Tg_C = 38, 40\n", sw); /* a list of several is no lhs axis */
    cr_expect_eq(run_sweep(dir, sw, out, "1"), 2);
    fx_rmtree(dir);
}

/* The rows a plain filter over sweep.csv picks: status ok, settled below
 * limit, stroke above stroke_min, sorted by stroke (descending, or
 * ascending), the first top of them; their point numbers in pick[]. */
static int pick_rows(const char *csv, double limit, double stroke_min, int ascending, int top, int *pick)
{
    int st = column(csv, "status"), se = column(csv, "settled_deflection_mm"), sk = column(csv, "stroke_mm"), n = 0;
    double key[64];
    int pt[64];
    for (const char *l = strchr(csv, '\n') + 1; *l && n < 64; l = strchr(l, '\n') + 1) {
        char a[32], b[64], c[64];
        if (strcmp(field(l, st, a, sizeof a), "ok") || !(strtod(field(l, se, b, sizeof b), NULL) < limit))
            continue;
        key[n] = strtod(field(l, sk, c, sizeof c), NULL);
        if (key[n] > stroke_min)
            pt[n++] = atoi(l);
    }
    for (int i = 0; i < n; i++) /* selection sort: the best first, ties by point */
        for (int j = i + 1; j < n; j++)
            if (ascending ? key[j] < key[i] : key[j] > key[i]) {
                double t = key[i];
                int u = pt[i];
                key[i] = key[j], pt[i] = pt[j], key[j] = t, pt[j] = u;
            }
    for (int i = 0; i < n && i < top; i++)
        pick[i] = pt[i];
    return n < top ? n : top;
}

/* The point numbers of the rows printed after the header in text. */
static int printed_rows(const char *text, int *pt)
{
    const char *l = strstr(text, "point,");
    int n = 0;
    cr_assert(l, "no header in %s", text);
    for (l = strchr(l, '\n') + 1; *l && n < 64; l = strchr(l, '\n') + 1)
        pt[n++] = atoi(l);
    return n;
}

static void expect_same_rows(const char *what, const int *want, int nw, const int *got, int ng)
{
    cr_expect_eq(ng, nw, "%s: %d rows printed, the filter picks %d", what, ng, nw);
    for (int i = 0; i < nw && i < ng; i++)
        cr_expect_eq(got[i], want[i], "%s: row %d is point %d, the filter's %d", what, i, got[i], want[i]);
}

/* --best/--where at the end of a sweep and smc best over its sweep.csv print
 * the rows a plain filter in this test picks (an invalid point included in
 * the sweep and excluded from the ranking). */
Test(sweep, best_where_prints_the_rows_a_plain_filter_picks, .timeout = 90)
{
    char dir[FX_DIR], sw[FX_PATH], out[FX_PATH], csvp[FX_PATH + 16];
    fx_mkdtemp(dir);
    sweep_file_on(dir, "paper-self-accommodated.ini",
                  "sma.wire_count = 1:3\ngeometry.thickness_mm = 0.25, 1.2, 1.6, 2\noutput.samples_per_cycle = 60\n", sw);
    snprintf(out, sizeof out, "%s/o", dir);
    const char *args[] = {"sweep", sw, "--out", out, "--best", "stroke_mm", "--where", "settled_deflection_mm < 18.6",
                          "--top", "3", NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    char *csv = slurp2(out, "sweep.csv"), *so = slurp2(dir, "stdout.txt");
    cr_assert(csv && so);
    cr_expect(strstr(csv, ",invalid,"), "no invalid row (0.25 mm strip): %s", csv);
    int want[64], got[64], nw = pick_rows(csv, 18.6, -1, 0, 3, want), ng = printed_rows(so, got);
    int all[64], nall = pick_rows(csv, 18.6, -1, 0, 64, all);
    cr_expect(nw == 3 && nall > 3, "the filter picks %d of %d: --top must cut", nw, nall);
    expect_same_rows("smc sweep --best", want, nw, got, ng);
    /* smc best on the file: two clauses, ascending */
    snprintf(csvp, sizeof csvp, "%s/sweep.csv", out);
    char where[96];
    snprintf(where, sizeof where, "settled_deflection_mm < 19.2 and stroke_mm > 0.5");
    const char *best[] = {"best", csvp, "--best", "-stroke_mm", "--where", where, "--top", "4", NULL};
    cr_assert_eq(fx_run_smc(dir, best), 0);
    free(so);
    so = slurp2(dir, "stdout.txt");
    int keep[64], nk = pick_rows(csv, 19.2, 0.5, 1, 4, keep);
    ng = printed_rows(so, got);
    expect_same_rows("smc best -stroke_mm", keep, nk, got, ng);
    cr_expect(nk == 4 && pick_rows(csv, 19.2, -1, 1, 64, all) > nk, "%d rows: the stroke clause must cut", nk);
    const char *typo[] = {"best", csvp, "--best", "strok_mm", NULL};
    cr_expect_eq(fx_run_smc(dir, typo), 2);
    char *se = slurp2(dir, "stderr.txt");
    cr_expect(se && strstr(se, "unknown column 'strok_mm'") && strstr(se, "did you mean 'stroke_mm'"), "%s", se);
    free(se);
    free(csv);
    free(so);
    fx_rmtree(dir);
}

/* --where on a cell that is not a number (a failed or invalid point's nan):
 * no clause holds for it, != included (it held for != before). */
Test(sweep, best_where_keeps_no_row_whose_cell_is_not_a_number, .timeout = 30)
{
    char dir[FX_DIR], csv[FX_PATH];
    fx_mkdtemp(dir);
    snprintf(csv, sizeof csv, "%s/s.csv", dir);
    FILE *f = fopen(csv, "w");
    cr_assert(f);
    fputs("point,x_mm,stroke_mm,status,error\n0,1,2,ok,\"\"\n1,nan,3,ok,\"\"\n2,5,4,ok,\"\"\n", f);
    fclose(f);
    const char *args[] = {"best", csv, "--best", "stroke_mm", "--where", "x_mm != 3", NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    char *out = slurp2(dir, "stdout.txt");
    cr_assert(out);
    cr_expect(strstr(out, "\n2,5,4,ok") && strstr(out, "\n0,1,2,ok"), "%s", out);
    cr_expect(!strstr(out, "nan"), "the nan row is kept: %s", out);
    free(out);
    fx_rmtree(dir);
}
