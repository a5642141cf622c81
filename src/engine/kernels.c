/* Kernels for the serial N_Vector, sparse-matrix and KLU operations IDAS
 * spends its time in.  Debian 12's SUNDIALS 6.4.1 libraries are built without
 * optimisation (objdump of libsundials_idas.so.5: every loop counter lives
 * on the stack; a 145-element N_VScale executes about 2000 instructions),
 * and those loops made a third of a plain run (the sparse matrix's zeroing
 * another 2 %).  The kernels here are the same arithmetic, operation for
 * operation and in the same order, compiled optimised and without
 * contraction into FMAs (the Makefile's SMC_KERNEL_FLAGS): the results are
 * bit-identical but for which NaN a sum of two NaNs returns
 * (tests/test_kernels.c compares them with the stock N_V*_Serial over
 * special values and every case of their scalars). */
#include "engine/kernels.h"

#include <math.h>
#include <string.h>

#include <sunlinsol/sunlinsol_klu.h>

static sunindextype len(N_Vector v) { return NV_LENGTH_S(v); }
static realtype *data(N_Vector v) { return NV_DATA_S(v); }

/* z = a x + b y.  The stock kernel's cases differ in rounding only where it
 * factors the scalar out: a = b gives a (x + y), a = -b gives a (x - y);
 * its other cases (1 and -1 coefficients, axpy in place) round as a x + b y
 * (a = b = -1 too: -y - x, whose zero is +0 where -(x + y) gives -0). */
static void linear_sum(realtype a, N_Vector x, realtype b, N_Vector y, N_Vector z)
{
    sunindextype n = len(z);
    const realtype *xd = data(x), *yd = data(y);
    realtype *zd = data(z);
    if (a == b && a != 1 && a != -1)
        for (sunindextype i = 0; i < n; i++)
            zd[i] = a * (xd[i] + yd[i]);
    else if (a == -b && a != 1 && a != -1)
        for (sunindextype i = 0; i < n; i++)
            zd[i] = a * (xd[i] - yd[i]);
    else
        for (sunindextype i = 0; i < n; i++)
            zd[i] = a * xd[i] + b * yd[i];
}

/* z = c x; apart from x (in place the stock kernel always multiplies),
 * c = 1 copies and c = -1 negates as it does (a product would keep a NaN's
 * sign). */
static void scale(realtype c, N_Vector x, N_Vector z)
{
    sunindextype n = len(z);
    const realtype *xd = data(x);
    realtype *zd = data(z);
    if (z != x && c == 1)
        for (sunindextype i = 0; i < n; i++)
            zd[i] = xd[i];
    else if (z != x && c == -1)
        for (sunindextype i = 0; i < n; i++)
            zd[i] = -xd[i];
    else
        for (sunindextype i = 0; i < n; i++)
            zd[i] = c * xd[i];
}

static void constant(realtype c, N_Vector z)
{
    sunindextype n = len(z);
    realtype *zd = data(z);
    for (sunindextype i = 0; i < n; i++)
        zd[i] = c;
}

static realtype wsqr_sum(N_Vector x, N_Vector w)
{
    sunindextype n = len(x);
    const realtype *xd = data(x), *wd = data(w);
    realtype sum = 0;
    for (sunindextype i = 0; i < n; i++) {
        realtype p = xd[i] * wd[i];
        sum += p * p;
    }
    return sum;
}

static realtype wrms_norm(N_Vector x, N_Vector w)
{
    return sqrt(wsqr_sum(x, w) / (realtype)len(x));
}

/* The error weights 1 / (rtol |y| + atol): abs, add_const and inv. */
static void absolute(N_Vector x, N_Vector z)
{
    sunindextype n = len(z);
    const realtype *xd = data(x);
    realtype *zd = data(z);
    for (sunindextype i = 0; i < n; i++)
        zd[i] = fabs(xd[i]);
}

static void add_const(N_Vector x, realtype b, N_Vector z)
{
    sunindextype n = len(z);
    const realtype *xd = data(x);
    realtype *zd = data(z);
    for (sunindextype i = 0; i < n; i++)
        zd[i] = xd[i] + b;
}

static void inverse(N_Vector x, N_Vector z)
{
    sunindextype n = len(z);
    const realtype *xd = data(x);
    realtype *zd = data(z);
    for (sunindextype i = 0; i < n; i++)
        zd[i] = 1.0 / xd[i];
}

void smc_kernels_vector(N_Vector v)
{
    v->ops->nvlinearsum = linear_sum;
    v->ops->nvscale = scale;
    v->ops->nvconst = constant;
    v->ops->nvwsqrsumlocal = wsqr_sum;
    v->ops->nvwrmsnorm = wrms_norm;
    v->ops->nvabs = absolute;
    v->ops->nvaddconst = add_const;
    v->ops->nvinv = inverse;
}

/* Values, column indices and row pointers to 0, as SUNMatZero_Sparse. */
static int sparse_zero(SUNMatrix A)
{
    memset(SM_DATA_S(A), 0, (size_t)SM_NNZ_S(A) * sizeof(realtype));
    memset(SM_INDEXVALS_S(A), 0, (size_t)SM_NNZ_S(A) * sizeof(sunindextype));
    memset(SM_INDEXPTRS_S(A), 0, (size_t)(SM_NP_S(A) + 1) * sizeof(sunindextype));
    return SUNMAT_SUCCESS;
}

void smc_kernels_sparse(SUNMatrix A)
{
    A->ops->zero = sparse_zero;
}

/* IDAReInit (every restart) re-initialises IDAS's linear solver, and KLU's
 * then analyses the pattern afresh (AMD ordering; 6.5 % of a plain run),
 * although smc's pattern is recorded once.  The analysis depends on the
 * pattern alone, so factoring on the kept one gives the stock factors;
 * without one (the first setup, or after SUNLinSol_KLUReInit), or for
 * another size, the stock setup. */
static int klu_setup(SUNLinearSolver S, SUNMatrix A)
{
    SUNLinearSolverContent_KLU c = S->content;
    sun_klu_symbolic *sym = c->symbolic;
    if (!c->first_factorize || !sym || SUNMatGetID(A) != SUNMATRIX_SPARSE || sym->n != SM_NP_S(A) ||
        sym->nz != SM_INDEXPTRS_S(A)[SM_NP_S(A)])
        return SUNLinSolSetup_KLU(S, A);
    if (c->numeric)
        sun_klu_free_numeric(&c->numeric, &c->common);
    c->numeric = sun_klu_factor(SM_INDEXPTRS_S(A), SM_INDEXVALS_S(A), SM_DATA_S(A), sym, &c->common);
    c->first_factorize = c->numeric == NULL;
    c->last_flag = c->numeric ? SUNLS_SUCCESS : SUNLS_PACKAGE_FAIL_UNREC;
    return c->last_flag;
}

void smc_kernels_klu(SUNLinearSolver S)
{
    S->ops->setup = klu_setup;
}
