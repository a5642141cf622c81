/* Shared by the hardening tests (test_fuzz_regressions.c,
 * test_review_regressions.c, test_forced.c, test_killed.c, test_threads.c,
 * test_bad_input.c; issue 10): the tiny model they all run and the checks of
 * what smc printed and wrote.  Header-only (static inline) because the
 * Makefile links each tests/test_*.c alone. */
#ifndef SMC_TESTS_SUPPORT_HARDENING_H
#define SMC_TESTS_SUPPORT_HARDENING_H

#include <criterion/criterion.h>
#include <ctype.h>
#include <time.h>

#include "../fixtures.h"

/* A tiny model (2 elements, 4 + 4 fibre layers, 5 s + 5 s ramp, 20 samples):
 * one run is a few milliseconds. */
#define TINY "[beam]\nelements = 2\n[section]\nsma_cells = 4\nsmp_thickness_cells = 4\n" \
             "[protocol]\nheat_time_s = 5\ncool_time_s = 5\n[output]\nsamples_per_cycle = 20\n"

/* dir/name as a malloc'd string (NULL if unreadable). */
static inline char *slurp_at(const char *dir, const char *name)
{
    char p[FX_PATH + 64];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return fx_slurp(p);
}

/* Every needle must be in hay (NULL-terminated list). */
static inline void expect_in(const char *what, const char *hay, const char *const *needles)
{
    for (size_t k = 0; needles[k]; k++)
        cr_expect(hay && strstr(hay, needles[k]), "%s lacks '%s':\n%s", what, needles[k], hay ? hay : "(none)");
}

/* Run smc (args NULL-terminated) in dir, expect exit code ex and every needle
 * in its stderr. */
static inline void expect_smc(const char *dir, const char *const *args, int ex, const char *const *needles)
{
    int rc = fx_run_smc(dir, args);
    char *err = slurp_at(dir, "stderr.txt");
    cr_expect_eq(rc, ex, "smc %s ...: exit %d, expected %d; stderr:\n%s", args[0], rc, ex, err ? err : "");
    expect_in("stderr", err, needles);
    free(err);
}

static inline double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* text without the number after each `key` (a wall time, a count). */
static inline char *mask_after(char *text, const char *const *keys)
{
    for (size_t k = 0; text && keys[k]; k++)
        for (char *s = strstr(text, keys[k]); s; s = strstr(s + 1, keys[k])) {
            char *v = s + strlen(keys[k]), *e = v;
            while (*e && (isdigit((unsigned char)*e) || strchr(".-+e", *e)))
                e++;
            memmove(v, e, strlen(e) + 1);
        }
    return text;
}

/* text without its wall times and the counts that depend on where a run was
 * interrupted: what two equal runs of smc still differ in. */
static inline char *mask_wall(char *text)
{
    static const char *const wall_keys[] = {"\"wall_time_s\": ", "\"wall_s\": ", "Wall time ", "\"computed\": ",
                                            "\"resumed\": ", NULL};
    return mask_after(text, wall_keys);
}

#endif
