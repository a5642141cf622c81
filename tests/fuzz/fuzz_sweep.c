/* libFuzzer harness: the sweep spec parser.
 *
 * The input is a sweep file, written as sweep.ini into a private directory
 * that also holds base.ini (a small valid config) and bad.ini (a config that
 * does not validate), so "base = base.ini" resolves as it does for users.
 * smc_sweep_load parses the file, loads the base and checks every point;
 * it must fail cleanly (status and message) or give a sweep whose points all
 * validate.  A loaded sweep with at most 1000 points also writes sweep.csv
 * (all points failed, with an error text) and the file must have one row per
 * point. */
#define _GNU_SOURCE
#include "fuzz_common.h"

#include <math.h>

#include "smc/params.h"
#include "smc/sweep.h"

static char dir[64], sweep_path[128], csv_path[128];

static void put(const char *name, const char *text)
{
    char p[128];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "w");
    if (!f || fputs(text, f) < 0 || fclose(f))
        abort();
}

static void cleanup(void)
{
    const char *names[] = {"base.ini", "bad.ini", "sweep.ini", "sweep.csv"};
    for (size_t i = 0; i < 4; i++) {
        char p[128];
        snprintf(p, sizeof p, "%s/%s", dir, names[i]);
        unlink(p);
    }
    rmdir(dir);
}

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fz_init_gsl();
    snprintf(dir, sizeof dir, "%s/smc-fuzz-sweep-XXXXXX", access("/dev/shm", W_OK) ? "/tmp" : "/dev/shm");
    if (!mkdtemp(dir))
        abort();
    atexit(cleanup);
    put("base.ini", "[beam]\nelements = 2\n[section]\nsma_cells = 4\nsmp_thickness_cells = 4\n"
                    "[protocol]\nheat_time_s = 5\ncool_time_s = 5\n");
    put("bad.ini", "[sma]\nMs_C = 50\nMf_C = 60\n");
    snprintf(sweep_path, sizeof sweep_path, "%s/sweep.ini", dir);
    snprintf(csv_path, sizeof csv_path, "%s/sweep.csv", dir);
    return 0;
}

static void write_csv(const smc_sweep *s)
{
    smc_point_result *r = calloc(s->npoints, sizeof *r);
    smc_error err = {0, ""};
    if (!r)
        abort();
    for (size_t i = 0; i < s->npoints; i++) {
        r[i].status = SMC_ESOLVER;
        snprintf(r[i].error, sizeof r[i].error, "IDA failed at t = 1 s, \"quoted\"\nsecond line");
        r[i].max_mm = r[i].settled_mm = r[i].stroke_mm = r[i].limit_stroke_mm = NAN;
    }
    int rc = smc_sweep_write_csv(s, r, dir, &err);
    free(r);
    if (rc) {
        fprintf(stderr, "sweep.csv not written: %s\n", err.msg);
        abort();
    }
    FILE *f = fopen(csv_path, "r");
    size_t lines = 0;
    int c;
    if (!f)
        abort();
    while ((c = fgetc(f)) != EOF)
        lines += c == '\n';
    fclose(f);
    if (lines != s->npoints + 1) {
        fprintf(stderr, "sweep.csv has %zu lines for %zu points\n", lines, s->npoints);
        abort();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 1 << 14)
        return -1;
    FILE *f = fopen(sweep_path, "w");
    if (!f || (size && fwrite(data, 1, size, f) != size) || fclose(f))
        abort();
    smc_sweep *s = NULL;
    smc_error err = {0, ""};
    int rc = smc_sweep_load(sweep_path, &s, &err);
    fz_check_status(rc, err.msg, sizeof err.msg);
    if (rc == SMC_OK) {
        if (!s || s->npoints == 0 || s->naxes == 0 || s->naxes > SMC_SWEEP_MAX_AXES)
            abort();
        smc_params p;
        double in[SMC_SWEEP_MAX_AXES];
        size_t last = s->npoints - 1;
        if (smc_sweep_point(s, 0, &p, in, &err) || smc_sweep_point(s, last, &p, in, &err))
            abort(); /* load promised every point validates */
        if (!(smc_sma_volume_ratio(&p) >= 0))
            abort();
        if (s->npoints <= 1000)
            write_csv(s);
        smc_sweep_free(s);
    }
    return 0;
}
