/* Private: optimised kernels for SUNDIALS' serial vectors and sparse
 * matrices (see kernels.c). */
#ifndef SMC_KERNELS_H
#define SMC_KERNELS_H

#include <nvector/nvector_serial.h>
#include <sundials/sundials_linearsolver.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include "util/internal.h"

/* Point v's hot operations (linear sum, scale, constant, weighted RMS norm,
 * and the error weights' absolute value, shift and inverse) at smc's
 * kernels; clones (N_VClone, IDAS's own vectors) inherit them.  Results are
 * bit-identical to the stock serial ones (but for the NaN a sum of two NaNs
 * returns). */
SMC_INTERNAL void smc_kernels_vector(N_Vector v);

/* The same for a sparse matrix's zeroing (IDAS zeroes its matrix before
 * every Jacobian evaluation). */
SMC_INTERNAL void smc_kernels_sparse(SUNMatrix A);

/* A KLU solver (SUNLinSol_KLU) that, re-initialised on the same pattern,
 * factors on its kept symbolic analysis instead of redoing it: the same
 * factors (the analysis depends on the pattern alone). */
SMC_INTERNAL void smc_kernels_klu(SUNLinearSolver S);

#endif
