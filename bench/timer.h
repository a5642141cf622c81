/* Monotonic wall clock for the benchmarks and the blind suite (the
 * library's own smc_now_s is internal). */
#ifndef SMC_BENCH_TIMER_H
#define SMC_BENCH_TIMER_H

#include <time.h>

static inline double bench_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

#endif
