/* SMP fibre law: Bodaghi et al., 1D form of the paper's Eqs. (P2)-(P11) (spec sec. 4).
 *
 * Glassy fraction zeta_g(T) (P3), compliance (Reuss) mixture
 * C_e = 1/(zeta_g/E_g + (1 - zeta_g)/E_r), sigma = C_e (eps - eps_in)
 * (the model adds the thermal strain when effects.thermal_expansion is on).  Frozen strain (P7):
 *   cooling (zeta_g' > 0): eps_in' = zeta_g' sigma/E_r
 *   heating (zeta_g' < 0): eps_in' = (zeta_g'/zeta_g) eps_in   (guarded at zeta_g -> 0) */
#ifndef SMC_SMP_H
#define SMC_SMP_H

#include "smc/common.h"
#include "smc/params.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

typedef struct smc_smp_state {
    double eps_in; /* stored inelastic (frozen) strain */
} smc_smp_state;

#define SMC_SMP_NSTATE 1

enum smc_smp_mode { SMC_SMP_HOLD = 0, SMC_SMP_COOLING = 1, SMC_SMP_HEATING = 2 };

/** Glassy fraction zeta_g(T), clamped to [0,1], and d zeta_g/dT. */
double smc_smp_zeta(const smc_smp_params *p, double T);
/** d zeta_g/dT at T (degC), in 1/K; 0 where zeta_g is clamped. */
double smc_smp_dzeta_dT(const smc_smp_params *p, double T);

/** Modulus C_e(zeta) (MPa): Reuss (paper, default) or Voigt (smp.mixture). */
double smc_smp_modulus(const smc_smp_params *p, double zeta);

/** Stress C_e(zeta_g(T)) (eps - eps_in) (MPa) at T (degC), without thermal strain. */
double smc_smp_stress(const smc_smp_params *p, const smc_smp_state *s, double eps, double T);

typedef struct smc_smp_result {
    double sigma, eps, tangent, zeta;
} smc_smp_result;

/** Backward-Euler increment (P8)-(P9) from T_old to T (strain control). */
int smc_smp_update_strain(const smc_smp_params *p, smc_smp_state *s, double eps, double T_old,
                          double T, smc_smp_result *out, smc_error *err);
/** Same, stress control. */
int smc_smp_update_stress(const smc_smp_params *p, smc_smp_state *s, double sigma,
                          double T_old, double T, smc_smp_result *out, smc_error *err);

/** Temperature-only quantities, evaluated once per temperature (the residual
 * reuses them across fibres that share a temperature). */
typedef struct smc_smp_thermo {
    double T, zeta, dzeta_dT, dlogzeta_dT, C;
} smc_smp_thermo;

/** Fill th at T (degC): zeta_g, d zeta_g/dT, d ln zeta_g/dT and C_e (MPa). */
void smc_smp_thermo_eval(const smc_smp_params *p, double T, smc_smp_thermo *th);

/** The parts of (P3) that depend on the parameters alone (cosh(u T_g - v T_h)
 *  and the denominator tanh b - tanh c), computed once per parameter set. */
typedef struct smc_smp_glass {
    double chb, D;
    int closed;             /* the expm1 forms apply (|b|, |c| < 300) */
    double a, v, Th, Tl;    /* the parameters they were made from (u T_g, v, T_h, T_l) */
} smc_smp_glass;
void smc_smp_glass_init(const smc_smp_params *p, smc_smp_glass *g);
/** smc_smp_glass_init again if p's T_g, u, v, T_h or T_l moved since (the
 *  forward sensitivities perturb T_g in place). */
void smc_smp_glass_refresh(const smc_smp_params *p, smc_smp_glass *g);
/** smc_smp_thermo_eval with g from smc_smp_glass_init(p): the same values. */
void smc_smp_thermo_eval_glass(const smc_smp_params *p, const smc_smp_glass *g, double T, smc_smp_thermo *th);

/** Rate-form residual with precomputed temperature quantities. */
double smc_smp_rates_th(const smc_smp_params *p, int mode, const smc_smp_state *s,
                        const smc_smp_state *s_dot, double eps, const smc_smp_thermo *th,
                        double T_dot, double *r);

/** Viscoelastic Maxwell branch (effects.viscoelastic): overstress q with
 * q' = E_v eps' - q/tau(T), tau = tau_g a_T, WLF log10 a_T = -C1 (T - T_g)/(C2 + T - T_g)
 * (the exponent is clamped to +-30 decades where WLF leaves its range). */
double smc_smp_visco_shift(double C1, double C2, double T, double Tg);
/** Residual q' - E_v eps' + q/tau of that branch (MPa/s; tau in s). */
double smc_smp_visco_residual(double E_v, double tau, double q, double q_dot, double eps_dot);

/** Rate-form residual r = eps_in' - rate(mode); returns sigma. */
double smc_smp_rates(const smc_smp_params *p, int mode, const smc_smp_state *s,
                     const smc_smp_state *s_dot, double eps, double T, double T_dot,
                     double *r);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
