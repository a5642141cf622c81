/* Private (engine): what the model and the solver ask a drive of -- the wire
 * current, the drive on the segment a step integrates (the _from variants)
 * and the next breakpoint a step must stop at. */
#ifndef SMC_PROTOCOL_IMPL_H
#define SMC_PROTOCOL_IMPL_H

#include "smc/protocol.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Wire current at t (A); 0 for temperature protocols. */
double smc_protocol_current(const smc_protocol *pr, double t);
/** As smc_protocol_eval and smc_protocol_current, on the segment a step that
 * starts at t_from integrates: a knot at t > t_from belongs to the segment
 * before it (left-continuous: the drive of the step that ends there), at
 * t <= t_from to the one after (right-continuous, as without _from, which
 * is t_from = INFINITY). */
double smc_protocol_eval_from(const smc_protocol *pr, double t_from, double t, double *T_dot);
double smc_protocol_current_from(const smc_protocol *pr, double t_from, double t);

/** First knot strictly after t (t_end if none). */
double smc_protocol_next_break(const smc_protocol *pr, double t);

#ifdef __cplusplus
}
#endif

#endif
