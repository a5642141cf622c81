/* Shared by test_config.c, test_io.c and test_cli.c: a temporary directory
 * per test, small file helpers, a runner for the smc program and the bad
 * config files both the library and the CLI tests feed in.  Header-only
 * (static inline) because the Makefile links each tests/test_*.c alone. */
#ifndef SMC_TESTS_FIXTURES_H
#define SMC_TESTS_FIXTURES_H

#include <dirent.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#define FX_DIR 64    /* a mkdtemp directory name */
#define FX_PATH 512  /* a file inside it */

static inline void fx_mkdtemp(char dir[FX_DIR])
{
    snprintf(dir, FX_DIR, "/tmp/smc-test-XXXXXX");
    if (!mkdtemp(dir))
        dir[0] = '\0';
}

/* rm -r dir (only ever a mkdtemp directory of ours). */
static inline void fx_rmtree(const char *dir)
{
    DIR *d = dir[0] ? opendir(dir) : NULL;
    struct dirent *e;
    char p[FX_PATH];
    struct stat st;
    if (!d)
        return;
    while ((e = readdir(d)))
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..")) {
            if (snprintf(p, sizeof p, "%s/%s", dir, e->d_name) >= (int)sizeof p)
                continue; /* cannot be ours: our paths are short */
            if (lstat(p, &st) == 0 && S_ISDIR(st.st_mode))
                fx_rmtree(p);
            else
                unlink(p);
        }
    closedir(d);
    rmdir(dir);
}

/* Entries of dir whose name starts with prefix ("" counts all). */
static inline int fx_count(const char *dir, const char *prefix)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    int n = 0;
    if (!d)
        return 0;
    while ((e = readdir(d)))
        if (strcmp(e->d_name, ".") && strcmp(e->d_name, "..") &&
            !strncmp(e->d_name, prefix, strlen(prefix)))
            n++;
    closedir(d);
    return n;
}

static inline int fx_exists(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0;
}

/* Write text to dir/name; the full path goes to path. */
static inline int fx_write(const char *dir, const char *name, const char *text, char path[FX_PATH])
{
    snprintf(path, FX_PATH, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    fputs(text, f);
    return fclose(f);
}

/* Whole file as a malloc'd string (NULL if unreadable). */
static inline char *fx_slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    rewind(f);
    char *s = malloc((size_t)n + 1);
    if (s && fread(s, 1, (size_t)n, f) != (size_t)n) {
        free(s);
        s = NULL;
    }
    if (s)
        s[n] = '\0';
    fclose(f);
    return s;
}

/* Run cmd (a whole command list) through sh with dir/out.txt taking its
 * stdout and stderr, which come back in *out (malloc'd; NULL if unreadable); returns the exit status,
 * -1 if it did not exit normally. */
static inline int fx_shell(const char *dir, const char *cmd, char **out)
{
    char buf[4096], path[FX_PATH];
    snprintf(path, sizeof path, "%s/out.txt", dir);
    snprintf(buf, sizeof buf, "(%s) > %s 2>&1", cmd, path);
    int st = system(buf);
    *out = fx_slurp(path);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

/* A complete PNG: its signature, and its IEND chunk at the end (anything
 * shorter is a torn file); width and height (may be NULL) from its IHDR. */
static inline int fx_png_complete_size(const char *path, unsigned *width, unsigned *height)
{
    static const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    static const unsigned char iend[12] = {0, 0, 0, 0, 'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82};
    unsigned char head[24], tail[12];
    FILE *f = fopen(path, "rb");
    if (!f)
        return 0;
    int ok = fread(head, 1, 24, f) == 24 && !memcmp(head, sig, 8) && !memcmp(head + 12, "IHDR", 4) &&
             fseek(f, -12, SEEK_END) == 0 && fread(tail, 1, 12, f) == 12 && !memcmp(tail, iend, 12);
    fclose(f);
    if (ok && width)
        *width = (unsigned)head[16] << 24 | (unsigned)head[17] << 16 | (unsigned)head[18] << 8 | head[19];
    if (ok && height)
        *height = (unsigned)head[20] << 24 | (unsigned)head[21] << 16 | (unsigned)head[22] << 8 | head[23];
    return ok;
}

static inline int fx_png_complete(const char *path)
{
    return fx_png_complete_size(path, NULL, NULL);
}

/* Start $SMC_BIN (default build/smc) with args (NULL-terminated, without
 * argv[0]); stdout and stderr go to dir/stdout.txt and dir/stderr.txt.
 * Returns the child's pid (-1 if fork failed). */
static inline pid_t fx_spawn_smc(const char *dir, const char *const *args)
{
    const char *bin = getenv("SMC_BIN") ? getenv("SMC_BIN") : "build/smc";
    char out[FX_PATH], err[FX_PATH];
    const char *argv[32] = {bin};
    int n = 1;
    for (; args[n - 1] && n < 31; n++)
        argv[n] = args[n - 1];
    argv[n] = NULL;
    snprintf(out, sizeof out, "%s/stdout.txt", dir);
    snprintf(err, sizeof err, "%s/stderr.txt", dir);
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        int fo = open(out, O_WRONLY | O_CREAT | O_TRUNC, 0644), fe = open(err, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fo < 0 || fe < 0 || dup2(fo, 1) < 0 || dup2(fe, 2) < 0)
            _exit(126);
        execv(bin, (char *const *)argv);
        _exit(127);
    }
    return pid;
}

/* fx_spawn_smc and wait: the exit status, or -1 if the program did not exit
 * normally. */
static inline int fx_run_smc(const char *dir, const char *const *args)
{
    int status;
    pid_t pid = fx_spawn_smc(dir, args);
    if (pid < 0 || waitpid(pid, &status, 0) != pid || !WIFEXITED(status))
        return -1;
    return WEXITSTATUS(status);
}

/* One kind of bad input: the file text, and what its message must contain
 * (the file name with the line, the key, the explanation). */
typedef struct fx_bad {
    const char *ini;
    const char *expect[3];
} fx_bad;

enum {
    FX_UNKNOWN_SECTION,
    FX_UNKNOWN_KEY,
    FX_NOT_A_NUMBER,
    FX_OUT_OF_RANGE,
    FX_MF_NOT_BELOW_MS,
    FX_AS_NOT_BELOW_AF,
    FX_TL_NOT_BELOW_TH,
    FX_DUPLICATE_KEY,
    FX_NO_VALUE,
    FX_NOT_KEY_VALUE,
    FX_NBAD
};

static inline const fx_bad *fx_bad_config(int which)
{
    static const fx_bad bad[FX_NBAD] = {
        [FX_UNKNOWN_SECTION] = {"[sma]\nMs_C = 66\n[smaa]\nMf_C = 40\n",
                                {"bad.ini:3:", "unknown section [smaa]", "did you mean [sma]?"}},
        [FX_UNKNOWN_KEY] = {"[sma]\nAs_C = 56\nMs_CC = 60\n",
                            {"bad.ini:3:", "unknown key 'Ms_CC' in [sma]", "did you mean 'sma.Ms_C'?"}},
        [FX_NOT_A_NUMBER] = {"[geometry]\nlength_mm = 80\n\n[sma]\nMs_C = abc\n",
                             {"bad.ini:5: [sma] Ms_C = 'abc'", "does not parse", "allowed: [-200, 400] degC"}},
        [FX_OUT_OF_RANGE] = {"[sma]\n; a comment\nMs_C = 500 ; too hot\n",
                             {"bad.ini:3: [sma] Ms_C = '500'", "out of range", "allowed: [-200, 400] degC"}},
        [FX_MF_NOT_BELOW_MS] = {"[sma]\nMs_C = 50\nMf_C = 60\n",
                                {"bad.ini: inconsistent parameters", "sma.Mf_C = 60 must be below sma.Ms_C = 50",
                                 "sma.Mf_C at line 3"}},
        [FX_AS_NOT_BELOW_AF] = {"[sma]\nAs_C = 80\n",
                                {"bad.ini: inconsistent parameters", "sma.As_C = 80 must be below sma.Af_C",
                                 "sma.As_C at line 2"}},
        [FX_TL_NOT_BELOW_TH] = {"[smp]\nTh_C = 100\nTl_C = 120\n",
                                {"bad.ini: inconsistent parameters", "smp.Tl_C = 120 must be below smp.Th_C = 100",
                                 "smp.Tl_C at line 3"}},
        [FX_DUPLICATE_KEY] = {"[sma]\nMs_C = 60\nAs_C = 56\nMs_C = 61\n",
                              {"bad.ini:4:", "duplicate key [sma] Ms_C", "first set on line 2"}},
        [FX_NO_VALUE] = {"[sma]\nMs_C =\n", {"bad.ini:2: [sma] Ms_C", "no value given", "allowed: [-200, 400] degC"}},
        [FX_NOT_KEY_VALUE] = {"[sma]\nMs_C = 60\nMf_C 40\n",
                              {"bad.ini:3:", "'Mf_C 40' does not parse", "key = value"}},
    };
    return &bad[which];
}

#endif
