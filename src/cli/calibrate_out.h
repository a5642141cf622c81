/* smc calibrate: the result files (calibration.ini, calibration.json,
 * calibration.csv and the plot), written atomically and all or nothing. */
#ifndef SMC_CLI_CALIBRATE_OUT_H
#define SMC_CLI_CALIBRATE_OUT_H

#include "smc/calibrate.h"

typedef struct cal_report {
    const char *law;               /* "smp" or "sma" */
    const char *base_config;       /* NULL: registry defaults */
    const smc_calibration *fits;   /* smp: reuss and voigt; sma: one */
    const char *const *fit_names;  /* "reuss", "voigt"; NULL for sma */
    size_t nfits, written;         /* fits[written] goes to calibration.ini */
    const smc_dma *dma;            /* smp */
    int has_tg;
    double Tg_peak_C, tan_peak;
    const smc_isobaric *sets;      /* sma */
    size_t nsets;
    const smc_isobaric_cmp *cmp;   /* per set, with the fitted law */
    const char *dsc_path;          /* NULL without --dsc */
    const smc_ttemps *dsc;
} cal_report;

/* DIR/calibration.ini, calibration.json, calibration.csv; then the plot
 * (plots/calibrate-LAW.gp, a warning if gnuplot is missing). */
int cal_write_outputs(const char *cmd, const char *dir, const cal_report *r, smc_error *err);

/* Temperature where zeta_g = 1/2 (bisection in [T_l, T_h]). */
double cal_zeta_half_C(const smc_smp_params *p);

/* JSON-style role name of a calibration parameter. */
const char *cal_role_name(int role);

#endif
