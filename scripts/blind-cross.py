#!/usr/bin/python3
"""The cross-model suite (issue 22 item 3): generator of cases whose truth differs from the
diagnosis's nominal model the way a real strip does.  Python 3 standard library only.

usage: blind-cross.py gen SMC OUTDIR        write OUTDIR/case_NN.csv, OUTDIR/answers.json
                                            (and per-nominal subsets for ../shared/tools/score-blind.py)
       blind-cross.py list                  print the case list (label, class design, params)

Every case is made by `smc synth` (noise-free runs for the post-processed ones, then noise here)
from a truth that is NOT the diagnosis's nominal:
  - SMA kinetics Brinson/Liang-Rogers or Tanaka (the diagnosis keeps lagoudas; never fitted),
  - beam.elements = 8 then --truth-refine 2: 16 elements (32 on the ground), twice the wire and
    SMP cells, rtol/atol ten times tighter than the nominal's (configs/paper.ini: 2 elements,
    2 + 4 gauss cells),
  - AR(1) noise (rho in [0, 0.6]), sd in [0.1, 0.3] mm, outlier spikes in about a third,
  - several protocols (ramps 30-60 s at 85-100 degC, 2-3 cycles, holds; current drives).
Effects and their ranges: RANGES below, each with its source; they are argued from the spec,
the paper and the literature, not from the diagnosis's fit boxes (src/studies/diagnose.c).
The seed is fixed (SEED); the draws depend only on it and on the order of TEMPLATES.
"""
import json, math, os, random, subprocess, sys

SEED = 22034
PAPER = 'configs/paper.ini'                         # the nominal of every isothermal-nominal case
EXPERIMENT = 'configs/paper-experiment.ini'         # truth of the current-driven cases (conduction)
NOM_CURRENT = 'configs/blind-cross/nominal-current.ini'  # nominal of the current-driven no-effect cases
L_MM = 80.0

# Ranges and their sources (docs/diagnosis.md "The cross-model suite" repeats them).
RANGES = {
    'noise_sd_mm': ((0.1, 0.3), 'camera tracking of the mid-point: the development set uses 0.15-0.25 mm '
                    '(../shared/data/blind-dev/answers.json); a 1280 px view of ~120 mm is 0.1 mm/px'),
    'noise_ar': ((0.0, 0.6), 'issue 22: rho in [0, 0.6] (sub-pixel tracking and lighting drift correlate '
                 'neighbouring frames; the development set has 0.5 and 0.6)'),
    'spikes': ((0.005, 0.02, 1.0, 4.0), 'rate and amplitude (mm) of tracking outliers (a lost marker, a '
               'reflection): 1 in 50-200 frames, 5-20 noise sd'),
    'ramp': ((30, 60, 85, 100), 'heat/cool time (s) and peak (degC): the paper heats linearly to 100 degC '
             '(Sec. 2.2.5), durations not given (spec sec. 1: configurable); the peak must exceed A_f = 74.48 '
             'degC (Table 2) by a margin'),
    'current_A': ((1.8, 2.4), 'the paper drives 2.2 A (Sec. 3.2); Flexinol 0.31 mm wire: about 1.5-2.5 A '
                  'for actuation in still air (Dynalloy technical data)'),
    'self_weight.smp_density': ((1.05, 1.25), 'TPU / PU-based SMP 1.1-1.25 g/cm^3 (spec sec. 6 ~1.2), '
                                'printed at partial density down to ~1.05'),
    'ground.stiffness_N_per_mm2': ((1.0, 100.0), 'a strip on a bench or a rubber mat: the penalty only has '
                                   'to keep the sink (weight/stiffness ~1e-4 N/mm / k) far below the deflection '
                                   '(smc effects); log-uniform over two decades'),
    'thermal_expansion': ((0.6e-4, 1.5e-4, 1.5e-4, 3.0e-4), 'polyurethane SMP glassy ~1e-4, rubbery '
                          '~2.5e-4 1/K (smc effects, typical PU SMP); NiTi 6.6e-6 / 11e-6 1/K (Flexinol data)'),
    'visco.modulus_MPa': ((100, 1000), 'a Maxwell branch of 6-60 % of the glassy modulus 1668 MPa (Table 1): '
                          'PU SMP storage modulus drops by ~2-3 decades across T_g over a loss peak of '
                          'tan(delta) 0.5-1 (Tobushi et al. 1996, J. Intell. Mater. Syst. Struct. 7, PU MM-series)'),
    'visco.tau_s': ((1, 30), 'relaxation time at T_g: of the order of the DMA test period (1 Hz) to the '
                    'ramp time (Tobushi et al. 1996 creep/recovery at T_g over seconds to a minute)'),
    'visco.wlf': ((8, 17.44, 30, 100), 'WLF C1 (at T_g) and C2 (K) over polymers: Ferry, Viscoelastic '
                  'Properties of Polymers, 3rd ed. 1980, Table 11-II (C1g ~ 8-30, C2g ~ 20-130 K); the '
                  'diagnosis keeps the universal 17.44 / 51.6 K'),
    'prestrain': ((0.5e-3, 4e-3, 0.2e-3, 2e-3), 'frozen print strain along the raster, 1e-3 order '
                  '(smc effects); printed PLA/TPU strips shrink 0.1 to a few % along the raster on heating '
                  '(van Manen, Janbaz, Zadpoor 2017, Mater. Horiz. 4); gradient from layer-to-layer cooling'),
    'measurement.lag_s': ((0.5, 3.0), 'camera exposure + tracking filter: a fraction of a second to a few '
                          'seconds (the development set has 3 s)'),
    'measurement.offset_mm': ((0.2, 1.0), 'zero of the tracked mid-point off by 1-10 px'),
    'bond.series_ratio': ((0.4, 0.9), 'no published value for printed SMP on NiTi (smc effects); pull-out '
                          'tests of NiTi in polymers report interfacial shear strengths of a few MPa and partial '
                          'debonding (Jonnalagadda, Kline, Sottos 1997, Exp. Mech. 37), so a wire carrying '
                          '40-90 % of the matrix strain'),
    'bond.shear_lag_k': ((0.3, 30.0), 'Cox shear lag k = 2 pi G_m / ln(R/r) ~ 5 G_m: rubbery SMP '
                         '(E_r = 1.65 MPa, G ~ 0.55) ~3 N/mm^2, a partly debonded wire 10x less, a glassy '
                         'grip far more (smc effects); log-uniform'),
    'heat': ((5, 15, 0.15, 0.3, 1e3, 1e4, 80, 100), 'h (W/m^2K) natural convection 5-15, k_SMP 0.15-0.3 '
             'W/mK, interface 1e3-1e4 W/m^2K, resistivity 80-100 micro-ohm cm (spec sec. 6, Flexinol data)'),
    'wire_offset_mm': ((0.05, 0.3), 'the wire lies in a groove of the middle 0.3 mm print layer (Sec. 2.1.4): '
                       'off the mid-plane by up to a layer (2 mm is 6.7 layers)'),
    'thickness_mm': ((0.05, 0.2), 'FDM Z tolerance about +-0.1 mm plus first-layer squish (0.3 mm layers, '
                     'Sec. 2.1.4); the paper itself gives 2 and 1.2 mm (spec sec. 1)'),
    'Tg_shift_C': ((8, 22), 'a wrong SMP grade: the PU SMP series come with T_g 25/35/45/55/65 degC '
                   '(SMP Technologies MM-series; Tobushi et al. 1996), so 10 or 20 degC off, +- 2 degC'),
    'C_MPa_per_C': ((3, 6), 'NiTi stress influence coefficients 5-15 MPa/degC (Lagoudas, Shape Memory '
                    'Alloys, Springer 2008, ch. 3); a wire at the low end (paper Table 2: 10)'),
    'H_cur': ((0.047, 0.12, 0.005, 0.021, 0, 140), 'H_sat, k_t (1/MPa), sigma_crit (MPa) of Lagoudas et al. '
              '2012 1D calibrations (Int. J. Plast. 32-33; quoted by smc effects)'),
    'fatigue_per_cycle': ((0.03, 0.08), 'functional fatigue of NiTi: the recoverable strain (H and the remembered shape-set curvature) falls by a few % '
                          'per cycle over the first tens of cycles before stabilising (Miller & Lagoudas 2001, '
                          'Mater. Sci. Eng. A 308; Eggeler et al. 2004, Mater. Sci. Eng. A 378)'),
    'camera_c': ((0.05, 0.2), 'd_obs = d + c d^2/L: a relative error c d/L, 1-4.5 % at the full stroke '
                 '(d/L ~ 0.22), the size of a webcam lens distortion / an oblique view (Zhang 2000, IEEE PAMI '
                 '22: k1 = -0.23, ~5 % at the field edge)'),
    'lag2_tau_s': ((0.3, 1.5), 'two cascaded first-order lags (exposure + tracker smoothing), each '
                   'a fraction of a second to 1.5 s'),
}

# (template, count): the suite's design.  Order matters for the draws.
TEMPLATES = [
    ('none', 8), ('none_current', 2),
    ('self_weight', 1), ('ground_contact', 2), ('thermal_expansion', 1),
    ('viscoelastic', 3), ('print_prestrain', 2), ('measurement', 2), ('measurement_lag2', 2),
    ('bond_series', 2), ('bond_shear_lag', 1), ('heat_transfer', 2), ('wire_offset', 2),
    ('strip_thickness', 2), ('Tg_misset', 2), ('stress_free_temps', 1), ('stress_dependent_H', 2),
    ('fatigue', 3), ('camera', 3),
]
# The scorer's label (../shared/tools/score-blind.py) of each template, and how it differs.
LABEL = {'none': 'none', 'none_current': 'none', 'self_weight': 'gravity', 'ground_contact': 'gravity',
         'thermal_expansion': 'thermal_expansion', 'viscoelastic': 'viscoelastic',
         'print_prestrain': 'print_prestrain', 'measurement': 'measurement_lag',
         'measurement_lag2': 'measurement_lag', 'bond_series': 'imperfect_bond',
         'bond_shear_lag': 'imperfect_bond', 'heat_transfer': 'heat_transfer', 'wire_offset': 'wire_offset',
         'strip_thickness': 'strip_thickness', 'Tg_misset': 'Tg_misset',
         'stress_free_temps': 'stress_free_temps', 'stress_dependent_H': 'stress_dependent_H',
         'fatigue': 'unknown_effect', 'camera': 'unknown_effect'}
# Labels score-blind.py does not know (its KEYS would raise KeyError): scored by scripts/blind-cross-score.py
# with the same rule as the in-list effects and these words; left out of answers-scoreblind-*.json.
EXTRA_KEYS = {'strip_thickness': r'thick', 'stress_free_temps': r'stress_free',
              'stress_dependent_H': r'stress_dependent_H|H_sat|H_cur'}


def u(r, a, b):
    return a + (b - a) * r.random()


def logu(r, a, b):
    return math.exp(u(r, math.log(a), math.log(b)))


def sgn(r):
    return 1.0 if r.random() < 0.5 else -1.0


def g4(x):
    return float('%.4g' % x)


def draw(r, tpl):
    """One case's design: truth config, effect overrides, protocol, noise, post-processing."""
    c = {'template': tpl, 'effect': LABEL[tpl], 'kinetics': r.choice(['brinson', 'tanaka']),
         'params': {}, 'sets': [], 'post': None}
    current = tpl in ('none_current', 'heat_transfer')
    if current:
        c['truth_config'] = EXPERIMENT
        c['ref_config'] = EXPERIMENT if tpl == 'none_current' else PAPER
        c['nominal'] = NOM_CURRENT if tpl == 'none_current' else PAPER
        ht, ct = r.choice([30, 40, 50]), r.choice([200, 250, 300])
        c['protocol'] = {'current_A': g4(u(r, *RANGES['current_A'][0])),
                         'heat_time_s': ht, 'cool_time_s': ct, 'hold_hot_s': 0, 'hold_cold_s': 0, 'cycles': 2}
    else:
        c['truth_config'] = c['ref_config'] = c['nominal'] = PAPER
        a, b, lo, hi = RANGES['ramp'][0]
        ht = r.choice([30, 45, 60])
        c['protocol'] = {'kind': 'ramp', 'heat_time_s': ht, 'cool_time_s': r.choice([30, 45, 60]),
                         'T_max_C': r.choice([85, 90, 95, 100]), 'hold_hot_s': r.choice([0, 0, 10]),
                         'hold_cold_s': r.choice([0, 0, 10]), 'cycles': r.choice([2, 3])}
    if tpl in ('fatigue',):
        c['protocol']['cycles'] = 3 if c['protocol']['kind'] == 'ramp' else 2
    sd = g4(u(r, *RANGES['noise_sd_mm'][0]))
    rho = g4(u(r, *RANGES['noise_ar'][0]))
    c['noise'] = {'sd': sd, 'ar': rho}
    if r.random() < 0.33:
        p0, p1, a0, a1 = RANGES['spikes'][0]
        c['noise']['spike_rate'] = g4(u(r, p0, p1))
        c['noise']['spike_mm'] = g4(u(r, a0, a1))
    c['seed'] = r.randrange(1, 2 ** 31)
    P, S = c['params'], c['sets']
    if tpl == 'self_weight':
        P['smp_density_g_per_cm3'] = g4(u(r, *RANGES['self_weight.smp_density'][0]))
        P['gravity_sense'] = r.choice(['opposes', 'assists'])
        S += ['effects.self_weight=on', 'beam.elements=16', 'smp.density_g_per_cm3=%g' % P['smp_density_g_per_cm3'],
              'effects.gravity_sense=' + P['gravity_sense']]
        c['differs'] = 'SMP density off the nominal 1.2 g/cm^3 (the candidate evaluates the nominal densities)'
    elif tpl == 'ground_contact':
        P['ground_stiffness_N_per_mm2'] = g4(logu(r, *RANGES['ground.stiffness_N_per_mm2'][0]))
        P['smp_density_g_per_cm3'] = g4(u(r, *RANGES['self_weight.smp_density'][0]))
        S += ['effects.self_weight=on', 'effects.ground_contact=on', 'beam.supports=free',
              'beam.elements=16', 'effects.ground_stiffness_N_per_mm2=%g' % P['ground_stiffness_N_per_mm2'],
              'smp.density_g_per_cm3=%g' % P['smp_density_g_per_cm3']]
        c['differs'] = ('a free strip lying on the ground (32 elements after refinement), ground stiffness and '
                        'SMP density drawn; candidates: self_weight on the nominal pin-roller, ground_contact '
                        'at the default stiffness and nominal density')
    elif tpl == 'thermal_expansion':
        a, b, cc, d = RANGES['thermal_expansion'][0]
        P['alpha_smp_g_per_K'], P['alpha_smp_r_per_K'] = g4(u(r, a, b)), g4(u(r, cc, d))
        S += ['effects.thermal_expansion=on', 'effects.alpha_smp_g_per_K=%g' % P['alpha_smp_g_per_K'],
              'effects.alpha_smp_r_per_K=%g' % P['alpha_smp_r_per_K']]
    elif tpl == 'viscoelastic':
        c1a, c1b, c2a, c2b = RANGES['visco.wlf'][0]
        P['visco_modulus_MPa'] = g4(logu(r, *RANGES['visco.modulus_MPa'][0]))
        P['visco_tau_s'] = g4(logu(r, *RANGES['visco.tau_s'][0]))
        P['wlf_C1'], P['wlf_C2_K'] = g4(u(r, c1a, c1b)), g4(u(r, c2a, c2b))
        S += ['effects.viscoelastic=on'] + ['effects.%s=%g' % (k, v) for k, v in P.items()]
        c['differs'] = 'WLF C1, C2 drawn (Ferry Table 11-II); the candidate keeps the universal 17.44 / 51.6 K'
    elif tpl == 'print_prestrain':
        a, b, cc, d = RANGES['prestrain'][0]
        P['prestrain'], P['prestrain_gradient_per_mm'] = g4(sgn(r) * u(r, a, b)), g4(sgn(r) * u(r, cc, d))
        S += ['effects.print_prestrain=on'] + ['effects.%s=%g' % (k, v) for k, v in P.items()]
    elif tpl == 'measurement':
        P['measurement_lag_s'] = g4(u(r, *RANGES['measurement.lag_s'][0]))
        P['measurement_offset_mm'] = g4(sgn(r) * u(r, *RANGES['measurement.offset_mm'][0]))
        S += ['effects.measurement=on'] + ['effects.%s=%g' % (k, v) for k, v in P.items()]
    elif tpl == 'measurement_lag2':
        P['tau1_s'], P['tau2_s'] = g4(u(r, *RANGES['lag2_tau_s'][0])), g4(u(r, *RANGES['lag2_tau_s'][0]))
        P['offset_mm'] = g4(sgn(r) * u(r, *RANGES['measurement.offset_mm'][0]))
        c['post'] = 'lag2'
        c['differs'] = 'a second-order lag (two cascaded first-order lags) + offset, applied here; the candidate is first order'
    elif tpl == 'bond_series':
        P['bond_strain_ratio'] = g4(u(r, *RANGES['bond.series_ratio'][0]))
        S += ['effects.imperfect_bond=on', 'effects.bond_model=series',
              'effects.bond_strain_ratio=%g' % P['bond_strain_ratio']]
        c['differs'] = 'none in form: the candidate fits the series model too (src/studies/diagnose.c)'
    elif tpl == 'bond_shear_lag':
        P['bond_stiffness_N_per_mm2'] = g4(logu(r, *RANGES['bond.shear_lag_k'][0]))
        S += ['effects.imperfect_bond=on', 'effects.bond_model=shear_lag',
              'effects.bond_stiffness_N_per_mm2=%g' % P['bond_stiffness_N_per_mm2']]
        c['differs'] = 'the wire slips (shear lag); the candidate is a series compliance'
    elif tpl == 'heat_transfer':
        h0, h1, k0, k1, g0, g1, r0, r1 = RANGES['heat'][0]
        P['h_top_W_per_m2K'] = g4(u(r, h0, h1))
        P['h_bottom_W_per_m2K'] = g4(u(r, h0, P['h_top_W_per_m2K']))
        P['h_side_W_per_m2K'] = g4(u(r, h0, h1))
        P['k_smp_W_per_mK'] = g4(u(r, k0, k1))
        P['contact_W_per_m2K'] = g4(logu(r, g0, g1))
        P['resistivity_M_uohm_cm'] = g4(u(r, r0, 90))
        P['resistivity_A_uohm_cm'] = g4(u(r, 90, r1))
        S += ['thermal.%s=%g' % (k, v) for k, v in P.items()]
        c['differs'] = 'the round wire heats (wire_section = round), 20 x 16 SMP cells, 5 thermal constants drawn'
    elif tpl == 'wire_offset':
        P['wire_offset_z_mm'] = g4(sgn(r) * u(r, *RANGES['wire_offset_mm'][0]))
        S += ['sma.wire_offset_z_mm=%g' % P['wire_offset_z_mm']]
    elif tpl == 'strip_thickness':
        P['thickness_mm'] = g4(2.0 + sgn(r) * u(r, *RANGES['thickness_mm'][0]))
        S += ['geometry.thickness_mm=%g' % P['thickness_mm']]
    elif tpl == 'Tg_misset':
        P['Tg'] = g4(44.59 + r.choice([10, 20]) + u(r, -2, 2))
        S += ['smp.Tg_C=%g' % P['Tg']]
    elif tpl == 'stress_free_temps':
        P['C_MPa_per_C'] = g4(u(r, *RANGES['C_MPa_per_C'][0]))
        S += ['sma.CA_MPa_per_C=%g' % P['C_MPa_per_C'], 'sma.CM_MPa_per_C=%g' % P['C_MPa_per_C']]
        c['differs'] = 'a smaller stress influence coefficient; the candidate switches it off entirely'
    elif tpl == 'stress_dependent_H':
        a, b, k0, k1, s0, s1 = RANGES['H_cur'][0]
        P['H_sat'], P['k_t_per_MPa'], P['sigma_crit_MPa'] = g4(u(r, a, b)), g4(u(r, k0, k1)), g4(u(r, s0, s1))
        S += ['sma.H_model=stress'] + ['sma.%s=%g' % (k, v) for k, v in P.items()]
    elif tpl == 'fatigue':
        P['fade_per_cycle'] = g4(u(r, *RANGES['fatigue_per_cycle'][0]))
        c['post'] = 'fatigue'
        c['differs'] = ('out of list: sma.H and the shape-set curvature 1/35 mm times (1 - fade)^k in cycle k (cycle k of a '
                        '(k+1)-cycle run at those values)')
    elif tpl == 'camera':
        P['c'] = g4(sgn(r) * u(r, *RANGES['camera_c'][0]))
        c['post'] = 'camera'
        c['differs'] = 'out of list: d_obs = d + c d^2 / L (L = 80 mm), applied here'
    return c


# ---- running smc synth -----------------------------------------------------------------------
def synth(smc, cfg, sets, out, noise=None, seed=1):
    cmd = [smc, 'synth', cfg]
    for s in sets:
        cmd += ['--set', s]
    cmd += ['--truth-refine', '2', '--blind', '--seed', str(seed), '--out', out]
    if noise:
        cmd += ['--noise-mm', '%g' % noise['sd']]
        if noise.get('ar'):
            cmd += ['--noise-ar', '%g' % noise['ar']]
        if 'spike_rate' in noise:
            cmd += ['--spike-rate', '%g' % noise['spike_rate'], '--spike-mm', '%g' % noise['spike_mm']]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode:
        raise RuntimeError('%s: %s' % (' '.join(cmd), r.stderr.strip()))
    return read_csv(out)


def read_csv(path):
    head, rows = [], []
    for line in open(path):
        if line.startswith('#') or line.startswith('time_s'):
            head.append(line)
        else:
            rows.append([float(x) for x in line.split(',')])
    return head, rows


def base_sets(c, cfg):
    s = ['sma.kinetics=' + c['kinetics'], 'beam.elements=8']
    s += ['protocol.%s=%s' % (k, v) for k, v in c['protocol'].items()]
    return s


def lag(x, dt, tau):
    """Exact first-order lag (tau y' + y = x) of the piecewise-linear input through the samples,
    started at rest on x[0]: y_k = a y_(k-1) + x_k - a x_(k-1) - (tau/dt)(1 - a)(x_k - x_(k-1))."""
    a = math.exp(-dt / tau)
    y = [x[0]]
    for k in range(1, len(x)):
        y.append(a * y[-1] + x[k] - a * x[k - 1] - (tau / dt) * (1 - a) * (x[k] - x[k - 1]))
    return y


def noisy(d, noise, seed):
    """AR(1) noise of marginal sd S (as smc synth --noise-ar) and +-A spikes, from Python's own generator."""
    r = random.Random(seed)
    sd, rho = noise['sd'], noise.get('ar', 0.0)
    out, e, spikes = [], 0.0, 0
    for k, v in enumerate(d):
        g = r.gauss(0.0, sd)
        e = g if k == 0 else rho * e + math.sqrt(1 - rho * rho) * g
        s = 0.0
        if 'spike_rate' in noise and r.random() < noise['spike_rate']:
            s = noise['spike_mm'] * (1 if r.random() < 0.5 else -1)
            spikes += 1
        out.append(v + e + s)
    return out, spikes


def write_case(path, head, rows, defl, noise, spikes):
    with open(path + '.tmp', 'w') as f:
        for h in head:
            if h.startswith('# noise_mm'):
                h = '# noise_mm = %g\n' % noise['sd']
                if noise.get('ar'):
                    h += '# noise_ar = %g\n' % noise['ar']
                if 'spike_rate' in noise:
                    h += '# spike_rate = %g\n# spike_mm = %g\n# spikes = %d\n' % (
                        noise['spike_rate'], noise['spike_mm'], spikes)
            if h.startswith('time_s'):
                f.write('# noise added by scripts/blind-cross.py (its post-processed cases)\n')
            f.write(h)
        for row, v in zip(rows, defl):
            f.write('%.9g,%.9g,%.9g,%.9g\n' % (row[0], v, row[2], row[3]))
    os.replace(path + '.tmp', path)


def make(smc, out, c, name):
    tmp = os.path.join(out, 'tmp')
    os.makedirs(tmp, exist_ok=True)
    ref_sets = base_sets(c, c['ref_config'])
    tsets = base_sets(c, c['truth_config']) + c['sets']
    if c['template'] == 'heat_transfer':
        # the same truth without heat transfer: its isothermal model driven by the truth's own
        # temperature column (what the diagnosis's isothermal nominal is driven by)
        _, tru = synth(smc, c['truth_config'], tsets, os.path.join(tmp, name + '_truth.csv'))
        tab = os.path.join(tmp, name + '_T.csv')
        with open(tab, 'w') as f:
            f.write('time_s,temperature_C\n' + ''.join('%.9g,%.9g\n' % (x[0], x[3]) for x in tru))
        ref_sets = ['sma.kinetics=' + c['kinetics'], 'beam.elements=8', 'protocol.kind=table',
                    'protocol.table_file=' + tab, 'protocol.cycles=1', 'output.samples_per_cycle=%d' % (len(tru) - 1)]
    head_ref, ref = synth(smc, c['ref_config'], ref_sets, os.path.join(tmp, name + '_ref.csv'))
    if c['template'] == 'heat_transfer':
        ref = [[x[0], interp(ref, x[0])] + x[2:] for x in tru]
    if any(s.startswith('beam.elements=') for s in c['sets']):  # a loaded strip: 16 elements before refining
        tsets = [s for s in tsets if s != 'beam.elements=8']
    d_ref = [x[1] for x in ref]
    if c['post'] is None:
        _, tru = synth(smc, c['truth_config'], tsets, os.path.join(tmp, name + '_truth.csv'))
        d_true = [x[1] for x in tru]
        synth(smc, c['truth_config'], tsets, os.path.join(out, name + '.csv'), c['noise'], c['seed'])
        spikes = None
    else:
        P = c['params']
        if c['post'] == 'camera':
            d_true = [d + P['c'] * d * d / L_MM for d in d_ref]
        elif c['post'] == 'lag2':
            dt = ref[1][0] - ref[0][0]
            d_true = [v + P['offset_mm'] for v in lag2(d_ref, dt, P['tau1_s'], P['tau2_s'])]
        elif c['post'] == 'fatigue':
            n = c['protocol']['cycles']
            spc = (len(ref) - 1) // n
            d_true = list(d_ref[:spc + 1])
            for k in range(1, n):
                H = 0.056 * (1 - P['fade_per_cycle']) ** k
                s = [x for x in ref_sets if not x.startswith('protocol.cycles=')] + \
                    ['protocol.cycles=%d' % (k + 1), 'sma.H=%.6g' % H,
                       'sma.shape_set_radius_mm=%.6g' % (35.0 / (1 - P['fade_per_cycle']) ** k)]
                _, run = synth(smc, c['truth_config'], s, os.path.join(tmp, '%s_c%d.csv' % (name, k)))
                d_true += [x[1] for x in run[k * spc + 1:(k + 1) * spc + 1]]
            assert len(d_true) == len(d_ref)
        obs, spikes = noisy(d_true, c['noise'], c['seed'])
        write_case(os.path.join(out, name + '.csv'), head_ref, ref, obs, c['noise'], spikes)
    rms = math.sqrt(sum((a - b) ** 2 for a, b in zip(d_true, d_ref)) / len(d_ref))
    n = c['protocol']['cycles']
    spc = (len(ref) - 1) // n
    cyc = [d_true[k * spc:(k + 1) * spc + 1] for k in range(n)]
    ans = {'effect': c['effect'], 'template': c['template'], 'params': c['params'],
           'protocol': c['protocol'], 'drive': 'current' if c['truth_config'] == EXPERIMENT else 'ramp', 'noise': dict(c['noise'], seed=c['seed']),
           'kinetics': c['kinetics'], 'truth_refine': 2, 'truth_config': c['truth_config'],
           'nominal': c['nominal'], 'rms_truth_vs_nominal_mm': round(rms, 4),
           'max_deflection_per_cycle_mm': [round(max(x), 4) for x in cyc],
           'settled_deflection_per_cycle_mm': [round(x[-1], 4) for x in cyc]}
    if spikes is not None and 'spike_rate' in c['noise']:
        ans['noise']['spikes'] = spikes
    if 'differs' in c:
        ans['differs_from_candidate'] = c['differs']
    return ans


def interp(rows, t):
    """Deflection of rows (time-sorted) at time t, linearly interpolated."""
    lo, hi = 0, len(rows) - 1
    if t <= rows[0][0]:
        return rows[0][1]
    if t >= rows[-1][0]:
        return rows[-1][1]
    while hi - lo > 1:
        m = (lo + hi) // 2
        lo, hi = (m, hi) if rows[m][0] <= t else (lo, m)
    w = (t - rows[lo][0]) / (rows[hi][0] - rows[lo][0])
    return rows[lo][1] * (1 - w) + rows[hi][1] * w


def lag2(x, dt, t1, t2):
    return lag(lag(x, dt, t1), dt, t2)


def cases():
    r = random.Random(SEED)
    designs = [draw(r, tpl) for tpl, n in TEMPLATES for _ in range(n)]
    order = list(range(len(designs)))
    r.shuffle(order)  # case numbers carry no hint of the label
    return [designs[i] for i in order]


def main():
    a = sys.argv[1:]
    if not a or a[0] not in ('gen', 'list'):
        sys.exit(__doc__)
    cs = cases()
    if a[0] == 'list':
        for i, c in enumerate(cs, 1):
            print('case_%02d %-18s %-8s %s %s' % (i, c['template'], c['kinetics'], c['protocol'], c['params']))
        return
    smc, out = a[1], a[2]
    os.makedirs(out, exist_ok=True)
    answers = {}
    for i, c in enumerate(cs, 1):
        name = 'case_%02d' % i
        answers[name] = make(smc, out, c, name)
        print('blind-cross: %s %s (%s) rms %.3f mm' % (name, c['template'], c['kinetics'],
                                                        answers[name]['rms_truth_vs_nominal_mm']), flush=True)
    note = 'case -> hidden truth (scripts/blind-cross.py, seed %d)' % SEED
    json.dump({'_note': note, 'cases': answers}, open(os.path.join(out, 'answers.json'), 'w'), indent=1, sort_keys=True)
    for nom in sorted({v['nominal'] for v in answers.values()}):
        sub = {k: v for k, v in answers.items() if v['nominal'] == nom and v['effect'] not in EXTRA_KEYS}
        tag = os.path.splitext(os.path.basename(nom))[0]
        json.dump({'_note': note + '; the cases with nominal %s and a label score-blind.py knows' % nom, 'cases': sub},
                  open(os.path.join(out, 'answers-scoreblind-%s.json' % tag), 'w'), indent=1, sort_keys=True)


if __name__ == '__main__':
    main()
