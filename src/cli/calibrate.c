/* smc calibrate smp|sma: fit a fibre law to characterisation data (DMA;
 * isobaric cycles and DSC) and write DIR/calibration.{ini,json,csv} and a
 * plot.  Every input is read and checked, and the fit done, before DIR is
 * touched: a bad file or a failed fit writes nothing. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "calibrate_out.h"
#include "cli.h"
#include "commands.h"
#include "smc/calibrate.h"
#include "smc/config.h"
#include "studies/fit_impl.h"

#define MAX_KEYS SMC_CAL_MAX_PARAMS
#define MAX_ARGS 64

typedef struct cal_args {
    smc_cli_args a;
    const char *dma, *dsc, *config, *mixture, *fix, *free_keys, *starts, *seed;
    const char *iso[SMC_CAL_MAX_SETS];
    size_t niso;
    char keybuf[2][SMC_CAL_MAX_PARAMS * 48];
    const char *keys[2][MAX_KEYS];
    size_t nkeys[2];
    smc_cal_opts opts;
    smc_params base;
} cal_args;

/* ---- arguments ---------------------------------------------------------------- */

/* "--isobaric F1 F2 ..." (or --isobaric=F1, repeatable): the files up to the
 * next option go to c->iso; the other arguments are copied to rest. */
static int take_isobaric(int argc, char **argv, cal_args *c, char **rest, int *nrest)
{
    int in_list = 0;
    *nrest = 0;
    for (int i = 0; i < argc; i++) {
        const char *s = argv[i];
        int opt = s[0] == '-' && s[1];
        if (opt)
            in_list = 0;
        if (!strcmp(s, "--isobaric") || !strncmp(s, "--isobaric=", 11)) {
            in_list = 1;
            if (s[10] == '\0')
                continue;
            s += 11;
        } else if (!in_list || !strcmp(s, "sma") || !strcmp(s, "smp")) {
            if (*nrest == MAX_ARGS)
                return smc_cli_usage("calibrate", "too many arguments");
            rest[(*nrest)++] = argv[i];
            continue;
        }
        if (c->niso == SMC_CAL_MAX_SETS)
            return smc_cli_usage("calibrate", "more than %d isobaric files", SMC_CAL_MAX_SETS);
        c->iso[c->niso++] = s;
    }
    return SMC_EXIT_OK;
}

/* Comma-separated registry keys of --fix / --free. */
static int split_keys(const char *text, char *buf, size_t len, const char **keys, size_t *n, const char *opt)
{
    *n = 0;
    if (!text)
        return SMC_EXIT_OK;
    snprintf(buf, len, "%s", text);
    char *save = NULL;
    for (char *t = strtok_r(buf, ", ", &save); t; t = strtok_r(NULL, ", ", &save)) {
        if (*n == MAX_KEYS)
            return smc_cli_usage("calibrate", "%s: more than %d keys", opt, MAX_KEYS);
        keys[(*n)++] = t;
    }
    return SMC_EXIT_OK;
}

static int parse_numbers(cal_args *c)
{
    double v = 8;
    int rc = c->starts ? smc_cli_number("calibrate", "--starts", c->starts, 1, 1000, &v) : 0;
    if (rc == 0 && v != floor(v))
        rc = smc_cli_usage("calibrate", "--starts %s is not a whole number", c->starts);
    c->opts.starts = (int)v;
    v = 1;
    if (rc == 0 && c->seed)
        rc = smc_cli_number("calibrate", "--seed", c->seed, 0, 4294967295.0, &v);
    if (rc == 0 && v != floor(v))
        rc = smc_cli_usage("calibrate", "--seed %s is not a whole number", c->seed);
    c->opts.seed = (unsigned long)v;
    return rc;
}

/* The base parameter set: --config (or the registry defaults) and --set. */
static int load_base(cal_args *c)
{
    if (c->config)
        return smc_cli_load(&c->a, c->config, &c->base);
    smc_error err = {0, ""};
    smc_params_default(&c->base);
    int rc = SMC_OK;
    for (int i = 0; rc == SMC_OK && i < c->a.nsets; i++)
        rc = smc_config_apply_set(&c->base, c->a.sets[i], &err);
    if (rc == SMC_OK)
        rc = smc_config_finish(&c->base, &err);
    return rc ? smc_cli_fail("calibrate", &err, smc_cli_exit_code(rc)) : SMC_EXIT_OK;
}

static int check_law_inputs(const cal_args *c, const char *law)
{
    int smp = !strcmp(law, "smp");
    if (smp && !c->dma)
        return smc_cli_usage("calibrate", "smp needs --dma FILE.csv");
    if (smp && (c->niso || c->dsc))
        return smc_cli_usage("calibrate", "--isobaric and --dsc belong to 'smc calibrate sma'");
    if (!smp && c->dma)
        return smc_cli_usage("calibrate", "--dma belongs to 'smc calibrate smp'");
    if (!smp && !c->niso)
        return smc_cli_usage("calibrate", "sma needs --isobaric FILE.csv [FILE2.csv ...] (and may add --dsc FILE.csv)");
    if (!smp && c->mixture)
        return smc_cli_usage("calibrate", "--mixture belongs to 'smc calibrate smp'");
    if (c->mixture && strcmp(c->mixture, "reuss") && strcmp(c->mixture, "voigt"))
        return smc_cli_usage("calibrate", "--mixture '%s': expected reuss or voigt", c->mixture);
    return SMC_EXIT_OK;
}

static int parse_args(int argc, char **argv, cal_args *c)
{
    char *rest[MAX_ARGS];
    int nrest, rc = take_isobaric(argc, argv, c, rest, &nrest);
    const smc_cli_opt opts[] = {
        {"--dma", 1, &c->dma},         {"--dsc", 1, &c->dsc},       {"--config", 1, &c->config},
        {"--mixture", 1, &c->mixture}, {"--fix", 1, &c->fix},       {"--free", 1, &c->free_keys},
        {"--starts", 1, &c->starts},   {"--seed", 1, &c->seed},
    };
    if (rc || (rc = smc_cli_parse(nrest, rest, SMC_CLI_SET | SMC_CLI_OUT, opts, sizeof opts / sizeof opts[0], &c->a)))
        return rc;
    if (c->a.npos != 1 || (strcmp(c->a.pos[0], "smp") && strcmp(c->a.pos[0], "sma")))
        return smc_cli_usage("calibrate", "expected the law to calibrate, smp or sma, then its data options");
    if ((rc = check_law_inputs(c, c->a.pos[0])) || (rc = parse_numbers(c)))
        return rc;
    if ((rc = split_keys(c->fix, c->keybuf[0], sizeof c->keybuf[0], c->keys[0], &c->nkeys[0], "--fix")) ||
        (rc = split_keys(c->free_keys, c->keybuf[1], sizeof c->keybuf[1], c->keys[1], &c->nkeys[1], "--free")))
        return rc;
    c->opts.fix = c->keys[0];
    c->opts.nfix = c->nkeys[0];
    c->opts.free_keys = c->keys[1];
    c->opts.nfree = c->nkeys[1];
    return load_base(c);
}

/* ---- summary on stdout ---------------------------------------------------------- */

static void print_params(const smc_calibration *c)
{
    printf("%-22s %14s %12s  %s\n", "parameter", "value", "std_error", "role, flags / note");
    for (size_t j = 0; j < c->npar; j++) {
        char flags[160];
        smc_fit_flags_text(c->fit.flags[j] & ~SMC_FIT_FIXED, flags, sizeof flags);
        char se[32] = "-";
        if (isfinite(c->fit.se[j]))
            snprintf(se, sizeof se, "%.3g", c->fit.se[j]);
        printf("%-22s %14.6g %12s  %s%s%s\n", c->par[j].key, c->fit.x[j], se, cal_role_name(c->par[j].role),
               flags[0] || c->par[j].note[0] ? ": " : "", flags[0] ? flags : c->par[j].note);
    }
}

static void print_identifiability(const smc_calibration *c)
{
    char list[1024] = "";
    for (size_t j = 0; j < c->npar; j++) {
        int fl = c->fit.flags[j] & ~(SMC_FIT_FIXED | SMC_FIT_UNDETERMINED);
        if (!(c->fit.flags[j] & ~SMC_FIT_FIXED))
            continue;
        char f[160] = "";
        smc_fit_flags_text(fl, f, sizeof f);
        snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s%s%s%s", list[0] ? ", " : "", c->par[j].key,
                 f[0] ? " (" : "", f, f[0] ? ")" : "");
    }
    printf("condition number of J^T J (column-scaled) = %.3g\n", c->fit.cond);
    if (c->fit.identifiable)
        printf("every fitted parameter is determined by these data\n");
    else
        printf("NOT identifiable from these data: %s%s\n", list[0] ? list : "ill-conditioned fit",
               c->fit.cond > 1e10 ? " (condition number above 1e10)" : "");
    if (c->note[0])
        printf("note: %s\n", c->note);
}

static void print_smp(const cal_report *r)
{
    printf("data: %s, %zu rows\n", r->dma->path, r->dma->n);
    if (r->has_tg)
        printf("T_g from the tan delta peak = %.3f degC (tan delta %.4g)\n", r->Tg_peak_C, r->tan_peak);
    printf("%-8s %18s %12s %22s\n", "mixture", "rms_log10(E/E')", "aic", "T(zeta_g = 1/2) degC");
    for (size_t k = 0; k < r->nfits; k++)
        printf("%-8s %18.6g %12.2f %22.2f%s\n", r->fit_names[k], r->fits[k].fit.rms, r->fits[k].fit.aic,
               cal_zeta_half_C(&r->fits[k].params.smp), k == r->written ? "   <- written to calibration.ini" : "");
    print_params(&r->fits[r->written]);
    print_identifiability(&r->fits[r->written]);
    size_t o = 1 - r->written;
    if (fabs(r->fits[o].fit.rms - r->fits[r->written].fit.rms) <= 0.01 * r->fits[o].fit.rms)
        printf("note: both mixtures fit equally well (in [T_l, T_h] both give the same family of E'(T) curves);\n"
               "      they differ in the glassy fraction zeta_g(T), which the frozen strain follows\n");
    else if (r->fits[o].fit.rms < r->fits[r->written].fit.rms)
        printf("note: smp.mixture = %s fits better; the law is not changed: pass --mixture %s to write it\n",
               r->fit_names[o], r->fit_names[o]);
}

static void print_temps(const char *what, const smc_ttemps *t)
{
    printf("  %-20s M_s %7.2f  M_f %7.2f  A_s %7.2f  A_f %7.2f degC\n", what, t->Ms_C, t->Mf_C, t->As_C, t->Af_C);
}

/* "stress 100.02 MPa" or, for a followed column, its range. */
static void stress_text(const smc_isobaric *d, char *buf, size_t len)
{
    if (d->stress_followed)
        snprintf(buf, len, "stress followed, %.2f-%.2f MPa (mean %.2f)", d->stress_min_MPa, d->stress_max_MPa,
                 d->stress_mean_MPa);
    else
        snprintf(buf, len, "stress %.2f MPa", d->stress_mean_MPa);
}

static void print_sma(const cal_report *r)
{
    const smc_calibration *c = &r->fits[0];
    for (size_t j = 0; j < r->nsets; j++) {
        char st[96];
        stress_text(&r->sets[j], st, sizeof st);
        printf("data: %s, %zu rows, %s: strain rms %.6g\n", r->sets[j].path, r->sets[j].n, st, r->cmp[j].rms_strain);
        print_temps("tangent, measured", &r->cmp[j].measured);
        print_temps("tangent, fit", &r->cmp[j].model);
    }
    if (r->dsc_path)
        print_temps("DSC (zero stress)", r->dsc);
    printf("strain rms = %.6g over %zu rows (aic %.2f)\n", c->fit.rms, c->fit.n, c->fit.aic);
    print_params(c);
    print_identifiability(c);
}

/* ---- the two laws ------------------------------------------------------------------ */

static int fail(const smc_error *err, int status)
{
    return smc_cli_fail("calibrate", err, smc_cli_exit_code(status));
}

static int finish(cal_args *c, cal_report *r, void (*print)(const cal_report *))
{
    smc_error err = {0, ""};
    const char *dir = c->a.out ? c->a.out : "out/calibrate";
    int rc = cal_write_outputs("calibrate", dir, r, &err);
    if (rc)
        return fail(&err, rc);
    print(r);
    printf("out = %s\n", dir);
    return SMC_EXIT_OK;
}

static int calibrate_smp(cal_args *c)
{
    static const char *const names[2] = {"reuss", "voigt"};
    smc_error err = {0, ""};
    smc_dma d;
    smc_calibration fits[2];
    memset(fits, 0, sizeof fits);
    cal_report r = {.law = "smp", .base_config = c->config, .fits = fits, .fit_names = names, .nfits = 2, .dma = &d};
    r.written = c->mixture ? !strcmp(c->mixture, "voigt") : (size_t)(c->base.smp.mixture == SMC_MIX_VOIGT);
    int rc = smc_dma_read(c->dma, &d, &err);
    if (rc == SMC_OK)
        r.has_tg = smc_dma_tan_delta_peak(&d, &r.Tg_peak_C, &r.tan_peak, NULL) == SMC_OK;
    for (int k = 0; rc == SMC_OK && k < 2; k++)
        rc = smc_calibrate_smp(&c->base, &d, k == 0 ? SMC_MIX_REUSS : SMC_MIX_VOIGT, &c->opts, &fits[k], &err);
    int ex = rc ? fail(&err, rc) : finish(c, &r, print_smp);
    smc_calibration_clear(&fits[0]);
    smc_calibration_clear(&fits[1]);
    smc_dma_clear(&d);
    return ex;
}

static int read_sma_inputs(cal_args *c, smc_isobaric *sets, smc_dsc *dsc, smc_ttemps *t, smc_error *err)
{
    int rc = SMC_OK;
    for (size_t j = 0; rc == SMC_OK && j < c->niso; j++)
        rc = smc_isobaric_read(c->iso[j], &sets[j], err);
    if (rc == SMC_OK && c->dsc)
        rc = smc_dsc_read(c->dsc, dsc, err);
    if (rc == SMC_OK && c->dsc)
        rc = smc_dsc_temps(dsc, t, err);
    return rc;
}

static int calibrate_sma(cal_args *c)
{
    smc_error err = {0, ""};
    smc_isobaric sets[SMC_CAL_MAX_SETS];
    smc_isobaric_cmp cmp[SMC_CAL_MAX_SETS];
    smc_dsc dsc;
    smc_ttemps t;
    smc_calibration fit;
    memset(sets, 0, sizeof sets);
    memset(&dsc, 0, sizeof dsc);
    memset(&fit, 0, sizeof fit);
    cal_report r = {.law = "sma", .base_config = c->config, .fits = &fit, .nfits = 1, .sets = sets,
                    .nsets = c->niso, .cmp = cmp, .dsc_path = c->dsc, .dsc = &t};
    int rc = read_sma_inputs(c, sets, &dsc, &t, &err);
    if (rc == SMC_OK)
        rc = smc_calibrate_sma(&c->base, sets, c->niso, c->dsc ? &t : NULL, &c->opts, &fit, &err);
    for (size_t j = 0; rc == SMC_OK && j < c->niso; j++)
        rc = smc_isobaric_compare_test(&fit.params.sma, &sets[j], &cmp[j], &err);
    int ex = rc ? fail(&err, rc) : finish(c, &r, print_sma);
    smc_calibration_clear(&fit);
    for (size_t j = 0; j < c->niso; j++)
        smc_isobaric_clear(&sets[j]);
    smc_dsc_clear(&dsc);
    return ex;
}

int smc_cmd_calibrate(int argc, char **argv)
{
    cal_args *c = calloc(1, sizeof *c);
    if (!c) {
        fprintf(stderr, "smc calibrate: out of memory\n");
        return SMC_EXIT_RUNTIME;
    }
    smc_logger lg = smc_cli_logger("calibrate", SMC_LOG_WARN);
    c->opts = smc_cal_opts_default();
    c->opts.log = &lg;
    int rc = parse_args(argc, argv, c);
    if (rc == SMC_EXIT_OK)
        rc = !strcmp(c->a.pos[0], "smp") ? calibrate_smp(c) : calibrate_sma(c);
    free(c);
    return rc;
}
