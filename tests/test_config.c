/* Config files and --set: every kind of bad input gets a message naming the
 * file, line and key; the writer round-trips; configs/paper.ini and
 * configs/README.md cover the whole registry. */
#include <criterion/criterion.h>
#include <ini.h>
#include <math.h>

#include "fixtures.h"
#include "smc/config.h"
#include "util/config_impl.h"

static char dir[FX_DIR];
static void setup(void) { fx_mkdtemp(dir); }
static void teardown(void) { fx_rmtree(dir); }
TestSuite(config, .init = setup, .fini = teardown);

/* Load fixture text as dir/bad.ini: must fail with code and every expected
 * fragment, and leave p untouched. */
static void expect_load_fails(int which, int code)
{
    const fx_bad *b = fx_bad_config(which);
    char path[FX_PATH];
    smc_params p, before;
    smc_error err = {0, ""};
    cr_assert_eq(fx_write(dir, "bad.ini", b->ini, path), 0);
    smc_params_default(&p);
    before = p;
    cr_assert_eq(smc_config_load(path, &p, &err), code, "code %d, message: %s", err.code, err.msg);
    for (int i = 0; i < 3; i++)
        cr_assert(strstr(err.msg, b->expect[i]), "missing '%s' in: %s", b->expect[i], err.msg);
    cr_assert_eq(memcmp(&p, &before, sizeof p), 0, "params changed by a failed load");
}

/* Every registry field of a equals that of b (text form: exact for doubles). */
static void assert_same_params(const smc_params *a, const smc_params *b)
{
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    char x[SMC_PATH_LEN], y[SMC_PATH_LEN];
    for (size_t i = 0; i < n; i++) {
        smc_param_get_text(a, &t[i], x, sizeof x);
        smc_param_get_text(b, &t[i], y, sizeof y);
        cr_assert_str_eq(x, y, "%s.%s differs", t[i].section, t[i].key);
    }
}

Test(config, unknown_section_is_named_with_line_and_suggestion)
{
    expect_load_fails(FX_UNKNOWN_SECTION, SMC_EKEY);
}

Test(config, unknown_key_is_named_with_did_you_mean)
{
    expect_load_fails(FX_UNKNOWN_KEY, SMC_EKEY);
}

Test(config, value_that_does_not_parse_names_file_line_key_and_range)
{
    expect_load_fails(FX_NOT_A_NUMBER, SMC_EPARSE);
}

Test(config, out_of_range_value_names_the_allowed_range)
{
    expect_load_fails(FX_OUT_OF_RANGE, SMC_ERANGE);
}

Test(config, mf_not_below_ms_is_rejected_naming_file_and_line)
{
    expect_load_fails(FX_MF_NOT_BELOW_MS, SMC_EINVAL);
}

Test(config, as_not_below_af_is_rejected_naming_file_and_line)
{
    expect_load_fails(FX_AS_NOT_BELOW_AF, SMC_EINVAL);
}

Test(config, tl_not_below_th_is_rejected_naming_file_and_line)
{
    expect_load_fails(FX_TL_NOT_BELOW_TH, SMC_EINVAL);
}

Test(config, duplicate_key_is_an_error_citing_the_first_line)
{
    expect_load_fails(FX_DUPLICATE_KEY, SMC_EINVAL);
}

Test(config, key_without_value_is_an_error_with_line)
{
    expect_load_fails(FX_NO_VALUE, SMC_EPARSE);
}

Test(config, line_that_is_not_key_value_is_an_error_with_line)
{
    expect_load_fails(FX_NOT_KEY_VALUE, SMC_EPARSE);
}

static void expect_text_fails(const char *ini, const char *frag1, const char *frag2)
{
    char path[FX_PATH];
    smc_params p;
    smc_error err = {0, ""};
    cr_assert_eq(fx_write(dir, "bad.ini", ini, path), 0);
    cr_assert_neq(smc_config_load(path, &p, &err), SMC_OK);
    cr_assert(strstr(err.msg, frag1), "missing '%s' in: %s", frag1, err.msg);
    cr_assert(strstr(err.msg, frag2), "missing '%s' in: %s", frag2, err.msg);
}

Test(config, empty_unknown_section_is_still_an_error)
{
    expect_text_fails("[sma]\nMs_C = 60\n\n[Geometry]\n", "bad.ini:4:", "did you mean [geometry]?");
}

Test(config, key_before_any_section_is_an_error)
{
    expect_text_fails("Ms_C = 60\n", "bad.ini:1:", "before any [section]");
}

Test(config, indented_line_is_reported_as_continuation_not_duplicate)
{
    expect_text_fails("[sma]\nMs_C = 60\n  Mf_C = 40\n", "bad.ini:3:", "continuation of [sma] Ms_C");
}

Test(config, overlong_line_is_an_error_but_long_comments_are_fine)
{
    char ini[1024];
    snprintf(ini, sizeof ini, "; %0300d\n[sma]\nMs_C = 6%0300d\n", 0, 0);
    expect_text_fails(ini, "bad.ini:3:", "line longer than");
}

Test(config, key_in_wrong_section_suggests_the_right_one)
{
    expect_text_fails("[smp]\nMs_C = 60\n", "bad.ini:2:", "did you mean 'sma.Ms_C'?");
}

Test(config, first_error_wins_when_a_file_has_several)
{
    expect_text_fails("[sma]\nMs_C = abc\nnonsense\n", "bad.ini:2:", "'abc'");
}

Test(config, missing_file_is_an_io_error_naming_it)
{
    smc_params p;
    smc_error err = {0, ""};
    cr_assert_eq(smc_config_load("no/such/file.ini", &p, &err), SMC_EIO);
    cr_assert(strstr(err.msg, "no/such/file.ini"), "%s", err.msg);
}

Test(config, inline_comments_blank_lines_and_bool_words_are_accepted)
{
    char path[FX_PATH];
    smc_params p;
    smc_error err = {0, ""};
    cr_assert_eq(fx_write(dir, "ok.ini", "; header\n\n[sma]\nMs_C = 67 ; DSC\n# hash comment\n"
                                         "stress_dependent_temps = off\nwire_shape = ROUND\n", path), 0);
    cr_assert_eq(smc_config_load(path, &p, &err), SMC_OK, "%s", err.msg);
    cr_assert_float_eq(p.sma.Ms_C, 67.0, 0.0);
    cr_assert_eq(p.sma.stress_dependent_temps, 0);
    cr_assert_eq(p.sma.wire_shape, SMC_WIRE_ROUND);
}

Test(config, relative_table_file_is_resolved_against_the_config_directory)
{
    char path[FX_PATH], want[FX_PATH + 16];
    smc_params p;
    smc_error err = {0, ""};
    cr_assert_eq(fx_write(dir, "t.ini", "[protocol]\nkind = table\ntable_file = drive.csv\n", path), 0);
    cr_assert_eq(smc_config_load(path, &p, &err), SMC_OK, "%s", err.msg);
    snprintf(want, sizeof want, "%s/drive.csv", dir);
    cr_assert_str_eq(p.protocol.table_file, want);
}

Test(config, absolute_table_file_is_kept)
{
    char path[FX_PATH];
    smc_params p;
    smc_error err = {0, ""};
    cr_assert_eq(fx_write(dir, "t.ini", "[protocol]\ntable_file = /data/drive.csv\n", path), 0);
    cr_assert_eq(smc_config_load(path, &p, &err), SMC_OK, "%s", err.msg);
    cr_assert_str_eq(p.protocol.table_file, "/data/drive.csv");
}

/* ---- --set ------------------------------------------------------------- */

static void expect_set_fails(const char *assignment, const char *frag1, const char *frag2)
{
    smc_params p;
    smc_error err = {0, ""};
    smc_params_default(&p);
    cr_assert_neq(smc_config_apply_set(&p, assignment, &err), SMC_OK, "%s accepted", assignment);
    cr_assert(strstr(err.msg, frag1), "missing '%s' in: %s", frag1, err.msg);
    cr_assert(strstr(err.msg, frag2), "missing '%s' in: %s", frag2, err.msg);
}

Test(config, set_applies_a_value_with_spaces_around)
{
    smc_params p;
    smc_error err = {0, ""};
    smc_params_default(&p);
    cr_assert_eq(smc_config_apply_set(&p, "sma.Ms_C = 61.5", &err), SMC_OK, "%s", err.msg);
    cr_assert_float_eq(p.sma.Ms_C, 61.5, 0.0);
    cr_assert_eq(smc_config_finish(&p, &err), SMC_OK, "%s", err.msg);
}

/* A list applies in order, of any length (the diagnosis's candidates and
 * the blind set pass them), and stops at the first bad assignment. */
Test(config, set_list_applies_in_order_and_stops_at_the_first_error)
{
    smc_params p;
    smc_error err = {0, ""};
    smc_params_default(&p);
    char list[4096] = "";
    for (int k = 0; k < 150; k++) /* 150 x 16 characters: beyond any fixed buffer the helpers had */
        strcat(list, k % 2 ? "sma.Ms_C=60.25  " : "smp.Tg_C=44.125 ");
    strcat(list, "sma.Ms_C=61.5");
    cr_assert_eq(smc_config_apply_sets(&p, list, &err), SMC_OK, "%s", err.msg);
    cr_expect_float_eq(p.sma.Ms_C, 61.5, 0.0);
    cr_expect_float_eq(p.smp.Tg_C, 44.125, 0.0);
    cr_assert_eq(smc_config_apply_sets(&p, "smp.Tg_C=50 sma.Ms_C=abc smp.Tg_C=60", &err), SMC_EPARSE);
    cr_expect(strstr(err.msg, "--set sma.Ms_C=abc"), "%s", err.msg);
    cr_expect_float_eq(p.smp.Tg_C, 50.0, 0.0, "the assignment after the bad one was applied");
}

Test(config, set_value_that_does_not_parse_names_the_assignment_and_range)
{
    expect_set_fails("sma.Ms_C=abc", "--set sma.Ms_C=abc: does not parse", "allowed: [-200, 400] degC");
}

Test(config, set_out_of_range_names_the_range)
{
    expect_set_fails("sma.Ms_C=1e4", "--set sma.Ms_C=1e4: out of range", "[-200, 400] degC");
}

Test(config, set_unknown_key_suggests_the_nearest)
{
    expect_set_fails("sma.Ms=60", "--set sma.Ms=60: unknown key 'Ms'", "did you mean 'sma.Ms_C'?");
}

Test(config, set_unknown_section_suggests_the_nearest)
{
    expect_set_fails("geometri.length_mm=70", "unknown section [geometri]", "did you mean [geometry]?");
}

Test(config, set_without_section_suggests_the_full_key)
{
    expect_set_fails("Ms_C=60", "expected section.key=value", "did you mean 'sma.Ms_C'?");
}

Test(config, set_without_equals_is_rejected)
{
    expect_set_fails("sma.Ms_C", "--set sma.Ms_C", "expected section.key=value");
}

Test(config, set_without_value_is_rejected)
{
    expect_set_fails("sma.Ms_C=", "--set sma.Ms_C=", "no value given");
}

Test(config, finish_rejects_a_set_made_inconsistent_by_set)
{
    smc_params p;
    smc_error err = {0, ""};
    smc_params_default(&p);
    cr_assert_eq(smc_config_apply_set(&p, "sma.Mf_C=70", &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_config_finish(&p, &err), SMC_EINVAL);
    cr_assert(strstr(err.msg, "sma.Mf_C = 70 must be below sma.Ms_C"), "%s", err.msg);
}

/* ---- writer ------------------------------------------------------------ */

static void write_and_reload(const smc_params *p, smc_params *back)
{
    char path[FX_PATH];
    smc_error err = {0, ""};
    snprintf(path, sizeof path, "%s/written.ini", dir);
    FILE *f = fopen(path, "w");
    cr_assert(f);
    cr_assert_eq(smc_config_write(p, f, &err), SMC_OK, "%s", err.msg);
    fclose(f);
    cr_assert_eq(smc_config_load(path, back, &err), SMC_OK, "%s", err.msg);
}

Test(config, written_defaults_read_back_identical)
{
    smc_params p, back;
    smc_params_default(&p);
    write_and_reload(&p, &back);
    assert_same_params(&p, &back);
}

Test(config, written_non_defaults_read_back_identical)
{
    smc_params p, back;
    smc_params_default(&p);
    p.sma.Ms_C = 60 + 0.1 + 0.2; /* needs all 17 digits */
    p.sma.E_A_MPa = 1.0 / 3.0 * 1e5;
    p.sma.wire_shape = SMC_WIRE_ROUND;
    p.sma.stress_dependent_temps = 0;
    p.sma.abs_smoothing_MPa = 1e-6;
    p.beam.elements = 77;
    p.protocol.kind = SMC_PROTOCOL_TABLE;
    snprintf(p.protocol.table_file, sizeof p.protocol.table_file, "/abs/path/drive.csv");
    snprintf(p.output.shape_times_s, sizeof p.output.shape_times_s, "0, 30.5,60");
    write_and_reload(&p, &back);
    assert_same_params(&p, &back);
}

Test(config, writer_refuses_text_the_reader_would_change)
{
    smc_params p;
    smc_error err = {0, ""};
    smc_params_default(&p);
    snprintf(p.output.shape_times_s, sizeof p.output.shape_times_s, "1 ; 2");
    FILE *f = fopen("/dev/null", "w");
    cr_assert_eq(smc_config_write(&p, f, &err), SMC_EINVAL);
    fclose(f);
    cr_assert(strstr(err.msg, "output.shape_times_s"), "%s", err.msg);
}

Test(config, written_file_comments_every_key_with_unit_and_doc)
{
    smc_params p;
    smc_error err = {0, ""};
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    smc_params_default(&p);
    cr_assert_eq(smc_config_write(&p, f, &err), SMC_OK);
    fclose(f);
    cr_assert(strstr(text, "\n[sma]\n; -, number of SMA wires"), "%s", text);
    cr_assert(strstr(text, "\n; degC, martensite start temperature at zero stress (allowed: [-200, 400] degC)\n"
                           "Ms_C = 66.42\n"), "%s", text);
    cr_assert(strstr(text, "\nE_A_MPa = 78000\n"), "%s", text);
    free(text);
}

/* ---- registry, shipped configs and docs -------------------------------- */

Test(config, registry_defaults_parse_and_are_within_bounds)
{
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    smc_params p;
    smc_params_default(&p);
    for (size_t i = 0; i < n; i++) {
        smc_error err = {0, ""};
        cr_assert_eq(smc_param_set_text(&p, &t[i], t[i].def, &err), SMC_OK, "%s", err.msg);
        if (t[i].type == SMC_PT_DOUBLE || t[i].type == SMC_PT_INT) {
            double v = smc_param_get_number(&p, &t[i]);
            cr_assert(v >= t[i].min && v <= t[i].max, "%s.%s default outside bounds", t[i].section, t[i].key);
        }
    }
}

Test(config, default_params_pass_validation)
{
    smc_params p;
    smc_error err = {0, ""};
    smc_params_default(&p);
    cr_assert_eq(smc_params_validate(&p, &err), SMC_OK, "%s", err.msg);
}

Test(config, distance_counts_transpositions_and_ignores_case)
{
    cr_assert_eq(smc_config_distance("Ms_C", "ms_c"), 0);
    cr_assert_eq(smc_config_distance("Ms_C", "sM_C"), 1);
    cr_assert_eq(smc_config_distance("length_mm", "lenght_mm"), 1);
    cr_assert_eq(smc_config_distance("", "abc"), 3);
    const char *const c[] = {"run", "material", "params"};
    cr_assert_eq(smc_config_nearest("materail", c, 3), 1);
    cr_assert_eq(smc_config_nearest("xyz", c, 3), -1);
}

static int count_key(void *user, const char *section, const char *name, const char *value)
{
    (void)value;
    int *seen = user;
    const smc_param_info *info = smc_param_find(section, name);
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    if (info)
        seen[info - t]++;
    return info != NULL;
}

static void assert_sets_every_key(const char *path)
{
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    int *seen = calloc(n, sizeof *seen);
    cr_assert_eq(ini_parse(path, count_key, seen), 0, "%s has unknown keys or bad lines", path);
    for (size_t i = 0; i < n; i++)
        cr_assert_eq(seen[i], 1, "%s sets %s.%s %d times", path, t[i].section, t[i].key, seen[i]);
    free(seen);
}

Test(config, paper_ini_sets_every_registry_key_once)
{
    assert_sets_every_key("configs/paper.ini");
    assert_sets_every_key("configs/paper-1.2mm.ini");
}

Test(config, paper_ini_holds_the_values_of_spec_section_1)
{
    smc_params p;
    smc_error err = {0, ""};
    cr_assert_eq(smc_config_load("configs/paper.ini", &p, &err), SMC_OK, "%s", err.msg);
    cr_assert_float_eq(p.geometry.thickness_mm, 2.0, 0.0);
    cr_assert_float_eq(p.sma.Ms_C, 66.42, 0.0);
    cr_assert_float_eq(p.sma.Mf_C, 45.67, 0.0);
    cr_assert_float_eq(p.sma.As_C, 56.99, 0.0);
    cr_assert_float_eq(p.sma.Af_C, 74.48, 0.0);
    cr_assert_float_eq(p.sma.H, 0.056, 0.0);
    cr_assert_float_eq(p.smp.E_g_MPa, 1668.1, 0.0);
    cr_assert_float_eq(p.smp.E_r_MPa, 1.64715, 0.0);
    cr_assert_float_eq(p.protocol.room_temperature_C, 26.0, 0.0);
    cr_assert_float_eq(p.protocol.T_max_C, 100.0, 0.0);
    cr_assert_eq(p.beam.supports, SMC_SUPPORT_PIN_ROLLER);
}

Test(config, paper_1_2mm_ini_differs_from_paper_ini_only_in_thickness)
{
    smc_params a, b;
    smc_error err = {0, ""};
    cr_assert_eq(smc_config_load("configs/paper.ini", &a, &err), SMC_OK, "%s", err.msg);
    cr_assert_eq(smc_config_load("configs/paper-1.2mm.ini", &b, &err), SMC_OK, "%s", err.msg);
    cr_assert_float_eq(b.geometry.thickness_mm, 1.2, 0.0);
    b.geometry.thickness_mm = a.geometry.thickness_mm;
    assert_same_params(&a, &b);
}

Test(config, readme_key_table_lists_every_registry_key)
{
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    char *text = fx_slurp("configs/README.md"), row[160];
    cr_assert(text, "configs/README.md is missing");
    for (size_t i = 0; i < n; i++) {
        snprintf(row, sizeof row, "| %s | %s |", t[i].section, t[i].key);
        cr_assert(strstr(text, row), "configs/README.md lacks %s.%s: rerun 'build/smc params --markdown'",
                  t[i].section, t[i].key);
    }
    free(text);
}

/* Lines of a shipped config whose comment says "registry default" must hold
 * the registry's current default (the comment would lie otherwise). */
static void assert_registry_default_comments_hold(const char *path)
{
    char *text = fx_slurp(path), section[64] = "", key[64], value[256];
    smc_params def, p;
    cr_assert(text, "%s missing", path);
    smc_params_default(&def);
    for (char *sp, *line = strtok_r(text, "\n", &sp); line; line = strtok_r(NULL, "\n", &sp)) {
        if (sscanf(line, "[%63[^]]]", section) == 1 || !strstr(line, "registry default"))
            continue;
        cr_assert_eq(sscanf(line, "%63s = %255s", key, value), 2, "%s: cannot read '%s'", path, line);
        const smc_param_info *info = smc_param_find(section, key);
        cr_assert(info, "%s: unknown %s.%s", path, section, key);
        char want[SMC_PATH_LEN], got[SMC_PATH_LEN];
        p = def;
        cr_assert_eq(smc_param_set_text(&p, info, value, NULL), SMC_OK);
        smc_param_get_text(&def, info, want, sizeof want);
        smc_param_get_text(&p, info, got, sizeof got);
        cr_assert_str_eq(got, want, "%s: %s.%s = %s is commented 'registry default' but the default is %s",
                         path, section, key, value, want);
    }
    free(text);
}

Test(config, paper_ini_registry_default_comments_match_the_registry)
{
    assert_registry_default_comments_hold("configs/paper.ini");
    assert_registry_default_comments_hold("configs/paper-1.2mm.ini");
}
