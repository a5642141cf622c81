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

void smc_solver_ws_free(smc_solver_ws *w)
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
    smc_sens_free(w->sens);
    smc_jac_clear(&w->J);
    if (w->ctx)
        SUNContext_Free(&w->ctx);
}

int smc_solver_ws_init(smc_solver_ws *w, smc_model *m, smc_error *err)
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
