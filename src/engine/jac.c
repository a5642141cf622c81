/* Sparse accumulator: triplets -> sorted, de-duplicated CSR; values by binary search. */
#include "engine/jac.h"

#include <stdlib.h>
#include <string.h>

#include "engine/beam.h"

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
        size_t cap = J->caphint ? 2 * J->caphint : 1024, *h = realloc(J->hint, cap * sizeof *h);
        if (!h)
            return;
        J->hint = h;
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
            size_t *ti = realloc(J->ti, cap * sizeof *ti), *tj = ti ? realloc(J->tj, cap * sizeof *tj) : NULL;
            if (ti)
                J->ti = ti;
            if (!ti || !tj) {
                J->oom = 1;
                return;
            }
            J->tj = tj;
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

int smc_jac_finish_pattern(struct smc_jac *J)
{
    if (J->oom)
        return 1;
    J->rowptr = calloc(J->n + 1, sizeof *J->rowptr);
    J->col = malloc((J->ntrip + 1) * sizeof *J->col);
    if (!J->rowptr || !J->col)
        return 1;
    for (size_t k = 0; k < J->ntrip; k++) /* counting sort by row */
        J->rowptr[J->ti[k] + 1]++;
    for (size_t i = 0; i < J->n; i++)
        J->rowptr[i + 1] += J->rowptr[i];
    size_t *fill = malloc((J->n + 1) * sizeof *fill);
    if (!fill)
        return 1;
    memcpy(fill, J->rowptr, (J->n + 1) * sizeof *fill);
    for (size_t k = 0; k < J->ntrip; k++)
        J->col[fill[J->ti[k]]++] = J->tj[k];
    free(fill);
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
    free(J->ti);
    free(J->tj);
    J->ti = J->tj = NULL;
    J->val = calloc(out + 1, sizeof *J->val);
    J->pattern = 0;
    return J->val ? 0 : 1;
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
