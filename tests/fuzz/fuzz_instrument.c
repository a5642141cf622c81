/* libFuzzer harness: the instrument CSV readers (DMA, isobaric, DSC) and the
 * curve analyses calibration runs on what they read.
 *
 * The first input byte chooses the reader (mod 3: 0 DMA, 1 isobaric, 2 DSC);
 * the rest is the CSV file.  A reader must fail cleanly (status and message,
 * the struct releasable) or fill its arrays with finite values; then the
 * analysis of that instrument runs: the tan-delta peak (DMA), the tangent
 * construction on the cycle (isobaric), the DSC tangent temperatures. */
#define _GNU_SOURCE
#include "fuzz_common.h"

#include <math.h>

#include "smc/instrument.h"
#include "studies/instrument_impl.h"

static fz_file in;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fz_init_gsl();
    fz_open(&in, "instrument");
    return 0;
}

static void all_finite(const double *v, size_t n)
{
    for (size_t i = 0; v && i < n; i++)
        if (!isfinite(v[i]))
            abort();
}

static void dma(void)
{
    smc_dma d;
    smc_error err = {0, ""};
    int rc = smc_dma_read(in.path, &d, &err);
    fz_check_status(rc, err.msg, sizeof err.msg);
    if (rc == SMC_OK) {
        if (d.n < 3 || !d.T_C || !d.storage_MPa || !d.line)
            abort();
        all_finite(d.T_C, d.n);
        all_finite(d.storage_MPa, d.n);
        double T, peak;
        rc = smc_dma_tan_delta_peak(&d, &T, &peak, &err);
        fz_check_status(rc, err.msg, sizeof err.msg);
    }
    smc_dma_clear(&d);
}

static void isobaric(void)
{
    smc_isobaric d;
    smc_error err = {0, ""};
    int rc = smc_isobaric_read(in.path, &d, &err);
    fz_check_status(rc, err.msg, sizeof err.msg);
    if (rc == SMC_OK) {
        if (d.n < 10 || d.turn >= d.n || !d.T_C || !d.strain || !d.stress_MPa || !d.line)
            abort();
        all_finite(d.T_C, d.n);
        all_finite(d.strain, d.n);
        all_finite(d.stress_MPa, d.n);
        smc_ttemps t;
        rc = smc_tangent_temps_cycle(d.T_C, d.strain, d.n, d.turn, d.heating_first, &t, &err);
        fz_check_status(rc, err.msg, sizeof err.msg);
    }
    smc_isobaric_clear(&d);
}

static void dsc(void)
{
    smc_dsc d;
    smc_error err = {0, ""};
    int rc = smc_dsc_read(in.path, &d, &err);
    fz_check_status(rc, err.msg, sizeof err.msg);
    if (rc == SMC_OK) {
        if (d.n < 20 || !d.T_C || !d.heat_flow_W_per_g || !d.heating || !d.line)
            abort();
        all_finite(d.T_C, d.n);
        all_finite(d.heat_flow_W_per_g, d.n);
        smc_ttemps t;
        rc = smc_dsc_temps(&d, &t, &err);
        fz_check_status(rc, err.msg, sizeof err.msg);
    }
    smc_dsc_clear(&d);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1 || size > 1 << 16)
        return -1;
    fz_set(&in, data + 1, size - 1);
    switch (data[0] % 3) {
    case 0: dma(); break;
    case 1: isobaric(); break;
    default: dsc(); break;
    }
    return 0;
}
