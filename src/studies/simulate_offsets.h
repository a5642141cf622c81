/* Private: the driver (smc/simulate.h) with its sensitivities given by
 * field offsets, offsetof(smc_params, ...), instead of registry keys: for
 * the diagnosis, whose fitted pseudo-keys (an SMA band's shift) move fields
 * no single key names (studies/diag.h, smc_diag_param_fields). */
#ifndef SMC_SIMULATE_OFFSETS_H
#define SMC_SIMULATE_OFFSETS_H

#include "util/internal.h"

#include <stddef.h>
#include "smc/simulate.h"

/* smc_simulate with o->sens_keys ignored: sensitivities along the ns double
 * fields at offsets (of a kind other than SMC_SENS_NONE: SMC_EINVAL). */
SMC_INTERNAL int smc_simulate_offsets(const smc_params *p, const smc_sim_opts *o, const size_t *offsets, size_t ns,
                                      smc_result **out, smc_error *err);

#endif
