/* Sparse accumulator: triplets -> sorted, de-duplicated CSR; values by binary search. */
#include "engine/jac.h"

#include <stdlib.h>
#include <string.h>

#include "engine/beam.h"
#include "util/internal.h"

void smc_jac_begin_pattern(struct smc_jac *J, size_t n)
{
    memset(J, 0, sizeof *J);
    J->pattern = 1;
    J->n = n;
}

/* Record position k as the hint of the current add (no hints if out of memory). */
static void remember(smc_jac *J, size_t k)
{
    if (J->ihint == J->caphint) {
        size_t cap = J->caphint ? 2 * J->caphint : 1024;
        if (smc_realloc(&J->hint, cap, sizeof *J->hint, NULL, "jacobian hints"))
            return;
        J->caphint = cap;
    }
    J->hint[J->ihint++] = k;
    if (J->ihint > J->nhint)
        J->nhint = J->ihint;
}

void smc_jac_add(smc_jac *J, size_t row, size_t col, double v)
{
    if (J->pattern) {
        if (J->ntrip == J->cap) {
            size_t cap = J->cap ? 2 * J->cap : 1024;
            if (smc_realloc(&J->ti, cap, sizeof *J->ti, NULL, "jacobian pattern") ||
                smc_realloc(&J->tj, cap, sizeof *J->tj, NULL, "jacobian pattern")) {
                J->oom = 1;
                return;
            }
            J->cap = cap;
        }
        J->ti[J->ntrip] = row;
        J->tj[J->ntrip++] = col;
        return;
    }
    size_t a = J->rowptr[row], b = J->rowptr[row + 1];
    if (J->ihint < J->nhint) {
        size_t k = J->hint[J->ihint];
        if (k >= a && k < b && J->col[k] == col) {
            J->val[k] += v;
            J->ihint++;
            return;
        }
    }
    size_t lo = a, hi = b;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (J->col[mid] < col)
            lo = mid + 1;
        else
            hi = mid;
    }
    if (!(lo < b && J->col[lo] == col)) {
        J->miss++;
        return;
    }
    J->val[lo] += v;
    remember(J, lo);
}

static int cmp_size(const void *a, const void *b)
{
    size_t x = *(const size_t *)a, y = *(const size_t *)b;
    return x < y ? -1 : x > y;
}

/* The triplets' rows, sorted and de-duplicated, as CSR rowptr and col. */
static int compress_rows(struct smc_jac *J)
{
    size_t *fill = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&J->rowptr, J->n + 1, sizeof *J->rowptr, NULL, "jacobian"));
    SMC_TRY(smc_alloc(&J->col, J->ntrip + 1, sizeof *J->col, NULL, "jacobian"));
    SMC_TRY(smc_alloc(&fill, J->n + 1, sizeof *fill, NULL, "jacobian"));
    for (size_t k = 0; k < J->ntrip; k++) /* counting sort by row */
        J->rowptr[J->ti[k] + 1]++;
    for (size_t i = 0; i < J->n; i++)
        J->rowptr[i + 1] += J->rowptr[i];
    memcpy(fill, J->rowptr, (J->n + 1) * sizeof *fill);
    for (size_t k = 0; k < J->ntrip; k++)
        J->col[fill[J->ti[k]]++] = J->tj[k];
    size_t out = 0; /* sort and de-duplicate each row in place */
    for (size_t i = 0; i < J->n; i++) {
        size_t a = J->rowptr[i], b = J->rowptr[i + 1];
        qsort(J->col + a, b - a, sizeof *J->col, cmp_size);
        J->rowptr[i] = out;
        for (size_t k = a; k < b; k++)
            if (k == a || J->col[k] != J->col[k - 1])
                J->col[out++] = J->col[k];
    }
    J->rowptr[J->n] = out;
    J->nnz = out;
done:
    free(fill);
    return rc;
}

int smc_jac_finish_pattern(struct smc_jac *J)
{
    if (J->oom)
        return SMC_ENOMEM;
    int rc = compress_rows(J);
    if (rc)
        return rc;
    free(J->ti);
    free(J->tj);
    J->ti = J->tj = NULL;
    J->pattern = 0;
    return smc_alloc(&J->val, J->nnz + 1, sizeof *J->val, NULL, "jacobian");
}

void smc_jac_zero(struct smc_jac *J)
{
    J->pattern = 0;
    J->miss = 0;
    J->ihint = 0;
    memset(J->val, 0, J->nnz * sizeof *J->val);
}

void smc_jac_clear(struct smc_jac *J)
{
    if (!J)
        return;
    free(J->ti);
    free(J->tj);
    free(J->rowptr);
    free(J->col);
    free(J->val);
    free(J->hint);
    memset(J, 0, sizeof *J);
}
