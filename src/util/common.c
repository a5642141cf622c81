/* Status codes, error records and logging helpers. */
#include "smc/common.h"
#include "util/internal.h"

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

int smc_error_set(smc_error *err, int code, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->msg, sizeof err->msg, fmt, ap);
        va_end(ap);
        err->code = code;
    }
    return code;
}

const char *smc_version(void)
{
    return SMC_VERSION;
}

const char *smc_status_name(int code)
{
    static const char *const names[] = {"SMC_OK", "SMC_EINVAL", "SMC_ERANGE", "SMC_EPARSE",
                                        "SMC_EKEY", "SMC_ENOMEM", "SMC_EIO", "SMC_ESOLVER",
                                        "SMC_ENUMERIC", "SMC_ECANCELED", "SMC_ESTALE"};
    if (code < 0 || code >= (int)(sizeof names / sizeof names[0]))
        return "SMC_E?";
    return names[code];
}

void smc_log(const smc_logger *lg, int level, const char *fmt, ...)
{
    if (!lg || !lg->fn || level > lg->level)
        return;
    char buf[SMC_ERROR_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    lg->fn(lg->user, level, buf);
}

double smc_now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The library's one out-of-memory message. */
static int out_of_memory(smc_error *err, const char *what, size_t n, size_t size)
{
    return smc_error_set(err, SMC_ENOMEM, "%s: out of memory (%zu x %zu bytes)", what, n, size);
}

/* Store p into the caller's pointer *pp (memcpy: pp is a T **, passed as void *). */
static void set_pointer(void *pp, void *p)
{
    memcpy(pp, &p, sizeof p);
}

int smc_alloc(void *pp, size_t n, size_t size, smc_error *err, const char *what)
{
    void *p = calloc(n ? n : 1, size ? size : 1);
    set_pointer(pp, p);
    return p ? SMC_OK : out_of_memory(err, what, n, size);
}

int smc_realloc(void *pp, size_t n, size_t size, smc_error *err, const char *what)
{
    void *old;
    memcpy(&old, pp, sizeof old);
    void *p = size && n > SIZE_MAX / size ? NULL : realloc(old, n && size ? n * size : 1);
    if (!p)
        return out_of_memory(err, what, n, size);
    set_pointer(pp, p);
    return SMC_OK;
}

int smc_alloc_check(const void *p, size_t n, size_t size, smc_error *err, const char *what)
{
    return p ? SMC_OK : out_of_memory(err, what, n, size);
}

int smc_strdup(char **out, const char *s, smc_error *err, const char *what)
{
    size_t n = strlen(s) + 1;
    int rc = smc_alloc(out, n, 1, err, what);
    if (rc == SMC_OK)
        memcpy(*out, s, n);
    return rc;
}
