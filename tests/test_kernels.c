/* The serial N_Vector, sparse-matrix and KLU kernels of src/engine/kernels.c against
 * the stock ones (N_V*_Serial, SUNMatZero_Sparse, SUNLinSolSetup_KLU from
 * Debian's SUNDIALS):
 * bit for bit (NaN against NaN: which NaN a sum of two returns is the one
 * allowed difference), over special values (signed zeros, x = -y pairs,
 * subnormals, huge values, infinities, NaN) in every pairing, lengths 0 to
 * 8 (the vectorised loops' remainders) and 200, every case of the scalars
 * the stock linear sum distinguishes (1, -1, equal, opposite, zero, other),
 * and every aliasing of its operands; KLU re-initialised on the same
 * pattern factors without a new analysis and solves bit-identically.
 * Bit-identical kernels leave every trajectory as it was. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <gsl/gsl_rng.h>

#include <sunlinsol/sunlinsol_klu.h>

#include "engine/kernels.h"

#define NMAX 200

static const double special[] = {0.0, -0.0, 1.0, -1.0, 0.3, -0.3, 1e300, -1e300, 5e-324, -5e-324, 2.2e-308,
                                 INFINITY, -INFINITY, NAN};
#define NSPECIAL (sizeof special / sizeof special[0]) /* 14: 196 pairs fit in NMAX */
static const double scalars[] = {1.0, -1.0, 0.0, -0.0, 0.3, -0.3, 2.5};
#define NSCALAR (sizeof scalars / sizeof scalars[0])
static const sunindextype lengths[] = {0, 1, 2, 3, 4, 5, 6, 7, 8, NMAX};
#define NLENGTH (sizeof lengths / sizeof lengths[0])

typedef struct {
    SUNContext ctx;
    gsl_rng *rng;
} fixture;

static void fx_init(fixture *f)
{
    cr_assert_eq(SUNContext_Create(NULL, &f->ctx), 0);
    f->rng = gsl_rng_alloc(gsl_rng_mt19937);
    cr_assert_not_null(f->rng);
}

static void fx_free(fixture *f)
{
    gsl_rng_free(f->rng);
    SUNContext_Free(&f->ctx);
}

/* Entry i of operand `which` (0, 1, ...): the first 196 entries pair every
 * special value of operand 0 with every one of operand 1; random after. */
static double entry(fixture *f, int which, sunindextype i)
{
    size_t k = (size_t)i;
    if (k < NSPECIAL * NSPECIAL)
        return special[which ? k / NSPECIAL % NSPECIAL : k % NSPECIAL];
    return (gsl_rng_uniform(f->rng) - 0.5) * pow(10.0, (double)(k % 13) - 6);
}

/* A tuned vector and a stock one of length n holding the same entries. */
static void pair(fixture *f, sunindextype n, int which, N_Vector v[2])
{
    v[0] = N_VNew_Serial(n, f->ctx);
    v[1] = N_VNew_Serial(n, f->ctx);
    cr_assert(v[0] && v[1]);
    smc_kernels_vector(v[0]);
    for (sunindextype i = 0; i < n; i++)
        NV_DATA_S(v[0])[i] = NV_DATA_S(v[1])[i] = entry(f, which, i);
}

/* Bit for bit; with any_nan, any NaN matches any NaN (a sum of two NaNs). */
static int same_value(double a, double b, int any_nan)
{
    return memcmp(&a, &b, sizeof a) == 0 || (any_nan && isnan(a) && isnan(b));
}

static void same_as(N_Vector a, N_Vector b, int any_nan, const char *what)
{
    for (sunindextype i = 0; i < NV_LENGTH_S(a); i++)
        cr_assert(same_value(NV_DATA_S(a)[i], NV_DATA_S(b)[i], any_nan), "%s, entry %ld: %a against stock %a", what,
                  (long)i, NV_DATA_S(a)[i], NV_DATA_S(b)[i]);
}

static void same(N_Vector a, N_Vector b, const char *what)
{
    same_as(a, b, 0, what);
}

static void destroy(N_Vector v[2])
{
    N_VDestroy(v[0]);
    N_VDestroy(v[1]);
}

/* One linear sum of each kind (s = 0 tuned, 1 stock) on x, y, z with the
 * aliasing alias: 0 none, 1 z = x, 2 z = y, 3 y = x, 4 y = z = x. */
static void linear_sum_case(double a, double b, int alias, N_Vector x[2], N_Vector y[2], N_Vector z[2])
{
    for (int s = 0; s < 2; s++) {
        N_Vector yy = alias >= 3 ? x[s] : y[s];
        N_Vector zz = alias == 1 || alias == 4 ? x[s] : alias == 2 ? y[s] : z[s];
        if (s)
            N_VLinearSum_Serial(a, x[s], b, yy, zz);
        else
            N_VLinearSum(a, x[s], b, yy, zz); /* through the tuned ops table */
    }
}

Test(kernels, linear_sum_is_bit_identical_to_the_stock_kernel_in_every_case)
{
    fixture f;
    fx_init(&f);
    for (size_t l = 0; l < NLENGTH; l++)
        for (size_t i = 0; i < NSCALAR; i++)
            for (size_t j = 0; j < NSCALAR; j++)
                for (int alias = 0; alias < 5; alias++) {
                    N_Vector x[2], y[2], z[2];
                    pair(&f, lengths[l], 0, x);
                    pair(&f, lengths[l], 1, y);
                    pair(&f, lengths[l], 2, z);
                    linear_sum_case(scalars[i], scalars[j], alias, x, y, z);
                    N_Vector *out = alias == 1 || alias == 4 ? x : alias == 2 ? y : z;
                    char what[96];
                    snprintf(what, sizeof what, "n %ld, a = %g, b = %g, alias %d", (long)lengths[l], scalars[i],
                             scalars[j], alias);
                    same_as(out[0], out[1], 1, what);
                    destroy(x);
                    destroy(y);
                    destroy(z);
                }
    fx_free(&f);
}

Test(kernels, scale_and_norms_are_bit_identical_at_every_length)
{
    fixture f;
    fx_init(&f);
    for (size_t l = 0; l < NLENGTH; l++) {
        sunindextype n = lengths[l];
        for (size_t i = 0; i < NSCALAR; i++)
            for (int in_place = 0; in_place < 2; in_place++) {
                N_Vector x[2], z[2];
                pair(&f, n, 0, x);
                pair(&f, n, 1, z);
                N_VScale(scalars[i], x[0], in_place ? x[0] : z[0]);
                N_VScale_Serial(scalars[i], x[1], in_place ? x[1] : z[1]);
                same(in_place ? x[0] : z[0], in_place ? x[1] : z[1], "scale");
                destroy(x);
                destroy(z);
            }
        N_Vector x[2], w[2];
        pair(&f, n, 0, x);
        pair(&f, n, 1, w);
        double nt = N_VWrmsNorm(x[0], w[0]), ns = N_VWrmsNorm_Serial(x[1], w[1]);
        cr_assert(same_value(nt, ns, 1), "WRMS norm, n %ld: %a against %a", (long)n, nt, ns); /* NaN + NaN */
        for (sunindextype k = NSPECIAL * NSPECIAL; n == NMAX && k-- > 0;) { /* finite too: NaN hides nothing */
            NV_DATA_S(x[0])[k] = NV_DATA_S(x[1])[k] = 0.25 * (double)(k % 7) - 0.5;
            NV_DATA_S(w[0])[k] = NV_DATA_S(w[1])[k] = 1.0 / (1.0 + (double)k);
        }
        nt = N_VWSqrSumLocal(x[0], w[0]);
        ns = N_VWSqrSumLocal_Serial(x[1], w[1]);
        cr_assert(same_value(nt, ns, 0), "weighted square sum, n %ld: %a against %a", (long)n, nt, ns);
        cr_assert(n < NMAX || isfinite(nt), "finite weights give a finite sum");
        destroy(x);
        destroy(w);
    }
    fx_free(&f);
}

Test(kernels, const_and_error_weight_operations_are_bit_identical_and_clones_inherit_them)
{
    fixture f;
    fx_init(&f);
    N_Vector x[2], z[2];
    pair(&f, NMAX, 0, x);
    pair(&f, NMAX, 1, z);
    N_VAbs(x[0], z[0]);
    N_VAbs_Serial(x[1], z[1]);
    same(z[0], z[1], "abs");
    N_VAddConst(z[0], 1e-8, z[0]);
    N_VAddConst_Serial(z[1], 1e-8, z[1]);
    same(z[0], z[1], "add_const");
    N_VInv(x[0], z[0]); /* with zeros: infinities */
    N_VInv_Serial(x[1], z[1]);
    same(z[0], z[1], "inv");
    N_VConst(-0.0, z[0]);
    N_VConst_Serial(-0.0, z[1]);
    same(z[0], z[1], "const");
    N_Vector c = N_VClone(x[0]), *arr = N_VCloneVectorArray(3, x[0]); /* IDAS's vectors are clones of the state */
    cr_assert(c && arr);
    for (int k = -1; k < 3; k++) {
        N_Vector v = k < 0 ? c : arr[k];
        cr_assert(v->ops->nvlinearsum == x[0]->ops->nvlinearsum && v->ops->nvwrmsnorm == x[0]->ops->nvwrmsnorm &&
                  v->ops->nvinv == x[0]->ops->nvinv);
    }
    cr_assert(c->ops->nvlinearsum != x[1]->ops->nvlinearsum, "the tuned table is smc's, not the stock one");
    N_VDestroy(c);
    N_VDestroyVectorArray(arr, 3);
    destroy(x);
    destroy(z);
    fx_free(&f);
}

Test(kernels, sparse_zero_clears_what_the_stock_zero_clears)
{
    fixture f;
    fx_init(&f);
    SUNMatrix A[2];
    for (int m = 0; m < 2; m++) {
        A[m] = SUNSparseMatrix(7, 7, 20, CSR_MAT, f.ctx);
        cr_assert_not_null(A[m]);
        for (int k = 0; k < 20; k++) {
            SM_DATA_S(A[m])[k] = 1.5 + k;
            SM_INDEXVALS_S(A[m])[k] = k % 7;
        }
        for (int r = 0; r <= 7; r++)
            SM_INDEXPTRS_S(A[m])[r] = 3 * r;
    }
    smc_kernels_sparse(A[0]);
    cr_assert_eq(SUNMatZero(A[0]), SUNMAT_SUCCESS);
    cr_assert_eq(SUNMatZero_Sparse(A[1]), SUNMAT_SUCCESS);
    cr_assert(A[0]->ops->zero != A[1]->ops->zero, "the tuned matrix zeroes through smc's kernel");
    cr_assert(memcmp(SM_DATA_S(A[0]), SM_DATA_S(A[1]), 20 * sizeof(double)) == 0);
    cr_assert(memcmp(SM_INDEXVALS_S(A[0]), SM_INDEXVALS_S(A[1]), 20 * sizeof(sunindextype)) == 0);
    cr_assert(memcmp(SM_INDEXPTRS_S(A[0]), SM_INDEXPTRS_S(A[1]), 8 * sizeof(sunindextype)) == 0);
    for (int m = 0; m < 2; m++)
        SUNMatDestroy(A[m]);
    fx_free(&f);
}

/* A 6x6 CSR matrix with an arrow pattern, values from v0 (diagonally dominant). */
static SUNMatrix arrow(SUNContext ctx, double v0)
{
    SUNMatrix A = SUNSparseMatrix(6, 6, 16, CSR_MAT, ctx);
    cr_assert_not_null(A);
    sunindextype *rp = SM_INDEXPTRS_S(A), *ci = SM_INDEXVALS_S(A), k = 0;
    for (sunindextype r = 0; r < 6; r++) {
        rp[r] = k;
        if (r > 0)
            ci[k] = 0, SM_DATA_S(A)[k++] = 0.5 + v0 * (double)r;
        ci[k] = r, SM_DATA_S(A)[k++] = 10.0 + v0 + (double)r;
        if (r == 0)
            for (sunindextype c = 1; c < 6; c++)
                ci[k] = c, SM_DATA_S(A)[k++] = -0.25 * v0 * (double)c;
    }
    rp[6] = k;
    return A;
}

/* Factor A (values v) and solve for b = (1, 2, ...) with the solver S. */
static void factor_and_solve(SUNLinearSolver S, SUNMatrix A, double v, N_Vector x, N_Vector b)
{
    SUNMatrix B = arrow(x->sunctx, v);
    memcpy(SM_DATA_S(A), SM_DATA_S(B), (size_t)SM_NNZ_S(B) * sizeof(double));
    SUNMatDestroy(B);
    cr_assert_eq(SUNLinSolSetup(S, A), SUNLS_SUCCESS);
    cr_assert_eq(SUNLinSolSolve(S, A, x, b, 0.0), SUNLS_SUCCESS);
}

Test(kernels, klu_reinitialised_on_the_same_pattern_keeps_its_analysis_and_the_stock_factors)
{
    fixture f;
    fx_init(&f);
    SUNMatrix A[2] = {arrow(f.ctx, 1.0), arrow(f.ctx, 1.0)};
    N_Vector x[2], b = N_VNew_Serial(6, f.ctx);
    SUNLinearSolver S[2];
    for (int i = 0; i < 6; i++)
        NV_DATA_S(b)[i] = 1.0 + i;
    for (int s = 0; s < 2; s++) { /* 0 tuned, 1 stock */
        x[s] = N_VNew_Serial(6, f.ctx);
        S[s] = SUNLinSol_KLU(x[s], A[s], f.ctx);
        cr_assert(S[s] && x[s]);
        cr_assert_eq(SUNLinSolInitialize(S[s]), SUNLS_SUCCESS);
    }
    smc_kernels_klu(S[0]);
    for (int s = 0; s < 2; s++)
        factor_and_solve(S[s], A[s], 1.0, x[s], b);
    same(x[0], x[1], "first factorisation");
    for (int s = 0; s < 2; s++) { /* a restart: IDAReInit re-initialises, then new values */
        cr_assert_eq(SUNLinSolInitialize(S[s]), SUNLS_SUCCESS);
        factor_and_solve(S[s], A[s], 7.0, x[s], b);
    }
    same(x[0], x[1], "after a re-initialisation");
    /* no analysis happens: with an ordering KLU refuses, the stock setup fails where the tuned one factors */
    for (int s = 0; s < 2; s++) {
        SUNLinSol_KLUGetCommon(S[s])->ordering = 99;
        cr_assert_eq(SUNLinSolInitialize(S[s]), SUNLS_SUCCESS);
    }
    cr_assert_eq(SUNLinSolSetup(S[1], A[1]), SUNLS_PACKAGE_FAIL_UNREC, "the stock setup analyses again");
    cr_assert_eq(SUNLinSolSetup(S[0], A[0]), SUNLS_SUCCESS, "the tuned setup does not");
    for (int s = 0; s < 2; s++) { /* a partial re-init drops the analysis: both analyse afresh */
        SUNLinSol_KLUGetCommon(S[s])->ordering = 0;
        cr_assert_eq(SUNLinSol_KLUReInit(S[s], A[s], 16, SUNKLU_REINIT_PARTIAL), SUNLS_SUCCESS);
        factor_and_solve(S[s], A[s], 3.0, x[s], b);
    }
    same(x[0], x[1], "after SUNLinSol_KLUReInit");
    cr_assert_not_null(SUNLinSol_KLUGetSymbolic(S[0]));
    for (int s = 0; s < 2; s++) {
        SUNLinSolFree(S[s]);
        SUNMatDestroy(A[s]);
        N_VDestroy(x[s]);
    }
    N_VDestroy(b);
    fx_free(&f);
}
