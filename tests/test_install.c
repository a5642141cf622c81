/* make install into temporary directories: an embedding host built against
 * the installed library with pkg-config runs without LD_LIBRARY_PATH (the
 * rpath smc.pc gives), and the installed smc draws its plots from the
 * scripts installed under PREFIX/share/smc/plots, relative to itself (a
 * DESTDIR-staged tree works where it lies); without them the warning says
 * the scripts are missing and where smc looked.
 *
 * make test has built the tree (make install depends on all); these tests
 * refuse a tree that is not up to date instead of rebuilding it, so they
 * write nowhere but their temporary directories.  They run make from the
 * repository root, with the build tree of the environment's BUILD (make
 * exports it: check-mem's build-asan) and its CFLAGS/LDFLAGS for the host. */
#include <criterion/criterion.h>
#include <stdlib.h>
#include <string.h>

#include "fixtures.h"

/* A make that is not part of the make running the tests (no jobserver). */
#define MAKE "env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -s"

/* make install with ARGS (PREFIX=..., DESTDIR=...) from an up-to-date tree. */
static void install(const char *dir, const char *args)
{
    char cmd[1024], *out;
    snprintf(cmd, sizeof cmd, "%s", MAKE " -q all");
    cr_assert_eq(fx_shell(dir, cmd, &out), 0, "the build tree is not up to date (make all first): %s", out ? out : "");
    free(out);
    snprintf(cmd, sizeof cmd, MAKE " install %s", args);
    cr_assert_eq(fx_shell(dir, cmd, &out), 0, "%s: %s", cmd, out ? out : "");
    free(out);
}

/* PREFIX/path exists. */
static void expect_installed(const char *prefix, const char *path)
{
    char p[FX_PATH];
    snprintf(p, sizeof p, "%s/%s", prefix, path);
    cr_expect(fx_exists(p), "not installed: %s", p);
}

/* The installed smc (prefix/bin/smc) runs the installed paper config into
 * dir/out, with SMC_PLOTS_DIR unset; its stderr in *err (malloc'd). */
static int run_installed_smc(const char *dir, const char *prefix, char **err)
{
    char bin[FX_PATH], cfg[FX_PATH], out[FX_PATH], path[FX_PATH];
    snprintf(bin, sizeof bin, "%s/bin/smc", prefix);
    snprintf(cfg, sizeof cfg, "%s/share/smc/configs/paper.ini", prefix);
    snprintf(out, sizeof out, "%s/out", dir);
    setenv("SMC_BIN", bin, 1); /* this test's own process */
    unsetenv("SMC_PLOTS_DIR");
    const char *args[] = {"run", cfg, "--out", out, NULL};
    int rc = fx_run_smc(dir, args);
    snprintf(path, sizeof path, "%s/stderr.txt", dir);
    *err = fx_slurp(path);
    return rc;
}

/* PREFIX a temporary directory: the installed optimiser example, compiled
 * against the installed library with pkg-config, resolves libsmc.so.0 in
 * PREFIX/lib and runs (its start and result, no BFGS iteration, on the
 * installed self-accommodated config) with LD_LIBRARY_PATH unset. */
Test(install, an_example_built_on_the_installed_library_runs_without_LD_LIBRARY_PATH, .timeout = 120)
{
    char dir[FX_DIR], prefix[FX_PATH], args[FX_PATH + 16], cmd[3072], *out;
    fx_mkdtemp(dir);
    snprintf(prefix, sizeof prefix, "%s/usr", dir);
    snprintf(args, sizeof args, "PREFIX=%s", prefix);
    install(dir, args);
    expect_installed(prefix, "lib/libsmc.so.0");
    expect_installed(prefix, "lib/pkgconfig/smc.pc");
    expect_installed(prefix, "share/smc/examples/optimise.c");
    snprintf(cmd, sizeof cmd,
             "cd %s && cc -std=c11 $CFLAGS %s/share/smc/examples/optimise.c $LDFLAGS "
             "$(PKG_CONFIG_PATH=%s/lib/pkgconfig pkg-config --cflags --libs smc) -o optimise && "
             "ldd ./optimise | grep libsmc && "
             "env -u LD_LIBRARY_PATH ./optimise %s/share/smc/configs/paper-self-accommodated.ini 0 20",
             dir, prefix, prefix, prefix);
    int rc = fx_shell(dir, cmd, &out);
    cr_assert_eq(rc, 0, "%s", out ? out : "");
    char want[FX_PATH + 32];
    snprintf(want, sizeof want, "=> %s/lib/libsmc.so.0", prefix);
    cr_expect(strstr(out, want), "libsmc.so.0 resolved elsewhere: %s", out);
    cr_expect(strstr(out, "start: thickness 2.0000 mm") && strstr(out, "result:"), "%s", out);
    free(out);
    fx_rmtree(dir);
}

/* make install DESTDIR=TMP PREFIX=/usr/local stages the tree under
 * TMP/usr/local (smc.pc names /usr/local, with its rpath); the staged smc
 * runs the installed paper config and draws deflection.png and shapes.png
 * from TMP/usr/local/share/smc/plots with no warning (the PNG assertions
 * are skipped, said so, when gnuplot is missing). */
Test(install, the_installed_smc_plots_with_the_installed_scripts, .timeout = 120)
{
    char dir[FX_DIR], prefix[FX_PATH], args[FX_PATH + 32], png[FX_PATH + 32], *err, *pc;
    fx_mkdtemp(dir);
    snprintf(prefix, sizeof prefix, "%s/stage/usr/local", dir);
    snprintf(args, sizeof args, "DESTDIR=%s/stage PREFIX=/usr/local", dir);
    install(dir, args);
    expect_installed(prefix, "share/smc/plots/deflection.gp");
    expect_installed(prefix, "share/smc/plots/shape_blocks.gpi");
    expect_installed(prefix, "share/smc/configs/README.md");
    snprintf(png, sizeof png, "%s/lib/pkgconfig/smc.pc", prefix);
    pc = fx_slurp(png);
    cr_expect(pc && strstr(pc, "prefix=/usr/local\n") && strstr(pc, "-Wl,-rpath,${libdir}"), "smc.pc: %s",
              pc ? pc : "(none)");
    free(pc);
    cr_assert_eq(run_installed_smc(dir, prefix, &err), 0, "%s", err ? err : "");
    if (system("command -v gnuplot >/dev/null 2>&1")) {
        cr_log_warn("gnuplot is not installed (apt-get install gnuplot-nox): the installed smc's PNGs not checked");
    } else {
        const char *names[2] = {"deflection.png", "shapes.png"};
        for (int i = 0; i < 2; i++) {
            snprintf(png, sizeof png, "%s/out/%s", dir, names[i]);
            cr_expect(fx_png_complete(png), "no complete %s; stderr: %s", png, err ? err : "");
        }
        cr_expect(err && !strstr(err, "warning"), "stderr: %s", err ? err : "");
    }
    free(err);
    fx_rmtree(dir);
}

/* With the installed plot scripts removed, the installed smc still writes
 * its results (exit 0) and warns, per plot, that the script is not found in
 * PREFIX/plots or PREFIX/share/smc/plots and that the scripts are missing;
 * gnuplot is not mentioned. */
Test(install, missing_plot_scripts_are_named_with_where_smc_looked, .timeout = 120)
{
    char dir[FX_DIR], prefix[FX_PATH], args[FX_PATH + 16], cmd[FX_PATH + 32], want[3 * FX_PATH], p[FX_PATH], *err,
        *out;
    fx_mkdtemp(dir);
    snprintf(prefix, sizeof prefix, "%s/usr", dir);
    snprintf(args, sizeof args, "PREFIX=%s", prefix);
    install(dir, args);
    snprintf(cmd, sizeof cmd, "rm -r %s/share/smc/plots", prefix);
    cr_assert_eq(fx_shell(dir, cmd, &out), 0, "%s", out ? out : "");
    free(out);
    cr_assert_eq(run_installed_smc(dir, prefix, &err), 0, "%s", err ? err : "");
    snprintf(p, sizeof p, "%s/out/timeseries.csv", dir);
    cr_expect(fx_exists(p), "the results stand");
    snprintf(want, sizeof want, "plot script deflection.gp not found in %s/plots or %s/share/smc/plots (the plot "
             "scripts are missing", prefix, prefix);
    cr_expect(err && strstr(err, want), "want '%s' in: %s", want, err ? err : "");
    cr_expect(err && strstr(err, "shapes.gp not found"), "%s", err ? err : "");
    cr_expect(err && !strstr(err, "gnuplot"), "gnuplot blamed: %s", err ? err : "");
    free(err);
    fx_rmtree(dir);
}
