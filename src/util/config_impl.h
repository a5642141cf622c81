/* Private (util): the config reader's pieces the library and smc's commands
 * share -- layering a file on top of a set without validating it, and the
 * near-miss matching behind every "did you mean ...?" (keys, enum values,
 * sweep columns). */
#ifndef SMC_CONFIG_IMPL_H
#define SMC_CONFIG_IMPL_H

#include <stddef.h>
#include "smc/config.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Apply the keys of the file at path on top of p, without validating the set
 * (for layering files or --set before smc_config_finish). */
int smc_config_read(const char *path, smc_params *p, smc_error *err);

/** Optimal-string-alignment (Damerau-Levenshtein) distance, ASCII
 * case-insensitive; strings longer than 63 characters compare by their first
 * 63. */
int smc_config_distance(const char *a, const char *b);

/** Index of the candidate nearest to word when it is close enough to be a
 * likely typo (distance <= 3 and less than the word's length, or a
 * case-only difference), else -1. */
int smc_config_nearest(const char *word, const char *const *cands, size_t n);

#ifdef __cplusplus
}
#endif

#endif
