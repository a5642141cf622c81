/* Shared by the libFuzzer harnesses of tests/fuzz/: the readers under test
 * take a path, so each input is written to one in-memory file (memfd, or a
 * temporary file when memfd is not available) opened again by name through
 * /proc/self/fd.  Header-only: each harness is linked alone (mk/fuzz.mk). */
#ifndef SMC_FUZZ_COMMON_H
#define SMC_FUZZ_COMMON_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include <gsl/gsl_errno.h>

/* The file the current input lives in: path (for the readers) and fd. */
typedef struct fz_file {
    int fd;
    char path[64];
} fz_file;

/* Create the in-memory file once per process. */
static inline void fz_open(fz_file *f, const char *name)
{
#ifdef MFD_CLOEXEC
    f->fd = memfd_create(name, MFD_CLOEXEC);
#else
    f->fd = -1;
#endif
    if (f->fd >= 0) {
        snprintf(f->path, sizeof f->path, "/proc/self/fd/%d", f->fd);
        return;
    }
    snprintf(f->path, sizeof f->path, "/tmp/smc-fuzz-%s-XXXXXX", name);
    f->fd = mkstemp(f->path);
    if (f->fd < 0)
        abort();
}

/* Replace the file's content with data[0..n). */
static inline void fz_set(fz_file *f, const uint8_t *data, size_t n)
{
    if (ftruncate(f->fd, 0) != 0)
        abort();
    size_t done = 0;
    while (done < n) {
        ssize_t k = pwrite(f->fd, data + done, n - done, (off_t)done);
        if (k <= 0)
            abort();
        done += (size_t)k;
    }
}

/* GSL's default handler aborts; smc's programs switch it off (common.h). */
static inline void fz_init_gsl(void)
{
    gsl_set_error_handler_off();
}

/* The contract of every reader: a failure returns a status of common.h with
 * a non-empty, terminated message; success leaves rc = SMC_OK. */
static inline void fz_check_status(int rc, const char *msg, size_t len)
{
    if (rc < 0 || rc > 8)
        abort();
    if (rc && (!memchr(msg, '\0', len) || !msg[0]))
        abort();
}

#endif
