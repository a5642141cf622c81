/* Private (studies): physical-limit warnings of smc's commands (run, cycles,
 * sweep): inputs outside the registry's plausible bands
 * (smc_param_info.warn_min, warn_max, warn_source), and a run that heated
 * the wire or the SMP past the temperatures at which they degrade
 * (SMC_WIRE_LIMIT_C, SMC_SMP_LIMIT_C) or whose transformation did not
 * complete (SMC_XI_DONE_LO, SMC_XI_DONE_HI).  The library only collects the
 * messages; smc_warnings_log hands them to the caller's logger, and a caller
 * may refuse a run that has any (smc --strict). */
#ifndef SMC_WARN_H
#define SMC_WARN_H

#include "smc/common.h"
#include "smc/metrics.h"
#include "smc/params.h"
#include "smc/sweep.h"

#ifdef __cplusplus
extern "C" {
#endif

#define SMC_WARN_MAX 16   /* messages kept; later ones are counted in dropped */
#define SMC_WARN_LEN 480

typedef struct smc_warnings {
    int n, dropped;
    int logged, logged_dropped; /* what smc_warnings_log passed on already */
    char msg[SMC_WARN_MAX][SMC_WARN_LEN];
} smc_warnings;

/** Empty w. */
void smc_warnings_clear(smc_warnings *w);

/** Append a message (printf style); past SMC_WARN_MAX it is only counted. */
void smc_warn_add(smc_warnings *w, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/** Warnings (appended to w) for every key of p outside its plausible band,
 * e.g. "smp.E_g_MPa = 1.668 MPa is outside its plausible range [500, 5000]
 * MPa (source) (in GPa? 1668 MPa is inside)". */
void smc_warn_params(const smc_params *p, smc_warnings *w);

/** smc_warn_params for every point of s, one message per key: the base's
 * keys that are no axis, and per axis how many of its values lie outside
 * (lhs: whether its range reaches outside). */
void smc_warn_sweep(const smc_sweep *s, smc_warnings *w);

/** Warnings (appended to w) on a run of p with metrics mt: the wire above
 * SMC_WIRE_LIMIT_C, the SMP above SMC_SMP_LIMIT_C, and one message for the
 * cycles whose transformation did not complete (the first of them, how many,
 * its xi range and wire temperatures against M_f and A_f). */
void smc_warn_run(const smc_params *p, const smc_metrics *mt, smc_warnings *w);

/** Total warnings, kept and dropped. */
int smc_warnings_count(const smc_warnings *w);

/** Pass the messages not passed on yet to lg at SMC_LOG_WARN, and a line
 * counting those dropped since the last call. */
void smc_warnings_log(smc_warnings *w, const smc_logger *lg);


#ifdef __cplusplus
}
#endif

#endif
