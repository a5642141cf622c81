#!/usr/bin/python3
"""Score `smc diagnose` on the cross-model suite (scripts/blind-cross.py) and print the confusion table.

usage: blind-cross-score.py SMC CASES_DIR [--out DIR] [--threads N] [--only case_01,...] [--scorer PATH]

Each case runs `smc diagnose NOMINAL CASE.csv --out DIR/CASE --threads N` (default 2) with the nominal
its answers.json entry names (configs/paper.ini, or configs/blind-cross/nominal-current.ini for the
current-driven no-effect cases) unless DIR/CASE/diagnosis.json exists, and is scored by the `score`
function of ../shared/tools/score-blind.py itself (imported, not copied), so the rules are the
development set's.  Labels that script does not know (strip_thickness, stress_free_temps,
stress_dependent_H; it would raise KeyError) are added to its KEYS with the words of EXTRA_KEYS in
scripts/blind-cross.py and scored by the same in-list rule.

Confusion table: rows = class (strong: rms_truth_vs_nominal_mm >= 1; weak: below; none; out-of-list =
unknown_effect), columns = right (right and no spurious partner), wrong claim (a miss that claims an
effect, or a spurious partner), unexplained/other (a miss that claims nothing: unexplained, no
significant gap, a refit alone where that is no claim).  The rules count a refit alone
(nominal_refit) with a claim verdict as a claim, so on a weak in-list or an out-of-list case it is a
wrong claim; the column 'of which a refit alone' counts those (they name no added effect).  Confidently wrong: a wrong claim whose verdict
starts with "explained".  Exit 0 always when every case ran (the suite measures; it is not a gate).
"""
import importlib.util, json, os, subprocess, sys, time

HERE = os.path.dirname(os.path.abspath(__file__))


def load(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


def main():
    a = sys.argv[1:]
    if len(a) < 2:
        sys.exit(__doc__)
    smc, cases = a[0], a[1]
    opt = lambda k, d: a[a.index(k) + 1] if k in a else d
    out = opt('--out', os.path.join(cases, 'diag'))
    threads = opt('--threads', '2')
    only = opt('--only', None)
    only = only.split(',') if only else None
    sb = load(opt('--scorer', '../shared/tools/score-blind.py'), 'score_blind')
    gen = load(os.path.join(HERE, 'blind-cross.py'), 'blind_cross')
    sb.KEYS.update(gen.EXTRA_KEYS)
    ans = json.load(open(os.path.join(cases, 'answers.json')))['cases']
    classes = ['strong', 'weak', 'none', 'out-of-list']
    cols = ['right', 'wrong claim', 'unexplained/other']
    table = {c: dict.fromkeys(cols, 0) for c in classes}
    refit_only = dict.fromkeys(classes, 0)  # wrong claims that name no added effect (a refit alone)
    n = conf = errors = 0
    total = 0.0
    rows = []
    for case in sorted(ans):
        if only and case not in only:
            continue
        A = ans[case]
        label = A['effect']
        strong = A['rms_truth_vs_nominal_mm'] >= 1.0
        cls = 'none' if label == 'none' else 'out-of-list' if label == 'unknown_effect' else \
            'strong' if strong else 'weak'
        d = os.path.join(out, case)
        wall = None
        if not os.path.exists(os.path.join(d, 'diagnosis.json')):
            t0 = time.time()
            r = subprocess.run([smc, 'diagnose', A['nominal'], os.path.join(cases, case + '.csv'), '--out', d,
                                '--threads', threads], capture_output=True, text=True, timeout=3600)
            wall = time.time() - t0
            total += wall
            with open(os.path.join(out, case + '.log'), 'w') as f:
                f.write(r.stderr)
            if r.returncode != 0:
                errors += 1
                print(' | '.join([case, A['template'], 'ERROR', (r.stderr.strip().splitlines() or ['?'])[-1]]),
                      flush=True)
                table[cls]['unexplained/other'] += 1
                n += 1
                continue
        g = json.load(open(os.path.join(d, 'diagnosis.json')))
        best, verdict = str(g.get('best_effect')), str(g.get('verdict'))
        top = (g.get('ranking') or [{}])[0]
        tg = None
        for k, v in (top.get('params') or {}).items():
            if k.endswith('Tg_C') and isinstance(v, dict) and v.get('value') is not None:
                tg = float(v['value']) - 44.59
        right, claims, spurious = sb.score(label, best, verdict, strong, tg)
        is_wrong = (claims and not right) or spurious
        is_conf = is_wrong and verdict.strip().lower().startswith('explained')
        col = 'wrong claim' if is_wrong else 'right' if right else 'unexplained/other'
        table[cls][col] += 1
        added = [x for x in sb.split_names(best) if not __import__('re').fullmatch(sb.REFIT_ONLY, x, __import__('re').I)]
        if is_wrong and not added:
            refit_only[cls] += 1
        n += 1
        conf += is_conf
        tag = col + (' (spurious partner)' if spurious else '') + (', CONFIDENTLY WRONG' if is_conf else '')
        line = '%s | %s %s (%s, %.3f mm) | %s | %s | gap %.3f -> %s mm | %s s | %s' % (
            case, A['template'], label, cls, A['rms_truth_vs_nominal_mm'], best, verdict,
            g.get('gap_rms_mm', float('nan')), top.get('rms_after_mm'),
            '%.0f' % wall if wall is not None else 'cached', tag)
        rows.append(line)
        print(line, flush=True)
    print()
    print('| class | cases | right | wrong claim | of which a refit alone | unexplained/other |')
    print('|---|---|---|---|---|---|')
    tot = dict.fromkeys(cols, 0)
    for c in classes:
        k = sum(table[c].values())
        print('| %s | %d | %d | %d | %d | %d |' % (c, k, table[c]['right'], table[c]['wrong claim'], refit_only[c],
                                                   table[c]['unexplained/other']))
        for x in cols:
            tot[x] += table[c][x]
    print('| all | %d | %d (%.0f %%) | %d (%.0f %%) | %d | %d (%.0f %%) |' % (
        n, tot['right'], 100.0 * tot['right'] / max(n, 1), tot['wrong claim'], 100.0 * tot['wrong claim'] / max(n, 1),
        sum(refit_only.values()), tot['unexplained/other'], 100.0 * tot['unexplained/other'] / max(n, 1)))
    print()
    print('blind-cross: %d of %d right, %d wrong claims, %d confidently wrong (%.1f %% of the cases), %d errors; '
          'diagnosis wall time %.0f s (%.0f s per case run)' % (
              tot['right'], n, tot['wrong claim'], conf, 100.0 * conf / max(n, 1), errors, total,
              total / max(1, sum(1 for r in rows if 'cached' not in r.split(' | ')[-2]) + errors)))
    sys.exit(1 if errors else 0)


if __name__ == '__main__':
    main()
