/* Status codes, error records and logging helpers. */
#include "smc/common.h"
#include "util/internal.h"

#include <stdarg.h>
#include <stdio.h>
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
