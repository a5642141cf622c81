/* The sparse Jacobian of the actuator DAE, smc_model_jacobian: the section
 * tangents and resultant rows from each fibre's stress derivatives, each
 * fibre's own rows by directional differences, the slip and thermal rows
 * (model_impl.h). */
#include "engine/jac.h"
#include "engine/model_impl.h"

/* d sigma / d eps and d sigma / d state_j at fixed temperature. */
static double stress_derivs(const smc_model *m, const smc_fibre *f, const double *s, double eps,
                            double T, const smc_smp_thermo *th, double dsig_ds[2])
{
    if (f->material == SMC_MAT_SMA) {
        const smc_sma_params *p = &m->p.sma;
        double S = smc_sma_compliance(p, s[0]), zero[2] = {0, 0}, rate;
        double eth = smc_model_thermal_strain(m, f, s, zero, T, 0, th, &rate);
        double sig = (eps - eth - smc_sma_eps_mem(p, f->eps_mem_full, T) - s[1]) / S;
        double deth_dxi = m->p.effects.thermal_expansion
                              ? (m->p.effects.alpha_sma_M_per_K - m->p.effects.alpha_sma_A_per_K) *
                                    (T - m->p.protocol.room_temperature_C)
                              : 0;
        dsig_ds[0] = -sig * (1.0 / p->E_M_MPa - 1.0 / p->E_A_MPa) / S - deth_dxi / S;
        dsig_ds[1] = -1.0 / S;
        return 1.0 / S;
    }
    if (f->material == SMC_MAT_SMP) {
        dsig_ds[0] = -th->C;
        dsig_ds[1] = 1.0; /* the Maxwell overstress, when there is one */
        return th->C;
    }
    return f->E_MPa;
}

/* Inputs of one fibre at element e, gathered for differencing. */
typedef struct {
    double s[2], sd[2], eps, epsd, T, Td;
    smc_smp_thermo th;
} fibre_in;

static double fibre_in_eval(const smc_model *m, int e, size_t i, int mode, int smp_mode, const fibre_in *x,
                            double *r, int *nr)
{
    return smc_model_fibre_eval(m, &m->sec->fib[i], mode, smp_mode, fibre_branch(m, e, i), x->s, x->sd, x->eps,
                                x->epsd, x->T, x->Td, &x->th, r, nr);
}

/* Columns of the slip strain of element e in row `row` (imperfect bond). */
static void add_slip_cols(smc_model *m, int e, size_t row, double v, smc_jac *J)
{
    smc_jac_add(J, row, m->boff + (size_t)e + 1, v / m->beam.ds);
    smc_jac_add(J, row, m->boff + (size_t)e, -v / m->beam.ds);
}

/* Columns of the fibre's strain (fibre_strain) in row `row`. */
static void add_strain_cols(smc_model *m, int e, const smc_fibre *f, size_t row, double v, smc_jac *J)
{
    const smc_beam *b = &m->beam;
    smc_jac_add(J, row, smc_beam_sec(b, e), v);
    smc_jac_add(J, row, smc_beam_node(b, e + 1), -v * f->z_mm / b->ds);
    smc_jac_add(J, row, smc_beam_node(b, e), v * f->z_mm / b->ds);
    if (m->nslip && f->material == SMC_MAT_SMA)
        add_slip_cols(m, e, row, v, J);
}

/* The rows a section's resultants appear in: N_e (its eps0 row), the rows
 * of M_e, and with an imperfect bond the slip rows of its two nodes, where
 * the wire force N_w,e enters with + (node e) and - (node e + 1). */
typedef struct {
    size_t base, mrows[2];
    double mcoef[2];
    int nm;
} resultant_rows;

/* A fibre stress derivative dsig (times area) in column col of every resultant row. */
static void add_resultant(smc_model *m, int e, const smc_fibre *f, const resultant_rows *rows, size_t col,
                          double v, smc_jac *J)
{
    smc_jac_add(J, rows->base, col, v);
    for (int r = 0; r < rows->nm; r++)
        smc_jac_add(J, rows->mrows[r], col, -rows->mcoef[r] * f->z_mm * v);
    if (m->nslip && f->material == SMC_MAT_SMA) {
        smc_jac_add(J, m->boff + (size_t)e, col, v);
        smc_jac_add(J, m->boff + (size_t)e + 1, col, -v);
    }
}

/* A wire fibre's stress through its strain, beyond the eps0 and kappa parts
 * smc_beam_jacobian takes from dN, dM: the slip columns of N_e and M_e, and
 * every strain column of the slip rows. */
static void wire_strain_jac(smc_model *m, int e, const smc_fibre *f, const resultant_rows *rows, double v,
                            smc_jac *J)
{
    if (!m->nslip || f->material != SMC_MAT_SMA)
        return;
    add_slip_cols(m, e, rows->base, v, J);
    for (int r = 0; r < rows->nm; r++)
        add_slip_cols(m, e, rows->mrows[r], -rows->mcoef[r] * f->z_mm * v, J);
    add_strain_cols(m, e, f, m->boff + (size_t)e, v, J);
    add_strain_cols(m, e, f, m->boff + (size_t)e + 1, -v, J);
}

/* Typical sizes of a fibre's own states, which scale their difference
 * steps: SMA (xi, eps_t), SMP (eps_in, overstress q in MPa); strains 1e-3. */
static const double sma_state_scale[2] = {1.0, 1e-3}, smp_state_scale[2] = {1e-3, 1.0};

/* The inputs of a fibre's rows, in the order fibre_rows_jac steps them:
 * j < nstates its own states, j = nstates its strain, j = nstates + 1 (heat
 * transfer) its temperature.  The step of input j: */
static double input_step(const smc_fibre *f, int nstates, int j)
{
    const double *scale = f->material == SMC_MAT_SMA ? sma_state_scale : smp_state_scale;
    return j == nstates + 1 ? 1e-6 : 1.5e-8 * (j == nstates ? 1e-3 : scale[j]);
}

/* x0 with input j moved by dvalue and its rate by drate. */
static fibre_in step_input(smc_model *m, const smc_fibre *f, const fibre_in *x0, int nstates, int j, double dvalue,
                           double drate)
{
    fibre_in x = *x0;
    if (j < nstates) {
        x.s[j] += dvalue;
        x.sd[j] += drate;
    } else if (j == nstates) {
        x.eps += dvalue;
        x.epsd += drate;
    } else {
        x.T += dvalue;
        x.Td += drate;
        if (f->material == SMC_MAT_SMP)
            smc_model_smp_thermo(m, x.T, &x.th);
    }
    return x;
}

/* v into row `row` at the unknowns input j stands for. */
static void add_input_cols(smc_model *m, int e, const smc_fibre *f, size_t first_state, size_t slot, int nstates,
                           int j, size_t row, double v, smc_jac *J)
{
    if (j < nstates)
        smc_jac_add(J, row, first_state + (size_t)j, v);
    else if (j == nstates)
        add_strain_cols(m, e, f, row, v, J);
    else
        smc_jac_add(J, row, m->toff + slot, v);
}

/* Fibre rows: directional differences along (a_diff value, b_rate rate)
 * give a dr/dv + b dr/dv' in one evaluation (exact in the rates, which
 * enter linearly), one per input (input_step). */
static void fibre_rows_jac(smc_model *m, int e, size_t i, const fibre_in *x0, double a_diff, double b_rate,
                           smc_jac *J)
{
    const smc_fibre *f = &m->sec->fib[i];
    size_t first_state = smc_beam_sec(&m->beam, e) + 1 + f->state, slot = m->slot[i];
    double r0[2], r1[2];
    int nrows, mode = fibre_mode(m, e, i), smp_mode = m->mode_slot[slot];
    fibre_in_eval(m, e, i, mode, smp_mode, x0, r0, &nrows);
    int ninputs = nrows + 1 + (m->th != NULL);
    for (int j = 0; j < ninputs; j++) {
        double h = input_step(f, nrows, j);
        fibre_in x = step_input(m, f, x0, nrows, j, a_diff * h, b_rate * h);
        fibre_in_eval(m, e, i, mode, smp_mode, &x, r1, &nrows);
        for (int q = 0; q < nrows; q++)
            add_input_cols(m, e, f, first_state, slot, nrows, j, first_state + (size_t)q, (r1[q] - r0[q]) / h, J);
    }
}

/* d sigma / dT of a fibre (heat transfer only: T is an unknown). */
static double stress_dT(smc_model *m, int e, size_t i, int mode, const fibre_in *x0)
{
    double r[2], h = 1e-6;
    int nr, smode = m->mode_slot[m->slot[i]];
    fibre_in x = *x0;
    double s0 = fibre_in_eval(m, e, i, mode, smode, x0, r, &nr);
    x.T += h;
    if (m->sec->fib[i].material == SMC_MAT_SMP)
        smc_model_smp_thermo(m, x.T, &x.th);
    return (fibre_in_eval(m, e, i, mode, smode, &x, r, &nr) - s0) / h;
}

/* Thermal rows: capacity (rate), conduction, losses and the wires' Joule and
 * latent terms, which depend on the SMA fibres' xi. */
static void thermal_jac(smc_model *m, const smc_model_drive *d, double a, double b, smc_jac *J)
{
    const smc_thermal *th = m->th;
    size_t T0 = m->toff; /* the first thermal unknown */
    for (size_t i = 0; i < th->n; i++) {
        double Tk = d->T[i] + 273.15;
        smc_jac_add(J, T0 + i, T0 + i, b * th->C[i] + a * (th->G_amb[i] + 4 * th->P_rad[i] * Tk * Tk * Tk));
    }
    for (size_t l = 0; l < th->nlink; l++) {
        size_t p = T0 + th->la[l], q = T0 + th->lb[l];
        double g = a * th->lg[l];
        smc_jac_add(J, p, p, g);
        smc_jac_add(J, p, q, -g);
        smc_jac_add(J, q, q, g);
        smc_jac_add(J, q, p, -g);
    }
    for (int e = 0; e < m->beam.ne; e++)
        for (size_t i = 0; i < m->sec->n_sma; i++) {
            const smc_fibre *f = &m->sec->fib[i];
            size_t row = T0 + th->ncell + (size_t)f->wire, col = smc_beam_sec(&m->beam, e) + 1 + f->state;
            double w = f->area_mm2 / (th->A_w[f->wire] * m->beam.ne);
            smc_jac_add(J, row, col, -w * (a * smc_thermal_djoule(th, (size_t)f->wire, d->I) + b * th->latent[f->wire]));
        }
}

/* Own states of a fibre: SMA (xi, eps_t), SMP eps_in (and the viscous
 * overstress), none for an elastic one. */
static int fibre_nstates(const smc_model *m, const smc_fibre *f)
{
    if (f->material == SMC_MAT_SMA)
        return 2;
    return f->material == SMC_MAT_SMP ? m->sec->smp_states : 0;
}

/* The inputs of a fibre whose states start at y[first_state]. */
static fibre_in fibre_inputs(const smc_model *m, const smc_model_drive *d, int e, const smc_fibre *f,
                             size_t first_state, size_t slot, int nstates, const double *y, const double *yp)
{
    int two_states = nstates == 2;
    fibre_in x = {
        .s = {y[first_state], two_states ? y[first_state + 1] : 0},
        .sd = {yp[first_state], two_states ? yp[first_state + 1] : 0},
        .eps = fibre_strain(m, f, y, e),
        .epsd = fibre_strain(m, f, yp, e),
        .T = d->T[slot],
        .Td = d->Td[slot],
        .th = d->th[slot],
    };
    return x;
}

/* The section tangent smc_beam_jacobian takes for element e: dN/deps0,
 * dN/dkappa (= dM/deps0) and dM/dkappa, summed over the fibres. */
typedef struct {
    double dN_deps0, dN_dkappa, dM_dkappa;
} section_tangent;

/* Fibre i of element e: its stress in the section tangent and (through its
 * states and temperature) in the resultant rows; then its own rows.  An
 * elastic fibre has no rows (and its models no heat transfer). */
static void fibre_jac(smc_model *m, const smc_model_drive *d, int e, size_t i, const resultant_rows *rows,
                      const double *y, const double *yp, double a_diff, double b_rate, section_tangent *tangent,
                      smc_jac *J)
{
    const smc_fibre *f = &m->sec->fib[i];
    size_t first_state = rows->base + 1 + f->state, slot = m->slot[i];
    int nstates = fibre_nstates(m, f);
    fibre_in x = fibre_inputs(m, d, e, f, first_state, slot, nstates, y, yp);
    double dsig_dstate[2], z = f->z_mm, A = f->area_mm2;
    double dsig_deps = stress_derivs(m, f, x.s, x.eps, x.T, &x.th, dsig_dstate);
    tangent->dN_deps0 += A * dsig_deps;
    tangent->dN_dkappa -= z * A * dsig_deps;
    tangent->dM_dkappa += z * z * A * dsig_deps;
    wire_strain_jac(m, e, f, rows, A * dsig_deps, J);
    if (!nstates)
        return;
    for (int j = 0; j < nstates; j++)
        add_resultant(m, e, f, rows, first_state + (size_t)j, A * dsig_dstate[j], J);
    if (m->th) /* the resultants through the fibre's temperature */
        add_resultant(m, e, f, rows, m->toff + slot, A * stress_dT(m, e, i, fibre_mode(m, e, i), &x), J);
    fibre_rows_jac(m, e, i, &x, a_diff, b_rate, J);
}

/* Element e: every fibre's entries, and its section tangent into m->dN, m->dM. */
static void section_jac(smc_model *m, const smc_model_drive *d, int e, const double *y, const double *yp,
                        double a_diff, double b_rate, smc_jac *J)
{
    resultant_rows rows = {.base = smc_beam_sec(&m->beam, e)};
    rows.nm = smc_beam_moment_rows(&m->beam, e, rows.mrows, rows.mcoef);
    section_tangent tangent = {.dN_deps0 = 0, .dN_dkappa = 0, .dM_dkappa = 0};
    for (size_t i = 0; i < m->sec->n; i++)
        fibre_jac(m, d, e, i, &rows, y, yp, a_diff, b_rate, &tangent, J);
    m->dN[2 * e] = tangent.dN_deps0;
    m->dN[2 * e + 1] = tangent.dN_dkappa;
    m->dM[2 * e] = tangent.dN_dkappa; /* dM/deps0 = -sum z A E = dN/dkappa */
    m->dM[2 * e + 1] = tangent.dM_dkappa;
}

/* The slip rows' bond term (slip_residual). */
static void slip_jac(const smc_model *m, smc_jac *J)
{
    for (size_t i = 0; i < m->nslip; i++)
        smc_jac_add(J, m->boff + i, m->boff + i, -bond_stiffness(m) * slip_length(m, i));
}

void smc_model_jacobian(smc_model *m, double t, const double *y, const double *yp, double a_diff, double b_rate,
                        smc_jac *J)
{
    smc_model_drive d;
    smc_model_drive_eval(m, t, y, yp, &d);
    for (int e = 0; e < m->beam.ne; e++)
        section_jac(m, &d, e, y, yp, a_diff, b_rate, J);
    smc_beam_jacobian(&m->beam, &m->loads, m->load_scale, y, m->dN, m->dM, J);
    slip_jac(m, J);
    if (m->th)
        thermal_jac(m, &d, a_diff, b_rate, J);
}
