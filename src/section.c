/* Fibre grid of the composite cross-section. */
#include "smc/section.h"

#include <math.h>
#include <stdlib.h>

/* Overlap of [-w, w] with [y1, y2]. */
static double overlap(double w, double y1, double y2)
{
    double lo = fmax(-w, y1), hi = fmin(w, y2);
    return hi > lo ? hi - lo : 0.0;
}

void smc_circle_rect(double r, double y1, double y2, double z1, double z2, double *area,
                     double *zmoment)
{
    /* Substituting t = r sin(phi) removes the square-root edge of the chord, so
     * Gauss-Legendre panels in phi converge fast (kinks remain only where the
     * chord meets y1 or y2). */
    static const double gx[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                                 0.9602898564975363};
    static const double gw[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                                 0.1012285362903763};
    double a = fmax(z1, -r), b = fmin(z2, r), A = 0, Q = 0;
    if (b > a) {
        double pa = asin(fmax(-1.0, a / r)), pb = asin(fmin(1.0, b / r)), h = (pb - pa) / 64;
        for (int k = 0; k < 64; k++) {
            double c = pa + (k + 0.5) * h;
            for (int g = 0; g < 4; g++)
                for (int sgn = -1; sgn <= 1; sgn += 2) {
                    double ph = c + sgn * gx[g] * 0.5 * h, t = r * sin(ph), dt = r * cos(ph);
                    double f = overlap(r * cos(ph), y1, y2) * dt * gw[g] * 0.5 * h;
                    A += f;
                    Q += f * t;
                }
        }
    }
    *area = A;
    *zmoment = Q;
}

/* Area and z-moment of one wire (centre yc, zc) inside a cell. */
static void wire_overlap(const smc_sma_params *w, double yc, double zc, double y1, double y2,
                         double z1, double z2, double *A, double *Q)
{
    double r = 0.5 * w->wire_diameter_mm;
    if (w->wire_shape == SMC_WIRE_ROUND) {
        smc_circle_rect(r, y1 - yc, y2 - yc, z1 - zc, z2 - zc, A, Q);
        *Q += *A * zc;
        return;
    }
    double oy = overlap(r, y1 - yc, y2 - yc);
    double lo = fmax(z1, zc - r), hi = fmin(z2, zc + r);
    *A = hi > lo ? oy * (hi - lo) : 0.0;
    *Q = *A * 0.5 * (lo + hi);
}

static double wire_y(const smc_params *p, int k)
{
    return ((k + 0.5) / p->sma.wire_count - 0.5) * p->geometry.width_mm;
}

static int alloc_fibres(smc_section *s, size_t n, smc_error *err)
{
    s->fib = calloc(n, sizeof *s->fib);
    if (!s->fib)
        return smc_error_set(err, SMC_ENOMEM, "section: out of memory for %zu fibres", n);
    return SMC_OK;
}

/* SMA layers across each wire's thickness (stress varies with z only). */
static void add_wire_fibres(const smc_params *p, smc_section *s)
{
    const smc_sma_params *w = &p->sma;
    double r = 0.5 * w->wire_diameter_mm, kappa0 = 1.0 / w->shape_set_radius_mm;
    int m = p->section.sma_cells;
    for (int k = 0; k < w->wire_count; k++) {
        double yc = wire_y(p, k), zc = w->wire_offset_z_mm;
        for (int j = 0; j < m; j++) {
            double z1 = zc - r + 2 * r * j / m, z2 = zc - r + 2 * r * (j + 1) / m, A, Q;
            wire_overlap(w, yc, zc, yc - r, yc + r, z1, z2, &A, &Q);
            smc_fibre *f = &s->fib[s->n++];
            f->material = SMC_MAT_SMA;
            f->wire = k;
            f->iy = f->iz = f->overlap_wire = -1;
            f->y_mm = yc;
            f->area_mm2 = A;
            f->z_mm = Q / A;
            f->eps_mem_full = -kappa0 * (f->z_mm - zc);
            f->state = 2 * s->n_sma++;
            s->area_sma_mm2 += A;
        }
    }
}

/* SMP cells on a ny x nz grid minus the wire overlap. */
static void add_matrix_fibres(const smc_params *p, smc_section *s)
{
    int ny = p->section.smp_width_cells, nz = p->section.smp_thickness_cells;
    double b = p->geometry.width_mm, h = p->geometry.thickness_mm;
    for (int iy = 0; iy < ny; iy++)
        for (int iz = 0; iz < nz; iz++) {
            double y1 = -0.5 * b + b * iy / ny, y2 = -0.5 * b + b * (iy + 1) / ny;
            double z1 = -0.5 * h + h * iz / nz, z2 = -0.5 * h + h * (iz + 1) / nz;
            double A = (y2 - y1) * (z2 - z1), Q = A * 0.5 * (z1 + z2), best = 0;
            int bw = -1;
            for (int k = 0; k < p->sma.wire_count; k++) {
                double Aw, Qw;
                wire_overlap(&p->sma, wire_y(p, k), p->sma.wire_offset_z_mm, y1, y2, z1, z2, &Aw, &Qw);
                A -= Aw;
                Q -= Qw;
                if (Aw > best)
                    best = Aw, bw = k;
            }
            if (A <= 1e-12 * (y2 - y1) * (z2 - z1))
                continue; /* cell fully taken by a wire */
            smc_fibre *f = &s->fib[s->n++];
            f->material = SMC_MAT_SMP;
            f->wire = -1;
            f->y_mm = 0.5 * (y1 + y2);
            f->area_mm2 = A;
            f->z_mm = Q / A;
            f->iy = iy;
            f->iz = iz;
            f->overlap_wire = bw;
            f->overlap_mm2 = best;
            s->area_smp_mm2 += A;
            s->n_smp++;
        }
}

int smc_section_alloc(const smc_params *p, smc_section **out, smc_error *err)
{
    smc_section *s = calloc(1, sizeof *s);
    size_t nmax = (size_t)p->sma.wire_count * p->section.sma_cells +
                  (size_t)p->section.smp_width_cells * p->section.smp_thickness_cells;
    if (!s || alloc_fibres(s, nmax, err)) {
        free(s);
        return smc_error_set(err, SMC_ENOMEM, "section: out of memory");
    }
    s->ny = p->section.smp_width_cells;
    s->nz = p->section.smp_thickness_cells;
    s->dy_mm = p->geometry.width_mm / s->ny;
    s->dz_mm = p->geometry.thickness_mm / s->nz;
    add_wire_fibres(p, s);
    add_matrix_fibres(p, s);
    size_t per_smp = p->effects.viscoelastic ? 2 : 1; /* eps_in (+ Maxwell overstress) */
    for (size_t i = s->n_sma; i < s->n; i++)
        s->fib[i].state = 2 * s->n_sma + per_smp * (i - s->n_sma);
    s->nstate = 2 * s->n_sma + per_smp * s->n_smp;
    s->smp_states = (int)per_smp;
    *out = s;
    return SMC_OK;
}

int smc_section_alloc_elastic(double b_mm, double h_mm, int nz, double E_MPa,
                              smc_section **out, smc_error *err)
{
    if (nz < 1 || !(b_mm > 0) || !(h_mm > 0) || !(E_MPa > 0))
        return smc_error_set(err, SMC_EINVAL, "elastic section: need nz >= 1 and positive b, h, E");
    smc_section *s = calloc(1, sizeof *s);
    if (!s || alloc_fibres(s, (size_t)nz, err)) {
        free(s);
        return smc_error_set(err, SMC_ENOMEM, "section: out of memory");
    }
    for (int j = 0; j < nz; j++) {
        smc_fibre *f = &s->fib[s->n++];
        f->material = SMC_MAT_ELASTIC;
        f->wire = f->iy = f->iz = f->overlap_wire = -1;
        f->area_mm2 = b_mm * h_mm / nz;
        f->z_mm = -0.5 * h_mm + h_mm * (j + 0.5) / nz;
        f->E_MPa = E_MPa;
    }
    s->n_el = s->n;
    *out = s;
    return SMC_OK;
}

void smc_section_free(smc_section *s)
{
    if (s) {
        free(s->fib);
        free(s);
    }
}

double smc_section_EI(const smc_section *s, int material, double E_MPa)
{
    double ei = 0;
    for (size_t i = 0; i < s->n; i++)
        if (s->fib[i].material == material)
            ei += E_MPa * s->fib[i].area_mm2 * s->fib[i].z_mm * s->fib[i].z_mm;
    return ei;
}
