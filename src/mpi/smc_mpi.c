/* smc-mpi SWEEP.ini [--out DIR]: the sweep of `smc sweep` over MPI ranks.
 *
 * Every rank loads the sweep; rank 0 owns the journal and hands out point
 * indices one at a time (points differ widely in cost, so a static split
 * would leave ranks idle), appends each result to DIR/sweep.journal as it
 * arrives, and writes DIR/sweep.csv with the library, so the file equals the
 * threaded sweep's and a killed job resumes with the same command.  With one
 * rank, rank 0 computes every point itself. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mpi.h>

#include "smc/sweep.h"
#include "studies/sweep_impl.h"
#include "cli/exit_code.h" /* smc's exit codes (commands.h) and smc_cli_exit_code */
#include "util/internal.h"


enum { TAG_WORK = 1, TAG_RESULT = 2 };

static const char usage[] =
    "usage: smc-mpi SWEEP.ini [--out DIR]\n"
    "\n"
    "Run the sweep of `smc sweep` on the ranks of an MPI job, e.g.\n"
    "  mpirun -n 4 smc-mpi SWEEP.ini --out DIR\n"
    "Rank 0 hands out points and journals each result in DIR/sweep.journal\n"
    "(default DIR: out/sweep), so a killed job resumes with the same command;\n"
    "DIR/sweep.csv is the one `smc sweep` writes.\n"
    "Exit status: 0 ok, 1 runtime failure, 2 bad arguments or sweep, 3 file i/o.\n";

/* A result on the wire: the point it belongs to and its metrics. */
typedef struct point_record {
    uint64_t index;
    smc_point_result r;
} point_record;

typedef struct mpi_run {
    const smc_sweep *s;
    const char *dir;
    int rank, nranks;
    MPI_Datatype rec_type;
    unsigned char *done;   /* every rank: points already finished */
    smc_point_result *res; /* rank 0 */
    smc_sweep_journal *j;  /* rank 0 */
    size_t next, computed;
    int io_rc; /* first journal error: no more work is handed out */
    smc_error io_err;
} mpi_run;

/* SWEEP.ini [--out DIR | --out=DIR] [--help]; every rank parses the same argv,
 * so all reach the same verdict, and only rank 0 speaks.  -1: --help. */
static int parse_args(int argc, char **argv, int rank, const char **sweep, const char **dir)
{
    int npos = 0;
    *sweep = NULL;
    *dir = "out/sweep";
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            if (rank == 0)
                fputs(usage, stdout);
            return -1;
        }
        if (!strcmp(a, "--out") && i + 1 < argc)
            *dir = argv[++i];
        else if (!strncmp(a, "--out=", 6) && a[6])
            *dir = a + 6;
        else if (a[0] == '-' && a[1]) {
            if (rank == 0)
                fprintf(stderr, "smc-mpi: %s option '%s'\nTry 'smc-mpi --help'.\n",
                        strncmp(a, "--out", 5) ? "unknown" : "no value for", a);
            return SMC_EXIT_USAGE;
        } else if (npos++ == 0)
            *sweep = a;
    }
    if (npos != 1) {
        if (rank == 0)
            fprintf(stderr, "smc-mpi: expected one SWEEP file, got %d arguments\nTry 'smc-mpi --help'.\n", npos);
        return SMC_EXIT_USAGE;
    }
    return SMC_EXIT_OK;
}

/* All ranks adopt the worst exit code, so none waits for a rank that quit.
 * Rank 0's message is the one shown; another rank speaks only when rank 0
 * had no complaint (say, the sweep file is missing on that rank's node). */
static int agree(int ex, int rank, const smc_error *err)
{
    int root_ex = ex, all = ex;
    MPI_Bcast(&root_ex, 1, MPI_INT, 0, MPI_COMM_WORLD);
    MPI_Allreduce(&ex, &all, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    if (ex && rank == 0)
        fprintf(stderr, "smc-mpi: %s\n", err->msg);
    else if (ex && !root_ex)
        fprintf(stderr, "smc-mpi: rank %d: %s\n", rank, err->msg);
    return all;
}

/* MPI type of point_record, field by field, so ranks need not share a
 * struct layout byte for byte. */
static void record_type(MPI_Datatype *t)
{
#define FIELD(m, type, n) {offsetof(point_record, m), type, n}
    const struct { MPI_Aint off; MPI_Datatype type; int n; } f[] = {
        FIELD(index, MPI_UINT64_T, 1),
        FIELD(r.status, MPI_INT, 1),
        FIELD(r.error, MPI_CHAR, (int)sizeof ((smc_point_result *)0)->error),
        FIELD(r.max_mm, MPI_DOUBLE, 1),
        FIELD(r.settled_mm, MPI_DOUBLE, 1),
        FIELD(r.stroke_mm, MPI_DOUBLE, 1),
        FIELD(r.limit_stroke_mm, MPI_DOUBLE, 1),
        FIELD(r.periodic_from_cycle, MPI_INT, 1),
        FIELD(r.limit.max_mm, MPI_DOUBLE, 1),
        FIELD(r.limit.settled_mm, MPI_DOUBLE, 1),
        FIELD(r.limit.wire_T_min_C, MPI_DOUBLE, 1),
        FIELD(r.limit.wire_T_max_C, MPI_DOUBLE, 1),
        FIELD(r.limit.xi_min, MPI_DOUBLE, 1),
        FIELD(r.limit.xi_max, MPI_DOUBLE, 1),
        FIELD(r.limit.complete, MPI_INT, 1),
        FIELD(r.wall_s, MPI_DOUBLE, 1),
    };
#undef FIELD
    enum { NF = sizeof f / sizeof f[0] };
    int len[NF];
    MPI_Aint disp[NF];
    MPI_Datatype types[NF], packed;
    for (int k = 0; k < NF; k++) {
        len[k] = f[k].n;
        disp[k] = f[k].off;
        types[k] = f[k].type;
    }
    MPI_Type_create_struct(NF, len, disp, types, &packed);
    MPI_Type_create_resized(packed, 0, sizeof(point_record), t);
    MPI_Type_free(&packed);
    MPI_Type_commit(t);
}

/* Rank 0: keep a result and journal it at once, so a kill loses nothing. */
static void store(mpi_run *m, const point_record *rec)
{
    size_t i = (size_t)rec->index;
    m->res[i] = rec->r;
    m->done[i] = 1;
    m->computed++;
    if (!m->io_rc)
        m->io_rc = smc_sweep_journal_append(m->j, i, &rec->r, &m->io_err);
}

/* Next point to compute, or npoints when none is left (or the journal broke). */
static size_t take(mpi_run *m)
{
    while (!m->io_rc && m->next < m->s->npoints && m->done[m->next])
        m->next++;
    return m->io_rc || m->next >= m->s->npoints ? m->s->npoints : m->next++;
}

/* Send worker w its next point (npoints means stop); 1 if it got work. */
static int hand_out(mpi_run *m, int w)
{
    uint64_t i = take(m);
    MPI_Send(&i, 1, MPI_UINT64_T, w, TAG_WORK, MPI_COMM_WORLD);
    return i < m->s->npoints;
}

static void coordinate(mpi_run *m)
{
    int busy = 0;
    if (m->nranks == 1) {
        point_record rec;
        while ((rec.index = take(m)) < m->s->npoints) {
            smc_sweep_point_evaluate(m->s, (size_t)rec.index, &rec.r);
            store(m, &rec);
        }
        return;
    }
    for (int w = 1; w < m->nranks; w++)
        busy += hand_out(m, w);
    while (busy > 0) {
        point_record rec;
        MPI_Status st;
        MPI_Recv(&rec, 1, m->rec_type, MPI_ANY_SOURCE, TAG_RESULT, MPI_COMM_WORLD, &st);
        store(m, &rec);
        busy += hand_out(m, st.MPI_SOURCE) - 1;
    }
}

static void work(mpi_run *m)
{
    for (;;) {
        point_record rec;
        MPI_Recv(&rec.index, 1, MPI_UINT64_T, 0, TAG_WORK, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        if (rec.index >= m->s->npoints)
            return;
        smc_sweep_point_evaluate(m->s, (size_t)rec.index, &rec.r);
        MPI_Send(&rec, 1, m->rec_type, 0, TAG_RESULT, MPI_COMM_WORLD);
    }
}

/* Rank 0 opens the journal; every rank learns whether that worked and which
 * points are done (when none is left, no rank enters the work loop). */
/* This rank's arrays of the points; on rank 0 also the results and the
 * journal (a library status: every rank then agrees on it). */
static int alloc_points(mpi_run *m, smc_error *err)
{
    size_t n = m->s->npoints;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&m->done, n, 1, err, "sweep points"));
    if (m->rank == 0) {
        SMC_TRY(smc_alloc(&m->res, n, sizeof *m->res, err, "sweep points"));
        SMC_TRY(smc_sweep_journal_open(m->s, m->dir, m->res, m->done, &m->j, err));
    }
done:
    return rc;
}

static int open_journal(mpi_run *m, size_t *todo)
{
    smc_error err = {0, ""};
    size_t n = m->s->npoints;
    int ex = agree(smc_cli_exit_code(alloc_points(m, &err)), m->rank, &err);
    if (ex)
        return ex;
    MPI_Bcast(m->done, (int)n, MPI_UNSIGNED_CHAR, 0, MPI_COMM_WORLD);
    *todo = 0;
    for (size_t i = 0; i < n; i++)
        *todo += !m->done[i];
    return SMC_EXIT_OK;
}

/* Rank 0: close the journal, write sweep.csv, print smc sweep's summary. */
static int finish(mpi_run *m, size_t todo, double t0)
{
    smc_error err = {0, ""};
    int rc = m->io_rc;
    smc_sweep_journal_close(m->j);
    m->j = NULL;
    if (rc)
        err = m->io_err;
    else
        rc = smc_sweep_write_csv(m->s, m->res, m->dir, &err);
    if (rc) {
        fprintf(stderr, "smc-mpi: %s\n", err.msg);
        return smc_cli_exit_code(rc);
    }
    size_t failed = 0;
    for (size_t i = 0; i < m->s->npoints; i++)
        failed += m->res[i].status != SMC_OK;
    printf("points = %zu (computed %zu, resumed %zu, failed %zu)\nwall_time_s = %.3f\nout = %s/sweep.csv\n",
           m->s->npoints, m->computed, m->s->npoints - todo, failed, MPI_Wtime() - t0, m->dir);
    return SMC_EXIT_OK;
}

static int run(mpi_run *m)
{
    double t0 = MPI_Wtime();
    size_t todo = 0;
    int ex = open_journal(m, &todo);
    if (!ex && todo > 0) {
        record_type(&m->rec_type);
        if (m->rank == 0)
            coordinate(m);
        else
            work(m);
        MPI_Type_free(&m->rec_type);
    }
    if (!ex && m->rank == 0)
        ex = finish(m, todo, t0);
    smc_sweep_journal_close(m->j);
    free(m->res);
    free(m->done);
    return ex;
}

int main(int argc, char **argv)
{
    MPI_Init(&argc, &argv);
    mpi_run m;
    memset(&m, 0, sizeof m);
    MPI_Comm_rank(MPI_COMM_WORLD, &m.rank);
    MPI_Comm_size(MPI_COMM_WORLD, &m.nranks);
    const char *path;
    int ex = parse_args(argc, argv, m.rank, &path, &m.dir);
    smc_sweep *s = NULL;
    if (ex == SMC_EXIT_OK) {
        smc_error err = {0, ""};
        ex = agree(smc_cli_exit_code(smc_sweep_load(path, &s, &err)), m.rank, &err);
    }
    if (ex == SMC_EXIT_OK) {
        m.s = s;
        ex = run(&m);
        MPI_Bcast(&ex, 1, MPI_INT, 0, MPI_COMM_WORLD); /* one exit code for the job */
    }
    smc_sweep_free(s);
    MPI_Finalize();
    return ex < 0 ? SMC_EXIT_OK : ex;
}
