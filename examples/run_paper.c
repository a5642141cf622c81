/* The smallest embedding of smc: the paper's actuator from its config, one
 * heating/cooling run, the two numbers the paper reports, freed.
 *
 *   build/run_paper [CONFIG]     (default configs/paper.ini, run from the checkout)
 *
 * Expected output: examples/run_paper.out (tests/test_examples.c runs this
 * program and compares).  Deflections are printed to 1e-6 mm, far below the
 * model's own error (docs/verification.md) and far above round-off, so the
 * text is the same wherever the same libraries run it.  Exit status 0, or 1
 * with the library's message on stderr. */
#include <stdio.h>

#include <gsl/gsl_errno.h>

#include "smc/api.h"

int main(int argc, char **argv)
{
    const char *config = argc > 1 ? argv[1] : "configs/paper.ini";
    smc_actuator *a = NULL;
    smc_error err = {0, ""};
    double max_mm = 0, settled_mm = 0;
    gsl_set_error_handler_off(); /* the library reports GSL failures as smc_error */
    int rc = smc_actuator_alloc_file(config, &a, &err);
    if (!rc)
        rc = smc_actuator_run(a, &err);
    if (!rc)
        rc = smc_actuator_metric(a, "max_deflection_mm", &max_mm, &err);
    if (!rc)
        rc = smc_actuator_metric(a, "settled_deflection_mm", &settled_mm, &err);
    smc_actuator_free(a);
    if (rc) {
        fprintf(stderr, "run_paper: %s\n", err.msg);
        return 1;
    }
    printf("%s\n", config);
    printf("max deflection:     %.6f mm\n", max_mm);
    printf("settled deflection: %.6f mm\n", settled_mm);
    return 0;
}
