"""
Targets of issue 8: every figure the issue sets a target for, with a met / NOT met verdict.

Measured on the whole scene set of :mod:`scene_set` (built-in scenes, random scenes with and
without world bounds, the U-trap family, the unsolvable scenes):

* success rate of the improved method on the solvable scenes (target 100 %);
* unsolvable scenes: every one ends in a typed failure (a status other than ``SUCCESS``) and
  the longest time to that failure (target 100 ms);
* raw length / exact optimum: p95 over the random scenes (bounded and unbounded, <= 1.6), max
  over the U traps (<= 2.0), max over every solvable scene (<= 3.0);
* shortened length / optimum for ``paper`` (median <= 1.03, p95 <= 1.25, max <= 1.6),
  ``optimal`` (<= 1.01, <= 1.10, <= 1.3) and ``taut`` (<= 1.005, <= 1.03);
* planning time of the improved method with the default shortening on the solvable scenes
  (median <= 1 ms, p95 <= 5 ms, max <= 50 ms) and improved / classic time where both succeed
  (median of the per-scene ratios <= 1.2). Each plan is timed as the minimum of ``repeats``
  runs (3), improved and classic interleaved; a run slower than 0.1 s is not repeated;
* escapes per scene and the share of micro-escapes (fewer than 3 steps; target none);
* overshoot past the goal (target none; defined in :mod:`metrics`) and local minima met near
  the goal;
* besides the issue's list: the raw paths' clearance (the planner promises ``safety_margin``)
  and whether repeated plans of one scene agree.

Times come from this run only; compare ratios, never absolute times across runs.

``python bench/targets.py --set escape=navigation`` (any planner parameter but
``safety_margin`` and ``world_bounds``, repeatable) measures the same targets with the
parameter set on every scene.
"""

from __future__ import annotations

from collections import Counter
import math
from pathlib import Path
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlanResult
from common import fmt
from common import out_dir
from common import pct
from common import Progress
from common import stats
from common import table
import metrics
import numpy as np
import scene_set
from scene_set import BenchScene
import shortening

SLOW_RUN = 0.1
"""A plan slower than this (s) is not repeated: the noise is small against it."""

TARGETS: Dict[str, Tuple[str, float]] = {
    'success': ('>=', 1.0),
    'unsolvable_max_ms': ('<=', 100.0),
    'raw_random_p95': ('<=', 1.6),
    'raw_u_trap_max': ('<=', 2.0),
    'raw_max': ('<=', 3.0),
    'paper_median': ('<=', 1.03), 'paper_p95': ('<=', 1.25), 'paper_max': ('<=', 1.6),
    'optimal_median': ('<=', 1.01), 'optimal_p95': ('<=', 1.10), 'optimal_max': ('<=', 1.3),
    'taut_median': ('<=', 1.005), 'taut_p95': ('<=', 1.03),
    'time_median_ms': ('<=', 1.0), 'time_p95_ms': ('<=', 5.0), 'time_max_ms': ('<=', 50.0),
    'ratio_median': ('<=', 1.2),
    'micro_share': ('<=', 0.0),
    'overshoot_scenes': ('<=', 0),
    'ros_p95_ms': ('<=', 15.0),
}
"""Target of issue 8 per figure: comparison and bound."""


def raw_figures(ok: Sequence[BenchScene], raw_ratio: Dict[str, float]) -> Dict[str, float]:
    """
    Return the figures of the raw path against the optimum that the targets judge.

    Parameters
    ----------
    ok : sequence of BenchScene
        The solvable scenes the improved method succeeded on.
    raw_ratio : dict of str to float
        Raw length / optimum by scene name, for every scene of ``ok``.

    Returns
    -------
    dict
        ``raw_random_p95`` (every random group), ``raw_u_trap_median``,
        ``raw_u_trap_max`` and ``raw_max`` (NaN where no scene counts).

    """
    random_names = [s.name for s in ok if s.group in scene_set.ALL_RANDOM_GROUPS]
    traps = stats(raw_ratio[s.name] for s in ok if s.group == scene_set.U_TRAP_GROUP)
    return {'raw_random_p95': stats(raw_ratio[n] for n in random_names)['p95'],
            'raw_u_trap_median': traps['median'], 'raw_u_trap_max': traps['max'],
            'raw_max': stats(raw_ratio.values())['max']}


def verdict(key: str, value: float,
            targets: Optional[Dict[str, Tuple[str, float]]] = None) -> Optional[bool]:
    """
    Return whether ``value`` meets the target ``key`` (None when it is NaN).

    ``targets`` is the table of comparisons (``'>='``, ``'<='`` or ``'<'``) and bounds,
    :data:`TARGETS` (issue 8) by default; :mod:`maps` passes those of issue 10.
    """
    op, bound = (TARGETS if targets is None else targets)[key]
    if value is None or (isinstance(value, float) and np.isnan(value)):
        return None
    if op == '<':
        return bool(value < bound)
    return bool(value >= bound - 1e-12) if op == '>=' else bool(value <= bound + 1e-12)


def verdict_text(ok: Optional[bool]) -> str:
    """Return ``met``, ``NOT met`` or ``-`` (not measured)."""
    return '-' if ok is None else ('met' if ok else 'NOT met')


def _same(a: PlanResult, b: PlanResult) -> bool:
    return a.status == b.status and np.array_equal(a.raw_path, b.raw_path)


def time_plans(scenes: Sequence[BenchScene], repeats: int = 3, slow: float = SLOW_RUN,
               label: str = 'timed plans') -> Dict[str, Dict[str, Any]]:
    """
    Plan every scene with both methods, ``repeats`` times interleaved, and keep the fastest.

    Parameters
    ----------
    scenes : sequence of BenchScene
        Scenes to plan (solvable or not).
    repeats : int
        Runs per scene and method; the minimum time is kept.
    slow : float
        A method whose run took longer than this (s) is not run again for that scene.
    label : str
        Progress label.

    Returns
    -------
    dict of str to dict
        Per scene name: ``improved`` and ``classic`` (the first run's
        :class:`~apf_dwa_planner.core.PlanResult`), ``improved_s`` and ``classic_s`` (the
        minimum wall time in s), ``consistent`` (every run gave the same status and raw path).

    """
    out: Dict[str, Dict[str, Any]] = {}
    progress = Progress(label, len(scenes))
    for bs in scenes:
        config = bs.config()
        first: Dict[str, PlanResult] = {}
        best = {'improved': float('inf'), 'classic': float('inf')}
        consistent = True
        for _ in range(max(1, repeats)):
            for method in ('improved', 'classic'):
                if method in first and best[method] > slow:
                    continue
                t0 = time.perf_counter()
                result = plan(bs.scene.start, bs.scene.goal, bs.scene.obstacles, config,
                              method=method)
                best[method] = min(best[method], time.perf_counter() - t0)
                if method not in first:
                    first[method] = result
                elif not _same(first[method], result):
                    consistent = False
        out[bs.name] = {'improved': first['improved'], 'classic': first['classic'],
                        'improved_s': best['improved'], 'classic_s': best['classic'],
                        'consistent': consistent}
        progress.step()
    return out


def evaluate(scenes: Sequence[BenchScene], timing: Dict[str, Dict[str, Any]],
             rows: Sequence[Dict[str, Any]]) -> Dict[str, Any]:
    """
    Compute every figure of the targets from the timed plans and the shortening rows.

    Parameters
    ----------
    scenes : sequence of BenchScene
        The whole scene set.
    timing : dict
        Result of :func:`time_plans` for (at least) these scenes.
    rows : sequence of dict
        Rows of :func:`shortening.shorten_all` for the successful improved plans.

    Returns
    -------
    dict
        The figures (keys of :data:`TARGETS` and more), per-group rows, lists of the scenes
        behind failed targets, and ``targets``: rows ``(label, value, target, verdict)``.

    """
    solv = scene_set.solvable(scenes)
    unsolv = [s for s in scenes if not s.solvable]
    imp = {s.name: timing[s.name]['improved'] for s in scenes}
    ok = [s for s in solv if imp[s.name].success]
    failures = [(s.name, imp[s.name].status.value, imp[s.name].message) for s in solv
                if not imp[s.name].success]
    raw_ratio = {s.name: imp[s.name].raw_length / s.optimum for s in ok}
    by_row = {r['name']: r for r in rows}
    modes = [m for m in ('paper', 'farthest', 'optimal', 'taut')
             if rows and f'len_{m}' in rows[0]]
    short_ratio = {m: {r['name']: r[f'len_{m}'] / r['optimum'] for r in rows} for m in modes}
    res: Dict[str, Any] = {'solvable': len(solv), 'unsolvable': len(unsolv),
                           'succeeded': len(ok), 'failures': failures}
    res['success'] = len(ok) / len(solv) if solv else float('nan')

    # Unsolvable scenes: typed failure, time to it.
    statuses = Counter(imp[s.name].status.value for s in unsolv)
    fail_ms = {s.name: 1e3 * timing[s.name]['improved_s'] for s in unsolv}
    res['unsolvable_statuses'] = dict(statuses)
    res['unsolvable_success'] = [s.name for s in unsolv if imp[s.name].success]
    res['unsolvable_typed'] = len(unsolv) - len(res['unsolvable_success'])
    st = stats(fail_ms.values())
    res['unsolvable_median_ms'], res['unsolvable_max_ms'] = st['median'], st['max']
    res['unsolvable_rows'] = [[s.name, imp[s.name].status.value, fmt(fail_ms[s.name], 1),
                               imp[s.name].iterations, imp[s.name].message[:70]]
                              for s in unsolv]

    # Raw and shortened length against the optimum.
    res.update(raw_figures(ok, raw_ratio))
    res['raw_worst'] = max(raw_ratio, key=raw_ratio.get) if raw_ratio else ''
    res['u_trap_missing'] = sum(1 for s in solv if s.group == scene_set.U_TRAP_GROUP
                                and not imp[s.name].success)
    for m in modes:
        st = stats(short_ratio[m].values())
        res[f'{m}_median'], res[f'{m}_p95'], res[f'{m}_max'] = st['median'], st['p95'], st['max']
        res[f'{m}_worst'] = (max(short_ratio[m], key=short_ratio[m].get)
                             if short_ratio[m] else '')

    # Planning time.
    t_ms = {s.name: 1e3 * timing[s.name]['improved_s'] for s in solv}
    st = stats(t_ms.values())
    res['time_median_ms'], res['time_p95_ms'], res['time_max_ms'] = (
        st['median'], st['p95'], st['max'])
    res['time_worst'] = max(t_ms, key=t_ms.get) if t_ms else ''
    both = [s for s in ok if timing[s.name]['classic'].success]
    ratios = [timing[s.name]['improved_s'] / timing[s.name]['classic_s'] for s in both]
    st = stats(ratios)
    res['both_succeed'] = len(both)
    res['ratio_median'], res['ratio_p95'] = st['median'], st['p95']
    res['ratio_of_sums'] = (sum(timing[s.name]['improved_s'] for s in both)
                            / sum(timing[s.name]['classic_s'] for s in both)
                            if both else float('nan'))

    # Escapes.
    counts = [len(imp[s.name].escapes) for s in ok]
    steps = [(s.name, e.end_index - e.start_index) for s in ok for e in imp[s.name].escapes]
    micro = [(n, k) for n, k in steps if k < metrics.MICRO_STEPS]
    res['escapes_total'] = len(steps)
    res['escapes_mean'] = stats(counts)['mean']
    res['escapes_max'] = max(counts) if counts else 0
    res['escapes_max_scene'] = (max(ok, key=lambda s: len(imp[s.name].escapes)).name
                                if ok else '')
    res['micro'] = len(micro)
    res['micro_share'] = len(micro) / len(steps) if steps else 0.0
    res['micro_scenes'] = sorted({n for n, _ in micro})
    res['fallback_scenes'] = sorted({s.name for s in ok for e in imp[s.name].escapes
                                     if getattr(e, 'fallback', False)})
    res['escape_steps'] = stats(k for _, k in steps)

    # Overshoot, local minima near the goal, clearance.
    over, marked, clearance, taut_clear = [], [], {}, {}
    for s in ok:
        r = imp[s.name]
        config = s.config()
        retreat, index = metrics.overshoot(r.raw_path, s.scene.goal, config.goal_tolerance)
        if retreat > 0.0:
            over.append((s.name, retreat, index))
        k = metrics.approach_index(r.raw_path, s.scene.goal)
        late = [e for e in r.escapes if k >= 0 and e.start_index >= k]
        if late:
            marked.append((s.name, min(math.dist(e.point, s.scene.goal) for e in late)))
        clearance[s.name] = metrics.min_clearance(r.raw_path, s.scene.obstacles)
        row = by_row.get(s.name)
        if row is not None and 'path_taut' in row:
            taut_clear[s.name] = metrics.min_clearance(row['path_taut'], s.scene.obstacles)
    res['overshoot'] = sorted(over, key=lambda o: -o[1])
    res['overshoot_scenes'] = len(over)
    res['minima_near_goal'] = sorted(marked, key=lambda o: o[1])
    margin = {s.name: s.config().safety_margin for s in ok}
    res['clearance_min'] = min(clearance.values()) if clearance else float('nan')
    res['collisions'] = sorted(n for n, c in clearance.items() if c < -1e-9)
    res['margin_violations'] = sorted(n for n, c in clearance.items()
                                      if c < margin[n] - 1e-6)
    res['taut_clearance_min'] = min(taut_clear.values()) if taut_clear else float('nan')
    res['taut_collisions'] = sorted(n for n, c in taut_clear.items() if c < -1e-9)
    res['inconsistent'] = sorted(s.name for s in scenes if not timing[s.name]['consistent'])

    # Per group.
    groups = scene_set.by_group(scenes)
    res['groups'] = []
    for name, members in groups.items():
        good = [s for s in members if imp[s.name].success]
        raw = stats(raw_ratio[s.name] for s in good if s.solvable)
        paper = stats(short_ratio['paper'][s.name] for s in good
                      if 'paper' in short_ratio and s.name in short_ratio['paper'])
        tm = stats(1e3 * timing[s.name]['improved_s'] for s in members)
        res['groups'].append({
            'group': name, 'scenes': len(members), 'success': len(good) / len(members),
            'raw': raw, 'paper': paper, 'time_ms': tm,
            'escapes_mean': stats(len(imp[s.name].escapes) for s in good)['mean'],
        })
    traps = [s for s in ok if s.group == scene_set.U_TRAP_GROUP]
    res['u_trap_rows'] = _u_trap_rows(traps, raw_ratio, short_ratio.get('paper', {}),
                                      timing)
    res['targets'] = target_rows(res, modes)
    return res


def _u_trap_rows(traps: Sequence[BenchScene], raw_ratio: Dict[str, float],
                 paper_ratio: Dict[str, float], timing: Dict[str, Dict[str, Any]]
                 ) -> List[List[Any]]:
    """Return rows per U-trap size and start side: raw and paper / optimum max, time max."""
    keys: Dict[Tuple[str, str], List[BenchScene]] = {}
    for s in traps:
        parts = s.name.split('_')  # u_trap_<w>x<d>_<orientation>_<in|out>[_bounded]
        keys.setdefault((parts[2], parts[4]), []).append(s)
    rows = []
    for (size, side), members in keys.items():
        raw = [raw_ratio[s.name] for s in members]
        paper = [paper_ratio[s.name] for s in members if s.name in paper_ratio]
        tm = [1e3 * timing[s.name]['improved_s'] for s in members]
        rows.append([size, side, len(members), fmt(min(raw), 3), fmt(max(raw), 3),
                     fmt(max(paper), 3) if paper else '-', fmt(max(tm), 2)])
    return rows


def target_rows(res: Dict[str, Any], modes: Sequence[str]) -> List[List[str]]:
    """Return the rows ``[figure, value, target, verdict]`` of the targets table."""
    rows: List[List[str]] = []

    def add(label: str, key: Optional[str], value: str, target: str,
            ok: Optional[bool] = None) -> None:
        if key is not None:
            ok = verdict(key, res.get(key, float('nan')))
        rows.append([label, value, target, verdict_text(ok) if ok is not None or key else
                     'info'])

    add('success on solvable scenes', 'success',
        f'{pct(res["success"], 1)} ({res["succeeded"]}/{res["solvable"]})', '100 %')
    n_un = res['unsolvable']
    add('unsolvable: typed failure (not SUCCESS)', None,
        f'{res["unsolvable_typed"]}/{n_un}', 'all', res['unsolvable_typed'] == n_un
        if n_un else None)
    add('unsolvable: max time to failure', 'unsolvable_max_ms',
        f'{fmt(res["unsolvable_max_ms"], 1)} ms (median {fmt(res["unsolvable_median_ms"], 1)})',
        '<= 100 ms')
    add('raw / optimum, p95 on random scenes', 'raw_random_p95',
        fmt(res['raw_random_p95']), '<= 1.6')
    add('raw / optimum, max on U traps', 'raw_u_trap_max',
        f'{fmt(res["raw_u_trap_max"])} (median {fmt(res["raw_u_trap_median"])})', '<= 2.0')
    add('raw / optimum, max anywhere', 'raw_max',
        f'{fmt(res["raw_max"])} ({res["raw_worst"]})', '<= 3.0')
    bounds = {'paper': ('1.03', '1.25', '1.6'), 'optimal': ('1.01', '1.10', '1.3'),
              'taut': ('1.005', '1.03', None)}
    for mode in ('paper', 'optimal', 'taut'):
        if mode not in modes:
            rows.append([f'{mode} / optimum', 'not measured', '', '-'])
            continue
        for stat, bound in zip(('median', 'p95', 'max'), bounds[mode]):
            key = f'{mode}_{stat}'
            value = fmt(res[key], 4) + (f' ({res[f"{mode}_worst"]})' if stat == 'max' else '')
            if bound is None:
                add(f'{mode} / optimum, {stat}', None, value, '-', None)
            else:
                add(f'{mode} / optimum, {stat}', key, value, f'<= {bound}')
    for stat, bound in (('median', '1'), ('p95', '5'), ('max', '50')):
        key = f'time_{stat}_ms'
        value = fmt(res[key], 3) + ' ms' + (f' ({res["time_worst"]})' if stat == 'max' else '')
        add(f'planning time improved + paper, {stat}', key, value, f'<= {bound} ms')
    add('improved / classic time where both succeed, median', 'ratio_median',
        f'{fmt(res["ratio_median"], 2)}x (p95 {fmt(res["ratio_p95"], 2)}x, ratio of sums '
        f'{fmt(res["ratio_of_sums"], 2)}x, {res["both_succeed"]} scenes)', '<= 1.2x')
    add('escapes per solved scene', None,
        f'mean {fmt(res["escapes_mean"], 2)}, max {res["escapes_max"]} '
        f'({res["escapes_max_scene"]})', 'one per well', None)
    add('micro-escapes (< 3 steps) among escapes', 'micro_share',
        f'{pct(res["micro_share"], 1)} ({res["micro"]}/{res["escapes_total"]})', 'none')
    add('scenes whose raw path overshoots the goal', 'overshoot_scenes',
        f'{res["overshoot_scenes"]}' + (f' (worst {res["overshoot"][0][0]}, '
                                        f'{res["overshoot"][0][1]:.2f} m)'
                                        if res['overshoot'] else ''), 'none')
    return rows


def run(scenes: Optional[Sequence[BenchScene]] = None, quick: bool = False,
        out: Optional[Path] = None, timing: Optional[Dict[str, Dict[str, Any]]] = None,
        rows: Optional[List[Dict[str, Any]]] = None, repeats: int = 3,
        seed: int = 0) -> Dict[str, Any]:
    """
    Measure the targets of issue 8, print them and the tables behind them.

    Parameters
    ----------
    scenes : sequence of BenchScene, optional
        The scene set (built when omitted).
    quick : bool
        20 random scenes per group instead of 200 when the set is built here.
    out : Path, optional
        Output folder (for symmetry with the other parts; nothing is written).
    timing : dict, optional
        Result of :func:`time_plans`, computed here when omitted.
    rows : list of dict, optional
        Rows of :func:`shortening.shorten_all`, computed here when omitted.
    repeats : int
        Runs per plan when ``timing`` is computed here.
    seed : int
        Base seed of the scene set.

    Returns
    -------
    dict
        See :func:`evaluate`.

    """
    out_dir(out)
    scenes = scene_set.scenes_or_build(scenes, quick, seed)
    if timing is None:
        timing = time_plans(scenes, repeats)
    if rows is None:
        improved = {n: t['improved'] for n, t in timing.items()}
        rows = shortening.shorten_all(scene_set.solvable(scenes), improved)
    res = evaluate(scenes, timing, rows)
    print(f'\ntargets: {res["solvable"]} solvable and {res["unsolvable"]} unsolvable scenes')
    print(table(['group', 'scenes', 'success', 'raw/opt median', 'p95', 'max',
                 'paper/opt median', 'p95', 'max', 'ms median', 'p95', 'max', 'escapes'],
                [[g['group'], g['scenes'], pct(g['success'], 1), fmt(g['raw']['median']),
                  fmt(g['raw']['p95']), fmt(g['raw']['max']), fmt(g['paper']['median']),
                  fmt(g['paper']['p95']), fmt(g['paper']['max']),
                  fmt(g['time_ms']['median'], 2), fmt(g['time_ms']['p95'], 2),
                  fmt(g['time_ms']['max'], 2), fmt(g['escapes_mean'], 2)]
                 for g in res['groups']]))
    if res['u_trap_rows']:
        print('\nU traps per size and start (min and max over orientations and bounds)')
        print(table(['size', 'start', 'scenes', 'raw/opt min', 'raw/opt max',
                     'paper/opt max', 'ms max'], res['u_trap_rows']))
    if res['unsolvable_rows']:
        print('\nunsolvable scenes (status, time to failure as min of the runs)')
        print(table(['scene', 'status', 'ms', 'iterations', 'message'],
                    res['unsolvable_rows']))
    if res['failures']:
        print(f'\nimproved failed on {len(res["failures"])} solvable scenes:')
        for name, status, message in res['failures'][:20]:
            print(f'  {name}: {status}: {message}')
    if res['unsolvable_success']:
        print('unsolvable scenes reported SUCCESS (the path must cross an obstacle): '
              + ', '.join(res['unsolvable_success']))
    if res['overshoot']:
        print('\novershoot past the goal (m of retreat, see bench/metrics.py; raw index): '
              + ', '.join(f'{n} {b:.2f} @{i}' for n, b, i in res['overshoot'][:15]))
    if res['minima_near_goal']:
        print('local minima near the goal (m from it): ' + ', '.join(
            f'{n} {b:.2f} m' for n, b in res['minima_near_goal'][:15]))
    if res['micro_scenes']:
        print(f'micro-escapes in {len(res["micro_scenes"])} scenes: '
              + ', '.join(res['micro_scenes'][:15]))
    if res['fallback_scenes']:
        print(f'escapes in the Bug2 fallback in {len(res["fallback_scenes"])} scenes: '
              + ', '.join(res['fallback_scenes'][:15]))
    print(f'raw path clearance: min {fmt(res["clearance_min"], 4)} m; below safety_margin in '
          f'{len(res["margin_violations"])} scenes, entering an obstacle in '
          f'{len(res["collisions"])}; taut paths: min {fmt(res["taut_clearance_min"], 4)} m, '
          f'entering an obstacle in {len(res["taut_collisions"])}')
    for label, names in (('collisions', res['collisions']),
                         ('below the margin', res['margin_violations']),
                         ('taut collisions', res['taut_collisions']),
                         ('repeated plans disagree', res['inconsistent'])):
        if names:
            print(f'  {label}: {", ".join(names[:15])}' + (' ...' if len(names) > 15 else ''))
    print('\ntargets of issue 8')
    print(table(['figure', 'value', 'target', 'verdict'], res['targets']))
    return res


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line entry: ``python bench/targets.py [--quick] [--scenes N]``."""
    return scene_set.run_main(__doc__, run, argv)


if __name__ == '__main__':
    raise SystemExit(main())
