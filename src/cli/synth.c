/* smc synth CONFIG [--set k=v ...] [--noise-mm S] [--noise-ar RHO] [--spike-rate P --spike-mm A]
 * [--truth-refine K] [--seed N] --out DATA.csv:
 * a synthetic measured run from the full model, in the measured-data format
 * (time_s,deflection_mm,current_A,temperature_C, with '#' metadata lines
 * naming every override), so users and tests can make data with a known
 * effect. */
#include <math.h>
#include <string.h>
#include <stdio.h>
#include <stdlib.h>

#include "cli.h"
#include "commands.h"
#include "smc/measured.h"
#include "smc/metrics.h"
#include "smc/simulate.h"
#include "studies/warn.h"

static int write_data(FILE *f, const smc_cli_args *a, const smc_params *p, const smc_trajectory *tr,
                      const smc_noise *nz, int refine, int blind)
{
    fprintf(f, "# smc synth %s\n# config = %s\n# noise_mm = %g\n# seed = %lu\n", SMC_VERSION, a->pos[0], nz->noise_mm,
            nz->seed);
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
    if (refine > 1) { /* the truth's discretisation (not a "set": the diagnosis keeps its own) */
        fprintf(f, "# truth_refine = %d\n", refine);
        if (!blind)
            fprintf(f, "# truth_refine.beam.elements = %d\n# truth_refine.section.sma_cells = %d\n"
                       "# truth_refine.section.smp_thickness_cells = %d\n# truth_refine.solver.rtol = %g\n"
                       "# truth_refine.solver.atol = %g\n",
                    p->beam.elements, p->section.sma_cells, p->section.smp_thickness_cells, p->solver.rtol,
                    p->solver.atol);
    }
    int heat = p->thermal.model == SMC_THERMAL_CONDUCTION;
    fprintf(f, "# temperature_C is the %s\n", heat ? "upper-surface mean (what an IR camera sees)" : "uniform temperature");
    smc_error err;
    return smc_measured_write_rows_noise(f, tr, heat, nz, &err);
}

int smc_cmd_synth(int argc, char **argv)
{
    smc_cli_args a;
    const char *noise_t = NULL, *seed_t = NULL, *blind = NULL, *ar_t = NULL, *rate_t = NULL, *spike_t = NULL,
               *refine_t = NULL;
    const smc_cli_opt opts[] = {{"--noise-mm", 1, &noise_t},    {"--seed", 1, &seed_t},
                                {"--blind", 0, &blind},         {"--noise-ar", 1, &ar_t},
                                {"--spike-rate", 1, &rate_t},   {"--spike-mm", 1, &spike_t},
                                {"--truth-refine", 1, &refine_t}};
    int ex = smc_cli_parse(argc, argv, SMC_CLI_SET | SMC_CLI_OUT | SMC_CLI_STRICT, opts, sizeof opts / sizeof opts[0], &a);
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
    double rho = 0, rate = 0, spike = 0, refine = 1;
    if (ar_t) { /* [0, 1): smc_cli_number's ranges are closed */
        char *end;
        rho = strtod(ar_t, &end);
        if (end == ar_t || *end || !isfinite(rho))
            return smc_cli_usage("synth", "--noise-ar '%s' is not a number; allowed: [0, 1)", ar_t);
        if (!(rho >= 0 && rho < 1))
            return smc_cli_usage("synth", "--noise-ar %s is out of range; allowed: [0, 1)", ar_t);
    }
    if ((rate_t && (ex = smc_cli_number("synth", "--spike-rate", rate_t, 0, 0.5, &rate))) ||
        (spike_t && (ex = smc_cli_number("synth", "--spike-mm", spike_t, 0, 1e3, &spike))) ||
        (refine_t && (ex = smc_cli_number("synth", "--truth-refine", refine_t, 1, SMC_REFINE_MAX, &refine))))
        return ex;
    if (refine != floor(refine))
        return smc_cli_usage("synth", "--truth-refine %s is not an integer; allowed: integers in [1, %d]", refine_t,
                             SMC_REFINE_MAX);
    if ((rate > 0) != (spike > 0))
        return smc_cli_usage("synth", "--spike-rate P and --spike-mm A go together (both > 0), got %s",
                             rate > 0 ? "no --spike-mm" : "no --spike-rate");
    const smc_noise nz = {noise, rho, rate, spike, (unsigned long)seed};
    smc_params p;
    smc_warnings w;
    smc_warnings_clear(&w);
    smc_error err = {0, ""};
    if ((ex = smc_cli_load(&a, a.pos[0], &p)))
        return ex;
    if (smc_measured_refine(&p, (int)refine, &err))
        return smc_cli_usage("synth", "--truth-refine %s is out of range for this config: %s", refine_t, err.msg);
    if ((ex = smc_cli_check_inputs(&a, &p, &w)))
        return ex;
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
                               write_data(out.fp, &a, &p, res->trajectory, &nz, (int)refine, blind != NULL) == SMC_OK);
    }
    smc_result_free(res);
    return ex;
}
