/* Hardening (issue 10): nothing lost when smc run / sweep / diagnose is
 * killed (SIGKILL at seeded random moments): every output is absent or
 * complete, a sweep resumes to the uninterrupted sweep.csv.  On the tiny
 * model of support/hardening.h. */
#include <criterion/logging.h>
#include <math.h>
#include <signal.h>
#include <sys/prctl.h>

#include "support/hardening.h"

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
        char *a = mask_line(mask_wall(slurp_at(out, names[k])), "\"command_line\": "),
             *b = mask_line(mask_wall(slurp_at(ref, names[k])), "\"command_line\": ");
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
