"""
Worker of :mod:`compare`: plan a scene set given as plain data with whatever core is importable.

Run as ``python bench/compare_worker.py SCENES.json OUT.json [--repeats 3]`` with
``PYTHONPATH`` pointing at a tree that holds the ``apf_dwa_planner`` package to measure (an
extracted older revision, or the working tree). It imports only the standard library, numpy,
:mod:`metrics` (numpy only) and, at run time, ``apf_dwa_planner.core``'s ``plan`` and
``PlannerConfig`` (the API every revision shares), so it runs against old revisions that lack
the newer scene generators or shortening modes.

Per scene it records the improved plan with the ``paper`` shortening (status, raw and shortened
length, escapes, overshoot, wall time as the minimum of ``--repeats`` runs; a run slower than
0.1 s is not repeated), the classic plan (status, time), and for solvable scenes that the
improved plan solved, one plan each with ``optimal`` and, where the revision has it, ``taut``
shortening (status and shortened length); and a fingerprint of every path (:func:`digest`),
so that two revisions' paths can be compared point for point.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Sequence

import metrics
import numpy as np

SLOW_RUN = 0.1
"""A plan slower than this (s) is not repeated."""


def digest(path: Any) -> str:
    """Return a fingerprint of a path's coordinates (sha1 of its float64 bytes)."""
    data = np.ascontiguousarray(np.asarray(path, dtype=np.float64).reshape(-1, 2))
    return hashlib.sha1(data.tobytes()).hexdigest()[:20]


EXTRA_MODES = ('optimal', 'taut')
"""Shortening modes measured besides ``paper`` when the revision offers them."""


def _timed(plan: Callable[..., Any], scene: Dict[str, Any], config: Any, method: str,
           repeats: int) -> Any:
    """Plan ``repeats`` times (once when slow); return the first result and the least time."""
    first, best = None, float('inf')
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        result = plan(scene['start'], scene['goal'], scene['obstacles'], config, method=method)
        best = min(best, time.perf_counter() - t0)
        first = first if first is not None else result
        if best > SLOW_RUN:
            break
    return first, best


def run_scenes(scenes: Sequence[Dict[str, Any]], plan: Callable[..., Any],
               config_cls: Callable[..., Any], modes: Sequence[str], repeats: int = 3,
               log: Optional[Callable[[str], None]] = None) -> List[Dict[str, Any]]:
    """
    Plan every scene and return one record per scene.

    Parameters
    ----------
    scenes : sequence of dict
        ``name``, ``group``, ``solvable``, ``start``, ``goal``, ``obstacles`` (list of
        triples), ``world_bounds`` (list, empty for none) and ``parameters`` (dict).
    plan : callable
        The revision's ``plan(start, goal, obstacles, config, method=)``.
    config_cls : callable
        The revision's ``PlannerConfig``.
    modes : sequence of str
        Extra shortening modes to plan with (subset of :data:`EXTRA_MODES`).
    repeats : int
        Timed runs per plan.
    log : callable, optional
        Called with a progress line now and then.

    Returns
    -------
    list of dict
        Per scene: ``name``, ``status``, ``raw_length``, ``optimized_length`` (NaN on
        failure), ``iterations``, ``time_s``, ``escape_steps`` (list), ``fallback`` (escapes
        in a fallback), ``overshoot`` (m), ``classic_status``, ``classic_s``, ``short``
        (mode to shortened length or None) and ``short_status``.

    """
    records = []
    t_start = last = time.monotonic()
    for i, scene in enumerate(scenes):
        config = config_cls(world_bounds=tuple(scene['world_bounds']), shortening='paper',
                            **scene.get('parameters', {}))
        imp, t_imp = _timed(plan, scene, config, 'improved', repeats)
        cls, t_cls = _timed(plan, scene, config, 'classic', repeats)
        ok = imp.status.value == 'SUCCESS'
        beyond = (metrics.overshoot(np.asarray(imp.raw_path), scene['goal'],
                                    config.goal_tolerance)[0]
                  if ok else float('nan'))
        record = {
            'name': scene['name'], 'status': imp.status.value,
            'raw_length': float(imp.raw_length),
            'optimized_length': float(imp.optimized_length) if ok else float('nan'),
            'iterations': int(imp.iterations), 'time_s': t_imp,
            'escape_steps': [int(e.end_index - e.start_index) for e in imp.escapes],
            'fallback': sum(1 for e in imp.escapes if getattr(e, 'fallback', False)),
            'overshoot': beyond, 'classic_status': cls.status.value, 'classic_s': t_cls,
            'short': {}, 'short_status': {},
            'digest': {'raw': digest(imp.raw_path), 'paper': digest(imp.optimized_path),
                       'classic': digest(cls.raw_path)},
        }
        if ok and scene['solvable']:
            for mode in modes:
                other = config_cls(world_bounds=tuple(scene['world_bounds']), shortening=mode,
                                   **scene.get('parameters', {}))
                res = plan(scene['start'], scene['goal'], scene['obstacles'], other,
                           method='improved')
                good = res.status.value == 'SUCCESS'
                record['short'][mode] = float(res.optimized_length) if good else None
                record['short_status'][mode] = res.status.value
                record['digest'][mode] = digest(res.optimized_path)
        records.append(record)
        now = time.monotonic()
        if log is not None and (now - last >= 5.0 or i + 1 == len(scenes)):
            last = now
            log(f'{i + 1}/{len(scenes)} scenes ({now - t_start:.0f} s)')
    return records


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Read the scenes, plan them with the importable core, write the records."""
    parser = argparse.ArgumentParser(description='plan a scene set with the importable core')
    parser.add_argument('scenes', help='JSON file with the scenes')
    parser.add_argument('out', help='JSON file for the records')
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--label', default='', help='prefix of the progress lines')
    args = parser.parse_args(argv)
    from apf_dwa_planner import core  # the tree on PYTHONPATH, imported only now
    from apf_dwa_planner.core import plan
    from apf_dwa_planner.core import PlannerConfig
    with open(args.scenes, encoding='utf-8') as f:
        scenes = json.load(f)
    available = tuple(getattr(core, 'SHORTENING_MODES', ('paper', 'farthest', 'optimal')))
    modes = [m for m in EXTRA_MODES if m in available]

    def log(line: str) -> None:
        print(f'  {args.label}{line}', file=sys.stderr, flush=True)

    records = run_scenes(scenes, plan, PlannerConfig, modes, args.repeats, log)
    with open(args.out, 'w', encoding='utf-8') as f:
        json.dump({'core_file': core.__file__, 'modes': modes, 'records': records}, f)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
