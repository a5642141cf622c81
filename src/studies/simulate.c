/* The simulation driver (smc/simulate.h): drive -> model -> solve ->
 * measurement chain -> metrics, the one pipeline every caller goes through. */
#include "smc/simulate.h"

#include <stdlib.h>
#include <string.h>

#include "engine/effects.h"
#include "util/params_impl.h"
#include "engine/model.h"
#include "engine/solver.h"
#include "studies/simulate_offsets.h"
#include "util/internal.h"

smc_sim_opts smc_sim_opts_default(void)
{
    smc_sim_opts o;
    memset(&o, 0, sizeof o);
    o.metrics = 1;
    o.periodic_tol_mm = -1;
    return o;
}

void smc_result_free(smc_result *r)
{
    if (!r)
        return;
    smc_trajectory_free(r->trajectory);
    smc_metrics_clear(&r->metrics);
    smc_protocol_free(r->own_protocol);
    free(r);
}

/* Every offset a field a sensitivity can carry. */
static int check_offsets(const size_t *off, size_t ns, smc_error *err)
{
    for (size_t i = 0; i < ns; i++)
        if (smc_model_param_sens_kind(off[i]) == SMC_SENS_NONE) {
            const smc_param_info *pi = smc_param_by_offset(off[i]);
            return smc_error_set(err, SMC_EINVAL, "sensitivities: %s%s%s is not a parameter a sensitivity can "
                                 "carry (a double key of the law constants, geometry, wire layout, thermal network "
                                 "or drive amplitudes)", pi ? pi->section : "offset", pi ? "." : " ",
                                 pi ? pi->key : "?");
        }
    return SMC_OK;
}

/* The model of p solved over r's drive into r's trajectory, the measurement
 * chain applied (with the model's parameters, as the solver once did). */
static int solve(const smc_params *p, const smc_sim_opts *o, const size_t *off, size_t ns, smc_result *r,
                 smc_error *err)
{
    smc_model *m = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_model_alloc(p, &m, err));
    smc_solve_opts so = {.samples = o->samples ? o->samples
                                               : (size_t)p->output.samples_per_cycle * (size_t)p->protocol.cycles,
                         .shape_times = o->shape_times, .nshape_times = o->nshape_times, .log = o->log,
                         .progress = o->progress, .progress_user = o->progress_user, .sens_offsets = off,
                         .nsens = ns};
    SMC_TRY(smc_solve(m, r->protocol, &so, &r->trajectory, err));
    SMC_TRY(smc_measurement_apply(smc_model_params(m), r->trajectory, err));
done:
    smc_model_free(m);
    return rc;
}

int smc_simulate_offsets(const smc_params *p, const smc_sim_opts *o, const size_t *offsets, size_t ns,
                         smc_result **out, smc_error *err)
{
    smc_sim_opts def = smc_sim_opts_default();
    if (!o)
        o = &def;
    *out = NULL;
    smc_result *r = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&r, 1, sizeof *r, err, "simulate"));
    SMC_TRY(check_offsets(offsets, ns, err));
    if (!o->protocol)
        SMC_TRY(smc_protocol_alloc(p, &r->own_protocol, err));
    r->protocol = o->protocol ? o->protocol : r->own_protocol;
    SMC_TRY(solve(p, o, offsets, ns, r, err));
    double tol = o->periodic_tol_mm < 0 ? p->cycles.periodic_tol_mm : o->periodic_tol_mm;
    if (o->metrics)
        SMC_TRY(smc_metrics_compute(r->trajectory, r->protocol, tol, &r->metrics, err));
    *out = r;
    r = NULL;
done:
    smc_result_free(r);
    return rc;
}

/* The fields of the sensitivity keys (a double registry key each). */
static int key_offsets(const char *const *keys, size_t ns, size_t *off, smc_error *err)
{
    for (size_t i = 0; i < ns; i++) {
        const char *key = keys ? keys[i] : NULL;
        const smc_param_info *pi = key ? smc_param_find(key, NULL) : NULL;
        if (!pi)
            return smc_error_set(err, SMC_EKEY, "sensitivities: unknown parameter '%s'", key ? key : "(null)");
        if (pi->type != SMC_PT_DOUBLE)
            return smc_error_set(err, SMC_EINVAL, "sensitivities: %s is not a continuous parameter", key);
        off[i] = pi->offset;
    }
    return SMC_OK;
}

int smc_simulate(const smc_params *p, const smc_sim_opts *o, smc_result **out, smc_error *err)
{
    size_t ns = o ? o->nsens : 0, *off = NULL;
    if (!ns)
        return smc_simulate_offsets(p, o, NULL, 0, out, err);
    *out = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&off, ns, sizeof *off, err, "simulate"));
    SMC_TRY(key_offsets(o->sens_keys, ns, off, err));
    SMC_TRY(smc_simulate_offsets(p, o, off, ns, out, err));
done:
    free(off);
    return rc;
}
