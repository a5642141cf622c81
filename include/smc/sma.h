/* SMA fibre law: 1D Lagoudas-family model (spec sec. 3).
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
 *  - smc_sma_update*: incremental return map for a material point (CLI tests);
 *  - smc_sma_rates: residual of the rate form used inside the IDA system. */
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

#define SMC_SMA_NSTATE 2

enum smc_sma_mode { SMC_SMA_ELASTIC = 0, SMC_SMA_FORWARD = 1, SMC_SMA_REVERSE = 2 };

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

/** Effective temperatures (T itself when stress_dependent_temps is off).
 * Forward: T - |sigma|/C_M.  Reverse (reverse_shift = directional, default):
 * T - sigma (eps_t/xi)/(H C_A), the Lagoudas reverse driving force, which is
 * T - |sigma|/C_A for fully oriented martensite (eps_t = H xi sgn sigma) and
 * keeps reverse transformation self-limiting when sigma opposes eps_t;
 * reverse_shift = abs: T - |sigma|/C_A.  s may be NULL (then |sigma|). */
double smc_sma_teff_fwd(const smc_sma_params *p, double T, double sigma);
/** Reverse effective temperature T_eff,A (degC) as above; s NULL: T - |sigma|/C_A. */
double smc_sma_teff_rev(const smc_sma_params *p, double T, double sigma, const smc_sma_state *s);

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
 * Linear in the rates (s_dot, eps_dot, T_dot) for fixed values, as the
 * consistent-rate projection of the solver assumes.  Returns sigma. */
double smc_sma_rates(const smc_sma_params *p, int mode, const smc_sma_state *s,
                     const smc_sma_state *s_dot, const smc_sma_point *pt, double r[2]);

/** The driving rate T_eff' of the active branch (forward: T_eff,M', reverse:
 * T_eff,A'); used for mode exit events. */
double smc_sma_teff_rate(const smc_sma_params *p, int mode, const smc_sma_state *s,
                         const smc_sma_state *s_dot, const smc_sma_point *pt);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
