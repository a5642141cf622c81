/* Advanced tier: the SMP fibre law's material point (`smc material`): the
 * glassy fraction and the backward-Euler increments under strain or stress
 * control (the rate form the model integrates, the modulus mixture and the
 * viscoelastic branch are private: src/engine/smp_impl.h).
 *
 * The law: Bodaghi et al., 1D form of the paper's Eqs. (P2)-(P11) (spec sec. 4).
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

/** Glassy fraction zeta_g(T), clamped to [0,1]. */
double smc_smp_zeta(const smc_smp_params *p, double T);

typedef struct smc_smp_result {
    double sigma, eps, tangent, zeta;
} smc_smp_result;

/** Backward-Euler increment (P8)-(P9) from T_old to T (strain control). */
int smc_smp_update_strain(const smc_smp_params *p, smc_smp_state *s, double eps, double T_old,
                          double T, smc_smp_result *out, smc_error *err);
/** Same, stress control. */
int smc_smp_update_stress(const smc_smp_params *p, smc_smp_state *s, double sigma,
                          double T_old, double T, smc_smp_result *out, smc_error *err);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
