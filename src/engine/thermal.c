/* Cross-section heat network (see thermal.h). */
#include "engine/thermal.h"
#include "util/internal.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define SIGMA_SB 5.670374419e-11 /* mW/(mm^2 K^4) */
#define KELVIN 273.15
#define PI 3.14159265358979323846

/* Unit conversions to mm, mJ, mW. */
static double h_mm(double W_per_m2K) { return 1e-3 * W_per_m2K; }         /* mW/(mm^2 K) */
static double rhoc_mm(double g_cm3, double cp) { return 1e-3 * g_cm3 * cp; } /* mJ/(mm^3 K) */

static int alloc_arrays(smc_thermal *th, size_t nfib, size_t maxlink, smc_error *err)
{
    size_t n = th->n;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&th->C, n, sizeof *th->C, err, "thermal"));
    SMC_TRY(smc_alloc(&th->G_amb, n, sizeof *th->G_amb, err, "thermal"));
    SMC_TRY(smc_alloc(&th->P_rad, n, sizeof *th->P_rad, err, "thermal"));
    SMC_TRY(smc_alloc(&th->P_top, n, sizeof *th->P_top, err, "thermal"));
    SMC_TRY(smc_alloc(&th->la, maxlink + 1, sizeof *th->la, err, "thermal"));
    SMC_TRY(smc_alloc(&th->lb, maxlink + 1, sizeof *th->lb, err, "thermal"));
    SMC_TRY(smc_alloc(&th->lg, maxlink + 1, sizeof *th->lg, err, "thermal"));
    SMC_TRY(smc_alloc(&th->A_w, th->nwire + 1, sizeof *th->A_w, err, "thermal"));
    SMC_TRY(smc_alloc(&th->A_e, th->nwire + 1, sizeof *th->A_e, err, "thermal"));
    SMC_TRY(smc_alloc(&th->latent, th->nwire + 1, sizeof *th->latent, err, "thermal"));
    SMC_TRY(smc_alloc(&th->node_of_fibre, nfib + 1, sizeof *th->node_of_fibre, err, "thermal"));
done:
    return rc;
}

static void link(smc_thermal *th, size_t a, size_t b, double g)
{
    th->la[th->nlink] = a;
    th->lb[th->nlink] = b;
    th->lg[th->nlink++] = g;
}

/* An outer face of length len: the film coefficient h in series with the
 * half cell of depth half between the centroid and the face (second order). */
static double face_g(double h_W, double k, double len, double half)
{
    double h = h_mm(h_W);
    return h > 0 ? len / (1.0 / h + half / k) : 0.0;
}

/* Faces of SMP cell c: neighbours (conduction) and outer faces (losses). */
static void cell_faces(smc_thermal *th, const smc_params *p, const smc_section *s, const int *node_at,
                       const smc_cell *f, size_t c)
{
    double k = p->thermal.k_smp_W_per_mK, dy = s->dy_mm, dz = s->dz_mm, eps_sig = 0;
    if (p->thermal.radiation)
        eps_sig = p->thermal.emissivity * SIGMA_SB;
    /* radiation leaves from the cell temperature (the face correction is of the
     * order of the half-cell drop, small at radiative fluxes) */
    if (f->iy + 1 < s->ny && node_at[(f->iy + 1) * s->nz + f->iz] >= 0)
        link(th, c, (size_t)node_at[(f->iy + 1) * s->nz + f->iz], k * dz / dy);
    if (f->iz + 1 < s->nz && node_at[f->iy * s->nz + f->iz + 1] >= 0)
        link(th, c, (size_t)node_at[f->iy * s->nz + f->iz + 1], k * dy / dz);
    if (f->iz == s->nz - 1) {
        th->G_amb[c] += face_g(p->thermal.h_top_W_per_m2K, k, dy, 0.5 * dz);
        th->P_rad[c] += eps_sig * dy;
        th->P_top[c] = dy;
    }
    if (f->iz == 0) {
        double h = p->thermal.ground ? p->thermal.ground_W_per_m2K : p->thermal.h_bottom_W_per_m2K;
        th->G_amb[c] += face_g(h, k, dy, 0.5 * dz);
        th->P_rad[c] += p->thermal.ground ? 0 : eps_sig * dy;
    }
    if (f->iy == 0 || f->iy == s->ny - 1) {
        int sides = s->ny == 1 ? 2 : 1;
        th->G_amb[c] += sides * face_g(p->thermal.h_side_W_per_m2K, k, dz, 0.5 * dy);
        th->P_rad[c] += sides * eps_sig * dz;
    }
}

/* The perimeter of the wire's electrical and thermal section (thermal.wire_section). */
static double wire_perimeter(const smc_params *p)
{
    double d = p->sma.wire_diameter_mm;
    int round = p->thermal.wire_section == SMC_WIRE_SECTION_ROUND || p->sma.wire_shape == SMC_WIRE_ROUND;
    return round ? PI * d : 4 * d;
}

/* Wire k to cell c: interface conductance in series with the SMP between the
 * wire surface and the cell centroid, over the cell's share of the perimeter
 * (its share of the mechanical wire's overlap, A_w). */
static double wire_cell_g(const smc_params *p, const smc_section *s, const smc_cell *f, double A_w)
{
    double d = p->sma.wire_diameter_mm, perim = wire_perimeter(p);
    double yc = ((f->overlap_wire + 0.5) / p->sma.wire_count - 0.5) * p->geometry.width_mm;
    double dist = hypot(f->y_mm - yc, f->z_mm - p->sma.wire_offset_z_mm) - 0.5 * d;
    double delta = fmax(dist, 0.25 * fmin(s->dy_mm, s->dz_mm));
    double share = perim * f->overlap_mm2 / A_w;
    return share / (1.0 / h_mm(p->thermal.contact_W_per_m2K) + delta / p->thermal.k_smp_W_per_mK);
}

static void build_wires(smc_thermal *th, const smc_params *p, const smc_section *s)
{
    double d = p->sma.wire_diameter_mm, perim = wire_perimeter(p);
    for (size_t i = 0; i < s->n_sma; i++)
        th->A_w[s->fib[i].wire] += s->fib[i].area_mm2;
    for (size_t k = 0; k < th->nwire; k++) {
        size_t node = th->ncell + k;
        /* mechanical: the section's own wire (today's behaviour); round: the real wire */
        th->A_e[k] = p->thermal.wire_section == SMC_WIRE_SECTION_ROUND ? 0.25 * PI * d * d : th->A_w[k];
        th->C[node] = rhoc_mm(p->sma.density_g_per_cm3, p->thermal.cp_sma_J_per_kgK) * th->A_e[k];
        if (p->thermal.latent_heat)
            th->latent[k] = 1e-3 * p->sma.density_g_per_cm3 * p->thermal.latent_heat_J_per_kg * th->A_e[k];
        if (p->thermal.bare_wire) {
            th->G_amb[node] = h_mm(p->thermal.h_wire_W_per_m2K) * perim;
            th->P_rad[node] = p->thermal.radiation ? p->thermal.emissivity * SIGMA_SB * perim : 0;
        }
    }
    for (size_t i = 0; i < s->n_sma; i++)
        th->node_of_fibre[i] = th->ncell + (size_t)s->fib[i].wire;
}

int smc_thermal_alloc(const smc_params *p, const smc_section *s, smc_thermal **out, smc_error *err)
{
    smc_thermal *th = NULL;
    int *node_at = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&th, 1, sizeof *th, err, "thermal"));
    SMC_TRY(smc_alloc(&node_at, (size_t)s->ny * s->nz + 1, sizeof *node_at, err, "thermal"));
    th->ncell = s->n_cell;
    th->nwire = (size_t)p->sma.wire_count;
    th->n = th->ncell + th->nwire;
    th->rho_M = 1e-5 * p->thermal.resistivity_M_uohm_cm; /* uOhm cm -> Ohm mm */
    th->rho_A = 1e-5 * p->thermal.resistivity_A_uohm_cm;
    SMC_TRY(alloc_arrays(th, s->n, 3 * th->ncell + th->nwire, err));
    for (size_t c = 0; c < (size_t)s->ny * s->nz; c++)
        node_at[c] = -1;
    for (size_t c = 0; c < th->ncell; c++)
        node_at[s->cell[c].iy * s->nz + s->cell[c].iz] = (int)c;
    build_wires(th, p, s);
    for (size_t i = s->n_sma; i < s->n_sma + s->n_smp; i++)
        th->node_of_fibre[i] = (size_t)s->fib[i].cell;
    for (size_t c = 0; c < th->ncell; c++) {
        const smc_cell *f = &s->cell[c];
        th->C[c] = rhoc_mm(p->smp.density_g_per_cm3, p->thermal.cp_smp_J_per_kgK) * f->area_mm2;
        cell_faces(th, p, s, node_at, f, c);
        if (f->overlap_wire >= 0 && !p->thermal.bare_wire)
            link(th, c, th->ncell + (size_t)f->overlap_wire, wire_cell_g(p, s, f, th->A_w[f->overlap_wire]));
    }
    *out = th;
    th = NULL;
done:
    free(node_at);
    smc_thermal_free(th);
    return rc;
}

void smc_thermal_free(smc_thermal *th)
{
    if (!th)
        return;
    free(th->C);
    free(th->G_amb);
    free(th->P_rad);
    free(th->P_top);
    free(th->la);
    free(th->lb);
    free(th->lg);
    free(th->A_w);
    free(th->A_e);
    free(th->latent);
    free(th->node_of_fibre);
    free(th);
}

double smc_thermal_joule(const smc_thermal *th, size_t k, double I_A, double xi)
{
    double rho = th->rho_A + xi * (th->rho_M - th->rho_A); /* Ohm mm */
    return 1e3 * I_A * I_A * rho / th->A_e[k];            /* W/mm -> mW/mm */
}

double smc_thermal_djoule(const smc_thermal *th, size_t k, double I_A)
{
    return 1e3 * I_A * I_A * (th->rho_M - th->rho_A) / th->A_e[k];
}

static double radiation(double P, double T, double T_amb)
{
    double a = T + KELVIN, b = T_amb + KELVIN;
    return P * (a * a * a * a - b * b * b * b);
}

void smc_thermal_residual(const smc_thermal *th, double I_A, double T_amb, const double *T,
                          const double *Td, const double *xi, const double *xid, double *F)
{
    for (size_t i = 0; i < th->n; i++)
        F[i] = th->C[i] * Td[i] + th->G_amb[i] * (T[i] - T_amb) + radiation(th->P_rad[i], T[i], T_amb);
    for (size_t l = 0; l < th->nlink; l++) {
        double q = th->lg[l] * (T[th->la[l]] - T[th->lb[l]]);
        F[th->la[l]] += q;
        F[th->lb[l]] -= q;
    }
    for (size_t k = 0; k < th->nwire; k++) /* forward transformation releases heat */
        F[th->ncell + k] -= smc_thermal_joule(th, k, I_A, xi[k]) + th->latent[k] * xid[k];
}

void smc_thermal_balance(const smc_thermal *th, double I_A, double T_amb, double T0,
                         const double *T, const double *xi, const double *xid, double *P_joule,
                         double *P_loss, double *P_latent, double *E_stored)
{
    *P_joule = *P_loss = *P_latent = *E_stored = 0;
    for (size_t i = 0; i < th->n; i++) {
        *P_loss += th->G_amb[i] * (T[i] - T_amb) + radiation(th->P_rad[i], T[i], T_amb);
        *E_stored += th->C[i] * (T[i] - T0);
    }
    for (size_t k = 0; k < th->nwire; k++) {
        *P_joule += smc_thermal_joule(th, k, I_A, xi[k]);
        *P_latent += th->latent[k] * xid[k];
    }
}
