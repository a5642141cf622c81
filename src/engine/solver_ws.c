/* The solver's workspace: vectors, the Jacobian's fixed sparsity pattern,
 * the KLU matrices and solvers, and the sparse solves of the restarts and
 * the static solve (solver_impl.h). */
#include <stdlib.h>
#include <string.h>

#include "engine/kernels.h"
#include "engine/solver_impl.h"

int smc_solver_assemble(smc_solver_ws *w, double t, const double *y, const double *yp, double a, double b,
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

void smc_solver_ws_clear(smc_solver_ws *w)
{
    if (!w)
        return;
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
    smc_sens_free(w->sens);
    smc_jac_clear(&w->J);
    if (w->ctx)
        SUNContext_Free(&w->ctx);
    memset(w, 0, sizeof *w);
}

/* The state, rates, id, solution and right-hand-side vectors (on the tuned
 * kernels) and the two residual buffers. */
static int ws_vectors(smc_solver_ws *w, size_t n, smc_error *err)
{
    N_Vector *v[5] = {&w->y, &w->yp, &w->id, &w->x, &w->rhs};
    int rc = SMC_OK;
    for (int i = 0; i < 5; i++)
        SMC_TRY(smc_alloc_check(*v[i] = N_VNew_Serial((sunindextype)n, w->ctx), n, sizeof(realtype), err,
                                "solver vectors"));
    SMC_TRY(smc_alloc(&w->F0, n, sizeof *w->F0, err, "solver"));
    SMC_TRY(smc_alloc(&w->F1, n, sizeof *w->F1, err, "solver"));
    for (int i = 0; i < 5; i++) /* IDAS clones y and yp: its vectors too */
        smc_kernels_vector(*v[i]);
done:
    return rc;
}

/* One sparse matrix on the recorded pattern and its KLU solver per slot. */
static int ws_klu(smc_solver_ws *w, size_t n, smc_error *err)
{
    int rc = SMC_OK;
    for (int k = 0; k < KLU_N; k++) {
        w->A[k] = SUNSparseMatrix((sunindextype)n, (sunindextype)n, (sunindextype)w->J.nnz, CSR_MAT, w->ctx);
        SMC_TRY(smc_alloc_check(w->A[k], w->J.nnz, sizeof(realtype) + sizeof(sunindextype), err,
                                "solver sparse matrix"));
        smc_kernels_sparse(w->A[k]);
        w->LS[k] = SUNLinSol_KLU(w->y, w->A[k], w->ctx);
        SMC_CHECK(w->LS[k], err, SMC_ENOMEM, "solver: KLU linear solver could not be created");
        SUNLinSol_KLUSetOrdering(w->LS[k], 0); /* AMD: COLAMD fills the arrow-shaped blocks */
        smc_kernels_klu(w->LS[k]);
    }
done:
    return rc;
}

int smc_solver_ws_init(smc_solver_ws *w, smc_model *m, smc_error *err)
{
    memset(w, 0, sizeof *w);
    w->m = m;
    w->nan_t = INFINITY;
    size_t n = smc_model_size(m);
    int rc = SMC_OK;
    SMC_CHECK(!SUNContext_Create(NULL, &w->ctx), err, SMC_ENOMEM, "SUNContext_Create failed");
    SMC_TRY(ws_vectors(w, n, err));
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp);
    smc_model_initial_state(m, y);
    smc_model_id(m, N_VGetArrayPointer(w->id)); /* the t0 rate projection needs it */
    N_VConst(0.0, w->yp);
    smc_jac_begin_pattern(&w->J, n);
    smc_model_jacobian(m, 0.0, y, yp, 1.0, 1.0, &w->J);
    /* smc_jac_finish_pattern fails only for memory, and knows no request size */
    SMC_CHECK(!smc_jac_finish_pattern(&w->J), err, SMC_ENOMEM, "solver: out of memory for the Jacobian pattern");
    SMC_TRY(ws_klu(w, n, err));
done:
    return rc;
}

/* One solver per kind of matrix (rate projection; equilibrium correction and
 * statics), so that KLU's refactorisation reuses pivots of a similar matrix;
 * should a refactorisation still meet a zero pivot, factor afresh once. */
int smc_solver_factor(smc_solver_ws *w, double t, const double *y, const double *yp, double a, double b,
                      int pin_diff, int *slot)
{
    int k = a == 0 && b == 1 ? KLU_PROJ : KLU_CORR;
    SUNMatrix A = w->A[k];
    SUNLinearSolver LS = w->LS[k];
    if (smc_solver_assemble(w, t, y, yp, a, b, pin_diff ? N_VGetArrayPointer(w->id) : NULL, A))
        return SMC_EINVAL;
    if (SUNLinSolSetup(LS, A)) {
        SUNLinSol_KLUReInit(LS, A, (sunindextype)w->J.nnz, SUNKLU_REINIT_PARTIAL);
        if (SUNLinSolSetup(LS, A))
            return SMC_ESOLVER;
    }
    *slot = k;
    return SMC_OK;
}

int smc_solver_back_solve(smc_solver_ws *w, int slot)
{
    return SUNLinSolSolve(w->LS[slot], w->A[slot], w->x, w->rhs, 0.0) ? SMC_ESOLVER : SMC_OK;
}

int smc_solver_sparse_solve(smc_solver_ws *w, double t, const double *y, const double *yp, double a, double b,
                            int pin_diff)
{
    int slot, rc = smc_solver_factor(w, t, y, yp, a, b, pin_diff, &slot);
    return rc ? rc : smc_solver_back_solve(w, slot);
}
