/* Design optimisation with the embedding API and GSL multimin: choose the
 * strip thickness and the SMP's T_g to maximise the limit-cycle stroke of
 * the self-accommodated actuator, subject to a bound on the settled
 * deflection (the strip must come back within settled_max_mm of flat).
 *
 *   build/optimise [CONFIG] [max_iterations] [settled_max_mm]
 *
 * Exit status: 0 the result meets the bound, 1 a run failed (its message on
 * stderr), 3 the result violates the bound (the penalty's slack aside).
 *
 * Objective (minimised): -stroke + mu * max(0, settled - settled_max)^2, over
 * z in R^2 mapped onto the bounds x = lo + (hi - lo)(1 + tanh z)/2, with
 * BFGS (gsl_multimin_fdfminimizer_vector_bfgs2) and the API's gradients
 * (smc_actuator_gradients: both metrics' derivatives from the same IDAS
 * sensitivity runs, chain rule through the map). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_multimin.h>

#include "smc/api.h"

#define NX 2
static const char *const keys[NX] = {"geometry.thickness_mm", "smp.Tg_C"};
static const double lo[NX] = {1.2, 38.0}, hi[NX] = {3.0, 52.0};

typedef struct {
    smc_actuator *a;
    double settled_max, mu;
    int evals, failed; /* failed: runs that did not complete (err holds the last message) */
    smc_error err;
} problem;

static double to_x(double z, int k) { return lo[k] + (hi[k] - lo[k]) * 0.5 * (1 + tanh(z)); }
static double dx_dz(double z, int k) { return (hi[k] - lo[k]) * 0.5 / (cosh(z) * cosh(z)); }
static double to_z(double x, int k) { return atanh(2 * (x - lo[k]) / (hi[k] - lo[k]) - 1); }

static double failure(problem *pb)
{
    pb->failed++;
    return NAN; /* BFGS then stops with "no progress": the message is reported at the end */
}

/* Objective and, if g, its gradient in z; NAN when a run fails. */
static double objective(const gsl_vector *z, problem *pb, gsl_vector *g)
{
    static const char *const metrics[2] = {"limit_stroke_mm", "settled_deflection_mm"};
    double stroke, settled, gm[2 * NX], *gs = gm, *gt = gm + NX;
    for (int k = 0; k < NX; k++)
        if (smc_actuator_set(pb->a, keys[k], to_x(gsl_vector_get(z, k), k), &pb->err))
            return failure(pb);
    if (smc_actuator_run(pb->a, &pb->err) || smc_actuator_metric(pb->a, "limit_stroke_mm", &stroke, &pb->err) ||
        smc_actuator_metric(pb->a, "settled_deflection_mm", &settled, &pb->err))
        return failure(pb);
    pb->evals++;
    double over = settled - pb->settled_max, f = -stroke + (over > 0 ? pb->mu * over * over : 0);
    if (g) {
        if (smc_actuator_gradients(pb->a, metrics, 2, keys, NX, 0, 2, gm, &pb->err))
            return failure(pb);
        for (int k = 0; k < NX; k++)
            gsl_vector_set(g, k, (-gs[k] + (over > 0 ? 2 * pb->mu * over * gt[k] : 0)) * dx_dz(gsl_vector_get(z, k), k));
    }
    return f;
}

static double f_only(const gsl_vector *z, void *p) { return objective(z, p, NULL); }
static void df_only(const gsl_vector *z, void *p, gsl_vector *g) { objective(z, p, g); }
static void fdf(const gsl_vector *z, void *p, double *f, gsl_vector *g) { *f = objective(z, p, g); }

int main(int argc, char **argv)
{
    gsl_set_error_handler_off();
    const char *config = argc > 1 ? argv[1] : "configs/paper-self-accommodated.ini";
    int max_iter = argc > 2 ? atoi(argv[2]) : 20;
    problem pb = {.settled_max = argc > 3 ? atof(argv[3]) : 10.0, .mu = 100.0};
    if (smc_actuator_alloc_file(config, &pb.a, &pb.err) || smc_actuator_set(pb.a, "protocol.cycles", 2, &pb.err)) {
        fprintf(stderr, "optimise: %s\n", pb.err.msg);
        return 1;
    }
    gsl_multimin_function_fdf fn = {f_only, df_only, fdf, NX, &pb};
    gsl_vector *z = gsl_vector_alloc(NX);
    for (int k = 0; k < NX; k++) {
        double x;
        smc_actuator_get(pb.a, keys[k], &x, &pb.err);
        gsl_vector_set(z, k, to_z(fmin(fmax(x, lo[k] + 1e-3), hi[k] - 1e-3), k));
    }
    gsl_multimin_fdfminimizer *m = gsl_multimin_fdfminimizer_alloc(gsl_multimin_fdfminimizer_vector_bfgs2, NX);
    double s0;
    if (isnan(objective(z, &pb, NULL)) || smc_actuator_metric(pb.a, "limit_stroke_mm", &s0, &pb.err)) {
        fprintf(stderr, "optimise: the run at the start failed: %s\n", pb.err.msg);
        return 1;
    }
    printf("start: thickness %.4f mm, T_g %.3f degC -> limit-cycle stroke %.4f mm\n", to_x(gsl_vector_get(z, 0), 0),
           to_x(gsl_vector_get(z, 1), 1), s0);
    gsl_multimin_fdfminimizer_set(m, &fn, z, 0.3, 0.1);
    printf("iter  thickness_mm  Tg_C    objective\n");
    int status = GSL_CONTINUE, done = 0, rc = GSL_SUCCESS;
    while (status == GSL_CONTINUE && done < max_iter) {
        if ((rc = gsl_multimin_fdfminimizer_iterate(m)) != GSL_SUCCESS)
            break; /* the line search found no lower point: as far as BFGS gets */
        const gsl_vector *x = gsl_multimin_fdfminimizer_x(m);
        printf("%4d  %12.5f  %6.3f  %10.5f\n", ++done, to_x(gsl_vector_get(x, 0), 0), to_x(gsl_vector_get(x, 1), 1),
               gsl_multimin_fdfminimizer_minimum(m));
        status = gsl_multimin_test_gradient(gsl_multimin_fdfminimizer_gradient(m), 1e-3);
    }
    const gsl_vector *x = gsl_multimin_fdfminimizer_x(m);
    double stroke = NAN, settled = NAN;
    int failed_before = pb.failed;
    objective(x, &pb, NULL);
    if (pb.failed > failed_before || smc_actuator_metric(pb.a, "limit_stroke_mm", &stroke, &pb.err) ||
        smc_actuator_metric(pb.a, "settled_deflection_mm", &settled, &pb.err)) {
        fprintf(stderr, "optimise: the run at the result failed: %s\n", pb.err.msg);
        return 1;
    }
    const char *why = status == GSL_SUCCESS ? "converged (gradient below 1e-3)"
                      : rc != GSL_SUCCESS   ? gsl_strerror(rc)
                                            : "iteration budget used";
    printf("result: thickness %.4f mm, T_g %.3f degC -> limit-cycle stroke %.4f mm, settled %.4f mm (bound %.2f); "
           "%d BFGS iteration%s, %d objective runs (+2 sensitivity runs per gradient); stopped: %s\n",
           to_x(gsl_vector_get(x, 0), 0), to_x(gsl_vector_get(x, 1), 1), stroke, settled, pb.settled_max, done,
           done == 1 ? "" : "s", pb.evals, why);
    if (pb.failed)
        fprintf(stderr, "optimise: %d run(s) on the way failed, the last: %s\n", pb.failed, pb.err.msg);
    int feasible = settled <= pb.settled_max + 0.05; /* the quadratic penalty's slack */
    if (!feasible)
        printf("INFEASIBLE: settled %.4f mm exceeds the bound %.2f mm\n", settled, pb.settled_max);
    gsl_multimin_fdfminimizer_free(m);
    gsl_vector_free(z);
    smc_actuator_free(pb.a);
    return feasible ? 0 : 3;
}
