/* The embedding examples against their expected output, as SUNDIALS keeps
 * its examples beside their .out files: for every examples/NAME.out,
 * $BUILD/NAME (default build/NAME, built by make test's $(EXAMPLES)) runs
 * from the repo root without arguments and must print exactly that text
 * (stdout and stderr together: an example prints nothing else).  The
 * examples print their numbers to a fixed precision chosen for this
 * (run_paper: deflections to 1e-6 mm); a difference prints both texts. */
#include <criterion/criterion.h>
#include <criterion/logging.h>

#include "fixtures.h"

static const char *build_dir(void)
{
    const char *b = getenv("BUILD");
    return b && *b ? b : "build";
}

/* Run $BUILD/name in dir: its output must be the text of examples/name.out. */
static void expect_expected_output(const char *dir, const char *name)
{
    char cmd[FX_PATH], want_path[FX_PATH];
    snprintf(cmd, sizeof cmd, "%s/%s", build_dir(), name);
    snprintf(want_path, sizeof want_path, "examples/%s.out", name);
    char *got = NULL, *want = fx_slurp(want_path);
    int rc = fx_shell(dir, cmd, &got);
    int same = rc == 0 && got && want && !strcmp(got, want);
    cr_expect(same, "%s: exit %d; output:\n%s\nexpected (%s):\n%s", cmd, rc, got ? got : "(none)", want_path,
              want ? want : "(unreadable)");
    if (same)
        cr_log_info("%s: output as in %s", cmd, want_path);
    free(got);
    free(want);
}

Test(examples, every_example_prints_its_expected_output, .timeout = 120)
{
    char dir[FX_DIR];
    DIR *d = opendir("examples");
    struct dirent *e;
    int n = 0;
    cr_assert(d, "no examples/ folder: run from the repo root");
    fx_mkdtemp(dir);
    while ((e = readdir(d))) {
        size_t len = strlen(e->d_name);
        if (len > 4 && !strcmp(e->d_name + len - 4, ".out")) {
            char name[256];
            snprintf(name, sizeof name, "%.*s", (int)(len - 4), e->d_name);
            expect_expected_output(dir, name);
            n++;
        }
    }
    closedir(d);
    fx_rmtree(dir);
    cr_expect_geq(n, 1, "no examples/*.out found");
}
