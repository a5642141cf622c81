/* The serial N_Vector and sparse-matrix kernels of src/kernels.c against
 * the stock ones (N_V*_Serial, SUNMatZero_Sparse from Debian's SUNDIALS):
 * bit for bit, on vectors with mixed magnitudes, signed zeros and every case
 * of the scalars the stock linear sum distinguishes (1, -1, equal, opposite,
 * zero, other), in place and not.  Bit-identical kernels leave every
 * trajectory as it was. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include <gsl/gsl_rng.h>

#include "../src/kernels.h"

#define N 145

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

/* A tuned vector and a stock one, both holding the same random entries. */
static void pair(fixture *f, N_Vector *tuned, N_Vector *stock)
{
    *tuned = N_VNew_Serial(N, f->ctx);
    *stock = N_VNew_Serial(N, f->ctx);
    cr_assert(*tuned && *stock);
    smc_kernels_vector(*tuned);
    double *t = NV_DATA_S((*tuned)), *s = NV_DATA_S((*stock));
    for (int i = 0; i < N; i++) {
        double u = gsl_rng_uniform(f->rng) - 0.5;
        t[i] = i % 17 == 0 ? (i % 2 ? -0.0 : 0.0) : u * pow(10.0, (double)(i % 13) - 6);
        s[i] = t[i];
    }
}

static void same(N_Vector a, N_Vector b, const char *what)
{
    cr_assert(memcmp(NV_DATA_S(a), NV_DATA_S(b), N * sizeof(double)) == 0, "%s: not bit-identical", what);
}

static void destroy(N_Vector *v, int n)
{
    for (int i = 0; i < n; i++)
        N_VDestroy(v[i]);
}

static const double scalars[] = {1.0, -1.0, 0.0, 0.3, -0.3, 2.5};
#define NS (sizeof scalars / sizeof scalars[0])

Test(kernels, linear_sum_is_bit_identical_to_the_stock_kernel_in_every_case)
{
    fixture f;
    fx_init(&f);
    for (size_t i = 0; i < NS; i++)
        for (size_t j = 0; j < NS; j++)
            for (int alias = 0; alias < 3; alias++) { /* z apart, z = x, z = y */
                N_Vector v[6];
                pair(&f, &v[0], &v[1]); /* x */
                pair(&f, &v[2], &v[3]); /* y */
                pair(&f, &v[4], &v[5]); /* z */
                double a = scalars[i], b = scalars[j];
                N_Vector zt = alias == 1 ? v[0] : alias == 2 ? v[2] : v[4];
                N_Vector zs = alias == 1 ? v[1] : alias == 2 ? v[3] : v[5];
                N_VLinearSum(a, v[0], b, v[2], zt); /* through the tuned ops table */
                N_VLinearSum_Serial(a, v[1], b, v[3], zs);
                char what[64];
                snprintf(what, sizeof what, "a = %g, b = %g, alias %d", a, b, alias);
                same(zt, zs, what);
                destroy(v, 6);
            }
    fx_free(&f);
}

Test(kernels, scale_const_and_norms_are_bit_identical_and_clones_inherit_them)
{
    fixture f;
    fx_init(&f);
    for (size_t i = 0; i < NS; i++)
        for (int in_place = 0; in_place < 2; in_place++) {
            N_Vector v[4];
            pair(&f, &v[0], &v[1]);
            pair(&f, &v[2], &v[3]);
            N_VScale(scalars[i], v[0], in_place ? v[0] : v[2]);
            N_VScale_Serial(scalars[i], v[1], in_place ? v[1] : v[3]);
            same(in_place ? v[0] : v[2], in_place ? v[1] : v[3], "scale");
            destroy(v, 4);
        }
    N_Vector x[2], w[2];
    pair(&f, &x[0], &x[1]);
    pair(&f, &w[0], &w[1]);
    double nt = N_VWrmsNorm(x[0], w[0]), ns = N_VWrmsNorm_Serial(x[1], w[1]);
    cr_assert(memcmp(&nt, &ns, sizeof nt) == 0, "WRMS norm %.17g vs %.17g", nt, ns);
    double st = N_VWSqrSumLocal(x[0], w[0]), ss = N_VWSqrSumLocal_Serial(x[1], w[1]);
    cr_assert(memcmp(&st, &ss, sizeof st) == 0, "weighted square sum %.17g vs %.17g", st, ss);
    N_Vector c = N_VClone(x[0]); /* IDAS's own vectors are clones of the state */
    cr_assert_not_null(c);
    cr_assert(c->ops->nvlinearsum == x[0]->ops->nvlinearsum && c->ops->nvwrmsnorm == x[0]->ops->nvwrmsnorm);
    cr_assert(c->ops->nvlinearsum != x[1]->ops->nvlinearsum, "the tuned table is smc's, not the stock one");
    N_VConst(-0.0, c);
    N_VConst_Serial(-0.0, w[1]);
    cr_assert(memcmp(NV_DATA_S(c), NV_DATA_S(w[1]), N * sizeof(double)) == 0, "const");
    N_VDestroy(c);
    destroy(x, 2);
    destroy(w, 2);
    fx_free(&f);
}

Test(kernels, error_weight_operations_are_bit_identical)
{
    fixture f;
    fx_init(&f);
    N_Vector x[2], z[2];
    pair(&f, &x[0], &x[1]);
    pair(&f, &z[0], &z[1]);
    N_VAbs(x[0], z[0]);
    N_VAbs_Serial(x[1], z[1]);
    same(z[0], z[1], "abs");
    N_VAddConst(z[0], 1e-8, z[0]);
    N_VAddConst_Serial(z[1], 1e-8, z[1]);
    same(z[0], z[1], "add_const");
    N_VInv(z[0], x[0]);
    N_VInv_Serial(z[1], x[1]);
    same(x[0], x[1], "inv");
    destroy(x, 2);
    destroy(z, 2);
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
