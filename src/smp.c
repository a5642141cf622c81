/* SMP fibre law (spec sec. 4): Bodaghi glassy fraction and frozen strain. */
#include "smc/smp.h"

#include <math.h>

/* tanh(a) - tanh(b) = sinh(a - b) / (cosh a cosh b): exact where both tanh are
 * near -1 (the rubbery end), which the naive difference loses to round-off. */
static double tanh_diff(double a, double b)
{
    if (fabs(a) < 300 && fabs(b) < 300)
        return sinh(a - b) / (cosh(a) * cosh(b));
    return tanh(a) - tanh(b);
}

static double zeta_raw(const smc_smp_params *p, double T)
{
    double a = p->u_per_C * p->Tg_C;
    return -tanh_diff(a - p->v_per_C * T, a - p->v_per_C * p->Th_C) /
           tanh_diff(a - p->v_per_C * p->Th_C, a - p->v_per_C * p->Tl_C);
}

double smc_smp_zeta(const smc_smp_params *p, double T)
{
    double z = zeta_raw(p, T);
    return z < 0 ? 0 : (z > 1 ? 1 : z);
}

double smc_smp_dzeta_dT(const smc_smp_params *p, double T)
{
    double z = zeta_raw(p, T);
    if (z <= 0 || z >= 1)
        return 0.0;
    double a = p->u_per_C * p->Tg_C, c = cosh(a - p->v_per_C * T);
    double den = tanh_diff(a - p->v_per_C * p->Th_C, a - p->v_per_C * p->Tl_C);
    return p->v_per_C / (c * c * den);
}

/* d ln(zeta)/dT in closed form, so heating never divides by a vanishing zeta:
 * zeta = sinh(v (T_h - T)) / (cosh(a - v T) cosh(a - v T_h) D). */
static double dlogzeta_dT(const smc_smp_params *p, double T)
{
    double v = p->v_per_C, x = v * (p->Th_C - T);
    if (T <= p->Tl_C || x <= 0)
        return 0.0;
    return -v / tanh(x) + v * tanh(p->u_per_C * p->Tg_C - v * T);
}

double smc_smp_modulus(const smc_smp_params *p, double zeta)
{
    if (p->mixture == SMC_MIX_VOIGT)
        return zeta * p->E_g_MPa + (1.0 - zeta) * p->E_r_MPa;
    return 1.0 / (zeta / p->E_g_MPa + (1.0 - zeta) / p->E_r_MPa);
}

double smc_smp_stress(const smc_smp_params *p, const smc_smp_state *s, double eps, double T)
{
    return smc_smp_modulus(p, smc_smp_zeta(p, T)) * (eps - s->eps_in);
}

static int finite_or_error(const smc_smp_state *s, const smc_smp_result *o, smc_error *err)
{
    if (!isfinite(s->eps_in) || !isfinite(o->sigma) || !isfinite(o->eps))
        return smc_error_set(err, SMC_ENUMERIC, "SMP update produced a non-finite state");
    return SMC_OK;
}

/* Heating (P8): eps_in scales with zeta; zeta_old = 0 means nothing is frozen. */
static double heat_scale(double z0, double z1)
{
    return z0 > 0 ? z1 / z0 : 0.0;
}

int smc_smp_update_strain(const smc_smp_params *p, smc_smp_state *s, double eps, double T_old,
                          double T, smc_smp_result *out, smc_error *err)
{
    double z0 = smc_smp_zeta(p, T_old), z1 = smc_smp_zeta(p, T), dz = z1 - z0;
    double C = smc_smp_modulus(p, z1);
    out->tangent = C;
    if (dz > 0) { /* (P9), 1D: backward Euler of eps_in' = zeta' sigma / E_r */
        double k = dz * C / p->E_r_MPa;
        s->eps_in = (s->eps_in + k * eps) / (1.0 + k);
        out->tangent = C / (1.0 + k);
    } else if (dz < 0) {
        s->eps_in *= heat_scale(z0, z1);
    }
    out->zeta = z1;
    out->eps = eps;
    out->sigma = C * (eps - s->eps_in);
    return finite_or_error(s, out, err);
}

int smc_smp_update_stress(const smc_smp_params *p, smc_smp_state *s, double sigma,
                          double T_old, double T, smc_smp_result *out, smc_error *err)
{
    double z0 = smc_smp_zeta(p, T_old), z1 = smc_smp_zeta(p, T), dz = z1 - z0;
    double C = smc_smp_modulus(p, z1);
    if (dz > 0)
        s->eps_in += dz * sigma / p->E_r_MPa;
    else if (dz < 0)
        s->eps_in *= heat_scale(z0, z1);
    out->zeta = z1;
    out->sigma = sigma;
    out->tangent = C;
    out->eps = s->eps_in + sigma / C;
    return finite_or_error(s, out, err);
}

void smc_smp_thermo_eval(const smc_smp_params *p, double T, smc_smp_thermo *th)
{
    th->T = T;
    th->zeta = smc_smp_zeta(p, T);
    th->dzeta_dT = smc_smp_dzeta_dT(p, T);
    th->dlogzeta_dT = dlogzeta_dT(p, T);
    th->C = smc_smp_modulus(p, th->zeta);
}

double smc_smp_rates_th(const smc_smp_params *p, int mode, const smc_smp_state *s,
                        const smc_smp_state *s_dot, double eps, const smc_smp_thermo *th,
                        double T_dot, double *r)
{
    double sig = th->C * (eps - s->eps_in);
    if (mode == SMC_SMP_COOLING)
        *r = s_dot->eps_in - th->dzeta_dT * T_dot * sig / p->E_r_MPa;
    else if (mode == SMC_SMP_HEATING)
        *r = s_dot->eps_in - th->dlogzeta_dT * T_dot * s->eps_in;
    else
        *r = s_dot->eps_in;
    return sig;
}

double smc_smp_rates(const smc_smp_params *p, int mode, const smc_smp_state *s,
                     const smc_smp_state *s_dot, double eps, double T, double T_dot,
                     double *r)
{
    smc_smp_thermo th;
    smc_smp_thermo_eval(p, T, &th);
    return smc_smp_rates_th(p, mode, s, s_dot, eps, &th, T_dot, r);
}

double smc_smp_visco_shift(double C1, double C2, double T, double Tg)
{
    double d = T - Tg, e = C2 + d > 1e-9 ? -C1 * d / (C2 + d) : 30.0;
    e = e > 30 ? 30 : (e < -30 ? -30 : e);
    return pow(10.0, e);
}

double smc_smp_visco_residual(double E_v, double tau, double q, double q_dot, double eps_dot)
{
    return q_dot - E_v * eps_dot + q / tau;
}
