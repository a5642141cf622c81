/* Private: the metrics with derivatives (smc_actuator_metric_sens), shared
 * by api.c, which forms them, and api_grad.c, which checks a request before
 * any run; and the hand-over of a clone's run result to the actuator a
 * gradient was asked of. */
#ifndef SMC_API_METRIC_H
#define SMC_API_METRIC_H

#include "util/internal.h"

#define SMC_METRIC_SENS_NAMES "max_deflection_mm, settled_deflection_mm, stroke_mm, limit_stroke_mm"

/* 0..3 in the order of SMC_METRIC_SENS_NAMES, or -1: no derivative (or NULL). */
SMC_INTERNAL int smc_metric_sens_index(const char *name);

struct smc_actuator;

/* Move from's last result (series, metrics, wall time; not its
 * sensitivities, which are of from's keys) into a, replacing a's; from keeps
 * no result.  Nothing happens when from has none. */
SMC_INTERNAL void smc_actuator_adopt_result(struct smc_actuator *a, struct smc_actuator *from);

#endif
