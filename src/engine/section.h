/* Layered cross-section (spec sec. 5): a fibre grid over width x thickness.
 * SMA wire cells carry the SMA law, the rest SMP with the wire volume removed.
 * z is measured from the reference line (mid-thickness), positive up; fibre
 * strain eps = eps0 - kappa z; N = sum sigma A, M = -sum z sigma A.
 * Fibres are ordered SMA first, then SMP, then elastic, so the section's
 * states are [SMA (xi, eps_t) ..., SMP (eps_in) ...].
 * Each grid cell holds one fibre at its centroid (section.layer_rule =
 * midpoint) or two of half its area at the centroid +- its radius of gyration
 * (gauss): these match the cell's area, first and second moments, so a cell of
 * uniform state carries the exact force and moment of a linear strain. */
#ifndef SMC_SECTION_H
#define SMC_SECTION_H

#include <stddef.h>
#include "smc/common.h"
#include "smc/params.h"

#ifdef __cplusplus
extern "C" {
#endif

enum smc_material { SMC_MAT_SMA = 0, SMC_MAT_SMP = 1, SMC_MAT_ELASTIC = 2 };

typedef struct smc_fibre {
    int material;        /* enum smc_material */
    int wire;            /* wire index for SMA fibres, -1 otherwise */
    double y_mm, z_mm;   /* centroid across width and above the reference line */
    double area_mm2;
    double eps_mem_full; /* SMA: shape-set strain -kappa_0 (z - z_wire); elastic: eigenstrain */
    double E_MPa;        /* elastic fibres only */
    size_t state;        /* offset of this fibre's state in the section block */
    int cell;            /* SMP: index of its grid cell in smc_section.cell (-1 otherwise) */
    double prestrain;    /* SMP: frozen print strain (effects.print_prestrain) */
    double alpha_per_K;  /* elastic fibres: expansion coefficient (tests) */
} smc_fibre;

/* An SMP grid cell (the wire's area removed): the heat network's node. */
typedef struct smc_cell {
    int iy, iz;          /* position in the grid across width and thickness */
    double y_mm, z_mm;   /* centroid */
    double area_mm2;
    int overlap_wire;    /* the wire that cuts into this cell most (-1: none) */
    double overlap_mm2;  /* area of that wire inside the cell */
} smc_cell;

typedef struct smc_section {
    size_t n, n_sma, n_smp, n_el; /* fibre counts */
    size_t nstate;                /* 2 n_sma + smp_states n_smp */
    int smp_states;               /* 1 (eps_in) or 2 (eps_in, viscous overstress q) */
    smc_fibre *fib;
    double area_sma_mm2, area_smp_mm2;
    smc_cell *cell;               /* SMP cells, n_cell of them (n_smp fibres point into them) */
    size_t n_cell;
    int ny, nz;                   /* SMP grid */
    double dy_mm, dz_mm;          /* SMP cell size */
} smc_section;

/** Composite section of the actuator from geometry, sma and section params. */
int smc_section_alloc(const smc_params *p, smc_section **out, smc_error *err);

/** Homogeneous linear-elastic rectangle b x h with nz layers (beam verification). */
int smc_section_alloc_elastic(double b_mm, double h_mm, int nz, double E_MPa,
                              smc_section **out, smc_error *err);

/** Free a section and its fibres (NULL is a no-op). */
void smc_section_free(smc_section *s);

/** Elastic bending stiffness sum E A z^2 of the fibres of one material (N mm^2). */
double smc_section_EI(const smc_section *s, int material, double E_MPa);

/** Area of a circle of radius r centred at the origin inside [y1,y2] x [z1,z2],
 * and its first moment about z = 0 (exposed for tests). */
void smc_circle_rect(double r, double y1, double y2, double z1, double z2, double *area,
                     double *zmoment);

/** The same region's area, first and second moments about z = 0:
 * m[k] = integral of z^k dA, k = 0, 1, 2. */
void smc_circle_rect_moments(double r, double y1, double y2, double z1, double z2, double m[3]);

#ifdef __cplusplus
}
#endif

#endif
