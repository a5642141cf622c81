/* The embedding API under ThreadSanitizer (make check-tsan): 8 threads,
 * each its own actuator (wire count 1..4, thickness 1.6 or 2 mm), against
 * the same runs made serially, and a gradient whose sensitivity groups and
 * difference runs go on 2 threads.  A plain program: Criterion's runner
 * does not start under TSan.  Exit 0 when every threaded run equals its
 * serial twin bit for bit and the gradients agree to 1e-3. */
#include <math.h>
#include <pthread.h>
#include <stdio.h>

#include <gsl/gsl_errno.h>

#include "smc/api.h"
#include "../api_case.h"

static int gradient(int threads, double g[3])
{
    static const char *const keys[3] = {"smp.E_r_MPa", "sma.E_A_MPa", "geometry.thickness_mm"};
    smc_actuator *a;
    smc_error e = {0, ""};
    int rc = smc_actuator_alloc_file("configs/paper-self-accommodated.ini", &a, &e);
    if (!rc)
        rc = smc_actuator_gradient(a, "max_deflection_mm", keys, 3, 0, threads, g, &e);
    if (rc)
        fprintf(stderr, "api_threads: gradient: %s\n", e.msg);
    smc_actuator_free(a);
    return rc;
}

int main(void)
{
    gsl_set_error_handler_off();
    api_case ser[8], par[8];
    pthread_t th[8];
    int bad = 0;
    for (int k = 0; k < 8; k++) {
        ser[k] = (api_case){.k = k};
        par[k] = (api_case){.k = k};
        api_case_run(&ser[k]);
    }
    for (int k = 0; k < 8; k++)
        if (pthread_create(&th[k], NULL, api_case_thread, &par[k]))
            return 2;
    for (int k = 0; k < 8; k++)
        pthread_join(th[k], NULL);
    for (int k = 0; k < 8; k++)
        if (ser[k].rc || par[k].rc || ser[k].max != par[k].max || ser[k].settled != par[k].settled) {
            fprintf(stderr, "api_threads: case %d: %.17g / %.17g serial, %.17g / %.17g threaded\n", k, ser[k].max,
                    ser[k].settled, par[k].max, par[k].settled);
            bad++;
        }
    double g1[3], g2[3];
    if (gradient(1, g1) || gradient(2, g2))
        return 1;
    /* the live keys run as one sensitivity set on 1 thread and as two on 2:
     * IDAS's corrector test spans the set, so they differ within the
     * sensitivities' accuracy (1.3e-4 for E_A) */
    for (int i = 0; i < 3; i++) {
        int off = !(fabs(g1[i] - g2[i]) <= 1e-3 * fabs(g1[i]));
        if (off)
            fprintf(stderr, "api_threads: gradient %d: %.17g (1 thread) vs %.17g (2)\n", i, g1[i], g2[i]);
        bad += off;
    }
    printf("api_threads: 8 actuators in 8 threads and a gradient on 2 threads: %s\n", bad ? "MISMATCH" : "equal to serial");
    return bad ? 1 : 0;
}
