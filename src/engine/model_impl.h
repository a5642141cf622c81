/* Private to the model's files, over one definition of struct smc_model:
 *   model.c           allocation, parameters, the residual, sampled outputs
 *   model_jacobian.c  the sparse Jacobian (smc_model_jacobian)
 *   model_modes.c     root functions, the active set, mode bookkeeping
 * Nothing here is part of the library's API (SMC_INTERNAL). */
#ifndef SMC_MODEL_IMPL_H
#define SMC_MODEL_IMPL_H

#include "engine/model.h"
#include "engine/thermal.h"
#include "smc/sma.h"
#include "engine/sma_impl.h"
#include "smc/smp.h"
#include "engine/smp_impl.h"
#include "engine/protocol_impl.h"
#include "util/params_impl.h"
#include "util/internal.h"

struct smc_model {
    smc_params p;
    smc_section *sec;
    smc_beam beam;
    smc_beam_loads loads;
    double load_scale;
    const smc_protocol *pr;
    double T_const;
    smc_smp_glass glass;     /* (P3)'s parameter-only parts (smc_smp_thermo_eval_glass) */
    double t_from;           /* start of the step sequence: the drive's side at knots (smc_model_set_drive_from) */
    int *mode;     /* SMA mode per (element, SMA fibre) */
    int *pin;      /* 1: xi pinned at 1, 2: pinned at 0 */
    int *fsub;     /* forward mode an entry root would give (sign_rule regulating: the sub-mode) */
    int *sig_root; /* 1: the last root evaluation's g0 was sigma reaching 0 (smc_model_root_kind) */
    smc_sma_branch *br; /* branch memory per SMA fibre (sma.kinetics brinson, tanaka) */
    double *N, *M, *dN, *dM; /* per element workspace */
    smc_thermal *th;         /* NULL: isothermal (the protocol's uniform temperature) */
    size_t boff, nslip;      /* wire slip unknowns (effects.imperfect_bond): first, count */
    double *Nw;              /* [elements] wire force (imperfect_bond) */
    size_t toff, n;          /* first thermal unknown, all unknowns */
    size_t nslot;            /* temperature slots: 1 (isothermal) or the thermal nodes */
    size_t *slot;            /* [section fibres] the slot a fibre reads */
    int *mode_slot;          /* SMP branch per slot (heating/cooling/hold) */
    double *Ts, *Tds;        /* [nslot] per-call temperatures and rates */
    smc_smp_thermo *thermo;  /* [nslot] */
    double *xiw, *xiwd;      /* [wires] mean martensite fraction and rate */
    double wire_rate;        /* |T'| of the hottest-moving wire at the last mode update */
    double Ts0;              /* initial temperature (stored heat reference) */
    int *snap, *snap_slot;   /* modes before the last active-set step */
};

/* Everything fibre evaluations need, gathered once per call: each slot's
 * temperature, rate and SMP temperature functions; the drive current. */
typedef struct smc_model_drive {
    const double *T, *Td;
    const smc_smp_thermo *th;
    double I, T_amb;
} smc_model_drive;

/** The drive at (t, y, y') (y' NULL: rates 0), in the model's per-call buffers. */
SMC_INTERNAL void smc_model_drive_eval(smc_model *m, double t, const double *y, const double *yp, smc_model_drive *d);

/** The SMP temperature functions at T, with (P3)'s parameter-only parts
 * cached in the model (refreshed when a sensitivity moved T_g). */
SMC_INTERNAL void smc_model_smp_thermo(smc_model *m, double T, smc_smp_thermo *th);

/** Thermal strain of a fibre and its rate (effects.thermal_expansion); the
 * SMA coefficient follows the martensite fraction, the SMP's the glassy one. */
SMC_INTERNAL double smc_model_thermal_strain(const smc_model *m, const smc_fibre *f, const double *s,
                                             const double *sd, double T, double Td, const smc_smp_thermo *th,
                                             double *rate);

/** Fibre rows r[] (count returned through *nr) and stress at temperature T
 * (rate Td, SMP functions th).  eps is the beam's fibre strain; the laws see
 * it less the thermal strain, and the SMP plus its frozen print strain. */
SMC_INTERNAL double smc_model_fibre_eval(const smc_model *m, const smc_fibre *f, int mode, int smp_mode,
                                         const smc_sma_branch *br, const double *s, const double *sd, double eps,
                                         double eps_dot, double T, double Td, const smc_smp_thermo *th, double *r,
                                         int *nr);

/* The branch memory of section fibre i in element e: NULL for lagoudas
 * kinetics (its surfaces need none) and for SMP fibres. */
static inline const smc_sma_branch *fibre_branch(const smc_model *m, int e, size_t i)
{
    return i < m->sec->n_sma && m->p.sma.kinetics != SMC_KINETICS_LAGOUDAS ? &m->br[(size_t)e * m->sec->n_sma + i]
                                                                           : NULL;
}

static inline int fibre_mode(const smc_model *m, int e, size_t i)
{
    return i < m->sec->n_sma ? m->mode[(size_t)e * m->sec->n_sma + i] : 0;
}

/* Strain of fibre f in element e from y (or its rate from yp): eps0 - kappa z,
 * and for a wire with an imperfect bond plus the slip strain d(delta)/ds, the
 * wire's stretch relative to the matrix around it (Newmark partial interaction). */
static inline double fibre_strain(const smc_model *m, const smc_fibre *f, const double *y, int e)
{
    double eps = y[smc_beam_sec(&m->beam, e)] - smc_beam_kappa(&m->beam, y, e) * f->z_mm;
    if (m->nslip && f->material == SMC_MAT_SMA)
        eps += (y[m->boff + (size_t)e + 1] - y[m->boff + (size_t)e]) / m->beam.ds;
    return eps;
}

/* Interface shear force per length and slip, all wires together (N/mm^2). */
static inline double bond_stiffness(const smc_model *m)
{
    return m->p.effects.bond_stiffness_N_per_mm2 * m->p.sma.wire_count;
}

/* Length of strip a slip node carries: half an element at the ends. */
static inline double slip_length(const smc_model *m, size_t i)
{
    return (i == 0 || i == (size_t)m->beam.ne ? 0.5 : 1.0) * m->beam.ds;
}

#endif
