/* The actuator DAE's model: allocation, parameters, layout, the residual
 * F(t, y, y') and the sampled outputs (model.h).  Its Jacobian is in
 * model_jacobian.c, root functions and the active set in model_modes.c,
 * over model_impl.h. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "engine/model_impl.h"

const smc_params *smc_model_params(const smc_model *m) { return &m->p; }

double *smc_model_param_field(smc_model *m, size_t offset)
{
    return (double *)((char *)&m->p + offset);
}

#define OFF(f) offsetof(smc_params, f)
/* Double parameters the residual reads through m->p on every call. */
static const size_t live_fields[] = {
    OFF(sma.Ms_C), OFF(sma.Mf_C), OFF(sma.As_C), OFF(sma.Af_C), OFF(sma.CA_MPa_per_C), OFF(sma.CM_MPa_per_C),
    OFF(sma.H), OFF(sma.H_min), OFF(sma.H_sat), OFF(sma.k_t_per_MPa), OFF(sma.sigma_crit_MPa), OFF(sma.E_A_MPa),
    OFF(sma.E_M_MPa), OFF(sma.n1), OFF(sma.n2), OFF(sma.n3), OFF(sma.n4), OFF(smp.E_g_MPa), OFF(smp.E_r_MPa),
    OFF(smp.Tg_C), OFF(smp.u_per_C), OFF(smp.v_per_C), OFF(smp.Th_C), OFF(smp.Tl_C), OFF(sma.abs_smoothing_MPa),
    /* recorded, never read: stepped in place their F_p is 0 at the cost of one residual, not two twins */
    OFF(sma.nu), OFF(smp.nu_g), OFF(smp.nu_r),
    OFF(effects.alpha_sma_M_per_K), OFF(effects.alpha_sma_A_per_K), OFF(effects.alpha_smp_g_per_K),
    OFF(effects.alpha_smp_r_per_K), OFF(effects.visco_modulus_MPa), OFF(effects.visco_tau_s), OFF(effects.wlf_C1),
    OFF(effects.wlf_C2_K), OFF(effects.bond_stiffness_N_per_mm2)};

/* Double parameters no twin model can differentiate: the numerics, the
 * drive's durations (they move its breakpoints and the samples), and the
 * measurement chain (applied to the trajectory after the solve). */
static const size_t no_sens_fields[] = {
    OFF(solver.rtol), OFF(solver.atol), OFF(solver.max_step_s), OFF(cycles.periodic_tol_mm),
    OFF(protocol.heat_time_s), OFF(protocol.hold_hot_s), OFF(protocol.cool_time_s), OFF(protocol.hold_cold_s),
    OFF(effects.measurement_lag_s), OFF(effects.measurement_offset_mm), OFF(effects.measurement_scale)};
#undef OFF

static int in_list(const size_t *list, size_t n, size_t offset)
{
    for (size_t i = 0; i < n; i++)
        if (list[i] == offset)
            return 1;
    return 0;
}

int smc_model_param_sens_kind(size_t offset)
{
    const smc_param_info *pi = smc_param_by_offset(offset);
    if (!pi || pi->type != SMC_PT_DOUBLE)
        return SMC_SENS_NONE;
    if (in_list(live_fields, sizeof live_fields / sizeof live_fields[0], offset))
        return SMC_SENS_LIVE;
    if (in_list(no_sens_fields, sizeof no_sens_fields / sizeof no_sens_fields[0], offset))
        return SMC_SENS_NONE;
    return SMC_SENS_TWIN;
}

const smc_beam *smc_model_beam(const smc_model *m) { return &m->beam; }
const smc_section *smc_model_section(const smc_model *m) { return m->sec; }
size_t smc_model_size(const smc_model *m) { return m->n; }

static int alloc_common(const smc_params *p, smc_model **out, smc_error *err)
{
    smc_model *m = NULL;
    int rc = smc_alloc(&m, 1, sizeof *m, err, "model");
    if (rc)
        return rc;
    m->p = *p;
    m->p.sma.series_bond_factor = p->effects.imperfect_bond && p->effects.bond_model == SMC_BOND_SERIES
                                      ? 1.0 / p->effects.bond_strain_ratio - 1.0
                                      : 0.0;
    m->load_scale = 1.0;
    m->T_const = p->protocol.room_temperature_C;
    smc_smp_glass_init(&m->p.smp, &m->glass);
    m->t_from = INFINITY; /* right-continuous drive until a solver says where its steps start */
    *out = m;
    return SMC_OK;
}

/* Beam layout and the per-element workspace, once the section is known. */
static int alloc_work(smc_model *m, smc_error *err)
{
    int ne = m->p.beam.elements;
    smc_beam_init(&m->beam, ne, m->p.geometry.length_mm, m->p.beam.supports, m->sec->nstate);
    size_t nf = (size_t)ne * (m->sec->n_sma ? m->sec->n_sma : 1);
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&m->mode, nf, sizeof *m->mode, err, "model"));
    SMC_TRY(smc_alloc(&m->pin, nf, sizeof *m->pin, err, "model"));
    SMC_TRY(smc_alloc(&m->fsub, nf, sizeof *m->fsub, err, "model"));
    SMC_TRY(smc_alloc(&m->sig_root, nf, sizeof *m->sig_root, err, "model"));
    SMC_TRY(smc_alloc(&m->snap, nf, sizeof *m->snap, err, "model"));
    SMC_TRY(smc_alloc(&m->br, nf, sizeof *m->br, err, "model"));
    SMC_TRY(smc_alloc(&m->N, 7 * (size_t)ne, sizeof *m->N, err, "model")); /* N, M, dN (2 per element), dM (2), Nw */
    m->M = m->N + ne;
    m->dN = m->M + ne;
    m->dM = m->dN + 2 * ne;
    m->Nw = m->dM + 2 * ne;
    m->boff = m->beam.n;
    m->nslip = m->p.effects.imperfect_bond && m->p.effects.bond_model == SMC_BOND_SHEAR_LAG && m->sec->n_sma ? (size_t)ne + 1 : 0;
done:
    return rc;
}

/* Temperature slots and the thermal block after the beam unknowns. */
static int alloc_thermal(smc_model *m, smc_error *err)
{
    int rc = SMC_OK;
    if (m->p.thermal.model == SMC_THERMAL_CONDUCTION)
        SMC_TRY(smc_thermal_alloc(&m->p, m->sec, &m->th, err));
    m->toff = m->boff + m->nslip;
    m->n = m->toff + (m->th ? m->th->n : 0);
    m->nslot = m->th ? m->th->n : 1;
    size_t nw = m->th ? m->th->nwire : 0;
    SMC_TRY(smc_alloc(&m->slot, m->sec->n + 1, sizeof *m->slot, err, "model"));
    SMC_TRY(smc_alloc(&m->mode_slot, m->nslot, sizeof *m->mode_slot, err, "model"));
    SMC_TRY(smc_alloc(&m->snap_slot, m->nslot, sizeof *m->snap_slot, err, "model"));
    SMC_TRY(smc_alloc(&m->Ts, 2 * m->nslot, sizeof *m->Ts, err, "model"));
    SMC_TRY(smc_alloc(&m->thermo, m->nslot, sizeof *m->thermo, err, "model"));
    SMC_TRY(smc_alloc(&m->xiw, 2 * nw + 2, sizeof *m->xiw, err, "model"));
    m->Tds = m->Ts + m->nslot;
    m->xiwd = m->xiw + nw + 1;
    for (size_t i = 0; m->th && i < m->sec->n; i++)
        m->slot[i] = m->th->node_of_fibre[i];
done:
    return rc;
}

/* Effects that change the section or the loads once (engine/effects.h lists them). */
static void apply_static_effects(smc_model *m)
{
    const smc_params *p = &m->p;
    double w = 0; /* weight per length, N/mm: rho [g/cm^3] = 1e-6 kg/mm^3 */
    for (size_t i = 0; i < m->sec->n; i++) {
        smc_fibre *f = &m->sec->fib[i];
        if (f->material == SMC_MAT_SMP && p->effects.print_prestrain)
            f->prestrain = p->effects.prestrain + p->effects.prestrain_gradient_per_mm * f->z_mm;
        double rho = f->material == SMC_MAT_SMA ? p->sma.density_g_per_cm3 : p->smp.density_g_per_cm3;
        w += 1e-6 * rho * p->effects.gravity_m_per_s2 * f->area_mm2;
    }
    /* a positive curvature puts the mid-span below the chord (-y): opposing it pushes +y */
    if (p->effects.self_weight)
        m->loads.q_y_N_per_mm += p->effects.gravity_sense == SMC_GRAVITY_OPPOSES ? w : -w;
    if (p->effects.ground_contact) { /* on the ground, gravity pulls down (-y) whatever the sense */
        m->loads.ground_k_N_per_mm2 = p->effects.ground_stiffness_N_per_mm2;
        m->loads.ground_w_mm = p->effects.ground_smoothing_mm;
        if (p->effects.self_weight && p->effects.gravity_sense == SMC_GRAVITY_OPPOSES)
            m->loads.q_y_N_per_mm -= 2 * w;
    }
}

/* What every model needs once its section exists: the per-element and per-fibre
 * work arrays, the heat network (if any) and the effects that change the
 * section or the loads once. */
static int finish_alloc(smc_model *m, smc_error *err)
{
    int rc = alloc_work(m, err);
    if (rc)
        return rc;
    if ((rc = alloc_thermal(m, err)))
        return rc;
    apply_static_effects(m);
    return SMC_OK;
}

int smc_model_alloc(const smc_params *p, smc_model **out, smc_error *err)
{
    smc_model *m = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_params_validate(p, err));
    SMC_TRY(alloc_common(p, &m, err));
    SMC_TRY(smc_section_alloc(p, &m->sec, err));
    SMC_TRY(finish_alloc(m, err));
    *out = m;
    m = NULL;
done:
    smc_model_free(m);
    return rc;
}

int smc_model_alloc_elastic(const smc_params *p, double E_MPa, int nz, smc_model **out,
                            smc_error *err)
{
    smc_model *m = NULL;
    int rc = SMC_OK;
    SMC_TRY(alloc_common(p, &m, err));
    m->p.thermal.model = SMC_THERMAL_ISOTHERMAL;
    SMC_TRY(smc_section_alloc_elastic(p->geometry.width_mm, p->geometry.thickness_mm, nz, E_MPa, &m->sec, err));
    SMC_TRY(finish_alloc(m, err));
    *out = m;
    m = NULL;
done:
    smc_model_free(m);
    return rc;
}

void smc_model_free(smc_model *m)
{
    if (!m)
        return;
    smc_section_free(m->sec);
    smc_thermal_free(m->th);
    free(m->mode);
    free(m->pin);
    free(m->fsub);
    free(m->sig_root);
    free(m->N);
    free(m->slot);
    free(m->br);
    free(m->mode_slot);
    free(m->snap);
    free(m->snap_slot);
    free(m->Ts);
    free(m->thermo);
    free(m->xiw);
    free(m);
}

int smc_model_set_natural_curvature(smc_model *m, double kappa_per_mm, smc_error *err)
{
    if (m->sec->n_el != m->sec->n)
        return smc_error_set(err, SMC_EINVAL, "natural curvature: only for elastic models");
    for (size_t i = 0; i < m->sec->n; i++)
        m->sec->fib[i].eps_mem_full = -kappa_per_mm * m->sec->fib[i].z_mm;
    return SMC_OK;
}

int smc_model_set_elastic_fibre(smc_model *m, size_t i, double E_MPa, double alpha_per_K, smc_error *err)
{
    if (i >= m->sec->n || m->sec->fib[i].material != SMC_MAT_ELASTIC)
        return smc_error_set(err, SMC_EINVAL, "fibre %zu is not an elastic fibre", i);
    m->sec->fib[i].E_MPa = E_MPa;
    m->sec->fib[i].alpha_per_K = alpha_per_K;
    return SMC_OK;
}

void smc_model_set_loads(smc_model *m, const smc_beam_loads *ld, double scale)
{
    m->loads = *ld;
    m->load_scale = scale;
}

void smc_model_get_loads(const smc_model *m, smc_beam_loads *ld)
{
    *ld = m->loads;
}

void smc_model_set_temperature(smc_model *m, const smc_protocol *pr, double T_const_C)
{
    m->pr = pr;
    m->T_const = T_const_C;
}

void smc_model_set_drive_from(smc_model *m, double t_from)
{
    m->t_from = t_from;
}

double smc_model_drive_from(const smc_model *m)
{
    return m->t_from;
}

double smc_model_temperature(const smc_model *m, double t, double *T_dot)
{
    if (m->pr)
        return smc_protocol_eval_from(m->pr, m->t_from, t, T_dot);
    if (T_dot)
        *T_dot = 0.0;
    return m->T_const;
}

void smc_model_initial_state(smc_model *m, double *y)
{
    smc_beam_reference(&m->beam, y);
    for (int e = 0; e < m->beam.ne; e++) {
        double *s = y + smc_beam_sec(&m->beam, e) + 1;
        for (size_t i = 0; i < m->sec->n_sma; i++) {
            smc_sma_state st;
            smc_sma_state_init_flat(&m->p.sma, m->sec->fib[i].eps_mem_full, &st);
            s[2 * i] = st.xi;
            s[2 * i + 1] = st.eps_t;
            smc_sma_branch_init(&m->p.sma, st.xi, &m->br[(size_t)e * m->sec->n_sma + i]);
        }
    }
    for (int e = 0; e < m->beam.ne; e++) /* the printed strip is stress free: its strain is frozen */
        for (size_t i = m->sec->n_sma; i < m->sec->n_sma + m->sec->n_smp; i++)
            y[smc_beam_sec(&m->beam, e) + 1 + m->sec->fib[i].state] = m->sec->fib[i].prestrain;
    for (size_t k = 0; k < m->nslip; k++)
        y[m->boff + k] = 0.0; /* wires bonded where they lie */
    double T0 = smc_model_temperature(m, m->pr ? m->pr->t[0] : 0.0, NULL);
    for (size_t k = m->toff; k < m->n; k++)
        y[k] = T0;
    m->Ts0 = T0; /* reference of the stored heat */
}

void smc_model_id(const smc_model *m, double *id)
{
    for (size_t k = 0; k < m->n; k++)
        id[k] = k >= m->toff ? 1.0 : 0.0; /* temperatures are differential */
    for (int e = 0; e < m->beam.ne; e++)
        for (size_t j = 0; j < m->sec->nstate; j++)
            id[smc_beam_sec(&m->beam, e) + 1 + j] = 1.0;
}

int smc_model_atol_scale(const smc_model *m, double *scale)
{
    double q = fmax(m->p.effects.visco_modulus_MPa, 1.0); /* MPa per strain */
    for (size_t k = 0; k < m->n; k++)
        scale[k] = 1.0;
    if (m->sec->smp_states < 2 || q == 1.0)
        return 1;
    for (int e = 0; e < m->beam.ne; e++) /* an SMP fibre's states: eps_in, then the overstress */
        for (size_t i = m->sec->n_sma; i < m->sec->n; i++)
            scale[smc_beam_sec(&m->beam, e) + 1 + m->sec->fib[i].state + 1] = q;
    return 0;
}

void smc_model_smp_thermo(smc_model *m, double T, smc_smp_thermo *th)
{
    smc_smp_glass_refresh(&m->p.smp, &m->glass);
    smc_smp_thermo_eval_glass(&m->p.smp, &m->glass, T, th);
}

void smc_model_drive_eval(smc_model *m, double t, const double *y, const double *yp, smc_model_drive *d)
{
    double rate;
    d->T_amb = smc_model_temperature(m, t, &rate);
    d->I = m->pr ? smc_protocol_current_from(m->pr, m->t_from, t) : 0.0;
    if (!m->th) {
        m->Ts[0] = d->T_amb;
        m->Tds[0] = rate;
    } else {
        for (size_t k = 0; k < m->nslot; k++) {
            m->Ts[k] = y[m->toff + k];
            m->Tds[k] = yp ? yp[m->toff + k] : 0.0;
        }
    }
    size_t ncell = m->th ? m->th->ncell : 1;
    for (size_t k = 0; k < ncell && m->sec->n_smp; k++)
        smc_model_smp_thermo(m, m->Ts[k], &m->thermo[k]);
    d->T = m->Ts;
    d->Td = m->Tds;
    d->th = m->thermo;
}

double smc_model_thermal_strain(const smc_model *m, const smc_fibre *f, const double *s, const double *sd, double T,
                                double Td, const smc_smp_thermo *th, double *rate)
{
    const smc_params *p = &m->p;
    double dT = T - p->protocol.room_temperature_C, a, da_dT = 0, da_dxi = 0;
    *rate = 0;
    if (f->material == SMC_MAT_ELASTIC) {
        *rate = f->alpha_per_K * Td;
        return f->alpha_per_K * dT;
    }
    if (!p->effects.thermal_expansion)
        return 0;
    if (f->material == SMC_MAT_SMA) {
        da_dxi = p->effects.alpha_sma_M_per_K - p->effects.alpha_sma_A_per_K;
        a = p->effects.alpha_sma_A_per_K + s[0] * da_dxi;
        *rate = a * Td + da_dxi * sd[0] * dT;
    } else {
        double dg = p->effects.alpha_smp_g_per_K - p->effects.alpha_smp_r_per_K;
        a = p->effects.alpha_smp_r_per_K + th->zeta * dg;
        da_dT = th->dzeta_dT * dg;
        *rate = (a + da_dT * dT) * Td;
    }
    return a * dT;
}

double smc_model_fibre_eval(const smc_model *m, const smc_fibre *f, int mode, int smp_mode, const smc_sma_branch *br,
                            const double *s, const double *sd, double eps, double eps_dot, double T, double Td,
                            const smc_smp_thermo *th, double *r, int *nr)
{
    double eth_dot, eth = smc_model_thermal_strain(m, f, s, sd, T, Td, th, &eth_dot);
    eps -= eth;
    eps_dot -= eth_dot;
    if (f->material == SMC_MAT_SMA) {
        smc_sma_state st = {s[0], s[1]}, sdt = {sd[0], sd[1]};
        smc_sma_point pt = {eps, eps_dot, T, Td, f->eps_mem_full, br};
        *nr = 2;
        return smc_sma_rates(&m->p.sma, mode, &st, &sdt, &pt, r);
    }
    if (f->material == SMC_MAT_SMP) {
        smc_smp_state st = {s[0]}, sdt = {sd[0]};
        double sig = smc_smp_rates_th(&m->p.smp, smp_mode, &st, &sdt, eps + f->prestrain, th, Td, r);
        *nr = m->sec->smp_states;
        if (*nr == 1)
            return sig;
        const smc_params *p = &m->p; /* Maxwell branch in parallel: its overstress adds */
        double tau = p->effects.visco_tau_s * smc_smp_visco_shift(p->effects.wlf_C1, p->effects.wlf_C2_K, T, p->smp.Tg_C);
        r[1] = smc_smp_visco_residual(p->effects.visco_modulus_MPa, tau, s[1], sd[1], eps_dot);
        return sig + s[1];
    }
    *nr = 0;
    return f->E_MPa * (eps - f->eps_mem_full); /* elastic: eigenstrain in eps_mem_full */
}

/* smc_model_fibre_eval at the fibre's own slot. */
static double fibre_at(const smc_model *m, const smc_model_drive *d, int e, size_t i, int mode, const double *s,
                       const double *sd, double eps, double eps_dot, double *r, int *nr)
{
    size_t k = m->slot[i];
    return smc_model_fibre_eval(m, &m->sec->fib[i], mode, m->mode_slot[k], fibre_branch(m, e, i), s, sd, eps,
                                eps_dot, d->T[k], d->Td[k], &d->th[k], r, nr);
}

/* Axial balance of the wires at each node, N_w' = k delta: the wire force of
 * the element to the right less the one to the left (zero beyond the free
 * wire ends) equals the interface shear the node's length carries. */
static void slip_residual(const smc_model *m, const double *y, double *F)
{
    int ne = m->beam.ne;
    for (size_t i = 0; i < m->nslip; i++) {
        double right = (int)i < ne ? m->Nw[i] : 0.0, left = i > 0 ? m->Nw[i - 1] : 0.0;
        F[m->boff + i] = right - left - bond_stiffness(m) * slip_length(m, i) * y[m->boff + i];
    }
}

/* Each wire's mean martensite fraction and its rate (area and length mean). */
static void wire_means(smc_model *m, const double *y, const double *yp)
{
    size_t nw = m->th->nwire;
    for (size_t k = 0; k < nw; k++)
        m->xiw[k] = m->xiwd[k] = 0;
    for (int e = 0; e < m->beam.ne; e++)
        for (size_t i = 0; i < m->sec->n_sma; i++) {
            const smc_fibre *f = &m->sec->fib[i];
            size_t o = smc_beam_sec(&m->beam, e) + 1 + f->state;
            double w = f->area_mm2 / (m->th->A_w[f->wire] * m->beam.ne);
            m->xiw[f->wire] += w * y[o];
            m->xiwd[f->wire] += yp ? w * yp[o] : 0.0;
        }
}

int smc_model_residual(smc_model *m, double t, const double *y, const double *yp, double *F)
{
    const smc_beam *b = &m->beam;
    smc_model_drive d;
    smc_model_drive_eval(m, t, y, yp, &d);
    for (int e = 0; e < b->ne; e++) {
        size_t base = smc_beam_sec(b, e);
        double N = 0, M = 0, Nw = 0;
        for (size_t i = 0; i < m->sec->n; i++) {
            const smc_fibre *f = &m->sec->fib[i];
            size_t o = base + 1 + f->state;
            int nr;
            double sig = fibre_at(m, &d, e, i, fibre_mode(m, e, i), y + o, yp + o, fibre_strain(m, f, y, e),
                                  fibre_strain(m, f, yp, e), F + o, &nr);
            N += f->area_mm2 * sig;
            M -= f->z_mm * f->area_mm2 * sig;
            Nw += f->material == SMC_MAT_SMA ? f->area_mm2 * sig : 0.0;
        }
        m->N[e] = N;
        m->M[e] = M;
        m->Nw[e] = Nw;
    }
    smc_beam_residual(b, &m->loads, m->load_scale, y, m->N, m->M, F);
    slip_residual(m, y, F);
    if (m->th) {
        wire_means(m, y, yp);
        smc_thermal_residual(m->th, d.I, d.T_amb, d.T, d.Td, m->xiw, m->xiwd, F + m->toff);
    }
    for (size_t k = 0; k < m->n; k++)
        if (!isfinite(F[k]))
            return SMC_ENUMERIC;
    return SMC_OK;
}

void smc_model_means(smc_model *m, double t, const double *y, double *xi_mean, double *zeta_mean)
{
    double xs = 0, as = 0, zs = 0, az = 0;
    smc_model_drive d;
    smc_model_drive_eval(m, t, y, NULL, &d);
    for (int e = 0; e < m->beam.ne; e++)
        for (size_t i = 0; i < m->sec->n_sma; i++) {
            const smc_fibre *f = &m->sec->fib[i];
            xs += f->area_mm2 * y[smc_beam_sec(&m->beam, e) + 1 + f->state];
            as += f->area_mm2;
        }
    for (size_t i = m->sec->n_sma; i < m->sec->n_sma + m->sec->n_smp; i++) {
        zs += m->sec->fib[i].area_mm2 * d.th[m->slot[i]].zeta;
        az += m->sec->fib[i].area_mm2;
    }
    *xi_mean = as > 0 ? xs / as : NAN;
    *zeta_mean = az > 0 ? zs / az : NAN;
}

void smc_model_thermal_sample(smc_model *m, double t, const double *y, const double *yp,
                              smc_thermal_sample *ts)
{
    smc_model_drive d;
    smc_model_drive_eval(m, t, y, yp, &d);
    double L = m->p.geometry.length_mm, tmin = INFINITY, tmax = -INFINITY, tsum = 0, a = 0, rub = 0;
    double top = 0, ptop = 0;
    for (size_t i = m->sec->n_sma; i < m->sec->n_sma + m->sec->n_smp; i++) {
        size_t k = m->slot[i];
        double A = m->sec->fib[i].area_mm2, T = d.T[k];
        tmin = fmin(tmin, T);
        tmax = fmax(tmax, T);
        tsum += A * T;
        a += A;
        rub += d.th[k].zeta < 0.5 ? A : 0;
        if (m->th) {
            top += m->th->P_top[k] * T;
            ptop += m->th->P_top[k];
        }
    }
    ts->T_smp_min_C = tmin;
    ts->T_smp_max_C = tmax;
    ts->T_smp_mean_C = a > 0 ? tsum / a : NAN;
    ts->rubbery_fraction = a > 0 ? rub / a : NAN;
    ts->T_top_C = ptop > 0 ? top / ptop : ts->T_smp_mean_C;
    ts->T_wire_C = m->th ? d.T[m->th->ncell] : d.T[0];
    ts->power_W = ts->loss_W = ts->latent_W = ts->stored_J = 0;
    if (m->th) {
        double pj, pl, plat, es;
        wire_means(m, y, yp);
        smc_thermal_balance(m->th, d.I, d.T_amb, m->Ts0, d.T, m->xiw, m->xiwd, &pj, &pl, &plat, &es);
        ts->power_W = 1e-3 * pj * L;
        ts->loss_W = 1e-3 * pl * L;
        ts->latent_W = 1e-3 * plat * L;
        ts->stored_J = 1e-3 * es * L;
    }
}

void smc_model_cell_temperatures(smc_model *m, double t, const double *y, double *T)
{
    smc_model_drive d;
    smc_model_drive_eval(m, t, y, NULL, &d);
    for (size_t c = 0; c < m->sec->n_cell; c++)
        T[c] = d.T[m->th ? c : 0];
}
