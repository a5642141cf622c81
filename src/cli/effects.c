/* smc effects: the switchable effects with their parameters (units,
 * defaults, bounds) and sources. */
#include <stdio.h>

#include "cli.h"
#include "commands.h"
#include "engine/effects.h"
#include "util/params_impl.h"

static void print_key(const char *key)
{
    const smc_param_info *info = smc_param_find(key, NULL);
    char range[160];
    if (!info)
        return;
    smc_param_range_text(info, range, sizeof range);
    printf("    %-34s default %-10s %s  (%s)\n", key, info->def, range, info->doc);
}

int smc_cmd_effects(int argc, char **argv)
{
    smc_cli_args a;
    int rc = smc_cli_parse(argc, argv, 0, NULL, 0, &a);
    if (rc)
        return rc;
    if (a.npos)
        return smc_cli_usage("effects", "takes no arguments");
    size_t n;
    const smc_effect_info *t = smc_effect_table(&n);
    for (size_t i = 0; i < n; i++) {
        printf("%s: %s\n  switch: --set %s=%s%s%s\n  typical values: %s\n", t[i].name, t[i].doc, t[i].switch_key,
               t[i].on_value, *t[i].requires ? " with " : "", t[i].requires, t[i].source);
        for (const char *const *k = t[i].params; *k; k++)
            print_key(*k);
    }
    return SMC_EXIT_OK;
}
