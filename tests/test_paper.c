/* The paper's actuator (configs/paper.ini), isothermal 26 -> 100 -> 26 degC:
 * phases of the cycle asserted against the model's own analytic limits, the
 * settled-deflection sensitivity of spec sec. 3, and convergence under 4x
 * refinement of arc length, fibres and tolerances. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>

#include "smc/config.h"
#include "smc/metrics.h"
#include "engine/model.h"
#include "smc/smp.h"
#include "engine/smp_impl.h"
#include "engine/solver.h"

typedef struct run {
    smc_trajectory *tr;
    smc_metrics mt;
    double hot_mm, cold_mm; /* analytic limits from the discrete section */
} run;

static double sagitta(double kappa, double L)
{
    return (1.0 - cos(0.5 * kappa * L)) / kappa;
}

static smc_params paper(void)
{
    smc_params p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load("configs/paper.ini", &p, &e), SMC_OK, "%s", e.msg);
    return p;
}

/* Bending equilibrium of the U-memory wire with a soft SMP: kappa = kappa0 EI_w / (EI_w + EI_p). */
static double limit_mm(const smc_params *p, const smc_section *s, double E_wire, double E_smp)
{
    double eiw = smc_section_EI(s, SMC_MAT_SMA, E_wire), eip = smc_section_EI(s, SMC_MAT_SMP, E_smp);
    return sagitta(eiw / (eiw + eip) / p->sma.shape_set_radius_mm, p->geometry.length_mm);
}

static run simulate(const smc_params *p)
{
    run r = {0};
    smc_error e = {0, ""};
    smc_model *m;
    smc_protocol *pr;
    cr_assert_eq(smc_model_alloc(p, &m, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_protocol_alloc(p, &pr, &e), SMC_OK, "%s", e.msg);
    smc_solve_opts o = {.samples = (size_t)p->output.samples_per_cycle * p->protocol.cycles};
    cr_assert_eq(smc_solve(m, pr, &o, &r.tr, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_metrics_compute(r.tr, pr, p->cycles.periodic_tol_mm, &r.mt, &e), SMC_OK, "%s", e.msg);
    smc_smp_thermo hot;
    smc_smp_thermo_eval(&p->smp, p->protocol.T_max_C, &hot);
    r.hot_mm = limit_mm(p, smc_model_section(m), p->sma.E_A_MPa, hot.C);
    r.cold_mm = limit_mm(p, smc_model_section(m), p->sma.E_M_MPa, p->smp.E_r_MPa);
    smc_protocol_free(pr);
    smc_model_free(m);
    return r;
}

static void release(run *r)
{
    smc_metrics_clear(&r->mt);
    smc_trajectory_free(r->tr);
}

/* Phases (tolerances in the asserts): flat below A_s; monotone rise through
 * the reverse band; the hot equilibrium kappa0 EI_A/(EI_A + EI_r) of the
 * discrete section (to 1e-4) while T stays above M_s + shift; recovery on
 * cooling between M_s and M_f to the settled value. */
Test(paper, cycle_phases_flat_rise_hot_hold_recovery)
{
    smc_params p = paper();
    run r = simulate(&p);
    const smc_trajectory *tr = r.tr;
    double prev = 0, hot = r.hot_mm, dmax = r.mt.max_deflection_mm;
    int heating = 1;
    for (size_t k = 0; k < tr->n; k++) {
        const smc_sample *s = &tr->s[k];
        double T = s->T_C, d = s->deflection_mm;
        if (s->t_s > p.protocol.heat_time_s)
            heating = 0;
        if (heating && T < p.sma.As_C - 0.5)
            cr_expect(fabs(d) < 1e-6, "t = %g s, T = %g: deflection %g before A_s", s->t_s, T, d);
        if (heating)
            cr_expect(d >= prev - 1e-6, "t = %g s: deflection falls while heating (%g < %g)", s->t_s, d, prev);
        if ((heating && T >= 90) || (!heating && T >= p.sma.Ms_C + 10))
            cr_expect(fabs(d - hot) < 1e-4 * hot, "t = %g s, T = %g: %g vs hot equilibrium %g", s->t_s, T, d, hot);
        if (!heating && T <= p.sma.Mf_C - 5)
            cr_expect(fabs(d - r.mt.settled_deflection_mm) < 0.01 * dmax,
                      "t = %g s, T = %g: %g not yet settled at %g", s->t_s, T, d, r.mt.settled_deflection_mm);
        prev = d;
    }
    cr_expect(fabs(dmax - hot) < 1e-4 * hot, "max %g vs hot equilibrium %g", dmax, hot);
    /* spec sec. 5 first estimate 17.87 mm ignores the wire's hole in the SMP and the
     * layer quadrature; our discrete value must stay within 0.5 % of it */
    cr_expect(fabs(hot - 17.87) < 0.005 * 17.87, "hot equilibrium %g vs spec estimate 17.87", hot);
    cr_log_info("paper cycle: max %.4f mm (hot equilibrium %.4f, spec estimate 17.87), settled %.4f mm",
                dmax, hot, r.mt.settled_deflection_mm);
    release(&r);
}

/* Spec sec. 3 "known sensitivity": detwinned martensite on cooling (constant H, or
 * H_cur with sigma_crit = 0) lets the rubbery SMP push the strip nearly flat (< 2 % of
 * max); self-accommodated martensite (sigma_crit above the wire stress) keeps the U and
 * the strip settles at kappa0 EI_M/(EI_M + EI_r) (within 1 %). */
Test(paper, settled_deflection_depends_on_martensite_orientation, .timeout = 60)
{
    smc_params p = paper();
    run c = simulate(&p);
    p.sma.H_model = SMC_H_STRESS;
    p.sma.sigma_crit_MPa = 0;
    run h0 = simulate(&p);
    p.sma.sigma_crit_MPa = 300;
    run hs = simulate(&p);
    cr_log_info("settled deflection: constant H %.4f mm, H_cur sigma_crit 0: %.4f mm, sigma_crit 300 MPa: "
                "%.4f mm (kappa0 EI_M/(EI_M+EI_r): %.4f mm); max %.4f mm",
                c.mt.settled_deflection_mm, h0.mt.settled_deflection_mm, hs.mt.settled_deflection_mm,
                hs.cold_mm, c.mt.max_deflection_mm);
    cr_expect(fabs(c.mt.settled_deflection_mm) < 0.02 * c.mt.max_deflection_mm);
    cr_expect(fabs(h0.mt.settled_deflection_mm) < 0.02 * h0.mt.max_deflection_mm);
    cr_expect(fabs(hs.mt.settled_deflection_mm - hs.cold_mm) < 0.01 * hs.cold_mm);
    release(&c);
    release(&h0);
    release(&hs);
}

/* Default settings vs 4x finer arc length, fibres and tolerances: max and settled
 * deflection within 1 % (settled measured against max where it is ~0). */
static void converged(smc_params p)
{
    run a = simulate(&p);
    p.beam.elements *= 4;
    p.section.sma_cells *= 4;
    p.section.smp_thickness_cells *= 4;
    p.solver.rtol /= 4;
    p.solver.atol /= 4;
    run b = simulate(&p);
    double ref = b.mt.max_deflection_mm;
    cr_log_info("convergence: max %.5f vs %.5f mm, settled %.5f vs %.5f mm", a.mt.max_deflection_mm,
                ref, a.mt.settled_deflection_mm, b.mt.settled_deflection_mm);
    cr_expect(fabs(a.mt.max_deflection_mm - ref) < 0.01 * ref);
    cr_expect(fabs(a.mt.settled_deflection_mm - b.mt.settled_deflection_mm) <
              0.01 * fmax(fabs(b.mt.settled_deflection_mm), 0.01 * ref) + 1e-9);
    release(&a);
    release(&b);
}

Test(paper, max_and_settled_converge_under_4x_refinement, .timeout = 120)
{
    converged(paper());
}

Test(paper, self_accommodated_variant_converges_under_4x_refinement, .timeout = 120)
{
    smc_params p = paper();
    p.sma.H_model = SMC_H_STRESS;
    p.sma.sigma_crit_MPa = 300;
    converged(p);
}

/* Every SMA switch completes the paper cycle and reaches the same hot
 * equilibrium (1e-3 relative): the austenite state does not depend on them. */
Test(paper, every_sma_switch_completes_the_cycle, .timeout = 60)
{
    smc_params base = paper(), p;
    for (int k = 0; k < 4; k++) {
        p = base;
        if (k == 0)
            p.sma.memory = SMC_MEMORY_COMSOL_RAMP;
        if (k == 1)
            p.sma.reverse_shift = SMC_REVERSE_ABS;
        if (k == 2)
            p.sma.stress_dependent_temps = 0;
        if (k == 3)
            p.protocol.cycles = 3;
        run r = simulate(&p);
        cr_log_info("switch %d: max %.4f mm, settled %.4f mm, hot equilibrium %.4f mm", k,
                    r.mt.max_deflection_mm, r.mt.settled_deflection_mm, r.hot_mm);
        cr_expect(fabs(r.mt.max_deflection_mm - r.hot_mm) < 1e-3 * r.hot_mm, "switch %d", k);
        release(&r);
    }
}

/* Five cycles, self-accommodated martensite: every cycle reaches the hot
 * equilibrium (1e-3 relative; a sampling defect once showed 19.87 mm in cycle 4)
 * and settles at the same deflection, so the study is periodic from cycle 1
 * (stroke changes < cycles.periodic_tol_mm = 0.01 mm). */
Test(paper, five_cycles_repeat_and_are_periodic, .timeout = 60)
{
    smc_params p = paper();
    p.sma.H_model = SMC_H_STRESS;
    p.sma.sigma_crit_MPa = 300;
    p.protocol.cycles = 5;
    run r = simulate(&p);
    for (int c = 0; c < 5; c++) {
        cr_log_info("cycle %d: max %.5f, settled %.5f, stroke %.5f mm", c + 1, r.mt.cycle_max_mm[c],
                    r.mt.cycle_settled_mm[c], r.mt.cycle_stroke_mm[c]);
        cr_expect(fabs(r.mt.cycle_max_mm[c] - r.hot_mm) < 1e-3 * r.hot_mm, "cycle %d max", c + 1);
        cr_expect(fabs(r.mt.cycle_settled_mm[c] - r.mt.cycle_settled_mm[0]) < 0.01, "cycle %d settled", c + 1);
    }
    cr_expect_eq(r.mt.periodic_from_cycle, 1);
    cr_expect(fabs(r.mt.limit_stroke_mm - r.mt.cycle_stroke_mm[4]) < 1e-12);
    release(&r);
}

/* Accuracy per fibre (section.layer_rule = gauss): the paper cycle on 2 wire
 * and 4 SMP cells (4 + 8 fibres) at the paper's tolerances against 32 + 32
 * cells (64 + 64 fibres) at rtol 1e-10: hot and settled deflection within
 * 1e-5 mm (measured < 1e-6 and 3.3e-6 mm: 3x the larger; the issue asked
 * for 1e-3 mm); the midpoint rule on 20 + 24
 * cells (the registry's default) is logged beside it (measured 1.8e-3 mm off
 * in the hot deflection). */
Test(paper, gauss_layers_reach_the_refined_cycle_on_few_cells, .timeout = 120)
{
    smc_params p = paper(), q = p, mid = p;
    mid.section.layer_rule = SMC_LAYER_MIDPOINT;
    mid.section.sma_cells = 20;
    mid.section.smp_thickness_cells = 24;
    run def = simulate(&mid);
    p.section.layer_rule = q.section.layer_rule = SMC_LAYER_GAUSS;
    p.section.sma_cells = 2;
    p.section.smp_thickness_cells = 4;
    q.section.sma_cells = q.section.smp_thickness_cells = 32;
    q.solver.rtol = 1e-10;
    q.solver.atol = 1e-12;
    run few = simulate(&p), ref = simulate(&q);
    double dh = fabs(few.mt.max_deflection_mm - ref.mt.max_deflection_mm);
    double ds = fabs(few.mt.settled_deflection_mm - ref.mt.settled_deflection_mm);
    cr_log_info("gauss 2 + 4 cells: hot %.6f mm, settled %.3e mm; reference %.6f / %.3e mm; midpoint 20 + 24 %.6f mm "
                "(%.2e off)", few.mt.max_deflection_mm, few.mt.settled_deflection_mm, ref.mt.max_deflection_mm,
                ref.mt.settled_deflection_mm, def.mt.max_deflection_mm,
                fabs(def.mt.max_deflection_mm - ref.mt.max_deflection_mm));
    cr_expect_lt(dh, 1e-5, "hot deflection %.3e mm off", dh);
    cr_expect_lt(ds, 1e-5, "settled deflection %.3e mm off", ds);
    release(&def);
    release(&few);
    release(&ref);
}

/* The whole curve, not only its end states: in the forward band the fibres
 * across the wire are not uniform, and 2 gauss wire cells put a sample of
 * the paper cycle 0.217 mm off 32 wire + 32 SMP cells (at 85 s; RMS 0.026
 * mm), 4 cells 0.065, 8 cells 0.0082 mm (measured with sma.sign_rule =
 * regulating; 0.060 / 0.0082 with smooth): about second order (3.3x, then
 * 8x).  Held: the 2-cell error stays under 0.25 mm (what the configs'
 * comments and docs/performance.md say), each doubling from 2 to 8 cells
 * cuts it by at least 3x (order > 1.5), and 8 cells are within 0.01 mm. */
Test(paper, gauss_wire_cells_converge_mid_band, .timeout = 120)
{
    const int cells[4] = {2, 4, 8, 32};
    run r[4];
    for (int k = 0; k < 4; k++) {
        smc_params p = paper();
        p.section.sma_cells = cells[k];
        p.section.smp_thickness_cells = k == 3 ? 32 : p.section.smp_thickness_cells;
        r[k] = simulate(&p);
    }
    double err[3] = {0, 0, 0};
    for (int k = 0; k < 3; k++) {
        cr_assert_eq(r[k].tr->n, r[3].tr->n);
        for (size_t i = 0; i < r[3].tr->n; i++)
            err[k] = fmax(err[k], fabs(r[k].tr->s[i].deflection_mm - r[3].tr->s[i].deflection_mm));
    }
    cr_log_info("largest sample difference from 32 + 32 cells: 2 cells %.4f mm, 4 cells %.4f mm, 8 cells %.4f mm",
                err[0], err[1], err[2]);
    cr_expect_lt(err[0], 0.25, "2 wire cells %.4f mm off mid-band", err[0]);
    cr_expect_gt(err[0] / err[1], 3.0, "2 -> 4 cells: %.4f -> %.4f mm", err[0], err[1]);
    cr_expect_gt(err[1] / err[2], 3.0, "4 -> 8 cells: %.4f -> %.4f mm", err[1], err[2]);
    cr_expect_lt(err[2], 0.01, "8 wire cells %.4f mm off mid-band", err[2]);
    for (int k = 0; k < 4; k++)
        release(&r[k]);
}

/* sma.kinetics (issue 22): the paper cycle with each law.  The law only changes
 * the path through the bands, not the end states, so the hot equilibrium
 * (max deflection at 100 C) is the same for all three: brinson, whose reverse
 * band ends at A_f like lagoudas's, to 1e-6 relative of lagoudas (measured
 * 8.2e-8: IDA's tolerances); tanaka, whose exponential leaves
 * xi = exp(-ln(100) (T_max - A_s)/(A_f - A_s)) = 1.2e-5 martensite at 100 C
 * and with it that share of the stored transformation strain, to 3e-5
 * relative (measured 1.19e-5, the predicted share), and both within the 1e-3 of the discrete
 * section's analytic limit that the other switches meet.  Settled deflections
 * are reported for the detwinned (constant H) and the self-accommodated
 * (sigma_crit 300 MPa) martensite; the latter must settle at the analytic cold
 * limit within 1 % for every law, as lagoudas does. */
Test(paper, every_kinetics_law_reaches_the_same_hot_equilibrium_issue22, .timeout = 120)
{
    static const char *name[3] = {"lagoudas", "brinson", "tanaka"};
    double hot[3], settled[3], settled_sa[3], cold_sa = 0, limit = 0;
    for (int k = 0; k < 3; k++) {
        smc_params p = paper();
        p.sma.kinetics = k;
        run r = simulate(&p);
        p.sma.H_model = SMC_H_STRESS;
        p.sma.sigma_crit_MPa = 300;
        run s = simulate(&p);
        hot[k] = r.mt.max_deflection_mm;
        settled[k] = r.mt.settled_deflection_mm;
        settled_sa[k] = s.mt.settled_deflection_mm;
        cold_sa = s.cold_mm;
        limit = r.hot_mm;
        cr_log_info("kinetics %s: max %.6f mm (analytic hot limit %.6f), settled %.4f mm; self-accommodated: max "
                    "%.6f mm, settled %.4f mm (cold limit %.4f)", name[k], hot[k], r.hot_mm, settled[k],
                    s.mt.max_deflection_mm, settled_sa[k], s.cold_mm);
        cr_expect(fabs(hot[k] - r.hot_mm) < 1e-3 * r.hot_mm, "%s: hot equilibrium %g vs limit %g", name[k], hot[k],
                  r.hot_mm);
        cr_expect(fabs(settled_sa[k] - cold_sa) < 0.01 * cold_sa, "%s: self-accommodated settled %g vs %g", name[k],
                  settled_sa[k], cold_sa);
        release(&r);
        release(&s);
    }
    double db = fabs(hot[1] - hot[0]) / hot[0], dt = fabs(hot[2] - hot[0]) / hot[0];
    cr_log_info("hot equilibrium vs lagoudas: brinson %.3g, tanaka %.3g relative (limit %.6f mm)", db, dt, limit);
    cr_expect(db < 1e-6, "brinson hot equilibrium off lagoudas by %g relative", db);
    cr_expect(dt < 3e-5, "tanaka hot equilibrium off lagoudas by %g relative", dt);
}
