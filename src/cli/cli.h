/* Helpers shared by the smc commands: argument parsing (--set, --out and
 * command options), config loading, output files, error printing and the
 * stderr logger.  Each returns an exit code of commands.h after printing
 * its own message, so a command can just return what they return. */
#ifndef SMC_CLI_CLI_H
#define SMC_CLI_CLI_H

#include <signal.h>
#include <stdio.h>
#include "smc/common.h"
#include "smc/io.h"
#include "util/io_impl.h"
#include "smc/params.h"
#include "smc/sweep.h"
#include "studies/warn.h"
#include "cli/exit_code.h"

#define SMC_CLI_MAX_POS 8
#define SMC_CLI_MAX_SETS 256
#define SMC_CLI_MAX_LINE 1024 /* words of a command line */

/* Which of the common options a command accepts. */
enum { SMC_CLI_SET = 1, SMC_CLI_OUT = 2, SMC_CLI_STRICT = 4 /* --strict */ };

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
    int strict;                         /* --strict: physical-limit warnings are errors */
    const char *line[SMC_CLI_MAX_LINE]; /* the command line: "smc", the command, its arguments */
    int nline;
    char cwd[SMC_PATH_LEN];             /* the working directory ("" if unknown) */
} smc_cli_args;

/* Parse argv[1..argc-1] (argv[0] is the command).  Options take "--opt v" or
 * "--opt=v"; "--" ends the options. */
int smc_cli_parse(int argc, char **argv, unsigned common, const smc_cli_opt *opts,
                  size_t nopts, smc_cli_args *a);

/* "smc CMD: message" + a pointer to the command's help; SMC_EXIT_USAGE. */
int smc_cli_usage(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* "smc CMD: err->msg"; returns exit_code. */
int smc_cli_fail(const char *cmd, const smc_error *err, int exit_code);

/* smc_cli_exit_code: the exit code for a library status (cli/exit_code.h). */

/* Load config, apply every --set of a, validate the result. */
int smc_cli_load(const smc_cli_args *a, const char *config, smc_params *p);

/* Print w's warnings not printed yet ("smc CMD: warning: ..."); under
 * --strict any warning so far is an error: a message counting them, and
 * exit_code (else SMC_EXIT_OK). */
int smc_cli_warnings(const smc_cli_args *a, smc_warnings *w, int exit_code);

/* The input warnings of p (smc_warn_params) added to w and printed; under
 * --strict they are a config error (exit 2). */
int smc_cli_check_inputs(const smc_cli_args *a, const smc_params *p, smc_warnings *w);

/* How the outputs of a were made, for their JSON files (points into a). */
smc_trace smc_cli_trace(const smc_cli_args *a);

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

/* ---- config.ini: the effective configuration of an output folder ---- */

/* The text of config.ini (malloc'd into *text): comment lines naming the
 * command, config (the file p came from) with a's --set overrides and note
 * (may be NULL), then every registry key of p, so that it loads alone to p.
 * Made before a long run so that a set INI cannot carry fails first. */
int smc_cli_config_text(const smc_cli_args *a, const char *config, const char *note,
                        const smc_params *p, char **text);

/* DIR/config.ini holding text, written and synced but not committed (o):
 * smc_cli_out_close commits it after the folder's other outputs, or
 * discards it. */
int smc_cli_config_open(const char *cmd, const char *dir, const char *text, smc_cli_out *o);

/* smc_cli_config_text and smc_cli_config_open, committed at once: for a
 * command whose other outputs are written already. */
int smc_cli_config_save(const smc_cli_args *a, const char *config, const char *note, const char *dir,
                        const smc_params *p);

/* ---- progress on stderr (src/cli/progress.c) ---- */

/* On a terminal one line rewritten in place (\r) at most every 0.2 s; off a
 * terminal (logs, nohup) a plain line every period_s: $SMC_PROGRESS_PERIOD_S,
 * default 10 s, 0 for none. */
typedef struct smc_cli_progress {
    const char *cmd;
    int tty;
    double period_s;
    double start_s, last_s; /* monotonic clock: start, last line */
    int open;               /* a terminal line not yet ended */
} smc_cli_progress;

/* Start the clock; a bad $SMC_PROGRESS_PERIOD_S is a usage error. */
int smc_cli_progress_init(smc_cli_progress *pg, const char *cmd);

/* "smc CMD: WHAT, PCT %, elapsed E s, ETA R s" when due; frac done in
 * [0, 1]; eta_s < 0: estimated from frac and the elapsed time. */
void smc_cli_progress_show(smc_cli_progress *pg, double frac, double eta_s, const char *what);

/* End a terminal line left open (before an error message or the results). */
void smc_cli_progress_end(smc_cli_progress *pg);

/* smc_logger writing "smc CMD: warning: msg" to stderr (user: the command name). */
void smc_cli_log(void *user, int level, const char *msg);
smc_logger smc_cli_logger(const char *cmd, int level);

/* Render DIR/NAME.png from plots/NAME.gp (gnuplot, with dir and out set and
 * the extra assignments vars, e.g. "xcols='a'"), atomically.  A failure is a
 * warning naming its cause: gnuplot missing, or the script and gnuplot's
 * error message. */
void smc_cli_plot(const char *cmd, const char *dir, const char *name, const char *vars);

/* ---- SIGINT and SIGTERM (src/cli/interrupt.c) ---- */

/* Catch SIGINT and SIGTERM with handler (sigaction, once: a second signal
 * ends the program at once); NULL: set the flag smc_cli_interrupted()
 * points to, for a library cancel flag. */
int smc_cli_catch_interrupts(const char *cmd, void (*handler)(int));
const volatile sig_atomic_t *smc_cli_interrupted(void);

/* ---- ranking a sweep.csv (src/cli/best.c) ---- */

/* The --best, --where and --top options of smc sweep and smc best. */
#define SMC_CLI_BEST_OPTS(best, where, top) {"--best", 1, &(best)}, {"--where", 1, &(where)}, {"--top", 1, &(top)}

/* Fill o from the option texts (top: NULL or a count). */
int smc_cli_best_opts(const char *cmd, const char *best, const char *where, const char *top,
                      smc_sweep_best_opts *o);

/* The header and best rows of the sweep.csv at path on stdout, a count on
 * stderr. */
int smc_cli_best_print(const char *cmd, const char *path, const smc_sweep_best_opts *o);

#endif
