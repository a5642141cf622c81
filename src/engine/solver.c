/* SUNDIALS IDA driver for the actuator DAE. */
#include "engine/solver.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <idas/idas.h> /* IDA with forward sensitivities; the same IDA calls */
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include "engine/jac.h"
#include "engine/kernels.h"
#include "engine/sens_twin.h"
#include "smc/effects.h"

#define MAX_MODE_ITERS 8
#define MAX_EVENTS_SAME_T 200

enum { KLU_IDA, KLU_PROJ, KLU_CORR, KLU_N };

typedef struct ws {
    smc_model *m;
    const smc_protocol *pr;
    struct smc_jac J;
    SUNContext ctx;
    void *ida;
    N_Vector y, yp, id, x, rhs;
    double *F0, *F1;
    /* KLU_IDA: IDA's; KLU_PROJ: rate projections; KLU_CORR: equilibrium corrections and statics */
    SUNMatrix A[KLU_N];
    SUNLinearSolver LS[KLU_N];
    char idamsg[512];
    smc_solver_stats st;
    /* forward sensitivities (smc_solve_opts.sens_offsets) */
    size_t ns;
    const size_t *soff;
    N_Vector *yS, *ypS;
    double *ys, *yps, *Fs; /* perturbed state, rates and residual */
    double *yp_before, *g0, *g1, *dtau; /* rates before an event, root values, dtau/dp */
    smc_twins *tw;                      /* F_p of the parameters built in at allocation */
    double *Jy;                         /* [J.nnz] dF/dy */
    double *jy, jt;                     /* [2 n] (y, yp) and t they are for (jt NAN: none) */
    unsigned long jgen;                 /* counts the points jac_split assembled at */
    double yp_scale;                    /* vec_scale of the rates there (for sens_update's steps) */
    double *last;                       /* [3 n ns]: per parameter the last (s, sp, residual) ... */
    unsigned long *last_gen;            /* [ns] ... and the point it is for (0: none) */
    size_t *zero;                       /* [n] unknowns of completed transformations (an event's) */
    double nan_t;                       /* earliest t of a non-finite residual since (inf: none) */
} ws;

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int res_fn(realtype t, N_Vector y, N_Vector yp, N_Vector r, void *ud)
{
    ws *w = ud;
    if (!smc_model_residual(w->m, t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), N_VGetArrayPointer(r))) {
        if (t >= w->nan_t)
            w->nan_t = INFINITY; /* finite again beyond it: that NaN did not stop IDA */
        return 0;
    }
    w->nan_t = fmin(w->nan_t, t); /* the earliest, kept for the message should IDA give up */
    return 1;                     /* NaN: recoverable, IDA cuts h */
}

/* Assemble a_diff dF/dy + b dF/dy' into the CSR matrix A; where unit (not
 * NULL) marks a differential unknown, add 1 on its diagonal. */
static int assemble(ws *w, double t, const double *y, const double *yp, double a, double b,
                    const double *unit, SUNMatrix A)
{
    smc_jac_zero(&w->J);
    smc_model_jacobian(w->m, t, y, yp, a, b, &w->J);
    for (size_t k = 0; unit && k < w->J.n; k++)
        if (unit[k] > 0)
            smc_jac_add(&w->J, k, k, 1.0);
    if (w->J.miss)
        return -1;
    sunindextype *rp = SM_INDEXPTRS_S(A), *ci = SM_INDEXVALS_S(A);
    realtype *v = SM_DATA_S(A);
    for (size_t i = 0; i <= w->J.n; i++)
        rp[i] = (sunindextype)w->J.rowptr[i];
    for (size_t k = 0; k < w->J.nnz; k++) {
        ci[k] = (sunindextype)w->J.col[k];
        v[k] = w->J.val[k];
    }
    return 0;
}

static int jac_fn(realtype t, realtype cj, N_Vector y, N_Vector yp, N_Vector r, SUNMatrix J,
                  void *ud, N_Vector t1, N_Vector t2, N_Vector t3)
{
    (void)r, (void)t1, (void)t2, (void)t3;
    ws *w = ud;
    return assemble(w, t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), 1.0, cj, NULL, J);
}

static int root_fn(realtype t, N_Vector y, N_Vector yp, realtype *g, void *ud)
{
    ws *w = ud;
    smc_model_roots(w->m, t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), g);
    return 0;
}

static void err_fn(int code, const char *module, const char *function, char *msg, void *ud)
{
    ws *w = ud;
    snprintf(w->idamsg, sizeof w->idamsg, "%s/%s (%d): %s", module, function, code, msg);
}

static void ws_free(ws *w)
{
    if (w->ida)
        IDAFree(&w->ida);
    for (int k = 0; k < KLU_N; k++) {
        if (w->LS[k])
            SUNLinSolFree(w->LS[k]);
        if (w->A[k])
            SUNMatDestroy(w->A[k]);
    }
    N_Vector v[5] = {w->y, w->yp, w->id, w->x, w->rhs};
    for (int i = 0; i < 5; i++)
        if (v[i])
            N_VDestroy(v[i]);
    free(w->F0);
    free(w->F1);
    if (w->yS)
        N_VDestroyVectorArray(w->yS, (int)w->ns);
    if (w->ypS)
        N_VDestroyVectorArray(w->ypS, (int)w->ns);
    free(w->ys);
    free(w->yp_before);
    smc_twins_free(w->tw);
    free(w->Jy);
    free(w->jy);
    free(w->last);
    free(w->last_gen);
    free(w->zero);
    smc_jac_release(&w->J);
    if (w->ctx)
        SUNContext_Free(&w->ctx);
}

/* Vectors, the sparsity pattern (recorded once), matrices and KLU (AMD ordering). */
static int ws_init(ws *w, smc_model *m, smc_error *err)
{
    memset(w, 0, sizeof *w);
    w->m = m;
    w->nan_t = INFINITY;
    size_t n = smc_model_size(m);
    if (SUNContext_Create(NULL, &w->ctx))
        return smc_error_set(err, SMC_ENOMEM, "SUNContext_Create failed");
    w->y = N_VNew_Serial((sunindextype)n, w->ctx);
    w->yp = N_VNew_Serial((sunindextype)n, w->ctx);
    w->id = N_VNew_Serial((sunindextype)n, w->ctx);
    w->x = N_VNew_Serial((sunindextype)n, w->ctx);
    w->rhs = N_VNew_Serial((sunindextype)n, w->ctx);
    w->F0 = malloc(n * sizeof *w->F0);
    w->F1 = malloc(n * sizeof *w->F1);
    if (!w->y || !w->yp || !w->id || !w->x || !w->rhs || !w->F0 || !w->F1)
        return smc_error_set(err, SMC_ENOMEM, "solver: out of memory (%zu unknowns)", n);
    N_Vector tuned[5] = {w->y, w->yp, w->id, w->x, w->rhs}; /* IDAS clones y and yp: its vectors too */
    for (size_t i = 0; i < sizeof tuned / sizeof *tuned; i++)
        smc_kernels_vector(tuned[i]);
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp);
    smc_model_initial_state(m, y);
    smc_model_id(m, N_VGetArrayPointer(w->id)); /* the t0 rate projection needs it */
    N_VConst(0.0, w->yp);
    smc_jac_begin_pattern(&w->J, n);
    smc_model_jacobian(m, 0.0, y, yp, 1.0, 1.0, &w->J);
    if (smc_jac_finish_pattern(&w->J))
        return smc_error_set(err, SMC_ENOMEM, "solver: out of memory for the Jacobian pattern");
    for (int k = 0; k < KLU_N; k++) {
        w->A[k] = SUNSparseMatrix((sunindextype)n, (sunindextype)n, (sunindextype)w->J.nnz, CSR_MAT, w->ctx);
        if (!w->A[k])
            return smc_error_set(err, SMC_ENOMEM, "solver: out of memory for sparse matrices");
        smc_kernels_sparse(w->A[k]);
        w->LS[k] = SUNLinSol_KLU(w->y, w->A[k], w->ctx);
        if (!w->LS[k])
            return smc_error_set(err, SMC_ENOMEM, "solver: KLU linear solver could not be created");
        SUNLinSol_KLUSetOrdering(w->LS[k], 0); /* AMD: COLAMD fills the arrow-shaped blocks */
        smc_kernels_klu(w->LS[k]);
    }
    return SMC_OK;
}

/* Assemble and factor the matrix of a solve (see sparse_solve); returns the
 * KLU slot for sparse_back_solve.  One solver per kind of matrix (rate
 * projection; equilibrium correction and statics), so that KLU's
 * refactorisation reuses pivots of a similar matrix; should a
 * refactorisation still meet a zero pivot, factor afresh once. */
static int sparse_factor(ws *w, double t, const double *y, const double *yp, double a, double b, int pin_diff,
                         int *slot)
{
    int k = a == 0 && b == 1 ? KLU_PROJ : KLU_CORR;
    SUNMatrix A = w->A[k];
    SUNLinearSolver LS = w->LS[k];
    if (assemble(w, t, y, yp, a, b, pin_diff ? N_VGetArrayPointer(w->id) : NULL, A))
        return SMC_EINVAL;
    if (SUNLinSolSetup(LS, A)) {
        SUNLinSol_KLUReInit(LS, A, (sunindextype)w->J.nnz, SUNKLU_REINIT_PARTIAL);
        if (SUNLinSolSetup(LS, A))
            return SMC_ESOLVER;
    }
    *slot = k;
    return SMC_OK;
}

/* x = A^-1 rhs with the factors of sparse_factor. */
static int sparse_back_solve(ws *w, int slot)
{
    return SUNLinSolSolve(w->LS[slot], w->A[slot], w->x, w->rhs, 0.0) ? SMC_ESOLVER : SMC_OK;
}

/* Solve A x = rhs with a freshly assembled matrix; with pin_diff the
 * differential rows become unit rows (their unknowns held fixed). */
static int sparse_solve(ws *w, double t, const double *y, const double *yp, double a, double b,
                        int pin_diff)
{
    int slot, rc = sparse_factor(w, t, y, yp, a, b, pin_diff, &slot);
    return rc ? rc : sparse_back_solve(w, slot);
}

/* Consistent rates for the current modes (see solver.h). */
static int project_rates(ws *w, double t, smc_error *err)
{
    size_t n = smc_model_size(w->m);
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp);
    double *id = N_VGetArrayPointer(w->id), *rhs = N_VGetArrayPointer(w->rhs);
    double dt = 1e-7 * fmax(1.0, fabs(t));
    N_VConst(0.0, w->x);
    double *zero = N_VGetArrayPointer(w->x);
    if (smc_model_residual(w->m, t, y, zero, w->F0) || smc_model_residual(w->m, t + dt, y, zero, w->F1))
        return smc_error_set(err, SMC_ENUMERIC, "non-finite residual at t = %.6g s (restart)", t);
    for (size_t k = 0; k < n; k++)
        rhs[k] = id[k] > 0 ? -w->F0[k] : -(w->F1[k] - w->F0[k]) / dt;
    if (sparse_solve(w, t, y, yp, 0.0, 1.0, 0))
        return smc_error_set(err, SMC_ESOLVER, "consistent-rate solve failed at t = %.6g s (singular tangent?)", t);
    N_VScale(1.0, w->x, w->yp);
    return SMC_OK;
}

/* Restore g(y) = 0 on the algebraic rows with the fibre states held: the
 * state IDA interpolated at an event satisfies it only to its tolerance, and a
 * restart with a tiny first step turns that defect into huge rates. */
static int correct_algebraic(ws *w, double t, smc_error *err)
{
    size_t n = smc_model_size(w->m);
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp);
    double *id = N_VGetArrayPointer(w->id), *rhs = N_VGetArrayPointer(w->rhs), *dx = N_VGetArrayPointer(w->x);
    double gmax = 0;
    for (int it = 0; it < 30; it++) { /* a few; the smoothed ground contact may want more */
        if (smc_model_residual(w->m, t, y, yp, w->F0))
            return smc_error_set(err, SMC_ENUMERIC, "non-finite residual at t = %.6g s (restart)", t);
        gmax = 0;
        for (size_t k = 0; k < n; k++) {
            rhs[k] = id[k] > 0 ? 0.0 : -w->F0[k];
            gmax = fmax(gmax, fabs(rhs[k]));
        }
        if (gmax < 1e-9) /* IDA left it balanced to its own tolerance: nothing to do */
            break;
        int rc = sparse_solve(w, t, y, yp, 0.0, 0.0, 1);
        if (rc)
            return smc_error_set(err, SMC_ESOLVER, "equilibrium correction failed at t = %.6g s (%s)", t,
                                 rc == SMC_EINVAL ? "Jacobian entry outside the pattern" : "singular equilibrium tangent");
        for (size_t k = 0; k < n; k++)
            y[k] += dx[k];
    }
    if (gmax > 1e-8)
        return smc_error_set(err, SMC_ESOLVER, "equilibrium correction did not converge at t = %.6g s "
                             "(residual %.3g after 30 Newton steps)", t, gmax);
    return SMC_OK;
}

/* Active-set iteration: modes from rates, rates from modes, until they agree. */
static int select_modes(ws *w, double t, int *entered, smc_error *err)
{
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp);
    for (int it = 0; it < MAX_MODE_ITERS; it++) {
        int rc = project_rates(w, t, err);
        if (rc)
            return rc;
        int ch = smc_model_update_modes(w->m, t, y, yp, entered);
        w->st.mode_changes += ch;
        if (!ch)
            return SMC_OK;
    }
    return project_rates(w, t, err);
}

/* Scalar tolerances, or a vector where an unknown is not strain-sized
 * (smc_model_atol_scale: a viscoelastic overstress in MPa, whose 1e-8 MPa
 * absolute tolerance cost 8,215 error-test failures in 10,146 steps of a
 * 3-cycle run, against 166 in 1,982 with it scaled to a strain's). */
static int set_tolerances(ws *w, const smc_params *p)
{
    N_Vector atol = N_VClone(w->y);
    if (!atol)
        return -1;
    double *a = N_VGetArrayPointer(atol);
    int unit = smc_model_atol_scale(w->m, a), bad;
    if (unit)
        bad = IDASStolerances(w->ida, p->solver.rtol, p->solver.atol);
    else {
        N_VScale(p->solver.atol, atol, atol);
        bad = IDASVtolerances(w->ida, p->solver.rtol, atol);
    }
    N_VDestroy(atol);
    return bad;
}

/* The algebraic unknowns stay in IDA's error test: with IDASetSuppressAlg
 * their step-to-step history went unchecked and, where the SMP softens fast
 * (zeta 0.4 -> 0.2 within 2 s, cycle 4 of a 5-cycle run), outputs interpolated
 * from it jumped by several mm. */
static int ida_setup(ws *w, const smc_params *p, smc_error *err)
{
    w->ida = IDACreate(w->ctx);
    if (!w->ida)
        return smc_error_set(err, SMC_ENOMEM, "IDACreate failed");
    int bad = IDASetErrHandlerFn(w->ida, err_fn, w) || IDAInit(w->ida, res_fn, 0.0, w->y, w->yp) ||
              set_tolerances(w, p) || IDASetUserData(w->ida, w) ||
              IDASetLinearSolver(w->ida, w->LS[KLU_IDA], w->A[KLU_IDA]) || IDASetJacFn(w->ida, jac_fn) ||
              IDASetId(w->ida, w->id) ||
              IDASetMaxNumSteps(w->ida, p->solver.max_steps);
    if (!bad && p->solver.max_step_s > 0)
        bad = IDASetMaxStep(w->ida, p->solver.max_step_s);
    size_t nr = smc_model_nroots(w->m);
    if (!bad && nr) {
        int *dir = malloc(nr * sizeof *dir);
        if (!dir)
            return smc_error_set(err, SMC_ENOMEM, "solver: out of memory");
        for (size_t k = 0; k < nr; k++)
            dir[k] = -1;
        bad = IDARootInit(w->ida, (int)nr, root_fn) || IDASetRootDirection(w->ida, dir);
        free(dir);
    }
    if (bad)
        return smc_error_set(err, SMC_ESOLVER, "IDA set-up failed: %s", w->idamsg);
    return SMC_OK;
}

static void add_stats(ws *w)
{
    long v;
    if (!IDAGetNumSteps(w->ida, &v)) w->st.steps += v;
    if (!IDAGetNumResEvals(w->ida, &v)) w->st.res_evals += v;
    if (!IDAGetNumJacEvals(w->ida, &v)) w->st.jac_evals += v;
    if (!IDAGetNumNonlinSolvIters(w->ida, &v)) w->st.nonlin_iters += v;
    if (!IDAGetNumNonlinSolvConvFails(w->ida, &v)) w->st.nonlin_fails += v;
    if (!IDAGetNumErrTestFails(w->ida, &v)) w->st.err_fails += v;
}

/* A root IDA located but the active-set step did not act on would be found
 * again at once: apply the switch it stands for. */
static int honour_roots(ws *w, double t, int *entered, smc_error *err)
{
    size_t nr = smc_model_nroots(w->m);
    int *info = malloc(nr * sizeof *info), n = 0;
    if (!info)
        return smc_error_set(err, SMC_ENOMEM, "solver: out of memory");
    if (!IDAGetRootInfo(w->ida, info))
        n = smc_model_apply_roots(w->m, info);
    free(info);
    *entered += n;
    w->st.mode_changes += n;
    return n ? project_rates(w, t, err) : SMC_OK;
}

static int sens_restart(ws *w, double t, smc_error *err);
static int sens_event_times(ws *w, double t, double *dtau);
static void sens_jump(ws *w, const double *dtau);

/* Re-decide modes and restart IDA with the last step size.  With
 * sensitivities, an event found by a root moves with the parameters: the
 * state's rates jump there, so its sensitivities jump by
 * (yp- - yp+) dtau/dp (sens_event_times before the modes change, sens_jump
 * after). */
static int restart(ws *w, double t, int at_root, smc_error *err)
{
    realtype h = 0;
    IDAGetLastStep(w->ida, &h);
    add_stats(w);
    smc_model_set_drive_from(w->m, t); /* from here on: the segment after t */
    w->jt = NAN; /* the modes may change: the cached dF/dy with them */
    int entered = 0, rc = correct_algebraic(w, t, err), jump = 0;
    if (!rc && w->ns && IDAGetSens(w->ida, &(realtype){t}, w->yS))
        rc = smc_error_set(err, SMC_ESOLVER, "IDAGetSens failed at t = %.6g s: %s", t, w->idamsg);
    if (!rc && w->ns && at_root)
        jump = sens_event_times(w, t, w->dtau);
    smc_model_snapshot_modes(w->m);
    if (!rc)
        rc = select_modes(w, t, &entered, err);
    if (!rc && at_root)
        rc = honour_roots(w, t, &entered, err);
    if (rc)
        return rc;
    smc_model_mark_branches(w->m, t, N_VGetArrayPointer(w->y), N_VGetArrayPointer(w->yp));
    if (jump)
        sens_jump(w, w->dtau);
    size_t nz = w->ns ? smc_model_completed_states(w->m, t, N_VGetArrayPointer(w->y), N_VGetArrayPointer(w->yp),
                                                   w->zero) : 0;
    for (size_t i = 0; i < w->ns; i++)
        for (size_t k = 0; k < nz; k++)
            N_VGetArrayPointer(w->yS[i])[w->zero[k]] = 0.0;
    if (IDAReInit(w->ida, t, w->y, w->yp))
        return smc_error_set(err, SMC_ESOLVER, "IDAReInit failed at t = %.6g s: %s", t, w->idamsg);
    if ((rc = sens_restart(w, t, err)))
        return rc;
    if (entered)
        h = fmin(h > 0 ? h : INFINITY, 1e-3 * smc_model_band_time(w->m, t));
    if (h > 0)
        IDASetInitStep(w->ida, h);
    return SMC_OK;
}

/* ---- forward sensitivities ------------------------------------------------- */

/* The step of a directional difference along sv from y (the root functions
 * at an event; the rates in sens_update): relative change 1e-5 of every
 * component (measured against max(|y_k|, 1e-3 ymax), ymax = vec_scale(y)),
 * the tightest binding: smaller steps
 * drown the difference in round-off; larger ones carry a fibre near xi = 0,
 * whose reverse law holds eps_t / xi, off its linear range. */
static double state_step(const double *y, double ymax, const double *sv, size_t n)
{
    double r = 0;
    for (size_t k = 0; k < n; k++)
        r = fmax(r, fabs(sv[k]) / fmax(fabs(y[k]), 1e-3 * ymax));
    return 1e-5 / fmax(r, 1e-5);
}

/* max(1, max_k |v_k|): state_step's scale of v. */
static double vec_scale(const double *v, size_t n)
{
    double m = 1;
    for (size_t k = 0; k < n; k++)
        m = fmax(m, fabs(v[k]));
    return m;
}

/* The step of a live parameter's forward difference: 1e-5 |p| (1e-5 at p = 0). */
static double live_step(double p0)
{
    return p0 != 0 ? 1e-5 * fabs(p0) : 1e-5;
}

/* g_y s + g_y' sp + g_p of root r along parameter i (g0: the roots at y). */
static double root_direction(ws *w, double t, size_t i, size_t r, const double *y, const double *yp)
{
    size_t n = smc_model_size(w->m);
    const double *sv = N_VGetArrayPointer(w->yS[i]), *spv = N_VGetArrayPointer(w->ypS[i]);
    double d = state_step(y, vec_scale(y, n), sv, n);
    for (size_t k = 0; k < n; k++) {
        w->ys[k] = y[k] + d * sv[k];
        w->yps[k] = yp[k] + d * spv[k];
    }
    smc_model_roots(w->m, t, w->ys, w->yps, w->g1);
    double gs = (w->g1[r] - w->g0[r]) / d;
    if (smc_twins_has(w->tw, i))
        return gs + smc_twins_root_dp(w->tw, w->m, i, t, y, yp, w->g0, r);
    double *field = smc_model_param_field(w->m, w->soff[i]), p0 = *field, dp = live_step(p0);
    *field = p0 + dp;
    smc_model_roots(w->m, t, y, yp, w->g1);
    *field = p0;
    return gs + (w->g1[r] - w->g0[r]) / dp;
}

/* dF/dy at (t, y, yp) into w->Jy, for the state part of the sensitivity
 * residuals: the Newton iterations' Jacobian (analytic but for the fibre
 * rows' law derivatives, forward differences within 1.4e-4 of central
 * ones), assembled with a = 1, b = 0 (a F_y + b F_y' on the differential
 * rows, F_y on the algebraic ones). */
static int jac_split(ws *w, double t, const double *y, const double *yp)
{
    size_t n = smc_model_size(w->m);
    if (t == w->jt && !memcmp(w->jy, y, n * sizeof *y) && !memcmp(w->jy + n, yp, n * sizeof *yp))
        return 0; /* the staggered corrector's iterations share the point */
    smc_jac_zero(&w->J);
    smc_model_jacobian(w->m, t, y, yp, 1.0, 0.0, &w->J);
    if (w->J.miss)
        return -1;
    memcpy(w->Jy, w->J.val, w->J.nnz * sizeof *w->Jy);
    memcpy(w->jy, y, n * sizeof *y);
    memcpy(w->jy + n, yp, n * sizeof *yp);
    w->jt = t;
    w->jgen++;
    w->yp_scale = vec_scale(yp, n);
    return 0;
}

/* out = F_y s from jac_split. */
static void jac_apply(const ws *w, const double *sv, double *out)
{
    const struct smc_jac *J = &w->J;
    for (size_t r = 0; r < J->n; r++) {
        double a = 0;
        for (size_t k = J->rowptr[r]; k < J->rowptr[r + 1]; k++)
            a += w->Jy[k] * sv[J->col[k]];
        out[r] = a;
    }
}

/* out += (F(y, yp + d dir) - F) / d with the model as it stands (dir NULL:
 * the rates as they are). */
static int add_rate_difference(ws *w, double t, const double *y, const double *yp, const double *dir, double d,
                               const double *F, double *out)
{
    size_t n = smc_model_size(w->m);
    for (size_t k = 0; k < n; k++)
        w->yps[k] = yp[k] + (dir ? d * dir[k] : 0.0);
    int rc = smc_model_residual(w->m, t, y, w->yps, w->Fs);
    for (size_t k = 0; k < n; k++)
        out[k] += (w->Fs[k] - F[k]) / d;
    return rc;
}

/* out += F_p_i + F_y' sp (sp NULL: F_p_i) at (t, y, yp): across the twins
 * (central), or for a live parameter one forward difference
 * F(y, yp + d sp; p + d) - F(y, yp; p) over d, d = 1e-5 |p| (1e-5 at p = 0).
 * The residual is affine in the rates, so their part is exact for any d. */
static int add_param_part(ws *w, double t, size_t i, const double *y, const double *yp, const double *spv,
                          const double *F, double *out)
{
    if (smc_twins_has(w->tw, i))
        return smc_twins_add_residual(w->tw, w->m, i, t, y, yp, spv, F, out);
    double *field = smc_model_param_field(w->m, w->soff[i]), p0 = *field;
    double d = live_step(p0);
    *field = p0 + d;
    int rc = add_rate_difference(w, t, y, yp, spv, d, F, out);
    *field = p0;
    return rc;
}

/* The sensitivity residual F_y s + F_y' sp + F_p_i (sp NULL: without the
 * rate term), linear in (s, sp): F_y s from the Jacobian (after jac_split
 * at the same point), the rest by differences in the rates and the
 * parameter only.  Directional differences along s were tried first:
 * near a fibre's xi = 0 (reverse law eps_t' = (eps_t / xi) xi') no step in
 * y is both inside the linear range and above round-off, and IDAS's
 * sensitivity corrector failed to converge there. */
static int sens_fresh(ws *w, double t, size_t i, const double *y, const double *yp, const double *F,
                      const double *sv, const double *spv, double *out)
{
    jac_apply(w, sv, out);
    return add_param_part(w, t, i, y, yp, spv, F, out);
}

/* The same residual from the parameter's last one at this point (r0 at
 * (s0, sp0)), by linearity: r0 + F_y (s - s0) + F_y' (sp - sp0), the rate
 * part by one difference of the base residual (F_y' is exact in it, as in
 * add_param_part), so that F_p is not formed again: a twin's costs two
 * residuals, and IDAS's staggered corrector asks twice per step. */
static int sens_update(ws *w, double t, const double *y, const double *yp, const double *F, const double *sv,
                       const double *spv, const double *last, double *out)
{
    size_t n = smc_model_size(w->m);
    const double *s0 = last, *sp0 = last + n, *r0 = last + 2 * n;
    double dmax = 0;
    for (size_t k = 0; k < n; k++)
        w->ys[k] = sv[k] - s0[k];
    jac_apply(w, w->ys, out);
    for (size_t k = 0; k < n; k++) {
        out[k] += r0[k];
        w->ys[k] = spv ? spv[k] - sp0[k] : 0.0;
        dmax = fmax(dmax, fabs(w->ys[k]));
    }
    if (dmax == 0)
        return 0;
    /* ys holds the rate change; the difference works in yps and Fs */
    return add_rate_difference(w, t, y, yp, w->ys, state_step(yp, w->yp_scale, w->ys, n), F, out);
}

/* sens_fresh at a new point, sens_update at one parameter i was evaluated
 * at already (with the rates, or without them as before). */
static int sens_direction(ws *w, double t, size_t i, const double *y, const double *yp, const double *F,
                          const double *sv, const double *spv, double *out)
{
    size_t n = smc_model_size(w->m);
    double *last = w->last + 3 * n * i;
    int with_rates = spv != NULL, rc;
    if (w->last_gen[i] == 2 * w->jgen + (unsigned long)with_rates)
        rc = sens_update(w, t, y, yp, F, sv, spv, last, out);
    else
        rc = sens_fresh(w, t, i, y, yp, F, sv, spv, out);
    memcpy(last, sv, n * sizeof *sv);
    if (spv)
        memcpy(last + n, spv, n * sizeof *spv);
    memcpy(last + 2 * n, out, n * sizeof *out);
    w->last_gen[i] = rc ? 0 : 2 * w->jgen + (unsigned long)with_rates; /* no update from a failed one */
    return rc;
}

static int resS_fn(int Ns, realtype t, N_Vector y, N_Vector yp, N_Vector r, N_Vector *yS, N_Vector *ypS,
                   N_Vector *rS, void *ud, N_Vector t1, N_Vector t2, N_Vector t3)
{
    (void)t1, (void)t2, (void)t3;
    ws *w = ud;
    if (jac_split(w, t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp)))
        return -1;
    for (int i = 0; i < Ns; i++)
        if (sens_direction(w, t, (size_t)i, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), N_VGetArrayPointer(r),
                           N_VGetArrayPointer(yS[i]), N_VGetArrayPointer(ypS[i]), N_VGetArrayPointer(rS[i])))
            return 1;
    return 0;
}

/* Consistent sensitivities for the current modes, as correct_algebraic and
 * project_rates do for the state: the algebraic part of s solves the
 * linearised equilibrium with the differential part held, then the rates
 * sp solve F_yp sp = -(F_y s + F_p) on the differential rows (after an
 * event's jump, restart). */
static int sens_consistent(ws *w, double t, smc_error *err)
{
    size_t n = smc_model_size(w->m);
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp), *id = N_VGetArrayPointer(w->id);
    double *rhs = N_VGetArrayPointer(w->rhs), *x = N_VGetArrayPointer(w->x);
    if (smc_model_residual(w->m, t, y, yp, w->F0))
        return smc_error_set(err, SMC_ENUMERIC, "non-finite residual at t = %.6g s (sensitivities)", t);
    if (jac_split(w, t, y, yp))
        return smc_error_set(err, SMC_ESOLVER, "sensitivities: Jacobian entry outside its pattern at t = %.6g s", t);
    for (int pass = 0; pass < 2; pass++) { /* 0: algebraic part of s, 1: rates; one factorisation each */
        int slot;
        if (sparse_factor(w, t, y, yp, 0.0, pass ? 1.0 : 0.0, !pass, &slot))
            return smc_error_set(err, SMC_ESOLVER, "sensitivity projection failed at t = %.6g s", t);
        for (size_t i = 0; i < w->ns; i++) {
            double *sv = N_VGetArrayPointer(w->yS[i]);
            if (sens_direction(w, t, i, y, yp, w->F0, sv, NULL, w->F1))
                return smc_error_set(err, SMC_ENUMERIC, "non-finite residual at t = %.6g s (sensitivities)", t);
            for (size_t k = 0; k < n; k++)
                rhs[k] = (id[k] > 0) == pass ? -w->F1[k] : 0.0;
            if (sparse_back_solve(w, slot))
                return smc_error_set(err, SMC_ESOLVER, "sensitivity projection failed at t = %.6g s", t);
            if (!pass)
                for (size_t k = 0; k < n; k++)
                    sv[k] += x[k];
            else
                N_VScale(1.0, w->x, w->ypS[i]);
        }
    }
    return SMC_OK;
}

static int sens_setup(ws *w, const smc_solve_opts *o, const smc_params *p, smc_error *err)
{
    if (!o->nsens)
        return SMC_OK;
    size_t n = smc_model_size(w->m);
    w->ns = o->nsens;
    w->soff = o->sens_offsets;
    w->yS = N_VCloneVectorArray((int)w->ns, w->y);
    w->ypS = N_VCloneVectorArray((int)w->ns, w->y);
    size_t nr = smc_model_nroots(w->m);
    w->ys = malloc(3 * n * sizeof *w->ys);
    w->yp_before = malloc((n + 2 * nr + w->ns + 1) * sizeof *w->yp_before);
    w->Jy = malloc((w->J.nnz + 1) * sizeof *w->Jy);
    w->jy = malloc(2 * n * sizeof *w->jy);
    w->zero = malloc((n + 1) * sizeof *w->zero);
    w->last = malloc(3 * n * w->ns * sizeof *w->last);
    w->last_gen = calloc(w->ns, sizeof *w->last_gen);
    w->jt = NAN;
    w->jgen = 1; /* tags are 2 jgen (+ 1 with rates) >= 2: last_gen 0 matches no point */
    double *atol = malloc(w->ns * sizeof *atol);
    if (!w->yS || !w->ypS || !w->ys || !w->yp_before || !w->Jy || !w->jy || !w->zero || !w->last ||
        !w->last_gen || !atol) {
        free(atol);
        return smc_error_set(err, SMC_ENOMEM, "solver: out of memory for sensitivities");
    }
    w->yps = w->ys + n;
    w->Fs = w->yps + n;
    w->g0 = w->yp_before + n;
    w->g1 = w->g0 + nr;
    w->dtau = w->g1 + nr;
    int rc = smc_twins_alloc(w->m, w->pr, N_VGetArrayPointer(w->y), w->soff, w->ns, &w->tw, err);
    for (size_t i = 0; i < w->ns; i++) {
        N_VConst(0.0, w->yS[i]); /* the flat start does not depend on the law constants */
        if (!rc && smc_twins_has(w->tw, i)) /* but on the geometry and the drive */
            smc_twins_initial(w->tw, i, N_VGetArrayPointer(w->id), N_VGetArrayPointer(w->yS[i]));
        atol[i] = p->solver.atol;
    }
    if (!rc)
        rc = sens_consistent(w, 0.0, err);
    /* Sensitivities stay out of the error test: with them in, the
     * self-accommodated cycle takes 7.5x the steps (a 9-key gradient 40x one
     * run instead of 6.6x).  Their error then follows the state's steps: a
     * derivative at the noise level, d settled / d T_g (3e-4 mm/degC),
     * moves by up to 3e-4 with the other keys of its run. */
    if (!rc && (IDASensInit(w->ida, (int)w->ns, IDA_STAGGERED, resS_fn, w->yS, w->ypS) ||
                IDASensSStolerances(w->ida, p->solver.rtol, atol) || IDASetSensErrCon(w->ida, SUNFALSE) ||
                IDASetSensMaxNonlinIters(w->ida, 10)))
        rc = smc_error_set(err, SMC_ESOLVER, "IDAS sensitivity set-up failed: %s", w->idamsg);
    free(atol);
    return rc;
}

/* After an event (restart took the sensitivities IDAS carried before its
 * IDAReInit): made consistent with the new modes again. */
static int sens_restart(ws *w, double t, smc_error *err)
{
    if (!w->ns)
        return SMC_OK;
    int rc = sens_consistent(w, t, err);
    if (!rc && IDASensReInit(w->ida, IDA_STAGGERED, w->yS, w->ypS))
        rc = smc_error_set(err, SMC_ESOLVER, "IDASensReInit failed at t = %.6g s: %s", t, w->idamsg);
    return rc;
}

/* At a root event, before the modes change: dtau/dp_i of the root g that
 * fired, -(g_y s_i + g_yp sp_i + g_p_i) / (g_y yp + g_t), by directional
 * differences of the root functions; also keeps yp- for sens_jump.
 * Returns 0 when no root qualifies (then nothing jumps). */
static int sens_event_times(ws *w, double t, double *dtau)
{
    size_t n = smc_model_size(w->m), nr = smc_model_nroots(w->m);
    int *info = malloc((nr + 1) * sizeof *info), r = -1;
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp);
    if (!info || IDAGetRootInfo(w->ida, info)) {
        free(info);
        return 0;
    }
    for (size_t k = 0; k < nr && r < 0; k++)
        if (info[k])
            r = (int)k;
    free(info);
    if (r < 0 || IDAGetSensDky(w->ida, t, 1, w->ypS))
        return 0;
    memcpy(w->yp_before, yp, n * sizeof *yp);
    smc_model_roots(w->m, t, y, yp, w->g0);
    double dt = 1e-7 * fmax(1.0, fabs(t)); /* g along the trajectory: y + dt yp at t + dt */
    for (size_t k = 0; k < n; k++)
        w->ys[k] = y[k] + dt * yp[k];
    smc_model_roots(w->m, t + dt, w->ys, yp, w->g1);
    double gdot = (w->g1[r] - w->g0[r]) / dt;
    if (!(fabs(gdot) > 1e-12))
        return 0;
    /* At a band's far edge dtau = -s_xi / xi' (xi reaching 0 or 1 is the
     * event).  Where the surface is vertical in xi there (n < 1), xi' -> 0
     * and so does the rate jump: dtau is then 0/0 and left out.  A fibre
     * leaving its branch because its driving rate reversed has a root in the
     * rates, whose time derivative would need y''; its transformation rate
     * passes through zero there, so the rates hardly jump: no jump either
     * (with one, d max / d rho_SMP under self weight was 10 % off). */
    size_t kx;
    int kind = smc_model_root_kind(w->m, (size_t)r, &kx);
    if (kind == SMC_ROOT_RATE_EXIT)
        return 0;
    double band = smc_model_band_time(w->m, t);
    for (size_t i = 0; i < w->ns; i++) {
        if (kind == SMC_ROOT_BAND_END) { /* the band's edge: xi reaches its end */
            dtau[i] = fabs(yp[kx]) * band > 1e-2 ? -N_VGetArrayPointer(w->yS[i])[kx] / yp[kx] : 0.0;
            continue;
        }
        dtau[i] = -root_direction(w, t, i, (size_t)r, y, yp) / gdot;
    }
    return 1;
}

/* After the modes changed: s_i += (yp- - yp+) dtau_i on the differential
 * unknowns (sens_consistent then restores the algebraic part). */
static void sens_jump(ws *w, const double *dtau)
{
    size_t n = smc_model_size(w->m);
    const double *yp = N_VGetArrayPointer(w->yp), *id = N_VGetArrayPointer(w->id);
    for (size_t i = 0; i < w->ns; i++) {
        double *sv = N_VGetArrayPointer(w->yS[i]);
        for (size_t k = 0; k < n; k++)
            if (id[k] > 0)
                sv[k] += (w->yp_before[k] - yp[k]) * dtau[i];
    }
}

/* d deflection / d p_i at the current sample: the deflection along s_i. */
static void record_sens(ws *w, smc_trajectory *tr, double t)
{
    size_t n = smc_model_size(w->m), k = tr->n - 1;
    realtype tt = t;
    const double *y = N_VGetArrayPointer(w->y);
    IDAGetSens(w->ida, &tt, w->yS);
    for (size_t i = 0; i < w->ns; i++) {
        const double *sv = N_VGetArrayPointer(w->yS[i]);
        double smax = 0, f[2];
        for (size_t j = 0; j < n; j++)
            smax = fmax(smax, fabs(sv[j]));
        double e = smax > 0 ? 1e-6 / smax : 1.0;
        for (int sgn = 0; sgn < 2; sgn++) {
            for (size_t j = 0; j < n; j++)
                w->ys[j] = y[j] + (sgn ? e : -e) * sv[j];
            f[sgn] = smc_beam_deflection(smc_model_beam(w->m), w->ys);
        }
        tr->ddefl_dp[k * w->ns + i] = (f[1] - f[0]) / (2 * e);
    }
}

/* ---- output ---------------------------------------------------------------- */

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Uniform samples plus the shape times, sorted, de-duplicated, inside [0, t_end]. */
static int output_times(const smc_protocol *pr, const smc_solve_opts *o, double **out, size_t *n)
{
    double te = smc_protocol_t_end(pr), t0 = pr->t[0];
    size_t ns = o->samples < 2 ? 2 : o->samples, k = 0;
    double *t = malloc((ns + 1 + o->nshape_times) * sizeof *t);
    if (!t)
        return SMC_ENOMEM;
    for (size_t i = 0; i <= ns; i++)
        t[k++] = t0 + (te - t0) * (double)i / ns;
    for (size_t i = 0; i < o->nshape_times; i++)
        if (o->shape_times[i] >= t0 && o->shape_times[i] <= te)
            t[k++] = o->shape_times[i];
    qsort(t, k, sizeof *t, cmp_double);
    size_t u = 0;
    for (size_t i = 0; i < k; i++)
        if (u == 0 || t[i] - t[u - 1] > 1e-9 * (1 + fabs(t[i])))
            t[u++] = t[i];
    *out = t;
    *n = u;
    return SMC_OK;
}

static int traj_alloc_map(smc_trajectory *tr, const smc_section *sec, size_t nshape)
{
    tr->ncell = sec->n_cell;
    tr->cell_y = calloc(tr->ncell + 1, sizeof(double));
    tr->cell_z = calloc(tr->ncell + 1, sizeof(double));
    tr->cell_T = calloc(tr->ncell * nshape + 1, sizeof(double));
    if (!tr->cell_y || !tr->cell_z || !tr->cell_T)
        return SMC_ENOMEM;
    for (size_t c = 0; c < tr->ncell; c++) {
        tr->cell_y[c] = sec->cell[c].y_mm;
        tr->cell_z[c] = sec->cell[c].z_mm;
    }
    return SMC_OK;
}

static int traj_alloc(smc_trajectory *tr, size_t nsamp, size_t nshape, size_t npts)
{
    tr->s = calloc(nsamp, sizeof *tr->s);
    tr->shape_t = calloc(nshape + 1, sizeof(double));
    tr->shape_s = calloc(npts, sizeof(double));
    tr->shape_x = calloc(nshape * npts + 1, sizeof(double));
    tr->shape_y = calloc(nshape * npts + 1, sizeof(double));
    tr->npts = npts;
    return tr->s && tr->shape_t && tr->shape_s && tr->shape_x && tr->shape_y ? SMC_OK : SMC_ENOMEM;
}

void smc_trajectory_free(smc_trajectory *tr)
{
    if (!tr)
        return;
    free(tr->s);
    free(tr->shape_t);
    free(tr->shape_s);
    free(tr->shape_x);
    free(tr->shape_y);
    free(tr->cell_y);
    free(tr->cell_z);
    free(tr->cell_T);
    free(tr->ddefl_dp);
    free(tr);
}

static int is_shape_time(const smc_solve_opts *o, double t)
{
    for (size_t i = 0; i < o->nshape_times; i++)
        if (fabs(o->shape_times[i] - t) <= 1e-9 * (1 + fabs(t)))
            return 1;
    return 0;
}

static void record(ws *w, smc_trajectory *tr, const smc_solve_opts *o, double t)
{
    const smc_beam *b = smc_model_beam(w->m);
    const double *y = N_VGetArrayPointer(w->y);
    smc_sample *s = &tr->s[tr->n++];
    if (w->ns)
        record_sens(w, tr, t);
    s->t_s = t;
    s->T_C = smc_model_temperature(w->m, t, NULL);
    s->current_A = w->pr ? smc_protocol_current(w->pr, t) : 0.0;
    s->deflection_mm = smc_beam_deflection(b, y);
    s->kappa_mid_per_mm = smc_beam_kappa(b, y, b->ne / 2);
    smc_model_means(w->m, t, y, &s->xi_mean, &s->zeta_mean);
    /* a sample at a knot reports the drive after it, as current_A (the step
     * that ended there integrated the one before) */
    double t_from = smc_model_drive_from(w->m);
    smc_model_set_drive_from(w->m, t);
    smc_model_thermal_sample(w->m, t, y, N_VGetArrayPointer(w->yp), &s->heat);
    if (o->on_sample)
        o->on_sample(o->progress_user, w->m, t, y, N_VGetArrayPointer(w->yp));
    smc_model_set_drive_from(w->m, t_from);
    if (!is_shape_time(o, t))
        return;
    size_t k = tr->nshape++;
    tr->shape_t[k] = t;
    smc_model_cell_temperatures(w->m, t, y, tr->cell_T + k * tr->ncell);
    for (size_t j = 0; j < tr->npts; j++) {
        tr->shape_s[j] = b->L * j / (tr->npts - 1);
        smc_beam_point(b, y, tr->shape_s[j], &tr->shape_x[k * tr->npts + j], &tr->shape_y[k * tr->npts + j]);
    }
}

/* ---- main loop ---------------------------------------------------------------- */

/* A failure with non-finite residuals at or beyond the time reached is
 * theirs: IDA only cut its step towards them until it gave up. */
static int ida_fail(ws *w, int flag, double t, smc_error *err)
{
    char *name = IDAGetReturnFlagName(flag); /* malloc'd by SUNDIALS */
    int rc = isfinite(w->nan_t) && w->nan_t >= t ? SMC_ENUMERIC : SMC_ESOLVER;
    if (rc == SMC_ENUMERIC)
        smc_error_set(err, rc, "non-finite residual at t = %.6g s: IDA stopped at t = %.6g s (%s)", w->nan_t, t,
                      name ? name : "?");
    else
        smc_error_set(err, rc, "IDA failed at t = %.6g s (%s): %s", t, name ? name : "?",
                      w->idamsg[0] ? w->idamsg : "no detail");
    free(name);
    return rc;
}

static int integrate(ws *w, smc_trajectory *tr, const smc_solve_opts *o, const double *tout,
                     size_t nout, smc_error *err)
{
    double t = tout[0], te = smc_protocol_t_end(w->pr), last_event_t = -INFINITY;
    int same_t = 0;
    record(w, tr, o, t);
    size_t k = 1;
    while (k < nout) {
        double tb = smc_protocol_next_break(w->pr, t);
        IDASetStopTime(w->ida, tb);
        realtype tret = t;
        int flag = IDASolve(w->ida, fmin(tout[k], tb), &tret, w->y, w->yp, IDA_NORMAL);
        if (flag < 0)
            return ida_fail(w, flag, tret, err);
        t = tret;
        while (k < nout && tout[k] <= t + 1e-9 * (1 + fabs(t)))
            record(w, tr, o, tout[k++]);
        if (o->progress)
            o->progress(o->progress_user, t, te);
        int at_break = fabs(t - tb) <= 1e-9 * (1 + fabs(t)) && t < te;
        int stale = !at_break && flag != IDA_ROOT_RETURN && t < te &&
                    smc_model_smp_stale(w->m, t, N_VGetArrayPointer(w->y), N_VGetArrayPointer(w->yp));
        if (flag != IDA_ROOT_RETURN && !at_break && !stale)
            continue;
        w->st.root_events += flag == IDA_ROOT_RETURN;
        w->st.breakpoints += at_break;
        same_t = (t - last_event_t <= 1e-9 * (1 + fabs(t))) ? same_t + 1 : 0;
        last_event_t = t;
        /* Roots that keep coming back a hair before a breakpoint come from the
         * drive's jump seen through interpolated rates: let the breakpoint
         * restart decide instead. */
        if (flag == IDA_ROOT_RETURN && same_t >= 2 && tb - t < 1e-6 * (1 + fabs(tb)) && tb < te)
            continue;
        /* Roots that keep firing a hair before the end of the run (as before
         * a breakpoint, above) need no restart: nothing is integrated after
         * them, and the last outputs take the state reached. */
        if (same_t > MAX_EVENTS_SAME_T && te - t < 1e-6 * (1 + fabs(te))) {
            while (k < nout)
                record(w, tr, o, tout[k++]);
            break;
        }
        if (same_t > MAX_EVENTS_SAME_T)
            return smc_error_set(err, SMC_ESOLVER, "mode switches chatter at t = %.9g s (run ends at %.9g s)", t, te);
        if (o->log && flag == IDA_ROOT_RETURN) {
            int nr = (int)smc_model_nroots(w->m), *info = malloc((size_t)nr * sizeof *info), k0 = 0, k1 = 0;
            if (info && !IDAGetRootInfo(w->ida, info))
                for (int r = 0; r < nr; r++)
                    if (info[r]) {
                        if (r % 2) k1++; else k0++;
                    }
            int first = -1;
            for (int r = 0; info && r < nr; r++)
                if (info[r] && first < 0)
                    first = r;
            smc_log(o->log, SMC_LOG_DEBUG, "roots: %d even, %d odd (first index %d of %d)", k0, k1, first, nr);
            free(info);
        }
        int rc = restart(w, t, flag == IDA_ROOT_RETURN, err);
        if (rc)
            return rc;
        if (o->log) {
            long c[3];
            smc_model_mode_counts(w->m, c);
            smc_log(o->log, SMC_LOG_DEBUG, "event at t = %.6f s (%s): SMA fibres elastic %ld, forward %ld, reverse %ld; %ld steps so far",
                    t, at_break ? "breakpoint" : "root", c[0], c[1], c[2], w->st.steps);
        }
    }
    return SMC_OK;
}

int smc_solve(smc_model *m, const smc_protocol *pr, const smc_solve_opts *o,
              smc_trajectory **out, smc_error *err)
{
    double t_start = now_s(), *tout = NULL;
    size_t nout = 0;
    ws w;
    smc_trajectory *tr = calloc(1, sizeof *tr);
    smc_model_set_temperature(m, pr, 0.0); /* before the initial state, which starts at T(t0) */
    int rc = tr ? ws_init(&w, m, err) : smc_error_set(err, SMC_ENOMEM, "solver: out of memory");
    if (!tr)
        return rc;
    w.pr = pr;
    if (!rc && output_times(pr, o, &tout, &nout))
        rc = smc_error_set(err, SMC_ENOMEM, "solver: out of memory");
    if (!rc && (traj_alloc(tr, nout, o->nshape_times, 4 * (size_t)smc_model_beam(m)->ne + 1) ||
                traj_alloc_map(tr, smc_model_section(m), o->nshape_times)))
        rc = smc_error_set(err, SMC_ENOMEM, "solver: out of memory");
    /* steps from t0 integrate the segments after each knot they start at and
     * before each they end at (a restart moves this on) */
    smc_model_set_drive_from(m, tout ? tout[0] : 0.0);
    if (!rc) /* loads (self-weight) or frozen strains may leave the flat start out of balance */
        rc = correct_algebraic(&w, tout[0], err);
    if (!rc) {
        int entered = 0;
        smc_model_update_modes(m, tout[0], N_VGetArrayPointer(w.y), N_VGetArrayPointer(w.yp), &entered);
        rc = select_modes(&w, tout[0], &entered, err);
    }
    if (!rc)
        rc = ida_setup(&w, smc_model_params(m), err);
    if (!rc && o->nsens && !(tr->ddefl_dp = calloc(nout * o->nsens, sizeof(double))))
        rc = smc_error_set(err, SMC_ENOMEM, "solver: out of memory");
    if (!rc)
        rc = sens_setup(&w, o, smc_model_params(m), err);
    tr->nsens = o->nsens;
    if (!rc)
        rc = integrate(&w, tr, o, tout, nout, err);
    if (w.ida)
        add_stats(&w);
    /* the protocol is the caller's: do not keep pointing at it */
    smc_model_set_temperature(m, NULL, smc_model_params(m)->protocol.room_temperature_C);
    smc_model_set_drive_from(m, INFINITY);
    w.st.wall_s = now_s() - t_start;
    tr->stats = w.st;
    tr->nstates = smc_model_size(m);
    free(tout);
    ws_free(&w);
    if (rc) {
        smc_trajectory_free(tr);
        return rc;
    }
    *out = tr;
    return SMC_OK;
}

/* ---- statics ------------------------------------------------------------------ */

static double max_abs(const double *v, size_t n)
{
    double a = 0;
    for (size_t k = 0; k < n; k++)
        a = fmax(a, fabs(v[k]));
    return a;
}

static int newton(ws *w, double *y, smc_error *err)
{
    size_t n = smc_model_size(w->m);
    double *zero = N_VGetArrayPointer(w->yp), *rhs = N_VGetArrayPointer(w->rhs);
    double *dx = N_VGetArrayPointer(w->x);
    for (int it = 0; it < 50; it++) {
        if (smc_model_residual(w->m, 0.0, y, zero, w->F0))
            return smc_error_set(err, SMC_ENUMERIC, "static solve: non-finite residual");
        for (size_t k = 0; k < n; k++)
            rhs[k] = -w->F0[k];
        if (max_abs(rhs, n) < 1e-11)
            return SMC_OK;
        if (sparse_solve(w, 0.0, y, zero, 1.0, 0.0, 0))
            return smc_error_set(err, SMC_ESOLVER, "static solve: singular tangent");
        for (size_t k = 0; k < n; k++)
            y[k] += dx[k];
        if (max_abs(dx, n) < 1e-13 * (1 + max_abs(y, n)))
            return SMC_OK;
    }
    return smc_error_set(err, SMC_ESOLVER, "static solve: Newton did not converge in 50 iterations");
}

int smc_static_solve(smc_model *m, int nsteps, double *y, smc_error *err)
{
    ws w;
    int rc = ws_init(&w, m, err);
    smc_beam_loads ld;
    smc_model_get_loads(m, &ld);
    for (int k = 1; !rc && k <= nsteps; k++) {
        smc_model_set_loads(m, &ld, (double)k / nsteps);
        rc = newton(&w, y, err);
    }
    smc_model_set_loads(m, &ld, 1.0); /* a failure part way leaves the loads whole */
    ws_free(&w);
    return rc;
}
