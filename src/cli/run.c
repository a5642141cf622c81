/* smc run: placeholder until the beam + IDA issue lands (owned by the lead). */
#include <stdio.h>
#include "commands.h"

int smc_cmd_run(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    fprintf(stderr, "smc run: not built yet\n");
    return SMC_EXIT_RUNTIME;
}
