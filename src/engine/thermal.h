/* Heat transfer over the cross-section (spec sec. 6), uniform along the length.
 *
 * A finite-volume network per unit length: one node per SMP fibre cell (the
 * mechanical fibre grid, so every SMP fibre reads its own cell's temperature)
 * and one lumped node per wire (Biot number of a 0.31 mm NiTi wire ~ 1e-3).
 * Conduction between neighbouring cells (k_smp), wire-cell links through the
 * interface conductance in series with the SMP half-cell, convection on the
 * upper, lower and side faces (or ground contact under the lower face),
 * optional grey-body radiation, Joule heat I^2 rho_e(xi)/A_w in each wire and
 * optionally the latent heat of its transformation.  Per unit length, units
 * mJ, mW, mm, K:  C_i T_i' = sum_j G_ij (T_j - T_i) - G_a,i (T_i - T_amb)
 *                          - eps sigma P_i (T_i^4 - T_amb^4) + S_i. */
#ifndef SMC_THERMAL_H
#define SMC_THERMAL_H

#include <stddef.h>
#include "smc/common.h"
#include "smc/params.h"
#include "engine/section.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct smc_thermal {
    size_t ncell, nwire, n;    /* nodes: cells first, then wires */
    double *C;                 /* [n] heat capacity per length, mJ/(K mm) */
    double *G_amb;             /* [n] conductance to ambient, mW/(K mm) */
    double *P_rad;             /* [n] radiating perimeter x emissivity x sigma, mW/(K^4 mm) */
    double *P_top;             /* [n] share of the upper face (mm), for the surface mean */
    size_t nlink, *la, *lb;    /* node pairs */
    double *lg;                /* their conductances, mW/(K mm) */
    double *A_w;               /* [nwire] wire areas of the mechanical section, mm^2 */
    double *A_e;               /* [nwire] electrical and thermal areas (thermal.wire_section), mm^2 */
    double *latent;            /* [nwire] rho L A_e, mJ/mm (0: off) */
    double rho_M, rho_A;       /* resistivities, Ohm mm */
    size_t *node_of_fibre;     /* [section fibres] thermal node */
} smc_thermal;

/** Build the network over the SMP cells and wires of sec with p's thermal
 * parameters (free with smc_thermal_free).  @return SMC_OK or SMC_ENOMEM */
int smc_thermal_alloc(const smc_params *p, const smc_section *sec, smc_thermal **out,
                      smc_error *err);
/** Free a network and its arrays (NULL is a no-op). */
void smc_thermal_free(smc_thermal *th);

/** Joule heat per length of wire k (mW/mm) at current I (A) and mean martensite xi. */
double smc_thermal_joule(const smc_thermal *th, size_t k, double I_A, double xi);
/** d(joule)/d(xi) */
double smc_thermal_djoule(const smc_thermal *th, size_t k, double I_A);

/** Residual rows F[0..n) for temperatures T, rates Td; xi, xid: each wire's
 * mean martensite fraction and its rate. */
void smc_thermal_residual(const smc_thermal *th, double I_A, double T_amb, const double *T,
                          const double *Td, const double *xi, const double *xid, double *F);

/** Heat flows per length (mW/mm): Joule input, losses to the ambient, and the
 * latent heat released; stored heat per length relative to T0 (mJ/mm). */
void smc_thermal_balance(const smc_thermal *th, double I_A, double T_amb, double T0,
                         const double *T, const double *xi, const double *xid, double *P_joule,
                         double *P_loss, double *P_latent, double *E_stored);

#ifdef __cplusplus
}
#endif

#endif
