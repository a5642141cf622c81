/* smc synth CONFIG [--set k=v ...] [--noise-mm S] [--seed N] --out DATA.csv:
 * a synthetic measured run from the full model, in the measured-data format
 * (time_s,deflection_mm,current_A,temperature_C, with '#' metadata lines
 * naming every override), so users and tests can make data with a known
 * effect. */
#include <math.h>
#include <string.h>
#include <stdio.h>

#include "cli.h"
#include "commands.h"
#include "smc/measured.h"
#include "smc/metrics.h"
#include "smc/simulate.h"
#include "studies/warn.h"

static int write_data(FILE *f, const smc_cli_args *a, const smc_params *p, const smc_trajectory *tr,
                      double noise, unsigned long seed, int blind)
{
    fprintf(f, "# smc synth %s\n# config = %s\n# noise_mm = %g\n# seed = %lu\n", SMC_VERSION, a->pos[0], noise, seed);
    for (int i = 0; i < a->nsets; i++) {
        char key[128];
        const char *eq = strchr(a->sets[i], '=');
        snprintf(key, sizeof key, "%.*s", eq ? (int)(eq - a->sets[i]) : 0, a->sets[i]);
        /* drive settings are per-run overrides; the rest is the truth behind the
         * data, kept as metadata so a diagnosis is not told it (--blind: omitted) */
        if (!strncmp(key, "protocol.", 9))
            fprintf(f, "# set %s = %s\n", key, eq ? eq + 1 : "");
        else if (!blind)
            fprintf(f, "# truth.%s = %s\n", key, eq ? eq + 1 : "");
    }
    int heat = p->thermal.model == SMC_THERMAL_CONDUCTION;
    fprintf(f, "# temperature_C is the %s\n", heat ? "upper-surface mean (what an IR camera sees)" : "uniform temperature");
    return smc_measured_write_rows(f, tr, heat, noise, seed);
}

int smc_cmd_synth(int argc, char **argv)
{
    smc_cli_args a;
    const char *noise_t = NULL, *seed_t = NULL, *blind = NULL;
    const smc_cli_opt opts[] = {{"--noise-mm", 1, &noise_t}, {"--seed", 1, &seed_t}, {"--blind", 0, &blind}};
    int ex = smc_cli_parse(argc, argv, SMC_CLI_SET | SMC_CLI_OUT | SMC_CLI_STRICT, opts, 3, &a);
    if (ex)
        return ex;
    if (a.npos != 1)
        return smc_cli_usage("synth", "expected one CONFIG file, got %d arguments", a.npos);
    if (!a.out)
        return smc_cli_usage("synth", "--out DATA.csv is required");
    double noise = 0, seed = 1;
    if ((noise_t && (ex = smc_cli_number("synth", "--noise-mm", noise_t, 0, 1e3, &noise))) ||
        (seed_t && (ex = smc_cli_number("synth", "--seed", seed_t, 0, 4294967295.0, &seed))))
        return ex;
    smc_params p;
    smc_warnings w;
    smc_warnings_clear(&w);
    if ((ex = smc_cli_load(&a, a.pos[0], &p)) || (ex = smc_cli_check_inputs(&a, &p, &w)))
        return ex;
    smc_error err = {0, ""};
    smc_result *res = NULL;
    smc_cli_out out;
    /* open (a temporary file next to) DATA.csv first: an unwritable place
     * fails before the simulation; a failed simulation removes it */
    if ((ex = smc_cli_out_open("synth", a.out, &out)))
        return ex;
    smc_sim_opts o = smc_sim_opts_default();
    o.metrics = 0; /* the data's rows only */
    int rc = smc_simulate(&p, &o, &res, &err);
    if (rc) {
        smc_cli_out_close("synth", &out, 0);
        ex = smc_cli_fail("synth", &err, smc_cli_exit_code(rc));
    } else {
        ex = smc_cli_out_close("synth", &out,
                               write_data(out.fp, &a, &p, res->trajectory, noise, (unsigned long)seed, blind != NULL) == SMC_OK);
    }
    smc_result_free(res);
    return ex;
}
