/* Fibre grid of the composite cross-section. */
#include "engine/section.h"
#include "util/internal.h"

#include <math.h>
#include <stdlib.h>

/* Overlap of [-w, w] with [y1, y2]. */
static double overlap(double w, double y1, double y2)
{
    double lo = fmax(-w, y1), hi = fmin(w, y2);
    return hi > lo ? hi - lo : 0.0;
}

void smc_circle_rect_moments(double r, double y1, double y2, double z1, double z2, double m[3])
{
    /* Substituting t = r sin(phi) removes the square-root edge of the chord, so
     * Gauss-Legendre panels in phi converge fast (kinks remain only where the
     * chord meets y1 or y2). */
    static const double gx[4] = {0.1834346424956498, 0.5255324099163290, 0.7966664774136267,
                                 0.9602898564975363};
    static const double gw[4] = {0.3626837833783620, 0.3137066458778873, 0.2223810344533745,
                                 0.1012285362903763};
    double a = fmax(z1, -r), b = fmin(z2, r);
    m[0] = m[1] = m[2] = 0;
    if (!(b > a))
        return;
    double pa = asin(fmax(-1.0, a / r)), pb = asin(fmin(1.0, b / r)), h = (pb - pa) / 64;
    for (int k = 0; k < 64; k++) {
        double c = pa + (k + 0.5) * h;
        for (int g = 0; g < 4; g++)
            for (int sgn = -1; sgn <= 1; sgn += 2) {
                double ph = c + sgn * gx[g] * 0.5 * h, t = r * sin(ph), dt = r * cos(ph);
                double f = overlap(r * cos(ph), y1, y2) * dt * gw[g] * 0.5 * h;
                m[0] += f;
                m[1] += f * t;
                m[2] += f * t * t;
            }
    }
}

void smc_circle_rect(double r, double y1, double y2, double z1, double z2, double *area,
                     double *zmoment)
{
    double m[3];
    smc_circle_rect_moments(r, y1, y2, z1, z2, m);
    *area = m[0];
    *zmoment = m[1];
}

/* Area moments m[k] = int z^k dA (k = 0, 1, 2) of one wire (centre yc, zc)
 * inside the cell [y1, y2] x [z1, z2]. */
static void wire_overlap(const smc_sma_params *w, double yc, double zc, double y1, double y2,
                         double z1, double z2, double m[3])
{
    double r = 0.5 * w->wire_diameter_mm;
    if (w->wire_shape == SMC_WIRE_ROUND) {
        double c[3]; /* about the wire's centre, then shifted to z = 0 */
        smc_circle_rect_moments(r, y1 - yc, y2 - yc, z1 - zc, z2 - zc, c);
        m[0] = c[0];
        m[1] = c[1] + zc * c[0];
        m[2] = c[2] + 2 * zc * c[1] + zc * zc * c[0];
        return;
    }
    double oy = overlap(r, y1 - yc, y2 - yc);
    double lo = fmax(z1, zc - r), hi = fmin(z2, zc + r);
    if (!(hi > lo)) {
        m[0] = m[1] = m[2] = 0;
        return;
    }
    m[0] = oy * (hi - lo);
    m[1] = m[0] * 0.5 * (lo + hi);
    m[2] = oy * (hi * hi * hi - lo * lo * lo) / 3;
}

static double wire_y(const smc_params *p, int k)
{
    return ((k + 0.5) / p->sma.wire_count - 0.5) * p->geometry.width_mm;
}

/* Heights and areas of a cell's fibres from its area moments m (layer_rule):
 * one at the centroid, or two of half the area at the centroid +- the radius of
 * gyration about it (moments 0, 1, 2 exact).  Returns the fibre count. */
static int cell_points(int rule, const double m[3], double z[2], double a[2])
{
    double zc = m[1] / m[0];
    if (rule != SMC_LAYER_GAUSS) {
        z[0] = zc;
        a[0] = m[0];
        return 1;
    }
    double g = sqrt(fmax(m[2] / m[0] - zc * zc, 0.0));
    z[0] = zc - g;
    z[1] = zc + g;
    a[0] = a[1] = 0.5 * m[0];
    return 2;
}

static int fibres_per_cell(const smc_params *p)
{
    return p->section.layer_rule == SMC_LAYER_GAUSS ? 2 : 1;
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
            double z1 = zc - r + 2 * r * j / m, z2 = zc - r + 2 * r * (j + 1) / m, mom[3], z[2], a[2];
            wire_overlap(w, yc, zc, yc - r, yc + r, z1, z2, mom);
            for (int g = 0, np = cell_points(p->section.layer_rule, mom, z, a); g < np; g++) {
                smc_fibre *f = &s->fib[s->n++];
                f->material = SMC_MAT_SMA;
                f->wire = k;
                f->cell = -1;
                f->y_mm = yc;
                f->area_mm2 = a[g];
                f->z_mm = z[g];
                f->eps_mem_full = -kappa0 * (f->z_mm - zc);
                f->state = 2 * s->n_sma++;
                s->area_sma_mm2 += a[g];
            }
        }
    }
}

/* Area moments of the SMP in one grid cell (the wires removed), and the wire
 * that cuts into it most. */
static void matrix_cell(const smc_params *p, double y1, double y2, double z1, double z2, double m[3],
                        smc_cell *c)
{
    double b = y2 - y1;
    m[0] = b * (z2 - z1);
    m[1] = m[0] * 0.5 * (z1 + z2);
    m[2] = b * (z2 * z2 * z2 - z1 * z1 * z1) / 3;
    c->overlap_wire = -1;
    c->overlap_mm2 = 0;
    for (int k = 0; k < p->sma.wire_count; k++) {
        double w[3];
        wire_overlap(&p->sma, wire_y(p, k), p->sma.wire_offset_z_mm, y1, y2, z1, z2, w);
        for (int q = 0; q < 3; q++)
            m[q] -= w[q];
        if (w[0] > c->overlap_mm2) {
            c->overlap_mm2 = w[0];
            c->overlap_wire = k;
        }
    }
}

/* SMP cells on a ny x nz grid minus the wire overlap, and their fibres. */
static void add_matrix_fibres(const smc_params *p, smc_section *s)
{
    int ny = p->section.smp_width_cells, nz = p->section.smp_thickness_cells;
    double b = p->geometry.width_mm, h = p->geometry.thickness_mm;
    for (int iy = 0; iy < ny; iy++)
        for (int iz = 0; iz < nz; iz++) {
            double y1 = -0.5 * b + b * iy / ny, y2 = -0.5 * b + b * (iy + 1) / ny;
            double z1 = -0.5 * h + h * iz / nz, z2 = -0.5 * h + h * (iz + 1) / nz;
            double mom[3], z[2], a[2];
            smc_cell *c = &s->cell[s->n_cell];
            matrix_cell(p, y1, y2, z1, z2, mom, c);
            if (mom[0] <= 1e-12 * (y2 - y1) * (z2 - z1))
                continue; /* cell fully taken by a wire */
            c->iy = iy;
            c->iz = iz;
            c->y_mm = 0.5 * (y1 + y2);
            c->z_mm = mom[1] / mom[0];
            c->area_mm2 = mom[0];
            for (int g = 0, np = cell_points(p->section.layer_rule, mom, z, a); g < np; g++) {
                smc_fibre *f = &s->fib[s->n++];
                f->material = SMC_MAT_SMP;
                f->wire = -1;
                f->cell = (int)s->n_cell;
                f->y_mm = c->y_mm;
                f->area_mm2 = a[g];
                f->z_mm = z[g];
                s->area_smp_mm2 += a[g];
                s->n_smp++;
            }
            s->n_cell++;
        }
}

int smc_section_alloc(const smc_params *p, smc_section **out, smc_error *err)
{
    smc_section *s = NULL;
    size_t ncell = (size_t)p->section.smp_width_cells * p->section.smp_thickness_cells;
    size_t nmax = (size_t)fibres_per_cell(p) * ((size_t)p->sma.wire_count * p->section.sma_cells + ncell);
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&s, 1, sizeof *s, err, "section"));
    SMC_TRY(smc_alloc(&s->cell, ncell + 1, sizeof *s->cell, err, "section cells"));
    SMC_TRY(smc_alloc(&s->fib, nmax, sizeof *s->fib, err, "section fibres"));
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
    s = NULL;
done:
    smc_section_free(s);
    return rc;
}

int smc_section_alloc_elastic(double b_mm, double h_mm, int nz, double E_MPa,
                              smc_section **out, smc_error *err)
{
    if (nz < 1 || !(b_mm > 0) || !(h_mm > 0) || !(E_MPa > 0))
        return smc_error_set(err, SMC_EINVAL, "elastic section: need nz >= 1 and positive b, h, E");
    smc_section *s = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&s, 1, sizeof *s, err, "section"));
    SMC_TRY(smc_alloc(&s->fib, (size_t)nz, sizeof *s->fib, err, "section fibres"));
    for (int j = 0; j < nz; j++) {
        smc_fibre *f = &s->fib[s->n++];
        f->material = SMC_MAT_ELASTIC;
        f->wire = f->cell = -1;
        f->area_mm2 = b_mm * h_mm / nz;
        f->z_mm = -0.5 * h_mm + h_mm * (j + 0.5) / nz;
        f->E_MPa = E_MPa;
    }
    s->n_el = s->n;
    *out = s;
    s = NULL;
done:
    smc_section_free(s);
    return rc;
}

void smc_section_free(smc_section *s)
{
    if (s) {
        free(s->fib);
        free(s->cell);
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
