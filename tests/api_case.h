/* One of the eight threaded designs of the embedding API's thread tests
 * (tests/test_api.c under Criterion, tests/tsan/api_threads.c under
 * ThreadSanitizer, where Criterion's runner does not start): wire count
 * 1..4 and thickness 2 or 1.6 mm on the self-accommodated strip. */
#ifndef SMC_TESTS_API_CASE_H
#define SMC_TESTS_API_CASE_H

#include "smc/api.h"

typedef struct {
    int k;              /* design 0..7 */
    double max, settled; /* its metrics (mm) */
    int rc;
} api_case;

static inline void api_case_run(api_case *c)
{
    smc_actuator *a;
    smc_error e = {0, ""};
    c->rc = smc_actuator_alloc_file("configs/paper-self-accommodated.ini", &a, &e);
    if (c->rc)
        return;
    c->rc = smc_actuator_set(a, "sma.wire_count", 1 + c->k % 4, &e) ||
            smc_actuator_set(a, "geometry.thickness_mm", c->k < 4 ? 2.0 : 1.6, &e) || smc_actuator_run(a, &e) ||
            smc_actuator_metric(a, "max_deflection_mm", &c->max, &e) ||
            smc_actuator_metric(a, "settled_deflection_mm", &c->settled, &e);
    smc_actuator_free(a);
}

static inline void *api_case_thread(void *arg)
{
    api_case_run(arg);
    return NULL;
}

#endif
