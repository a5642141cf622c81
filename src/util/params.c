/* The parameter registry: every config key once, with type, unit, default,
 * bounds and a doc line.  Defaults describe the paper's actuator (spec sec. 1). */
#include "smc/params.h"
#include "util/params_impl.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#define OFF(f) offsetof(smc_params, f)
#define BIG 1e12
#define NOWARN 0, 0, NULL
#define D(sec, key, field, unit, def, lo, hi, doc) \
    {sec, key, SMC_PT_DOUBLE, OFF(field), unit, def, lo, hi, NULL, doc, NOWARN}
/* A number with a plausible band [wlo, whi] (src: where it comes from). */
#define DW(sec, key, field, unit, def, lo, hi, doc, wlo, whi, src) \
    {sec, key, SMC_PT_DOUBLE, OFF(field), unit, def, lo, hi, NULL, doc, wlo, whi, src}
#define I(sec, key, field, def, lo, hi, doc) \
    {sec, key, SMC_PT_INT, OFF(field), "", def, lo, hi, NULL, doc, NOWARN}
#define B(sec, key, field, def, doc) \
    {sec, key, SMC_PT_BOOL, OFF(field), "", def, 0, 1, "off|on", doc, NOWARN}
#define E(sec, key, field, def, choices, doc) \
    {sec, key, SMC_PT_ENUM, OFF(field), "", def, 0, 0, choices, doc, NOWARN}
#define S(sec, key, field, def, doc) \
    {sec, key, SMC_PT_STRING, OFF(field), "", def, 0, 0, NULL, doc, NOWARN}
#define NOLIM HUGE_VAL

/* Sources of the plausible bands shared by several keys. */
#define SRC_NITI_TEMPS "binary NiTi transforms between about -100 and +120 degC (Otsuka & Ren, Prog. Mater. Sci. 50 (2005) 511); paper Table 2: 45.67-74.48 degC"
#define SRC_CAM "NiTi stress influence coefficients are 5-15 MPa/degC (Lagoudas, Shape Memory Alloys, Springer 2008, ch. 3); paper Table 2: 10"
#define SRC_AIR "air: 2-25 W/(m^2 K) in free, 25-250 in forced convection (Incropera & DeWitt, Fundamentals of Heat and Mass Transfer, Table 1.1)"
#define SRC_RHO_NITI "NiTi 70-110 uOhm cm (Dynalloy Flexinol technical data: 80 martensite, 100 austenite)"

static const smc_param_info table[] = {
    D("geometry", "length_mm", geometry.length_mm, "mm", "80", 1, 1e4, "strip length L"),
    D("geometry", "width_mm", geometry.width_mm, "mm", "10", 0.1, 1e3, "strip width b"),
    D("geometry", "thickness_mm", geometry.thickness_mm, "mm", "2", 0.05, 100, "strip thickness h"),

    I("sma", "wire_count", sma.wire_count, "1", 0, 64, "number of SMA wires, evenly spaced across the width"),
    E("sma", "wire_shape", sma.wire_shape, "square", "square|round", "wire cross-section (COMSOL used a square of side = diameter)"),
    D("sma", "wire_diameter_mm", sma.wire_diameter_mm, "mm", "0.31", 0.01, 10, "wire diameter (round) or side (square)"),
    D("sma", "wire_offset_z_mm", sma.wire_offset_z_mm, "mm", "0", -50, 50, "wire centre above the mid-thickness plane"),
    D("sma", "shape_set_radius_mm", sma.shape_set_radius_mm, "mm", "35", 1, 1e6, "radius of the memorised U shape (austenite, stress free)"),
    DW("sma", "Ms_C", sma.Ms_C, "degC", "66.42", -200, 400, "martensite start temperature at zero stress", -100, 120, SRC_NITI_TEMPS),
    DW("sma", "Mf_C", sma.Mf_C, "degC", "45.67", -200, 400, "martensite finish temperature at zero stress", -100, 120, SRC_NITI_TEMPS),
    DW("sma", "As_C", sma.As_C, "degC", "56.99", -200, 400, "austenite start temperature at zero stress", -100, 120, SRC_NITI_TEMPS),
    DW("sma", "Af_C", sma.Af_C, "degC", "74.48", -200, 400, "austenite finish temperature at zero stress", -100, 120, SRC_NITI_TEMPS),
    DW("sma", "CA_MPa_per_C", sma.CA_MPa_per_C, "MPa/degC", "10", 0.1, 1000, "stress influence coefficient of the reverse (austenite) surfaces", 3, 20, SRC_CAM),
    DW("sma", "CM_MPa_per_C", sma.CM_MPa_per_C, "MPa/degC", "10", 0.1, 1000, "stress influence coefficient of the forward (martensite) surfaces", 3, 20, SRC_CAM),
    DW("sma", "H", sma.H, "", "0.056", 0, 0.2, "maximum transformation strain (constant-H model)", 0.01, 0.08, "NiTi recovers at most about 8 % transformation strain (Otsuka & Ren 2005); paper Table 2: 0.056"),
    E("sma", "H_model", sma.H_model, "constant", "constant|stress", "constant H (paper) or Lagoudas 2012 H_cur(sigma)"),
    D("sma", "H_min", sma.H_min, "", "0", 0, 0.2, "H_cur below sigma_crit (H_model = stress)"),
    D("sma", "H_sat", sma.H_sat, "", "0.056", 0, 0.2, "saturated H_cur at high stress (H_model = stress)"),
    D("sma", "k_t_per_MPa", sma.k_t_per_MPa, "1/MPa", "0.01", 1e-6, 10, "H_cur saturation rate (H_model = stress)"),
    D("sma", "sigma_crit_MPa", sma.sigma_crit_MPa, "MPa", "0", 0, 2000, "stress below which martensite forms self-accommodated (H_model = stress)"),
    DW("sma", "E_A_MPa", sma.E_A_MPa, "MPa", "78000", 1, 1e6, "Young's modulus of austenite", 30000, 100000, "NiTi austenite 40-90 GPa (Otsuka & Ren 2005; Dynalloy Flexinol: 83 GPa); paper Table 2: 78 GPa"),
    DW("sma", "E_M_MPa", sma.E_M_MPa, "MPa", "28000", 1, 1e6, "Young's modulus of martensite", 15000, 60000, "NiTi martensite 20-50 GPa (Dynalloy Flexinol: 28 GPa); paper Table 2: 28 GPa"),
    D("sma", "nu", sma.nu, "", "0.33", 0, 0.5, "Poisson's ratio (recorded; the 1D fibre law does not use it)"),
    D("sma", "n1", sma.n1, "", "0.5", 0.05, 10, "smooth-hardening exponent, forward start"),
    D("sma", "n2", sma.n2, "", "0.5", 0.05, 10, "smooth-hardening exponent, forward finish"),
    D("sma", "n3", sma.n3, "", "0.5", 0.05, 10, "smooth-hardening exponent, reverse start"),
    D("sma", "n4", sma.n4, "", "0.5", 0.05, 10, "smooth-hardening exponent, reverse finish"),
    E("sma", "kinetics", sma.kinetics, "lagoudas", "lagoudas|brinson|tanaka", "transformation kinetics between the start and finish surfaces: lagoudas = smooth hardening (n1..n4), brinson = Liang-Rogers cosine, tanaka = exponential (99 % at M_f, A_f); minor loops rescaled from the reversal point (brinson, tanaka)"),
    B("sma", "stress_dependent_temps", sma.stress_dependent_temps, "on", "transformation temperatures shift by |sigma|/C_A, |sigma|/C_M"),
    E("sma", "reverse_shift", sma.reverse_shift, "directional", "directional|abs", "reverse-surface stress shift: sigma (eps_t/xi)/(H C_A) as Lagoudas/COMSOL, or |sigma|/C_A"),
    E("sma", "memory", sma.memory, "prestrain", "prestrain|comsol_ramp", "prestrain: U memorised, flat by detwinned martensite; comsol_ramp: the paper's initial-strain ramp A_s -> A_f"),
    D("sma", "abs_smoothing_MPa", sma.abs_smoothing_MPa, "MPa", "0.5", 1e-6, 100, "width w of the smoothed |sigma| = sigma tanh(sigma/w) (sign_rule = smooth: regularises sign(sigma) at sigma = 0; unused with regulating)"),
    E("sma", "sign_rule", sma.sign_rule, "smooth", "smooth|regulating", "sgn(sigma) of the forward law d eps_t = H sgn(sigma) d xi: smooth = tanh(sigma/w) with w = abs_smoothing_MPa; regulating = the exact sign, a fibre whose stress reaches 0 while transforming forward holds sigma = 0 (Filippov: eps_t' keeps it, |eps_t'| <= H xi') until that needs more (abs_smoothing_MPa then unused; fewer steps on the shipped gauss sections, but not converging on 20 midpoint wire layers with heat transfer: the default stays smooth)"),
    DW("sma", "density_g_per_cm3", sma.density_g_per_cm3, "g/cm^3", "6.45", 0.1, 30, "SMA density (Table 2)", 6, 6.8, "NiTi 6.45 g/cm^3 (Dynalloy Flexinol; paper Table 2)"),

    E("smp", "mixture", smp.mixture, "reuss", "reuss|voigt", "phase mixture of the modulus: reuss = compliance mixture of Eq. (P5) (paper), voigt = stiffness mixture (a calibration option)"),
    DW("smp", "E_g_MPa", smp.E_g_MPa, "MPa", "1668.1", 1e-3, 1e6, "glassy Young's modulus (Table 1)", 500, 5000, "polyurethane SMP glassy modulus 0.5-5 GPa (SMP Technologies MM-series datasheet); paper Table 1: 1668 MPa"),
    D("smp", "nu_g", smp.nu_g, "", "0.41", 0, 0.5, "glassy Poisson's ratio (recorded; unused in 1D)"),
    DW("smp", "E_r_MPa", smp.E_r_MPa, "MPa", "1.64715", 1e-4, 1e6, "rubbery Young's modulus (Table 1)", 0.1, 100, "polyurethane SMP rubbery modulus 0.1-100 MPa, 10-1000 times below the glassy (Lendlein & Kelch, Angew. Chem. 41 (2002) 2034); paper Table 1: 1.65 MPa"),
    D("smp", "nu_r", smp.nu_r, "", "0.48", 0, 0.5, "rubbery Poisson's ratio (recorded; unused in 1D)"),
    DW("smp", "Tg_C", smp.Tg_C, "degC", "44.59", -100, 300, "glass transition temperature T_g", -40, 120, "shape-memory polyurethanes are made with T_g from about -40 to 120 degC (Lendlein & Kelch 2002); paper Table 2: 44.59 degC"),
    D("smp", "u_per_C", smp.u_per_C, "1/degC", "0.1975", 1e-4, 10, "glassy-fraction fit coefficient u (Eq. P3)"),
    D("smp", "v_per_C", smp.v_per_C, "1/degC", "0.234", 1e-4, 10, "glassy-fraction fit coefficient v (Eq. P3)"),
    D("smp", "Th_C", smp.Th_C, "degC", "119.1", -100, 400, "high temperature of the DMA fit, T_h"),
    D("smp", "Tl_C", smp.Tl_C, "degC", "25.9", -100, 400, "low temperature of the DMA fit, T_l"),
    DW("smp", "density_g_per_cm3", smp.density_g_per_cm3, "g/cm^3", "1.2", 0.1, 30, "SMP density (generic TPU)", 0.9, 1.5, "polyurethanes 1.0-1.3 g/cm^3 (generic TPU 1.1-1.25)"),

    I("section", "smp_width_cells", section.smp_width_cells, "1", 1, 400, "SMP fibre cells across the width"),
    I("section", "smp_thickness_cells", section.smp_thickness_cells, "24", 2, 400, "SMP fibre cells across the thickness"),
    I("section", "sma_cells", section.sma_cells, "20", 2, 200, "fibre layers across each wire's thickness (20: bending stiffness within 0.35 % for square and round wires)"),
    E("section", "layer_rule", section.layer_rule, "midpoint", "midpoint|gauss", "fibres per cell: midpoint = one at the cell's centroid (area and first moment exact; bending stiffness off by O(1/cells^2)); gauss = two of half the area at the centroid +- the cell's radius of gyration (area, first and second moments exact: a cell of uniform state bends exactly)"),

    I("beam", "elements", beam.elements, "16", 1, 4096, "beam elements along the arc length (16: within 0.35 % of the cantilever tables of spec sec. 8; an unloaded pin-roller strip is exact on any mesh; a distributed load, effects.self_weight or ground_contact, needs at least 16)"),
    E("beam", "supports", beam.supports, "pin_roller", "pin_roller|cantilever|free", "pin at s = 0 and roller at s = L (paper), clamp at s = 0, or free ends resting on the ground (needs effects.ground_contact; x held at s = 0)"),

    D("solver", "rtol", solver.rtol, "", "1e-6", 1e-12, 0.1, "IDA relative tolerance"),
    D("solver", "atol", solver.atol, "", "1e-8", 1e-16, 1, "IDA absolute tolerance, all components (strain, xi, rad, N, mm)"),
    I("solver", "max_steps", solver.max_steps, "100000", 10, 100000000, "maximum IDA steps between two outputs or events (IDASetMaxNumSteps)"),
    D("solver", "max_step_s", solver.max_step_s, "s", "0", 0, 1e9, "largest IDA step (0 = no limit)"),

    E("protocol", "kind", protocol.kind, "ramp", "ramp|table|current|current_table", "ramp: uniform T room -> T_max -> room; table: CSV time_s,temperature_C; current: current_A on for heat_time_s + hold_hot_s, off for cool_time_s + hold_cold_s (needs thermal.model = conduction); current_table: CSV time_s,current_A"),
    DW("protocol", "room_temperature_C", protocol.room_temperature_C, "degC", "26", -100, 300, "room temperature T_r: start and end of each ramp cycle", -40, 60, "an ambient a strip is tested in: -40 to 60 degC; paper Table 2: 26 degC"),
    DW("protocol", "T_max_C", protocol.T_max_C, "degC", "100", -100, 400, "peak temperature of the ramp", -NOLIM, SMC_SMP_LIMIT_C, "polyurethane SMP degrades from about 200-250 degC (SMC_SMP_LIMIT_C, smc/params.h); paper Sec. 2.2.5: 100 degC"),
    D("protocol", "heat_time_s", protocol.heat_time_s, "s", "60", 1e-3, 1e7, "duration of the heating ramp"),
    D("protocol", "hold_hot_s", protocol.hold_hot_s, "s", "0", 0, 1e7, "hold at T_max after heating"),
    D("protocol", "cool_time_s", protocol.cool_time_s, "s", "60", 1e-3, 1e7, "duration of the cooling ramp"),
    D("protocol", "hold_cold_s", protocol.hold_cold_s, "s", "0", 0, 1e7, "hold at room temperature after cooling"),
    I("protocol", "cycles", protocol.cycles, "1", 1, 100000, "number of heating/cooling cycles"),
    S("protocol", "table_file", protocol.table_file, "", "CSV with header time_s,temperature_C (kind = table) or time_s,current_A (kind = current_table); relative to the config file"),
    DW("protocol", "current_A", protocol.current_A, "A", "2.2", 0, 100, "wire current while on (kind = current; the paper's experiment: 2.2 A)", -NOLIM, 5, "Dynalloy Flexinol: 1.75 A for the 0.31 mm wire, 4 A for the thickest (0.51 mm), for a 1 s contraction; paper Sec. 3.2: 2.2 A"),

    E("thermal", "model", thermal.model, "isothermal", "isothermal|conduction", "isothermal: the protocol's uniform temperature (paper); conduction: temperatures solved over the cross-section"),
    DW("thermal", "k_smp_W_per_mK", thermal.k_smp_W_per_mK, "W/(m K)", "0.2", 1e-3, 1e4, "SMP thermal conductivity", 0.1, 0.5, "polyurethanes 0.15-0.3 W/(m K) (generic TPU; spec sec. 6)"),
    DW("thermal", "cp_smp_J_per_kgK", thermal.cp_smp_J_per_kgK, "J/(kg K)", "1600", 1, 1e5, "SMP specific heat", 1000, 2500, "polyurethanes 1.5-1.8 kJ/(kg K) (generic TPU; spec sec. 6)"),
    DW("thermal", "cp_sma_J_per_kgK", thermal.cp_sma_J_per_kgK, "J/(kg K)", "837", 1, 1e5, "NiTi specific heat", 300, 1000, "NiTi 450-840 J/(kg K) (Dynalloy Flexinol: 837)"),
    DW("thermal", "resistivity_M_uohm_cm", thermal.resistivity_M_uohm_cm, "uOhm cm", "80", 1, 1e4, "NiTi electrical resistivity, martensite", 50, 130, SRC_RHO_NITI),
    DW("thermal", "resistivity_A_uohm_cm", thermal.resistivity_A_uohm_cm, "uOhm cm", "100", 1, 1e4, "NiTi electrical resistivity, austenite", 50, 130, SRC_RHO_NITI),
    DW("thermal", "h_top_W_per_m2K", thermal.h_top_W_per_m2K, "W/(m^2 K)", "10", 0, 1e9, "convection coefficient, upper face", 2, 250, SRC_AIR),
    DW("thermal", "h_bottom_W_per_m2K", thermal.h_bottom_W_per_m2K, "W/(m^2 K)", "5", 0, 1e9, "convection coefficient, lower face (unless ground = on)", 2, 250, SRC_AIR),
    DW("thermal", "h_side_W_per_m2K", thermal.h_side_W_per_m2K, "W/(m^2 K)", "10", 0, 1e9, "convection coefficient, the two long side faces", 2, 250, SRC_AIR),
    D("thermal", "contact_W_per_m2K", thermal.contact_W_per_m2K, "W/(m^2 K)", "3000", 1e-3, 1e12, "wire-SMP interface conductance"),
    B("thermal", "ground", thermal.ground, "off", "lower face lies on a ground at ambient temperature"),
    D("thermal", "ground_W_per_m2K", thermal.ground_W_per_m2K, "W/(m^2 K)", "50", 0, 1e9, "contact conductance to the ground (ground = on)"),
    B("thermal", "radiation", thermal.radiation, "off", "grey-body radiation from the faces to the ambient"),
    D("thermal", "emissivity", thermal.emissivity, "", "0.5", 0, 1, "surface emissivity (radiation = on)"),
    B("thermal", "latent_heat", thermal.latent_heat, "off", "latent heat of the SMA transformation in the wire's energy balance"),
    DW("thermal", "latent_heat_J_per_kg", thermal.latent_heat_J_per_kg, "J/kg", "24200", 0, 1e7, "NiTi transformation latent heat (latent_heat = on)", 10000, 35000, "NiTi 12-30 kJ/kg by DSC (Dynalloy Flexinol: 24.2 kJ/kg)"),
    B("thermal", "bare_wire", thermal.bare_wire, "off", "check mode: the wire alone in air (no SMP heat path)"),
    D("thermal", "h_wire_W_per_m2K", thermal.h_wire_W_per_m2K, "W/(m^2 K)", "60", 0, 1e9, "convection from a bare wire (bare_wire = on)"),
    E("thermal", "wire_section", thermal.wire_section, "mechanical", "mechanical|round", "the wire's electrical and thermal section (Joule heat I^2 rho/A, heat capacity, latent heat, perimeter to the SMP and the air): mechanical = the mechanical model's wire (sma.wire_shape; square: d^2, 0.0961 mm^2 at 0.31 mm), round = the real round wire (pi d^2/4, 0.0755 mm^2) while the mechanics keep sma.wire_shape"),

    I("output", "samples_per_cycle", output.samples_per_cycle, "240", 2, 1000000, "rows of timeseries.csv per cycle"),
    D("cycles", "periodic_tol_mm", cycles.periodic_tol_mm, "mm", "0.01", 0, 1e3, "a cycle study is periodic from the cycle after which every stroke changes by less than this"),
    B("effects", "self_weight", effects.self_weight, "off", "gravity on both materials (densities sma.density_g_per_cm3, smp.density_g_per_cm3)"),
    D("effects", "gravity_m_per_s2", effects.gravity_m_per_s2, "m/s^2", "9.81", 0, 100, "gravitational acceleration (self_weight)"),
    E("effects", "gravity_sense", effects.gravity_sense, "opposes", "opposes|assists", "gravity opposes the bending (the strip lifts its weight: the paper's strip bending up) or assists it (self_weight)"),
    B("effects", "thermal_expansion", effects.thermal_expansion, "off", "thermal strain alpha (T - T_r) in both materials (T_r = protocol.room_temperature_C)"),
    D("effects", "alpha_sma_M_per_K", effects.alpha_sma_M_per_K, "1/K", "6.6e-6", 0, 1e-3, "NiTi expansion coefficient, martensite (Flexinol data)"),
    D("effects", "alpha_sma_A_per_K", effects.alpha_sma_A_per_K, "1/K", "11e-6", 0, 1e-3, "NiTi expansion coefficient, austenite (Flexinol data)"),
    D("effects", "alpha_smp_g_per_K", effects.alpha_smp_g_per_K, "1/K", "1e-4", 0, 1e-2, "SMP expansion coefficient, glassy (typical polyurethane SMP)"),
    D("effects", "alpha_smp_r_per_K", effects.alpha_smp_r_per_K, "1/K", "2.5e-4", 0, 1e-2, "SMP expansion coefficient, rubbery (typical polyurethane SMP)"),
    B("effects", "print_prestrain", effects.print_prestrain, "off", "FDM printing froze a strain along the raster, recovered on first heating above T_g"),
    D("effects", "prestrain", effects.prestrain, "", "0.002", -0.1, 0.1, "frozen print strain at mid-thickness (positive: printed stretched, shrinks on recovery)"),
    D("effects", "prestrain_gradient_per_mm", effects.prestrain_gradient_per_mm, "1/mm", "0.001", -1, 1, "through-thickness gradient of the print strain (upper layers more)"),
    B("effects", "ground_contact", effects.ground_contact, "off", "the strip lies on a flat rigid ground at y = 0 (unilateral penalty contact); use with self_weight and beam.supports = free"),
    D("effects", "ground_stiffness_N_per_mm2", effects.ground_stiffness_N_per_mm2, "N/mm^2", "10", 1e-6, 1e9, "penalty stiffness of the ground per length of strip (ground_contact)"),
    D("effects", "ground_smoothing_mm", effects.ground_smoothing_mm, "mm", "0.01", 1e-9, 10, "width of the smoothed contact onset (ground_contact)"),
    B("effects", "viscoelastic", effects.viscoelastic, "off", "SMP viscoelasticity: a Maxwell branch (standard linear solid) with a WLF time-temperature shift about T_g"),
    D("effects", "visco_modulus_MPa", effects.visco_modulus_MPa, "MPa", "200", 0, 1e5, "modulus of the Maxwell branch (viscoelastic)"),
    D("effects", "visco_tau_s", effects.visco_tau_s, "s", "5", 1e-6, 1e9, "relaxation time at T_g (viscoelastic)"),
    D("effects", "wlf_C1", effects.wlf_C1, "", "17.44", 0, 100, "WLF constant C1 (universal value 17.44)"),
    D("effects", "wlf_C2_K", effects.wlf_C2_K, "K", "51.6", 1, 1000, "WLF constant C2 (universal value 51.6 K)"),
    B("effects", "measurement", effects.measurement, "off", "observed deflection = scale x first-order lag of the true one + offset (camera tracking, scale bar)"),
    D("effects", "measurement_lag_s", effects.measurement_lag_s, "s", "0.5", 0, 1e4, "time constant of the observation lag (measurement)"),
    D("effects", "measurement_offset_mm", effects.measurement_offset_mm, "mm", "0", -1e3, 1e3, "offset of the observed deflection (measurement)"),
    D("effects", "measurement_scale", effects.measurement_scale, "", "1", 0.01, 100, "scale of the observed deflection, e.g. a mis-set scale bar (measurement)"),
    B("effects", "imperfect_bond", effects.imperfect_bond, "off", "finite shear stiffness between wire and matrix: the wires slip (shear-lag, Newmark partial interaction)"),
    D("effects", "bond_stiffness_N_per_mm2", effects.bond_stiffness_N_per_mm2, "N/mm^2", "10", 1e-3, 1e9, "interface shear force per length of wire per mm of slip, per wire (imperfect_bond)"),
    E("effects", "bond_model", effects.bond_model, "shear_lag", "shear_lag|series", "imperfect_bond as shear_lag: the wires slip along the strip against the interface shear stiffness; series: a compliant interface in series with each wire fibre, carrying its force (no slip unknowns)"),
    D("effects", "bond_strain_ratio", effects.bond_strain_ratio, "-", "0.8", 0.01, 1, "elastic strain of an austenitic wire over the matrix's at its height (imperfect_bond with bond_model = series): an interface compliance (1/ratio - 1)/E_A in series with the wire in every phase; 1: perfect bond"),
    S("output", "shape_times_s", output.shape_times_s, "auto", "times of the beam shapes in shapes.csv: comma list, or auto (start, then mid-heating, end of heating and end of each cycle; past 21 cycles, the first, the last, the one before it and 18 spread evenly between)"),
};

const smc_param_info *smc_param_table(size_t *n)
{
    if (n)
        *n = sizeof table / sizeof table[0];
    return table;
}

const smc_param_info *smc_param_by_offset(size_t offset)
{
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        if (table[i].offset == offset)
            return &table[i];
    return NULL;
}

const smc_param_info *smc_param_find(const char *section, const char *key)
{
    char sec[64];
    if (!key) { /* "section.key" form */
        const char *dot = strchr(section, '.');
        if (!dot || (size_t)(dot - section) >= sizeof sec)
            return NULL;
        memcpy(sec, section, (size_t)(dot - section));
        sec[dot - section] = '\0';
        section = sec;
        key = dot + 1;
    }
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        if (!strcmp(table[i].section, section) && !strcmp(table[i].key, key))
            return &table[i];
    return NULL;
}

void smc_params_default(smc_params *p)
{
    memset(p, 0, sizeof *p);
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        int rc = smc_param_set_text(p, &table[i], table[i].def, NULL);
        (void)rc; /* defaults are within bounds: tested in test_config.c */
    }
}

void smc_param_range_text(const smc_param_info *info, char *buf, size_t len)
{
    switch (info->type) {
    case SMC_PT_ENUM:
    case SMC_PT_BOOL:
        snprintf(buf, len, "one of %s", info->choices);
        break;
    case SMC_PT_STRING:
        snprintf(buf, len, "any text");
        break;
    case SMC_PT_INT:
        snprintf(buf, len, "integer in [%.0f, %.0f]", info->min, info->max);
        break;
    default:
        snprintf(buf, len, "[%g, %g]%s%s", info->min, info->max, *info->unit ? " " : "", info->unit);
    }
}

void smc_param_warn_text(const smc_param_info *info, char *buf, size_t len)
{
    const char *sp = *info->unit ? " " : "";
    if (!info->warn_source)
        snprintf(buf, len, "%s", "");
    else if (isinf(info->warn_min))
        snprintf(buf, len, "<= %g%s%s", info->warn_max, sp, info->unit);
    else if (isinf(info->warn_max))
        snprintf(buf, len, ">= %g%s%s", info->warn_min, sp, info->unit);
    else
        snprintf(buf, len, "[%g, %g]%s%s", info->warn_min, info->warn_max, sp, info->unit);
}

/* Index of name in "a|b|c", or -1. Case-insensitive; bools also take yes/no/true/false/1/0. */
static int choice_index(const char *choices, const char *name)
{
    int idx = 0;
    const char *p = choices;
    size_t n = strlen(name);
    while (*p) {
        const char *bar = strchr(p, '|');
        size_t l = bar ? (size_t)(bar - p) : strlen(p);
        if (l == n && !strncasecmp(p, name, n))
            return idx;
        if (!bar)
            break;
        p = bar + 1;
        idx++;
    }
    return -1;
}

static int bool_index(const char *t)
{
    static const char *const no[] = {"off", "no", "false", "0"}, *const yes[] = {"on", "yes", "true", "1"};
    for (int i = 0; i < 4; i++) {
        if (!strcasecmp(t, no[i]))
            return 0;
        if (!strcasecmp(t, yes[i]))
            return 1;
    }
    return -1;
}

static int range_error(const smc_param_info *info, const char *text, int code, smc_error *err)
{
    char range[160];
    smc_param_range_text(info, range, sizeof range);
    return smc_error_set(err, code, "%s.%s = '%s': %s; allowed: %s", info->section, info->key,
                         text, code == SMC_ERANGE ? "out of range" : "does not parse", range);
}

int smc_param_set_text(smc_params *p, const smc_param_info *info, const char *text,
                       smc_error *err)
{
    char *field = (char *)p + info->offset;
    char *end = NULL;
    if (info->type == SMC_PT_STRING) {
        if (strlen(text) >= SMC_PATH_LEN)
            return smc_error_set(err, SMC_ERANGE, "%s.%s: text longer than %d characters",
                                 info->section, info->key, SMC_PATH_LEN - 1);
        strcpy(field, text);
        return SMC_OK;
    }
    if (info->type == SMC_PT_ENUM || info->type == SMC_PT_BOOL) {
        int v = info->type == SMC_PT_BOOL ? bool_index(text) : choice_index(info->choices, text);
        if (v < 0)
            return range_error(info, text, SMC_EPARSE, err);
        *(int *)field = v;
        return SMC_OK;
    }
    errno = 0;
    double v = strtod(text, &end);
    if (end == text || errno == ERANGE || !isfinite(v))
        return range_error(info, text, SMC_EPARSE, err);
    while (*end == ' ' || *end == '\t')
        end++;
    if (*end)
        return range_error(info, text, SMC_EPARSE, err);
    if (info->type == SMC_PT_INT && v != floor(v))
        return range_error(info, text, SMC_EPARSE, err);
    if (v < info->min || v > info->max)
        return range_error(info, text, SMC_ERANGE, err);
    if (info->type == SMC_PT_INT)
        *(int *)field = (int)v;
    else
        *(double *)field = v;
    return SMC_OK;
}

double smc_param_get_number(const smc_params *p, const smc_param_info *info)
{
    const char *field = (const char *)p + info->offset;
    switch (info->type) {
    case SMC_PT_DOUBLE: return *(const double *)field;
    case SMC_PT_STRING: return NAN;
    default: return *(const int *)field;
    }
}

size_t smc_param_get_text(const smc_params *p, const smc_param_info *info, char *buf, size_t len)
{
    const char *field = (const char *)p + info->offset;
    int n;
    if (info->type == SMC_PT_STRING) {
        n = snprintf(buf, len, "%s", field);
    } else if (info->type == SMC_PT_ENUM || info->type == SMC_PT_BOOL) {
        int v = *(const int *)field, idx = 0;
        const char *c = info->choices;
        while (idx < v && strchr(c, '|')) {
            c = strchr(c, '|') + 1;
            idx++;
        }
        const char *bar = strchr(c, '|');
        n = snprintf(buf, len, "%.*s", bar ? (int)(bar - c) : (int)strlen(c), c);
    } else if (info->type == SMC_PT_INT) {
        n = snprintf(buf, len, "%d", *(const int *)field);
    } else {
        n = snprintf(buf, len, "%.17g", *(const double *)field);
    }
    return n > 0 ? (size_t)n : 0;
}

int smc_params_validate(const smc_params *p, smc_error *err)
{
    const smc_sma_params *a = &p->sma;
    const smc_smp_params *m = &p->smp;
    double r = 0.5 * a->wire_diameter_mm, h = 0.5 * p->geometry.thickness_mm;
    if (a->Mf_C >= a->Ms_C)
        return smc_error_set(err, SMC_EINVAL, "sma.Mf_C = %g must be below sma.Ms_C = %g", a->Mf_C, a->Ms_C);
    if (a->As_C >= a->Af_C)
        return smc_error_set(err, SMC_EINVAL, "sma.As_C = %g must be below sma.Af_C = %g", a->As_C, a->Af_C);
    if (a->Ms_C >= a->Af_C)
        return smc_error_set(err, SMC_EINVAL, "sma.Ms_C = %g must be below sma.Af_C = %g (no hysteresis otherwise)", a->Ms_C, a->Af_C);
    if (a->Mf_C >= a->As_C)
        return smc_error_set(err, SMC_EINVAL, "sma.Mf_C = %g must be below sma.As_C = %g (no hysteresis otherwise)", a->Mf_C, a->As_C);
    if (a->E_M_MPa > a->E_A_MPa * 10 || a->E_A_MPa > a->E_M_MPa * 10)
        return smc_error_set(err, SMC_EINVAL, "sma.E_A_MPa = %g and sma.E_M_MPa = %g differ by more than 10x", a->E_A_MPa, a->E_M_MPa);
    if (a->H_min > a->H_sat)
        return smc_error_set(err, SMC_EINVAL, "sma.H_min = %g must not exceed sma.H_sat = %g", a->H_min, a->H_sat);
    if (m->Tl_C >= m->Th_C)
        return smc_error_set(err, SMC_EINVAL, "smp.Tl_C = %g must be below smp.Th_C = %g", m->Tl_C, m->Th_C);
    if (m->E_r_MPa >= m->E_g_MPa)
        return smc_error_set(err, SMC_EINVAL, "smp.E_r_MPa = %g must be below smp.E_g_MPa = %g", m->E_r_MPa, m->E_g_MPa);
    if (fabs(a->wire_offset_z_mm) + r > h)
        return smc_error_set(err, SMC_EINVAL, "sma wire (offset %g mm, diameter %g mm) does not fit in geometry.thickness_mm = %g",
                             a->wire_offset_z_mm, a->wire_diameter_mm, p->geometry.thickness_mm);
    if (a->wire_count * a->wire_diameter_mm > p->geometry.width_mm)
        return smc_error_set(err, SMC_EINVAL, "%d wires of %g mm do not fit in geometry.width_mm = %g",
                             a->wire_count, a->wire_diameter_mm, p->geometry.width_mm);
    if (p->protocol.T_max_C <= p->protocol.room_temperature_C)
        return smc_error_set(err, SMC_EINVAL, "protocol.T_max_C = %g must exceed protocol.room_temperature_C = %g",
                             p->protocol.T_max_C, p->protocol.room_temperature_C);
    int table = p->protocol.kind == SMC_PROTOCOL_TABLE || p->protocol.kind == SMC_PROTOCOL_CURRENT_TABLE;
    if (table && !p->protocol.table_file[0])
        return smc_error_set(err, SMC_EINVAL, "protocol.kind = %s needs protocol.table_file",
                             p->protocol.kind == SMC_PROTOCOL_TABLE ? "table" : "current_table");
    int current = p->protocol.kind >= SMC_PROTOCOL_CURRENT;
    if (current && p->thermal.model != SMC_THERMAL_CONDUCTION)
        return smc_error_set(err, SMC_EINVAL, "protocol.kind = current%s drives a current: it needs "
                             "thermal.model = conduction", p->protocol.kind == SMC_PROTOCOL_CURRENT ? "" : "_table");
    if (p->beam.supports == SMC_SUPPORT_FREE && !(p->effects.ground_contact && p->effects.self_weight))
        return smc_error_set(err, SMC_EINVAL, "beam.supports = free needs effects.ground_contact = on and "
                             "effects.self_weight = on (the ground and gravity hold the strip)");
    if ((p->effects.self_weight || p->effects.ground_contact) && p->beam.elements < SMC_MIN_LOADED_ELEMENTS)
        return smc_error_set(err, SMC_EINVAL, "beam.elements = %d is too coarse for a distributed load (effects.%s = on): "
                             "it needs beam.elements >= %d (the loaded strip converges from there: 16 elements are within "
                             "5e-4 mm of the elastica, 2 elements 0.36 mm off)", p->beam.elements,
                             p->effects.self_weight ? "self_weight" : "ground_contact", SMC_MIN_LOADED_ELEMENTS);
    if (p->thermal.bare_wire && p->thermal.model != SMC_THERMAL_CONDUCTION)
        return smc_error_set(err, SMC_EINVAL, "thermal.bare_wire = on needs thermal.model = conduction");
    if (p->thermal.model == SMC_THERMAL_CONDUCTION && p->sma.wire_count == 0)
        return smc_error_set(err, SMC_EINVAL, "thermal.model = conduction needs sma.wire_count >= 1 (the heat source)");
    return SMC_OK;
}
