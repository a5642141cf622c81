/* Heat transfer (thermal.model = conduction): energy balance, a bare wire's
 * steady state, 1D transient conduction against the series solution with its
 * grid convergence order, the high-conductivity limit against the isothermal
 * model, and the paper experiment's numbers. */
#include <criterion/criterion.h>
#include <gsl/gsl_linalg.h>
#include <math.h>
#include <stdlib.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#include "smc/config.h"
#include "smc/metrics.h"
#include "engine/model.h"
#include "engine/solver.h"
#include "engine/thermal.h"

static smc_params load(const char *path)
{
    smc_params p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load(path, &p, &e), SMC_OK, "%s", e.msg);
    return p;
}

typedef struct {
    smc_trajectory *tr;
    smc_metrics mt;
} run;

/* The measured errors quoted below are this file's numbers against the same
 * runs with SMC_TEST_RTOL=1e-9 (atol 1e-11) in the environment: the
 * integration error of each figure (what a tolerance of 10x it leaves room
 * for; a change of the physics moves the figures by more). */
static run simulate_rtol(const smc_params *p0, double rtol)
{
    run r = {0};
    smc_error e = {0, ""};
    smc_model *m;
    smc_protocol *pr;
    smc_params pp = *p0, *p = &pp;
    if (rtol <= 0 && getenv("SMC_TEST_RTOL") && *getenv("SMC_TEST_RTOL"))
        rtol = atof(getenv("SMC_TEST_RTOL"));
    if (rtol > 0) {
        pp.solver.rtol = rtol;
        pp.solver.atol = 1e-2 * pp.solver.rtol;
    }
    cr_assert_eq(smc_params_validate(p, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_model_alloc(p, &m, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_protocol_alloc(p, &pr, &e), SMC_OK, "%s", e.msg);
    smc_solve_opts o = {.samples = (size_t)p->output.samples_per_cycle * p->protocol.cycles};
    cr_assert_eq(smc_solve(m, pr, &o, &r.tr, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_metrics_compute(r.tr, pr, p->cycles.periodic_tol_mm, &r.mt, &e), SMC_OK);
    smc_protocol_free(pr);
    smc_model_free(m);
    return r;
}

/* At the config's tolerances, or SMC_TEST_RTOL's. */
static run simulate(const smc_params *p0) { return simulate_rtol(p0, 0); }

static void release(run *r)
{
    smc_metrics_clear(&r->mt);
    smc_trajectory_free(r->tr);
}

/* Integral of Joule + latent - losses equals the change of stored heat, with
 * latent heat on, over heating and cooling: measured defect 1.66e-5 of the
 * Joule energy on the round wire and the shipped 2 gauss wire cells (the
 * trapezoid rule over 3000 samples: 1.67e-5 at rtol 1e-9; 7.1e-6 on the old
 * 20 midpoint wire layers), asserted to 7.1e-5 (4x; it was 1 %). */
Test(thermal, energy_balance_closes, .timeout = 60)
{
    smc_params p = load("configs/paper-experiment.ini");
    p.thermal.latent_heat = 1;
    p.protocol.heat_time_s = 20;
    p.protocol.cool_time_s = 40;
    p.output.samples_per_cycle = 3000;
    run r = simulate(&p);
    const smc_trajectory *tr = r.tr;
    double in = 0, net = 0;
    for (size_t k = 1; k < tr->n; k++) {
        const smc_thermal_sample *a = &tr->s[k - 1].heat, *b = &tr->s[k].heat;
        double dt = tr->s[k].t_s - tr->s[k - 1].t_s;
        /* the current switches at a sample: the interval before it is on throughout */
        double pj = tr->s[k - 1].current_A > 0 && tr->s[k].current_A == 0 ? a->power_W : 0.5 * (a->power_W + b->power_W);
        in += pj * dt;
        net += (pj + 0.5 * (a->latent_W + b->latent_W) - 0.5 * (a->loss_W + b->loss_W)) * dt;
    }
    double dE = tr->s[tr->n - 1].heat.stored_J - tr->s[0].heat.stored_J;
    cr_log_info("energy: Joule %.3f J, stored change %.3f J, Joule + latent - losses %.3f J, defect %.3e of the Joule energy", in,
                dE, net, fabs(dE - net) / in);
    cr_expect(fabs(dE - net) < 7.1e-5 * in, "defect %.3e", fabs(dE - net) / in);
    release(&r);
}

/* Bare wire in air, 1 A for 120 s (time constant ~7 s): T = T_amb + I^2 R'/(h P)
 * with the austenite resistivity, on both electrical and thermal sections
 * (thermal.wire_section): the mechanical square (A = d^2, P = 4 d: 165.863
 * degC) and the round wire (pi d^2/4, pi d: 252.737 degC, I^2 R'/(hP) 16/pi^2
 * times the square's).  Measured difference 3.0e-4 K (square; 4.9e-5 K at
 * rtol 1e-9) and 3.1e-4 K (round), on 2 gauss wire cells; asserted to 6e-3 K
 * (it was 0.5 % of the rise, 0.7 K, on the square alone).  The sample at
 * 120 s is the switch-off: before the step ending there integrated the drive
 * after it (src/engine/protocol.c segment_from), the current was off at its end and
 * the wire 7.5e-3 K too cold. */
#define BARE_WIRE_TOL_K 6e-3
Test(thermal, bare_wire_steady_state_matches_lumped_balance, .timeout = 60)
{
    for (int round = 0; round < 2; round++) {
        smc_params p = load("configs/paper-experiment.ini");
        p.thermal.bare_wire = 1;
        p.thermal.wire_section = round ? SMC_WIRE_SECTION_ROUND : SMC_WIRE_SECTION_MECHANICAL;
        p.sma.wire_shape = SMC_WIRE_SQUARE;
        p.protocol.current_A = 1.0;
        p.protocol.heat_time_s = 120; /* 240 samples over 240 s: one at t = 120 s */
        p.protocol.cool_time_s = 120;
        run r = simulate(&p);
        double d = p.sma.wire_diameter_mm, A = round ? 0.25 * M_PI * d * d : d * d, P = round ? M_PI * d : 4 * d;
        double Rp = 1e-5 * p.thermal.resistivity_A_uohm_cm / A;             /* Ohm/mm */
        double rise = 1.0 * Rp / (1e-3 * p.thermal.h_wire_W_per_m2K * P) * 1e3; /* K: W/mm over W/(mm K) */
        double Tw = 0;
        for (size_t k = 0; k < r.tr->n; k++)
            if (fabs(r.tr->s[k].t_s - 120.0) < 1e-9)
                Tw = r.tr->s[k].heat.T_wire_C;
        double want = p.protocol.room_temperature_C + rise;
        cr_log_info("bare %s wire at 1 A: %.6f degC vs lumped balance %.6f degC (difference %.2e K)",
                    round ? "round" : "square", Tw, want, Tw - want);
        cr_expect(fabs(Tw - want) < BARE_WIRE_TOL_K, "%s: %.6f vs %.6f degC", round ? "round" : "square", Tw, want);
        release(&r);
    }
}

/* ---- 1D slab: implicit (Crank-Nicolson) integration of the network alone ---- */

static double series(double x, double t, double L, double alpha)
{
    double s = 0;
    for (int n = 0; n < 200; n++) {
        double lam = (2 * n + 1) * M_PI / (2 * L);
        s += 4 * (n % 2 ? -1.0 : 1.0) / ((2 * n + 1) * M_PI) * cos(lam * x) * exp(-lam * lam * alpha * t);
    }
    return s;
}

/* Max error at the cell centres of theta = (T - T1)/(T0 - T1) at time t. */
static double slab_error(int nz, double t_end)
{
    smc_params p;
    smc_params_default(&p);
    p.thermal.model = SMC_THERMAL_CONDUCTION;
    p.section.smp_width_cells = 1;
    p.section.smp_thickness_cells = nz;
    p.sma.wire_diameter_mm = 0.01;       /* a negligible wire, decoupled below */
    p.thermal.contact_W_per_m2K = 1e-3;
    p.thermal.h_top_W_per_m2K = 1e9;     /* Dirichlet on the upper face */
    p.thermal.h_bottom_W_per_m2K = 0;    /* insulated lower face */
    p.thermal.h_side_W_per_m2K = 0;
    smc_section *sec;
    smc_thermal *th;
    smc_error e = {0, ""};
    cr_assert_eq(smc_section_alloc(&p, &sec, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_thermal_alloc(&p, sec, &th, &e), SMC_OK, "%s", e.msg);
    size_t n = th->n;
    double T0 = 0, T1 = 1, dt = 1e-3, xi = 1, xid = 0;
    gsl_matrix *A = gsl_matrix_calloc(n, n), *M = gsl_matrix_alloc(n, n);
    gsl_vector *T = gsl_vector_alloc(n), *rhs = gsl_vector_alloc(n), *x = gsl_vector_alloc(n);
    gsl_permutation *perm = gsl_permutation_alloc(n);
    double *F = malloc(n * sizeof *F), *zero = calloc(n, sizeof *zero), *Tv = malloc(n * sizeof *Tv);
    /* the network is linear: F = C T' + K T - g; columns of K by unit probes */
    for (size_t j = 0; j < n; j++) {
        for (size_t i = 0; i < n; i++)
            Tv[i] = i == j ? 1.0 : 0.0;
        smc_thermal_residual(th, 0, 0, Tv, zero, &xi, &xid, F);
        for (size_t i = 0; i < n; i++)
            gsl_matrix_set(A, i, j, F[i]);
    }
    gsl_vector_set_all(T, T0);
    for (size_t i = 0; i < n; i++) /* (C/dt + K/2) T+ = (C/dt - K/2) T + G_amb T1 */
        for (size_t j = 0; j < n; j++)
            gsl_matrix_set(M, i, j, (i == j ? th->C[i] / dt : 0) + 0.5 * gsl_matrix_get(A, i, j));
    int sgn;
    gsl_linalg_LU_decomp(M, perm, &sgn);
    for (int step = 0; step < (int)lround(t_end / dt); step++) {
        for (size_t i = 0; i < n; i++) {
            double kt = 0;
            for (size_t j = 0; j < n; j++)
                kt += gsl_matrix_get(A, i, j) * gsl_vector_get(T, j);
            gsl_vector_set(rhs, i, th->C[i] / dt * gsl_vector_get(T, i) - 0.5 * kt + th->G_amb[i] * T1);
        }
        gsl_linalg_LU_solve(M, perm, rhs, x);
        gsl_vector_memcpy(T, x);
    }
    double L = p.geometry.thickness_mm, alpha = p.thermal.k_smp_W_per_mK / (1e-3 * p.smp.density_g_per_cm3 * p.thermal.cp_smp_J_per_kgK);
    double err = 0;
    for (size_t c = 0; c < th->ncell; c++) {
        double xb = sec->fib[sec->n_sma + c].z_mm + 0.5 * L; /* from the insulated face */
        double theta = (gsl_vector_get(T, c) - T1) / (T0 - T1);
        err = fmax(err, fabs(theta - series(xb, t_end, L, alpha)));
    }
    gsl_matrix_free(A);
    gsl_matrix_free(M);
    gsl_vector_free(T);
    gsl_vector_free(rhs);
    gsl_vector_free(x);
    gsl_permutation_free(perm);
    free(F);
    free(zero);
    free(Tv);
    smc_thermal_free(th);
    smc_section_free(sec);
    return err;
}

/* Slab 2 mm, insulated below, fixed temperature above: the network matches the
 * Fourier series (at t = 5 s, Fo = 0.13) within 2e-3 at 16 cells and converges
 * at order 2 (asserted in [1.7, 2.3]). */
Test(thermal, slab_transient_matches_series_at_order_2, .timeout = 60)
{
    double e8 = slab_error(8, 5.0), e16 = slab_error(16, 5.0), e32 = slab_error(32, 5.0);
    double o1 = log(e8 / e16) / log(2), o2 = log(e16 / e32) / log(2);
    cr_log_info("slab vs series at 5 s: max error %.3e (8 cells), %.3e (16), %.3e (32); orders %.2f, %.2f", e8, e16,
                e32, o1, o2);
    cr_expect(e16 < 2e-3);
    cr_expect(o1 > 1.7 && o1 < 2.3 && o2 > 1.7 && o2 < 2.3);
}

/* Very high conductivity and film coefficients with the ambient following the
 * paper's ramp: the cross-section follows the uniform temperature, and max and
 * settled deflection equal the isothermal model's (17.866 / 14.440 mm).  Both
 * runs at rtol 1e-8 (not SMC_TEST_RTOL: the conduction run fails at t = 60 s
 * at rtol 3e-9 and 1e-9): at the default 1e-6 each settled figure is 1.6e-4 mm
 * off its converged value, which would hide the limit.  Measured differences
 * 4e-9 / 2.6e-6 mm (at rtol 2e-9: 9e-9 / 9e-7 mm); asserted to 1e-7 / 3e-5 mm
 * (10x the larger; it was 1 % of the max, 0.18 mm). */
#define HIGH_K_RTOL 1e-8
#define HIGH_K_TOL_MAX_MM 1e-7
#define HIGH_K_TOL_SETTLED_MM 3e-5
Test(thermal, high_conductivity_limit_is_the_isothermal_model, .timeout = 120)
{
    smc_params iso = load("configs/paper-self-accommodated.ini"), p = iso;
    p.thermal.model = SMC_THERMAL_CONDUCTION;
    p.thermal.k_smp_W_per_mK = 1e3;
    p.thermal.h_top_W_per_m2K = p.thermal.h_bottom_W_per_m2K = p.thermal.h_side_W_per_m2K = 1e7;
    p.thermal.contact_W_per_m2K = 1e9;
    p.section.smp_width_cells = 2;
    run a = simulate_rtol(&iso, HIGH_K_RTOL), b = simulate_rtol(&p, HIGH_K_RTOL);
    cr_log_info("isothermal: max %.9f settled %.9f mm; conduction (k, h -> inf): max %.9f settled %.9f mm "
                "(differences %.2e, %.2e mm)", a.mt.max_deflection_mm, a.mt.settled_deflection_mm, b.mt.max_deflection_mm,
                b.mt.settled_deflection_mm, b.mt.max_deflection_mm - a.mt.max_deflection_mm,
                b.mt.settled_deflection_mm - a.mt.settled_deflection_mm);
    cr_expect(fabs(a.mt.max_deflection_mm - b.mt.max_deflection_mm) < HIGH_K_TOL_MAX_MM);
    cr_expect(fabs(a.mt.settled_deflection_mm - b.mt.settled_deflection_mm) < HIGH_K_TOL_SETTLED_MM);
    release(&a);
    release(&b);
}

/* The paper's explanation of its gap (Sec. 3.2), quantified: when the wire
 * reaches A_f (a second run of the first 2 s sampled every 0.5 ms, linear
 * interpolation; with the 240 default samples, 2.67 s apart, the first sample
 * past it read 2.7 s) the rubbery share of the SMP and the deflection, the
 * rubbery share at the end of heating, and max and settled deflection.  Every
 * figure is asserted to 10x its measured error (the difference to
 * SMC_TEST_RTOL=1e-9 and, for the interpolated ones, to 0.05 ms samples:
 * SMC_TEST_SAMPLES=40020), or a floor of 1e-5 where that is below 1e-6. */
/* The round wire's electrical section (paper-experiment.ini: thermal.wire_section = round),
 * 2 gauss wire cells (section.layer_rule = gauss; on 20 midpoint wire layers
 * they were 0.145493, 17.896254 and 14.497710 mm).
 *                        figure      tolerance  measured error */
#define EXP_T_AF_S        0.620506, 9.1e-4 /* 9.1e-5 s rtol, 2.7e-6 s sampling (0.05 ms) */
#define EXP_RUB_AF        0.0,      1e-5   /* 0: floor */
#define EXP_D_AF_MM       0.144323, 1.4e-4 /* 1.4e-5 mm rtol, 7.3e-7 mm sampling */
#define EXP_RUB_END       1.0,      1e-5   /* 0: floor */
#define EXP_MAX_MM        17.865777, 1e-5  /* 2e-9 mm rtol: floor */
#define EXP_SETTLED_H_MM  0.000145, 1e-5   /* 8.7e-7 mm: floor */
#define EXP_SETTLED_SA_MM 14.439913, 1.1e-3 /* 1.08e-4 mm rtol */
static void expect_figure(const char *what, double got, double want, double tol)
{
    cr_log_info("%-32s %.6f (figure %.6f, tolerance %.1e)", what, got, want, tol);
    cr_expect(fabs(got - want) <= tol, "%s: %.6f vs %.6f (tolerance %.1e)", what, got, want, tol);
}
#define FIGURE(what, got, fig) expect_figure(what, got, fig)

Test(thermal, paper_experiment_softens_only_near_the_wire_at_first, .timeout = 120)
{
    const char *cfg[2] = {"configs/paper-experiment.ini", "configs/paper-self-accommodated.ini"};
    smc_params pe = load(cfg[0]);
    run r = simulate(&pe);
    double rub_af = NAN, t_af = NAN, d_af = NAN, rub_end = NAN;
    for (size_t k = 0; k < r.tr->n; k++)
        if (fabs(r.tr->s[k].t_s - pe.protocol.heat_time_s) < 1e-9)
            rub_end = r.tr->s[k].heat.rubbery_fraction;
    /* the first 2 s again (the same drive until then), sampled every 0.5 ms */
    smc_params early = pe;
    early.protocol.heat_time_s = 2;
    early.protocol.hold_hot_s = early.protocol.hold_cold_s = 0;
    early.protocol.cool_time_s = 0.001;
    early.protocol.cycles = 1;
    early.output.samples_per_cycle = getenv("SMC_TEST_SAMPLES") ? atoi(getenv("SMC_TEST_SAMPLES")) : 4002;
    run re = simulate(&early);
    for (size_t k = 1; k < re.tr->n && isnan(t_af); k++) {
        const smc_sample *a = &re.tr->s[k - 1], *s = &re.tr->s[k];
        if (s->heat.T_wire_C >= pe.sma.Af_C) {
            double f = (pe.sma.Af_C - a->heat.T_wire_C) / (s->heat.T_wire_C - a->heat.T_wire_C);
            t_af = a->t_s + f * (s->t_s - a->t_s);
            rub_af = a->heat.rubbery_fraction + f * (s->heat.rubbery_fraction - a->heat.rubbery_fraction);
            d_af = a->deflection_mm + f * (s->deflection_mm - a->deflection_mm);
        }
    }
    release(&re);
    smc_params sa = pe; /* the same experiment with self-accommodated martensite */
    sa.sma.H_model = SMC_H_STRESS;
    sa.sma.sigma_crit_MPa = 300;
    run rs = simulate(&sa);
    smc_params pis = load(cfg[1]);
    run ri = simulate(&pis);
    cr_log_info("paper experiment: wire at A_f after %.4f s: rubbery SMP %.3f %% of the area, deflection %.4f mm; "
                "end of heating (%.0f s): rubbery %.3f %%", t_af, 100 * rub_af, d_af, pe.protocol.heat_time_s, 100 * rub_end);
    cr_log_info("max / settled deflection: conduction constant H %.5f / %.6f mm, conduction self-accommodated %.5f / %.5f mm, "
                "isothermal self-accommodated %.5f / %.5f mm", r.mt.max_deflection_mm, r.mt.settled_deflection_mm,
                rs.mt.max_deflection_mm, rs.mt.settled_deflection_mm, ri.mt.max_deflection_mm, ri.mt.settled_deflection_mm);
    FIGURE("wire at A_f (s)", t_af, EXP_T_AF_S);
    FIGURE("rubbery share then", rub_af, EXP_RUB_AF);
    FIGURE("deflection then (mm)", d_af, EXP_D_AF_MM);
    FIGURE("rubbery share at 40 s", rub_end, EXP_RUB_END);
    FIGURE("max deflection (mm)", r.mt.max_deflection_mm, EXP_MAX_MM);
    FIGURE("settled, constant H (mm)", r.mt.settled_deflection_mm, EXP_SETTLED_H_MM);
    FIGURE("settled, self-accommodated (mm)", rs.mt.settled_deflection_mm, EXP_SETTLED_SA_MM);
    cr_expect(rub_af < 0.2, "most of the SMP is still glassy when the wire reaches A_f");
    cr_expect(rub_end > rub_af);
    release(&r);
    release(&rs);
    release(&ri);
}

/* Latent heat has the right sign: while the wire forms martensite on cooling
 * (exothermic), it is warmer with latent heat than without; while it turns to
 * austenite on heating (endothermic), cooler. */
Test(thermal, latent_heat_warms_on_cooling_and_cools_on_heating, .timeout = 60)
{
    smc_params p = load("configs/paper-experiment.ini");
    p.output.samples_per_cycle = 6400; /* the reverse band passes in about a second */
    run off = simulate(&p);
    p.thermal.latent_heat = 1;
    run on = simulate(&p);
    double hot = -INFINITY, cold = INFINITY;
    for (size_t k = 0; k < on.tr->n; k++) {
        double d = on.tr->s[k].heat.T_wire_C - off.tr->s[k].heat.T_wire_C, xi = off.tr->s[k].xi_mean;
        if (xi > 0.2 && xi < 0.8 && on.tr->s[k].current_A == 0)
            hot = fmax(hot, d);
        if (xi > 0.2 && xi < 0.8 && on.tr->s[k].current_A > 0)
            cold = fmin(cold, d);
    }
    cr_log_info("latent heat: wire up to %.3f K warmer during forward, %.3f K cooler during reverse transformation", hot, -cold);
    cr_expect(hot > 0.1 && cold < -0.1);
    release(&off);
    release(&on);
}

/* Lowest martensite fraction of any SMA fibre (every element) at the samples. */
static void lowest_xi(void *user, const smc_model *m, double t, const double *y, const double *yp)
{
    (void)t;
    (void)yp;
    const smc_section *s = smc_model_section(m);
    const smc_beam *b = smc_model_beam(m);
    double *lo = user;
    for (int e = 0; e < b->ne; e++)
        for (size_t i = 0; i < s->n_sma; i++)
            *lo = fmin(*lo, y[smc_beam_sec(b, e) + 1 + s->fib[i].state]);
}

/* The paper experiment (2.2 A, heat transfer) on 2 and 4 gauss wire cells
 * (section.layer_rule = gauss) against 16 at rtol 1e-8: xi of every fibre
 * stays >= -1e-6 at every sample, the hot deflection within 1e-3 mm (measured
 * 3e-9 mm).  Before fibres had to turn between the branches through the
 * elastic state (src/engine/model_modes.c decide_sma), a fibre that left the reverse band
 * at A_f with xi = 0.025 went forward with xi' < 0: xi -0.078 (2 cells) and
 * -0.062 with a 27.56 mm hot deflection (4 cells).  20 midpoint wire layers
 * (the registry's) are logged beside (measured 0.030 mm off). */
Test(thermal, gauss_wire_cells_keep_xi_in_range_in_the_paper_experiment, .timeout = 120)
{
    smc_params p = load("configs/paper-experiment.ini"), ref = p, mid = p;
    mid.section.layer_rule = SMC_LAYER_MIDPOINT;
    mid.section.sma_cells = 20;
    ref.section.layer_rule = SMC_LAYER_GAUSS;
    ref.section.sma_cells = 16;
    ref.solver.rtol = 1e-8;
    ref.solver.atol = 1e-10;
    run r = simulate(&ref), d = simulate(&mid);
    double hot = r.mt.max_deflection_mm;
    cr_log_info("experiment: reference (16 gauss wire cells, rtol 1e-8) hot %.6f mm; 20 midpoint layers %.6f mm", hot,
                d.mt.max_deflection_mm);
    release(&r);
    release(&d);
    const int cells[2] = {2, 4};
    for (int k = 0; k < 2; k++) {
        smc_params q = p;
        q.section.layer_rule = SMC_LAYER_GAUSS;
        q.section.sma_cells = cells[k];
        smc_error e = {0, ""};
        smc_model *m;
        smc_protocol *pr;
        smc_trajectory *tr;
        smc_metrics mt;
        double lo = 1;
        cr_assert_eq(smc_model_alloc(&q, &m, &e), SMC_OK, "%s", e.msg);
        cr_assert_eq(smc_protocol_alloc(&q, &pr, &e), SMC_OK, "%s", e.msg);
        smc_solve_opts o = {.samples = (size_t)q.output.samples_per_cycle * q.protocol.cycles,
                            .on_sample = lowest_xi, .progress_user = &lo};
        cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
        cr_assert_eq(smc_metrics_compute(tr, pr, q.cycles.periodic_tol_mm, &mt, &e), SMC_OK);
        cr_log_info("%d gauss wire cells: hot %.6f mm (%.2e off), lowest xi %.3e", cells[k], mt.max_deflection_mm,
                    fabs(mt.max_deflection_mm - hot), lo);
        cr_expect_geq(lo, -1e-6, "%d cells: xi %.3e", cells[k], lo);
        cr_expect_lt(fabs(mt.max_deflection_mm - hot), 1e-3, "%d cells: hot %.6f vs %.6f mm", cells[k],
                     mt.max_deflection_mm, hot);
        smc_metrics_clear(&mt);
        smc_trajectory_free(tr);
        smc_protocol_free(pr);
        smc_model_free(m);
    }
}
