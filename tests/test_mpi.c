/* smc-mpi end to end: the same sweep.csv as `smc sweep --threads 2`, and
 * resume from the journal.  make test does not build smc-mpi (it needs Open
 * MPI), so the test runs `make -s mpi` itself; without mpirun, or when
 * smc-mpi cannot be built, it is skipped. */
#include <criterion/criterion.h>
#include <limits.h>
#include <sys/file.h>

#include "fixtures.h"

#define CMD_LEN (4 * FX_PATH)

/* Build dir of $SMC_BIN (build/ normally, build-asan/ under check-mem). */
#define DIR_LEN (FX_PATH / 2)

static void build_dir(char dir[DIR_LEN])
{
    const char *bin = getenv("SMC_BIN") ? getenv("SMC_BIN") : "build/smc";
    const char *slash = strrchr(bin, '/');
    snprintf(dir, DIR_LEN, "%.*s", slash ? (int)(slash - bin) : 1, slash ? bin : ".");
}

/* Path of an up-to-date smc-mpi, or skip.  Tests of this file run in
 * parallel; a lock keeps two makes from writing the binary at once. */
static void need_smc_mpi(char bin[FX_PATH])
{
    char dir[DIR_LEN], lock[FX_PATH], cmd[CMD_LEN];
    if (system("command -v mpirun >/dev/null 2>&1") != 0)
        cr_skip_test("mpirun not found (apt-get install openmpi-bin); smc-mpi not tested");
    build_dir(dir);
    snprintf(bin, FX_PATH, "%s/smc-mpi", dir);
    snprintf(lock, sizeof lock, "%s/.smc-mpi.lock", dir);
    snprintf(cmd, sizeof cmd, "make -s mpi BUILD=%s >/dev/null", dir);
    int fd = open(lock, O_CREAT | O_RDWR, 0644);
    cr_assert(fd >= 0 && flock(fd, LOCK_EX) == 0, "cannot lock %s", lock);
    int made = system(cmd);
    close(fd);
    if (!fx_exists(bin))
        cr_skip_test("%s not available (`make mpi` failed: is libopenmpi-dev installed?)", bin);
    cr_assert_eq(made, 0, "`%s` failed but an old %s exists", cmd, bin);
}

/* mpirun -n 2 smc-mpi args; stdout and stderr to dir/mpi.out, dir/mpi.err.
 * Root in a container and two cores: Open MPI needs both flags.  Under
 * check-mem, LeakSanitizer would fail every run on Open MPI's own leaks in
 * MPI_Init (from unloaded plugins, so not suppressible by name): leaks are
 * not checked here (valgrind shows none from smc-mpi), other errors are. */
static int run_mpi(const char *bin, const char *dir, const char *args)
{
    char cmd[CMD_LEN];
    setenv("OMPI_MCA_rmaps_base_oversubscribe", "1", 1);
    snprintf(cmd, sizeof cmd, "ASAN_OPTIONS=detect_leaks=0 mpirun -n 2 --allow-run-as-root --oversubscribe "
             "%s %s >%s/mpi.out 2>%s/mpi.err", bin, args, dir, dir);
    int st = system(cmd);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* A 4-point sweep over paper.ini in dir; its path goes to path. */
static void write_sweep(const char *dir, char path[FX_PATH])
{
    char cwd[PATH_MAX], text[PATH_MAX + 128];
    cr_assert(getcwd(cwd, sizeof cwd) && fx_exists("configs/paper.ini"), "run from the repository root");
    snprintf(text, sizeof text, "[sweep]\nbase = %s/configs/paper.ini\nsma.wire_count = 1:4\n", cwd);
    cr_assert_eq(fx_write(dir, "sweep.ini", text, path), 0);
}

/* dir/name as a malloc'd string (NULL if unreadable). */
static char *slurp_in(const char *dir, const char *name)
{
    char p[FX_PATH];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return fx_slurp(p);
}

static void assert_same_file(const char *a, const char *b)
{
    char *x = fx_slurp(a), *y = fx_slurp(b);
    cr_assert(x && y, "missing %s or %s", a, b);
    cr_assert_str_eq(x, y, "%s and %s differ", a, b);
    free(x);
    free(y);
}

/* Keep the journal's header and its first n rows (a job killed early). */
static void cut_journal(const char *path, int n)
{
    char *t = fx_slurp(path), *p = t;
    cr_assert(t);
    for (int k = 0; k <= n && p; k++)
        p = strchr(p, '\n') ? strchr(p, '\n') + 1 : NULL;
    cr_assert(p, "%s has fewer than %d rows", path, n);
    FILE *f = fopen(path, "w");
    cr_assert(f);
    fwrite(t, 1, (size_t)(p - t), f);
    fclose(f);
    free(t);
}

Test(mpi, same_csv_as_threads_and_resumes, .timeout = 60)
{
    char bin[FX_PATH], dir[FX_DIR], sweep[FX_PATH], args[CMD_LEN], a[FX_PATH], b[FX_PATH];
    need_smc_mpi(bin);
    fx_mkdtemp(dir);
    cr_assert(dir[0]);
    write_sweep(dir, sweep);
    snprintf(args, sizeof args, "%s --out %s/mpi", sweep, dir);
    cr_assert_eq(run_mpi(bin, dir, args), 0, "smc-mpi failed (see %s/mpi.err)", dir);
    char *out = slurp_in(dir, "mpi.out");
    cr_assert(out && strstr(out, "points = 4 (computed 4, resumed 0, failed 0)"), "stdout: %s", out);
    free(out);

    char thr[FX_PATH];
    snprintf(thr, sizeof thr, "%s/threads", dir);
    const char *targs[] = {"sweep", sweep, "--out", thr, "--threads", "2", NULL};
    cr_assert_eq(fx_run_smc(dir, targs), 0);
    snprintf(a, sizeof a, "%s/mpi/sweep.csv", dir);
    snprintf(b, sizeof b, "%s/threads/sweep.csv", dir);
    assert_same_file(a, b);

    /* Finished: nothing is recomputed. */
    cr_assert_eq(run_mpi(bin, dir, args), 0);
    out = slurp_in(dir, "mpi.out");
    cr_assert(out && strstr(out, "computed 0, resumed 4"), "stdout: %s", out);
    free(out);

    /* Killed after two points: only the other two are computed. */
    snprintf(a, sizeof a, "%s/mpi/sweep.journal", dir);
    cut_journal(a, 2);
    cr_assert_eq(run_mpi(bin, dir, args), 0);
    out = slurp_in(dir, "mpi.out");
    cr_assert(out && strstr(out, "computed 2, resumed 2, failed 0"), "stdout: %s", out);
    free(out);
    snprintf(a, sizeof a, "%s/mpi/sweep.csv", dir);
    assert_same_file(a, b);
    fx_rmtree(dir);
}

Test(mpi, bad_sweep_exits_2_before_any_work, .timeout = 60)
{
    char bin[FX_PATH], dir[FX_DIR], sweep[FX_PATH], args[CMD_LEN], out[FX_PATH];
    need_smc_mpi(bin);
    fx_mkdtemp(dir);
    cr_assert(dir[0]);
    cr_assert_eq(fx_write(dir, "bad.ini", "[sweep]\nbase = missing.ini\nsma.wire_cont = 1:4\n", sweep), 0);
    snprintf(args, sizeof args, "%s --out %s/mpi", sweep, dir);
    cr_assert_eq(run_mpi(bin, dir, args), 2);
    char *err = slurp_in(dir, "mpi.err");
    cr_assert(err && strstr(err, "smc-mpi: ") && strstr(err, "bad.ini:3: unknown key 'sma.wire_cont'"),
              "stderr: %s", err);
    free(err);
    snprintf(out, sizeof out, "%s/mpi", dir);
    cr_assert(!fx_exists(out), "an output directory was created");
    fx_rmtree(dir);
}
