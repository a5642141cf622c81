/* Independent verification of the SMP fibre law (spec sec. 4, include/smc/smp.h):
 * Bodaghi et al., the paper's Eqs. (P3), (P5), (P7)-(P9) in 1D.
 *
 * Written from the specification, not from src/smp.c.  References are recomputed here:
 *   zeta_g(T) = -[tanh(u T_g - v T) - tanh(u T_g - v T_h)] / [tanh(u T_g - v T_h) - tanh(u T_g - v T_l)]
 *   C_e = 1 / (zeta/E_g + (1 - zeta)/E_r),  sigma = C_e (eps - eps_in)
 *   cooling d eps_in = d zeta sigma/E_r,  heating d eps_in = (d zeta/zeta) eps_in. */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <math.h>
#include <stdio.h>

#include "smc/params.h"
#include "smc/smp.h"
#include "engine/smp_impl.h"

static smc_smp_params smp_defaults(void)
{
    smc_params p;
    smc_params_default(&p);
    return p.smp;
}

/* (P3) unclamped, straight from the formula. */
static double zeta_P3(const smc_smp_params *m, double T)
{
    double a = m->u_per_C * m->Tg_C;
    return -(tanh(a - m->v_per_C * T) - tanh(a - m->v_per_C * m->Th_C)) /
           (tanh(a - m->v_per_C * m->Th_C) - tanh(a - m->v_per_C * m->Tl_C));
}

static void upd_strain(const smc_smp_params *m, smc_smp_state *s, double eps, double T_old, double T,
                       smc_smp_result *out)
{
    smc_error err = {0, ""};
    int rc = smc_smp_update_strain(m, s, eps, T_old, T, out, &err);
    cr_assert_eq(rc, SMC_OK, "smc_smp_update_strain(eps=%g, %g -> %g) failed: %s", eps, T_old, T, err.msg);
}

static void upd_stress(const smc_smp_params *m, smc_smp_state *s, double sigma, double T_old, double T,
                       smc_smp_result *out)
{
    smc_error err = {0, ""};
    int rc = smc_smp_update_stress(m, s, sigma, T_old, T, out, &err);
    cr_assert_eq(rc, SMC_OK, "smc_smp_update_stress(sigma=%g, %g -> %g) failed: %s", sigma, T_old, T, err.msg);
}

/* ---------- glassy fraction ---------- */

/* Spec sec. 4 reference values of (P3) with Table 2 (u 0.1975, v 0.234, T_g 44.59,
 * T_h 119.1, T_l 25.9).  Tolerance 1e-4 (the table's 5 digits); (70) in [0, 1e-5];
 * clamped to [0,1]: zeta(20) = 1, zeta(T >= T_h) = 0 (1e-15). */
Test(smp, zeta_g_matches_spec4_reference_values_P3)
{
    smc_smp_params m = smp_defaults();
    const double T[6] = {25.9, 30.0, 35.0, 40.0, 44.59, 50.0};
    const double z[6] = {1.0, 0.97670, 0.77754, 0.24946, 0.03730, 0.00307};
    for (int k = 0; k < 6; k++) {
        double zz = smc_smp_zeta(&m, T[k]);
        cr_log_info("zeta_g(%g) = %.6f (ref %.5f)", T[k], zz, z[k]);
        cr_expect(fabs(zz - z[k]) <= 1e-4, "zeta_g(%g) = %.6f, reference %.5f", T[k], zz, z[k]);
    }
    double z70 = smc_smp_zeta(&m, 70.0);
    cr_expect(z70 >= 0.0 && z70 <= 1e-5, "zeta_g(70) = %g not in [0, 1e-5]", z70);
    cr_expect(fabs(smc_smp_zeta(&m, 20.0) - 1.0) <= 1e-15, "zeta_g(20) = %.17g, clamp to 1", smc_smp_zeta(&m, 20.0));
    const double hot[3] = {119.1, 125.0, 200.0};
    for (int k = 0; k < 3; k++) {
        double zh = smc_smp_zeta(&m, hot[k]);
        cr_expect(zh >= 0.0 && zh <= 1e-15, "zeta_g(%g) = %g, clamp to 0", hot[k], zh);
    }
}

/* Where zeta_g = 1/2.  Spec sec. 4 says "zeta_g = 0.5 at T = u T_g / v = 37.6 C"; that is
 * only approximate: at u T_g / v the first tanh vanishes and (P3) gives
 * tanh(u T_g - v T_h) / (tanh(u T_g - v T_h) - tanh(u T_g - v T_l)) = 0.502060, because
 * tanh(u T_g - v T_l) = tanh(2.746) = 0.9918, not 1.  So: zeta_g(u T_g / v) equals that
 * closed form to 1e-6 and is 0.5 to 3e-3 (the spec's rounding); the exact half point
 * (bisection on the library's zeta) is 37.6523 C, within 1e-3 C of the bisection on (P3). */
Test(smp, zeta_g_half_point_near_uTg_over_v_P3)
{
    smc_smp_params m = smp_defaults();
    double a = m.u_per_C * m.Tg_C, Tm = a / m.v_per_C;
    double closed = tanh(a - m.v_per_C * m.Th_C) / (tanh(a - m.v_per_C * m.Th_C) - tanh(a - m.v_per_C * m.Tl_C));
    double zm = smc_smp_zeta(&m, Tm);
    cr_log_info("u T_g / v = %.5f C: zeta_g = %.7f (closed form %.7f)", Tm, zm, closed);
    cr_expect(fabs(zm - closed) <= 1e-6, "zeta_g(u Tg/v) = %.7f vs closed form %.7f", zm, closed);
    cr_expect(fabs(zm - 0.5) <= 3e-3, "zeta_g(u Tg/v) = %.7f, not ~0.5", zm);
    double lo = 30, hi = 45, lr = 30, hr = 45;
    for (int i = 0; i < 60; i++) {
        double c = 0.5 * (lo + hi), cr = 0.5 * (lr + hr);
        if (smc_smp_zeta(&m, c) > 0.5) lo = c; else hi = c;
        if (zeta_P3(&m, cr) > 0.5) lr = cr; else hr = cr;
    }
    cr_log_info("zeta_g = 0.5 at T = %.5f C (P3 bisection %.5f)", lo, lr);
    cr_expect(fabs(lo - lr) <= 1e-3, "half point %.5f vs (P3) %.5f", lo, lr);
}

/* d zeta_g/dT matches a central difference of smc_smp_zeta (h = 1e-4 C; truncation ~1e-11,
 * round-off ~1e-12; tolerance 1e-8 against a peak slope of 0.12/C), including the
 * clamped regions (T = 20, 125: derivative 0). */
Test(smp, dzeta_dT_matches_central_difference)
{
    smc_smp_params m = smp_defaults();
    const double T[11] = {20.0, 26.0, 30.0, 35.0, 37.6, 40.0, 44.59, 50.0, 60.0, 80.0, 125.0};
    const double h = 1e-4;
    for (int k = 0; k < 11; k++) {
        double fd = (smc_smp_zeta(&m, T[k] + h) - smc_smp_zeta(&m, T[k] - h)) / (2 * h);
        double d = smc_smp_dzeta_dT(&m, T[k]);
        cr_expect(fabs(d - fd) <= 1e-8, "dzeta/dT(%g) = %.10g, central difference %.10g", T[k], d, fd);
    }
}

/* (P5) Reuss mixture: C_e(1) = E_g, C_e(0) = E_r, C_e(0.5) = 1/(0.5/E_g + 0.5/E_r); rel 1e-12. */
Test(smp, modulus_is_reuss_mixture_P5)
{
    smc_smp_params m = smp_defaults();
    double c1 = smc_smp_modulus(&m, 1.0), c0 = smc_smp_modulus(&m, 0.0), ch = smc_smp_modulus(&m, 0.5);
    double href = 1.0 / (0.5 / m.E_g_MPa + 0.5 / m.E_r_MPa);
    cr_expect(fabs(c1 - m.E_g_MPa) <= 1e-12 * m.E_g_MPa, "C_e(1) = %.15g vs E_g %.15g", c1, m.E_g_MPa);
    cr_expect(fabs(c0 - m.E_r_MPa) <= 1e-12 * m.E_r_MPa, "C_e(0) = %.15g vs E_r %.15g", c0, m.E_r_MPa);
    cr_expect(fabs(ch - href) <= 1e-12 * href, "C_e(0.5) = %.15g vs %.15g", ch, href);
    /* stress at fixed state: sigma = C_e(zeta(T)) (eps - eps_in) */
    smc_smp_state s = {0.01};
    double sg = smc_smp_stress(&m, &s, 0.03, 40.0);
    double sref = 1.0 / (zeta_P3(&m, 40.0) / m.E_g_MPa + (1 - zeta_P3(&m, 40.0)) / m.E_r_MPa) * 0.02;
    cr_expect(fabs(sg - sref) <= 1e-9 * sref, "stress %.12g vs %.12g", sg, sref);
}

/* ---------- shape-memory cycle ---------- */

typedef struct {
    double fixity, recovery, recovery_u, eps_u, eps_final, eps_in_final;
} sm_cycle;

/* Classic cycle: strain eps_m at T_h, cool to T_l at fixed strain in n steps, unload to
 * zero stress at T_l, reheat free to T_h in n steps. */
static sm_cycle sm_run(const smc_smp_params *m, double eps_m, int n)
{
    smc_smp_state s = {0.0};
    smc_smp_result out;
    const double Th = m->Th_C, Tl = m->Tl_C;
    upd_strain(m, &s, eps_m, Th, Th, &out);
    double Told = Th;
    for (int i = 1; i <= n; i++) {
        double T = Th + (Tl - Th) * i / n;
        upd_strain(m, &s, eps_m, Told, T, &out);
        Told = T;
    }
    upd_stress(m, &s, 0.0, Tl, Tl, &out);
    sm_cycle c;
    c.eps_u = out.eps;
    c.fixity = out.eps / eps_m;
    Told = Tl;
    for (int i = 1; i <= n; i++) {
        double T = Tl + (Th - Tl) * i / n;
        upd_stress(m, &s, 0.0, Told, T, &out);
        cr_assert(isfinite(out.eps) && isfinite(s.eps_in), "non-finite at T = %g on reheating", T);
        Told = T;
    }
    c.eps_final = out.eps;
    c.eps_in_final = s.eps_in;
    c.recovery = (eps_m - out.eps) / eps_m;      /* R_r = (eps_m - eps_p) / eps_m */
    c.recovery_u = (c.eps_u - out.eps) / c.eps_u; /* of the fixed strain */
    return c;
}

/* Spec sec. 4: strain 0.05 at T_h, cool to T_l holding the strain (0.1 C steps), unload,
 * reheat free: shape fixity and recovery close to 100 %.  Tolerance: both > 99 %.
 * Measured (this implementation): see the log line, e.g. R_f = 99.902 %, R_r = 100.000 %.
 * Reference: continuous (P7) gives R_f = 1 - r^(1/(1-r)), r = E_r/E_g: 99.90193 %. */
Test(smp, shape_memory_cycle_fixity_and_recovery_above_99pct_spec4)
{
    smc_smp_params m = smp_defaults();
    int n = (int)lround((m.Th_C - m.Tl_C) / 0.1);
    sm_cycle c = sm_run(&m, 0.05, n);
    double r = m.E_r_MPa / m.E_g_MPa, fx = 1.0 - pow(r, 1.0 / (1.0 - r));
    cr_log_info("SMP cycle (0.05 at %.1f C, 0.1 C steps): fixity R_f = %.5f %% (continuum %.5f %%), "
                "recovery R_r = %.5f %% (of fixed strain %.5f %%), residual strain %.3g",
                m.Th_C, 100 * c.fixity, 100 * fx, 100 * c.recovery, 100 * c.recovery_u, c.eps_final);
    cr_expect(c.fixity > 0.99, "fixity %.5f %%", 100 * c.fixity);
    cr_expect(c.recovery > 0.99 && c.recovery_u > 0.99, "recovery %.5f %% / %.5f %%", 100 * c.recovery,
              100 * c.recovery_u);
    cr_expect(fabs(c.fixity - fx) < 1e-5, "fixity %.8f far from the continuum value %.8f", c.fixity, fx);
}

/* Spec sec. 4: heating returns eps_in to 0 as zeta_g -> 0 (|eps_in| < 1e-9 at T_h), and
 * zeta_g = 0 exactly (T above T_h) while heating from eps_in != 0 gives no NaN/Inf in the
 * incremental API (stress and strain control) nor in smc_smp_rates(SMC_SMP_HEATING). */
Test(smp, eps_in_returns_to_zero_and_zeta_zero_is_finite_spec4)
{
    smc_smp_params m = smp_defaults();
    int n = (int)lround((m.Th_C - m.Tl_C) / 0.1);
    sm_cycle c = sm_run(&m, 0.05, n);
    cr_log_info("after free reheating to T_h: eps_in = %.3g, strain %.3g", c.eps_in_final, c.eps_final);
    cr_expect(fabs(c.eps_in_final) < 1e-9, "eps_in = %g at T_h", c.eps_in_final);

    smc_smp_result out;
    /* one step from zeta ~ 1e-15 to exactly 0, then steps at zeta_old = zeta_new = 0 */
    const double path[4][2] = {{110.0, 125.0}, {125.0, 130.0}, {119.1, 119.1}, {130.0, 160.0}};
    for (int k = 0; k < 4; k++) {
        smc_smp_state s = {0.02};
        upd_stress(&m, &s, 0.0, path[k][0], path[k][1], &out);
        cr_expect(isfinite(s.eps_in) && isfinite(out.eps) && isfinite(out.sigma) && isfinite(out.tangent) &&
                      isfinite(out.zeta),
                  "stress control %g -> %g: eps_in %g eps %g tangent %g", path[k][0], path[k][1], s.eps_in, out.eps,
                  out.tangent);
        cr_expect(fabs(s.eps_in) <= 0.02 + 1e-15, "eps_in grew to %g on heating", s.eps_in);
        smc_smp_state s2 = {0.02};
        upd_strain(&m, &s2, 0.03, path[k][0], path[k][1], &out);
        cr_expect(isfinite(s2.eps_in) && isfinite(out.sigma) && isfinite(out.tangent),
                  "strain control %g -> %g: eps_in %g sigma %g tangent %g", path[k][0], path[k][1], s2.eps_in,
                  out.sigma, out.tangent);
        if (k == 0) cr_expect(fabs(s.eps_in) < 1e-9 && fabs(s2.eps_in) < 1e-9, "(P8) zeta -> 0 must clear eps_in: %g %g",
                              s.eps_in, s2.eps_in);
    }
    const double Ts[3] = {119.0, 119.1, 125.0};
    for (int k = 0; k < 3; k++) {
        smc_smp_state s = {0.02}, sd = {0.0};
        double r = NAN;
        double sg = smc_smp_rates(&m, SMC_SMP_HEATING, &s, &sd, 0.03, Ts[k], 1.0, &r);
        cr_expect(isfinite(r) && isfinite(sg), "rates(HEATING) at T = %g (zeta %g): r = %g sigma = %g", Ts[k],
                  smc_smp_zeta(&m, Ts[k]), r, sg);
    }
}

/* Rate form = (P7): heating r = eps_in' - (zeta' T'/zeta) eps_in, cooling
 * r = eps_in' - zeta' T' sigma/E_r, hold r = eps_in'; returned sigma = C_e (eps - eps_in).
 * At T = 40 C (zeta 0.25), rel 1e-10. */
Test(smp, rate_residual_matches_P7)
{
    smc_smp_params m = smp_defaults();
    const double T = 40.0, eps = 0.03;
    smc_smp_state s = {0.01}, sd = {0.0};
    double z = zeta_P3(&m, T), dz = smc_smp_dzeta_dT(&m, T);
    double Ce = 1.0 / (z / m.E_g_MPa + (1 - z) / m.E_r_MPa), sig = Ce * (eps - s.eps_in);
    double r;
    double sg = smc_smp_rates(&m, SMC_SMP_HEATING, &s, &sd, eps, T, 1.0, &r);
    double ref = -(dz * 1.0 / z) * s.eps_in;
    cr_expect(fabs(sg - sig) <= 1e-10 * fabs(sig), "sigma %.12g vs %.12g", sg, sig);
    cr_expect(fabs(r - ref) <= 1e-10 * fabs(ref), "heating r %.12g vs %.12g", r, ref);
    sg = smc_smp_rates(&m, SMC_SMP_COOLING, &s, &sd, eps, T, -1.0, &r);
    ref = -(dz * -1.0) * sig / m.E_r_MPa;
    cr_expect(fabs(r - ref) <= 1e-10 * fabs(ref), "cooling r %.12g vs %.12g", r, ref);
    sd.eps_in = 0.123;
    smc_smp_rates(&m, SMC_SMP_HOLD, &s, &sd, eps, T, 0.0, &r);
    cr_expect(fabs(r - 0.123) <= 1e-12, "hold r %.12g vs eps_in' 0.123", r);
}

/* Fixity converges with the temperature step (0.4, 0.2, 0.1, 0.05 C) at order ~1
 * (backward Euler (P9)).  Error against the continuum value 1 - r^(1/(1-r)) (exact for
 * (P7) at fixed strain from zeta 0 to 1); observed order per halving must lie in
 * [0.8, 1.3].  Orders against the finest step are also reported. */
Test(smp, fixity_converges_first_order_in_temperature_step_P9)
{
    smc_smp_params m = smp_defaults();
    const double hs[4] = {0.4, 0.2, 0.1, 0.05};
    double F[4], r = m.E_r_MPa / m.E_g_MPa, fx = 1.0 - pow(r, 1.0 / (1.0 - r));
    for (int k = 0; k < 4; k++) F[k] = sm_run(&m, 0.05, (int)lround((m.Th_C - m.Tl_C) / hs[k])).fixity;
    char line[512];
    int pos = snprintf(line, sizeof line, "fixity vs dT:");
    for (int k = 0; k < 4; k++) pos += snprintf(line + pos, sizeof line - pos, " %.4g:%.9f", hs[k], F[k]);
    pos += snprintf(line + pos, sizeof line - pos, "; continuum %.9f; orders (vs continuum)", fx);
    for (int k = 0; k + 1 < 4; k++)
        pos += snprintf(line + pos, sizeof line - pos, " %.3f", log2(fabs(F[k] - fx) / fabs(F[k + 1] - fx)));
    pos += snprintf(line + pos, sizeof line - pos, "; orders (vs finest)");
    for (int k = 0; k + 2 < 4; k++)
        pos += snprintf(line + pos, sizeof line - pos, " %.3f", log2(fabs(F[k] - F[3]) / fabs(F[k + 1] - F[3])));
    cr_log_info("%s", line);
    for (int k = 0; k + 1 < 4; k++) {
        double p = log2(fabs(F[k] - fx) / fabs(F[k + 1] - fx));
        cr_expect(p >= 0.8 && p <= 1.3, "observed order %.3f between dT %g and %g (errors %.3g, %.3g)", p, hs[k],
                  hs[k + 1], fabs(F[k] - fx), fabs(F[k + 1] - fx));
    }
}

/* Header: out.tangent is d sigma/d eps of the strain-controlled increment.  Central
 * difference (h = 1e-7) of smc_smp_update_strain from the same start state, on a cooling
 * step (40 -> 39.9 C), a heating step (39.9 -> 40 C) and a hold; rel 1e-6 (sigma is
 * linear in eps within one increment, so only round-off remains). */
Test(smp, tangent_matches_finite_difference_of_update_strain)
{
    smc_smp_params m = smp_defaults();
    const double steps[3][2] = {{40.0, 39.9}, {39.9, 40.0}, {40.0, 40.0}};
    const double eps = 0.03, h = 1e-7;
    for (int k = 0; k < 3; k++) {
        smc_smp_state s0 = {0.01}, s;
        smc_smp_result out, op, om;
        s = s0;
        upd_strain(&m, &s, eps, steps[k][0], steps[k][1], &out);
        s = s0;
        upd_strain(&m, &s, eps + h, steps[k][0], steps[k][1], &op);
        s = s0;
        upd_strain(&m, &s, eps - h, steps[k][0], steps[k][1], &om);
        double fd = (op.sigma - om.sigma) / (2 * h);
        cr_log_info("SMP tangent %g -> %g: %.10g, central difference %.10g", steps[k][0], steps[k][1], out.tangent, fd);
        cr_expect(fabs(out.tangent - fd) <= 1e-6 * fabs(fd), "tangent %g -> %g: %.10g vs FD %.10g", steps[k][0],
                  steps[k][1], out.tangent, fd);
    }
}

/* The glass fraction and its two derivatives as smc_smp_thermo_eval computes
 * them (expm1 forms, the parameter-only parts in smc_smp_glass) against (P3)
 * in sinh/cosh/tanh, over -20 ... 320 degC: 1e-13 relative (measured 9e-16
 * for zeta and d zeta/dT, 2.9e-14 for d ln zeta/dT next to T_h, where 1/tanh y
 * grows); and a glass made for one T_g, refreshed after T_g moves (as the
 * forward sensitivities move it in place), gives the new T_g's values exactly. */
Test(smp, thermo_eval_equals_the_closed_forms_and_follows_Tg)
{
    smc_smp_params m = smp_defaults();
    double worst[3] = {0, 0, 0};
    for (double T = -20; T < 320; T += 0.0137) {
        double a = m.u_per_C * m.Tg_C, v = m.v_per_C, x = a - v * T, y = v * (m.Th_C - T);
        double D = sinh(v * (m.Tl_C - m.Th_C)) / (cosh(a - v * m.Th_C) * cosh(a - v * m.Tl_C));
        double z = -sinh(y) / (cosh(x) * cosh(a - v * m.Th_C) * D), dz = v / (cosh(x) * cosh(x) * D);
        double dl = T <= m.Tl_C || y <= 0 ? 0 : -v / tanh(y) + v * tanh(x);
        smc_smp_thermo th;
        smc_smp_thermo_eval(&m, T, &th);
        if (z > 0 && z < 1) {
            worst[0] = fmax(worst[0], fabs(th.zeta - z) / z);
            worst[1] = fmax(worst[1], fabs(th.dzeta_dT - dz) / fabs(dz));
        }
        if (dl != 0)
            worst[2] = fmax(worst[2], fabs(th.dlogzeta_dT - dl) / fabs(dl));
    }
    cr_log_info("thermo vs closed forms: zeta %.2e, d zeta/dT %.2e, d ln zeta/dT %.2e", worst[0], worst[1], worst[2]);
    for (int k = 0; k < 3; k++)
        cr_expect_lt(worst[k], 1e-13, "quantity %d: %.3e", k, worst[k]);
    smc_smp_glass g;
    smc_smp_glass_init(&m, &g);
    m.Tg_C += 3.0;
    smc_smp_glass_refresh(&m, &g);
    smc_smp_thermo a, b;
    smc_smp_thermo_eval_glass(&m, &g, 50.0, &a);
    smc_smp_thermo_eval(&m, 50.0, &b);
    cr_expect(a.zeta == b.zeta && a.dzeta_dT == b.dzeta_dT && a.dlogzeta_dT == b.dlogzeta_dT,
              "refreshed glass %.17g vs %.17g", a.zeta, b.zeta);
}
