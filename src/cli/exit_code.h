/* The exit code of the smc programs (smc and smc-mpi) for a library status:
 * one mapping, header-only so smc-mpi, built apart by `make mpi`, shares it
 * without linking src/cli. */
#ifndef SMC_CLI_EXIT_CODE_H
#define SMC_CLI_EXIT_CODE_H

#include "smc/common.h"
#include "cli/commands.h"

/* io -> 3, config/data -> 2, a cancel (signal) -> 130, others -> 1. */
static inline int smc_cli_exit_code(int status)
{
    switch (status) {
    case SMC_OK: return SMC_EXIT_OK;
    case SMC_EIO: return SMC_EXIT_IO;
    case SMC_ECANCELED: return SMC_EXIT_INTERRUPTED;
    case SMC_EINVAL:
    case SMC_ERANGE:
    case SMC_EPARSE:
    case SMC_EKEY: return SMC_EXIT_USAGE;
    default: return SMC_EXIT_RUNTIME;
    }
}

#endif
