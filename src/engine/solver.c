/* SUNDIALS IDA driver for the actuator DAE: smc_solve, the integration loop
 * over samples, breakpoints and root events, and the restarts at events
 * (solver.h).  The workspace and sparse solves, the forward sensitivities,
 * the trajectory and the static solve are in solver_ws.c, solver_sens.c,
 * solver_traj.c and solver_static.c, over solver_impl.h. */
#include <stdio.h>
#include <stdlib.h>

#include "engine/solver_impl.h"
#include "engine/effects.h"

#define MAX_MODE_ITERS 8
#define MAX_EVENTS_SAME_T 200
/* An event this close before a breakpoint or the run's end, relative to
 * 1 + |that time| (s), is "a hair before" it (integrate). */
#define HAIR_BEFORE_REL 1e-6

static int res_fn(realtype t, N_Vector y, N_Vector yp, N_Vector r, void *ud)
{
    smc_solver_ws *w = ud;
    if (!smc_model_residual(w->m, t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), N_VGetArrayPointer(r))) {
        if (t >= w->nan_t)
            w->nan_t = INFINITY; /* finite again beyond it: that NaN did not stop IDA */
        return 0;
    }
    w->nan_t = fmin(w->nan_t, t); /* the earliest, kept for the message should IDA give up */
    return 1;                     /* NaN: recoverable, IDA cuts h */
}

static int jac_fn(realtype t, realtype cj, N_Vector y, N_Vector yp, N_Vector r, SUNMatrix J,
                  void *ud, N_Vector t1, N_Vector t2, N_Vector t3)
{
    (void)r, (void)t1, (void)t2, (void)t3;
    smc_solver_ws *w = ud;
    return smc_solver_assemble(w, t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), 1.0, cj, NULL, J);
}

static int root_fn(realtype t, N_Vector y, N_Vector yp, realtype *g, void *ud)
{
    smc_solver_ws *w = ud;
    smc_model_roots(w->m, t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), g);
    return 0;
}

static void err_fn(int code, const char *module, const char *function, char *msg, void *ud)
{
    smc_solver_ws *w = ud;
    snprintf(w->idamsg, sizeof w->idamsg, "%s/%s (%d): %s", module, function, code, msg);
}

/* Consistent rates for the current modes (see solver.h). */
static int project_rates(smc_solver_ws *w, double t, smc_error *err)
{
    size_t n = smc_model_size(w->m);
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp);
    double *id = N_VGetArrayPointer(w->id), *rhs = N_VGetArrayPointer(w->rhs);
    double dt = 1e-7 * fmax(1.0, fabs(t));
    N_VConst(0.0, w->x);
    double *zero = N_VGetArrayPointer(w->x);
    if (smc_model_residual(w->m, t, y, zero, w->F0) || smc_model_residual(w->m, t + dt, y, zero, w->F1))
        return smc_error_set(err, SMC_ENUMERIC, "non-finite residual at t = %.6g s (restart)", t);
    for (size_t k = 0; k < n; k++)
        rhs[k] = id[k] > 0 ? -w->F0[k] : -(w->F1[k] - w->F0[k]) / dt;
    if (smc_solver_sparse_solve(w, t, y, yp, 0.0, 1.0, 0))
        return smc_error_set(err, SMC_ESOLVER, "consistent-rate solve failed at t = %.6g s (singular tangent?)", t);
    N_VScale(1.0, w->x, w->yp);
    return SMC_OK;
}

/* Restore g(y) = 0 on the algebraic rows with the fibre states held: the
 * state IDA interpolated at an event satisfies it only to its tolerance, and a
 * restart with a tiny first step turns that defect into huge rates. */
static int correct_algebraic(smc_solver_ws *w, double t, smc_error *err)
{
    size_t n = smc_model_size(w->m);
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp);
    double *id = N_VGetArrayPointer(w->id), *rhs = N_VGetArrayPointer(w->rhs), *dx = N_VGetArrayPointer(w->x);
    double gmax = 0;
    for (int it = 0; it < 30; it++) { /* a few; the smoothed ground contact may want more */
        if (smc_model_residual(w->m, t, y, yp, w->F0))
            return smc_error_set(err, SMC_ENUMERIC, "non-finite residual at t = %.6g s (restart)", t);
        gmax = 0;
        for (size_t k = 0; k < n; k++) {
            rhs[k] = id[k] > 0 ? 0.0 : -w->F0[k];
            gmax = fmax(gmax, fabs(rhs[k]));
        }
        if (gmax < 1e-9) /* IDA left it balanced to its own tolerance: nothing to do */
            break;
        int rc = smc_solver_sparse_solve(w, t, y, yp, 0.0, 0.0, 1);
        if (rc)
            return smc_error_set(err, SMC_ESOLVER, "equilibrium correction failed at t = %.6g s (%s)", t,
                                 rc == SMC_EINVAL ? "Jacobian entry outside the pattern" : "singular equilibrium tangent");
        for (size_t k = 0; k < n; k++)
            y[k] += dx[k];
    }
    if (gmax > 1e-8)
        return smc_error_set(err, SMC_ESOLVER, "equilibrium correction did not converge at t = %.6g s "
                             "(residual %.3g after 30 Newton steps)", t, gmax);
    return SMC_OK;
}

/* Active-set iteration: modes from rates, rates from modes, until they agree. */
static int select_modes(smc_solver_ws *w, double t, int *entered, smc_error *err)
{
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp);
    for (int it = 0; it < MAX_MODE_ITERS; it++) {
        int rc = project_rates(w, t, err);
        if (rc)
            return rc;
        int ch = smc_model_update_modes(w->m, t, y, yp, entered);
        w->st.mode_changes += ch;
        if (!ch)
            return SMC_OK;
    }
    return project_rates(w, t, err);
}

/* Scalar tolerances, or a vector where an unknown is not strain-sized
 * (smc_model_atol_scale: a viscoelastic overstress in MPa, whose 1e-8 MPa
 * absolute tolerance cost 8,215 error-test failures in 10,146 steps of a
 * 3-cycle run, against 166 in 1,982 with it scaled to a strain's). */
static int set_tolerances(smc_solver_ws *w, const smc_params *p, smc_error *err)
{
    N_Vector atol = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc_check(atol = N_VClone(w->y), smc_model_size(w->m), sizeof(realtype), err,
                            "solver tolerances"));
    double *a = N_VGetArrayPointer(atol);
    int unit = smc_model_atol_scale(w->m, a), bad;
    if (unit)
        bad = IDASStolerances(w->ida, p->solver.rtol, p->solver.atol);
    else {
        N_VScale(p->solver.atol, atol, atol);
        bad = IDASVtolerances(w->ida, p->solver.rtol, atol);
    }
    SMC_CHECK(!bad, err, SMC_ESOLVER, "IDA set-up failed: %s", w->idamsg);
done:
    if (atol)
        N_VDestroy(atol);
    return rc;
}

/* IDA's options after its tolerances (non-zero: one was refused, the reason
 * in w->idamsg). */
static int set_options(smc_solver_ws *w, const smc_params *p)
{
    int bad = IDASetUserData(w->ida, w) || IDASetLinearSolver(w->ida, w->LS[KLU_IDA], w->A[KLU_IDA]) ||
              IDASetJacFn(w->ida, jac_fn) || IDASetId(w->ida, w->id) ||
              IDASetMaxNumSteps(w->ida, p->solver.max_steps);
    if (!bad && p->solver.max_step_s > 0)
        bad = IDASetMaxStep(w->ida, p->solver.max_step_s);
    return bad;
}

/* The root functions, each caught falling through zero only. */
static int set_roots(smc_solver_ws *w, smc_error *err)
{
    size_t nr = smc_model_nroots(w->m);
    int *dir = NULL, rc = SMC_OK;
    if (!nr)
        return SMC_OK;
    SMC_TRY(smc_alloc(&dir, nr, sizeof *dir, err, "solver root directions"));
    for (size_t k = 0; k < nr; k++)
        dir[k] = -1;
    SMC_CHECK(!IDARootInit(w->ida, (int)nr, root_fn) && !IDASetRootDirection(w->ida, dir), err, SMC_ESOLVER,
              "IDA set-up failed: %s", w->idamsg);
done:
    free(dir);
    return rc;
}

/* The algebraic unknowns stay in IDA's error test: with IDASetSuppressAlg
 * their step-to-step history went unchecked and, where the SMP softens fast
 * (zeta 0.4 -> 0.2 within 2 s, cycle 4 of a 5-cycle run), outputs interpolated
 * from it jumped by several mm. */
static int ida_setup(smc_solver_ws *w, const smc_params *p, smc_error *err)
{
    int rc = SMC_OK;
    w->ida = IDACreate(w->ctx);
    SMC_CHECK(w->ida, err, SMC_ENOMEM, "IDACreate failed");
    SMC_CHECK(!IDASetErrHandlerFn(w->ida, err_fn, w) && !IDAInit(w->ida, res_fn, 0.0, w->y, w->yp), err,
              SMC_ESOLVER, "IDA set-up failed: %s", w->idamsg);
    SMC_TRY(set_tolerances(w, p, err));
    SMC_CHECK(!set_options(w, p), err, SMC_ESOLVER, "IDA set-up failed: %s", w->idamsg);
    SMC_TRY(set_roots(w, err));
done:
    return rc;
}

static void add_stats(smc_solver_ws *w)
{
    long v;
    if (!IDAGetNumSteps(w->ida, &v)) w->st.steps += v;
    if (!IDAGetNumResEvals(w->ida, &v)) w->st.res_evals += v;
    if (!IDAGetNumJacEvals(w->ida, &v)) w->st.jac_evals += v;
    if (!IDAGetNumNonlinSolvIters(w->ida, &v)) w->st.nonlin_iters += v;
    if (!IDAGetNumNonlinSolvConvFails(w->ida, &v)) w->st.nonlin_fails += v;
    if (!IDAGetNumErrTestFails(w->ida, &v)) w->st.err_fails += v;
}

/* A root IDA located but the active-set step did not act on would be found
 * again at once: apply the switch it stands for. */
static int honour_roots(smc_solver_ws *w, double t, int *entered, smc_error *err)
{
    int *info = NULL, n = 0, rc = SMC_OK;
    SMC_TRY(smc_alloc(&info, smc_model_nroots(w->m), sizeof *info, err, "solver root information"));
    if (!IDAGetRootInfo(w->ida, info))
        n = smc_model_apply_roots(w->m, info);
    *entered += n;
    w->st.mode_changes += n;
    if (n)
        SMC_TRY(project_rates(w, t, err));
done:
    free(info);
    return rc;
}

/* Re-decide modes and restart IDA with the last step size.  The
 * sensitivities are taken before the modes change and adjusted after
 * (smc_sens_event_begin, _end), then made consistent after IDAReInit. */
static int restart(smc_solver_ws *w, double t, int at_root, smc_error *err)
{
    realtype h = 0;
    IDAGetLastStep(w->ida, &h);
    add_stats(w);
    smc_model_set_drive_from(w->m, t); /* from here on: the segment after t */
    int entered = 0, rc = SMC_OK;
    SMC_TRY(correct_algebraic(w, t, err));
    if (w->sens)
        SMC_TRY(smc_sens_event_begin(w, t, at_root, err));
    smc_model_snapshot_modes(w->m);
    SMC_TRY(select_modes(w, t, &entered, err));
    if (at_root)
        SMC_TRY(honour_roots(w, t, &entered, err));
    smc_model_mark_branches(w->m, t, N_VGetArrayPointer(w->y), N_VGetArrayPointer(w->yp));
    if (w->sens)
        smc_sens_event_end(w, t);
    SMC_CHECK(!IDAReInit(w->ida, t, w->y, w->yp), err, SMC_ESOLVER, "IDAReInit failed at t = %.6g s: %s", t,
              w->idamsg);
    if (w->sens)
        SMC_TRY(smc_sens_restart(w, t, err));
    if (entered)
        h = fmin(h > 0 ? h : INFINITY, 1e-3 * smc_model_band_time(w->m, t));
    if (h > 0)
        IDASetInitStep(w->ida, h);
done:
    return rc;
}

/* ---- main loop ---------------------------------------------------------------- */

/* A failure with non-finite residuals at or beyond the time reached is
 * theirs: IDA only cut its step towards them until it gave up. */
static int ida_fail(smc_solver_ws *w, int flag, double t, smc_error *err)
{
    char *name = IDAGetReturnFlagName(flag); /* malloc'd by SUNDIALS */
    int rc = isfinite(w->nan_t) && w->nan_t >= t ? SMC_ENUMERIC : SMC_ESOLVER;
    if (rc == SMC_ENUMERIC)
        smc_error_set(err, rc, "non-finite residual at t = %.6g s: IDA stopped at t = %.6g s (%s)", w->nan_t, t,
                      name ? name : "?");
    else
        smc_error_set(err, rc, "IDA failed at t = %.6g s (%s): %s", t, name ? name : "?",
                      w->idamsg[0] ? w->idamsg : "no detail");
    free(name);
    return rc;
}

/* Integrate from *t towards t_next, stopping at the breakpoint tb; *t
 * becomes the time reached.  Returns IDASolve's flag. */
static int advance(smc_solver_ws *w, double t_next, double tb, double *t)
{
    IDASetStopTime(w->ida, tb);
    realtype tret = *t;
    int flag = IDASolve(w->ida, t_next, &tret, w->y, w->yp, IDA_NORMAL);
    *t = tret;
    return flag;
}

/* Record the output times from tout[k] up to t_last; returns the next k. */
static size_t record_until(smc_solver_ws *w, smc_trajectory *tr, const smc_solve_opts *o, const double *tout,
                           size_t nout, size_t k, double t_last)
{
    while (k < nout && tout[k] <= t_last)
        smc_solver_record(w, tr, o, tout[k++]);
    return k;
}

/* What stopped IDA at t, as bits: a root and a breakpoint can coincide.
 * Nothing of them (STOP_OUTPUT): an output time, or the run's end. */
enum {
    STOP_OUTPUT = 0,
    STOP_ROOT = 1,       /* a root function crossed zero (IDA_ROOT_RETURN): a mode switch */
    STOP_BREAKPOINT = 2, /* a protocol knot before the end: the drive's rate jumps */
    STOP_SMP_STALE = 4   /* heat transfer: an SMP cell's branch no longer matches its rate's sign */
};

static int classify_stop(smc_solver_ws *w, int flag, double t, double tb, double te)
{
    int stop = flag == IDA_ROOT_RETURN ? STOP_ROOT : STOP_OUTPUT;
    if (fabs(t - tb) <= smc_solver_same_t_tol(t) && t < te)
        return stop | STOP_BREAKPOINT;
    if (stop == STOP_OUTPUT && t < te &&
        smc_model_smp_stale(w->m, t, N_VGetArrayPointer(w->y), N_VGetArrayPointer(w->yp)))
        return STOP_SMP_STALE;
    return stop;
}

/* Consecutive events at one instant. */
typedef struct {
    double t;    /* of the last event (-inf: none yet) */
    int repeats; /* events in a row at it, beyond the first */
} event_run;

static int count_repeats(event_run *run, double t)
{
    run->repeats = t - run->t <= smc_solver_same_t_tol(t) ? run->repeats + 1 : 0;
    run->t = t;
    return run->repeats;
}

static int hair_before(double t, double t_mark)
{
    return t_mark - t < HAIR_BEFORE_REL * (1 + fabs(t_mark));
}

/* What to do with an event: restart IDA at it (the rule), or not. */
enum {
    EVENT_RESTART,
    EVENT_DEFER,  /* go on to the breakpoint just ahead and let its restart decide */
    EVENT_FINISH, /* at the run's end: the remaining outputs take the state reached */
    EVENT_CHATTER /* too many at one instant: fail */
};

static int event_action(int stop, int repeats, double t, double tb, double te)
{
    /* Roots that keep coming back a hair before a breakpoint come from the
     * drive's jump seen through interpolated rates. */
    if ((stop & STOP_ROOT) && repeats >= 2 && hair_before(t, tb) && tb < te)
        return EVENT_DEFER;
    /* Roots that keep firing a hair before the end of the run need no
     * restart: nothing is integrated after them. */
    if (repeats > MAX_EVENTS_SAME_T)
        return hair_before(t, te) ? EVENT_FINISH : EVENT_CHATTER;
    return EVENT_RESTART;
}

/* Which roots fired, by parity.  The root functions come in pairs, 2q and
 * 2q + 1 for SMA fibre q (smc_model_nroots): the even one is g0 (an
 * elastic fibre's forward surface, a transforming fibre's driving rate
 * reversing), the odd one g1 (the reverse surface, the band's far edge). */
static void log_roots(smc_solver_ws *w, const smc_logger *log)
{
    int nr = (int)smc_model_nroots(w->m), *info = NULL;
    int even = 0, odd = 0, first = -1;
    smc_alloc(&info, (size_t)nr, sizeof *info, NULL, "solver"); /* none: the counts stay 0 */
    for (int r = 0; info && !IDAGetRootInfo(w->ida, info) && r < nr; r++) {
        if (!info[r])
            continue;
        if (r % 2)
            odd++;
        else
            even++;
        if (first < 0)
            first = r;
    }
    smc_log(log, SMC_LOG_DEBUG, "roots: %d even, %d odd (first index %d of %d)", even, odd, first, nr);
    free(info);
}

static void log_event(smc_solver_ws *w, const smc_logger *log, double t, int stop)
{
    long c[3];
    smc_model_mode_counts(w->m, c);
    smc_log(log, SMC_LOG_DEBUG,
            "event at t = %.6f s (%s): SMA fibres elastic %ld, forward %ld, reverse %ld; %ld steps so far", t,
            (stop & STOP_BREAKPOINT) ? "breakpoint" : "root", c[0], c[1], c[2], w->st.steps);
}

/* From tout[0] to the last output time: each IDASolve ends at the next
 * output time, a breakpoint or a root; events restart IDA. */
static int integrate(smc_solver_ws *w, smc_trajectory *tr, const smc_solve_opts *o, const double *tout,
                     size_t nout, smc_error *err)
{
    double t = tout[0], te = smc_protocol_t_end(w->pr);
    event_run run = {.t = -INFINITY, .repeats = 0};
    smc_solver_record(w, tr, o, t);
    size_t k = 1;
    while (k < nout) {
        double tb = smc_protocol_next_break(w->pr, t);
        int flag = advance(w, fmin(tout[k], tb), tb, &t);
        if (flag < 0)
            return ida_fail(w, flag, t, err);
        k = record_until(w, tr, o, tout, nout, k, t + smc_solver_same_t_tol(t));
        if (o->progress)
            o->progress(o->progress_user, t, te);
        int stop = classify_stop(w, flag, t, tb, te);
        if (stop == STOP_OUTPUT)
            continue;
        w->st.root_events += (stop & STOP_ROOT) != 0;
        w->st.breakpoints += (stop & STOP_BREAKPOINT) != 0;
        switch (event_action(stop, count_repeats(&run, t), t, tb, te)) {
        case EVENT_DEFER:
            continue;
        case EVENT_FINISH:
            record_until(w, tr, o, tout, nout, k, INFINITY);
            return SMC_OK;
        case EVENT_CHATTER:
            return smc_error_set(err, SMC_ESOLVER, "mode switches chatter at t = %.9g s (run ends at %.9g s)", t, te);
        default:
            break;
        }
        if (o->log && (stop & STOP_ROOT))
            log_roots(w, o->log);
        int rc = restart(w, t, (stop & STOP_ROOT) != 0, err);
        if (rc)
            return rc;
        if (o->log)
            log_event(w, o->log, t, stop);
    }
    return SMC_OK;
}

/* A consistent start at t0: loads (self-weight) or frozen strains may leave
 * the flat start out of balance, and its rates follow from the modes. */
static int start(smc_solver_ws *w, double t0, smc_error *err)
{
    int entered = 0, rc = SMC_OK;
    SMC_TRY(correct_algebraic(w, t0, err));
    smc_model_update_modes(w->m, t0, N_VGetArrayPointer(w->y), N_VGetArrayPointer(w->yp), &entered);
    SMC_TRY(select_modes(w, t0, &entered, err));
done:
    return rc;
}

/* The run on the initialised workspace w into tr: its output times and
 * arrays, the start, IDA (and the sensitivities) set up, the integration;
 * then, failed or not, IDA's counters and the wall time from t_start in tr. */
static int run(smc_solver_ws *w, const smc_solve_opts *o, double t_start, smc_trajectory *tr, smc_error *err)
{
    smc_model *m = w->m;
    double *tout = NULL;
    size_t nout = 0;
    int rc = SMC_OK;
    SMC_TRY(smc_solver_output_times(w->pr, o, &tout, &nout, err));
    SMC_TRY(smc_solver_traj_alloc(tr, m, nout, o->nshape_times, err));
    /* steps from t0 integrate the segments after each knot they start at and
     * before each they end at (a restart moves this on) */
    smc_model_set_drive_from(m, tout[0]);
    SMC_TRY(start(w, tout[0], err));
    SMC_TRY(ida_setup(w, smc_model_params(m), err));
    if (o->nsens)
        SMC_TRY(smc_alloc(&tr->ddefl_dp, nout * o->nsens, sizeof *tr->ddefl_dp, err, "solver sensitivities"));
    SMC_TRY(smc_sens_setup(w, o, smc_model_params(m), err));
    tr->nsens = o->nsens;
    SMC_TRY(integrate(w, tr, o, tout, nout, err));
done:
    if (w->ida)
        add_stats(w);
    w->st.wall_s = smc_now_s() - t_start;
    tr->stats = w->st;
    tr->nstates = smc_model_size(m);
    free(tout);
    return rc;
}

int smc_solve(smc_model *m, const smc_protocol *pr, const smc_solve_opts *o,
              smc_trajectory **out, smc_error *err)
{
    double t_start = smc_now_s();
    smc_solver_ws w;
    smc_trajectory *tr = NULL;
    int rc = SMC_OK;
    smc_model_set_temperature(m, pr, 0.0); /* before the initial state, which starts at T(t0) */
    SMC_TRY(smc_solver_ws_init(&w, m, err)); /* w is set also when this fails: cleared at done */
    w.pr = pr;
    SMC_TRY(smc_alloc(&tr, 1, sizeof *tr, err, "solver"));
    SMC_TRY(run(&w, o, t_start, tr, err));
    *out = tr;
    tr = NULL;
done:
    /* the protocol is the caller's: do not keep pointing at it */
    smc_model_set_temperature(m, NULL, smc_model_params(m)->protocol.room_temperature_C);
    smc_model_set_drive_from(m, INFINITY);
    smc_solver_ws_clear(&w);
    smc_trajectory_free(tr);
    return rc;
}
