/* Switchable effects, each with its own signature: self-weight (cantilever
 * table, reduction of the hot deflection), thermal expansion (Timoshenko's
 * bimetal; the composite strip with an off-centre wire), print prestrain
 * (first cycle differs, later ones repeat) and the measurement model (exact
 * lag response). */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "smc/config.h"
#include "engine/effects.h"
#include "smc/metrics.h"
#include "engine/model.h"
#include "smc/params.h"
#include "engine/section.h"
#include "smc/sma.h"
#include "engine/sma_impl.h"
#include "smc/smp.h"
#include "engine/smp_impl.h"
#include "engine/solver.h"

/* Figures docs/verification.md quotes, on the shipped sections (2 gauss wire
 * cells + 4 gauss SMP cells), each asserted to about 10x its measured error
 * (the difference to SMC_TEST_RTOL=1e-9; see the tests). */
#define MINOR_MAX_MM 7.160880     /* 3.5e-5 mm */
#define MINOR_SETTLED_MM 6.506144 /* 1.84e-4 mm */
#define MINOR_TOL_MM 1.2e-3
#define VISCO_SETTLED_60_MM 14.612569 /* at rtol 1e-7: 3e-6 mm off rtol 1e-9 */
#define VISCO_SETTLED_6_MM 15.110148  /* at rtol 1e-7: 4e-6 mm off rtol 1e-9 */
#define VISCO_TOL_MM 1e-4             /* 10x the reference's 5.7e-6 mm (and the rtol error) */
#define GROUND_MAX_MM 17.080171     /* 1.2e-7 mm (against rtol 2e-9) */
#define GROUND_SETTLED_MM 12.450774 /* 2.44e-4 mm (against rtol 2e-9) */
#define GROUND_TOL_MM 2.5e-3
#define PRESTRAIN_CURL_MM 0.269994   /* 8e-7 mm: floor 1e-5 */
#define PRESTRAIN_CURL_TOL_MM 1e-5
#define PRESTRAIN_OFFSET_MM 0.231556 /* 6.5e-6 mm */
#define PRESTRAIN_OFFSET_TOL_MM 7e-5

static smc_params load(const char *path)
{
    smc_params p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load(path, &p, &e), SMC_OK, "%s", e.msg);
    return p;
}

/* SMC_TEST_RTOL=1e-9 in the environment runs every simulation of this file at
 * that rtol (atol 1e-2 rtol): the measured errors quoted below are the
 * figures' differences to those runs. */
static smc_params test_tolerance(const smc_params *p0)
{
    smc_params p = *p0;
    const char *r = getenv("SMC_TEST_RTOL");
    if (r && *r) {
        p.solver.rtol = atof(r);
        p.solver.atol = 1e-2 * p.solver.rtol;
    }
    return p;
}

static smc_metrics run_metrics_stats(const smc_params *p0, smc_solver_stats *stats)
{
    smc_params pp = test_tolerance(p0), *p = &pp;
    smc_error e = {0, ""};
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr;
    smc_metrics mt;
    cr_assert_eq(smc_model_alloc(p, &m, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_protocol_alloc(p, &pr, &e), SMC_OK, "%s", e.msg);
    smc_solve_opts o = {.samples = (size_t)p->output.samples_per_cycle * p->protocol.cycles};
    cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_measurement_apply(p, tr, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_metrics_compute(tr, pr, p->cycles.periodic_tol_mm, &mt, &e), SMC_OK);
    if (stats)
        *stats = tr->stats;
    smc_trajectory_free(tr);
    smc_protocol_free(pr);
    smc_model_free(m);
    return mt;
}

static smc_metrics run_metrics(const smc_params *p)
{
    return run_metrics_stats(p, NULL);
}

/* Cantilever under its own weight (effects.self_weight, density chosen for
 * beta = q L^3/EI = 1 and 5) vs the spec sec. 8 table, 0.5 %. */
Test(effects, self_weight_cantilever_matches_the_uniform_load_table)
{
    const double beta[2] = {1, 5}, vL[2] = {0.12347, 0.49591}, xL[2] = {0.00875, 0.15334};
    for (int k = 0; k < 2; k++) {
        smc_params p;
        smc_params_default(&p);
        p.beam.supports = SMC_SUPPORT_CANTILEVER;
        p.effects.self_weight = 1;
        smc_model *m;
        smc_error e = {0, ""};
        double E = 100, EI_guess = E * 10 * 8 / 12.0;
        (void)EI_guess;
        cr_assert_eq(smc_model_alloc_elastic(&p, E, 24, &m, &e), SMC_OK, "%s", e.msg);
        double EI = smc_section_EI(smc_model_section(m), SMC_MAT_ELASTIC, E), A = 10 * 2, L = 80;
        smc_model_free(m);
        p.smp.density_g_per_cm3 = beta[k] * EI / (L * L * L) / (1e-6 * p.effects.gravity_m_per_s2 * A);
        cr_assert_eq(smc_model_alloc_elastic(&p, E, 24, &m, &e), SMC_OK, "%s", e.msg);
        double *y = malloc(smc_model_size(m) * sizeof *y);
        smc_model_initial_state(m, y);
        cr_assert_eq(smc_static_solve(m, 20, y, &e), SMC_OK, "%s", e.msg);
        const smc_beam *b = smc_model_beam(m);
        double v = fabs(y[smc_beam_node(b, b->ne) + SMC_BEAM_Y]) / L, x = 1 - y[smc_beam_node(b, b->ne) + SMC_BEAM_X] / L;
        cr_log_info("self-weight cantilever beta = %g: v/L %.5f (table %.5f), (L-x)/L %.5f (table %.5f)", beta[k], v,
                    vL[k], x, xL[k]);
        cr_expect(fabs(v - vL[k]) < 5e-3 * vL[k]);
        cr_expect(fabs(x - xL[k]) < 5e-3 * xL[k]);
        free(y);
        smc_model_free(m);
    }
}

/* Independent reference for the hot strip under its own weight: the
 * inextensible elastica of a strip with natural curvature kn (< 0: it arches
 * to +y) and bending stiffness EI, pinned at s = 0, on a roller at s = L,
 * under a dead load w per length in -y (gravity opposing the bending).  The
 * roller carries no horizontal force, so with the pin's reaction w L/2 the
 * bending moment is w (x L/2 - s x + int_0^s x) and
 *   theta' = kn + w (x L/2 - s x + I)/EI,  x' = cos theta,  y' = sin theta,  I' = x;
 * by symmetry theta(L/2) = 0, found by the secant method on theta(0); the
 * deflection is y(L/2).  RK4 with 4000 steps (error ~1e-12 mm). */
static double elastica_shot(double theta0, double kn, double EI, double w, double L, double *defl)
{
    const int n = 4000;
    double h = 0.5 * L / n, u[4] = {theta0, 0, 0, 0}; /* theta, x, y, I */
    for (int i = 0; i < n; i++) {
        double k[4][4], v[4], s0 = i * h;
        for (int st = 0; st < 4; st++) {
            double c = st == 0 ? 0 : (st == 3 ? 1 : 0.5), s = s0 + c * h;
            for (int j = 0; j < 4; j++)
                v[j] = u[j] + (st ? c * h * k[st - 1][j] : 0);
            k[st][0] = kn + w * (v[1] * 0.5 * L - s * v[1] + v[3]) / EI;
            k[st][1] = cos(v[0]);
            k[st][2] = sin(v[0]);
            k[st][3] = v[1];
        }
        for (int j = 0; j < 4; j++)
            u[j] += h / 6 * (k[0][j] + 2 * k[1][j] + 2 * k[2][j] + k[3][j]);
    }
    *defl = u[2];
    return u[0];
}

static double elastica_deflection(double kn, double EI, double w, double L)
{
    double a = -0.5 * kn * L, b = 0.9 * a, d, fa = elastica_shot(a, kn, EI, w, L, &d), fb = elastica_shot(b, kn, EI, w, L, &d);
    for (int it = 0; it < 60 && fabs(fb) > 1e-15; it++) {
        double c = b - fb * (b - a) / (fb - fa);
        a = b, fa = fb, b = c, fb = elastica_shot(b, kn, EI, w, L, &d);
    }
    elastica_shot(b, kn, EI, w, L, &d);
    return d;
}

/* Max deflection of the paper cycle with the weight w (N/mm, opposing the
 * bending) on ne elements: through effects.self_weight, or (manual, any mesh:
 * the switch refuses fewer than SMC_MIN_LOADED_ELEMENTS) as the same dead
 * load set on the model directly. */
static long weighted_roots; /* root events of the last weighted_max (logged) */

static double weighted_max(smc_params p, int ne, double rtol, int manual, double w)
{
    smc_error e = {0, ""};
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr;
    smc_metrics mt;
    p.beam.elements = ne;
    p.solver.rtol = rtol;
    p.solver.atol = rtol < 1e-8 ? 1e-12 : p.solver.atol;
    p.effects.self_weight = !manual;
    cr_assert_eq(smc_model_alloc(&p, &m, &e), SMC_OK, "%s", e.msg);
    if (manual) {
        smc_beam_loads ld;
        smc_model_get_loads(m, &ld);
        ld.q_y_N_per_mm += w;
        smc_model_set_loads(m, &ld, 1.0);
    }
    cr_assert_eq(smc_protocol_alloc(&p, &pr, &e), SMC_OK, "%s", e.msg);
    smc_solve_opts o = {.samples = (size_t)p.output.samples_per_cycle * p.protocol.cycles};
    cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%d elements: %s", ne, e.msg);
    cr_assert_eq(smc_metrics_compute(tr, pr, p.cycles.periodic_tol_mm, &mt, &e), SMC_OK);
    double d = mt.max_deflection_mm;
    weighted_roots = tr->stats.root_events;
    smc_metrics_clear(&mt);
    smc_trajectory_free(tr);
    smc_protocol_free(pr);
    smc_model_free(m);
    return d;
}

/* The hot strip of p (austenite wire, rubbery SMP) as an elastic strip:
 * EI = EI_A + EI_r and natural curvature kn = kappa0 EI_A/EI (the section's
 * fibre sums), weight w per length. */
static void hot_strip(const smc_params *p, double *EI, double *kn, double *w)
{
    smc_section *sec;
    smc_error e = {0, ""};
    cr_assert_eq(smc_section_alloc(p, &sec, &e), SMC_OK, "%s", e.msg);
    double EIA = smc_section_EI(sec, SMC_MAT_SMA, p->sma.E_A_MPa), EIr = smc_section_EI(sec, SMC_MAT_SMP, p->smp.E_r_MPa);
    *EI = EIA + EIr;
    *kn = -EIA / *EI / p->sma.shape_set_radius_mm;
    *w = 1e-6 * p->effects.gravity_m_per_s2 *
         (p->sma.density_g_per_cm3 * sec->area_sma_mm2 + p->smp.density_g_per_cm3 * sec->area_smp_mm2);
    smc_section_free(sec);
}

/* The paper cycle with gravity opposing the bending, under refinement.  The
 * hot strip (hot_strip) under w: its elastica (above) gives 16.72378 mm on
 * the shipped gauss section, whose EI (71.0086 N mm^2) is exact.  The
 * shooting itself is held to an independent review's: 16.7190 mm on the 20
 * wire + 24 SMP midpoint layers the review was done on (EI = 70.84 N mm^2,
 * w = 2.404e-4 N/mm; midpoint layers lose each layer's own second moment).
 * Measured: 2 / 4 / 8 / 16 elements at rtol 1e-10 17.08563 / 16.77213 /
 * 16.72922 / 16.72420 mm, observed order 2.87, 3.10 (asserted in [2.5,
 * 3.5]); 16 / 32 / 64 elements at the default rtol +4.3e-4 / -4.1e-5 /
 * -5.5e-5 mm off the elastica (asserted: 5e-4 mm, the bound).  The 2
 * elements of configs/paper.ini are 0.36 mm off, hence the minimum of 16 with a
 * distributed load, which is refused below it.  The switch and the manual
 * load agree to 1e-9 mm (the switch's weight is the fibres' sum).  (The
 * 64-element run stopped with "mode switches chatter" at M_f before the two
 * band-end rules of model_modes.c: 593 fibres reached M_f one restart each; either
 * rule alone lets it through at the default rtol, and rtol 1e-10 needs the
 * reverse branch's end at xi = XI_PIN.) */
Test(effects, self_weight_hot_deflection_converges_to_the_elastica, .timeout = 240)
{
    smc_params p = load("configs/paper.ini");
    smc_error e = {0, ""};
    double EI, kn, w, L = p.geometry.length_mm;
    smc_params pm = p; /* the review's section */
    pm.section.layer_rule = SMC_LAYER_MIDPOINT;
    pm.section.sma_cells = 20;
    pm.section.smp_thickness_cells = 24;
    hot_strip(&pm, &EI, &kn, &w);
    double review = elastica_deflection(kn, EI, w, L);
    cr_log_info("20 + 24 midpoint layers: EI = %.4f N mm^2, w = %.5e N/mm: elastica %.5f mm", EI, w, review);
    cr_expect(fabs(review - 16.7190) < 1e-4, "elastica %.5f mm vs the review's 16.7190 mm", review);
    hot_strip(&p, &EI, &kn, &w);
    double ref = elastica_deflection(kn, EI, w, L), ref0 = elastica_deflection(kn, EI, 0, L);
    double arc = (1 - cos(0.5 * kn * L)) / -kn; /* unloaded: the sagitta of the arc */
    cr_log_info("hot section EI = %.4f N mm^2, kn = %.6e 1/mm, w = %.5e N/mm: elastica %.5f mm (unloaded %.6f, arc %.6f)",
                EI, kn, w, ref, ref0, arc);
    cr_expect(fabs(ref0 - arc) < 1e-9, "the shooting reproduces the unloaded arc");
    cr_expect(fabs(ref - 16.72378) < 1e-5, "elastica %.5f mm on the shipped section", ref);
    double d[4];
    for (int k = 0; k < 4; k++)
        d[k] = weighted_max(p, 2 << k, 1e-10, 1, w);
    double o1 = log2((d[0] - d[1]) / (d[1] - d[2])), o2 = log2((d[1] - d[2]) / (d[2] - d[3]));
    cr_log_info("self-weight at rtol 1e-10: 2 / 4 / 8 / 16 elements %.5f / %.5f / %.5f / %.5f mm, observed order %.2f, %.2f",
                d[0], d[1], d[2], d[3], o1, o2);
    cr_expect(o1 > 2.5 && o1 < 3.5 && o2 > 2.5 && o2 < 3.5, "observed order %.2f, %.2f", o1, o2);
    cr_expect(fabs(d[0] - ref) > 0.3, "2 elements are far off (%.4f mm)", d[0] - ref);
    for (int k = 0; k < 3; k++) {
        int ne = 16 << k;
        double dk = weighted_max(p, ne, p.solver.rtol, 0, w);
        cr_log_info("effects.self_weight on %d elements: %.5f mm (elastica %+.2e mm), %ld root events", ne, dk, dk - ref,
                    weighted_roots);

        cr_expect(fabs(dk - ref) < 5e-4, "%d elements: %.5f vs elastica %.5f mm", ne, dk, ref);
        if (k == 0) {
            double dm = weighted_max(p, ne, p.solver.rtol, 1, w);
            cr_expect(fabs(dm - dk) < 1e-9, "switch %.9f vs manual load %.9f mm", dk, dm);
        }
    }
    smc_params q = p;
    q.effects.self_weight = 1;
    q.beam.elements = SMC_MIN_LOADED_ELEMENTS - 1;
    cr_expect_eq(smc_params_validate(&q, &e), SMC_EINVAL);
    cr_expect(strstr(e.msg, "beam.elements") && strstr(e.msg, ">= 16"), "%s", e.msg);
    q.effects.self_weight = 0;
    cr_expect_eq(smc_params_validate(&q, &e), SMC_OK, "no load: any mesh");
}

/* Fibres that reach a band's far edge together leave it at one restart (the
 * active-set step ends the band of every fibre within T_ON of it): the paper
 * cycle takes 25 root events and the self-accommodated one 34 (57 and 95 with
 * one restart per fibre); asserted below 1.5x. */
Test(effects, fibres_at_a_band_end_leave_it_together, .timeout = 60)
{
    const char *cfg[2] = {"configs/paper.ini", "configs/paper-self-accommodated.ini"};
    const long bound[2] = {38, 51};
    for (int k = 0; k < 2; k++) {
        smc_params p = load(cfg[k]);
        /* 20 midpoint wire layers (and 24 SMP cells), the section this rule
         * was made for: each layer reaches its band end on its own.  The
         * shipped 2 gauss wire cells have 4 fibres, where batching changes
         * nothing (12 / 16 events with and without it), so the mutant
         * no-band-end-batching would go unseen; here 25 / 34 against 56 / 94
         * without the batching. */
        p.section.sma_cells = 20;
        p.section.smp_thickness_cells = 24;
        p.section.layer_rule = SMC_LAYER_MIDPOINT;
        smc_solver_stats st;
        smc_metrics mt = run_metrics_stats(&p, &st);
        cr_log_info("%s: %ld root events, %ld mode changes", cfg[k], st.root_events, st.mode_changes);
        cr_expect(st.root_events < bound[k], "%s: %ld root events", cfg[k], st.root_events);
        smc_metrics_clear(&mt);
    }
}

/* Timoshenko (1925) bimetal: two layers of thickness t1, t2, moduli E1, E2 and
 * coefficients a1, a2 heated by dT curve at
 *   kappa = 6 (a2 - a1) dT (1 + m)^2 / (h [3 (1 + m)^2 + (1 + m n)(m^2 + 1/(m n))]),
 * m = t1/t2, n = E1/E2; the elastic strip split at z = z_s, 0.5 %. */
Test(effects, thermal_expansion_bimetal_matches_timoshenko)
{
    smc_params p;
    smc_params_default(&p);
    p.beam.elements = 4;
    const double E1 = 2000, E2 = 500, a1 = 1e-5, a2 = 1e-4, dT = 30, h = p.geometry.thickness_mm;
    const double t1 = 0.8, t2 = h - t1; /* layer 1 on the lower side */
    smc_model *m;
    smc_error e = {0, ""};
    cr_assert_eq(smc_model_alloc_elastic(&p, E1, 100, &m, &e), SMC_OK);
    const smc_section *s = smc_model_section(m);
    for (size_t i = 0; i < s->n; i++) {
        int lower = s->fib[i].z_mm < -0.5 * h + t1;
        smc_model_set_elastic_fibre(m, i, lower ? E1 : E2, lower ? a1 : a2, &e);
    }
    smc_model_set_temperature(m, NULL, p.protocol.room_temperature_C + dT);
    double *y = malloc(smc_model_size(m) * sizeof *y);
    smc_model_initial_state(m, y);
    cr_assert_eq(smc_static_solve(m, 4, y, &e), SMC_OK, "%s", e.msg);
    double kappa = smc_beam_kappa(smc_model_beam(m), y, 0);
    double mm = t1 / t2, n = E1 / E2;
    double want = 6 * (a2 - a1) * dT * (1 + mm) * (1 + mm) / (h * (3 * (1 + mm) * (1 + mm) + (1 + mm * n) * (mm * mm + 1 / (mm * n))));
    /* eps = eps0 - kappa z: the more expanding upper layer makes kappa negative */
    cr_log_info("bimetal curvature %.6e 1/mm vs Timoshenko -%.6e (rel %.2e)", kappa, want, fabs(-kappa / want - 1));
    cr_expect(fabs(-kappa - want) < 5e-3 * fabs(want));
    free(y);
    smc_model_free(m);
}

/* The linear thermoelastic section of the composite at 40 degC (martensite
 * wire, SMP tangent modulus and mixed expansion coefficient), with the wire
 * stretched by a slip strain gamma relative to the matrix: N = M = 0 give the
 * curvature kappa and the wire force Nw (fibre sums, as the model integrates). */
static void thermoelastic_section(const smc_params *p, double gamma, double *eps0, double *kappa, double *Nw)
{
    smc_section *s;
    smc_error e = {0, ""};
    cr_assert_eq(smc_section_alloc(p, &s, &e), SMC_OK);
    double dT = 40 - p->protocol.room_temperature_C, EA = 0, ES = 0, EI = 0, NT = 0, MT = 0;
    smc_smp_thermo th;
    smc_smp_thermo_eval(&p->smp, 40, &th);
    for (size_t i = 0; i < s->n; i++) { /* free strain: thermal, less the slip on the wire */
        const smc_fibre *f = &s->fib[i];
        int sma = f->material == SMC_MAT_SMA;
        double E = sma ? p->sma.E_M_MPa : th.C;
        double al = sma ? p->effects.alpha_sma_M_per_K : p->effects.alpha_smp_r_per_K + th.zeta * (p->effects.alpha_smp_g_per_K - p->effects.alpha_smp_r_per_K);
        double eps_free = al * dT - (sma ? gamma : 0);
        EA += E * f->area_mm2;
        ES += E * f->area_mm2 * f->z_mm;
        EI += E * f->area_mm2 * f->z_mm * f->z_mm;
        NT += E * f->area_mm2 * eps_free;
        MT += E * f->area_mm2 * eps_free * f->z_mm;
    }
    /* N = EA e0 - ES k - NT = 0, M = -ES e0 + EI k + MT = 0 */
    double k = (ES * NT / EA - MT) / (EI - ES * ES / EA), e0 = (NT + ES * k) / EA, nw = 0;
    for (size_t i = 0; i < s->n_sma; i++) {
        const smc_fibre *f = &s->fib[i];
        nw += p->sma.E_M_MPa * f->area_mm2 * (e0 - k * f->z_mm + gamma - p->effects.alpha_sma_M_per_K * dT);
    }
    *eps0 = e0;
    *kappa = k;
    *Nw = nw;
    smc_section_free(s);
}

/* The off-centre wire strip of the thermal-expansion tests: 40 degC at t = 60 s. */
static smc_params off_centre_40C(void)
{
    smc_params p = load("configs/paper.ini");
    p.sma.wire_offset_z_mm = 0.5;
    p.protocol.T_max_C = 40;
    p.protocol.cool_time_s = 60; /* t = 60 s (T = 40 degC) is a sample */
    return p;
}

/* The composite with its wire 0.5 mm above mid-plane, heated to 40 degC (below
 * A_s): without thermal expansion it stays flat; with it, it bends to the
 * curvature of the linear thermoelastic section (fibre sums at 40 degC), 1e-3. */
Test(effects, thermal_expansion_bends_an_off_centre_wire_strip, .timeout = 60)
{
    smc_params p = off_centre_40C();
    smc_metrics off = run_metrics(&p);
    p.effects.thermal_expansion = 1;
    smc_metrics on = run_metrics(&p);
    double e0, k, Nw, L = p.geometry.length_mm;
    thermoelastic_section(&p, 0, &e0, &k, &Nw);
    double want = fabs((1 - cos(0.5 * k * L)) / k);
    cr_log_info("off-centre wire at 40 degC: deflection %.5f mm without, %.5f mm with thermal expansion; "
                "thermoelastic section %.5f mm", off.max_deflection_mm, on.max_deflection_mm, want);
    cr_expect(fabs(off.max_deflection_mm) < 1e-6);
    cr_expect(fabs(on.max_deflection_mm - want) < 1e-3 * want);
    smc_metrics_clear(&off);
    smc_metrics_clear(&on);
}

/* Thermal expansion must not make the SMA mode logic chatter: the roots and
 * the active-set decision have to see the strain the SMA law sees (the beam's
 * less the thermal strain, whose rate carries da/dxi xi' dT).  When they saw
 * the beam strain alone, their stress was off by E eth (tens of MPa, a few
 * degC of T_eff), transforming fibres drifted off their surface and this
 * 2-cycle run took 17373 root events (362 without the effect), its two cycles
 * 0.014 mm apart.  Bound: 3x the root events (and mode changes) of the run
 * without thermal expansion; both cycles repeat to 0.01 mm. */
Test(effects, thermal_expansion_does_not_make_the_sma_modes_chatter, .timeout = 60)
{
    smc_params p = load("configs/paper-self-accommodated.ini");
    p.protocol.cycles = 2;
    smc_solver_stats s_off, s_on;
    smc_metrics off = run_metrics_stats(&p, &s_off);
    p.effects.thermal_expansion = 1;
    smc_metrics on = run_metrics_stats(&p, &s_on);
    cr_assert_eq(on.cycles, 2);
    cr_log_info("2 cycles self-accommodated: root events %ld without, %ld with thermal expansion (bound %ld); "
                "mode changes %ld / %ld; steps %ld / %ld; wall %.3f / %.3f s",
                s_off.root_events, s_on.root_events, 3 * s_off.root_events, s_off.mode_changes, s_on.mode_changes,
                s_off.steps, s_on.steps, s_off.wall_s, s_on.wall_s);
    cr_log_info("with thermal expansion: max %.4f / %.4f mm, settled %.4f / %.4f mm (cycles 1 / 2); "
                "without: max %.4f, settled %.4f mm", on.cycle_max_mm[0], on.cycle_max_mm[1], on.cycle_settled_mm[0],
                on.cycle_settled_mm[1], off.cycle_max_mm[0], off.cycle_settled_mm[0]);
    cr_expect(s_on.root_events < 3 * s_off.root_events);
    cr_expect(s_on.mode_changes < 3 * s_off.mode_changes);
    cr_expect(fabs(on.cycle_max_mm[1] - on.cycle_max_mm[0]) < 0.01);
    cr_expect(fabs(on.cycle_settled_mm[1] - on.cycle_settled_mm[0]) < 0.01);
    smc_metrics_clear(&off);
    smc_metrics_clear(&on);
}

/* Imperfect bond, shear-lag (Newmark partial interaction): with N = M = 0 in
 * every section, axial strain, curvature and wire force are linear in the
 * slip strain gamma (eps0 = e_inf + c_e gamma, kappa = k_inf + c gamma,
 * Nw = Nw_inf + d gamma), and the wire's balance Nw' = k delta, delta' = gamma,
 * with free wire ends gives the shear-lag solution
 *   Nw(s) = Nw_inf (1 - cosh(beta (s - L/2)) / cosh(beta L/2)),  beta^2 = k / d.
 * The mid-span deflection of the pin-roller strip follows from it by exact
 * kinematics, theta(s) = -int_s^{L/2} kappa, w = int_0^{L/2} (1 + eps0) sin theta
 * (trapezoid, 20000 intervals: the strip stretches by eps0 ~ 1e-3, which a
 * small-rotation kappa L^2/8 would miss at that level). */
static double shear_lag_deflection(const smc_params *p, double k_N_per_mm2)
{
    double e_inf, k_inf, N_inf, e_g, k_g, N_g, g = 1e-3, L = p->geometry.length_mm;
    thermoelastic_section(p, 0, &e_inf, &k_inf, &N_inf);
    thermoelastic_section(p, g, &e_g, &k_g, &N_g);
    double ce = (e_g - e_inf) / g, c = (k_g - k_inf) / g, d = (N_g - N_inf) / g;
    double beta = k_N_per_mm2 > 0 ? sqrt(k_N_per_mm2 * p->sma.wire_count / d) : INFINITY;
    const int n = 20000;
    double h = 0.5 * L / n, theta = 0, w = 0, f_prev = 0, k_prev = 0;
    for (int i = n; i >= 0; i--) { /* from mid-span (theta = 0) to s = 0 */
        double u = fabs(beta * (i * h - 0.5 * L)), a = 0.5 * beta * L; /* cosh(u)/cosh(a), overflow-free */
        double gam = isfinite(beta) ? -N_inf / d * exp(u - a) * (1 + exp(-2 * u)) / (1 + exp(-2 * a)) : 0;
        double kap = k_inf + c * gam;
        if (i < n)
            theta -= 0.5 * h * (kap + k_prev);
        double f = (1 + e_inf + ce * gam) * sin(theta);
        if (i < n)
            w += 0.5 * h * (f + f_prev);
        f_prev = f;
        k_prev = kap;
    }
    return fabs(w);
}

static double bond_deflection(smc_params p, double k_N_per_mm2, int ne)
{
    p.effects.imperfect_bond = k_N_per_mm2 > 0;
    p.effects.bond_stiffness_N_per_mm2 = k_N_per_mm2;
    p.beam.elements = ne;
    smc_metrics mt = run_metrics(&p);
    double w = mt.max_deflection_mm;
    smc_metrics_clear(&mt);
    return w;
}

/* The thermal-mismatch strip above kept glassy (T_g moved to 150 degC, so
 * the section is linear and path-independent), against the shear-lag
 * deflection: a stiff interface (1e7 N/mm^2) gives the perfect bond to 1e-6;
 * at beta L/2 = 1, 2, 4 the deflection drops as the formula predicts, within
 * 0.5 % on 32 elements, converging at order about 2 (8 -> 16 -> 32). */
Test(effects, imperfect_bond_follows_the_shear_lag_formula, .timeout = 120)
{
    smc_params p = off_centre_40C();
    p.effects.thermal_expansion = 1;
    p.smp.Tg_C = 150;
    double perfect = bond_deflection(p, 0, 16), stiff = bond_deflection(p, 1e7, 16);
    double want0 = shear_lag_deflection(&p, 0);
    cr_log_info("perfect bond %.6f mm (formula %.6f), interface 1e7 N/mm^2 %.6f mm", perfect, want0, stiff);
    cr_expect(fabs(stiff - perfect) < 1e-6 * perfect);
    cr_expect(fabs(perfect - want0) < 1e-4 * want0);
    const double kb[3] = {1.5, 6, 24};
    for (int j = 0; j < 3; j++) {
        double want = shear_lag_deflection(&p, kb[j]), err[3];
        for (int r = 0; r < 3; r++)
            err[r] = fabs(bond_deflection(p, kb[j], 8 << r) - want) / want;
        double order = log2(err[1] / err[2]);
        cr_log_info("bond %g N/mm^2: deflection %.5f mm by the shear-lag formula (%.1f %% of the perfect bond); "
                    "relative error on 8/16/32 elements %.2e %.2e %.2e, order %.2f",
                    kb[j], want, 100 * want / want0, err[0], err[1], err[2], order);
        cr_expect(want < 0.99 * want0, "a compliant interface lowers the deflection");
        cr_expect(err[2] < 5e-3);
        cr_expect(order > 1.7);
    }
}

/* The series interface compliance (bond_model = series): an interface of
 * compliance (1/eta - 1)/E_A in series with the wire carries its force, so in
 * a linear section the wire acts with the series modulus 1/(1/E + S_i) and
 * its free strain unchanged.  The glassy thermal-mismatch strip above (a
 * martensitic wire at 40 degC) against that section's perfect-bond
 * deflection (uniform curvature and stretch) within 1e-7 (measured 3e-9);
 * eta = 1 is the perfect bond to round-off, a smaller eta a stiffer
 * interface's loss: the wire's share of the bending falls. */
Test(effects, series_bond_is_a_series_spring_in_a_linear_section, .timeout = 60)
{
    smc_params p = off_centre_40C();
    p.effects.thermal_expansion = 1;
    p.smp.Tg_C = 150;
    double perfect = bond_deflection(p, 0, 4);
    p.effects.imperfect_bond = 1;
    p.effects.bond_model = SMC_BOND_SERIES;
    const double eta[3] = {1.0, 0.8, 0.5};
    for (int j = 0; j < 3; j++) {
        smc_params q = p, eq = p;
        q.effects.bond_strain_ratio = eta[j];
        q.beam.elements = 4;
        smc_metrics mt = run_metrics(&q);
        eq.sma.E_M_MPa = 1.0 / (1.0 / p.sma.E_M_MPa + (1.0 / eta[j] - 1.0) / p.sma.E_A_MPa);
        double want = shear_lag_deflection(&eq, 0);
        cr_log_info("series bond eta %.1f: deflection %.7f mm, equivalent section %.7f mm (perfect bond %.7f mm), "
                    "relative error %.1e", eta[j], mt.max_deflection_mm, want, perfect, fabs(mt.max_deflection_mm / want - 1));
        cr_expect(fabs(mt.max_deflection_mm - want) < 1e-7 * want);
        if (eta[j] == 1.0)
            cr_expect(fabs(mt.max_deflection_mm - perfect) < 1e-9 * perfect);
        else
            cr_expect(mt.max_deflection_mm < 0.99 * perfect);
        smc_metrics_clear(&mt);
    }
}

/* Deflection at time t of a run. */
static double deflection_at(const smc_params *p0, const double *times, double *out, int n)
{
    smc_params pp = test_tolerance(p0), *p = &pp;
    smc_error e = {0, ""};
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr;
    cr_assert_eq(smc_model_alloc(p, &m, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_protocol_alloc(p, &pr, &e), SMC_OK, "%s", e.msg);
    smc_solve_opts o = {.samples = (size_t)p->output.samples_per_cycle * p->protocol.cycles};
    cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
    for (int j = 0; j < n; j++)
        for (size_t k = 0; k < tr->n; k++)
            if (fabs(tr->s[k].t_s - times[j]) < 1e-9)
                out[j] = tr->s[k].deflection_mm;
    smc_trajectory_free(tr);
    smc_protocol_free(pr);
    smc_model_free(m);
    return 0;
}

/* Print prestrain (mean 0.002, gradient 0.001/mm): recovered as the SMP first
 * softens, i.e. during the first heating, at 55 degC (above T_g, below A_s).
 * The difference with and without prestrain at that phase changes from cycle
 * 1 to cycle 2 by the recovered prestrain's curl, and not from cycle 2 to 3
 * (below 1 % of that change).  The figures in docs/verification.md, 0.270 mm of curl in
 * cycle 1 and a 0.232 mm offset in cycles 2 and 3, asserted to 10x their
 * measured error (PRESTRAIN_* above; they were not asserted).  On the 20 + 24
 * midpoint layers they were 0.270133 / 0.231717 mm; 2 to 64 gauss wire cells
 * and 64 + 64 midpoint layers give 0.269995 / 0.231549-0.231550 mm at rtol
 * 1e-9. */
Test(effects, print_prestrain_recovers_in_the_first_cycle_only, .timeout = 60)
{
    smc_params p = load("configs/paper-self-accommodated.ini");
    p.protocol.cycles = 3;
    double t55 = (55 - p.protocol.room_temperature_C) / (p.protocol.T_max_C - p.protocol.room_temperature_C) *
                 p.protocol.heat_time_s;
    double period = p.protocol.heat_time_s + p.protocol.cool_time_s, dt = period / p.output.samples_per_cycle;
    t55 = dt * floor(t55 / dt + 0.5); /* the nearest sample */
    double times[3] = {t55, period + t55, 2 * period + t55}, with[3] = {0}, without[3] = {0};
    deflection_at(&p, times, without, 3);
    p.effects.print_prestrain = 1;
    deflection_at(&p, times, with, 3);
    double D[3];
    for (int c = 0; c < 3; c++) {
        D[c] = with[c] - without[c];
        cr_log_info("cycle %d at 55 degC heating: %.6f mm with prestrain, %.6f without (difference %.6f)", c + 1, with[c],
                    without[c], D[c]);
    }
    cr_expect(fabs(D[0] - PRESTRAIN_CURL_MM) < PRESTRAIN_CURL_TOL_MM, "cycle 1: %.6f mm", D[0]);
    cr_expect(fabs(D[1] - PRESTRAIN_OFFSET_MM) < PRESTRAIN_OFFSET_TOL_MM, "cycle 2: %.6f mm", D[1]);
    cr_expect(fabs(D[0] - D[1]) > 0.02, "the first heating recovers the prestrain");
    cr_expect(fabs(D[2] - D[1]) < 0.01 * fabs(D[0] - D[1]), "later cycles repeat");
}

/* First-order lag: for a ramp u = t the response is t - tau (1 - exp(-t/tau)),
 * which the filter reproduces to round-off on any sampling. */
Test(effects, measurement_lag_is_exact_for_a_ramp)
{
    double t[50], u[50], y[50], tau = 0.7;
    for (int k = 0; k < 50; k++) {
        t[k] = 0.13 * k + 0.01 * k * k;
        u[k] = t[k];
    }
    smc_lag_filter(t, u, 50, tau, y);
    for (int k = 0; k < 50; k++)
        cr_expect(fabs(y[k] - (t[k] - tau * (1 - exp(-t[k] / tau)))) < 1e-12, "k = %d", k);
}

/* With the measurement effect the observed settled deflection is scale x true +
 * offset once the lag has decayed: to lag x slope of the still settling strip
 * (1e-3 mm). */
Test(effects, measurement_scale_and_offset_act_on_the_observation, .timeout = 60)
{
    smc_params p = load("configs/paper-self-accommodated.ini");
    smc_metrics a = run_metrics(&p);
    p.effects.measurement = 1;
    p.effects.measurement_scale = 1.05;
    p.effects.measurement_offset_mm = 0.3;
    smc_metrics b = run_metrics(&p);
    cr_log_info("settled: true %.4f mm, observed %.4f mm", a.settled_deflection_mm, b.settled_deflection_mm);
    cr_expect(fabs(b.settled_deflection_mm - (1.05 * a.settled_deflection_mm + 0.3)) < 1e-3);
    smc_metrics_clear(&a);
    smc_metrics_clear(&b);
}

/* Maxwell branch after a strain step d_eps at fixed temperature: the residual
 * q' = E_v eps' - q/tau integrated by backward Euler relaxes as
 * E_v d_eps exp(-t/tau); error at t = 2 tau falls at order 1 (0.8 to 1.2). */
Test(effects, viscoelastic_step_relaxation_is_exponential)
{
    const double Ev = 200, tau = 5, deps = 0.01, tend = 2 * tau;
    double err[3];
    for (int k = 0; k < 3; k++) {
        int n = 100 << k;
        double h = tend / n, q = Ev * deps; /* the step: q jumps with eps */
        for (int i = 0; i < n; i++) {
            /* residual linear in q_dot: r(q_dot) = q_dot + q_new/tau with q_new = q + h q_dot */
            double r0 = smc_smp_visco_residual(Ev, tau, q, 0, 0), r1 = smc_smp_visco_residual(Ev, tau, q + h, 1, 0);
            double qd = -r0 / (r1 - r0);
            q += h * qd;
        }
        err[k] = fabs(q - Ev * deps * exp(-tend / tau));
    }
    double o1 = log(err[0] / err[1]) / log(2), o2 = log(err[1] / err[2]) / log(2);
    cr_log_info("step relaxation at t = 2 tau: errors %.3e, %.3e, %.3e MPa; orders %.2f, %.2f", err[0], err[1], err[2], o1, o2);
    cr_expect(err[2] < 1e-3 * Ev * deps);
    cr_expect(o1 > 0.8 && o1 < 1.2 && o2 > 0.8 && o2 < 1.2);
}

/* The overstress's absolute tolerance is a strain's (solver.atol times the
 * branch modulus): a 3-cycle viscoelastic run of the coarse self-accommodated
 * strip (400 MPa, tau 5 s, 30 s + 30 s) takes fewer than 1.2 times the
 * elastic run's steps and 1.5 times its error-test failures (measured 1,982
 * against 1,875 and 166 against 151; 10,146 and 8,215 with 1e-8 MPa), and its
 * hot and settled deflections stay within 1e-4 and 5e-4 mm of a run at rtol
 * 1e-9 (measured 8e-6 and 1.1e-4 mm). */
Test(effects, viscoelastic_overstress_tolerance_is_a_strains, .timeout = 60)
{
    smc_params p = load("configs/paper-self-accommodated.ini");
    p.section.sma_cells = 8;
    p.section.smp_thickness_cells = 12;
    p.output.samples_per_cycle = 120;
    p.protocol.heat_time_s = p.protocol.cool_time_s = 30;
    p.protocol.cycles = 3;
    smc_solver_stats el, ve, fine;
    smc_metrics a = run_metrics_stats(&p, &el);
    p.effects.viscoelastic = 1;
    p.effects.visco_modulus_MPa = 400;
    p.effects.visco_tau_s = 5;
    smc_metrics b = run_metrics_stats(&p, &ve);
    smc_params q = p;
    q.solver.rtol = 1e-9;
    q.solver.atol = 1e-11;
    smc_metrics c = run_metrics_stats(&q, &fine);
    cr_log_info("steps: elastic %ld, viscoelastic %ld (%ld error-test failures), at rtol 1e-9 %ld; max %.6f / %.6f mm, "
                "settled %.6f / %.6f mm", el.steps, ve.steps, ve.err_fails, fine.steps, b.max_deflection_mm,
                c.max_deflection_mm, b.settled_deflection_mm, c.settled_deflection_mm);
    cr_expect(ve.steps < 1.2 * el.steps);
    cr_expect(ve.err_fails < 1.5 * el.err_fails);
    cr_expect(fabs(b.max_deflection_mm - c.max_deflection_mm) < 1e-4);
    cr_expect(fabs(b.settled_deflection_mm - c.settled_deflection_mm) < 5e-4);
    smc_metrics_clear(&a);
    smc_metrics_clear(&b);
    smc_metrics_clear(&c);
}

/* WLF shift: a_T(T_g) = 1 and a_T(T_g + 10 K) = 10^(-C1 10/(C2 + 10)) (1e-12). */
Test(effects, wlf_shift_factor_at_two_temperatures)
{
    double C1 = 17.44, C2 = 51.6, Tg = 44.59;
    cr_expect(fabs(smc_smp_visco_shift(C1, C2, Tg, Tg) - 1) < 1e-12);
    cr_expect(fabs(smc_smp_visco_shift(C1, C2, Tg + 10, Tg) / pow(10, -C1 * 10 / (C2 + 10)) - 1) < 1e-12);
}

static void section_cycle(const smc_params *p, double dT, double *dmax, double *dend);

/* Rate dependence: a 6 s + 6 s cycle and a 60 s + 60 s cycle agree without
 * the Maxwell branch (1e-3 mm) and settle at VISCO_SETTLED_60_MM /
 * VISCO_SETTLED_6_MM with it (docs/verification.md 14.61 / 15.11 mm), asserted to
 * VISCO_TOL_MM (it was only a difference above 0.1 mm), the runs with the
 * branch at rtol 1e-7 / atol 1e-9 (why: below).  Independent reference:
 * section_cycle with a Maxwell branch in each SMP fibre updated by its exact
 * exponential over each step (strain linear in time, tau at the step's mid
 * temperature): 14.612572 / 15.110154 mm at dT = 0.01 degC (SMC_TEST_DT sets
 * it), asserted to the same 1.3e-3 mm.  On the shipped sections (2 + 4 gauss
 * cells) at rtol 1e-9 the model is 14.612566 / 15.110152 mm, -5.7e-6 /
 * -2.6e-6 mm off the reference; at the default rtol 1e-6 / atol 1e-8 it is
 * 14.614068 / 15.110079 mm, +1.50e-3 / -7.5e-5 mm off, which the figures
 * cannot hold to 10x (open: an integration error, erratic in rtol -- 1e-3 mm at
 * rtol 3e-6 and 1e-6, below 6e-5 mm at 2e-6, 1.5e-6, 1.2e-6, 8e-7, 5e-7;
 * 5e-5 mm at rtol 1e-6 with atol 1e-9; the same runs on 8 or 24 gauss SMP
 * cells, the same answer at rtol 1e-9, are 3e-5 / 6e-5 mm off at the
 * default rtol).  On the 20 + 24 midpoint layers: 14.613606 / 15.112430 mm
 * at the default rtol, -2.9e-6 / +4.5e-5 mm off their reference.  The
 * section itself: 4 / 16 / 64 gauss wire cells give 14.616208 / 14.616468 /
 * 14.616470 and 15.114235 / 15.114555 / 15.114556 mm, so the 2 shipped
 * cells are 3.9e-3 / 4.4e-3 mm off the refined section (20 midpoint layers:
 * 2.9e-3 / 2.2e-3). */
Test(effects, viscoelastic_cycle_depends_on_the_rate, .timeout = 60)
{
    smc_params p = load("configs/paper-self-accommodated.ini");
    double settled[2][2];
    for (int v = 0; v < 2; v++)
        for (int k = 0; k < 2; k++) {
            p.effects.viscoelastic = v;
            p.protocol.heat_time_s = p.protocol.cool_time_s = k ? 6 : 60;
            p.solver.rtol = v ? 1e-7 : 1e-6;
            p.solver.atol = v ? 1e-9 : 1e-8;
            smc_metrics mt = run_metrics(&p);
            settled[v][k] = mt.settled_deflection_mm;
            smc_metrics_clear(&mt);
        }
    cr_log_info("settled deflection, 60 s / 6 s cycles: elastic %.6f / %.6f mm, viscoelastic %.6f / %.6f mm",
                settled[0][0], settled[0][1], settled[1][0], settled[1][1]);
    cr_expect(fabs(settled[0][0] - settled[0][1]) < 1e-3);
    for (int k = 0; k < 2; k++) {
        double rmax, rend;
        smc_params q = p;
        q.effects.viscoelastic = 1;
        q.protocol.heat_time_s = q.protocol.cool_time_s = k ? 6 : 60;
        section_cycle(&q, getenv("SMC_TEST_DT") ? atof(getenv("SMC_TEST_DT")) : 0.01, &rmax, &rend);
        cr_log_info("%s s cycles, section reference with the Maxwell branch: settled %.6f mm (model %+.2e)", k ? "6" : "60",
                    rend, settled[1][k] - rend);
        cr_expect(fabs(settled[1][k] - rend) < VISCO_TOL_MM, "%d: model %.6f vs reference %.6f", k, settled[1][k], rend);
    }
    cr_expect(fabs(settled[1][0] - VISCO_SETTLED_60_MM) < VISCO_TOL_MM, "60 s: %.6f", settled[1][0]);
    cr_expect(fabs(settled[1][1] - VISCO_SETTLED_6_MM) < VISCO_TOL_MM, "6 s: %.6f", settled[1][1]);
}

/* A flat strip lying on the ground under its own weight (free ends, uniform
 * weight and reaction) stays flat through a warm-up to 30 degC (1e-6 mm). */
Test(effects, flat_strip_on_the_ground_stays_flat, .timeout = 60)
{
    smc_params p = load("configs/paper.ini");
    p.beam.supports = SMC_SUPPORT_FREE;
    p.beam.elements = 16;
    p.effects.self_weight = p.effects.ground_contact = 1;
    p.protocol.T_max_C = 30; /* no transformation */
    p.protocol.heat_time_s = p.protocol.cool_time_s = 5;
    smc_error e = {0, ""};
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr;
    cr_assert_eq(smc_model_alloc(&p, &m, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_protocol_alloc(&p, &pr, &e), SMC_OK, "%s", e.msg);
    smc_solve_opts o = {.samples = 40};
    cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
    double dmax = 0;
    for (size_t k = 0; k < tr->n; k++)
        dmax = fmax(dmax, fabs(tr->s[k].deflection_mm));
    cr_log_info("flat strip on the ground: largest deflection %.3e mm", dmax);
    cr_expect(dmax < 1e-6);
    smc_trajectory_free(tr);
    smc_protocol_free(pr);
    smc_model_free(m);
}

/* The paper cycle resting on the ground (free ends, gravity, contact) against
 * the pin-roller model: max GROUND_MAX_MM, settled GROUND_SETTLED_MM (docs/verification.md
 * 17.08 / 12.45 mm; pin-roller without gravity 17.87 / 14.44), measured error
 * 1.2e-7 / 2.44e-4 mm against SMC_TEST_RTOL=2e-9 (1.5e-9 agrees to 1e-7 mm;
 * at 1e-9 the first step fails IDA's error test at t = 0 on this section, on
 * the 20 + 24 midpoint layers at 3e-10), asserted to 2.5e-3 mm (it was only
 * "lower").  On the 20 + 24 midpoint layers 17.076353 / 12.442796 mm, on 64 +
 * 64 17.079972 / 12.450036 mm, on 2 to 64 gauss wire cells 17.080171 /
 * 12.450529-12.450544 mm at rtol 2e-9: the midpoint layers converge to it. */
Test(effects, paper_cycle_on_the_ground_is_lower, .timeout = 120)
{
    smc_params p = load("configs/paper-self-accommodated.ini");
    smc_metrics a = run_metrics(&p);
    p.beam.supports = SMC_SUPPORT_FREE;
    p.beam.elements = 16;
    p.effects.self_weight = p.effects.ground_contact = 1;
    smc_metrics b = run_metrics(&p);
    cr_log_info("pin-roller, no gravity: max %.6f settled %.6f mm; on the ground: max %.6f settled %.6f mm",
                a.max_deflection_mm, a.settled_deflection_mm, b.max_deflection_mm, b.settled_deflection_mm);
    cr_expect(fabs(b.max_deflection_mm - GROUND_MAX_MM) < GROUND_TOL_MM, "max %.6f", b.max_deflection_mm);
    cr_expect(fabs(b.settled_deflection_mm - GROUND_SETTLED_MM) < GROUND_TOL_MM, "settled %.6f", b.settled_deflection_mm);
    smc_metrics_clear(&a);
    smc_metrics_clear(&b);
}

/* Apply "k=v k=v" assignments. */
static void apply_sets(smc_params *p, const char *list)
{
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_apply_sets(p, list, &e), SMC_OK, "%s", e.msg);
}

/* Every effect of `smc effects` runs the paper cycle alone, and together (short
 * 20 s + 20 s cycle; with heat transfer the current is on for 20 s). */
Test(effects, every_effect_runs_alone_and_combined, .timeout = 240)
{
    size_t n;
    const smc_effect_info *t = smc_effect_table(&n);
    char all[2048] = "";
    smc_params base = load("configs/paper-self-accommodated.ini");
    base.protocol.heat_time_s = base.protocol.cool_time_s = 20;
    for (size_t i = 0; i < n; i++) {
        smc_params p = base;
        char set[192];
        /* a distributed load needs SMC_MIN_LOADED_ELEMENTS (ground contact's requires say so) */
        snprintf(set, sizeof set, "%s=%s %s%s", t[i].switch_key, t[i].on_value, t[i].requires,
                 strcmp(t[i].name, "self_weight") ? "" : " beam.elements=16");
        apply_sets(&p, set);
        smc_error e = {0, ""};
        cr_assert_eq(smc_config_finish(&p, &e), SMC_OK, "%s: %s", t[i].name, e.msg);
        smc_metrics mt = run_metrics(&p);
        cr_log_info("%-20s max %.4f settled %.4f mm", t[i].name, mt.max_deflection_mm, mt.settled_deflection_mm);
        smc_metrics_clear(&mt);
        /* combined: everything on, except the stress-free switch (it removes a
         * mechanism rather than adding one) and ground contact (its penalty on
         * 16 elements with heat transfer costs minutes; it is combined with
         * self-weight in its own tests) */
        if (strcmp(t[i].name, "stress_free_temps") && strcmp(t[i].name, "ground_contact")) {
            strncat(all, set, sizeof all - strlen(all) - 2);
            strncat(all, " ", sizeof all - strlen(all) - 1);
        }
    }
    smc_params p = base;
    apply_sets(&p, all);
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_finish(&p, &e), SMC_OK, "combined: %s", e.msg);
    smc_metrics mt = run_metrics(&p);
    cr_log_info("all effects together: max %.6f settled %.6f mm", mt.max_deflection_mm, mt.settled_deflection_mm);
    cr_expect(isfinite(mt.max_deflection_mm) && mt.max_deflection_mm > 0);
    smc_metrics_clear(&mt);
}

/* Independent reference for a temperature cycle of the unloaded pin-roller
 * strip: its curvature is uniform, so the strip is one section.  Here that
 * section is solved quasi-statically, written apart from the beam, the DAE
 * and its events: the temperature steps by dT along room -> T_max -> room,
 * and at each step Newton finds eps0, kappa with N = sum sigma A = 0 and
 * M = -sum z sigma A = 0, every fibre by its material's incremental return
 * map (smc_sma_update_strain, smc_smp_update_strain, tangents from them) from
 * its state at the previous step.  The mid-span deflection of the uniform
 * arc is (1 + eps0)(1 - cos(kappa L/2))/kappa.  Returns the largest and the
 * final deflection (mm). */
static void section_cycle(const smc_params *p, double dT, double *dmax, double *dend)
{
    smc_section *sec;
    smc_error e = {0, ""};
    cr_assert_eq(smc_section_alloc(p, &sec, &e), SMC_OK, "%s", e.msg);
    size_t n = sec->n;
    smc_sma_state *sa = calloc(n, sizeof *sa), *sa1 = calloc(n, sizeof *sa1);
    smc_smp_state *sp = calloc(n, sizeof *sp), *sp1 = calloc(n, sizeof *sp1);
    double *q = calloc(n, sizeof *q), *epsc = calloc(n, sizeof *epsc); /* Maxwell overstress, committed strain */
    const double Ev = p->effects.visco_modulus_MPa;
    const int visco = p->effects.viscoelastic;
    for (size_t i = 0; i < n; i++)
        if (sec->fib[i].material == SMC_MAT_SMA)
            smc_sma_state_init_flat(&p->sma, sec->fib[i].eps_mem_full, &sa[i]);
    double T0 = p->protocol.room_temperature_C, T1 = p->protocol.T_max_C, L = p->geometry.length_mm;
    int nup = (int)lround((T1 - T0) / dT), nstep = 2 * nup;
    double e0 = 0, k = 0, Told = T0, big = 0, d = 0;
    for (int st = 1; st <= nstep; st++) {
        double T = st <= nup ? T0 + (T1 - T0) * st / nup : T1 - (T1 - T0) * (st - nup) / nup;
        /* the Maxwell branch over the step's duration h, tau at its mid
         * temperature (WLF), strain linear in time: the exact update
         * q+ = q e^(-h/tau) + Ev (d eps / h) tau (1 - e^(-h/tau)) */
        double h = (st <= nup ? p->protocol.heat_time_s : p->protocol.cool_time_s) / nup;
        double tau = p->effects.visco_tau_s * smc_smp_visco_shift(p->effects.wlf_C1, p->effects.wlf_C2_K, 0.5 * (T + Told),
                                                                  p->smp.Tg_C);
        double decay = exp(-h / tau), gain = Ev * tau / h * (1 - decay);
        for (int it = 0; it < 50; it++) {
            double N = 0, M = 0, a11 = 0, a12 = 0, a22 = 0;
            for (size_t i = 0; i < n; i++) {
                const smc_fibre *f = &sec->fib[i];
                double eps = e0 - k * f->z_mm, sig, Et;
                if (f->material == SMC_MAT_SMA) {
                    smc_sma_result r;
                    sa1[i] = sa[i];
                    cr_assert_eq(smc_sma_update_strain(&p->sma, &sa1[i], eps, f->eps_mem_full, T, &r, &e), SMC_OK, "%s", e.msg);
                    sig = r.sigma, Et = r.tangent;
                } else {
                    smc_smp_result r;
                    sp1[i] = sp[i];
                    cr_assert_eq(smc_smp_update_strain(&p->smp, &sp1[i], eps, Told, T, &r, &e), SMC_OK, "%s", e.msg);
                    sig = r.sigma, Et = r.tangent;
                    if (visco) {
                        sig += q[i] * decay + gain * (eps - epsc[i]);
                        Et += gain;
                    }
                }
                double A = f->area_mm2, z = f->z_mm;
                N += sig * A;
                M -= z * sig * A;
                a11 += Et * A;
                a12 -= Et * A * z; /* dN/dkappa = -dM/de0 ... both -sum Et A z */
                a22 += Et * A * z * z;
            }
            /* dN/de0 = a11, dN/dk = a12, dM/de0 = a12, dM/dk = a22 */
            double det = a11 * a22 - a12 * a12, de = (-N * a22 + M * a12) / det, dk = (-M * a11 + N * a12) / det;
            e0 += de;
            k += dk;
            if (fabs(dk) < 1e-14 && fabs(de) < 1e-14)
                break;
        }
        for (size_t i = 0; i < n; i++) { /* commit the converged step */
            const smc_fibre *f = &sec->fib[i];
            double eps = e0 - k * f->z_mm;
            if (f->material == SMC_MAT_SMA) {
                smc_sma_result r;
                smc_sma_update_strain(&p->sma, &sa[i], eps, f->eps_mem_full, T, &r, &e);
            } else {
                smc_smp_result r;
                smc_smp_update_strain(&p->smp, &sp[i], eps, Told, T, &r, &e);
                q[i] = q[i] * decay + gain * (eps - epsc[i]);
            }
            epsc[i] = eps;
        }
        Told = T;
        d = fabs(k) > 1e-12 ? (1 + e0) * (1 - cos(0.5 * k * L)) / fabs(k) : 0;
        big = fmax(big, d);
    }
    *dmax = big;
    *dend = d;
    free(sa);
    free(sa1);
    free(sp);
    free(sp1);
    free(q);
    free(epsc);
    smc_section_free(sec);
}

/* SMA minor loop: heating stops inside the reverse band (65 degC): the wire
 * recovers only part of its martensite, the strip bends part way and the
 * cycle completes and settles: max MINOR_MAX_MM, settled MINOR_SETTLED_MM
 * (docs/verification.md 7.16 / 6.51 mm), measured error 3.5e-5 / 1.84e-4 mm, asserted to
 * 1.2e-3 mm (it was a 5-95 % window of the full cycle's max: 0.9-17 mm).
 * Against the independent section reference (section_cycle: return maps,
 * N = M = 0, dT 0.005 degC, converged to 2e-6 mm in dT): 3.6e-5 / 1.85e-4 mm
 * for the minor loop, -2.0e-5 / 1.3e-4 mm for the full cycle, to the same
 * 1.2e-3 mm.  The section itself: 16 gauss wire cells give 7.158428 /
 * 6.503879 mm, 64 + 64 midpoint layers 7.158496 / 6.503934 mm (rtol 1e-9),
 * so the 2 shipped gauss wire cells are +2.4e-3 / +2.1e-3 mm off the refined
 * minor loop (the 20 + 24 midpoint layers, 7.157658 / 6.502868 mm: -8e-4 /
 * -1.1e-3). */
Test(effects, minor_loop_when_heating_stops_before_Af, .timeout = 60)
{
    smc_params p = load("configs/paper-self-accommodated.ini");
    smc_metrics full = run_metrics(&p);
    p.protocol.T_max_C = 65;
    smc_metrics part = run_metrics(&p);
    cr_log_info("heating to 100 degC: max %.6f settled %.6f mm; to 65 degC (minor loop): max %.6f settled %.6f mm",
                full.max_deflection_mm, full.settled_deflection_mm, part.max_deflection_mm, part.settled_deflection_mm);
    double rmax[2], rend[2], fmax_, fend;
    for (int j = 0; j < 2; j++)
        section_cycle(&p, j ? 0.005 : 0.01, &rmax[j], &rend[j]);
    smc_params pf = p;
    pf.protocol.T_max_C = 100;
    section_cycle(&pf, 0.01, &fmax_, &fend);
    cr_log_info("section reference (dT 0.01 / 0.005 degC): max %.6f / %.6f settled %.6f / %.6f mm; model - reference "
                "%.2e / %.2e mm; full cycle: reference %.6f / %.6f mm, model - reference %.2e / %.2e mm", rmax[0], rmax[1],
                rend[0], rend[1], part.max_deflection_mm - rmax[1], part.settled_deflection_mm - rend[1], fmax_, fend,
                full.max_deflection_mm - fmax_, full.settled_deflection_mm - fend);
    cr_expect(fabs(rmax[0] - rmax[1]) < 1e-5 && fabs(rend[0] - rend[1]) < 1e-5, "the reference converged in dT");
    cr_expect(fabs(part.max_deflection_mm - rmax[1]) < MINOR_TOL_MM, "max vs the section reference");
    cr_expect(fabs(part.settled_deflection_mm - rend[1]) < MINOR_TOL_MM, "settled vs the section reference");
    cr_expect(fabs(full.max_deflection_mm - fmax_) < MINOR_TOL_MM, "full cycle max vs the section reference");
    cr_expect(fabs(full.settled_deflection_mm - fend) < MINOR_TOL_MM, "full cycle settled vs the section reference");
    cr_expect(fabs(part.max_deflection_mm - MINOR_MAX_MM) < MINOR_TOL_MM, "max %.6f", part.max_deflection_mm);
    cr_expect(fabs(part.settled_deflection_mm - MINOR_SETTLED_MM) < MINOR_TOL_MM, "settled %.6f", part.settled_deflection_mm);
    smc_metrics_clear(&full);
    smc_metrics_clear(&part);
}

/* Independent reference for ground contact: a heavy strip (weight w per
 * length, EI) on a rigid ground, lifted at its end by a vertical force F
 * with no end moment, lifts off over the length l = 2F/w (moment balance of
 * the lifted part about the lift-off point, where the curvature is 0) and
 * its end rises by delta = w l^4 / (24 EI) in the small-deflection limit
 * (with the lifted end held horizontal instead, F = 2wl/3 and delta =
 * w l^4/(72 EI), the form; the free support leaves the end's slope
 * free).  An elastic strip, E = 1 MPa, l = 30 mm of 80 (delta/l = 0.015),
 * ground stiffness 1e3 N/mm^2 per length.  The smoothed penalty stiffens
 * only to weight / smoothing at its equilibrium sink, a foundation of length
 * (4 EI smoothing / w)^(1/4) (1.0 / 0.58 mm at smoothing 1e-5 / 1e-6 mm, on
 * 320 and 640 elements): measured -4.2e-4 .. -2.4e-4 and -5.7e-4 .. -4.1e-4
 * of delta (the lift-off length from it to 1.4e-4), asserted to 6e-3 (10x).
 * (smoothing 1e-3 mm, the foundation 3.3 mm long: +1.3 %) */
#define LIFT_OFF_TOL 6e-3
static double lift_off_delta(double K, double smooth, int ne, double l, double *want)
{
    smc_params p;
    smc_params_default(&p);
    p.beam.supports = SMC_SUPPORT_FREE;
    p.beam.elements = ne;
    p.effects.self_weight = p.effects.ground_contact = 1;
    p.effects.ground_stiffness_N_per_mm2 = K;
    p.effects.ground_smoothing_mm = smooth;
    smc_model *m;
    smc_error e = {0, ""};
    const double E = 1;
    cr_assert_eq(smc_model_alloc_elastic(&p, E, 24, &m, &e), SMC_OK, "%s", e.msg);
    const smc_section *sec = smc_model_section(m);
    double EI = smc_section_EI(sec, SMC_MAT_ELASTIC, E), w = 0;
    for (size_t i = 0; i < sec->n; i++)
        w += 1e-6 * p.smp.density_g_per_cm3 * p.effects.gravity_m_per_s2 * sec->fib[i].area_mm2;
    smc_beam_loads ld;
    smc_model_get_loads(m, &ld);
    ld.tip_Fy_N = 0.5 * w * l;
    smc_model_set_loads(m, &ld, 1.0);
    double *y = malloc(smc_model_size(m) * sizeof *y);
    smc_model_initial_state(m, y);
    cr_assert_eq(smc_static_solve(m, 50, y, &e), SMC_OK, "%s", e.msg);
    const smc_beam *b = smc_model_beam(m);
    double d = y[smc_beam_node(b, b->ne) + SMC_BEAM_Y] - y[smc_beam_node(b, 0) + SMC_BEAM_Y];
    *want = w * pow(l, 4) / (24 * EI);
    free(y);
    smc_model_free(m);
    return d;
}

Test(effects, ground_contact_lift_off_matches_the_heavy_strip, .timeout = 120)
{
    const double l = 20;
    double want = 0;
    for (int j = 0; j < 2; j++) {
        double sm = j == 0 ? 1e-5 : 1e-6;
        for (int r = 0; r < 2; r++) {
            int ne = 320 << r;
            double d = lift_off_delta(1e3, sm, ne, l, &want), lm = l * pow(d / want, 0.25);
            cr_log_info("lift-off: smoothing %.0e mm, %d elements: end raised %.6f mm, heavy strip %.6f mm (rel %.2e); "
                        "lift-off length (24 EI delta / w)^(1/4) %.5f mm for %.0f", sm, ne, d, want, d / want - 1, lm, l);
            cr_expect(fabs(d / want - 1) < LIFT_OFF_TOL, "smoothing %g, %d elements: rel %.2e", sm, ne, d / want - 1);
        }
    }
}
