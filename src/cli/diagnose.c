/* smc diagnose CONFIG DATA.csv [DATA2.csv ...] [--holdout DATAk.csv ...] [--out DIR]:
 * the sim-to-real gap diagnosis of smc/diagnose.h and its result files
 * (diagnosis.json, report.md, series.csv, phases.csv, two plots). */
#include <ctype.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cli.h"
#include "commands.h"
#include "smc/diagnose.h"
#include "studies/diagnose_impl.h"
#include "smc/fit.h"
#include "studies/fit_impl.h"
#include "smc/io.h"
#include "util/io_impl.h"
#include "studies/warn.h"

#define MAX_RUNS 64

typedef struct {
    const char *train[MAX_RUNS], *hold[MAX_RUNS];
    int ntrain, nhold;
} run_files;

/* Take "--holdout F1 F2 ..." (up to the next option) out of argv. */
static int split_holdout(int argc, char **argv, char **rest, int *nrest, run_files *rf)
{
    int in_hold = 0;
    *nrest = 0;
    for (int i = 0; i < argc; i++) {
        if (!strcmp(argv[i], "--holdout")) {
            in_hold = 1;
            continue;
        }
        if (in_hold && argv[i][0] != '-') {
            if (rf->nhold == MAX_RUNS)
                return smc_cli_usage("diagnose", "at most %d held-out runs", MAX_RUNS);
            rf->hold[rf->nhold++] = argv[i];
            continue;
        }
        in_hold = 0;
        rest[(*nrest)++] = argv[i];
    }
    return SMC_EXIT_OK;
}

static void free_runs(smc_measured **m, int n)
{
    for (int i = 0; i < n; i++)
        smc_measured_free(m[i]);
}

static int read_runs(const char *const *paths, int n, smc_measured **out)
{
    for (int i = 0; i < n; i++) {
        smc_error err = {0, ""};
        int rc = smc_measured_read(paths[i], &out[i], &err);
        if (rc) {
            free_runs(out, i);
            return smc_cli_fail("diagnose", &err, smc_cli_exit_code(rc));
        }
    }
    return SMC_EXIT_OK;
}

/* ---- diagnosis.json ---- */

/* ", \"key\": value" (value null when not finite). */
static void jfield(FILE *f, const char *key, double v)
{
    fprintf(f, ", \"%s\": ", key);
    smc_json_number(f, v);
}

/* One row of a block, `    "name": {LEAD, "k": v, ...}` (a comma unless
 * last; with an empty LEAD the first member comes first). */
static void jrow(FILE *f, const char *name, const char *lead, const smc_json_num *m, size_t n, int last)
{
    size_t k = *lead ? 0 : 1;
    fprintf(f, "    \"%s\": {%s", name, lead);
    smc_json_numbers(f, "", m, k, 10);
    smc_json_numbers(f, ", ", m + k, n - k, 10);
    fprintf(f, "}%s\n", last ? "" : ",");
}

static void jgap_phases(FILE *f, const smc_diag_gap *b, const smc_diag_gap *a)
{
    fputs("  \"phases\": {\n", f);
    for (int ph = 0; ph < SMC_DIAG_NPHASE; ph++) {
        char lead[64];
        snprintf(lead, sizeof lead, "\"samples\": %zu", b->ph_n[ph]);
        smc_json_num m[] = {{"bias_mm", b->ph_bias_mm[ph]}, {"rms_mm", b->ph_rms_mm[ph]}, {"share", b->ph_share[ph]},
                            {"rms_after_mm", a ? a->ph_rms_mm[ph] : NAN}, {"share_after", a ? a->ph_share[ph] : NAN}};
        jrow(f, smc_diag_phase_name(ph), lead, m, 5, ph + 1 == SMC_DIAG_NPHASE);
    }
    fputs("  },\n", f);
}

static void jfeatures(FILE *f, const smc_diag_gap *b, const smc_diag_gap *a)
{
    fputs("  \"features\": {\n", f);
    for (int ft = 0; ft < SMC_DIAG_NFEAT; ft++) {
        smc_json_num m[] = {{"data", b->ft_data[ft]}, {"nominal", b->ft_model[ft]}, {"error", b->ft_err[ft]},
                            {"relative_error", b->ft_rel[ft]}, {"corrected", a ? a->ft_model[ft] : NAN},
                            {"error_after", a ? a->ft_err[ft] : NAN}};
        jrow(f, smc_diag_feature_name(ft), "", m, 6, ft + 1 == SMC_DIAG_NFEAT);
    }
    fputs("  },\n", f);
}

static void jparams(FILE *f, const smc_diag_candidate *c)
{
    fputs("\"params\": {", f);
    for (size_t j = 0; j < c->np; j++) {
        char flags[160];
        smc_fit_flags_text(c->flags[j], flags, sizeof flags);
        fprintf(f, "%s\"%s\": {\"value\": ", j ? ", " : "", c->key[j]);
        smc_json_number(f, c->x[j]);
        jfield(f, "std_error", c->se[j]);
        jfield(f, "lower", c->lo[j]);
        jfield(f, "upper", c->hi[j]);
        fprintf(f, ", \"nuisance\": %s", c->nuisance[j] ? "true" : "false");
        if (c->nuisance[j]) {
            jfield(f, "prior_mean", c->prior_mean[j]);
            jfield(f, "prior_sd", c->prior_sd[j]);
        }
        fputs(", \"flags\": ", f);
        smc_json_string(f, flags);
        fputc('}', f);
    }
    fputs("}, \"correlations\": [", f);
    for (size_t j = 0; j < c->np; j++) {
        fputs(j ? ", [" : "[", f);
        for (size_t l = 0; l < c->np; l++) {
            fputs(l ? ", " : "", f);
            smc_json_number(f, c->corr[j * c->np + l]);
        }
        fputc(']', f);
    }
    fputs("]", f);
}

static void jcandidate(FILE *f, const smc_diagnosis *d, size_t i, size_t nhold, int last)
{
    const smc_diag_candidate *c = &d->cand[i];
    char text[1024];
    fputs("    {\"effect\": ", f);
    smc_json_string(f, c->name);
    smc_diag_candidate_help(d, i, text, sizeof text);
    fputs(", \"help\": ", f);
    smc_json_string(f, text);
    smc_diag_not_identifiable(c, 0, text, sizeof text);
    fputs(", \"not_identifiable\": ", f);
    smc_json_string(f, text);
    fputs(", \"sets\": ", f);
    smc_json_string(f, c->sets);
    fprintf(f, ", \"status\": \"%s\", \"message\": ", c->status ? "failed" : "ok");
    smc_json_string(f, c->msg);
    fprintf(f, ", \"no_signature\": %s", c->no_signature ? "true" : "false");
    jfield(f, "rms_after_mm", c->status ? NAN : c->after.rms_mm);
    jfield(f, "residual_lag1_autocorrelation", c->status ? NAN : c->after.lag1);
    jfield(f, "shrink_pct", c->status ? NAN : c->shrink_pct);
    jfield(f, "delta_bic", c->status ? NAN : c->delta_bic);
    jfield(f, "evidence", c->status ? NAN : c->evidence);
    jfield(f, "delta_vs_nominal_refit", c->status ? NAN : c->delta_refit);
    jfield(f, "shrink_vs_nominal_refit_pct", c->status ? NAN : c->shrink_refit_pct);
    jfield(f, "holdout_rms_mm", c->status || !nhold ? NAN : sqrt(c->rss_hold / (double)nhold));
    fprintf(f, ", \"polished\": %s, \"evaluated_only\": %s, \"pair_not_over_parts\": %s, \"effect_on_bound\": %s, "
               "\"discretisation\": ", c->polished ? "true" : "false", c->evaluate_only ? "true" : "false",
            c->not_over_parts ? "true" : "false", c->effect_on_bound ? "true" : "false");
    smc_json_string(f, c->discretisation);
    jfield(f, "bic_independent_samples", c->status ? NAN : c->bic);
    jfield(f, "aic", c->status ? NAN : c->aic);
    jfield(f, "condition_number", c->cond);
    fprintf(f, ", \"identifiable\": %s, \"dominant_phase_after\": \"%s\", ", c->identifiable ? "true" : "false",
            c->status ? "" : smc_diag_phase_name(c->after.dominant_phase));
    jparams(f, c);
    fprintf(f, ", \"model_runs\": %ld, \"wall_s\": ", c->model_runs);
    smc_json_number(f, c->wall_s);
    fprintf(f, "}%s\n", last ? "" : ",");
}

static const smc_diag_candidate *winner(const smc_diagnosis *d)
{
    return d->best >= 0 ? &d->cand[d->best] : NULL;
}

static void jholdout(FILE *f, const smc_diagnosis *d, const run_files *rf)
{
    fputs("  \"holdout\": {\"runs\": [", f);
    for (int i = 0; i < rf->nhold; i++) {
        fputs(i ? ", " : "", f);
        smc_json_string(f, rf->hold[i]);
    }
    fputc(']', f);
    jfield(f, "rms_before_mm", d->nhold ? d->hold_before.rms_mm : NAN);
    jfield(f, "rms_after_mm", d->nhold ? d->hold_after.rms_mm : NAN);
    jfield(f, "shrink_pct", d->nhold ? d->hold_shrink_pct : NAN);
    jfield(f, "noise_mm", d->nhold ? d->hold_noise_mm : NAN);
    fprintf(f, ", \"not_transferred\": %s},\n", d->nhold && d->hold_not_transferred ? "true" : "false");
}

static int write_json(FILE *f, const smc_diagnosis *d, const run_files *rf)
{
    const smc_diag_candidate *w = winner(d);
    fputs("{\n  \"training_runs\": [", f);
    for (int i = 0; i < rf->ntrain; i++) {
        fputs(i ? ", " : "", f);
        smc_json_string(f, rf->train[i]);
    }
    fputs("]", f);
    smc_json_numbers(f, ",\n  ", (smc_json_num[]){{"gap_rms_mm", d->before.rms_mm}, {"gap_bias_mm", d->before.bias_mm},
                                                 {"noise_mm", d->noise_mm}, {"gap_lag1_autocorrelation", d->before.lag1}},
                     4, 10);
    fprintf(f, ",\n  \"samples\": %zu,\n  \"dominant_phase\": \"%s\",\n  \"dominant_feature\": \"%s\",\n", d->before.n,
            smc_diag_phase_name(d->before.dominant_phase), smc_diag_feature_name(d->before.dominant_feature));
    jgap_phases(f, &d->before, w ? &w->after : NULL);
    jfeatures(f, &d->before, w ? &w->after : NULL);
    fprintf(f, "  \"verdict\": \"%s\",\n  \"best_effect\": ", smc_diag_verdict_name(d->verdict));
    smc_json_string(f, w ? w->name : "unexplained");
    smc_json_numbers(f, ",\n  ", (smc_json_num[]){{"rms_after_mm", w ? w->after.rms_mm : NAN},
                                                 {"shrink_pct", w ? w->shrink_pct : NAN},
                                                 {"margin_bic", w ? d->margin_bic : NAN}}, 3, 10);
    fprintf(f, ",\n  \"low_confidence\": %s,\n  \"confidence\": \"%s\",\n  \"rival\": ", w && d->low_confidence ? "true" : "false",
            w ? d->confidence : "none");
    smc_json_string(f, w && d->rival >= 0 ? d->cand[d->rival].name : "");
    fputs(",\n  \"downgraded_because\": ", f);
    smc_json_string(f, d->downgrade);
    fputs(",\n  \"effective_samples\": ", f);
    smc_json_number(f, d->n_eff);
    fputs(",\n  \"effective_lag1_autocorrelation\": ", f);
    smc_json_number(f, d->rho_eff);
    fprintf(f, ",\n  \"spikes_replaced\": %zu,\n  \"cycle_drift_mm\": ", d->noutliers);
    smc_json_number(f, d->cycle_drift_mm);
    fputs(",\n", f);
    jholdout(f, d, rf);
    fputs("  \"ranking\": [\n", f);
    for (size_t i = 0; i < d->ncand; i++)
        jcandidate(f, d, i, d->hold_before.n, i + 1 == d->ncand);
    fputs("  ],\n  \"wall_time_s\": ", f);
    smc_json_number(f, d->wall_s);
    fputs("\n}\n", f);
    return ferror(f) ? SMC_EIO : SMC_OK;
}

/* ---- report.md ---- */

/* A table cell's text: "|" escaped (fit flags say "se > |value|"). */
static void md_cell(FILE *f, const char *text)
{
    for (const char *t = text; *t; t++) {
        if (*t == '|')
            fputc('\\', f);
        fputc(*t, f);
    }
}

static void md_phases(FILE *f, const smc_diagnosis *d, const smc_diag_candidate *w)
{
    fputs("| phase | samples | bias before (mm) | RMS before (mm) | share before | RMS after (mm) | share after |\n"
          "|---|---|---|---|---|---|---|\n", f);
    for (int ph = 0; ph < SMC_DIAG_NPHASE; ph++) {
        if (!d->before.ph_n[ph])
            continue;
        fprintf(f, "| %s | %zu | %+.4f | %.4f | %.1f %% |", smc_diag_phase_name(ph), d->before.ph_n[ph],
                d->before.ph_bias_mm[ph], d->before.ph_rms_mm[ph], 100 * d->before.ph_share[ph]);
        if (w)
            fprintf(f, " %.4f | %.1f %% |\n", w->after.ph_rms_mm[ph], 100 * w->after.ph_share[ph]);
        else
            fputs(" - | - |\n", f);
    }
}

static void md_features(FILE *f, const smc_diagnosis *d, const smc_diag_candidate *w)
{
    fputs("\n| feature | data | nominal | error | corrected | error after |\n|---|---|---|---|---|---|\n", f);
    for (int ft = 0; ft < SMC_DIAG_NFEAT; ft++) {
        fprintf(f, "| %s | %.4g | %.4g | %.3g |", smc_diag_feature_name(ft), d->before.ft_data[ft],
                d->before.ft_model[ft], d->before.ft_err[ft]);
        if (w)
            fprintf(f, " %.4g | %.3g |\n", w->after.ft_model[ft], w->after.ft_err[ft]);
        else
            fputs(" - | - |\n", f);
    }
}

/* A fitted parameter: value ± standard error, or why it has none. */
static void md_param(FILE *f, const smc_diag_candidate *c, size_t j)
{
    fprintf(f, "%s%s%s = %.4g", j ? "; " : "", c->nuisance[j] ? "*" : "", c->key[j], c->x[j]);
    if (isfinite(c->se[j])) {
        fprintf(f, " ± %.2g", c->se[j]);
        return;
    }
    char flags[160];
    smc_fit_flags_text(c->flags[j], flags, sizeof flags);
    fputs(" (", f);
    md_cell(f, flags[0] ? flags : "not fitted");
    fputc(')', f);
}

static void md_ranking(FILE *f, const smc_diagnosis *d)
{
    fputs("\n| rank | candidate | RMS after (mm) | shrink | Δ evidence | fitted parameters (± standard error; * nuisance) | "
          "does it help? |\n|---|---|---|---|---|---|---|\n", f);
    for (size_t i = 0; i < d->ncand; i++) {
        const smc_diag_candidate *c = &d->cand[i];
        char why[1024];
        smc_diag_candidate_help(d, i, why, sizeof why);
        if (c->status)
            fprintf(f, "| - | %s | - | - | - | - | ", c->name);
        else
            fprintf(f, "| %zu | %s | %.4f | %.1f %% | %.1f | ", i + 1, c->name, c->after.rms_mm, c->shrink_pct,
                    c->delta_refit);
        for (size_t j = 0; !c->status && j < c->np; j++)
            md_param(f, c, j);
        fputs(c->status ? "" : " | ", f);
        md_cell(f, why);
        fputs(" |\n", f);
    }
}

/* |z| of a nuisance's move from its prior mean, in prior sd. */
static double prior_z(const smc_diag_candidate *c, size_t j)
{
    return fabs(c->x[j] - c->prior_mean[j]) / c->prior_sd[j];
}

/* " with KEY = V, ...": the winner's effect parameters, or for nominal_refit
 * the nuisance constants it moved by more than one prior sd (else the one it
 * moved most). */
static void md_values(FILE *f, const smc_diag_candidate *c)
{
    size_t n = 0, most = c->np;
    for (size_t j = 0; j < c->np; j++) {
        if (!c->nuisance[j])
            fprintf(f, "%s%s = %.4g", n++ ? ", " : " with ", c->key[j], c->x[j]);
        else if (most == c->np || prior_z(c, j) > prior_z(c, most))
            most = j;
    }
    if (n || strcmp(c->name, "nominal_refit"))
        return;
    for (size_t j = 0; j < c->np; j++)
        if (c->nuisance[j] && (prior_z(c, j) > 1 || (j == most && prior_z(c, most) <= 1)))
            fprintf(f, "%s%s = %.4g instead of %.4g", n++ ? ", " : " with ", c->key[j], c->x[j], c->prior_mean[j]);
}

/* No winner: the gap, and the best-ranked candidate with why it is not the answer. */
static void md_unexplained(FILE *f, const smc_diagnosis *d)
{
    fprintf(f, "**Unexplained**: the nominal model misses the data by %.3f mm RMS (noise %.3f mm), mostly in %s, and no "
               "candidate explains it. ", d->before.rms_mm, d->noise_mm, smc_diag_phase_name(d->before.dominant_phase));
    const smc_diag_candidate *c = d->ncand && !d->cand[0].status ? &d->cand[0] : NULL,
                             *refit = smc_diag_find(d, "nominal_refit");
    if (c) {
        char why[1024];
        smc_diag_candidate_help(d, 0, why, sizeof why);
        fprintf(f, "The closest candidate, %s, leaves %.3f mm ", c->name, c->after.rms_mm);
        if (c == refit || !refit || refit->status)
            fprintf(f, "(%.0f %% of the systematic gap removed; ", c->shrink_pct);
        else
            fprintf(f, "against nominal_refit's %.3f mm (", refit->after.rms_mm);
        fprintf(f, "%.*s); ", (int)strcspn(why, ";"), why);
    }
    fprintf(f, "%s%s.\n\n", d->downgrade[0] ? (c ? "unexplained because " : "Unexplained because ")
                                            : (c ? "the cause" : "The cause"),
            d->downgrade[0] ? d->downgrade : " may lie outside the candidate list, or several effects act at once");
}

/* The answer in two sentences: the gap and what explains it (with its
 * fitted values), then how sure, against which rival, and what weakens it. */
static void md_answer(FILE *f, const smc_diagnosis *d, const smc_diag_candidate *w)
{
    if (d->verdict == SMC_DIAG_NO_GAP) {
        fprintf(f, "**No significant gap**: the nominal model is within %.3f mm RMS of the data, the noise being %.3f mm. "
                   "Nothing needs explaining.\n\n", d->before.rms_mm, d->noise_mm);
        return;
    }
    if (!w) {
        md_unexplained(f, d);
        return;
    }
    const char *v = smc_diag_verdict_name(d->verdict);
    int refit = !strcmp(w->name, "nominal_refit");
    fprintf(f, "**%c%s by %s**%s: the nominal model misses the data by %.3f mm RMS, mostly in %s; %s", toupper(v[0]),
            v + 1, w->name, refit ? " (the nominal constants refitted, no added effect)" : "", d->before.rms_mm,
            smc_diag_phase_name(d->before.dominant_phase), w->name);
    md_values(f, w);
    fprintf(f, " brings that to %.3f mm (noise %.3f mm, %.0f %% of the systematic gap removed). ", w->after.rms_mm,
            d->noise_mm, w->shrink_pct);
    const smc_diag_candidate *rv = d->rival >= 0 ? &d->cand[d->rival] : NULL;
    if (rv)
        fprintf(f, "Confidence %s: the best different explanation, %s, is %.1f evidence units worse (%.3f mm after)",
                d->confidence, rv->name, d->margin_bic, rv->after.rms_mm);
    else
        fprintf(f, "Confidence %s: no other candidate helps", d->confidence);
    char ni[512];
    smc_diag_not_identifiable(w, 1, ni, sizeof ni);
    fprintf(f, "%s%s%s%s%s.\n\n", d->downgrade[0] ? "; downgraded because " : "", d->downgrade,
            ni[0] ? "; identifiable: no (" : "", ni, ni[0] ? ")" : "");
}

/* "training run 1" or "held-out run 1" for series i. */
static void run_label(const smc_diagnosis *d, size_t i, char *buf, size_t len)
{
    snprintf(buf, len, "%s run %zu", i < d->ntrain ? "training" : "held-out", i < d->ntrain ? i + 1 : i + 1 - d->ntrain);
}

/* RMS of a - b over n samples (NAN when either is NAN throughout). */
static double rms_of(const double *a, const double *b, size_t n)
{
    double s = 0;
    for (size_t k = 0; k < n; k++)
        s += (a[k] - b[k]) * (a[k] - b[k]);
    return n ? sqrt(s / (double)n) : NAN;
}

/* Every run, labelled as training or held out, with its own gap. */
static void md_runs(FILE *f, const smc_diagnosis *d)
{
    fputs("\n| run | file | samples | RMS nominal (mm) | RMS corrected (mm) |\n|---|---|---|---|---|\n", f);
    for (size_t i = 0; i < d->ntrain + d->nhold; i++) {
        const smc_diag_series *s = &d->series[i];
        char label[64];
        run_label(d, i, label, sizeof label);
        fprintf(f, "| %s | ", label);
        md_cell(f, s->path);
        double after = rms_of(s->corrected_mm, s->data_mm, s->n);
        fprintf(f, " | %zu | %.4f | ", s->n, rms_of(s->nominal_mm, s->data_mm, s->n));
        if (isfinite(after))
            fprintf(f, "%.4f |\n", after);
        else
            fputs("- |\n", f);
    }
}

static void md_held_out(FILE *f, const smc_diagnosis *d)
{
    fputs("\n## Runs and the held-out check\n\n", f);
    if (!d->nhold)
        fputs("No held-out runs (--holdout).\n", f);
    else
        fprintf(f, "The held-out runs predicted with the parameters fitted on the training runs, unchanged: RMS gap "
                   "%.4f → %.4f mm (shrink %.1f %%)%s.\n",
                d->hold_before.rms_mm, d->hold_after.rms_mm, d->hold_shrink_pct,
                d->hold_not_transferred ? " — **the gain does not transfer**" : "");
    md_runs(f, d);
    fputs("\nseries.csv numbers the runs in this order (its held_out column is 1 for the held-out ones).\n", f);
}

static int write_report(FILE *f, const smc_diagnosis *d)
{
    const smc_diag_candidate *w = winner(d);
    fputs("# Sim-to-real gap diagnosis\n\n", f);
    md_answer(f, d, w);
    fprintf(f, "Training runs: %zu, held-out runs: %zu (each labelled under \"Runs\" below), %zu samples; noise estimated "
               "from the data %.4f mm; %zu spike%s replaced by the mean of its neighbours.\n\n",
            d->ntrain, d->nhold, d->before.n, d->noise_mm, d->noutliers, d->noutliers == 1 ? "" : "s");
    fprintf(f, "## Where\n\nNominal gap: RMS %.4f mm, bias %+.4f mm.  Dominant phase: **%s** (%.1f %% of the squared "
               "error); dominant feature: **%s**.\n\n",
            d->before.rms_mm, d->before.bias_mm, smc_diag_phase_name(d->before.dominant_phase),
            100 * (d->before.dominant_phase >= 0 ? d->before.ph_share[d->before.dominant_phase] : 0),
            smc_diag_feature_name(d->before.dominant_feature));
    md_phases(f, d, w);
    md_features(f, d, w);
    fprintf(f, "\n## Which\n\nEvery candidate is fitted together with the nuisance constants (T_g, the shifts and widths of the "
               "SMA reverse and forward bands, Gaussian priors), so a mismatch of the nominal constants is shared by all of them; "
               "nominal_refit is the nuisances alone and names no added effect.  Evidence is -2 ln of a Gaussian "
               "likelihood tempered to %.0f effective samples (lag-1 autocorrelation %.3f of the best fit's residual), "
               "with an Occam term per parameter, the priors and the held-out runs' predictive term; Δ columns are "
               "against nominal_refit.  A candidate helps when its evidence is 10 below nominal_refit's; \"does it "
               "help?\" says why not otherwise, and names the parameters behind a fit that is not identifiable (their "
               "fit flags).\n",
            d->n_eff, d->rho_eff);
    md_ranking(f, d);
    md_held_out(f, d);
    fprintf(f, "\nPlots: diagnosis.png (data, nominal, corrected), diagnosis_phases.png (RMS by phase).  Wall time %.1f s.\n",
            d->wall_s);
    return ferror(f) ? SMC_EIO : SMC_OK;
}

/* ---- CSV ---- */

static int write_series(FILE *f, const smc_diagnosis *d)
{
    fputs("run,held_out,time_s,data_mm,nominal_mm,corrected_mm,temperature_C,phase\n", f);
    for (size_t i = 0; i < d->ntrain + d->nhold; i++) {
        const smc_diag_series *s = &d->series[i];
        for (size_t k = 0; k < s->n; k++)
            fprintf(f, "%zu,%d,%.9g,%.9g,%.9g,%.9g,%.6g,%s\n", i + 1, i >= d->ntrain, s->t_s[k], s->data_mm[k],
                    s->nominal_mm[k], s->corrected_mm[k], s->T_C[k], smc_diag_phase_name(s->phase[k]));
        fputs("\n\n", f); /* gnuplot index per run */
    }
    return ferror(f) ? SMC_EIO : SMC_OK;
}

static int write_phases(FILE *f, const smc_diagnosis *d)
{
    const smc_diag_candidate *w = winner(d);
    fputs("index,phase,samples,rms_before_mm,rms_after_mm,bias_before_mm,bias_after_mm\n", f);
    for (int ph = 0; ph < SMC_DIAG_NPHASE; ph++)
        fprintf(f, "%d,%s,%zu,%.6g,%.6g,%.6g,%.6g\n", ph, smc_diag_phase_name(ph), d->before.ph_n[ph],
                d->before.ph_n[ph] ? d->before.ph_rms_mm[ph] : 0.0, w && w->after.ph_n[ph] ? w->after.ph_rms_mm[ph] : 0.0,
                d->before.ph_n[ph] ? d->before.ph_bias_mm[ph] : 0.0, w && w->after.ph_n[ph] ? w->after.ph_bias_mm[ph] : 0.0);
    return ferror(f) ? SMC_EIO : SMC_OK;
}

typedef int (*writer)(FILE *f, const smc_diagnosis *d, const run_files *rf);

static int w_json(FILE *f, const smc_diagnosis *d, const run_files *rf) { return write_json(f, d, rf); }
static int w_report(FILE *f, const smc_diagnosis *d, const run_files *rf) { (void)rf; return write_report(f, d); }
static int w_series(FILE *f, const smc_diagnosis *d, const run_files *rf) { (void)rf; return write_series(f, d); }
static int w_phases(FILE *f, const smc_diagnosis *d, const run_files *rf) { (void)rf; return write_phases(f, d); }

/* Every result file, each atomically; the plots after them. */
static int write_all(const char *dir, const smc_diagnosis *d, const run_files *rf)
{
    static const char *const names[] = {"series.csv", "phases.csv", "report.md", "diagnosis.json"};
    const writer fns[] = {w_series, w_phases, w_report, w_json};
    for (size_t i = 0; i < 4; i++) {
        char path[SMC_PATH_LEN + 32];
        smc_cli_out o;
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        int ex = smc_cli_out_open("diagnose", path, &o);
        if (ex || (ex = smc_cli_out_close("diagnose", &o, fns[i](o.fp, d, rf) == SMC_OK)))
            return ex;
    }
    char vars[64];
    snprintf(vars, sizeof vars, "ntrain=%zu", d->ntrain); /* the legend labels the held-out runs */
    smc_cli_plot("diagnose", dir, "diagnosis", vars);
    smc_cli_plot("diagnose", dir, "diagnosis_phases", "");
    return SMC_EXIT_OK;
}

static void print_summary(const smc_diagnosis *d)
{
    const smc_diag_candidate *w = winner(d);
    fprintf(stderr, "smc diagnose: gap %.4f mm RMS (noise %.4f mm), dominant phase %s; verdict: %s", d->before.rms_mm,
            d->noise_mm, smc_diag_phase_name(d->before.dominant_phase), smc_diag_verdict_name(d->verdict));
    if (w)
        fprintf(stderr, ", %s: %.4f mm after (shrink %.1f %%)%s", w->name, w->after.rms_mm, w->shrink_pct,
                d->low_confidence ? ", low confidence" : "");
    if (d->nhold)
        fprintf(stderr, "; held out %.4f -> %.4f mm (%.1f %%)%s", d->hold_before.rms_mm, d->hold_after.rms_mm,
                d->hold_shrink_pct, d->hold_not_transferred ? ", does not transfer" : "");
    fprintf(stderr, " [%.1f s]\n", d->wall_s);
}

/* The output folder, made and checked before the diagnosis (minutes of
 * work) rather than after it. */
static int out_writable(const char *dir, smc_error *err)
{
    int rc = smc_mkdir_p(dir, err);
    if (!rc && access(dir, W_OK | X_OK) != 0)
        rc = smc_error_set(err, SMC_EIO, "cannot write to the output folder %s", dir);
    return rc;
}

/* SIGINT/SIGTERM while the diagnosis runs: it has no journal and writes
 * nothing before the end, so there is nothing to keep; say so and end
 * (write and _exit are async-signal-safe). */
static void interrupted(int sig)
{
    static const char msg[] = "smc diagnose: interrupted: nothing kept (a diagnosis keeps no journal and writes "
                              "its outputs only at the end); rerun the same command to start again\n";
    (void)sig;
    ssize_t w = write(STDERR_FILENO, msg, sizeof msg - 1);
    (void)w;
    _exit(SMC_EXIT_INTERRUPTED);
}

/* From here on the outputs are committed: a signal waits (blocked) and the
 * command finishes. */
static void hold_interrupts(void)
{
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &set, NULL);
}

static int run_diagnosis(const smc_cli_args *a, const run_files *rf, const smc_diag_opts *o)
{
    smc_params p;
    smc_warnings w;
    smc_warnings_clear(&w);
    int ex = smc_cli_load(a, a->pos[0], &p);
    smc_measured *tr[MAX_RUNS], *ho[MAX_RUNS];
    if (ex || (ex = smc_cli_check_inputs(a, &p, &w)) || (ex = read_runs(rf->train, rf->ntrain, tr)))
        return ex;
    if ((ex = read_runs(rf->hold, rf->nhold, ho))) {
        free_runs(tr, rf->ntrain);
        return ex;
    }
    smc_error err = {0, ""};
    smc_diagnosis *d = NULL;
    const char *dir = a->out ? a->out : "out/diagnose";
    int rc = out_writable(dir, &err);
    if (!rc && (ex = smc_cli_catch_interrupts("diagnose", interrupted)))
        rc = -1;
    if (!rc)
        rc = smc_diagnose(&p, tr, (size_t)rf->ntrain, ho, (size_t)rf->nhold, o, &d, &err);
    hold_interrupts();
    if (rc > 0)
        ex = smc_cli_fail("diagnose", &err, smc_cli_exit_code(rc));
    else if (!rc && !(ex = write_all(dir, d, rf)) &&
             !(ex = smc_cli_config_save(a, a->pos[0], "the nominal model; each run's '# set' lines apply on top", dir, &p)))
        print_summary(d);
    smc_diagnosis_free(d);
    free_runs(tr, rf->ntrain);
    free_runs(ho, rf->nhold);
    return ex;
}

/* smc_log_fn with one prefix: "smc diagnose: MESSAGE" for the progress
 * lines (info), "smc diagnose: warning: MESSAGE" (smc_cli_log) for worse. */
static void diag_log(void *user, int level, const char *msg)
{
    if (level >= SMC_LOG_INFO)
        fprintf(stderr, "smc diagnose: %s\n", msg);
    else
        smc_cli_log(user, level, msg);
}

int smc_cmd_diagnose(int argc, char **argv)
{
    char *rest[256];
    int nrest;
    run_files rf = {0};
    if (argc > 256)
        return smc_cli_usage("diagnose", "too many arguments");
    int ex = split_holdout(argc, argv, rest, &nrest, &rf);
    const char *threads_t = NULL, *starts_t = NULL, *seed_t = NULL, *only = NULL, *nopairs = NULL, *quiet = NULL,
               *progress_t = NULL;
    const smc_cli_opt opts[] = {{"--threads", 1, &threads_t}, {"--starts", 1, &starts_t},   {"--seed", 1, &seed_t},
                                {"--only", 1, &only},         {"--no-pairs", 0, &nopairs},  {"--quiet", 0, &quiet},
                                {"--progress-s", 1, &progress_t}};
    smc_cli_args a;
    if (ex || (ex = smc_cli_parse(nrest, rest, SMC_CLI_SET | SMC_CLI_OUT | SMC_CLI_STRICT, opts, 7, &a)))
        return ex;
    if (a.npos < 2)
        return smc_cli_usage("diagnose", "expected CONFIG and at least one DATA.csv, got %d arguments", a.npos);
    for (int i = 1; i < a.npos; i++)
        rf.train[rf.ntrain++] = a.pos[i];
    long ncpu = sysconf(_SC_NPROCESSORS_ONLN);
    double threads = ncpu > 0 ? (double)ncpu : 1, starts = 3, seed = 1, progress = 10;
    if ((threads_t && (ex = smc_cli_number("diagnose", "--threads", threads_t, 1, 64, &threads))) ||
        (starts_t && (ex = smc_cli_number("diagnose", "--starts", starts_t, 1, 100, &starts))) ||
        (seed_t && (ex = smc_cli_number("diagnose", "--seed", seed_t, 0, 4294967295.0, &seed))) ||
        (progress_t && (ex = smc_cli_number("diagnose", "--progress-s", progress_t, 0.1, 3600, &progress))))
        return ex;
    smc_logger lg = {diag_log, (void *)"diagnose", quiet ? SMC_LOG_WARN : SMC_LOG_INFO};
    smc_diag_opts o = smc_diag_opts_default();
    o.starts = (int)starts;
    o.threads = (int)threads;
    o.seed = (unsigned long)seed;
    o.no_pairs = nopairs != NULL;
    o.only = only;
    o.log = &lg;
    o.progress_s = progress;
    return run_diagnosis(&a, &rf, &o);
}
