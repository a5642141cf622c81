/* CSV and JSON result files of a run. */
#include "studies/report.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "smc/io.h"
#include "util/io_impl.h"
#include "studies/warn.h"
#include "util/internal.h"

/* Everything a result file may be written from; one writer signature for all. */
typedef struct {
    const smc_trajectory *tr;
    const smc_metrics *mt;
    const smc_report_info *info;
} report_src;

static void write_timeseries(FILE *f, const report_src *src)
{
    const smc_trajectory *tr = src->tr;
    fputs("time_s,temperature_C,deflection_mm,curvature_mid_per_mm,sma_xi_mean,smp_zeta_g_mean,"
          "current_A,wire_temperature_C,smp_min_temperature_C,smp_mean_temperature_C,smp_max_temperature_C,"
          "top_surface_temperature_C,smp_rubbery_area_fraction,electrical_power_W,true_deflection_mm\n", f);
    for (size_t k = 0; k < tr->n; k++) {
        const smc_sample *s = &tr->s[k];
        const smc_thermal_sample *h = &s->heat;
        fprintf(f, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.6g,%.9g,%.9g,%.9g,%.9g,%.9g,%.6g,%.6g,%.9g\n", s->t_s, s->T_C,
                s->deflection_mm, s->kappa_mid_per_mm, s->xi_mean, s->zeta_mean, s->current_A, h->T_wire_C,
                h->T_smp_min_C, h->T_smp_mean_C, h->T_smp_max_C, h->T_top_C, h->rubbery_fraction, h->power_W,
                s->true_deflection_mm);
    }
}

static void write_shapes(FILE *f, const report_src *src)
{
    const smc_trajectory *tr = src->tr;
    fputs("time_s,s_mm,x_mm,y_mm\n", f);
    for (size_t k = 0; k < tr->nshape; k++) {
        if (k > 0)
            fputs("\n\n", f); /* two blank lines: one gnuplot data set (index) per shape */
        for (size_t j = 0; j < tr->npts; j++)
            fprintf(f, "%.9g,%.9g,%.9g,%.9g\n", tr->shape_t[k], tr->shape_s[j],
                    tr->shape_x[k * tr->npts + j], tr->shape_y[k * tr->npts + j]);
    }
}

static void write_map(FILE *f, const report_src *src)
{
    const smc_trajectory *tr = src->tr;
    fputs("time_s,y_mm,z_mm,temperature_C\n", f);
    for (size_t k = 0; k < tr->nshape; k++) {
        if (k > 0)
            fputs("\n\n", f);
        for (size_t c = 0; c < tr->ncell; c++)
            fprintf(f, "%.9g,%.9g,%.9g,%.9g\n", tr->shape_t[k], tr->cell_y[c], tr->cell_z[c],
                    tr->cell_T[k * tr->ncell + c]);
    }
}

static void write_cycles(FILE *f, const report_src *src)
{
    const smc_metrics *mt = src->mt;
    fputs("cycle,max_deflection_mm,settled_deflection_mm,stroke_mm,wire_T_min_C,wire_T_max_C,xi_min,xi_max,"
          "transformation_complete\n", f);
    for (int c = 0; c < mt->cycles; c++)
        fprintf(f, "%d,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d\n", c + 1, mt->cycle_max_mm[c], mt->cycle_settled_mm[c],
                mt->cycle_stroke_mm[c], mt->cycle_wire_T_min_C[c], mt->cycle_wire_T_max_C[c], mt->cycle_xi_min[c],
                mt->cycle_xi_max[c], mt->cycle_complete[c]);
}

/* A number with 9 significant digits, or null (JSON has no NaN or Inf). */
static void json_num9(FILE *f, double v)
{
    smc_json_number_g(f, v, 9);
}

static void json_array(FILE *f, const char *key, const double *v, int n, int last)
{
    fprintf(f, "  \"%s\": [", key);
    for (int i = 0; i < n; i++) {
        fputs(i ? ", " : "", f);
        json_num9(f, v[i]);
    }
    fprintf(f, "]%s\n", last ? "" : ",");
}

/* "warnings": the messages of w (none when NULL), one string each. */
static void json_warnings(FILE *f, const smc_warnings *w)
{
    const char *v[SMC_WARN_MAX];
    int n = w ? w->n : 0;
    for (int i = 0; i < n; i++)
        v[i] = w->msg[i];
    fputs("  \"warnings\": ", f);
    smc_json_string_array(f, v, (size_t)n);
    fprintf(f, ",\n  \"warnings_dropped\": %d,\n", w ? w->dropped : 0);
}

static void write_summary(FILE *f, const report_src *src)
{
    const smc_trajectory *tr = src->tr;
    const smc_metrics *mt = src->mt;
    const smc_report_info *info = src->info;
    const smc_solver_stats *st = &tr->stats;
    const smc_params *p = info->params;
    fprintf(f, "{\n  \"smc_version\": \"%s\",\n  \"config\": ", SMC_VERSION);
    smc_json_string(f, info->config_path);
    smc_json_trace(f, &info->trace);
    smc_json_numbers(f, ",\n  ", (smc_json_num[]){{"max_deflection_mm", mt->max_deflection_mm},
                                                 {"settled_deflection_mm", mt->settled_deflection_mm}}, 2, 9);
    fputs(",\n", f);
    fprintf(f, "  \"cycles\": %d,\n", mt->cycles);
    json_array(f, "cycle_max_deflection_mm", mt->cycle_max_mm, mt->cycles, 0);
    json_array(f, "cycle_settled_deflection_mm", mt->cycle_settled_mm, mt->cycles, 0);
    json_array(f, "cycle_stroke_mm", mt->cycle_stroke_mm, mt->cycles, 0);
    fprintf(f, "  \"periodic_tol_mm\": %g,\n  \"periodic_from_cycle\": %d,\n  \"periodic\": %s,\n"
               "  \"limit_stroke_mm\": ",
            p->cycles.periodic_tol_mm, mt->periodic_from_cycle, mt->periodic_from_cycle ? "true" : "false");
    json_num9(f, mt->limit_stroke_mm);
    smc_json_numbers(f, ",\n  ", (smc_json_num[]){{"wire_T_max_C", mt->wire_T_max_C}, {"smp_T_max_C", mt->smp_T_max_C}},
                     2, 9);
    fputs(",\n", f);
    json_warnings(f, info->warnings);
    fprintf(f, "  \"discretisation\": {\"elements\": %d, \"sma_cells\": %d, \"smp_width_cells\": %d, "
               "\"smp_thickness_cells\": %d, \"states\": %zu},\n",
            p->beam.elements, p->section.sma_cells, p->section.smp_width_cells,
            p->section.smp_thickness_cells, tr->nstates);
    fprintf(f, "  \"solver\": {\"rtol\": %g, \"atol\": %g, \"steps\": %ld, \"residual_evals\": %ld, "
               "\"jacobian_evals\": %ld, \"nonlinear_iterations\": %ld, \"nonlinear_failures\": %ld, "
               "\"error_test_failures\": %ld, \"root_events\": %ld, \"breakpoints\": %ld, "
               "\"mode_changes\": %ld},\n",
            p->solver.rtol, p->solver.atol, st->steps, st->res_evals, st->jac_evals, st->nonlin_iters,
            st->nonlin_fails, st->err_fails, st->root_events, st->breakpoints, st->mode_changes);
    fprintf(f, "  \"wall_time_s\": %.6f\n}\n", st->wall_s);
}

typedef void (*writer_fn)(FILE *, const report_src *);

int smc_report_write(const char *dir, const smc_trajectory *tr, const smc_metrics *mt,
                     const smc_report_info *info, smc_error *err)
{
    enum { NF = 5 };
    static const char *const names[NF] = {"timeseries.csv", "shapes.csv", "cycles.csv", "thermal_map.csv",
                                          "summary.json"};
    static const writer_fn fns[NF] = {write_timeseries, write_shapes, write_cycles, write_map, write_summary};
    const report_src src = {tr, mt, info};
    smc_atomic_file *af[NF] = {NULL, NULL, NULL, NULL, NULL};
    int rc = SMC_OK, k;
    SMC_TRY(smc_mkdir_p(dir, err));
    for (k = 0; k < NF; k++) {
        char path[SMC_PATH_LEN + 32];
        FILE *fp;
        snprintf(path, sizeof path, "%s/%s", dir, names[k]);
        SMC_TRY(smc_atomic_open(path, &af[k], &fp, err));
        fns[k](fp, &src);
        SMC_CHECK(!ferror(fp), err, SMC_EIO, "%s: write failed", path);
    }
    for (k = 0; k < NF; k++) /* every file complete on disk before any replaces its old version */
        SMC_TRY(smc_atomic_sync(af[k], err));
done:
    for (k = 0; k < NF; k++) { /* then all renames, or none */
        if (af[k] && !rc)
            rc = smc_atomic_commit(af[k], err);
        else if (af[k])
            smc_atomic_abort(af[k]);
    }
    return rc;
}
