/* Advanced tier: the SMA fibre law's material point (`smc material`): the
 * incremental return maps under strain or stress control, with the branch
 * memory and the effective temperatures its loop tests need.
 *
 * The law: 1D Lagoudas-family model (spec sec. 3).
 *
 * State per fibre: martensite fraction xi in [0,1] and transformation strain
 * eps_t.  Strain split eps = eps_mem + S(xi) sigma + eps_t with the compliance
 * mixture S(xi) = 1/E_A + xi (1/E_M - 1/E_A).  eps_mem is the fibre's strain
 * in the memorised (shape-set) configuration relative to the flat reference.
 *
 * Transformation surfaces (sma.kinetics = lagoudas, the default: Lagoudas et
 * al. 2012 smooth hardening; brinson and tanaka: smc_sma_branch below):
 *   forward  T_eff,M = T - |sigma|/C_M = M_s + (M_f - M_s) (1 + xi^n1 - (1-xi)^n2)/2
 *   reverse  T_eff,A = T - |sigma|/C_A = A_f + (A_s - A_f) (1 + xi^n3 - (1-xi)^n4)/2
 * so xi on a transformation branch is X_fwd(T_eff,M) or X_rev(T_eff,A); minor
 * loops are continuous because both surfaces are functions of the current xi.
 * |sigma| is smoothed as sigma*tanh(sigma/w) (exact for |sigma| >> w).
 * Forward: d eps_t = H_cur(sigma) sgn(sigma) d xi; reverse: d eps_t = eps_t/xi d xi.
 *
 * Two interfaces share these definitions:
 *  - smc_sma_update*: incremental return map for a material point (here);
 *  - the rate form used inside the IDA system, with the surfaces, H_cur and
 *    the other pieces of the law (private: src/engine/sma_impl.h). */
#ifndef SMC_SMA_H
#define SMC_SMA_H

#include "smc/common.h"
#include "smc/params.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

/** Plain data: a fibre's state can sit in a slice of an IDA vector. */
typedef struct smc_sma_state {
    double xi;    /* martensite volume fraction */
    double eps_t; /* transformation strain */
} smc_sma_state;

enum smc_sma_mode { SMC_SMA_ELASTIC = 0, SMC_SMA_FORWARD = 1, SMC_SMA_REVERSE = 2 };

/** Effective temperatures (T itself when stress_dependent_temps is off).
 * Forward: T - |sigma|/C_M.  Reverse (reverse_shift = directional, default):
 * T - sigma (eps_t/xi)/(H C_A), the Lagoudas reverse driving force, which is
 * T - |sigma|/C_A for fully oriented martensite (eps_t = H xi sgn sigma) and
 * keeps reverse transformation self-limiting when sigma opposes eps_t;
 * reverse_shift = abs: T - |sigma|/C_A.  s may be NULL (then |sigma|). */
double smc_sma_teff_fwd(const smc_sma_params *p, double T, double sigma);
/** Reverse effective temperature T_eff,A (degC) as above; s NULL: T - |sigma|/C_A. */
double smc_sma_teff_rev(const smc_sma_params *p, double T, double sigma, const smc_sma_state *s);

/** Branch memory of a fibre for the kinetics with rescaled minor loops
 * (sma.kinetics = brinson | tanaka; lagoudas ignores it: its surfaces are
 * functions of the current xi).  The forward branch passes through
 * (te_f, xi_f), te_f <= M_s, and reaches 1 at M_f (brinson) or as
 * T_eff -> -inf (tanaka): 1 - X = (1 - xi_f) G_M(T_eff) / G_M(te_f), with
 * G_M = 1 - g_M the untransformed share of the major loop.  The reverse
 * branch passes through (te_r, xi_r), te_r >= A_s: X = xi_r g_A(T_eff) / g_A(te_r).
 * After a reversal at xi the new branch starts at that xi (Liang-Rogers):
 * at M_s or A_s when the reversal lies outside the other band, at the
 * reversal's own T_eff when the bands overlap (paper: A_s < M_s), so every
 * loop is continuous.  Major loop: xi_f = 0, te_f = M_s; xi_r = 1, te_r = A_s. */
typedef struct smc_sma_branch {
    double xi_f, te_f_C; /* forward anchor */
    double xi_r, te_r_C; /* reverse anchor */
} smc_sma_branch;

/** The major-loop anchors, with both branches starting from xi. */
void smc_sma_branch_init(const smc_sma_params *p, double xi, smc_sma_branch *b);

/** Material-point results of an increment. */
typedef struct smc_sma_result {
    double sigma;   /* MPa */
    double eps;     /* total strain */
    double tangent; /* d sigma / d eps at fixed T (MPa); strain control only */
    int mode;       /* enum smc_sma_mode active in the increment */
} smc_sma_result;

/** Advance s to the new total strain eps and temperature T (strain control).
 * Kinetics lagoudas only (others: SMC_EINVAL; use smc_sma_update_strain_b). */
int smc_sma_update_strain(const smc_sma_params *p, smc_sma_state *s, double eps,
                          double eps_mem_full, double T, smc_sma_result *out, smc_error *err);

/** Advance s to the new stress sigma and temperature T (stress control).
 * Kinetics lagoudas only (others: SMC_EINVAL; use smc_sma_update_stress_b). */
int smc_sma_update_stress(const smc_sma_params *p, smc_sma_state *s, double sigma,
                          double eps_mem_full, double T, smc_sma_result *out, smc_error *err);

/** As smc_sma_update_strain / _stress with the fibre's branch memory b
 * (smc_sma_branch_init at the start), updated after each transforming
 * increment; every kinetics.  b NULL: as without _b. */
int smc_sma_update_strain_b(const smc_sma_params *p, smc_sma_state *s, smc_sma_branch *b, double eps,
                            double eps_mem_full, double T, smc_sma_result *out, smc_error *err);
/** Stress-controlled increment with branch memory (see smc_sma_update_strain_b). */
int smc_sma_update_stress_b(const smc_sma_params *p, smc_sma_state *s, smc_sma_branch *b, double sigma,
                            double eps_mem_full, double T, smc_sma_result *out, smc_error *err);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
