/* Cost of IDAS forward sensitivities against plain runs (make bench): the
 * figure behind the diagnosis's choice of difference Jacobians.  For each
 * design (the diagnosis benchmark's coarse self-accommodated strip, and a
 * second config given on the command line, e.g. the development set's
 * nominal.ini), one 3-cycle run with k = 0..5 sensitivities (T_g, A_s, A_f,
 * M_s, M_f), 5 repetitions each; the wall time per run
 * and its ratio to the plain run. */
#include <stddef.h>
#include <stdio.h>

#include "timer.h"
#include "smc/config.h"
#include "smc/simulate.h"

#include <gsl/gsl_errno.h>

static const char *const keys[5] = {"smp.Tg_C", "sma.As_C", "sma.Af_C", "sma.Ms_C", "sma.Mf_C"};

/* Mean wall time of one run with k sensitivities (ms); < 0 on failure. */
static double run_ms(const smc_params *p, size_t k, int reps, long *steps, smc_error *e)
{
    double t0 = bench_now_s();
    for (int r = 0; r < reps; r++) {
        smc_result *res = NULL;
        smc_sim_opts o = smc_sim_opts_default();
        o.samples = 360;
        o.sens_keys = keys;
        o.nsens = k;
        o.metrics = 0; /* the solve's cost alone */
        int rc = smc_simulate(p, &o, &res, e);
        if (!rc)
            *steps = res->trajectory->stats.steps;
        smc_result_free(res);
        if (rc)
            return -1;
    }
    return (bench_now_s() - t0) / reps * 1e3;
}

static int design(const char *config, const char *sets, smc_error *e)
{
    smc_params p;
    if (smc_config_load(config, &p, e) || smc_config_apply_sets(&p, sets, e) || smc_config_finish(&p, e))
        return 1;
    long steps = 0;
    double plain = run_ms(&p, 0, 5, &steps, e);
    if (plain < 0)
        return 1;
    printf("%s (%s): plain run %.1f ms, %ld steps\n", config, sets, plain, steps);
    for (size_t k = 1; k <= 5; k++) {
        double ms = run_ms(&p, k, 5, &steps, e);
        if (ms < 0)
            return 1;
        printf("  %zu sensitivities: %.1f ms = %.2f plain runs (differences: %zu)\n", k, ms, ms / plain, k);
    }
    return 0;
}

int main(int argc, char **argv)
{
    gsl_set_error_handler_off();
    smc_error e = {0, ""};
    const char *coarse = "section.sma_cells=8 section.smp_thickness_cells=12 output.samples_per_cycle=120 "
                         "protocol.heat_time_s=30 protocol.cool_time_s=30 protocol.cycles=3";
    if (design("configs/paper-self-accommodated.ini", coarse, &e) ||
        (argc > 1 && design(argv[1], "protocol.cycles=3", &e))) {
        fprintf(stderr, "bench_sens_cost: %s\n", e.msg);
        return 1;
    }
    return 0;
}
