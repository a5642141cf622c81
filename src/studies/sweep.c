/* Sweep files, their points, and the evaluation of one design point. */
#include "smc/sweep.h"
#include "studies/sweep_impl.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_rng.h>

#include "smc/config.h"
#include "util/config_impl.h"
#include "smc/io.h"
#include "util/io_impl.h"
#include "smc/metrics.h"
#include "smc/simulate.h"
#include "util/internal.h"

#define MAX_AXES SMC_SWEEP_MAX_AXES
#define MAX_POINTS 10000000
#define LINE_LEN 1024


/* Parse one numeric value of the axis' key (names for enum/bool keys) into
 * the key's field of scratch (any parameter set: only that field is used). */
static int axis_value(smc_params *scratch, const smc_param_info *info, const char *text, double *v,
                      smc_error *err)
{
    int rc = smc_param_set_text(scratch, info, text, err);
    if (rc)
        return rc;
    *v = smc_param_get_number(scratch, info);
    return SMC_OK;
}

/* Append v; the array doubles whenever n reaches a power of two (a range of
 * a million values must not cost a million reallocations). */
static int push_value(smc_sweep_axis *ax, double v, smc_error *err)
{
    if ((ax->n & (ax->n - 1)) == 0) {
        int rc = smc_realloc(&ax->values, ax->n ? 2 * ax->n : 1, sizeof *ax->values, err, "sweep");
        if (rc)
            return rc;
    }
    ax->values[ax->n++] = v;
    return SMC_OK;
}

/* "a:b", "a:step:b" -> start, step, end; returns the number of parts (0: not a range). */
static int split_range(char *spec, double part[3], int *bad)
{
    int n = 0;
    *bad = 0;
    for (char *tok = spec; tok && n < 4; n++) {
        char *colon = strchr(tok, ':'), *end;
        if (colon)
            *colon = '\0';
        if (n < 3) {
            errno = 0;
            part[n] = strtod(smc_trim(tok), &end);
            if (end == smc_trim(tok) || *end || errno || !isfinite(part[n]))
                *bad = 1; /* nan or inf would make the value count meaningless */
        }
        tok = colon ? colon + 1 : NULL;
    }
    return n;
}

/* The values of a list "v1, v2, ..." (where: the axis, for messages). */
static int parse_list(smc_sweep_axis *ax, char *spec, smc_params *scratch, const char *where, smc_error *err)
{
    char *save = NULL;
    for (char *tok = strtok_r(spec, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
        double v;
        smc_error e;
        if (!*smc_trim(tok))
            return smc_error_set(err, SMC_EPARSE, "%s: empty list entry", where);
        if (axis_value(scratch, ax->info, smc_trim(tok), &v, &e))
            return smc_error_set(err, e.code, "%s: %s", where, e.msg);
        int rc = push_value(ax, v, err);
        if (rc)
            return rc;
    }
    if (ax->n == 0)
        return smc_error_set(err, SMC_EINVAL, "%s: empty list", where);
    return SMC_OK;
}

/* Fill an axis from its specification text (scratch: a parameter set for
 * parsing the values, made once per axis). */
static int parse_axis_with(smc_sweep *s, smc_sweep_axis *ax, const char *spec_in, smc_params *scratch,
                           smc_error *err)
{
    char spec[LINE_LEN], where[SMC_PATH_LEN + 160];
    snprintf(spec, sizeof spec, "%s", spec_in);
    snprintf(where, sizeof where, "%s:%d: %s.%s = '%s'", s->path, ax->line, ax->info->section,
             ax->info->key, spec_in);
    if (strchr(spec, ':')) {
        double part[3];
        int bad, n = split_range(spec, part, &bad);
        if (bad || n < 2 || n > 3)
            return smc_error_set(err, SMC_EPARSE, "%s: a range is a:b or a:step:b with numbers", where);
        double a = part[0], step = n == 3 ? part[1] : 1.0, b = n == 3 ? part[2] : part[1];
        if (s->mode == SMC_SWEEP_LHS && n == 2 && b == a) /* a:a: a constant */
            return parse_list(ax, smc_trim(spec), scratch, where, err);
        if (s->mode == SMC_SWEEP_LHS) {
            if (n != 2 || !(b > a))
                return smc_error_set(err, SMC_EINVAL, "%s: lhs needs a range lo:hi with hi > lo, or one value", where);
            ax->lo = a;
            ax->hi = b;
            for (int end = 0; end < 2; end++) { /* both ends inside the key's range */
                double v;
                char t[64];
                smc_error e;
                snprintf(t, sizeof t, "%.17g", end ? b : a);
                if (axis_value(scratch, ax->info, t, &v, &e))
                    return smc_error_set(err, e.code, "%s: %s", where, e.msg);
            }
            return SMC_OK;
        }
        if (step == 0)
            return smc_error_set(err, SMC_EINVAL, "%s: step is zero", where);
        if (n == 2 && b < a)
            return smc_error_set(err, SMC_EINVAL, "%s: empty range (%g > %g; for a falling range write a:-step:b)", where, a, b);
        if ((b - a) * step < 0)
            return smc_error_set(err, SMC_EINVAL, "%s: step %g has the wrong sign for %g to %g", where, step, a, b);
        double cnt = floor((b - a) / step + 1e-9) + 1;
        if (cnt > MAX_POINTS)
            return smc_error_set(err, SMC_ERANGE, "%s: more than %d values", where, MAX_POINTS);
        for (long k = 0; k < (long)cnt; k++) {
            char t[64];
            double v;
            snprintf(t, sizeof t, "%.15g", a + k * step);
            smc_error e;
            if (axis_value(scratch, ax->info, t, &v, &e))
                return smc_error_set(err, e.code, "%s: value %s: %s", where, t, e.msg);
            int rc = push_value(ax, v, err);
            if (rc)
                return rc;
        }
        return SMC_OK;
    }
    int rc = parse_list(ax, spec, scratch, where, err);
    if (rc)
        return rc;
    if (s->mode == SMC_SWEEP_LHS && ax->n > 1)
        return smc_error_set(err, SMC_EINVAL, "%s: lhs needs a range lo:hi, or one value (a constant)", where);
    return SMC_OK;
}

static int parse_axis(smc_sweep *s, smc_sweep_axis *ax, const char *spec_in, smc_error *err)
{
    smc_params *scratch = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&scratch, 1, sizeof *scratch, err, "sweep"));
    smc_params_default(scratch);
    SMC_TRY(parse_axis_with(s, ax, spec_in, scratch, err));
done:
    free(scratch);
    return rc;
}

static const smc_param_info *lookup_key(const smc_sweep *s, int line, const char *name, smc_error *err)
{
    const smc_param_info *info = smc_param_find(name, NULL);
    if (info)
        return info;
    size_t n;
    const smc_param_info *tab = smc_param_table(&n);
    const char *names[512];
    char full[512][96];
    for (size_t i = 0; i < n && i < 512; i++) {
        snprintf(full[i], sizeof full[i], "%s.%s", tab[i].section, tab[i].key);
        names[i] = full[i];
    }
    int k = smc_config_nearest(name, names, n < 512 ? n : 512);
    return smc_error_set(err, SMC_EKEY, "%s:%d: unknown key '%s' in [sweep]%s%s%s", s->path, line, name,
                         k >= 0 ? "; did you mean '" : "", k >= 0 ? names[k] : "", k >= 0 ? "'?" : ""),
           NULL;
}

/* Directory part of path (with trailing slash), or "". */
static void dir_of(const char *path, char *dir, size_t len)
{
    const char *slash = strrchr(path, '/');
    snprintf(dir, len, "%.*s", slash ? (int)(slash - path + 1) : 0, path);
}

static int sweep_setting(smc_sweep *s, int line, const char *key, const char *val, smc_error *err)
{
    char *end;
    if (!strcmp(key, "base")) {
        char dir[SMC_PATH_LEN];
        dir_of(s->path, dir, sizeof dir);
        if (snprintf(s->base_path, sizeof s->base_path, "%s%s", val[0] == '/' ? "" : dir, val) >=
            (int)sizeof s->base_path)
            return smc_error_set(err, SMC_ERANGE, "%s:%d: base path too long", s->path, line);
        return SMC_OK;
    }
    if (!strcmp(key, "mode")) {
        static const char *const m[3] = {"factorial", "zip", "lhs"};
        for (int k = 0; k < 3; k++)
            if (!strcmp(val, m[k])) {
                s->mode = k;
                return SMC_OK;
            }
        return smc_error_set(err, SMC_EPARSE, "%s:%d: mode = '%s'; allowed: factorial, zip, lhs", s->path, line, val);
    }
    if (!strcmp(key, "samples") || !strcmp(key, "seed")) {
        double v = strtod(val, &end);
        if (*end || v < 1 || v > MAX_POINTS || v != floor(v))
            return smc_error_set(err, SMC_ERANGE, "%s:%d: %s = '%s'; allowed: integer in [1, %d]", s->path, line,
                                 key, val, MAX_POINTS);
        if (key[1] == 'a')
            s->npoints = (size_t)v;
        else
            s->seed = (unsigned long)v;
        return SMC_OK;
    }
    return -1; /* not a setting: an axis */
}

/* One line; an axis' values are kept in spec[] and parsed after the whole
 * file, when mode is known wherever its line is. */
static int parse_line(smc_sweep *s, int line, char *text, int *in_sweep, char **spec, smc_error *err)
{
    char *l = smc_trim(text);
    if (!*l || *l == ';' || *l == '#')
        return SMC_OK;
    char *semi = strstr(l, " ;");
    if (semi)
        *semi = '\0';
    if (*l == '[') {
        *in_sweep = !strcmp(smc_trim(l), "[sweep]");
        if (!*in_sweep)
            return smc_error_set(err, SMC_EKEY, "%s:%d: unknown section %s; a sweep file has only [sweep]", s->path, line, l);
        return SMC_OK;
    }
    char *eq = strchr(l, '=');
    if (!eq || !*in_sweep)
        return smc_error_set(err, SMC_EPARSE, "%s:%d: '%s' is not 'key = value' inside [sweep]", s->path, line, l);
    *eq = '\0';
    char *key = smc_trim(l), *val = smc_trim(eq + 1);
    if (!*val)
        return smc_error_set(err, SMC_EPARSE, "%s:%d: %s has no value", s->path, line, key);
    int rc = sweep_setting(s, line, key, val, err);
    if (rc >= 0)
        return rc;
    if (s->naxes == MAX_AXES)
        return smc_error_set(err, SMC_ERANGE, "%s:%d: more than %d axes", s->path, line, MAX_AXES);
    smc_sweep_axis *ax = &s->axes[s->naxes];
    memset(ax, 0, sizeof *ax);
    ax->line = line;
    if (!(ax->info = lookup_key(s, line, key, err)))
        return err ? err->code : SMC_EKEY;
    if (ax->info->type == SMC_PT_STRING) /* an axis holds numbers (enum and bool keys as indices) */
        return smc_error_set(err, SMC_EINVAL, "%s:%d: %s is a text key and cannot be swept", s->path, line, key);
    for (size_t k = 0; k < s->naxes; k++)
        if (s->axes[k].info == ax->info)
            return smc_error_set(err, SMC_EINVAL, "%s:%d: %s swept twice (first on line %d)", s->path, line, key,
                                 s->axes[k].line);
    rc = smc_strdup(&spec[s->naxes], val, err, "sweep");
    if (rc)
        return rc;
    s->naxes++;
    return SMC_OK;
}

static int count_points(smc_sweep *s, smc_error *err)
{
    if (s->naxes == 0)
        return smc_error_set(err, SMC_EINVAL, "%s: no axis to sweep", s->path);
    if (s->mode == SMC_SWEEP_LHS)
        return s->npoints ? SMC_OK : smc_error_set(err, SMC_EINVAL, "%s: mode = lhs needs samples = N", s->path);
    size_t ref = 0; /* zip: the first axis of more than one value; the others that long, or constants */
    while (ref + 1 < s->naxes && s->axes[ref].n == 1)
        ref++;
    const smc_sweep_axis *zl = &s->axes[ref];
    double n = s->mode == SMC_SWEEP_ZIP ? (double)zl->n : 1;
    for (size_t k = 0; k < s->naxes; k++) {
        if (s->mode == SMC_SWEEP_ZIP && s->axes[k].n != zl->n && s->axes[k].n != 1)
            return smc_error_set(err, SMC_EINVAL,
                                 "%s:%d: zip needs equal lengths (or one value, a constant): %s has %zu values, "
                                 "%s.%s %zu", s->path, s->axes[k].line, s->axes[k].info->key, s->axes[k].n,
                                 zl->info->section, zl->info->key, zl->n);
        if (s->mode == SMC_SWEEP_FACTORIAL)
            n *= (double)s->axes[k].n;
    }
    if (n > MAX_POINTS)
        return smc_error_set(err, SMC_ERANGE, "%s: %.0f points, more than %d", s->path, n, MAX_POINTS);
    if (!(n >= 1))
        return smc_error_set(err, SMC_EINVAL, "%s: the sweep has no points", s->path);
    s->npoints = (size_t)n;
    return SMC_OK;
}

/* Latin hypercube: each axis' n strata visited once, in a random order. */
static int draw_lhs(smc_sweep *s, smc_error *err)
{
    size_t n = s->npoints, d = s->naxes;
    size_t *perm = NULL;
    gsl_rng *r = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&s->lhs, n * d, sizeof *s->lhs, err, "sweep"));
    SMC_TRY(smc_alloc(&perm, n, sizeof *perm, err, "sweep"));
    SMC_TRY(smc_alloc_check(r = gsl_rng_alloc(gsl_rng_mt19937), 1, gsl_rng_mt19937->size, err, "sweep"));
    gsl_rng_set(r, s->seed);
    for (size_t k = 0; k < d; k++) {
        const smc_sweep_axis *ax = &s->axes[k];
        if (ax->n == 1) { /* a constant draws nothing */
            for (size_t i = 0; i < n; i++)
                s->lhs[i * d + k] = ax->values[0];
            continue;
        }
        for (size_t i = 0; i < n; i++)
            perm[i] = i;
        for (size_t i = n; i > 1; i--) {
            size_t j = gsl_rng_uniform_int(r, i), t = perm[i - 1];
            perm[i - 1] = perm[j];
            perm[j] = t;
        }
        for (size_t i = 0; i < n; i++) {
            double v = ax->lo + (ax->hi - ax->lo) * (perm[i] + gsl_rng_uniform(r)) / n;
            s->lhs[i * d + k] = ax->info->type == SMC_PT_DOUBLE ? v : floor(v + 0.5);
        }
    }
done:
    free(perm);
    gsl_rng_free(r);
    return rc;
}

/* The settings first, then the axes: an axis is a list of values or an lhs
 * range depending on the mode, and "mode = lhs" may come after it (parsed in
 * file order, such an axis kept values the lhs draw never used: every point
 * had the value 0). */
static int read_file(smc_sweep *s, FILE *f, smc_error *err)
{
    char buf[LINE_LEN], *spec[MAX_AXES] = {NULL};
    int line = 0, in_sweep = 0, rc = SMC_OK;
    while (fgets(buf, sizeof buf, f)) {
        line++;
        SMC_CHECK(strchr(buf, '\n') || feof(f), err, SMC_EPARSE, "%s:%d: line longer than %d characters", s->path,
                  line, LINE_LEN - 2);
        SMC_TRY(parse_line(s, line, buf, &in_sweep, spec, err));
    }
    for (size_t k = 0; k < s->naxes; k++)
        SMC_TRY(parse_axis(s, &s->axes[k], spec[k], err));
    SMC_CHECK(s->base_path[0], err, SMC_EINVAL, "%s: [sweep] needs base = CONFIG", s->path);
done:
    for (size_t k = 0; k < MAX_AXES; k++)
        free(spec[k]);
    return rc;
}

/* A point whose parameter set does not validate runs as an invalid point;
 * a sweep with no valid point at all is refused before any work. */
static int check_points(const smc_sweep *s, smc_error *err)
{
    smc_params p;
    double in[MAX_AXES];
    smc_error first = {0, ""};
    for (size_t i = 0; i < s->npoints; i++)
        if (!smc_sweep_point(s, i, &p, in, i ? NULL : &first))
            return SMC_OK;
    return smc_error_set(err, first.code, "every point of the sweep is invalid; the first: %s", first.msg);
}

/* The --set assignments on the base (not on a swept key), then validated. */
static int apply_sets(smc_sweep *s, const char *const *sets, size_t nsets, smc_error *err)
{
    for (size_t i = 0; i < nsets; i++) {
        char key[128];
        snprintf(key, sizeof key, "%.*s", (int)strcspn(sets[i], "="), sets[i]);
        const smc_param_info *info = smc_param_find(smc_trim(key), NULL);
        for (size_t k = 0; info && k < s->naxes; k++)
            if (s->axes[k].info == info)
                return smc_error_set(err, SMC_EINVAL, "--set %s: %s is an axis of %s (line %d); a key is "
                                     "either swept or set", sets[i], key, s->path, s->axes[k].line);
        int rc = smc_config_apply_set(&s->base, sets[i], err);
        if (rc)
            return rc;
    }
    if (nsets && smc_config_finish(&s->base, err)) {
        smc_error e = *err;
        return smc_error_set(err, e.code, "%s with --set: %s", s->base_path, e.msg);
    }
    return SMC_OK;
}

int smc_sweep_load(const char *path, smc_sweep **out, smc_error *err)
{
    return smc_sweep_load_sets(path, NULL, 0, out, err);
}

int smc_sweep_load_sets(const char *path, const char *const *sets, size_t nsets, smc_sweep **out,
                        smc_error *err)
{
    smc_sweep *s = NULL;
    FILE *f = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&s, 1, sizeof *s, err, "sweep"));
    f = fopen(path, "r");
    SMC_CHECK(f, err, SMC_EIO, "%s: %s", path, strerror(errno));
    snprintf(s->path, sizeof s->path, "%s", path);
    s->seed = 1;
    SMC_TRY(smc_alloc(&s->axes, MAX_AXES, sizeof *s->axes, err, "sweep"));
    SMC_TRY(read_file(s, f, err));
    fclose(f);
    f = NULL;
    SMC_TRY(smc_config_load(s->base_path, &s->base, err));
    SMC_TRY(apply_sets(s, sets, nsets, err));
    s->periodic_tol_mm = s->base.cycles.periodic_tol_mm;
    SMC_TRY(count_points(s, err));
    if (s->mode == SMC_SWEEP_LHS)
        SMC_TRY(draw_lhs(s, err));
    SMC_TRY(check_points(s, err));
    *out = s;
    s = NULL;
done:
    if (f)
        fclose(f);
    smc_sweep_free(s);
    return rc;
}

void smc_sweep_free(smc_sweep *s)
{
    if (!s)
        return;
    for (size_t k = 0; s->axes && k < s->naxes; k++)
        free(s->axes[k].values);
    free(s->axes);
    free(s->lhs);
    free(s);
}

/* Axis k's value at point i. */
static double axis_at(const smc_sweep *s, size_t i, size_t k)
{
    if (s->mode == SMC_SWEEP_LHS)
        return s->lhs[i * s->naxes + k];
    if (s->mode == SMC_SWEEP_ZIP)
        return s->axes[k].values[s->axes[k].n == 1 ? 0 : i];
    size_t stride = 1; /* factorial: the last axis varies fastest */
    for (size_t j = k + 1; j < s->naxes; j++)
        stride *= s->axes[j].n;
    return s->axes[k].values[(i / stride) % s->axes[k].n];
}

int smc_sweep_point(const smc_sweep *s, size_t i, smc_params *p, double *inputs, smc_error *err)
{
    *p = s->base;
    for (size_t k = 0; k < s->naxes; k++) {
        const smc_param_info *info = s->axes[k].info;
        double v = axis_at(s, i, k);
        char *field = (char *)p + info->offset;
        inputs[k] = v;
        if (info->type == SMC_PT_DOUBLE)
            *(double *)field = v;
        else
            *(int *)field = (int)v;
    }
    smc_error e;
    int rc = smc_params_validate(p, &e);
    if (rc && err) {
        /* name the line of the (first) swept key the message is about, and
         * every swept value of the point */
        char vals[400] = "";
        size_t used = 0;
        int line = s->naxes ? s->axes[0].line : 0, found = 0;
        for (size_t k = 0; k < s->naxes; k++) {
            char full[160], v[64];
            snprintf(full, sizeof full, "%s.%s", s->axes[k].info->section, s->axes[k].info->key);
            if (!found && strstr(e.msg, full)) {
                line = s->axes[k].line;
                found = 1;
            }
            smc_param_get_text(p, s->axes[k].info, v, sizeof v);
            if (used < sizeof vals) {
                int w = snprintf(vals + used, sizeof vals - used, "%s%s = %s", k ? ", " : "", full, v);
                used += w > 0 ? (size_t)w : 0;
            }
        }
        smc_error_set(err, rc, "%s:%d: point %zu (%s): %s", s->path, line, i, vals, e.msg);
    }
    return rc;
}

double smc_sma_volume_ratio(const smc_params *p)
{
    double d = p->sma.wire_diameter_mm;
    double aw = p->sma.wire_shape == SMC_WIRE_ROUND ? 3.14159265358979323846 * d * d / 4 : d * d;
    return p->sma.wire_count * aw / (p->geometry.width_mm * p->geometry.thickness_mm);
}

/* The limit cycle of a point that has none (it failed). */
static void no_limit_cycle(smc_cycle_diag *d)
{
    d->max_mm = d->settled_mm = d->wire_T_min_C = d->wire_T_max_C = d->xi_min = d->xi_max = NAN;
    d->complete = -1;
}

/* The last cycle of mt. */
static void limit_cycle(const smc_metrics *mt, smc_cycle_diag *d)
{
    int c = mt->cycles - 1;
    smc_cycle_diag v = {mt->cycle_max_mm[c], mt->cycle_settled_mm[c], mt->cycle_wire_T_min_C[c],
                        mt->cycle_wire_T_max_C[c], mt->cycle_xi_min[c], mt->cycle_xi_max[c], mt->cycle_complete[c]};
    *d = v;
}

void smc_point_evaluate(const smc_params *p, double periodic_tol_mm, smc_point_result *r)
{
    smc_error e = {0, ""};
    smc_result *res = NULL;
    smc_sim_opts o = smc_sim_opts_default();
    o.periodic_tol_mm = periodic_tol_mm;
    memset(r, 0, sizeof *r);
    int rc = smc_simulate(p, &o, &res, &e);
    r->status = rc;
    if (rc) {
        snprintf(r->error, sizeof r->error, "%.250s", e.msg);
        r->max_mm = r->settled_mm = r->stroke_mm = r->limit_stroke_mm = NAN;
        no_limit_cycle(&r->limit);
    } else {
        const smc_metrics *mt = &res->metrics;
        r->max_mm = mt->max_deflection_mm;
        r->settled_mm = mt->settled_deflection_mm;
        r->stroke_mm = mt->cycle_stroke_mm[0];
        r->limit_stroke_mm = mt->limit_stroke_mm;
        r->periodic_from_cycle = mt->periodic_from_cycle;
        limit_cycle(mt, &r->limit);
        r->wall_s = res->trajectory->stats.wall_s;
    }
    smc_result_free(res);
}

void smc_sweep_point_evaluate(const smc_sweep *s, size_t i, smc_point_result *r)
{
    smc_params p;
    double in[MAX_AXES];
    smc_error e;
    if (smc_sweep_point(s, i, &p, in, NULL)) {
        memset(r, 0, sizeof *r);
        r->status = -smc_params_validate(&p, &e); /* invalid: the set cannot run; its values are the row's */
        snprintf(r->error, sizeof r->error, "%.250s", e.msg);
        r->max_mm = r->settled_mm = r->stroke_mm = r->limit_stroke_mm = NAN;
        no_limit_cycle(&r->limit);
        return;
    }
    smc_point_evaluate(&p, s->periodic_tol_mm, r);
}

const char *smc_point_status_name(const smc_point_result *r)
{
    return r->status < 0 ? "invalid" : r->status ? "failed" : "ok";
}
