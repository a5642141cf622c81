/* Piecewise-linear temperature protocols. */
#include "smc/protocol.h"
#include "engine/protocol_impl.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "smc/io.h"
#include "util/internal.h"

enum { NARRAYS = 4, NKNOT_ARRAYS = 2 };

/* The protocol's arrays, one list for their allocation and their release:
 * the knots' times and values (n each), then per cycle its start and the
 * end of its heating (cycles each). */
static void arrays(smc_protocol *pr, double **a[NARRAYS])
{
    a[0] = &pr->t;
    a[1] = &pr->T;
    a[2] = &pr->cycle_start;
    a[3] = &pr->cycle_heat_end;
}

static int alloc_arrays(smc_protocol *pr, size_t n, int cycles, smc_error *err)
{
    double **a[NARRAYS];
    int rc = SMC_OK;
    pr->cycles = cycles;
    arrays(pr, a);
    for (int k = 0; k < NARRAYS; k++)
        SMC_TRY(smc_alloc(a[k], k < NKNOT_ARRAYS ? n : (size_t)cycles, sizeof **a[k], err, "protocol"));
done:
    return rc;
}

/* Knot list with zero-length segments dropped. */
static void push(smc_protocol *pr, double t, double T)
{
    if (pr->n > 0 && t <= pr->t[pr->n - 1])
        return;
    pr->t[pr->n] = t;
    pr->T[pr->n] = T;
    pr->n++;
}

static int alloc_ramp(const smc_params *p, smc_protocol *pr, smc_error *err)
{
    int nc = p->protocol.cycles, rc = SMC_OK;
    SMC_TRY(alloc_arrays(pr, 4 * (size_t)nc + 1, nc, err));
    double Tr = p->protocol.room_temperature_C, Tm = p->protocol.T_max_C, t = 0;
    push(pr, 0, Tr);
    for (int c = 0; c < nc; c++) {
        pr->cycle_start[c] = t;
        t += p->protocol.heat_time_s;
        push(pr, t, Tm);
        t += p->protocol.hold_hot_s;
        push(pr, t, Tm);
        pr->cycle_heat_end[c] = t;
        t += p->protocol.cool_time_s;
        push(pr, t, Tr);
        t += p->protocol.hold_cold_s;
        push(pr, t, Tr);
    }
done:
    return rc;
}

static int fill_knots(smc_protocol *pr, const double *t, const double *T, size_t n, smc_error *err)
{
    size_t imax = 0; /* heating ends at the hottest knot */
    int rc = SMC_OK;
    SMC_CHECK(n >= 2, err, SMC_EINVAL, "temperature table needs at least 2 rows, got %zu", n);
    SMC_TRY(alloc_arrays(pr, n, 1, err));
    for (size_t i = 0; i < n; i++) {
        SMC_CHECK(isfinite(t[i]) && isfinite(T[i]), err, SMC_EINVAL, "temperature table row %zu: non-finite value",
                  i + 1);
        SMC_CHECK(i == 0 || t[i] > t[i - 1], err, SMC_EINVAL, "temperature table row %zu: time_s %g not after %g",
                  i + 1, t[i], t[i - 1]);
        push(pr, t[i], T[i]);
    }
    pr->cycle_start[0] = t[0];
    for (size_t i = 1; i < n; i++)
        if (T[i] > T[imax])
            imax = i;
    pr->cycle_heat_end[0] = t[imax];
done:
    return rc;
}

int smc_protocol_alloc_knots(const double *t, const double *T, size_t n, smc_protocol **out,
                             smc_error *err)
{
    smc_protocol *pr = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&pr, 1, sizeof *pr, err, "protocol"));
    SMC_TRY(fill_knots(pr, t, T, n, err));
    *out = pr;
    pr = NULL;
done:
    smc_protocol_free(pr);
    return rc;
}

/* On/off current cycles: piecewise constant, on for heating (+hold), off after. */
static int alloc_current(const smc_params *p, smc_protocol *pr, smc_error *err)
{
    int nc = p->protocol.cycles, rc = SMC_OK;
    SMC_TRY(alloc_arrays(pr, 2 * (size_t)nc + 1, nc, err));
    double t = 0;
    for (int c = 0; c < nc; c++) {
        pr->cycle_start[c] = t;
        push(pr, t, p->protocol.current_A);
        t += p->protocol.heat_time_s + p->protocol.hold_hot_s;
        pr->cycle_heat_end[c] = t;
        push(pr, t, 0.0);
        t += p->protocol.cool_time_s + p->protocol.hold_cold_s;
    }
    push(pr, t, 0.0);
    pr->step = 1;
done:
    return rc;
}

/* Status rc, with err's message prefixed by the table file's name when it failed. */
static int named_by_file(const char *path, int rc, smc_error *err)
{
    if (rc && err) {
        smc_error inner = *err; /* the message is both source and target */
        smc_error_set(err, rc, "%s: %s", path, inner.msg);
    }
    return rc;
}

static int alloc_table(const smc_params *p, smc_protocol **out, smc_error *err)
{
    const char *const cols_T[] = {"time_s", "temperature_C"}, *const cols_I[] = {"time_s", "current_A"};
    int cur = p->protocol.kind == SMC_PROTOCOL_CURRENT_TABLE;
    const char *const *cols = cur ? cols_I : cols_T;
    smc_table *tab = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_csv_read(p->protocol.table_file, cols, 2, &tab, err));
    SMC_TRY(named_by_file(p->protocol.table_file,
                          smc_protocol_alloc_knots(smc_table_col(tab, "time_s"), smc_table_col(tab, cols[1]),
                                                   smc_table_rows(tab), out, err),
                          err));
    (*out)->is_current = cur;
    (*out)->room_C = p->protocol.room_temperature_C;
done:
    smc_table_free(tab);
    return rc;
}

int smc_protocol_alloc(const smc_params *p, smc_protocol **out, smc_error *err)
{
    if (p->protocol.kind == SMC_PROTOCOL_TABLE || p->protocol.kind == SMC_PROTOCOL_CURRENT_TABLE)
        return alloc_table(p, out, err);
    smc_protocol *pr = NULL;
    int rc = SMC_OK;
    SMC_TRY(smc_alloc(&pr, 1, sizeof *pr, err, "protocol"));
    pr->room_C = p->protocol.room_temperature_C;
    pr->is_current = p->protocol.kind == SMC_PROTOCOL_CURRENT;
    SMC_TRY(pr->is_current ? alloc_current(p, pr, err) : alloc_ramp(p, pr, err));
    *out = pr;
    pr = NULL;
done:
    smc_protocol_free(pr);
    return rc;
}

void smc_protocol_free(smc_protocol *pr)
{
    if (!pr)
        return;
    double **a[NARRAYS];
    arrays(pr, a);
    for (int k = 0; k < NARRAYS; k++)
        free(*a[k]);
    free(pr);
}

/* Segment k with t[k] <= t < t[k+1] (clamped to the ends). */
static size_t segment(const smc_protocol *pr, double t)
{
    size_t lo = 0, hi = pr->n - 1;
    if (t >= pr->t[hi])
        return hi - 1;
    while (hi - lo > 1) {
        size_t mid = (lo + hi) / 2;
        if (pr->t[mid] <= t)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

/* The segment a step from t_from reaches t in: a knot at t > t_from closes
 * the segment before it (left-continuous), at t <= t_from it opens the next
 * (right-continuous).  The tolerance is the solver's breakpoint test. */
static size_t segment_from(const smc_protocol *pr, double t_from, double t, int *left)
{
    size_t k = segment(pr, t), j = t >= pr->t[pr->n - 1] ? pr->n - 1 : k;
    *left = t > t_from && pr->t[j] > t_from && j > 0 && t - pr->t[j] <= 1e-9 * (1 + fabs(t));
    return *left && j == k ? k - 1 : k;
}

/* Knot-interpolated value at t and its rate, on the segment segment_from gives. */
static double knot_value(const smc_protocol *pr, double t_from, double t, double *T_dot)
{
    int left;
    size_t k = segment_from(pr, t_from, t, &left);
    double rate = (pr->T[k + 1] - pr->T[k]) / (pr->t[k + 1] - pr->t[k]);
    int after = left ? t > pr->t[pr->n - 1] + 1e-9 * (1 + fabs(t)) : t >= pr->t[pr->n - 1];
    if (after)
        rate = 0; /* after the end the temperature holds */
    if (T_dot)
        *T_dot = rate;
    if (pr->step) {
        if (T_dot)
            *T_dot = 0;
        return after ? pr->T[pr->n - 1] : pr->T[k];
    }
    double tc = t < pr->t[0] ? pr->t[0] : (t > pr->t[pr->n - 1] ? pr->t[pr->n - 1] : t);
    return pr->T[k] + (tc - pr->t[k]) * (pr->T[k + 1] - pr->T[k]) / (pr->t[k + 1] - pr->t[k]);
}

double smc_protocol_eval(const smc_protocol *pr, double t, double *T_dot)
{
    return smc_protocol_eval_from(pr, INFINITY, t, T_dot);
}

double smc_protocol_current(const smc_protocol *pr, double t)
{
    return smc_protocol_current_from(pr, INFINITY, t);
}

double smc_protocol_eval_from(const smc_protocol *pr, double t_from, double t, double *T_dot)
{
    if (pr->is_current) {
        if (T_dot)
            *T_dot = 0;
        return pr->room_C;
    }
    return knot_value(pr, t_from, t, T_dot);
}

double smc_protocol_current_from(const smc_protocol *pr, double t_from, double t)
{
    return pr->is_current ? knot_value(pr, t_from, t, NULL) : 0.0;
}

double smc_protocol_t_end(const smc_protocol *pr)
{
    return pr->t[pr->n - 1];
}

double smc_protocol_next_break(const smc_protocol *pr, double t)
{
    for (size_t i = 0; i < pr->n; i++)
        if (pr->t[i] > t)
            return pr->t[i];
    return pr->t[pr->n - 1];
}
