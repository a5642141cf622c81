/* smc material: drive one fibre of the SMA or SMP law through a standard test
 * (DSC-like sweep, constant-stress actuation, pseudoelastic loop, SMP
 * shape-memory cycle) and write the path as CSV.  The SMA fibre is a straight
 * wire whose memorised shape is the reference (eps_mem_full = 0). */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "commands.h"
#include "smc/calibrate.h"
#include "smc/sma.h"
#include "smc/smp.h"

#define LEG_STEPS 1000        /* increments of a mechanical load or unload leg */
#define MARGIN_C 20.0         /* sweeps start and end this far outside the band */
#define MAX_SWEEP_STEPS 10000000

enum { MAT_SMA, MAT_SMP };
enum { USES_STRESS = 1, USES_TEMPERATURE = 2, USES_STRAIN = 4, USES_STEP = 8, USES_COMPARE = 16 };

/* Test options as given; has_* says which were. */
typedef struct mopts {
    double stress, temperature, strain, step;
    int has_stress, has_temperature, has_strain;
} mopts;

/* The fibre under test and where its rows go. */
typedef struct mpoint {
    const smc_params *p;
    int material;
    smc_sma_state sma;
    smc_sma_branch br; /* branch memory (sma.kinetics brinson, tanaka) */
    smc_smp_state smp;
    double T, eps, sigma, zeta;
    int step;
    FILE *f;
} mpoint;

/* One leg of a test: from the current state to temperature T1 and to
 * stress/strain x1 (linear in both) in n increments. */
typedef struct leg {
    const char *stage;
    double T1, x1;
    int stress_control;
    int n;
} leg;

/* ---- material point ---------------------------------------------------- */

static void write_header(const mpoint *m)
{
    fputs(m->material == MAT_SMA ? "step,temperature_C,stress_MPa,strain,xi,eps_t\n"
                                 : "step,stage,temperature_C,stress_MPa,strain,eps_in,zeta_g\n",
          m->f);
}

static void write_row(const mpoint *m, const char *stage)
{
    if (m->material == MAT_SMA)
        fprintf(m->f, "%d,%.10g,%.10g,%.10g,%.10g,%.10g\n", m->step, m->T, m->sigma, m->eps,
                m->sma.xi, m->sma.eps_t);
    else
        fprintf(m->f, "%d,%s,%.10g,%.10g,%.10g,%.10g,%.10g\n", m->step, stage, m->T, m->sigma,
                m->eps, m->smp.eps_in, m->zeta);
}

/* Advance the fibre to temperature T and stress (or strain) x. */
static int point_update(mpoint *m, double T, double x, int stress_control, smc_error *err)
{
    smc_error e = {0, ""};
    int rc;
    if (m->material == MAT_SMA) {
        smc_sma_result r;
        rc = stress_control ? smc_sma_update_stress_b(&m->p->sma, &m->sma, &m->br, x, 0.0, T, &r, &e)
                            : smc_sma_update_strain_b(&m->p->sma, &m->sma, &m->br, x, 0.0, T, &r, &e);
        m->sigma = r.sigma;
        m->eps = r.eps;
    } else {
        smc_smp_result r;
        rc = stress_control ? smc_smp_update_stress(&m->p->smp, &m->smp, x, m->T, T, &r, &e)
                            : smc_smp_update_strain(&m->p->smp, &m->smp, x, m->T, T, &r, &e);
        m->sigma = r.sigma;
        m->eps = r.eps;
        m->zeta = r.zeta;
    }
    m->T = T;
    if (rc == SMC_OK && !(isfinite(m->sigma) && isfinite(m->eps)))
        rc = smc_error_set(&e, SMC_ENUMERIC, "non-finite stress or strain");
    if (rc != SMC_OK)
        return smc_error_set(err, rc, "step %d (T = %g degC): %s", m->step, T, e.msg);
    return SMC_OK;
}

/* The fibre's first row: its state at T0 under stress (or strain) x0. */
static int point_start(mpoint *m, double T0, double x0, int stress_control, smc_error *err)
{
    m->T = T0;
    m->step = 0;
    write_header(m);
    int rc = point_update(m, T0, x0, stress_control, err);
    if (rc == SMC_OK)
        write_row(m, "start");
    return rc;
}

static int run_leg(mpoint *m, const leg *g, smc_error *err)
{
    double T0 = m->T, x0 = g->stress_control ? m->sigma : m->eps;
    for (int i = 1; i <= g->n; i++) {
        double s = (double)i / g->n;
        m->step++;
        int rc = point_update(m, T0 + s * (g->T1 - T0), x0 + s * (g->x1 - x0), g->stress_control, err);
        if (rc)
            return rc;
        write_row(m, g->stage);
    }
    return SMC_OK;
}

static int run_legs(mpoint *m, const leg *legs, size_t n, smc_error *err)
{
    int rc = SMC_OK;
    for (size_t i = 0; i < n && rc == SMC_OK; i++)
        rc = run_leg(m, &legs[i], err);
    return rc;
}

/* Increments of a temperature sweep from T0 to T1 at about step degC each. */
static int sweep_steps(double T0, double T1, double step)
{
    double n = ceil(fabs(T1 - T0) / step - 1e-9);
    return n < 1 ? 1 : n > MAX_SWEEP_STEPS ? MAX_SWEEP_STEPS : (int)n;
}

/* ---- tests ------------------------------------------------------------- */

/* Cool from austenite to below the band and heat back at constant stress. */
static int sma_loop(mpoint *m, const mopts *o, double stress_default, smc_error *err)
{
    const smc_sma_params *a = &m->p->sma;
    double sigma = o->has_stress ? o->stress : stress_default;
    /* the band moves with stress by |sigma|/C (or not, per the switch) */
    double dM = -smc_sma_teff_fwd(a, 0.0, sigma), dA = -smc_sma_teff_rev(a, 0.0, sigma, NULL);
    double hi = fmax(a->Af_C + dA, a->Ms_C + dM) + MARGIN_C;
    double lo = fmin(a->Mf_C + dM, a->As_C + dA) - MARGIN_C;
    int n = sweep_steps(lo, hi, o->step);
    leg legs[] = {{"cool", lo, sigma, 1, n}, {"heat", hi, sigma, 1, n}};
    int rc = point_start(m, hi, sigma, 1, err);
    return rc ? rc : run_legs(m, legs, 2, err);
}

static int sma_dsc(mpoint *m, const mopts *o, smc_error *err)
{
    return sma_loop(m, o, 0.0, err);
}

static int sma_actuation(mpoint *m, const mopts *o, smc_error *err)
{
    return sma_loop(m, o, 100.0, err);
}

/* Isothermal: strain-controlled load, stress-controlled unload to zero. */
static int sma_pseudoelastic(mpoint *m, const mopts *o, smc_error *err)
{
    double T = o->has_temperature ? o->temperature : m->p->sma.Af_C + MARGIN_C;
    double e = o->has_strain ? o->strain : 0.06;
    leg legs[] = {{"load", T, e, 0, LEG_STEPS}, {"unload", T, 0.0, 1, LEG_STEPS}};
    int rc = point_start(m, T, 0.0, 0, err);
    return rc ? rc : run_legs(m, legs, 2, err);
}

/* Classic SMP cycle; fixity and recovery go to stderr, not into the CSV. */
static int smp_shape_memory(mpoint *m, const mopts *o, smc_error *err)
{
    const smc_smp_params *q = &m->p->smp;
    double e = o->has_strain ? o->strain : 0.05;
    int n = sweep_steps(q->Tl_C, q->Th_C, o->step);
    leg first[] = {{"load", q->Th_C, e, 0, LEG_STEPS}, {"cool", q->Tl_C, e, 0, n},
                   {"unload", q->Tl_C, 0.0, 1, LEG_STEPS}};
    leg heat = {"heat", q->Th_C, 0.0, 1, n};
    int rc = point_start(m, q->Th_C, 0.0, 0, err);
    if (rc == SMC_OK)
        rc = run_legs(m, first, 3, err);
    double fixed = m->eps;
    if (rc == SMC_OK)
        rc = run_leg(m, &heat, err);
    if (rc == SMC_OK && fixed != 0.0)
        fprintf(stderr, "shape fixity = %.4f %%, shape recovery = %.4f %%\n", 100.0 * fixed / e,
                100.0 * (fixed - m->eps) / fixed);
    else if (rc == SMC_OK)
        fprintf(stderr, "shape fixity = 0 %%, shape recovery = n/a (nothing was fixed)\n");
    return rc;
}

typedef struct mtest {
    int material;
    const char *name;
    unsigned uses; /* USES_* options that mean something for this test */
    int (*fn)(mpoint *m, const mopts *o, smc_error *err);
} mtest;

static const mtest tests[] = {
    {MAT_SMA, "dsc", USES_STRESS | USES_STEP, sma_dsc},
    {MAT_SMA, "actuation", USES_STRESS | USES_STEP | USES_COMPARE, sma_actuation},
    {MAT_SMA, "pseudoelastic", USES_TEMPERATURE | USES_STRAIN, sma_pseudoelastic},
    {MAT_SMP, "shape-memory", USES_STRAIN | USES_STEP, smp_shape_memory},
};

#define NTESTS (sizeof tests / sizeof tests[0])

/* ---- command ----------------------------------------------------------- */

typedef struct mtext {
    const char *test, *stress, *temperature, *strain, *step, *compare;
} mtext;

static const mtest *find_test(const char *cmd, const char *material, const char *name)
{
    int mat = !strcmp(material, "sma") ? MAT_SMA : MAT_SMP;
    for (size_t i = 0; i < NTESTS; i++)
        if (!strcmp(tests[i].name, name) && tests[i].material == mat)
            return &tests[i];
    char list[128] = "";
    for (size_t i = 0; i < NTESTS; i++)
        if (tests[i].material == mat)
            snprintf(list + strlen(list), sizeof list - strlen(list), "%s%s", list[0] ? "|" : "", tests[i].name);
    smc_cli_usage(cmd, "%s has no test '%s'; %s supports --test %s", material, name, material, list);
    return NULL;
}

/* Convert the given option texts; an option the test ignores is an error. */
static int read_opts(const char *cmd, const mtext *t, const mtest *test, mopts *o)
{
    struct { const char *opt, *text; unsigned use; double lo, hi, *v; int *has; } spec[] = {
        {"--stress-MPa", t->stress, USES_STRESS, -1e5, 1e5, &o->stress, &o->has_stress},
        {"--temperature-C", t->temperature, USES_TEMPERATURE, -273.15, 2000, &o->temperature, &o->has_temperature},
        {"--strain", t->strain, USES_STRAIN, -1, 1, &o->strain, &o->has_strain},
        {"--step-C", t->step, USES_STEP, 1e-6, 1000, &o->step, NULL},
    };
    memset(o, 0, sizeof *o);
    o->step = 0.1;
    if (t->compare && !(test->uses & USES_COMPARE))
        return smc_cli_usage(cmd, "--compare does not apply to --test %s (only to actuation)", test->name);
    for (size_t i = 0; i < sizeof spec / sizeof spec[0]; i++) {
        if (!spec[i].text)
            continue;
        if (!(test->uses & spec[i].use))
            return smc_cli_usage(cmd, "%s does not apply to --test %s", spec[i].opt, test->name);
        int rc = smc_cli_number(cmd, spec[i].opt, spec[i].text, spec[i].lo, spec[i].hi, spec[i].v);
        if (rc)
            return rc;
        if (spec[i].has)
            *spec[i].has = 1;
    }
    return SMC_EXIT_OK;
}

/* ---- --compare: the law against a measured isobaric cycle ---------------------- */

/* The stress the comparison ran at: a followed column's range, or sigma. */
static void compare_stress_text(const smc_isobaric *d, double sigma, char *buf, size_t len)
{
    if (d->stress_followed)
        snprintf(buf, len, "along its temperature and stress path (stress column followed, %.2f-%.2f MPa)",
                 d->stress_min_MPa, d->stress_max_MPa);
    else
        snprintf(buf, len, "at %g MPa along its temperature path", sigma);
}

static void print_compare(const smc_isobaric *d, double sigma, const smc_isobaric_cmp *c)
{
    const char *names[4] = {"M_s", "M_f", "A_s", "A_f"};
    const double m[4] = {c->measured.Ms_C, c->measured.Mf_C, c->measured.As_C, c->measured.Af_C};
    const double f[4] = {c->model.Ms_C, c->model.Mf_C, c->model.As_C, c->model.Af_C};
    char how[128];
    compare_stress_text(d, sigma, how, sizeof how);
    if (!d->stress_followed && fabs(d->stress_mean_MPa - sigma) > 0.05 * fabs(sigma) + 2.0)
        fprintf(stderr, "smc material: warning: %s was measured at %.2f MPa, the model runs at %g MPa\n", d->path,
                d->stress_mean_MPa, sigma);
    fprintf(stderr, "compare %s (%zu rows, %.2f MPa) with the model %s:\n"
                    "strain rms error = %.6g\n"
                    "transformation temperatures, tangent construction on both curves (degC):\n"
                    "         measured     model     error\n", d->path, c->n, d->stress_mean_MPa, how, c->rms_strain);
    for (int i = 0; i < 4; i++)
        fprintf(stderr, "  %s  %10.2f %9.2f %+9.2f\n", names[i], m[i], f[i], f[i] - m[i]);
}

/* At --stress-MPa (default 100), or along the file's stress when it varies
 * (--stress-MPa then sets the printed loop only). */
static int run_compare(const char *cmd, const smc_params *p, const mopts *o, const smc_isobaric *d)
{
    smc_error err = {0, ""};
    smc_isobaric_cmp c;
    double sigma = o->has_stress ? o->stress : 100.0;
    int rc = d->stress_followed ? smc_isobaric_compare_test(&p->sma, d, &c, &err)
                                : smc_isobaric_compare(&p->sma, sigma, d, &c, &err);
    if (rc)
        return smc_cli_fail(cmd, &err, smc_cli_exit_code(rc));
    print_compare(d, sigma, &c);
    return SMC_EXIT_OK;
}

static int run_test(const smc_cli_args *a, const mtest *test, const mopts *o, const smc_params *p)
{
    smc_cli_out out;
    smc_error err = {0, ""};
    int rc = smc_cli_out_open(a->cmd, a->out, &out);
    if (rc)
        return rc;
    mpoint m = {.p = p, .material = test->material, .f = out.fp};
    smc_sma_branch_init(&p->sma, m.sma.xi, &m.br);
    int st = test->fn(&m, o, &err);
    if (st == SMC_OK && ferror(out.fp))
        st = smc_error_set(&err, SMC_EIO, "cannot write %s", a->out ? a->out : "standard output");
    rc = smc_cli_out_close(a->cmd, &out, st == SMC_OK);
    if (st != SMC_OK)
        return smc_cli_fail(a->cmd, &err, st == SMC_EIO ? SMC_EXIT_IO : SMC_EXIT_RUNTIME);
    return rc;
}

/* The test, then (--compare) the comparison; the measured file is read and
 * checked first, so a bad one writes nothing. */
static int run_with_compare(const smc_cli_args *a, const mtest *test, const mopts *o, const smc_params *p,
                            const char *compare)
{
    smc_error err = {0, ""};
    smc_isobaric d;
    if (!compare)
        return run_test(a, test, o, p);
    int st = smc_isobaric_read(compare, &d, &err), rc;
    if (st)
        rc = smc_cli_fail(a->cmd, &err, smc_cli_exit_code(st));
    else if ((rc = run_test(a, test, o, p)) == SMC_EXIT_OK)
        rc = run_compare(a->cmd, p, o, &d);
    smc_isobaric_clear(&d);
    return rc;
}

int smc_cmd_material(int argc, char **argv)
{
    mtext t = {0};
    smc_cli_opt opts[] = {
        {"--test", 1, &t.test},           {"--stress-MPa", 1, &t.stress},
        {"--temperature-C", 1, &t.temperature}, {"--strain", 1, &t.strain},
        {"--step-C", 1, &t.step},         {"--compare", 1, &t.compare},
    };
    smc_cli_args a;
    mopts o;
    smc_params p;
    int rc = smc_cli_parse(argc, argv, SMC_CLI_SET | SMC_CLI_OUT, opts, sizeof opts / sizeof opts[0], &a);
    if (rc)
        return rc;
    if (a.npos != 2)
        return smc_cli_usage(a.cmd, "expected MATERIAL (sma|smp) and CONFIG, got %d argument%s", a.npos, a.npos == 1 ? "" : "s");
    if (strcmp(a.pos[0], "sma") && strcmp(a.pos[0], "smp"))
        return smc_cli_usage(a.cmd, "unknown material '%s'; expected sma or smp", a.pos[0]);
    if (!t.test)
        return smc_cli_usage(a.cmd, "--test is required");
    const mtest *test = find_test(a.cmd, a.pos[0], t.test);
    if (!test)
        return SMC_EXIT_USAGE;
    if ((rc = read_opts(a.cmd, &t, test, &o)) || (rc = smc_cli_load(&a, a.pos[1], &p)))
        return rc;
    return run_with_compare(&a, test, &o, &p, t.compare);
}
