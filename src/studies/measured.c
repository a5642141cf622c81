/* Measured-run files: data columns through smc_csv_read, metadata from '#' lines. */
#include "smc/measured.h"

#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "smc/config.h"
#include "smc/io.h"
#include "util/io_impl.h"
#include "util/internal.h"


/* "# key = value" and "# set key = value" lines.  A "set" line changes the
 * simulation, so one that does not fit (longer than the sets[] entry, or
 * more than SMC_MEASURED_MAX_META of them) is an error, not cut short;
 * metadata beyond the table is informational and dropped. */
static int read_meta(smc_measured *m, smc_error *err)
{
    FILE *f = fopen(m->path, "r");
    if (!f)
        return smc_error_set(err, SMC_EIO, "%s: %s", m->path, strerror(errno));
    char *line = NULL;
    size_t cap = 0;
    int ln = 0, rc = SMC_OK;
    while (getline(&line, &cap, f) >= 0) {
        ln++;
        char *l = smc_trim(line), *eq;
        if (*l != '#' || !(eq = strchr(l, '=')))
            continue;
        *eq = '\0';
        char *key = smc_trim(l + 1), *val = smc_trim(eq + 1);
        if (!strncmp(key, "set ", 4)) {
            SMC_CHECK(m->nsets < SMC_MEASURED_MAX_META, err, SMC_EPARSE, "%s:%d: more than %d '# set' lines", m->path,
                      ln, SMC_MEASURED_MAX_META);
            SMC_CHECK(snprintf(m->sets[m->nsets], sizeof m->sets[0], "%s=%s", smc_trim(key + 4), val) <
                          (int)sizeof m->sets[0],
                      err, SMC_EPARSE, "%s:%d: '# set' override longer than %zu characters", m->path, ln,
                      sizeof m->sets[0] - 1);
            m->set_line[m->nsets++] = ln;
        } else if (m->nmeta < SMC_MEASURED_MAX_META) {
            snprintf(m->meta_key[m->nmeta], sizeof m->meta_key[0], "%s", key);
            snprintf(m->meta_value[m->nmeta++], sizeof m->meta_value[0], "%s", val);
        }
    }
    SMC_CHECK(!ferror(f), err, SMC_EIO, "%s: read error", m->path);
done:
    free(line);
    fclose(f);
    return rc;
}

/* Copy of column name's n values into *out (NULL if the column is absent). */
static int column(const smc_table *t, const char *name, size_t n, double **out, smc_error *err)
{
    const double *c = smc_table_col(t, name);
    *out = NULL;
    if (!c)
        return SMC_OK;
    int rc = smc_alloc(out, n + 1, sizeof **out, err, "measured data");
    if (rc == SMC_OK)
        memcpy(*out, c, n * sizeof **out);
    return rc;
}

int smc_measured_read(const char *path, smc_measured **out, smc_error *err)
{
    static const char *const required[] = {"time_s", "deflection_mm"};
    smc_measured *m = NULL;
    smc_table *t = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&m, 1, sizeof *m, err, "measured data"));
    snprintf(m->path, sizeof m->path, "%s", path);
    SMC_TRY(smc_csv_read(path, required, 2, &t, err));
    m->n = smc_table_rows(t);
    SMC_TRY(column(t, "time_s", m->n, &m->t_s, err));
    SMC_TRY(column(t, "deflection_mm", m->n, &m->deflection_mm, err));
    SMC_TRY(column(t, "current_A", m->n, &m->current_A, err));
    SMC_TRY(column(t, "temperature_C", m->n, &m->temperature_C, err));
    for (size_t k = 1; k < m->n; k++)
        SMC_CHECK(m->t_s[k] > m->t_s[k - 1], err, SMC_EPARSE, "%s:%d: time_s = %g does not increase (previous row %g)",
                  path, smc_table_line(t, k), m->t_s[k], m->t_s[k - 1]);
    SMC_CHECK(m->n >= 2, err, SMC_EPARSE, "%s: needs at least 2 data rows", path);
    SMC_TRY(read_meta(m, err));
    *out = m;
    m = NULL;
done:
    smc_table_free(t);
    smc_measured_free(m);
    return rc;
}

void smc_measured_free(smc_measured *m)
{
    if (!m)
        return;
    free(m->t_s);
    free(m->deflection_mm);
    free(m->current_A);
    free(m->temperature_C);
    free(m);
}

int smc_measured_apply_sets(const smc_measured *m, smc_params *p, smc_error *err)
{
    for (size_t i = 0; i < m->nsets; i++) {
        smc_error e;
        if (smc_config_apply_set(p, m->sets[i], &e))
            return smc_error_set(err, e.code, "%s:%d: %s", m->path, m->set_line[i], e.msg);
    }
    return SMC_OK;
}

int smc_measured_write_rows(FILE *f, const smc_trajectory *tr, int heat, double noise_mm, unsigned long seed)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    if (!r)
        return SMC_ENOMEM;
    gsl_rng_set(r, seed);
    fputs("time_s,deflection_mm,current_A,temperature_C\n", f);
    for (size_t k = 0; k < tr->n; k++) {
        const smc_sample *s = &tr->s[k];
        double d = s->deflection_mm + (noise_mm > 0 ? gsl_ran_gaussian(r, noise_mm) : 0.0);
        fprintf(f, "%.9g,%.9g,%.6g,%.6g\n", s->t_s, d, s->current_A, heat ? s->heat.T_top_C : s->T_C);
    }
    gsl_rng_free(r);
    return ferror(f) ? SMC_EIO : SMC_OK;
}
