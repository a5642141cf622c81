/* Independent verification of the geometrically exact beam (spec sec. 2 and 8,
 * src/engine/beam.h) on homogeneous linear-elastic strips.
 *
 * Written from the specification, not from src/beam.c.  References (spec sec. 8):
 *   cantilever, dead tip load P, lambda = P L^2/EI: Bisshopp-Drucker / Mattiasson
 *     elliptic-integral table (v/L, (L - x)/L, theta_tip);
 *   cantilever, uniform dead load q, beta = q L^3/EI: the spec's computed table;
 *   pure bending: R = EI/M, tip at (R sin(L/R), R (1 - cos(L/R)));
 *     M = 2 pi EI/L closes the beam into a full circle;
 *   pin-roller with uniform natural curvature kappa: sagitta (1 - cos(kappa L/2))/kappa;
 *   pinned-pinned Euler elastica: k = sin(alpha/2), P/P_cr = 4 K(k)^2/pi^2,
 *     delta/L = k/K, chord/L = 2 E/K - 1 (GSL complete elliptic integrals).
 * EI is the discrete section's stiffness smc_section_EI (so the layer count does
 * not enter the comparison).  The model is extensible (eps0 = N/EA): for the
 * default 10 x 2 mm strip the axial strain is at most lambda h^2/(12 L^2)
 * = 5e-4 at lambda = 10, far below the 0.5 % tolerances.
 *
 * Mesh: the table tests run at the default beam.elements (16).  Measured worst
 * errors ((L - x)/L, tip load at lambda = 10 / uniform load at beta = 1):
 * 4 elements 3.6 % / 5.1 %, 8 elements 0.93 % / 1.3 %, 16 elements 0.24 % /
 * 0.40 % (beta = 10), 32 elements 0.07 % / 0.07 %.  The errors of 4..64 elements
 * are logged. */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <gsl/gsl_sf_ellint.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "engine/beam.h"
#include "engine/model.h"
#include "smc/params.h"
#include "engine/section.h"
#include "engine/solver.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define E_MOD 1000.0 /* MPa; any value: loads are formed from the discrete EI */
#define NZ 8         /* layers of the elastic section */
static int default_mesh(void)
{
    smc_params p;
    smc_params_default(&p);
    return p.beam.elements;
}
#define TIP_MESH default_mesh()
#define UDL_MESH default_mesh()

typedef struct {
    double L, EI, v, x, theta; /* tip deflection, tip x, tip angle */
    double defl;               /* smc_beam_deflection */
    double x_end, y_end, theta0;
    int rc;
} result;

static smc_model *elastic_model(int supports, int ne, double *EI)
{
    smc_params p;
    smc_params_default(&p);
    p.beam.supports = supports;
    p.beam.elements = ne;
    smc_model *m = NULL;
    smc_error err = {0, ""};
    int rc = smc_model_alloc_elastic(&p, E_MOD, NZ, &m, &err);
    cr_assert_eq(rc, SMC_OK, "smc_model_alloc_elastic: %s", err.msg);
    *EI = smc_section_EI(smc_model_section(m), SMC_MAT_ELASTIC, E_MOD);
    return m;
}

static void read_result(smc_model *m, const double *y, result *r)
{
    const smc_beam *b = smc_model_beam(m);
    size_t t = smc_beam_node(b, b->ne);
    r->L = b->L;
    r->x = r->x_end = y[t + SMC_BEAM_X];
    r->v = r->y_end = y[t + SMC_BEAM_Y];
    r->theta = y[t + SMC_BEAM_THETA];
    r->theta0 = y[SMC_BEAM_THETA];
    r->defl = smc_beam_deflection(b, y);
}

/* Cantilever under tip load lambda and uniform load beta (both in units of EI). */
static result cantilever(int ne, double lambda, double beta, double mu, int nsteps)
{
    result r = {0};
    smc_model *m = elastic_model(SMC_SUPPORT_CANTILEVER, ne, &r.EI);
    const double L = smc_model_params(m)->geometry.length_mm;
    smc_beam_loads ld = {0};
    ld.tip_Fy_N = lambda * r.EI / (L * L);
    ld.q_y_N_per_mm = beta * r.EI / (L * L * L);
    ld.tip_M_Nmm = mu * r.EI / L;
    smc_model_set_loads(m, &ld, 1.0);
    double *y = malloc(smc_model_size(m) * sizeof *y);
    cr_assert_not_null(y);
    smc_model_initial_state(m, y);
    smc_error err = {0, ""};
    r.rc = smc_static_solve(m, nsteps, y, &err);
    cr_expect_eq(r.rc, SMC_OK, "static solve (ne %d, lambda %g, beta %g, mu %g): %s", ne, lambda, beta, mu,
                 err.msg);
    read_result(m, y, &r);
    free(y);
    smc_model_free(m);
    return r;
}

typedef struct {
    double load, v, u, th; /* load, v/L, (L - x)/L, theta_tip */
} row;

/* spec sec. 8 */
static const row TIP[] = {{1, 0.30172, 0.05643, 0.46135}, {2, 0.49346, 0.16064, 0.78175},
                          {3, 0.60325, 0.25442, 0.98602}, {5, 0.71379, 0.38763, 1.21537},
                          {10, 0.81061, 0.55500, 1.43029}};
static const row UDL[] = {{1, 0.12347, 0.00875, 0.16512}, {2, 0.23851, 0.03311, 0.32159},
                          {5, 0.49591, 0.15334, 0.69700}, {10, 0.70020, 0.34365, 1.05264}};

/* Relative errors of (v/L, (L - x)/L, theta_tip) against a table row; returns the worst. */
static double row_errors(const result *r, const row *w, double e[3])
{
    e[0] = fabs(r->v / r->L - w->v) / w->v;
    e[1] = fabs((r->L - r->x) / r->L - w->u) / w->u;
    e[2] = fabs(r->theta - w->th) / w->th;
    return fmax(e[0], fmax(e[1], e[2]));
}

static void table_test(const row *tab, int nrow, int is_tip, int mesh)
{
    const int meshes[5] = {4, 8, 16, 32, 64};
    const char *nm = is_tip ? "lambda" : "beta";
    for (int k = 0; k < nrow; k++) {
        const row *w = &tab[k];
        char line[640];
        int o = snprintf(line, sizeof line, "%s = %g: rel err (v/L, (L-x)/L, theta)", nm, w->load);
        for (int j = 0; j < 5; j++) {
            result r = cantilever(meshes[j], is_tip ? w->load : 0, is_tip ? 0 : w->load, 0, 10);
            double e[3];
            row_errors(&r, w, e);
            o += snprintf(line + o, sizeof line - (size_t)o, " | %d el: %.3f %.3f %.3f %%", meshes[j],
                          100 * e[0], 100 * e[1], 100 * e[2]);
        }
        cr_log_info("%s", line);
        result r = cantilever(mesh, is_tip ? w->load : 0, is_tip ? 0 : w->load, 0, 10);
        double e[3];
        row_errors(&r, w, e);
        cr_expect_lt(e[0], 5e-3, "%s = %g, %d el: v/L = %.5f vs %.5f", nm, w->load, mesh, r.v / r.L, w->v);
        cr_expect_lt(e[1], 5e-3, "%s = %g, %d el: (L-x)/L = %.5f vs %.5f", nm, w->load, mesh, (r.L - r.x) / r.L,
                     w->u);
        cr_expect_lt(e[2], 5e-3, "%s = %g, %d el: theta = %.5f vs %.5f", nm, w->load, mesh, r.theta, w->th);
    }
}

/* Tip load, lambda = 1, 2, 3, 5, 10 vs the Bisshopp-Drucker/Mattiasson table of
 * spec sec. 8.  Tolerance 0.5 % relative on each of v/L, (L - x)/L, theta_tip.
 * Mesh: the default beam.elements. */
Test(beam, cantilever_tip_load_mattiasson_table_spec8)
{
    smc_params p;
    smc_params_default(&p);
    cr_log_info("default beam.elements = %d; table checked at %d elements", p.beam.elements, TIP_MESH);
    table_test(TIP, 5, 1, TIP_MESH);
}

/* Uniform dead load q_y, beta = 1, 2, 5, 10 vs the spec sec. 8 table; 0.5 %
 * relative on each quantity.  Mesh: the default beam.elements. */
Test(beam, cantilever_uniform_load_table_spec8)
{
    table_test(UDL, 4, 0, UDL_MESH);
}

/* Small loads: v/L -> lambda/3 and beta/8 (linear beam theory) at lambda = beta
 * = 0.01, where the geometric nonlinearity is O(load^2) ~ 1e-5 relative, so the
 * error is the mesh's own.  Tolerance 0.5 % at TIP_MESH and UDL_MESH; the errors
 * of 4..32 elements are logged (measured: the linear limits are 1/(4 n^2) for
 * the tip load and 1/n^2 for the uniform load, second order). */
Test(beam, cantilever_small_load_linear_theory)
{
    for (int ne = 4; ne <= 32; ne *= 2) {
        result a = cantilever(ne, 0.01, 0, 0, 1), b = cantilever(ne, 0, 0.01, 0, 1);
        double ea = fabs(a.v / a.L / (0.01 / 3) - 1), eb = fabs(b.v / b.L / (0.01 / 8) - 1);
        cr_log_info("linear limit, %2d el: tip load v/L rel err %.3e (1/(4n^2) = %.3e), uniform load %.3e (1/n^2 = %.3e)",
                    ne, ea, 0.25 / (ne * ne), eb, 1.0 / (ne * ne));
        if (ne == TIP_MESH)
            cr_expect_lt(ea, 5e-3, "tip load, %d el: v/L %.6g vs %.6g", ne, a.v / a.L, 0.01 / 3);
        if (ne == UDL_MESH)
            cr_expect_lt(eb, 5e-3, "uniform load, %d el: v/L %.6g vs %.6g", ne, b.v / b.L, 0.01 / 8);
    }
}

/* Pure bending, M = 2 pi EI/L: the cantilever closes into a full circle.
 * Brief: tip back at the root within 0.5 % of L and theta_tip = 2 pi.  Each
 * element's curvature is constant and positions use the exact arc chord, so the
 * discrete solution is exact for any mesh: asserted to 1e-8 L and 1e-9 rad
 * (Newton tolerance and round-off), which includes the 0.5 %. */
Test(beam, pure_bending_full_circle_spec8)
{
    const int meshes[] = {1, 3, 8, 20};
    for (int k = 0; k < 4; k++) {
        result r = cantilever(meshes[k], 0, 0, 2 * M_PI, 12);
        double gap = hypot(r.x, r.v) / r.L;
        cr_log_info("full circle, %d el: tip at (%.3e, %.3e) mm, |tip - root|/L = %.2e, theta_tip - 2 pi = %.2e",
                    meshes[k], r.x, r.v, gap, r.theta - 2 * M_PI);
        cr_expect_lt(gap, 5e-3, "%d el: tip not back at the root (gap %.3g L)", meshes[k], gap);
        cr_expect_lt(gap, 1e-8, "%d el: gap %.3g L (exact scheme)", meshes[k], gap);
        cr_expect_lt(fabs(r.theta - 2 * M_PI), 1e-9, "%d el: theta_tip = %.12f", meshes[k], r.theta);
    }
}

/* Smaller moments: tip at (R sin(L/R), R (1 - cos(L/R))), theta_tip = L/R with
 * R = EI/M.  Exact for any mesh: 1e-8 L and 1e-9 rad.  Both signs of M. */
Test(beam, pure_bending_arc_spec8)
{
    const double mus[] = {0.3, 1.0, 2.5, 4.0, -1.5}; /* L/R = M L/EI */
    const int meshes[] = {2, 8};
    for (int k = 0; k < 5; k++)
        for (int j = 0; j < 2; j++) {
            result r = cantilever(meshes[j], 0, 0, mus[k], 8);
            double R = r.L / mus[k], xe = R * sin(r.L / R), ye = R * (1 - cos(r.L / R));
            double err = hypot(r.x - xe, r.v - ye) / r.L;
            cr_log_info("M L/EI = %g, %d el: tip (%.6f, %.6f) vs (%.6f, %.6f) mm, err %.2e L", mus[k], meshes[j], r.x,
                        r.v, xe, ye, err);
            cr_expect_lt(err, 1e-8, "M L/EI = %g, %d el: tip error %.3g L", mus[k], meshes[j], err);
            cr_expect_lt(fabs(r.theta - mus[k]), 1e-9, "M L/EI = %g: theta_tip %.12f", mus[k], r.theta);
        }
}

/* Observed order under mesh refinement (4, 8, 16, 32 elements) against a
 * 256-element run (its own error is ~1/64 of the 32-element error), for
 * lambda = 5 and beta = 5.  Asserted: for each of v, x and theta_tip the errors
 * fall at every refinement, and the order of the pairs in the asymptotic range
 * (8/16 and 16/32 elements) lies in [1.7, 2.5]; 4/8 is logged only (theta_tip at
 * lambda = 5 is pre-asymptotic there: measured 1.32, then 1.75, 1.90). */
Test(beam, mesh_convergence_order_2)
{
    const int meshes[4] = {4, 8, 16, 32};
    for (int c = 0; c < 2; c++) {
        double lam = c ? 0 : 5, beta = c ? 5 : 0;
        result ref = cantilever(256, lam, beta, 0, 10), r[4];
        double e[3][4];
        for (int k = 0; k < 4; k++) {
            r[k] = cantilever(meshes[k], lam, beta, 0, 10);
            e[0][k] = fabs(r[k].v - ref.v) / ref.L;
            e[1][k] = fabs(r[k].x - ref.x) / ref.L;
            e[2][k] = fabs(r[k].theta - ref.theta);
        }
        const char *q[3] = {"v/L", "x/L", "theta"};
        for (int i = 0; i < 3; i++) {
            double o[3];
            for (int k = 0; k < 3; k++)
                o[k] = log(e[i][k] / e[i][k + 1]) / log(2.0);
            cr_log_info("%s = 5, %s errors vs 256 el (4, 8, 16, 32 el): %.3e %.3e %.3e %.3e; orders %.3f %.3f %.3f",
                        c ? "beta" : "lambda", q[i], e[i][0], e[i][1], e[i][2], e[i][3], o[0], o[1], o[2]);
            for (int k = 0; k < 3; k++) {
                cr_expect(o[k] > 0.5, "%s = 5, %s: error does not fall between %d and %d el",
                          c ? "beta" : "lambda", q[i], meshes[k], meshes[k + 1]);
                if (k > 0)
                    cr_expect(o[k] >= 1.7 && o[k] <= 2.5, "%s = 5, %s: order %.3f between %d and %d el",
                              c ? "beta" : "lambda", q[i], o[k], meshes[k], meshes[k + 1]);
            }
        }
    }
}

/* Pin-roller, no load, uniform natural curvature kappa: every section is stress
 * free at kappa, so the deflection is the sagitta (1 - cos(kappa L/2))/kappa and
 * the chord 2 sin(kappa L/2)/kappa.  The arc-chord positions make this exact for
 * any mesh: 1e-6 relative (the brief) on the deflection and chord, roller at
 * y = 0 and pin at the origin to 1e-9 L. */
Test(beam, pin_roller_natural_curvature_sagitta_spec2)
{
    const double kap[] = {1.0 / 200, 1.0 / 35, 1.0 / 15, -1.0 / 35};
    const int meshes[] = {1, 2, 3, 8, 17};
    for (int k = 0; k < 4; k++)
        for (int j = 0; j < 5; j++) {
            double EI;
            smc_model *m = elastic_model(SMC_SUPPORT_PIN_ROLLER, meshes[j], &EI);
            smc_error err = {0, ""};
            cr_assert_eq(smc_model_set_natural_curvature(m, kap[k], &err), SMC_OK, "%s", err.msg);
            smc_beam_loads ld = {0};
            smc_model_set_loads(m, &ld, 1.0);
            double *y = malloc(smc_model_size(m) * sizeof *y);
            cr_assert_not_null(y);
            smc_model_initial_state(m, y);
            int rc = smc_static_solve(m, 1, y, &err);
            cr_expect_eq(rc, SMC_OK, "kappa %g, %d el: %s", kap[k], meshes[j], err.msg);
            result r;
            read_result(m, y, &r);
            double kk = fabs(kap[k]), sag = (1 - cos(kk * r.L / 2)) / kk, chord = 2 * sin(kk * r.L / 2) / kk;
            double es = fabs(fabs(r.defl) - sag) / sag, ec = fabs(r.x_end - chord) / chord;
            cr_log_info("kappa = %.5f, %2d el: deflection %.9f (sagitta %.9f, rel err %.1e, sign %+.0f), chord err %.1e, "
                        "roller y %.1e",
                        kap[k], meshes[j], r.defl, sag, es, copysign(1.0, r.defl), ec, r.y_end);
            cr_expect_lt(es, 1e-6, "kappa %g, %d el: deflection %.9f vs sagitta %.9f", kap[k], meshes[j], r.defl, sag);
            cr_expect_lt(ec, 1e-6, "kappa %g, %d el: chord %.9f vs %.9f", kap[k], meshes[j], r.x_end, chord);
            cr_expect_lt(fabs(r.y_end), 1e-9 * r.L, "roller end off the line: y = %g", r.y_end);
            cr_expect_lt(hypot(y[SMC_BEAM_X], y[SMC_BEAM_Y]), 1e-9 * r.L, "pin moved");
            /* every element at the natural curvature */
            const smc_beam *b = smc_model_beam(m);
            for (int e = 0; e < b->ne; e++)
                cr_expect_lt(fabs(smc_beam_kappa(b, y, e) - kap[k]), 1e-9 * kk, "element %d kappa %.12g", e,
                             smc_beam_kappa(b, y, e));
            free(y);
            smc_model_free(m);
        }
}

/* Pin-roller under a compressive end load -P; Newton from the buckled guess
 * theta = alpha0 cos(pi s/L) (the lateral imperfection that selects the buckled
 * branch: continuation from zero load would stay on the straight one), or from
 * y itself when alpha0 is 0.  Returns the solve status. */
static int elastica_solve(smc_model *m, double P, double alpha0, double *y)
{
    const smc_beam *b = smc_model_beam(m);
    smc_beam_loads ld = {0};
    ld.tip_Fx_N = -P;
    smc_model_set_loads(m, &ld, 1.0);
    if (alpha0 != 0) {
        smc_model_initial_state(m, y);
        for (int i = 0; i <= b->ne; i++) { /* positions by arc chords */
            size_t q = smc_beam_node(b, i);
            y[q + SMC_BEAM_THETA] = alpha0 * cos(M_PI * i / b->ne);
            y[q + SMC_BEAM_NX] = -P;
            if (i > 0) {
                size_t p0 = smc_beam_node(b, i - 1);
                double tm = 0.5 * (y[q] + y[p0]);
                y[q + SMC_BEAM_X] = y[p0 + SMC_BEAM_X] + b->ds * cos(tm);
                y[q + SMC_BEAM_Y] = y[p0 + SMC_BEAM_Y] + b->ds * sin(tm);
            }
        }
    }
    smc_error err = {0, ""};
    int rc = smc_static_solve(m, 1, y, &err);
    cr_expect_eq(rc, SMC_OK, "elastica P = %g: %s", P, err.msg);
    return rc;
}

/* Pinned-pinned Euler elastica (spec sec. 8) at end slope alpha = 40 and 90 deg.
 * First the GSL formulas (k = sin(alpha/2), P/P_cr = 4 K^2/pi^2, delta/L = k/K,
 * chord/L = 2E/K - 1) reproduce the spec's numbers (1.0637, 0.2111, 0.8812;
 * 1.3932, 0.3814, 0.4569) to 5e-4 (four printed digits).  Then the load is
 * found by a secant iteration on P so that the computed end slope theta(0) is
 * alpha (to 1e-10 rad), and delta/L, chord/L and P/P_cr (P_cr = pi^2 EI/L^2) are
 * compared within 1 % (the brief), at 16 elements.  Why not the load of the
 * formula directly: at 40 deg the branch is only 6 % above P_cr, so an O(h^2)
 * shift of the discrete buckling load (and the 5e-4 axial strain) moves the
 * slope by ~0.5/0.064 times as much (measured at 16 elements: slope +2.2 %,
 * delta +1.6 % at the formula's load). */
Test(beam, euler_elastica_pinned_pinned_spec8)
{
    const double adeg[2] = {40, 90}, spec[2][3] = {{1.0637, 0.2111, 0.8812}, {1.3932, 0.3814, 0.4569}};
    const int meshes[3] = {8, 16, 32}, ne_assert = 16;
    for (int c = 0; c < 2; c++) {
        double alpha = adeg[c] * M_PI / 180, k = sin(alpha / 2);
        double K = gsl_sf_ellint_Kcomp(k, GSL_PREC_DOUBLE), E = gsl_sf_ellint_Ecomp(k, GSL_PREC_DOUBLE);
        double Pr = 4 * K * K / (M_PI * M_PI), dl = k / K, ch = 2 * E / K - 1;
        cr_expect_lt(fabs(Pr - spec[c][0]), 5e-4 * spec[c][0], "P/P_cr %.5f vs spec %.4f", Pr, spec[c][0]);
        cr_expect_lt(fabs(dl - spec[c][1]), 5e-4, "delta/L %.5f vs spec %.4f", dl, spec[c][1]);
        cr_expect_lt(fabs(ch - spec[c][2]), 5e-4, "chord/L %.5f vs spec %.4f", ch, spec[c][2]);
        for (int j = 0; j < 3; j++) {
            double EI;
            smc_model *m = elastic_model(SMC_SUPPORT_PIN_ROLLER, meshes[j], &EI);
            const smc_beam *b = smc_model_beam(m);
            const double L = b->L, Pcr = M_PI * M_PI * EI / (L * L);
            double *y = malloc(smc_model_size(m) * sizeof *y);
            cr_assert_not_null(y);
            double P1 = Pr * Pcr, P0 = 0, a0 = 0, a1;
            elastica_solve(m, P1, alpha, y);
            a1 = y[SMC_BEAM_THETA];
            double fixed_slope = a1, fixed_defl = fabs(smc_beam_deflection(b, y)) / L;
            int it = 0;
            for (; it < 30 && fabs(a1 - alpha) > 1e-10; it++) { /* secant on P, warm starts */
                double P2 = it == 0 ? P1 * (1 + 0.5 * (alpha - a1) / alpha * (Pr - 1)) /* first guess */
                                    : P1 + (alpha - a1) * (P1 - P0) / (a1 - a0);
                P0 = P1, a0 = a1, P1 = P2;
                if (elastica_solve(m, P1, 0, y))
                    break;
                a1 = y[SMC_BEAM_THETA];
            }
            cr_expect_lt(fabs(a1 - alpha), 1e-9, "secant on P did not reach the slope (%d iterations)", it);
            double dh = fabs(smc_beam_deflection(b, y)) / L, chh = y[smc_beam_node(b, b->ne) + SMC_BEAM_X] / L;
            double ed = fabs(dh - dl) / dl, ec = fabs(chh - ch) / ch, ep = fabs(P1 / Pcr - Pr) / Pr;
            cr_log_info("elastica %g deg, %2d el: at the formula's load slope err %.3f %%, delta err %.3f %%; at slope "
                        "alpha: delta/L %.5f (exact %.5f, err %.3f %%), chord/L %.5f (exact %.5f, err %.3f %%), P/P_cr "
                        "%.5f (exact %.5f, err %.3f %%)",
                        adeg[c], meshes[j], 100 * fabs(fixed_slope - alpha) / alpha, 100 * fabs(fixed_defl - dl) / dl,
                        dh, dl, 100 * ed, chh, ch, 100 * ec, P1 / Pcr, Pr, 100 * ep);
            if (meshes[j] == ne_assert) {
                cr_expect_lt(ed, 1e-2, "alpha %g: delta/L %.5f vs %.5f", adeg[c], dh, dl);
                cr_expect_lt(ec, 1e-2, "alpha %g: chord/L %.5f vs %.5f", adeg[c], chh, ch);
                cr_expect_lt(ep, 1e-2, "alpha %g: P/P_cr %.5f vs %.5f", adeg[c], P1 / Pcr, Pr);
                cr_expect_lt(fabs(y[smc_beam_node(b, b->ne) + SMC_BEAM_Y]), 1e-9 * L, "roller off the line");
            }
            free(y);
            smc_model_free(m);
        }
    }
}
