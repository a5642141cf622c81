/* User tier: the parameter set and the parameter registry.
 *
 * smc_params is plain data: every config key of every section is one field.
 * The registry (smc_param_table) lists each key once with its type, unit,
 * default, bounds and a doc line; the INI reader, --set, the docs table and
 * the embedding API all read it, so a key's unit and bounds live in one
 * place only.  Internal units: mm, N, MPa, s, degC. */
#ifndef SMC_PARAMS_H
#define SMC_PARAMS_H

#include <stddef.h>
#include "smc/common.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

#define SMC_PATH_LEN 512

enum smc_wire_shape { SMC_WIRE_SQUARE = 0, SMC_WIRE_ROUND = 1 };
enum smc_h_model { SMC_H_CONSTANT = 0, SMC_H_STRESS = 1 };
enum smc_reverse_shift { SMC_REVERSE_DIRECTIONAL = 0, SMC_REVERSE_ABS = 1 };
/* SMA transformation kinetics (sma.kinetics): Lagoudas 2012 smooth hardening,
 * Brinson / Liang-Rogers cosine, Tanaka exponential (docs/model.md). */
enum smc_sma_kinetics { SMC_KINETICS_LAGOUDAS = 0, SMC_KINETICS_BRINSON = 1, SMC_KINETICS_TANAKA = 2 };
/* sgn(sigma) in the forward law (sma.sign_rule): smoothed tanh(sigma/w), or
 * the spec's sign with the Filippov regulating mode at sigma = 0. */
enum smc_sign_rule { SMC_SIGN_SMOOTH = 0, SMC_SIGN_REGULATING = 1 };
enum smc_sma_memory { SMC_MEMORY_PRESTRAIN = 0, SMC_MEMORY_COMSOL_RAMP = 1 };
enum smc_bond_model { SMC_BOND_SHEAR_LAG = 0, SMC_BOND_SERIES = 1 };
enum smc_supports { SMC_SUPPORT_PIN_ROLLER = 0, SMC_SUPPORT_CANTILEVER = 1, SMC_SUPPORT_FREE = 2 };
enum smc_protocol_kind {
    SMC_PROTOCOL_RAMP = 0,         /* uniform temperature ramp cycles */
    SMC_PROTOCOL_TABLE = 1,        /* uniform temperature from time_s,temperature_C */
    SMC_PROTOCOL_CURRENT = 2,      /* current on for heat_time_s (+hold), off for cool_time_s */
    SMC_PROTOCOL_CURRENT_TABLE = 3 /* current from time_s,current_A */
};
enum smc_gravity_sense { SMC_GRAVITY_OPPOSES = 0, SMC_GRAVITY_ASSISTS = 1 };
enum smc_thermal_model { SMC_THERMAL_ISOTHERMAL = 0, SMC_THERMAL_CONDUCTION = 1 };
/* The wire's electrical and thermal section (thermal.wire_section): the
 * mechanical model's (sma.wire_shape, e.g. COMSOL's square) or a round wire
 * of sma.wire_diameter_mm. */
enum smc_wire_section { SMC_WIRE_SECTION_MECHANICAL = 0, SMC_WIRE_SECTION_ROUND = 1 };
/* Where a cell's fibres sit (section.layer_rule). */
enum smc_layer_rule { SMC_LAYER_MIDPOINT = 0, SMC_LAYER_GAUSS = 1 };

typedef struct smc_sma_params {
    int wire_count;             /* wires, evenly spaced across the width */
    int wire_shape;             /* enum smc_wire_shape */
    double wire_diameter_mm;    /* diameter (round) or side (square) */
    double wire_offset_z_mm;    /* wire centre above mid-thickness */
    double shape_set_radius_mm; /* memorised (austenite) radius of the U */
    double Ms_C, Mf_C, As_C, Af_C;
    double CA_MPa_per_C, CM_MPa_per_C;
    double H;                   /* max transformation strain (constant-H model) */
    int H_model;                /* enum smc_h_model */
    double H_min, H_sat, k_t_per_MPa, sigma_crit_MPa;
    double E_A_MPa, E_M_MPa, nu;
    double n1, n2, n3, n4;      /* Lagoudas 2012 smooth-hardening exponents */
    int kinetics;               /* enum smc_sma_kinetics */
    int stress_dependent_temps; /* bool */
    int reverse_shift;          /* enum smc_reverse_shift */
    int memory;                 /* enum smc_sma_memory */
    double abs_smoothing_MPa;   /* width of the smoothed |sigma| (regularises sign(sigma)) */
    int sign_rule;              /* enum smc_sign_rule */
    double density_g_per_cm3;
    /* not a key: set by the model from effects.bond_strain_ratio (imperfect_bond
     * with bond_model = series), 1/eta - 1, so that an interface compliance
     * (1/eta - 1)/E_A is in series with the wire's own; 0: perfect bond */
    double series_bond_factor;
} smc_sma_params;

enum smc_smp_mixture { SMC_MIX_REUSS = 0, SMC_MIX_VOIGT = 1 };

typedef struct smc_smp_params {
    int mixture;                /* enum smc_smp_mixture */
    double E_g_MPa, nu_g, E_r_MPa, nu_r;
    double Tg_C, u_per_C, v_per_C, Th_C, Tl_C;
    double density_g_per_cm3;
} smc_smp_params;

typedef struct smc_params {
    struct { double length_mm, width_mm, thickness_mm; } geometry;
    smc_sma_params sma;
    smc_smp_params smp;
    struct { int smp_width_cells, smp_thickness_cells, sma_cells, layer_rule; } section;
    struct { int elements; int supports; } beam;
    struct { double rtol, atol; int max_steps; double max_step_s; } solver;
    struct {
        int kind;                 /* enum smc_protocol_kind */
        double room_temperature_C;
        double T_max_C;
        double heat_time_s, hold_hot_s, cool_time_s, hold_cold_s;
        int cycles;
        char table_file[SMC_PATH_LEN];
        double current_A;
    } protocol;
    struct {
        int model;                      /* enum smc_thermal_model */
        double k_smp_W_per_mK, cp_smp_J_per_kgK, cp_sma_J_per_kgK;
        double resistivity_M_uohm_cm, resistivity_A_uohm_cm;
        double h_top_W_per_m2K, h_bottom_W_per_m2K, h_side_W_per_m2K;
        double contact_W_per_m2K;       /* wire-SMP interface conductance */
        int ground;                     /* bool: bottom face on a conducting ground */
        double ground_W_per_m2K;
        int radiation;                  /* bool */
        double emissivity;
        int latent_heat;                /* bool */
        double latent_heat_J_per_kg;
        int bare_wire;                  /* bool: the wire alone in air (calibration check) */
        double h_wire_W_per_m2K;        /* bare wire in air */
        int wire_section;               /* enum smc_wire_section: Joule heat, heat capacity, perimeter */
    } thermal;
    struct { int samples_per_cycle; char shape_times_s[SMC_PATH_LEN]; } output;
    struct { double periodic_tol_mm; } cycles;
    struct {
        int self_weight;               /* bool */
        double gravity_m_per_s2;
        int gravity_sense;             /* enum smc_gravity_sense */
        int thermal_expansion;         /* bool */
        double alpha_sma_M_per_K, alpha_sma_A_per_K, alpha_smp_g_per_K, alpha_smp_r_per_K;
        int print_prestrain;           /* bool */
        double prestrain, prestrain_gradient_per_mm;
        int ground_contact;            /* bool */
        double ground_stiffness_N_per_mm2, ground_smoothing_mm;
        int viscoelastic;              /* bool */
        double visco_modulus_MPa, visco_tau_s, wlf_C1, wlf_C2_K;
        int measurement;               /* bool */
        double measurement_lag_s, measurement_offset_mm, measurement_scale;
        int imperfect_bond;            /* bool */
        double bond_stiffness_N_per_mm2;
        int bond_model;                /* enum smc_bond_model */
        double bond_strain_ratio;
    } effects;
} smc_params;

enum smc_param_type { SMC_PT_DOUBLE, SMC_PT_INT, SMC_PT_BOOL, SMC_PT_ENUM, SMC_PT_STRING };

typedef struct smc_param_info {
    const char *section;
    const char *key;
    int type;               /* enum smc_param_type */
    size_t offset;          /* offsetof(smc_params, ...) */
    const char *unit;       /* "" for dimensionless */
    const char *def;        /* default, as text in config syntax */
    double min, max;        /* inclusive bounds (numbers); ignored for enum/string */
    const char *choices;    /* enum: "name0|name1|..." (index = value) */
    const char *doc;
    /* the plausible band (numbers): a value outside [warn_min, warn_max] is
     * allowed but warned about (smc_warn_params; --strict makes it an error);
     * warn_source says where the band comes from; NULL: no band */
    double warn_min, warn_max;
    const char *warn_source;
} smc_param_info;

/** The registry: n entries. */
const smc_param_info *smc_param_table(size_t *n);

/** Look up "section.key" (or section and key separately). NULL if unknown. */
const smc_param_info *smc_param_find(const char *section, const char *key);

/** Fill p with every registry default. */
void smc_params_default(smc_params *p);

/** Parse text into the field of p described by info (checks type and bounds).
 * On failure fills err with the key, the offending text and the allowed range. */
int smc_param_set_text(smc_params *p, const smc_param_info *info, const char *text,
                       smc_error *err);

/** Format the field's current value as config text into buf (len bytes,
 * cut to fit); returns the text's full length, as snprintf does (>= len:
 * it was cut). */
size_t smc_param_get_text(const smc_params *p, const smc_param_info *info, char *buf,
                          size_t len);

/** Numeric view of a field (enum/bool/int as double); string fields give NAN. */
double smc_param_get_number(const smc_params *p, const smc_param_info *info);

/** Temperatures at which the materials degrade (the run's temperatures are
 * checked against them, smc_warn_run): NiTi loses its shape set when held
 * near the shape-setting temperature (about 500 degC, a few minutes), so a
 * wire above 400 degC is suspect (Dynalloy Flexinol technical data: shape
 * setting at 500-550 degC); the urethane links of a polyurethane SMP
 * dissociate from about 200-250 degC (Chattopadhyay & Webster, Prog. Polym.
 * Sci. 34 (2009) 1068), and FDM prints TPU at 210-230 degC. */
#define SMC_WIRE_LIMIT_C 400.0
#define SMC_SMP_LIMIT_C 250.0

/** Fewest beam elements a run with a distributed load (effects.self_weight
 * or effects.ground_contact) is allowed: under self-weight the paper strip's
 * hot deflection is 0.36 mm off on 2 elements and within 5e-4 mm of the
 * elastica from 16 on (tests/test_effects.c, self_weight_mesh_refinement). */
#define SMC_MIN_LOADED_ELEMENTS 16

/** Cross-parameter physical consistency (M_f < M_s, A_s < A_f, T_l < T_h,
 * wire inside the strip, a distributed load on at least
 * SMC_MIN_LOADED_ELEMENTS elements, ...). */
int smc_params_validate(const smc_params *p, smc_error *err);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
