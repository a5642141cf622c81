/* The smc program ($SMC_BIN): help and version, exit codes, and that every
 * kind of bad config or --set stops it with status 2, a message naming the
 * file, line and key, and no output file. */
#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <math.h>

#include "fixtures.h"
#include "smc/version.h"

static char dir[FX_DIR];
static void setup(void) { fx_mkdtemp(dir); }
static void teardown(void) { fx_rmtree(dir); }
TestSuite(cli, .init = setup, .fini = teardown);

/* Run smc; its stderr (or stdout) text goes to *text (caller frees). */
static int run(const char *const *args, const char *stream, char **text)
{
    char path[FX_PATH];
    int rc = fx_run_smc(dir, args);
    snprintf(path, sizeof path, "%s/%s.txt", dir, stream);
    *text = fx_slurp(path);
    cr_assert(*text, "no %s captured", stream);
    return rc;
}

static void assert_has(const char *text, const char *frag)
{
    cr_assert(strstr(text, frag), "missing '%s' in: %s", frag, text);
}

/* smc material sma CONFIG --test dsc --out DIR/out.csv [--set SET] must exit
 * with want, print the fragments, and write no out.csv (nor a temporary). */
static void expect_no_output(const char *config, const char *set, int want, const char *const frag[3])
{
    char out[FX_PATH], *err;
    snprintf(out, sizeof out, "%s/out.csv", dir);
    const char *args[] = {"material", "sma", config, "--test", "dsc", "--out", out,
                          set ? "--set" : NULL, set, NULL};
    cr_assert_eq(run(args, "stderr", &err), want, "stderr: %s", err);
    for (int i = 0; i < 3 && frag[i]; i++)
        assert_has(err, frag[i]);
    free(err);
    cr_assert_not(fx_exists(out), "out.csv written despite the error");
    cr_assert_eq(fx_count(dir, "out.csv"), 0, "temporary output left behind");
}

static void expect_bad_config_exits_2(int which)
{
    const fx_bad *b = fx_bad_config(which);
    char path[FX_PATH];
    cr_assert_eq(fx_write(dir, "bad.ini", b->ini, path), 0);
    expect_no_output(path, NULL, 2, b->expect);
}

Test(cli, unknown_section_exits_2_without_output)
{
    expect_bad_config_exits_2(FX_UNKNOWN_SECTION);
}

Test(cli, unknown_key_exits_2_with_did_you_mean_without_output)
{
    expect_bad_config_exits_2(FX_UNKNOWN_KEY);
}

Test(cli, unparsable_value_exits_2_without_output)
{
    expect_bad_config_exits_2(FX_NOT_A_NUMBER);
}

Test(cli, out_of_range_value_exits_2_without_output)
{
    expect_bad_config_exits_2(FX_OUT_OF_RANGE);
}

Test(cli, mf_not_below_ms_exits_2_without_output)
{
    expect_bad_config_exits_2(FX_MF_NOT_BELOW_MS);
}

Test(cli, as_not_below_af_exits_2_without_output)
{
    expect_bad_config_exits_2(FX_AS_NOT_BELOW_AF);
}

Test(cli, tl_not_below_th_exits_2_without_output)
{
    expect_bad_config_exits_2(FX_TL_NOT_BELOW_TH);
}

Test(cli, duplicate_key_exits_2_without_output)
{
    expect_bad_config_exits_2(FX_DUPLICATE_KEY);
}

Test(cli, key_without_value_exits_2_without_output)
{
    expect_bad_config_exits_2(FX_NO_VALUE);
}

Test(cli, line_that_does_not_parse_exits_2_without_output)
{
    expect_bad_config_exits_2(FX_NOT_KEY_VALUE);
}

Test(cli, bad_set_value_exits_2_without_output)
{
    const char *const frag[3] = {"--set sma.Ms_C=abc: does not parse", "allowed: [-200, 400] degC", NULL};
    expect_no_output("configs/paper.ini", "sma.Ms_C=abc", 2, frag);
}

Test(cli, unknown_set_key_exits_2_with_did_you_mean)
{
    const char *const frag[3] = {"--set sma.Ms_c0=60", "did you mean 'sma.Ms_C'?", NULL};
    expect_no_output("configs/paper.ini", "sma.Ms_c0=60", 2, frag);
}

Test(cli, set_making_the_set_inconsistent_exits_2_naming_config_and_set)
{
    const char *const frag[3] = {"configs/paper.ini with --set", "sma.Mf_C = 70 must be below sma.Ms_C", NULL};
    expect_no_output("configs/paper.ini", "sma.Mf_C=70", 2, frag);
}

Test(cli, missing_config_exits_3_without_output)
{
    const char *const frag[3] = {"cannot open config", "nowhere.ini", NULL};
    expect_no_output("nowhere.ini", NULL, 3, frag);
}

/* ---- help, version, dispatch ------------------------------------------- */

Test(cli, help_and_version_exit_0)
{
    char *text;
    const char *help[] = {"--help", NULL}, *version[] = {"--version", NULL};
    cr_assert_eq(run(help, "stdout", &text), 0);
    assert_has(text, "material");
    assert_has(text, "params");
    free(text);
    cr_assert_eq(run(version, "stdout", &text), 0);
    cr_assert_str_eq(text, "smc " SMC_VERSION "\n");
    free(text);
}

Test(cli, help_command_and_command_help_print_the_usage)
{
    char *text;
    const char *a[] = {"help", "material", NULL}, *b[] = {"material", "--help", NULL},
               *c[] = {"params", "-h", NULL};
    cr_assert_eq(run(a, "stdout", &text), 0);
    assert_has(text, "usage: smc material");
    free(text);
    cr_assert_eq(run(b, "stdout", &text), 0);
    assert_has(text, "--stress-MPa");
    free(text);
    cr_assert_eq(run(c, "stdout", &text), 0);
    assert_has(text, "usage: smc params");
    free(text);
}

Test(cli, no_command_is_a_usage_error)
{
    char *text;
    const char *none[] = {NULL};
    cr_assert_eq(run(none, "stderr", &text), 2);
    assert_has(text, "usage: smc");
    free(text);
}

Test(cli, unknown_command_exits_2_with_did_you_mean)
{
    char *text;
    const char *a[] = {"materail", NULL}, *b[] = {"help", "parms", NULL};
    cr_assert_eq(run(a, "stderr", &text), 2);
    assert_has(text, "unknown command 'materail'; did you mean 'material'?");
    free(text);
    cr_assert_eq(run(b, "stderr", &text), 2);
    assert_has(text, "did you mean 'params'?");
    free(text);
}

Test(cli, unknown_option_exits_2_with_did_you_mean)
{
    char *text;
    const char *a[] = {"material", "sma", "configs/paper.ini", "--test", "dsc", "--stres-MPa", "5", NULL};
    cr_assert_eq(run(a, "stderr", &text), 2);
    assert_has(text, "unknown option '--stres-MPa'; did you mean '--stress-MPa'?");
    free(text);
}

/* ---- material ---------------------------------------------------------- */

Test(cli, material_test_of_the_wrong_material_exits_2)
{
    char *text;
    const char *a[] = {"material", "smp", "configs/paper.ini", "--test", "dsc", NULL},
               *b[] = {"material", "sma", "configs/paper.ini", "--test", "shape-memory", NULL};
    cr_assert_eq(run(a, "stderr", &text), 2);
    assert_has(text, "smp has no test 'dsc'; smp supports --test shape-memory");
    free(text);
    cr_assert_eq(run(b, "stderr", &text), 2);
    assert_has(text, "sma supports --test dsc|actuation|pseudoelastic");
    free(text);
}

Test(cli, material_option_that_does_not_apply_exits_2)
{
    char *text;
    const char *a[] = {"material", "sma", "configs/paper.ini", "--test", "dsc", "--strain", "0.01", NULL};
    cr_assert_eq(run(a, "stderr", &text), 2);
    assert_has(text, "--strain does not apply to --test dsc");
    free(text);
}

Test(cli, material_non_numeric_option_exits_2)
{
    char *text;
    const char *a[] = {"material", "sma", "configs/paper.ini", "--test", "dsc", "--step-C", "fine", NULL};
    cr_assert_eq(run(a, "stderr", &text), 2);
    assert_has(text, "--step-C 'fine' is not a number");
    free(text);
}

Test(cli, material_dsc_writes_a_csv_with_units_in_the_header)
{
    char out[FX_PATH], *text;
    snprintf(out, sizeof out, "%s/sub/dsc.csv", dir);
    const char *a[] = {"material", "sma", "configs/paper.ini", "--test", "dsc", "--step-C", "1",
                       "--out", out, NULL};
    cr_assert_eq(run(a, "stderr", &text), 0, "%s", text);
    free(text);
    text = fx_slurp(out);
    cr_assert(text);
    cr_assert_eq(strncmp(text, "step,temperature_C,stress_MPa,strain,xi,eps_t\n0,", 48), 0, "%.80s", text);
    free(text);
    char sub[FX_PATH];
    snprintf(sub, sizeof sub, "%s/sub", dir);
    cr_assert_eq(fx_count(sub, ""), 1, "temporary output left behind");
}

/* sma.kinetics = brinson through the CLI (issue 22): the DSC cooling leg from
 * austenite follows xi = (cos(pi (T - M_f)/(M_s - M_f)) + 1)/2 inside the band
 * (paper.ini: M_s 66.42, M_f 45.67) within 1e-8 (measured 3.8e-10: the CSV prints 9 digits). */
Test(cli, material_dsc_follows_the_brinson_cosine_issue22)
{
    char *text;
    const char *a[] = {"material", "sma", "configs/paper.ini", "--test", "dsc", "--step-C", "1", "--set",
                       "sma.kinetics=brinson", NULL};
    cr_assert_eq(run(a, "stderr", &text), 0, "%s", text);
    free(text);
    char path[FX_PATH];
    snprintf(path, sizeof path, "%s/stdout.txt", dir);
    text = fx_slurp(path);
    cr_assert(text);
    const double Ms = 66.42, Mf = 45.67;
    double prevT = 1e9, worst = 0;
    int inside = 0;
    for (char *line = strchr(text, '\n'); line && line[1]; line = strchr(line + 1, '\n')) {
        int step;
        double T, sg, eps, xi, et;
        if (sscanf(line + 1, "%d,%lf,%lf,%lf,%lf,%lf", &step, &T, &sg, &eps, &xi, &et) != 6)
            continue;
        if (T > prevT)
            break; /* the heating leg */
        prevT = T;
        if (T < Ms && T > Mf) {
            double ref = 0.5 * (cos(3.14159265358979323846 * (T - Mf) / (Ms - Mf)) + 1.0);
            worst = fmax(worst, fabs(xi - ref));
            inside++;
        }
    }
    cr_log_info("brinson DSC cooling: %d rows inside the band, max |xi - cosine| %.3g", inside, worst);
    cr_expect_geq(inside, 15);
    cr_expect_lt(worst, 1e-8, "brinson DSC off the cosine by %g", worst);
    free(text);
}

Test(cli, material_shape_memory_reports_fixity_on_stderr_not_in_the_csv)
{
    char *text;
    const char *a[] = {"material", "smp", "configs/paper.ini", "--test", "shape-memory", "--step-C", "1", NULL};
    cr_assert_eq(run(a, "stderr", &text), 0, "%s", text);
    assert_has(text, "shape fixity = ");
    assert_has(text, "shape recovery = ");
    free(text);
    char path[FX_PATH];
    snprintf(path, sizeof path, "%s/stdout.txt", dir);
    text = fx_slurp(path);
    cr_assert_eq(strncmp(text, "step,stage,temperature_C,stress_MPa,strain,eps_in,zeta_g\n", 56), 0);
    cr_assert_null(strstr(text, "fixity"));
    free(text);
}

Test(cli, params_markdown_lists_registry_keys_with_units)
{
    char *text;
    const char *a[] = {"params", "--markdown", NULL};
    cr_assert_eq(run(a, "stdout", &text), 0);
    assert_has(text, "| section | key | unit | default | allowed | doc | plausible (warns outside) |");
    assert_has(text, "| [500, 5000] MPa: polyurethane SMP glassy modulus");
    assert_has(text, "| sma | Ms_C | degC | 66.42 | [-200, 400] degC |");
    assert_has(text, "one of square\\|round");
    free(text);
}

Test(cli, readme_key_table_is_the_current_output_of_params_markdown)
{
    char *table, *readme = fx_slurp("configs/README.md");
    const char *a[] = {"params", "--markdown", NULL};
    cr_assert(readme, "configs/README.md is missing");
    cr_assert_eq(run(a, "stdout", &table), 0);
    const char *marker = strstr(readme, "<!-- generated by build/smc params --markdown");
    cr_assert(marker, "configs/README.md lacks the generated-table marker");
    const char *body = strchr(marker, '\n');
    cr_assert(body && !strcmp(body + 1, table),
              "configs/README.md key table is stale: regenerate it as its 'All keys' section says");
    free(table);
    free(readme);
}
