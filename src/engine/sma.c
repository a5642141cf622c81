/* SMA fibre law (spec sec. 3): transformation surfaces, return map for a
 * material point and the rate form used in the DAE. */
#include "smc/sma.h"
#include "engine/sma_impl.h"

#include <math.h>
#include <gsl/gsl_errno.h>
#include <gsl/gsl_roots.h>

#define XI_TINY 1e-12
/* MPa: a fibre with |sigma| below this is at sigma = 0 (sign_rule regulating):
 * the root locates the crossing far closer, the equilibrium correction at a
 * restart moves sigma by ~1e-5 MPa at the default tolerances. */
#define SIG_ON 1e-3
/* s: a regulating fibre's sigma decays to 0 with this time constant (drift
 * only: it enters at sigma ~ 0). */
#define REG_TAU_S 1e-2
/* exit hysteresis of the regulating mode, a share of H_cur(0) xi' */
#define REG_SLACK 1e-3

static int exact_sign(const smc_sma_params *p)
{
    return p->sign_rule == SMC_SIGN_REGULATING;
}

static double sgn(double x)
{
    return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0);
}

/* tanh(sigma/w), exact +-1 beyond |x| = 20 (saves the exp on most fibres). */
static double smooth_sign(const smc_sma_params *p, double sigma)
{
    double x = sigma / p->abs_smoothing_MPa;
    return x > 20 ? 1.0 : (x < -20 ? -1.0 : tanh(x));
}

double smc_sma_abs(const smc_sma_params *p, double sigma)
{
    if (exact_sign(p))
        return fabs(sigma);
    /* sigma*tanh(sigma/w): smooth at 0, equal to |sigma| to round-off for |sigma| >> w,
     * so surface shifts are exactly |sigma|/C at realistic stresses. */
    return sigma * smooth_sign(p, sigma);
}

double smc_sma_dabs(const smc_sma_params *p, double sigma)
{
    if (exact_sign(p))
        return sgn(sigma);
    double x = sigma / p->abs_smoothing_MPa, t = smooth_sign(p, sigma);
    return t + x * (1.0 - t * t);
}

/* The wire's compliance at martensite fraction xi, with a series bond's
 * interface compliance added (its strain counts in the wire's elastic strain). */
double smc_sma_compliance(const smc_sma_params *p, double xi)
{
    return (1.0 + p->series_bond_factor) / p->E_A_MPa + xi * (1.0 / p->E_M_MPa - 1.0 / p->E_A_MPa);
}

static double ramp(const smc_sma_params *p, double T)
{
    double r = (T - p->As_C) / (p->Af_C - p->As_C);
    return r < 0 ? 0 : (r > 1 ? 1 : r);
}

double smc_sma_eps_mem(const smc_sma_params *p, double eps_mem_full, double T)
{
    return p->memory == SMC_MEMORY_COMSOL_RAMP ? eps_mem_full * ramp(p, T) : eps_mem_full;
}

double smc_sma_deps_mem_dT(const smc_sma_params *p, double eps_mem_full, double T)
{
    if (p->memory != SMC_MEMORY_COMSOL_RAMP || T <= p->As_C || T >= p->Af_C)
        return 0.0;
    return eps_mem_full / (p->Af_C - p->As_C);
}

double smc_sma_stress(const smc_sma_params *p, const smc_sma_state *s, double eps, double eps_mem)
{
    return (eps - eps_mem - s->eps_t) / smc_sma_compliance(p, s->xi);
}

double smc_sma_teff_fwd(const smc_sma_params *p, double T, double sigma)
{
    return p->stress_dependent_temps ? T - smc_sma_abs(p, sigma) / p->CM_MPa_per_C : T;
}

static double hmax(const smc_sma_params *p);

/* Direction of the stored transformation strain, eps_t/xi (what reverse
 * transformation recovers). */
static double rev_direction(const smc_sma_state *s)
{
    return s->xi > 1e-12 ? s->eps_t / s->xi : 0.0;
}

double smc_sma_teff_rev(const smc_sma_params *p, double T, double sigma, const smc_sma_state *s)
{
    if (!p->stress_dependent_temps)
        return T;
    if (!s || p->reverse_shift == SMC_REVERSE_ABS)
        return T - smc_sma_abs(p, sigma) / p->CA_MPa_per_C;
    /* Lagoudas: the reverse driving force is sigma . Lambda_r with Lambda_r = eps_t/xi,
     * scaled so that fully oriented martensite (eps_t = H xi sgn sigma) shifts by |sigma|/C_A */
    return T - sigma * rev_direction(s) / (hmax(p) * p->CA_MPa_per_C);
}

/* Lagoudas 2012 hardening shape g(xi) = (1 + xi^a - (1-xi)^b)/2, increasing 0 -> 1. */
static double hard_g(double xi, double a, double b)
{
    xi = xi < 0 ? 0 : (xi > 1 ? 1 : xi); /* integration drift may leave [0,1] slightly */
    double pa = a == 0.5 ? sqrt(xi) : pow(xi, a), pb = b == 0.5 ? sqrt(1.0 - xi) : pow(1.0 - xi, b);
    return 0.5 * (1.0 + pa - pb);
}

/* xi^(a-1), with the common a = 1/2 without pow. */
static double pow_m1(double xi, double a)
{
    return a == 0.5 ? 1.0 / sqrt(xi) : pow(xi, a - 1.0);
}

static double hard_dg(double xi, double a, double b)
{
    /* Infinite at an edge when the exponent is below 1: the band edge has zero rate. */
    double d1 = xi > 0 ? a * pow_m1(xi, a) : (a < 1 ? INFINITY : (a == 1 ? 1.0 : 0.0));
    double d2 = xi < 1 ? b * pow_m1(1.0 - xi, b) : (b < 1 ? INFINITY : (b == 1 ? 1.0 : 0.0));
    return 0.5 * (d1 + d2);
}

/* Inverse of g on [0,1]: closed form for a = b = 1/2, safeguarded Newton otherwise. */
static double hard_ginv(double tau, double a, double b)
{
    if (tau <= 0)
        return 0.0;
    if (tau >= 1)
        return 1.0;
    if (a == 0.5 && b == 0.5) {
        double c = 2.0 * tau - 1.0, r = 0.5 * (c + sqrt(2.0 - c * c));
        return r * r;
    }
    double lo = 0, hi = 1, x = tau;
    for (int it = 0; it < 100; it++) {
        double f = hard_g(x, a, b) - tau;
        if (fabs(f) < 1e-15)
            break;
        if (f > 0)
            hi = x;
        else
            lo = x;
        double d = hard_dg(x, a, b), xn = x - f / d;
        x = (isfinite(xn) && xn > lo && xn < hi) ? xn : 0.5 * (lo + hi);
        if (hi - lo < 1e-15)
            break;
    }
    return x;
}

double smc_sma_surface_fwd(const smc_sma_params *p, double xi)
{
    return p->Ms_C + (p->Mf_C - p->Ms_C) * hard_g(xi, p->n1, p->n2);
}

double smc_sma_surface_rev(const smc_sma_params *p, double xi)
{
    return p->Af_C + (p->As_C - p->Af_C) * hard_g(xi, p->n3, p->n4);
}

double smc_sma_xi_fwd(const smc_sma_params *p, double teff)
{
    return hard_ginv((teff - p->Ms_C) / (p->Mf_C - p->Ms_C), p->n1, p->n2);
}

double smc_sma_xi_rev(const smc_sma_params *p, double teff)
{
    return hard_ginv((teff - p->Af_C) / (p->As_C - p->Af_C), p->n3, p->n4);
}

/* dX/dT_eff = 1 / (dT_surface/dxi) at xi = X(T_eff); zero outside the open band.
 * Evaluated at T_eff (not at the state xi) so that a branch entered exactly at
 * its edge, where the rate is zero, still starts to move. */
static double dxi_branch(double teff, double T0, double T1, double a, double b)
{
    double tau = (teff - T0) / (T1 - T0);
    if (tau <= 0 || tau >= 1)
        return 0.0;
    double dg = hard_dg(hard_ginv(tau, a, b), a, b);
    return isfinite(dg) && dg > 0 ? 1.0 / (dg * (T1 - T0)) : 0.0;
}

double smc_sma_dxi_fwd(const smc_sma_params *p, double teff)
{
    return dxi_branch(teff, p->Ms_C, p->Mf_C, p->n1, p->n2);
}

double smc_sma_dxi_rev(const smc_sma_params *p, double teff)
{
    return dxi_branch(teff, p->Af_C, p->As_C, p->n3, p->n4);
}

/* ---- Brinson (Liang-Rogers cosine) and Tanaka (exponential) kinetics ------- */

/* ln(100): Tanaka's exponentials reach 99 % of the transformation at the
 * finish temperatures M_f, A_f (a_M = ln(0.01)/(M_s - M_f) in
 * xi = 1 - exp(a_M (M_s - T)), a_A = ln(0.01)/(A_s - A_f) in xi = exp(a_A (A_s - T))). */
#define LN100 4.605170185988091368
#define G_TINY 1e-300
#define KIN_PI 3.14159265358979323846

/* G_M(T): untransformed share (1 - xi) of the major forward loop, 1 at and above M_s. */
static double major_G(const smc_sma_params *p, double T)
{
    if (T >= p->Ms_C)
        return 1.0;
    if (p->kinetics == SMC_KINETICS_TANAKA)
        return exp(LN100 * (T - p->Ms_C) / (p->Ms_C - p->Mf_C));
    if (T <= p->Mf_C)
        return 0.0;
    return 0.5 * (1.0 - cos(KIN_PI * (T - p->Mf_C) / (p->Ms_C - p->Mf_C)));
}

static double major_dG(const smc_sma_params *p, double T)
{
    double w = p->Ms_C - p->Mf_C;
    if (T >= p->Ms_C)
        return 0.0;
    if (p->kinetics == SMC_KINETICS_TANAKA)
        return LN100 / w * exp(LN100 * (T - p->Ms_C) / w);
    if (T <= p->Mf_C)
        return 0.0;
    return 0.5 * KIN_PI / w * sin(KIN_PI * (T - p->Mf_C) / w);
}

static double major_Ginv(const smc_sma_params *p, double G)
{
    double w = p->Ms_C - p->Mf_C;
    if (G >= 1)
        return p->Ms_C;
    if (p->kinetics == SMC_KINETICS_TANAKA)
        return p->Ms_C + w * log(fmax(G, G_TINY)) / LN100;
    if (G <= 0)
        return p->Mf_C;
    return p->Mf_C + w * acos(1.0 - 2.0 * G) / KIN_PI;
}

/* g_A(T): remaining share (xi) of the major reverse loop, 1 at and below A_s. */
static double major_gA(const smc_sma_params *p, double T)
{
    if (T <= p->As_C)
        return 1.0;
    if (p->kinetics == SMC_KINETICS_TANAKA)
        return exp(-LN100 * (T - p->As_C) / (p->Af_C - p->As_C));
    if (T >= p->Af_C)
        return 0.0;
    return 0.5 * (1.0 + cos(KIN_PI * (T - p->As_C) / (p->Af_C - p->As_C)));
}

static double major_dgA(const smc_sma_params *p, double T)
{
    double w = p->Af_C - p->As_C;
    if (T <= p->As_C)
        return 0.0;
    if (p->kinetics == SMC_KINETICS_TANAKA)
        return -LN100 / w * exp(-LN100 * (T - p->As_C) / w);
    if (T >= p->Af_C)
        return 0.0;
    return -0.5 * KIN_PI / w * sin(KIN_PI * (T - p->As_C) / w);
}

static double major_gAinv(const smc_sma_params *p, double g)
{
    double w = p->Af_C - p->As_C;
    if (g >= 1)
        return p->As_C;
    if (p->kinetics == SMC_KINETICS_TANAKA)
        return p->As_C - w * log(fmax(g, G_TINY)) / LN100;
    if (g <= 0)
        return p->Af_C;
    return p->As_C + w * acos(2.0 * g - 1.0) / KIN_PI;
}

void smc_sma_branch_init(const smc_sma_params *p, double xi, smc_sma_branch *b)
{
    b->xi_f = b->xi_r = xi;
    b->te_f_C = p->Ms_C;
    b->te_r_C = p->As_C;
}

void smc_sma_branch_mark(const smc_sma_params *p, int mode, double xi, double te_fwd, double te_rev,
                         smc_sma_branch *b)
{
    if (mode == SMC_SMA_REVERSE) {
        b->xi_f = xi;
        b->te_f_C = fmin(p->Ms_C, te_fwd);
    } else if (mode == SMC_SMA_FORWARD) {
        b->xi_r = xi;
        b->te_r_C = fmax(p->As_C, te_rev);
    }
}

static smc_sma_branch major_branch(const smc_sma_params *p, const smc_sma_branch *b)
{
    if (b)
        return *b;
    smc_sma_branch m = {0.0, p->Ms_C, 1.0, p->As_C};
    return m;
}

double smc_sma_branch_xi(const smc_sma_params *p, int mode, const smc_sma_branch *b, double teff)
{
    if (p->kinetics == SMC_KINETICS_LAGOUDAS)
        return mode == SMC_SMA_FORWARD ? smc_sma_xi_fwd(p, teff) : smc_sma_xi_rev(p, teff);
    smc_sma_branch a = major_branch(p, b);
    if (mode == SMC_SMA_FORWARD) {
        double G0 = major_G(p, a.te_f_C);
        return G0 > 0 ? 1.0 - (1.0 - a.xi_f) * major_G(p, teff) / G0 : a.xi_f;
    }
    double g0 = major_gA(p, a.te_r_C);
    return g0 > 0 ? a.xi_r * major_gA(p, teff) / g0 : a.xi_r;
}

double smc_sma_branch_dxi(const smc_sma_params *p, int mode, const smc_sma_branch *b, double teff)
{
    if (p->kinetics == SMC_KINETICS_LAGOUDAS)
        return mode == SMC_SMA_FORWARD ? smc_sma_dxi_fwd(p, teff) : smc_sma_dxi_rev(p, teff);
    smc_sma_branch a = major_branch(p, b);
    if (p->kinetics == SMC_KINETICS_TANAKA) {
        /* the exponential continued on both sides of the anchor (te_f <= M_s,
         * te_r >= A_s): a fibre enters its branch within T_ON of the anchor, and a
         * rate cut to zero on the near side of it is a jump inside IDA's first step
         * (the paper cycle failed there with h = 5e-8 s) */
        if (mode == SMC_SMA_FORWARD) {
            double k = LN100 / (p->Ms_C - p->Mf_C);
            return -(1.0 - a.xi_f) * k * exp(k * (teff - a.te_f_C));
        }
        double k = LN100 / (p->Af_C - p->As_C);
        return -a.xi_r * k * exp(-k * (teff - a.te_r_C));
    }
    if (mode == SMC_SMA_FORWARD) { /* zero above the anchor, as outside lagoudas's band */
        double G0 = major_G(p, a.te_f_C);
        return G0 > 0 && teff <= a.te_f_C ? -(1.0 - a.xi_f) * major_dG(p, teff) / G0 : 0.0;
    }
    double g0 = major_gA(p, a.te_r_C);
    return g0 > 0 && teff >= a.te_r_C ? a.xi_r * major_dgA(p, teff) / g0 : 0.0;
}

double smc_sma_branch_surface(const smc_sma_params *p, int mode, const smc_sma_branch *b, double xi)
{
    if (p->kinetics == SMC_KINETICS_LAGOUDAS)
        return mode == SMC_SMA_FORWARD ? smc_sma_surface_fwd(p, xi) : smc_sma_surface_rev(p, xi);
    smc_sma_branch a = major_branch(p, b);
    if (mode == SMC_SMA_FORWARD) {
        if (xi <= a.xi_f)
            return a.te_f_C;
        return major_Ginv(p, major_G(p, a.te_f_C) * (1.0 - xi) / (1.0 - a.xi_f));
    }
    if (xi >= a.xi_r)
        return a.te_r_C;
    return major_gAinv(p, major_gA(p, a.te_r_C) * xi / a.xi_r);
}

int smc_sma_has_band_end(const smc_sma_params *p)
{
    return p->kinetics != SMC_KINETICS_TANAKA;
}

double smc_sma_hcur(const smc_sma_params *p, double sigma)
{
    if (p->H_model == SMC_H_CONSTANT)
        return p->H;
    double s = smc_sma_abs(p, sigma);
    if (s <= p->sigma_crit_MPa)
        return p->H_min;
    return p->H_min + (p->H_sat - p->H_min) * (1.0 - exp(-p->k_t_per_MPa * (s - p->sigma_crit_MPa)));
}

/* Forward transformation direction: d eps_t / d xi = H_cur sgn(sigma)
 * (sign_rule regulating: the exact sign; 0 at sigma = 0, where the return
 * map and the regulating mode give eps_t from sigma instead). */
static double fwd_direction(const smc_sma_params *p, double sigma)
{
    return smc_sma_hcur(p, sigma) * (exact_sign(p) ? sgn(sigma) : smooth_sign(p, sigma));
}

static double hmax(const smc_sma_params *p)
{
    return p->H_model == SMC_H_CONSTANT ? p->H : p->H_sat;
}

void smc_sma_state_init_flat(const smc_sma_params *p, double eps_mem_full, smc_sma_state *s)
{
    s->xi = 1.0;
    s->eps_t = p->memory == SMC_MEMORY_COMSOL_RAMP ? 0.0 : -eps_mem_full;
}

/* ---- incremental return map ------------------------------------------------ */

typedef struct {
    const smc_sma_params *p;
    double e_avail; /* eps - eps_mem - eps_t(old) */
    double xi0, et0, T, sigma;
    const smc_sma_branch *b; /* branch memory (NULL: the major loop) */
} sma_ctx;

/* Brent root of f on [lo, hi] (sign change assumed); endpoints handled. */
static double brent(double (*f)(double, void *), void *ctx, double lo, double hi)
{
    double flo = f(lo, ctx), fhi = f(hi, ctx);
    if (!isfinite(flo) || !isfinite(fhi)) /* never hand GSL a NaN: its default handler aborts */
        return NAN;
    if (flo == 0)
        return lo;
    if (fhi == 0 || (flo > 0) == (fhi > 0))
        return fhi == 0 ? hi : (fabs(flo) < fabs(fhi) ? lo : hi);
    gsl_function F = {f, ctx};
    gsl_root_fsolver *s = gsl_root_fsolver_alloc(gsl_root_fsolver_brent);
    if (!s)
        return NAN; /* out of memory: reaches the caller as a non-finite value, not a made-up root */
    gsl_root_fsolver_set(s, &F, lo, hi);
    double r = 0.5 * (lo + hi);
    for (int it = 0; it < 200; it++) {
        if (gsl_root_fsolver_iterate(s) != GSL_SUCCESS)
            break;
        r = gsl_root_fsolver_root(s);
        double a = gsl_root_fsolver_x_lower(s), b = gsl_root_fsolver_x_upper(s);
        if (gsl_root_test_interval(a, b, 0, 1e-15) == GSL_SUCCESS)
            break;
    }
    gsl_root_fsolver_free(s);
    return r;
}

/* Forward step to xi: sigma solves sigma S(xi) + Lambda(sigma)(xi - xi0) = e_avail. */
static double fwd_sigma_eq(double sigma, void *vc)
{
    sma_ctx *c = vc;
    double dxi = c->sigma; /* reused slot: current xi - xi0 */
    return sigma * smc_sma_compliance(c->p, c->xi0 + dxi) + fwd_direction(c->p, sigma) * dxi - c->e_avail;
}

static double fwd_sigma(sma_ctx *c, double xi)
{
    sma_ctx inner = *c;
    double dxi = xi - c->xi0, S = smc_sma_compliance(c->p, xi), h = hmax(c->p) * fabs(dxi);
    inner.sigma = dxi;
    return brent(fwd_sigma_eq, &inner, (c->e_avail - h) / S - 1.0, (c->e_avail + h) / S + 1.0);
}

static double fwd_residual(double xi, void *vc)
{
    sma_ctx *c = vc;
    return xi - smc_sma_branch_xi(c->p, SMC_SMA_FORWARD, c->b, smc_sma_teff_fwd(c->p, c->T, fwd_sigma(c, xi)));
}

static double rev_sigma(const sma_ctx *c, double xi)
{
    double et = c->xi0 > XI_TINY ? c->et0 * xi / c->xi0 : 0.0;
    return (c->e_avail + c->et0 - et) / smc_sma_compliance(c->p, xi);
}

static double rev_residual(double xi, void *vc)
{
    sma_ctx *c = vc;
    smc_sma_state dir = {c->xi0, c->et0}; /* eps_t/xi is constant along the reverse branch */
    return xi - smc_sma_branch_xi(c->p, SMC_SMA_REVERSE, c->b, smc_sma_teff_rev(c->p, c->T, rev_sigma(c, xi), &dir));
}

/* One strain-controlled increment without the tangent. */
static void sma_strain_step(const smc_sma_params *p, smc_sma_state *s, const smc_sma_branch *b, double eps,
                            double em, double T, double *sigma, int *mode)
{
    sma_ctx c = {p, eps - em - s->eps_t, s->xi, s->eps_t, T, 0, b};
    double sig = c.e_avail / smc_sma_compliance(p, s->xi);
    *mode = SMC_SMA_ELASTIC;
    if (smc_sma_branch_xi(p, SMC_SMA_FORWARD, b, smc_sma_teff_fwd(p, T, sig)) > s->xi + XI_TINY) {
        double xi = brent(fwd_residual, &c, s->xi, 1.0);
        sig = fwd_sigma(&c, xi);
        /* regulating: sigma ~ 0 where |e_avail| <= H dxi, and eps_t takes the rest */
        s->eps_t = exact_sign(p) ? eps - em - smc_sma_compliance(p, xi) * sig
                                 : c.et0 + fwd_direction(p, sig) * (xi - c.xi0);
        s->xi = xi;
        *mode = SMC_SMA_FORWARD;
    } else if (smc_sma_branch_xi(p, SMC_SMA_REVERSE, b, smc_sma_teff_rev(p, T, sig, s)) < s->xi - XI_TINY) {
        double xi = brent(rev_residual, &c, 0.0, s->xi);
        sig = rev_sigma(&c, xi);
        s->eps_t = c.xi0 > XI_TINY ? c.et0 * xi / c.xi0 : 0.0;
        s->xi = xi;
        *mode = SMC_SMA_REVERSE;
    }
    *sigma = sig;
}

static int check_finite(const smc_sma_state *s, double sigma, smc_error *err)
{
    if (!isfinite(s->xi) || !isfinite(s->eps_t) || !isfinite(sigma))
        return smc_error_set(err, SMC_ENUMERIC, "SMA update produced a non-finite state");
    return SMC_OK;
}

/* After a transforming increment the opposite branch starts from the new state. */
static void mark_branch(const smc_sma_params *p, int mode, const smc_sma_state *s, double T, double sigma,
                        smc_sma_branch *b)
{
    if (b && mode != SMC_SMA_ELASTIC && p->kinetics != SMC_KINETICS_LAGOUDAS)
        smc_sma_branch_mark(p, mode, s->xi, smc_sma_teff_fwd(p, T, sigma), smc_sma_teff_rev(p, T, sigma, s), b);
}

static int need_branch(const smc_sma_params *p, const smc_sma_branch *b, smc_error *err)
{
    if (!b && p->kinetics != SMC_KINETICS_LAGOUDAS)
        return smc_error_set(err, SMC_EINVAL, "SMA update: kinetics brinson/tanaka need the branch memory "
                                              "(smc_sma_update_*_b)");
    return SMC_OK;
}

int smc_sma_update_strain(const smc_sma_params *p, smc_sma_state *s, double eps,
                          double eps_mem_full, double T, smc_sma_result *out, smc_error *err)
{
    return smc_sma_update_strain_b(p, s, NULL, eps, eps_mem_full, T, out, err);
}

int smc_sma_update_strain_b(const smc_sma_params *p, smc_sma_state *s, smc_sma_branch *b, double eps,
                            double eps_mem_full, double T, smc_sma_result *out, smc_error *err)
{
    if (!isfinite(eps) || !isfinite(T))
        return smc_error_set(err, SMC_EINVAL, "SMA update: non-finite strain or temperature");
    int rc = need_branch(p, b, err);
    if (rc)
        return rc;
    double em = smc_sma_eps_mem(p, eps_mem_full, T), h = 1e-8, sig, sig_h;
    smc_sma_state probe = *s;
    int mode, mode_h;
    sma_strain_step(p, &probe, b, eps + h, em, T, &sig_h, &mode_h);
    sma_strain_step(p, s, b, eps, em, T, &sig, &mode);
    mark_branch(p, mode, s, T, sig, b);
    out->sigma = sig;
    out->eps = eps;
    out->tangent = (sig_h - sig) / h; /* one-sided: the consistent tangent of the map */
    out->mode = mode;
    return check_finite(s, sig, err);
}

int smc_sma_update_stress(const smc_sma_params *p, smc_sma_state *s, double sigma,
                          double eps_mem_full, double T, smc_sma_result *out, smc_error *err)
{
    return smc_sma_update_stress_b(p, s, NULL, sigma, eps_mem_full, T, out, err);
}

int smc_sma_update_stress_b(const smc_sma_params *p, smc_sma_state *s, smc_sma_branch *b, double sigma,
                            double eps_mem_full, double T, smc_sma_result *out, smc_error *err)
{
    if (!isfinite(sigma) || !isfinite(T))
        return smc_error_set(err, SMC_EINVAL, "SMA update: non-finite stress or temperature");
    int rc = need_branch(p, b, err);
    if (rc)
        return rc;
    double xf = smc_sma_branch_xi(p, SMC_SMA_FORWARD, b, smc_sma_teff_fwd(p, T, sigma));
    double xr = smc_sma_branch_xi(p, SMC_SMA_REVERSE, b, smc_sma_teff_rev(p, T, sigma, s));
    out->mode = SMC_SMA_ELASTIC;
    if (xf > s->xi + XI_TINY) {
        s->eps_t += fwd_direction(p, sigma) * (xf - s->xi);
        s->xi = xf;
        out->mode = SMC_SMA_FORWARD;
    } else if (xr < s->xi - XI_TINY) {
        s->eps_t = s->xi > XI_TINY ? s->eps_t * xr / s->xi : 0.0;
        s->xi = xr;
        out->mode = SMC_SMA_REVERSE;
    }
    mark_branch(p, out->mode, s, T, sigma, b);
    out->sigma = sigma;
    out->eps = smc_sma_eps_mem(p, eps_mem_full, T) + smc_sma_compliance(p, s->xi) * sigma + s->eps_t;
    out->tangent = 1.0 / smc_sma_compliance(p, s->xi);
    return check_finite(s, sigma, err);
}

/* ---- rate form --------------------------------------------------------------- */

/* Stress and its rate from values and rates (linear in the rates). */
static void stress_and_rate(const smc_sma_params *p, const smc_sma_state *s,
                            const smc_sma_state *sd, const smc_sma_point *pt, double *sig,
                            double *sig_dot)
{
    double em = smc_sma_eps_mem(p, pt->eps_mem_full, pt->T);
    double em_dot = smc_sma_deps_mem_dT(p, pt->eps_mem_full, pt->T) * pt->T_dot;
    double S = smc_sma_compliance(p, s->xi), dS = 1.0 / p->E_M_MPa - 1.0 / p->E_A_MPa;
    *sig = (pt->eps - em - s->eps_t) / S;
    *sig_dot = (pt->eps_dot - em_dot - sd->eps_t - *sig * dS * sd->xi) / S;
}

/* |sigma| on the forward branch in mode and its d/d sigma: the smoothed (or
 * exact) |sigma| for FORWARD and elastic fibres, the held sign's sigma for
 * FORWARD_POS / _NEG (smooth within the segment, also just past sigma = 0
 * before the root is located), 0 while regulating. */
static double fwd_abs(const smc_sma_params *p, int mode, double sig, double *dabs)
{
    switch (mode) {
    case SMC_SMA_FORWARD_POS:
        *dabs = 1.0;
        return sig;
    case SMC_SMA_FORWARD_NEG:
        *dabs = -1.0;
        return -sig;
    case SMC_SMA_REGULATING:
        *dabs = 0.0;
        return 0.0;
    default:
        *dabs = smc_sma_dabs(p, sig);
        return smc_sma_abs(p, sig);
    }
}

/* sgn(sigma) of the forward law in mode (0 while regulating: not used). */
static double fwd_sign(const smc_sma_params *p, int mode, double sig)
{
    if (mode == SMC_SMA_FORWARD_POS)
        return 1.0;
    if (mode == SMC_SMA_FORWARD_NEG)
        return -1.0;
    if (mode == SMC_SMA_REGULATING)
        return 0.0;
    return exact_sign(p) ? sgn(sig) : smooth_sign(p, sig);
}

double smc_sma_teff_fwd_mode(const smc_sma_params *p, int mode, double T, double sigma)
{
    double d;
    return p->stress_dependent_temps ? T - fwd_abs(p, mode, sigma, &d) / p->CM_MPa_per_C : T;
}

/* d/dt of T_eff on the forward (|sigma|) or reverse (directional or |sigma|)
 * surface; eps_t/xi is constant on the reverse branch and in elastic states. */
static double teff_rate(const smc_sma_params *p, int mode, const smc_sma_state *s, double sig,
                        double sig_dot, double T_dot)
{
    if (!p->stress_dependent_temps)
        return T_dot;
    if (mode != SMC_SMA_REVERSE) {
        double dabs;
        fwd_abs(p, mode, sig, &dabs);
        return T_dot - dabs * sig_dot / p->CM_MPa_per_C;
    }
    if (p->reverse_shift == SMC_REVERSE_ABS)
        return T_dot - smc_sma_dabs(p, sig) * sig_dot / p->CA_MPa_per_C;
    return T_dot - sig_dot * rev_direction(s) / (hmax(p) * p->CA_MPa_per_C);
}

double smc_sma_teff_rate(const smc_sma_params *p, int mode, const smc_sma_state *s,
                         const smc_sma_state *s_dot, const smc_sma_point *pt)
{
    double sig, sig_dot;
    stress_and_rate(p, s, s_dot, pt, &sig, &sig_dot);
    return teff_rate(p, mode, s, sig, sig_dot, pt->T_dot);
}

double smc_sma_rates(const smc_sma_params *p, int mode, const smc_sma_state *s,
                     const smc_sma_state *sd, const smc_sma_point *pt, double r[2])
{
    double sig, sig_dot;
    stress_and_rate(p, s, sd, pt, &sig, &sig_dot);
    if (smc_sma_is_forward(mode)) {
        double te = smc_sma_teff_fwd_mode(p, mode, pt->T, sig);
        double ted = teff_rate(p, mode, s, sig, sig_dot, pt->T_dot);
        r[0] = sd->xi - smc_sma_branch_dxi(p, SMC_SMA_FORWARD, pt->branch, te) * ted;
        if (mode == SMC_SMA_REGULATING) /* S sigma' = eps' - eps_mem' - eps_t' - sigma S' xi' */
            r[1] = -smc_sma_compliance(p, s->xi) * (sig_dot + sig / REG_TAU_S);
        else
            r[1] = sd->eps_t - smc_sma_hcur(p, sig) * fwd_sign(p, mode, sig) * sd->xi;
    } else if (mode == SMC_SMA_REVERSE) {
        double te = smc_sma_teff_rev(p, pt->T, sig, s);
        double ted = teff_rate(p, mode, s, sig, sig_dot, pt->T_dot);
        r[0] = sd->xi - smc_sma_branch_dxi(p, SMC_SMA_REVERSE, pt->branch, te) * ted;
        r[1] = sd->eps_t - (s->xi > XI_TINY ? s->eps_t / s->xi : 0.0) * sd->xi;
    } else {
        r[0] = sd->xi;
        r[1] = sd->eps_t;
    }
    return sig;
}

/* ---- sign_rule = regulating: the forward sub-modes ------------------------------ */

/* Strain rate a fibre at sigma = 0 must turn into eps_t' to stay there. */
static double held_strain_rate(const smc_sma_params *p, const smc_sma_point *pt)
{
    return pt->eps_dot - smc_sma_deps_mem_dT(p, pt->eps_mem_full, pt->T) * pt->T_dot;
}

/* H_cur(0) xi' with xi' = X'(T) T', the forward branch's rate at sigma = 0
 * (T_eff = T there): the largest |eps_t'| a regulating fibre can give. */
static double regulating_bound(const smc_sma_params *p, const smc_sma_point *pt)
{
    double xid = smc_sma_branch_dxi(p, SMC_SMA_FORWARD, pt->branch, pt->T) * pt->T_dot;
    return smc_sma_hcur(p, 0.0) * fmax(xid, 0.0);
}

double smc_sma_regulating_margin(const smc_sma_params *p, const smc_sma_state *s, const smc_sma_point *pt,
                                 double slack)
{
    (void)s;
    return regulating_bound(p, pt) * (1.0 + slack) - fabs(held_strain_rate(p, pt));
}

int smc_sma_forward_submode(const smc_sma_params *p, int mode, const smc_sma_state *s, const smc_sma_point *pt)
{
    double sig = smc_sma_stress(p, s, pt->eps, smc_sma_eps_mem(p, pt->eps_mem_full, pt->T));
    double slack = mode == SMC_SMA_REGULATING ? REG_SLACK : 0.0;
    if (mode == SMC_SMA_REGULATING || fabs(sig) <= SIG_ON) {
        if (regulating_bound(p, pt) > 0 && smc_sma_regulating_margin(p, s, pt, slack) >= 0)
            return SMC_SMA_REGULATING;
        return held_strain_rate(p, pt) > 0 ? SMC_SMA_FORWARD_POS : SMC_SMA_FORWARD_NEG;
    }
    return sig > 0 ? SMC_SMA_FORWARD_POS : SMC_SMA_FORWARD_NEG;
}
