/* Geometrically exact planar beam: kinematics, balance and supports. */
#include "engine/beam.h"

#include <math.h>

#include "smc/params.h"

void smc_beam_init(smc_beam *b, int ne, double L_mm, int supports, size_t nstate)
{
    b->ne = ne;
    b->supports = supports;
    b->L = L_mm;
    b->ds = L_mm / ne;
    b->nsec = 1 + nstate;
    b->stride = 5 + b->nsec;
    b->n = (size_t)ne * b->stride + 5;
}

void smc_beam_reference(const smc_beam *b, double *y)
{
    for (size_t k = 0; k < b->n; k++)
        y[k] = 0.0;
    for (int i = 0; i <= b->ne; i++)
        y[smc_beam_node(b, i) + SMC_BEAM_X] = i * b->ds;
}

#define TH(i) y[smc_beam_node(b, (i)) + SMC_BEAM_THETA]
#define NX(i) y[smc_beam_node(b, (i)) + SMC_BEAM_NX]
#define NY(i) y[smc_beam_node(b, (i)) + SMC_BEAM_NY]
#define PX(i) y[smc_beam_node(b, (i)) + SMC_BEAM_X]
#define PY(i) y[smc_beam_node(b, (i)) + SMC_BEAM_Y]
#define EPS(e) y[smc_beam_sec(b, (e))]

double smc_beam_kappa(const smc_beam *b, const double *y, int e)
{
    return (TH(e + 1) - TH(e)) / b->ds;
}

/* sin(u)/u and its derivative, with series near 0. */
static double sinc(double u)
{
    return fabs(u) < 1e-4 ? 1.0 - u * u / 6.0 : sin(u) / u;
}

static double dsinc(double u)
{
    return fabs(u) < 1e-4 ? -u / 3.0 : (u * cos(u) - sin(u)) / (u * u);
}

/* Stretch at node i: average of the adjacent elements. */
static double node_stretch(const smc_beam *b, const double *y, int i)
{
    if (i == 0)
        return 1.0 + EPS(0);
    if (i == b->ne)
        return 1.0 + EPS(b->ne - 1);
    return 1.0 + 0.5 * (EPS(i - 1) + EPS(i));
}

/* Couple density c = x' n_y - y' n_x at node i (without the stretch factor). */
static double couple(const smc_beam *b, const double *y, int i)
{
    return cos(TH(i)) * NY(i) - sin(TH(i)) * NX(i);
}

/* Ground reaction per length at height yy: k w softplus(-yy/w) (smooth unilateral
 * contact, a force only below y = 0) and its derivative in yy. */
static double ground_force(const smc_beam_loads *ld, double yy, double *dfdy)
{
    double k = ld->ground_k_N_per_mm2, w = ld->ground_w_mm, x = -yy / w;
    if (!(k > 0)) {
        *dfdy = 0;
        return 0;
    }
    double sp = x > 30 ? x : log1p(exp(x)), sig = x > 30 ? 1.0 : 1.0 / (1.0 + exp(-x));
    *dfdy = -k * sig;
    return k * w * sp;
}

void smc_beam_residual(const smc_beam *b, const smc_beam_loads *ld, double scale,
                       const double *y, const double *N, const double *M, double *F)
{
    int ne = b->ne;
    double ds = b->ds;
    for (int i = 0; i <= ne; i++) {
        size_t r = smc_beam_node(b, i);
        double c = node_stretch(b, y, i) * couple(b, y, i);
        /* moment balance, or the support condition, at node i; the end moments
         * integrate m' = -c over the half element with c linear (trapezoid), which is
         * exact for dead loads in the small-rotation limit */
        if (i == 0) {
            double c1 = node_stretch(b, y, 1) * couple(b, y, 1);
            F[r] = b->supports == SMC_SUPPORT_CANTILEVER ? TH(0) : M[0] + ds * (3 * c + c1) / 8;
        } else if (i == ne) {
            double c1 = node_stretch(b, y, ne - 1) * couple(b, y, ne - 1);
            F[r] = M[ne - 1] - ds * (3 * c + c1) / 8 - scale * ld->tip_M_Nmm;
        } else {
            F[r] = M[i] - M[i - 1] + ds * c;
        }
        /* force balance over element i, or the end condition at s = L */
        if (i < ne) {
            double dfdy, fg = ground_force(ld, 0.5 * (PY(i) + PY(i + 1)), &dfdy);
            F[r + 1] = NX(i + 1) - NX(i) + scale * ld->q_x_N_per_mm * ds;
            F[r + 2] = NY(i + 1) - NY(i) + (scale * ld->q_y_N_per_mm + fg) * ds;
        } else {
            F[r + 1] = NX(ne) - scale * ld->tip_Fx_N;
            F[r + 2] = b->supports == SMC_SUPPORT_PIN_ROLLER ? PY(ne) : NY(ne) - scale * ld->tip_Fy_N;
        }
        /* position: pinned or clamped origin (free: only x held; the end is free of
         * vertical force), then the exact arc chord of element i-1 */
        if (i == 0) {
            F[r + 3] = PX(0);
            F[r + 4] = b->supports == SMC_SUPPORT_FREE ? NY(0) : PY(0);
        } else {
            int e = i - 1;
            double d = TH(i) - TH(e), tm = 0.5 * (TH(i) + TH(e));
            double len = ds * (1.0 + EPS(e)) * sinc(0.5 * d);
            F[r + 3] = PX(i) - PX(e) - len * cos(tm);
            F[r + 4] = PY(i) - PY(e) - len * sin(tm);
        }
    }
    for (int e = 0; e < ne; e++) {
        double tm = 0.5 * (TH(e) + TH(e + 1));
        double nt = 0.5 * (NX(e) + NX(e + 1)) * cos(tm) + 0.5 * (NY(e) + NY(e + 1)) * sin(tm);
        F[smc_beam_sec(b, e)] = N[e] - nt;
    }
}

int smc_beam_moment_rows(const smc_beam *b, int e, size_t rows[2], double coef[2])
{
    int k = 0;
    if (e > 0 || b->supports != SMC_SUPPORT_CANTILEVER) { /* row of node e */
        rows[k] = smc_beam_node(b, e);
        coef[k++] = 1.0;
    }
    rows[k] = smc_beam_node(b, e + 1); /* row of node e+1: -M_e, or +M_{ne-1} at the end */
    coef[k++] = (e + 1 == b->ne) ? 1.0 : -1.0;
    return k;
}

/* d/d(eps0_e, theta_e, theta_{e+1}) of a section resultant R(eps0, kappa). */
static void add_resultant(const smc_beam *b, smc_jac *J, size_t row, int e, double coef,
                          double dR_deps, double dR_dkappa)
{
    smc_jac_add(J, row, smc_beam_sec(b, e), coef * dR_deps);
    smc_jac_add(J, row, smc_beam_node(b, e + 1), coef * dR_dkappa / b->ds);
    smc_jac_add(J, row, smc_beam_node(b, e), -coef * dR_dkappa / b->ds);
}

/* Derivatives of w * stretch_i * couple_i. */
static void add_couple(const smc_beam *b, const double *y, smc_jac *J, size_t row, int i, double w)
{
    size_t n = smc_beam_node(b, i);
    double st = node_stretch(b, y, i), c = couple(b, y, i), th = TH(i);
    smc_jac_add(J, row, n + SMC_BEAM_THETA, w * st * (-sin(th) * NY(i) - cos(th) * NX(i)));
    smc_jac_add(J, row, n + SMC_BEAM_NX, -w * st * sin(th));
    smc_jac_add(J, row, n + SMC_BEAM_NY, w * st * cos(th));
    if (i > 0)
        smc_jac_add(J, row, smc_beam_sec(b, i - 1), w * c * (i == b->ne ? 1.0 : 0.5));
    if (i < b->ne)
        smc_jac_add(J, row, smc_beam_sec(b, i), w * c * (i == 0 ? 1.0 : 0.5));
}

static void jac_moment_rows(const smc_beam *b, const double *y, const double *dM, smc_jac *J)
{
    double ds = b->ds;
    for (int e = 0; e < b->ne; e++) {
        size_t rows[2];
        double coef[2];
        int k = smc_beam_moment_rows(b, e, rows, coef);
        for (int j = 0; j < k; j++)
            add_resultant(b, J, rows[j], e, coef[j], dM[2 * e], dM[2 * e + 1]);
    }
    for (int i = 0; i <= b->ne; i++) {
        size_t r = smc_beam_node(b, i);
        if (i == 0 && b->supports == SMC_SUPPORT_CANTILEVER) {
            smc_jac_add(J, r, r + SMC_BEAM_THETA, 1.0);
        } else if (i == 0 || i == b->ne) { /* end rows: (3 c_end + c_next) ds/8 */
            double sg = i == 0 ? 1.0 : -1.0;
            add_couple(b, y, J, r, i, sg * 3 * ds / 8);
            add_couple(b, y, J, r, i == 0 ? 1 : b->ne - 1, sg * ds / 8);
        } else {
            add_couple(b, y, J, r, i, ds);
        }
    }
}

static void jac_force_rows(const smc_beam *b, const smc_beam_loads *ld, const double *y, smc_jac *J)
{
    for (int i = 0; i <= b->ne; i++) {
        size_t r = smc_beam_node(b, i);
        if (i < b->ne) {
            for (int c = 1; c <= 2; c++) {
                smc_jac_add(J, r + c, smc_beam_node(b, i + 1) + c, 1.0);
                smc_jac_add(J, r + c, r + c, -1.0);
            }
            double dfdy;
            ground_force(ld, 0.5 * (PY(i) + PY(i + 1)), &dfdy);
            smc_jac_add(J, r + 2, r + SMC_BEAM_Y, 0.5 * dfdy * b->ds);
            smc_jac_add(J, r + 2, smc_beam_node(b, i + 1) + SMC_BEAM_Y, 0.5 * dfdy * b->ds);
        } else {
            smc_jac_add(J, r + 1, r + SMC_BEAM_NX, 1.0);
            smc_jac_add(J, r + 2, r + (b->supports == SMC_SUPPORT_PIN_ROLLER ? SMC_BEAM_Y : SMC_BEAM_NY), 1.0);
        }
    }
}

static void jac_position_rows(const smc_beam *b, const double *y, smc_jac *J)
{
    smc_jac_add(J, SMC_BEAM_X, SMC_BEAM_X, 1.0);
    smc_jac_add(J, SMC_BEAM_Y, b->supports == SMC_SUPPORT_FREE ? SMC_BEAM_NY : SMC_BEAM_Y, 1.0);
    for (int i = 1; i <= b->ne; i++) {
        int e = i - 1;
        size_t r = smc_beam_node(b, i), q = smc_beam_node(b, e);
        double d = TH(i) - TH(e), tm = 0.5 * (TH(i) + TH(e)), st = 1.0 + EPS(e);
        double sc = sinc(0.5 * d), dsc = dsinc(0.5 * d), ds = b->ds;
        double cs[2] = {cos(tm), sin(tm)}, dcs[2] = {-sin(tm), cos(tm)};
        for (int c = 0; c < 2; c++) {
            size_t row = r + SMC_BEAM_X + c;
            smc_jac_add(J, row, row, 1.0);
            smc_jac_add(J, row, q + SMC_BEAM_X + c, -1.0);
            smc_jac_add(J, row, smc_beam_sec(b, e), -ds * sc * cs[c]);
            /* d/dtheta_i and d/dtheta_e of ds st sinc(d/2) cs(tm) */
            double a = 0.5 * ds * st * dsc * cs[c], t = 0.5 * ds * st * sc * dcs[c];
            smc_jac_add(J, row, r + SMC_BEAM_THETA, -(a + t));
            smc_jac_add(J, row, q + SMC_BEAM_THETA, -(-a + t));
        }
    }
}

static void jac_axial_rows(const smc_beam *b, const double *y, const double *dN, smc_jac *J)
{
    for (int e = 0; e < b->ne; e++) {
        size_t r = smc_beam_sec(b, e), n0 = smc_beam_node(b, e), n1 = smc_beam_node(b, e + 1);
        double tm = 0.5 * (TH(e) + TH(e + 1)), c = cos(tm), s = sin(tm);
        double nx = 0.5 * (NX(e) + NX(e + 1)), ny = 0.5 * (NY(e) + NY(e + 1));
        double dnt = -nx * s + ny * c; /* d(n.t)/d tm */
        add_resultant(b, J, r, e, 1.0, dN[2 * e], dN[2 * e + 1]);
        smc_jac_add(J, r, n0 + SMC_BEAM_THETA, -0.5 * dnt);
        smc_jac_add(J, r, n1 + SMC_BEAM_THETA, -0.5 * dnt);
        smc_jac_add(J, r, n0 + SMC_BEAM_NX, -0.5 * c);
        smc_jac_add(J, r, n1 + SMC_BEAM_NX, -0.5 * c);
        smc_jac_add(J, r, n0 + SMC_BEAM_NY, -0.5 * s);
        smc_jac_add(J, r, n1 + SMC_BEAM_NY, -0.5 * s);
    }
}

void smc_beam_jacobian(const smc_beam *b, const smc_beam_loads *ld, double scale, const double *y,
                       const double *dN, const double *dM, smc_jac *J)
{
    (void)scale; /* the ground reaction is not a scaled load */
    jac_moment_rows(b, y, dM, J);
    jac_force_rows(b, ld, y, J);
    jac_position_rows(b, y, J);
    jac_axial_rows(b, y, dN, J);
}

void smc_beam_point(const smc_beam *b, const double *y, double s, double *x, double *yy)
{
    int e = (int)floor(s / b->ds);
    if (e >= b->ne)
        e = b->ne - 1;
    if (e < 0)
        e = 0;
    double f = s / b->ds - e; /* fraction into element e; curvature constant inside */
    double d = (TH(e + 1) - TH(e)) * f, tm = TH(e) + 0.5 * d;
    double len = f * b->ds * (1.0 + EPS(e)) * sinc(0.5 * d);
    *x = PX(e) + len * cos(tm);
    *yy = PY(e) + len * sin(tm);
}

double smc_beam_deflection(const smc_beam *b, const double *y)
{
    double xm, ym, x0 = PX(0), y0 = PY(0), x1 = PX(b->ne), y1 = PY(b->ne);
    smc_beam_point(b, y, 0.5 * b->L, &xm, &ym);
    double cx = x1 - x0, cy = y1 - y0, c = hypot(cx, cy);
    if (c < 1e-12 * b->L) /* closed loop: distance from the end point */
        return hypot(xm - x0, ym - y0);
    /* positive curvature turns the tangent counter-clockwise: the mid-point
     * lies to the right of the chord, so report minus the left-normal distance */
    return -((xm - x0) * (-cy) + (ym - y0) * cx) / c;
}
