/* Independent verification of the DAE model's sparse Jacobian and of the
 * rate structure of its residual (src/engine/model.h, spec sec. 9).
 *
 * White box only in that it uses the private sparse accumulator (src/engine/jac.h) the
 * solver uses.  The reference is a dense central finite difference of
 * smc_model_residual, so nothing of src/engine/model.c's own derivative code is reused:
 *   J_ij = a dF_i/dy_j + b dF_i/dy'_j   on differential rows (id = 1),
 *   J_ij = dF_i/dy_j                    on algebraic rows (which must not depend on y'),
 * as the header documents; (a, b) = (1, c_j) is IDA's matrix, (1, 0) the static
 * Newton's and (0, 1) the consistent-rate projection's.
 * The state is a composite section away from the flat start with SMA fibres
 * put on purpose in all three modes (forward, reverse, elastic) and the SMP in
 * hold, heating and cooling (temperature drive constant, rising, falling). */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/jac.h"
#include "engine/beam.h"
#include "engine/model.h"
#include "smc/params.h"
#include "smc/protocol.h"
#include "engine/section.h"
#include "smc/sma.h"
#include "engine/sma_impl.h"
#include "smc/smp.h"
#include "engine/model_impl.h" /* struct smc_model: the sign rule's sub-modes set by hand */

/* Target SMA fibre classes: (xi, sigma in MPa) chosen from the surfaces of
 * spec sec. 3 at T = 65 C (M_s 66.42, M_f 45.67, A_s 56.99, A_f 74.48, C = 10):
 *  forward: xi 0.8, sigma +150: T_eff = 50 <= forward surface at 0.8 (51.4), inside the band;
 *  reverse: xi 0.9, sigma -20:  T_eff = 63 >= reverse surface at 0.9 (60.2), inside the band;
 *  elastic: xi 0.5, sigma +40:  T_eff = 61, between the surfaces at 0.5 (56.0 and 65.7).
 * With eps0' = 2e-3 /s every |sigma|' is ~ +-90 MPa/s: forward fibres load
 * (T_eff' < 0), reverse fibres unload (T_eff' > 0) for |T'| < 9 C/s. */
static const double CLS_XI[3] = {0.8, 0.9, 0.5}, CLS_SIG[3] = {150.0, -20.0, 40.0};

typedef struct {
    smc_model *m;
    smc_protocol *pr;
    size_t n;
    double t, *y, *yp, *id;
    int expect_modes; /* 1: the three classes must get forward/reverse/elastic */
} fixture;

enum { DRIVE_CONST, DRIVE_HEAT, DRIVE_COOL, DRIVE_COOL_40 };
static const char *DRIVE_NAME[] = {"constant 65 C", "heating through 65 C", "cooling through 65 C",
                                   "cooling through 40 C"};

static double S_ref(const smc_sma_params *a, double xi)
{
    return 1.0 / a->E_A_MPa + xi * (1.0 / a->E_M_MPa - 1.0 / a->E_A_MPa);
}

static void fixture_init_ks(fixture *fx, int supports, int drive, int kinetics, int sign_rule);
static void fixture_init_k(fixture *fx, int supports, int drive, int kinetics)
{
    fixture_init_ks(fx, supports, drive, kinetics, SMC_SIGN_SMOOTH);
}
static void fixture_init(fixture *fx, int supports, int drive)
{
    fixture_init_k(fx, supports, drive, SMC_KINETICS_LAGOUDAS);
}

/* sma.kinetics brinson / tanaka: each fibre's branch memory puts it on its
 * class's branch at its own T_eff (forward class: forward anchor (xi, T_eff,M);
 * reverse class: reverse anchor (xi, T_eff,A); elastic class: both anchors
 * 5 C away from its T_eff), the other anchor far outside. */
static void set_branches(smc_model *m, const double *y, double T)
{
    const smc_beam *b = smc_model_beam(m);
    const smc_section *sec = smc_model_section(m);
    const smc_sma_params *a = &smc_model_params(m)->sma;
    smc_sma_branch *br = smc_model_sma_branches(m);
    for (int e = 0; e < b->ne; e++)
        for (size_t i = 0; i < sec->n_sma; i++) {
            size_t q = (size_t)e * sec->n_sma + i, o = smc_beam_sec(b, e) + 1 + sec->fib[i].state;
            int c = (int)(q % 3);
            smc_sma_state st = {y[o], y[o + 1]};
            double tf = smc_sma_teff_fwd(a, T, CLS_SIG[c]), tr = smc_sma_teff_rev(a, T, CLS_SIG[c], &st);
            smc_sma_branch v = {st.xi, fmin(a->Ms_C, tf), st.xi, fmax(a->As_C, tr)};
            if (c == 0) v.te_r_C = a->Af_C;
            if (c == 1) v.te_f_C = a->Mf_C;
            if (c == 2) v.te_f_C = tf - 5, v.te_r_C = tr + 5;
            br[q] = v;
        }
}

static void fixture_init_ks(fixture *fx, int supports, int drive, int kinetics, int sign_rule)
{
    memset(fx, 0, sizeof *fx);
    smc_params p;
    smc_params_default(&p);
    p.beam.elements = 3;
    p.beam.supports = supports;
    p.section.sma_cells = 4;
    p.section.smp_thickness_cells = 6;
    p.sma.kinetics = kinetics;
    p.sma.sign_rule = sign_rule;
    smc_error err = {0, ""};
    int rc = smc_model_alloc(&p, &fx->m, &err);
    cr_assert_eq(rc, SMC_OK, "smc_model_alloc: %s", err.msg);
    smc_model *m = fx->m;
    const smc_beam *b = smc_model_beam(m);
    const smc_section *sec = smc_model_section(m);
    cr_assert_gt(sec->n_sma, 0);
    cr_assert_gt(sec->n_smp, 0);

    /* temperature: T = 65 C (or 40) at time t, with T' = 0, +74/60 or -74/60 C/s */
    const double kt[3] = {0, 60, 120}, kT[3] = {26, 100, 26};
    double T = drive == DRIVE_COOL_40 ? 40.0 : 65.0;
    if (drive == DRIVE_CONST) {
        smc_model_set_temperature(m, NULL, T);
    } else {
        rc = smc_protocol_alloc_knots(kt, kT, 3, &fx->pr, &err);
        cr_assert_eq(rc, SMC_OK, "protocol: %s", err.msg);
        smc_model_set_temperature(m, fx->pr, 0);
        fx->t = drive == DRIVE_HEAT ? 60.0 * (T - 26) / 74 : 60.0 + 60.0 * (100 - T) / 74;
    }
    double Td, Tm = smc_model_temperature(m, fx->t, &Td);
    cr_assert_float_eq(Tm, T, 1e-9, "drive temperature %g", Tm);
    fx->expect_modes = T == 65.0;

    /* loads, so the force rows are not trivial */
    smc_beam_loads ld = {0};
    ld.tip_Fx_N = -0.3;
    ld.tip_Fy_N = supports == SMC_SUPPORT_CANTILEVER ? 0.2 : 0.0;
    ld.tip_M_Nmm = supports == SMC_SUPPORT_CANTILEVER ? 1.5 : 0.0;
    ld.q_y_N_per_mm = -0.01;
    smc_model_set_loads(m, &ld, 1.0);

    fx->n = smc_model_size(m);
    fx->y = malloc(fx->n * sizeof *fx->y);
    fx->yp = malloc(fx->n * sizeof *fx->yp);
    fx->id = malloc(fx->n * sizeof *fx->id);
    cr_assert(fx->y && fx->yp && fx->id);
    double *y = fx->y, *yp = fx->yp;
    smc_model_initial_state(m, y);
    smc_model_id(m, fx->id);
    for (size_t k = 0; k < fx->n; k++) /* nonzero rates everywhere */
        yp[k] = 1e-4 * cos(0.7 * k + 0.3);
    for (int i = 0; i <= b->ne; i++) {
        size_t q = smc_beam_node(b, i);
        y[q + SMC_BEAM_THETA] = 0.05 * sin(1.3 * i + 0.4);
        y[q + SMC_BEAM_NX] = 0.3 + 0.1 * i;
        y[q + SMC_BEAM_NY] = -0.2 + 0.05 * i;
        y[q + SMC_BEAM_X] += 0.1 * sin(i + 1.0);
        y[q + SMC_BEAM_Y] = 0.5 * sin(0.7 * i + 0.2);
        yp[q + SMC_BEAM_THETA] = 1e-3 * cos(i + 0.5);
    }
    const smc_sma_params *a = &smc_model_params(m)->sma;
    for (int e = 0; e < b->ne; e++) {
        size_t base = smc_beam_sec(b, e);
        y[base] = -3e-4 + 2e-4 * e;
        yp[base] = 2e-3;
        double kap = smc_beam_kappa(b, y, e);
        for (size_t i = 0; i < sec->n; i++) {
            const smc_fibre *f = &sec->fib[i];
            size_t o = base + 1 + f->state;
            double eps = y[base] - kap * f->z_mm;
            if (f->material == SMC_MAT_SMA) {
                int c = (int)(((size_t)e * sec->n_sma + i) % 3);
                y[o] = CLS_XI[c];
                y[o + 1] = eps - smc_sma_eps_mem(a, f->eps_mem_full, T) - S_ref(a, CLS_XI[c]) * CLS_SIG[c];
                yp[o] = 0.01 * sin(1.0 * o);
                yp[o + 1] = 1e-4 * cos(1.0 * o);
                smc_sma_state st = {y[o], y[o + 1]};
                double sig = smc_sma_stress(a, &st, eps, smc_sma_eps_mem(a, f->eps_mem_full, T));
                cr_assert_float_eq(sig, CLS_SIG[c], 1e-6, "fibre stress %g vs %g", sig, CLS_SIG[c]);
            } else {
                y[o] = 1e-4 * sin(2.0 * o + 1);
                yp[o] = 1e-5 * cos(1.0 * o);
            }
        }
    }
    if (kinetics != SMC_KINETICS_LAGOUDAS)
        set_branches(m, y, T);
    int entered = 0;
    smc_model_update_modes(m, fx->t, y, yp, &entered);
    long cnt[3];
    smc_model_mode_counts(m, cnt);
    long want[3] = {0, 0, 0};
    for (size_t q = 0; q < (size_t)b->ne * sec->n_sma; q++)
        want[(int[]){SMC_SMA_FORWARD, SMC_SMA_REVERSE, SMC_SMA_ELASTIC}[q % 3]]++;
    cr_log_info("%s: SMA modes elastic/forward/reverse = %ld/%ld/%ld (set up %ld/%ld/%ld), %zu unknowns",
                DRIVE_NAME[drive], cnt[0], cnt[1], cnt[2], want[0], want[1], want[2], fx->n);
    /* Heating through 65 C: every class gets its mode (forward needs T_eff' =
     * T' - |sigma|'/C_M < 0, reverse T_eff,A' > 0, both hold with margin for either
     * reverse_shift law).  At constant T and on cooling the reverse class may stay
     * elastic (with the directional reverse shift sigma (eps_t/xi)/(H C_A) the
     * sign of T_eff,A' then follows eps_t), so only the forward count is fixed. */
    if (drive == DRIVE_HEAT)
        for (int k = 0; k < 3; k++)
            cr_assert_eq(cnt[k], want[k], "mode %d: %ld fibres, set up %ld", k, cnt[k], want[k]);
    if (fx->expect_modes) {
        cr_assert_eq(cnt[SMC_SMA_FORWARD], want[SMC_SMA_FORWARD], "forward: %ld fibres, set up %ld",
                     cnt[SMC_SMA_FORWARD], want[SMC_SMA_FORWARD]);
        cr_assert_eq(cnt[SMC_SMA_ELASTIC] + cnt[SMC_SMA_REVERSE], want[SMC_SMA_ELASTIC] + want[SMC_SMA_REVERSE]);
    }
}

static void fixture_free(fixture *fx)
{
    free(fx->y);
    free(fx->yp);
    free(fx->id);
    smc_model_free(fx->m);
    smc_protocol_free(fx->pr);
}

static void residual(fixture *fx, const double *y, const double *yp, double *F)
{
    int rc = smc_model_residual(fx->m, fx->t, y, yp, F);
    cr_assert_eq(rc, SMC_OK, "residual not finite");
}

/* Finite-difference step of unknown k: 1e-6 of its natural scale. */
static double fd_step(const fixture *fx, size_t k)
{
    const smc_beam *b = smc_model_beam(fx->m);
    const smc_section *sec = smc_model_section(fx->m);
    size_t r = k % b->stride;
    if (k >= (size_t)b->ne * b->stride || r < 5) /* node: theta (rad), n (N), x, y (mm) */
        return 1e-6 * (r == SMC_BEAM_THETA ? 1.0 : fmax(1.0, fabs(fx->y[k])));
    if (r == 5)
        return 1e-9; /* eps0 */
    size_t s = r - 6;  /* section state */
    if (s < 2 * sec->n_sma && s % 2 == 0)
        return 1e-7;   /* xi */
    return 1e-9;       /* eps_t, eps_in */
}

/* Dense J from the sparse accumulator, whose pattern is built the way the solver
 * builds it: at the flat start, y' = 0, t = 0, before any mode decision. */
static void sparse_jacobian(fixture *fx, double a, double b, double *Jd, int *nnz_out)
{
    struct smc_jac J;
    size_t n = fx->n;
    double *y0 = calloc(n, sizeof *y0), *z = calloc(n, sizeof *z);
    cr_assert(y0 && z);
    smc_model_initial_state(fx->m, y0);
    smc_jac_begin_pattern(&J, n);
    smc_model_jacobian(fx->m, 0.0, y0, z, 1.0, 1.0, &J);
    cr_assert_eq(smc_jac_finish_pattern(&J), 0, "pattern");
    smc_jac_zero(&J);
    smc_model_jacobian(fx->m, fx->t, fx->y, fx->yp, a, b, &J);
    cr_expect_eq(J.miss, 0, "%d Jacobian values fell outside the pattern", J.miss);
    memset(Jd, 0, n * n * sizeof *Jd);
    for (size_t i = 0; i < n; i++)
        for (size_t k = J.rowptr[i]; k < J.rowptr[i + 1]; k++)
            Jd[i * n + J.col[k]] = J.val[k];
    *nnz_out = (int)J.nnz;
    smc_jac_clear(&J);
    free(y0);
    free(z);
}

/* Central differences: Dy[i n + j] = dF_i/dy_j, Dyp = dF_i/dy'_j. */
static void fd_jacobians(fixture *fx, double *Dy, double *Dyp)
{
    size_t n = fx->n;
    double *Fp = malloc(n * sizeof *Fp), *Fm = malloc(n * sizeof *Fm);
    double *w = malloc(n * sizeof *w);
    cr_assert(Fp && Fm && w);
    for (int which = 0; which < 2; which++) {
        double *D = which ? Dyp : Dy;
        for (size_t j = 0; j < n; j++) {
            double h = fd_step(fx, j);
            memcpy(w, which ? fx->yp : fx->y, n * sizeof *w);
            w[j] += h;
            residual(fx, which ? fx->y : w, which ? w : fx->yp, Fp);
            w[j] -= 2 * h;
            residual(fx, which ? fx->y : w, which ? w : fx->yp, Fm);
            for (size_t i = 0; i < n; i++)
                D[i * n + j] = (Fp[i] - Fm[i]) / (2 * h);
        }
    }
    free(Fp);
    free(Fm);
    free(w);
}

/* Compare every entry (structural zeros included).  Tolerance: per column j and
 * per row class (algebraic rows, differential rows), |J_ij - FD_ij| <=
 * 1e-5 max_i(class) |FD_ij| + 1e-9 max_i(all) |FD_ij|  (the brief's 1e-5 on the
 * column max-norm, taken per row class so that the N-sized beam rows cannot mask
 * errors in the 1/s-sized fibre rows of the same column; the second term only
 * covers classes whose entries are all zero).  Returns the worst ratio of error
 * to 1e-5 times its norm. */
static double compare(fixture *fx, double a, double b, const char *what)
{
    size_t n = fx->n;
    double *Jd = malloc(n * n * sizeof *Jd), *Dy = malloc(n * n * sizeof *Dy), *Dyp = malloc(n * n * sizeof *Dyp);
    double *X = malloc(n * n * sizeof *X);
    cr_assert(Jd && Dy && Dyp && X);
    int nnz;
    sparse_jacobian(fx, a, b, Jd, &nnz);
    fd_jacobians(fx, Dy, Dyp);
    double worst = 0, worst_row = 0, alg_dyp = 0;
    size_t wi = 0, wj = 0, bad = 0;
    for (size_t i = 0; i < n; i++)
        for (size_t j = 0; j < n; j++) {
            X[i * n + j] = fx->id[i] > 0 ? a * Dy[i * n + j] + b * Dyp[i * n + j] : Dy[i * n + j];
            if (fx->id[i] == 0)
                alg_dyp = fmax(alg_dyp, fabs(Dyp[i * n + j]));
        }
    /* algebraic rows must not depend on y' (exactly: identical arithmetic) */
    cr_expect_eq(alg_dyp, 0.0, "%s: an algebraic row depends on y' (|dF/dy'| = %g)", what, alg_dyp);
    for (size_t j = 0; j < n; j++) {
        double nrm[2] = {0, 0}, all = 0;
        for (size_t i = 0; i < n; i++) {
            nrm[fx->id[i] > 0] = fmax(nrm[fx->id[i] > 0], fabs(X[i * n + j]));
            all = fmax(all, fabs(X[i * n + j]));
        }
        for (size_t i = 0; i < n; i++) {
            double tol = 1e-5 * nrm[fx->id[i] > 0] + 1e-9 * all + 1e-300;
            double err = fabs(Jd[i * n + j] - X[i * n + j]), r = err / tol;
            if (r > worst) {
                worst = r;
                wi = i;
                wj = j;
            }
            if (r > 1) {
                if (bad++ < 10)
                    cr_expect_leq(err, tol, "%s: J[%zu][%zu] = %.10g, finite difference %.10g (row %s, column norm %.3g)",
                                  what, i, j, Jd[i * n + j], X[i * n + j], fx->id[i] > 0 ? "diff" : "alg",
                                  nrm[fx->id[i] > 0]);
            }
        }
    }
    /* row view: error relative to the row's max-norm, <= 1e-3 (a second, looser
     * criterion for small entries that a column norm can mask, e.g. SMP rows in
     * the eps0 and theta columns; measured <= 5e-5, the round-off of the library's
     * own one-sided fibre differences on entries ~1e-6 when b = 0) */
    for (size_t i = 0; i < n; i++) {
        double rn = 0, re = 0;
        for (size_t j = 0; j < n; j++) {
            rn = fmax(rn, fabs(X[i * n + j]));
            re = fmax(re, fabs(Jd[i * n + j] - X[i * n + j]));
        }
        if (rn > 0)
            worst_row = fmax(worst_row, re / rn);
        cr_expect_leq(re, 1e-3 * rn + 1e-300, "%s: row %zu (%s): error %.3g of row norm %.3g", what, i,
                      fx->id[i] > 0 ? "diff" : "alg", re, rn);
    }
    cr_expect_eq(bad, 0, "%s: %zu entries outside tolerance", what, bad);
    cr_log_info("%s: nnz %d of %zu^2; worst entry error %.2e x (1e-5 column norm) at [%zu][%zu] "
                "(J %.6g, FD %.6g); worst row-relative error %.2e",
                what, nnz, n, worst, wi, wj, Jd[wi * n + wj], X[wi * n + wj], worst_row);
    free(Jd);
    free(Dy);
    free(Dyp);
    free(X);
    return worst;
}

static void jacobian_case_k(int supports, int drive, int kinetics)
{
    fixture fx;
    fixture_init_k(&fx, supports, drive, kinetics);
    char what[200];
    const double ab[3][2] = {{1.0, 37.5}, {1.0, 0.0}, {0.0, 1.0}};
    for (int k = 0; k < 3; k++) {
        snprintf(what, sizeof what, "%s%s, %s, (a, b) = (%g, %g)",
                 kinetics == SMC_KINETICS_BRINSON ? "brinson, " : (kinetics == SMC_KINETICS_TANAKA ? "tanaka, " : ""),
                 supports == SMC_SUPPORT_CANTILEVER ? "cantilever" : "pin-roller", DRIVE_NAME[drive], ab[k][0],
                 ab[k][1]);
        compare(&fx, ab[k][0], ab[k][1], what);
    }
    fixture_free(&fx);
}

static void jacobian_case(int supports, int drive)
{
    jacobian_case_k(supports, drive, SMC_KINETICS_LAGOUDAS);
}

/* sma.kinetics brinson and tanaka (issue 22): the same check with every fibre
 * on its class's rescaled branch (set_branches), all three modes at 65 C. */
Test(model, jacobian_matches_finite_differences_brinson_tanaka_issue22)
{
    for (int k = SMC_KINETICS_BRINSON; k <= SMC_KINETICS_TANAKA; k++) {
        jacobian_case_k(SMC_SUPPORT_PIN_ROLLER, DRIVE_CONST, k);
        jacobian_case_k(SMC_SUPPORT_PIN_ROLLER, DRIVE_HEAT, k);
        jacobian_case_k(SMC_SUPPORT_PIN_ROLLER, DRIVE_COOL, k);
    }
}

/* Sparse Jacobian vs dense central differences, pin-roller (the actuator's
 * supports), all three SMA modes, SMP in hold / heating / cooling. */
Test(model, jacobian_matches_finite_differences_constant_T)
{
    jacobian_case(SMC_SUPPORT_PIN_ROLLER, DRIVE_CONST);
}

Test(model, jacobian_matches_finite_differences_heating)
{
    jacobian_case(SMC_SUPPORT_PIN_ROLLER, DRIVE_HEAT);
}

Test(model, jacobian_matches_finite_differences_cooling)
{
    jacobian_case(SMC_SUPPORT_PIN_ROLLER, DRIVE_COOL);
    jacobian_case(SMC_SUPPORT_PIN_ROLLER, DRIVE_COOL_40); /* glass transition: large zeta' */
}

Test(model, jacobian_matches_finite_differences_cantilever)
{
    jacobian_case(SMC_SUPPORT_CANTILEVER, DRIVE_CONST);
    jacobian_case(SMC_SUPPORT_CANTILEVER, DRIVE_HEAT);
}

/* sma.sign_rule = regulating: the rows of the three forward sub-modes (sigma's
 * sign held +1 / -1, sigma held at 0 by r[1] = -S (sigma' + sigma/tau)) set by
 * hand on the fixture's fibres (classes 0, 1, 2 in turn; the state need not be
 * consistent with the mode for a Jacobian check), in every drive. */
static void force_submodes(fixture *fx)
{
    const int sub[3] = {SMC_SMA_FORWARD_POS, SMC_SMA_FORWARD_NEG, SMC_SMA_REGULATING};
    size_t nq = (size_t)smc_model_beam(fx->m)->ne * smc_model_section(fx->m)->n_sma;
    cr_assert_eq(smc_model_params(fx->m)->sma.sign_rule, SMC_SIGN_REGULATING, "the fixture's rule");
    for (size_t q = 0; q < nq; q++)
        fx->m->mode[q] = sub[q % 3];
}

Test(model, jacobian_matches_finite_differences_in_the_sign_rules_submodes)
{
    const double ab[3][2] = {{1.0, 37.5}, {1.0, 0.0}, {0.0, 1.0}};
    for (int drive = DRIVE_CONST; drive <= DRIVE_COOL; drive++) {
        fixture fx;
        fixture_init_ks(&fx, drive == DRIVE_HEAT ? SMC_SUPPORT_CANTILEVER : SMC_SUPPORT_PIN_ROLLER, drive,
                        SMC_KINETICS_LAGOUDAS, SMC_SIGN_REGULATING);
        force_submodes(&fx);
        for (int k = 0; k < 3; k++) {
            char what[200];
            snprintf(what, sizeof what, "sign rule sub-modes, %s, (a, b) = (%g, %g)", DRIVE_NAME[drive], ab[k][0],
                     ab[k][1]);
            cr_expect_lt(compare(&fx, ab[k][0], ab[k][1], what), 1.0, "%s", what);
        }
        fixture_free(&fx);
    }
}

/* Differential rows are affine in y' (the consistent-rate projection relies on
 * it): F(y, s y') - F(y, 0) = s (F(y, y') - F(y, 0)) for s = -1, 0.5, 3,
 * to 1e-12 of max |F(y, y') - F(y, 0)| (round-off); algebraic rows do not
 * depend on y' at all (bitwise).  Checked in all drives (modes fixed by
 * update_modes before). */
Test(model, differential_rows_affine_in_rates)
{
    for (int drive = DRIVE_CONST; drive <= DRIVE_COOL_40; drive++) {
        fixture fx;
        fixture_init(&fx, SMC_SUPPORT_PIN_ROLLER, drive);
        size_t n = fx.n;
        double *F0 = malloc(n * sizeof *F0), *F1 = malloc(n * sizeof *F1), *Fs = malloc(n * sizeof *Fs);
        double *ys = malloc(n * sizeof *ys), *zero = calloc(n, sizeof *zero);
        cr_assert(F0 && F1 && Fs && ys && zero);
        residual(&fx, fx.y, zero, F0);
        residual(&fx, fx.y, fx.yp, F1);
        double scale = 0;
        for (size_t i = 0; i < n; i++)
            if (fx.id[i] > 0)
                scale = fmax(scale, fabs(F1[i] - F0[i]));
        cr_assert_gt(scale, 0.0);
        const double sv[3] = {-1.0, 0.5, 3.0};
        double worst = 0;
        for (int k = 0; k < 3; k++) {
            for (size_t i = 0; i < n; i++)
                ys[i] = sv[k] * fx.yp[i];
            residual(&fx, fx.y, ys, Fs);
            for (size_t i = 0; i < n; i++) {
                if (fx.id[i] > 0) {
                    double err = fabs((Fs[i] - F0[i]) - sv[k] * (F1[i] - F0[i]));
                    worst = fmax(worst, err / scale);
                    cr_expect_leq(err, 1e-12 * scale, "%s, s = %g, row %zu: %.17g vs %.17g", DRIVE_NAME[drive], sv[k],
                                  i, Fs[i] - F0[i], sv[k] * (F1[i] - F0[i]));
                } else {
                    cr_expect_eq(Fs[i], F0[i], "%s: algebraic row %zu depends on y'", DRIVE_NAME[drive], i);
                }
            }
        }
        cr_log_info("%s: affine-in-y' defect %.2e of max |F(y,y') - F(y,0)| = %.3g", DRIVE_NAME[drive], worst, scale);
        free(F0);
        free(F1);
        free(Fs);
        free(ys);
        free(zero);
        fixture_free(&fx);
    }
}
