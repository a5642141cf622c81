/* The table of switchable effects and the measurement model. */
#include "engine/effects.h"
#include "util/internal.h"

#include <math.h>
#include <stdlib.h>

static const char *const p_weight[] = {"effects.gravity_m_per_s2", "effects.gravity_sense",
                                       "sma.density_g_per_cm3", "smp.density_g_per_cm3", NULL};
static const char *const p_expansion[] = {"effects.alpha_sma_M_per_K", "effects.alpha_sma_A_per_K",
                                          "effects.alpha_smp_g_per_K", "effects.alpha_smp_r_per_K", NULL};
static const char *const p_prestrain[] = {"effects.prestrain", "effects.prestrain_gradient_per_mm", NULL};
static const char *const p_measure[] = {"effects.measurement_lag_s", "effects.measurement_offset_mm",
                                        "effects.measurement_scale", NULL};
static const char *const p_heat[] = {"thermal.k_smp_W_per_mK", "thermal.h_top_W_per_m2K",
                                     "thermal.h_bottom_W_per_m2K", "thermal.contact_W_per_m2K", NULL};
static const char *const p_ground[] = {"thermal.ground_W_per_m2K", NULL};
static const char *const p_rad[] = {"thermal.emissivity", NULL};
static const char *const p_latent[] = {"thermal.latent_heat_J_per_kg", NULL};
static const char *const p_none[] = {NULL};
static const char *const p_contact[] = {"effects.ground_stiffness_N_per_mm2", "effects.ground_smoothing_mm", NULL};
static const char *const p_visco[] = {"effects.visco_modulus_MPa", "effects.visco_tau_s", "effects.wlf_C1",
                                      "effects.wlf_C2_K", NULL};
static const char *const p_bond[] = {"effects.bond_stiffness_N_per_mm2", "effects.bond_model", "effects.bond_strain_ratio", NULL};
static const char *const p_hcur[] = {"sma.H_sat", "sma.k_t_per_MPa", "sma.sigma_crit_MPa", NULL};

static const smc_effect_info table[] = {
    {"self_weight", "effects.self_weight", "on", "", p_weight,
     "gravity on both materials, opposing or assisting the bending", "NiTi 6.45 g/cm^3 (Table 2), TPU about 1.2 g/cm^3"},
    {"thermal_expansion", "effects.thermal_expansion", "on", "", p_expansion,
     "thermal strain of the wire (martensite/austenite) and of the SMP (glassy/rubbery mixture)",
     "Flexinol data 6.6e-6 / 11e-6 per K; polyurethane SMP about 1e-4 (glassy) to 2.5e-4 (rubbery) per K"},
    {"ground_contact", "effects.ground_contact", "on", "effects.self_weight=on beam.supports=free beam.elements=16", p_contact,
     "the strip lies on a rigid ground (smoothed unilateral penalty); with self_weight and beam.supports = free",
     "a stiff bench: the penalty only has to keep the sink (weight / stiffness) far below the deflection"},
    {"viscoelastic", "effects.viscoelastic", "on", "", p_visco,
     "SMP viscoelasticity: a Maxwell branch with a WLF time-temperature shift about T_g",
     "WLF universal constants C1 = 17.44, C2 = 51.6 K; branch modulus and relaxation time are fit parameters"},
    {"print_prestrain", "effects.print_prestrain", "on", "", p_prestrain,
     "strain frozen into the SMP by FDM printing, recovered on the first heating above T_g",
     "order 1e-3 along the raster for printed SMP (magnitude and gradient are fit parameters)"},
    {"measurement", "effects.measurement", "on", "", p_measure,
     "observed deflection as a first-order lag of the true one, with offset and scale",
     "camera tracking lag of a fraction of a second; a scale bar off by a few percent"},
    {"imperfect_bond", "effects.imperfect_bond", "on", "", p_bond,
     "imperfect wire-matrix interface: shear_lag (the wires slip and transfer force over a shear-lag length) or series (a compliant interface layer in series with the wire, bond_model = series)",
     "Cox shear lag k = 2 pi G_m / ln(R/r): about 5 G_m, so 1e3 N/mm^2 glassy, a few N/mm^2 rubbery; a debonded wire less; series: a ratio of 1 is a perfect bond, below it a more compliant interface (no published value for printed SMP: a fit parameter)"},
    {"heat_transfer", "thermal.model", "conduction", "protocol.kind=current", p_heat,
     "temperature solved over the cross-section (thermal.model = conduction) instead of uniform",
     "spec sec. 6: k 0.2 W/m/K, h 5-15 W/m^2/K, Flexinol resistivity 80-100 micro-ohm cm"},
    {"ground_contact_heat", "thermal.ground", "on", "thermal.model=conduction protocol.kind=current", p_ground, "heat conducted into the ground under the lower face",
     "contact conductance tens of W/m^2/K for a strip lying on a bench"},
    {"radiation", "thermal.radiation", "on", "thermal.model=conduction protocol.kind=current", p_rad, "grey-body radiation from the faces", "about 4 W/m^2/K at emissivity 0.5"},
    {"latent_heat", "thermal.latent_heat", "on", "thermal.model=conduction protocol.kind=current", p_latent, "latent heat of the SMA transformation in the wire",
     "Flexinol data 24.2 kJ/kg"},
    {"stress_free_temps", "sma.stress_dependent_temps", "off", "", p_none,
     "turning off the stress dependence of the transformation temperatures (switch to off)", "Table 2 C_A = C_M"},
    {"stress_dependent_H", "sma.H_model", "stress", "", p_hcur, "H_cur(sigma) instead of constant H (H_model = stress)",
     "Lagoudas 2012 1D calibrations: H_sat 0.047-0.12, k_t 0.005-0.021 /MPa, sigma_crit 0-140 MPa"},
};

const smc_effect_info *smc_effect_table(size_t *n)
{
    *n = sizeof table / sizeof table[0];
    return table;
}

void smc_lag_filter(const double *t, const double *u, size_t n, double tau, double *y)
{
    if (n == 0)
        return;
    y[0] = u[0];
    for (size_t k = 1; k < n; k++) {
        double h = t[k] - t[k - 1];
        if (!(tau > 0) || !(h > 0)) {
            y[k] = tau > 0 ? y[k - 1] : u[k];
            continue;
        }
        /* exact for u linear on [t_{k-1}, t_k] */
        double e = exp(-h / tau), slope = (u[k] - u[k - 1]) / h;
        y[k] = u[k] + (y[k - 1] - u[k - 1]) * e - slope * tau * (1.0 - e);
    }
}

int smc_measurement_apply(const smc_params *p, smc_trajectory *tr, smc_error *err)
{
    for (size_t k = 0; k < tr->n; k++)
        tr->s[k].true_deflection_mm = tr->s[k].deflection_mm;
    if (!p->effects.measurement || tr->n == 0)
        return SMC_OK;
    double *t;
    if (smc_alloc(&t, 3 * tr->n, sizeof *t, err, "measurement effect"))
        return SMC_ENOMEM;
    double *u = t + tr->n, *y = u + tr->n, c = p->effects.measurement_scale;
    for (size_t k = 0; k < tr->n; k++) {
        t[k] = tr->s[k].t_s;
        u[k] = tr->s[k].true_deflection_mm;
    }
    smc_lag_filter(t, u, tr->n, p->effects.measurement_lag_s, y);
    for (size_t k = 0; k < tr->n; k++)
        tr->s[k].deflection_mm = c * y[k] + p->effects.measurement_offset_mm;
    /* the chain is linear: the sensitivities of what is measured go through it too */
    for (size_t j = 0; j < tr->nsens; j++) {
        for (size_t k = 0; k < tr->n; k++)
            u[k] = tr->ddefl_dp[k * tr->nsens + j];
        smc_lag_filter(t, u, tr->n, p->effects.measurement_lag_s, y);
        for (size_t k = 0; k < tr->n; k++)
            tr->ddefl_dp[k * tr->nsens + j] = c * y[k];
    }
    free(t);
    return SMC_OK;
}
