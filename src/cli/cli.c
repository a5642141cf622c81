/* Helpers shared by the smc commands. */
#include "cli.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "commands.h"
#include "smc/config.h"
#include "util/config_impl.h"
#include "util/io_impl.h"
#include "studies/warn.h"
#include "util/internal.h"

int smc_cli_usage(const char *cmd, const char *fmt, ...)
{
    va_list ap;
    fprintf(stderr, "smc %s: ", cmd);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, "\nTry 'smc help %s'.\n", cmd);
    return SMC_EXIT_USAGE;
}

int smc_cli_fail(const char *cmd, const smc_error *err, int exit_code)
{
    fprintf(stderr, "smc %s: %s\n", cmd, err->msg);
    return exit_code;
}

/* ---- arguments --------------------------------------------------------- */

static int unknown_option(const char *cmd, const char *arg, unsigned common,
                          const smc_cli_opt *opts, size_t nopts)
{
    const char *names[SMC_CLI_MAX_POS + 16];
    size_t n = 0;
    for (size_t i = 0; i < nopts && n < sizeof names / sizeof names[0] - 4; i++)
        names[n++] = opts[i].name;
    if (common & SMC_CLI_SET)
        names[n++] = "--set";
    if (common & SMC_CLI_OUT)
        names[n++] = "--out";
    if (common & SMC_CLI_STRICT)
        names[n++] = "--strict";
    names[n++] = "--help";
    char word[64];
    snprintf(word, sizeof word, "%.*s", (int)strcspn(arg, "="), arg);
    int i = smc_config_nearest(word, names, n);
    if (i >= 0)
        return smc_cli_usage(cmd, "unknown option '%s'; did you mean '%s'?", word, names[i]);
    return smc_cli_usage(cmd, "unknown option '%s'", word);
}

/* The option arg names (exactly, or as "name=value"), or NULL. */
static const char *match(const char *arg, const char *name)
{
    size_t l = strlen(name);
    if (strncmp(arg, name, l))
        return NULL;
    return arg[l] == '\0' ? arg + l : arg[l] == '=' ? arg + l + 1 : NULL;
}

/* Value of option name at argv[*i] (inline after '=' or the next argument). */
static int take_value(int argc, char **argv, int *i, const char *name, const char *cmd,
                      const char **value)
{
    const char *v = match(argv[*i], name);
    if (*v) {
        *value = v;
        return SMC_EXIT_OK;
    }
    if (argv[*i][strlen(name)] == '=') /* "--opt=" */
        return smc_cli_usage(cmd, "%s needs a value", name);
    if (*i + 1 >= argc)
        return smc_cli_usage(cmd, "%s needs a value", name);
    *value = argv[++*i];
    return SMC_EXIT_OK;
}

static int parse_option(int argc, char **argv, int *i, unsigned common, const smc_cli_opt *opts,
                        size_t nopts, smc_cli_args *a)
{
    const char *arg = argv[*i];
    if ((common & SMC_CLI_SET) && match(arg, "--set")) {
        if (a->nsets == SMC_CLI_MAX_SETS)
            return smc_cli_usage(a->cmd, "more than %d --set options", SMC_CLI_MAX_SETS);
        return take_value(argc, argv, i, "--set", a->cmd, &a->sets[a->nsets++]);
    }
    if ((common & SMC_CLI_OUT) && match(arg, "--out"))
        return take_value(argc, argv, i, "--out", a->cmd, &a->out);
    if ((common & SMC_CLI_STRICT) && !strcmp(arg, "--strict")) {
        a->strict = 1;
        return SMC_EXIT_OK;
    }
    for (size_t k = 0; k < nopts; k++) {
        const char *m = match(arg, opts[k].name);
        if (!m)
            continue;
        if (opts[k].has_value)
            return take_value(argc, argv, i, opts[k].name, a->cmd, opts[k].value);
        if (*m || arg[strlen(opts[k].name)] == '=')
            return smc_cli_usage(a->cmd, "%s takes no value", opts[k].name);
        *opts[k].value = "on";
        return SMC_EXIT_OK;
    }
    return unknown_option(a->cmd, arg, common, opts, nopts);
}

int smc_cli_parse(int argc, char **argv, unsigned common, const smc_cli_opt *opts,
                  size_t nopts, smc_cli_args *a)
{
    int only_pos = 0;
    memset(a, 0, sizeof *a);
    a->cmd = argv[0];
    if (argc >= SMC_CLI_MAX_LINE)
        return smc_cli_usage(a->cmd, "more than %d arguments", SMC_CLI_MAX_LINE - 2);
    a->line[a->nline++] = "smc";
    for (int i = 0; i < argc; i++)
        a->line[a->nline++] = argv[i];
    if (!getcwd(a->cwd, sizeof a->cwd))
        a->cwd[0] = '\0';
    for (int i = 1; i < argc; i++) {
        int rc = SMC_EXIT_OK;
        if (!only_pos && !strcmp(argv[i], "--"))
            only_pos = 1;
        else if (!only_pos && argv[i][0] == '-' && argv[i][1])
            rc = parse_option(argc, argv, &i, common, opts, nopts, a);
        else if (a->npos == SMC_CLI_MAX_POS)
            rc = smc_cli_usage(a->cmd, "too many arguments");
        else
            a->pos[a->npos++] = argv[i];
        if (rc)
            return rc;
    }
    return SMC_EXIT_OK;
}

int smc_cli_number(const char *cmd, const char *opt, const char *text, double lo, double hi,
                   double *v)
{
    char *end;
    *v = strtod(text, &end);
    if (end == text || *end || !isfinite(*v))
        return smc_cli_usage(cmd, "%s '%s' is not a number; allowed: [%g, %g]", opt, text, lo, hi);
    if (*v < lo || *v > hi)
        return smc_cli_usage(cmd, "%s %s is out of range; allowed: [%g, %g]", opt, text, lo, hi);
    return SMC_EXIT_OK;
}

/* ---- parameters -------------------------------------------------------- */

int smc_cli_load(const smc_cli_args *a, const char *config, smc_params *p)
{
    smc_error err = {0, ""};
    int rc = smc_config_load(config, p, &err);
    for (int i = 0; rc == SMC_OK && i < a->nsets; i++)
        rc = smc_config_apply_set(p, a->sets[i], &err);
    if (rc == SMC_OK && a->nsets && smc_config_finish(p, &err) != SMC_OK) {
        /* the file alone was valid: blame the --set options */
        smc_error e = err;
        rc = smc_error_set(&err, e.code, "%s with --set: %s", config, e.msg);
    }
    return rc == SMC_OK ? SMC_EXIT_OK : smc_cli_fail(a->cmd, &err, smc_cli_exit_code(rc));
}

int smc_cli_warnings(const smc_cli_args *a, smc_warnings *w, int exit_code)
{
    smc_logger lg = smc_cli_logger(a->cmd, SMC_LOG_WARN);
    smc_warnings_log(w, &lg);
    int n = smc_warnings_count(w);
    if (!a->strict || !n)
        return SMC_EXIT_OK;
    fprintf(stderr, "smc %s: --strict: %d physical-limit warning%s, an error: nothing written\n", a->cmd, n,
            n == 1 ? "" : "s");
    return exit_code;
}

int smc_cli_check_inputs(const smc_cli_args *a, const smc_params *p, smc_warnings *w)
{
    smc_warn_params(p, w);
    return smc_cli_warnings(a, w, SMC_EXIT_USAGE);
}

smc_trace smc_cli_trace(const smc_cli_args *a)
{
    smc_trace t = {a->line, (size_t)a->nline, a->sets, (size_t)a->nsets, a->cwd};
    return t;
}

/* ---- config.ini -------------------------------------------------------- */

/* "; " + s on one comment line (a control character would end it: '?'). */
static void comment(FILE *f, const char *s)
{
    fputs("; ", f);
    for (; *s; s++)
        fputc((unsigned char)*s < 0x20 ? '?' : *s, f);
    fputc('\n', f);
}

static void config_header(FILE *f, const smc_cli_args *a, const char *config, const char *note)
{
    char line[SMC_PATH_LEN + 128];
    snprintf(line, sizeof line, "written by smc %s (smc %s): the parameter set it ran, every registry key", a->cmd,
             SMC_VERSION);
    comment(f, line);
    snprintf(line, sizeof line, "from %s%s", config, a->nsets ? ", then these --set overrides:" : ", no --set overrides");
    comment(f, line);
    for (int i = 0; i < a->nsets; i++) {
        snprintf(line, sizeof line, "  --set %s", a->sets[i]);
        comment(f, line);
    }
    if (note)
        comment(f, note);
    fputc('\n', f);
}

/* The header and p's config text into *text (a library status; *text NULL
 * on failure). */
static int write_config_text(const smc_cli_args *a, const char *config, const char *note, const smc_params *p,
                             char **text, smc_error *err)
{
    size_t len = 0;
    *text = NULL;
    FILE *f = open_memstream(text, &len);
    int rc = SMC_OK, closed;
    SMC_TRY(smc_alloc_check(f, 1, sizeof *f, err, "config.ini"));
    config_header(f, a, config, note);
    rc = smc_config_write(p, f, err);
    closed = fclose(f) == 0;
    SMC_TRY(rc);
    SMC_TRY(smc_alloc_check(closed ? *text : NULL, 1, len, err, "config.ini"));
done:
    if (rc) {
        free(*text);
        *text = NULL;
    }
    return rc;
}

int smc_cli_config_text(const smc_cli_args *a, const char *config, const char *note,
                        const smc_params *p, char **text)
{
    smc_error err = {0, ""};
    int rc = write_config_text(a, config, note, p, text, &err);
    return rc ? smc_cli_fail(a->cmd, &err, smc_cli_exit_code(rc)) : SMC_EXIT_OK;
}

int smc_cli_config_open(const char *cmd, const char *dir, const char *text, smc_cli_out *o)
{
    char path[SMC_PATH_LEN + 32];
    snprintf(path, sizeof path, "%s/config.ini", dir);
    smc_error err = {0, ""};
    int ex = smc_cli_out_open(cmd, path, o);
    if (ex)
        return ex;
    fputs(text, o->fp);
    if (smc_atomic_sync(o->af, &err) == SMC_OK)
        return SMC_EXIT_OK;
    smc_atomic_abort(o->af);
    return smc_cli_fail(cmd, &err, SMC_EXIT_IO);
}

int smc_cli_config_save(const smc_cli_args *a, const char *config, const char *note, const char *dir,
                        const smc_params *p)
{
    char *text = NULL;
    smc_cli_out o;
    int ex = smc_cli_config_text(a, config, note, p, &text);
    if (!ex && !(ex = smc_cli_config_open(a->cmd, dir, text, &o)))
        ex = smc_cli_out_close(a->cmd, &o, 1);
    free(text);
    return ex;
}

/* ---- outputs ----------------------------------------------------------- */

int smc_cli_out_open(const char *cmd, const char *path, smc_cli_out *o)
{
    smc_error err = {0, ""};
    memset(o, 0, sizeof *o);
    o->path = path;
    if (!path) {
        o->fp = stdout;
        return SMC_EXIT_OK;
    }
    const char *slash = strrchr(path, '/');
    if (slash && slash != path) {
        char dir[SMC_PATH_LEN];
        snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
        if (smc_mkdir_p(dir, &err))
            return smc_cli_fail(cmd, &err, SMC_EXIT_IO);
    }
    if (smc_atomic_open(path, &o->af, &o->fp, &err))
        return smc_cli_fail(cmd, &err, SMC_EXIT_IO);
    return SMC_EXIT_OK;
}

int smc_cli_out_close(const char *cmd, smc_cli_out *o, int ok)
{
    smc_error err = {0, ""};
    if (!o->af) {
        if (ok && (fflush(stdout) != 0 || ferror(stdout))) {
            smc_error_set(&err, SMC_EIO, "cannot write to standard output");
            return smc_cli_fail(cmd, &err, SMC_EXIT_IO);
        }
        return SMC_EXIT_OK;
    }
    if (!ok) {
        smc_atomic_abort(o->af);
        return SMC_EXIT_OK;
    }
    if (smc_atomic_commit(o->af, &err))
        return smc_cli_fail(cmd, &err, SMC_EXIT_IO);
    return SMC_EXIT_OK;
}

/* ---- logging ----------------------------------------------------------- */

void smc_cli_log(void *user, int level, const char *msg)
{
    static const char *const names[] = {"error", "warning", "info", "debug"};
    const char *lv = level >= 0 && level <= SMC_LOG_DEBUG ? names[level] : "log";
    fprintf(stderr, "smc %s: %s: %s\n", user ? (const char *)user : "", lv, msg);
}

smc_logger smc_cli_logger(const char *cmd, int level)
{
    smc_logger lg = {smc_cli_log, (void *)cmd, level};
    return lg;
}

/* ---- plots ---------------------------------------------------------------- */

/* Where the plot scripts may be: $SMC_PLOTS_DIR alone, else relative to the
 * program, so that a tree moved whole still finds them: a checkout's plots/
 * beside build/ (ROOT/build/smc), then an installed PREFIX/share/smc/plots
 * (PREFIX/bin/smc).  Returns the number of directories (1 or 2). */
#define PLOT_DIRS 2
static int plots_dirs(char dirs[PLOT_DIRS][SMC_PATH_LEN])
{
    const char *env = getenv("SMC_PLOTS_DIR");
    if (env) {
        snprintf(dirs[0], SMC_PATH_LEN, "%s", env);
        return 1;
    }
    char root[SMC_PATH_LEN] = "";
    ssize_t n = readlink("/proc/self/exe", root, sizeof root - 1);
    root[n > 0 ? n : 0] = '\0';
    for (int up = 0; up < 2; up++) { /* ROOT/bin/smc -> ROOT */
        char *slash = strrchr(root, '/');
        if (slash)
            *slash = '\0';
    }
    snprintf(dirs[0], SMC_PATH_LEN, "%.400s/plots", root);
    snprintf(dirs[1], SMC_PATH_LEN, "%.400s/share/smc/plots", root);
    return 2;
}

/* The script NAME.gp into gp (SMC_OK), else a warning that the scripts are
 * missing and where they were looked for. */
static int find_script(const char *cmd_name, const char *png, const char *name, char *gp, size_t len)
{
    char dirs[PLOT_DIRS][SMC_PATH_LEN];
    int nd = plots_dirs(dirs);
    for (int i = 0; i < nd; i++) {
        int n = snprintf(gp, len, "%s/%s.gp", dirs[i], name);
        if (n > 0 && (size_t)n < len && !access(gp, R_OK))
            return SMC_OK;
    }
    if (nd == 1)
        fprintf(stderr, "smc %s: warning: no %s: plot script %s.gp not found in %s (the directory SMC_PLOTS_DIR "
                "names)\n", cmd_name, png, name, dirs[0]);
    else
        fprintf(stderr, "smc %s: warning: no %s: plot script %s.gp not found in %s or %s (the plot scripts are "
                "missing: make install copies them to PREFIX/share/smc/plots; SMC_PLOTS_DIR names another "
                "directory)\n", cmd_name, png, name, dirs[0], dirs[1]);
    return SMC_EIO;
}

/* Remove DIR/.NAME.png.tmp.PID files of processes that no longer exist (a
 * run killed while gnuplot drew: its gnuplot may still finish the file, but
 * nobody will rename it).  Each run draws into a file of its own PID, so a
 * run never renames a file another run's gnuplot is still writing. */
static void remove_stale_plots(const char *dir, const char *name)
{
    char prefix[128], full[SMC_PATH_LEN + 256];
    int pl = snprintf(prefix, sizeof prefix, ".%s.png.tmp.", name);
    DIR *d = opendir(dir);
    struct dirent *e;
    if (!d || pl <= 0 || pl >= (int)sizeof prefix) {
        if (d)
            closedir(d);
        return;
    }
    while ((e = readdir(d))) {
        char *end;
        if (strncmp(e->d_name, prefix, (size_t)pl))
            continue;
        long pid = strtol(e->d_name + pl, &end, 10);
        if (end == e->d_name + pl || *end || pid <= 0 || (pid_t)pid == getpid() ||
            kill((pid_t)pid, 0) == 0 || errno != ESRCH)
            continue;
        if (snprintf(full, sizeof full, "%s/%s", dir, e->d_name) < (int)sizeof full)
            unlink(full);
    }
    closedir(d);
}

/* Run cmd (gnuplot: its stderr comes through the pipe, its stdout goes to
 * /dev/null) keeping the last line it wrote in msg (gnuplot's error comes
 * last); returns its wait status, -1 if it could not be started. */
static int run_gnuplot(const char *cmd, char *msg, size_t len)
{
    char line[512];
    FILE *p = popen(cmd, "r");
    msg[0] = '\0';
    if (!p)
        return -1;
    while (fgets(line, sizeof line, p)) {
        line[strcspn(line, "\r\n")] = '\0';
        if (line[strspn(line, " \t^")])
            snprintf(msg, len, "%s", line);
    }
    return pclose(p);
}

void smc_cli_plot(const char *cmd_name, const char *dir, const char *name, const char *vars)
{
    char gp[SMC_PATH_LEN + 64], cmd[4 * SMC_PATH_LEN + 4096], tmp[SMC_PATH_LEN + 96], png[SMC_PATH_LEN + 64],
        msg[512];
    snprintf(tmp, sizeof tmp, "%s/.%s.png.tmp.%ld", dir, name, (long)getpid());
    snprintf(png, sizeof png, "%s/%s.png", dir, name);
    if (find_script(cmd_name, png, name, gp, sizeof gp))
        return;
    /* the paths and the variables go through a shell, in quotes */
    if (strpbrk(dir, "'\"\\$`") || strpbrk(gp, "'\"\\$`") || strpbrk(vars, "\"\\$`")) {
        fprintf(stderr, "smc %s: warning: no %s: quote or shell characters in the output path or plot variables\n",
                cmd_name, png);
        return;
    }
    int n = snprintf(cmd, sizeof cmd, "gnuplot -e \"dir='%s'; out='%s'; %s\" '%s' 2>&1 >/dev/null", dir, tmp, vars, gp);
    if (n < 0 || (size_t)n >= sizeof cmd) {
        fprintf(stderr, "smc %s: warning: no %s: the gnuplot command is too long\n", cmd_name, png);
        return;
    }
    remove_stale_plots(dir, name);
    int st = run_gnuplot(cmd, msg, sizeof msg);
    if (st == 0 && rename(tmp, png) == 0)
        return;
    int e = errno;
    unlink(tmp);
    fprintf(stderr, "smc %s: warning: no %s: ", cmd_name, png);
    if (st == 0)
        fprintf(stderr, "%s\n", strerror(e));
    else if (st != -1 && WIFEXITED(st) && WEXITSTATUS(st) == 127) /* the shell's "command not found" */
        fputs("gnuplot is not installed (Debian: apt-get install gnuplot-nox)\n", stderr);
    else
        fprintf(stderr, "plot script %s failed: %s\n", gp, msg[0] ? msg : "gnuplot gave no message");
}
