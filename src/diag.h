/* Private interface between the two halves of the diagnosis: diag_gap.c
 * (drive, model at the data's times, phases, features, gap statistics) and
 * diagnose.c (candidates, fits, ranking, held-out check). */
#ifndef SMC_DIAG_PRIVATE_H
#define SMC_DIAG_PRIVATE_H

#include "internal.h"

#include <stddef.h>
#include "smc/diagnose.h"
#include "smc/protocol.h"

/* Outputs of one model run at a measured run's n times (caller-owned arrays;
 * T, xi, zeta and phase may be NULL together). y is the true deflection. */
typedef struct smc_diag_eval_out {
    double *y, *T, *xi, *zeta;
    int *phase;
} smc_diag_eval_out;

/* The protocol that drives p against run r (see smc/diagnose.h). */
SMC_INTERNAL int smc_diag_drive(const smc_params *p, const smc_measured *r, smc_protocol **out, smc_error *err);
SMC_INTERNAL int smc_diag_eval(const smc_params *p, const smc_measured *r, smc_diag_eval_out *o, smc_error *err);

SMC_INTERNAL void smc_diag_features(const double *t, const double *y, const double *T, size_t n, double f[SMC_DIAG_NFEAT]);
/* Accumulate one run into g (zero it first), then finish once. */
SMC_INTERNAL void smc_diag_gap_add(smc_diag_gap *g, const double *t, const double *data, const double *model, const double *T,
                      const int *phase, size_t n);
SMC_INTERNAL void smc_diag_gap_finish(smc_diag_gap *g);

#endif
