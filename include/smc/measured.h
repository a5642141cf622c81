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

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
