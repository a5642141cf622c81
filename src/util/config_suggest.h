/* Private: the config loader's near-miss suggestion for a "section.key" name,
 * shared with the embedding API (api.c), whose keys come as one string. */
#ifndef SMC_CONFIG_SUGGEST_H
#define SMC_CONFIG_SUGGEST_H

#include <stddef.h>

#include "util/internal.h"

/* "; did you mean 'sma.Ms_C'?" for the registry key nearest to name
 * ("section.key", or a bare key), "" when none is close (as the config
 * loader suggests for its unknown keys). */
SMC_INTERNAL void smc_config_suggest_name(const char *name, char *buf, size_t len);

#endif
