/* SIGINT and SIGTERM for the long commands.  The flag below is the one piece
 * of mutable global state of the program: a signal handler can only reach a
 * global, and the library learns of it through smc_sweep_run_opts.cancel. */
#include <errno.h>
#include <signal.h>
#include <string.h>

#include "cli.h"
#include "commands.h"

static volatile sig_atomic_t interrupted;

static void set_flag(int sig)
{
    interrupted = sig;
}

const volatile sig_atomic_t *smc_cli_interrupted(void)
{
    return &interrupted;
}

int smc_cli_catch_interrupts(const char *cmd, void (*handler)(int))
{
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = handler ? handler : set_flag;
    sa.sa_flags = SA_RESETHAND | SA_RESTART; /* once; i/o under way is not cut short */
    sigemptyset(&sa.sa_mask);
    if (sigaction(SIGINT, &sa, NULL) || sigaction(SIGTERM, &sa, NULL)) {
        smc_error err;
        smc_error_set(&err, SMC_EINVAL, "cannot catch SIGINT/SIGTERM: %s", strerror(errno));
        return smc_cli_fail(cmd, &err, SMC_EXIT_RUNTIME);
    }
    return SMC_EXIT_OK;
}
