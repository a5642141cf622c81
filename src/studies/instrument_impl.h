/* Private (studies): the tangent construction on a strain-temperature
 * cycle, which the calibration applies to a measured cycle and to its model
 * alike (smc_isobaric_compare). */
#ifndef SMC_INSTRUMENT_IMPL_H
#define SMC_INSTRUMENT_IMPL_H

#include <stddef.h>
#include "smc/instrument.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Tangent construction on a strain-temperature cycle (T, strain in time
 * order, branches split at row turn, heating_first as in smc_isobaric): on
 * each branch the tangent at the steepest point (local linear regression over
 * +-1 degC) is
 * intersected with the martensite line (least squares over the cold-side rows
 * within 10 % of the cold plateau) and the austenite line (hot side, within
 * 10 % of the hot plateau).  Heating gives A_s (cold) and A_f (hot), cooling
 * M_s (hot) and M_f (cold).  SMC_EINVAL when a branch does not transform. */
int smc_tangent_temps_cycle(const double *T, const double *strain, size_t n, size_t turn,
                            int heating_first, smc_ttemps *t, smc_error *err);

#ifdef __cplusplus
}
#endif

#endif
