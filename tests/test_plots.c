/* The plots (issue 23): every script draws names as plain text, sweep.png is
 * drawn for text axes, lhs, grids and failed points, the cycle plots keep to
 * the first and the last cycle (3 shape times each at 50 cycles) with one
 * colour scale, and a failing script is reported as such.  Each smc run here
 * is a tiny design (2 beam elements, 4 SMA cells, 10 s cycles) taking well
 * under a second, but the 50 cycles (about 2.5 s). */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <time.h>

#include "fixtures.h"

#define TINY "[beam]\nelements = 2\n[section]\nsma_cells = 4\nsmp_thickness_cells = 4\nsmp_width_cells = 4\n" \
             "[protocol]\nheat_time_s = 5\ncool_time_s = 5\n[output]\nsamples_per_cycle = 20\n"

static void need_gnuplot(void)
{
    if (system("command -v gnuplot >/dev/null 2>&1"))
        cr_skip_test("gnuplot is not installed (apt-get install gnuplot-nox): plots not tested");
}

/* dir/name is a complete PNG; its size in *w x *h. */
static void expect_png(const char *dir, const char *name, unsigned *w, unsigned *h)
{
    char p[FX_PATH + 32];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    cr_expect(fx_png_complete_size(p, w, h), "%s is missing, empty or torn", p);
}

/* stderr of the last fx_run_smc in dir holds no plot warning (each starts
 * "warning: no DIR/NAME.png"; a physical-limit warning of the run, such as a
 * transformation these coarse cases leave incomplete, is not the plots'). */
static void expect_no_warning(const char *dir)
{
    char p[FX_PATH];
    snprintf(p, sizeof p, "%s/stderr.txt", dir);
    char *e = fx_slurp(p);
    cr_expect(e && !strstr(e, "warning: no "), "stderr: %s", e ? e : "(none)");
    free(e);
}

/* smc sweep of the sweep file text (base = tiny.ini) into dir/out; the size
 * of sweep.png in *w x *h. */
static void sweep(const char *dir, const char *axes, unsigned *w, unsigned *h)
{
    char cfg[FX_PATH], sw[FX_PATH], out[FX_PATH], text[1024];
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    snprintf(text, sizeof text, "[sweep]\nbase = tiny.ini\n%s", axes);
    cr_assert_eq(fx_write(dir, "s.ini", text, sw), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *args[] = {"sweep", sw, "--out", out, "--threads", "2", NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    expect_no_warning(dir);
    *w = *h = 0;
    expect_png(out, "sweep.png", w, h);
}

Test(plots, every_script_draws_text_as_plain_text)
{
    DIR *d = opendir("plots");
    struct dirent *e;
    int n = 0;
    cr_assert(d, "no plots/ directory (tests run from the repository root)");
    while ((e = readdir(d))) {
        size_t len = strlen(e->d_name);
        char p[FX_PATH];
        if (len < 4 || strcmp(e->d_name + len - 3, ".gp"))
            continue;
        snprintf(p, sizeof p, "plots/%s", e->d_name);
        char *s = fx_slurp(p);
        cr_expect(s && strstr(s, "set terminal pngcairo noenhanced"),
                  "%s: no 'set terminal pngcairo noenhanced': names such as sma_volume_ratio would get subscripts", p);
        free(s);
        n++;
    }
    closedir(d);
    cr_expect_geq(n, 9, "only %d plot scripts in plots/ (smc uses 9)", n);
}

/* One colour scale: cbrange from one stats over the whole file (no index),
 * set before the panels are drawn. */
Test(plots, thermal_map_has_one_colour_scale_over_all_panels)
{
    char *s = fx_slurp("plots/thermal_map.gp");
    cr_assert(s);
    const char *st = strstr(s, "stats f using 4 nooutput\n"), *cb = strstr(s, "set cbrange [STATS_min :"),
               *mp = strstr(s, "set multiplot");
    cr_expect(st && cb && mp && st < cb && cb < mp, "thermal_map.gp: no cbrange from the whole file before the panels");
    cr_expect(cb && !strstr(cb + 1, "set cbrange") && !strstr(s, "autoscale cb"), "thermal_map.gp: a second colour range");
    free(s);
}

/* A text axis first (drawn at its value index with the values as labels),
 * and half the points failing (solver.max_steps = 10): the plot is made and
 * says how many points are not drawn. */
Test(plots, sweep_with_a_text_axis_and_failed_points, .timeout = 60)
{
    char dir[FX_DIR], p[FX_PATH + 32];
    unsigned w, h;
    need_gnuplot();
    fx_mkdtemp(dir);
    sweep(dir, "sma.wire_shape = square, round\nsolver.max_steps = 10, 100000\n", &w, &h);
    snprintf(p, sizeof p, "%s/out/sweep.csv", dir);
    char *csv = fx_slurp(p);
    cr_expect(csv && strstr(csv, ",failed,") && strstr(csv, ",ok,"), "sweep.csv: %s", csv ? csv : "(none)");
    cr_expect_gt(w, h, "curves: three panels side by side, got %u x %u", w, h);
    free(csv);
    fx_rmtree(dir);
}

/* lhs: each metric against each axis, points only (3 rows of 2 panels). */
Test(plots, lhs_sweep_is_a_scatter, .timeout = 60)
{
    char dir[FX_DIR];
    unsigned w, h;
    need_gnuplot();
    fx_mkdtemp(dir);
    sweep(dir, "mode = lhs\nsamples = 5\nseed = 3\nsmp.Tg_C = 38:50\nsma.wire_diameter_mm = 0.25:0.35\n", &w, &h);
    cr_expect_gt(h, w, "scatter: three rows of panels, got %u x %u", w, h);
    fx_rmtree(dir);
}

/* 2 x 9 points with 9 on the second axis: 2 curves against it; 9 x 9: a
 * heat map (9 curves would be too many), three panels side by side. */
Test(plots, two_axis_grid_sweeps, .timeout = 60)
{
    char dir[FX_DIR];
    unsigned w, h, wm, hm;
    need_gnuplot();
    fx_mkdtemp(dir);
    sweep(dir, "sma.wire_count = 1:2\nsmp.Tg_C = 38:1:46\n", &w, &h);
    fx_rmtree(dir);
    fx_mkdtemp(dir);
    sweep(dir, "smp.Tg_C = 38:1:46\nsma.H = 0.04:0.002:0.056\n", &wm, &hm);
    cr_expect_gt(wm, hm, "map: three panels side by side, got %u x %u", wm, hm);
    cr_expect_gt(h, hm, "2 curves need a key under the panels: %u, the map %u high", h, hm);
    fx_rmtree(dir);
}

/* A setting all points share (an axis of one value) is not plotted: three
 * axes of 3 values (9 combinations against the first: a scatter) draw as
 * many panels with it as without, and 9 x 9 with it is still a map. */
Test(plots, axes_of_one_value_are_not_plotted, .timeout = 60)
{
    static const char *const three = "geometry.thickness_mm = 1.6, 2.0, 2.4\nsma.wire_count = 1:3\nsmp.Tg_C = 38, 47, 56\n",
                             *const map = "smp.Tg_C = 38:1:46\nsma.H = 0.04:0.002:0.056\n";
    char dir[FX_DIR], text[256];
    unsigned w[4], h[4];
    need_gnuplot();
    for (int k = 0; k < 4; k++) {
        snprintf(text, sizeof text, "%s%s", k < 2 ? three : map, k % 2 ? "output.samples_per_cycle = 20\n" : "");
        fx_mkdtemp(dir);
        sweep(dir, text, &w[k], &h[k]);
        fx_rmtree(dir);
    }
    cr_expect(w[1] == w[0] && h[1] == h[0], "scatter: %u x %u with an axis of one value, %u x %u without", w[1], h[1],
              w[0], h[0]);
    cr_expect(w[3] == w[2] && h[3] == h[2] && w[3] > h[3], "map: %u x %u with an axis of one value, %u x %u without",
              w[3], h[3], w[2], h[2]);
}

/* 8 cycles with heat conduction: cycles.png, shapes.png and thermal_map.png,
 * the map of the first and the last cycle (3 panels each: 2 rows of 3). */
Test(plots, cycles_plots_with_heat_conduction, .timeout = 60)
{
    char dir[FX_DIR], cfg[FX_PATH], out[FX_PATH];
    unsigned w, h;
    need_gnuplot();
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "c.ini", TINY "[thermal]\nmodel = conduction\n", cfg), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *args[] = {"cycles", cfg, "--cycles", "8", "--out", out, NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    expect_no_warning(dir);
    expect_png(out, "cycles.png", NULL, NULL);
    expect_png(out, "shapes.png", NULL, NULL);
    expect_png(out, "thermal_map.png", &w, &h);
    cr_expect_eq(h, 60 + 200 * 2, "thermal_map.png: %u high, not 2 rows of panels", h);
    fx_rmtree(dir);
}

/* 30 cycles: output.shape_times_s = auto keeps the last cycle (the first,
 * the last, the one before it and 18 between: 21 cycles, 64 shapes), so the
 * plots can show it. */
Test(plots, many_cycles_keep_the_last_cycle_shapes, .timeout = 60)
{
    char dir[FX_DIR], cfg[FX_PATH], out[FX_PATH], p[FX_PATH + 32];
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "c.ini", TINY, cfg), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *args[] = {"cycles", cfg, "--cycles", "30", "--out", out, NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    snprintf(p, sizeof p, "%s/shapes.csv", out);
    char *s = fx_slurp(p);
    cr_assert(s);
    int blocks = 1;
    for (const char *q = s; (q = strstr(q, "\n\n\n")); q += 3)
        blocks++;
    const char *last = strrchr(s, '\n');
    while (last > s && last[-1] != '\n')
        last--;
    cr_expect_eq(blocks, 64);
    cr_expect(!strncmp(last, "300,", 4), "last shape at %.20s, not at the end of cycle 30 (300 s)", last);
    free(s);
    fx_rmtree(dir);
}

/* gnuplot, for the smc runs of this test, through dir/bin/gnuplot: the real
 * one with drawn_log = dir/drawn.txt, where shapes.gp and thermal_map.gp
 * record each curve and panel they draw (plots/shape_blocks.gpi). */
static void log_what_gnuplot_draws(const char *dir)
{
    char real[FX_PATH] = "", bin[FX_DIR + 8], text[3 * FX_PATH], path[FX_PATH];
    FILE *f = popen("command -v gnuplot", "r");
    cr_assert(f && fgets(real, sizeof real, f), "no gnuplot on PATH");
    pclose(f);
    real[strcspn(real, "\n")] = '\0';
    snprintf(bin, sizeof bin, "%s/bin", dir);
    cr_assert_eq(mkdir(bin, 0755), 0);
    snprintf(text, sizeof text, "#!/bin/sh\nexec '%s' -e \"drawn_log='%s/drawn.txt'\" \"$@\"\n", real, dir);
    cr_assert_eq(fx_write(bin, "gnuplot", text, path), 0);
    cr_assert_eq(chmod(path, 0755), 0);
    snprintf(text, sizeof text, "%s:%s", bin, getenv("PATH") ? getenv("PATH") : "/usr/bin:/bin");
    setenv("PATH", text, 1);
}

/* Lines of text that start with prefix. */
static int count_lines(const char *text, const char *prefix)
{
    int n = 0;
    for (const char *l = text; l && *l; l = strchr(l, '\n') ? strchr(l, '\n') + 1 : "")
        n += !strncmp(l, prefix, strlen(prefix));
    return n;
}

/* 50 Joule-heated cycles (coarse sections, 40 samples a cycle): shapes.png
 * draws 6 curves, 3 of the first and 3 of the last cycle at the same places
 * (heating starts, end of heating, end of cooling), and thermal_map.png the
 * same 6 panels in 2 rows. */
Test(plots, fifty_cycles_draw_six_shapes_of_the_first_and_the_last_cycle, .timeout = 120)
{
    char dir[FX_DIR], out[FX_PATH], p[FX_PATH + 32], want[128];
    unsigned w, h;
    struct timespec t0, t1;
    need_gnuplot();
    fx_mkdtemp(dir);
    log_what_gnuplot_draws(dir);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *args[] = {"cycles", "configs/paper-experiment.ini", "--cycles", "50",
                          "--set", "section.sma_cells=4", "--set", "section.smp_width_cells=4",
                          "--set", "section.smp_thickness_cells=4", "--set", "output.samples_per_cycle=40",
                          "--set", "protocol.heat_time_s=10", "--set", "protocol.cool_time_s=120",
                          "--out", out, NULL};
    clock_gettime(CLOCK_MONOTONIC, &t0);
    cr_assert_eq(fx_run_smc(dir, args), 0);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    cr_log_info("50 cycles: %.2f s wall", (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec));
    expect_no_warning(dir);
    expect_png(out, "shapes.png", NULL, NULL);
    expect_png(out, "thermal_map.png", &w, &h);
    cr_expect_eq(h, 60 + 200 * 2, "thermal_map.png: %u high, not 2 rows of panels", h);
    snprintf(p, sizeof p, "%s/drawn.txt", dir);
    char *log = fx_slurp(p);
    cr_assert(log, "the plot scripts recorded nothing in %s", p);
    cr_expect_eq(count_lines(log, "shapes.gp: curve "), 6, "shapes.png: not 6 curves:\n%s", log);
    cr_expect_eq(count_lines(log, "thermal_map.gp: panel "), 6, "thermal_map.png: not 6 panels:\n%s", log);
    static const char *const places[] = {"heating starts, t = ", "end of heating, t = ", "end of cooling, t = "};
    for (int c = 1; c <= 50; c += 49)
        for (int k = 0; k < 3; k++) {
            snprintf(want, sizeof want, "shapes.gp: curve cycle %d, %s", c, places[k]);
            cr_expect_eq(count_lines(log, want), 1, "shapes.png: no '%s':\n%s", want, log);
            snprintf(want, sizeof want, "thermal_map.gp: panel cycle %d, %s", c, places[k]);
            cr_expect_eq(count_lines(log, want), 1, "thermal_map.png: no '%s':\n%s", want, log);
        }
    free(log);
    fx_rmtree(dir);
}

/* A plot script that fails is named with gnuplot's message; gnuplot is
 * not blamed (it is installed). */
Test(plots, failing_script_is_named_not_gnuplot, .timeout = 60)
{
    char dir[FX_DIR], cfg[FX_PATH], gp[FX_PATH], out[FX_PATH], p[FX_PATH];
    need_gnuplot();
    fx_mkdtemp(dir);
    cr_assert_eq(fx_write(dir, "c.ini", TINY, cfg), 0);
    cr_assert_eq(fx_write(dir, "deflection.gp", "set terminal pngcairo noenhanced\nset output out\nplot no_such_var\n", gp), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    setenv("SMC_PLOTS_DIR", dir, 1);
    const char *args[] = {"run", cfg, "--out", out, NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    snprintf(p, sizeof p, "%s/stderr.txt", dir);
    char *e = fx_slurp(p);
    cr_expect(e && strstr(e, "deflection.png: plot script ") && strstr(e, "deflection.gp failed: ") &&
                  strstr(e, "no_such_var"), "stderr: %s", e ? e : "");
    cr_expect(e && strstr(e, "shapes.gp not found"), "stderr: %s", e ? e : "");
    cr_expect(e && !strstr(e, "installed"), "gnuplot blamed: %s", e ? e : "");
    free(e);
    fx_rmtree(dir);
}
