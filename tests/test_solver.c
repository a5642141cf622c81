/* The IDA driver (src/engine/solver.h) through its own functions, not the
 * CLI: what smc_solve returns (samples, shapes, callbacks, counters), how
 * it fails, and the static solve's load continuation.  The physics of the
 * trajectories is held elsewhere (test_paper.c, test_beam.c, test_effects.c);
 * here the contract of the driver.
 *
 * A tiny model (2 elements, 4 + 4 fibre cells, 5 s heating + 5 s cooling,
 * the default NiTi/SMP strip): a solve takes a few milliseconds. */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "engine/beam.h"
#include "engine/model.h"
#include "engine/solver.h"
#include "smc/config.h"
#include "smc/protocol.h"

static const char *const TINY_SETS[] = {"beam.elements=2",        "section.sma_cells=4", "section.smp_thickness_cells=4",
                                        "protocol.heat_time_s=5", "protocol.cool_time_s=5", NULL};

/* The tiny model with extra assignments (NULL-terminated, may be NULL). */
static void tiny(const char *const *extra, smc_model **m, smc_protocol **pr)
{
    smc_params p;
    smc_error e = {0, ""};
    smc_params_default(&p);
    for (size_t k = 0; TINY_SETS[k]; k++)
        cr_assert_eq(smc_config_apply_set(&p, TINY_SETS[k], &e), SMC_OK, "%s", e.msg);
    for (size_t k = 0; extra && extra[k]; k++)
        cr_assert_eq(smc_config_apply_set(&p, extra[k], &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_model_alloc(&p, m, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_protocol_alloc(&p, pr, &e), SMC_OK, "%s", e.msg);
}

static void tiny_free(smc_model *m, smc_protocol *pr)
{
    smc_protocol_free(pr);
    smc_model_free(m);
}

/* n uniform samples t0 + (te - t0) i / (n - 1): the same expression as the
 * driver's, so equal bit for bit. */
Test(solver, samples_are_uniform_and_cover_the_protocol)
{
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr = NULL;
    smc_error e = {0, ""};
    tiny(NULL, &m, &pr);
    const double t0 = pr->t[0], te = smc_protocol_t_end(pr);
    smc_solve_opts o = {.samples = 40};
    cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(tr->n, 41, "%zu samples for 40 intervals", tr->n);
    for (size_t i = 0; i < tr->n; i++) {
        cr_expect_eq(tr->s[i].t_s, t0 + (te - t0) * (double)i / 40, "sample %zu at %.17g s", i, tr->s[i].t_s);
        cr_expect(isfinite(tr->s[i].deflection_mm), "sample %zu: deflection %g", i, tr->s[i].deflection_mm);
        cr_expect_eq(tr->s[i].T_C, smc_protocol_eval(pr, tr->s[i].t_s, NULL), "sample %zu: T is the protocol's", i);
    }
    cr_expect_eq(tr->s[0].t_s, 0.0);
    cr_expect_eq(tr->s[tr->n - 1].t_s, 10.0, "the last sample is the end of the protocol (5 s + 5 s)");
    cr_expect_eq(tr->nshape, 0);
    cr_expect_eq(tr->nstates, smc_model_size(m));
    smc_trajectory_free(tr);
    tiny_free(m, pr);
}

/* Shape times join the uniform samples in time order (given out of order:
 * two off the grid, one on a uniform sample, one past the end that is
 * dropped). */
Test(solver, shape_times_are_sampled_in_order_with_their_shapes)
{
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr = NULL;
    smc_error e = {0, ""};
    tiny(NULL, &m, &pr);
    const double shapes[] = {7.3, 2.5, 5.0, 12.0}; /* 5.0 is a uniform sample; 12 s is after the end */
    smc_solve_opts o = {.samples = 10, .shape_times = shapes, .nshape_times = 4};
    cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
    cr_expect_eq(tr->n, 11 + 2, "11 uniform samples and 2 shape times off the grid: %zu", tr->n);
    for (size_t i = 1; i < tr->n; i++)
        cr_expect_gt(tr->s[i].t_s, tr->s[i - 1].t_s, "samples out of order at %zu", i);
    cr_assert_eq(tr->nshape, 3, "%zu shapes", tr->nshape);
    const double want[] = {2.5, 5.0, 7.3};
    const smc_beam *b = smc_model_beam(m);
    cr_expect_eq(tr->npts, 4 * (size_t)b->ne + 1);
    for (size_t k = 0; k < 3; k++) {
        cr_expect_eq(tr->shape_t[k], want[k], "shape %zu at %g s", k, tr->shape_t[k]);
        cr_expect_eq(tr->shape_x[k * tr->npts], 0.0, "shape %zu starts at the clamp", k);
        cr_expect(fabs(tr->shape_s[tr->npts - 1] - b->L) < 1e-12, "arc length ends at L");
    }
    smc_trajectory_free(tr);
    tiny_free(m, pr);
}

typedef struct calls {
    int progress, samples;
    double last_t, t_end, first_sample_t;
    size_t nstate;
    int bad_order, bad_end;
} calls;

static void on_progress(void *user, double t_s, double t_end_s)
{
    calls *c = user;
    c->bad_order += t_s < c->last_t;
    c->bad_end += t_end_s != c->t_end;
    c->last_t = t_s;
    c->progress++;
}

static void on_sample(void *user, const smc_model *m, double t_s, const double *y, const double *yp)
{
    calls *c = user;
    (void)yp;
    if (!c->samples++)
        c->first_sample_t = t_s;
    c->nstate = smc_model_size(m);
    c->bad_order += !isfinite(y[0]);
}

Test(solver, callbacks_see_every_sample_and_progress_reaches_the_end)
{
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr = NULL;
    smc_error e = {0, ""};
    tiny(NULL, &m, &pr);
    calls c = {.t_end = smc_protocol_t_end(pr), .first_sample_t = -1};
    smc_solve_opts o = {.samples = 20, .progress = on_progress, .on_sample = on_sample, .progress_user = &c};
    cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
    cr_expect_eq(c.samples, (int)tr->n, "on_sample %d times for %zu samples", c.samples, tr->n);
    cr_expect_eq(c.first_sample_t, 0.0);
    cr_expect_eq(c.nstate, smc_model_size(m));
    cr_expect_geq(c.progress, 1);
    cr_expect_eq(c.bad_order, 0, "progress went back in time or a state was not finite");
    cr_expect_eq(c.bad_end, 0, "progress reported another end time");
    cr_expect_eq(c.last_t, c.t_end, "the last progress call is at %g s, not the end", c.last_t);
    smc_trajectory_free(tr);
    tiny_free(m, pr);
}

/* The counters of one heating/cooling cycle: the wire transforms both ways
 * (root events), the ramp's turn at 5 s is one breakpoint restart, and IDA's
 * counts are ordered as its algorithm makes them. */
Test(solver, stats_counters_are_consistent)
{
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr = NULL;
    smc_error e = {0, ""};
    tiny(NULL, &m, &pr);
    smc_solve_opts o = {.samples = 20};
    cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
    const smc_solver_stats *s = &tr->stats;
    long inner = 0;
    for (size_t k = 0; k < pr->n; k++)
        inner += pr->t[k] > pr->t[0] && pr->t[k] < smc_protocol_t_end(pr);
    cr_log_info("steps %ld, residuals %ld, Jacobians %ld, Newton iterations %ld (%ld failed), error test fails %ld, "
                "roots %ld, breakpoints %ld (%ld inner knots), mode changes %ld, %.4f s",
                s->steps, s->res_evals, s->jac_evals, s->nonlin_iters, s->nonlin_fails, s->err_fails, s->root_events,
                s->breakpoints, inner, s->mode_changes, s->wall_s);
    cr_expect_gt(s->steps, 0);
    cr_expect_geq(s->nonlin_iters, s->steps, "every step takes a Newton iteration at least");
    cr_expect_geq(s->res_evals, s->nonlin_iters, "every Newton iteration evaluates the residual");
    cr_expect(s->jac_evals >= 1 && s->jac_evals <= s->res_evals, "Jacobians %ld", s->jac_evals);
    cr_expect(s->nonlin_fails >= 0 && s->err_fails >= 0);
    cr_expect_gt(s->root_events, 0, "the wire transforms: a root event at least");
    cr_expect_geq(s->mode_changes, 2, "forward and reverse transformation: 2 mode changes at least");
    cr_expect_eq(s->breakpoints, inner, "%ld breakpoint restarts for %ld inner knots", s->breakpoints, inner);
    cr_expect(s->wall_s > 0 && s->wall_s < 60, "wall time %g s", s->wall_s);
    smc_trajectory_free(tr);
    tiny_free(m, pr);
}

/* A model solved twice gives the same trajectory bit for bit: nothing of a
 * solve stays behind in the model (modes, drive source, loads). */
Test(solver, a_model_solved_twice_gives_the_same_trajectory)
{
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr[2] = {NULL, NULL};
    smc_error e = {0, ""};
    tiny(NULL, &m, &pr);
    smc_solve_opts o = {.samples = 20};
    for (int k = 0; k < 2; k++)
        cr_assert_eq(smc_solve(m, pr, &o, &tr[k], &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(tr[0]->n, tr[1]->n);
    for (size_t i = 0; i < tr[0]->n; i++)
        cr_expect_eq(tr[0]->s[i].deflection_mm, tr[1]->s[i].deflection_mm, "sample %zu: %.17g vs %.17g mm", i,
                     tr[0]->s[i].deflection_mm, tr[1]->s[i].deflection_mm);
    cr_expect_eq(tr[0]->stats.steps, tr[1]->stats.steps);
    smc_trajectory_free(tr[0]);
    smc_trajectory_free(tr[1]);
    tiny_free(m, pr);
}

/* solver.max_steps = 10: SMC_ESOLVER, a message naming IDA's flag and a
 * time inside the protocol, and no trajectory. */
Test(solver, step_budget_error_names_the_time_and_returns_no_trajectory)
{
    const char *const sets[] = {"solver.max_steps=10", NULL};
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr = NULL;
    smc_error e = {0, ""};
    tiny(sets, &m, &pr);
    smc_solve_opts o = {.samples = 20};
    cr_expect_eq(smc_solve(m, pr, &o, &tr, &e), SMC_ESOLVER, "%s", e.msg);
    cr_expect_null(tr, "a failed solve returns no trajectory");
    double t = NAN;
    const char *at = strstr(e.msg, "IDA failed at t = ");
    cr_expect(at && sscanf(at + 18, "%lf", &t) == 1, "message: %s", e.msg);
    cr_expect(t > 0 && t < smc_protocol_t_end(pr), "failure time %g s outside (0, 10) s: %s", t, e.msg);
    cr_expect(strstr(e.msg, "IDA_TOO_MUCH_WORK"), "%s", e.msg);
    cr_log_info("step budget 10: %s", e.msg);
    tiny_free(m, pr);
}

Test(solver, trajectory_free_of_null_is_a_no_op)
{
    smc_trajectory_free(NULL);
}

/* Elastic statics have one equilibrium: load continuation in 1 and in 10
 * steps reaches the same tip position (lambda = P L^2/EI = 3, a large
 * rotation: tip angle about 1 rad).  Measured: 7.1e-15 mm apart on 8
 * elements (the residual at the returned state 6.4e-14); held to 1e-9 L (Newton's stopping tests are 1e-11 on the
 * residual, 1e-13 relative on the step). */
Test(solver, static_solve_reaches_one_equilibrium_in_any_number_of_load_steps)
{
    smc_params p;
    smc_error e = {0, ""};
    smc_params_default(&p);
    p.beam.supports = SMC_SUPPORT_CANTILEVER;
    p.beam.elements = 8;
    double tip[2][3];
    const int steps[2] = {1, 10};
    for (int k = 0; k < 2; k++) {
        smc_model *m = NULL;
        cr_assert_eq(smc_model_alloc_elastic(&p, 1000.0, 8, &m, &e), SMC_OK, "%s", e.msg);
        const smc_beam *b = smc_model_beam(m);
        const double EI = smc_section_EI(smc_model_section(m), SMC_MAT_ELASTIC, 1000.0);
        smc_beam_loads ld = {0};
        ld.tip_Fy_N = 3.0 * EI / (b->L * b->L);
        smc_model_set_loads(m, &ld, 1.0);
        size_t n = smc_model_size(m);
        double *y = malloc(n * sizeof *y), *yp = calloc(n, sizeof *yp), *F = malloc(n * sizeof *F);
        cr_assert(y && yp && F);
        smc_model_initial_state(m, y);
        cr_assert_eq(smc_static_solve(m, steps[k], y, &e), SMC_OK, "%d steps: %s", steps[k], e.msg);
        size_t t = smc_beam_node(b, b->ne);
        tip[k][0] = y[t + SMC_BEAM_X];
        tip[k][1] = y[t + SMC_BEAM_Y];
        tip[k][2] = y[t + SMC_BEAM_THETA];
        cr_assert_eq(smc_model_residual(m, 0.0, y, yp, F), SMC_OK);
        double fmax_abs = 0;
        for (size_t i = 0; i < n; i++)
            fmax_abs = fmax(fmax_abs, fabs(F[i]));
        cr_expect_lt(fmax_abs, 1e-8, "%d steps: residual %g at the returned state", steps[k], fmax_abs);
        cr_expect(tip[k][2] > 0.9 && tip[k][2] < 1.1, "tip angle %g rad", tip[k][2]);
        if (k)
            cr_log_info("1 vs 10 load steps: tip x %.3g mm, y %.3g mm, angle %.3g rad apart; residual %.2g",
                        fabs(tip[1][0] - tip[0][0]), fabs(tip[1][1] - tip[0][1]), fabs(tip[1][2] - tip[0][2]),
                        fmax_abs);
        const double L = b->L;
        if (k)
            for (int c = 0; c < 3; c++)
                cr_expect_lt(fabs(tip[1][c] - tip[0][c]), 1e-9 * (c < 2 ? L : 1.0), "component %d: %.17g vs %.17g", c,
                             tip[0][c], tip[1][c]);
        free(y);
        free(yp);
        free(F);
        smc_model_free(m);
    }
}
