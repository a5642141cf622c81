/* Advanced tier: temperature drives, the paper's linear ramp cycles, current
 * pulses or a CSV table time_s,temperature_C, as the metrics (smc/metrics.h)
 * read a run's cycles from them.  T(t) is piecewise linear; its rate is taken
 * right-continuous, so at a breakpoint T_dot is that of the next segment
 * (the solver's per-step variants are private: src/engine/protocol_impl.h). */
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
/** Time of the last knot (s): the end of the drive. */
double smc_protocol_t_end(const smc_protocol *pr);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
