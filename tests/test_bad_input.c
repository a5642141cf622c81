/* Hardening (issue 10): a table of bad inputs (configs, --set, sweeps,
 * measured runs, DMA, isobaric and DSC data, temperature tables) through the
 * program, each with its message and exit code and nothing written.  On the
 * tiny model of support/hardening.h. */
#include <criterion/logging.h>

#include "support/hardening.h"

enum bad_kind {
    B_CONFIG,   /* text is bad.ini: smc run bad.ini */
    B_SET,      /* arg is an assignment: smc run tiny.ini --set ARG */
    B_SWEEP,    /* text is bad.ini, a sweep over tiny.ini: smc sweep bad.ini */
    B_MEASURED, /* text is bad.csv, a measured run: smc diagnose tiny.ini bad.csv */
    B_DMA,      /* text is bad.csv: smc calibrate smp --dma bad.csv */
    B_ISOBARIC, /* text is bad.csv: smc calibrate sma --isobaric bad.csv */
    B_DSC,      /* text is bad.csv: smc calibrate sma --isobaric (shared data) --dsc bad.csv */
    B_TABLE     /* text is bad.csv: smc run tiny.ini with protocol.kind = table, table_file = bad.csv */
};

typedef struct bad_input {
    int kind;
    const char *text; /* the file (NULL: it does not exist) */
    const char *arg;  /* B_SET: the assignment */
    int exit;
    const char *expect[4];
} bad_input;

#define ISO_HEAD "temperature_C,strain,stress_MPa\n"
#define CYCLE10 "30,0.044,100\n50,0.044,100\n70,0.03,100\n90,0.005,100\n110,0,100\n" \
                "110,0,100\n90,0.002,100\n70,0.02,100\n50,0.04,100\n30,0.044,100\n"

static const bad_input bad_inputs[] = {
    /* configs beyond fx_bad_config's ten (added below) */
    {B_CONFIG, "Ms_C = 60\n[sma]\n", NULL, 2, {"bad.ini:1:", "key 'Ms_C' before any [section]"}},
    {B_CONFIG, "[sma]\nMs_C = 60\n  Mf_C = 40\n", NULL, 2, {"bad.ini:3:", "indented line", "continuation of [sma] Ms_C"}},
    {B_CONFIG, "[sma]\nwire_shape = hexagon\n", NULL, 2, {"bad.ini:2: [sma] wire_shape = 'hexagon'", "does not parse", "square|round"}},
    {B_CONFIG, "[beam]\nelements = 2.5\n", NULL, 2, {"bad.ini:2: [beam] elements = '2.5'", "does not parse", "integer in [1, 4096]"}},
    {B_CONFIG, "[protocol]\nkind = table\n", NULL, 2, {"bad.ini: inconsistent parameters", "protocol.kind = table needs protocol.table_file"}},
    {B_CONFIG, "[sma]\nMs_C = 6000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000"
               "0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000\n",
     NULL, 2, {"bad.ini:2:", "line longer than 198 characters"}},
    {B_CONFIG, NULL, NULL, 3, {"cannot open config", "bad.ini", "No such file"}},
    /* --set */
    {B_SET, NULL, "sma.Ms_CC=60", 2, {"--set sma.Ms_CC=60", "unknown key 'Ms_CC' in [sma]", "did you mean 'sma.Ms_C'?"}},
    {B_SET, NULL, "Ms_C=60", 2, {"--set Ms_C=60", "expected section.key=value", "did you mean 'sma.Ms_C'?"}},
    {B_SET, NULL, "sma.Ms_C", 2, {"--set sma.Ms_C", "expected section.key=value"}},
    {B_SET, NULL, "sma.Ms_C=500", 2, {"--set sma.Ms_C=500", "out of range", "allowed: [-200, 400] degC"}},
    {B_SET, NULL, "sma.Mf_C=70", 2, {"with --set: inconsistent parameters", "sma.Mf_C = 70 must be below sma.Ms_C"}},
    {B_SET, NULL, "effects.self_weight=maybe", 2, {"--set effects.self_weight=maybe", "does not parse", "off|on"}},
    /* sweep files */
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsmp.Tg = 38:46\n", NULL, 2, {"bad.ini:3:", "unknown key 'smp.Tg' in [sweep]", "did you mean 'smp.Tg_C'?"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsma.Ms_C = 70:60\n", NULL, 2, {"bad.ini:3: sma.Ms_C = '70:60'", "empty range"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsmp.Tg_C = 38:0:46\n", NULL, 2, {"bad.ini:3: smp.Tg_C", "step is zero"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsmp.Tg_C = 38:-1:46\n", NULL, 2, {"bad.ini:3: smp.Tg_C", "step -1 has the wrong sign"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\n\nsmp.Tg_C = 290:5:310\n", NULL, 2, {"bad.ini:4: smp.Tg_C", "value 305", "out of range"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nmode = zip\nsmp.Tg_C = 35, 40\nsma.Ms_C = 60, 62, 64\n", NULL, 2,
     {"bad.ini:5:", "zip needs equal lengths", "Ms_C has 3 values, smp.Tg_C 2"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nmode = lhs\nsmp.Tg_C = 38:46\n", NULL, 2, {"bad.ini:", "mode = lhs needs samples = N"}},
    {B_SWEEP, "[sweeps]\nbase = tiny.ini\n", NULL, 2, {"bad.ini:1:", "unknown section [sweeps]"}},
    {B_SWEEP, "[sweep]\nsmp.Tg_C = 38:46\n", NULL, 2, {"bad.ini:", "[sweep] needs base = CONFIG"}},
    /* some points invalid run as such (tests/test_sweep.c); all of them is an error */
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsma.Mf_C = 57:70\n", NULL, 2,
     {"every point of the sweep is invalid", "bad.ini:3: point 0 (sma.Mf_C = 57)", "sma.Mf_C = 57 must be below sma.As_C"}},
    {B_SWEEP, "[sweep]\nbase = tiny.ini\nsmp.Tg_C = 38, 40\nsmp.Tg_C = 41\n", NULL, 2, {"bad.ini:4:", "swept twice (first on line 3)"}},
    {B_SWEEP, "[sweep]\nbase = none.ini\nsmp.Tg_C = 38:46\n", NULL, 3, {"cannot open config", "none.ini"}},
    /* measured runs */
    {B_MEASURED, "time_s,deflection_mm\n0,0\n1,abc\n", NULL, 2, {"bad.csv:3:", "column 'deflection_mm' (column 2)", "'abc' is not a number"}},
    {B_MEASURED, "time_s,deflection_mm\n0,0\n1,nan\n", NULL, 2, {"bad.csv:3:", "column 'deflection_mm'", "not a finite number"}},
    {B_MEASURED, "time_s,deflection\n0,0\n1,1\n", NULL, 2, {"bad.csv:1:", "missing column 'deflection_mm'", "header: time_s,deflection"}},
    {B_MEASURED, "# a comment\ntime_s,deflection_mm\n0,0\n1,0.5\n1,0.7\n", NULL, 2, {"bad.csv:5:", "time_s = 1 does not increase"}},
    {B_MEASURED, "time_s,deflection_mm\n0,0\n1,0.5,7\n", NULL, 2, {"bad.csv:3:", "3 fields, the header has 2"}},
    {B_MEASURED, "time_s,deflection_mm\n0,0\n", NULL, 2, {"bad.csv", "needs at least 2 data rows"}},
    {B_MEASURED, "# set sma.Ms_CC = 3\ntime_s,deflection_mm\n0,0\n1,1\n", NULL, 2, {"bad.csv:1:", "unknown key 'Ms_CC' in [sma]"}},
    {B_MEASURED, NULL, NULL, 3, {"cannot open", "bad.csv"}},
    /* DMA */
    {B_DMA, "temperature_C,storage_modulus_GPa\n20,2\n40,1\n60,0.05\n", NULL, 2,
     {"bad.csv:1:", "column 'storage_modulus_GPa' (column 2) is not in the expected unit", "storage_modulus_MPa"}},
    {B_DMA, "temperature_C,storage_modulus_MPa\n20,2000\n40,-1\n60,50\n", NULL, 2,
     {"bad.csv:3:", "column 'storage_modulus_MPa' (column 2)", "must be positive"}},
    {B_DMA, "time_s,temperature_C,storage_modulus_MPa\n0,20,2000\n1,40,1000\n1,60,50\n", NULL, 2,
     {"bad.csv:4:", "column 'time_s' (column 1)", "non-monotone time"}},
    {B_DMA, "T,storage_modulus_MPa\n20,2000\n40,1000\n60,50\n", NULL, 2, {"bad.csv:1:", "missing column temperature_C", "header: T,storage_modulus_MPa"}},
    {B_DMA, "temperature_C,storage_modulus_MPa\n20,2000\n40,1000\n", NULL, 2, {"bad.csv", "2 data rows", "at least 3"}},
    /* isobaric */
    {B_ISOBARIC, "temperature_C,strain_percent,stress_MPa\n30,4.4,100\n", NULL, 2,
     {"bad.csv:1:", "column 'strain_percent' (column 2) is not in the expected unit"}},
    {B_ISOBARIC, ISO_HEAD "30,4.4,100\n", NULL, 2, {"bad.csv:2:", "column 'strain' (column 2)", "is not a strain"}},
    {B_ISOBARIC, ISO_HEAD "30,0.044,100\n50,0.044,100\n70,0.03,100\n90,0.005,100\n110,0,100\n"
                 "110,0,100\n90,0.002,100\n70,0.02,100\n50,0.04,100\n30,0.044,-300\n", NULL, 2,
     {"bad.csv", "column 'stress_MPa' varies from -300 (line 11) to 100 (line 2)", "changes sign"}},
    {B_ISOBARIC, ISO_HEAD "30,0.044,100\n40,0.044,100\n50,0.04,100\n60,0.03,100\n70,0.02,100\n"
                 "80,0.01,100\n90,0.005,100\n100,0.002,100\n110,0,100\n120,0,100\n", NULL, 2,
     {"bad.csv", "not a thermal cycle"}},
    /* DSC (after a valid isobaric file) */
    {B_DSC, "temperature_C,heat_flow_W_per_g,heating\n20,0.1,2\n", NULL, 2, {"bad.csv:2:", "column 'heating' (column 3)", "expected 1 (heating) or 0 (cooling)"}},
    {B_DSC, "temperature_K,heat_flow_W_per_g\n300,0.1\n", NULL, 2, {"bad.csv:1:", "column 'temperature_K' (column 1) is not in the expected unit"}},
    {B_DSC, "temperature_C,heat_flow_W_per_g\n20,0.1\n30,0.2\n", NULL, 2, {"bad.csv", "2 data rows", "needs at least 20"}},
    /* temperature table of the protocol */
    {B_TABLE, "time_s,temp_C\n0,26\n10,100\n", NULL, 2, {"bad.csv:1:", "missing column 'temperature_C' (header: time_s,temp_C)"}},
    {B_TABLE, "time_s,temperature_C\n0,26\n10,1e999\n", NULL, 2,
     {"bad.csv:3:", "column 'temperature_C' (column 2)", "'1e999' is not a finite number"}},
    {B_TABLE, "time_s,temperature_C\n0,26\n10,100\n5,26\n", NULL, 2, {"bad.csv", "row 3", "not after"}},
};

/* Run one bad input; out is where outputs would go (must stay empty). */
static void run_bad(const bad_input *b, const char *dir, const char *label)
{
    char cfg[FX_PATH], file[FX_PATH], out[FX_PATH], set[FX_PATH + 32], cwd[256];
    const char *args[16];
    int n = 0;
    cr_assert_eq(fx_write(dir, "tiny.ini", TINY, cfg), 0);
    const char *name = b->kind == B_CONFIG || b->kind == B_SWEEP ? "bad.ini" : "bad.csv";
    snprintf(file, sizeof file, "%s/%s", dir, name);
    unlink(file);
    if (b->text)
        cr_assert_eq(fx_write(dir, name, b->text, file), 0);
    snprintf(out, sizeof out, "%s/out", dir);
    cr_assert(getcwd(cwd, sizeof cwd));
    static char iso[512];
    snprintf(iso, sizeof iso, "%s/../shared/data/isobaric/flexinol_isobaric_100MPa.csv", cwd);
    switch (b->kind) {
    case B_CONFIG: args[n++] = "run"; args[n++] = file; break;
    case B_SET: args[n++] = "run"; args[n++] = cfg; args[n++] = "--set"; args[n++] = b->arg; break;
    case B_SWEEP: args[n++] = "sweep"; args[n++] = file; args[n++] = "--threads"; args[n++] = "1"; break;
    case B_MEASURED:
        args[n++] = "diagnose"; args[n++] = cfg; args[n++] = file; args[n++] = "--only"; args[n++] = "measurement";
        args[n++] = "--quiet";
        break;
    case B_DMA: args[n++] = "calibrate"; args[n++] = "smp"; args[n++] = "--dma"; args[n++] = file; break;
    case B_ISOBARIC: args[n++] = "calibrate"; args[n++] = "sma"; args[n++] = "--isobaric"; args[n++] = file; break;
    case B_DSC:
        args[n++] = "calibrate"; args[n++] = "sma"; args[n++] = "--isobaric"; args[n++] = iso; args[n++] = "--dsc";
        args[n++] = file;
        break;
    default:
        snprintf(set, sizeof set, "protocol.table_file=%s", file);
        args[n++] = "run"; args[n++] = cfg; args[n++] = "--set"; args[n++] = "protocol.kind=table"; args[n++] = "--set";
        args[n++] = set;
    }
    args[n++] = "--out";
    args[n++] = out;
    args[n] = NULL;
    int rc = fx_run_smc(dir, args);
    char *err = slurp_at(dir, "stderr.txt");
    cr_expect_eq(rc, b->exit, "%s: exit %d, expected %d; stderr:\n%s", label, rc, b->exit, err ? err : "");
    for (size_t k = 0; k < 4 && b->expect[k]; k++)
        cr_expect(err && strstr(err, b->expect[k]), "%s: stderr lacks '%s':\n%s", label, b->expect[k], err ? err : "");
    cr_expect_eq(fx_count(out, ""), 0, "%s: output written despite the bad input", label);
    free(err);
}

Test(bad_input, table_of_bad_configs_overrides_sweeps_and_data_files, .timeout = 120)
{
    char dir[FX_DIR], label[64];
    size_t nt = sizeof bad_inputs / sizeof bad_inputs[0], total = 0;
    fx_mkdtemp(dir);
    for (int i = 0; i < FX_NBAD; i++) { /* the ten config cases the config tests use */
        const fx_bad *fb = fx_bad_config(i);
        bad_input b = {B_CONFIG, fb->ini, NULL, 2, {fb->expect[0], fb->expect[1], fb->expect[2], NULL}};
        snprintf(label, sizeof label, "fx_bad_config(%d)", i);
        run_bad(&b, dir, label);
        total++;
    }
    for (size_t i = 0; i < nt; i++) {
        snprintf(label, sizeof label, "bad_inputs[%zu]", i);
        run_bad(&bad_inputs[i], dir, label);
        total++;
    }
    cr_log_info("%zu bad inputs: each exit code and message as expected, nothing written", total);
    cr_expect_geq(total, 30);
    fx_rmtree(dir);
}
