/* Atomic output files, mkdir -p and the CSV table reader. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fixtures.h"
#include "smc/io.h"
#include "util/io_impl.h"
#include "util/internal.h"

static char dir[FX_DIR];
static void setup(void) { fx_mkdtemp(dir); }
static void teardown(void) { fx_rmtree(dir); }
TestSuite(io, .init = setup, .fini = teardown);

/* ---- atomic files ------------------------------------------------------ */

Test(io, atomic_commit_creates_the_file_and_leaves_no_temporary)
{
    char path[FX_PATH];
    smc_atomic_file *af;
    FILE *f;
    smc_error err = {0, ""};
    snprintf(path, sizeof path, "%s/out.csv", dir);
    cr_assert_eq(smc_atomic_open(path, &af, &f, &err), SMC_OK, "%s", err.msg);
    fputs("a,b\n1,2\n", f);
    cr_assert_not(fx_exists(path), "visible before commit");
    cr_assert_eq(smc_atomic_commit(af, &err), SMC_OK, "%s", err.msg);
    char *text = fx_slurp(path);
    cr_assert_str_eq(text, "a,b\n1,2\n");
    free(text);
    cr_assert_eq(fx_count(dir, ""), 1, "temporary file left behind");
}

Test(io, atomic_abort_leaves_nothing)
{
    char path[FX_PATH];
    smc_atomic_file *af;
    FILE *f;
    smc_error err = {0, ""};
    snprintf(path, sizeof path, "%s/out.csv", dir);
    cr_assert_eq(smc_atomic_open(path, &af, &f, &err), SMC_OK, "%s", err.msg);
    fputs("partial", f);
    smc_atomic_abort(af);
    cr_assert_eq(fx_count(dir, ""), 0);
    smc_atomic_abort(NULL);
}

Test(io, atomic_commit_replaces_an_existing_file_whole)
{
    char path[FX_PATH];
    smc_atomic_file *af;
    FILE *f;
    smc_error err = {0, ""};
    cr_assert_eq(fx_write(dir, "out.csv", "old content that is longer\n", path), 0);
    cr_assert_eq(smc_atomic_open(path, &af, &f, &err), SMC_OK, "%s", err.msg);
    fputs("new\n", f);
    char *text = fx_slurp(path);
    cr_assert_str_eq(text, "old content that is longer\n", "replaced before commit");
    free(text);
    cr_assert_eq(smc_atomic_commit(af, &err), SMC_OK, "%s", err.msg);
    text = fx_slurp(path);
    cr_assert_str_eq(text, "new\n");
    free(text);
}

Test(io, aborted_replacement_keeps_the_old_file)
{
    char path[FX_PATH];
    smc_atomic_file *af;
    FILE *f;
    smc_error err = {0, ""};
    cr_assert_eq(fx_write(dir, "out.csv", "old\n", path), 0);
    cr_assert_eq(smc_atomic_open(path, &af, &f, &err), SMC_OK, "%s", err.msg);
    fputs("new\n", f);
    smc_atomic_abort(af);
    char *text = fx_slurp(path);
    cr_assert_str_eq(text, "old\n");
    free(text);
    cr_assert_eq(fx_count(dir, ""), 1);
}

Test(io, atomic_open_in_a_missing_directory_is_an_io_error_naming_the_path)
{
    char path[FX_PATH];
    smc_atomic_file *af;
    FILE *f;
    smc_error err = {0, ""};
    snprintf(path, sizeof path, "%s/missing/out.csv", dir);
    cr_assert_eq(smc_atomic_open(path, &af, &f, &err), SMC_EIO);
    cr_assert_null(af);
    cr_assert(strstr(err.msg, "missing/out.csv"), "%s", err.msg);
}

/* ---- directories ------------------------------------------------------- */

Test(io, mkdir_p_creates_nested_directories_and_accepts_existing_ones)
{
    char path[FX_PATH];
    smc_error err = {0, ""};
    struct stat st;
    snprintf(path, sizeof path, "%s/a/b//c/", dir);
    cr_assert_eq(smc_mkdir_p(path, &err), SMC_OK, "%s", err.msg);
    snprintf(path, sizeof path, "%s/a/b/c", dir);
    cr_assert(stat(path, &st) == 0 && S_ISDIR(st.st_mode));
    cr_assert_eq(smc_mkdir_p(path, &err), SMC_OK, "%s", err.msg);
}

Test(io, mkdir_p_through_a_file_fails_naming_it)
{
    char path[FX_PATH];
    smc_error err = {0, ""};
    cr_assert_eq(fx_write(dir, "plain", "x", path), 0);
    snprintf(path, sizeof path, "%s/plain/sub", dir);
    cr_assert_eq(smc_mkdir_p(path, &err), SMC_EIO);
    cr_assert(strstr(err.msg, "plain"), "%s", err.msg);
}

/* ---- CSV --------------------------------------------------------------- */

static const char *const need[] = {"time_s", "temperature_C"};

static int read_csv(const char *text, smc_table **t, smc_error *err)
{
    char path[FX_PATH];
    cr_assert_eq(fx_write(dir, "t.csv", text, path), 0);
    return smc_csv_read(path, need, 2, t, err);
}

static void expect_csv_fails(const char *text, const char *frag1, const char *frag2)
{
    smc_table *t = (smc_table *)1;
    smc_error err = {0, ""};
    cr_assert_eq(read_csv(text, &t, &err), SMC_EPARSE, "%s", err.msg);
    cr_assert_null(t);
    cr_assert(strstr(err.msg, frag1), "missing '%s' in: %s", frag1, err.msg);
    cr_assert(strstr(err.msg, frag2), "missing '%s' in: %s", frag2, err.msg);
}

Test(io, csv_columns_come_by_name_skipping_comments_and_blank_lines)
{
    smc_table *t;
    smc_error err = {0, ""};
    cr_assert_eq(read_csv("# drive\ntemperature_C, time_s ,\"extra\"\r\n26,0,1\r\n\n# mid\n100, 60 ,2\n", &t, &err),
                 SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_table_rows(t), 2);
    cr_assert_eq(smc_table_ncols(t), 3);
    cr_assert_str_eq(smc_table_col_name(t, 2), "extra");
    cr_assert_null(smc_table_col_name(t, 3));
    const double *time = smc_table_col(t, "time_s"), *temp = smc_table_col(t, "temperature_C");
    cr_assert(time && temp);
    cr_assert_float_eq(time[1], 60.0, 0.0);
    cr_assert_float_eq(temp[0], 26.0, 0.0);
    cr_assert_null(smc_table_col(t, "nope"));
    smc_table_free(t);
}

Test(io, csv_many_rows_grow_the_table)
{
    char *text = malloc(200000);
    size_t used = (size_t)sprintf(text, "time_s,temperature_C\n");
    for (int i = 0; i < 5000; i++)
        used += (size_t)sprintf(text + used, "%d,%g\n", i, 26 + 0.01 * i);
    smc_table *t;
    smc_error err = {0, ""};
    cr_assert_eq(read_csv(text, &t, &err), SMC_OK, "%s", err.msg);
    free(text);
    cr_assert_eq(smc_table_rows(t), 5000);
    cr_assert_float_eq(smc_table_col(t, "time_s")[4999], 4999.0, 0.0);
    smc_table_free(t);
}

Test(io, csv_non_numeric_cell_names_file_line_and_column)
{
    expect_csv_fails("time_s,temperature_C\n0,26\n# c\n1,hot\n", "t.csv:4:", "column 'temperature_C' (column 2): 'hot' is not a number");
}

Test(io, csv_nan_cell_is_rejected)
{
    expect_csv_fails("time_s,temperature_C\n0,nan\n", "t.csv:2:", "'nan' is not a finite number");
}

Test(io, csv_empty_cell_is_rejected)
{
    expect_csv_fails("time_s,temperature_C\n0,\n", "t.csv:2:", "column 'temperature_C'");
}

Test(io, csv_missing_required_column_is_named)
{
    expect_csv_fails("time_s,temp_C\n0,26\n", "t.csv:1: missing column 'temperature_C'", "header: time_s,temp_C");
}

Test(io, csv_row_with_wrong_field_count_is_rejected)
{
    expect_csv_fails("time_s,temperature_C\n0,26,5\n", "t.csv:2:", "3 fields, the header has 2");
}

Test(io, csv_duplicate_header_name_is_rejected)
{
    expect_csv_fails("time_s,time_s\n0,26\n", "t.csv:1:", "'time_s' appears twice");
}

Test(io, csv_without_data_rows_is_rejected)
{
    expect_csv_fails("# only a header\ntime_s,temperature_C\n", "t.csv", "no data rows");
}

Test(io, csv_missing_file_is_an_io_error)
{
    smc_table *t;
    smc_error err = {0, ""};
    cr_assert_eq(smc_csv_read("no/such.csv", need, 2, &t, &err), SMC_EIO);
    cr_assert(strstr(err.msg, "no/such.csv"), "%s", err.msg);
}

/* ---- allocation helpers (util/internal.h) -------------------------------- */

/* The library's one out-of-memory message: a failed allocation names what it
 * was for and its size, and leaves the caller's pointer as documented. */
Test(io, allocation_failure_writes_the_one_out_of_memory_message)
{
    smc_error err = {0, ""};
    double *p = (double *)&err, *q = NULL;
    cr_assert_eq(smc_alloc(&p, SIZE_MAX / 4, sizeof *p, &err, "section"), SMC_ENOMEM);
    cr_assert_null(p);
    cr_assert_eq(err.code, SMC_ENOMEM);
    cr_assert(!strncmp(err.msg, "section: out of memory (", 24), "%s", err.msg);
    cr_assert_eq(smc_alloc(&q, 3, sizeof *q, &err, "x"), SMC_OK);
    cr_assert(q[0] == 0 && q[2] == 0, "smc_alloc zeroes");
    double *keep = q;
    cr_assert_eq(smc_realloc(&q, SIZE_MAX / 2, sizeof *q, &err, "grow"), SMC_ENOMEM, "n * size overflows");
    cr_assert_eq(q, keep, "a failed realloc leaves the pointer");
    cr_assert(strstr(err.msg, "grow: out of memory"), "%s", err.msg);
    cr_assert_eq(smc_realloc(&q, 1000, sizeof *q, NULL, "grow"), SMC_OK, "err may be NULL");
    q[999] = 1;
    free(q);
    char *s = NULL;
    cr_assert_eq(smc_strdup(&s, "abc", NULL, "copy"), SMC_OK);
    cr_assert_str_eq(s, "abc");
    free(s);
    cr_assert_eq(smc_alloc(&q, 0, sizeof *q, NULL, "empty"), SMC_OK, "n == 0 is not a failure");
    free(q);
}
