/* make bench: wall time of the paper cycle (median of repeated runs) with the
 * solver statistics, the accuracy per fibre of the two layer rules, and the
 * scaling of one cycle with sections and fibres. */
#define _XOPEN_SOURCE 700 /* realpath */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "smc/config.h"
#include "engine/model.h"
#include "engine/solver.h"
#include "smc/sweep.h"
#include "engine/effects.h"
#include "smc/metrics.h"
#include "smc/protocol.h"

#define REPEAT 7

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* Median wall time of REPEAT solves; the statistics of the last. */
static int timed(const smc_params *p, double *median, smc_trajectory **last)
{
    smc_error e = {0, ""};
    double w[REPEAT];
    for (int r = 0; r < REPEAT; r++) {
        smc_model *m = NULL;
        smc_protocol *pr = NULL;
        smc_trajectory *tr = NULL;
        smc_solve_opts o = {.samples = (size_t)p->output.samples_per_cycle * p->protocol.cycles};
        int rc = smc_model_alloc(p, &m, &e) || smc_protocol_alloc(p, &pr, &e) || smc_solve(m, pr, &o, &tr, &e);
        smc_model_free(m);
        smc_protocol_free(pr);
        if (rc) {
            fprintf(stderr, "bench: %s\n", e.msg);
            return 1;
        }
        w[r] = tr->stats.wall_s;
        if (r + 1 < REPEAT)
            smc_trajectory_free(tr);
        else
            *last = tr;
    }
    qsort(w, REPEAT, sizeof *w, cmp);
    *median = w[REPEAT / 2];
    return 0;
}

/* Cost of each effect alone relative to the nominal paper cycle. */
static int bench_effects(const char *cfg)
{
    smc_params base;
    smc_error e = {0, ""};
    if (smc_config_load(cfg, &base, &e))
        return 1;
    double med, nominal;
    smc_trajectory *tr;
    if (timed(&base, &nominal, &tr))
        return 1;
    smc_trajectory_free(tr);
    size_t n;
    const smc_effect_info *t = smc_effect_table(&n);
    printf("effect costs (one paper cycle, median of %d; nominal %.1f ms)\n", REPEAT, 1e3 * nominal);
    for (size_t i = 0; i < n; i++) {
        smc_params p = base;
        char set[256], *save = NULL;
        /* a distributed load needs SMC_MIN_LOADED_ELEMENTS (ground contact's requires say so) */
        snprintf(set, sizeof set, "%s=%s %s%s", t[i].switch_key, t[i].on_value, t[i].requires,
                 strcmp(t[i].name, "self_weight") ? "" : " beam.elements=16");
        for (char *tok = strtok_r(set, " ", &save); tok; tok = strtok_r(NULL, " ", &save))
            smc_config_apply_set(&p, tok, &e);
        if (timed(&p, &med, &tr))
            return 1;
        printf("  %-20s %8.1f ms  %5.1fx  (%zu unknowns)\n", t[i].name, 1e3 * med, med / nominal, tr->nstates);
        smc_trajectory_free(tr);
    }
    printf("\n");
    return 0;
}

/* 1000-point one-cycle Latin-hypercube sweep on 1 and on 2 threads. */
static int bench_sweep(const char *cfg)
{
    char dir[] = "/tmp/smc-bench-XXXXXX", path[256], abs_cfg[512];
    if (!mkdtemp(dir) || !realpath(cfg, abs_cfg))
        return 1;
    snprintf(path, sizeof path, "%s/s.ini", dir);
    FILE *f = fopen(path, "w");
    if (!f)
        return 1;
    fprintf(f, "[sweep]\nbase = %s\nmode = lhs\nsamples = 1000\nseed = 3\n"
               "smp.Tg_C = 38:46\ngeometry.thickness_mm = 1.2:2.4\n", abs_cfg);
    fclose(f);
    smc_error e = {0, ""};
    smc_sweep *s;
    if (smc_sweep_load(path, &s, &e)) {
        fprintf(stderr, "bench: %s\n", e.msg);
        return 1;
    }
    double w[2];
    for (int k = 0; k < 2; k++) {
        char out[300], cmd[400];
        snprintf(out, sizeof out, "%s/out%d", dir, k + 1);
        smc_sweep_run_opts o = {.threads = k + 1};
        smc_sweep_stats st;
        if (smc_sweep_run(s, out, &o, &st, &e)) {
            fprintf(stderr, "bench: %s\n", e.msg);
            smc_sweep_free(s);
            return 1;
        }
        w[k] = st.wall_s;
        printf("1000-point one-cycle sweep, %d thread%s: %.2f s (%zu failed; target < 30 s on 2 cores)\n", k + 1,
               k ? "s" : "", st.wall_s, st.failed);
        snprintf(cmd, sizeof cmd, "rm -rf '%s'", out);
        if (system(cmd) != 0)
            fprintf(stderr, "bench: could not remove %s\n", out);
    }
    printf("thread speed-up: %.2fx\n\n", w[0] / w[1]);
    smc_sweep_free(s);
    unlink(path);
    rmdir(dir);
    return 0;
}

/* Fibres vs error vs time: hot and settled deflection of the cycle for each
 * layer rule on 2..20 wire cells (SMP cells 2x, up to 24) against 32 + 32
 * gauss cells (64 + 64 fibres) at rtol 1e-10. */
static int bench_layers(const smc_params *p)
{
    smc_params q = *p;
    smc_trajectory *tr;
    double med, hot, settled;
    q.section.layer_rule = SMC_LAYER_GAUSS;
    q.section.sma_cells = q.section.smp_thickness_cells = 32;
    q.solver.rtol = 1e-10;
    q.solver.atol = 1e-12;
    if (timed(&q, &med, &tr))
        return 1;
    smc_metrics mt;
    smc_error e = {0, ""};
    smc_protocol *pr = NULL;
    if (smc_protocol_alloc(&q, &pr, &e) || smc_metrics_compute(tr, pr, q.cycles.periodic_tol_mm, &mt, &e)) {
        fprintf(stderr, "bench: %s\n", e.msg);
        return 1;
    }
    hot = mt.max_deflection_mm;
    settled = mt.settled_deflection_mm;
    smc_metrics_clear(&mt);
    smc_trajectory_free(tr);
    printf("accuracy per fibre (section.layer_rule): reference 64 + 64 gauss fibres at rtol 1e-10: hot %.6f mm, "
           "settled %.3e mm\n", hot, settled);
    printf("%10s %6s %6s %8s %12s %12s %8s %10s\n", "rule", "wire", "smp", "states", "hot_err_mm", "settled_err_mm",
           "steps", "wall_ms");
    const int wc[4] = {2, 4, 8, 20}, zc[4] = {4, 8, 16, 24};
    int rc = 0;
    for (int rule = 0; rule < 2 && !rc; rule++)
        for (int j = 0; j < 4 && !rc; j++) {
            q = *p;
            q.section.layer_rule = rule;
            q.section.sma_cells = wc[j];
            q.section.smp_thickness_cells = zc[j];
            int nf = rule == SMC_LAYER_GAUSS ? 2 : 1;
            if ((rc = timed(&q, &med, &tr)))
                break;
            if ((rc = smc_metrics_compute(tr, pr, q.cycles.periodic_tol_mm, &mt, &e)))
                fprintf(stderr, "bench: %s\n", e.msg);
            else
                printf("%10s %6d %6d %8zu %12.2e %12.2e %8ld %10.1f\n", rule ? "gauss" : "midpoint", nf * wc[j],
                       nf * zc[j], tr->nstates, mt.max_deflection_mm - hot, mt.settled_deflection_mm - settled,
                       tr->stats.steps, 1e3 * med);
            smc_metrics_clear(&mt);
            smc_trajectory_free(tr);
        }
    smc_protocol_free(pr);
    printf("\n");
    return rc;
}

int main(int argc, char **argv)
{
    const char *cfg = argc > 1 ? argv[1] : "configs/paper.ini";
    smc_params p;
    smc_error e = {0, ""};
    if (smc_config_load(cfg, &p, &e)) {
        fprintf(stderr, "bench: %s\n", e.msg);
        return 2;
    }
    double med;
    smc_trajectory *tr;
    if (timed(&p, &med, &tr))
        return 1;
    const smc_solver_stats *s = &tr->stats;
    printf("paper cycle (%s), median of %d runs\n", cfg, REPEAT);
    printf("  states %zu, steps %ld, residual evals %ld, jacobian evals %ld, nonlinear iters %ld,\n"
           "  nonlinear fails %ld, error-test fails %ld, root events %ld, restarts %ld\n",
           tr->nstates, s->steps, s->res_evals, s->jac_evals, s->nonlin_iters, s->nonlin_fails,
           s->err_fails, s->root_events, s->root_events + s->breakpoints);
    printf("  wall time per cycle: %.1f ms (target < 50 ms)\n\n", 1e3 * med);
    smc_trajectory_free(tr);

    smc_params five = p;
    five.protocol.cycles = 5;
    if (timed(&five, &med, &tr))
        return 1;
    printf("5-cycle study: %.1f ms (target < 200 ms), %ld steps\n\n", 1e3 * med, tr->stats.steps);
    smc_trajectory_free(tr);
    smc_params ex;
    if (smc_config_load("configs/paper-experiment.ini", &ex, &e) == SMC_OK && timed(&ex, &med, &tr) == 0) {
        printf("paper experiment (2.2 A, heat transfer, %zu unknowns): %.0f ms per cycle (target < 500 ms), %ld steps\n\n",
               tr->nstates, 1e3 * med, tr->stats.steps);
        smc_trajectory_free(tr);
    }
    if (bench_layers(&p) || bench_effects(cfg) || bench_sweep(cfg))
        return 1;

    printf("scaling of one cycle (median wall, ms): sections x fibres per section\n");
    printf("%10s %12s %10s %8s %10s %12s\n", "elements", "fibres/sec", "states", "steps", "wall_ms", "us/step/state");
    const int ne[3] = {4, 8, 16}, sc[3] = {10, 20, 40}, zc[3] = {12, 24, 48};
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            smc_params q = p;
            q.beam.elements = ne[i];
            q.section.sma_cells = sc[j];
            q.section.smp_thickness_cells = zc[j];
            if (timed(&q, &med, &tr))
                return 1;
            printf("%10d %12d %10zu %8ld %10.1f %12.4f\n", ne[i], sc[j] + zc[j], tr->nstates,
                   tr->stats.steps, 1e3 * med, 1e6 * med / (double)tr->stats.steps / (double)tr->nstates);
            smc_trajectory_free(tr);
        }
    return 0;
}
