/* The sparse Jacobian against a dense central finite difference of the
 * residual for the model variants test_model.c does not cover: heat transfer
 * (with latent heat and radiation), SMP viscoelasticity, thermal expansion and
 * the free strip on the ground.  J = dF/dy + cj dF/dy' is compared entry by
 * entry (zeros included), 1e-5 of each column's largest entry. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "engine/jac.h"
#include "smc/config.h"
#include "engine/model.h"
#include "smc/params.h"

static double check(smc_params *p, const char *name)
{
    smc_error e = {0, ""};
    smc_model *m;
    cr_assert_eq(smc_model_alloc(p, &m, &e), SMC_OK, "%s: %s", name, e.msg);
    smc_model_set_temperature(m, NULL, 60.0);
    size_t n = smc_model_size(m);
    double *y = malloc(n * sizeof *y), *yp = calloc(n, sizeof *yp), *Fp = malloc(n * sizeof *Fp), *Fm = malloc(n * sizeof *Fm);
    smc_model_initial_state(m, y);
    srand(7);
    for (size_t k = 0; k < n; k++) { /* a state and rates away from the flat start */
        double r = (double)rand() / RAND_MAX - 0.5;
        y[k] += 1e-3 * r * (fabs(y[k]) + 1e-2);
        yp[k] = 1e-3 * ((double)rand() / RAND_MAX - 0.5);
    }
    int entered = 0;
    smc_model_update_modes(m, 0.0, y, yp, &entered);
    struct smc_jac J;
    smc_jac_begin_pattern(&J, n);
    smc_model_jacobian(m, 0.0, y, yp, 1.0, 1.0, &J);
    cr_assert_eq(smc_jac_finish_pattern(&J), 0);
    double cj = 7.0, worst = 0;
    smc_jac_zero(&J);
    smc_model_jacobian(m, 0.0, y, yp, 1.0, cj, &J);
    cr_expect_eq(J.miss, 0, "%s: entries outside the pattern", name);
    for (size_t j = 0; j < n; j++) {
        double h = 1e-7 * (fabs(y[j]) + 1e-3), yj = y[j], ypj = yp[j];
        y[j] = yj + h, yp[j] = ypj + cj * h;
        smc_model_residual(m, 0.0, y, yp, Fp);
        y[j] = yj - h, yp[j] = ypj - cj * h;
        smc_model_residual(m, 0.0, y, yp, Fm);
        y[j] = yj, yp[j] = ypj;
        double colmax = 0;
        for (size_t i = 0; i < n; i++)
            colmax = fmax(colmax, fabs((Fp[i] - Fm[i]) / (2 * h)));
        for (size_t i = 0; i < n; i++) {
            double fd = (Fp[i] - Fm[i]) / (2 * h), an = 0;
            for (size_t q = J.rowptr[i]; q < J.rowptr[i + 1]; q++)
                if (J.col[q] == j)
                    an = J.val[q];
            if (colmax > 0)
                worst = fmax(worst, fabs(an - fd) / colmax);
        }
    }
    smc_jac_clear(&J);
    free(y);
    free(yp);
    free(Fp);
    free(Fm);
    smc_model_free(m);
    cr_log_info("%s: %zu unknowns, worst entry %.2e of its column's largest", name, n, worst);
    return worst;
}

static smc_params small(void)
{
    smc_params p;
    smc_error e = {0, ""};
    cr_assert_eq(smc_config_load("configs/paper.ini", &p, &e), SMC_OK);
    p.beam.elements = 3;
    p.section.sma_cells = 4;
    p.section.smp_thickness_cells = 4;
    return p;
}

Test(jacobian, heat_transfer_with_latent_heat_and_radiation)
{
    smc_params p = small();
    p.thermal.model = SMC_THERMAL_CONDUCTION;
    p.thermal.latent_heat = p.thermal.radiation = 1;
    p.section.smp_width_cells = 3;
    p.protocol.kind = SMC_PROTOCOL_CURRENT;
    cr_expect(check(&p, "heat transfer") < 1e-5);
}

Test(jacobian, viscoelastic_and_thermal_expansion)
{
    smc_params p = small();
    p.effects.viscoelastic = p.effects.thermal_expansion = 1;
    cr_expect(check(&p, "viscoelastic + thermal expansion") < 1e-5);
}

Test(jacobian, free_strip_on_the_ground)
{
    smc_params p = small();
    p.beam.supports = SMC_SUPPORT_FREE;
    p.beam.elements = SMC_MIN_LOADED_ELEMENTS;
    p.effects.self_weight = p.effects.ground_contact = 1;
    cr_expect(check(&p, "ground contact") < 1e-5);
}

/* p isothermal, then with heat transfer (3 cells across the width, current-driven). */
static void check_with_heat_transfer(smc_params p, const char *name)
{
    char both[96];
    cr_expect(check(&p, name) < 1e-5);
    p.thermal.model = SMC_THERMAL_CONDUCTION;
    p.section.smp_width_cells = 3;
    p.protocol.kind = SMC_PROTOCOL_CURRENT;
    snprintf(both, sizeof both, "%s + heat transfer", name);
    cr_expect(check(&p, both) < 1e-5);
}

Test(jacobian, imperfect_bond_with_heat_transfer)
{
    smc_params p = small();
    p.effects.imperfect_bond = 1;
    check_with_heat_transfer(p, "imperfect bond");
}

Test(jacobian, series_bond_with_heat_transfer)
{
    smc_params p = small();
    p.effects.imperfect_bond = 1;
    p.effects.bond_model = SMC_BOND_SERIES;
    p.effects.bond_strain_ratio = 0.6;
    check_with_heat_transfer(p, "series bond");
}
