/* Temperature drives: the paper's linear ramp cycles or a CSV table
 * time_s,temperature_C.  T(t) is piecewise linear; its rate is taken
 * right-continuous, so at a breakpoint T_dot is that of the next segment. */
#ifndef SMC_PROTOCOL_H
#define SMC_PROTOCOL_H

#include <stddef.h>
#include "smc/common.h"
#include "smc/params.h"

typedef struct smc_protocol {
    size_t n;        /* knots */
    double *t, *T;   /* knot times (s) and temperatures (degC), t strictly increasing */
    int cycles;      /* heating/cooling cycles the knots describe */
    double *cycle_start, *cycle_heat_end; /* per cycle: start time, end of heating (s) */
} smc_protocol;

int smc_protocol_alloc(const smc_params *p, smc_protocol **out, smc_error *err);
/* From explicit knots (tables, tests). One cycle. */
int smc_protocol_alloc_knots(const double *t, const double *T, size_t n, smc_protocol **out,
                             smc_error *err);
void smc_protocol_free(smc_protocol *pr);

/* Temperature at t and its rate (right-continuous). */
double smc_protocol_eval(const smc_protocol *pr, double t, double *T_dot);
double smc_protocol_t_end(const smc_protocol *pr);
/* First knot strictly after t (t_end if none). */
double smc_protocol_next_break(const smc_protocol *pr, double t);

#endif
