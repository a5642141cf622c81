/* libFuzzer harness: the --set override parser.
 *
 * The input is a list of command-line assignments, one per line ("sma.Ms_C=60"),
 * applied in order with smc_config_apply_set on the registry defaults as
 * smc_cli_load does, then smc_config_finish.  Each call must fail cleanly
 * (status and message) or succeed, and a refused assignment must leave every
 * registry value as it was. */
#define _GNU_SOURCE
#include "fuzz_common.h"

#include "smc/config.h"

#define MAX_SETS 64

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fz_init_gsl();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 1 << 14)
        return -1;
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    smc_params p;
    smc_params_default(&p);
    smc_error err = {0, ""};
    int nsets = 0;
    for (char *line = text, *next; line && nsets < MAX_SETS; line = next, nsets++) {
        next = strchr(line, '\n');
        if (next)
            *next++ = '\0';
        smc_params before;
        memcpy(&before, &p, sizeof p); /* bytes, padding included: fields are written one by one */
        int rc = smc_config_apply_set(&p, line, &err);
        fz_check_status(rc, err.msg, sizeof err.msg);
        if (rc && memcmp(&before, &p, sizeof p)) {
            fprintf(stderr, "refused '%s' (%s) changed the parameter set\n", line, err.msg);
            abort();
        }
    }
    int rc = smc_config_finish(&p, &err);
    fz_check_status(rc, err.msg, sizeof err.msg);
    free(text);
    return 0;
}
