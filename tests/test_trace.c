/* How outputs record how they were made (config.ini in the folders of run,
 * cycles, sweep and diagnose; the command line and the overrides in
 * summary.json and sweep.json), smc cycles' cycle count from the
 * config, and the progress lines on and off a terminal.  Coarse settings keep
 * each run well under a second. */
#define _XOPEN_SOURCE 700 /* posix_openpt, grantpt, unlockpt, ptsname */
#include <criterion/criterion.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <time.h>

#include "fixtures.h"
#include "smc/config.h"
#include "smc/io.h"
#include "util/io_impl.h"

#define COARSE "[beam]\nelements = 2\n[section]\nsma_cells = 4\nsmp_thickness_cells = 8\n" \
               "[output]\nsamples_per_cycle = 60\n"
#define SHORT "[protocol]\nheat_time_s = 20\ncool_time_s = 20\n" /* 40 s cycles */

static char dir[FX_DIR];
static void setup(void) { fx_mkdtemp(dir); }
static void teardown(void) { fx_rmtree(dir); }
TestSuite(trace, .init = setup, .fini = teardown);
TestSuite(progress, .init = setup, .fini = teardown);

static char *slurp_at(const char *d, const char *name)
{
    char p[2 * FX_PATH];
    snprintf(p, sizeof p, "%s/%s", d, name);
    char *s = fx_slurp(p);
    cr_assert(s, "cannot read %s", p);
    return s;
}

/* dir/name holding text; the path in path. */
static void write_config(const char *name, const char *text, char path[FX_PATH])
{
    cr_assert_eq(fx_write(dir, name, text, path), 0);
}

/* smc args (NULL-terminated) must exit 0; its stderr (caller frees). */
static char *smc_ok(const char *const *args)
{
    int rc = fx_run_smc(dir, args);
    char *err = slurp_at(dir, "stderr.txt");
    cr_assert_eq(rc, 0, "smc %s exited %d: %s", args[0], rc, err);
    return err;
}

/* text without every line holding one of keys (NULL-terminated). */
static char *drop_lines(char *text, const char *const *keys)
{
    char *w = text;
    for (char *line = text; *line;) {
        size_t n = strcspn(line, "\n") + (line[strcspn(line, "\n")] == '\n');
        int drop = 0;
        char end = line[n];
        line[n] = '\0';
        for (size_t k = 0; keys[k] && !drop; k++)
            drop = strstr(line, keys[k]) != NULL;
        line[n] = end;
        if (!drop)
            memmove(w, line, n), w += n;
        line += n;
    }
    *w = '\0';
    return text;
}

/* Every registry key of a equals b's, by its INI text. */
static void expect_same_params(const smc_params *a, const smc_params *b)
{
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    for (size_t i = 0; i < n; i++) {
        char va[SMC_PATH_LEN], vb[SMC_PATH_LEN];
        smc_param_get_text(a, &t[i], va, sizeof va);
        smc_param_get_text(b, &t[i], vb, sizeof vb);
        if (t[i].type == SMC_PT_DOUBLE)
            cr_expect_eq(smc_param_get_number(a, &t[i]), smc_param_get_number(b, &t[i]), "%s.%s: %s vs %s",
                         t[i].section, t[i].key, va, vb);
        else
            cr_expect_str_eq(va, vb, "%s.%s", t[i].section, t[i].key);
    }
}

/* ---- config.ini and the command line --------------------------------------------- */

/* A run with two --set overrides, then smc run OUT/config.ini: the same
 * timeseries.csv (and shapes.csv, cycles.csv) byte for byte, the same
 * summary.json but for the fields saying how it was called and the wall
 * time; summary.json names the overrides and the command line; config.ini
 * loads alone to the overridden set. */
Test(trace, run_from_config_ini_reproduces_the_run, .timeout = 60)
{
    char cfg[FX_PATH], out[FX_PATH], out2[FX_PATH];
    write_config("coarse.ini", COARSE, cfg);
    snprintf(out, sizeof out, "%s/out", dir);
    snprintf(out2, sizeof out2, "%s/out2", dir);
    const char *a1[] = {"run", cfg, "--set", "sma.wire_count=2", "--set", "smp.Tg_C=47.5", "--out", out, NULL};
    free(smc_ok(a1));
    char ini[FX_PATH + 16];
    snprintf(ini, sizeof ini, "%s/config.ini", out);
    const char *a2[] = {"run", ini, "--out", out2, NULL};
    free(smc_ok(a2));
    static const char *const same[] = {"timeseries.csv", "shapes.csv", "cycles.csv", "thermal_map.csv"};
    for (size_t k = 0; k < sizeof same / sizeof same[0]; k++) {
        char *x = slurp_at(out, same[k]), *y = slurp_at(out2, same[k]);
        const char *row = strchr(x, '\n');
        cr_expect(row && row[1], "%s has no data row", same[k]);
        cr_expect_str_eq(x, y, "%s differs after the rerun from config.ini", same[k]);
        free(x);
        free(y);
    }
    char *s1 = slurp_at(out, "summary.json"), *s2 = slurp_at(out2, "summary.json");
    char want[3 * FX_PATH];
    snprintf(want, sizeof want, "\"command_line\": [\"smc\", \"run\", \"%s\", \"--set\", \"sma.wire_count=2\", \"--set\", "
             "\"smp.Tg_C=47.5\", \"--out\", \"%s\"]", cfg, out);
    cr_expect(strstr(s1, want), "summary.json lacks %s:\n%s", want, s1);
    cr_expect(strstr(s1, "\"overrides\": [\"sma.wire_count=2\", \"smp.Tg_C=47.5\"]"), "%s", s1);
    cr_expect(strstr(s2, "\"overrides\": []"), "%s", s2);
    static const char *const how[] = {"\"config\": ", "\"command_line\": ", "\"overrides\": ", "\"working_directory\": ",
                                      "\"wall_time_s\": ", NULL};
    cr_expect_str_eq(drop_lines(s1, how), drop_lines(s2, how));
    smc_params p, q;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load(cfg, &p, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_config_apply_sets(&p, "sma.wire_count=2 smp.Tg_C=47.5", &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_config_load(ini, &q, &e), SMC_OK, "%s", e.msg);
    cr_expect_eq(q.sma.wire_count, 2);
    expect_same_params(&p, &q);
    free(s1);
    free(s2);
}

/* Quotes, backslashes and control characters of a command line stay valid
 * JSON and come back as they were. */
Test(trace, command_line_is_json_escaped)
{
    char path[FX_PATH];
    snprintf(path, sizeof path, "%s/j.json", dir);
    FILE *f = fopen(path, "w");
    cr_assert(f);
    const char *argv[] = {"smc", "run", "a \"b\"\\c", "tab\there\nnew\x01"};
    smc_trace t = {argv, 4, argv + 2, 1, "/w\"d"};
    fputc('{', f);
    smc_json_string(f, "x");
    smc_json_trace(f, &t);
    fclose(f);
    char *s = fx_slurp(path);
    cr_expect_str_eq(s, "{\"x\",\n  \"command_line\": [\"smc\", \"run\", \"a \\\"b\\\"\\\\c\", "
                        "\"tab\\there\\nnew\\u0001\"],\n  \"overrides\": [\"a \\\"b\\\"\\\\c\"],\n"
                        "  \"working_directory\": \"/w\\\"d\"");
    free(s);
}

/* A folder name with a quote and a backslash: summary.json's command line
 * stays valid (escaped), config.ini's comment keeps the name. */
Test(trace, output_path_with_quotes_is_escaped_in_summary_json, .timeout = 60)
{
    char cfg[FX_PATH], out[FX_PATH];
    write_config("coarse.ini", COARSE, cfg);
    snprintf(out, sizeof out, "%s/q\"u\\ote", dir);
    const char *a[] = {"run", cfg, "--set", "protocol.heat_time_s=20", "--out", out, NULL};
    free(smc_ok(a));
    char *s = slurp_at(out, "summary.json");
    cr_expect(strstr(s, "/q\\\"u\\\\ote\"]"), "%s", s);
    free(s);
}

/* ---- smc cycles: the cycle count ------------------------------------------------- */

/* Rows of cycles.csv after its header. */
static int cycle_rows(const char *out)
{
    char *c = slurp_at(out, "cycles.csv");
    int rows = -1;
    for (char *p = c; (p = strchr(p, '\n')); p++)
        rows++;
    free(c);
    return rows;
}

/* smc cycles CFG [--cycles N] --out DIR/name: the cycles of its outputs
 * (cycles.csv rows, summary.json, config.ini all agree); its stderr in *err. */
static int cycles_of(const char *cfg, const char *n, const char *name, char **err)
{
    char out[FX_PATH];
    snprintf(out, sizeof out, "%s/%s", dir, name);
    const char *a[] = {"cycles", cfg, "--out", out, n ? "--cycles" : NULL, n, NULL};
    *err = smc_ok(a);
    int rows = cycle_rows(out), js = -1, ini = -1;
    char *s = slurp_at(out, "summary.json"), *c = slurp_at(out, "config.ini");
    const char *k = strstr(s, "\"cycles\": "), *l = strstr(c, "\ncycles = ");
    cr_assert(k && sscanf(k + 10, "%d", &js) == 1 && l && sscanf(l + 10, "%d", &ini) == 1);
    cr_expect(rows == js && js == ini, "cycles.csv %d rows, summary.json %d, config.ini %d", rows, js, ini);
    free(s);
    free(c);
    return rows;
}

Test(trace, cycles_takes_the_count_of_the_config_and_cycles_option_overrides_it, .timeout = 60)
{
    char cfg[FX_PATH], *err;
    write_config("three.ini", COARSE SHORT "cycles = 3\n", cfg);
    cr_expect_eq(cycles_of(cfg, NULL, "c3", &err), 3);
    cr_expect_not(strstr(err, "running 5"), "%s", err);
    free(err);
    cr_expect_eq(cycles_of(cfg, "2", "c2", &err), 2);
    free(err);
    /* and the folder's config.ini runs the same study again */
    char ini[FX_PATH + 16];
    snprintf(ini, sizeof ini, "%s/c3/config.ini", dir);
    cr_expect_eq(cycles_of(ini, NULL, "c3again", &err), 3);
    free(err);
    char a[2 * FX_PATH], b[2 * FX_PATH];
    snprintf(a, sizeof a, "%s/c3", dir);
    snprintf(b, sizeof b, "%s/c3again", dir);
    char *x = slurp_at(a, "timeseries.csv"), *y = slurp_at(b, "timeseries.csv");
    cr_expect(!strcmp(x, y), "timeseries.csv differs after smc cycles config.ini");
    free(x);
    free(y);
}

/* A config of one cycle (as every paper config) is no stability study: 5
 * cycles, and a note saying so. */
Test(trace, cycles_of_a_one_cycle_config_runs_five_with_a_note, .timeout = 60)
{
    char cfg[FX_PATH], *err;
    write_config("one.ini", COARSE SHORT, cfg);
    cr_expect_eq(cycles_of(cfg, NULL, "c", &err), 5);
    cr_expect(strstr(err, "smc cycles: info: ") && strstr(err, "protocol.cycles = 1: running 5 cycles"), "%s", err);
    free(err);
    cr_expect_eq(cycles_of(cfg, "1", "c1", &err), 1);
    free(err);
    char *o = slurp_at(dir, "stdout.txt");
    cr_expect(strstr(o, "periodic_from_cycle = none (one cycle: no later stroke to compare)"), "%s", o);
    free(o);
}

/* ---- smc sweep ---------------------------------------------------------------- */

/* smc sweep of smp.Tg_C = values over the coarse base cfg (DIR/c.ini; sweep
 * file sw) into out, on one thread; its stderr (caller frees). */
static char *sweep_tg(const char *values, char cfg[FX_PATH], char sw[FX_PATH], char out[FX_PATH])
{
    char text[256];
    write_config("c.ini", COARSE SHORT, cfg);
    snprintf(text, sizeof text, "[sweep]\nbase = c.ini\nsmp.Tg_C = %s\n", values);
    write_config("s.ini", text, sw);
    snprintf(out, FX_PATH, "%s/sw", dir);
    const char *a[] = {"sweep", sw, "--out", out, "--threads", "1", NULL};
    return smc_ok(a);
}

/* sweep.json records the command line (a sweep takes no --set: no
 * overrides); config.ini is the base every point starts from. */
Test(trace, sweep_records_the_command_line_and_writes_the_base_as_config_ini, .timeout = 60)
{
    char cfg[FX_PATH], sw[FX_PATH], out[FX_PATH];
    free(sweep_tg("40, 44", cfg, sw, out));
    char *js = slurp_at(out, "sweep.json"), want[3 * FX_PATH];
    snprintf(want, sizeof want, "\"command_line\": [\"smc\", \"sweep\", \"%s\", \"--out\", \"%s\", \"--threads\", \"1\"],\n"
             "  \"overrides\": [],\n  \"working_directory\": \"", sw, out);
    cr_expect(strstr(js, want), "sweep.json lacks %s:\n%s", want, js);
    smc_params p, q;
    smc_error e = {0, ""};
    char ini[FX_PATH + 16];
    snprintf(ini, sizeof ini, "%s/config.ini", out);
    cr_assert_eq(smc_config_load(cfg, &p, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_config_load(ini, &q, &e), SMC_OK, "%s", e.msg);
    expect_same_params(&p, &q);
    free(js);
}

/* smc diagnose's folder holds its nominal model (config and --set) as config.ini. */
Test(trace, diagnose_writes_the_nominal_model_as_config_ini, .timeout = 60)
{
    char cfg[FX_PATH], data[FX_PATH], out[FX_PATH];
    write_config("c.ini", COARSE "[protocol]\nheat_time_s = 5\ncool_time_s = 5\n", cfg);
    snprintf(data, sizeof data, "%s/data.csv", dir);
    snprintf(out, sizeof out, "%s/dg", dir);
    const char *mk[] = {"synth", cfg, "--set", "effects.measurement=on", "--noise-mm", "0.05", "--out", data, NULL};
    free(smc_ok(mk));
    const char *a[] = {"diagnose", cfg, data, "--only", "measurement", "--threads", "1", "--quiet",
                       "--set", "smp.Tg_C=45", "--out", out, NULL};
    free(smc_ok(a));
    smc_params p, q;
    smc_error e = {0, ""};
    char ini[FX_PATH + 16];
    snprintf(ini, sizeof ini, "%s/config.ini", out);
    cr_assert_eq(smc_config_load(cfg, &p, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_config_apply_set(&p, "smp.Tg_C=45", &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_config_load(ini, &q, &e), SMC_OK, "%s", e.msg);
    expect_same_params(&p, &q);
}

/* ---- progress lines ---------------------------------------------------------- */

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Lines of text that start with prefix. */
static int count_lines(const char *text, const char *prefix)
{
    int n = 0;
    for (const char *l = text; l && *l; l = strchr(l, '\n'), l = l ? l + 1 : NULL)
        n += !strncmp(l, prefix, strlen(prefix));
    return n;
}

/* Off a terminal (stderr to a file): a plain line per period (0.05 s here),
 * never a carriage return, far fewer lines than samples; with the default
 * period of 10 s a run of a second prints none. */
Test(progress, off_a_terminal_a_plain_line_per_period, .timeout = 60)
{
    char cfg[FX_PATH], out[FX_PATH];
    write_config("c.ini", COARSE SHORT, cfg);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *a[] = {"cycles", cfg, "--cycles", "60", "--out", out, NULL};
    setenv("SMC_PROGRESS_PERIOD_S", "0.05", 1);
    double t0 = now_s();
    char *err = smc_ok(a);
    double wall = now_s() - t0;
    int n = count_lines(err, "smc cycles: cycle ");
    cr_log_info("progress: %d lines in %.2f s at a 0.05 s period (3600 samples)", n, wall);
    cr_expect(!strchr(err, '\r'), "a terminal line off a terminal: %s", err);
    cr_expect(n >= 2 && n <= wall / 0.05 + 1, "%d lines in %.2f s: %s", n, wall, err);
    cr_expect(strstr(err, "/60, t = ") && strstr(err, " %, elapsed ") && strstr(err, ", ETA "), "%s", err);
    free(err);
    unsetenv("SMC_PROGRESS_PERIOD_S");
    free(smc_ok(a));
    err = slurp_at(dir, "stderr.txt");
    cr_expect_eq(count_lines(err, "smc cycles: cycle "), 0, "lines at the default period: %s", err);
    free(err);
}

/* A sweep off a terminal: a line as points finish (period 1 ms here). */
Test(progress, sweep_off_a_terminal_counts_points, .timeout = 60)
{
    char cfg[FX_PATH], sw[FX_PATH], out[FX_PATH];
    setenv("SMC_PROGRESS_PERIOD_S", "0.001", 1);
    char *err = sweep_tg("40, 42, 44", cfg, sw, out);
    cr_expect(strstr(err, "smc sweep: 3/3 points, 0 failed, 100 %, elapsed ") && !strchr(err, '\r'), "%s", err);
    free(err);
}

Test(progress, bad_period_is_a_usage_error_without_output)
{
    char cfg[FX_PATH], out[FX_PATH];
    write_config("c.ini", COARSE, cfg);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *a[] = {"run", cfg, "--out", out, NULL};
    setenv("SMC_PROGRESS_PERIOD_S", "soon", 1);
    cr_expect_eq(fx_run_smc(dir, a), 2);
    char *err = slurp_at(dir, "stderr.txt");
    cr_expect(strstr(err, "SMC_PROGRESS_PERIOD_S") && strstr(err, "'soon'") && strstr(err, "[0, 86400]"), "%s", err);
    cr_expect_eq(fx_count(out, ""), 0, "files written despite the error");
    free(err);
}

/* smc args with stderr on a pseudo-terminal (stdout to dir/stdout.txt);
 * what it wrote there into buf.  Returns the exit status, -2 when the
 * system has no pseudo-terminals. */
static int run_on_pty(const char *const *args, char *buf, size_t len)
{
    const char *bin = getenv("SMC_BIN") ? getenv("SMC_BIN") : "build/smc";
    const char *argv[16] = {bin};
    for (int i = 0; args[i] && i < 14; i++)
        argv[i + 1] = args[i];
    int m = posix_openpt(O_RDWR | O_NOCTTY), st;
    if (m < 0)
        return -2; /* no pseudo-terminals here (no /dev/pts) */
    cr_assert(grantpt(m) == 0 && unlockpt(m) == 0);
    char out[FX_PATH];
    snprintf(out, sizeof out, "%s/stdout.txt", dir);
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        int s = open(ptsname(m), O_RDWR | O_NOCTTY), o = open(out, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (s < 0 || o < 0 || dup2(s, 2) < 0 || dup2(o, 1) < 0)
            _exit(126);
        close(m);
        execv(bin, (char *const *)argv);
        _exit(127);
    }
    size_t n = 0;
    ssize_t r;
    /* the pty gives EIO once the child, its only writer, has exited */
    while (n + 1 < len && ((r = read(m, buf + n, len - n - 1)) > 0 || (r < 0 && errno == EINTR)))
        n += r > 0 ? (size_t)r : 0;
    buf[n] = '\0';
    close(m);
    cr_assert_eq(waitpid(pid, &st, 0), pid);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* On a terminal: one line rewritten in place (carriage returns), with the
 * cycle count, the percentage and an ETA, ended by a newline at 100 %. */
Test(progress, on_a_terminal_one_line_rewritten_with_an_eta, .timeout = 60)
{
    char cfg[FX_PATH], out[FX_PATH], buf[1 << 16];
    write_config("c.ini", COARSE SHORT, cfg);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *a[] = {"cycles", cfg, "--cycles", "20", "--out", out, NULL};
    int rc = run_on_pty(a, buf, sizeof buf);
    if (rc == -2)
        cr_skip_test("no pseudo-terminal (posix_openpt failed)");
    cr_assert_eq(rc, 0, "%s", buf);
    cr_expect(strstr(buf, "\rsmc cycles: cycle 1/20, t = ") && strstr(buf, ", ETA "), "%s", buf);
    cr_expect(strstr(buf, "\rsmc cycles: cycle 20/20, t = 800.0 / 800.0 s, 100 %"), "%s", buf);
    cr_expect(strstr(buf, "ETA 0.0 s   \r\n"), "the last line is not ended: %s", buf); /* the pty's \n -> \r\n */
}
