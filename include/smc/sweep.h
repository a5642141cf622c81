/* Advanced tier: parameter sweeps, run on threads and resumable, and the
 * ranking of their results.  A sweep file names a base config and axes
 *
 *   [sweep]
 *   base = paper.ini             ; relative to the sweep file
 *   mode = factorial             ; factorial | zip | lhs
 *   samples = 100                ; lhs only
 *   seed = 1                     ; lhs only
 *   sma.wire_count = 1:6         ; a:b (step 1), a:step:b, or a list v1, v2, ...
 *   smp.Tg_C = 35, 40, 44.59
 *
 * Any registry key can be an axis; lhs takes a:b ranges and draws a Latin
 * hypercube with GSL's MT19937.  An axis of one value (a list of one, or
 * a:a) is a constant in every mode: zip repeats it at every point, lhs draws
 * nothing for it (the other axes' draws are those of the sweep without it).  Points are numbered 0..n-1 in a fixed order
 * (factorial: last axis fastest), so results do not depend on who computes
 * them.  Every point runs the base protocol (all its cycles) and reports the
 * metrics of the cycle study. */
#ifndef SMC_SWEEP_H
#define SMC_SWEEP_H

#include <signal.h>
#include <stddef.h>
#include <stdio.h>
#include "smc/common.h"
#include "smc/params.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

#define SMC_SWEEP_MAX_AXES 32

enum smc_sweep_mode { SMC_SWEEP_FACTORIAL = 0, SMC_SWEEP_ZIP = 1, SMC_SWEEP_LHS = 2 };

typedef struct smc_sweep_axis {
    const smc_param_info *info;
    size_t n;          /* values (factorial / zip) */
    double *values;    /* numeric values (enum/bool as their index) */
    double lo, hi;     /* lhs range */
    int line;          /* line in the sweep file */
} smc_sweep_axis;

typedef struct smc_sweep {
    char path[SMC_PATH_LEN], base_path[SMC_PATH_LEN];
    smc_params base;
    int mode;
    size_t naxes, npoints;
    smc_sweep_axis *axes;
    double *lhs;       /* npoints x naxes, lhs only */
    unsigned long seed;
    double periodic_tol_mm;
} smc_sweep;

/** Parse and check the whole sweep before any work; errors name file, line
 * and key.  A point whose parameter set does not validate (a wire thicker
 * than the strip) is not an error here: it runs as an invalid point; only a
 * sweep whose every point is invalid is refused (SMC_EINVAL). */
int smc_sweep_load(const char *path, smc_sweep **out, smc_error *err);
/** smc_sweep_load with nsets "section.key=value" assignments (--set) applied
 * to the base config before the points; an assignment to a swept key is
 * refused (SMC_EINVAL), as is a base that no longer validates. */
int smc_sweep_load_sets(const char *path, const char *const *sets, size_t nsets, smc_sweep **out,
                        smc_error *err);
/** Free a sweep with its axes and LHS table (NULL is a no-op). */
void smc_sweep_free(smc_sweep *s);

/** Parameters and axis values (naxes) of point i. */
int smc_sweep_point(const smc_sweep *s, size_t i, smc_params *p, double *inputs, smc_error *err);

/** The limit (last) cycle of a design: its deflection and the diagnostics
 * of cycles.csv (smc_metrics: wire temperatures, xi range, complete 1, 0 or
 * -1 without a wire); NAN and -1 for a failed point. */
typedef struct smc_cycle_diag {
    double max_mm, settled_mm, wire_T_min_C, wire_T_max_C, xi_min, xi_max;
    int complete;
} smc_cycle_diag;

/** Metrics of one simulated design (thread-safe: all state is local). */
typedef struct smc_point_result {
    int status;                 /* SMC_OK; > 0: the run's error code (failed);
                                 * < 0: minus the validation error code of a
                                 * parameter set that cannot run (invalid) */
    char error[256];
    double max_mm, settled_mm;  /* whole run */
    double stroke_mm;           /* first cycle */
    double limit_stroke_mm;     /* last cycle */
    int periodic_from_cycle;    /* 0: did not settle */
    smc_cycle_diag limit;       /* last cycle */
    double wall_s;
} smc_point_result;

/** Point i of s: its parameters, simulated over the whole protocol into r;
 * never fails itself: a run's error goes into r->status and r->error with
 * NAN metrics (wall_s is the solver's), and a point whose set does not
 * validate becomes an invalid result (status < 0) carrying the validation
 * message. */
void smc_sweep_point_evaluate(const smc_sweep *s, size_t i, smc_point_result *r);

/** Running a sweep: every point not yet in DIR/sweep.journal is computed on
 * `threads` threads and appended to the journal (flushed and synced) as it
 * finishes, so an interrupted sweep loses nothing and the next run computes
 * only the missing points; then DIR/sweep.csv is written atomically, in point
 * order, identical for any thread count. */
typedef void (*smc_sweep_progress_fn)(void *user, size_t done, size_t failed, size_t total,
                                      double eta_s);

typedef struct smc_sweep_run_opts {
    int threads;                    /* >= 1 */
    smc_sweep_progress_fn progress; /* may be NULL */
    void *user;
    /* may be NULL; once *cancel is nonzero (a signal handler's flag) no
     * further point starts: those running finish and are journaled, no
     * sweep.csv is written and the run returns SMC_ECANCELED */
    const volatile sig_atomic_t *cancel;
} smc_sweep_run_opts;

typedef struct smc_sweep_stats {
    size_t points, computed, resumed;
    size_t failed, invalid; /* status failed (the run), invalid (the parameter set) */
    size_t incomplete, overheated; /* ok points whose limit cycle did not complete its transformation,
                                      or took the wire above SMC_WIRE_LIMIT_C */
    double wall_s;
} smc_sweep_stats;

/** Run s into dir as described above (threads clamped to 1..64); failed points
 * are journaled, counted in st->failed and not retried on resume.
 * @return SMC_OK; SMC_ENOMEM, SMC_EIO, SMC_EINVAL (a journal of another
 *         sweep), or SMC_ECANCELED (o->cancel; the message says how many
 *         points are journaled) */
int smc_sweep_run(const smc_sweep *s, const char *dir, const smc_sweep_run_opts *o,
                  smc_sweep_stats *st, smc_error *err);

/** DIR/sweep.csv from a complete result set (atomic). */
int smc_sweep_write_csv(const smc_sweep *s, const smc_point_result *res, const char *dir,
                        smc_error *err);

/** Ranking the rows of a sweep.csv (src/studies/sweep_best.c).  where: clauses
 * "COLUMN OP NUMBER" joined by "and", OP one of < <= > >= == !=, COLUMN a
 * header name (NULL or "": every row); best: a column, ranked descending, or
 * "-COLUMN" ascending (NULL: point order).  Only rows of status ok whose
 * best cell is a number are ranked; ties keep point order. */
typedef struct smc_sweep_best_opts {
    const char *best, *where;
    size_t top; /* rows to keep (0: 5) */
} smc_sweep_best_opts;

/** Every row in point order, the first 5 kept (a top of 0 still means 5). */
smc_sweep_best_opts smc_sweep_best_opts_default(void);

typedef struct smc_sweep_best_stats {
    size_t rows, ok, matched, shown; /* data rows, of status ok, also matching where, written */
} smc_sweep_best_stats;

/** Read the sweep.csv at path and write its header line and the best rows,
 * verbatim, to out.  @return SMC_OK; SMC_EIO, SMC_ENOMEM, SMC_EPARSE (a bad
 * file, or a where clause that does not parse), SMC_EKEY (an unknown column,
 * with the nearest header name) */
int smc_sweep_best(const char *path, const smc_sweep_best_opts *o, FILE *out, smc_sweep_best_stats *st,
                   smc_error *err);

/** Check o against the columns s's sweep.csv will have, before any work. */
int smc_sweep_best_check(const smc_sweep *s, const smc_sweep_best_opts *o, smc_error *err);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
