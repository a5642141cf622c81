/* Output of a solve: the sample times, the trajectory's samples and shapes
 * (solver_impl.h), and smc_trajectory_free. */
#include <stdlib.h>

#include "engine/solver_impl.h"

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

int smc_solver_output_times(const smc_protocol *pr, const smc_solve_opts *o, double **out, size_t *n,
                            smc_error *err)
{
    double te = smc_protocol_t_end(pr), t0 = pr->t[0], *t = NULL;
    size_t ns = o->samples < 2 ? 2 : o->samples, k = 0;
    int rc = smc_alloc(&t, ns + 1 + o->nshape_times, sizeof *t, err, "solver output times");
    if (rc)
        return rc;
    for (size_t i = 0; i <= ns; i++)
        t[k++] = t0 + (te - t0) * (double)i / ns;
    for (size_t i = 0; i < o->nshape_times; i++)
        if (o->shape_times[i] >= t0 && o->shape_times[i] <= te)
            t[k++] = o->shape_times[i];
    qsort(t, k, sizeof *t, cmp_double);
    size_t u = 0;
    for (size_t i = 0; i < k; i++)
        if (u == 0 || t[i] - t[u - 1] > smc_solver_same_t_tol(t[i]))
            t[u++] = t[i];
    *out = t;
    *n = u;
    return SMC_OK;
}

/* The trajectory's arrays go to the caller's tr (smc_trajectory_free frees
 * them, also after a failure). */
static int traj_alloc_map(smc_trajectory *tr, const smc_section *sec, size_t nshape, smc_error *err)
{
    const char *what = "trajectory";
    int rc = SMC_OK;
    tr->ncell = sec->n_cell;
    SMC_TRY(smc_alloc(&tr->cell_y, tr->ncell + 1, sizeof *tr->cell_y, err, what));
    SMC_TRY(smc_alloc(&tr->cell_z, tr->ncell + 1, sizeof *tr->cell_z, err, what));
    SMC_TRY(smc_alloc(&tr->cell_T, tr->ncell * nshape + 1, sizeof *tr->cell_T, err, what));
    for (size_t c = 0; c < tr->ncell; c++) {
        tr->cell_y[c] = sec->cell[c].y_mm;
        tr->cell_z[c] = sec->cell[c].z_mm;
    }
done:
    return rc;
}

static int traj_alloc_samples(smc_trajectory *tr, size_t nsamp, size_t nshape, size_t npts, smc_error *err)
{
    const char *what = "trajectory";
    int rc = SMC_OK;
    tr->npts = npts;
    SMC_TRY(smc_alloc(&tr->s, nsamp, sizeof *tr->s, err, what));
    SMC_TRY(smc_alloc(&tr->shape_t, nshape + 1, sizeof *tr->shape_t, err, what));
    SMC_TRY(smc_alloc(&tr->shape_s, npts, sizeof *tr->shape_s, err, what));
    SMC_TRY(smc_alloc(&tr->shape_x, nshape * npts + 1, sizeof *tr->shape_x, err, what));
    SMC_TRY(smc_alloc(&tr->shape_y, nshape * npts + 1, sizeof *tr->shape_y, err, what));
done:
    return rc;
}

/* The shape points: 4 per element, both ends included. */
int smc_solver_traj_alloc(smc_trajectory *tr, const smc_model *m, size_t nsamp, size_t nshape, smc_error *err)
{
    int rc = traj_alloc_samples(tr, nsamp, nshape, 4 * (size_t)smc_model_beam(m)->ne + 1, err);
    if (rc)
        return rc;
    return traj_alloc_map(tr, smc_model_section(m), nshape, err);
}

void smc_trajectory_free(smc_trajectory *tr)
{
    if (!tr)
        return;
    free(tr->s);
    free(tr->shape_t);
    free(tr->shape_s);
    free(tr->shape_x);
    free(tr->shape_y);
    free(tr->cell_y);
    free(tr->cell_z);
    free(tr->cell_T);
    free(tr->ddefl_dp);
    free(tr);
}

static int is_shape_time(const smc_solve_opts *o, double t)
{
    for (size_t i = 0; i < o->nshape_times; i++)
        if (fabs(o->shape_times[i] - t) <= smc_solver_same_t_tol(t))
            return 1;
    return 0;
}

void smc_solver_record(smc_solver_ws *w, smc_trajectory *tr, const smc_solve_opts *o, double t)
{
    const smc_beam *b = smc_model_beam(w->m);
    const double *y = N_VGetArrayPointer(w->y);
    smc_sample *s = &tr->s[tr->n++];
    if (w->sens)
        smc_sens_record(w, tr, t);
    s->t_s = t;
    s->T_C = smc_model_temperature(w->m, t, NULL);
    s->current_A = w->pr ? smc_protocol_current(w->pr, t) : 0.0;
    s->deflection_mm = smc_beam_deflection(b, y);
    s->kappa_mid_per_mm = smc_beam_kappa(b, y, b->ne / 2);
    smc_model_means(w->m, t, y, &s->xi_mean, &s->zeta_mean);
    /* a sample at a knot reports the drive after it, as current_A (the step
     * that ended there integrated the one before) */
    double t_from = smc_model_drive_from(w->m);
    smc_model_set_drive_from(w->m, t);
    smc_model_thermal_sample(w->m, t, y, N_VGetArrayPointer(w->yp), &s->heat);
    if (o->on_sample)
        o->on_sample(o->progress_user, w->m, t, y, N_VGetArrayPointer(w->yp));
    smc_model_set_drive_from(w->m, t_from);
    if (!is_shape_time(o, t))
        return;
    size_t k = tr->nshape++;
    tr->shape_t[k] = t;
    smc_model_cell_temperatures(w->m, t, y, tr->cell_T + k * tr->ncell);
    for (size_t j = 0; j < tr->npts; j++) {
        tr->shape_s[j] = b->L * j / (tr->npts - 1);
        smc_beam_point(b, y, tr->shape_s[j], &tr->shape_x[k * tr->npts + j], &tr->shape_y[k * tr->npts + j]);
    }
}
