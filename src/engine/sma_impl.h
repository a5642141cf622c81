/* Private (engine): the SMA law's internals behind the public material point
 * of smc/sma.h -- smoothed |sigma|, compliance, memory strain, the
 * transformation surfaces and their inverses, branch bookkeeping, H_cur, the
 * flat start and the rate form r(s, s', eps, eps', T, T') the model's IDA
 * residual and Jacobian evaluate at every fibre.  Hidden in libsmc.so (the
 * library is built with -fvisibility=hidden and nothing here is marked
 * SMC_VISIBLE_BEGIN); used by the model, the calibration and the tests. */
#ifndef SMC_SMA_IMPL_H
#define SMC_SMA_IMPL_H

#include "smc/sma.h"

#ifdef __cplusplus
extern "C" {
#endif

/* State values per SMA fibre in the IDA vector (xi, eps_t). */
#define SMC_SMA_NSTATE 2

/* Forward sub-modes of sma.sign_rule = regulating, private to the engine
 * beside enum smc_sma_mode (whose SMC_SMA_FORWARD is the smooth rule's
 * tanh(sigma/w)): the sign of sigma held through a segment (+1, -1; a root
 * fires where sigma reaches 0), or sigma held at 0 (eps_t' is what keeps it,
 * |eps_t'| <= H_cur(0) xi'; a root fires where that bound would be passed). */
#define SMC_SMA_FORWARD_POS 3
#define SMC_SMA_FORWARD_NEG 4
#define SMC_SMA_REGULATING 5

/** The public mode a private one belongs to (the three sub-modes: FORWARD). */
static inline int smc_sma_base_mode(int mode)
{
    return mode > SMC_SMA_REVERSE ? SMC_SMA_FORWARD : mode;
}

/** 1 for SMC_SMA_FORWARD and the regulating rule's forward sub-modes. */
static inline int smc_sma_is_forward(int mode)
{
    return smc_sma_base_mode(mode) == SMC_SMA_FORWARD;
}

/** Smoothed |sigma| and its derivative. */
double smc_sma_abs(const smc_sma_params *p, double sigma);
/** d smc_sma_abs / d sigma: tanh(x) + x (1 - tanh^2 x), x = sigma / abs_smoothing_MPa. */
double smc_sma_dabs(const smc_sma_params *p, double sigma);

/** Compliance S(xi) (1/MPa). */
double smc_sma_compliance(const smc_sma_params *p, double xi);

/** Memory strain at temperature T for a fibre whose full shape-set strain is
 * eps_mem_full (prestrain memory: eps_mem_full; comsol_ramp: ramped A_s -> A_f). */
double smc_sma_eps_mem(const smc_sma_params *p, double eps_mem_full, double T);
/** d eps_mem / dT */
double smc_sma_deps_mem_dT(const smc_sma_params *p, double eps_mem_full, double T);

/** Stress of a fibre with total strain eps. */
double smc_sma_stress(const smc_sma_params *p, const smc_sma_state *s, double eps, double eps_mem);

/** Surface temperatures for a given xi, and their inverses X(T_eff) in [0,1]. */
double smc_sma_surface_fwd(const smc_sma_params *p, double xi);
/** Reverse surface A_f + (A_s - A_f) (1 + xi^n3 - (1-xi)^n4)/2 (degC). */
double smc_sma_surface_rev(const smc_sma_params *p, double xi);
/** xi on the forward branch at teff (degC): 0 above M_s, 1 below M_f. */
double smc_sma_xi_fwd(const smc_sma_params *p, double teff);
/** xi on the reverse branch at teff (degC): 1 below A_s, 0 above A_f. */
double smc_sma_xi_rev(const smc_sma_params *p, double teff);
/** dX/dT_eff on each branch, evaluated at T_eff (zero outside the band). */
double smc_sma_dxi_fwd(const smc_sma_params *p, double teff);
/** dX_rev/dT_eff at teff (1/K; 0 outside the open band A_s..A_f). */
double smc_sma_dxi_rev(const smc_sma_params *p, double teff);

/** A transformation in direction mode (FORWARD or REVERSE) has just left the
 * fibre at xi with effective temperatures te_fwd, te_rev: the opposite branch
 * now starts there (forward anchor (xi, min(M_s, te_fwd)) after a reverse one,
 * reverse anchor (xi, max(A_s, te_rev)) after a forward one). */
void smc_sma_branch_mark(const smc_sma_params *p, int mode, double xi, double te_fwd, double te_rev,
                         smc_sma_branch *b);
/** xi on the branch of mode (FORWARD/REVERSE) at teff; b NULL: the major loop.
 * lagoudas: smc_sma_xi_fwd / smc_sma_xi_rev. */
double smc_sma_branch_xi(const smc_sma_params *p, int mode, const smc_sma_branch *b, double teff);
/** dX/dT_eff of that branch at teff (1/K). */
double smc_sma_branch_dxi(const smc_sma_params *p, int mode, const smc_sma_branch *b, double teff);
/** T_eff (degC) at which the branch of mode reaches xi; a xi the branch has
 * not got to yet from its anchor gives the anchor's temperature. */
double smc_sma_branch_surface(const smc_sma_params *p, int mode, const smc_sma_branch *b, double xi);
/** 1 if the branch of mode has a finite far edge (M_f, A_f): lagoudas and
 * brinson; tanaka's exponentials only approach 1 and 0. */
int smc_sma_has_band_end(const smc_sma_params *p);

/** Current maximum transformation strain H_cur(|sigma|). */
double smc_sma_hcur(const smc_sma_params *p, double sigma);

/** Prestrained flat start: xi = 1, eps_t = -eps_mem_full (stress free when flat);
 * with comsol_ramp memory, eps_t = 0 (the memory is carried by the ramp). */
void smc_sma_state_init_flat(const smc_sma_params *p, double eps_mem_full, smc_sma_state *s);

/** Inputs of the rate form at one fibre. */
typedef struct smc_sma_point {
    double eps, eps_dot;   /* total strain and its rate */
    double T, T_dot;       /* temperature and its rate */
    double eps_mem_full;   /* shape-set strain of this fibre */
    const smc_sma_branch *branch; /* branch memory (NULL: the major loop; lagoudas ignores it) */
} smc_sma_point;

/** Residual of the rate form in the given mode:
 *   r[0] = xi' - X'(T_eff) T_eff'   (0 rate in elastic mode)
 *   r[1] = eps_t' - (dir) xi'
 *   (REGULATING: r[1] = -S (sigma' + sigma / tau), sigma held at 0 with a
 *   Baumgarte time constant tau against drift)
 * Linear in the rates (s_dot, eps_dot, T_dot) for fixed values, as the
 * consistent-rate projection of the solver assumes.  Returns sigma. */
double smc_sma_rates(const smc_sma_params *p, int mode, const smc_sma_state *s,
                     const smc_sma_state *s_dot, const smc_sma_point *pt, double r[2]);

/** Forward T_eff in mode (SMC_SMA_FORWARD: T - |sigma|/C_M with the smoothed
 * |sigma|; FORWARD_POS / _NEG: sigma / -sigma for |sigma|; REGULATING: T). */
double smc_sma_teff_fwd_mode(const smc_sma_params *p, int mode, double T, double sigma);

/** Margin of the regulating mode at a fibre with sigma ~ 0 (strain rate,
 * 1/s): H_cur(0) xi' - |eps' - eps_mem'| with xi' = X'(T) T' the forward
 * branch's rate at sigma = 0, with slack > 0 the exit hysteresis (a share of
 * H_cur(0) xi').  >= 0: sigma = 0 can be held. */
double smc_sma_regulating_margin(const smc_sma_params *p, const smc_sma_state *s, const smc_sma_point *pt,
                                 double slack);

/** sma.sign_rule = regulating: the forward sub-mode (FORWARD_POS, _NEG,
 * REGULATING) of a fibre now in mode that transforms forward at (s, pt): a
 * regulating fibre stays while its margin (with the exit slack) holds, a
 * fibre at sigma ~ 0 regulates if it can and otherwise goes the way its
 * strain rate drives sigma, any other keeps the sign of its stress. */
int smc_sma_forward_submode(const smc_sma_params *p, int mode, const smc_sma_state *s, const smc_sma_point *pt);

/** The driving rate T_eff' of the active branch (forward: T_eff,M', reverse:
 * T_eff,A'); used for mode exit events. */
double smc_sma_teff_rate(const smc_sma_params *p, int mode, const smc_sma_state *s,
                         const smc_sma_state *s_dot, const smc_sma_point *pt);

#ifdef __cplusplus
}
#endif

#endif
