/* Atomic output files, mkdir -p and a numeric CSV table reader. */
#include "smc/io.h"
#include "util/io_impl.h"
#include "util/internal.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <signal.h>
#include <fcntl.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>

/* ---- atomic files ------------------------------------------------------ */

struct smc_atomic_file {
    char *path; /* destination */
    char *tmp;  /* temporary file in the same directory (rename is atomic there) */
    FILE *fp;
};

static void atomic_free(smc_atomic_file *af)
{
    if (!af)
        return;
    free(af->path);
    free(af->tmp);
    free(af);
}

/* Remove the temporary files of path ("path.tmp.PID.XXXXXX") that a process
 * killed before its commit left behind: those whose PID no longer exists.
 * A live writer's file (or a PID reused since) is left alone. */
static void remove_stale(const char *path)
{
    const char *slash = strrchr(path, '/');
    const char *base = slash ? slash + 1 : path;
    size_t bl = strlen(base), dl = slash ? (size_t)(slash - path) : 0;
    char dir[4096], full[4096 + 256];
    if (dl >= sizeof dir)
        return;
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else if (slash == path)
        snprintf(dir, sizeof dir, "/");
    else
        snprintf(dir, sizeof dir, "%.*s", (int)dl, path);
    DIR *d = opendir(dir);
    struct dirent *e;
    if (!d)
        return;
    while ((e = readdir(d))) {
        const char *n = e->d_name;
        if (strncmp(n, base, bl) || strncmp(n + bl, ".tmp.", 5))
            continue;
        char *end;
        long pid = strtol(n + bl + 5, &end, 10);
        if (end == n + bl + 5 || *end != '.' || strlen(end) != 7 || pid <= 0 || (pid_t)pid == getpid())
            continue;
        if (kill((pid_t)pid, 0) == 0 || errno != ESRCH)
            continue;
        if (snprintf(full, sizeof full, "%s/%s", dir, n) < (int)sizeof full)
            unlink(full);
    }
    closedir(d);
}

/* Create a->tmp (a tl-byte buffer) as path's temporary and open it as a->fp. */
static int open_tmp(smc_atomic_file *a, const char *path, size_t tl, smc_error *err)
{
    snprintf(a->tmp, tl, "%s.tmp.%ld.XXXXXX", path, (long)getpid());
    int fd = mkstemp(a->tmp);
    if (fd < 0)
        return smc_error_set(err, SMC_EIO, "cannot create '%s': %s", path, strerror(errno));
    /* mkstemp makes 0600; outputs are ordinary files others may read. */
    if (fchmod(fd, 0644) == 0 && (a->fp = fdopen(fd, "w")))
        return SMC_OK;
    int e = errno;
    close(fd);
    unlink(a->tmp);
    return smc_error_set(err, SMC_EIO, "cannot create '%s': %s", path, strerror(e));
}

int smc_atomic_open(const char *path, smc_atomic_file **af, FILE **fp, smc_error *err)
{
    smc_atomic_file *a = NULL;
    size_t tl = strlen(path) + 40;
    int rc = SMC_OK;
    *af = NULL;
    *fp = NULL;
    SMC_TRY(smc_alloc(&a, 1, sizeof *a, err, path));
    SMC_TRY(smc_strdup(&a->path, path, err, path));
    SMC_TRY(smc_alloc(&a->tmp, tl, 1, err, path));
    remove_stale(path);
    SMC_TRY(open_tmp(a, path, tl, err));
    *af = a;
    *fp = a->fp;
    a = NULL;
done:
    atomic_free(a);
    return rc;
}

int smc_atomic_commit(smc_atomic_file *af, smc_error *err)
{
    int e = 0;
    if (fflush(af->fp) != 0 || ferror(af->fp) || fsync(fileno(af->fp)) != 0)
        e = errno ? errno : EIO;
    if (fclose(af->fp) != 0 && !e)
        e = errno;
    if (!e && rename(af->tmp, af->path) != 0)
        e = errno;
    if (e)
        unlink(af->tmp);
    int rc = e ? smc_error_set(err, SMC_EIO, "cannot write '%s': %s", af->path, strerror(e)) : SMC_OK;
    atomic_free(af);
    return rc;
}

int smc_atomic_sync(smc_atomic_file *af, smc_error *err)
{
    if (fflush(af->fp) != 0 || ferror(af->fp) || fsync(fileno(af->fp)) != 0)
        return smc_error_set(err, SMC_EIO, "cannot write '%s': %s", af->path, strerror(errno ? errno : EIO));
    return SMC_OK;
}

void smc_atomic_abort(smc_atomic_file *af)
{
    if (!af)
        return;
    fclose(af->fp);
    unlink(af->tmp);
    atomic_free(af);
}

/* ---- directories ------------------------------------------------------- */

static int mkdir_one(const char *dir, const char *whole, smc_error *err)
{
    struct stat st;
    if (mkdir(dir, 0777) == 0)
        return SMC_OK;
    int e = errno;
    if (e == EEXIST && stat(dir, &st) == 0 && S_ISDIR(st.st_mode))
        return SMC_OK;
    return smc_error_set(err, SMC_EIO, "cannot create directory '%s' (for '%s'): %s", dir, whole,
                         e == EEXIST ? "exists and is not a directory" : strerror(e));
}

int smc_mkdir_p(const char *dir, smc_error *err)
{
    if (!dir[0])
        return smc_error_set(err, SMC_EINVAL, "empty directory name");
    char *buf = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_strdup(&buf, dir, err, dir));
    for (char *s = buf + 1; *s; s++)
        if (*s == '/' && s[-1] != '/') {
            *s = '\0';
            SMC_TRY(mkdir_one(buf, dir, err));
            *s = '/';
        }
    SMC_TRY(mkdir_one(buf, dir, err));
done:
    free(buf);
    return rc;
}

/* ---- CSV tables -------------------------------------------------------- */

struct smc_table {
    size_t nrows, ncols, cap;
    char **names;
    double **cols;
    int *lines;      /* source line of each row */
    int header_line; /* source line of the header */
};

void smc_table_free(smc_table *t)
{
    if (!t)
        return;
    for (size_t j = 0; j < t->ncols; j++) {
        free(t->names[j]);
        free(t->cols[j]);
    }
    free(t->names);
    free(t->cols);
    free(t->lines);
    free(t);
}

/* Index of column name, or ncols (also usable before any row is stored). */
static size_t col_index(const smc_table *t, const char *name)
{
    size_t j = 0;
    while (j < t->ncols && strcmp(t->names[j], name))
        j++;
    return j;
}

const double *smc_table_col(const smc_table *t, const char *name)
{
    size_t j = col_index(t, name);
    return j < t->ncols ? t->cols[j] : NULL;
}

size_t smc_table_rows(const smc_table *t) { return t->nrows; }
int smc_table_line(const smc_table *t, size_t row) { return row < t->nrows ? t->lines[row] : 0; }
int smc_table_header_line(const smc_table *t) { return t->header_line; }
size_t smc_table_ncols(const smc_table *t) { return t->ncols; }

const char *smc_table_col_name(const smc_table *t, size_t i)
{
    return i < t->ncols ? t->names[i] : NULL;
}

typedef struct csv_reader {
    const char *path;
    FILE *f;
    char *buf;
    size_t cap;
    int lineno;
} csv_reader;

/* Next line that is neither blank nor a '#' comment, end of line stripped. */
static char *next_line(csv_reader *r)
{
    while (getline(&r->buf, &r->cap, r->f) >= 0) {
        r->lineno++;
        r->buf[strcspn(r->buf, "\r\n")] = '\0';
        const char *s = r->buf + strspn(r->buf, " \t");
        if (*s && *s != '#')
            return r->buf;
    }
    return NULL;
}

char *smc_trim(char *s)
{
    while (isspace((unsigned char)*s))
        s++;
    size_t l = strlen(s);
    while (l && isspace((unsigned char)s[l - 1]))
        s[--l] = '\0';
    return s;
}

/* Split line in place at commas into at most max trimmed fields; returns
 * the number of fields present (which may exceed max). */
static size_t split(char *line, char **fields, size_t max)
{
    size_t n = 0;
    for (char *s = line;; s++) {
        char *comma = strchr(s, ',');
        if (comma)
            *comma = '\0';
        if (n < max)
            fields[n] = smc_trim(s);
        n++;
        if (!comma)
            return n;
        s = comma;
    }
}

static size_t count_fields(const char *line)
{
    size_t n = 1;
    for (; *line; line++)
        n += *line == ',';
    return n;
}

/* Header names, unquoted, must be non-empty and distinct. */
static int read_header(csv_reader *r, smc_table *t, smc_error *err)
{
    char *line = next_line(r);
    if (!line)
        return smc_error_set(err, SMC_EPARSE, "%s: no header line", r->path);
    t->ncols = 0;
    t->header_line = r->lineno;
    size_t n = count_fields(line);
    char **f = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&f, n, sizeof *f, err, r->path));
    SMC_TRY(smc_alloc(&t->names, n, sizeof *t->names, err, r->path));
    SMC_TRY(smc_alloc(&t->cols, n, sizeof *t->cols, err, r->path));
    split(line, f, n);
    for (size_t j = 0; j < n; j++) {
        size_t l = strlen(f[j]);
        if (l >= 2 && f[j][0] == '"' && f[j][l - 1] == '"') {
            f[j][l - 1] = '\0';
            f[j]++;
        }
        SMC_CHECK(f[j][0], err, SMC_EPARSE, "%s:%d: column %zu has no name", r->path, r->lineno, j + 1);
        SMC_CHECK(col_index(t, f[j]) == t->ncols, err, SMC_EPARSE, "%s:%d: column '%s' appears twice", r->path,
                  r->lineno, f[j]);
        SMC_TRY(smc_strdup(&t->names[j], f[j], err, r->path));
        t->ncols++;
    }
done:
    free(f);
    return rc;
}

static int check_required(const csv_reader *r, const smc_table *t, const char *const *req,
                          size_t nreq, smc_error *err)
{
    for (size_t i = 0; i < nreq; i++) {
        if (col_index(t, req[i]) < t->ncols)
            continue;
        char have[512] = "";
        size_t used = 0;
        for (size_t j = 0; j < t->ncols && used < sizeof have; j++) {
            int k = snprintf(have + used, sizeof have - used, "%s%s", j ? "," : "", t->names[j]);
            used += k > 0 ? (size_t)k : 0;
        }
        return smc_error_set(err, SMC_EPARSE, "%s:%d: missing column '%s' (header: %s)", r->path,
                             r->lineno, req[i], have);
    }
    return SMC_OK;
}

static int grow(smc_table *t, const char *path, smc_error *err)
{
    size_t cap = t->cap ? 2 * t->cap : 64;
    int rc = SMC_OK;
    for (size_t j = 0; j < t->ncols; j++)
        SMC_TRY(smc_realloc(&t->cols[j], cap, sizeof *t->cols[j], err, path));
    SMC_TRY(smc_realloc(&t->lines, cap, sizeof *t->lines, err, path));
    t->cap = cap;
done:
    return rc;
}

static int parse_row(const csv_reader *r, smc_table *t, char *line, char **f, smc_error *err)
{
    size_t n = split(line, f, t->ncols);
    if (n != t->ncols)
        return smc_error_set(err, SMC_EPARSE, "%s:%d: %zu fields, the header has %zu", r->path,
                             r->lineno, n, t->ncols);
    if (t->nrows == t->cap && grow(t, r->path, err))
        return SMC_ENOMEM;
    for (size_t j = 0; j < n; j++) {
        char *end;
        double v = strtod(f[j], &end);
        if (end == f[j] || *end || !isfinite(v))
            return smc_error_set(err, SMC_EPARSE, "%s:%d: column '%s' (column %zu): '%s' is not %s",
                                 r->path, r->lineno, t->names[j], j + 1, f[j],
                                 end == f[j] || *end ? "a number" : "a finite number");
        t->cols[j][t->nrows] = v;
    }
    t->lines[t->nrows] = r->lineno;
    t->nrows++;
    return SMC_OK;
}

static int read_table(csv_reader *r, const char *const *req, size_t nreq, smc_table *t,
                      smc_error *err)
{
    char **f = NULL, *line;
    int rc = SMC_OK;
    SMC_TRY(read_header(r, t, err));
    SMC_TRY(check_required(r, t, req, nreq, err));
    SMC_TRY(smc_alloc(&f, t->ncols, sizeof *f, err, r->path));
    while ((line = next_line(r)))
        SMC_TRY(parse_row(r, t, line, f, err));
    SMC_CHECK(!ferror(r->f), err, SMC_EIO, "%s: read error", r->path);
    SMC_CHECK(t->nrows > 0, err, SMC_EPARSE, "%s: no data rows", r->path);
done:
    free(f);
    return rc;
}

int smc_csv_read(const char *path, const char *const *required_cols, size_t ncols,
                 smc_table **out, smc_error *err)
{
    csv_reader r = {path, fopen(path, "r"), NULL, 0, 0};
    *out = NULL;
    if (!r.f)
        return smc_error_set(err, SMC_EIO, "cannot open '%s': %s", path, strerror(errno));
    smc_table *t = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&t, 1, sizeof *t, err, path));
    SMC_TRY(read_table(&r, required_cols, ncols, t, err));
    *out = t;
    t = NULL;
done:
    fclose(r.f);
    free(r.buf);
    smc_table_free(t);
    return rc;
}

void smc_json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; s && *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            fprintf(f, "\\%c", c);
        else if (c == '\n' || c == '\t')
            fprintf(f, "\\%c", c == '\n' ? 'n' : 't');
        else if (c < 0x20)
            fprintf(f, "\\u%04x", c);
        else
            fputc(c, f);
    }
    fputc('"', f);
}

void smc_json_string_array(FILE *f, const char *const *v, size_t n)
{
    fputc('[', f);
    for (size_t i = 0; i < n; i++) {
        fputs(i ? ", " : "", f);
        smc_json_string(f, v[i]);
    }
    fputc(']', f);
}

void smc_json_trace(FILE *f, const smc_trace *t)
{
    fputs(",\n  \"command_line\": ", f);
    smc_json_string_array(f, t->argv, t->argc);
    fputs(",\n  \"overrides\": ", f);
    smc_json_string_array(f, t->sets, t->nsets);
    fputs(",\n  \"working_directory\": ", f);
    smc_json_string(f, t->cwd);
}

void smc_json_number_g(FILE *f, double v, int digits)
{
    if (isfinite(v))
        fprintf(f, "%.*g", digits, v);
    else
        fputs("null", f); /* JSON has no NaN */
}

void smc_json_number(FILE *f, double v)
{
    smc_json_number_g(f, v, 10);
}

void smc_json_numbers(FILE *f, const char *sep, const smc_json_num *m, size_t n, int digits)
{
    for (size_t i = 0; i < n; i++) {
        fprintf(f, "%s\"%s\": ", sep, m[i].key);
        smc_json_number_g(f, m[i].v, digits);
    }
}
