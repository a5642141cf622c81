/* Ranking the rows of a sweep.csv: the best rows by one column, among the
 * rows of status ok that pass "COLUMN OP NUMBER and ..." (see smc/sweep.h). */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "smc/config.h"
#include "util/config_impl.h"
#include "smc/io.h"
#include "util/io_impl.h"
#include "smc/sweep.h"
#include "studies/sweep_impl.h"
#include "util/internal.h"

#define MAX_COLS 256
#define MAX_CLAUSES 16
#define DEFAULT_TOP 5

enum { OP_LT, OP_LE, OP_GT, OP_GE, OP_EQ, OP_NE };

typedef struct {
    size_t col;
    int op;
    double v;
} clause;

/* What o asks for, resolved against a header. */
typedef struct {
    clause c[MAX_CLAUSES];
    size_t nc;
    long best; /* column, -1: point order */
    int ascending;
    size_t top;
} query;

/* Split one CSV line in place into fields (a field may be quoted, "" is a
 * quote inside one); returns the number of fields, or -1 past max. */
static int split_fields(char *line, char **field, int max)
{
    int n = 0;
    char *r = line;
    line[strcspn(line, "\r\n")] = '\0';
    for (;;) {
        if (n == max)
            return -1;
        char *w = r;
        field[n++] = w;
        int quoted = *r == '"';
        r += quoted;
        for (; *r && (quoted || *r != ','); r++) {
            if (quoted && *r == '"') {
                if (r[1] != '"') {
                    quoted = 0;
                    continue;
                }
                r++;
            }
            *w++ = *r;
        }
        int more = *r == ',';
        *w = '\0';
        if (!more)
            return n;
        r++;
    }
}

/* Index of the header name, or an error naming the nearest one. */
static int find_column(char *const *names, size_t n, const char *what, const char *name, const char *path,
                       size_t *col, smc_error *err)
{
    for (size_t k = 0; k < n; k++)
        if (!strcmp(names[k], name)) {
            *col = k;
            return SMC_OK;
        }
    int k = smc_config_nearest(name, (const char *const *)names, n);
    if (k >= 0)
        return smc_error_set(err, SMC_EKEY, "%s: unknown column '%s' in %s; did you mean '%s'?", what, name, path,
                             names[k]);
    char all[600] = "";
    for (size_t j = 0, used = 0; j < n && used < sizeof all; j++) {
        int w = snprintf(all + used, sizeof all - used, "%s%s", j ? ", " : "", names[j]);
        used += w > 0 ? (size_t)w : 0;
    }
    return smc_error_set(err, SMC_EKEY, "%s: unknown column '%s' in %s; the columns: %s", what, name, path, all);
}

/* "COLUMN OP NUMBER" into c. */
static int parse_clause(char *text, char *const *names, size_t n, const char *path, clause *c, smc_error *err)
{
    static const char *const ops[] = {"<=", ">=", "==", "!=", "<", ">"};
    static const int codes[] = {OP_LE, OP_GE, OP_EQ, OP_NE, OP_LT, OP_GT};
    char where[160];
    snprintf(where, sizeof where, "where '%.120s'", smc_trim(text));
    size_t at = strcspn(text, "<>=!");
    int k = 0;
    while (text[at] && k < 6 && strncmp(text + at, ops[k], strlen(ops[k])))
        k++;
    if (!text[at] || k == 6)
        return smc_error_set(err, SMC_EPARSE, "%s: not COLUMN OP NUMBER (OP one of < <= > >= == !=)", where);
    char *num = text + at + strlen(ops[k]), *end;
    text[at] = '\0';
    c->op = codes[k];
    errno = 0;
    c->v = strtod(smc_trim(num), &end);
    if (end == smc_trim(num) || *smc_trim(end) || errno || !isfinite(c->v))
        return smc_error_set(err, SMC_EPARSE, "%s: '%s' is not a number", where, smc_trim(num));
    return find_column(names, n, where, smc_trim(text), path, &c->col, err);
}

/* The where clauses, split at the word "and". */
static int parse_where(const char *where, char *const *names, size_t n, const char *path, query *q,
                       smc_error *err)
{
    char buf[1024];
    if (!where || !*where)
        return SMC_OK;
    if (snprintf(buf, sizeof buf, "%s", where) >= (int)sizeof buf)
        return smc_error_set(err, SMC_ERANGE, "where: longer than %zu characters", sizeof buf - 1);
    for (char *c = buf; c;) {
        char *and = strstr(c, " and ");
        if (and)
            *and = '\0';
        if (q->nc == MAX_CLAUSES)
            return smc_error_set(err, SMC_ERANGE, "where: more than %d clauses", MAX_CLAUSES);
        int rc = parse_clause(c, names, n, path, &q->c[q->nc++], err);
        if (rc)
            return rc;
        c = and ? and + 5 : NULL;
    }
    return SMC_OK;
}

/* o against a header of n names (path: the file, for messages). */
static int make_query(const smc_sweep_best_opts *o, char *const *names, size_t n, const char *path, query *q,
                      smc_error *err)
{
    memset(q, 0, sizeof *q);
    q->best = -1;
    q->top = o->top ? o->top : DEFAULT_TOP;
    if (o->best && *o->best) {
        size_t col = 0;
        q->ascending = o->best[0] == '-';
        int rc = find_column(names, n, "best", o->best + q->ascending, path, &col, err);
        if (rc)
            return rc;
        q->best = (long)col;
    }
    return parse_where(o->where, names, n, path, q, err);
}

static int holds(const clause *c, double x)
{
    switch (c->op) {
    case OP_LT: return x < c->v;
    case OP_LE: return x <= c->v;
    case OP_GT: return x > c->v;
    case OP_GE: return x >= c->v;
    case OP_EQ: return x == c->v;
    default: return !isnan(x) && x != c->v; /* a cell that is not a number passes none */
    }
}

/* ---- the file -------------------------------------------------------- */

typedef struct {
    char *text;      /* the whole file */
    char **line;     /* data lines, verbatim (nrows) */
    double *cell;    /* nrows x ncols, NAN where not a number */
    unsigned char *ok;
    size_t nrows, ncols;
    char *names[MAX_COLS];
    char *header;    /* the header line, verbatim */
    char *hbuf;      /* its split copy (names point into it) */
} table;

static void table_clear(table *t)
{
    for (size_t i = 0; t->line && i < t->nrows; i++)
        free(t->line[i]);
    free(t->line);
    free(t->cell);
    free(t->ok);
    free(t->hbuf);
    free(t->text);
}

static double number(const char *s)
{
    char *end;
    double v = strtod(s, &end);
    return *s && !*end ? v : NAN;
}

/* One data line (file line ln) into row i. */
static int table_row(table *t, char *text, size_t i, size_t status, const char *path, int ln, smc_error *err)
{
    char *f[MAX_COLS];
    int rc = smc_strdup(&t->line[i], text, err, "sweep best");
    if (rc)
        return rc;
    int n = split_fields(text, f, MAX_COLS);
    if (n != (int)t->ncols)
        return smc_error_set(err, SMC_EPARSE, "%s:%d: %d fields, the header has %zu", path, ln, n, t->ncols);
    for (size_t k = 0; k < t->ncols; k++)
        t->cell[i * t->ncols + k] = number(f[k]);
    t->ok[i] = !strcmp(f[status], "ok");
    return SMC_OK;
}

static int table_header(table *t, char *line, const char *path, size_t *status, smc_error *err)
{
    t->header = line;
    int rc = smc_strdup(&t->hbuf, line, err, "sweep best");
    if (rc)
        return rc;
    int n = split_fields(t->hbuf, t->names, MAX_COLS);
    if (n < 0)
        return smc_error_set(err, SMC_EPARSE, "%s:1: more than %d columns", path, MAX_COLS);
    t->ncols = (size_t)n;
    for (size_t k = 0; k < t->ncols; k++)
        if (!strcmp(t->names[k], "status")) {
            *status = k;
            return SMC_OK;
        }
    return smc_error_set(err, SMC_EPARSE, "%s:1: not a sweep.csv: the header has no status column", path);
}

static int slurp(const char *path, char **text, smc_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return smc_error_set(err, SMC_EIO, "%s: %s", path, strerror(errno));
    size_t cap = 4096, n = 0, got;
    char *b = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&b, cap, 1, err, path));
    while ((got = fread(b + n, 1, cap - n - 1, f)) > 0)
        if ((n += got) + 1 == cap) {
            cap *= 2;
            SMC_TRY(smc_realloc(&b, cap, 1, err, path));
        }
    SMC_CHECK(!ferror(f), err, SMC_EIO, "%s: read failed", path);
    b[n] = '\0';
    *text = b;
    b = NULL;
done:
    fclose(f);
    free(b);
    return rc;
}

/* The next line of *at, cut off in place (NULL at the end); *ln counts. */
static char *next_line(char **at, int *ln)
{
    char *l = *at;
    if (!l || !*l)
        return NULL;
    char *nl = strchr(l, '\n');
    *at = nl ? nl + 1 : NULL;
    if (nl)
        *nl = '\0';
    ++*ln;
    return l;
}

static int table_read(const char *path, table *t, smc_error *err)
{
    size_t status = 0, cap = 1;
    int ln = 0, rc = SMC_OK;
    char *at, *l;
    memset(t, 0, sizeof *t);
    SMC_TRY(slurp(path, &t->text, err));
    for (const char *c = t->text; *c; c++)
        cap += *c == '\n';
    at = t->text;
    l = next_line(&at, &ln);
    SMC_CHECK(l, err, SMC_EPARSE, "%s: empty file", path);
    SMC_TRY(table_header(t, l, path, &status, err));
    SMC_TRY(smc_alloc(&t->line, cap, sizeof *t->line, err, "sweep best"));
    SMC_TRY(smc_alloc(&t->cell, cap * t->ncols, sizeof *t->cell, err, "sweep best"));
    SMC_TRY(smc_alloc(&t->ok, cap, sizeof *t->ok, err, "sweep best"));
    while ((l = next_line(&at, &ln)))
        if (*l && *l != '\r')
            SMC_TRY(table_row(t, l, t->nrows++, status, path, ln, err));
done:
    return rc;
}

/* ---- ranking --------------------------------------------------------- */

typedef struct {
    double key;
    size_t row;
} ranked;

static int by_key(const void *a, const void *b)
{
    const ranked *x = a, *y = b;
    if (x->key != y->key)
        return x->key < y->key ? -1 : 1;
    return x->row < y->row ? -1 : x->row > y->row;
}

/* Rows of status ok passing every clause, in rank order, into r (*n). */
static void select_rows(const table *t, const query *q, ranked *r, size_t *n, smc_sweep_best_stats *st)
{
    *n = 0;
    for (size_t i = 0; i < t->nrows; i++) {
        const double *c = t->cell + i * t->ncols;
        int pass = t->ok[i];
        st->ok += pass;
        for (size_t k = 0; pass && k < q->nc; k++)
            pass = holds(&q->c[k], c[q->c[k].col]);
        double key = q->best < 0 ? (double)i : c[q->best];
        st->matched += pass;
        if (pass && isfinite(key))
            r[(*n)++] = (ranked){q->ascending || q->best < 0 ? key : -key, i};
    }
    qsort(r, *n, sizeof *r, by_key);
}

int smc_sweep_best(const char *path, const smc_sweep_best_opts *o, FILE *out, smc_sweep_best_stats *st,
                   smc_error *err)
{
    table t;
    query q;
    ranked *r = NULL;
    size_t n = 0;
    int rc = SMC_OK;
    memset(st, 0, sizeof *st);
    SMC_TRY(table_read(path, &t, err)); /* t is freeable even when this fails */
    SMC_TRY(make_query(o, t.names, t.ncols, path, &q, err));
    SMC_TRY(smc_alloc(&r, t.nrows + 1, sizeof *r, err, "sweep best"));
    select_rows(&t, &q, r, &n, st);
    st->rows = t.nrows;
    fprintf(out, "%s\n", t.header);
    for (; st->shown < n && st->shown < q.top; st->shown++)
        fprintf(out, "%s\n", t.line[r[st->shown].row]);
done:
    free(r);
    table_clear(&t);
    return rc;
}

int smc_sweep_best_check(const smc_sweep *s, const smc_sweep_best_opts *o, smc_error *err)
{
    char *text = NULL, *names[MAX_COLS];
    size_t len;
    query q;
    int rc = SMC_OK;
    FILE *f = open_memstream(&text, &len);
    SMC_TRY(smc_alloc_check(f, 1, sizeof *f, err, "sweep best"));
    smc_sweep_csv_header(s, f);
    SMC_TRY(smc_alloc_check(fclose(f) ? NULL : text, 1, len, err, "sweep best"));
    int n = split_fields(text, names, MAX_COLS);
    SMC_CHECK(n >= 0, err, SMC_ERANGE, "sweep: more than %d columns", MAX_COLS);
    SMC_TRY(make_query(o, names, (size_t)n, "the sweep's sweep.csv", &q, err));
done:
    free(text);
    return rc;
}

smc_sweep_best_opts smc_sweep_best_opts_default(void)
{
    return (smc_sweep_best_opts){.best = NULL, .where = NULL, .top = DEFAULT_TOP};
}
