/* Forward sensitivities (IDAS, staggered corrector) of the state with
 * respect to smc_solve_opts.sens_offsets: their residuals, consistent
 * initial values after each restart, the jump at a root event, and
 * d deflection / dp at the samples.  Their workspace is smc_sens, apart from
 * the solver's (solver_impl.h). */
#include <stdlib.h>
#include <string.h>

#include "engine/sens_twin.h"
#include "engine/solver_impl.h"

struct smc_sens {
    size_t ns;
    const size_t *soff;                 /* [ns] offsetof(smc_params, ...) of each parameter */
    N_Vector *yS, *ypS;                 /* [ns] s_i and sp_i */
    double *ys, *yps, *Fs;              /* perturbed state, rates and residual */
    double *yp_before, *g0, *g1, *dtau; /* rates before an event, root values, dtau/dp */
    smc_twins *tw;                      /* F_p of the parameters built in at allocation */
    double *Jy;                         /* [J.nnz] dF/dy */
    double *jy, jt;                     /* [2 n] (y, yp) and t they are for (jt NAN: none) */
    unsigned long jgen;                 /* counts the points jac_split assembled at */
    double yp_scale;                    /* vec_scale of the rates there (for sens_update's steps) */
    double *last;                       /* [3 n ns]: per parameter the last (s, sp, residual) ... */
    unsigned long *last_gen;            /* [ns] ... and the point it is for (0: none) */
    size_t *zero;                       /* [n] unknowns of completed transformations (an event's) */
    int jump;                           /* the event being handled moves with the parameters: dtau holds how */
};

/* The step of a directional difference along sv from y (the root functions
 * at an event; the rates in sens_update): relative change 1e-5 of every
 * component (measured against max(|y_k|, 1e-3 ymax), ymax = vec_scale(y)),
 * the tightest binding: smaller steps
 * drown the difference in round-off; larger ones carry a fibre near xi = 0,
 * whose reverse law holds eps_t / xi, off its linear range. */
static double state_step(const double *y, double ymax, const double *sv, size_t n)
{
    double r = 0;
    for (size_t k = 0; k < n; k++)
        r = fmax(r, fabs(sv[k]) / fmax(fabs(y[k]), 1e-3 * ymax));
    return 1e-5 / fmax(r, 1e-5);
}

/* max(1, max_k |v_k|): state_step's scale of v. */
static double vec_scale(const double *v, size_t n)
{
    double m = 1;
    for (size_t k = 0; k < n; k++)
        m = fmax(m, fabs(v[k]));
    return m;
}

/* The step of a live parameter's forward difference: 1e-5 |p| (1e-5 at p = 0). */
static double live_step(double p0)
{
    return p0 != 0 ? 1e-5 * fabs(p0) : 1e-5;
}

/* g_y s + g_y' sp + g_p of root r along parameter i (g0: the roots at y). */
static double root_direction(smc_solver_ws *w, double t, size_t i, size_t r, const double *y, const double *yp)
{
    smc_sens *s = w->sens;
    size_t n = smc_model_size(w->m);
    const double *sv = N_VGetArrayPointer(s->yS[i]), *spv = N_VGetArrayPointer(s->ypS[i]);
    double d = state_step(y, vec_scale(y, n), sv, n);
    for (size_t k = 0; k < n; k++) {
        s->ys[k] = y[k] + d * sv[k];
        s->yps[k] = yp[k] + d * spv[k];
    }
    smc_model_roots(w->m, t, s->ys, s->yps, s->g1);
    double gs = (s->g1[r] - s->g0[r]) / d;
    if (smc_twins_has(s->tw, i))
        return gs + smc_twins_root_dp(s->tw, w->m, i, t, y, yp, s->g0, r);
    double *field = smc_model_param_field(w->m, s->soff[i]), p0 = *field, dp = live_step(p0);
    *field = p0 + dp;
    smc_model_roots(w->m, t, y, yp, s->g1);
    *field = p0;
    return gs + (s->g1[r] - s->g0[r]) / dp;
}

/* dF/dy at (t, y, yp) into s->Jy, for the state part of the sensitivity
 * residuals: the Newton iterations' Jacobian (analytic but for the fibre
 * rows' law derivatives, forward differences within 1.4e-4 of central
 * ones), assembled with a = 1, b = 0 (a F_y + b F_y' on the differential
 * rows, F_y on the algebraic ones). */
static int jac_split(smc_solver_ws *w, double t, const double *y, const double *yp)
{
    smc_sens *s = w->sens;
    size_t n = smc_model_size(w->m);
    if (t == s->jt && !memcmp(s->jy, y, n * sizeof *y) && !memcmp(s->jy + n, yp, n * sizeof *yp))
        return 0; /* the staggered corrector's iterations share the point */
    smc_jac_zero(&w->J);
    smc_model_jacobian(w->m, t, y, yp, 1.0, 0.0, &w->J);
    if (w->J.miss)
        return -1;
    memcpy(s->Jy, w->J.val, w->J.nnz * sizeof *s->Jy);
    memcpy(s->jy, y, n * sizeof *y);
    memcpy(s->jy + n, yp, n * sizeof *yp);
    s->jt = t;
    s->jgen++;
    s->yp_scale = vec_scale(yp, n);
    return 0;
}

/* out = F_y s from jac_split. */
static void jac_apply(const smc_solver_ws *w, const double *sv, double *out)
{
    const smc_sens *s = w->sens;
    const struct smc_jac *J = &w->J;
    for (size_t r = 0; r < J->n; r++) {
        double a = 0;
        for (size_t k = J->rowptr[r]; k < J->rowptr[r + 1]; k++)
            a += s->Jy[k] * sv[J->col[k]];
        out[r] = a;
    }
}

/* out += (F(y, yp + d dir) - F) / d with the model as it stands (dir NULL:
 * the rates as they are). */
static int add_rate_difference(smc_solver_ws *w, double t, const double *y, const double *yp, const double *dir,
                               double d, const double *F, double *out)
{
    smc_sens *s = w->sens;
    size_t n = smc_model_size(w->m);
    for (size_t k = 0; k < n; k++)
        s->yps[k] = yp[k] + (dir ? d * dir[k] : 0.0);
    int rc = smc_model_residual(w->m, t, y, s->yps, s->Fs);
    for (size_t k = 0; k < n; k++)
        out[k] += (s->Fs[k] - F[k]) / d;
    return rc;
}

/* out += F_p_i + F_y' sp (sp NULL: F_p_i) at (t, y, yp): across the twins
 * (central), or for a live parameter one forward difference
 * F(y, yp + d sp; p + d) - F(y, yp; p) over d, d = 1e-5 |p| (1e-5 at p = 0).
 * The residual is affine in the rates, so their part is exact for any d. */
static int add_param_part(smc_solver_ws *w, double t, size_t i, const double *y, const double *yp,
                          const double *spv, const double *F, double *out)
{
    smc_sens *s = w->sens;
    if (smc_twins_has(s->tw, i))
        return smc_twins_add_residual(s->tw, w->m, i, t, y, yp, spv, F, out);
    double *field = smc_model_param_field(w->m, s->soff[i]), p0 = *field;
    double d = live_step(p0);
    *field = p0 + d;
    int rc = add_rate_difference(w, t, y, yp, spv, d, F, out);
    *field = p0;
    return rc;
}

/* The sensitivity residual F_y s + F_y' sp + F_p_i (sp NULL: without the
 * rate term), linear in (s, sp): F_y s from the Jacobian (after jac_split
 * at the same point), the rest by differences in the rates and the
 * parameter only.  Directional differences along s were tried first:
 * near a fibre's xi = 0 (reverse law eps_t' = (eps_t / xi) xi') no step in
 * y is both inside the linear range and above round-off, and IDAS's
 * sensitivity corrector failed to converge there. */
static int sens_fresh(smc_solver_ws *w, double t, size_t i, const double *y, const double *yp,
                      const double *F, const double *sv, const double *spv, double *out)
{
    jac_apply(w, sv, out);
    return add_param_part(w, t, i, y, yp, spv, F, out);
}

/* The same residual from the parameter's last one at this point (r0 at
 * (s0, sp0)), by linearity: r0 + F_y (s - s0) + F_y' (sp - sp0), the rate
 * part by one difference of the base residual (F_y' is exact in it, as in
 * add_param_part), so that F_p is not formed again: a twin's costs two
 * residuals, and IDAS's staggered corrector asks twice per step. */
static int sens_update(smc_solver_ws *w, double t, const double *y, const double *yp, const double *F,
                       const double *sv, const double *spv, const double *last, double *out)
{
    smc_sens *s = w->sens;
    size_t n = smc_model_size(w->m);
    const double *s0 = last, *sp0 = last + n, *r0 = last + 2 * n;
    double dmax = 0;
    for (size_t k = 0; k < n; k++)
        s->ys[k] = sv[k] - s0[k];
    jac_apply(w, s->ys, out);
    for (size_t k = 0; k < n; k++) {
        out[k] += r0[k];
        s->ys[k] = spv ? spv[k] - sp0[k] : 0.0;
        dmax = fmax(dmax, fabs(s->ys[k]));
    }
    if (dmax == 0)
        return 0;
    /* ys holds the rate change; the difference works in yps and Fs */
    return add_rate_difference(w, t, y, yp, s->ys, state_step(yp, s->yp_scale, s->ys, n), F, out);
}

/* sens_fresh at a new point, sens_update at one parameter i was evaluated
 * at already (with the rates, or without them as before). */
static int sens_direction(smc_solver_ws *w, double t, size_t i, const double *y, const double *yp,
                          const double *F, const double *sv, const double *spv, double *out)
{
    smc_sens *s = w->sens;
    size_t n = smc_model_size(w->m);
    double *last = s->last + 3 * n * i;
    int with_rates = spv != NULL, rc;
    if (s->last_gen[i] == 2 * s->jgen + (unsigned long)with_rates)
        rc = sens_update(w, t, y, yp, F, sv, spv, last, out);
    else
        rc = sens_fresh(w, t, i, y, yp, F, sv, spv, out);
    memcpy(last, sv, n * sizeof *sv);
    if (spv)
        memcpy(last + n, spv, n * sizeof *spv);
    memcpy(last + 2 * n, out, n * sizeof *out);
    s->last_gen[i] = rc ? 0 : 2 * s->jgen + (unsigned long)with_rates; /* no update from a failed one */
    return rc;
}

static int resS_fn(int Ns, realtype t, N_Vector y, N_Vector yp, N_Vector r, N_Vector *yS, N_Vector *ypS,
                   N_Vector *rS, void *ud, N_Vector t1, N_Vector t2, N_Vector t3)
{
    (void)t1, (void)t2, (void)t3;
    smc_solver_ws *w = ud;
    if (jac_split(w, t, N_VGetArrayPointer(y), N_VGetArrayPointer(yp)))
        return -1;
    for (int i = 0; i < Ns; i++)
        if (sens_direction(w, t, (size_t)i, N_VGetArrayPointer(y), N_VGetArrayPointer(yp), N_VGetArrayPointer(r),
                           N_VGetArrayPointer(yS[i]), N_VGetArrayPointer(ypS[i]), N_VGetArrayPointer(rS[i])))
            return 1;
    return 0;
}

/* Consistent sensitivities for the current modes, as correct_algebraic and
 * project_rates do for the state: the algebraic part of s solves the
 * linearised equilibrium with the differential part held, then the rates
 * sp solve F_yp sp = -(F_y s + F_p) on the differential rows (after an
 * event's jump, restart). */
static int sens_consistent(smc_solver_ws *w, double t, smc_error *err)
{
    smc_sens *s = w->sens;
    size_t n = smc_model_size(w->m);
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp), *id = N_VGetArrayPointer(w->id);
    double *rhs = N_VGetArrayPointer(w->rhs), *x = N_VGetArrayPointer(w->x);
    if (smc_model_residual(w->m, t, y, yp, w->F0))
        return smc_error_set(err, SMC_ENUMERIC, "non-finite residual at t = %.6g s (sensitivities)", t);
    if (jac_split(w, t, y, yp))
        return smc_error_set(err, SMC_ESOLVER, "sensitivities: Jacobian entry outside its pattern at t = %.6g s", t);
    for (int pass = 0; pass < 2; pass++) { /* 0: algebraic part of s, 1: rates; one factorisation each */
        int slot;
        if (smc_solver_factor(w, t, y, yp, 0.0, pass ? 1.0 : 0.0, !pass, &slot))
            return smc_error_set(err, SMC_ESOLVER, "sensitivity projection failed at t = %.6g s", t);
        for (size_t i = 0; i < s->ns; i++) {
            double *sv = N_VGetArrayPointer(s->yS[i]);
            if (sens_direction(w, t, i, y, yp, w->F0, sv, NULL, w->F1))
                return smc_error_set(err, SMC_ENUMERIC, "non-finite residual at t = %.6g s (sensitivities)", t);
            for (size_t k = 0; k < n; k++)
                rhs[k] = (id[k] > 0) == pass ? -w->F1[k] : 0.0;
            if (smc_solver_back_solve(w, slot))
                return smc_error_set(err, SMC_ESOLVER, "sensitivity projection failed at t = %.6g s", t);
            if (!pass)
                for (size_t k = 0; k < n; k++)
                    sv[k] += x[k];
            else
                N_VScale(1.0, w->x, s->ypS[i]);
        }
    }
    return SMC_OK;
}

void smc_sens_free(smc_sens *s)
{
    if (!s)
        return;
    if (s->yS)
        N_VDestroyVectorArray(s->yS, (int)s->ns);
    if (s->ypS)
        N_VDestroyVectorArray(s->ypS, (int)s->ns);
    free(s->ys);
    free(s->yp_before);
    smc_twins_free(s->tw);
    free(s->Jy);
    free(s->jy);
    free(s->last);
    free(s->last_gen);
    free(s->zero);
    free(s);
}

/* The sensitivities' workspace, into w->sens (the solver workspace's: freed
 * with it, also after a failure). */
static int sens_alloc(smc_solver_ws *w, const smc_solve_opts *o, smc_error *err)
{
    const char *what = "solver sensitivities";
    size_t n = smc_model_size(w->m), nr = smc_model_nroots(w->m);
    smc_sens *s = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&w->sens, 1, sizeof *w->sens, err, what));
    s = w->sens;
    s->ns = o->nsens;
    s->soff = o->sens_offsets;
    SMC_TRY(smc_alloc_check(s->yS = N_VCloneVectorArray((int)s->ns, w->y), s->ns, n * sizeof(realtype), err, what));
    SMC_TRY(smc_alloc_check(s->ypS = N_VCloneVectorArray((int)s->ns, w->y), s->ns, n * sizeof(realtype), err, what));
    SMC_TRY(smc_alloc(&s->ys, 3 * n, sizeof *s->ys, err, what));
    SMC_TRY(smc_alloc(&s->yp_before, n + 2 * nr + s->ns + 1, sizeof *s->yp_before, err, what));
    SMC_TRY(smc_alloc(&s->Jy, w->J.nnz + 1, sizeof *s->Jy, err, what));
    SMC_TRY(smc_alloc(&s->jy, 2 * n, sizeof *s->jy, err, what));
    SMC_TRY(smc_alloc(&s->zero, n + 1, sizeof *s->zero, err, what));
    SMC_TRY(smc_alloc(&s->last, 3 * n * s->ns, sizeof *s->last, err, what));
    SMC_TRY(smc_alloc(&s->last_gen, s->ns, sizeof *s->last_gen, err, what));
    s->yps = s->ys + n;
    s->Fs = s->yps + n;
    s->g0 = s->yp_before + n;
    s->g1 = s->g0 + nr;
    s->dtau = s->g1 + nr;
    s->jt = NAN;
    s->jgen = 1; /* tags are 2 jgen (+ 1 with rates) >= 2: last_gen 0 matches no point */
done:
    return rc;
}

int smc_sens_setup(smc_solver_ws *w, const smc_solve_opts *o, const smc_params *p, smc_error *err)
{
    if (!o->nsens)
        return SMC_OK;
    double *atol = NULL;
    int rc = SMC_OK;
    SMC_TRY(sens_alloc(w, o, err));
    smc_sens *s = w->sens;
    SMC_TRY(smc_alloc(&atol, s->ns, sizeof *atol, err, "solver sensitivities"));
    SMC_TRY(smc_twins_alloc(w->m, w->pr, N_VGetArrayPointer(w->y), s->soff, s->ns, &s->tw, err));
    for (size_t i = 0; i < s->ns; i++) {
        N_VConst(0.0, s->yS[i]); /* the flat start does not depend on the law constants */
        if (smc_twins_has(s->tw, i)) /* but on the geometry and the drive */
            smc_twins_initial(s->tw, i, N_VGetArrayPointer(w->id), N_VGetArrayPointer(s->yS[i]));
        atol[i] = p->solver.atol;
    }
    SMC_TRY(sens_consistent(w, 0.0, err));
    /* Sensitivities stay out of the error test: with them in, the
     * self-accommodated cycle takes 7.5x the steps (a 9-key gradient 40x one
     * run instead of 6.6x).  Their error then follows the state's steps: a
     * derivative at the noise level, d settled / d T_g (3e-4 mm/degC),
     * moves by up to 3e-4 with the other keys of its run. */
    SMC_CHECK(!IDASensInit(w->ida, (int)s->ns, IDA_STAGGERED, resS_fn, s->yS, s->ypS) &&
                  !IDASensSStolerances(w->ida, p->solver.rtol, atol) && !IDASetSensErrCon(w->ida, SUNFALSE) &&
                  !IDASetSensMaxNonlinIters(w->ida, 10),
              err, SMC_ESOLVER, "IDAS sensitivity set-up failed: %s", w->idamsg);
done:
    free(atol);
    return rc;
}

/* The sensitivities IDAS carried to the event were taken before IDAReInit
 * (smc_sens_event_begin): made consistent with the new modes again. */
int smc_sens_restart(smc_solver_ws *w, double t, smc_error *err)
{
    smc_sens *s = w->sens;
    int rc = sens_consistent(w, t, err);
    if (rc)
        return rc;
    if (IDASensReInit(w->ida, IDA_STAGGERED, s->yS, s->ypS))
        return smc_error_set(err, SMC_ESOLVER, "IDASensReInit failed at t = %.6g s: %s", t, w->idamsg);
    return SMC_OK;
}

/* The first root IDA found at the event into *r (-1: none, or IDA has no
 * root information). */
static int first_root(smc_solver_ws *w, int *r, smc_error *err)
{
    size_t nr = smc_model_nroots(w->m);
    int *info = NULL, rc = SMC_OK;
    *r = -1;
    SMC_TRY(smc_alloc(&info, nr + 1, sizeof *info, err, "solver sensitivities"));
    if (!IDAGetRootInfo(w->ida, info))
        for (size_t k = 0; k < nr && *r < 0; k++)
            if (info[k])
                *r = (int)k;
done:
    free(info);
    return rc;
}

/* At a root event, before the modes change: dtau/dp_i of the root r that
 * fired (first_root), -(g_y s_i + g_yp sp_i + g_p_i) / (g_y yp + g_t), by
 * directional differences of the root functions; also keeps yp- for
 * sens_jump.  Returns 0 when the root does not qualify (then nothing jumps). */
static int sens_event_times(smc_solver_ws *w, double t, int r, double *dtau)
{
    smc_sens *s = w->sens;
    size_t n = smc_model_size(w->m);
    double *y = N_VGetArrayPointer(w->y), *yp = N_VGetArrayPointer(w->yp);
    if (r < 0 || IDAGetSensDky(w->ida, t, 1, s->ypS))
        return 0;
    memcpy(s->yp_before, yp, n * sizeof *yp);
    smc_model_roots(w->m, t, y, yp, s->g0);
    double dt = 1e-7 * fmax(1.0, fabs(t)); /* g along the trajectory: y + dt yp at t + dt */
    for (size_t k = 0; k < n; k++)
        s->ys[k] = y[k] + dt * yp[k];
    smc_model_roots(w->m, t + dt, s->ys, yp, s->g1);
    double gdot = (s->g1[r] - s->g0[r]) / dt;
    if (!(fabs(gdot) > 1e-12))
        return 0;
    /* At a band's far edge dtau = -s_xi / xi' (xi reaching 0 or 1 is the
     * event).  Where the surface is vertical in xi there (n < 1), xi' -> 0
     * and so does the rate jump: dtau is then 0/0 and left out.  A fibre
     * leaving its branch because its driving rate reversed has a root in the
     * rates, whose time derivative would need y''; its transformation rate
     * passes through zero there, so the rates hardly jump: no jump either
     * (with one, d max / d rho_SMP under self weight was 10 % off). */
    size_t kx;
    int kind = smc_model_root_kind(w->m, (size_t)r, &kx);
    if (kind == SMC_ROOT_RATE_EXIT)
        return 0;
    double band = smc_model_band_time(w->m, t);
    for (size_t i = 0; i < s->ns; i++) {
        if (kind == SMC_ROOT_BAND_END) { /* the band's edge: xi reaches its end */
            dtau[i] = fabs(yp[kx]) * band > 1e-2 ? -N_VGetArrayPointer(s->yS[i])[kx] / yp[kx] : 0.0;
            continue;
        }
        dtau[i] = -root_direction(w, t, i, (size_t)r, y, yp) / gdot;
    }
    return 1;
}

/* After the modes changed: s_i += (yp- - yp+) dtau_i on the differential
 * unknowns (sens_consistent then restores the algebraic part). */
static void sens_jump(smc_solver_ws *w, const double *dtau)
{
    smc_sens *s = w->sens;
    size_t n = smc_model_size(w->m);
    const double *yp = N_VGetArrayPointer(w->yp), *id = N_VGetArrayPointer(w->id);
    for (size_t i = 0; i < s->ns; i++) {
        double *sv = N_VGetArrayPointer(s->yS[i]);
        for (size_t k = 0; k < n; k++)
            if (id[k] > 0)
                sv[k] += (s->yp_before[k] - yp[k]) * dtau[i];
    }
}

/* With sensitivities, an event found by a root moves with the parameters:
 * the state's rates jump there, so its sensitivities jump by
 * (yp- - yp+) dtau/dp (sens_event_times here, before the modes change;
 * sens_jump in smc_sens_event_end, after). */
int smc_sens_event_begin(smc_solver_ws *w, double t, int at_root, smc_error *err)
{
    smc_sens *s = w->sens;
    s->jt = NAN; /* the modes may change: the cached dF/dy with them */
    s->jump = 0;
    if (IDAGetSens(w->ida, &(realtype){t}, s->yS))
        return smc_error_set(err, SMC_ESOLVER, "IDAGetSens failed at t = %.6g s: %s", t, w->idamsg);
    if (!at_root)
        return SMC_OK;
    int r, rc = first_root(w, &r, err);
    if (rc)
        return rc;
    s->jump = sens_event_times(w, t, r, s->dtau);
    return SMC_OK;
}

void smc_sens_event_end(smc_solver_ws *w, double t)
{
    smc_sens *s = w->sens;
    if (s->jump)
        sens_jump(w, s->dtau);
    size_t nz = smc_model_completed_states(w->m, t, N_VGetArrayPointer(w->y), N_VGetArrayPointer(w->yp), s->zero);
    for (size_t i = 0; i < s->ns; i++)
        for (size_t k = 0; k < nz; k++)
            N_VGetArrayPointer(s->yS[i])[s->zero[k]] = 0.0;
}

/* The deflection along s_i, by a central difference. */
void smc_sens_record(smc_solver_ws *w, smc_trajectory *tr, double t)
{
    smc_sens *s = w->sens;
    size_t n = smc_model_size(w->m), k = tr->n - 1;
    realtype tt = t;
    const double *y = N_VGetArrayPointer(w->y);
    IDAGetSens(w->ida, &tt, s->yS);
    for (size_t i = 0; i < s->ns; i++) {
        const double *sv = N_VGetArrayPointer(s->yS[i]);
        double smax = 0, f[2];
        for (size_t j = 0; j < n; j++)
            smax = fmax(smax, fabs(sv[j]));
        double e = smax > 0 ? 1e-6 / smax : 1.0;
        for (int sgn = 0; sgn < 2; sgn++) {
            for (size_t j = 0; j < n; j++)
                s->ys[j] = y[j] + (sgn ? e : -e) * sv[j];
            f[sgn] = smc_beam_deflection(smc_model_beam(w->m), s->ys);
        }
        tr->ddefl_dp[k * s->ns + i] = (f[1] - f[0]) / (2 * e);
    }
}
