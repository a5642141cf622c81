/* Sparse accumulator (private): one code path builds the pattern and fills values. */
#ifndef SMC_JAC_H
#define SMC_JAC_H

#include "util/internal.h"

#include <stddef.h>

struct smc_jac {
    int pattern;          /* 1: record (row, col); 0: add values */
    size_t n;             /* rows = cols */
    size_t ntrip, cap;    /* pattern mode triplets */
    size_t *ti, *tj;
    int oom, miss;        /* allocation failure; value outside the pattern */
    size_t nnz;           /* CSR after smc_jac_finish_pattern */
    size_t *rowptr, *col;
    double *val;
    /* value mode: the position each add found, in call order; an assembly
     * adds in the same order as the last one (same modes), so the hint is
     * checked first and the binary search is the fallback */
    size_t *hint, nhint, caphint, ihint;
};

SMC_INTERNAL void smc_jac_begin_pattern(struct smc_jac *J, size_t n);
SMC_INTERNAL int smc_jac_finish_pattern(struct smc_jac *J); /* 0 (SMC_OK) ok, else SMC_ENOMEM */
SMC_INTERNAL void smc_jac_zero(struct smc_jac *J);          /* switch to value mode, zero values */
SMC_INTERNAL void smc_jac_clear(struct smc_jac *J);

#endif
