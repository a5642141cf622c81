/* Planar geometrically exact beam (spec sec. 2), discretised along the arc length.
 *
 * Unknowns: at nodes i = 0..ne the tangent angle theta, the internal force
 * (n_x, n_y) in global axes and the position (x, y); in element e = 0..ne-1
 * the axial strain eps0 and the section's material states (held by the model).
 * Element curvature kappa_e = (theta_{e+1} - theta_e)/ds; positions advance by
 * the exact chord of a constant-curvature arc.  Balance n' + f = 0 and
 * m' + (x' n_y - y' n_x) = 0 hold between section midpoints; no small-rotation
 * step anywhere.  Supports: pin-roller (pin at s = 0, roller at s = L, both on
 * the reference line), cantilever (clamp at s = 0, loads at s = L) or free
 * (both ends free, x held at s = 0, the strip carried by ground contact). */
#ifndef SMC_BEAM_H
#define SMC_BEAM_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct smc_beam_loads {
    double tip_Fx_N, tip_Fy_N; /* force at s = L (dead, global axes) */
    double tip_M_Nmm;          /* moment at s = L (internal moment m(L)) */
    double q_x_N_per_mm, q_y_N_per_mm; /* distributed dead load */
    double ground_k_N_per_mm2;          /* > 0: ground at y = 0 pushing up, penalty per length */
    double ground_w_mm;                 /* smoothing width of the contact onset */
} smc_beam_loads;

typedef struct smc_beam {
    int ne;            /* elements */
    int supports;      /* enum smc_supports */
    double L, ds;      /* length and element length (mm) */
    size_t nsec;       /* section block size: 1 + material states */
    size_t stride;     /* node block (5) + section block */
    size_t n;          /* unknowns */
} smc_beam;

enum { SMC_BEAM_THETA = 0, SMC_BEAM_NX = 1, SMC_BEAM_NY = 2, SMC_BEAM_X = 3, SMC_BEAM_Y = 4 };

/** Lay out a beam of ne elements over length L_mm (mm) with enum smc_supports
 * supports and nstate material states per section: sets ds, nsec, stride, n. */
void smc_beam_init(smc_beam *b, int ne, double L_mm, int supports, size_t nstate);

/** Offset in y of node i's block (theta, n_x, n_y, x, y: SMC_BEAM_*). */
static inline size_t smc_beam_node(const smc_beam *b, int i) { return (size_t)i * b->stride; }
/** Offset in y of element e's section block (eps0, then the material states). */
static inline size_t smc_beam_sec(const smc_beam *b, int e) { return (size_t)e * b->stride + 5; }

/** Straight, unloaded reference configuration along +x. */
void smc_beam_reference(const smc_beam *b, double *y);

/** Curvature (1/mm) of element e from y; linear in y, so yp in place of y
 * gives its rate. */
double smc_beam_kappa(const smc_beam *b, const double *y, int e);

/** Sparse accumulator used for both the sparsity pattern and the values. */
typedef struct smc_jac smc_jac;
/** Add v at (row, col): records the position while the pattern is being
 * built, else accumulates into it (an entry outside the pattern is dropped and
 * counted as a miss). */
void smc_jac_add(smc_jac *J, size_t row, size_t col, double v);

/** Beam rows of the residual, given each section's resultants N[e], M[e]. */
void smc_beam_residual(const smc_beam *b, const smc_beam_loads *ld, double scale,
                       const double *y, const double *N, const double *M, double *F);

/** Their Jacobian, given dN/d(eps0, kappa) and dM/d(eps0, kappa) per section
 * (dNk[2e], dNk[2e+1], ...). */
void smc_beam_jacobian(const smc_beam *b, const smc_beam_loads *ld, double scale, const double *y,
                       const double *dN, const double *dM, smc_jac *J);

/** Rows in which the section moment M_e appears, with their coefficients. */
int smc_beam_moment_rows(const smc_beam *b, int e, size_t rows[2], double coef[2]);

/** Mid-span deflection: distance of s = L/2 from the chord through the ends (mm),
 * positive on the side a positive curvature bends the strip to. */
double smc_beam_deflection(const smc_beam *b, const double *y);

/** Position of arc length s (mm) on the deformed reference line. */
void smc_beam_point(const smc_beam *b, const double *y, double s, double *x, double *yy);

#ifdef __cplusplus
}
#endif

#endif
