/* The discrete side of the actuator DAE: root functions of the SMA mode
 * switches, the active-set decision, SMP branches, branch memory and the
 * mode bookkeeping of restarts (model.h; model_impl.h). */
#include <math.h>
#include <string.h>

#include "engine/model_impl.h"

#define XI_PIN 1e-6   /* xi this close to 0 or 1 is pinned: its entry root is off */
#define T_ON 1e-4     /* degC: a fibre this close to a surface is on it */
#define REG_EXIT_SLACK 1e-3 /* sign_rule regulating: as smc_sma_forward_submode's exit slack */

/* SMA fibres are stored element-major: fibre q = e * n_sma + i. */
static size_t n_sma_fibres(const smc_model *m)
{
    return (size_t)m->beam.ne * m->sec->n_sma;
}

int smc_model_copy_modes(smc_model *dst, const smc_model *src)
{
    size_t nf = n_sma_fibres(src);
    if (dst->n != src->n || dst->nslot != src->nslot || n_sma_fibres(dst) != nf)
        return SMC_EINVAL;
    memcpy(dst->mode, src->mode, nf * sizeof *dst->mode);
    memcpy(dst->pin, src->pin, nf * sizeof *dst->pin);
    memcpy(dst->fsub, src->fsub, nf * sizeof *dst->fsub);
    memcpy(dst->br, src->br, nf * sizeof *dst->br);
    memcpy(dst->mode_slot, src->mode_slot, src->nslot * sizeof *dst->mode_slot);
    dst->wire_rate = src->wire_rate;
    dst->t_from = src->t_from;
    return SMC_OK;
}

size_t smc_model_nroots(const smc_model *m)
{
    return 2 * n_sma_fibres(m);
}

/* Hysteresis on leaving a branch: a fibre whose own transformation nearly
 * cancels its driving rate (T_eff' ~ 0) would otherwise switch on and off at
 * round-off level; it leaves only once T_eff' reverses by more than this. */
static double rate_slack(double T_dot)
{
    return 1e-3 * fabs(T_dot) + 1e-9;
}

/* degC/s: an SMP cell changes branch only once its rate passes this in the
 * other direction, and holds while it is smaller (both branches give a frozen
 * strain rate proportional to T', so the dead band costs at most 1e-3 degC/s
 * of unresolved change and spares the round-off sign flips of cells far from
 * the wire).  Cells switch at the next output sample after their rate leaves
 * the band (smc_model_smp_stale), not at a root of T': a root function of a
 * rate is only as good as IDA's interpolated y', which after the current
 * switches is not good enough and made cells switch back and forth. */
#define SMP_RATE_SLACK 1e-3

/* The unknown xi of SMA fibre q (eps_t follows it). */
static size_t sma_xi_index(const smc_model *m, size_t q)
{
    return smc_beam_sec(&m->beam, (int)(q / m->sec->n_sma)) + 1 + m->sec->fib[q % m->sec->n_sma].state;
}

/* State, rates and drive of SMA fibre q. */
static void sma_point(const smc_model *m, size_t q, const smc_model_drive *d, const double *y,
                      const double *yp, smc_sma_state *s, smc_sma_state *sd, smc_sma_point *pt)
{
    int e = (int)(q / m->sec->n_sma);
    size_t i = q % m->sec->n_sma;
    const smc_fibre *f = &m->sec->fib[i];
    size_t o = sma_xi_index(m, q);
    s->xi = y[o];
    s->eps_t = y[o + 1];
    sd->xi = yp[o];
    sd->eps_t = yp[o + 1];
    pt->T = d->T[m->slot[i]];
    pt->T_dot = d->Td[m->slot[i]];
    /* the strain the law sees, as in fibre_eval: the beam's less the thermal strain */
    double eth_dot, eth = smc_model_thermal_strain(m, f, y + o, yp + o, pt->T, pt->T_dot, NULL, &eth_dot);
    pt->eps = fibre_strain(m, f, y, e) - eth;
    pt->eps_dot = fibre_strain(m, f, yp, e) - eth_dot;
    pt->eps_mem_full = f->eps_mem_full;
    pt->branch = fibre_branch(m, e, i);
}

/* The sign rule's root of a forward sub-mode, in degC (/s): the held sign's
 * sigma reaching 0 (sigma / C_M), or a regulating fibre's margin (with the
 * exit slack, through the band's width over H_cur(0)) reaching 0. */
static double submode_root(const smc_sma_params *p, int mode, double sig, const smc_sma_state *s,
                           const smc_sma_point *pt)
{
    if (mode == SMC_SMA_FORWARD_POS)
        return sig / p->CM_MPa_per_C;
    if (mode == SMC_SMA_FORWARD_NEG)
        return -sig / p->CM_MPa_per_C;
    double h0 = smc_sma_hcur(p, 0.0); /* > 0 while regulating (smc_sma_forward_submode) */
    return smc_sma_regulating_margin(p, s, pt, REG_EXIT_SLACK) * (p->Ms_C - p->Mf_C) / (h0 > 0 ? h0 : 1.0);
}

/* The root pair of one SMA fibre (g[0], g[1]; each event a crossing from +
 * to -): an elastic fibre's forward and reverse surfaces (1 while pinned),
 * a transforming fibre's driving-rate reversal and its band's far edge. */
static void sma_roots(const smc_sma_params *p, int mode, int pin, const smc_sma_state *s,
                      const smc_sma_state *sd, const smc_sma_point *pt, double g[2], int *sig_root)
{
    double sig = smc_sma_stress(p, s, pt->eps, smc_sma_eps_mem(p, pt->eps_mem_full, pt->T));
    if (mode == SMC_SMA_ELASTIC) {
        g[0] = (pin & 1) ? 1.0 : smc_sma_teff_fwd(p, pt->T, sig) - smc_sma_branch_surface(p, SMC_SMA_FORWARD, pt->branch, s->xi);
        g[1] = (pin & 2) ? 1.0 : smc_sma_branch_surface(p, SMC_SMA_REVERSE, pt->branch, s->xi) - smc_sma_teff_rev(p, pt->T, sig, s);
        return;
    }
    int fwd = smc_sma_is_forward(mode);
    double rate = smc_sma_teff_rate(p, mode, s, sd, pt);
    g[0] = rate_slack(pt->T_dot) + (fwd ? -rate : rate);
    if (mode > SMC_SMA_REVERSE) { /* sign_rule regulating: sigma reaching 0, or leaving it */
        double gs = submode_root(p, mode, sig, s, pt);
        *sig_root = mode != SMC_SMA_REGULATING && gs < g[0]; /* a root in the values, not the rates */
        g[0] = fmin(g[0], gs);
    }
    /* g1: the band's far edge (M_f or A_f, shifted by stress); on the reverse
     * branch also xi reaching XI_PIN (in degC through the band's width), below
     * which the active-set step does not keep a fibre on it either: the
     * reverse law holds eps_t / xi, which at xi ~ atol is integration noise.
     * Without this event fibres went on transforming down to xi = 1e-10, and
     * IDA's steps collapsed to 1e-16 s (a 16-element strip under self-weight
     * at rtol 1e-10: "mode switches chatter" at t = 39.38 s). */
    if (!smc_sma_has_band_end(p)) { /* tanaka: no far edge, the branch ends with xi at its pin */
        g[1] = fwd ? (1.0 - XI_PIN - s->xi) * (p->Ms_C - p->Mf_C)
                                       : (s->xi - XI_PIN) * (p->Af_C - p->As_C);
        return;
    }
    g[1] = fwd ? smc_sma_teff_fwd_mode(p, mode, pt->T, sig) - p->Mf_C
                                   : fmin(p->Af_C - smc_sma_teff_rev(p, pt->T, sig, s),
                                          (s->xi - XI_PIN) * (p->Af_C - p->As_C));
}

/* Root parity: SMA fibre q owns roots 2q (its g[0]) and 2q + 1 (its g[1]);
 * smc_model_root_kind, smc_model_apply_roots and the solver's log read them so. */
void smc_model_roots(smc_model *m, double t, const double *y, const double *yp, double *g)
{
    smc_model_drive d;
    smc_model_drive_eval(m, t, y, yp, &d);
    for (size_t q = 0; q < n_sma_fibres(m); q++) {
        smc_sma_state s, sd;
        smc_sma_point pt;
        sma_point(m, q, &d, y, yp, &s, &sd, &pt);
        m->sig_root[q] = 0;
        sma_roots(&m->p.sma, m->mode[q], m->pin[q], &s, &sd, &pt, g + 2 * q, &m->sig_root[q]);
    }
}

/* The forward mode a fibre in mode would take: SMC_SMA_FORWARD (sign_rule
 * smooth) or the regulating rule's sub-mode. */
static int forward_mode(const smc_sma_params *p, int mode, const smc_sma_state *s, const smc_sma_point *pt)
{
    return p->sign_rule == SMC_SIGN_REGULATING ? smc_sma_forward_submode(p, mode, s, pt) : SMC_SMA_FORWARD;
}

/* Active-set decision for one SMA fibre from values and rates (with the
 * exit hysteresis of rate_slack for a fibre already on a branch).  A fibre
 * enters a branch on its surface (within T_ON) with a driving rate into it;
 * a fibre on a branch stays on its surface by its own rate equation and
 * leaves it as its roots do, only when the driving rate reverses: an
 * on-surface test there would also throw it out for integration error, which
 * near a band edge (where the surface is vertical in xi, n < 1) is far more
 * than T_ON, and its entry root would fire again at once. */
static int decide_sma(const smc_sma_params *p, int mode, const smc_sma_state *s,
                      const smc_sma_state *sd, const smc_sma_point *pt)
{
    double sig = smc_sma_stress(p, s, pt->eps, smc_sma_eps_mem(p, pt->eps_mem_full, pt->T));
    double tf = smc_sma_teff_fwd(p, pt->T, sig), tr = smc_sma_teff_rev(p, pt->T, sig, s);
    /* A band ends at its far edge (M_f, A_f shifted by stress): a fibre within
     * T_ON of it has completed the transformation and leaves the branch (nor
     * enters it), with the fibre whose edge root fired.  Fibres that regulate
     * at |sigma| ~ 0 on cooling reach M_f together; one restart per fibre
     * (their xi differ from 1 only by the integration error) made a 64-element
     * strip under self-weight stop with "mode switches chatter". */
    int edge = smc_sma_has_band_end(p); /* tanaka: the exponentials have no far edge */
    int fwd_done = edge && tf <= p->Mf_C + T_ON, rev_done = edge && tr >= p->Af_C - T_ON;
    /* A fibre turns from one branch to the other through the elastic state
     * (xi' = 0 at a reversal): its entry into the other branch is then judged
     * on elastic rates.  Judged on the branch's own rates, a fibre that left
     * the reverse band at A_f with xi = 0.025 still to go (the band edge is
     * vertical in xi) went forward and back at the same instant, and ended on
     * the forward branch with xi' < 0, sliding to xi = -0.08 (the paper
     * experiment on 2 gauss wire cells). */
    int fwd = smc_sma_is_forward(mode);
    int on_fwd = mode != SMC_SMA_REVERSE && s->xi < 1 - XI_PIN && !fwd_done &&
                 (fwd || tf <= smc_sma_branch_surface(p, SMC_SMA_FORWARD, pt->branch, s->xi) + T_ON);
    int on_rev = !fwd && s->xi > XI_PIN && !rev_done &&
                 (mode == SMC_SMA_REVERSE || tr >= smc_sma_branch_surface(p, SMC_SMA_REVERSE, pt->branch, s->xi) - T_ON);
    double slack = rate_slack(pt->T_dot);
    double sf = fwd ? slack : 0, sr = mode == SMC_SMA_REVERSE ? slack : 0;
    int sub = forward_mode(p, mode, s, pt); /* the way it would transform forward */
    if (on_fwd && edge && smc_sma_teff_fwd_mode(p, sub, pt->T, sig) <= p->Mf_C + T_ON)
        on_fwd = 0;
    if (on_fwd && smc_sma_teff_rate(p, sub, s, sd, pt) < sf)
        return sub;
    if (on_rev && smc_sma_teff_rate(p, SMC_SMA_REVERSE, s, sd, pt) > -sr)
        return SMC_SMA_REVERSE;
    return SMC_SMA_ELASTIC;
}

/* SMP branch of each slot from the sign of its temperature rate. */
static int update_smp_modes(smc_model *m, const smc_model_drive *d)
{
    int changed = 0;
    size_t nc = m->th ? m->th->ncell : 1;
    for (size_t k = 0; k < nc && m->sec->n_smp; k++) {
        double Td = d->Td[k], sl = m->th ? SMP_RATE_SLACK : 0; /* a protocol's rate is exact */
        int cur = m->mode_slot[k];
        int want = Td > sl ? SMC_SMP_HEATING : (Td < -sl ? SMC_SMP_COOLING : SMC_SMP_HOLD);
        if ((cur == SMC_SMP_HEATING && Td > -sl) || (cur == SMC_SMP_COOLING && Td < sl))
            want = cur; /* dead band: keep the branch */
        if (want != m->mode_slot[k]) {
            m->mode_slot[k] = want;
            changed++;
        }
    }
    return changed;
}

int smc_model_smp_stale(smc_model *m, double t, const double *y, const double *yp)
{
    if (!m->th)
        return 0; /* a protocol's rate changes only at its breakpoints */
    smc_model_drive d;
    smc_model_drive_eval(m, t, y, yp, &d);
    int stale = 0;
    for (size_t c = 0; c < m->th->ncell; c++) {
        int md = m->mode_slot[c];
        double Td = d.Td[c];
        stale += (md == SMC_SMP_HEATING && Td < -SMP_RATE_SLACK) || (md == SMC_SMP_COOLING && Td > SMP_RATE_SLACK) ||
                 (md == SMC_SMP_HOLD && fabs(Td) > SMP_RATE_SLACK);
    }
    return stale;
}

int smc_model_update_modes(smc_model *m, double t, const double *y, const double *yp,
                           int *entered)
{
    smc_model_drive d;
    smc_model_drive_eval(m, t, y, yp, &d);
    int changed = update_smp_modes(m, &d);
    m->wire_rate = 0;
    for (size_t k = m->th ? m->th->ncell : 0; k < m->nslot; k++)
        m->wire_rate = fmax(m->wire_rate, fabs(d.Td[k]));
    for (size_t q = 0; q < n_sma_fibres(m); q++) {
        smc_sma_state s, sd;
        smc_sma_point pt;
        sma_point(m, q, &d, y, yp, &s, &sd, &pt);
        int want = decide_sma(&m->p.sma, m->mode[q], &s, &sd, &pt);
        m->pin[q] = (s.xi > 1 - XI_PIN ? 1 : 0) | (s.xi < XI_PIN ? 2 : 0);
        m->fsub[q] = forward_mode(&m->p.sma, SMC_SMA_ELASTIC, &s, &pt); /* for an entry root (apply_roots) */
        if (want != m->mode[q]) {
            /* a new band: the branch rate starts from 0 (the sign rule's sub-modes are one band) */
            *entered += want != SMC_SMA_ELASTIC && smc_sma_base_mode(want) != smc_sma_base_mode(m->mode[q]);
            m->mode[q] = want;
            changed++;
        }
    }
    return changed;
}

smc_sma_branch *smc_model_sma_branches(smc_model *m) { return m->br; }

void smc_model_mark_branches(smc_model *m, double t, const double *y, const double *yp)
{
    if (m->p.sma.kinetics == SMC_KINETICS_LAGOUDAS)
        return;
    smc_model_drive d;
    smc_model_drive_eval(m, t, y, yp, &d);
    for (size_t q = 0; q < n_sma_fibres(m); q++) {
        int was = smc_sma_base_mode(m->snap[q]);
        if (was == SMC_SMA_ELASTIC || smc_sma_base_mode(m->mode[q]) == was)
            continue;
        smc_sma_state s, sd;
        smc_sma_point pt;
        sma_point(m, q, &d, y, yp, &s, &sd, &pt);
        const smc_sma_params *p = &m->p.sma;
        double sig = smc_sma_stress(p, &s, pt.eps, smc_sma_eps_mem(p, pt.eps_mem_full, pt.T));
        smc_sma_branch_mark(p, was, s.xi, smc_sma_teff_fwd(p, pt.T, sig), smc_sma_teff_rev(p, pt.T, sig, &s),
                            &m->br[q]);
    }
}

void smc_model_snapshot_modes(smc_model *m)
{
    memcpy(m->snap, m->mode, n_sma_fibres(m) * sizeof *m->snap);
    memcpy(m->snap_slot, m->mode_slot, m->nslot * sizeof *m->snap_slot);
}

/* A fibre that left its branch at the band's far edge has completed the
 * transformation: xi = 0 (and eps_t = 0) after A_f, xi = 1 after M_f, for
 * every parameter value.  Its sensitivities are those limits.  (The jump
 * rule (yp- - yp+) dtau/dp gets there only in exact arithmetic: near the
 * edge the surface is vertical in xi for n < 1 and the reverse driving
 * force holds eps_t / xi, so dtau/dp is 0/0 and the integrated
 * sensitivities carry the error on.) */
size_t smc_model_completed_states(smc_model *m, double t, const double *y, const double *yp, size_t *idx)
{
    smc_model_drive d;
    size_t k = 0;
    smc_model_drive_eval(m, t, y, yp, &d);
    for (size_t q = 0; q < n_sma_fibres(m); q++) {
        if (m->mode[q] != SMC_SMA_ELASTIC || m->snap[q] == SMC_SMA_ELASTIC)
            continue;
        smc_sma_state st, sd;
        smc_sma_point pt;
        double g[2];
        int sig_root;
        sma_point(m, q, &d, y, yp, &st, &sd, &pt);
        sma_roots(&m->p.sma, m->snap[q], 0, &st, &sd, &pt, g, &sig_root); /* g[1]: the far edge under the branch it left */
        if (!(g[1] <= T_ON))
            continue;
        size_t o = sma_xi_index(m, q);
        idx[k++] = o; /* xi: 0 after A_f, 1 after M_f */
        if (m->snap[q] == SMC_SMA_REVERSE)
            idx[k++] = o + 1; /* eps_t = 0 after A_f */
    }
    return k;
}

int smc_model_root_kind(const smc_model *m, size_t r, size_t *xi_index)
{
    size_t q = r / 2;
    *xi_index = (size_t)-1;
    if (q >= n_sma_fibres(m) || m->mode[q] == SMC_SMA_ELASTIC)
        return SMC_ROOT_ENTRY; /* sma_roots: g0, g1 of an elastic fibre are its surfaces */
    if (r % 2 == 0) /* sign_rule regulating: sigma of a held sign reaching 0 is a root in the values */
        return m->sig_root[q] ? SMC_ROOT_ENTRY : SMC_ROOT_RATE_EXIT;
    *xi_index = sma_xi_index(m, q);
    return SMC_ROOT_BAND_END;
}

int smc_model_apply_roots(smc_model *m, const int *rootsfound)
{
    int n = 0;
    size_t nq = n_sma_fibres(m);
    for (size_t q = 0; q < nq; q++) {
        int *md = &m->mode[q];
        if (*md != m->snap[q])
            continue; /* the active-set step already acted on this fibre */
        if ((rootsfound[2 * q] || rootsfound[2 * q + 1]) && *md != SMC_SMA_ELASTIC)
            *md = SMC_SMA_ELASTIC, n++; /* exit, or the far edge of the band reached */
        else if (rootsfound[2 * q] && !(m->pin[q] & 1))
            *md = m->fsub[q], n++; /* SMC_SMA_FORWARD, or the sign rule's sub-mode */
        else if (rootsfound[2 * q + 1] && *md == SMC_SMA_ELASTIC && !(m->pin[q] & 2))
            *md = SMC_SMA_REVERSE, n++;
    }
    return n;
}

double smc_model_band_time(const smc_model *m, double t)
{
    double T_dot, band = fmin(m->p.sma.Af_C - m->p.sma.As_C, m->p.sma.Ms_C - m->p.sma.Mf_C);
    smc_model_temperature(m, t, &T_dot);
    if (m->th)
        T_dot = m->wire_rate;
    return fabs(T_dot) > 0 ? band / fabs(T_dot) : 1.0;
}

void smc_model_mode_counts(const smc_model *m, long counts[3])
{
    counts[0] = counts[1] = counts[2] = 0;
    for (size_t q = 0; q < n_sma_fibres(m); q++)
        counts[smc_sma_base_mode(m->mode[q])]++;
}
