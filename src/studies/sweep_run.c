/* Sweep execution: journal of finished points, the points on the library's
 * thread pool (util/pool.h), sweep.csv. */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "smc/config.h"
#include "smc/io.h"
#include "util/io_impl.h"
#include "smc/sweep.h"
#include "studies/sweep_impl.h"
#include "util/internal.h"
#include "util/pool.h"

#define MAX_AXES SMC_SWEEP_MAX_AXES

struct smc_sweep_journal {
    FILE *f;
    char path[SMC_PATH_LEN + 32];
};

static void fnv(uint64_t *h, const char *s)
{
    for (; *s; s++)
        *h = (*h ^ (unsigned char)*s) * 1099511628211ULL;
}

/* Identity of a sweep: the base parameter set and every point's inputs. */
static uint64_t sweep_hash(const smc_sweep *s)
{
    uint64_t h = 1469598103934665603ULL;
    size_t n;
    const smc_param_info *tab = smc_param_table(&n);
    char buf[SMC_PATH_LEN + 64];
    for (size_t k = 0; k < n; k++) {
        smc_param_get_text(&s->base, &tab[k], buf, sizeof buf);
        fnv(&h, buf);
    }
    smc_params p;
    double in[MAX_AXES];
    for (size_t i = 0; i < s->npoints; i++) {
        smc_sweep_point(s, i, &p, in, NULL);
        for (size_t k = 0; k < s->naxes; k++) {
            snprintf(buf, sizeof buf, "%s.%s=%.17g;", s->axes[k].info->section, s->axes[k].info->key, in[k]);
            fnv(&h, buf);
        }
    }
    return h;
}

/* One journal row: i,status,max,settled,stroke,limit,periodic, the limit
 * cycle's max,settled,wire_T_min,wire_T_max,xi_min,xi_max,complete, error */
enum { ROW_FIELDS = 15 };

static int parse_row(char *line, size_t npoints, size_t *i, smc_point_result *r)
{
    char *f[ROW_FIELDS], *save = NULL;
    int n = 0;
    /* the last field, the error text, runs to the end of the line */
    for (char *t = strtok_r(line, ",", &save); t && n < ROW_FIELDS;
         t = strtok_r(NULL, n == ROW_FIELDS - 1 ? "\n" : ",", &save))
        f[n++] = t;
    if (n < ROW_FIELDS - 1)
        return -1;
    char *end;
    unsigned long long v = strtoull(f[0], &end, 10);
    if (*end || v >= npoints)
        return -1;
    memset(r, 0, sizeof *r);
    *i = (size_t)v;
    r->status = atoi(f[1]);
    r->max_mm = strtod(f[2], NULL);
    r->settled_mm = strtod(f[3], NULL);
    r->stroke_mm = strtod(f[4], NULL);
    r->limit_stroke_mm = strtod(f[5], NULL);
    r->periodic_from_cycle = atoi(f[6]);
    double *lim[6] = {&r->limit.max_mm, &r->limit.settled_mm, &r->limit.wire_T_min_C, &r->limit.wire_T_max_C,
                      &r->limit.xi_min, &r->limit.xi_max};
    for (int k = 0; k < 6; k++)
        *lim[k] = strtod(f[7 + k], NULL);
    r->limit.complete = atoi(f[13]);
    snprintf(r->error, sizeof r->error, "%s", n > ROW_FIELDS - 1 ? f[ROW_FIELDS - 1] : "");
    return 0;
}

/* Read complete rows; a torn last row (kill -9 mid-write) is cut off. */
static int journal_load(struct smc_sweep_journal *j, const smc_sweep *s, uint64_t h,
                        smc_point_result *res, unsigned char *done, smc_error *err)
{
    char line[1024], want[96];
    long good = 0;
    snprintf(want, sizeof want, "# smc sweep journal v2 %016llx %zu\n", (unsigned long long)h, s->npoints);
    if (!fgets(line, sizeof line, j->f))
        return SMC_OK; /* empty: new journal */
    if (!strncmp(line, "# smc sweep journal v1 ", 23))
        return smc_error_set(err, SMC_EINVAL, "%s was written by an older smc (journal v1: no limit-cycle "
                             "diagnostics); remove it to compute the sweep again, or choose another --out", j->path);
    if (strcmp(line, want))
        return smc_error_set(err, SMC_EINVAL, "%s belongs to another sweep (different base or axes); "
                             "remove it or choose another --out", j->path);
    good = ftell(j->f);
    while (fgets(line, sizeof line, j->f)) {
        size_t i;
        smc_point_result r;
        if (!strchr(line, '\n') || parse_row(line, s->npoints, &i, &r))
            break;
        res[i] = r;
        done[i] = 1;
        good = ftell(j->f);
    }
    if (fflush(j->f) || ftruncate(fileno(j->f), good) || fseek(j->f, good, SEEK_SET))
        return smc_error_set(err, SMC_EIO, "%s: %s", j->path, strerror(errno));
    return SMC_OK;
}

int smc_sweep_journal_open(const smc_sweep *s, const char *dir, smc_point_result *res,
                           unsigned char *done, smc_sweep_journal **out, smc_error *err)
{
    struct smc_sweep_journal *j = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&j, 1, sizeof *j, err, "sweep"));
    SMC_TRY(smc_mkdir_p(dir, err));
    snprintf(j->path, sizeof j->path, "%s/sweep.journal", dir);
    j->f = fopen(j->path, "a+");
    SMC_CHECK(j->f, err, SMC_EIO, "%s: %s", j->path, strerror(errno));
    uint64_t h = sweep_hash(s);
    if (!fseek(j->f, 0, SEEK_SET))
        SMC_TRY(journal_load(j, s, h, res, done, err));
    if (ftell(j->f) == 0) {
        fprintf(j->f, "# smc sweep journal v2 %016llx %zu\n", (unsigned long long)h, s->npoints);
        SMC_CHECK(!fflush(j->f), err, SMC_EIO, "%s: %s", j->path, strerror(errno));
    }
    *out = j;
    j = NULL;
done:
    smc_sweep_journal_close(j);
    return rc;
}

/* Error text safe inside one CSV field and one journal row. */
static void clean_text(const char *in, char *out, size_t len)
{
    size_t k = 0;
    for (; *in && k + 1 < len; in++)
        out[k++] = (*in == ',' || *in == '\n' || *in == '"') ? ';' : *in;
    out[k] = '\0';
}

int smc_sweep_journal_append(smc_sweep_journal *j, size_t i, const smc_point_result *r,
                             smc_error *err)
{
    char e[256];
    clean_text(r->error, e, sizeof e);
    const smc_cycle_diag *l = &r->limit;
    fprintf(j->f, "%zu,%d,%.17g,%.17g,%.17g,%.17g,%d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%d,%s\n", i, r->status,
            r->max_mm, r->settled_mm, r->stroke_mm, r->limit_stroke_mm, r->periodic_from_cycle, l->max_mm,
            l->settled_mm, l->wire_T_min_C, l->wire_T_max_C, l->xi_min, l->xi_max, l->complete, e);
    if (fflush(j->f) || fsync(fileno(j->f)))
        return smc_error_set(err, SMC_EIO, "%s: %s", j->path, strerror(errno));
    return SMC_OK;
}

void smc_sweep_journal_close(smc_sweep_journal *j)
{
    if (!j)
        return;
    if (j->f)
        fclose(j->f);
    free(j);
}

/* ---- sweep.csv ---------------------------------------------------------------- */

static void write_input(FILE *f, const smc_param_info *info, double v)
{
    if (info->type == SMC_PT_ENUM || info->type == SMC_PT_BOOL) {
        smc_params p;
        smc_params_default(&p);
        *(int *)((char *)&p + info->offset) = (int)v;
        char buf[64];
        smc_param_get_text(&p, info, buf, sizeof buf);
        fprintf(f, ",%s", buf);
    } else {
        fprintf(f, ",%.10g", v);
    }
}

void smc_sweep_csv_header(const smc_sweep *s, FILE *f)
{
    fputs("point", f);
    for (size_t k = 0; k < s->naxes; k++)
        fprintf(f, ",%s.%s", s->axes[k].info->section, s->axes[k].info->key);
    fputs(",sma_volume_ratio,max_deflection_mm,settled_deflection_mm,stroke_mm,limit_stroke_mm,"
          "periodic_from_cycle,limit_max_deflection_mm,limit_settled_deflection_mm,wire_T_min_C,wire_T_max_C,"
          "xi_min,xi_max,transformation_complete,status,error\n", f);
}

int smc_sweep_write_csv(const smc_sweep *s, const smc_point_result *res, const char *dir,
                        smc_error *err)
{
    char path[SMC_PATH_LEN + 32];
    snprintf(path, sizeof path, "%s/sweep.csv", dir);
    smc_atomic_file *af;
    FILE *f;
    int rc = smc_atomic_open(path, &af, &f, err);
    if (rc)
        return rc;
    smc_sweep_csv_header(s, f);
    for (size_t i = 0; i < s->npoints; i++) {
        smc_params p;
        double in[MAX_AXES];
        char e[256];
        smc_sweep_point(s, i, &p, in, NULL);
        fprintf(f, "%zu", i);
        for (size_t k = 0; k < s->naxes; k++)
            write_input(f, s->axes[k].info, in[k]);
        const smc_point_result *r = &res[i];
        clean_text(r->error, e, sizeof e);
        const smc_cycle_diag *l = &r->limit;
        fprintf(f, ",%.10g,%.10g,%.10g,%.10g,%.10g,%d,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%d,%s,\"%s\"\n",
                smc_sma_volume_ratio(&p), r->max_mm, r->settled_mm, r->stroke_mm, r->limit_stroke_mm,
                r->periodic_from_cycle, l->max_mm, l->settled_mm, l->wire_T_min_C, l->wire_T_max_C, l->xi_min,
                l->xi_max, l->complete, smc_point_status_name(r), e);
    }
    if (ferror(f)) {
        smc_atomic_abort(af);
        return smc_error_set(err, SMC_EIO, "%s: write failed", path);
    }
    return smc_atomic_commit(af, err);
}

/* ---- the points on the pool ------------------------------------------------- */

typedef struct sweep_jobs {
    const smc_sweep *s;
    const smc_sweep_run_opts *o;
    smc_point_result *res;
    unsigned char *done;
    smc_sweep_journal *j;
    pthread_mutex_t mu; /* res, done, the counters, the journal and io_rc */
    size_t finished, failed, todo, computed;
    double t0;
    int io_rc;
    smc_error io_err;
} sweep_jobs;

/* Is point i to be computed: not journaled yet, no journal error, no cancel? */
static int wanted(sweep_jobs *sj, size_t i)
{
    pthread_mutex_lock(&sj->mu);
    int stop = sj->io_rc || (sj->o->cancel && *sj->o->cancel);
    int want = !stop && !sj->done[i];
    pthread_mutex_unlock(&sj->mu);
    return want;
}

static void finish(sweep_jobs *sj, size_t i, const smc_point_result *r)
{
    pthread_mutex_lock(&sj->mu);
    sj->res[i] = *r;
    sj->done[i] = 1;
    sj->computed++;
    sj->failed += r->status != SMC_OK; /* for progress: failed or invalid */
    if (!sj->io_rc)
        sj->io_rc = smc_sweep_journal_append(sj->j, i, r, &sj->io_err);
    if (sj->o->progress) {
        double el = smc_now_s() - sj->t0, eta = el / sj->computed * (double)(sj->todo - sj->computed);
        sj->o->progress(sj->o->user, sj->finished + sj->computed, sj->failed, sj->s->npoints, eta);
    }
    pthread_mutex_unlock(&sj->mu);
}

/* Job i of the pool: point i, unless it is done or the sweep stops. */
static void point_job(size_t i, void *user)
{
    sweep_jobs *sj = user;
    if (!wanted(sj, i))
        return;
    smc_point_result r;
    smc_sweep_point_evaluate(sj->s, i, &r);
    finish(sj, i, &r);
}

static int run_points(sweep_jobs *sj, int threads, smc_error *err)
{
    smc_pool_run(sj->s->npoints, threads < 1 ? 1 : threads, point_job, sj);
    if (sj->io_rc)
        return smc_error_set(err, sj->io_rc, "%s", sj->io_err.msg);
    size_t kept = sj->finished + sj->computed;
    if (kept < sj->s->npoints && sj->o->cancel && *sj->o->cancel)
        return smc_error_set(err, SMC_ECANCELED, "interrupted: %zu of %zu points journaled in %s; rerun the same "
                             "command to resume", kept, sj->s->npoints, sj->j->path);
    return SMC_OK;
}

/* The journal in dir read, the points still to compute run, the journal
 * closed, sweep.csv written. */
static int run_journaled(sweep_jobs *sj, const char *dir, int threads, smc_error *err)
{
    int rc = smc_sweep_journal_open(sj->s, dir, sj->res, sj->done, &sj->j, err);
    if (rc)
        return rc;
    for (size_t i = 0; i < sj->s->npoints; i++)
        sj->finished += sj->done[i];
    sj->todo = sj->s->npoints - sj->finished;
    pthread_mutex_init(&sj->mu, NULL);
    rc = run_points(sj, threads, err);
    pthread_mutex_destroy(&sj->mu);
    smc_sweep_journal_close(sj->j);
    sj->j = NULL;
    return rc ? rc : smc_sweep_write_csv(sj->s, sj->res, dir, err);
}

/* The statistics of a run (its points, failed, invalid, incomplete, ...). */
static void count_points(const sweep_jobs *sj, smc_sweep_stats *st)
{
    const smc_sweep *s = sj->s;
    st->points = s->npoints;
    st->computed = sj->computed;
    st->resumed = sj->finished;
    for (size_t i = 0; i < s->npoints; i++) {
        const smc_point_result *r = &sj->res[i];
        int ok = sj->done[i] && r->status == SMC_OK;
        st->failed += sj->done[i] && r->status > 0;
        st->invalid += sj->done[i] && r->status < 0;
        st->incomplete += ok && r->limit.complete == 0;
        st->overheated += ok && r->limit.wire_T_max_C > SMC_WIRE_LIMIT_C;
    }
    st->wall_s = smc_now_s() - sj->t0;
}

int smc_sweep_run(const smc_sweep *s, const char *dir, const smc_sweep_run_opts *o,
                  smc_sweep_stats *st, smc_error *err)
{
    sweep_jobs pl;
    memset(&pl, 0, sizeof pl);
    memset(st, 0, sizeof *st);
    pl.s = s;
    pl.o = o;
    pl.t0 = smc_now_s();
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&pl.res, s->npoints, sizeof *pl.res, err, "sweep points"));
    SMC_TRY(smc_alloc(&pl.done, s->npoints, 1, err, "sweep points"));
    rc = run_journaled(&pl, dir, o->threads, err);
    count_points(&pl, st);
done:
    free(pl.res);
    free(pl.done);
    return rc;
}
