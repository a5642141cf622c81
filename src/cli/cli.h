/* Helpers shared by the smc commands: argument parsing (--set, --out and
 * command options), config loading, output files, error printing and the
 * stderr logger.  Each returns an exit code of commands.h after printing
 * its own message, so a command can just return what they return. */
#ifndef SMC_CLI_CLI_H
#define SMC_CLI_CLI_H

#include <stdio.h>
#include "smc/common.h"
#include "smc/io.h"
#include "smc/params.h"

#define SMC_CLI_MAX_POS 8
#define SMC_CLI_MAX_SETS 256

/* Which of the common options a command accepts. */
enum { SMC_CLI_SET = 1, SMC_CLI_OUT = 2 };

/* A command-specific option. */
typedef struct smc_cli_opt {
    const char *name;   /* "--stress-MPa" */
    int has_value;      /* 0: a flag */
    const char **value; /* receives the value ("on" for a flag); last one wins */
} smc_cli_opt;

typedef struct smc_cli_args {
    const char *cmd;                    /* command name, for messages */
    const char *pos[SMC_CLI_MAX_POS];   /* positional arguments, in order */
    int npos;
    const char *sets[SMC_CLI_MAX_SETS]; /* --set assignments, in order */
    int nsets;
    const char *out;                    /* --out, NULL if not given */
} smc_cli_args;

/* Parse argv[1..argc-1] (argv[0] is the command).  Options take "--opt v" or
 * "--opt=v"; "--" ends the options. */
int smc_cli_parse(int argc, char **argv, unsigned common, const smc_cli_opt *opts,
                  size_t nopts, smc_cli_args *a);

/* "smc CMD: message" + a pointer to the command's help; SMC_EXIT_USAGE. */
int smc_cli_usage(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* "smc CMD: err->msg"; returns exit_code. */
int smc_cli_fail(const char *cmd, const smc_error *err, int exit_code);

/* Exit code for a library status (io -> 3, config/data -> 2, others -> 1). */
int smc_cli_exit_code(int status);

/* Load config, apply every --set of a, validate the result. */
int smc_cli_load(const smc_cli_args *a, const char *config, smc_params *p);

/* Parse option opt's text as a finite number in [lo, hi]. */
int smc_cli_number(const char *cmd, const char *opt, const char *text, double lo, double hi,
                   double *v);

/* An output: an atomic file, or stdout when no path was given. */
typedef struct smc_cli_out {
    const char *path; /* NULL: stdout */
    smc_atomic_file *af;
    FILE *fp;
} smc_cli_out;

/* Open path (creating its directory) or stdout. */
int smc_cli_out_open(const char *cmd, const char *path, smc_cli_out *o);

/* ok: commit (or flush stdout); otherwise discard.  Returns the exit code. */
int smc_cli_out_close(const char *cmd, smc_cli_out *o, int ok);

/* smc_logger writing "smc CMD: warning: msg" to stderr (user: the command name). */
void smc_cli_log(void *user, int level, const char *msg);
smc_logger smc_cli_logger(const char *cmd, int level);

/* Render DIR/NAME.png from plots/NAME.gp (gnuplot, with dir and out set and
 * the extra assignments vars, e.g. "xcols='a'"), atomically.  A failure is a
 * warning naming its cause: gnuplot missing, or the script and gnuplot's
 * error message. */
void smc_cli_plot(const char *cmd, const char *dir, const char *name, const char *vars);

#endif
