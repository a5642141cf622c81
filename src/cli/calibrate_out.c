/* Result files of smc calibrate (calibrate_out.h). */
#include "calibrate_out.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "smc/config.h"
#include "smc/io.h"
#include "util/io_impl.h"
#include "smc/smp.h"
#include "studies/fit_impl.h"

const char *cal_role_name(int role)
{
    return role == SMC_CAL_FREE ? "fitted" : role == SMC_CAL_DATA ? "from data" : "held";
}

double cal_zeta_half_C(const smc_smp_params *p)
{
    double lo = p->Tl_C, hi = p->Th_C;
    for (int i = 0; i < 60; i++) {
        double mid = 0.5 * (lo + hi);
        if (smc_smp_zeta(p, mid) > 0.5)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

/* ---- JSON helpers ----------------------------------------------------------- */

#define jnum smc_json_number

static void jkey(FILE *f, const char *indent, const char *key)
{
    fprintf(f, "%s", indent);
    smc_json_string(f, key);
    fputs(": ", f);
}

/* "key": {"k1": v1, ...} over the parameters of c; what selects the value. */
enum { J_VALUE, J_SE, J_LO, J_HI };

static void jparam_map(FILE *f, const smc_calibration *c, const char *key, int what, const char *tail)
{
    jkey(f, "    ", key);
    fputc('{', f);
    for (size_t j = 0; j < c->npar; j++) {
        double v = what == J_VALUE ? c->fit.x[j] : what == J_SE ? c->fit.se[j] : what == J_LO ? c->par[j].lo : c->par[j].hi;
        fputs(j ? ", " : "", f);
        smc_json_string(f, c->par[j].key);
        fputs(": ", f);
        jnum(f, v);
    }
    fprintf(f, "}%s\n", tail);
}

static void jtext_map(FILE *f, const smc_calibration *c, const char *key, int roles, const char *tail)
{
    jkey(f, "    ", key);
    fputc('{', f);
    for (size_t j = 0; j < c->npar; j++) {
        char flags[160];
        smc_fit_flags_text(c->fit.flags[j] & ~SMC_FIT_FIXED, flags, sizeof flags);
        fputs(j ? ", " : "", f);
        smc_json_string(f, c->par[j].key);
        fputs(": ", f);
        smc_json_string(f, roles == 0 ? cal_role_name(c->par[j].role) : roles == 1 ? flags : c->par[j].note);
    }
    fprintf(f, "}%s\n", tail);
}

static void jcorrelations(FILE *f, const smc_calibration *c)
{
    size_t np = c->npar, first = 1;
    fputs("    \"correlations\": {\"keys\": [", f);
    for (size_t j = 0; j < np; j++)
        if (c->par[j].role == SMC_CAL_FREE) {
            fputs(first ? "" : ", ", f);
            smc_json_string(f, c->par[j].key);
            first = 0;
        }
    fputs("], \"matrix\": [", f);
    first = 1;
    for (size_t i = 0; i < np; i++) {
        if (c->par[i].role != SMC_CAL_FREE)
            continue;
        fputs(first ? "[" : ", [", f);
        for (size_t j = 0, k = 0; j < np; j++)
            if (c->par[j].role == SMC_CAL_FREE) {
                fputs(k++ ? ", " : "", f);
                jnum(f, c->fit.corr[i * np + j]);
            }
        fputc(']', f);
        first = 0;
    }
    fputs("]}\n", f);
}

static void jfit(FILE *f, const smc_calibration *c, const char *name, const char *unit, int last)
{
    const smc_fit_result *r = &c->fit;
    fputs("   {\n", f);
    if (name) {
        fprintf(f, "    \"mixture\": \"%s\",\n    \"T_zeta_g_half_C\": ", name);
        jnum(f, cal_zeta_half_C(&c->params.smp));
        fputs(",\n", f);
    }
    char rms_key[64], sd_key[64];
    snprintf(rms_key, sizeof rms_key, "residual_rms_%s", unit);
    snprintf(sd_key, sizeof sd_key, "residual_sd_%s", unit);
    fprintf(f, "    \"n_points\": %zu,\n    \"n_fitted\": %zu", r->n, r->nfree);
    smc_json_numbers(f, ",\n    ", (smc_json_num[]){{rms_key, r->rms}, {sd_key, r->s}, {"aic", r->aic},
                                                   {"condition_number_JTJ_scaled", r->cond}}, 4, 10);
    fprintf(f, ",\n    \"identifiable\": %s,\n", r->identifiable ? "true" : "false");
    fprintf(f, "    \"starts\": %d,\n    \"converged_starts\": %d,\n    \"best_start\": %d,\n    \"iterations\": %d,\n",
            r->starts, r->converged, r->best_start, r->iterations);
    jparam_map(f, c, "values", J_VALUE, ",");
    jparam_map(f, c, "std_errors", J_SE, ",");
    jparam_map(f, c, "lower_bounds", J_LO, ",");
    jparam_map(f, c, "upper_bounds", J_HI, ",");
    jtext_map(f, c, "roles", 0, ",");
    jtext_map(f, c, "flags", 1, ",");
    jtext_map(f, c, "notes", 2, ",");
    jkey(f, "    ", "law_note");
    smc_json_string(f, c->note);
    fputs(",\n", f);
    jcorrelations(f, c);
    fprintf(f, "   }%s\n", last ? "" : ",");
}

static void jtemps(FILE *f, const char *key, const smc_ttemps *t, const char *tail)
{
    smc_json_num m[] = {{"Ms_C", t->Ms_C}, {"Mf_C", t->Mf_C}, {"As_C", t->As_C}, {"Af_C", t->Af_C}};
    fprintf(f, "\"%s\": {", key);
    smc_json_numbers(f, "", m, 1, 10);
    smc_json_numbers(f, ", ", m + 1, 3, 10);
    fprintf(f, "}%s", tail);
}

static void json_data_smp(FILE *f, const cal_report *r)
{
    double lo = r->dma->T_C[0], hi = lo;
    for (size_t i = 0; i < r->dma->n; i++)
        lo = fmin(lo, r->dma->T_C[i]), hi = fmax(hi, r->dma->T_C[i]);
    fputs("  \"data\": [{\"file\": ", f);
    smc_json_string(f, r->dma->path);
    fprintf(f, ", \"rows\": %zu, \"temperature_min_C\": %.6g, \"temperature_max_C\": %.6g}],\n", r->dma->n, lo, hi);
    fputs("  \"Tg_tan_delta_peak_C\": ", f);
    jnum(f, r->has_tg ? r->Tg_peak_C : NAN);
    fputs(",\n  \"tan_delta_peak\": ", f);
    jnum(f, r->has_tg ? r->tan_peak : NAN);
    fprintf(f, ",\n  \"residual\": \"log10(E_model / storage_modulus_MPa)\",\n  \"mixture_written\": \"%s\",\n",
            r->fit_names[r->written]);
}

static void json_data_sma(FILE *f, const cal_report *r)
{
    fputs("  \"data\": [\n", f);
    for (size_t j = 0; j < r->nsets; j++) {
        fputs("   {\"file\": ", f);
        smc_json_string(f, r->sets[j].path);
        fprintf(f, ", \"rows\": %zu, \"stress_mean_MPa\": %.6g, \"stress_min_MPa\": %.6g, \"stress_max_MPa\": %.6g, "
                "\"stress_followed\": %s, \"residual_rms_strain\": ", r->sets[j].n, r->sets[j].stress_mean_MPa,
                r->sets[j].stress_min_MPa, r->sets[j].stress_max_MPa, r->sets[j].stress_followed ? "true" : "false");
        jnum(f, r->cmp[j].rms_strain);
        fputs(",\n    ", f);
        jtemps(f, "tangent_measured_C", &r->cmp[j].measured, ", ");
        jtemps(f, "tangent_fit_C", &r->cmp[j].model, "}");
        fputs(j + 1 < r->nsets ? ",\n" : "\n", f);
    }
    fputs("  ],\n  \"dsc\": ", f);
    if (r->dsc_path) {
        fputs("{\"file\": ", f);
        smc_json_string(f, r->dsc_path);
        fputs(", ", f);
        jtemps(f, "tangent_C", r->dsc, "},\n");
    } else {
        fputs("null,\n", f);
    }
    fputs("  \"residual\": \"strain_model - strain_measured\",\n", f);
}

static void write_json(FILE *f, const cal_report *r)
{
    int smp = !strcmp(r->law, "smp");
    fprintf(f, "{\n  \"smc_version\": \"%s\",\n  \"law\": \"%s\",\n  \"base_config\": ", SMC_VERSION, r->law);
    if (r->base_config)
        smc_json_string(f, r->base_config);
    else
        fputs("null", f);
    fputs(",\n", f);
    if (smp)
        json_data_smp(f, r);
    else
        json_data_sma(f, r);
    fputs("  \"fits\": [\n", f);
    for (size_t k = 0; k < r->nfits; k++)
        jfit(f, &r->fits[k], r->fit_names ? r->fit_names[k] : NULL, smp ? "log10" : "strain", k + 1 == r->nfits);
    fputs("  ]\n}\n", f);
}

/* ---- CSV and INI ------------------------------------------------------------- */

static void write_csv(FILE *f, const cal_report *r)
{
    if (!strcmp(r->law, "smp")) {
        fputs("temperature_C,storage_modulus_MPa", f);
        for (size_t k = 0; k < r->nfits; k++)
            fprintf(f, ",fit_%s_MPa", r->fit_names[k]);
        fputc('\n', f);
        for (size_t i = 0; i < r->dma->n; i++) {
            fprintf(f, "%.8g,%.8g", r->dma->T_C[i], r->dma->storage_MPa[i]);
            for (size_t k = 0; k < r->nfits; k++)
                fprintf(f, ",%.8g", pow(10.0, r->fits[k].model[i]));
            fputc('\n', f);
        }
        return;
    }
    fputs("set,stress_MPa,temperature_C,strain_measured,strain_fit\n", f);
    for (size_t j = 0, off = 0; j < r->nsets; off += r->sets[j].n, j++) {
        if (j)
            fputs("\n\n", f); /* one gnuplot data set (index) per isobaric set */
        for (size_t i = 0; i < r->sets[j].n; i++) /* the stress the model ran at */
            fprintf(f, "%zu,%.6g,%.8g,%.8g,%.8g\n", j + 1,
                    r->sets[j].stress_followed ? r->sets[j].stress_MPa[i] : r->sets[j].stress_mean_MPa,
                    r->sets[j].T_C[i], r->sets[j].strain[i], r->fits[0].model[off + i]);
    }
}

static int write_ini(FILE *f, const cal_report *r, smc_error *err)
{
    const smc_calibration *c = &r->fits[r->written];
    fprintf(f, "; written by smc calibrate %s (smc %s) from", r->law, SMC_VERSION);
    if (r->dma)
        fprintf(f, " %s", r->dma->path);
    for (size_t j = 0; j < r->nsets; j++)
        fprintf(f, " %s", r->sets[j].path);
    fprintf(f, "\n; base: %s\n; values: see calibration.json (standard errors, flags)\n",
            r->base_config ? r->base_config : "registry defaults");
    if (r->fit_names)
        fprintf(f, "; smp.mixture = %s (the fit of the other mixture is in calibration.json)\n", r->fit_names[r->written]);
    if (c->note[0])
        fprintf(f, "; %s\n", c->note);
    return smc_config_write(&c->params, f, err);
}

/* ---- all or nothing ---------------------------------------------------------- */

/* Each writer returns SMC_OK or fills err: a parameter set smc_config_write
 * refuses (a text value INI cannot carry) must not leave a cut-short
 * calibration.ini behind. */
typedef int (*writer)(FILE *, const cal_report *, smc_error *);

static int w_json(FILE *f, const cal_report *r, smc_error *err)
{
    (void)err;
    write_json(f, r);
    return SMC_OK;
}

static int w_csv(FILE *f, const cal_report *r, smc_error *err)
{
    (void)err;
    write_csv(f, r);
    return SMC_OK;
}

/* The plot's label of a set: its stress, or a followed stress's range. */
static void stress_label(const smc_isobaric *d, const char *sep, char *buf, size_t len)
{
    if (d->stress_followed)
        snprintf(buf, len, "%s%.4g-%.4g", sep, d->stress_min_MPa, d->stress_max_MPa);
    else
        snprintf(buf, len, "%s%.4g", sep, d->stress_mean_MPa);
}

int cal_write_outputs(const char *cmd, const char *dir, const cal_report *r, smc_error *err)
{
    enum { NF = 3 };
    static const char *const names[NF] = {"calibration.ini", "calibration.json", "calibration.csv"};
    const writer fns[NF] = {write_ini, w_json, w_csv};
    smc_atomic_file *af[NF] = {NULL, NULL, NULL};
    int rc = smc_mkdir_p(dir, err), k;
    for (k = 0; rc == SMC_OK && k < NF; k++) {
        char path[SMC_PATH_LEN + 32];
        FILE *fp;
        snprintf(path, sizeof path, "%s/%s", dir, names[k]);
        if ((rc = smc_atomic_open(path, &af[k], &fp, err)) == SMC_OK) {
            rc = fns[k](fp, r, err);
            if (rc == SMC_OK && ferror(fp))
                rc = smc_error_set(err, SMC_EIO, "%s: write failed", path);
        }
    }
    for (k = 0; k < NF; k++) {
        if (af[k] && rc == SMC_OK)
            rc = smc_atomic_commit(af[k], err);
        else if (af[k])
            smc_atomic_abort(af[k]);
    }
    if (rc == SMC_OK) {
        char vars[64 + 32 * SMC_CAL_MAX_SETS], name[32];
        snprintf(vars, sizeof vars, "nsets=%zu; stresses='", r->nsets);
        for (size_t j = 0; j < r->nsets; j++)
            stress_label(&r->sets[j], j ? " " : "", vars + strlen(vars), sizeof vars - strlen(vars));
        snprintf(vars + strlen(vars), sizeof vars - strlen(vars), "'");
        snprintf(name, sizeof name, "calibrate-%s", r->law);
        smc_cli_plot(cmd, dir, name, vars);
    }
    return rc;
}
