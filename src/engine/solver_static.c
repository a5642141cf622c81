/* Static equilibrium by Newton with load continuation (smc_static_solve):
 * the elastic beam verification, on the solver's workspace and sparse
 * solves (solver_impl.h). */
#include "engine/solver_impl.h"

static double max_abs(const double *v, size_t n)
{
    double a = 0;
    for (size_t k = 0; k < n; k++)
        a = fmax(a, fabs(v[k]));
    return a;
}

/* Newton on F(y, 0) = 0 at the current load scale. */
static int newton(smc_solver_ws *w, double *y, smc_error *err)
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
        if (smc_solver_sparse_solve(w, 0.0, y, zero, 1.0, 0.0, 0))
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
    smc_solver_ws w;
    smc_beam_loads ld;
    int rc = SMC_OK;
    smc_model_get_loads(m, &ld);
    SMC_TRY(smc_solver_ws_init(&w, m, err)); /* w is set also when this fails: cleared at done */
    for (int k = 1; k <= nsteps; k++) {
        smc_model_set_loads(m, &ld, (double)k / nsteps);
        SMC_TRY(newton(&w, y, err));
    }
done:
    smc_model_set_loads(m, &ld, 1.0); /* a failure part way leaves the loads whole */
    smc_solver_ws_clear(&w);
    return rc;
}
