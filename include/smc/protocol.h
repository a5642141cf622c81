/* Temperature drives: the paper's linear ramp cycles or a CSV table
 * time_s,temperature_C.  T(t) is piecewise linear; its rate is taken
 * right-continuous, so at a breakpoint T_dot is that of the next segment,
 * except on the segment a step integrates (the _from variants). */
#ifndef SMC_PROTOCOL_H
#define SMC_PROTOCOL_H

#include <stddef.h>
#include "smc/common.h"
#include "smc/params.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

typedef struct smc_protocol {
    size_t n;        /* knots */
    double *t, *T;   /* knot times (s) and values (degC, or A for a current), t increasing */
    int is_current;  /* the knots are a wire current; the temperature is room_C */
    int step;        /* piecewise constant (on/off current) instead of linear */
    double room_C;
    int cycles;      /* heating/cooling cycles the knots describe */
    double *cycle_start, *cycle_heat_end; /* per cycle: start time, end of heating (s) */
} smc_protocol;

/** The drive protocol.kind of p selects: ramp cycles, current pulses, or a CSV
 * table (free with smc_protocol_free).
 * @return SMC_OK, SMC_ENOMEM; for a table also smc_csv_read's errors and
 *         SMC_EINVAL (fewer than 2 rows, a non-finite value, time not increasing) */
int smc_protocol_alloc(const smc_params *p, smc_protocol **out, smc_error *err);
/** From explicit knots (tables, tests). One cycle. */
int smc_protocol_alloc_knots(const double *t, const double *T, size_t n, smc_protocol **out,
                             smc_error *err);
/** Free a protocol and its knots (NULL is a no-op). */
void smc_protocol_free(smc_protocol *pr);

/** Temperature (uniform, or the ambient of a current drive) at t and its rate
 * (right-continuous). */
double smc_protocol_eval(const smc_protocol *pr, double t, double *T_dot);
/** Wire current at t (A); 0 for temperature protocols. */
double smc_protocol_current(const smc_protocol *pr, double t);
/** As smc_protocol_eval and smc_protocol_current, on the segment a step that
 * starts at t_from integrates: a knot at t > t_from belongs to the segment
 * before it (left-continuous: the drive of the step that ends there), at
 * t <= t_from to the one after (right-continuous, as without _from, which
 * is t_from = INFINITY). */
double smc_protocol_eval_from(const smc_protocol *pr, double t_from, double t, double *T_dot);
double smc_protocol_current_from(const smc_protocol *pr, double t_from, double t);
/** Time of the last knot (s): the end of the drive. */
double smc_protocol_t_end(const smc_protocol *pr);
/** First knot strictly after t (t_end if none). */
double smc_protocol_next_break(const smc_protocol *pr, double t);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
