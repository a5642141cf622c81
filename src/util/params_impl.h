/* Private (util): registry helpers of the library and smc's commands -- the
 * entry behind a struct offset (the model and the sensitivities address
 * fields so; the API addresses them by key), and the allowed range and the
 * plausible band as text for messages and help. */
#ifndef SMC_PARAMS_IMPL_H
#define SMC_PARAMS_IMPL_H

#include <stddef.h>
#include "smc/params.h"

#ifdef __cplusplus
extern "C" {
#endif

/** The entry whose field is at offsetof(smc_params, ...) = offset; NULL if none. */
const smc_param_info *smc_param_by_offset(size_t offset);

/** Human-readable allowed range, e.g. "[0, 1e+06] MPa" or "one of square|round". */
void smc_param_range_text(const smc_param_info *info, char *buf, size_t len);

/** The plausible band, e.g. "[500, 5000] MPa" or "<= 250 degC" (a side at
 * +-HUGE_VAL has no limit); "" for a key without one. */
void smc_param_warn_text(const smc_param_info *info, char *buf, size_t len);

#ifdef __cplusplus
}
#endif

#endif
