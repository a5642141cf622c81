/* libFuzzer harness: the measured-data CSV reader (the diagnosis' input).
 *
 * The input is a measured run: '#' metadata and "# set key = value" lines,
 * a header with time_s,deflection_mm (optional current_A, temperature_C)
 * and rows.  smc_measured_read must fail cleanly or give at least 2 rows of
 * finite numbers with a strictly increasing time; the run's "set" lines are
 * then applied to the registry defaults (smc_measured_apply_sets) and the set
 * checked (smc_config_finish), as smc diagnose does. */
#define _GNU_SOURCE
#include "fuzz_common.h"

#include <math.h>

#include "smc/config.h"
#include "smc/measured.h"

static fz_file in;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fz_init_gsl();
    fz_open(&in, "measured");
    return 0;
}

static void check_run(const smc_measured *m)
{
    if (m->n < 2 || !m->t_s || !m->deflection_mm || m->nmeta > SMC_MEASURED_MAX_META ||
        m->nsets > SMC_MEASURED_MAX_META)
        abort();
    for (size_t k = 0; k < m->n; k++) {
        if (!isfinite(m->t_s[k]) || !isfinite(m->deflection_mm[k]) || (k && !(m->t_s[k] > m->t_s[k - 1])))
            abort();
        if ((m->current_A && !isfinite(m->current_A[k])) || (m->temperature_C && !isfinite(m->temperature_C[k])))
            abort();
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 1 << 16)
        return -1;
    fz_set(&in, data, size);
    smc_measured *m = NULL;
    smc_error err = {0, ""};
    int rc = smc_measured_read(in.path, &m, &err);
    fz_check_status(rc, err.msg, sizeof err.msg);
    if (rc == SMC_OK) {
        check_run(m);
        smc_params p;
        smc_params_default(&p);
        rc = smc_measured_apply_sets(m, &p, &err);
        fz_check_status(rc, err.msg, sizeof err.msg);
        if (rc == SMC_OK) {
            rc = smc_config_finish(&p, &err);
            fz_check_status(rc, err.msg, sizeof err.msg);
        }
        smc_measured_free(m);
    }
    return 0;
}
