/* Instrument data readers (DMA, isobaric, DSC) and curve analyses (instrument.h). */
#include "smc/instrument.h"
#include "studies/instrument_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "smc/io.h"
#include "util/io_impl.h"
#include "util/internal.h"

#define MAX_SPECS 6
#define ISOBARIC_MIN_ROWS 10
#define PLATEAU_FRACTION 0.10 /* baselines: within 10 % of a plateau / of the range */
#define DSC_REVERSAL_C 1.0    /* a temperature reversal larger than this starts a segment */
#define SLOPE_HALF_C 1.0      /* half-width of the local regression for slopes */

/* ---- columns ------------------------------------------------------------- */

/* One expected column: its quantity (the name stem before the unit), the
 * accepted full names and how to describe them. */
typedef struct col_spec {
    const char *stem;
    const char *names[2];
    const char *expect;
    int required;
    int increasing; /* a time column: strictly increasing */
} col_spec;

typedef struct table_cols {
    const double *v[MAX_SPECS]; /* NULL: absent */
    size_t idx[MAX_SPECS];      /* column number (0-based) */
} table_cols;

static size_t col_number(const smc_table *t, const char *name)
{
    size_t j = 0;
    while (j < smc_table_ncols(t) && strcmp(smc_table_col_name(t, j), name))
        j++;
    return j;
}

/* name is the stem itself or the stem followed by "_unit". */
static int stem_match(const char *name, const char *stem)
{
    size_t l = strlen(stem);
    return !strncasecmp(name, stem, l) && (name[l] == '\0' || name[l] == '_');
}

static void header_text(const smc_table *t, char *buf, size_t len)
{
    size_t used = 0;
    buf[0] = '\0';
    for (size_t j = 0; j < smc_table_ncols(t) && used < len; j++) {
        int k = snprintf(buf + used, len - used, "%s%s", j ? "," : "", smc_table_col_name(t, j));
        used += k > 0 ? (size_t)k : 0;
    }
}

static int resolve_one(const smc_table *t, const char *path, const col_spec *s, table_cols *c, size_t k,
                       smc_error *err)
{
    size_t nc = smc_table_ncols(t);
    for (size_t a = 0; a < 2 && s->names[a]; a++)
        if ((c->idx[k] = col_number(t, s->names[a])) < nc) {
            c->v[k] = smc_table_col(t, s->names[a]);
            return SMC_OK;
        }
    for (size_t j = 0; j < nc; j++)
        if (stem_match(smc_table_col_name(t, j), s->stem))
            return smc_error_set(err, SMC_EPARSE, "%s:%d: column '%s' (column %zu) is not in the expected unit: expected %s",
                                 path, smc_table_header_line(t), smc_table_col_name(t, j), j + 1, s->expect);
    if (!s->required)
        return SMC_OK;
    char have[400];
    header_text(t, have, sizeof have);
    return smc_error_set(err, SMC_EPARSE, "%s:%d: missing column %s (header: %s)", path,
                         smc_table_header_line(t), s->expect, have);
}

static int check_increasing(const smc_table *t, const char *path, const double *v, size_t col,
                            smc_error *err)
{
    for (size_t i = 1; i < smc_table_rows(t); i++)
        if (!(v[i] > v[i - 1]))
            return smc_error_set(err, SMC_EINVAL, "%s:%d: column '%s' (column %zu): %g does not follow %g on line %d "
                                 "(non-monotone time: rows must be in time order)", path, smc_table_line(t, i),
                                 smc_table_col_name(t, col), col + 1, v[i], v[i - 1], smc_table_line(t, i - 1));
    return SMC_OK;
}

/* Read path and find the expected columns; checks units and time order. */
static int open_table(const char *path, const col_spec *specs, size_t ns, smc_table **t, table_cols *c,
                      smc_error *err)
{
    int rc = SMC_OK;
    memset(c, 0, sizeof *c);
    SMC_TRY(smc_csv_read(path, NULL, 0, t, err));
    for (size_t k = 0; k < ns; k++)
        SMC_TRY(resolve_one(*t, path, &specs[k], c, k, err));
    for (size_t k = 0; k < ns; k++)
        if (specs[k].increasing && c->v[k])
            SMC_TRY(check_increasing(*t, path, c->v[k], c->idx[k], err));
done:
    return rc;
}

/* Each value of column k must lie in [lo, hi]; why explains a failure. */
static int check_values(const smc_table *t, const char *path, const table_cols *c, size_t k, double lo,
                        double hi, const char *why, smc_error *err)
{
    for (size_t i = 0; c->v[k] && i < smc_table_rows(t); i++)
        if (!(c->v[k][i] >= lo && c->v[k][i] <= hi))
            return smc_error_set(err, SMC_EINVAL, "%s:%d: column '%s' (column %zu): %g %s", path, smc_table_line(t, i),
                                 smc_table_col_name(t, c->idx[k]), c->idx[k] + 1, c->v[k][i], why);
    return SMC_OK;
}

/* n values into *out, copied from v (if not NULL); path names a failure. */
static int copy_col(const double *v, size_t n, double **out, const char *path, smc_error *err)
{
    int rc = smc_alloc(out, n, sizeof **out, err, path);
    if (rc == SMC_OK && v)
        memcpy(*out, v, n * sizeof **out);
    return rc;
}

/* The source line of each of t's rows into *out. */
static int copy_lines(const smc_table *t, int **out, const char *path, smc_error *err)
{
    size_t n = smc_table_rows(t);
    int rc = smc_alloc(out, n, sizeof **out, err, path);
    for (size_t i = 0; rc == SMC_OK && i < n; i++)
        (*out)[i] = smc_table_line(t, i);
    return rc;
}

/* ---- DMA --------------------------------------------------------------------- */

enum { DMA_T, DMA_E1, DMA_E2, DMA_TAN, DMA_TIME, DMA_NSPEC };

static const col_spec dma_specs[DMA_NSPEC] = {
    {"temperature", {"temperature_C", NULL}, "temperature_C (degC)", 1, 0},
    {"storage_modulus", {"storage_modulus_MPa", NULL}, "storage_modulus_MPa (MPa)", 1, 0},
    {"loss_modulus", {"loss_modulus_MPa", NULL}, "loss_modulus_MPa (MPa)", 0, 0},
    {"tan_delta", {"tan_delta", NULL}, "tan_delta (dimensionless)", 0, 0},
    {"time", {"time_s", "time_min"}, "time_s or time_min", 0, 1},
};

void smc_dma_clear(smc_dma *d)
{
    if (!d)
        return;
    free(d->T_C);
    free(d->storage_MPa);
    free(d->tan_delta);
    free(d->line);
    d->T_C = d->storage_MPa = d->tan_delta = NULL;
    d->line = NULL;
    d->n = 0;
}

static int dma_fill(smc_dma *d, const smc_table *t, const table_cols *c, smc_error *err)
{
    size_t n = smc_table_rows(t);
    int rc = SMC_OK;
    d->n = n;
    SMC_TRY(copy_col(c->v[DMA_T], n, &d->T_C, d->path, err));
    SMC_TRY(copy_col(c->v[DMA_E1], n, &d->storage_MPa, d->path, err));
    SMC_TRY(copy_lines(t, &d->line, d->path, err));
    if (c->v[DMA_TAN] || c->v[DMA_E2]) {
        SMC_TRY(copy_col(c->v[DMA_TAN], n, &d->tan_delta, d->path, err));
        for (size_t i = 0; !c->v[DMA_TAN] && i < n; i++)
            d->tan_delta[i] = c->v[DMA_E2][i] / c->v[DMA_E1][i];
    }
done:
    return rc;
}

int smc_dma_read(const char *path, smc_dma *d, smc_error *err)
{
    smc_table *t = NULL;
    table_cols c;
    int rc = SMC_OK;
    memset(d, 0, sizeof *d);
    snprintf(d->path, sizeof d->path, "%s", path);
    SMC_TRY(open_table(path, dma_specs, DMA_NSPEC, &t, &c, err));
    SMC_TRY(check_values(t, path, &c, DMA_T, -273.15, 1000, "degC is not a temperature", err));
    SMC_TRY(check_values(t, path, &c, DMA_E1, 1e-300, INFINITY, "MPa: a storage modulus must be positive", err));
    SMC_TRY(check_values(t, path, &c, DMA_E2, 0, INFINITY, "MPa: a loss modulus cannot be negative", err));
    SMC_TRY(check_values(t, path, &c, DMA_TAN, 0, INFINITY, ": tan delta cannot be negative", err));
    SMC_CHECK(smc_table_rows(t) >= 3, err, SMC_EINVAL, "%s: %zu data rows; a DMA sweep needs at least 3", path,
              smc_table_rows(t));
    SMC_TRY(dma_fill(d, t, &c, err));
done:
    smc_table_free(t);
    return rc;
}

int smc_dma_tan_delta_peak(const smc_dma *d, double *T_peak_C, double *peak, smc_error *err)
{
    if (!d->tan_delta)
        return smc_error_set(err, SMC_EINVAL, "%s: no tan_delta (or loss_modulus_MPa) column: T_g from the tan delta "
                             "peak is not available", d->path);
    size_t k = 0;
    for (size_t i = 1; i < d->n; i++)
        if (d->tan_delta[i] > d->tan_delta[k])
            k = i;
    *T_peak_C = d->T_C[k];
    *peak = d->tan_delta[k];
    if (k == 0 || k + 1 == d->n)
        return SMC_OK; /* peak at an end of the sweep: no neighbours to refine with */
    /* vertex of the parabola through the three rows (Lagrange form) */
    double x0 = d->T_C[k - 1], x1 = d->T_C[k], x2 = d->T_C[k + 1];
    double y0 = d->tan_delta[k - 1], y1 = d->tan_delta[k], y2 = d->tan_delta[k + 1];
    double den = (x0 - x1) * (x0 - x2) * (x1 - x2);
    double A = (x2 * (y1 - y0) + x1 * (y0 - y2) + x0 * (y2 - y1)) / den;
    double B = (x2 * x2 * (y0 - y1) + x1 * x1 * (y2 - y0) + x0 * x0 * (y1 - y2)) / den;
    double xv = -B / (2 * A);
    if (den != 0 && A < 0 && xv >= fmin(x0, x2) && xv <= fmax(x0, x2)) {
        *T_peak_C = xv;
        *peak = y1 + (xv - x1) * (A * (xv + x1) + B);
    }
    return SMC_OK;
}

/* ---- isobaric ------------------------------------------------------------------ */

enum { ISO_T, ISO_EPS, ISO_SIG, ISO_TIME, ISO_NSPEC };

static const col_spec iso_specs[ISO_NSPEC] = {
    {"temperature", {"temperature_C", NULL}, "temperature_C (degC)", 1, 0},
    {"strain", {"strain", NULL}, "strain (dimensionless, 0.044 for 4.4 %)", 1, 0},
    {"stress", {"stress_MPa", NULL}, "stress_MPa (MPa)", 1, 0},
    {"time", {"time_s", "time_min"}, "time_s or time_min", 0, 1},
};

void smc_isobaric_clear(smc_isobaric *d)
{
    if (!d)
        return;
    free(d->T_C);
    free(d->strain);
    free(d->stress_MPa);
    free(d->line);
    d->T_C = d->strain = d->stress_MPa = NULL;
    d->line = NULL;
    d->n = 0;
}

/* Range of the column's moving average over 2 h + 1 rows (fewer at the
 * ends; h = SMC_ISOBARIC_SMOOTH_ROWS, at most n / 40 so that a short file is
 * not averaged flat): the stress's drift without its noise. */
static double smoothed_span(const double *v, size_t n)
{
    const size_t h = n / 40 < SMC_ISOBARIC_SMOOTH_ROWS ? n / 40 : SMC_ISOBARIC_SMOOTH_ROWS;
    double lo = INFINITY, hi = -INFINITY;
    for (size_t i = 0; i < n; i++) {
        size_t a = i > h ? i - h : 0, b = i + h + 1 < n ? i + h + 1 : n;
        double sum = 0;
        for (size_t k = a; k < b; k++)
            sum += v[k];
        lo = fmin(lo, sum / (double)(b - a));
        hi = fmax(hi, sum / (double)(b - a));
    }
    return hi - lo;
}

/* Constant (a dead weight) or varying (a bias spring: followed, of one sign). */
static int iso_classify_stress(smc_isobaric *d, smc_error *err)
{
    size_t lo = 0, hi = 0;
    for (size_t i = 0; i < d->n; i++) {
        lo = d->stress_MPa[i] < d->stress_MPa[lo] ? i : lo;
        hi = d->stress_MPa[i] > d->stress_MPa[hi] ? i : hi;
    }
    d->stress_min_MPa = d->stress_MPa[lo];
    d->stress_max_MPa = d->stress_MPa[hi];
    d->stress_followed = smoothed_span(d->stress_MPa, d->n) > SMC_ISOBARIC_VARYING_MPa;
    if (d->stress_followed && d->stress_min_MPa < 0 && d->stress_max_MPa > 0)
        return smc_error_set(err, SMC_EINVAL, "%s: column 'stress_MPa' varies from %g (line %d) to %g (line %d) and "
                             "changes sign: a followed stress must keep one sign (tension or compression)", d->path,
                             d->stress_min_MPa, d->line[lo], d->stress_max_MPa, d->line[hi]);
    return SMC_OK;
}

/* Split the rows into two branches at the temperature extreme farther from
 * the first row; both must span a few degrees. */
static int iso_find_turn(smc_isobaric *d, smc_error *err)
{
    size_t lo = 0, hi = 0;
    for (size_t i = 1; i < d->n; i++) {
        lo = d->T_C[i] < d->T_C[lo] ? i : lo;
        hi = d->T_C[i] > d->T_C[hi] ? i : hi;
    }
    d->heating_first = d->T_C[0] - d->T_C[lo] <= d->T_C[hi] - d->T_C[0];
    d->turn = d->heating_first ? hi : lo;
    double span1 = fabs(d->T_C[d->turn] - d->T_C[0]), span2 = fabs(d->T_C[d->turn] - d->T_C[d->n - 1]);
    if (d->turn < 2 || d->turn + 3 > d->n || span1 < 5.0 || span2 < 5.0)
        return smc_error_set(err, SMC_EINVAL, "%s: not a thermal cycle: expected a heating and a cooling branch (rows in "
                             "time order), each over more than 5 degC; the temperature turns at line %d", d->path,
                             d->line[d->turn]);
    return SMC_OK;
}

static int iso_fill(smc_isobaric *d, const smc_table *t, const table_cols *c, smc_error *err)
{
    size_t n = smc_table_rows(t);
    double sum = 0;
    int rc = SMC_OK;
    d->n = n;
    SMC_TRY(copy_col(c->v[ISO_T], n, &d->T_C, d->path, err));
    SMC_TRY(copy_col(c->v[ISO_EPS], n, &d->strain, d->path, err));
    SMC_TRY(copy_col(c->v[ISO_SIG], n, &d->stress_MPa, d->path, err));
    SMC_TRY(copy_lines(t, &d->line, d->path, err));
    for (size_t i = 0; i < n; i++)
        sum += d->stress_MPa[i];
    d->stress_mean_MPa = sum / n;
done:
    return rc;
}

int smc_isobaric_read(const char *path, smc_isobaric *d, smc_error *err)
{
    smc_table *t = NULL;
    table_cols c;
    int rc = SMC_OK;
    memset(d, 0, sizeof *d);
    snprintf(d->path, sizeof d->path, "%s", path);
    SMC_TRY(open_table(path, iso_specs, ISO_NSPEC, &t, &c, err));
    SMC_TRY(check_values(t, path, &c, ISO_T, -273.15, 1000, "degC is not a temperature", err));
    SMC_TRY(check_values(t, path, &c, ISO_EPS, -0.5, 0.5, "is not a strain (a fraction: 4.4 % is 0.044)", err));
    SMC_CHECK(smc_table_rows(t) >= ISOBARIC_MIN_ROWS, err, SMC_EINVAL,
              "%s: %zu data rows; a thermal cycle needs at least %d", path, smc_table_rows(t), ISOBARIC_MIN_ROWS);
    SMC_TRY(iso_fill(d, t, &c, err));
    SMC_TRY(iso_classify_stress(d, err));
    SMC_TRY(iso_find_turn(d, err));
done:
    smc_table_free(t);
    return rc;
}

/* ---- DSC -------------------------------------------------------------------------- */

enum { DSC_T, DSC_Q, DSC_HEAT, DSC_TIME, DSC_NSPEC };

static const col_spec dsc_specs[DSC_NSPEC] = {
    {"temperature", {"temperature_C", NULL}, "temperature_C (degC)", 1, 0},
    {"heat_flow", {"heat_flow_W_per_g", NULL}, "heat_flow_W_per_g (W/g = mW/mg)", 1, 0},
    {"heating", {"heating", NULL}, "heating (1 heating, 0 cooling)", 0, 0},
    {"time", {"time_s", "time_min"}, "time_s or time_min", 0, 1},
};

void smc_dsc_clear(smc_dsc *d)
{
    if (!d)
        return;
    free(d->T_C);
    free(d->heat_flow_W_per_g);
    free(d->heating);
    free(d->line);
    d->T_C = d->heat_flow_W_per_g = NULL;
    d->heating = d->line = NULL;
    d->n = 0;
}

/* Direction of each row from the temperature trend, with a reversal
 * threshold so that noise does not split a segment. */
static void dsc_directions(smc_dsc *d)
{
    int dir = 0;
    double lo = d->T_C[0], hi = d->T_C[0];
    size_t first = d->n;
    for (size_t i = 0; i < d->n; i++) {
        double T = d->T_C[i];
        lo = fmin(lo, T);
        hi = fmax(hi, T);
        if (dir <= 0 && T > lo + DSC_REVERSAL_C) {
            dir = 1;
            hi = T;
        } else if (dir >= 0 && T < hi - DSC_REVERSAL_C) {
            dir = -1;
            lo = T;
        }
        if (dir && first == d->n)
            first = i;
        d->heating[i] = dir > 0;
    }
    for (size_t i = 0; i < first && i < d->n; i++)
        d->heating[i] = first < d->n ? d->heating[first] : 1;
}

static int dsc_fill(smc_dsc *d, const smc_table *t, const table_cols *c, smc_error *err)
{
    size_t n = smc_table_rows(t);
    int rc = SMC_OK;
    d->n = n;
    SMC_TRY(copy_col(c->v[DSC_T], n, &d->T_C, d->path, err));
    SMC_TRY(copy_col(c->v[DSC_Q], n, &d->heat_flow_W_per_g, d->path, err));
    SMC_TRY(smc_alloc(&d->heating, n, sizeof *d->heating, err, d->path));
    SMC_TRY(copy_lines(t, &d->line, d->path, err));
    if (!c->v[DSC_HEAT])
        dsc_directions(d);
    for (size_t i = 0; c->v[DSC_HEAT] && i < n; i++)
        d->heating[i] = c->v[DSC_HEAT][i] == 1.0;
done:
    return rc;
}

int smc_dsc_read(const char *path, smc_dsc *d, smc_error *err)
{
    smc_table *t = NULL;
    table_cols c;
    int rc = SMC_OK;
    memset(d, 0, sizeof *d);
    snprintf(d->path, sizeof d->path, "%s", path);
    SMC_TRY(open_table(path, dsc_specs, DSC_NSPEC, &t, &c, err));
    SMC_TRY(check_values(t, path, &c, DSC_T, -273.15, 1000, "degC is not a temperature", err));
    for (size_t i = 0; c.v[DSC_HEAT] && i < smc_table_rows(t); i++)
        SMC_CHECK(c.v[DSC_HEAT][i] == 0.0 || c.v[DSC_HEAT][i] == 1.0, err, SMC_EINVAL,
                  "%s:%d: column 'heating' (column %zu): %g: expected 1 (heating) or 0 (cooling)", path,
                  smc_table_line(t, i), c.idx[DSC_HEAT] + 1, c.v[DSC_HEAT][i]);
    SMC_CHECK(smc_table_rows(t) >= 2 * ISOBARIC_MIN_ROWS, err, SMC_EINVAL,
              "%s: %zu data rows; a DSC heating and cooling run needs at least %d", path, smc_table_rows(t),
              2 * ISOBARIC_MIN_ROWS);
    SMC_TRY(dsc_fill(d, t, &c, err));
done:
    smc_table_free(t);
    return rc;
}

/* ---- curve analysis ------------------------------------------------------------- */

typedef struct pt {
    double T, y;
} pt;

static int pt_cmp(const void *a, const void *b)
{
    double x = ((const pt *)a)->T, y = ((const pt *)b)->T;
    return (x > y) - (x < y);
}

/* Least-squares line y = a + b T over p[lo..hi) and p[lo2..hi2); -1 if degenerate. */
static int linfit2(const pt *p, size_t lo, size_t hi, size_t lo2, size_t hi2, double *a, double *b)
{
    double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (int part = 0; part < 2; part++)
        for (size_t i = part ? lo2 : lo; i < (part ? hi2 : hi); i++) {
            n++;
            sx += p[i].T;
            sy += p[i].y;
            sxx += p[i].T * p[i].T;
            sxy += p[i].T * p[i].y;
        }
    double den = n * sxx - sx * sx;
    if (n < 2 || !(fabs(den) > 1e-12 * fmax(1.0, n * sxx)))
        return -1;
    *b = (n * sxy - sx * sy) / den;
    *a = (sy - *b * sx) / n;
    return 0;
}

static int linfit(const pt *p, size_t lo, size_t hi, double *a, double *b)
{
    return linfit2(p, lo, hi, 0, 0, a, b);
}

/* Slope at p[i] by local linear regression over the points within
 * SLOPE_HALF_C of it (at least 2 on each side where there are). */
static double local_slope(const pt *p, size_t m, size_t i)
{
    size_t lo = i, hi = i + 1;
    while (lo > 0 && (p[i].T - p[lo - 1].T <= SLOPE_HALF_C || i - lo < 2))
        lo--;
    while (hi < m && (p[hi].T - p[i].T <= SLOPE_HALF_C || hi - i < 3))
        hi++;
    double a, b;
    return linfit(p, lo, hi, &a, &b) ? 0.0 : b;
}

/* Where the line through (T0, y0) with slope s meets y = a + b T. */
static double meet(double T0, double y0, double s, double a, double b)
{
    return s != b ? (a - y0 + s * T0) / (s - b) : T0;
}

/* Mean of y over the points within `frac` of the range from one end. */
static double end_mean(const pt *p, size_t m, int hot, double frac)
{
    double lim = frac * (p[m - 1].T - p[0].T), sum = 0;
    size_t k = 0;
    for (size_t i = 0; i < m; i++)
        if (hot ? p[i].T >= p[m - 1].T - lim : p[i].T <= p[0].T + lim) {
            sum += p[i].y;
            k++;
        }
    return sum / k;
}

/* Tangent construction on one branch sorted by T: the cold- and hot-side
 * temperatures where the steepest tangent meets the two plateau lines. */
static int tangent_branch(pt *p, size_t m, double *T_cold, double *T_hot)
{
    qsort(p, m, sizeof *p, pt_cmp);
    double yc = end_mean(p, m, 0, 0.05), yh = end_mean(p, m, 1, 0.05), amp = yc - yh;
    if (m < 5 || !(fabs(amp) > 1e-5))
        return -1;
    size_t is = 0, ic = 0, ih = m;
    double best = -INFINITY, sgn = amp > 0 ? 1.0 : -1.0;
    for (size_t i = 0; i < m; i++) {
        double s = -sgn * local_slope(p, m, i);
        if (s > best) {
            best = s;
            is = i;
        }
    }
    double s = -sgn * best, ac = yc, bc = 0, ah = yh, bh = 0;
    while (ic < is && (p[ic].y - yh) / amp >= 1.0 - PLATEAU_FRACTION)
        ic++;
    while (ih > is + 1 && (p[ih - 1].y - yh) / amp <= PLATEAU_FRACTION)
        ih--;
    if (ic < 3 || linfit(p, 0, ic, &ac, &bc))
        ac = yc, bc = 0;
    if (m - ih < 3 || linfit(p, ih, m, &ah, &bh))
        ah = yh, bh = 0;
    *T_cold = meet(p[is].T, p[is].y, s, ac, bc);
    *T_hot = meet(p[is].T, p[is].y, s, ah, bh);
    return isfinite(*T_cold) && isfinite(*T_hot) ? 0 : -1;
}

/* The points (T, y) of rows from..to-1 into *out; what names a failure. */
static int branch_points(const double *T, const double *y, size_t from, size_t to, pt **out, const char *what,
                         smc_error *err)
{
    int rc = smc_alloc(out, to - from, sizeof **out, err, what);
    for (size_t i = from; rc == SMC_OK && i < to; i++)
        (*out)[i - from] = (pt){T[i], y[i]};
    return rc;
}

int smc_tangent_temps_cycle(const double *T, const double *strain, size_t n, size_t turn,
                            int heating_first, smc_ttemps *t, smc_error *err)
{
    if (turn < 4 || turn + 5 > n)
        return smc_error_set(err, SMC_EINVAL, "tangent construction: branches of %zu and %zu points are too short",
                             turn + 1, n - turn);
    pt *a = NULL, *b = NULL;
    size_t mh = heating_first ? turn + 1 : n - turn, mc = heating_first ? n - turn : turn + 1;
    int rc = SMC_OK;
    SMC_TRY(branch_points(T, strain, 0, turn + 1, &a, "tangent construction", err));
    SMC_TRY(branch_points(T, strain, turn, n, &b, "tangent construction", err));
    SMC_CHECK(!tangent_branch(heating_first ? a : b, mh, &t->As_C, &t->Af_C), err, SMC_EINVAL,
              "tangent construction: the heating branch does not transform");
    SMC_CHECK(!tangent_branch(heating_first ? b : a, mc, &t->Mf_C, &t->Ms_C), err, SMC_EINVAL,
              "tangent construction: the cooling branch does not transform");
done:
    free(a);
    free(b);
    return rc;
}

/* Peak of one DSC segment (sorted by T): tangents at the steepest points of
 * both flanks meet the baseline at T_lo and T_hi. */
static int dsc_peak(pt *p, size_t m, double *T_lo, double *T_hi)
{
    qsort(p, m, sizeof *p, pt_cmp);
    double lim = PLATEAU_FRACTION * (p[m - 1].T - p[0].T), a, b;
    size_t e1 = 0, e2 = m;
    while (e1 < m && p[e1].T <= p[0].T + lim)
        e1++;
    while (e2 > 0 && p[e2 - 1].T >= p[m - 1].T - lim)
        e2--;
    if (e1 >= e2 || linfit2(p, 0, e1, e2, m, &a, &b))
        return -1;
    size_t k = 0;
    for (size_t i = 0; i < m; i++) {
        p[i].y -= a + b * p[i].T;
        k = fabs(p[i].y) > fabs(p[k].y) ? i : k;
    }
    double sgn = p[k].y > 0 ? 1.0 : -1.0, up = -INFINITY, down = INFINITY;
    size_t il = k, ir = k;
    for (size_t i = 0; i < m; i++) {
        double s = sgn * local_slope(p, m, i);
        if (i < k && s > up)
            up = s, il = i;
        if (i > k && s < down)
            down = s, ir = i;
    }
    if (il == k || ir == k || !(up > 0) || !(down < 0))
        return -1;
    *T_lo = p[il].T - sgn * p[il].y / up;
    *T_hi = p[ir].T - sgn * p[ir].y / down;
    return 0;
}

/* Rows of the last segment (maximal run of one direction) with heating == h. */
static int last_segment(const smc_dsc *d, int h, size_t *from, size_t *to)
{
    size_t i = d->n;
    while (i > 0 && d->heating[i - 1] != h)
        i--;
    *to = i;
    while (i > 0 && d->heating[i - 1] == h)
        i--;
    *from = i;
    return *to - *from >= 10 ? 0 : -1;
}

static int dsc_segment_temps(const smc_dsc *d, int h, double *T_lo, double *T_hi, smc_error *err)
{
    size_t from, to;
    const char *what = h ? "heating" : "cooling";
    pt *p = NULL;
    int rc = SMC_OK;
    SMC_CHECK(!last_segment(d, h, &from, &to), err, SMC_EINVAL, "%s: no %s segment of at least 10 rows", d->path,
              what);
    SMC_TRY(branch_points(d->T_C, d->heat_flow_W_per_g, from, to, &p, d->path, err));
    SMC_CHECK(!dsc_peak(p, to - from, T_lo, T_hi), err, SMC_EINVAL,
              "%s: the %s segment (lines %d-%d) has no transformation peak above its baseline", d->path, what,
              d->line[from], d->line[to - 1]);
done:
    free(p);
    return rc;
}

int smc_dsc_temps(const smc_dsc *d, smc_ttemps *t, smc_error *err)
{
    int rc = dsc_segment_temps(d, 1, &t->As_C, &t->Af_C, err);
    return rc ? rc : dsc_segment_temps(d, 0, &t->Mf_C, &t->Ms_C, err);
}
