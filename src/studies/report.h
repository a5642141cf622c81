/* Private (studies): the result files of `smc run`: timeseries.csv, shapes.csv, cycles.csv
 * (cycle,max_deflection_mm,settled_deflection_mm,stroke_mm,wire_T_min_C,
 * wire_T_max_C,xi_min,xi_max,transformation_complete) and summary.json, all
 * written through atomic files and committed together only when every one
 * was written completely. */
#ifndef SMC_REPORT_H
#define SMC_REPORT_H

#include "smc/common.h"
#include "util/io_impl.h"
#include "smc/metrics.h"
#include "smc/params.h"
#include "smc/trajectory.h"
#include "studies/warn.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct smc_report_info {
    const char *config_path; /* recorded in summary.json */
    const smc_params *params;
    smc_trace trace;         /* recorded in summary.json (smc_json_trace) */
    const smc_warnings *warnings; /* summary.json's "warnings" (NULL: none) */
} smc_report_info;

/** Write the result files of a run into dir (created if missing), plus
 * thermal_map.csv (cell temperatures at the shape times); on failure the
 * files not yet committed are removed.
 * @return SMC_OK; SMC_EIO, SMC_ENOMEM, or SMC_EINVAL (empty dir) */
int smc_report_write(const char *dir, const smc_trajectory *tr, const smc_metrics *mt,
                     const smc_report_info *info, smc_error *err);


#ifdef __cplusplus
}
#endif

#endif
