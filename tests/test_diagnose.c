/* The sim-to-real gap diagnosis: its noise estimate, its phases, a run with
 * no gap, an effect outside the candidate list, the paper's own explanation
 * (heat transfer against the isothermal model), a small blind set and the
 * command's files. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include <gsl/gsl_errno.h>
#include <gsl/gsl_randist.h>
#include <gsl/gsl_rng.h>

#include "support/blind.h"
#include "studies/diag.h"
#include "fixtures.h"
#include "smc/config.h"
#include "smc/diagnose.h"
#include "studies/diagnose_impl.h"
#include "engine/effects.h"
#include "smc/fit.h"
#include "engine/model.h"
#include "engine/solver.h"

/* The library never touches GSL's error handler; this program switches the
 * aborting default off, as smc's main does. */
static void setup(void) { gsl_set_error_handler_off(); }
TestSuite(diagnose, .init = setup);

/* The blind suite's design: the self-accommodated strip on its config's
 * gauss sections (2 wire + 4 SMP cells), 2 cycles of 30 s + 30 s. */
static const char *const coarse = "output.samples_per_cycle=120";
static const char *const drive = "protocol.heat_time_s=30 protocol.cool_time_s=30 protocol.cycles=2";

static void apply(smc_params *p, const char *sets)
{
    char buf[1024], *save = NULL;
    smc_error e = {0, ""};
    snprintf(buf, sizeof buf, "%s", sets);
    for (char *t = strtok_r(buf, " ", &save); t; t = strtok_r(NULL, " ", &save))
        cr_assert_eq(smc_config_apply_set(p, t, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_config_finish(p, &e), SMC_OK, "%s", e.msg);
}

static smc_params nominal(const char *config, const char *sets)
{
    smc_params p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load(config, &p, &e), SMC_OK, "%s", e.msg);
    apply(&p, sets);
    return p;
}

static smc_trajectory *simulate(const smc_params *p)
{
    smc_error e = {0, ""};
    smc_model *m;
    smc_protocol *pr;
    smc_trajectory *tr;
    cr_assert_eq(smc_protocol_alloc(p, &pr, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_model_alloc(p, &m, &e), SMC_OK, "%s", e.msg);
    smc_solve_opts o = {.samples = (size_t)p->output.samples_per_cycle * (size_t)p->protocol.cycles};
    cr_assert_eq(smc_solve(m, pr, &o, &tr, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_measurement_apply(p, tr, &e), SMC_OK, "%s", e.msg);
    smc_model_free(m);
    smc_protocol_free(pr);
    return tr;
}

/* A measured run of p (plus an optional unmodelled disturbance) with 0.2 mm
 * noise, the drive told as "# set" lines. */
static smc_measured *measured(const smc_params *p, const char *drive_sets, double (*extra)(double t),
                              const char *dir, const char *name)
{
    smc_trajectory *tr = simulate(p);
    for (size_t k = 0; extra && k < tr->n; k++)
        tr->s[k].deflection_mm += extra(tr->s[k].t_s);
    char path[FX_PATH], buf[512], *save = NULL;
    snprintf(path, sizeof path, "%s/%s", dir, name);
    FILE *f = fopen(path, "w");
    cr_assert(f);
    snprintf(buf, sizeof buf, "%s", drive_sets);
    for (char *t = strtok_r(buf, " ", &save); t; t = strtok_r(NULL, " ", &save)) {
        char *eq = strchr(t, '=');
        *eq = '\0';
        fprintf(f, "# set %s = %s\n", t, eq + 1);
    }
    cr_assert_eq(smc_measured_write_rows(f, tr, p->thermal.model == SMC_THERMAL_CONDUCTION, 0.2, 17), SMC_OK);
    fclose(f);
    smc_trajectory_free(tr);
    smc_measured *m;
    smc_error e = {0, ""};
    cr_assert_eq(smc_measured_read(path, &m, &e), SMC_OK, "%s", e.msg);
    return m;
}

static smc_diagnosis *diagnose(const smc_params *nom, smc_measured *run, const char *only)
{
    smc_error e = {0, ""};
    smc_diagnosis *d;
    smc_diag_opts o = {.threads = 1, .seed = 3, .only = only};
    cr_assert_eq(smc_diagnose(nom, &run, 1, NULL, 0, &o, &d, &e), SMC_OK, "%s", e.msg);
    const smc_diag_candidate *w = d->best >= 0 ? &d->cand[d->best] : NULL;
    cr_log_info("gap %.4f mm (noise %.4f), dominant phase %s; verdict %s, winner %s (%.4f mm after, shrink %.1f %%, "
                "dBIC %.1f), %.1f s", d->before.rms_mm, d->noise_mm, smc_diag_phase_name(d->before.dominant_phase),
                smc_diag_verdict_name(d->verdict), w ? w->name : "-", w ? w->after.rms_mm : NAN,
                w ? w->shrink_pct : NAN, w ? w->delta_bic : NAN, d->wall_s);
    return d;
}

/* White noise of 0.2 on a smooth signal sampled 2000 times: the trimmed
 * second-difference estimate within 5 % (its own scatter is about 2.5 %). */
Test(diagnose, noise_estimate_recovers_white_noise)
{
    gsl_rng *r = gsl_rng_alloc(gsl_rng_mt19937);
    enum { N = 2000 };
    static double y[N];
    for (int seed = 1; seed <= 3; seed++) {
        gsl_rng_set(r, (unsigned long)seed);
        for (int k = 0; k < N; k++)
            y[k] = 10 * sin(k / 200.0) + gsl_ran_gaussian(r, 0.2);
        double s = smc_diag_noise(y, N);
        cr_log_info("seed %d: noise estimate %.4f (true 0.2)", seed, s);
        cr_expect(fabs(s - 0.2) < 0.01);
    }
    gsl_rng_free(r);
}

Test(diagnose, shrink_is_of_the_systematic_gap)
{
    cr_expect(fabs(smc_diag_shrink_pct(0.5, 0.3, 0.3) - 100) < 1e-12);             /* down to the noise */
    cr_expect(fabs(smc_diag_shrink_pct(0.5, 0.5, 0.3)) < 1e-12);                   /* no change */
    cr_expect(fabs(smc_diag_shrink_pct(sqrt(0.34), sqrt(0.1525), 0.3) - 50) < 1e-9); /* 0.5 -> 0.25 systematic */
    cr_expect(isnan(smc_diag_shrink_pct(0.2, 0.2, 0.3)));                          /* nothing above the noise */
}

/* The nominal cycle's phases come in the order of the cycle and agree with
 * the temperatures that define them: heating below A_s stays below A_f, the
 * reverse transformation happens above A_s - 3 (the wire's stress moves the
 * surface by sigma/C_A, 1.7 degC here), cooling above M_s stays
 * above M_f, and every phase appears (holds at both ends: with a ramp
 * straight back the SMP is still freezing when the cooling stops). */
Test(diagnose, phases_follow_the_model_state, .timeout = 60)
{
    smc_params p = nominal("configs/paper-self-accommodated.ini", coarse);
    apply(&p, "protocol.heat_time_s=30 protocol.cool_time_s=30 protocol.hold_hot_s=5 protocol.hold_cold_s=10");
    char dir[FX_DIR];
    fx_mkdtemp(dir);
    smc_measured *r = measured(&p, "", NULL, dir, "run.csv");
    double *y = malloc(4 * r->n * sizeof *y);
    int *ph = malloc(r->n * sizeof *ph), count[SMC_DIAG_NPHASE] = {0};
    double Tlo[SMC_DIAG_NPHASE], Thi[SMC_DIAG_NPHASE];
    smc_diag_eval_out o = {.y = y, .T = y + r->n, .xi = y + 2 * r->n, .zeta = y + 3 * r->n, .phase = ph};
    smc_error e = {0, ""};
    cr_assert_eq(smc_diag_eval(&p, r, &o, &e), SMC_OK, "%s", e.msg);
    for (int k = 0; k < SMC_DIAG_NPHASE; k++)
        Tlo[k] = INFINITY, Thi[k] = -INFINITY;
    int order_ok = 1;
    for (size_t k = 0; k < r->n; k++) {
        count[ph[k]]++;
        Tlo[ph[k]] = fmin(Tlo[ph[k]], o.T[k]);
        Thi[ph[k]] = fmax(Thi[ph[k]], o.T[k]);
        order_ok &= k == 0 || ph[k] >= ph[k - 1] || (ph[k - 1] == SMC_PH_COLD_SETTLE && ph[k] == SMC_PH_HEAT_BELOW_AS);
    }
    for (int k = 0; k < SMC_DIAG_NPHASE; k++) {
        cr_log_info("%-22s %3d samples, %.1f .. %.1f degC", smc_diag_phase_name(k), count[k], Tlo[k], Thi[k]);
        cr_expect(count[k] > 0, "%s appears", smc_diag_phase_name(k));
    }
    cr_expect(order_ok, "phases in cycle order");
    cr_expect(Thi[SMC_PH_HEAT_BELOW_AS] < p.sma.Af_C);
    cr_expect(Tlo[SMC_PH_SMA_REVERSE] > p.sma.As_C - 3); /* wire stress moves A_s by sigma/C_A */
    cr_expect(Tlo[SMC_PH_COOL_ABOVE_MS] > p.sma.Mf_C);
    cr_expect(Thi[SMC_PH_COLD_SETTLE] < p.smp.Tg_C);
    free(y);
    free(ph);
    smc_measured_free(r);
    fx_rmtree(dir);
}

/* The nominal model of the blind design on its drive, plus a disturbance,
 * diagnosed with every candidate (dir receives the data). */
static smc_diagnosis *diagnose_design_run(double (*extra)(double t), char dir[FX_DIR], smc_measured **r)
{
    smc_params p = nominal("configs/paper-self-accommodated.ini", coarse), q = p;
    fx_mkdtemp(dir);
    apply(&q, drive);
    *r = measured(&q, drive, extra, dir, "run.csv");
    return diagnose(&p, *r, NULL);
}

/* Two 3 mm spikes (15 noise sd) at sampled times, 20 s and 70.5 s. */
static double spikes(double t)
{
    return fabs(t - 20.0) < 1e-9 || fabs(t - 70.5) < 1e-9 ? 3.0 : 0.0;
}

/* Data from the nominal model itself, with two spikes: the spikes are
 * replaced (exactly two), nothing is left to explain, no winner. */
Test(diagnose, nominal_data_has_no_gap, .timeout = 120)
{
    char dir[FX_DIR];
    smc_measured *r;
    smc_diagnosis *d = diagnose_design_run(spikes, dir, &r);
    cr_expect_eq(d->noutliers, 2, "%zu spikes replaced", d->noutliers);
    cr_expect_eq(d->verdict, SMC_DIAG_NO_GAP);
    cr_expect_eq(d->best, -1);
    cr_expect(fabs(d->noise_mm - 0.2) < 0.03);
    smc_diagnosis_free(d);
    smc_measured_free(r);
    fx_rmtree(dir);
}

/* Mechanical ringing after the hot peak (2 mm at 4 s period, decaying in
 * 6 s): the model has no inertia and no candidate makes it, so the report
 * must not force a winner. */
static double ringing(double t)
{
    double u = fmod(t, 60.0) - 30.0;
    return u > 0 ? 2.0 * sin(1.5707963267948966 * u) * exp(-u / 6) : 0.0;
}

Test(diagnose, an_effect_outside_the_candidates_stays_unexplained, .timeout = 180)
{
    char dir[FX_DIR];
    smc_measured *r;
    smc_diagnosis *d = diagnose_design_run(ringing, dir, &r);
    cr_expect(d->before.rms_mm > 1.5 * d->noise_mm, "a real gap");
    cr_expect(d->verdict == SMC_DIAG_UNEXPLAINED || d->low_confidence, "no winner forced");
    smc_diagnosis_free(d);
    smc_measured_free(r);
    fx_rmtree(dir);
}

/* The paper's explanation of its own gap: data from the heat-transfer model
 * under the 2.2 A drive (a coarse 8 x 6 heat grid), the nominal isothermal model following
 * the measured surface temperature.  The diagnosis names heat transfer, finds
 * the gap in the cooling phases, and the shrink is above 90 %. */
Test(diagnose, heat_transfer_explains_the_isothermal_gap, .timeout = 300)
{
    const char *cells = "section.smp_thickness_cells=6 section.smp_width_cells=8";
    smc_params truth = nominal("configs/paper-experiment.ini", cells);
    smc_params iso = truth;
    apply(&iso, "thermal.model=isothermal protocol.kind=ramp");
    char dir[FX_DIR];
    fx_mkdtemp(dir);
    smc_measured *r = measured(&truth, "", NULL, dir, "experiment.csv");
    smc_diagnosis *d = diagnose(&iso, r, NULL);
    int ph = d->before.dominant_phase;
    cr_expect(d->best >= 0 && !strcmp(d->cand[d->best].name, "heat_transfer"));
    cr_expect(ph == SMC_PH_COOL_ABOVE_MS || ph == SMC_PH_SMA_FORWARD || ph == SMC_PH_GLASS_TRANSITION ||
                  ph == SMC_PH_COLD_SETTLE,
              "the gap lies in cooling (%s)", smc_diag_phase_name(ph));
    cr_expect(d->best >= 0 && d->cand[d->best].shrink_pct > 90);
    smc_diagnosis_free(d);
    smc_measured_free(r);
    fx_rmtree(dir);
}

/* The first four blind cases (self-weight, viscoelasticity, print prestrain,
 * measurement; `make blind-same` runs 24): all four named (the weak
 * viscoelastic one, 0.21 mm, only through the held-out run's predictive
 * term: a T_g shift fits its training run as well), and a median held-out
 * shrink of 90 % (measured 99.9 %).  smc's own data: a consistency check. */
Test(diagnose, small_blind_set, .timeout = 300)
{
    char dir[FX_DIR];
    fx_mkdtemp(dir);
    blind_opts o = {.cases = 4, .first = 0, .dir = dir, .threads = 1, .seed = 2026, .log = stderr};
    blind_result r;
    cr_assert_eq(blind_run(&o, &r), 0);
    blind_print(&r, stderr);
    cr_expect(r.correct == 4, "%d of 4 named", r.correct);
    cr_expect(r.median_hold_shrink_pct >= 90);
    fx_rmtree(dir);
}

/* Two effects at once (self-weight on 16 elements at the nominal densities,
 * and a camera offset): no single candidate reaches the noise, the pair does
 * and wins (the self-weight model is evaluated once, the offset fitted on it). */
Test(diagnose, two_effects_are_found_as_a_pair, .timeout = 240)
{
    smc_params p = nominal("configs/paper-self-accommodated.ini", coarse), q = p;
    char dir[FX_DIR];
    fx_mkdtemp(dir);
    apply(&q, drive);
    apply(&q, "effects.self_weight=on beam.elements=16 effects.measurement=on "
              "effects.measurement_offset_mm=0.8 effects.measurement_lag_s=0");
    smc_measured *r = measured(&q, drive, NULL, dir, "run.csv");
    smc_diagnosis *d = diagnose(&p, r, "self_weight,measurement,print_prestrain,nominal_refit");
    const char *name = d->best >= 0 ? d->cand[d->best].name : "";
    cr_expect(strstr(name, "self_weight") && strstr(name, "measurement"), "winner %s", name);
    cr_expect_eq(d->verdict, SMC_DIAG_EXPLAINED, "%s (%s; rival %s, margin %.1f, lag1 %.3f)", smc_diag_verdict_name(d->verdict),
                 d->downgrade, d->rival >= 0 ? d->cand[d->rival].name : "-", d->margin_bic,
                 d->best >= 0 ? d->cand[d->best].after.lag1 : NAN);
    smc_diagnosis_free(d);
    smc_measured_free(r);
    fx_rmtree(dir);
}

/* A gain that does not transfer: the camera offset is +0.8 mm in the
 * training run and -0.8 mm in the held-out one (re-mounted camera); the
 * fitted offset makes the held-out run worse, and the report flags it. */
Test(diagnose, a_gain_that_does_not_transfer_is_flagged, .timeout = 120)
{
    smc_params p = nominal("configs/paper-self-accommodated.ini", coarse), a = p, b = p;
    char dir[FX_DIR];
    fx_mkdtemp(dir);
    apply(&a, drive);
    apply(&b, drive);
    apply(&a, "effects.measurement=on effects.measurement_offset_mm=0.8 effects.measurement_lag_s=0");
    apply(&b, "effects.measurement=on effects.measurement_offset_mm=-0.8 effects.measurement_lag_s=0");
    smc_measured *r[2] = {measured(&a, drive, NULL, dir, "train.csv"), measured(&b, drive, NULL, dir, "hold.csv")};
    smc_error e = {0, ""};
    smc_diagnosis *d;
    smc_diag_opts o = {.threads = 1, .seed = 3, .only = "measurement,nominal_refit"};
    cr_assert_eq(smc_diagnose(&p, &r[0], 1, &r[1], 1, &o, &d, &e), SMC_OK, "%s", e.msg);
    cr_log_info("winner %s, training shrink %.1f %%, held out %.4f -> %.4f mm (shrink %.1f %%)",
                d->best >= 0 ? d->cand[d->best].name : "-", d->best >= 0 ? d->cand[d->best].shrink_pct : NAN,
                d->hold_before.rms_mm, d->hold_after.rms_mm, d->hold_shrink_pct);
    cr_expect(d->best >= 0 && !strcmp(d->cand[d->best].name, "measurement"));
    cr_expect(d->hold_not_transferred);
    smc_diagnosis_free(d);
    smc_measured_free(r[0]);
    smc_measured_free(r[1]);
    fx_rmtree(dir);
}

/* The command: its files and keys, and bad data stopping before any output. */
Test(diagnose, command_writes_its_files_and_rejects_bad_data, .timeout = 120)
{
    char dir[FX_DIR], data[FX_PATH], out[FX_PATH + 8], bad[FX_PATH];
    fx_mkdtemp(dir);
    snprintf(data, sizeof data, "%s/run.csv", dir);
    snprintf(out, sizeof out, "%s/out", dir);
    const char *synth[] = {"synth", "configs/paper.ini", "--set", "effects.measurement=on", "--set",
                           "effects.measurement_offset_mm=1", "--noise-mm", "0.2", "--out", data, NULL};
    cr_assert_eq(fx_run_smc(dir, synth), 0);
    const char *diag[] = {"diagnose", "configs/paper.ini", data, "--only", "measurement,nominal_refit", "--quiet",
                          "--out", out, NULL};
    cr_assert_eq(fx_run_smc(dir, diag), 0);
    char path[FX_PATH + 32];
    snprintf(path, sizeof path, "%s/diagnosis.json", out);
    char *j = fx_slurp(path);
    cr_assert(j);
    const char *keys[] = {"\"gap_rms_mm\"", "\"phases\"", "\"ranking\"", "\"effect\"", "\"rms_after_mm\"",
                          "\"shrink_pct\"", "\"delta_bic\"", "\"params\"", "\"best_effect\": \"measurement\"",
                          "\"holdout\""};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++)
        cr_expect(strstr(j, keys[i]), "diagnosis.json has %s", keys[i]);
    free(j);
    const char *files[] = {"report.md", "series.csv", "phases.csv"};
    for (size_t i = 0; i < 3; i++) {
        snprintf(path, sizeof path, "%s/%s", out, files[i]);
        cr_expect(fx_exists(path), "%s written", files[i]);
    }
    fx_write(dir, "bad.csv", "time_s,deflection_mm\n0,0\n1,nan\n", bad);
    char out2[FX_PATH + 8];
    snprintf(out2, sizeof out2, "%s/out2", dir);
    const char *diag2[] = {"diagnose", "configs/paper.ini", bad, "--quiet", "--out", out2, NULL};
    cr_expect_eq(fx_run_smc(dir, diag2), 2);
    cr_expect(!fx_exists(out2), "nothing written for bad data");
    fx_rmtree(dir);
}

/* A wrong SMP grade in smc's own model: T_g 20 degC above the nominal.  The
 * nuisance fit (T_g within +-30 degC) finds it, nominal_refit wins, and no
 * added effect is named. */
Test(diagnose, a_shifted_glass_transition_is_a_nominal_refit, .timeout = 240)
{
    smc_params p = nominal("configs/paper-self-accommodated.ini", coarse), q = p;
    char dir[FX_DIR];
    fx_mkdtemp(dir);
    apply(&q, drive);
    char tg[64];
    snprintf(tg, sizeof tg, "smp.Tg_C=%.6g", p.smp.Tg_C + 20);
    apply(&q, tg);
    smc_measured *r = measured(&q, drive, NULL, dir, "run.csv");
    smc_diagnosis *d = diagnose(&p, r, "nominal_refit,viscoelastic,measurement,print_prestrain");
    const smc_diag_candidate *w = d->best >= 0 ? &d->cand[d->best] : NULL;
    cr_assert(w, "a winner");
    cr_expect(!strcmp(w->name, "nominal_refit"), "winner %s", w->name);
    cr_expect_eq(d->best, 0, "ranking[0] is the winner");
    for (size_t j = 0; j < w->np; j++)
        if (!strcmp(w->key[j], "smp.Tg_C"))
            cr_expect(fabs(w->x[j] - q.smp.Tg_C) < 2.0, "T_g %.2f against %.2f", w->x[j], q.smp.Tg_C);
    smc_diagnosis_free(d);
    smc_measured_free(r);
    fx_rmtree(dir);
}

/* ---- the development set of an independent simulator ----
 * ../shared/data/blind-dev: Brinson kinetics, its own grids, effects and
 * noise (`make blind` runs all 12).  Two cases here: a no-effect run with
 * every candidate, as the scorer runs it, and a strong in-list effect. */
#define DEV_SET "../shared/data/blind-dev"

static smc_diagnosis *diagnose_dev_case(const char *name, const char *only, smc_measured **run)
{
    char path[FX_PATH];
    snprintf(path, sizeof path, DEV_SET "/%s.csv", name);
    if (!fx_exists(path))
        cr_skip_test("no development set at " DEV_SET);
    smc_params p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load(DEV_SET "/nominal.ini", &p, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_measured_read(path, run, &e), SMC_OK, "%s", e.msg);
    smc_diagnosis *d;
    smc_diag_opts o = {.threads = 1, .seed = 0, .only = only}; /* Criterion runs two tests at once */
    cr_assert_eq(smc_diagnose(&p, run, 1, NULL, 0, &o, &d, &e), SMC_OK, "%s", e.msg);
    const smc_diag_candidate *w = d->best >= 0 ? &d->cand[d->best] : NULL;
    cr_log_info("%s: gap %.4f mm (noise %.4f), verdict %s, winner %s (%.4f mm), confidence %s, rival %s, %.1f s", name,
                d->before.rms_mm, d->noise_mm, smc_diag_verdict_name(d->verdict), w ? w->name : "-",
                w ? w->after.rms_mm : NAN, d->confidence, d->rival >= 0 ? d->cand[d->rival].name : "-", d->wall_s);
    return d;
}

/* case_12: no effect, only the other simulator's model-form gap (0.71 mm
 * against 0.20 mm noise): no added effect may be claimed. */
Test(diagnose, dev_set_no_effect_run_claims_no_effect, .timeout = 600)
{
    smc_measured *r;
    smc_diagnosis *d = diagnose_dev_case("case_12", NULL, &r);
    const char *name = d->best >= 0 ? d->cand[d->best].name : "";
    cr_expect(d->best < 0 || !strcmp(name, "nominal_refit"), "claimed %s (%s)", name, smc_diag_verdict_name(d->verdict));
    smc_diagnosis_free(d);
    smc_measured_free(r);
}

/* case_02: a camera lag of 3 s with a -0.4 mm offset (1.78 mm RMS): the
 * measurement candidate is named, alone, against the four candidates that
 * came closest to it in the full run (`make blind` at 8e809a3: imperfect
 * bond, wire offset, thermal expansion, strip thickness; the others are
 * 545 or more evidence units behind it), to keep `make test` short. */
Test(diagnose, dev_set_strong_effect_is_named_alone, .timeout = 600)
{
    smc_measured *r;
    smc_diagnosis *d =
        diagnose_dev_case("case_02", "nominal_refit,measurement,imperfect_bond,wire_offset,thermal_expansion,strip_thickness", &r);
    const char *name = d->best >= 0 ? d->cand[d->best].name : "";
    cr_expect(!strcmp(name, "measurement"), "winner %s (%s)", name, smc_diag_verdict_name(d->verdict));
    cr_expect(d->verdict == SMC_DIAG_EXPLAINED || d->verdict == SMC_DIAG_PARTLY);
    cr_expect_eq(d->best, 0, "ranking[0] is the winner");
    smc_diagnosis_free(d);
    smc_measured_free(r);
}

/* The fit's Jacobian from the IDAS forward sensitivities (smc_diag_jacobian)
 * against central differences of the model (smc_diag_predict, step 0.05
 * degC; rtol 1e-9, where steps of 0.01 to 0.5 degC agree to 1e-4 of a
 * column): the five nuisances of the blind design at T_g = tg, plainly or
 * through the measurement chain (a lag and a scale are linear, so the
 * columns go through them), plus the prior rows.  The columns' error has an
 * absolute floor of about 1e-4 to 1e-3 mm/degC (column norms over the
 * run's samples; the same at rtol 1e-7 to 1e-10, so not the integrator's):
 * measured at T_g 47 / 70 degC, the SMA columns (0.2 to 4 mm/degC) within
 * 5.6e-5 to 7.1e-4 relative, the T_g column 5.3e-4 mm/degC off a column of
 * 0.0096 at 47 and 6.3e-4 relative of 1.51 at 70.  Bound: 1e-3 of
 * max(column, 1 mm/degC). */
static void check_sens_jacobian(const char *sets, double tg)
{
    smc_params nom = nominal("configs/paper-self-accommodated.ini", coarse);
    apply(&nom, drive);
    apply(&nom, "solver.rtol=1e-9 solver.atol=1e-11");
    char dir[FX_DIR];
    fx_mkdtemp(dir);
    smc_measured *run = measured(&nom, drive, NULL, dir, "run.csv");
    smc_diag_opts o = {.threads = 1};
    diag_ctx d = {.nominal = &nom, .runs = &run, .ntrain = 1, .ntot = run->n, .prior_w = 0.3, .o = &o};
    smc_diag_candidate cd = {.name = "nominal_refit", .np = 5};
    snprintf(cd.sets, sizeof cd.sets, "%s", sets);
    const char *keys[5] = {"smp.Tg_C", "sma.reverse_shift_C", "sma.forward_shift_C", "sma.reverse_width_C",
                           "sma.forward_width_C"};
    const double x[5] = {tg, 2.0, -3.0, 1.5, -1.0};
    for (size_t j = 0; j < 5; j++) {
        snprintf(cd.key[j], sizeof cd.key[j], "%s", keys[j]);
        cd.x[j] = x[j], cd.lo[j] = -100, cd.hi[j] = 100, cd.nuisance[j] = 1, cd.prior_sd[j] = 5;
    }
    cd.prior_mean[0] = nom.smp.Tg_C;
    size_t n = run->n, rows = n + 5;
    double *J = calloc(rows * 5, sizeof *J), *yp = malloc(n * sizeof *yp), *ym = malloc(n * sizeof *ym);
    int have[5];
    smc_error e = {0, ""};
    cr_assert_eq(smc_diag_jacobian(&d, &cd, NULL, 0, J, have, &e), SMC_OK, "%s", e.msg);
    for (size_t j = 0; j < 5; j++)
        cr_expect_not(have[j], "the iterations keep forward differences (smc_diag_sens_pays)");
    cr_expect(smc_diag_sens_pays(2, 1) && !smc_diag_sens_pays(1, 1), "central: from 2 keys");
    cr_assert_eq(smc_diag_jacobian(&d, &cd, NULL, 1, J, have, &e), SMC_OK, "%s", e.msg);
    for (size_t j = 0; j < 5; j++) {
        cr_assert(have[j], "column %s not from the sensitivities", keys[j]);
        smc_diag_candidate t = cd;
        t.x[j] = x[j] + 0.05;
        cr_assert_eq(smc_diag_predict(&d, &t, 1, yp, &e), SMC_OK, "%s", e.msg);
        t.x[j] = x[j] - 0.05;
        cr_assert_eq(smc_diag_predict(&d, &t, 1, ym, &e), SMC_OK, "%s", e.msg);
        double num = 0, den = 0;
        for (size_t k = 0; k < n; k++) {
            double fd = (yp[k] - ym[k]) / 0.1;
            num += (J[k * 5 + j] - fd) * (J[k * 5 + j] - fd);
            den += fd * fd;
        }
        cr_log_info("T_g %.0f, %s: |J_sens - J_fd| = %.2e mm/degC of |J_fd| = %.3g (%.1e relative)", tg, keys[j],
                    sqrt(num), sqrt(den), sqrt(num / den));
        cr_expect_gt(den, 0, "%s moves nothing", keys[j]);
        cr_expect_lt(sqrt(num), 1e-3 * fmax(sqrt(den), 1.0), "%s", keys[j]);
        for (size_t a = 0; a < 5; a++)
            cr_expect_float_eq(J[(n + a) * 5 + j], a == j ? 0.3 / 5 : 0.0, 1e-15, "prior row %zu", a);
    }
    free(J);
    free(yp);
    free(ym);
    smc_measured_free(run);
    fx_rmtree(dir);
}

Test(diagnose, fit_jacobian_from_sensitivities_matches_differences, .timeout = 120)
{
    check_sens_jacobian("", 47.0);
    check_sens_jacobian("", 70.0);
}

Test(diagnose, fit_jacobian_from_sensitivities_through_the_measurement_chain, .timeout = 120)
{
    check_sens_jacobian("effects.measurement=on effects.measurement_lag_s=2 effects.measurement_scale=0.9", 47.0);
}

/* ---- the report in words ---- */

/* A candidate for the words' test: fitted, its RMS, Δ against nominal_refit. */
static smc_diag_candidate word_cand(const char *name, double rms, double delta_refit)
{
    smc_diag_candidate c = {.status = SMC_OK, .np = 2, .identifiable = 1, .cond = 10, .delta_refit = delta_refit,
                            .shrink_refit_pct = 90, .delta_bic = -200};
    snprintf(c.name, sizeof c.name, "%s", name);
    snprintf(c.key[0], sizeof c.key[0], "effects.%s_a", name);
    snprintf(c.key[1], sizeof c.key[1], "smp.Tg_C");
    c.nuisance[1] = 1;
    c.prior_sd[1] = 15;
    c.prior_mean[1] = 44.6;
    c.x[0] = 1;
    c.x[1] = 45;
    c.se[0] = c.se[1] = 0.1;
    c.corr[0] = c.corr[3] = 1;
    c.corr[1] = c.corr[2] = 0.5;
    c.after.rms_mm = rms;
    return c;
}

/* What each candidate is said to do, from a hand-made ranking (no model
 * runs): the winner, nominal_refit as the baseline, and "no help" with its
 * reason for one that fits worse than nominal_refit (its parameter on its
 * bound named), one evaluated only, one without a signature, one not 10
 * better, one that fits as well to 1e-5 (not "worse"); "helps too little"
 * for one under half of the refit's gap; a failed one with its message; and
 * the parameters behind identifiable: no. */
Test(diagnose, candidate_help_says_why_and_names_parameters)
{
    smc_diag_candidate c[9] = {word_cand("measurement", 0.19, -900), word_cand("nominal_refit", 0.90, 0),
                               word_cand("viscoelastic", 1.20, 40), word_cand("self_weight", 6.0, 1800),
                               word_cand("imperfect_bond", 0.90, 0), word_cand("thermal_expansion", 0.85, -3),
                               word_cand("print_prestrain", 0.60, -50), word_cand("heat_transfer", 0, 0),
                               word_cand("wire_offset", 0.90 * (1 + 1e-5), 13.2)};
    c[0].identifiable = 0;
    c[0].flags[0] = SMC_FIT_UNDETERMINED;
    c[1].rss = 241 * 0.81;
    c[2].effect_on_bound = 1;
    c[2].flags[0] = SMC_FIT_AT_BOUND;
    c[2].identifiable = 0;
    c[3].evaluate_only = 1;
    c[3].identifiable = 0;
    c[3].cond = 0;
    c[4].no_signature = 1;
    c[6].shrink_refit_pct = 20;
    c[7].status = SMC_EINVAL;
    snprintf(c[7].msg, sizeof c[7].msg, "needs a current_A column");
    smc_diagnosis d = {.ncand = 9, .cand = c, .best = 0, .noise_mm = 0.19, .before = {.n = 241}};
    struct { int kind; const char *words[3]; } want[9] = {
        {SMC_DIAG_HELP_WINNER, {"winner", "identifiable: no (effects.measurement_a: not identifiable)"}},
        {SMC_DIAG_HELP_BASELINE, {"baseline: the nuisance constants alone"}},
        {SMC_DIAG_HELP_NONE, {"no help: fits worse than the nominal refit (1.2000 mm against 0.9000 mm)",
                              "effect parameter effects.viscoelastic_a on its bound", "identifiable: no (effects.viscoelastic_a: at bound)"}},
        {SMC_DIAG_HELP_NONE, {"no help: fits worse than the nominal refit", "evaluated only"}},
        {SMC_DIAG_HELP_NONE, {"no help: no signature"}},
        {SMC_DIAG_HELP_NONE, {"no help: not 10 evidence units better than the nominal refit (Δ -3.0)"}},
        {SMC_DIAG_HELP_YES, {"helps too little: removes 20 % of the gap the nominal refit leaves, 50 % needed"}},
        {SMC_DIAG_HELP_FAILED, {"failed: needs a current_A column"}},
        {SMC_DIAG_HELP_NONE, {"no help: not 10 evidence units better than the nominal refit (Δ +13.2)"}}, /* equal fit */
    };
    for (size_t i = 0; i < 9; i++) {
        char why[1024];
        int kind = smc_diag_candidate_help(&d, i, why, sizeof why);
        cr_log_info("%-18s %d: %s", c[i].name, kind, why);
        cr_expect_eq(kind, want[i].kind, "%s: kind %d", c[i].name, kind);
        for (size_t k = 0; k < 3 && want[i].words[k]; k++)
            cr_expect(strstr(why, want[i].words[k]), "%s: \"%s\" in \"%s\"", c[i].name, want[i].words[k], why);
        cr_expect(i == 3 || !strstr(why, "evaluated only"), "%s: %s", c[i].name, why);
    }
    /* an ill-conditioned fit without a flagged parameter: the condition number and the pair */
    smc_diag_candidate ill = word_cand("wire_offset", 0.5, -20);
    ill.identifiable = 0;
    ill.cond = 3e12;
    ill.corr[1] = ill.corr[2] = -0.9999;
    char buf[512];
    cr_expect_eq(smc_diag_not_identifiable(&ill, 0, buf, sizeof buf), 0);
    cr_expect(strstr(buf, "condition number 3e+12") && strstr(buf, "effects.wire_offset_a and smp.Tg_C (-1.000)"), "%s", buf);
    smc_diag_not_identifiable(&ill, 1, buf, sizeof buf);
    cr_expect_str_empty(buf, "effects only: no flagged effect parameter");
    ill.flags[1] = SMC_FIT_SE_LARGE;
    cr_expect_eq(smc_diag_not_identifiable(&ill, 0, buf, sizeof buf), 1);
    cr_expect_str_eq(buf, "smp.Tg_C: se > |value|");
    cr_expect_eq(smc_diag_not_identifiable(&ill, 1, buf, sizeof buf), 0, "a nuisance is left out: %s", buf);
}

/* Sentences of a line: full stops followed by a space or the end. */
static int sentences(const char *line)
{
    int n = 0;
    for (const char *s = line; *s && *s != '\n'; s++)
        n += *s == '.' && (s[1] == ' ' || s[1] == '\n' || s[1] == '\0');
    return n;
}

/* The line of text that starts at s (NULL: "") into buf, without its newline. */
static char *line_of(const char *s, char *buf, size_t len)
{
    snprintf(buf, len, "%.*s", s ? (int)strcspn(s, "\n") : 0, s ? s : "");
    return buf;
}

/* Line k (from 1) of text into buf ("" past its end). */
static char *line_at(const char *text, int k, char *buf, size_t len)
{
    const char *s = text;
    for (int i = 1; i < k && s; i++)
        s = strchr(s, '\n') ? strchr(s, '\n') + 1 : NULL;
    return line_of(s, buf, len);
}

/* Every stderr line of smc diagnose carries one prefix, "smc diagnose: ". */
static void expect_one_prefix(const char *err)
{
    int lines = 0;
    for (const char *s = err; *s; s = strchr(s, '\n') ? strchr(s, '\n') + 1 : s + strlen(s), lines++) {
        int len = (int)strcspn(s, "\n");
        cr_expect(!strncmp(s, "smc diagnose: ", 14), "prefix of: %.*s", len, s);
        cr_expect(!strstr(s, "info:") || strstr(s, "info:") - s > len, "a second prefix in: %.*s", len, s);
    }
    cr_expect_gt(lines, 5, "progress on stderr (%d lines)", lines);
}

/* The command's report on a camera offset, with a held-out run and a
 * candidate that fits worse than nominal_refit (stress_free_temps, 1.04 mm
 * against 0.92): the answer in the first lines in two sentences; "no help"
 * with the reason in report.md and on stderr; the parameter behind
 * identifiable: no named; the runs labelled training and held-out; one
 * prefix on stderr; progress lines inside a candidate (--progress-s 0.1, the
 * smallest allowed: on the shipped gauss sections the whole test takes about
 * 2 s).  The figures above are from the 20 + 24 midpoint layers. */
Test(diagnose, command_report_answers_first_and_says_what_does_not_help, .timeout = 120)
{
    char dir[FX_DIR], train[FX_PATH], hold[FX_PATH], out[FX_PATH + 8], path[FX_PATH + 32];
    fx_mkdtemp(dir);
    snprintf(train, sizeof train, "%s/train.csv", dir);
    snprintf(hold, sizeof hold, "%s/hold.csv", dir);
    snprintf(out, sizeof out, "%s/out", dir);
    for (int k = 0; k < 2; k++) {
        const char *synth[] = {"synth", "configs/paper.ini", "--set", "effects.measurement=on", "--set",
                               "effects.measurement_offset_mm=1", "--noise-mm", "0.2", "--seed", k ? "5" : "17",
                               "--out", k ? hold : train, NULL};
        cr_assert_eq(fx_run_smc(dir, synth), 0);
    }
    const char *diag[] = {"diagnose", "configs/paper.ini", train, "--holdout", hold, "--only",
                          "measurement,nominal_refit,stress_free_temps", "--threads", "1", "--progress-s", "0.1",
                          "--out", out, NULL};
    cr_assert_eq(fx_run_smc(dir, diag), 0);
    snprintf(path, sizeof path, "%s/report.md", out);
    char *md = fx_slurp(path);
    snprintf(path, sizeof path, "%s/stderr.txt", dir);
    char *err = fx_slurp(path);
    cr_assert(md && err);
    char answer[2048], line[2048];
    line_at(md, 3, answer, sizeof answer);
    cr_expect(!strncmp(md, "# Sim-to-real gap diagnosis\n\n**Explained by measurement**: ", 58), "opens with the answer: %.200s", md);
    cr_expect_eq(sentences(answer), 2, "two sentences: %s", answer);
    cr_expect(strstr(answer, "mm RMS, mostly in ") && strstr(answer, "effects.measurement_offset_mm = ") &&
                  strstr(answer, "Confidence ") && strstr(answer, "evidence units worse"),
              "gap, what explains it, how sure, against which rival: %s", answer);
    line_of(strstr(md, "| stress_free_temps |"), line, sizeof line);
    cr_expect(strstr(line, "no help: fits worse than the nominal refit ("), "stress_free_temps: no help, why: %s", line);
    line_of(strstr(md, "identifiable: no ("), line, sizeof line);
    cr_expect(line[0] && strchr("abcdefghijklmnopqrstuvwxyz", line[18]) && strchr(line + 18, ':') &&
                  strchr(line + 18, ':') < strchr(line + 18, ')'),
              "a not-identifiable parameter named: %s", line);
    char lab[FX_PATH + 64];
    snprintf(lab, sizeof lab, "| held-out run 1 | %s |", hold);
    cr_expect(strstr(md, lab), "held-out run labelled: %s", lab);
    snprintf(lab, sizeof lab, "| training run 1 | %s |", train);
    cr_expect(strstr(md, lab), "training run labelled: %s", lab);
    cr_expect(!strstr(md, "run 2"), "no run 2 in report.md");
    expect_one_prefix(err);
    line_of(strstr(err, "smc diagnose: stress_free_temps "), line, sizeof line);
    cr_expect(strstr(line, " fitted, rms ") && strstr(line, "; no help: fits worse than the nominal refit ("),
              "stderr: stress_free_temps no help: %s", line);
    cr_expect(strstr(err, "smc diagnose:   nominal_refit: running for "), "a progress line inside a candidate");
    const char *ranking = strstr(err, "smc diagnose: ranking (");
    line_of(ranking ? strstr(ranking, " stress_free_temps ") : NULL, line, sizeof line);
    cr_expect(strstr(line, "no help: fits worse than the nominal refit ("), "the ranking on stderr: %s", line);
    free(md);
    free(err);
    snprintf(path, sizeof path, "%s/diagnosis.json", out);
    char *j = fx_slurp(path);
    cr_assert(j);
    cr_expect(strstr(j, "\"help\": \"winner") && strstr(j, "\"help\": \"no help: fits worse than the nominal refit") &&
                  strstr(j, "\"not_identifiable\": \"") && strstr(j, "\"best_effect\": \"measurement\""),
              "diagnosis.json: help and not_identifiable beside the old fields");
    free(j);
    fx_rmtree(dir);
}

/* The fitted pseudo-keys move their registry keys from the run's values: a
 * band's shift and width compose (shift 2 then width 4: A_s + 2 - 2, A_f +
 * 2 + 2), the heat input multiplies both resistivities, and their values at
 * the nominal are 0 and 1 (no change); exact, these are sums and products. */
Test(diagnose, pseudo_keys_compose_on_the_runs_values)
{
    smc_params p = nominal("configs/paper.ini", "");
    const smc_params q = p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_diag_set_param(&p, "sma.reverse_shift_C", 2.0, &e), SMC_OK, "%s", e.msg);
    cr_assert_eq(smc_diag_set_param(&p, "sma.reverse_width_C", 4.0, &e), SMC_OK, "%s", e.msg);
    cr_expect_float_eq(p.sma.As_C, q.sma.As_C, 1e-12);
    cr_expect_float_eq(p.sma.Af_C, q.sma.Af_C + 4.0, 1e-12);
    cr_expect_eq(p.sma.Ms_C, q.sma.Ms_C, "the forward band stays");
    cr_assert_eq(smc_diag_set_param(&p, "thermal.resistivity_scale", 1.25, &e), SMC_OK, "%s", e.msg);
    cr_expect_float_eq(p.thermal.resistivity_M_uohm_cm, 1.25 * q.thermal.resistivity_M_uohm_cm, 1e-12);
    cr_expect_float_eq(p.thermal.resistivity_A_uohm_cm, 1.25 * q.thermal.resistivity_A_uohm_cm, 1e-12);
    size_t off[2];
    double coef[2];
    cr_expect_eq(smc_diag_param_fields("sma.forward_width_C", off, coef), 2);
    cr_expect(coef[0] == -0.5 && coef[1] == 0.5);
    cr_expect_eq(smc_diag_param_fields("thermal.resistivity_scale", off, coef), 0, "a product has no fixed coefficient");
    cr_expect_eq(smc_diag_param_fields("smp.Tg_C", off, coef), 1);
    smc_params r = q;
    cr_assert_eq(smc_diag_set_param(&r, "thermal.resistivity_scale", 1.0, &e), SMC_OK);
    cr_assert_eq(smc_diag_set_param(&r, "sma.forward_shift_C", 0.0, &e), SMC_OK);
    cr_expect(r.thermal.resistivity_A_uohm_cm == q.thermal.resistivity_A_uohm_cm && r.sma.Mf_C == q.sma.Mf_C);
}
