/* Private (engine): switchable physical effects beyond the paper's model (all off in
 * configs/paper.ini).  Each is an [effects] (or [thermal]) switch with its
 * parameters in the registry; this table names them, says what they model and
 * where their typical values come from: `smc effects` prints it and the
 * diagnosis takes it as its candidate list. */
#ifndef SMC_EFFECTS_H
#define SMC_EFFECTS_H

#include <stddef.h>
#include "smc/params.h"
#include "smc/trajectory.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct smc_effect_info {
    const char *name;          /* e.g. "self_weight" */
    const char *switch_key;    /* "effects.self_weight" */
    const char *on_value;      /* the value that switches it on: "on", "conduction", ... */
    const char *requires;      /* further key=value settings it needs ("" if none) */
    const char *const *params; /* its parameter keys, NULL-terminated */
    const char *doc;
    const char *source;        /* where the typical values come from */
} smc_effect_info;

/** The switchable effects (static, not to be freed); their count into *n. */
const smc_effect_info *smc_effect_table(size_t *n);

/** The measurement effect: replace each sample's deflection by
 * scale * (first-order lag of the true deflection, time constant lag) + offset,
 * exact for a deflection linear between samples; the true value is kept in
 * true_deflection_mm.  No-op when effects.measurement is off. */
int smc_measurement_apply(const smc_params *p, smc_trajectory *tr, smc_error *err);

/** First-order lag y' = (u - y)/tau of samples u at times t (n), exact for u
 * linear between samples, y(t0) = u(t0); tau = 0 copies. */
void smc_lag_filter(const double *t, const double *u, size_t n, double tau, double *y);


#ifdef __cplusplus
}
#endif

#endif
