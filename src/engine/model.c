/* Assembly of the actuator DAE from beam, section and fibre laws. */
#include "engine/model.h"

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "engine/jac.h"
#include "smc/sma.h"
#include "engine/sma_impl.h"
#include "smc/smp.h"
#include "engine/smp_impl.h"
#include "engine/thermal.h"
#include "util/params_impl.h"
#include "engine/protocol_impl.h"

#define XI_PIN 1e-6   /* xi this close to 0 or 1 is pinned: its entry root is off */
#define T_ON 1e-4     /* degC: a fibre this close to a surface is on it */

struct smc_model {
    smc_params p;
    smc_section *sec;
    smc_beam beam;
    smc_beam_loads loads;
    double load_scale;
    const smc_protocol *pr;
    double T_const;
    smc_smp_glass glass;     /* (P3)'s parameter-only parts (smc_smp_thermo_eval_glass) */
    double t_from;           /* start of the step sequence: the drive's side at knots (smc_model_set_drive_from) */
    int *mode;     /* SMA mode per (element, SMA fibre) */
    int *pin;      /* 1: xi pinned at 1, 2: pinned at 0 */
    smc_sma_branch *br; /* branch memory per SMA fibre (sma.kinetics brinson, tanaka) */
    double *N, *M, *dN, *dM; /* per element workspace */
    smc_thermal *th;         /* NULL: isothermal (the protocol's uniform temperature) */
    size_t boff, nslip;      /* wire slip unknowns (effects.imperfect_bond): first, count */
    double *Nw;              /* [elements] wire force (imperfect_bond) */
    size_t toff, n;          /* first thermal unknown, all unknowns */
    size_t nslot;            /* temperature slots: 1 (isothermal) or the thermal nodes */
    size_t *slot;            /* [section fibres] the slot a fibre reads */
    int *mode_slot;          /* SMP branch per slot (heating/cooling/hold) */
    double *Ts, *Tds;        /* [nslot] per-call temperatures and rates */
    smc_smp_thermo *thermo;  /* [nslot] */
    double *xiw, *xiwd;      /* [wires] mean martensite fraction and rate */
    double wire_rate;        /* |T'| of the hottest-moving wire at the last mode update */
    double Ts0;              /* initial temperature (stored heat reference) */
    int *snap, *snap_slot;   /* modes before the last active-set step */
};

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
    smc_model *m = calloc(1, sizeof *m);
    if (!m)
        return smc_error_set(err, SMC_ENOMEM, "model: out of memory");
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
    m->mode = calloc(nf, sizeof *m->mode);
    m->pin = calloc(nf, sizeof *m->pin);
    m->snap = calloc(nf, sizeof *m->snap);
    m->br = calloc(nf, sizeof *m->br);
    m->N = calloc(7 * (size_t)ne, sizeof *m->N); /* N, M, dN (2 per element), dM (2), Nw */
    if (!m->mode || !m->pin || !m->snap || !m->br || !m->N)
        return smc_error_set(err, SMC_ENOMEM, "model: out of memory");
    m->M = m->N + ne;
    m->dN = m->M + ne;
    m->dM = m->dN + 2 * ne;
    m->Nw = m->dM + 2 * ne;
    m->boff = m->beam.n;
    m->nslip = m->p.effects.imperfect_bond && m->p.effects.bond_model == SMC_BOND_SHEAR_LAG && m->sec->n_sma ? (size_t)ne + 1 : 0;
    return SMC_OK;
}

/* Temperature slots and the thermal block after the beam unknowns. */
static int alloc_thermal(smc_model *m, smc_error *err)
{
    int rc;
    if (m->p.thermal.model == SMC_THERMAL_CONDUCTION && (rc = smc_thermal_alloc(&m->p, m->sec, &m->th, err)))
        return rc;
    m->toff = m->boff + m->nslip;
    m->n = m->toff + (m->th ? m->th->n : 0);
    m->nslot = m->th ? m->th->n : 1;
    size_t nw = m->th ? m->th->nwire : 0;
    m->slot = calloc(m->sec->n + 1, sizeof *m->slot);
    m->mode_slot = calloc(m->nslot, sizeof *m->mode_slot);
    m->snap_slot = calloc(m->nslot, sizeof *m->snap_slot);
    m->Ts = calloc(2 * m->nslot, sizeof *m->Ts);
    m->thermo = calloc(m->nslot, sizeof *m->thermo);
    m->xiw = calloc(2 * nw + 2, sizeof *m->xiw);
    if (!m->slot || !m->mode_slot || !m->snap_slot || !m->Ts || !m->thermo || !m->xiw)
        return smc_error_set(err, SMC_ENOMEM, "model: out of memory");
    m->Tds = m->Ts + m->nslot;
    m->xiwd = m->xiw + nw + 1;
    for (size_t i = 0; m->th && i < m->sec->n; i++)
        m->slot[i] = m->th->node_of_fibre[i];
    return SMC_OK;
}

/* Effects that change the section or the loads once (smc/effects.h lists them). */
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

int smc_model_alloc(const smc_params *p, smc_model **out, smc_error *err)
{
    int rc = smc_params_validate(p, err);
    if (rc || (rc = alloc_common(p, out, err)))
        return rc;
    if ((rc = smc_section_alloc(p, &(*out)->sec, err)) || (rc = alloc_work(*out, err)) ||
        (rc = alloc_thermal(*out, err))) {
        smc_model_free(*out);
        *out = NULL;
        return rc;
    }
    apply_static_effects(*out);
    return rc;
}

int smc_model_alloc_elastic(const smc_params *p, double E_MPa, int nz, smc_model **out,
                            smc_error *err)
{
    int rc = alloc_common(p, out, err);
    if (rc)
        return rc;
    (*out)->p.thermal.model = SMC_THERMAL_ISOTHERMAL;
    if ((rc = smc_section_alloc_elastic(p->geometry.width_mm, p->geometry.thickness_mm, nz, E_MPa,
                                        &(*out)->sec, err)) ||
        (rc = alloc_work(*out, err)) || (rc = alloc_thermal(*out, err))) {
        smc_model_free(*out);
        *out = NULL;
        return rc;
    }
    apply_static_effects(*out);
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

/* The SMP temperature functions at T, with (P3)'s parameter-only parts
 * cached in the model (refreshed when a sensitivity moved T_g). */
static void smp_thermo(smc_model *m, double T, smc_smp_thermo *th)
{
    smc_smp_glass_refresh(&m->p.smp, &m->glass);
    smc_smp_thermo_eval_glass(&m->p.smp, &m->glass, T, th);
}

/* Everything fibre evaluations need, gathered once per call: each slot's
 * temperature, rate and SMP temperature functions; the drive current. */
typedef struct {
    const double *T, *Td;
    const smc_smp_thermo *th;
    double I, T_amb;
} drive;

static void drive_eval(smc_model *m, double t, const double *y, const double *yp, drive *d)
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
        smp_thermo(m, m->Ts[k], &m->thermo[k]);
    d->T = m->Ts;
    d->Td = m->Tds;
    d->th = m->thermo;
}

/* Thermal strain of a fibre and its rate (effects.thermal_expansion); the SMA
 * coefficient follows the martensite fraction, the SMP's the glassy one. */
static double thermal_strain(const smc_model *m, const smc_fibre *f, const double *s, const double *sd,
                             double T, double Td, const smc_smp_thermo *th, double *rate)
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

/* Fibre rows r[] (count returned through *nr) and stress at temperature T
 * (rate Td, SMP functions th).  eps is the beam's fibre strain; the laws see
 * it less the thermal strain, and the SMP plus its frozen print strain. */
static double fibre_eval(const smc_model *m, const smc_fibre *f, int mode, int smp_mode,
                         const smc_sma_branch *br, const double *s, const double *sd, double eps,
                         double eps_dot, double T, double Td, const smc_smp_thermo *th, double *r, int *nr)
{
    double eth_dot, eth = thermal_strain(m, f, s, sd, T, Td, th, &eth_dot);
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

/* The branch memory of section fibre i in element e: NULL for lagoudas
 * kinetics (its surfaces need none) and for SMP fibres. */
static const smc_sma_branch *fibre_branch(const smc_model *m, int e, size_t i)
{
    return i < m->sec->n_sma && m->p.sma.kinetics != SMC_KINETICS_LAGOUDAS ? &m->br[(size_t)e * m->sec->n_sma + i]
                                                                           : NULL;
}

/* fibre_eval at the fibre's own slot. */
static double fibre_at(const smc_model *m, const drive *d, int e, size_t i, int mode, const double *s,
                       const double *sd, double eps, double eps_dot, double *r, int *nr)
{
    size_t k = m->slot[i];
    return fibre_eval(m, &m->sec->fib[i], mode, m->mode_slot[k], fibre_branch(m, e, i), s, sd, eps, eps_dot,
                      d->T[k], d->Td[k],
                      &d->th[k], r, nr);
}

static int fibre_mode(const smc_model *m, int e, size_t i)
{
    return i < m->sec->n_sma ? m->mode[(size_t)e * m->sec->n_sma + i] : 0;
}

/* Strain of fibre f in element e from y (or its rate from yp): eps0 - kappa z,
 * and for a wire with an imperfect bond plus the slip strain d(delta)/ds, the
 * wire's stretch relative to the matrix around it (Newmark partial interaction). */
static double fibre_strain(const smc_model *m, const smc_fibre *f, const double *y, int e)
{
    double eps = y[smc_beam_sec(&m->beam, e)] - smc_beam_kappa(&m->beam, y, e) * f->z_mm;
    if (m->nslip && f->material == SMC_MAT_SMA)
        eps += (y[m->boff + (size_t)e + 1] - y[m->boff + (size_t)e]) / m->beam.ds;
    return eps;
}

/* Interface shear force per length and slip, all wires together (N/mm^2). */
static double bond_stiffness(const smc_model *m)
{
    return m->p.effects.bond_stiffness_N_per_mm2 * m->p.sma.wire_count;
}

/* Length of strip a slip node carries: half an element at the ends. */
static double slip_length(const smc_model *m, size_t i)
{
    return (i == 0 || i == (size_t)m->beam.ne ? 0.5 : 1.0) * m->beam.ds;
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
    drive d;
    drive_eval(m, t, y, yp, &d);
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

/* d sigma / d eps and d sigma / d state_j at fixed temperature. */
static double stress_derivs(const smc_model *m, const smc_fibre *f, const double *s, double eps,
                            double T, const smc_smp_thermo *th, double dsig_ds[2])
{
    if (f->material == SMC_MAT_SMA) {
        const smc_sma_params *p = &m->p.sma;
        double S = smc_sma_compliance(p, s[0]), zero[2] = {0, 0}, rate;
        double eth = thermal_strain(m, f, s, zero, T, 0, th, &rate);
        double sig = (eps - eth - smc_sma_eps_mem(p, f->eps_mem_full, T) - s[1]) / S;
        double deth_dxi = m->p.effects.thermal_expansion
                              ? (m->p.effects.alpha_sma_M_per_K - m->p.effects.alpha_sma_A_per_K) *
                                    (T - m->p.protocol.room_temperature_C)
                              : 0;
        dsig_ds[0] = -sig * (1.0 / p->E_M_MPa - 1.0 / p->E_A_MPa) / S - deth_dxi / S;
        dsig_ds[1] = -1.0 / S;
        return 1.0 / S;
    }
    if (f->material == SMC_MAT_SMP) {
        dsig_ds[0] = -th->C;
        dsig_ds[1] = 1.0; /* the Maxwell overstress, when there is one */
        return th->C;
    }
    return f->E_MPa;
}

/* Inputs of one fibre at element e, gathered for differencing. */
typedef struct {
    double s[2], sd[2], eps, epsd, T, Td;
    smc_smp_thermo th;
} fibre_in;

static double fibre_in_eval(const smc_model *m, int e, size_t i, int mode, int smp_mode, const fibre_in *x,
                            double *r, int *nr)
{
    return fibre_eval(m, &m->sec->fib[i], mode, smp_mode, fibre_branch(m, e, i), x->s, x->sd, x->eps, x->epsd, x->T, x->Td, &x->th, r, nr);
}

/* Columns of the slip strain of element e in row q (imperfect bond). */
static void add_slip_cols(smc_model *m, int e, size_t row, double v, smc_jac *J)
{
    smc_jac_add(J, row, m->boff + (size_t)e + 1, v / m->beam.ds);
    smc_jac_add(J, row, m->boff + (size_t)e, -v / m->beam.ds);
}

/* Columns of the fibre's strain (fibre_strain) in row q. */
static void add_strain_cols(smc_model *m, int e, const smc_fibre *f, size_t row, double v, smc_jac *J)
{
    const smc_beam *b = &m->beam;
    smc_jac_add(J, row, smc_beam_sec(b, e), v);
    smc_jac_add(J, row, smc_beam_node(b, e + 1), -v * f->z_mm / b->ds);
    smc_jac_add(J, row, smc_beam_node(b, e), v * f->z_mm / b->ds);
    if (m->nslip && f->material == SMC_MAT_SMA)
        add_slip_cols(m, e, row, v, J);
}

/* The rows a section's resultants appear in: N_e (its eps0 row), the rows
 * of M_e, and with an imperfect bond the slip rows of its two nodes, where
 * the wire force N_w,e enters with + (node e) and - (node e + 1). */
typedef struct {
    size_t base, mrows[2];
    double mcoef[2];
    int nm;
} resultant_rows;

/* A fibre stress derivative dsig (times area) in column col of every resultant row. */
static void add_resultant(smc_model *m, int e, const smc_fibre *f, const resultant_rows *rr, size_t col,
                          double v, smc_jac *J)
{
    smc_jac_add(J, rr->base, col, v);
    for (int r = 0; r < rr->nm; r++)
        smc_jac_add(J, rr->mrows[r], col, -rr->mcoef[r] * f->z_mm * v);
    if (m->nslip && f->material == SMC_MAT_SMA) {
        smc_jac_add(J, m->boff + (size_t)e, col, v);
        smc_jac_add(J, m->boff + (size_t)e + 1, col, -v);
    }
}

/* A wire fibre's stress through its strain, beyond the eps0 and kappa parts
 * smc_beam_jacobian takes from dN, dM: the slip columns of N_e and M_e, and
 * every strain column of the slip rows. */
static void wire_strain_jac(smc_model *m, int e, const smc_fibre *f, const resultant_rows *rr, double v,
                            smc_jac *J)
{
    if (!m->nslip || f->material != SMC_MAT_SMA)
        return;
    add_slip_cols(m, e, rr->base, v, J);
    for (int r = 0; r < rr->nm; r++)
        add_slip_cols(m, e, rr->mrows[r], -rr->mcoef[r] * f->z_mm * v, J);
    add_strain_cols(m, e, f, m->boff + (size_t)e, v, J);
    add_strain_cols(m, e, f, m->boff + (size_t)e + 1, -v, J);
}

/* Fibre rows: directional differences along (a value, b rate) give
 * a dr/dv + b dr/dv' in one evaluation (exact in the rates, which enter
 * linearly).  Inputs: own states, the strain and (heat transfer) the temperature. */
static void fibre_rows_jac(smc_model *m, int e, size_t i, const fibre_in *x0, double a, double bb,
                           smc_jac *J)
{
    const smc_fibre *f = &m->sec->fib[i];
    size_t o = smc_beam_sec(&m->beam, e) + 1 + f->state, k = m->slot[i];
    double r0[2], r1[2];
    int nr, mode = fibre_mode(m, e, i), smode = m->mode_slot[k];
    fibre_in_eval(m, e, i, mode, smode, x0, r0, &nr);
    /* typical sizes: SMA (xi, eps_t), SMP (eps_in, overstress q in MPa); strains 1e-3 */
    static const double sma_scale[2] = {1.0, 1e-3}, smp_scale[2] = {1e-3, 1.0};
    int ninputs = nr + 1 + (m->th != NULL);
    for (int j = 0; j < ninputs; j++) { /* j < nr: own states; nr: strain; nr+1: temperature */
        const double *sc = f->material == SMC_MAT_SMA ? sma_scale : smp_scale;
        double h = j == nr + 1 ? 1e-6 : 1.5e-8 * (j == nr ? 1e-3 : sc[j]);
        fibre_in x = *x0;
        if (j < nr) {
            x.s[j] += a * h;
            x.sd[j] += bb * h;
        } else if (j == nr) {
            x.eps += a * h;
            x.epsd += bb * h;
        } else {
            x.T += a * h;
            x.Td += bb * h;
            if (f->material == SMC_MAT_SMP)
                smp_thermo(m, x.T, &x.th);
        }
        fibre_in_eval(m, e, i, mode, smode, &x, r1, &nr);
        for (int q = 0; q < nr; q++) {
            double v = (r1[q] - r0[q]) / h;
            if (j < nr)
                smc_jac_add(J, o + q, o + j, v);
            else if (j == nr)
                add_strain_cols(m, e, f, o + q, v, J);
            else
                smc_jac_add(J, o + q, m->toff + k, v);
        }
    }
}

/* d sigma / dT of a fibre (heat transfer only: T is an unknown). */
static double stress_dT(smc_model *m, int e, size_t i, int mode, const fibre_in *x0)
{
    double r[2], h = 1e-6;
    int nr, smode = m->mode_slot[m->slot[i]];
    fibre_in x = *x0;
    double s0 = fibre_in_eval(m, e, i, mode, smode, x0, r, &nr);
    x.T += h;
    if (m->sec->fib[i].material == SMC_MAT_SMP)
        smp_thermo(m, x.T, &x.th);
    return (fibre_in_eval(m, e, i, mode, smode, &x, r, &nr) - s0) / h;
}

/* Thermal rows: capacity (rate), conduction, losses and the wires' Joule and
 * latent terms, which depend on the SMA fibres' xi. */
static void thermal_jac(smc_model *m, const drive *d, double a, double b, smc_jac *J)
{
    const smc_thermal *th = m->th;
    size_t o = m->toff;
    for (size_t i = 0; i < th->n; i++) {
        double Tk = d->T[i] + 273.15;
        smc_jac_add(J, o + i, o + i, b * th->C[i] + a * (th->G_amb[i] + 4 * th->P_rad[i] * Tk * Tk * Tk));
    }
    for (size_t l = 0; l < th->nlink; l++) {
        size_t p = o + th->la[l], q = o + th->lb[l];
        double g = a * th->lg[l];
        smc_jac_add(J, p, p, g);
        smc_jac_add(J, p, q, -g);
        smc_jac_add(J, q, q, g);
        smc_jac_add(J, q, p, -g);
    }
    for (int e = 0; e < m->beam.ne; e++)
        for (size_t i = 0; i < m->sec->n_sma; i++) {
            const smc_fibre *f = &m->sec->fib[i];
            size_t row = o + th->ncell + (size_t)f->wire, col = smc_beam_sec(&m->beam, e) + 1 + f->state;
            double w = f->area_mm2 / (th->A_w[f->wire] * m->beam.ne);
            smc_jac_add(J, row, col, -w * (a * smc_thermal_djoule(th, (size_t)f->wire, d->I) + b * th->latent[f->wire]));
        }
}

void smc_model_jacobian(smc_model *m, double t, const double *y, const double *yp,
                        double a_diff, double b, smc_jac *J)
{
    const smc_beam *bm = &m->beam;
    drive d;
    drive_eval(m, t, y, yp, &d);
    for (int e = 0; e < bm->ne; e++) {
        resultant_rows rr = {.base = smc_beam_sec(bm, e)};
        size_t base = rr.base;
        double dNe = 0, dNk = 0, dMk = 0;
        rr.nm = smc_beam_moment_rows(bm, e, rr.mrows, rr.mcoef);
        for (size_t i = 0; i < m->sec->n; i++) {
            const smc_fibre *f = &m->sec->fib[i];
            size_t o = base + 1 + f->state, sl = m->slot[i];
            int sma = f->material == SMC_MAT_SMA;
            int ns = sma ? 2 : (f->material == SMC_MAT_SMP ? m->sec->smp_states : 0), two = ns == 2;
            fibre_in x = {{y[o], two ? y[o + 1] : 0}, {yp[o], two ? yp[o + 1] : 0}, fibre_strain(m, f, y, e),
                          fibre_strain(m, f, yp, e), d.T[sl], d.Td[sl], d.th[sl]};
            double ds[2], z = f->z_mm, A = f->area_mm2;
            double de = stress_derivs(m, f, x.s, x.eps, x.T, &x.th, ds);
            dNe += A * de;
            dNk -= z * A * de;
            dMk += z * z * A * de;
            wire_strain_jac(m, e, f, &rr, A * de, J);
            for (int j = 0; j < ns; j++)
                add_resultant(m, e, f, &rr, o + j, A * ds[j], J);
            if (m->th && ns) /* the resultants through the fibre's temperature */
                add_resultant(m, e, f, &rr, m->toff + sl, A * stress_dT(m, e, i, fibre_mode(m, e, i), &x), J);
            if (ns)
                fibre_rows_jac(m, e, i, &x, a_diff, b, J);
        }
        m->dN[2 * e] = dNe;
        m->dN[2 * e + 1] = dNk;
        m->dM[2 * e] = dNk; /* dM/deps0 = -sum z A E = dN/dkappa */
        m->dM[2 * e + 1] = dMk;
    }
    smc_beam_jacobian(bm, &m->loads, m->load_scale, y, m->dN, m->dM, J);
    for (size_t i = 0; i < m->nslip; i++)
        smc_jac_add(J, m->boff + i, m->boff + i, -bond_stiffness(m) * slip_length(m, i));
    if (m->th)
        thermal_jac(m, &d, a_diff, b, J);
}

/* SMA fibres are stored element-major: fibre q = e * n_sma + i. */
static size_t n_sma_fibres(const smc_model *m)
{
    return (size_t)m->beam.ne * m->sec->n_sma;
}

int smc_model_copy_modes(smc_model *dst, const smc_model *src)
{
    size_t nf = n_sma_fibres(src);
    if (dst->n != src->n || dst->nslot != src->nslot || n_sma_fibres(dst) != nf)
        return SMC_EINVAL;
    memcpy(dst->mode, src->mode, nf * sizeof *dst->mode);
    memcpy(dst->pin, src->pin, nf * sizeof *dst->pin);
    memcpy(dst->br, src->br, nf * sizeof *dst->br);
    memcpy(dst->mode_slot, src->mode_slot, src->nslot * sizeof *dst->mode_slot);
    dst->wire_rate = src->wire_rate;
    dst->t_from = src->t_from;
    return SMC_OK;
}

size_t smc_model_nroots(const smc_model *m)
{
    return 2 * n_sma_fibres(m);
}

/* Hysteresis on leaving a branch: a fibre whose own transformation nearly
 * cancels its driving rate (T_eff' ~ 0) would otherwise switch on and off at
 * round-off level; it leaves only once T_eff' reverses by more than this. */
static double rate_slack(double T_dot)
{
    return 1e-3 * fabs(T_dot) + 1e-9;
}

/* degC/s: an SMP cell changes branch only once its rate passes this in the
 * other direction, and holds while it is smaller (both branches give a frozen
 * strain rate proportional to T', so the dead band costs at most 1e-3 degC/s
 * of unresolved change and spares the round-off sign flips of cells far from
 * the wire).  Cells switch at the next output sample after their rate leaves
 * the band (smc_model_smp_stale), not at a root of T': a root function of a
 * rate is only as good as IDA's interpolated y', which after the current
 * switches is not good enough and made cells switch back and forth. */
#define SMP_RATE_SLACK 1e-3

/* The unknown xi of SMA fibre q (eps_t follows it). */
static size_t sma_xi_index(const smc_model *m, size_t q)
{
    return smc_beam_sec(&m->beam, (int)(q / m->sec->n_sma)) + 1 + m->sec->fib[q % m->sec->n_sma].state;
}

/* State, rates and drive of SMA fibre q. */
static void sma_point(const smc_model *m, size_t q, const drive *d, const double *y,
                      const double *yp, smc_sma_state *s, smc_sma_state *sd, smc_sma_point *pt)
{
    int e = (int)(q / m->sec->n_sma);
    size_t i = q % m->sec->n_sma;
    const smc_fibre *f = &m->sec->fib[i];
    size_t o = sma_xi_index(m, q);
    s->xi = y[o];
    s->eps_t = y[o + 1];
    sd->xi = yp[o];
    sd->eps_t = yp[o + 1];
    pt->T = d->T[m->slot[i]];
    pt->T_dot = d->Td[m->slot[i]];
    /* the strain the law sees, as in fibre_eval: the beam's less the thermal strain */
    double eth_dot, eth = thermal_strain(m, f, y + o, yp + o, pt->T, pt->T_dot, NULL, &eth_dot);
    pt->eps = fibre_strain(m, f, y, e) - eth;
    pt->eps_dot = fibre_strain(m, f, yp, e) - eth_dot;
    pt->eps_mem_full = f->eps_mem_full;
    pt->branch = fibre_branch(m, e, i);
}

static void sma_roots(const smc_sma_params *p, int mode, int pin, const smc_sma_state *s,
                      const smc_sma_state *sd, const smc_sma_point *pt, double g[2])
{
    double sig = smc_sma_stress(p, s, pt->eps, smc_sma_eps_mem(p, pt->eps_mem_full, pt->T));
    if (mode == SMC_SMA_ELASTIC) {
        g[0] = (pin & 1) ? 1.0 : smc_sma_teff_fwd(p, pt->T, sig) - smc_sma_branch_surface(p, SMC_SMA_FORWARD, pt->branch, s->xi);
        g[1] = (pin & 2) ? 1.0 : smc_sma_branch_surface(p, SMC_SMA_REVERSE, pt->branch, s->xi) - smc_sma_teff_rev(p, pt->T, sig, s);
        return;
    }
    double rate = smc_sma_teff_rate(p, mode, s, sd, pt);
    g[0] = rate_slack(pt->T_dot) + (mode == SMC_SMA_FORWARD ? -rate : rate);
    /* g1: the band's far edge (M_f or A_f, shifted by stress); on the reverse
     * branch also xi reaching XI_PIN (in degC through the band's width), below
     * which the active-set step does not keep a fibre on it either: the
     * reverse law holds eps_t / xi, which at xi ~ atol is integration noise.
     * Without this event fibres went on transforming down to xi = 1e-10, and
     * IDA's steps collapsed to 1e-16 s (a 16-element strip under self-weight
     * at rtol 1e-10: "mode switches chatter" at t = 39.38 s). */
    if (!smc_sma_has_band_end(p)) { /* tanaka: no far edge, the branch ends with xi at its pin */
        g[1] = mode == SMC_SMA_FORWARD ? (1.0 - XI_PIN - s->xi) * (p->Ms_C - p->Mf_C)
                                       : (s->xi - XI_PIN) * (p->Af_C - p->As_C);
        return;
    }
    g[1] = mode == SMC_SMA_FORWARD ? smc_sma_teff_fwd(p, pt->T, sig) - p->Mf_C
                                   : fmin(p->Af_C - smc_sma_teff_rev(p, pt->T, sig, s),
                                          (s->xi - XI_PIN) * (p->Af_C - p->As_C));
}

void smc_model_roots(smc_model *m, double t, const double *y, const double *yp, double *g)
{
    drive d;
    drive_eval(m, t, y, yp, &d);
    for (size_t q = 0; q < n_sma_fibres(m); q++) {
        smc_sma_state s, sd;
        smc_sma_point pt;
        sma_point(m, q, &d, y, yp, &s, &sd, &pt);
        sma_roots(&m->p.sma, m->mode[q], m->pin[q], &s, &sd, &pt, g + 2 * q);
    }
}

/* Active-set decision for one SMA fibre from values and rates (with the
 * exit hysteresis of rate_slack for a fibre already on a branch).  A fibre
 * enters a branch on its surface (within T_ON) with a driving rate into it;
 * a fibre on a branch stays on its surface by its own rate equation and
 * leaves it as its roots do, only when the driving rate reverses: an
 * on-surface test there would also throw it out for integration error, which
 * near a band edge (where the surface is vertical in xi, n < 1) is far more
 * than T_ON, and its entry root would fire again at once. */
static int decide_sma(const smc_sma_params *p, int mode, const smc_sma_state *s,
                      const smc_sma_state *sd, const smc_sma_point *pt)
{
    double sig = smc_sma_stress(p, s, pt->eps, smc_sma_eps_mem(p, pt->eps_mem_full, pt->T));
    double tf = smc_sma_teff_fwd(p, pt->T, sig), tr = smc_sma_teff_rev(p, pt->T, sig, s);
    /* A band ends at its far edge (M_f, A_f shifted by stress): a fibre within
     * T_ON of it has completed the transformation and leaves the branch (nor
     * enters it), with the fibre whose edge root fired.  Fibres that regulate
     * at |sigma| ~ 0 on cooling reach M_f together; one restart per fibre
     * (their xi differ from 1 only by the integration error) made a 64-element
     * strip under self-weight stop with "mode switches chatter". */
    int edge = smc_sma_has_band_end(p); /* tanaka: the exponentials have no far edge */
    int fwd_done = edge && tf <= p->Mf_C + T_ON, rev_done = edge && tr >= p->Af_C - T_ON;
    /* A fibre turns from one branch to the other through the elastic state
     * (xi' = 0 at a reversal): its entry into the other branch is then judged
     * on elastic rates.  Judged on the branch's own rates, a fibre that left
     * the reverse band at A_f with xi = 0.025 still to go (the band edge is
     * vertical in xi) went forward and back at the same instant, and ended on
     * the forward branch with xi' < 0, sliding to xi = -0.08 (the paper
     * experiment on 2 gauss wire cells). */
    int on_fwd = mode != SMC_SMA_REVERSE && s->xi < 1 - XI_PIN && !fwd_done &&
                 (mode == SMC_SMA_FORWARD || tf <= smc_sma_branch_surface(p, SMC_SMA_FORWARD, pt->branch, s->xi) + T_ON);
    int on_rev = mode != SMC_SMA_FORWARD && s->xi > XI_PIN && !rev_done &&
                 (mode == SMC_SMA_REVERSE || tr >= smc_sma_branch_surface(p, SMC_SMA_REVERSE, pt->branch, s->xi) - T_ON);
    double slack = rate_slack(pt->T_dot);
    double sf = mode == SMC_SMA_FORWARD ? slack : 0, sr = mode == SMC_SMA_REVERSE ? slack : 0;
    if (on_fwd && smc_sma_teff_rate(p, SMC_SMA_FORWARD, s, sd, pt) < sf)
        return SMC_SMA_FORWARD;
    if (on_rev && smc_sma_teff_rate(p, SMC_SMA_REVERSE, s, sd, pt) > -sr)
        return SMC_SMA_REVERSE;
    return SMC_SMA_ELASTIC;
}

/* SMP branch of each slot from the sign of its temperature rate. */
static int update_smp_modes(smc_model *m, const drive *d)
{
    int changed = 0;
    size_t nc = m->th ? m->th->ncell : 1;
    for (size_t k = 0; k < nc && m->sec->n_smp; k++) {
        double Td = d->Td[k], sl = m->th ? SMP_RATE_SLACK : 0; /* a protocol's rate is exact */
        int cur = m->mode_slot[k];
        int want = Td > sl ? SMC_SMP_HEATING : (Td < -sl ? SMC_SMP_COOLING : SMC_SMP_HOLD);
        if ((cur == SMC_SMP_HEATING && Td > -sl) || (cur == SMC_SMP_COOLING && Td < sl))
            want = cur; /* dead band: keep the branch */
        if (want != m->mode_slot[k]) {
            m->mode_slot[k] = want;
            changed++;
        }
    }
    return changed;
}

int smc_model_smp_stale(smc_model *m, double t, const double *y, const double *yp)
{
    if (!m->th)
        return 0; /* a protocol's rate changes only at its breakpoints */
    drive d;
    drive_eval(m, t, y, yp, &d);
    int stale = 0;
    for (size_t c = 0; c < m->th->ncell; c++) {
        int md = m->mode_slot[c];
        double Td = d.Td[c];
        stale += (md == SMC_SMP_HEATING && Td < -SMP_RATE_SLACK) || (md == SMC_SMP_COOLING && Td > SMP_RATE_SLACK) ||
                 (md == SMC_SMP_HOLD && fabs(Td) > SMP_RATE_SLACK);
    }
    return stale;
}

int smc_model_update_modes(smc_model *m, double t, const double *y, const double *yp,
                           int *entered)
{
    drive d;
    drive_eval(m, t, y, yp, &d);
    int changed = update_smp_modes(m, &d);
    m->wire_rate = 0;
    for (size_t k = m->th ? m->th->ncell : 0; k < m->nslot; k++)
        m->wire_rate = fmax(m->wire_rate, fabs(d.Td[k]));
    for (size_t q = 0; q < n_sma_fibres(m); q++) {
        smc_sma_state s, sd;
        smc_sma_point pt;
        sma_point(m, q, &d, y, yp, &s, &sd, &pt);
        int want = decide_sma(&m->p.sma, m->mode[q], &s, &sd, &pt);
        m->pin[q] = (s.xi > 1 - XI_PIN ? 1 : 0) | (s.xi < XI_PIN ? 2 : 0);
        if (want != m->mode[q]) {
            *entered += want != SMC_SMA_ELASTIC;
            m->mode[q] = want;
            changed++;
        }
    }
    return changed;
}

smc_sma_branch *smc_model_sma_branches(smc_model *m) { return m->br; }

void smc_model_mark_branches(smc_model *m, double t, const double *y, const double *yp)
{
    if (m->p.sma.kinetics == SMC_KINETICS_LAGOUDAS)
        return;
    drive d;
    drive_eval(m, t, y, yp, &d);
    for (size_t q = 0; q < n_sma_fibres(m); q++) {
        if (m->snap[q] == SMC_SMA_ELASTIC || m->mode[q] == m->snap[q])
            continue;
        smc_sma_state s, sd;
        smc_sma_point pt;
        sma_point(m, q, &d, y, yp, &s, &sd, &pt);
        const smc_sma_params *p = &m->p.sma;
        double sig = smc_sma_stress(p, &s, pt.eps, smc_sma_eps_mem(p, pt.eps_mem_full, pt.T));
        smc_sma_branch_mark(p, m->snap[q], s.xi, smc_sma_teff_fwd(p, pt.T, sig), smc_sma_teff_rev(p, pt.T, sig, &s),
                            &m->br[q]);
    }
}

void smc_model_snapshot_modes(smc_model *m)
{
    memcpy(m->snap, m->mode, n_sma_fibres(m) * sizeof *m->snap);
    memcpy(m->snap_slot, m->mode_slot, m->nslot * sizeof *m->snap_slot);
}

/* A fibre that left its branch at the band's far edge has completed the
 * transformation: xi = 0 (and eps_t = 0) after A_f, xi = 1 after M_f, for
 * every parameter value.  Its sensitivities are those limits.  (The jump
 * rule (yp- - yp+) dtau/dp gets there only in exact arithmetic: near the
 * edge the surface is vertical in xi for n < 1 and the reverse driving
 * force holds eps_t / xi, so dtau/dp is 0/0 and the integrated
 * sensitivities carry the error on.) */
size_t smc_model_completed_states(smc_model *m, double t, const double *y, const double *yp, size_t *idx)
{
    drive d;
    size_t k = 0;
    drive_eval(m, t, y, yp, &d);
    for (size_t q = 0; q < n_sma_fibres(m); q++) {
        if (m->mode[q] != SMC_SMA_ELASTIC || m->snap[q] == SMC_SMA_ELASTIC)
            continue;
        smc_sma_state st, sd;
        smc_sma_point pt;
        double g[2];
        sma_point(m, q, &d, y, yp, &st, &sd, &pt);
        sma_roots(&m->p.sma, m->snap[q], 0, &st, &sd, &pt, g); /* g[1]: the far edge under the branch it left */
        if (!(g[1] <= T_ON))
            continue;
        size_t o = sma_xi_index(m, q);
        idx[k++] = o; /* xi: 0 after A_f, 1 after M_f */
        if (m->snap[q] == SMC_SMA_REVERSE)
            idx[k++] = o + 1; /* eps_t = 0 after A_f */
    }
    return k;
}

int smc_model_root_kind(const smc_model *m, size_t r, size_t *xi_index)
{
    size_t q = r / 2;
    *xi_index = (size_t)-1;
    if (q >= n_sma_fibres(m) || m->mode[q] == SMC_SMA_ELASTIC)
        return SMC_ROOT_ENTRY; /* sma_roots: g0, g1 of an elastic fibre are its surfaces */
    if (r % 2 == 0)
        return SMC_ROOT_RATE_EXIT;
    *xi_index = sma_xi_index(m, q);
    return SMC_ROOT_BAND_END;
}

int smc_model_apply_roots(smc_model *m, const int *rootsfound)
{
    int n = 0;
    size_t nq = n_sma_fibres(m);
    for (size_t q = 0; q < nq; q++) {
        int *md = &m->mode[q];
        if (*md != m->snap[q])
            continue; /* the active-set step already acted on this fibre */
        if ((rootsfound[2 * q] || rootsfound[2 * q + 1]) && *md != SMC_SMA_ELASTIC)
            *md = SMC_SMA_ELASTIC, n++; /* exit, or the far edge of the band reached */
        else if (rootsfound[2 * q] && !(m->pin[q] & 1))
            *md = SMC_SMA_FORWARD, n++;
        else if (rootsfound[2 * q + 1] && *md == SMC_SMA_ELASTIC && !(m->pin[q] & 2))
            *md = SMC_SMA_REVERSE, n++;
    }
    return n;
}

double smc_model_band_time(const smc_model *m, double t)
{
    double T_dot, band = fmin(m->p.sma.Af_C - m->p.sma.As_C, m->p.sma.Ms_C - m->p.sma.Mf_C);
    smc_model_temperature(m, t, &T_dot);
    if (m->th)
        T_dot = m->wire_rate;
    return fabs(T_dot) > 0 ? band / fabs(T_dot) : 1.0;
}

void smc_model_mode_counts(const smc_model *m, long counts[3])
{
    counts[0] = counts[1] = counts[2] = 0;
    for (size_t q = 0; q < n_sma_fibres(m); q++)
        counts[m->mode[q]]++;
}

void smc_model_means(smc_model *m, double t, const double *y, double *xi_mean, double *zeta_mean)
{
    double xs = 0, as = 0, zs = 0, az = 0;
    drive d;
    drive_eval(m, t, y, NULL, &d);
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
    drive d;
    drive_eval(m, t, y, yp, &d);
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
    drive d;
    drive_eval(m, t, y, NULL, &d);
    for (size_t c = 0; c < m->sec->n_cell; c++)
        T[c] = d.T[m->th ? c : 0];
}
