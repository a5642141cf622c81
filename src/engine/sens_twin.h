/* Private: twin models for the forward sensitivities of parameters built
 * into the model at allocation (SMC_SENS_TWIN: geometry, wire layout,
 * densities, thermal network, drive amplitudes).  Parameter i has two
 * twins, the model allocated with it stepped by -h_i and +h_i (h_i = 1e-5
 * |p_i|; at p_i = 0, 1e-5 min(1, range / 1e2); the base model stands in for
 * a side that leaves the key's bounds or fails validation), each on its own
 * drive when the parameter is the drive's; F_p_i is their difference at the
 * base model's state and active set. */
#ifndef SMC_SENS_TWIN_H
#define SMC_SENS_TWIN_H

#include "util/internal.h"

#include <stddef.h>

#include "engine/model.h"
#include "smc/protocol.h"

typedef struct smc_twins smc_twins;

/** Twins for the offsets of kind SMC_SENS_TWIN (the others get none); y0
 *  is the base model's initial state.  SMC_ESOLVER if a step changes the
 *  model's structure (unknowns, roots, fibres) or moves the drive's
 *  breakpoints, SMC_EINVAL if neither step fits between the bounds. */
SMC_INTERNAL int smc_twins_alloc(const smc_model *m, const smc_protocol *pr, const double *y0, const size_t *offsets,
                    size_t ns, smc_twins **out, smc_error *err);
SMC_INTERNAL void smc_twins_free(smc_twins *tw);

/** Has parameter i a twin? */
SMC_INTERNAL int smc_twins_has(const smc_twins *tw, size_t i);

/** out += F_p_i + F_yp sp (sp NULL: F_p_i alone), the central difference
 *  (F_twin+(t, y, yp + h sp) - F_twin-(t, y, yp - h sp)) / 2 h_i, the twins
 *  on m's active set (the residual is affine in the rates, so their part is
 *  exact).  Non-zero if a value is not finite. */
SMC_INTERNAL int smc_twins_add_residual(smc_twins *tw, const smc_model *m, size_t i, double t, const double *y,
                           const double *yp, const double *spv, const double *F, double *out);

/** Root r's derivative along parameter i, differenced as the residual. */
SMC_INTERNAL double smc_twins_root_dp(smc_twins *tw, const smc_model *m, size_t i, double t, const double *y,
                         const double *yp, const double *g0, size_t r);

/** Differential part of the initial sensitivity: the twins' initial states
 *  differenced where id > 0, zero elsewhere (the algebraic part is
 *  projected afterwards). */
SMC_INTERNAL void smc_twins_initial(smc_twins *tw, size_t i, const double *id, double *s);

/** Can the twins of the parameter at offset be built for the parameter set
 *  p (SMC_OK), or must its derivative go by differences? */
SMC_INTERNAL int smc_twins_probe(const smc_params *p, size_t offset);

#endif
