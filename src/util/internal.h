/* Private: SMC_INTERNAL marks the functions the library's files share but its
 * API does not offer (declared in the private headers under src, not in
 * include/smc).  They stay out of libsmc.so's dynamic symbol table, so that
 * no host comes to depend on them; static linking (the tests, the CLI) is
 * unaffected. */
#ifndef SMC_INTERNAL_H
#define SMC_INTERNAL_H

#include <stddef.h>

#include "smc/common.h"

#define SMC_INTERNAL __attribute__((visibility("hidden")))

/* Monotonic wall clock in seconds (for wall_s fields and progress). */
SMC_INTERNAL double smc_now_s(void);

/* Error propagation, one convention (in the spirit of libCEED's CeedCall and
 * CeedCheck).  A function that owns nothing yet returns directly
 * (`return smc_error_set(err, ...)`); one that owns something declares
 * `int rc = SMC_OK;` and every pointer it frees before its first check, ends
 * in a single cleanup label `done:` that frees them and returns rc, and
 * reaches it through these two macros only:
 *
 *   SMC_TRY(expr)                         expr is a status: non-zero is kept
 *                                         in rc and jumps to done (the callee
 *                                         has written err)
 *   SMC_CHECK(cond, err, code, fmt, ...)  cond false: rc = code with the
 *                                         printf-style message in err, jump
 *                                         to done
 */
#define SMC_TRY(expr)                                                                              \
    do {                                                                                           \
        if ((rc = (expr)) != SMC_OK)                                                               \
            goto done;                                                                             \
    } while (0)

#define SMC_CHECK(cond, err, code, ...)                                                            \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            rc = smc_error_set((err), (code), __VA_ARGS__);                                        \
            goto done;                                                                             \
        }                                                                                          \
    } while (0)

/* Allocation, one message: these set *pp (a pointer to the caller's pointer,
 * `&x`) and return SMC_OK, or write "WHAT: out of memory (N x SIZE bytes)"
 * into err (if not NULL) and return SMC_ENOMEM, so that a caller only passes
 * the status on: SMC_TRY(smc_alloc(&x, n, sizeof *x, err, "section")).
 *
 * smc_alloc: calloc(n, size) (n == 0 allocates one element, so that failure
 * is never confused with an empty array); *pp is NULL on failure. */
SMC_INTERNAL int smc_alloc(void *pp, size_t n, size_t size, smc_error *err, const char *what);

/* realloc(*pp, n * size); on failure *pp is left as it was (still the
 * caller's to free).  An n * size that overflows fails as out of memory. */
SMC_INTERNAL int smc_realloc(void *pp, size_t n, size_t size, smc_error *err, const char *what);

/* strdup(s) into *out (NULL on failure). */
SMC_INTERNAL int smc_strdup(char **out, const char *s, smc_error *err, const char *what);

/* The same message for another allocator (a GSL object, a memory stream):
 * SMC_OK when p is not NULL, else SMC_ENOMEM with "WHAT: out of memory (N x
 * SIZE bytes)" in err, N x SIZE the request as far as the caller knows it:
 * SMC_TRY(smc_alloc_check(r = gsl_rng_alloc(...), 1, sizeof *r, err, "what")). */
SMC_INTERNAL int smc_alloc_check(const void *p, size_t n, size_t size, smc_error *err, const char *what);

#endif
