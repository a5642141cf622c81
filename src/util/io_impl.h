/* Private (util): file helpers of the library's writers and smc's commands.
 *
 * Outputs are written to a temporary file in the destination's directory and
 * renamed over the destination on commit, so a reader never sees a partial
 * file and a failed run leaves nothing behind.  Also: mkdir -p, the source
 * lines of a table's rows (for messages), white-space trimming and the JSON
 * writers of the result files. */
#ifndef SMC_IO_IMPL_H
#define SMC_IO_IMPL_H

#include <stddef.h>
#include <stdio.h>
#include "smc/common.h"
#include "smc/io.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct smc_atomic_file smc_atomic_file;

/** Create "path.tmp.PID.XXXXXX" (mode 0644) and return it open for writing in *fp.
 * The directory of path must exist. */
int smc_atomic_open(const char *path, smc_atomic_file **af, FILE **fp, smc_error *err);

/** Flush, fsync, close and rename the temporary file over path; frees af
 * (also on failure, when the temporary file is removed). */
int smc_atomic_commit(smc_atomic_file *af, smc_error *err);

/** Close and remove the temporary file; frees af.  NULL is a no-op. */
void smc_atomic_abort(smc_atomic_file *af);
/** Flush and sync the temporary file without renaming it (to finish a set of
 * files before committing any of them). */
int smc_atomic_sync(smc_atomic_file *af, smc_error *err);

/** mkdir -p: create dir and its missing parents (mode 0777 & ~umask). */
int smc_mkdir_p(const char *dir, smc_error *err);

/** Line of the file that data row `row` came from (0 if out of range; comment
 * and blank lines count, so messages can cite them). */
int smc_table_line(const smc_table *t, size_t row);
/** Line of the file that holds the header (counted as for smc_table_line). */
int smc_table_header_line(const smc_table *t);

/** s without leading and trailing white space (in place; returns the start). */
char *smc_trim(char *s);

/** A JSON string literal of s (quotes and backslashes escaped, control
 * characters as \n, \t or \u00XX; NULL is ""). */
void smc_json_string(FILE *f, const char *s);
/** A JSON array of the n strings v (smc_json_string each), on one line. */
void smc_json_string_array(FILE *f, const char *const *v, size_t n);

/** How a result was made, as its JSON files record it: the command line
 * (program name first), the --set overrides in order, and the working
 * directory relative paths of the command line start from. */
typedef struct smc_trace {
    const char *const *argv;
    size_t argc;
    const char *const *sets;
    size_t nsets;
    const char *cwd;
} smc_trace;
/** The members "command_line" and "overrides" (string arrays) and
 * "working_directory" of a JSON object: a comma ending the member before
 * them, then each on its own line, indented by two spaces. */
void smc_json_trace(FILE *f, const smc_trace *t);
/** A number with 10 significant digits, or null when it is not finite. */
void smc_json_number(FILE *f, double v);
/** The same with `digits` significant digits. */
void smc_json_number_g(FILE *f, double v, int digits);

/** One numeric member of a JSON object. */
typedef struct smc_json_num {
    const char *key;
    double v;
} smc_json_num;
/** The n members `SEP"KEY": NUMBER` (smc_json_number_g with `digits`), each
 * after the text sep (e.g. ",\n  "). */
void smc_json_numbers(FILE *f, const char *sep, const smc_json_num *m, size_t n, int digits);

#ifdef __cplusplus
}
#endif

#endif
