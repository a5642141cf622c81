/* Advanced tier: measured runs (the diagnosis' input, and what smc synth
 * writes): CSV with time_s,deflection_mm and optional current_A, temperature_C (other columns
 * ignored); '#' lines may carry "key = value" metadata and per-run config
 * overrides "set section.key = value". */
#ifndef SMC_MEASURED_H
#define SMC_MEASURED_H

#include <stddef.h>
#include <stdio.h>
#include "smc/common.h"
#include "smc/params.h"
#include "smc/trajectory.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

#define SMC_MEASURED_MAX_META 64

typedef struct smc_measured {
    char path[SMC_PATH_LEN];
    size_t n;
    double *t_s, *deflection_mm;
    double *current_A, *temperature_C; /* NULL when the file has no such column */
    size_t nmeta, nsets;
    char meta_key[SMC_MEASURED_MAX_META][64], meta_value[SMC_MEASURED_MAX_META][256];
    char sets[SMC_MEASURED_MAX_META][320]; /* "section.key=value" */
    int set_line[SMC_MEASURED_MAX_META];
} smc_measured;

/** Read and check a run: a non-numeric cell, NaN, a missing column or a time
 * that does not increase is an error naming the file and line. */
int smc_measured_read(const char *path, smc_measured **out, smc_error *err);
/** Free a run from smc_measured_read with its columns (NULL is a no-op). */
void smc_measured_free(smc_measured *m);

/** Apply the run's "set" overrides to p (errors name the file and line). */
int smc_measured_apply_sets(const smc_measured *m, smc_params *p, smc_error *err);

/** The data part of a measured run from a simulated trajectory: the header
 * time_s,deflection_mm,current_A,temperature_C and one row per sample, the
 * deflection with Gaussian noise of standard deviation noise_mm (GSL
 * MT19937 seeded with seed); temperature_C is the uniform temperature, or
 * with heat transfer (heat != 0) the upper-surface mean an IR camera sees.
 * The caller writes any '#' lines before it. */
int smc_measured_write_rows(FILE *f, const smc_trajectory *tr, int heat, double noise_mm, unsigned long seed);

/** What a measurement adds to the deflection (smc synth --noise-mm,
 * --noise-ar, --spike-rate, --spike-mm, --seed).  Zero-initialised: no
 * noise, no spikes (seed 0: GSL's default seed of each generator).
 * - noise: e_0 = g_0, e_k = ar_rho e_{k-1} + sqrt(1 - ar_rho^2) g_k with
 *   g_k ~ N(0, noise_mm) drawn from GSL MT19937 seeded with seed, one draw
 *   per sample in order (none when noise_mm = 0): a stationary AR(1) whose
 *   marginal standard deviation is noise_mm and lag-1 autocorrelation
 *   ar_rho; ar_rho = 0 is white noise, the same numbers as
 *   smc_measured_write_rows.
 * - spikes: each sample independently (Bernoulli, probability spike_rate)
 *   gets +spike_mm or -spike_mm (sign 50:50) added on top of its noise,
 *   drawn from a second generator (GSL taus2 seeded with seed: one uniform
 *   per sample, one more for the sign of a spike), so spikes never change
 *   the noise of the same seed. */
typedef struct smc_noise {
    double noise_mm;   /* marginal standard deviation, mm, [0, 1e3] */
    double ar_rho;     /* lag-1 autocorrelation, [0, 1) */
    double spike_rate; /* probability that a sample is a spike, [0, 0.5] */
    double spike_mm;   /* spike size, mm, [0, 1e3] */
    unsigned long seed;
} smc_noise;

/** Check the fields of nz against the ranges above (SMC_ERANGE naming the
 * field and its range). */
int smc_noise_check(const smc_noise *nz, smc_error *err);

/** The n samples of noise (noise[k], mm) and of spikes (spike[k]: 0 or
 * +-spike_mm; spike may be NULL) of nz; *nspikes (may be NULL) counts the
 * spike samples. */
int smc_noise_series(const smc_noise *nz, size_t n, double *noise, double *spike, size_t *nspikes,
                     smc_error *err);

/** smc_measured_write_rows with the noise and spikes of nz: first a '#'
 * line for each option away from its default ("# noise_ar = RHO",
 * "# spike_rate = P", "# spike_mm = A" and "# spikes = COUNT", the number
 * of spike samples), then the header and the rows, where deflection_mm is
 * the model's + noise[k] (+ spike[k] at a spike sample).  With ar_rho = 0
 * and no spikes the output is byte for byte smc_measured_write_rows'. */
int smc_measured_write_rows_noise(FILE *f, const smc_trajectory *tr, int heat, const smc_noise *nz,
                                  smc_error *err);

/** Largest factor smc_measured_refine takes. */
#define SMC_REFINE_MAX 8

/** A finer truth than p (smc synth --truth-refine K): beam.elements,
 * section.sma_cells and section.smp_thickness_cells times k, solver.rtol
 * and solver.atol divided by 10^(k-1); k = 1 leaves p as it is.  k outside
 * [1, SMC_REFINE_MAX], or a refined value outside its registry range, is
 * SMC_ERANGE naming the key, the value and the range (p unchanged). */
int smc_measured_refine(smc_params *p, int k, smc_error *err);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
