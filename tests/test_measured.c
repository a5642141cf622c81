/* Measured-run files: what smc synth writes reads back with its overrides;
 * bad data names the file and line. */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "fixtures.h"
#include "smc/config.h"
#include "smc/measured.h"

Test(measured, synth_output_reads_back_with_its_overrides, .timeout = 60)
{
    char dir[FX_DIR], out[FX_PATH];
    fx_mkdtemp(dir);
    snprintf(out, sizeof out, "%s/run.csv", dir);
    /* a drive override is a per-run "set"; a model override only truth metadata */
    const char *args[] = {"synth", "configs/paper.ini", "--set", "protocol.T_max_C=90", "--set", "smp.Tg_C=42",
                          "--out", out, NULL};
    cr_assert_eq(fx_run_smc(dir, args), 0);
    smc_measured *m;
    smc_error e = {0, ""};
    cr_assert_eq(smc_measured_read(out, &m, &e), SMC_OK, "%s", e.msg);
    cr_expect_eq(m->n, 241);
    cr_expect(m->current_A && m->temperature_C);
    cr_expect_eq(m->nsets, 1);
    cr_expect_str_eq(m->sets[0], "protocol.T_max_C=90");
    int truth = 0;
    for (size_t i = 0; i < m->nmeta; i++)
        truth |= !strcmp(m->meta_key[i], "truth.smp.Tg_C") && !strcmp(m->meta_value[i], "42");
    cr_expect(truth, "the model override is kept as truth.smp.Tg_C = 42");
    smc_params p;
    cr_assert_eq(smc_config_load("configs/paper.ini", &p, &e), SMC_OK);
    cr_assert_eq(smc_measured_apply_sets(m, &p, &e), SMC_OK, "%s", e.msg);
    cr_expect(fabs(p.protocol.T_max_C - 90) < 1e-12 && fabs(p.smp.Tg_C - 44.59) < 1e-12);
    smc_measured_free(m);
    fx_rmtree(dir);
}

Test(measured, bad_rows_name_file_and_line)
{
    static const struct { const char *text, *expect; } bad[] = {
        {"time_s,deflection_mm\n0,0\n1,abc\n", ":3"},
        {"time_s,deflection_mm\n0,0\n1,nan\n", ":3"},
        {"time_s,deflection_mm\n0,0\n2,1\n1,2\n", ":4: time_s = 1 does not increase"},
        {"time_s,current_A\n0,0\n1,2\n", "deflection_mm"},
        {"# set smp.Tg_CC = 40\ntime_s,deflection_mm\n0,0\n1,1\n", "did you mean"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        char dir[FX_DIR], path[FX_PATH];
        fx_mkdtemp(dir);
        fx_write(dir, "d.csv", bad[k].text, path);
        smc_measured *m = NULL;
        smc_error e = {0, ""};
        int rc = smc_measured_read(path, &m, &e);
        if (rc == SMC_OK) { /* the override is checked when applied */
            smc_params p;
            smc_params_default(&p);
            rc = smc_measured_apply_sets(m, &p, &e);
            cr_expect(strstr(e.msg, "d.csv:1"), "case %zu: %s", k, e.msg);
            smc_measured_free(m);
        }
        cr_expect_neq(rc, SMC_OK, "case %zu accepted", k);
        cr_expect(strstr(e.msg, bad[k].expect) && strstr(e.msg, "d.csv"), "case %zu: %s", k, e.msg);
        fx_rmtree(dir);
    }
}
