/* Private to the solver's files, as SUNDIALS' idas_impl.h is to idas.c,
 * idas_ic.c, idas_nls_stg.c:
 *   solver.c         the IDA driver: smc_solve, the integration loop, restarts
 *   solver_ws.c      the workspace, KLU assembly and the sparse solves
 *   solver_sens.c    forward sensitivities (their own workspace, smc_sens)
 *   solver_traj.c    output times, samples, the trajectory
 *   solver_static.c  the static Newton solve (smc_static_solve)
 * Nothing here is part of the library's API (SMC_INTERNAL). */
#ifndef SMC_SOLVER_IMPL_H
#define SMC_SOLVER_IMPL_H

#include <math.h>

#include <idas/idas.h> /* IDA with forward sensitivities; the same IDA calls */
#include <nvector/nvector_serial.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include "engine/jac.h"
#include "engine/solver.h"
#include "engine/protocol_impl.h"
#include "util/internal.h"

/* One KLU solver per kind of matrix, so that refactorisations reuse the
 * pivots of a similar one.  KLU_IDA: IDA's; KLU_PROJ: rate projections;
 * KLU_CORR: equilibrium corrections and statics. */
enum { KLU_IDA, KLU_PROJ, KLU_CORR, KLU_N };

/* Two times this close, relative to 1 + |t| (s), are the same instant: an
 * output time IDA stopped a hair short of, a breakpoint it stopped at, an
 * event repeated at one time, two requested sample times. */
#define SMC_SOLVER_SAME_T_REL 1e-9

static inline double smc_solver_same_t_tol(double t)
{
    return SMC_SOLVER_SAME_T_REL * (1 + fabs(t));
}

typedef struct smc_sens smc_sens; /* solver_sens.c */

typedef struct smc_solver_ws {
    smc_model *m;
    const smc_protocol *pr;
    struct smc_jac J;
    SUNContext ctx;
    void *ida;
    N_Vector y, yp, id, x, rhs;
    double *F0, *F1;
    SUNMatrix A[KLU_N];
    SUNLinearSolver LS[KLU_N];
    char idamsg[512];
    smc_solver_stats st;
    double nan_t;   /* earliest t of a non-finite residual since (inf: none) */
    smc_sens *sens; /* forward sensitivities (smc_solve_opts.sens_offsets; NULL: none) */
} smc_solver_ws;

/* ---- solver_ws.c ---- */

/** Vectors, the sparsity pattern (recorded once), matrices and KLU (AMD
 * ordering); the state y at the model's initial state.  w is set also when
 * this fails: release it with smc_solver_ws_clear in either case. */
SMC_INTERNAL int smc_solver_ws_init(smc_solver_ws *w, smc_model *m, smc_error *err);
/** Free what w holds (w itself is the caller's; NULL or cleared: nothing). */
SMC_INTERNAL void smc_solver_ws_clear(smc_solver_ws *w);

/** Assemble a_diff dF/dy + b dF/dy' into the CSR matrix A; where unit (not
 * NULL) marks a differential unknown, add 1 on its diagonal.  -1: an entry
 * outside the recorded pattern. */
SMC_INTERNAL int smc_solver_assemble(smc_solver_ws *w, double t, const double *y, const double *yp, double a,
                                     double b, const double *unit, SUNMatrix A);

/** Assemble and factor the matrix of smc_solver_sparse_solve into the KLU
 * slot returned in *slot (for smc_solver_back_solve). */
SMC_INTERNAL int smc_solver_factor(smc_solver_ws *w, double t, const double *y, const double *yp, double a,
                                   double b, int pin_diff, int *slot);
/** w->x = A^-1 w->rhs with the factors of smc_solver_factor. */
SMC_INTERNAL int smc_solver_back_solve(smc_solver_ws *w, int slot);
/** Solve (a F_y + b F_y') w->x = w->rhs with a freshly assembled matrix; with
 * pin_diff the differential rows become unit rows (their unknowns held). */
SMC_INTERNAL int smc_solver_sparse_solve(smc_solver_ws *w, double t, const double *y, const double *yp, double a,
                                         double b, int pin_diff);

/* ---- solver_sens.c ---- */

/** With o->nsens: allocate w->sens, the consistent initial sensitivities and
 * IDAS's sensitivity module (after IDA's set-up); without, nothing. */
SMC_INTERNAL int smc_sens_setup(smc_solver_ws *w, const smc_solve_opts *o, const smc_params *p, smc_error *err);
SMC_INTERNAL void smc_sens_free(smc_sens *s);

/** An event at t, before the modes change (w->sens not NULL): the
 * sensitivities IDAS carried to t and, at a root, how the event time moves
 * with each parameter (for smc_sens_event_end). */
SMC_INTERNAL int smc_sens_event_begin(smc_solver_ws *w, double t, int at_root, smc_error *err);
/** After the modes changed: the sensitivities' jump at a root, and 0 for the
 * states of completed transformations. */
SMC_INTERNAL void smc_sens_event_end(smc_solver_ws *w, double t);
/** After IDAReInit: consistent sensitivities for the new modes, IDAS restarted. */
SMC_INTERNAL int smc_sens_restart(smc_solver_ws *w, double t, smc_error *err);

/** d deflection / d p_i at the sample just added to tr (tr->n - 1). */
SMC_INTERNAL void smc_sens_record(smc_solver_ws *w, smc_trajectory *tr, double t);

/* ---- solver_traj.c ---- */

/** Uniform samples plus the shape times, sorted, de-duplicated, inside
 * [t0, t_end] (malloc'd into *out). */
SMC_INTERNAL int smc_solver_output_times(const smc_protocol *pr, const smc_solve_opts *o, double **out, size_t *n,
                                         smc_error *err);
/** The trajectory's arrays for nsamp samples and nshape shapes of model m. */
SMC_INTERNAL int smc_solver_traj_alloc(smc_trajectory *tr, const smc_model *m, size_t nsamp, size_t nshape,
                                       smc_error *err);
/** Append the sample at t (the state in w->y, w->yp), and its shape when t is
 * a shape time. */
SMC_INTERNAL void smc_solver_record(smc_solver_ws *w, smc_trajectory *tr, const smc_solve_opts *o, double t);

#endif
