/* Advanced tier: numeric CSV tables, the reader behind the drive tables,
 * the characterisation data and the measured runs (the atomic output files,
 * JSON writers and the other file helpers of smc's commands are private:
 * src/util/io_impl.h). */
#ifndef SMC_IO_H
#define SMC_IO_H

#include <stddef.h>
#include <stdio.h>
#include "smc/common.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

/** A numeric table read from CSV: columns by header name. */
typedef struct smc_table smc_table;

/** Read a comma-separated file with a header line.  Blank lines and lines
 * starting with '#' are skipped; every cell must be a finite number; each
 * name of required_cols (ncols of them) must be in the header.  Errors name
 * the file, the line and the column. */
int smc_csv_read(const char *path, const char *const *required_cols, size_t ncols,
                 smc_table **out, smc_error *err);

/** Free a table from smc_csv_read with its columns (NULL is a no-op). */
void smc_table_free(smc_table *t);

/** The column called name (rows values), or NULL if the header has none. */
const double *smc_table_col(const smc_table *t, const char *name);

/** Number of data rows (the length of every column). */
size_t smc_table_rows(const smc_table *t);
/** Number of columns in the header. */
size_t smc_table_ncols(const smc_table *t);
/** Header name of column i (NULL if out of range). */
const char *smc_table_col_name(const smc_table *t, size_t i);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
