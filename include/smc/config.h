/* Advanced tier: configuration files, INI (inih) -> smc_params through the
 * registry, and --set assignments.
 *
 * A config file has one [section] per registry section and one "key = value"
 * line per key; ';' or '#' start a comment line, " ;" an inline comment.
 * Every error names where it happened (FILE:LINE, or "--set k=v"), the
 * section and key, the offending text and the allowed range; an unknown
 * section or key comes with the nearest registry name ("did you mean ...?"). */
#ifndef SMC_CONFIG_H
#define SMC_CONFIG_H

#include <stdio.h>
#include "smc/common.h"
#include "smc/params.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

/** smc_params_default, then every key of the file at path, then
 * smc_params_validate.  A relative protocol.table_file is resolved against
 * the config file's directory and stored as an absolute path. */
int smc_config_load(const char *path, smc_params *p, smc_error *err);

/** The same from INI text in memory (messages say "<string>:LINE"; a
 * relative protocol.table_file resolves against the working directory). */
int smc_config_load_string(const char *text, smc_params *p, smc_error *err);

/** Apply one command-line assignment "section.key=value" (no validation of the
 * whole set: call smc_config_finish after the last one). */
int smc_config_apply_set(smc_params *p, const char *assignment, smc_error *err);

/** smc_config_apply_set for each of a space-separated list of assignments
 * ("sma.wire_count=2 smp.Tg_C=50"), in order; stops at the first error. */
int smc_config_apply_sets(smc_params *p, const char *list, smc_error *err);

/** Cross-parameter consistency of the final set (smc_params_validate). */
int smc_config_finish(const smc_params *p, smc_error *err);

/** Write every registry key, grouped by section, each preceded by a
 * "; unit, doc" comment.  smc_config_load reads it back to the same p. */
int smc_config_write(const smc_params *p, FILE *f, smc_error *err);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
