/* Physical-limit warnings on the inputs and on a run's temperatures and
 * transformation. */
#include "studies/warn.h"
#include "util/params_impl.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

void smc_warnings_clear(smc_warnings *w)
{
    memset(w, 0, sizeof *w);
}

void smc_warn_add(smc_warnings *w, const char *fmt, ...)
{
    if (w->n == SMC_WARN_MAX) {
        w->dropped++;
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(w->msg[w->n++], SMC_WARN_LEN, fmt, ap);
    va_end(ap);
}

int smc_warnings_count(const smc_warnings *w)
{
    return w->n + w->dropped;
}

void smc_warnings_log(smc_warnings *w, const smc_logger *lg)
{
    for (; w->logged < w->n; w->logged++)
        smc_log(lg, SMC_LOG_WARN, "%s", w->msg[w->logged]);
    if (w->dropped > w->logged_dropped)
        smc_log(lg, SMC_LOG_WARN, "%d more warnings not shown", w->dropped - w->logged_dropped);
    w->logged_dropped = w->dropped;
}

static int in_band(const smc_param_info *info, double v)
{
    return v >= info->warn_min && v <= info->warn_max;
}

/* A likely slip of units: a modulus in GPa, a temperature in K. */
static void unit_hint(const smc_param_info *info, double v, char *buf, size_t len)
{
    buf[0] = '\0';
    if (!strcmp(info->unit, "MPa") && in_band(info, 1000 * v))
        snprintf(buf, len, " (in GPa? %g MPa is inside)", 1000 * v);
    else if (!strcmp(info->unit, "degC") && in_band(info, v - 273.15))
        snprintf(buf, len, " (in K? %g degC is inside)", v - 273.15);
}

/* The warning on key info at value v. */
static void warn_value(const smc_param_info *info, double v, smc_warnings *w)
{
    char band[96], hint[96];
    smc_param_warn_text(info, band, sizeof band);
    unit_hint(info, v, hint, sizeof hint);
    smc_warn_add(w, "%s.%s = %g%s%s is outside its plausible range %s%s: %s", info->section, info->key, v,
                 *info->unit ? " " : "", info->unit, band, hint, info->warn_source);
}

/* Keys of the registry with a plausible band, in order: the next after *i. */
static const smc_param_info *next_banded(size_t *i)
{
    size_t n;
    const smc_param_info *t = smc_param_table(&n);
    while (++*i < n)
        if (t[*i].warn_source)
            return &t[*i];
    return NULL;
}

void smc_warn_params(const smc_params *p, smc_warnings *w)
{
    const smc_param_info *info;
    for (size_t i = (size_t)-1; (info = next_banded(&i));) {
        double v = smc_param_get_number(p, info);
        if (!in_band(info, v))
            warn_value(info, v, w);
    }
}

static const smc_sweep_axis *axis_of(const smc_sweep *s, const smc_param_info *info)
{
    for (size_t k = 0; k < s->naxes; k++)
        if (s->axes[k].info == info)
            return &s->axes[k];
    return NULL;
}

/* Axis ax outside its key's band: an lhs range reaching out of it, or how
 * many of the values are (the first of them). */
static void warn_axis(const smc_sweep *s, const smc_sweep_axis *ax, smc_warnings *w)
{
    const smc_param_info *info = ax->info;
    char band[96];
    smc_param_warn_text(info, band, sizeof band);
    if (s->mode == SMC_SWEEP_LHS) {
        if (!in_band(info, ax->lo) || !in_band(info, ax->hi))
            smc_warn_add(w, "sweep axis %s.%s = %g:%g reaches outside its plausible range %s: %s", info->section,
                         info->key, ax->lo, ax->hi, band, info->warn_source);
        return;
    }
    size_t out = 0, first = 0;
    for (size_t j = ax->n; j-- > 0;)
        if (!in_band(info, ax->values[j])) {
            out++;
            first = j;
        }
    if (out)
        smc_warn_add(w, "sweep axis %s.%s: %zu of %zu values outside its plausible range %s (the first: %g): %s",
                     info->section, info->key, out, ax->n, band, ax->values[first], info->warn_source);
}

void smc_warn_sweep(const smc_sweep *s, smc_warnings *w)
{
    const smc_param_info *info;
    for (size_t i = (size_t)-1; (info = next_banded(&i));) {
        const smc_sweep_axis *ax = axis_of(s, info);
        if (ax)
            warn_axis(s, ax, w);
        else if (!in_band(info, smc_param_get_number(&s->base, info)))
            warn_value(info, smc_param_get_number(&s->base, info), w);
    }
}

/* The run's peak temperatures against the materials' degradation limits. */
static void warn_temperatures(const smc_params *p, const smc_metrics *mt, smc_warnings *w)
{
    char drive[64] = "";
    if (p->protocol.kind == SMC_PROTOCOL_CURRENT)
        snprintf(drive, sizeof drive, " (protocol.current_A = %g A)", p->protocol.current_A);
    if (p->sma.wire_count > 0 && mt->wire_T_max_C > SMC_WIRE_LIMIT_C)
        smc_warn_add(w, "the wire reached %.0f degC%s, above %.0f degC: NiTi loses its shape set near its "
                     "shape-setting temperature (500-550 degC)", mt->wire_T_max_C, drive, SMC_WIRE_LIMIT_C);
    if (mt->smp_T_max_C > SMC_SMP_LIMIT_C)
        smc_warn_add(w, "the SMP reached %.0f degC%s, above %.0f degC: a polyurethane SMP degrades from about "
                     "200-250 degC", mt->smp_T_max_C, drive, SMC_SMP_LIMIT_C);
}

/* Why cycle c did not complete: the wire's peak and the coldest it reached
 * after it, against M_f and A_f. */
static void incomplete_reason(const smc_params *p, const smc_metrics *mt, int c, char *buf, size_t len)
{
    double cold = mt->cycle_wire_T_min_C[c], hot = mt->cycle_wire_T_max_C[c];
    const char *why = mt->cycle_xi_max[c] < SMC_XI_DONE_HI && cold > p->sma.Mf_C  ? "the wire did not cool below M_f: "
                      : mt->cycle_xi_min[c] > SMC_XI_DONE_LO && hot < p->sma.Af_C ? "the wire did not heat above A_f: "
                                                                                  : "";
    snprintf(buf, len, "%swire %.1f degC hot, %.1f degC cold after it; M_f %.1f, A_f %.1f degC at zero stress", why, hot,
             cold, p->sma.Mf_C, p->sma.Af_C);
}

/* One message for every cycle whose transformation did not complete. */
static void warn_transformation(const smc_params *p, const smc_metrics *mt, smc_warnings *w)
{
    int first = -1, count = 0;
    for (int c = 0; c < mt->cycles; c++)
        if (mt->cycle_complete[c] == 0) {
            first = first < 0 ? c : first;
            count++;
        }
    if (first < 0)
        return;
    char why[256], more[64] = "";
    incomplete_reason(p, mt, first, why, sizeof why);
    if (count > 1)
        snprintf(more, sizeof more, " and %d more of %d", count - 1, mt->cycles);
    smc_warn_add(w, "cycle %d%s: transformation incomplete (xi %.2f-%.2f; complete: <= %.2f hot, >= %.2f cold): %s",
                 first + 1, more, mt->cycle_xi_min[first], mt->cycle_xi_max[first], SMC_XI_DONE_LO, SMC_XI_DONE_HI,
                 why);
}

void smc_warn_run(const smc_params *p, const smc_metrics *mt, smc_warnings *w)
{
    warn_temperatures(p, mt, w);
    warn_transformation(p, mt, w);
}
