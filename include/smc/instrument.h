/* Advanced tier: the inputs of smc/calibrate.h -- readers for
 * characterisation tests (DMA, isobaric thermal cycling, DSC) and the curve
 * analyses calibration applies to measured and modelled curves alike
 * (tan-delta peak, tangent construction on a DSC run; on a strain cycle:
 * private, src/studies/instrument_impl.h).
 *
 * Files are CSV (smc_csv_read) with units in the column names.  Every reader
 * checks, before anything is used, and names FILE:LINE and the column:
 *   - required columns present; a column of the right quantity in another
 *     unit (storage_modulus_GPa, temperature_K, strain_percent) is refused as
 *     a unit mismatch, not converted;
 *   - a time column (time_s or time_min, optional) strictly increasing;
 *   - values physically possible (positive modulus, strain a fraction, ...).
 *
 * DMA:       temperature_C, storage_modulus_MPa; optional tan_delta,
 *            loss_modulus_MPa (tan delta = E''/E' when only that is given),
 *            time_s|time_min.
 * Isobaric:  temperature_C, strain (dimensionless, from the hot austenite
 *            state), stress_MPa; optional time_s|time_min.  Rows in time
 *            order: one heating and one cooling branch, split at the
 *            temperature extreme farthest from the first row.  The stress
 *            is constant (a dead weight: the models run at its mean) unless
 *            its moving average over 2 h + 1 rows (h = SMC_ISOBARIC_SMOOTH_ROWS,
 *            at most rows / 40) spans more than SMC_ISOBARIC_VARYING_MPa (a
 *            bias spring: the models follow the column row by row, and it
 *            must keep one sign).
 * DSC:       temperature_C, heat_flow_W_per_g; optional time_s|time_min and
 *            heating (1 on heating rows, 0 on cooling rows).  Without a heating
 *            column, rows are in time order and the direction is where the
 *            temperature goes (a reversal counts once it exceeds 1 degC).
 *            The heat-flow sign convention does not matter (exo up or down):
 *            a transformation is the largest deviation from the segment's
 *            baseline, of either sign. */
#ifndef SMC_INSTRUMENT_H
#define SMC_INSTRUMENT_H

#include <stddef.h>
#include "smc/common.h"
#include "smc/params.h"

#ifdef __cplusplus
extern "C" {
#endif
SMC_VISIBLE_BEGIN

typedef struct smc_dma {
    char path[SMC_PATH_LEN];
    size_t n;
    double *T_C;
    double *storage_MPa;
    double *tan_delta; /* NULL when the file has neither tan_delta nor loss_modulus_MPa */
    int *line;         /* source line of each row */
} smc_dma;

/* A stress column whose moving average (half-width SMC_ISOBARIC_SMOOTH_ROWS
 * rows) spans more than this varies: the models follow it.  The shared
 * dead-weight Flexinol runs span 1.3 and 1.8 MPa so averaged (21 MPa raw). */
#define SMC_ISOBARIC_VARYING_MPa 5.0
#define SMC_ISOBARIC_SMOOTH_ROWS 10

typedef struct smc_isobaric {
    char path[SMC_PATH_LEN];
    size_t n;
    double *T_C, *strain, *stress_MPa;
    int *line;
    double stress_mean_MPa; /* the test's stress (mean of the column) */
    double stress_min_MPa, stress_max_MPa; /* the column's extremes */
    int stress_followed;    /* 1: the stress varies, models follow stress_MPa row by row; 0: they run at the mean */
    size_t turn;            /* row of the temperature extreme between the two branches */
    int heating_first;      /* 1: rows 0..turn heat, turn..n-1 cool; 0: the reverse */
} smc_isobaric;

typedef struct smc_dsc {
    char path[SMC_PATH_LEN];
    size_t n;
    double *T_C, *heat_flow_W_per_g;
    int *heating; /* 1 heating, 0 cooling, per row */
    int *line;
} smc_dsc;

/** Each reader fills *d (release with the matching _clear, also after a
 * failure) or fails with SMC_EPARSE / SMC_EINVAL (bad content), SMC_EIO or
 * SMC_ENOMEM.  This one reads a DMA sweep (at least 3 rows). */
int smc_dma_read(const char *path, smc_dma *d, smc_error *err);
/** Free d's arrays and zero d->n (d itself is the caller's; NULL is a no-op); safe to repeat. */
void smc_dma_clear(smc_dma *d);
/** Read an isobaric cycle, as smc_dma_read; also sets stress_mean_MPa,
 * stress_min_MPa, stress_max_MPa, stress_followed, turn and heating_first. */
int smc_isobaric_read(const char *path, smc_isobaric *d, smc_error *err);
/** Free d's arrays and zero d->n (d itself is the caller's; NULL is a no-op); safe to repeat. */
void smc_isobaric_clear(smc_isobaric *d);
/** Read a DSC heating and cooling run, as smc_dma_read; heating is taken from
 * the column or from the temperature trend. */
int smc_dsc_read(const char *path, smc_dsc *d, smc_error *err);
/** Free d's arrays and zero d->n (d itself is the caller's; NULL is a no-op); safe to repeat. */
void smc_dsc_clear(smc_dsc *d);

/** Temperature of the tan-delta maximum (parabola through the peak row and
 * its neighbours) and the peak value.  SMC_EINVAL without tan delta. */
int smc_dma_tan_delta_peak(const smc_dma *d, double *T_peak_C, double *peak, smc_error *err);

/** The four transformation temperatures of one heating and one cooling run. */
typedef struct smc_ttemps {
    double Ms_C, Mf_C, As_C, Af_C;
} smc_ttemps;

/** Tangent construction on a DSC run (the paper's Fig. 3, ASTM F2004): per
 * segment (the last heating and the last cooling one) a straight baseline
 * through the outer 10 % of its temperature range at each end, the largest
 * peak of heat flow minus baseline, and the tangents at the steepest points
 * of its two flanks intersected with the baseline: A_s, A_f on heating, M_f,
 * M_s on cooling. */
int smc_dsc_temps(const smc_dsc *d, smc_ttemps *t, smc_error *err);

SMC_VISIBLE_END

#ifdef __cplusplus
}
#endif

#endif
