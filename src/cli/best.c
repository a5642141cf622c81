/* smc best SWEEP.csv [--best [-]COLUMN] [--where EXPR] [--top N]: the best
 * rows of a sweep.csv (also smc sweep ... --best at the end of a sweep). */
#include <stdio.h>

#include "cli.h"
#include "commands.h"

int smc_cli_best_opts(const char *cmd, const char *best, const char *where, const char *top,
                      smc_sweep_best_opts *o)
{
    double n = 5;
    int ex = top ? smc_cli_number(cmd, "--top", top, 1, 1e6, &n) : SMC_EXIT_OK;
    if (!ex && (double)(size_t)n != n)
        ex = smc_cli_usage(cmd, "--top %s is not a whole number", top);
    *o = smc_sweep_best_opts_default();
    o->best = best;
    o->where = where;
    o->top = (size_t)n;
    return ex;
}

int smc_cli_best_print(const char *cmd, const char *path, const smc_sweep_best_opts *o)
{
    smc_error err = {0, ""};
    smc_sweep_best_stats st;
    int rc = smc_sweep_best(path, o, stdout, &st, &err);
    if (rc)
        return smc_cli_fail(cmd, &err, smc_cli_exit_code(rc));
    fprintf(stderr, "smc %s: %zu of %zu rows shown: %zu of status ok, %zu of them %s%s%s", cmd, st.shown, st.rows,
            st.ok, st.matched, o->where && *o->where ? "with " : "without a --where", o->where ? o->where : "",
            o->best && *o->best ? ", ranked by " : ", in point order\n");
    if (o->best && *o->best)
        fprintf(stderr, "%s (%s)\n", o->best + (o->best[0] == '-'), o->best[0] == '-' ? "ascending" : "descending");
    return fflush(stdout) ? SMC_EXIT_IO : SMC_EXIT_OK;
}

int smc_cmd_best(int argc, char **argv)
{
    smc_cli_args a;
    const char *best = NULL, *where = NULL, *top = NULL;
    const smc_cli_opt opts[] = {SMC_CLI_BEST_OPTS(best, where, top)};
    smc_sweep_best_opts o;
    int ex = smc_cli_parse(argc, argv, 0, opts, 3, &a);
    if (ex)
        return ex;
    if (a.npos != 1)
        return smc_cli_usage("best", "expected one sweep.csv, got %d arguments", a.npos);
    if (!best && !where)
        return smc_cli_usage("best", "give --best COLUMN, --where EXPR or both");
    if ((ex = smc_cli_best_opts("best", best, where, top, &o)))
        return ex;
    return smc_cli_best_print("best", a.pos[0], &o);
}
