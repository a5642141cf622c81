/* Measured-run files: data columns through smc_csv_read, metadata from '#' lines. */
#include "smc/measured.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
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
    smc_noise nz = {noise_mm, 0, 0, 0, seed};
    smc_error err;
    return smc_measured_write_rows_noise(f, tr, heat, &nz, &err);
}

int smc_noise_check(const smc_noise *nz, smc_error *err)
{
    int rc = SMC_OK;
    SMC_CHECK(isfinite(nz->noise_mm) && nz->noise_mm >= 0 && nz->noise_mm <= 1e3, err, SMC_ERANGE,
              "noise_mm = %g is out of range; allowed: [0, 1000] mm", nz->noise_mm);
    SMC_CHECK(isfinite(nz->ar_rho) && nz->ar_rho >= 0 && nz->ar_rho < 1, err, SMC_ERANGE,
              "noise_ar = %g is out of range; allowed: [0, 1)", nz->ar_rho);
    SMC_CHECK(isfinite(nz->spike_rate) && nz->spike_rate >= 0 && nz->spike_rate <= 0.5, err, SMC_ERANGE,
              "spike_rate = %g is out of range; allowed: [0, 0.5]", nz->spike_rate);
    SMC_CHECK(isfinite(nz->spike_mm) && nz->spike_mm >= 0 && nz->spike_mm <= 1e3, err, SMC_ERANGE,
              "spike_mm = %g is out of range; allowed: [0, 1000] mm", nz->spike_mm);
done:
    return rc;
}

int smc_noise_series(const smc_noise *nz, size_t n, double *noise, double *spike, size_t *nspikes,
                     smc_error *err)
{
    int rc = SMC_OK;
    gsl_rng *r = NULL, *rs = NULL;
    size_t count = 0;
    SMC_TRY(smc_noise_check(nz, err));
    SMC_CHECK((r = gsl_rng_alloc(gsl_rng_mt19937)) && (rs = gsl_rng_alloc(gsl_rng_taus2)), err, SMC_ENOMEM,
              "noise: out of memory");
    gsl_rng_set(r, nz->seed);
    gsl_rng_set(rs, nz->seed);
    /* the innovations g_k are the white noise of the seed, drawn in sample
     * order; rho = 0 takes them as they are (bit for bit the white noise) */
    const double rho = nz->ar_rho, c = sqrt(1 - rho * rho);
    double e = 0;
    for (size_t k = 0; k < n; k++) {
        double g = nz->noise_mm > 0 ? gsl_ran_gaussian(r, nz->noise_mm) : 0.0;
        e = k == 0 || rho == 0 ? g : rho * e + c * g;
        noise[k] = e;
        if (!spike)
            continue;
        spike[k] = 0;
        if (nz->spike_rate > 0 && gsl_rng_uniform(rs) < nz->spike_rate) {
            spike[k] = gsl_rng_uniform(rs) < 0.5 ? -nz->spike_mm : nz->spike_mm;
            count++;
        }
    }
    if (nspikes)
        *nspikes = count;
done:
    gsl_rng_free(r);
    gsl_rng_free(rs);
    return rc;
}

int smc_measured_write_rows_noise(FILE *f, const smc_trajectory *tr, int heat, const smc_noise *nz,
                                  smc_error *err)
{
    int rc = SMC_OK;
    double *noise = NULL, *spike = NULL;
    size_t nspikes = 0;
    const int spikes = nz->spike_rate > 0 && nz->spike_mm > 0;
    SMC_TRY(smc_alloc(&noise, tr->n, sizeof *noise, err, "noise"));
    SMC_TRY(smc_alloc(&spike, tr->n, sizeof *spike, err, "noise"));
    SMC_TRY(smc_noise_series(nz, tr->n, noise, spikes ? spike : NULL, &nspikes, err));
    if (nz->ar_rho != 0)
        fprintf(f, "# noise_ar = %.9g\n", nz->ar_rho);
    if (spikes)
        fprintf(f, "# spike_rate = %.9g\n# spike_mm = %.9g\n# spikes = %zu\n", nz->spike_rate, nz->spike_mm,
                nspikes);
    fputs("time_s,deflection_mm,current_A,temperature_C\n", f);
    for (size_t k = 0; k < tr->n; k++) {
        const smc_sample *s = &tr->s[k];
        double d = s->deflection_mm + noise[k];
        if (spike[k] != 0)
            d += spike[k];
        fprintf(f, "%.9g,%.9g,%.6g,%.6g\n", s->t_s, d, s->current_A, heat ? s->heat.T_top_C : s->T_C);
    }
    SMC_CHECK(!ferror(f), err, SMC_EIO, "write error");
done:
    free(noise);
    free(spike);
    return rc;
}

/* p's field section.key set to text through the registry (bounds checked). */
static int refine_set(smc_params *p, const char *key, const char *text, int k, smc_error *err)
{
    const smc_param_info *info = smc_param_find(key, NULL);
    if (!info)
        return smc_error_set(err, SMC_EKEY, "%s: not a registry key", key);
    smc_error e;
    if (smc_param_set_text(p, info, text, &e) != SMC_OK)
        return smc_error_set(err, SMC_ERANGE, "%s (refined x%d)", e.msg, k);
    return SMC_OK;
}

int smc_measured_refine(smc_params *p, int k, smc_error *err)
{
    int rc = SMC_OK;
    SMC_CHECK(k >= 1 && k <= SMC_REFINE_MAX, err, SMC_ERANGE, "truth refinement x%d is out of range; allowed: [1, %d]",
              k, SMC_REFINE_MAX);
    if (k == 1)
        return SMC_OK;
    smc_params q = *p;
    char text[64];
    const double div = pow(10, k - 1);
    snprintf(text, sizeof text, "%ld", (long)q.beam.elements * k);
    SMC_TRY(refine_set(&q, "beam.elements", text, k, err));
    snprintf(text, sizeof text, "%ld", (long)q.section.sma_cells * k);
    SMC_TRY(refine_set(&q, "section.sma_cells", text, k, err));
    snprintf(text, sizeof text, "%ld", (long)q.section.smp_thickness_cells * k);
    SMC_TRY(refine_set(&q, "section.smp_thickness_cells", text, k, err));
    snprintf(text, sizeof text, "%.6g", p->solver.rtol / div);
    SMC_TRY(refine_set(&q, "solver.rtol", text, k, err));
    snprintf(text, sizeof text, "%.6g", p->solver.atol / div);
    SMC_TRY(refine_set(&q, "solver.atol", text, k, err));
    SMC_TRY(smc_params_validate(&q, err));
    *p = q;
done:
    return rc;
}
