/* smc sweep SWEEP.ini [--out DIR] [--threads N]: a resumable, threaded
 * parameter sweep (see smc/sweep.h); sweep.csv, sweep.json and sweep.png. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "commands.h"
#include "smc/sweep.h"

static void progress(void *user, size_t done, size_t failed, size_t total, double eta)
{
    (void)user;
    fprintf(stderr, "\rsmc sweep: %zu/%zu points, %zu failed, ETA %.0f s   %s", done, total, failed, eta,
            done == total ? "\n" : "");
}

static int write_summary(const char *dir, const smc_sweep *s, const smc_sweep_stats *st, int threads)
{
    char path[SMC_PATH_LEN + 32];
    smc_cli_out o;
    snprintf(path, sizeof path, "%s/sweep.json", dir);
    int ex = smc_cli_out_open("sweep", path, &o);
    if (ex)
        return ex;
    /* paths as JSON strings: a quote or backslash in a path must not break the file */
    fputs("{\n  \"sweep\": ", o.fp);
    smc_json_string(o.fp, s->path);
    fputs(",\n  \"base\": ", o.fp);
    smc_json_string(o.fp, s->base_path);
    fprintf(o.fp, ",\n  \"points\": %zu,\n  \"computed\": %zu,\n"
                  "  \"resumed\": %zu,\n  \"failed\": %zu,\n  \"threads\": %d,\n  \"wall_time_s\": %.3f\n}\n",
            st->points, st->computed, st->resumed, st->failed, threads, st->wall_s);
    return smc_cli_out_close("sweep", &o, 1);
}

/* sweep.png: max and settled deflection vs the first axis (vs the SMA volume
 * ratio when the wire count is swept: the paper's Figure 12). */
static void plot(const char *dir, const smc_sweep *s)
{
    char vars[160];
    int wire = !strcmp(s->axes[0].info->section, "sma") && !strcmp(s->axes[0].info->key, "wire_count");
    if (wire)
        snprintf(vars, sizeof vars, "xcol='sma_volume_ratio'");
    else
        snprintf(vars, sizeof vars, "xcol='%s.%s'", s->axes[0].info->section, s->axes[0].info->key);
    smc_cli_plot("sweep", dir, "sweep", vars);
}

int smc_cmd_sweep(int argc, char **argv)
{
    smc_cli_args a;
    const char *th = NULL;
    const smc_cli_opt opts[] = {{"--threads", 1, &th}};
    int ex = smc_cli_parse(argc, argv, SMC_CLI_OUT, opts, 1, &a);
    if (ex)
        return ex;
    if (a.npos != 1)
        return smc_cli_usage("sweep", "expected one SWEEP file, got %d arguments", a.npos);
    double nth = (double)sysconf(_SC_NPROCESSORS_ONLN);
    if (th && (ex = smc_cli_number("sweep", "--threads", th, 1, 64, &nth)))
        return ex;
    smc_error err = {0, ""};
    smc_sweep *s = NULL;
    int rc = smc_sweep_load(a.pos[0], &s, &err);
    if (rc)
        return smc_cli_fail("sweep", &err, smc_cli_exit_code(rc));
    const char *dir = a.out ? a.out : "out/sweep";
    smc_sweep_run_opts o = {(int)nth, isatty(2) ? progress : NULL, NULL};
    smc_sweep_stats st;
    rc = smc_sweep_run(s, dir, &o, &st, &err);
    if (rc) {
        smc_sweep_free(s);
        return smc_cli_fail("sweep", &err, smc_cli_exit_code(rc));
    }
    ex = write_summary(dir, s, &st, (int)nth);
    if (!ex)
        plot(dir, s);
    printf("points = %zu (computed %zu, resumed %zu, failed %zu)\nwall_time_s = %.3f\nout = %s/sweep.csv\n",
           st.points, st.computed, st.resumed, st.failed, st.wall_s, dir);
    smc_sweep_free(s);
    return ex;
}
