/* smc sweep SWEEP.ini [--out DIR] [--threads N]: a resumable, threaded
 * parameter sweep (see smc/sweep.h); sweep.csv, sweep.json and sweep.png. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "commands.h"
#include "smc/sweep.h"
#include "util/io_impl.h"
#include "studies/warn.h"

static void progress(void *user, size_t done, size_t failed, size_t total, double eta)
{
    char what[96];
    snprintf(what, sizeof what, "%zu/%zu points, %zu failed", done, total, failed);
    smc_cli_progress_show(user, total ? (double)done / (double)total : 1, eta, what);
}

/* The base's note in config.ini. */
static const char *const BASE_NOTE = "the base of every point: smc run config.ini --set KEY=VALUE with a point's "
                                     "inputs (sweep.csv) runs that point";

static void write_json(FILE *f, const smc_cli_args *a, const smc_sweep *s, const smc_sweep_stats *st, int threads)
{
    /* paths as JSON strings: a quote or backslash in a path must not break the file */
    smc_trace tr = smc_cli_trace(a);
    fputs("{\n  \"sweep\": ", f);
    smc_json_string(f, s->path);
    fputs(",\n  \"base\": ", f);
    smc_json_string(f, s->base_path);
    smc_json_trace(f, &tr);
    fprintf(f, ",\n  \"points\": %zu,\n  \"computed\": %zu,\n"
               "  \"resumed\": %zu,\n  \"failed\": %zu,\n  \"invalid\": %zu,\n  \"threads\": %d,\n"
               "  \"wall_time_s\": %.3f\n}\n",
            st->points, st->computed, st->resumed, st->failed, st->invalid, threads, st->wall_s);
}

/* sweep.json and config.ini (the base parameter set), committed together. */
static int write_summary(const smc_cli_args *a, const char *dir, const smc_sweep *s, const smc_sweep_stats *st,
                         int threads)
{
    char path[SMC_PATH_LEN + 32], *ini = NULL;
    smc_cli_out o, c;
    int ex = smc_cli_config_text(a, s->base_path, BASE_NOTE, &s->base, &ini);
    if (!ex)
        ex = smc_cli_config_open("sweep", dir, ini, &c);
    free(ini);
    if (ex)
        return ex;
    snprintf(path, sizeof path, "%s/sweep.json", dir);
    if ((ex = smc_cli_out_open("sweep", path, &o))) {
        smc_cli_out_close("sweep", &c, 0);
        return ex;
    }
    write_json(o.fp, a, s, st, threads);
    ex = smc_cli_out_close("sweep", &o, 1);
    int ex_ini = smc_cli_out_close("sweep", &c, !ex);
    return ex ? ex : ex_ini;
}

/* ---- sweep.png (plots/sweep.gp) ------------------------------------------- */

#define MAX_CURVES 8       /* curves per panel: more would need a key larger than the plot */
#define MAX_SCATTER_AXES 4 /* scatter: panels per metric */
#define LABEL_LEN 80       /* a curve's title: two fit side by side in the key */

/* printf onto the end of buf; 0 if it did not fit. */
static int append(char *buf, size_t len, const char *fmt, ...)
{
    size_t n = strlen(buf);
    va_list ap;
    va_start(ap, fmt);
    int w = vsnprintf(buf + n, len - n, fmt, ap);
    va_end(ap);
    return w >= 0 && (size_t)w < len - n;
}

/* The value index of point i on axis k is (i / stride) % count (factorial:
 * the last axis varies fastest; zip and lhs: the point itself). */
static void axis_index(const smc_sweep *s, size_t k, size_t *stride, size_t *count)
{
    *stride = 1;
    *count = s->npoints;
    if (s->mode != SMC_SWEEP_FACTORIAL)
        return;
    for (size_t j = k + 1; j < s->naxes; j++)
        *stride *= s->axes[j].n;
    *count = s->axes[k].n;
}

/* What sweep.gp draws (see plots/sweep.gp): the layout, the axes it plots
 * and the curves per panel. */
typedef struct {
    const char *layout;
    size_t ax[MAX_SCATTER_AXES], nax, groups;
} plot_plan;

/* Curves against the axis with the most values (one per combination of the
 * others) when there are at most MAX_CURVES; else a map of two axes, or each
 * metric against each axis (also for lhs, whose points have no order).  A
 * map and a scatter plot only the axes with more than one value (a setting
 * all points share, such as a coarse section, is an axis of one). */
static plot_plan plan(const smc_sweep *s)
{
    plot_plan pl = {"scatter", {0}, 0, 1};
    size_t kx = 0, varying = 0;
    for (size_t k = 0; k < s->naxes; k++)
        if (s->axes[k].n != 1) { /* n = 1: a constant (in lhs too); no mode has n = 0 */
            if (pl.nax < MAX_SCATTER_AXES)
                pl.ax[pl.nax++] = k;
            varying++;
        }
    if (!pl.nax)
        pl.nax = 1; /* one point: axis 0 */
    if (s->mode == SMC_SWEEP_LHS)
        return pl;
    for (size_t k = 1; k < s->naxes; k++) /* zip: an axis not constant */
        if (s->axes[k].n > s->axes[kx].n)
            kx = k;
    size_t groups = s->mode == SMC_SWEEP_FACTORIAL ? s->npoints / s->axes[kx].n : 1;
    if (groups <= MAX_CURVES) {
        pl.layout = "curves";
        pl.ax[0] = kx;
        pl.nax = 1;
        pl.groups = groups;
    } else if (varying == 2) {
        pl.layout = "map";
    }
    return pl;
}

static int is_text(const smc_param_info *info)
{
    return info->type == SMC_PT_ENUM || info->type == SMC_PT_BOOL;
}

/* Axis k's column: sma.wire_count is drawn against the SMA volume ratio
 * (the paper's Figure 12) except on a map, whose cells are the axes' values. */
static void axis_column(const smc_sweep *s, size_t k, int map, char *buf, size_t len)
{
    const smc_param_info *info = s->axes[k].info;
    if (!map && !strcmp(info->section, "sma") && !strcmp(info->key, "wire_count"))
        snprintf(buf, len, "sma_volume_ratio");
    else
        snprintf(buf, len, "%s.%s", info->section, info->key);
}

/* xcols, texts, strides and counts of the plotted axes. */
static int axis_vars(const smc_sweep *s, const plot_plan *pl, char *vars, size_t len)
{
    static const char *const names[] = {"xcols", "texts", "strides", "counts"};
    int ok = 1, map = !strcmp(pl->layout, "map");
    for (int v = 0; v < 4; v++) {
        ok &= append(vars, len, "%s='", names[v]);
        for (size_t j = 0; j < pl->nax; j++) {
            char col[SMC_PATH_LEN];
            size_t k = pl->ax[j], stride, count;
            axis_column(s, k, map, col, sizeof col);
            axis_index(s, k, &stride, &count);
            size_t text = is_text(s->axes[k].info) && strcmp(col, "sma_volume_ratio");
            if (v == 0)
                ok &= append(vars, len, "%s%s", j ? " " : "", col);
            else
                ok &= append(vars, len, "%s%zu", j ? " " : "", v == 1 ? text : v == 2 ? stride : count);
        }
        ok &= append(vars, len, "'; ");
    }
    return ok;
}

/* The title of a curve: the values of the other axes (those with more than
 * one value) at its point i. */
static void curve_title(const smc_sweep *s, size_t kx, size_t i, char *title, size_t len)
{
    smc_params p;
    double in[SMC_SWEEP_MAX_AXES];
    title[0] = '\0';
    smc_sweep_point(s, i, &p, in, NULL);
    for (size_t k = 0; k < s->naxes; k++) {
        const smc_param_info *info = s->axes[k].info;
        char val[64];
        if (k == kx || s->axes[k].n < 2)
            continue;
        if (info->type == SMC_PT_DOUBLE)
            snprintf(val, sizeof val, "%.6g", in[k]);
        else
            smc_param_get_text(&p, info, val, sizeof val);
        if (!append(title, len, "%s%s.%s = %s", title[0] ? ", " : "", info->section, info->key, val)) {
            memcpy(title + len - 4, "...", 4); /* cut short */
            return;
        }
    }
}

/* G[g]: the title of curve g, whose first point is
 * (g / stride) * count * stride + g % stride (sweep.gp's start()). */
static int curve_titles(const smc_sweep *s, const plot_plan *pl, char *vars, size_t len)
{
    size_t stride, count;
    axis_index(s, pl->ax[0], &stride, &count);
    int ok = append(vars, len, "array G[%zu]; ", pl->groups);
    for (size_t g = 0; g < pl->groups; g++) {
        char title[LABEL_LEN];
        curve_title(s, pl->ax[0], (g / stride) * count * stride + g % stride, title, sizeof title);
        ok &= append(vars, len, "G[%zu]='%s'; ", g + 1, title);
    }
    return ok;
}

/* sweep.png: the sweep's metrics against its axes, laid out by plots/sweep.gp. */
static void plot(const char *dir, const smc_sweep *s)
{
    char vars[4096] = "";
    plot_plan pl = plan(s);
    int ok = append(vars, sizeof vars, "layout='%s'; ngroups=%zu; ", pl.layout, pl.groups) &&
             axis_vars(s, &pl, vars, sizeof vars);
    if (ok && !strcmp(pl.layout, "curves"))
        ok = curve_titles(s, &pl, vars, sizeof vars);
    if (ok)
        smc_cli_plot("sweep", dir, "sweep", vars);
    else
        fprintf(stderr, "smc sweep: warning: no %s/sweep.png: the plot variables are too long\n", dir);
}

/* The sweep file with a's --set overrides, the --best/--where options
 * checked against its columns (a typo found before the work, not after), and
 * the base and axis values against their plausible bands (--strict: exit 2). */
static int load_checked(const smc_cli_args *a, const smc_sweep_best_opts *bo, smc_sweep **s, smc_error *err)
{
    int rc = smc_sweep_load_sets(a->pos[0], a->sets, (size_t)a->nsets, s, err);
    if (rc || !(bo->best || bo->where))
        return rc;
    return smc_sweep_best_check(*s, bo, err);
}

static int load(const smc_cli_args *a, const smc_sweep_best_opts *bo, smc_sweep **s)
{
    smc_error err = {0, ""};
    int rc = load_checked(a, bo, s, &err);
    int ex = rc ? smc_cli_fail("sweep", &err, smc_cli_exit_code(rc)) : SMC_EXIT_OK;
    if (!ex) {
        smc_warnings w;
        smc_warnings_clear(&w);
        smc_warn_sweep(*s, &w);
        ex = smc_cli_warnings(a, &w, SMC_EXIT_USAGE);
    }
    if (ex) {
        smc_sweep_free(*s);
        *s = NULL;
    }
    return ex;
}

/* Run s into dir with progress on stderr, stopping at SIGINT/SIGTERM. */
static int run(const smc_sweep *s, const char *dir, int threads, smc_sweep_stats *st)
{
    smc_error err = {0, ""};
    smc_cli_progress pg;
    smc_sweep_run_opts o = {.threads = threads, .progress = progress, .user = &pg,
                            .cancel = smc_cli_interrupted()};
    int ex = smc_cli_progress_init(&pg, "sweep");
    if (!ex)
        ex = smc_cli_catch_interrupts("sweep", NULL);
    if (ex)
        return ex;
    int rc = smc_sweep_run(s, dir, &o, st, &err);
    smc_cli_progress_end(&pg);
    return rc ? smc_cli_fail("sweep", &err, smc_cli_exit_code(rc)) : SMC_EXIT_OK;
}

/* The points whose limit cycle crossed a physical limit (their sweep.csv
 * columns say which). */
static void warn_points(const smc_sweep_stats *st)
{
    if (st->incomplete)
        fprintf(stderr, "smc sweep: warning: %zu of %zu points: transformation incomplete in the limit cycle "
                "(sweep.csv: transformation_complete = 0, xi_min, xi_max, wire_T_min_C)\n", st->incomplete, st->points);
    if (st->overheated)
        fprintf(stderr, "smc sweep: warning: %zu of %zu points: the wire above %.0f degC in the limit cycle, where NiTi "
                "loses its shape set (sweep.csv: wire_T_max_C)\n", st->overheated, st->points, SMC_WIRE_LIMIT_C);
}

int smc_cmd_sweep(int argc, char **argv)
{
    smc_cli_args a;
    const char *th = NULL, *best = NULL, *where = NULL, *top = NULL;
    const smc_cli_opt opts[] = {{"--threads", 1, &th}, SMC_CLI_BEST_OPTS(best, where, top)};
    smc_sweep_best_opts bo;
    int ex = smc_cli_parse(argc, argv, SMC_CLI_SET | SMC_CLI_OUT | SMC_CLI_STRICT, opts, 4, &a);
    if (ex)
        return ex;
    if (a.npos != 1)
        return smc_cli_usage("sweep", "expected one SWEEP file, got %d arguments", a.npos);
    double nth = (double)sysconf(_SC_NPROCESSORS_ONLN);
    if ((th && (ex = smc_cli_number("sweep", "--threads", th, 1, 64, &nth))) ||
        (ex = smc_cli_best_opts("sweep", best, where, top, &bo)))
        return ex;
    if (top && !best && !where)
        return smc_cli_usage("sweep", "--top needs --best or --where");
    smc_sweep *s = NULL;
    const char *dir = a.out ? a.out : "out/sweep";
    smc_sweep_stats st;
    if ((ex = load(&a, &bo, &s)) || (ex = run(s, dir, (int)nth, &st))) {
        smc_sweep_free(s);
        return ex;
    }
    warn_points(&st);
    ex = write_summary(&a, dir, s, &st, (int)nth);
    if (!ex)
        plot(dir, s);
    printf("points = %zu (computed %zu, resumed %zu, failed %zu", st.points, st.computed, st.resumed, st.failed);
    if (st.invalid)
        printf(", invalid %zu", st.invalid);
    printf(")\nwall_time_s = %.3f\nout = %s/sweep.csv\n", st.wall_s, dir);
    if (!ex && (best || where)) {
        char path[SMC_PATH_LEN + 32];
        snprintf(path, sizeof path, "%s/sweep.csv", dir);
        ex = smc_cli_best_print("sweep", path, &bo);
    }
    smc_sweep_free(s);
    return ex;
}
