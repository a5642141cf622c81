/* Diagnosis benchmark (make bench): one 3-cycle run of the blind design
 * (self-accommodated strip on its config's gauss sections, 30 s + 30 s cycles) with a
 * hidden viscoelastic SMP and 0.2 mm noise, diagnosed with every default
 * candidate on all CPUs.  Target: under 60 s on the 2-core machine. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <gsl/gsl_errno.h>

#include "smc/config.h"
#include "smc/diagnose.h"
#include "engine/model.h"
#include "engine/solver.h"

static const char *const sets[] = {"output.samples_per_cycle=120",
                                   "protocol.heat_time_s=30", "protocol.cool_time_s=30", "protocol.cycles=3"};
static const char *const hidden[] = {"effects.viscoelastic=on", "effects.visco_modulus_MPa=400", "effects.visco_tau_s=5"};

static int load(smc_params *p, int with_hidden, smc_error *e)
{
    int rc = smc_config_load("configs/paper-self-accommodated.ini", p, e);
    for (size_t i = 0; !rc && i < sizeof sets / sizeof sets[0]; i++)
        rc = smc_config_apply_set(p, sets[i], e);
    for (size_t i = 0; !rc && with_hidden && i < sizeof hidden / sizeof hidden[0]; i++)
        rc = smc_config_apply_set(p, hidden[i], e);
    return rc ? rc : smc_config_finish(p, e);
}

static int write_data(const char *path, smc_error *e)
{
    smc_params p;
    smc_model *m = NULL;
    smc_protocol *pr = NULL;
    smc_trajectory *tr = NULL;
    int rc = load(&p, 1, e);
    if (!rc)
        rc = smc_protocol_alloc(&p, &pr, e);
    if (!rc)
        rc = smc_model_alloc(&p, &m, e);
    smc_solve_opts o = {.samples = (size_t)p.output.samples_per_cycle * (size_t)p.protocol.cycles};
    if (!rc)
        rc = smc_solve(m, pr, &o, &tr, e);
    FILE *f = rc ? NULL : fopen(path, "w");
    if (f) {
        fputs("# set protocol.heat_time_s = 30\n# set protocol.cool_time_s = 30\n# set protocol.cycles = 3\n", f);
        rc = smc_measured_write_rows(f, tr, 0, 0.2, 5);
        fclose(f);
    }
    smc_trajectory_free(tr);
    smc_model_free(m);
    smc_protocol_free(pr);
    return rc;
}

int main(void)
{
    gsl_set_error_handler_off();
    smc_error e = {0, ""};
    char path[] = "/tmp/smc-bench-diagnose-XXXXXX";
    int fd = mkstemp(path);
    if (fd < 0)
        return 1;
    close(fd);
    smc_params nom;
    smc_measured *run = NULL;
    smc_diagnosis *d = NULL;
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    smc_diag_opts o = {.threads = ncpu > 0 ? (int)ncpu : 1, .seed = 1};
    int rc = write_data(path, &e);
    if (!rc)
        rc = load(&nom, 0, &e);
    if (!rc)
        rc = smc_measured_read(path, &run, &e);
    if (!rc)
        rc = smc_diagnose(&nom, &run, 1, NULL, 0, &o, &d, &e);
    remove(path);
    if (rc) {
        fprintf(stderr, "bench_diagnose: %s\n", e.msg);
        return 1;
    }
    printf("diagnosis of one 3-cycle run (%zu samples), %zu candidates on %d threads: %.1f s wall (target < 60 s)\n",
           run->n, d->ncand, o.threads, d->wall_s);
    for (size_t i = 0; i < d->ncand; i++)
        printf("  %-34s %5ld model runs %6.1f s  %s\n", d->cand[i].name, d->cand[i].model_runs, d->cand[i].wall_s,
               d->cand[i].status ? d->cand[i].msg : "");
    printf("winner: %s (%s)\n", d->best >= 0 ? d->cand[d->best].name : "none", smc_diag_verdict_name(d->verdict));
    smc_diagnosis_free(d);
    smc_measured_free(run);
    return 0;
}
