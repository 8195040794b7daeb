"""
The escapes side by side, what the score G decides in each, and the targets of issue 14.

``python bench/escapes.py`` (also part of ``make bench``). On the scene set of
:mod:`scene_set` (traps, random scenes with r = 0.5 and with r from 0.2 to 1.0, bounded and
unbounded, the U traps) every solvable scene is planned
with each escape (``escape: paper``, the paper's Section III.B; ``boundary``, the default
among circles; ``navigation``, the map escape run on a grid of the circles) and with classic
APF, all with the default shortening. One row per method: success (all scenes and by
family), raw length / exact optimum and shortened length / optimum (median, p95, max over
the scenes the method solved), planning time (median, p95; minimum of ``--repeats`` runs)
and the time as a ratio of classic APF's on the scenes both solve.

Then the score: every plan is made again with G changed (beta fixed at 2.5 instead of the
fuzzy table of eq. 4, beta = 0 so that only the heading counts, and, for the boundary
escape, the side chosen without G: always left) and the table gives how many raw paths
changed, how many plans changed their status, and the mean and largest ratio of the changed
raw lengths. The changes are made by swapping the score's functions in this process for the
run (the planner has no switch for them: they are experiments, not settings).

Last, the targets of issue 14 on the same scenes, with the default settings (escape
``auto``, shortening ``taut``): taut / optimum median <= 1.003, p95 <= 1.05, max <= 1.3;
planning time median <= 1.5 ms and p95 <= 6 ms; taut costs at most 0.5 ms more than the
paper's pass at the median (per scene, both timed as the minimum of 3 runs); shortened /
optimum on the U traps <= 1.3 for every mode but the paper's pass. Times are from this run
only; compare ratios.
"""

from __future__ import annotations

import contextlib
import time
from typing import Any, Dict, Iterator, Optional, Sequence

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlanResult
import apf_dwa_planner.core.boundary as boundary
import apf_dwa_planner.core.escape as escape
from common import fmt
from common import out_dir
from common import Progress
from common import stats
from common import table
import numpy as np
import scene_set
from scene_set import BenchScene
import targets

METHODS = (('paper', 'improved', 'paper'), ('boundary', 'improved', 'boundary'),
           ('navigation', 'improved', 'navigation'), ('classic', 'classic', 'auto'))
"""Rows of the table: (label, method, escape)."""

FAMILIES = (('traps', ('traps', 'builtin', 'paper')),
            ('random r0.5', ('random_r0.5', 'random_r0.5_unbounded')),
            ('random r0.2-1.0', ('random_r0.2-1.0', 'random_r0.2-1.0_unbounded')),
            ('U traps', ('u_trap',)))
"""Scene families of the success columns: (label, groups)."""

SLOW_RUN = 0.1
"""A plan slower than this (s) is not repeated."""


def _timed(bs: BenchScene, method: str, escape_mode: str, repeats: int,
           **changes: Any) -> Dict[str, Any]:
    config = bs.config(escape=escape_mode, **changes)
    first: Optional[PlanResult] = None
    best = float('inf')
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        result = plan(bs.scene.start, bs.scene.goal, bs.scene.obstacles, config, method=method)
        best = min(best, time.perf_counter() - t0)
        first = first or result
        if best > SLOW_RUN:
            break
    assert first is not None
    return {'result': first, 'time_s': best}


def escape_table(scenes: Sequence[BenchScene], repeats: int = 3) -> Dict[str, Any]:
    """
    Plan every solvable scene with every method of :data:`METHODS`; the table's figures.

    Returns
    -------
    dict
        ``rows`` (for :func:`common.table`), ``headers`` and ``plans`` (label to scene name
        to ``{'result', 'time_s'}``).

    """
    solvable = [bs for bs in scenes if bs.solvable]
    plans: Dict[str, Dict[str, Dict[str, Any]]] = {label: {} for label, _, _ in METHODS}
    progress = Progress('escapes', len(solvable))
    for bs in solvable:
        for label, method, escape_mode in METHODS:
            plans[label][bs.name] = _timed(bs, method, escape_mode, repeats)
        progress.step()
    rows = []
    classic = plans['classic']
    for label, _, _ in METHODS:
        mine = plans[label]
        ok = [bs for bs in solvable if mine[bs.name]['result'].success]
        raw = stats(mine[bs.name]['result'].raw_length / bs.optimum for bs in ok)
        short = stats(mine[bs.name]['result'].optimized_length / bs.optimum for bs in ok)
        times = stats(1e3 * mine[bs.name]['time_s'] for bs in solvable)
        both = [bs for bs in ok if classic[bs.name]['result'].success]
        ratio = stats(mine[bs.name]['time_s'] / classic[bs.name]['time_s'] for bs in both)
        families = []
        for _, groups in FAMILIES:
            members = [bs for bs in solvable if bs.group in groups]
            good = [bs for bs in members if mine[bs.name]['result'].success]
            families.append(f'{len(good)}/{len(members)}')
        rows.append([label, f'{len(ok)}/{len(solvable)}', *families,
                     f'{fmt(raw["median"])} / {fmt(raw["p95"])} / {fmt(raw["max"])}',
                     f'{fmt(short["median"], 4)} / {fmt(short["p95"])} / {fmt(short["max"])}',
                     f'{fmt(times["median"], 2)} / {fmt(times["p95"], 2)}',
                     fmt(ratio['median'], 2)])
    headers = ['escape', 'solved', *[name for name, _ in FAMILIES],
               'raw/opt med/p95/max', 'short/opt med/p95/max', 'ms med/p95',
               'time / classic']
    return {'rows': rows, 'headers': headers, 'plans': plans}


@contextlib.contextmanager
def _beta(value: float) -> Iterator[None]:
    """Replace the fuzzy beta of eq. (4) by a constant for the duration."""
    original = escape.fuzzy_beta
    escape.fuzzy_beta = lambda heading: np.full(np.shape(heading), value)  # type: ignore
    try:
        yield
    finally:
        escape.fuzzy_beta = original


@contextlib.contextmanager
def _always_left() -> Iterator[None]:
    """Make the boundary escape turn left at every hit point, G unused."""
    original = boundary.turning_side
    boundary.turning_side = lambda *args, **kwargs: (1, 0)  # type: ignore
    try:
        yield
    finally:
        boundary.turning_side = original


VARIANTS: Sequence[Any] = (('beta fixed at 2.5', lambda: _beta(2.5)),
                           ('beta = 0 (heading only)', lambda: _beta(0.0)),
                           ('always left, no G', _always_left))
"""The changes of the score: (label, context manager factory)."""


def score_table(scenes: Sequence[BenchScene], plans: Dict[str, Dict[str, Dict[str, Any]]]
                ) -> Dict[str, Any]:
    """Plan again with the score changed; per escape and change, what changed."""
    solvable = [bs for bs in scenes if bs.solvable]
    rows = []
    for label, method, escape_mode in METHODS[:3]:
        for name, variant in VARIANTS:
            if name.startswith('always left') and escape_mode != 'boundary':
                continue
            changed, status, ratios = 0, 0, []
            with variant():
                for bs in solvable:
                    reference = plans[label][bs.name]['result']
                    config = bs.config(escape=escape_mode)
                    other = plan(bs.scene.start, bs.scene.goal, bs.scene.obstacles, config)
                    if other.status is not reference.status:
                        status += 1
                    elif not np.array_equal(other.raw_path, reference.raw_path):
                        changed += 1
                        if reference.success:
                            ratios.append(other.raw_length / reference.raw_length)
            st = stats(ratios)
            rows.append([label, name, f'{changed}/{len(solvable)}', str(status),
                         fmt(st['mean'], 4), fmt(st['min'], 3), fmt(st['max'], 3)])
    headers = ['escape', 'score changed to', 'raw paths changed', 'status changed',
               'changed raw length ratio mean', 'min', 'max']
    return {'rows': rows, 'headers': headers}


ISSUE_14: Dict[str, Any] = {
    'taut_median': ('<=', 1.003), 'taut_p95': ('<=', 1.05), 'taut_max': ('<=', 1.3),
    'time_median_ms': ('<=', 1.5), 'time_p95_ms': ('<=', 6.0),
    'taut_extra_ms': ('<=', 0.5), 'u_trap_max': ('<=', 1.3),
}
"""The targets of issue 14 on the circle scenes: key to (comparison, bound)."""


def issue_14_targets(scenes: Sequence[BenchScene],
                     plans: Dict[str, Dict[str, Dict[str, Any]]]) -> Dict[str, Any]:
    """Measure the targets of :data:`ISSUE_14` from the default plans and the U traps."""
    solvable = [bs for bs in scenes if bs.solvable]
    default = {bs.name: _timed(bs, 'improved', 'auto', 3) for bs in solvable}
    greedy = {bs.name: _timed(bs, 'improved', 'auto', 3, shortening='paper')
              for bs in solvable}
    extra = stats(1e3 * (default[bs.name]['time_s'] - greedy[bs.name]['time_s'])
                  for bs in solvable)
    ok = [bs for bs in solvable if default[bs.name]['result'].success]
    taut = stats(default[bs.name]['result'].optimized_length / bs.optimum for bs in ok)
    times = stats(1e3 * default[bs.name]['time_s'] for bs in solvable)
    traps = [bs for bs in ok if bs.group == scene_set.U_TRAP_GROUP]
    worst = 0.0
    for mode in ('farthest', 'optimal', 'taut'):
        for bs in traps:
            result = plan(bs.scene.start, bs.scene.goal, bs.scene.obstacles,
                          bs.config(shortening=mode))
            if result.success:
                worst = max(worst, result.optimized_length / bs.optimum)
    values = {'taut_median': taut['median'], 'taut_p95': taut['p95'], 'taut_max': taut['max'],
              'time_median_ms': times['median'], 'time_p95_ms': times['p95'],
              'taut_extra_ms': extra['median'], 'u_trap_max': worst}
    labels = {'taut_median': 'taut / optimum: median', 'taut_p95': 'taut / optimum: p95',
              'taut_max': 'taut / optimum: max',
              'time_median_ms': 'planning time (defaults): median, ms',
              'time_p95_ms': 'planning time (defaults): p95, ms',
              'taut_extra_ms': 'taut minus paper shortening, per scene: median, ms',
              'u_trap_max': 'U traps, shortened / optimum (farthest, optimal, taut): max'}
    rows = []
    for key, (op, bound) in ISSUE_14.items():
        value = values[key]
        met = value <= bound if op == '<=' else value >= bound
        digits = 4 if key in ('taut_median', 'taut_p95', 'taut_max') else 2
        rows.append([labels[key], fmt(value, digits), f'{op} {bound:g}',
                     targets.verdict_text(bool(met))])
    return {'values': values, 'rows': rows, 'solved': len(ok), 'solvable': len(solvable)}


def run(scenes: Optional[Sequence[BenchScene]] = None, quick: bool = False,
        out: Optional[Any] = None, repeats: int = 3, seed: int = 0) -> Dict[str, Any]:
    """Measure and print the escape table, the score table and the targets of issue 14."""
    out_dir(out)
    scenes = scene_set.scenes_or_build(scenes, quick, seed)
    escapes = escape_table(scenes, repeats)
    print('\nthe escapes on the same scenes (default shortening; times: min of '
          f'{repeats} runs)')
    print(table(escapes['headers'], escapes['rows']))
    score = score_table(scenes, escapes['plans'])
    print('\nwhat the score G decides: every plan again with G changed')
    print(table(score['headers'], score['rows']))
    goals = issue_14_targets(scenes, escapes['plans'])
    print(f'\ntargets of issue 14 ({goals["solved"]} of {goals["solvable"]} solvable scenes '
          f'solved with the defaults)')
    print(table(['figure', 'value', 'target', 'verdict'], goals['rows']))
    return {'escapes': {'headers': escapes['headers'], 'rows': escapes['rows']},
            'score': score, 'targets': goals}


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line entry: ``python bench/escapes.py [--quick] [--scenes N]``."""
    return scene_set.run_main(__doc__, run, argv)


if __name__ == '__main__':
    raise SystemExit(main())
