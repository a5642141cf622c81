/* SIGINT and SIGTERM: a sweep stops starting points, says how many are
 * journaled, exits 130 without a sweep.csv, and the rerun finishes it to the
 * uninterrupted file byte for byte; a diagnosis ends with exit 130 and says
 * that nothing was kept. */
#include <criterion/criterion.h>
#include <errno.h>
#include <signal.h>
#include <time.h>

#include "fixtures.h"

/* Start smc with args (NULL-terminated, argv[0] excluded), stdout and
 * stderr into dir/stdout.txt, dir/stderr.txt. */
static pid_t start(const char *dir, const char *const *args)
{
    pid_t pid = fx_spawn_smc(dir, args);
    cr_assert(pid > 0);
    return pid;
}

/* Exit status of pid (-1: it did not exit normally, e.g. killed by the signal). */
static int wait_exit(pid_t pid)
{
    int status;
    cr_assert_eq(waitpid(pid, &status, 0), pid);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

static void nap_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* Lines of a file (0 if it does not exist). */
static int lines(const char *path)
{
    char *t = fx_slurp(path);
    int n = 0;
    for (const char *c = t; c && *c; c++)
        n += *c == '\n';
    free(t);
    return n;
}

/* Until the journal has at least rows point rows (after its header). */
static void wait_journal(const char *journal, int rows, pid_t pid)
{
    for (int k = 0; k < 20000 && lines(journal) < rows + 1; k++) {
        cr_assert_eq(waitpid(pid, NULL, WNOHANG), 0, "the sweep ended before %d points", rows);
        nap_ms(1);
    }
}

static char *slurp_in(const char *dir, const char *name)
{
    char p[FX_PATH + 64];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return fx_slurp(p);
}

/* 40 points of the paper actuator (about 1 s on one thread): interrupted
 * after 3 are journaled by sig, then rerun. */
static void interrupt_and_resume(int sig)
{
    char dir[FX_DIR], sw[FX_PATH], ref[FX_PATH], out[FX_PATH], journal[FX_PATH + 32], cwd[256], text[512];
    fx_mkdtemp(dir);
    cr_assert(getcwd(cwd, sizeof cwd));
    snprintf(text, sizeof text, "[sweep]\nbase = %s/configs/paper.ini\nsmp.Tg_C = 38:0.5:57.5\n", cwd);
    cr_assert_eq(fx_write(dir, "s.ini", text, sw), 0);
    snprintf(ref, sizeof ref, "%s/ref", dir);
    snprintf(out, sizeof out, "%s/o", dir);
    snprintf(journal, sizeof journal, "%s/sweep.journal", out);
    const char *ref_args[] = {"sweep", sw, "--out", ref, "--threads", "1", NULL};
    cr_assert_eq(fx_run_smc(dir, ref_args), 0);
    const char *args[] = {"sweep", sw, "--out", out, "--threads", "1", NULL};
    pid_t pid = start(dir, args);
    wait_journal(journal, 3, pid);
    kill(pid, sig);
    int ex = wait_exit(pid);
    char *se = slurp_in(dir, "stderr.txt"), sweep_csv[FX_PATH + 32];
    cr_assert(se);
    size_t kept = 0, total = 0;
    const char *m = strstr(se, "interrupted: ");
    cr_expect_eq(ex, 130, "exit %d after signal %d; stderr: %s", ex, sig, se);
    cr_assert(m && sscanf(m, "interrupted: %zu of %zu points journaled", &kept, &total) == 2, "stderr: %s", se);
    cr_expect(strstr(m, "rerun the same command to resume"), "%s", m);
    cr_expect_eq(total, 40);
    cr_expect(kept >= 3 && kept < 40, "%zu journaled", kept);
    cr_expect_eq(lines(journal), (int)kept + 1, "the journal holds %d rows, the message says %zu", lines(journal) - 1,
                 kept);
    snprintf(sweep_csv, sizeof sweep_csv, "%s/sweep.csv", out);
    cr_expect(!fx_exists(sweep_csv), "an interrupted sweep wrote sweep.csv");
    cr_expect_eq(fx_count(out, "sweep.csv"), 0, "a temporary sweep.csv is left");
    cr_log_info("signal %d: %zu of 40 points journaled", sig, kept);
    cr_assert_eq(fx_run_smc(dir, args), 0);
    char *so = slurp_in(dir, "stdout.txt"), *a = slurp_in(ref, "sweep.csv"), *b = slurp_in(out, "sweep.csv");
    char want[64];
    snprintf(want, sizeof want, "computed %zu, resumed %zu,", 40 - kept, kept);
    cr_expect(so && strstr(so, want), "want '%s': %s", want, so ? so : "");
    cr_assert(a && b);
    cr_expect_str_eq(b, a, "the resumed sweep.csv differs from the uninterrupted one");
    free(se);
    free(so);
    free(a);
    free(b);
    fx_rmtree(dir);
}

Test(interrupt, sigint_during_a_sweep_says_what_is_journaled_and_resumes, .timeout = 120)
{
    interrupt_and_resume(SIGINT);
}

Test(interrupt, sigterm_during_a_sweep_says_what_is_journaled_and_resumes, .timeout = 120)
{
    interrupt_and_resume(SIGTERM);
}

/* A diagnosis keeps nothing: exit 130, the message says so, no outputs. */
Test(interrupt, sigint_during_a_diagnosis_exits_130_and_says_nothing_is_kept, .timeout = 120)
{
    char dir[FX_DIR], data[FX_PATH], out[FX_PATH], json[FX_PATH + 32];
    fx_mkdtemp(dir);
    snprintf(data, sizeof data, "%s/run.csv", dir);
    snprintf(out, sizeof out, "%s/diag", dir);
    const char *synth[] = {"synth", "configs/paper.ini", "--set", "output.samples_per_cycle=60", "--noise-mm", "0.05",
                           "--out", data, NULL};
    cr_assert_eq(fx_run_smc(dir, synth), 0);
    const char *args[] = {"diagnose", "configs/paper.ini", data, "--out", out, "--threads", "1", NULL};
    pid_t pid = start(dir, args);
    char se_path[FX_PATH + 16];
    snprintf(se_path, sizeof se_path, "%s/stderr.txt", dir);
    for (int k = 0; k < 10000 && lines(se_path) < 1; k++) { /* its first progress line: the handler is set */
        cr_assert_eq(waitpid(pid, NULL, WNOHANG), 0, "the diagnosis ended early");
        nap_ms(1);
    }
    kill(pid, SIGINT);
    int ex = wait_exit(pid);
    char *se = fx_slurp(se_path);
    snprintf(json, sizeof json, "%s/diagnosis.json", out);
    cr_expect_eq(ex, 130, "exit %d; stderr: %s", ex, se ? se : "");
    cr_expect(se && strstr(se, "smc diagnose: interrupted: nothing kept") &&
                  strstr(se, "rerun the same command to start again"), "%s", se ? se : "");
    cr_expect(!fx_exists(json));
    free(se);
    fx_rmtree(dir);
}
