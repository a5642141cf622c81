/* libFuzzer harness: the INI config reader plus validation.
 *
 * The input is a config file.  smc_config_load (registry defaults, every key
 * of the file, smc_params_validate) must not crash, leak or hang, and a
 * failure must come with a message.  The same text through
 * smc_config_load_string must give the same status (unless it holds a NUL
 * byte, where the string ends, or a table_file, which resolves against
 * another directory).  A file that loads is written back with
 * smc_config_write and read again: the round trip must give the same value
 * for every registry key (config.h promises it). */
#define _GNU_SOURCE
#include "fuzz_common.h"

#include "smc/config.h"

static fz_file in, back;

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fz_init_gsl();
    fz_open(&in, "config");
    fz_open(&back, "config-back");
    return 0;
}

static void round_trip(const smc_params *p)
{
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    smc_error err = {0, ""};
    if (!f)
        abort();
    int rc = smc_config_write(p, f, &err);
    fclose(f);
    fz_check_status(rc, err.msg, sizeof err.msg);
    if (rc) { /* a string that INI cannot carry: refused, fine */
        free(text);
        return;
    }
    fz_set(&back, (const uint8_t *)text, len);
    free(text);
    smc_params q;
    rc = smc_config_load(back.path, &q, &err);
    if (rc) {
        fprintf(stderr, "written config does not load back: %s\n", err.msg);
        abort();
    }
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    for (size_t i = 0; i < n; i++) {
        char a[SMC_PATH_LEN + 32], b[SMC_PATH_LEN + 32];
        smc_param_get_text(p, &t[i], a, sizeof a);
        smc_param_get_text(&q, &t[i], b, sizeof b);
        if (strcmp(a, b)) {
            fprintf(stderr, "round trip changed %s.%s: '%s' -> '%s'\n", t[i].section, t[i].key, a, b);
            abort();
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size > 1 << 16)
        return -1; /* configs are small; keep the fuzzer on the grammar */
    fz_set(&in, data, size);
    smc_params p;
    smc_error err = {0, ""};
    int rc = smc_config_load(in.path, &p, &err);
    fz_check_status(rc, err.msg, sizeof err.msg);
    char *text = malloc(size + 1);
    if (!text)
        abort();
    memcpy(text, data, size);
    text[size] = '\0';
    smc_params q;
    smc_error err2 = {0, ""};
    int rc2 = smc_config_load_string(text, &q, &err2);
    fz_check_status(rc2, err2.msg, sizeof err2.msg);
    if (rc2 != rc && !memchr(data, '\0', size) && !strstr(text, "table_file")) {
        fprintf(stderr, "file: %d (%s), string: %d (%s)\n", rc, err.msg, rc2, err2.msg);
        abort();
    }
    free(text);
    if (rc == SMC_OK)
        round_trip(&p);
    return 0;
}
