/* Private (engine): the SMP law's internals behind the public material point
 * of smc/smp.h -- d zeta_g/dT, the modulus mixture, the per-temperature
 * quantities and their per-parameter-set cache, the viscoelastic branch and
 * the rate form the model's IDA residual and Jacobian evaluate at every
 * fibre.  Hidden in libsmc.so (nothing here is marked SMC_VISIBLE_BEGIN);
 * used by the model, the calibration and the tests. */
#ifndef SMC_SMP_IMPL_H
#define SMC_SMP_IMPL_H

#include "smc/smp.h"

#ifdef __cplusplus
extern "C" {
#endif

/* State values per SMP fibre in the IDA vector (eps_in), and the branch of
 * the frozen-strain rate (P7). */
#define SMC_SMP_NSTATE 1

enum smc_smp_mode { SMC_SMP_HOLD = 0, SMC_SMP_COOLING = 1, SMC_SMP_HEATING = 2 };

/** d zeta_g/dT at T (degC), in 1/K; 0 where zeta_g is clamped. */
double smc_smp_dzeta_dT(const smc_smp_params *p, double T);

/** Modulus C_e(zeta) (MPa): Reuss (paper, default) or Voigt (smp.mixture). */
double smc_smp_modulus(const smc_smp_params *p, double zeta);

/** Stress C_e(zeta_g(T)) (eps - eps_in) (MPa) at T (degC), without thermal strain. */
double smc_smp_stress(const smc_smp_params *p, const smc_smp_state *s, double eps, double T);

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

#ifdef __cplusplus
}
#endif

#endif
