/* Independent verification of the SMA fibre law (spec sec. 3, include/smc/sma.h).
 *
 * Written from the specification, not from src/sma.c.  Every reference value is
 * recomputed here from the paper's parameters (Table 2) and the documented law:
 *   strain split  eps = eps_mem + S(xi) sigma + eps_t,  S(xi) = 1/E_A + xi (1/E_M - 1/E_A)
 *   surfaces      forward  T - |sigma|/C_M = M_s + (M_f - M_s)(1 + xi^n1 - (1-xi)^n2)/2
 *                 reverse  T - |sigma|/C_A = A_f + (A_s - A_f)(1 + xi^n3 - (1-xi)^n4)/2
 *   flow          forward d eps_t = H_cur sgn(sigma) d xi, reverse d eps_t = eps_t/xi d xi.
 * Material-point tests use eps_mem_full = 0 unless stated.  Each test states its
 * tolerance and why. */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <math.h>
#include <stdio.h>

#include "smc/params.h"
#include "smc/sma.h"
#include "engine/sma_impl.h"

/* ---------- helpers (independent re-statements of the spec) ---------- */

static smc_sma_params sma_defaults(void)
{
    smc_params p;
    smc_params_default(&p);
    return p.sma;
}

static double S_ref(const smc_sma_params *a, double xi)
{
    return 1.0 / a->E_A_MPa + xi * (1.0 / a->E_M_MPa - 1.0 / a->E_A_MPa);
}

/* Lagoudas 2012 smooth-hardening surfaces of the header, at zero stress. */
static double surf_fwd_ref(const smc_sma_params *a, double xi)
{
    return a->Ms_C + (a->Mf_C - a->Ms_C) * (1.0 + pow(xi, a->n1) - pow(1.0 - xi, a->n2)) / 2.0;
}

static double surf_rev_ref(const smc_sma_params *a, double xi)
{
    return a->Af_C + (a->As_C - a->Af_C) * (1.0 + pow(xi, a->n3) - pow(1.0 - xi, a->n4)) / 2.0;
}

/* Largest |d xi / dT| on either branch: 1 / min_xi |dT_surface/dxi| (scan of the formula). */
static double slope_bound(const smc_sma_params *a)
{
    double best = 0.0;
    for (int i = 1; i < 10000; i++) {
        double xi = i / 10000.0, h = 1e-7;
        double df = fabs(surf_fwd_ref(a, xi + h) - surf_fwd_ref(a, xi - h)) / (2 * h);
        double dr = fabs(surf_rev_ref(a, xi + h) - surf_rev_ref(a, xi - h)) / (2 * h);
        if (1.0 / df > best) best = 1.0 / df;
        if (1.0 / dr > best) best = 1.0 / dr;
    }
    return best;
}

static double hcur_ref(const smc_sma_params *a, double sigma)
{
    double s = fabs(sigma);
    if (a->H_model == SMC_H_CONSTANT) return a->H;
    if (s <= a->sigma_crit_MPa) return a->H_min;
    return a->H_min + (a->H_sat - a->H_min) * (1.0 - exp(-a->k_t_per_MPa * (s - a->sigma_crit_MPa)));
}

static void upd_stress(const smc_sma_params *a, smc_sma_state *s, double sigma, double T,
                       smc_sma_result *out)
{
    smc_error err = {0, ""};
    int rc = smc_sma_update_stress(a, s, sigma, 0.0, T, out, &err);
    cr_assert_eq(rc, SMC_OK, "smc_sma_update_stress(sigma=%g, T=%g) failed: %s", sigma, T, err.msg);
    cr_assert(isfinite(s->xi) && isfinite(s->eps_t) && isfinite(out->eps),
              "non-finite state at sigma=%g T=%g", sigma, T);
}

static void upd_strain(const smc_sma_params *a, smc_sma_state *s, double eps, double emf, double T,
                       smc_sma_result *out)
{
    smc_error err = {0, ""};
    int rc = smc_sma_update_strain(a, s, eps, emf, T, out, &err);
    cr_assert_eq(rc, SMC_OK, "smc_sma_update_strain(eps=%g, T=%g) failed: %s", eps, T, err.msg);
    cr_assert(isfinite(s->xi) && isfinite(s->eps_t) && isfinite(out->sigma),
              "non-finite state at eps=%g T=%g", eps, T);
}

#define PIN 1e-12 /* xi counts as pinned at 0 or 1 within this */

/* Constant-stress temperature sweep T0 -> T1 with n steps.  Records the first
 * temperature where xi leaves its start value (onset) and the first where it
 * reaches the opposite end (finish). */
typedef struct {
    double T_on, T_fin;
    double xi_end, eps_start, eps_end;
} sweep_info;

static sweep_info sweep(const smc_sma_params *a, smc_sma_state *s, double sigma, double T0,
                        double T1, double dT)
{
    int n = (int)lround(fabs(T1 - T0) / dT);
    double xi0 = s->xi, target = 1.0 - xi0;
    sweep_info si = {NAN, NAN, NAN, NAN, NAN};
    smc_sma_result out;
    upd_stress(a, s, sigma, T0, &out);
    cr_assert(fabs(s->xi - xi0) <= PIN, "sweep must start outside the band (xi %g -> %g at T=%g)",
              xi0, s->xi, T0);
    si.eps_start = out.eps;
    for (int i = 1; i <= n; i++) {
        double T = T0 + (T1 - T0) * i / n;
        upd_stress(a, s, sigma, T, &out);
        if (isnan(si.T_on) && fabs(s->xi - xi0) > PIN) si.T_on = T;
        if (isnan(si.T_fin) && fabs(s->xi - target) <= PIN) si.T_fin = T;
    }
    si.xi_end = s->xi;
    si.eps_end = out.eps;
    return si;
}

/* ---------- stress-free transformation temperatures ---------- */

/* Spec sec. 3 "Must hold": stress-free heating takes xi 1 -> 0 exactly between A_s and A_f.
 * Sweep 0.01 C.  Tolerance: xi pinned (== 1 / == 0 within 1e-12) outside [A_s, A_f];
 * strictly inside (0,1) for A_s + dT < T < A_f - dT; band edges within one step (0.01 C). */
Test(sma, stress_free_heating_transforms_between_As_and_Af_spec3)
{
    smc_sma_params a = sma_defaults();
    smc_sma_state s = {1.0, 0.0};
    smc_sma_result out;
    const double dT = 0.01, T0 = a.As_C - 5.0, T1 = a.Af_C + 5.0;
    int n = (int)lround((T1 - T0) / dT);
    double T_on = NAN, T_fin = NAN, xi_prev = 1.0;
    for (int i = 0; i <= n; i++) {
        double T = T0 + (T1 - T0) * i / n;
        upd_stress(&a, &s, 0.0, T, &out);
        if (T <= a.As_C - 1e-9)
            cr_assert(fabs(s.xi - 1.0) <= PIN, "xi = %.15g at T = %.4f <= A_s = %g", s.xi, T, a.As_C);
        if (T >= a.Af_C + 1e-9)
            cr_assert(s.xi <= PIN, "xi = %.15g at T = %.4f >= A_f = %g", s.xi, T, a.Af_C);
        if (T > a.As_C + dT && T < a.Af_C - dT)
            cr_assert(s.xi > PIN && s.xi < 1.0 - PIN, "xi = %.15g not strictly inside (0,1) at T = %.4f",
                      s.xi, T);
        cr_assert(s.xi <= xi_prev + PIN, "xi increased on heating at T = %.4f", T);
        xi_prev = s.xi;
        if (isnan(T_on) && s.xi < 1.0 - PIN) T_on = T;
        if (isnan(T_fin) && s.xi <= PIN) T_fin = T;
    }
    cr_log_info("stress-free heating: onset %.4f (A_s %.2f), finish %.4f (A_f %.2f)", T_on, a.As_C,
                T_fin, a.Af_C);
    cr_assert(fabs(T_on - a.As_C) <= dT + 1e-9, "reverse onset %.4f vs A_s %g", T_on, a.As_C);
    cr_assert(fabs(T_fin - a.Af_C) <= dT + 1e-9, "reverse finish %.4f vs A_f %g", T_fin, a.Af_C);
}

/* Spec sec. 3: stress-free cooling takes xi 0 -> 1 between M_s and M_f.  Same tolerances. */
Test(sma, stress_free_cooling_transforms_between_Ms_and_Mf_spec3)
{
    smc_sma_params a = sma_defaults();
    smc_sma_state s = {0.0, 0.0};
    smc_sma_result out;
    const double dT = 0.01, T0 = a.Ms_C + 5.0, T1 = a.Mf_C - 5.0;
    int n = (int)lround((T0 - T1) / dT);
    double T_on = NAN, T_fin = NAN, xi_prev = 0.0;
    for (int i = 0; i <= n; i++) {
        double T = T0 + (T1 - T0) * i / n;
        upd_stress(&a, &s, 0.0, T, &out);
        if (T >= a.Ms_C + 1e-9)
            cr_assert(s.xi <= PIN, "xi = %.15g at T = %.4f >= M_s = %g", s.xi, T, a.Ms_C);
        if (T <= a.Mf_C - 1e-9)
            cr_assert(fabs(s.xi - 1.0) <= PIN, "xi = %.15g at T = %.4f <= M_f = %g", s.xi, T, a.Mf_C);
        if (T < a.Ms_C - dT && T > a.Mf_C + dT)
            cr_assert(s.xi > PIN && s.xi < 1.0 - PIN, "xi = %.15g not strictly inside (0,1) at T = %.4f",
                      s.xi, T);
        cr_assert(s.xi >= xi_prev - PIN, "xi decreased on cooling at T = %.4f", T);
        xi_prev = s.xi;
        if (isnan(T_on) && s.xi > PIN) T_on = T;
        if (isnan(T_fin) && s.xi >= 1.0 - PIN) T_fin = T;
    }
    cr_log_info("stress-free cooling: onset %.4f (M_s %.2f), finish %.4f (M_f %.2f)", T_on, a.Ms_C,
                T_fin, a.Mf_C);
    cr_assert(fabs(T_on - a.Ms_C) <= dT + 1e-9, "forward onset %.4f vs M_s %g", T_on, a.Ms_C);
    cr_assert(fabs(T_fin - a.Mf_C) <= dT + 1e-9, "forward finish %.4f vs M_f %g", T_fin, a.Mf_C);
}

/* ---------- stress dependence of the surfaces ---------- */

static void measure_four(const smc_sma_params *a, double sigma, double dT, double t[4])
{
    /* t = {M_s, M_f, A_s, A_f} as detected in sweeps at constant sigma. */
    double sh = fabs(sigma) / a->CM_MPa_per_C;
    smc_sma_state s = {0.0, 0.0};
    /* ranges cover both the shifted and the unshifted band */
    sweep_info c = sweep(a, &s, sigma, a->Ms_C + sh + 5.0, a->Mf_C - 5.0, dT);
    cr_assert(fabs(c.xi_end - 1.0) <= PIN, "cooling at %g MPa did not finish (xi %g)", sigma, c.xi_end);
    sh = fabs(sigma) / a->CA_MPa_per_C;
    sweep_info h = sweep(a, &s, sigma, a->As_C - 5.0, a->Af_C + sh + 5.0, dT);
    cr_assert(h.xi_end <= PIN, "heating at %g MPa did not finish (xi %g)", sigma, h.xi_end);
    t[0] = c.T_on;
    t[1] = c.T_fin;
    t[2] = h.T_on;
    t[3] = h.T_fin;
}

/* Spec sec. 3: at constant sigma = 100 MPa the four temperatures shift by sigma/C
 * (C_A = C_M = 10 MPa/C: +10 C).  Sweep 0.01 C; tolerance one step + 0.01 C = 0.02 C
 * (the regularised |sigma| must be exact for |sigma| >> w, as the header documents). */
Test(sma, transformation_temperatures_shift_by_sigma_over_C_at_100MPa_spec3)
{
    smc_sma_params a = sma_defaults();
    const double dT = 0.01, sig = 100.0, tol = dT + 0.01;
    double t0[4], t1[4];
    measure_four(&a, 0.0, dT, t0);
    measure_four(&a, sig, dT, t1);
    const double ref[4] = {a.Ms_C + sig / a.CM_MPa_per_C, a.Mf_C + sig / a.CM_MPa_per_C,
                           a.As_C + sig / a.CA_MPa_per_C, a.Af_C + sig / a.CA_MPa_per_C};
    const char *nm[4] = {"M_s", "M_f", "A_s", "A_f"};
    cr_log_info("smc_sma_abs(100 MPa) = %.9g", smc_sma_abs(&a, sig));
    for (int k = 0; k < 4; k++) {
        cr_log_info("%s at 100 MPa: detected %.4f, expected %.4f, shift vs 0 MPa sweep %.4f C", nm[k],
                    t1[k], ref[k], t1[k] - t0[k]);
    }
    for (int k = 0; k < 4; k++)
        cr_expect(fabs(t1[k] - ref[k]) <= tol, "%s at 100 MPa: detected %.4f, expected %.4f (tol %.3f)",
                  nm[k], t1[k], ref[k], tol);
}

/* Spec sec. 3 switch sma.stress_dependent_temps = off: the surfaces ignore sigma, so at
 * 100 MPa the temperatures stay at the stress-free values.  Tolerance one step + 0.01 C. */
Test(sma, stress_dependent_temps_off_gives_no_shift_at_100MPa_spec3)
{
    smc_sma_params a = sma_defaults();
    a.stress_dependent_temps = 0;
    const double dT = 0.01, tol = dT + 0.01;
    double t[4];
    measure_four(&a, 100.0, dT, t);
    const double ref[4] = {a.Ms_C, a.Mf_C, a.As_C, a.Af_C};
    const char *nm[4] = {"M_s", "M_f", "A_s", "A_f"};
    for (int k = 0; k < 4; k++) {
        cr_log_info("switch off, 100 MPa: %s detected %.4f, expected %.4f", nm[k], t[k], ref[k]);
        cr_expect(fabs(t[k] - ref[k]) <= tol, "%s: detected %.4f, expected %.4f", nm[k], t[k], ref[k]);
    }
}

/* ---------- pseudoelasticity ---------- */

/* Spec sec. 3: at T > A_f an isothermal load transforms from sigma = C_M (T - M_s) and
 * back by C_A (T - A_f).  T = A_f + 20.  Strain-controlled loading in steps of 2e-6
 * (0.16 MPa elastic), stress-controlled unloading in 0.1 MPa steps.  Tolerance 0.5 % of
 * each reference stress (>> the step).  Also: forward finish at C_M (T - M_f), reverse
 * start at C_A (T - A_s), full strain recovery at zero stress (|eps| < 1e-9), and the
 * flow rule eps_t = H xi on both branches (rel 1e-9). */
Test(sma, pseudoelastic_plateaus_at_CM_T_minus_Ms_and_CA_T_minus_Af_spec3)
{
    smc_sma_params a = sma_defaults();
    const double T = a.Af_C + 20.0;
    smc_sma_state s = {0.0, 0.0};
    smc_sma_result out;
    double sig_prev = 0.0, f_on = NAN, f_fin = NAN;
    const double de = 2e-6;
    int n = (int)lround(0.08 / de);
    for (int i = 0; i <= n; i++) {
        upd_strain(&a, &s, i * de, 0.0, T, &out);
        /* monotonic forward at sigma >> w: d eps_t = H d xi, so eps_t = H xi (rel 1e-9) */
        cr_assert(fabs(s.eps_t - a.H * s.xi) <= 1e-9 * a.H, "loading: eps_t %.12g vs H xi %.12g at eps %g",
                  s.eps_t, a.H * s.xi, i * de);
        if (isnan(f_on) && s.xi > PIN) f_on = sig_prev; /* last purely elastic stress */
        if (isnan(f_fin) && s.xi >= 1.0 - PIN) f_fin = out.sigma;
        sig_prev = out.sigma;
    }
    cr_assert(fabs(s.xi - 1.0) <= PIN, "loading to eps = 0.08 did not complete (xi %g)", s.xi);
    double sig_top = out.sigma;
    double r_on = NAN, r_fin = NAN;
    int m = (int)floor(sig_top / 0.1);
    for (int k = 0; k <= m + 1; k++) {
        double sg = fmax(sig_top - 0.1 * k, 0.0);
        upd_stress(&a, &s, sg, T, &out);
        /* reverse returns along the stored strain: eps_t / xi stays H (rel 1e-9) */
        cr_assert(fabs(s.eps_t - a.H * s.xi) <= 1e-9 * a.H, "unloading: eps_t %.12g vs H xi %.12g at %g MPa",
                  s.eps_t, a.H * s.xi, sg);
        if (isnan(r_on) && s.xi < 1.0 - PIN) r_on = sg;
        if (isnan(r_fin) && s.xi <= PIN) r_fin = sg;
    }
    const double f_on_ref = a.CM_MPa_per_C * (T - a.Ms_C), f_fin_ref = a.CM_MPa_per_C * (T - a.Mf_C);
    const double r_on_ref = a.CA_MPa_per_C * (T - a.As_C), r_fin_ref = a.CA_MPa_per_C * (T - a.Af_C);
    cr_log_info("pseudoelastic T=%.2f: fwd start %.3f (ref %.3f), fwd finish %.3f (ref %.3f), "
                "rev start %.3f (ref %.3f), rev finish %.3f (ref %.3f), residual strain %.3g",
                T, f_on, f_on_ref, f_fin, f_fin_ref, r_on, r_on_ref, r_fin, r_fin_ref, out.eps);
    cr_expect(fabs(f_on - f_on_ref) <= 0.005 * f_on_ref, "forward start %.3f vs %.3f", f_on, f_on_ref);
    cr_expect(fabs(f_fin - f_fin_ref) <= 0.005 * f_fin_ref, "forward finish %.3f vs %.3f", f_fin, f_fin_ref);
    cr_expect(fabs(r_on - r_on_ref) <= 0.005 * r_on_ref, "reverse start %.3f vs %.3f", r_on, r_on_ref);
    cr_expect(fabs(r_fin - r_fin_ref) <= 0.005 * r_fin_ref, "reverse finish %.3f vs %.3f", r_fin, r_fin_ref);
    cr_expect(fabs(out.eps) < 1e-9 && s.xi <= PIN, "not fully recovered at zero stress: eps %g xi %g",
              out.eps, s.xi);
}

/* ---------- minor loops ---------- */

typedef struct {
    double max_dxi, max_deps;
    double T_prev, xi_prev, eps_prev;
    int started;
} jump_track;

static void track(jump_track *j, double T, double xi, double eps)
{
    if (j->started) {
        if (fabs(xi - j->xi_prev) > j->max_dxi) j->max_dxi = fabs(xi - j->xi_prev);
        if (fabs(eps - j->eps_prev) > j->max_deps) j->max_deps = fabs(eps - j->eps_prev);
    }
    j->started = 1;
    j->T_prev = T;
    j->xi_prev = xi;
    j->eps_prev = eps;
}

/* One stress-free leg from T_from in steps of dT (signed) until xi crosses xi_stop (or T
 * reaches T_limit).  Before xi first changes, checks that xi stays at its reversal value
 * (elastic region) and that it first changes within one step of the documented surface
 * T_surf.  Returns the temperature where it stopped. */
static double leg(const smc_sma_params *a, smc_sma_state *s, jump_track *j, double T_from, double dT,
                  double xi_stop, double T_limit, double T_surf, const char *what)
{
    smc_sma_result out;
    double xi_r = s->xi, T = T_from, T_first = NAN;
    int heating = dT > 0;
    for (int i = 1; i < 1000000; i++) {
        T = T_from + i * dT;
        if ((heating && T > T_limit + 1e-9) || (!heating && T < T_limit - 1e-9)) break;
        upd_stress(a, s, 0.0, T, &out);
        track(j, T, s->xi, out.eps);
        if (isnan(T_first)) {
            if (fabs(s->xi - xi_r) > PIN) {
                T_first = T;
            } else if (heating ? T < T_surf - fabs(dT) : T > T_surf + fabs(dT)) {
                /* elastic region: strictly xi_r */
                cr_assert(fabs(s->xi - xi_r) <= PIN, "%s: xi moved in the elastic region at T=%.4f", what, T);
            }
        }
        if (!isnan(T_first) && (heating ? s->xi <= xi_stop : s->xi >= xi_stop)) break;
    }
    cr_log_info("%s: reversal xi %.6f, transformation resumes at %.4f (surface %.4f)", what, xi_r,
                T_first, T_surf);
    cr_assert(fabs(T_first - T_surf) <= fabs(dT) + 1e-9,
              "%s: xi resumed at T=%.4f, documented surface at %.4f", what, T_first, T_surf);
    return T;
}

/* Spec sec. 3 "minor loops must be continuous (no jump when T reverses)".  Stress free,
 * detwinned start (xi = 1, eps_t = 0.04, eps_mem = 0), dT = 0.01 C.  Heat to xi = 0.5,
 * cool to xi = 0.75, heat to austenite.  Tolerance: every step |dxi| <= 1.5 * (max slope
 * of the documented surfaces) * dT and < 0.02 (brief); |d eps| <= 0.1 * that (0.1 bounds
 * both H and eps_t/xi); xi frozen (1e-12) between the surfaces after each reversal; the
 * transformation resumes within one step of the surface through the reversal xi. */
Test(sma, partial_cycle_heating_reversal_is_continuous_spec3)
{
    smc_sma_params a = sma_defaults();
    const double dT = 0.01, bound = 1.5 * slope_bound(&a) * dT;
    smc_sma_state s = {1.0, 0.04};
    smc_sma_result out;
    jump_track j = {0, 0, 0, 0, 0, 0};
    double T = a.As_C - 2.0;
    upd_stress(&a, &s, 0.0, T, &out);
    track(&j, T, s.xi, out.eps);
    T = leg(&a, &s, &j, T, +dT, 0.5, a.Af_C + 2.0, a.As_C, "heat from martensite");
    double xr = s.xi;
    T = leg(&a, &s, &j, T, -dT, 0.75, a.Mf_C - 2.0, surf_fwd_ref(&a, xr), "cool after reversal at xi~0.5");
    xr = s.xi;
    T = leg(&a, &s, &j, T, +dT, 0.0, a.Af_C + 2.0, surf_rev_ref(&a, xr), "heat after reversal at xi~0.75");
    cr_assert(s.xi <= PIN, "did not return to austenite (xi %g at T %.2f)", s.xi, T);
    cr_log_info("heating-reversal loop: max |dxi| %.3g (bound %.3g), max |deps| %.3g (bound %.3g)",
                j.max_dxi, bound, j.max_deps, 0.1 * bound);
    cr_assert(j.max_dxi <= bound && j.max_dxi < 0.02, "xi jump %.3g > %.3g", j.max_dxi, bound);
    cr_assert(j.max_deps <= 0.1 * bound, "strain jump %.3g > %.3g", j.max_deps, 0.1 * bound);
}

/* Same for a cooling reversal: austenite, cool to xi = 0.5, heat to xi = 0.25, cool to
 * martensite.  Same tolerances. */
Test(sma, partial_cycle_cooling_reversal_is_continuous_spec3)
{
    smc_sma_params a = sma_defaults();
    const double dT = 0.01, bound = 1.5 * slope_bound(&a) * dT;
    smc_sma_state s = {0.0, 0.0};
    smc_sma_result out;
    jump_track j = {0, 0, 0, 0, 0, 0};
    double T = a.Ms_C + 2.0;
    upd_stress(&a, &s, 0.0, T, &out);
    track(&j, T, s.xi, out.eps);
    T = leg(&a, &s, &j, T, -dT, 0.5, a.Mf_C - 2.0, a.Ms_C, "cool from austenite");
    double xr = s.xi;
    T = leg(&a, &s, &j, T, +dT, 0.25, a.Af_C + 2.0, surf_rev_ref(&a, xr), "heat after reversal at xi~0.5");
    xr = s.xi;
    T = leg(&a, &s, &j, T, -dT, 1.0, a.Mf_C - 2.0, surf_fwd_ref(&a, xr), "cool after reversal at xi~0.25");
    cr_assert(s.xi >= 1.0 - PIN, "did not reach martensite (xi %g at T %.2f)", s.xi, T);
    cr_log_info("cooling-reversal loop: max |dxi| %.3g (bound %.3g), max |deps| %.3g", j.max_dxi, bound,
                j.max_deps);
    cr_assert(j.max_dxi <= bound && j.max_dxi < 0.02, "xi jump %.3g > %.3g", j.max_dxi, bound);
    cr_assert(j.max_deps <= 0.1 * bound, "strain jump %.3g > %.3g", j.max_deps, 0.1 * bound);
}

/* The documented surfaces (header) agree with the library's surface functions and their
 * inverses (1e-9 C / 1e-9 in xi).  A consistency check used by the tests above. */
Test(sma, surfaces_match_documented_smooth_hardening_header)
{
    smc_sma_params a = sma_defaults();
    for (int i = 0; i <= 20; i++) {
        double xi = i / 20.0;
        cr_expect(fabs(smc_sma_surface_fwd(&a, xi) - surf_fwd_ref(&a, xi)) < 1e-9, "fwd surface at xi %g", xi);
        cr_expect(fabs(smc_sma_surface_rev(&a, xi) - surf_rev_ref(&a, xi)) < 1e-9, "rev surface at xi %g", xi);
        if (i > 0 && i < 20) {
            cr_expect(fabs(smc_sma_xi_fwd(&a, surf_fwd_ref(&a, xi)) - xi) < 1e-9, "X_fwd inverse at xi %g", xi);
            cr_expect(fabs(smc_sma_xi_rev(&a, surf_rev_ref(&a, xi)) - xi) < 1e-9, "X_rev inverse at xi %g", xi);
        }
    }
}

/* ---------- actuation cycle: recovered strain = H_cur(sigma) ---------- */

/* Cool from austenite to below M_f + shift, heat above A_f + shift at constant sigma,
 * dT = 0.01.  Returns the recovered transformation strain: strain drop on heating minus
 * the compliance change sigma (S(1) - S(0)). */
static double recovered_strain(const smc_sma_params *a, double sigma)
{
    double sh = fabs(sigma) / a->CM_MPa_per_C, sa = fabs(sigma) / a->CA_MPa_per_C;
    smc_sma_state s = {0.0, 0.0};
    sweep_info c = sweep(a, &s, sigma, a->Ms_C + sh + 10.0, a->Mf_C + sh - 10.0, 0.01);
    cr_assert(fabs(s.xi - 1.0) <= PIN, "cooling at %g MPa ended at xi %g", sigma, s.xi);
    sweep_info h = sweep(a, &s, sigma, a->Mf_C + sh - 10.0, a->Af_C + sa + 10.0, 0.01);
    cr_assert(s.xi <= PIN, "heating at %g MPa ended at xi %g", sigma, s.xi);
    (void)c;
    return (h.eps_start - h.eps_end) - sigma * (S_ref(a, 1.0) - S_ref(a, 0.0));
}

/* Spec sec. 3: recovered strain of a constant-stress actuation cycle is H_cur(sigma);
 * constant-H model (the paper), 100 MPa: equals H = 0.056 (measured 1e-15 relative:
 * exact to round-off; asserted to the floor 1e-12, it was 1e-3). */
Test(sma, recovered_strain_equals_H_constant_model_at_100MPa_spec3)
{
    smc_sma_params a = sma_defaults();
    a.H_model = SMC_H_CONSTANT;
    double rec = recovered_strain(&a, 100.0);
    cr_log_info("constant H: recovered %.8f, H %.8f, rel err %.3g", rec, a.H, fabs(rec - a.H) / a.H);
    cr_assert(fabs(rec - a.H) <= 1e-12 * a.H, "recovered %.8f vs H %.8f", rec, a.H);
}

/* Spec sec. 3 H_cur option (Lagoudas 2012): H_min = 0, H_sat = 0.056, k_t = 0.01/MPa,
 * sigma_crit = 20 MPa.  Recovered strain equals smc_sma_hcur(sigma) and the formula
 * H_min + (H_sat - H_min)(1 - exp(-k_t(|sigma| - sigma_crit))) at 50, 100, 200 MPa (measured
 * <= 7e-16 relative: exact to round-off; asserted to the floor 1e-12, it was 1e-3);
 * at 10 MPa (< sigma_crit) it is H_min (abs 1e-9: no transformation strain at all). */
Test(sma, recovered_strain_equals_Hcur_stress_model_Lagoudas2012_spec3)
{
    smc_sma_params a = sma_defaults();
    a.H_model = SMC_H_STRESS;
    a.H_min = 0.0;
    a.H_sat = 0.056;
    a.k_t_per_MPa = 0.01;
    a.sigma_crit_MPa = 20.0;
    const double sig[3] = {50.0, 100.0, 200.0};
    for (int k = 0; k < 3; k++) {
        double rec = recovered_strain(&a, sig[k]);
        double hl = smc_sma_hcur(&a, sig[k]), hf = hcur_ref(&a, sig[k]);
        cr_log_info("H_cur at %g MPa: recovered %.8f, smc_sma_hcur %.8f, formula %.8f (rel %.1e, %.1e)", sig[k], rec, hl, hf,
                    fabs(rec / hf - 1), fabs(hl / hf - 1));
        cr_expect(fabs(rec - hl) <= 1e-12 * hl, "%g MPa: recovered %.8f vs smc_sma_hcur %.8f", sig[k], rec, hl);
        cr_expect(fabs(hl - hf) <= 1e-12 * hf, "%g MPa: smc_sma_hcur %.8f vs formula %.8f", sig[k], hl, hf);
        cr_expect(fabs(rec - hf) <= 1e-12 * hf, "%g MPa: recovered %.8f vs formula %.8f", sig[k], rec, hf);
    }
    double rec = recovered_strain(&a, 10.0);
    cr_log_info("H_cur at 10 MPa: recovered %.3g, smc_sma_hcur %.3g", rec, smc_sma_hcur(&a, 10.0));
    cr_expect(fabs(smc_sma_hcur(&a, 10.0) - a.H_min) <= 1e-12, "hcur(10) = %g", smc_sma_hcur(&a, 10.0));
    cr_expect(fabs(rec - a.H_min) <= 1e-9, "below sigma_crit recovered %.3g, expected H_min %g", rec, a.H_min);
}

/* ---------- prestrained flat start ---------- */

/* Spec sec. 3: prestrained flat start xi = 1, eps_t = -eps_mem (stress free in the flat
 * shape).  For e = +-0.155/35 (max bending strain) and 0.01: xi == 1, eps_t == -e (1e-15),
 * stress 0 at eps = 0 (|sigma| < 1e-9 MPa), also after an update at room temperature 26 C. */
Test(sma, prestrained_flat_start_is_stress_free_flat_spec3)
{
    smc_sma_params a = sma_defaults();
    cr_assert_eq(a.memory, SMC_MEMORY_PRESTRAIN);
    const double es[3] = {0.155 / 35.0, -0.155 / 35.0, 0.01};
    for (int k = 0; k < 3; k++) {
        smc_sma_state s;
        smc_sma_result out;
        smc_sma_state_init_flat(&a, es[k], &s);
        cr_expect(s.xi == 1.0, "xi = %g", s.xi);
        cr_expect(fabs(s.eps_t + es[k]) <= 1e-15, "eps_t = %g, expected %g", s.eps_t, -es[k]);
        double em = smc_sma_eps_mem(&a, es[k], 26.0);
        cr_expect(fabs(em - es[k]) <= 1e-15, "prestrain memory eps_mem = %g, expected %g", em, es[k]);
        double sg = smc_sma_stress(&a, &s, 0.0, em);
        cr_expect(fabs(sg) < 1e-9, "stress at eps = 0: %g MPa", sg);
        smc_error err = {0, ""};
        int rc = smc_sma_update_strain(&a, &s, 0.0, es[k], 26.0, &out, &err);
        cr_assert_eq(rc, SMC_OK, "%s", err.msg);
        cr_expect(fabs(out.sigma) < 1e-9 && s.xi == 1.0, "after update at 26 C: sigma %g, xi %g", out.sigma, s.xi);
    }
}

/* ---------- rate form vs incremental ---------- */

/* Solve r(s_dot) = 0 for s_dot using r's affinity in s_dot (three probes, 2x2 solve). */
static void rates_solve(const smc_sma_params *a, int mode, const smc_sma_state *s,
                        const smc_sma_point *pt, smc_sma_state *sd)
{
    smc_sma_state z = {0, 0}, e1 = {1, 0}, e2 = {0, 1};
    double r0[2], r1[2], r2[2];
    smc_sma_rates(a, mode, s, &z, pt, r0);
    smc_sma_rates(a, mode, s, &e1, pt, r1);
    smc_sma_rates(a, mode, s, &e2, pt, r2);
    double J00 = r1[0] - r0[0], J10 = r1[1] - r0[1], J01 = r2[0] - r0[0], J11 = r2[1] - r0[1];
    double det = J00 * J11 - J01 * J10;
    cr_assert(fabs(det) > 1e-14, "singular rate system (det %g)", det);
    sd->xi = (-r0[0] * J11 + r0[1] * J01) / det;
    sd->eps_t = (-r0[1] * J00 + r0[0] * J10) / det;
}

/* Explicit Euler on the rate form (dT_rate) vs the incremental update (dT_inc) at
 * constant total strain eps; returns max |xi_rate - xi_inc| on the common grid. */
static double rate_vs_incremental(const smc_sma_params *a, int mode, smc_sma_state s0, double eps,
                                  double T0, double T1, double *xi_end)
{
    const double dT_inc = 0.01;
    const int sub = 10; /* rate step 1e-3 C */
    int n = (int)lround(fabs(T1 - T0) / dT_inc);
    double Tdot = T1 > T0 ? 1.0 : -1.0, h = dT_inc / sub, maxd = 0.0;
    smc_sma_state sr = s0, si = s0;
    smc_sma_result out;
    upd_strain(a, &si, eps, 0.0, T0, &out);
    cr_assert(fabs(si.xi - s0.xi) <= PIN, "start state not elastic at T0");
    for (int i = 0; i < n; i++) {
        for (int k = 0; k < sub; k++) {
            double T = T0 + Tdot * (i * dT_inc + k * h);
            smc_sma_point pt = {eps, 0.0, T, Tdot, 0.0, NULL};
            smc_sma_state sd;
            rates_solve(a, mode, &sr, &pt, &sd);
            sr.xi += h * sd.xi;
            sr.eps_t += h * sd.eps_t;
        }
        upd_strain(a, &si, eps, 0.0, T0 + Tdot * (i + 1) * dT_inc, &out);
        double d = fabs(sr.xi - si.xi);
        if (d > maxd) maxd = d;
    }
    *xi_end = si.xi;
    return maxd;
}

/* Header: the rate form (IDA) and the incremental return map share one law.  Explicit
 * Euler, 1e-3 C, on smc_sma_rates vs the incremental update every 0.01 C:
 *  stress-free (eps = eps_t = 0) cooling in FORWARD mode and heating in REVERSE mode;
 *  constant strain cooling (150 MPa in austenite, H_cur = 0 via sigma_crit above the
 *  stress) in FORWARD mode and constrained heating from detwinned martensite (eps = eps_t
 *  = 0.01, constant H) in REVERSE mode.
 * Tolerance on xi: 10x each case's measured difference (3.4e-5, 4.0e-5, 2.9e-5,
 * 5.9e-6, 1.9e-5: Euler's global error, about dT/2 * total variation of dxi/dT);
 * it was 1e-3 for all. */
Test(sma, rate_form_integrates_to_incremental_path_header)
{
    smc_sma_params a = sma_defaults();
    double xe, d;
    d = rate_vs_incremental(&a, SMC_SMA_FORWARD, (smc_sma_state){0.0, 0.0}, 0.0, a.Ms_C + 2, a.Mf_C - 2, &xe);
    cr_log_info("rate vs incremental, stress-free cooling FORWARD: max |dxi| %.3g (xi end %g)", d, xe);
    cr_expect(d <= 3.5e-4 && xe >= 1.0 - PIN, "stress-free cooling: max |dxi| %.3g, xi end %g", d, xe);
    d = rate_vs_incremental(&a, SMC_SMA_REVERSE, (smc_sma_state){1.0, 0.0}, 0.0, a.As_C - 2, a.Af_C + 2, &xe);
    cr_log_info("rate vs incremental, stress-free heating REVERSE: max |dxi| %.3g (xi end %g)", d, xe);
    cr_expect(d <= 4.1e-4 && xe <= PIN, "stress-free heating: max |dxi| %.3g, xi end %g", d, xe);

    smc_sma_params b = a;
    b.H_model = SMC_H_STRESS;
    b.sigma_crit_MPa = 200.0;
    b.H_min = 0.0;
    d = rate_vs_incremental(&b, SMC_SMA_FORWARD, (smc_sma_state){0.0, 0.0}, 150.0 / b.E_A_MPa, 100.0, 30.0, &xe);
    cr_log_info("rate vs incremental, constant-strain cooling FORWARD: max |dxi| %.3g (xi end %g)", d, xe);
    cr_expect(d <= 3e-4 && xe > 0.99, "constant-strain cooling: max |dxi| %.3g, xi end %g", d, xe);
    /* constrained recovery: with the |sigma| reverse shift the surfaces keep their gap at any
     * stress, so the whole heating stays on the reverse branch */
    smc_sma_params c = a;
    c.reverse_shift = SMC_REVERSE_ABS;
    d = rate_vs_incremental(&c, SMC_SMA_REVERSE, (smc_sma_state){1.0, 0.01}, 0.01, 50.0, 95.0, &xe);
    cr_log_info("rate vs incremental, constrained heating REVERSE (abs shift): max |dxi| %.3g (xi end %g)", d, xe);
    cr_expect(d <= 6e-5 && xe < 0.9, "constrained heating (abs): max |dxi| %.3g, xi end %g", d, xe);
    /* directional shift sigma (eps_t/xi)/(H C_A): the recovery stress (eps_t/xi = 0.01 << H)
     * reaches the forward surface M_s + |sigma|/C_M near 66 C, where stress-induced martensite
     * competes (a different branch); compare up to 64 C */
    d = rate_vs_incremental(&a, SMC_SMA_REVERSE, (smc_sma_state){1.0, 0.01}, 0.01, 50.0, 64.0, &xe);
    cr_log_info("rate vs incremental, constrained heating REVERSE (directional): max |dxi| %.3g (xi end %g)", d, xe);
    cr_expect(d <= 1.9e-4 && xe < 0.9, "constrained heating (directional): max |dxi| %.3g, xi end %g", d, xe);
}

/* Header: smc_sma_rates is linear in the rates (s_dot, eps_dot, T_dot) at fixed values,
 * returns sigma, and r == 0 at the rates it implies.  States inside the forward band
 * (xi 0.3, 100 MPa, cooling) and the reverse band (xi 0.6, 80 MPa, heating).
 * Tolerance 1e-12 absolute (residual entries are O(1); round-off is ~1e-16). */
Test(sma, rate_residual_is_linear_in_rates_and_zero_at_consistent_rates_header)
{
    smc_sma_params a = sma_defaults();
    struct { int mode; double xi, sig, dTs, Tdot, edot; } cs[2] = {
        {SMC_SMA_FORWARD, 0.3, 100.0, 0.0, -1.0, 1e-4},
        {SMC_SMA_REVERSE, 0.6, 80.0, 0.0, 1.0, -1e-4},
    };
    for (int c = 0; c < 2; c++) {
        smc_sma_state s = {cs[c].xi, cs[c].xi * a.H};
        double eps = S_ref(&a, s.xi) * cs[c].sig + s.eps_t;
        double T = (cs[c].mode == SMC_SMA_FORWARD ? surf_fwd_ref(&a, s.xi) + cs[c].sig / a.CM_MPa_per_C
                                                  : surf_rev_ref(&a, s.xi) + cs[c].sig / a.CA_MPa_per_C);
        smc_sma_point pt = {eps, cs[c].edot, T, cs[c].Tdot, 0.0, NULL};
        smc_sma_state sd;
        double r[2];
        rates_solve(&a, cs[c].mode, &s, &pt, &sd);
        double sg = smc_sma_rates(&a, cs[c].mode, &s, &sd, &pt, r);
        cr_log_info("mode %d: consistent rates xi' %.6g eps_t' %.6g, residual %.3g %.3g, sigma %.9g", cs[c].mode,
                    sd.xi, sd.eps_t, r[0], r[1], sg);
        cr_expect(fabs(sg - cs[c].sig) < 1e-9 * cs[c].sig, "returned sigma %.12g vs %.12g", sg, cs[c].sig);
        cr_expect(fabs(r[0]) < 1e-12 && fabs(r[1]) < 1e-12, "residual at consistent rates %.3g %.3g", r[0], r[1]);
        cr_expect(cs[c].mode == SMC_SMA_FORWARD ? sd.xi > 0 : sd.xi < 0, "wrong direction xi' = %g", sd.xi);

        /* linearity along a*q for a generic (inconsistent) rate vector q */
        const smc_sma_state q = {0.013, -0.0021};
        const double qe = 2e-4, qT = -0.7;
        double rq0[2], rq1[2];
        smc_sma_state z = {0, 0};
        smc_sma_point p0 = pt, p1 = pt;
        p0.eps_dot = 0;
        p0.T_dot = 0;
        p1.eps_dot = qe;
        p1.T_dot = qT;
        smc_sma_rates(&a, cs[c].mode, &s, &z, &p0, rq0);
        smc_sma_rates(&a, cs[c].mode, &s, &q, &p1, rq1);
        cr_expect(fabs(rq0[0]) < 1e-12 && fabs(rq0[1]) < 1e-12, "r(0) = %.3g %.3g (not linear)", rq0[0], rq0[1]);
        const double as[4] = {-1.5, 0.5, 2.0, 3.7};
        for (int k = 0; k < 4; k++) {
            smc_sma_state qa = {as[k] * q.xi, as[k] * q.eps_t};
            smc_sma_point pa = pt;
            pa.eps_dot = as[k] * qe;
            pa.T_dot = as[k] * qT;
            double ra[2];
            smc_sma_rates(&a, cs[c].mode, &s, &qa, &pa, ra);
            for (int m = 0; m < 2; m++) {
                double lin = rq0[m] + as[k] * (rq1[m] - rq0[m]);
                cr_expect(fabs(ra[m] - lin) < 1e-12 * (1 + fabs(lin)), "mode %d a=%g r[%d]: %.15g vs affine %.15g",
                          cs[c].mode, as[k], m, ra[m], lin);
            }
        }
    }
}

/* ---------- convergence in the temperature step ---------- */

/* One load-biased actuation cycle with stress varying with temperature, sigma(T) =
 * 100 + 3 (T - 60) MPa, H_cur(sigma) model (sigma_crit 20 MPa), so the transformation
 * strain depends on the path.  Cool 100 -> 45 C, reheat 45 -> 82 C (mid reverse band)
 * and -> 100 C (full recovery).  Returns strains at the cold end, at 82 C, at 100 C. */
static void biased_cycle(const smc_sma_params *a, double h, double e[3])
{
    smc_sma_state s = {0.0, 0.0};
    smc_sma_result out;
    const double Ta = 100.0, Tb = 45.0, Tc = 82.0, Td = 100.0;
    int n1 = (int)lround((Ta - Tb) / h), n2 = (int)lround((Tc - Tb) / h), n3 = (int)lround((Td - Tc) / h);
#define SIG(T) (100.0 + 3.0 * ((T) - 60.0))
    upd_stress(a, &s, SIG(Ta), Ta, &out);
    for (int i = 1; i <= n1; i++) {
        double T = Ta + (Tb - Ta) * i / n1;
        upd_stress(a, &s, SIG(T), T, &out);
    }
    e[0] = out.eps;
    for (int i = 1; i <= n2; i++) {
        double T = Tb + (Tc - Tb) * i / n2;
        upd_stress(a, &s, SIG(T), T, &out);
    }
    e[1] = out.eps;
    for (int i = 1; i <= n3; i++) {
        double T = Tc + (Td - Tc) * i / n3;
        upd_stress(a, &s, SIG(T), T, &out);
    }
    e[2] = out.eps;
#undef SIG
}

/* Convergence of the incremental update in dT = 0.4, 0.2, 0.1, 0.05, 0.025 against
 * dT = 0.003125.  Tolerance: the error must drop by >= 1.8 per halving (order ~1 or
 * better), or already be at round-off (< 1e-12). */
Test(sma, actuation_cycle_strain_converges_with_temperature_step)
{
    smc_sma_params a = sma_defaults();
    a.H_model = SMC_H_STRESS;
    a.H_min = 0.0;
    a.H_sat = 0.056;
    a.k_t_per_MPa = 0.01;
    a.sigma_crit_MPa = 20.0;
    const double hs[5] = {0.4, 0.2, 0.1, 0.05, 0.025};
    double ref[3], e[5][3];
    biased_cycle(&a, 0.003125, ref);
    for (int k = 0; k < 5; k++) biased_cycle(&a, hs[k], e[k]);
    const char *nm[3] = {"cold end (45 C)", "partial reheat (82 C)", "full cycle end (100 C)"};
    for (int q = 0; q < 3; q++) {
        char line[512];
        int pos = snprintf(line, sizeof line, "%s: strain ref %.10f; err", nm[q], ref[q]);
        for (int k = 0; k < 5; k++) pos += snprintf(line + pos, sizeof line - pos, " %.3g", fabs(e[k][q] - ref[q]));
        pos += snprintf(line + pos, sizeof line - pos, "; observed orders");
        for (int k = 0; k + 1 < 5; k++) {
            double e0 = fabs(e[k][q] - ref[q]), e1 = fabs(e[k + 1][q] - ref[q]);
            pos += snprintf(line + pos, sizeof line - pos, " %.2f", (e0 > 0 && e1 > 0) ? log2(e0 / e1) : NAN);
        }
        cr_log_info("%s", line);
        for (int k = 0; k + 1 < 5; k++) {
            double e0 = fabs(e[k][q] - ref[q]), e1 = fabs(e[k + 1][q] - ref[q]);
            cr_expect(e1 < 1e-12 || e0 >= 1.8 * e1, "%s: error %.3g (dT %g) -> %.3g (dT %g), ratio < 1.8", nm[q], e0,
                      hs[k], e1, hs[k + 1]);
        }
    }
}

/* Header: out.tangent is d sigma/d eps at fixed T of the strain-controlled update (the
 * Newton tangent of the section solve).  Central difference (h = 1e-9) of
 * smc_sma_update_strain from one start state, on increments that stay in one mode:
 * elastic austenite, forward band (xi 0.3, 100 MPa, increment +1e-5 at fixed T) and
 * reverse band (xi 0.6, 80 MPa, increment -1e-5).  Tolerance rel 1e-4 (FD truncation
 * ~h * curvature, round-off ~1e-16/h relative to sigma ~ 1e-7 of the tangent). */
Test(sma, tangent_matches_finite_difference_of_update_strain)
{
    smc_sma_params a = sma_defaults();
    struct { double xi, sig, T, de; const char *nm; } cs[3] = {
        {0.0, 50.0, 90.0, 1e-5, "elastic austenite"},
        {0.3, 100.0, 0.0, 1e-5, "forward band"},
        {0.6, 80.0, 0.0, -1e-5, "reverse band"},
    };
    cs[1].T = surf_fwd_ref(&a, 0.3) + 100.0 / a.CM_MPa_per_C;
    cs[2].T = surf_rev_ref(&a, 0.6) + 80.0 / a.CA_MPa_per_C;
    const double h = 1e-9;
    for (int k = 0; k < 3; k++) {
        smc_sma_state s0 = {cs[k].xi, cs[k].xi * a.H}, s;
        smc_sma_result out, op, om;
        double e = S_ref(&a, s0.xi) * cs[k].sig + s0.eps_t + cs[k].de;
        s = s0;
        upd_strain(&a, &s, e, 0.0, cs[k].T, &out);
        int mode = out.mode;
        s = s0;
        upd_strain(&a, &s, e + h, 0.0, cs[k].T, &op);
        s = s0;
        upd_strain(&a, &s, e - h, 0.0, cs[k].T, &om);
        double fd = (op.sigma - om.sigma) / (2 * h);
        cr_log_info("SMA tangent, %s (mode %d): %.8g MPa, central difference %.8g", cs[k].nm, mode, out.tangent, fd);
        cr_expect(op.mode == mode && om.mode == mode, "%s: mode changed within the FD stencil", cs[k].nm);
        cr_expect(fabs(out.tangent - fd) <= 1e-4 * fabs(fd), "%s: tangent %.8g vs FD %.8g", cs[k].nm, out.tangent, fd);
    }
}

#define KIN_PI 3.14159265358979323846
/* ---------- sma.kinetics = brinson | tanaka (issue 22) ----------
 * Closed forms restated from the issue, independent of src/engine/sma.c:
 *  brinson (Liang-Rogers cosine), a_M = pi/(M_s - M_f), a_A = pi/(A_f - A_s):
 *    forward from xi0:  xi = (1 - xi0)/2 cos(a_M (T - M_f)) + (1 + xi0)/2, M_f <= T <= M_s
 *    reverse from xi0:  xi = xi0/2 [cos(a_A (T - A_s)) + 1],              A_s <= T <= A_f
 *  tanaka (exponential, 99 % at the finish temperatures):
 *    forward from xi0:  1 - xi = (1 - xi0) exp(ln(0.01) (M_s - T)/(M_s - M_f)),  T <= M_s
 *    reverse from xi0:  xi = xi0 exp(ln(0.01) (T - A_s)/(A_f - A_s)),           T >= A_s
 * (The issue writes Tanaka's a_M = ln(0.01)/(M_f - M_s) with xi = 1 - exp(a_M (M_s - T));
 * 99 % at M_f needs a_M = ln(0.01)/(M_s - M_f), the sign used here.)
 * A branch starting from a reversal at xi0 outside the other band starts at M_s
 * (A_s); where the paper's bands overlap (A_s 56.99 < M_s 66.42) it starts at the
 * reversal's own temperature T_r: 1 - xi = (1 - xi0) G(T)/G(T_r), xi = xi0 g(T)/g(T_r). */

static double kin_G(const smc_sma_params *a, int law, double T) /* 1 - xi of the major forward loop */
{
    if (T >= a->Ms_C) return 1.0;
    if (law == SMC_KINETICS_TANAKA) return exp(log(0.01) * (a->Ms_C - T) / (a->Ms_C - a->Mf_C));
    if (T <= a->Mf_C) return 0.0;
    return 0.5 - 0.5 * cos(KIN_PI / (a->Ms_C - a->Mf_C) * (T - a->Mf_C));
}

static double kin_g(const smc_sma_params *a, int law, double T) /* xi of the major reverse loop */
{
    if (T <= a->As_C) return 1.0;
    if (law == SMC_KINETICS_TANAKA) return exp(log(0.01) * (T - a->As_C) / (a->Af_C - a->As_C));
    if (T >= a->Af_C) return 0.0;
    return 0.5 * (cos(KIN_PI / (a->Af_C - a->As_C) * (T - a->As_C)) + 1.0);
}

/* Largest |d xi / dT| of a branch from xi0 = 0 or 1 (the continuity bound). */
static double kin_slope(const smc_sma_params *a, int law)
{
    if (law == SMC_KINETICS_TANAKA)
        return fmax(log(100.0) / (a->Ms_C - a->Mf_C), log(100.0) / (a->Af_C - a->As_C));
    return fmax(KIN_PI / 2 / (a->Ms_C - a->Mf_C), KIN_PI / 2 / (a->Af_C - a->As_C));
}

static smc_sma_params kin_params(int law)
{
    smc_sma_params a = sma_defaults();
    a.kinetics = law;
    return a;
}

static void upd_stress_b(const smc_sma_params *a, smc_sma_state *s, smc_sma_branch *b, double sigma, double T,
                         smc_sma_result *out)
{
    smc_error err = {0, ""};
    int rc = smc_sma_update_stress_b(a, s, b, sigma, 0.0, T, out, &err);
    cr_assert_eq(rc, SMC_OK, "smc_sma_update_stress_b(sigma=%g, T=%g) failed: %s", sigma, T, err.msg);
}

/* Stress-free leg T0 -> T1 in steps of dT; xi against ref(T) at every step
 * (ref NULL: only continuity); returns max |xi - ref|, *jump the largest step change. */
typedef double (*kin_ref)(const smc_sma_params *a, int law, double T, double xi0, double T_r);
static double kin_leg(const smc_sma_params *a, int law, smc_sma_state *s, smc_sma_branch *b, double T0,
                      double T1, double dT, kin_ref ref, double xi0, double T_r, double *jump)
{
    int n = (int)lround(fabs(T1 - T0) / dT);
    double maxd = 0, prev = s->xi;
    smc_sma_result out;
    for (int i = 1; i <= n; i++) {
        double T = T0 + (T1 - T0) * i / n;
        upd_stress_b(a, s, b, 0.0, T, &out);
        if (fabs(s->xi - prev) > *jump) *jump = fabs(s->xi - prev);
        prev = s->xi;
        if (ref) {
            double d = fabs(s->xi - ref(a, law, T, xi0, T_r));
            if (d > maxd) maxd = d;
        }
    }
    return maxd;
}

static double ref_rev(const smc_sma_params *a, int law, double T, double xi0, double T_r)
{
    return xi0 * kin_g(a, law, T) / kin_g(a, law, T_r);
}

static double ref_fwd(const smc_sma_params *a, int law, double T, double xi0, double T_r)
{
    double G0 = kin_G(a, law, T_r), G = kin_G(a, law, T);
    return G >= G0 ? xi0 : 1.0 - (1.0 - xi0) * G / G0;
}

static const char *kin_name(int law) { return law == SMC_KINETICS_TANAKA ? "tanaka" : "brinson"; }

/* DSC-like major loop: stress-free heating 20 -> 100 C from martensite, cooling
 * 100 -> 20 C, 0.01 C steps, xi against the closed form at every step.
 * Tolerance 1e-12: the update evaluates the same closed form (measured: round-off,
 * logged); finish fractions: brinson exactly 0 at A_f and 1 at M_f, tanaka 0.01 / 0.99. */
static void kin_major(int law)
{
    smc_sma_params a = kin_params(law);
    smc_sma_state s = {1.0, 0.0};
    smc_sma_branch b;
    smc_sma_branch_init(&a, s.xi, &b);
    double jump = 0;
    double dh = kin_leg(&a, law, &s, &b, 20.0, a.Af_C, 0.01, ref_rev, 1.0, a.As_C, &jump);
    double xi_Af = s.xi;
    dh = fmax(dh, kin_leg(&a, law, &s, &b, a.Af_C, 100.0, 0.01, ref_rev, 1.0, a.As_C, &jump));
    double xi_hot = s.xi;
    double dc = kin_leg(&a, law, &s, &b, 100.0, a.Mf_C, 0.01, ref_fwd, xi_hot, a.Ms_C, &jump);
    double xi_Mf = s.xi;
    cr_log_info("%s major loop: heating max |xi - closed form| %.3g, cooling %.3g; xi(A_f) %.6g, xi(100 C) %.3g, "
                "xi(M_f) %.6g", kin_name(law), dh, dc, xi_Af, xi_hot, xi_Mf);
    cr_expect(dh < 1e-12 && dc < 1e-12, "%s: major loop off its closed form (heat %g, cool %g)", kin_name(law), dh, dc);
    if (law == SMC_KINETICS_TANAKA) {
        cr_expect(fabs(xi_Af - 0.01) < 1e-12, "tanaka: xi(A_f) = %.15g, want 0.01", xi_Af);
        cr_expect(fabs(xi_Mf - (1.0 - 0.01 * (1.0 - xi_hot))) < 1e-12, "tanaka: xi(M_f) = %.15g", xi_Mf);
    } else {
        cr_expect(xi_Af == 0.0 && xi_hot == 0.0 && fabs(xi_Mf - 1.0) < 1e-15, "brinson: xi(A_f) %g xi(M_f) %.17g",
                  xi_Af, xi_Mf);
    }
    /* onset: nothing moves before A_s on heating nor above M_s on cooling (checked by the
     * closed form, which is flat there); continuity: no step changes xi by more than the
     * largest slope times the step */
    cr_expect(jump <= kin_slope(&a, law) * 0.01 * (1 + 1e-9), "%s: jump %g over slope bound %g", kin_name(law), jump,
              kin_slope(&a, law) * 0.01);
}

Test(sma_kinetics, brinson_major_loop_matches_cosine_closed_form_issue22) { kin_major(SMC_KINETICS_BRINSON); }
Test(sma_kinetics, tanaka_major_loop_matches_exponential_closed_form_issue22) { kin_major(SMC_KINETICS_TANAKA); }

/* Minor loops (tanaka: 67 C for 70 C and 55 C for 50 C, so xi_r stays inside
 * (0.05, 0.95)).  (1) heating stopped at T_r = 70 C inside A_s..A_f (above M_s), then
 * cooling to 20 C: elastic down to M_s, then the forward branch rescaled from xi_r,
 * the issue's formula.  (2) heating stopped at 62 C (A_s < 62 < M_s, bands overlap):
 * the forward branch starts at once from (62 C, xi_r).  (3) cooling from austenite
 * stopped at 50 C (M_f < 50 < A_s), then heating: reverse from xi_c at A_s.
 * Tolerance 1e-12 on every step against the closed form (same closed form; round-off);
 * continuity: no 0.01 C step changes xi by more than the slope bound times 0.01 C. */
static void kin_minor(int law)
{
    smc_sma_params a = kin_params(law);
    double jump = 0, worst = 0;
    /* tanaka transforms faster: its reversals closer to the start keep xi inside (0.05, 0.95) */
    int tk = law == SMC_KINETICS_TANAKA;
    const double Tr[2] = {tk ? 67.0 : 70.0, 62.0}, Tc = tk ? 55.0 : 50.0;
    for (int c = 0; c < 2; c++) {
        smc_sma_state s = {1.0, 0.0};
        smc_sma_branch b;
        smc_sma_branch_init(&a, 1.0, &b);
        double d = kin_leg(&a, law, &s, &b, 20.0, Tr[c], 0.01, ref_rev, 1.0, a.As_C, &jump);
        double xr = s.xi, Tstart = fmin(Tr[c], a.Ms_C);
        d = fmax(d, kin_leg(&a, law, &s, &b, Tr[c], 20.0, 0.01, ref_fwd, xr, Tstart, &jump));
        cr_log_info("%s minor loop, heating stopped at %.1f C (xi_r %.6f): max |xi - closed form| %.3g, end xi %.9f",
                    kin_name(law), Tr[c], xr, d, s.xi);
        cr_expect(xr > 0.05 && xr < 0.95, "%s: reversal at %g C not inside the band (xi %g)", kin_name(law), Tr[c], xr);
        worst = fmax(worst, d);
    }
    smc_sma_state s = {0.0, 0.0};
    smc_sma_branch b;
    smc_sma_branch_init(&a, 0.0, &b);
    double d = kin_leg(&a, law, &s, &b, 100.0, Tc, 0.01, ref_fwd, 0.0, a.Ms_C, &jump);
    double xc = s.xi;
    d = fmax(d, kin_leg(&a, law, &s, &b, Tc, 100.0, 0.01, ref_rev, xc, a.As_C, &jump));
    cr_log_info("%s minor loop, cooling stopped at %.0f C (xi_c %.6f): max |xi - closed form| %.3g; largest step %.3g "
                "(bound %.3g)", kin_name(law), Tc, xc, d, jump, kin_slope(&a, law) * 0.01);
    worst = fmax(worst, d);
    cr_expect(xc > 0.05 && xc < 0.95, "%s: cooling reversal not inside the band (xi %g)", kin_name(law), xc);
    cr_expect(worst < 1e-12, "%s: minor loop off its rescaled closed form by %g", kin_name(law), worst);
    cr_expect(jump <= kin_slope(&a, law) * 0.01 * (1 + 1e-9), "%s: discontinuous minor loop (step %g)", kin_name(law),
              jump);
}

Test(sma_kinetics, brinson_minor_loops_rescale_from_the_reversal_point_issue22) { kin_minor(SMC_KINETICS_BRINSON); }
Test(sma_kinetics, tanaka_minor_loops_rescale_from_the_reversal_point_issue22) { kin_minor(SMC_KINETICS_TANAKA); }

/* Rate form vs incremental path with branch memory: explicit Euler at 1e-3 C on
 * smc_sma_rates (pt.branch = the incremental path's branch) against
 * smc_sma_update_strain_b every 0.01 C.  Both start at their branch's anchor (a
 * fibre of the DAE enters a branch there, at its entry root; tanaka's rate is
 * continued past the anchor).  Cases: the minor-loop forward branch of
 * kin_minor (1) stress free, and constrained reverse heating from detwinned
 * martensite (eps = eps_t = 0.01, constant H, so the stress and T_eff move).
 * Tolerance on xi about 10x the measured difference (Euler's global error, about
 * dT/2 times the variation of dxi/dT): brinson 3.2e-5, 2.0e-5 -> 3.5e-4;
 * tanaka 1.07e-4, 1.17e-4 -> 1.2e-3 (its rate jumps at the anchor). */
static double kin_rate_vs_inc(const smc_sma_params *a, int mode, smc_sma_state s0, smc_sma_branch b0, double eps,
                              double T0, double T1)
{
    const double dT = 0.01;
    const int sub = 10;
    int n = (int)lround(fabs(T1 - T0) / dT);
    double Tdot = T1 > T0 ? 1.0 : -1.0, h = dT / sub, maxd = 0;
    smc_sma_state sr = s0, si = s0;
    smc_sma_branch bi = b0;
    smc_sma_result out;
    smc_error err = {0, ""};
    for (int i = 0; i < n; i++) {
        for (int k = 0; k < sub; k++) {
            double T = T0 + Tdot * (i * dT + k * h);
            smc_sma_point pt = {eps, 0.0, T, Tdot, 0.0, &b0};
            smc_sma_state sd;
            rates_solve(a, mode, &sr, &pt, &sd);
            sr.xi += h * sd.xi;
            sr.eps_t += h * sd.eps_t;
        }
        cr_assert_eq(smc_sma_update_strain_b(a, &si, &bi, eps, 0.0, T0 + Tdot * (i + 1) * dT, &out, &err), SMC_OK,
                     "%s", err.msg);
        maxd = fmax(maxd, fabs(sr.xi - si.xi));
    }
    return maxd;
}

static void kin_rates(int law)
{
    smc_sma_params a = kin_params(law);
    /* (1) heat to 70 C from martensite, then the forward branch on cooling 66 -> 40 C */
    smc_sma_state s = {1.0, 0.0};
    smc_sma_branch b;
    smc_sma_branch_init(&a, 1.0, &b);
    double jump = 0;
    kin_leg(&a, law, &s, &b, 20.0, 70.0, 0.01, NULL, 0, 0, &jump);
    kin_leg(&a, law, &s, &b, 70.0, a.Ms_C, 0.01, NULL, 0, 0, &jump);
    double d1 = kin_rate_vs_inc(&a, SMC_SMA_FORWARD, s, b, 0.0, a.Ms_C, 40.0);
    /* (2) constrained heating of detwinned martensite */
    smc_sma_state s2 = {1.0, 0.01};
    smc_sma_branch b2;
    smc_sma_branch_init(&a, 1.0, &b2);
    double d2 = kin_rate_vs_inc(&a, SMC_SMA_REVERSE, s2, b2, 0.01, a.As_C, 90.0);
    cr_log_info("%s rate form vs incremental: minor-loop forward branch max |dxi| %.3g, constrained reverse %.3g",
                kin_name(law), d1, d2);
    double tol = law == SMC_KINETICS_TANAKA ? 1.2e-3 : 3.5e-4;
    cr_expect(d1 < tol && d2 < tol, "%s: rate form off the incremental path (%g, %g; tolerance %g)", kin_name(law), d1,
              d2, tol);
}

Test(sma_kinetics, brinson_rate_form_integrates_to_incremental_path_issue22) { kin_rates(SMC_KINETICS_BRINSON); }
Test(sma_kinetics, tanaka_rate_form_integrates_to_incremental_path_issue22) { kin_rates(SMC_KINETICS_TANAKA); }

/* The old update API refuses the new kinetics (it has no branch memory) instead
 * of silently running its major loop. */
Test(sma_kinetics, update_without_branch_memory_is_refused_issue22)
{
    smc_sma_params a = kin_params(SMC_KINETICS_BRINSON);
    smc_sma_state s = {1.0, 0.0};
    smc_sma_result out;
    smc_error err = {0, ""};
    cr_expect_eq(smc_sma_update_stress(&a, &s, 0.0, 0.0, 60.0, &out, &err), SMC_EINVAL);
    cr_expect_eq(smc_sma_update_strain(&a, &s, 0.0, 0.0, 60.0, &out, &err), SMC_EINVAL);
}

/* The branch derivative against a central difference of the branch (the rate
 * rows' dX/dT_eff), at interior points of a rescaled branch; tolerance 1e-7
 * relative (difference error h^2 X''' ~ 1e-8 with h = 1e-4 C). */
Test(sma_kinetics, branch_derivative_matches_differences_issue22)
{
    for (int law = SMC_KINETICS_BRINSON; law <= SMC_KINETICS_TANAKA; law++) {
        smc_sma_params a = kin_params(law);
        smc_sma_branch b = {0.3, 60.0, 0.6, 65.0};
        double worst = 0;
        for (int mode = SMC_SMA_FORWARD; mode <= SMC_SMA_REVERSE; mode++)
            for (double T = 46.3; T < 74.0; T += 1.1) {
                if ((mode == SMC_SMA_FORWARD && T > 59.9) || (mode == SMC_SMA_REVERSE && T < 65.1))
                    continue;
                double h = 1e-4, fd = (smc_sma_branch_xi(&a, mode, &b, T + h) - smc_sma_branch_xi(&a, mode, &b, T - h)) / (2 * h);
                double an = smc_sma_branch_dxi(&a, mode, &b, T);
                worst = fmax(worst, fabs(an - fd) / fmax(fabs(fd), 1e-3));
                /* the surface inverts the branch */
                double xi = smc_sma_branch_xi(&a, mode, &b, T);
                cr_expect(fabs(smc_sma_branch_surface(&a, mode, &b, xi) - T) < 1e-9, "%s mode %d: surface(X(%g)) = %.12g",
                          kin_name(law), mode, T, smc_sma_branch_surface(&a, mode, &b, xi));
            }
        cr_log_info("%s: dX/dT_eff vs central difference, worst relative %.3g", kin_name(law), worst);
        cr_expect(worst < 1e-7, "%s: branch derivative off by %g", kin_name(law), worst);
    }
}

/* ---------- sma.sign_rule = regulating: the Filippov mode at sigma = 0 ---------- */

/* A strain-controlled fibre cooled through the forward band: eps = eps0 + r t
 * (sigma0 = 5 MPa in austenite at t = 0, r = 2e-4 /s), T = M_s + 2 - t. */
#define MP_SIG0 5.0
#define MP_RATE 2e-4
#define MP_DT 1e-3

static smc_sma_point mp_point(const smc_sma_params *a, double t)
{
    double eps0 = smc_sma_compliance(a, 0.0) * MP_SIG0;
    smc_sma_point pt = {eps0 + MP_RATE * t, MP_RATE, a->Ms_C + 2.0 - t, -1.0, 0.0, NULL};
    return pt;
}

/* Backward Euler residual: the rate form at s1 with rates (s1 - s0)/dt. */
static double mp_res(const smc_sma_params *a, int mode, const smc_sma_state *s0, const smc_sma_state *s1,
                     const smc_sma_point *pt, double dt, double r[2])
{
    smc_sma_state sd = {(s1->xi - s0->xi) / dt, (s1->eps_t - s0->eps_t) / dt};
    return smc_sma_rates(a, mode, s1, &sd, pt, r);
}

static double mp_norm(const double r[2])
{
    return fabs(r[0]) + fabs(r[1]) / 0.05; /* r[1] is a transformation strain rate, ~H r[0] */
}

/* One backward-Euler step of length dt to the point pt (Newton with a
 * difference Jacobian, halving the update while the residual grows: the
 * smooth rule's tanh(sigma/w) at w = 5e-3 MPa needs it). */
static void mp_step(const smc_sma_params *a, int mode, const smc_sma_state *s0, const smc_sma_point *pt,
                    double dt, smc_sma_state *s1)
{
    *s1 = *s0;
    double r[2];
    mp_res(a, mode, s0, s1, pt, dt, r);
    for (int it = 0; it < 60 && mp_norm(r) > 1e-13; it++) {
        double rx[2], re[2], hx = 1e-9, he = 1e-11;
        smc_sma_state px = *s1, pe = *s1;
        px.xi += hx;
        pe.eps_t += he;
        mp_res(a, mode, s0, &px, pt, dt, rx);
        mp_res(a, mode, s0, &pe, pt, dt, re);
        double J00 = (rx[0] - r[0]) / hx, J10 = (rx[1] - r[1]) / hx, J01 = (re[0] - r[0]) / he,
               J11 = (re[1] - r[1]) / he, det = J00 * J11 - J01 * J10;
        cr_assert(fabs(det) > 0, "singular step");
        double dx = (-r[0] * J11 + r[1] * J01) / det, de = (-r[1] * J00 + r[0] * J10) / det, lam = 1.0, rn[2];
        smc_sma_state tr;
        for (int k = 0; k < 40; k++, lam *= 0.5) {
            tr = (smc_sma_state){s1->xi + lam * dx, s1->eps_t + lam * de};
            mp_res(a, mode, s0, &tr, pt, dt, rn);
            if (mp_norm(rn) < mp_norm(r))
                break;
        }
        *s1 = tr;
        r[0] = rn[0];
        r[1] = rn[1];
    }
    cr_assert_lt(mp_norm(r), 1e-9, "backward Euler step did not converge (%g)", mp_norm(r));
}

typedef struct {
    int n;                  /* steps */
    double *sig, *xi, *et;  /* after each step */
    int entries, exits;     /* regulating mode entered / left */
    double reg_sig_max;     /* max |sigma| while regulating (MPa) */
    double reg_ratio_max;   /* max |eps_t'| / (H xi') while regulating */
    double exit_ratio;      /* |eps_t'| / (H xi') on the last regulating step */
    double exit_sig_jump;   /* |sigma| after the first step past the exit (MPa) */
} mp_run;

static double mp_sigma(const smc_sma_params *a, const smc_sma_state *s, double t)
{
    smc_sma_point pt = mp_point(a, t);
    return smc_sma_stress(a, s, pt.eps, 0.0);
}

/* sigma of a held sign crossing 0 within the step: split it there (linear in
 * sigma) and go on from the crossing in the sub-mode the active set picks, as
 * the model's root and restart do.  Returns the mode at the step's end; *split
 * says whether the step was split. */
static int mp_enter(const smc_sma_params *a, int mode, smc_sma_state *s, double t, int *split)
{
    smc_sma_state s1;
    smc_sma_point pt = mp_point(a, t + MP_DT);
    mp_step(a, mode, s, &pt, MP_DT, &s1);
    double d = mode == SMC_SMA_FORWARD_NEG ? -1.0 : 1.0, g0 = d * mp_sigma(a, s, t), g1 = d * mp_sigma(a, &s1, t + MP_DT);
    *split = g1 < 0 && g0 > 0;
    if (!*split) {
        *s = s1;
        return mode;
    }
    double th = g0 / (g0 - g1);
    pt = mp_point(a, t + th * MP_DT);
    mp_step(a, mode, s, &pt, th * MP_DT, &s1);
    int next = smc_sma_forward_submode(a, mode, &s1, &pt);
    pt = mp_point(a, t + MP_DT);
    mp_step(a, next, &s1, &pt, (1.0 - th) * MP_DT, s);
    return next;
}

/* The cycle through the band in fixed steps: smooth (mode FORWARD throughout)
 * or regulating (sub-modes switched as the model's roots and active set do). */
static mp_run mp_integrate(const smc_sma_params *a)
{
    double t_end = a->Ms_C - a->Mf_C + 4.0, t = 0.0;
    int cap = (int)(t_end / MP_DT) + 8, reg = a->sign_rule == SMC_SIGN_REGULATING;
    mp_run r = {0, calloc(cap, sizeof(double)), calloc(cap, sizeof(double)), calloc(cap, sizeof(double)), 0, 0, 0, 0, 0,
                -1};
    cr_assert(r.sig && r.xi && r.et);
    smc_sma_state s = {0.0, 0.0};
    int mode = reg ? SMC_SMA_FORWARD_POS : SMC_SMA_FORWARD, just_left = 0;
    while (t < t_end - 1e-12 && r.n < cap) {
        smc_sma_state s0 = s;
        double dt = MP_DT;
        int split = 0;
        if (mode == SMC_SMA_FORWARD_POS || mode == SMC_SMA_FORWARD_NEG) {
            int was = mode;
            mode = mp_enter(a, mode, &s, t, &split);
            r.entries += mode == SMC_SMA_REGULATING && was != mode;
        } else {
            smc_sma_point pt = mp_point(a, t + dt);
            mp_step(a, mode, &s0, &pt, dt, &s);
        }
        t += dt;
        smc_sma_point pt = mp_point(a, t);
        if (just_left) {
            r.exit_sig_jump = fabs(mp_sigma(a, &s, t));
            just_left = 0;
        }
        if (mode == SMC_SMA_REGULATING && !split) {
            double xid = (s.xi - s0.xi) / dt, etd = (s.eps_t - s0.eps_t) / dt;
            double ratio = xid > 0 ? fabs(etd) / (smc_sma_hcur(a, 0.0) * xid) : INFINITY;
            r.reg_sig_max = fmax(r.reg_sig_max, fabs(mp_sigma(a, &s, t)));
            r.reg_ratio_max = fmax(r.reg_ratio_max, ratio);
            int next = smc_sma_forward_submode(a, mode, &s, &pt);
            if (next != mode) {
                r.exit_ratio = ratio;
                r.exits++;
                just_left = 1;
                mode = next;
            }
        }
        r.sig[r.n] = mp_sigma(a, &s, t);
        r.xi[r.n] = s.xi;
        r.et[r.n++] = s.eps_t;
    }
    return r;
}

static void mp_free(mp_run *r)
{
    free(r->sig);
    free(r->xi);
    free(r->et);
}

/* The spec's forward law H sgn(sigma) dxi read as Filippov (backward Euler,
 * 1 ms steps, on smc_sma_rates with the model's sub-mode decisions): in the
 * regulating mode sigma stays 0 (measured 6.4e-8 MPa, bound 1e-6: the entry
 * is located within the step, the Baumgarte term removes drift) while
 * |eps_t'| <= H xi' (measured ratio 1.0034 on the last step, bound 1 + 5e-3:
 * the exit slack 1e-3 plus the step that passes it, which the model's root
 * locates instead), and the fibre leaves it there with sigma continuous
 * (3e-5 MPa one step after, bound 0.1).  The smooth rule tanh(sigma/w)
 * converges to it: its stress settles at w atanh(eps'/(H xi')) instead of 0.
 * Measured max differences for w = 0.5 / 0.05 / 0.005 MPa: sigma 0.68 /
 * 0.12 / 0.017 MPa, xi 1.8e-4 / 2.5e-5 / 6.0e-6 (the last decade nearer the
 * 1 ms steps' own error); bounds: 3x per decade, 25x over the two. */
Test(sma, regulating_mode_holds_sigma_at_zero_and_smooth_rule_converges_to_it)
{
    smc_sma_params a = sma_defaults();
    a.sign_rule = SMC_SIGN_REGULATING;
    mp_run reg = mp_integrate(&a);
    cr_log_info("regulating: %d entries, %d exits, |sigma| <= %.2e MPa and |eps_t'|/(H xi') <= %.6f while "
                "regulating; %.6f on its last step, |sigma| %.3e MPa one step after; xi at the end %.9f",
                reg.entries, reg.exits, reg.reg_sig_max, reg.reg_ratio_max, reg.exit_ratio, reg.exit_sig_jump,
                reg.xi[reg.n - 1]);
    cr_expect_eq(reg.entries, 1, "one entry into the regulating mode");
    cr_expect_eq(reg.exits, 1, "one exit (near M_f, where xi' -> 0)");
    cr_expect_lt(reg.reg_sig_max, 1e-6, "sigma held at 0");
    cr_expect_leq(reg.reg_ratio_max, 1.0 + 5e-3, "|eps_t'| within H xi'");
    cr_expect(fabs(reg.exit_ratio - 1.0) < 5e-3, "leaves where |eps_t'| reaches H xi' (%.6f)", reg.exit_ratio);
    cr_expect_lt(reg.exit_sig_jump, 0.1, "sigma continuous at the exit");
    cr_expect_gt(reg.xi[reg.n - 1], 0.999, "transformation (nearly) complete");
    double prev_s = INFINITY, prev_x = INFINITY, first_s = 0, first_x = 0;
    const double w[3] = {0.5, 0.05, 0.005};
    a.sign_rule = SMC_SIGN_SMOOTH;
    for (int k = 0; k < 3; k++) {
        a.abs_smoothing_MPa = w[k];
        mp_run sm = mp_integrate(&a);
        cr_assert_eq(sm.n, reg.n);
        double ds = 0, dx = 0, de = 0;
        for (int i = 0; i < sm.n; i++) {
            ds = fmax(ds, fabs(sm.sig[i] - reg.sig[i]));
            dx = fmax(dx, fabs(sm.xi[i] - reg.xi[i]));
            de = fmax(de, fabs(sm.et[i] - reg.et[i]));
        }
        cr_log_info("smooth w = %g MPa: max |sigma - sigma_reg| %.3e MPa, |xi - xi_reg| %.3e, |eps_t - eps_t,reg| %.3e",
                    w[k], ds, dx, de);
        cr_expect_lt(ds, prev_s / 3, "sigma difference shrinks with w");
        cr_expect_lt(dx, prev_x / 3, "xi difference shrinks with w");
        if (k == 0)
            first_s = ds, first_x = dx;
        if (k == 2) {
            cr_expect_lt(ds, first_s / 25, "sigma: 25x over two decades of w");
            cr_expect_lt(dx, first_x / 25, "xi: 25x over two decades of w");
        }
        prev_s = ds;
        prev_x = dx;
        mp_free(&sm);
    }
    mp_free(&reg);
}
