#!/usr/bin/env python3
"""Resumable, chunked blind study of the ensemble diagnosis (issue 13, "Must show").

    diagnose_blind_study.py draw    STUDY.prm --folder F --seed N [--effect-cases 60 --pair-cases 12 --none-cases 60 ...]
    diagnose_blind_study.py run     STUDY.prm --folder F [--chunk 10] [--max-chunks K] [--set KEY=VALUE ...]
    diagnose_blind_study.py score   STUDY.prm --folder F
    diagnose_blind_study.py compare STUDY.prm --folder F --other G
    diagnose_blind_study.py table   STUDY.prm --folder F

draw writes F/cases.csv, the fixed case list, once (it refuses to overwrite one): the single-effect
cases cycle through the effects of STUDY.prm's Diagnosis/effects (or all of its library), each
magnitude uniform on the effect's prior scale, from Python's random.Random(seed); --pair-cases of
the --effect-cases are pairs of two different effects drawn uniformly, each magnitude uniform on
its prior; the no-effect cases are interleaved evenly; every case gets replicate seeds of its
own. Draw after the method is frozen and record the seed; the header of cases.csv states it,
the study file and the git commit.

run splits the list into chunks of --chunk cases and runs `diagnose CHUNK.prm --blind` for each
chunk that has no F/chunk_NNN/blind_cases.csv yet, at most --max-chunks of them, then stops. A
chunk's .prm includes STUDY.prm and sets its case list, output folder and the shared cache
(--cache, else STUDY.prm's, else F/cache), so the ensemble is built once and every later chunk, in
this run or a later one, only runs its cases. An interrupted chunk is rerun from the cache.

run --set "Ensemble/first seed=1001" (repeatable) adds entries to every chunk's .prm, e.g. another
diagnosis seed on the same case list (copy F/cases.csv into another folder G and run there);
--executable names the direct_shear program (Diagnosis/executable), so that a study is not
continued with a rebuilt one.

score reads every finished chunk's blind_cases.csv and prints the study's scores so far (the
counts of docs/diagnosis.md, "Blind harness"), and what the counts can show: the chance that a
calibrated 90 % interval covers as few cases, and how many shrinks an unbiased prediction with
the recorded standard errors (predicted and realised) would bring within +-15 %. compare reads the recorded cases of F and G (the
same case list diagnosed twice, e.g. with another diagnosis seed) and prints in how many of the
cases both recorded the answer is the same: the same verdict naming the same effects. table
prints the recorded cases as a Markdown table.
"""
import argparse
import csv
import math
import os
import random
import re
import subprocess
import sys


# Entries that name a file or folder: in an included file a relative one is taken from that
# file's folder, as the programs' own reader does (io/parameters.cc).
FILE_ENTRIES = ('Diagnosis/baseline', 'Diagnosis/effect library', 'Diagnosis/result store',
                'Diagnosis/cache folder', 'Diagnosis/executable', 'Blind/case list')


def prm_entries(path):
    """Entries 'Subsection/entry' -> value of a deal.II .prm file (includes followed)."""
    out, stack = {}, []
    base = os.path.dirname(os.path.abspath(path))
    with open(path) as f:
        for raw in f:
            line = raw.split('#', 1)[0].strip()
            if not line:
                continue
            if line.startswith('include '):
                inc = line.split(None, 1)[1].strip()
                inc = inc if os.path.isabs(inc) else os.path.join(base, inc)
                included, inc_base = prm_entries(inc)
                for k, v in included.items():
                    if k in FILE_ENTRIES and v and not os.path.isabs(v):
                        included[k] = os.path.normpath(os.path.join(inc_base, v))
                out.update(included)
            elif line.startswith('subsection '):
                stack.append(line.split(None, 1)[1].strip())
            elif line == 'end':
                stack.pop()
            elif line.startswith('set '):
                k, v = line[4:].split('=', 1)
                out['/'.join(stack + [k.strip()])] = v.strip()
    return out, base


def read_library(path):
    """Effect blocks of an effect library: name -> dict(prior_low, prior_high, scale)."""
    effects, cur = {}, None
    with open(path) as f:
        for raw in f:
            line = raw.split('#', 1)[0].strip()
            if line.startswith('effect '):
                cur = {'name': line.split()[1], 'scale': 'linear'}
            elif line == 'end' and cur:
                effects[cur['name']] = cur
                cur = None
            elif cur is not None and '=' in line and not line.startswith('set '):
                k, v = (x.strip() for x in line.split('=', 1))
                if k == 'prior':
                    cur['prior_low'], cur['prior_high'] = (float(x) for x in v.split(','))
                elif k == 'scale':
                    cur['scale'] = v
    return effects


def from_unit(e, u):
    lo, hi = e['prior_low'], e['prior_high']
    return lo * (hi / lo) ** u if e['scale'] == 'log' else lo + u * (hi - lo)


def to_unit(e, m):
    lo, hi = e['prior_low'], e['prior_high']
    return math.log(m / lo) / math.log(hi / lo) if e['scale'] == 'log' else (m - lo) / (hi - lo)


def study_setup(study):
    entries, base = prm_entries(study)
    lib_path = entries.get('Diagnosis/effect library', 'effects.lib')
    lib = read_library(lib_path if os.path.isabs(lib_path) else os.path.join(base, lib_path))
    names = [x.strip() for x in entries.get('Diagnosis/effects', '').split(',') if x.strip()] or list(lib)
    stresses = [x.strip() for x in (entries.get('Blind/normal stresses') or entries.get('Blind/normal stress', '50')).split(',')]
    return entries, base, lib, names, stresses


def cmd_draw(a):
    out = os.path.join(a.folder, 'cases.csv')
    if os.path.exists(out):
        sys.exit(f'{out}: a case list exists; a study is drawn once (delete it only to start another study)')
    entries, _, lib, names, stresses = study_setup(a.study)
    rng = random.Random(a.seed)
    try:
        commit = subprocess.run(['git', 'rev-parse', 'HEAD'], capture_output=True, text=True, check=True,
                                cwd=os.path.dirname(os.path.abspath(a.study))).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = 'unknown'
    noise = f"{entries.get('Noise/stress', '0.5')}, {entries.get('Noise/vertical', '0.005')}"
    cases = []
    n_eff, n_none = a.effect_cases, a.none_cases
    if not 0 <= a.pair_cases <= n_eff:
        sys.exit(f'--pair-cases {a.pair_cases}: allowed 0 to --effect-cases ({n_eff})')
    if a.pair_cases and len(names) < 2:
        sys.exit(f'{a.study}: pairs need at least 2 effects, the study has {len(names)}')
    # Which effect cases are pairs: spread evenly over the effect cases.
    pair_at = {round((j + 0.5) * n_eff / a.pair_cases - 0.5) for j in range(a.pair_cases)} if a.pair_cases else set()
    total = n_eff + n_none
    # Interleave no-effect cases evenly among the effect cases (a chunk then holds both kinds).
    kinds = sorted(['e'] * n_eff + ['n'] * n_none,
                   key=lambda k, c={'e': 0, 'n': 0}: (c.__setitem__(k, c[k] + 1) or c[k]) / (n_eff if k == 'e' else n_none))
    k_eff = n_single = 0
    for i, kind in enumerate(kinds):
        seeds = ' '.join(str(a.first_replicate_seed + a.replicates * i + r) for r in range(a.replicates))
        if kind == 'n':
            cases.append(f"none, -, {seeds}, {' '.join(stresses)}, {noise}")
            continue
        if k_eff in pair_at:
            pa, pb = (lib[n] for n in rng.sample(names, 2))
            ma, mb = from_unit(pa, rng.random()), from_unit(pb, rng.random())
            cases.append(f"{pa['name']}+{pb['name']}, {ma:.6g}+{mb:.6g}, {seeds}, {' '.join(stresses)}, {noise}")
        else:
            e = lib[names[n_single % len(names)]]
            n_single += 1
            m = from_unit(e, rng.random())
            cases.append(f"{e['name']}, {m:.6g}, {seeds}, {' '.join(stresses)}, {noise}")
        k_eff += 1
    os.makedirs(a.folder, exist_ok=True)
    with open(out, 'w') as f:
        f.write(f"# Blind study case list: {n_eff} effect cases ({a.pair_cases} of them pairs) and {n_none} no-effect\n"
                f"# cases of {total},\n"
                f"# drawn by scripts/diagnose_blind_study.py with seed {a.seed} (Python random.Random) after the\n"
                f"# method was frozen at commit {commit}; study file {os.path.abspath(a.study)}.\n"
                f"# effect, magnitude, replicate seeds, stresses (kPa), noise kPa, noise mm\n")
        f.write('\n'.join(cases) + '\n')
    print(f'{out}: {total} cases ({n_eff} effect of which {a.pair_cases} pairs, {n_none} no-effect), seed {a.seed}')


def case_lines(folder):
    with open(os.path.join(folder, 'cases.csv')) as f:
        return [l for l in f if l.split('#', 1)[0].strip()]


def chunk_size(a):
    """The chunk size of the study: fixed by its first run (F/chunk_size), so chunks never shift."""
    f = os.path.join(a.folder, 'chunk_size')
    if os.path.exists(f):
        n = int(open(f).read())
        if a.chunk is not None and a.chunk != n:
            sys.exit(f'{f}: the study runs in chunks of {n} cases; --chunk {a.chunk} would shift them')
        return n
    n = a.chunk or 10
    open(f, 'w').write(f'{n}\n')
    return n


def cmd_run(a):
    entries, _, _, _, _ = study_setup(a.study)
    lines = case_lines(a.folder)
    a.chunk = chunk_size(a)
    chunks = [lines[i:i + a.chunk] for i in range(0, len(lines), a.chunk)]
    exe = os.path.abspath(a.diagnose)
    cache = os.path.abspath(a.cache) if a.cache else (entries.get('Diagnosis/cache folder') or os.path.abspath(os.path.join(a.folder, 'cache')))
    ran = 0
    for k, chunk in enumerate(chunks, 1):
        d = os.path.abspath(os.path.join(a.folder, f'chunk_{k:03d}'))
        if os.path.exists(os.path.join(d, 'blind_cases.csv')):
            print(f'chunk {k}/{len(chunks)}: done ({d}/blind_cases.csv); skipped')
            continue
        if a.max_chunks is not None and ran >= a.max_chunks:
            print(f'chunk {k}/{len(chunks)}: not run (--max-chunks {a.max_chunks}); run again to continue')
            break
        work = os.path.abspath(os.path.join(a.folder, f'work_{k:03d}'))
        os.makedirs(work, exist_ok=True)
        with open(os.path.join(work, 'cases.csv'), 'w') as f:
            f.write(f'# chunk {k} of {len(chunks)}: cases {a.chunk * (k - 1) + 1}-{a.chunk * (k - 1) + len(chunk)} of the study\n')
            f.writelines(chunk)
        base_dir = os.path.dirname(os.path.abspath(a.study))
        def absolute(key, default):
            v = entries.get(key, default)
            return v if os.path.isabs(v) else os.path.join(base_dir, v)
        extra = {}
        for kv in a.set or []:
            if '=' not in kv or '/' not in kv.split('=', 1)[0]:
                sys.exit(f'--set {kv!r}: expected "Subsection/entry=value"')
            key, val = (x.strip() for x in kv.split('=', 1))
            extra.setdefault(key.rsplit('/', 1)[0], []).append((key.rsplit('/', 1)[1], val))
        if a.executable:
            extra.setdefault('Diagnosis', []).append(('executable', os.path.abspath(a.executable)))
        prm = os.path.join(work, 'chunk.prm')
        with open(prm, 'w') as f:
            f.write(f"include {os.path.abspath(a.study)}\n"
                    f"subsection Diagnosis\n  set baseline = {absolute('Diagnosis/baseline', '')}\n"
                    f"  set effect library = {absolute('Diagnosis/effect library', 'effects.lib')}\n"
                    f"  set cache folder = {cache}\nend\n"
                    f"subsection Blind\n  set case list = {os.path.join(work, 'cases.csv')}\nend\n"
                    f"subsection Output\n  set folder = {os.path.join(work, 'out')}\n  set overwrite = true\nend\n")
            for sec, items in extra.items():
                f.write(''.join(f'subsection {x}\n' for x in sec.split('/')))
                f.write(''.join(f'  set {name} = {value}\n' for name, value in items))
                f.write('end\n' * len(sec.split('/')))
        print(f'chunk {k}/{len(chunks)}: {len(chunk)} cases; diagnose {prm} --blind', flush=True)
        r = subprocess.run([exe, prm, '--blind'], cwd=work)
        res = os.path.join(work, 'out', 'blind_cases.csv')
        if r.returncode not in (0, 1) or not os.path.exists(res):
            sys.exit(f'chunk {k}: diagnose exited {r.returncode}; rerun to continue from the cache')
        os.makedirs(d, exist_ok=True)
        for name in ('blind_cases.csv', 'blind.md', 'hidden.csv'):
            src = os.path.join(work, 'out', name)
            if os.path.exists(src):
                with open(src) as i, open(os.path.join(d, name + '.tmp'), 'w') as o:
                    o.write(i.read())
        # blind_cases.csv last: its presence marks the chunk done.
        for name in ('blind.md', 'hidden.csv', 'blind_cases.csv'):
            if os.path.exists(os.path.join(d, name + '.tmp')):
                os.replace(os.path.join(d, name + '.tmp'), os.path.join(d, name))
        ran += 1
        print(f'chunk {k}/{len(chunks)}: recorded in {d}')


def cmd_score(a):
    _, _, lib, _, _ = study_setup(a.study)
    lines = case_lines(a.folder)
    a.chunk = chunk_size(a)
    n_chunks = (len(lines) + a.chunk - 1) // a.chunk
    c = dict(det=0, det_right=0, undet=0, undet_right=0, pairs=0, pairs_right=0, pairs_det=0, pairs_det_right=0,
             none=0, false=0, intervals=0, covered=0, shrink=0, shrink_within=0, shrink_ideal=0.0, shrink_z=[])
    bands = [(0.0, 1.0), (1.0, 2.0), (2.0, 2.5), (2.5, 3.0), (3.0, 5.0), (5.0, math.inf)]
    by_shift = {b: [0, 0] for b in bands}  # single-effect cases, named (alone or in a set) of all
    done = 0
    for k, rows in recorded_chunks(a.folder, n_chunks):
        done += 1
        for row in rows:
            hidden, right = row['hidden'], row['right'] == '1'
            attributed = row['answer'] in ('one effect', 'a set', 'a pair')
            if attributed and row['predicted_shrink_sd'] and row['realised_shrink_sd']:
                pred, se = float(row['predicted_shrink_sd']), float(row['predicted_shrink_se'])
                if pred > 2.0 * se:
                    c['shrink'] += 1
                    c['shrink_within'] += abs(float(row['realised_shrink_sd']) - pred) <= 0.15 * abs(pred)
                    se_real = float(row['realised_shrink_se'])
                    c['shrink_ideal'] += within_chance(pred, se, se_real)
                    c['shrink_z'].append((float(row['realised_shrink_sd']) - pred) / max(math.hypot(se, se_real), 1e-300))
            if hidden == 'none':
                c['none'] += 1
                c['false'] += not right
            elif '+' in hidden:
                c['pairs'] += 1
                c['pairs_right'] += right
                if row['detectable'] == '1':
                    c['pairs_det'] += 1
                    c['pairs_det_right'] += right
            else:
                det = row['detectable'] == '1'
                shift = float(row['largest_shift_replicate_sd'] or 0.0)
                band = next(b for b in bands if b[0] <= shift < b[1])
                by_shift[band][0] += 1
                by_shift[band][1] += row['answer'] in ('one effect', 'a set') and hidden in row['named'].split()
                c['det' if det else 'undet'] += 1
                c['det_right' if det else 'undet_right'] += right
                if attributed and row['answer'] != 'a pair' and hidden in row['named'].split():
                    u = to_unit(lib[hidden], float(row['magnitude']))
                    c['intervals'] += 1
                    c['covered'] += float(row['interval_low']) <= u <= float(row['interval_high'])
    pct = lambda x, y: f'{x} / {y}' + (f' = {100.0 * x / y:.1f} %' if y else '')
    print(f'chunks recorded: {done} of {n_chunks}')
    print(f"detectable single-effect cases named: {pct(c['det_right'], c['det'])} (target >= 90 %)")
    print(f"below detectability, answered right: {pct(c['undet_right'], c['undet'])}")
    print(f"detectable pairs with both members in the top 2: {pct(c['pairs_det_right'], c['pairs_det'])} (target >= 70 %);"
          f" all pairs: {pct(c['pairs_right'], c['pairs'])}")
    print(f"false attributions on no-effect cases: {pct(c['false'], c['none'])} (target <= 5 %)")
    print(f"true magnitude inside the 90 % interval: {pct(c['covered'], c['intervals'])} (target >= 80 %)")
    print(f"realised shrink within +-15 % of the predicted (predicted > 2 se): {pct(c['shrink_within'], c['shrink'])}"
          " (target >= 80 %)")
    print('  single-effect cases named, by the largest shift (replicate sd): ' +
          ', '.join(f"{lo:g}-{hi:g}: {v[1]} / {v[0]}" for (lo, hi), v in by_shift.items() if v[0]).replace('-inf', '+'))
    # What the counts can show: a calibrated 90 % interval misses as often as the binomial says,
    # and a prediction right on average still lands outside +-15 % when the two standard errors
    # are not small against 15 % of it.
    if c['intervals']:
        print(f"  a calibrated 90 % interval covers {c['covered']} or fewer of {c['intervals']} with probability "
              f"{binomial_cdf(c['covered'], c['intervals'], 0.9):.2f}")
    if c['shrink']:
        print(f"  an unbiased prediction with these standard errors lands within +-15 % in {c['shrink_ideal']:.1f}"
              f" of {c['shrink']} on average ({100.0 * c['shrink_ideal'] / c['shrink']:.0f} %)")
        z = c['shrink_z']
        print(f"  (realised - predicted) / both standard errors: mean {sum(z) / len(z):+.2f}, rms "
              f"{math.sqrt(sum(x * x for x in z) / len(z)):.2f} (an unbiased, calibrated prediction: 0 and 1)")


def within_chance(pred, se_pred, se_real):
    """P(|realised - predicted| <= 15 % of the predicted) when both scatter, unbiased, about one true shrink."""
    s = math.hypot(se_pred, se_real)
    return 1.0 if s == 0 else math.erf(0.15 * abs(pred) / (s * math.sqrt(2.0)))


def binomial_cdf(k, n, p):
    """P(X <= k), X ~ Binomial(n, p)."""
    return sum(math.comb(n, j) * p ** j * (1.0 - p) ** (n - j) for j in range(k + 1))


def recorded_chunks(folder, n_chunks):
    """(chunk number, rows of its blind_cases.csv) of every recorded chunk, rows numbered by the study's case."""
    for k in range(1, n_chunks + 1):
        f = os.path.join(folder, f'chunk_{k:03d}', 'blind_cases.csv')
        if os.path.exists(f):
            with open(f) as h:
                yield k, list(csv.DictReader(h))


def cmd_table(a):
    """The recorded cases as one Markdown table (docs/diagnosis.md)."""
    lines = case_lines(a.folder)
    a.chunk = chunk_size(a)
    n_chunks = (len(lines) + a.chunk - 1) // a.chunk
    print('| case | hidden | magnitude | largest shift (replicate sd) | detectable | answer | named | right |'
          ' predicted shrink | realised shrink |')
    print('|---|---|---|---|---|---|---|---|---|---|')
    f = lambda x, d=3: f'{float(x):.{d}g}' if x else '-'
    for k, rows in recorded_chunks(a.folder, n_chunks):
        for r in rows:
            n = a.chunk * (k - 1) + int(r['case'])
            pred = f"{f(r['predicted_shrink_sd'])} +- {f(r['predicted_shrink_se'], 2)}" if r['predicted_shrink_sd'] else '-'
            real = f"{f(r['realised_shrink_sd'])} +- {f(r['realised_shrink_se'], 2)}" if r['realised_shrink_sd'] else '-'
            # '+' separates a pair's magnitudes, but not after an exponent's e (1.2e+09)
            mag = '+'.join(f(m, 4) for m in re.split(r'(?<![eE])\+', r['magnitude'])) if r['magnitude'] else '-'
            print(f"| {n} | {r['hidden']} | {mag} | {f(r['largest_shift_replicate_sd'])} | "
                  f"{'yes' if r['detectable'] == '1' else 'no'} | {r['answer']} | {r['named'] or '-'} | "
                  f"{'yes' if r['right'] == '1' else 'no'} | {pred} | {real} |")


def answer_of(row):
    return (row['answer'], tuple(sorted(row['named'].split())))


def attribution_of(row):
    """The effects an answer names; () for the answers that name none ('no effect needed',
    'not detectable at this specimen size', 'no single effect explains it')."""
    return tuple(sorted(row['named'].split()))


def cmd_compare(a):
    if not a.other:
        sys.exit('compare needs --other G (the same case list diagnosed again)')
    lines = case_lines(a.folder)
    if case_lines(a.other) != lines:
        sys.exit(f'{a.other}/cases.csv: not the case list of {a.folder}/cases.csv')
    a.chunk = chunk_size(a)
    n_chunks = (len(lines) + a.chunk - 1) // a.chunk
    other = dict(recorded_chunks(a.other, n_chunks))
    same = {'detectable': [0, 0], 'all': [0, 0]}
    attributed = {'detectable': [0, 0], 'all': [0, 0]}  # the same effects named (or none)
    for k, rows in recorded_chunks(a.folder, n_chunks):
        if k not in other:
            continue
        for r, o in zip(rows, other[k]):
            eq = answer_of(r) == answer_of(o)
            eq_named = attribution_of(r) == attribution_of(o)
            kinds = ['all'] + (['detectable'] if r['detectable'] == '1' and '+' not in r['hidden'] else [])
            for what in kinds:
                same[what][0] += eq
                same[what][1] += 1
                attributed[what][0] += eq_named
                attributed[what][1] += 1
            if not eq:
                print(f"case {a.chunk * (k - 1) + int(r['case'])}: {r['hidden']} {r['magnitude']}: "
                      f"{r['answer']} {r['named']} / {o['answer']} {o['named']}")
    for what, (x, y) in same.items():
        print(f"same answer, {what} cases: {x} / {y}" + (f' = {100.0 * x / y:.1f} %' if y else '') +
              (' (target >= 90 %)' if what == 'detectable' else ''))
    for what, (x, y) in attributed.items():
        print(f"same effects named (none counts as one answer), {what} cases: {x} / {y}" +
              (f' = {100.0 * x / y:.1f} %' if y else ''))


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('command', choices=['draw', 'run', 'score', 'compare', 'table'])
    p.add_argument('study', help='the frozen study .prm (method = ensemble)')
    p.add_argument('--folder', required=True, help='study folder (e.g. data/diagnosis_study)')
    p.add_argument('--seed', type=int, help='draw: the seed of the draws (state it in the docs)')
    p.add_argument('--effect-cases', type=int, default=60)
    p.add_argument('--pair-cases', type=int, default=12, help='draw: how many of the effect cases are pairs')
    p.add_argument('--none-cases', type=int, default=60)
    p.add_argument('--replicates', type=int, default=3)
    p.add_argument('--first-replicate-seed', type=int, default=100001)
    p.add_argument('--chunk', type=int, default=None, help='cases per chunk (default 10; fixed by the first run)')
    p.add_argument('--max-chunks', type=int, default=None, help='run: stop after this many new chunks')
    p.add_argument('--cache', help='run: the simulation cache (default: the study file\'s, else FOLDER/cache)')
    p.add_argument('--set', action='append', help='run: an entry "Subsection/entry=value" for every chunk')
    p.add_argument('--executable', help='run: the direct_shear program of the study (Diagnosis/executable)')
    p.add_argument('--other', help='compare: the folder of the same case list diagnosed again')
    p.add_argument('--diagnose', default=os.path.join('build', 'scenarios', 'diagnose', 'diagnose'))
    a = p.parse_args()
    if a.command == 'draw':
        if a.seed is None:
            p.error('draw needs --seed')
        cmd_draw(a)
    elif a.command == 'run':
        cmd_run(a)
    elif a.command == 'score':
        cmd_score(a)
    elif a.command == 'table':
        cmd_table(a)
    else:
        cmd_compare(a)


if __name__ == '__main__':
    main()
