/* The DAE of the actuator: layout, residual F(t, y, y') = 0, its sparse
 * Jacobian, root functions of the material mode switches, and the discrete
 * mode flags (changed only between integration segments, never inside a
 * residual call).
 *
 * Layout (see beam.h): per node [theta, n_x, n_y, x, y]; per element
 * [eps0, SMA (xi, eps_t) per SMA fibre, SMP eps_in per SMP fibre].  Beam
 * unknowns are algebraic; fibre states differential. */
#ifndef SMC_MODEL_H
#define SMC_MODEL_H

#include <stddef.h>
#include "engine/beam.h"
#include "smc/common.h"
#include "smc/trajectory.h"
#include "smc/params.h"
#include "smc/protocol.h"
#include "engine/section.h"
#include "smc/sma.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct smc_model smc_model;

/** The composite actuator described by p. */
int smc_model_alloc(const smc_params *p, smc_model **out, smc_error *err);
/** A homogeneous linear-elastic strip (beam verification): geometry, beam and
 * solver settings from p, modulus E, nz layers. */
int smc_model_alloc_elastic(const smc_params *p, double E_MPa, int nz, smc_model **out,
                            smc_error *err);
/** Free a model with its section and thermal network (NULL is a no-op). */
void smc_model_free(smc_model *m);

/** Elastic models only: a stress-free natural curvature kappa (1/mm), i.e. the
 * eigenstrain -kappa z in every fibre (pin-roller sagitta check). */
int smc_model_set_natural_curvature(smc_model *m, double kappa_per_mm, smc_error *err);

/** Elastic models only: modulus and expansion coefficient of fibre i (a
 * two-material strip for the bimetal check). */
int smc_model_set_elastic_fibre(smc_model *m, size_t i, double E_MPa, double alpha_per_K, smc_error *err);

/** The model's own copy of its parameters (valid while m lives). */
const smc_params *smc_model_params(const smc_model *m);

/** The model's own copy of the double parameter at offsetof(smc_params, ...)
 * (sensitivities perturb it in place). */
double *smc_model_param_field(smc_model *m, size_t offset);

enum { SMC_SENS_NONE = 0, SMC_SENS_LIVE = 1, SMC_SENS_TWIN = 2 };
/** How forward sensitivities reach the parameter at this offset:
 * SMC_SENS_LIVE (kept in the model's parameters and read by the residual as
 * it runs, or not at all: the SMA and SMP law constants and the effects' law
 * parameters; F_p by stepping it in place), SMC_SENS_TWIN (built into the
 * section, beam, loads, thermal network or drive amplitudes at allocation:
 * F_p across twin models allocated with the parameter stepped), or
 * SMC_SENS_NONE (numerics, drive durations, the measurement chain, and any
 * offset that is not a registry double). */
int smc_model_param_sens_kind(size_t offset);
/** After an event: the unknowns whose sensitivities are 0, into idx
 *  (room for 2 per SMA fibre), and their count: xi (and, after A_f, eps_t)
 *  of the fibres that left their branch at the band's far edge (snapshot
 *  modes vs the current ones), the parameter-independent limits of a
 *  completed transformation. */
size_t smc_model_completed_states(smc_model *m, double t, const double *y, const double *yp, size_t *idx);
enum { SMC_ROOT_ENTRY = 0, SMC_ROOT_RATE_EXIT = 1, SMC_ROOT_BAND_END = 2 };
/** What root r stands for under the current modes: an elastic fibre
 *  reaching a transformation surface (SMC_ROOT_ENTRY), a transforming fibre
 *  whose driving rate reversed (SMC_ROOT_RATE_EXIT: a root in the rates), or
 *  one reaching its band's far edge (SMC_ROOT_BAND_END: *xi_index is its
 *  unknown xi, which reaches 0 or 1 there; else (size_t)-1). */
int smc_model_root_kind(const smc_model *m, size_t r, size_t *xi_index);
/** Copy the active set (SMA modes and pins, SMP branches; the drive's side,
 * smc_model_set_drive_from) of src into dst,
 * a model of the same structure (a twin); SMC_EINVAL if the sizes differ. */
int smc_model_copy_modes(smc_model *dst, const smc_model *src);
/** The beam layout (owned by m). */
const smc_beam *smc_model_beam(const smc_model *m);
/** The cross-section and its fibres (owned by m). */
const smc_section *smc_model_section(const smc_model *m);
/** Number of unknowns: the length of y, y' and F (beam, fibre states, thermal network). */
size_t smc_model_size(const smc_model *m);

/** Loads are scaled by scale (load continuation). */
void smc_model_set_loads(smc_model *m, const smc_beam_loads *ld, double scale);
/** The loads as last set, without the scale. */
void smc_model_get_loads(const smc_model *m, smc_beam_loads *ld);
/** Temperature source: the protocol (not owned), or a constant when pr is NULL. */
void smc_model_set_temperature(smc_model *m, const smc_protocol *pr, double T_const_C);
/** Temperature (degC; the ambient of a current drive) at t (s) from that
 * source, its rate (K/s) into *T_dot unless NULL (0 for a constant). */
double smc_model_temperature(const smc_model *m, double t, double *T_dot);
/** The time the integrator's steps start from (its last start or restart):
 * the drive (temperature, rate, current) at a knot t > t_from is the segment's
 * before it, the one the step ending there integrates; at t <= t_from the
 * segment's after it.  INFINITY (the default): right-continuous everywhere.
 * smc_model_copy_modes copies it with the active set. */
void smc_model_set_drive_from(smc_model *m, double t_from);
/** The time smc_model_set_drive_from set last (INFINITY by default). */
double smc_model_drive_from(const smc_model *m);

/** Stress-free flat start (prestrained SMA, SMP memorised flat). */
void smc_model_initial_state(smc_model *m, double *y);
/** 1 for differential components, 0 for algebraic. */
void smc_model_id(const smc_model *m, double *id);
/** Scale of each unknown's absolute tolerance (times solver.atol): 1, except
 *  a viscoelastic branch's overstress (MPa), scaled by the branch modulus so
 *  that its tolerance is a strain's.  Returns 1 when every scale is 1. */
int smc_model_atol_scale(const smc_model *m, double *scale);

/** Residual; returns SMC_ENUMERIC if any component is not finite. */
int smc_model_residual(smc_model *m, double t, const double *y, const double *yp, double *F);

/** Jacobian a_diff dF/dy + b_rate dF/dy' on the differential rows and dF/dy on the
 * algebraic rows, accumulated into J (pattern mode records the structure). */
void smc_model_jacobian(smc_model *m, double t, const double *y, const double *yp,
                        double a_diff, double b_rate, smc_jac *J);

/** Root functions: 2 per SMA fibre; every event is a crossing from + to -.
 * Elastic fibre: entry into the forward / reverse surface of its current xi.
 * Transforming fibre: exit (the driving rate reverses) / the band's far edge
 * (M_f or A_f shifted by stress), where the branch rate has a kink that IDA
 * would otherwise resolve by step rejections. */
size_t smc_model_nroots(const smc_model *m);
/** Evaluate the smc_model_nroots(m) root functions at (t, y, y') into g. */
void smc_model_roots(smc_model *m, double t, const double *y, const double *yp, double *g);

/** Re-decide the mode of every fibre from the current values and rates
 * (active-set step); returns the number of fibres whose mode changed and adds
 * to *entered those that entered a transformation branch. */
int smc_model_update_modes(smc_model *m, double t, const double *y, const double *yp,
                           int *entered);

/** After the modes of an event are final: every SMA fibre that left a
 * transformation branch since smc_model_snapshot_modes starts the opposite
 * branch from its current state (sma.kinetics brinson, tanaka: the
 * Liang-Rogers rescaling of minor loops; a no-op for lagoudas). */
void smc_model_mark_branches(smc_model *m, double t, const double *y, const double *yp);

/** The branch memory of every SMA fibre (element-major: fibre q = e n_sma + i),
 * for inspection and tests; used by sma.kinetics brinson and tanaka only. */
smc_sma_branch *smc_model_sma_branches(smc_model *m);

/** Remember the modes before an active-set step (for smc_model_apply_roots). */
void smc_model_snapshot_modes(smc_model *m);

/** Apply the switch a fired root stands for (entry -> branch, exit or band
 * end -> elastic) to each fibre whose root fired and whose mode
 * the active-set step since the snapshot left alone: IDA located a crossing
 * there, which would otherwise be found again at once.  Returns the number of
 * switches. */
int smc_model_apply_roots(smc_model *m, const int *rootsfound);

/** Heat transfer: the number of SMP cells whose branch no longer matches the
 * sign of their temperature rate (the solver restarts when it is not 0). */
int smc_model_smp_stale(smc_model *m, double t, const double *y, const double *yp);

/** Time over which the drive sweeps the narrower SMA band (s); a restart that
 * enters a band starts with a fraction of it, since the branch rate is zero
 * at the band edge and a large first step would jump the whole band. */
double smc_model_band_time(const smc_model *m, double t);

/** Number of SMA fibres (all elements) in each enum smc_sma_mode. */
void smc_model_mode_counts(const smc_model *m, long counts[3]);

/** Area-weighted means over all sections: martensite fraction of the wires,
 * glassy fraction of the SMP. */
void smc_model_means(smc_model *m, double t, const double *y, double *xi_mean, double *zeta_mean);


/** Fill ts at t (s) from y, y' (flows 0 without heat transfer; whole-strip
 * power in W, stored heat in J). */
void smc_model_thermal_sample(smc_model *m, double t, const double *y, const double *yp,
                              smc_thermal_sample *ts);

/** Temperature of every SMP cell (section order) at t: T[n_cell]. */
void smc_model_cell_temperatures(smc_model *m, double t, const double *y, double *T);

#ifdef __cplusplus
}
#endif

#endif
