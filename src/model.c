/* Assembly of the actuator DAE from beam, section and fibre laws. */
#include "smc/model.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "jac.h"
#include "smc/sma.h"
#include "smc/smp.h"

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
    int *mode;     /* SMA mode per (element, SMA fibre) */
    int *pin;      /* 1: xi pinned at 1, 2: pinned at 0 */
    int mode_smp;  /* uniform temperature: one SMP mode for all fibres */
    double *N, *M, *dN, *dM; /* per element workspace */
};

const smc_params *smc_model_params(const smc_model *m) { return &m->p; }
const smc_beam *smc_model_beam(const smc_model *m) { return &m->beam; }
const smc_section *smc_model_section(const smc_model *m) { return m->sec; }
size_t smc_model_size(const smc_model *m) { return m->beam.n; }

static int alloc_common(const smc_params *p, smc_model **out, smc_error *err)
{
    smc_model *m = calloc(1, sizeof *m);
    if (!m)
        return smc_error_set(err, SMC_ENOMEM, "model: out of memory");
    m->p = *p;
    m->load_scale = 1.0;
    m->T_const = p->protocol.room_temperature_C;
    m->mode_smp = SMC_SMP_HOLD;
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
    m->N = calloc(6 * (size_t)ne, sizeof *m->N); /* N, M, dN (2 per element), dM (2) */
    if (!m->mode || !m->pin || !m->N)
        return smc_error_set(err, SMC_ENOMEM, "model: out of memory");
    m->M = m->N + ne;
    m->dN = m->M + ne;
    m->dM = m->dN + 2 * ne;
    return SMC_OK;
}

int smc_model_alloc(const smc_params *p, smc_model **out, smc_error *err)
{
    int rc = smc_params_validate(p, err);
    if (rc || (rc = alloc_common(p, out, err)))
        return rc;
    if ((rc = smc_section_alloc(p, &(*out)->sec, err)) || (rc = alloc_work(*out, err))) {
        smc_model_free(*out);
        *out = NULL;
    }
    return rc;
}

int smc_model_alloc_elastic(const smc_params *p, double E_MPa, int nz, smc_model **out,
                            smc_error *err)
{
    int rc = alloc_common(p, out, err);
    if (rc)
        return rc;
    if ((rc = smc_section_alloc_elastic(p->geometry.width_mm, p->geometry.thickness_mm, nz, E_MPa,
                                        &(*out)->sec, err)) ||
        (rc = alloc_work(*out, err))) {
        smc_model_free(*out);
        *out = NULL;
    }
    return rc;
}

void smc_model_free(smc_model *m)
{
    if (!m)
        return;
    smc_section_free(m->sec);
    free(m->mode);
    free(m->pin);
    free(m->N);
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

double smc_model_temperature(const smc_model *m, double t, double *T_dot)
{
    if (m->pr)
        return smc_protocol_eval(m->pr, t, T_dot);
    if (T_dot)
        *T_dot = 0.0;
    return m->T_const;
}

void smc_model_initial_state(const smc_model *m, double *y)
{
    smc_beam_reference(&m->beam, y);
    for (int e = 0; e < m->beam.ne; e++) {
        double *s = y + smc_beam_sec(&m->beam, e) + 1;
        for (size_t i = 0; i < m->sec->n_sma; i++) {
            smc_sma_state st;
            smc_sma_state_init_flat(&m->p.sma, m->sec->fib[i].eps_mem_full, &st);
            s[2 * i] = st.xi;
            s[2 * i + 1] = st.eps_t;
        }
    }
}

void smc_model_id(const smc_model *m, double *id)
{
    for (size_t k = 0; k < m->beam.n; k++)
        id[k] = 0.0;
    for (int e = 0; e < m->beam.ne; e++)
        for (size_t j = 0; j < m->sec->nstate; j++)
            id[smc_beam_sec(&m->beam, e) + 1 + j] = 1.0;
}

/* Everything a fibre evaluation needs, gathered once per call. */
typedef struct {
    double T, T_dot;
    smc_smp_thermo smp; /* uniform temperature: one evaluation per call */
} drive;

static void drive_eval(const smc_model *m, double t, drive *d)
{
    d->T = smc_model_temperature(m, t, &d->T_dot);
    smc_smp_thermo_eval(&m->p.smp, d->T, &d->smp);
}

/* Fibre rows r[] (count returned through *nr) and stress. */
static double fibre_eval(const smc_model *m, const smc_fibre *f, int mode, const double *s,
                         const double *sd, double eps, double eps_dot, const drive *d, double *r,
                         int *nr)
{
    if (f->material == SMC_MAT_SMA) {
        smc_sma_state st = {s[0], s[1]}, sdt = {sd[0], sd[1]};
        smc_sma_point pt = {eps, eps_dot, d->T, d->T_dot, f->eps_mem_full};
        *nr = 2;
        return smc_sma_rates(&m->p.sma, mode, &st, &sdt, &pt, r);
    }
    if (f->material == SMC_MAT_SMP) {
        smc_smp_state st = {s[0]}, sdt = {sd[0]};
        *nr = 1;
        return smc_smp_rates_th(&m->p.smp, m->mode_smp, &st, &sdt, eps, &d->smp, d->T_dot, r);
    }
    *nr = 0;
    return f->E_MPa * (eps - f->eps_mem_full); /* elastic: eigenstrain in eps_mem_full */
}

static int fibre_mode(const smc_model *m, int e, size_t i)
{
    return i < m->sec->n_sma ? m->mode[(size_t)e * m->sec->n_sma + i] : 0;
}

int smc_model_residual(smc_model *m, double t, const double *y, const double *yp, double *F)
{
    const smc_beam *b = &m->beam;
    drive d;
    drive_eval(m, t, &d);
    for (int e = 0; e < b->ne; e++) {
        size_t base = smc_beam_sec(b, e);
        double k = smc_beam_kappa(b, y, e), kd = smc_beam_kappa(b, yp, e), N = 0, M = 0;
        for (size_t i = 0; i < m->sec->n; i++) {
            const smc_fibre *f = &m->sec->fib[i];
            size_t o = base + 1 + f->state;
            int nr;
            double sig = fibre_eval(m, f, fibre_mode(m, e, i), y + o, yp + o, y[base] - k * f->z_mm,
                                    yp[base] - kd * f->z_mm, &d, F + o, &nr);
            N += f->area_mm2 * sig;
            M -= f->z_mm * f->area_mm2 * sig;
        }
        m->N[e] = N;
        m->M[e] = M;
    }
    smc_beam_residual(b, &m->loads, m->load_scale, y, m->N, m->M, F);
    for (size_t k = 0; k < b->n; k++)
        if (!isfinite(F[k]))
            return SMC_ENUMERIC;
    return SMC_OK;
}

/* d sigma / d eps and d sigma / d state_j at fixed temperature. */
static double stress_derivs(const smc_model *m, const smc_fibre *f, const double *s, double eps,
                            const drive *d, double dsig_ds[2])
{
    if (f->material == SMC_MAT_SMA) {
        const smc_sma_params *p = &m->p.sma;
        double S = smc_sma_compliance(p, s[0]);
        double sig = (eps - smc_sma_eps_mem(p, f->eps_mem_full, d->T) - s[1]) / S;
        dsig_ds[0] = -sig * (1.0 / p->E_M_MPa - 1.0 / p->E_A_MPa) / S;
        dsig_ds[1] = -1.0 / S;
        return 1.0 / S;
    }
    if (f->material == SMC_MAT_SMP) {
        dsig_ds[0] = -d->smp.C;
        return d->smp.C;
    }
    return f->E_MPa;
}

/* Fibre rows: directional differences along (a value, b rate) give
 * a dr/dv + b dr/dv' in one evaluation (exact in the rates, which enter linearly). */
static void fibre_rows_jac(smc_model *m, int e, size_t i, const double *y, const double *yp,
                           const drive *d, double a, double bb, smc_jac *J)
{
    const smc_beam *b = &m->beam;
    const smc_fibre *f = &m->sec->fib[i];
    size_t base = smc_beam_sec(b, e), o = base + 1 + f->state;
    double k = smc_beam_kappa(b, y, e), kd = smc_beam_kappa(b, yp, e);
    double eps = y[base] - k * f->z_mm, epsd = yp[base] - kd * f->z_mm;
    double s[2] = {y[o], f->material == SMC_MAT_SMA ? y[o + 1] : 0};
    double sd[2] = {yp[o], f->material == SMC_MAT_SMA ? yp[o + 1] : 0};
    double r0[2], r1[2];
    int nr, mode = fibre_mode(m, e, i);
    fibre_eval(m, f, mode, s, sd, eps, epsd, d, r0, &nr);
    static const double scale[3] = {1.0, 1e-3, 1e-3}; /* xi or eps_in/eps_t, strain */
    for (int j = 0; j <= nr; j++) { /* j < nr: own states; j == nr: the strain */
        double h = 1.5e-8 * (f->material == SMC_MAT_SMA ? scale[j] : 1e-3);
        double sp[2] = {s[0], s[1]}, sdp[2] = {sd[0], sd[1]}, ep = eps, epd = epsd;
        if (j < nr) {
            sp[j] += a * h;
            sdp[j] += bb * h;
        } else {
            ep += a * h;
            epd += bb * h;
        }
        fibre_eval(m, f, mode, sp, sdp, ep, epd, d, r1, &nr);
        for (int q = 0; q < nr; q++) {
            double v = (r1[q] - r0[q]) / h;
            if (j < nr) {
                smc_jac_add(J, o + q, o + j, v);
            } else { /* eps = eps0 - kappa z, kappa = (theta_{e+1} - theta_e)/ds */
                smc_jac_add(J, o + q, base, v);
                smc_jac_add(J, o + q, smc_beam_node(b, e + 1), -v * f->z_mm / b->ds);
                smc_jac_add(J, o + q, smc_beam_node(b, e), v * f->z_mm / b->ds);
            }
        }
    }
}

void smc_model_jacobian(smc_model *m, double t, const double *y, const double *yp,
                        double a_diff, double b, smc_jac *J)
{
    const smc_beam *bm = &m->beam;
    drive d;
    drive_eval(m, t, &d);
    for (int e = 0; e < bm->ne; e++) {
        size_t base = smc_beam_sec(bm, e), mrows[2];
        double k = smc_beam_kappa(bm, y, e), mcoef[2], dNe = 0, dNk = 0, dMk = 0;
        int nm = smc_beam_moment_rows(bm, e, mrows, mcoef);
        for (size_t i = 0; i < m->sec->n; i++) {
            const smc_fibre *f = &m->sec->fib[i];
            size_t o = base + 1 + f->state;
            double ds[2], z = f->z_mm, A = f->area_mm2;
            double de = stress_derivs(m, f, y + o, y[base] - k * z, &d, ds);
            dNe += A * de;
            dNk -= z * A * de;
            dMk += z * z * A * de;
            int ns = f->material == SMC_MAT_SMA ? 2 : (f->material == SMC_MAT_SMP ? 1 : 0);
            for (int j = 0; j < ns; j++) {
                smc_jac_add(J, base, o + j, A * ds[j]);
                for (int r = 0; r < nm; r++)
                    smc_jac_add(J, mrows[r], o + j, -mcoef[r] * z * A * ds[j]);
            }
            if (ns)
                fibre_rows_jac(m, e, i, y, yp, &d, a_diff, b, J);
        }
        m->dN[2 * e] = dNe;
        m->dN[2 * e + 1] = dNk;
        m->dM[2 * e] = dNk; /* dM/deps0 = -sum z A E = dN/dkappa */
        m->dM[2 * e + 1] = dMk;
    }
    smc_beam_jacobian(bm, y, m->dN, m->dM, J);
}

size_t smc_model_nroots(const smc_model *m)
{
    return 2 * (size_t)m->beam.ne * m->sec->n_sma;
}

/* Hysteresis on leaving a branch: a fibre whose own transformation nearly
 * cancels its driving rate (T_eff' ~ 0) would otherwise switch on and off at
 * round-off level; it leaves only once T_eff' reverses by more than this. */
static double rate_slack(const drive *d)
{
    return 1e-3 * fabs(d->T_dot) + 1e-9;
}

/* Values (and rates) of SMA fibre i of element e. */
static void sma_point(const smc_model *m, int e, size_t i, const drive *d, const double *y,
                      const double *yp, smc_sma_state *s, smc_sma_state *sd, smc_sma_point *pt)
{
    const smc_beam *b = &m->beam;
    const smc_fibre *f = &m->sec->fib[i];
    size_t base = smc_beam_sec(b, e), o = base + 1 + f->state;
    s->xi = y[o];
    s->eps_t = y[o + 1];
    sd->xi = yp[o];
    sd->eps_t = yp[o + 1];
    pt->T = d->T;
    pt->T_dot = d->T_dot;
    pt->eps = y[base] - smc_beam_kappa(b, y, e) * f->z_mm;
    pt->eps_dot = yp[base] - smc_beam_kappa(b, yp, e) * f->z_mm;
    pt->eps_mem_full = f->eps_mem_full;
}

void smc_model_roots(const smc_model *m, double t, const double *y, const double *yp, double *g)
{
    const smc_sma_params *p = &m->p.sma;
    drive d;
    d.T = smc_model_temperature(m, t, &d.T_dot);
    for (int e = 0; e < m->beam.ne; e++)
        for (size_t i = 0; i < m->sec->n_sma; i++) {
            size_t q = (size_t)e * m->sec->n_sma + i;
            smc_sma_state s, sd;
            smc_sma_point pt;
            sma_point(m, e, i, &d, y, yp, &s, &sd, &pt);
            int mode = m->mode[q];
            double *gq = g + 2 * q;
            if (mode != SMC_SMA_ELASTIC) { /* g1: the band's far edge (M_f or A_f) */
                double sig = smc_sma_stress(p, &s, pt.eps, smc_sma_eps_mem(p, pt.eps_mem_full, pt.T));
                gq[1] = mode == SMC_SMA_FORWARD ? smc_sma_teff_fwd(p, pt.T, sig) - p->Mf_C
                                                : p->Af_C - smc_sma_teff_rev(p, pt.T, sig, &s);
            }
            if (mode == SMC_SMA_FORWARD) {
                gq[0] = rate_slack(&d) - smc_sma_teff_rate(p, mode, &s, &sd, &pt);
            } else if (mode == SMC_SMA_REVERSE) {
                gq[0] = rate_slack(&d) + smc_sma_teff_rate(p, mode, &s, &sd, &pt);
            } else {
                double sig = smc_sma_stress(p, &s, pt.eps, smc_sma_eps_mem(p, pt.eps_mem_full, pt.T));
                gq[0] = (m->pin[q] & 1) ? 1.0 : smc_sma_teff_fwd(p, pt.T, sig) - smc_sma_surface_fwd(p, s.xi);
                gq[1] = (m->pin[q] & 2) ? 1.0 : smc_sma_surface_rev(p, s.xi) - smc_sma_teff_rev(p, pt.T, sig, &s);
            }
        }
}

/* Active-set decision for one SMA fibre from values and rates (with the
 * exit hysteresis of rate_slack for a fibre already on a branch). */
static int decide_sma(const smc_sma_params *p, int mode, double slack, const smc_sma_state *s,
                      const smc_sma_state *sd, const smc_sma_point *pt)
{
    double sig = smc_sma_stress(p, s, pt->eps, smc_sma_eps_mem(p, pt->eps_mem_full, pt->T));
    int on_fwd = s->xi < 1 - XI_PIN && smc_sma_teff_fwd(p, pt->T, sig) <= smc_sma_surface_fwd(p, s->xi) + T_ON;
    int on_rev = s->xi > XI_PIN && smc_sma_teff_rev(p, pt->T, sig, s) >= smc_sma_surface_rev(p, s->xi) - T_ON;
    double sf = mode == SMC_SMA_FORWARD ? slack : 0, sr = mode == SMC_SMA_REVERSE ? slack : 0;
    if (on_fwd && smc_sma_teff_rate(p, SMC_SMA_FORWARD, s, sd, pt) < sf)
        return SMC_SMA_FORWARD;
    if (on_rev && smc_sma_teff_rate(p, SMC_SMA_REVERSE, s, sd, pt) > -sr)
        return SMC_SMA_REVERSE;
    return SMC_SMA_ELASTIC;
}

int smc_model_update_modes(smc_model *m, double t, const double *y, const double *yp,
                           int *entered)
{
    drive d;
    d.T = smc_model_temperature(m, t, &d.T_dot);
    int changed = 0, smp = d.T_dot > 0 ? SMC_SMP_HEATING : (d.T_dot < 0 ? SMC_SMP_COOLING : SMC_SMP_HOLD);
    if (smp != m->mode_smp && m->sec->n_smp) {
        m->mode_smp = smp;
        changed++;
    }
    for (int e = 0; e < m->beam.ne; e++)
        for (size_t i = 0; i < m->sec->n_sma; i++) {
            size_t q = (size_t)e * m->sec->n_sma + i;
            smc_sma_state s, sd;
            smc_sma_point pt;
            sma_point(m, e, i, &d, y, yp, &s, &sd, &pt);
            int want = decide_sma(&m->p.sma, m->mode[q], rate_slack(&d), &s, &sd, &pt);
            m->pin[q] = (s.xi > 1 - XI_PIN ? 1 : 0) | (s.xi < XI_PIN ? 2 : 0);
            if (want != m->mode[q]) {
                *entered += want != SMC_SMA_ELASTIC;
                m->mode[q] = want;
                changed++;
            }
        }
    return changed;
}

int smc_model_apply_roots(smc_model *m, const int *rootsfound)
{
    int n = 0;
    for (size_t q = 0; q < (size_t)m->beam.ne * m->sec->n_sma; q++) {
        int *md = &m->mode[q];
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
    return fabs(T_dot) > 0 ? band / fabs(T_dot) : 1.0;
}

void smc_model_mode_counts(const smc_model *m, long counts[3])
{
    counts[0] = counts[1] = counts[2] = 0;
    for (size_t q = 0; q < (size_t)m->beam.ne * m->sec->n_sma; q++)
        counts[m->mode[q]]++;
}

void smc_model_means(const smc_model *m, double t, const double *y, double *xi_mean,
                     double *zeta_mean)
{
    double xs = 0, as = 0;
    for (int e = 0; e < m->beam.ne; e++)
        for (size_t i = 0; i < m->sec->n_sma; i++) {
            const smc_fibre *f = &m->sec->fib[i];
            xs += f->area_mm2 * y[smc_beam_sec(&m->beam, e) + 1 + f->state];
            as += f->area_mm2;
        }
    *xi_mean = as > 0 ? xs / as : NAN;
    *zeta_mean = m->sec->n_smp ? smc_smp_zeta(&m->p.smp, smc_model_temperature(m, t, NULL)) : NAN;
}
