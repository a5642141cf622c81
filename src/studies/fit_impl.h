/* Private (studies): a fit's flags in words, for the calibration's and the
 * diagnosis' reports. */
#ifndef SMC_FIT_IMPL_H
#define SMC_FIT_IMPL_H

#include <stddef.h>
#include "smc/fit.h"

#ifdef __cplusplus
extern "C" {
#endif

/** "at bound, se > |value|" etc. for flags (empty for none). */
void smc_fit_flags_text(int flags, char *buf, size_t len);

#ifdef __cplusplus
}
#endif

#endif
