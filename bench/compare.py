"""
Before/after: the headline figures of issue 8 for an older revision's core and for this one.

``python bench/compare.py [--base REV] [--head REV] [--quick]`` (``make bench-compare``)
extracts ``apf_dwa_planner/`` of ``--base`` (default ``0bb6da3``, the last commit before the
core rewrite) with ``git archive`` into a temporary folder and plans the scene set of
:mod:`scene_set` with that revision's ``plan()`` in a subprocess (:mod:`compare_worker`, with
``PYTHONPATH`` pointing at the extracted tree); then the same with ``--head`` (default: the
working tree as it is, uncommitted changes included). The scenes and their exact optima are
built once, in this process, with the current code, and passed to both as plain data, so both
revisions plan the very same problems and are measured by the same code. Nothing is written
into the repository except the table in ``out/bench/compare.txt`` (and ``compare.json``).

The table gives per figure the target of issue 8, the value before and after and whether the
value after meets the target: success on the solvable scenes (per group), raw length /
optimum (median, p95, max per group; p95 over the random scenes, max over the U traps, max
anywhere), ``paper``, ``optimal`` and (after only, unless the base has it) ``taut``
shortened length / optimum, planning time (minimum of ``--repeats`` runs; improved with the
``paper`` shortening, solvable scenes), improved / classic time, the unsolvable scenes' typed
failures and time to failure, escapes and micro-escapes, overshoot. A plan that failed has no
ratio: its scene is missing from the ratio statistics and shows in the success rows (for
``optimal``, the number of plans that failed, e.g. by ``TIMEOUT``, is given).

Times of both revisions come from this run on this machine, one after the other.
"""

from __future__ import annotations

import argparse
import io
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import tarfile
import tempfile
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

from common import BENCH_DIR
from common import fmt
from common import out_dir
from common import pct
from common import random_count
from common import REPO_ROOT
from common import stats
from common import table
from compare_worker import EXTRA_MODES
import scene_set
from scene_set import BenchScene
import targets

DEFAULT_BASE = '0bb6da3'
"""The last commit before the core rewrite of issue 8."""

QUICK_U_TRAPS = tuple(t for t in scene_set.U_TRAPS if t[2] == 0)
"""U traps of ``--quick``: orientation 0 only (20 scenes)."""


def scene_data(scenes: Sequence[BenchScene]) -> List[Dict[str, Any]]:
    """Return the scenes as plain JSON-ready data for :mod:`compare_worker`."""
    return [{'name': s.name, 'group': s.group, 'solvable': s.solvable,
             'start': [float(v) for v in s.scene.start],
             'goal': [float(v) for v in s.scene.goal],
             'obstacles': s.scene.obstacles.tolist(),
             'world_bounds': list(s.scene.world_bounds),
             'parameters': dict(s.scene.parameters)} for s in scenes]


def extract(revision: str, folder: Path) -> Path:
    """
    Extract ``apf_dwa_planner/`` of ``revision`` into ``folder`` with ``git archive``.

    Parameters
    ----------
    revision : str
        Any git revision of this repository.
    folder : Path
        Empty destination folder (created).

    Returns
    -------
    Path
        ``folder``, to be put on ``PYTHONPATH``.

    Raises
    ------
    RuntimeError
        When git cannot produce the archive.

    """
    proc = subprocess.run(['git', '-C', str(REPO_ROOT), 'archive', '--format=tar', revision,
                           'apf_dwa_planner'], capture_output=True)
    if proc.returncode != 0:
        raise RuntimeError(f'git archive {revision} failed: '
                           f'{proc.stderr.decode(errors="replace").strip()}')
    folder.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(proc.stdout)) as tar:
        if hasattr(tarfile, 'data_filter'):
            tar.extractall(folder, filter='data')
        else:  # Python < 3.11.4: the archive comes from our own repository
            tar.extractall(folder)
    return folder


def run_worker(tree: Path, data_file: Path, out_file: Path, repeats: int, label: str
               ) -> Dict[str, Any]:
    """
    Run :mod:`compare_worker` with ``PYTHONPATH=tree``; return its output.

    Raises
    ------
    RuntimeError
        When the worker fails or imported ``apf_dwa_planner`` from elsewhere than ``tree``.

    """
    env = dict(os.environ)
    env['PYTHONPATH'] = str(tree)
    cmd = [sys.executable, str(BENCH_DIR / 'compare_worker.py'), str(data_file), str(out_file),
           '--repeats', str(repeats), '--label', f'{label}: ']
    proc = subprocess.run(cmd, env=env, cwd=str(data_file.parent))
    if proc.returncode != 0:
        raise RuntimeError(f'the worker for {label} exited with {proc.returncode}')
    result = json.loads(out_file.read_text(encoding='utf-8'))
    core = Path(result['core_file']).resolve()
    if Path(tree).resolve() not in core.parents:
        raise RuntimeError(f'the worker for {label} imported {core}, not from {tree}')
    return result


def headline(records: Sequence[Dict[str, Any]], scenes: Sequence[BenchScene]
             ) -> Dict[str, Any]:
    """
    Compute the headline figures from the worker's records.

    Parameters
    ----------
    records : sequence of dict
        :func:`compare_worker.run_scenes` records (scenes missing from them are skipped).
    scenes : sequence of BenchScene
        The scene set (groups and optima).

    Returns
    -------
    dict
        Figure key to value (NaN when not measured); see :data:`ROWS` for the keys.

    """
    rec = {r['name']: r for r in records}
    scenes = [s for s in scenes if s.name in rec]
    solv = [s for s in scenes if s.solvable]
    unsolv = [s for s in scenes if not s.solvable]
    ok = [s for s in solv if rec[s.name]['status'] == 'SUCCESS']
    out: Dict[str, Any] = {}

    def share(part: Sequence[Any], whole: Sequence[Any]) -> float:
        return len(part) / len(whole) if whole else math.nan

    out['success_all'] = share(ok, solv)
    raw = {s.name: rec[s.name]['raw_length'] / s.optimum for s in ok}
    paper = {s.name: rec[s.name]['optimized_length'] / s.optimum for s in ok}
    for group, members in scene_set.by_group(solv).items():
        good = [s for s in members if s.name in raw]
        out[f'success_{group}'] = share(good, members)
        st = stats(raw[s.name] for s in good)
        for key in ('median', 'p95', 'max'):
            out[f'raw_{group}_{key}'] = st[key]
    out.update(targets.raw_figures(ok, raw))
    trap_names = [s.name for s in ok if s.group == scene_set.U_TRAP_GROUP]
    out['paper_u_trap_median'] = stats(paper[n] for n in trap_names)['median']
    out['paper_u_trap_max'] = stats(paper[n] for n in trap_names)['max']
    shortened = {'paper': paper}
    optimum = {s.name: s.optimum for s in ok}
    for mode in ('optimal', 'taut'):
        lengths = {s.name: rec[s.name]['short'].get(mode) for s in ok
                   if mode in rec[s.name]['short']}
        shortened[mode] = {n: v / optimum[n] for n, v in lengths.items() if v is not None}
        out[f'{mode}_failed'] = (sum(1 for v in lengths.values() if v is None)
                                 if lengths else math.nan)
    for mode, ratios in shortened.items():
        st = stats(ratios.values())
        for key in ('median', 'p95', 'max'):
            out[f'{mode}_{key}'] = st[key]
    st = stats(1e3 * rec[s.name]['time_s'] for s in solv)
    out['time_median_ms'], out['time_p95_ms'], out['time_max_ms'] = (
        st['median'], st['p95'], st['max'])
    both = [s for s in ok if rec[s.name]['classic_status'] == 'SUCCESS']
    out['ratio_median'] = stats(rec[s.name]['time_s'] / rec[s.name]['classic_s']
                                for s in both)['median']
    typed = [s for s in unsolv if rec[s.name]['status'] != 'SUCCESS']
    out['unsolvable_typed'] = share(typed, unsolv)
    out['unsolvable_timeout'] = (sum(1 for s in unsolv if rec[s.name]['status'] == 'TIMEOUT')
                                 if unsolv else math.nan)
    st = stats(1e3 * rec[s.name]['time_s'] for s in unsolv)
    out['unsolvable_median_ms'], out['unsolvable_max_ms'] = st['median'], st['max']
    steps = [k for s in ok for k in rec[s.name]['escape_steps']]
    out['escapes_mean'] = stats(len(rec[s.name]['escape_steps']) for s in ok)['mean']
    out['micro_share'] = (sum(1 for k in steps if k < 3) / len(steps)) if steps else 0.0
    out['overshoot_scenes'] = sum(1 for s in ok if rec[s.name]['overshoot'] > 0.0)
    out['scenes'] = len(scenes)
    return out


def _rows_spec(groups: Sequence[str]) -> List[Tuple[str, str, str, str]]:
    """Return ``(key, label, target, format)`` rows; format is ``pct``, ``ms``, ``n`` or ``x``."""
    rows = [('success_all', 'success, solvable scenes', '100 %', 'pct')]
    rows += [(f'success_{g}', f'  success, {g}', '', 'pct') for g in groups]
    for g in groups:
        rows.append((f'raw_{g}_median', f'raw / optimum {g}: median', '', 'x'))
        rows.append((f'raw_{g}_p95', f'raw / optimum {g}: p95', '', 'x'))
        rows.append((f'raw_{g}_max', f'raw / optimum {g}: max', '', 'x'))
    rows += [
        ('raw_random_p95', 'raw / optimum, p95 on random scenes', '<= 1.6', 'x'),
        ('raw_u_trap_median', 'raw / optimum, median on U traps', '', 'x'),
        ('raw_u_trap_max', 'raw / optimum, max on U traps', '<= 2.0', 'x'),
        ('raw_max', 'raw / optimum, max anywhere', '<= 3.0', 'x'),
        ('paper_median', 'paper / optimum: median', '<= 1.03', 'x'),
        ('paper_p95', 'paper / optimum: p95', '<= 1.25', 'x'),
        ('paper_max', 'paper / optimum: max', '<= 1.6', 'x'),
        ('paper_u_trap_median', 'paper / optimum on U traps: median', '', 'x'),
        ('paper_u_trap_max', 'paper / optimum on U traps: max', '', 'x'),
        ('optimal_median', 'optimal / optimum: median', '<= 1.01', 'x'),
        ('optimal_p95', 'optimal / optimum: p95', '<= 1.10', 'x'),
        ('optimal_max', 'optimal / optimum: max', '<= 1.3', 'x'),
        ('optimal_failed', '  plans with optimal shortening that failed', '', 'n'),
        ('taut_median', 'taut / optimum: median', '<= 1.005', 'x'),
        ('taut_p95', 'taut / optimum: p95', '<= 1.03', 'x'),
        ('time_median_ms', 'planning time improved + paper: median', '<= 1 ms', 'ms'),
        ('time_p95_ms', 'planning time improved + paper: p95', '<= 5 ms', 'ms'),
        ('time_max_ms', 'planning time improved + paper: max', '<= 50 ms', 'ms'),
        ('ratio_median', 'improved / classic time where both succeed: median', '<= 1.2',
         'x'),
        ('unsolvable_typed', 'unsolvable: typed failure', '100 %', 'pct'),
        ('unsolvable_timeout', '  of which TIMEOUT', '', 'n'),
        ('unsolvable_median_ms', 'unsolvable: time to failure, median', '', 'ms'),
        ('unsolvable_max_ms', 'unsolvable: time to failure, max', '<= 100 ms', 'ms'),
        ('escapes_mean', 'escapes per solved scene', '', 'x'),
        ('micro_share', 'micro-escapes (< 3 steps) among escapes', 'none', 'pct'),
        ('overshoot_scenes', 'scenes whose raw path overshoots the goal', 'none', 'n'),
    ]
    return rows


_VERDICT_KEYS = {'success_all': 'success', 'unsolvable_typed': 'success'}


def _cell(value: Any, kind: str) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return '-'
    if kind == 'pct':
        return pct(value, 1)
    if kind == 'ms':
        return f'{value:.2f} ms'
    if kind == 'n':
        return str(int(value))
    return fmt(value, 3)


def compare_table(before: Dict[str, Any], after: Dict[str, Any],
                  names: Tuple[str, str] = ('before', 'after'),
                  groups: Optional[Sequence[str]] = None) -> str:
    """
    Return the before/after table of two :func:`headline` results.

    Parameters
    ----------
    before, after : dict
        Headline figures of the two revisions.
    names : tuple of str
        Column titles of the two revisions.
    groups : sequence of str, optional
        Solvable groups to list per group (those with a success figure by default).

    Returns
    -------
    str
        The table, with the target of issue 8 and a verdict on the value after.

    """
    if groups is None:
        groups = [g for g in scene_set.GROUPS
                  if f'success_{g}' in after or f'success_{g}' in before]
    rows = []
    for key, label, target, kind in _rows_spec(groups):
        if key not in before and key not in after:
            continue
        value = after.get(key, math.nan)
        tkey = _VERDICT_KEYS.get(key, key)
        ok = targets.verdict(tkey, value) if tkey in targets.TARGETS and target else None
        rows.append([label, target, _cell(before.get(key), kind), _cell(value, kind),
                     targets.verdict_text(ok) if target else ''])
    return table(['figure', 'target (issue 8)', names[0], names[1], 'after meets'], rows)


def identical_paths(before: Sequence[Dict[str, Any]], after: Sequence[Dict[str, Any]]
                    ) -> List[str]:
    """
    Return one line per path kind: in how many scenes both revisions gave the same path.

    The same path means the same status and the same coordinates, bit for bit (the
    fingerprints of :func:`compare_worker.digest`); records without fingerprints (an old
    worker) are left out.
    """
    a = {r['name']: r for r in before if 'digest' in r}
    b = {r['name']: r for r in after if 'digest' in r}
    names = sorted(set(a) & set(b))
    lines = []
    kinds = ['raw', 'classic', 'paper'] + [m for m in EXTRA_MODES if any(
        m in a[n]['digest'] and m in b[n]['digest'] for n in names)]
    for kind in kinds:
        both = [n for n in names if kind in a[n]['digest'] and kind in b[n]['digest']]
        same = [n for n in both if a[n]['digest'][kind] == b[n]['digest'][kind]
                and a[n]['status'] == b[n]['status']]
        label = {'raw': 'raw path (improved)', 'classic': 'raw path (classic)',
                 'paper': 'paper-shortened path'}.get(kind, f'{kind}-shortened path')
        differ = sorted(set(both) - set(same))
        lines.append(f'  identical {label}: {len(same)} of {len(both)} scenes'
                     + (f' (differ: {", ".join(differ[:5])}{" ..." if len(differ) > 5 else ""})'
                        if differ else ''))
    return lines


def _finite(value: Any) -> Any:
    """Return ``value`` with NaN and inf replaced by None (strict JSON)."""
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line entry: build the set, run both revisions, print the table."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--base', default=DEFAULT_BASE,
                        help=f'git revision measured as "before" (default {DEFAULT_BASE})')
    parser.add_argument('--head', default=None,
                        help='git revision measured as "after" (default: the working tree)')
    parser.add_argument('--quick', action='store_true',
                        help='20 random scenes per group, 20 U traps (figures not for quoting)')
    parser.add_argument('--tiny', action='store_true',
                        help='a handful of scenes, to check the tool itself')
    parser.add_argument('--scenes', type=int, default=None,
                        help='solvable random scenes per random group (default 200, 20 with '
                        '--quick)')
    parser.add_argument('--seed', type=int, default=0, help='base seed of the scene set')
    parser.add_argument('--repeats', type=int, default=3,
                        help='timed runs per plan, the minimum is kept (3)')
    parser.add_argument('--out', type=Path, default=None,
                        help='folder for compare.txt and compare.json (default out/bench)')
    args = parser.parse_args(argv)
    t0 = time.monotonic()
    if args.tiny:
        scenes = scene_set.build(n_random=args.scenes or 1, seed=args.seed, verbose=False,
                                 u_traps=scene_set.U_TRAPS[:2],
                                 unsolvable=scene_set.UNSOLVABLE_NAMES[:2])
    else:
        scenes = scene_set.build(n_random=random_count(args), seed=args.seed,
                                 u_traps=QUICK_U_TRAPS if args.quick else None)
    print(scene_set.describe(scenes), flush=True)
    folder = out_dir(args.out)
    head_label = args.head or 'working tree'
    with tempfile.TemporaryDirectory(prefix='apf_compare_') as tmp:
        tmp_path = Path(tmp)
        data_file = tmp_path / 'scenes.json'
        data_file.write_text(json.dumps(scene_data(scenes)), encoding='utf-8')
        base_tree = extract(args.base, tmp_path / 'base')
        head_tree = REPO_ROOT if args.head is None else extract(args.head, tmp_path / 'head')
        print(f'compare: {len(scenes)} scenes, before = {args.base}, after = {head_label}',
              flush=True)
        before = run_worker(base_tree, data_file, tmp_path / 'before.json', args.repeats,
                            args.base)
        after = run_worker(head_tree, data_file, tmp_path / 'after.json', args.repeats,
                           head_label)
    hb = headline(before['records'], scenes)
    ha = headline(after['records'], scenes)
    text = (f'before/after ({"TINY" if args.tiny else "QUICK" if args.quick else "full"} set, '
            f'{len(scenes)} scenes; before = {args.base}, after = {head_label}; times: min of '
            f'{args.repeats} runs, this machine, one run)\n'
            + compare_table(hb, ha, (args.base, head_label))
            + '\nthe same paths, point for point, in both revisions:\n'
            + '\n'.join(identical_paths(before['records'], after['records'])))
    print('\n' + text)
    (folder / 'compare.txt').write_text(text + '\n', encoding='utf-8')
    (folder / 'compare.json').write_text(json.dumps(_finite(
        {'base': args.base, 'head': head_label, 'before': hb, 'after': ha,
         'records_before': before['records'], 'records_after': after['records']}),
        indent=1) + '\n', encoding='utf-8')
    print(f'\nwrote {folder / "compare.txt"} and compare.json; total '
          f'{time.monotonic() - t0:.0f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
