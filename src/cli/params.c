/* smc params: the parameter registry as a plain or Markdown table. */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "util/params_impl.h"

#define NCELL 7

/* The cells of one registry entry (buffers supplied by the caller): the
 * plausible band (warnings outside it) with its source last. */
static void entry_cells(const smc_param_info *info, char range[160], char band[640], const char *cells[NCELL])
{
    char wr[96];
    smc_param_range_text(info, range, 160);
    smc_param_warn_text(info, wr, sizeof wr);
    snprintf(band, 640, "%s%s%s", wr, info->warn_source ? ": " : "", info->warn_source ? info->warn_source : "");
    cells[0] = info->section;
    cells[1] = info->key;
    cells[2] = info->unit[0] ? info->unit : "-";
    cells[3] = info->def[0] ? info->def : "\"\"";
    cells[4] = range;
    cells[5] = info->doc;
    cells[6] = band[0] ? band : "-";
}

/* Markdown cell: '|' would end the cell, so escape it. */
static void md_cell(const char *s)
{
    fputs(" ", stdout);
    for (; *s; s++) {
        if (*s == '|')
            putchar('\\');
        putchar(*s);
    }
    fputs(" |", stdout);
}

static void print_row(const char *const cells[NCELL], const int width[NCELL], int markdown)
{
    if (markdown) {
        fputs("|", stdout);
        for (int j = 0; j < NCELL; j++)
            md_cell(cells[j]);
        fputs("\n", stdout);
        return;
    }
    for (int j = 0; j < NCELL - 1; j++)
        printf("%-*s  ", width[j], cells[j]);
    printf("%s\n", cells[NCELL - 1]);
}

static void print_table(int markdown)
{
    static const char *const head[NCELL] = {"section", "key", "unit", "default", "allowed", "doc",
                                            "plausible (warns outside)"};
    static const char *const rule[NCELL] = {"---", "---", "---", "---", "---", "---", "---"};
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    const char *cells[NCELL];
    char range[160], band[640];
    int width[NCELL];
    for (int j = 0; j < NCELL; j++)
        width[j] = (int)strlen(head[j]);
    for (size_t i = 0; i < n; i++) {
        entry_cells(&t[i], range, band, cells);
        for (int j = 0; j < NCELL; j++)
            if ((int)strlen(cells[j]) > width[j])
                width[j] = (int)strlen(cells[j]);
    }
    print_row(head, width, markdown);
    if (markdown)
        print_row(rule, width, markdown);
    for (size_t i = 0; i < n; i++) {
        entry_cells(&t[i], range, band, cells);
        print_row(cells, width, markdown);
    }
}

int smc_cmd_params(int argc, char **argv)
{
    const char *markdown = NULL;
    smc_cli_opt opts[] = {{"--markdown", 0, &markdown}};
    smc_cli_args a;
    int rc = smc_cli_parse(argc, argv, 0, opts, sizeof opts / sizeof opts[0], &a);
    if (rc)
        return rc;
    if (a.npos)
        return smc_cli_usage(a.cmd, "unexpected argument '%s'", a.pos[0]);
    print_table(markdown != NULL);
    smc_cli_out o = {NULL, NULL, stdout};
    return smc_cli_out_close(a.cmd, &o, 1);
}
