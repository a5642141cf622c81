/* Private (studies): the pieces of a sweep run the library's files, smc's
 * commands and smc-mpi share -- one design simulated into a result, its
 * status name, the SMA volume fraction sweep.csv reports, the journal of
 * finished points and sweep.csv's header line. */
#ifndef SMC_SWEEP_IMPL_H
#define SMC_SWEEP_IMPL_H

#include <stddef.h>
#include <stdio.h>
#include "smc/sweep.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Volume fraction of SMA in the strip (derived input reported by sweeps). */
double smc_sma_volume_ratio(const smc_params *p);

/** Simulate p over its whole protocol and fill r; never fails itself: an error
 * goes into r->status and r->error, with NAN metrics.  wall_s is the solver's. */
void smc_point_evaluate(const smc_params *p, double periodic_tol_mm, smc_point_result *r);

/** "ok", "failed" or "invalid": sweep.csv's status of r. */
const char *smc_point_status_name(const smc_point_result *r);

/** Journal of finished points (also used by smc-mpi). */
typedef struct smc_sweep_journal smc_sweep_journal;
/** Open DIR/sweep.journal for s, reading the points already there into res
 * and done[] (n = npoints); refuses a journal of another sweep. */
int smc_sweep_journal_open(const smc_sweep *s, const char *dir, smc_point_result *res,
                           unsigned char *done, smc_sweep_journal **out, smc_error *err);
/** Append point i's result r as one row, flushed and fsynced (not locked:
 * callers serialise).  @return SMC_OK or SMC_EIO */
int smc_sweep_journal_append(smc_sweep_journal *j, size_t i, const smc_point_result *r,
                             smc_error *err);
/** Close the journal file and free j (NULL is a no-op). */
void smc_sweep_journal_close(smc_sweep_journal *j);

/** The header line of s's sweep.csv (with its newline). */
void smc_sweep_csv_header(const smc_sweep *s, FILE *f);

#ifdef __cplusplus
}
#endif

#endif
