/* SMP fibre law (spec sec. 4): Bodaghi glassy fraction and frozen strain. */
#include "smc/smp.h"
#include "engine/smp_impl.h"

#include <math.h>

/* tanh(a) - tanh(b) = sinh(a - b) / (cosh a cosh b): exact where both tanh are
 * near -1 (the rubbery end), which the naive difference loses to round-off. */
static double tanh_diff(double a, double b)
{
    if (fabs(a) < 300 && fabs(b) < 300)
        return sinh(a - b) / (cosh(a) * cosh(b));
    return tanh(a) - tanh(b);
}

/* (P3) with x = u T_g - v T, y = v (T_h - T), b = u T_g - v T_h, c = u T_g - v T_l:
 * zeta = -(tanh x - tanh b) / (tanh b - tanh c) = -sinh y / (cosh x cosh b D),
 * D = tanh b - tanh c; d zeta/dT = v / (cosh^2 x D); d ln zeta/dT =
 * v tanh x - v / tanh y.  The hyperbolic functions of x and y come from one
 * expm1 each (sinh y = e (e + 2) / 2 (e + 1) with e = expm1 y, accurate at
 * small y; cosh, tanh likewise): two calls per temperature for the eighteen
 * of evaluating each function on its own, where heat transfer evaluates them
 * for every cell at every residual; cosh b and D depend on the parameters
 * alone (smc_smp_glass, once per model).  Outside |x|, |y|, |b|, |c| < 300
 * the tanh forms take over. */
typedef struct {
    double zeta_raw, dzeta_dT, dlogzeta_dT;
} zeta_parts;

/* sinh and cosh from expm1 |x| (e^|x| = 1 + expm1 |x| keeps its digits; at
 * x < 0 the e^x = 1 + expm1 x of a negative x would lose them: 1.5e-7 at
 * x = -19).  |x| < 300: e^(2|x|) stays finite. */
static void hyperbolic(double x, double *sh, double *ch)
{
    double e = expm1(fabs(x)), g = e + 1.0;
    *sh = copysign(e * (e + 2.0) / (2.0 * g), x);
    *ch = (g * g + 1.0) / (2.0 * g);
}

void smc_smp_glass_refresh(const smc_smp_params *p, smc_smp_glass *g)
{
    if (g->a != p->u_per_C * p->Tg_C || g->v != p->v_per_C || g->Th != p->Th_C || g->Tl != p->Tl_C)
        smc_smp_glass_init(p, g);
}

void smc_smp_glass_init(const smc_smp_params *p, smc_smp_glass *g)
{
    double v = p->v_per_C, a = p->u_per_C * p->Tg_C, b = a - v * p->Th_C, c = a - v * p->Tl_C;
    g->a = a;
    g->v = v;
    g->Th = p->Th_C;
    g->Tl = p->Tl_C;
    g->closed = fabs(b) < 300 && fabs(c) < 300;
    if (!g->closed) {
        g->chb = 0;
        g->D = tanh_diff(b, c);
        return;
    }
    double shb, shc, chc, shd, chd;
    hyperbolic(b, &shb, &g->chb);
    hyperbolic(c, &shc, &chc);
    hyperbolic(b - c, &shd, &chd);
    g->D = shd / (g->chb * chc);
}

static void zeta_eval(const smc_smp_params *p, const smc_smp_glass *g, double T, zeta_parts *z)
{
    double v = p->v_per_C, a = p->u_per_C * p->Tg_C, x = a - v * T, y = v * (p->Th_C - T);
    if (!(g->closed && fabs(x) < 300 && fabs(y) < 300)) {
        double b = a - v * p->Th_C, D = g->closed ? tanh_diff(b, a - v * p->Tl_C) : g->D, cx = cosh(x);
        z->zeta_raw = -tanh_diff(x, b) / D;
        z->dzeta_dT = v / (cx * cx * D);
        z->dlogzeta_dT = y > 0 ? -v / tanh(y) + v * tanh(x) : 0.0;
        return;
    }
    double shx, chx, shy, chy;
    hyperbolic(x, &shx, &chx);
    hyperbolic(y, &shy, &chy);
    z->zeta_raw = -shy / (chx * g->chb * g->D);
    z->dzeta_dT = v / (chx * chx * g->D);
    z->dlogzeta_dT = y > 0 ? -v * chy / shy + v * shx / chx : 0.0;
}

static double clip01(double z)
{
    return z < 0 ? 0 : (z > 1 ? 1 : z);
}

double smc_smp_zeta(const smc_smp_params *p, double T)
{
    zeta_parts z;
    smc_smp_glass g;
    smc_smp_glass_init(p, &g);
    zeta_eval(p, &g, T, &z);
    return clip01(z.zeta_raw);
}

double smc_smp_dzeta_dT(const smc_smp_params *p, double T)
{
    zeta_parts z;
    smc_smp_glass g;
    smc_smp_glass_init(p, &g);
    zeta_eval(p, &g, T, &z);
    return z.zeta_raw <= 0 || z.zeta_raw >= 1 ? 0.0 : z.dzeta_dT;
}

/* d ln(zeta)/dT in closed form, so heating never divides by a vanishing zeta. */
static double dlogzeta_dT(const smc_smp_params *p, const zeta_parts *z, double T)
{
    return T <= p->Tl_C ? 0.0 : z->dlogzeta_dT;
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
    smc_smp_glass g;
    smc_smp_glass_init(p, &g);
    smc_smp_thermo_eval_glass(p, &g, T, th);
}

void smc_smp_thermo_eval_glass(const smc_smp_params *p, const smc_smp_glass *g, double T, smc_smp_thermo *th)
{
    zeta_parts z;
    zeta_eval(p, g, T, &z);
    th->T = T;
    th->zeta = clip01(z.zeta_raw);
    th->dzeta_dT = z.zeta_raw <= 0 || z.zeta_raw >= 1 ? 0.0 : z.dzeta_dT;
    th->dlogzeta_dT = dlogzeta_dT(p, &z, T);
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
