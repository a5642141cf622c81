/* User tier: status codes, error messages and the caller-supplied logger.
 *
 * Every public function returns an int status (SMC_OK on success) and, on
 * failure, writes a human-readable message into a caller-owned smc_error.
 * Nothing here is global: a logger and an error record travel with the call. */
#ifndef SMC_COMMON_H
#define SMC_COMMON_H

#include <stddef.h>
#include "smc/version.h"

/* The library is built with -fvisibility=hidden: only what the public headers
 * declare between these two marks is exported from libsmc.so (the private
 * headers in src/ stay hidden). */
#if defined(__GNUC__) && __GNUC__ >= 4
#define SMC_VISIBLE_BEGIN _Pragma("GCC visibility push(default)")
#define SMC_VISIBLE_END _Pragma("GCC visibility pop")
#else
#define SMC_VISIBLE_BEGIN
#define SMC_VISIBLE_END
#endif

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

enum smc_status {
    SMC_OK = 0,
    SMC_EINVAL = 1,   /* bad argument or inconsistent parameter set */
    SMC_ERANGE = 2,   /* value outside its allowed range */
    SMC_EPARSE = 3,   /* text that does not parse (config, CSV, --set) */
    SMC_EKEY = 4,     /* unknown section or key */
    SMC_ENOMEM = 5,   /* allocation failed */
    SMC_EIO = 6,      /* file could not be read or written */
    SMC_ESOLVER = 7,  /* the time integrator or a Newton solve failed */
    SMC_ENUMERIC = 8, /* NaN/Inf produced by a model evaluation */
    SMC_ECANCELED = 9, /* stopped by the caller's cancel flag (a signal) */
    SMC_ESTALE = 10    /* a result asked for after its parameters changed (smc_actuator_set since the run) */
};

#define SMC_ERROR_LEN 1024

typedef struct smc_error {
    int code;
    char msg[SMC_ERROR_LEN];
} smc_error;

/** Fill err (if not NULL) with a printf-style message; returns code. */
int smc_error_set(smc_error *err, int code, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/** Short name of a status code ("SMC_ERANGE"). */
const char *smc_status_name(int code);

/** The version the library was built as ("MAJOR.MINOR.PATCH"; SMC_VERSION is
 *  the one a program was compiled against). */
const char *smc_version(void);

enum smc_log_level { SMC_LOG_ERROR = 0, SMC_LOG_WARN = 1, SMC_LOG_INFO = 2, SMC_LOG_DEBUG = 3 };

/** GSL: the library uses GSL's root finders and least squares with finite
 * inputs only, but GSL's default error handler aborts the process on any
 * error; a host program should call gsl_set_error_handler_off() once at
 * start-up (smc's own programs do), as the handler is process-wide state the
 * library does not change. */

/** Caller-supplied logger. The library never prints by itself.  fn may be
 * called from worker threads (threads > 1): it must be thread-safe there. */
typedef void (*smc_log_fn)(void *user, int level, const char *msg);

typedef struct smc_logger {
    smc_log_fn fn;   /* NULL: messages are dropped */
    void *user;
    int level;       /* messages above this level are dropped */
} smc_logger;

/** Format a message (up to SMC_ERROR_LEN - 1 characters) and pass it to lg->fn;
 * dropped when lg or lg->fn is NULL or level is above lg->level. */
void smc_log(const smc_logger *lg, int level, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
