/* libFuzzer harness: the sweep spec parser.
 *
 * The input is a sweep file, written as sweep.ini into a private directory
 * that also holds base.ini (a small valid config) and bad.ini (a config that
 * does not validate), so "base = base.ini" resolves as it does for users.
 * smc_sweep_load parses the file, loads the base and checks every point;
 * it must fail cleanly (status and message) or give a sweep with at least
 * one point that validates (the others run as invalid points).  A loaded sweep with at most 1000 points also writes sweep.csv
 * (all points failed, with an error text) and the file must have one row per
 * point. */
#define _GNU_SOURCE
#include "fuzz_common.h"

#include <math.h>

#include "smc/params.h"
#include "smc/sweep.h"
#include "studies/sweep_impl.h"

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

/* A generous estimate of the points the text asks for (factorial product of
 * the axes' value counts, or lhs samples).  Loading a sweep checks every
 * point, so a legitimate 10-million-point sweep takes a minute under the
 * sanitizers: such inputs are left out (tests/test_fuzz_regressions.c loads a
 * million-point sweep against a time limit instead). */
static double estimated_points(const uint8_t *data, size_t size)
{
    double total = 1, samples = 0;
    size_t i = 0;
    while (i < size) {
        char line[1100];
        size_t k = 0;
        while (i < size && data[i] != '\n') {
            if (k + 1 < sizeof line)
                line[k++] = data[i] ? (char)data[i] : ' ';
            i++;
        }
        i++;
        line[k] = '\0';
        char *eq = strchr(line, '='), *semi = strstr(line, " ;");
        if (semi)
            *semi = '\0';
        if (!eq)
            continue;
        *eq = '\0';
        char *key = line + strspn(line, " \t"), *val = eq + 1;
        if (!strncmp(key, "samples", 7)) {
            samples = strtod(val, NULL);
            continue;
        }
        if (!strchr(key, '.'))
            continue; /* base, mode, seed */
        double n = 1;
        if (strchr(val, ':')) {
            double p[3] = {0, 1, 0};
            int np = 0;
            for (char *t = val; t && np < 3; np++) {
                p[np] = strtod(t, NULL);
                t = strchr(t, ':');
                t = t ? t + 1 : NULL;
            }
            double a = p[0], step = np == 3 ? p[1] : 1, b = np == 3 ? p[2] : p[1];
            n = step != 0 && isfinite((b - a) / step) ? fabs((b - a) / step) + 1 : 1;
        } else {
            for (char *c = val; *c; c++)
                n += *c == ',';
        }
        total *= n;
    }
    return total > samples ? total : samples;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 1 << 14 || estimated_points(data, size) > 2e5)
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
        size_t i = 0;
        while (i < s->npoints && smc_sweep_point(s, i, &p, in, &err))
            i++; /* an invalid point: the load checked it has a message */
        if (i == s->npoints)
            abort(); /* load promised a point that validates */
        if (!(smc_sma_volume_ratio(&p) >= 0))
            abort();
        if (s->npoints <= 1000)
            write_csv(s);
        smc_sweep_free(s);
    }
    return 0;
}
