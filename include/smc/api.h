/* Embedding API for design optimisers (C, or Python through ctypes/cffi).
 *
 * One smc_actuator holds a parameter set (every registry key of
 * configs/README.md), a caller-supplied logger, and the result of its last
 * run: the sampled series and the metrics.  That result stands only for the
 * parameters it ran with: after a set that changes a value, metric, series
 * and metric_sens return SMC_ESTALE until the next run (or until the value
 * is set back).  A gradient call leaves the run at its point as the result.  Parameters are read and written
 * by their config key ("sma.wire_count", "geometry.thickness_mm").  Nothing
 * is global: actuators in different threads never interact (each run builds
 * its own model, protocol and solver workspace).  Every function returns an
 * smc_status and fills a caller-owned smc_error on failure; nothing prints.
 *
 * GSL: call gsl_set_error_handler_off() once in the host program (see
 * smc/common.h). */
#ifndef SMC_API_H
#define SMC_API_H

#include <stddef.h>
#include "smc/common.h"
#include "smc/params.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

typedef struct smc_actuator smc_actuator;

/** Create an actuator with every registry default (the paper's actuator).
 *  @param out receives the new object (free with smc_actuator_free)
 *  @param err filled on failure (may be NULL)
 *  @return SMC_OK or SMC_ENOMEM */
int smc_actuator_alloc(smc_actuator **out, smc_error *err);

/** Create an actuator from an INI config file (see configs/README.md).
 *  @return SMC_OK; SMC_EIO, SMC_EPARSE, SMC_EKEY, SMC_ERANGE or SMC_EINVAL
 *          with file, line and key in err->msg */
int smc_actuator_alloc_file(const char *path, smc_actuator **out, smc_error *err);

/** Create an actuator from INI text in memory (messages say "<string>:LINE").
 *  @return as smc_actuator_alloc_file */
int smc_actuator_alloc_string(const char *ini, smc_actuator **out, smc_error *err);

/** An independent copy (parameters and logger; no run result), e.g. one per thread. */
int smc_actuator_clone(const smc_actuator *a, smc_actuator **out, smc_error *err);

/** Free an actuator and its last result (NULL is ignored). */
void smc_actuator_free(smc_actuator *a);

/** Route the library's messages (solver events at debug level) to lg; the
 *  struct is copied, lg->user must outlive the actuator.  NULL: drop them.
 *  Clones carry the logger, and a gradient or sweep with threads > 1 runs
 *  clones in parallel: lg->fn is then called from several threads at once
 *  and must be thread-safe (or the caller gives each clone its own). */
void smc_actuator_set_logger(smc_actuator *a, const smc_logger *lg);

/** Set a numeric parameter by key: doubles as given, integers must be
 *  integral, booleans 0/1, enumerations by index (see smc_param_choices).
 *  The set as a whole is checked for consistency at the next run.  A value
 *  other than the last run's makes that run's results stale (SMC_ESTALE
 *  from smc_actuator_metric, _series, _metric_sens) until the next run; the
 *  run's own value (set again, or set back) and a refused set keep them.
 *  @return SMC_OK; SMC_EKEY (unknown key; the message names the nearest
 *          registry key: "did you mean 'geometry.thickness_mm'?"),
 *          SMC_ERANGE (outside the key's bounds, or not integral),
 *          SMC_EINVAL (a string key) */
int smc_actuator_set(smc_actuator *a, const char *key, double value, smc_error *err);

/** Set any parameter from its config text ("round", "on", "1e-6").
 *  @return as smc_actuator_set, SMC_EPARSE for text that does not parse */
int smc_actuator_set_text(smc_actuator *a, const char *key, const char *text, smc_error *err);

/** Read a numeric parameter (integers, booleans and enumerations as numbers).
 *  @return SMC_OK, SMC_EKEY (with a did-you-mean, as smc_actuator_set), or
 *          SMC_EINVAL for a string key */
int smc_actuator_get(const smc_actuator *a, const char *key, double *value, smc_error *err);

/** Read any parameter as config text into buf (len bytes).
 *  @return SMC_OK; SMC_EKEY; SMC_ERANGE when it did not fit (buf then holds
 *          the text cut to len - 1 characters, the message the size needed) */
int smc_actuator_get_text(const smc_actuator *a, const char *key, char *buf, size_t len, smc_error *err);

/** The whole parameter set (read-only view, valid until the next set). */
const smc_params *smc_actuator_params(const smc_actuator *a);

/** Number of registry keys; index i in [0, count) for the functions below. */
size_t smc_param_count(void);

/** "section.key" of key i into buf; returns buf ("" when i is out of range). */
const char *smc_param_name(size_t i, char *buf, size_t len);

/** Unit of key i ("" when dimensionless or out of range). */
const char *smc_param_unit(size_t i);

/** Kind of key i: 0 double, 1 integer, 2 boolean, 3 enumeration, 4 string (-1: out of range). */
int smc_param_kind(size_t i);

/** Inclusive bounds of a numeric key i (enumerations: 0 .. choices-1).
 *  @return SMC_OK or SMC_EINVAL (string key or out of range) */
int smc_param_bounds(size_t i, double *lo, double *hi);

/** Choices of an enumeration key i ("square|round"), else "". */
const char *smc_param_choices(size_t i);

/** One-line description of key i. */
const char *smc_param_doc(size_t i);

/** Validate the parameter set and run its protocol (all cycles).  The
 *  previous result is replaced only on success (it stays stale when the
 *  parameters changed since it ran).
 *  @return SMC_OK; SMC_EINVAL (inconsistent set), SMC_ESOLVER (with the
 *          simulated time reached), SMC_ENUMERIC, SMC_ENOMEM */
int smc_actuator_run(smc_actuator *a, smc_error *err);

/** smc_actuator_run with IDAS forward sensitivities with respect to ns
 *  double parameters by registry key ("smp.Tg_C", "geometry.thickness_mm"):
 *  the law constants, geometry, wire layout, densities, thermal network and
 *  drive amplitudes; smc_actuator_metric_sens then gives the metrics'
 *  derivatives.  Used by smc_actuator_gradient, which also takes the keys
 *  no sensitivity can carry (by differences).
 *  @return as smc_actuator_run; SMC_EKEY (unknown key), SMC_EINVAL (not a
 *          double key, or one no sensitivity can carry: the numerics, the
 *          drive's durations, the measurement chain) */
int smc_actuator_run_sens(smc_actuator *a, const char *const *keys, size_t ns, smc_error *err);

/** d metric / d parameter (ns values, in the order of the last
 *  smc_actuator_run_sens) for max_deflection_mm, settled_deflection_mm,
 *  stroke_mm and limit_stroke_mm: the sensitivity of the deflection at the
 *  sample that defines the metric (the max's sample held fixed: envelope).
 *  @return SMC_OK; SMC_EINVAL (no derivative for the metric, or the last
 *          result has no sensitivities: a plain run's or a gradient call's),
 *          SMC_ESTALE (parameters set since that run) */
int smc_actuator_metric_sens(const smc_actuator *a, const char *name, double *d, smc_error *err);

/** Samples of the last run (0 before any run). */
size_t smc_actuator_samples(const smc_actuator *a);

/** Copy n samples of a column of the last run into out: "time_s",
 *  "temperature_C", "deflection_mm", "true_deflection_mm",
 *  "curvature_mid_per_mm", "sma_xi_mean", "smp_zeta_g_mean", "current_A",
 *  "wire_temperature_C".
 *  @return SMC_OK; SMC_EKEY (unknown column), SMC_EINVAL (no run, or n
 *          differs), SMC_ESTALE (parameters set since the run) */
int smc_actuator_series(const smc_actuator *a, const char *column, double *out, size_t n, smc_error *err);

/** A metric of the last run: "max_deflection_mm", "settled_deflection_mm",
 *  "stroke_mm" (max - settled), "limit_stroke_mm" (stroke of the last
 *  cycle), "periodic_from_cycle", "wall_time_s".
 *  @return SMC_OK; SMC_EKEY (unknown metric), SMC_EINVAL (no run),
 *          SMC_ESTALE (a set changed the parameters since the run: the
 *          message says so; value is not written) */
int smc_actuator_metric(const smc_actuator *a, const char *name, double *value, smc_error *err);

/** Derivatives of a metric with respect to nk continuous (double) keys into
 *  grad[nk], from IDAS forward sensitivities: one run carries all of them
 *  (threads > 1: the keys split into that many groups, each a run on a
 *  clone, in parallel).  The sensitivity residual is F_y s + F_y' sp + F_p:
 *  F_y s from the Newton iterations' sparse Jacobian at the current point
 *  (analytic but for the fibre rows' law derivatives, forward differences
 *  within 1.4e-4 of central ones), F_y' sp exactly (the residual is affine
 *  in the rates), F_p by differences in the parameter alone: in place for
 *  keys the model keeps in its parameters (SMA and SMP law constants, the
 *  effects' law parameters; forward step 1e-5 |p|, 1e-5 at 0), and across
 *  two twin models allocated at p -/+ 1e-5 |p| (at 0: 1e-5 min(1, range /
 *  1e2); one-sided where a side leaves the key's bounds or fails
 *  validation) for keys built in at allocation (geometry, wire layout,
 *  densities, the thermal network, the drive's temperatures and current).
 *  Keys no twin can carry go by central differences of whole runs on
 *  clones, with step rel_step times max(|value|, range / 1e4) (rel_step 0:
 *  1e-3: smaller steps meet the integrator's event-location noise, about
 *  1e-4 mm) shrunk to stay inside the bounds: the numerics (solver.*,
 *  cycles.periodic_tol_mm), the drive's durations (they move its
 *  breakpoints and the samples), the measurement chain (applied after the
 *  solve), and a twin key whose twins cannot be built for this design
 *  (probed first: a step that changes the fibre count or the breakpoints).
 *  With the measurement effect on, the sensitivities go through the same
 *  linear chain (lag filter, scale) as the deflection.
 *  Events: at a root event (a fibre entering or leaving a transformation
 *  branch) the event time moves with the parameter, dtau/dp = -(g_y s +
 *  g_p) / (dg/dt) for the root g that fired, and the differential
 *  sensitivities jump by (yp- - yp+) dtau/dp; none where a transforming fibre leaves its branch
 *  because its driving rate reversed (a root in the rates; the
 *  transformation rate passes through zero there).  At a band's far edge
 *  (A_f or M_f reached) the event is xi reaching 0 or 1: dtau/dp = -s_xi /
 *  xi', left out where xi' -> 0 (smooth hardening with n < 1: the rates do
 *  not jump there), and the fibre's xi sensitivity (and after A_f its eps_t
 *  one) is set to 0, the completed transformation's parameter-free limit.
 *  After every event the algebraic part and the rates of the sensitivities
 *  are made consistent with the new modes.  Fibres that switch at the same
 *  event through the active-set step share the fired root's dtau.
 *  On success the run at the point becomes a's result, replacing any
 *  earlier one, so smc_actuator_metric and _series need no separate run:
 *  the first sensitivity run's (its states agree with a plain run's to the
 *  integrator's tolerance, a few 1e-5 to 1e-4 mm at the defaults, not bit
 *  for bit), or, when every key goes by differences, a plain run made with
 *  the stepped ones; wall_time_s is that run's, and it carries no
 *  sensitivities (smc_actuator_metric_sens: SMC_EINVAL).  On failure a's
 *  result is left as it was.
 *  @return SMC_OK; SMC_EKEY, SMC_EINVAL (not a double key, or a metric
 *          without derivative), or a run's error */
int smc_actuator_gradient(smc_actuator *a, const char *metric, const char *const *keys, size_t nk,
                          double rel_step, int threads, double *grad, smc_error *err);

/** smc_actuator_gradient for nm metrics at once, from the same runs (one
 *  sensitivity run gives every metric's derivative): grad[m * nk + k] is
 *  d metrics[m] / d keys[k].
 *  @return as smc_actuator_gradient */
int smc_actuator_gradients(smc_actuator *a, const char *const *metrics, size_t nm, const char *const *keys,
                           size_t nk, double rel_step, int threads, double *grad, smc_error *err);

/** How a key's derivative was computed (smc_actuator_gradients_how). */
enum smc_grad_how {
    SMC_GRAD_SENSITIVITY = 1, /**< IDAS forward sensitivities of one run */
    SMC_GRAD_DIFFERENCES = 2  /**< central differences of whole runs (relative step rel_step) */
};

/** smc_actuator_gradients that also reports, per key, how its derivative was
 *  computed: how[k] (nk entries, caller-owned) is SMC_GRAD_SENSITIVITY or
 *  SMC_GRAD_DIFFERENCES.  Differences for the keys no model can carry (the
 *  numerics, the drive's durations, the measurement chain), for a twin key
 *  whose twins cannot be built for this design, and for the keys beyond
 *  what the sensitivity runs take (64 per thread).  On an error before the
 *  runs how[] is left as it was.
 *  @return as smc_actuator_gradient */
int smc_actuator_gradients_how(smc_actuator *a, const char *const *metrics, size_t nm, const char *const *keys,
                               size_t nk, double rel_step, int threads, double *grad, int *how, smc_error *err);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
