"""
Whether ``timeout`` holds: plans over a sweep of budgets from 1 ms to 1 s (issue 14).

``python bench/timeouts.py [--quick]`` (also part of ``make bench``). Every plan of the sweep
must return within ``timeout + max(2 ms, 5 %)``, whatever it returns (a success in time, or
``TIMEOUT``). The sweep plans a sample of the circle scenes of :mod:`scene_set` (every
tenth solvable scene, the U traps of one orientation, every unsolvable scene), pairs on maps
of :mod:`map_set` prepared once (``PreparedMap``), and the same maps given unprepared (an
``OccupancyMap``, so that the distance transform runs under the deadline too), each with
every budget of :data:`BUDGETS` and the default settings otherwise. Printed: plans, share
within the limit, the worst overrun past the limit, and the statuses, per kind.

This machine is shared and its scheduler may hold a process back for milliseconds: an
overrun of a few ms in a loaded run is the machine's; the worst overruns are listed with
the scene, so that a systematic one (a phase that does not look at the clock) shows.
"""

from __future__ import annotations

import argparse
from collections import Counter
import time
from typing import Any, Dict, List, Optional, Sequence

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.grid import PreparedMap
from common import add_common_arguments
from common import fmt
from common import pct
from common import random_count
from common import table
import map_set
import scene_set

BUDGETS = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0)
"""The ``timeout`` values of the sweep, in s."""


def limit(budget: float) -> float:
    """Return the latest acceptable return time in s of a plan with ``timeout = budget``."""
    return budget + max(0.002, 0.05 * budget)


def _sweep(kind: str, name: str, call: Any, out: Dict[str, List[Any]]) -> None:
    for budget in BUDGETS:
        t0 = time.perf_counter()
        result = call(budget)
        elapsed = time.perf_counter() - t0
        out.setdefault(kind, []).append((elapsed - limit(budget), name, budget,
                                         result.status.value))


def run(quick: bool = False, seed: int = 0, n_random: int = 200,
        scenes: Optional[Sequence[Any]] = None,
        specs: Optional[Sequence[Any]] = None) -> Dict[str, Any]:
    """Run the sweep; return, per kind, the plans, the share in time and the worst overruns."""
    if scenes is None:
        scenes = scene_set.build(n_random=n_random, seed=seed, verbose=False,
                                 u_traps=[t for t in scene_set.U_TRAPS if t[2] == 0])
    solvable = [bs for bs in scenes if bs.solvable]
    sample = solvable[::10] + [bs for bs in scenes if not bs.solvable]
    found: Dict[str, List[Any]] = {}
    for bs in sample:
        _sweep('circles', bs.name, lambda b, bs=bs: plan(
            bs.scene.start, bs.scene.goal, bs.scene.obstacles, bs.config(timeout=b)), found)
    if specs is None:
        specs = map_set.specs(quick=True) if quick else map_set.specs()[::3]
    for spec in specs:
        drawn = map_set.draw_map(spec)
        prepared = PreparedMap(drawn.occupancy)
        pairs = map_set.draw_pairs(drawn, seed)
        for kind, start, goal in pairs[::5] if not quick else pairs[:2]:
            _sweep('maps, prepared', f'{spec.name}/{kind}', lambda b, s=start, g=goal: plan(
                s, g, (), PlannerConfig(timeout=b), grid=prepared), found)
        kind, start, goal = pairs[0]
        _sweep('maps, unprepared', spec.name, lambda b, s=start, g=goal: plan(
            s, g, (), PlannerConfig(timeout=b), grid=drawn.occupancy), found)
    rows, worst = [], []
    for kind, records in found.items():
        within = sum(1 for over, *_ in records if over <= 0.0)
        statuses = Counter(status for *_, status in records)
        overrun = max(over for over, *_ in records)
        rows.append([kind, len(records), pct(within / len(records), 1),
                     fmt(1e3 * overrun, 2) if overrun > 0.0 else 'none',
                     ', '.join(f'{s} {n}' for s, n in sorted(statuses.items()))])
        worst += [(over, kind, name, budget, status)
                  for over, name, budget, status in records if over > 0.0]
    worst.sort(reverse=True)
    return {'rows': rows, 'worst': worst[:10],
            'within': sum(1 for r in found.values() for over, *_ in r if over <= 0.0),
            'plans': sum(len(r) for r in found.values())}


def print_report(res: Dict[str, Any]) -> None:
    """Print the table and the worst overruns."""
    print(f'\ntimeout holds: plans that returned within timeout + max(2 ms, 5 %), budgets '
          f'{BUDGETS[0] * 1e3:g} ms to {BUDGETS[-1]:g} s')
    print(table(['plans on', 'plans', 'within', 'worst overrun, ms', 'statuses'], res['rows']))
    if res['worst']:
        print('worst overruns: ' + '; '.join(
            f'{kind} {name} at {budget * 1e3:g} ms: +{over * 1e3:.1f} ms ({status})'
            for over, kind, name, budget, status in res['worst'][:6]))


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line entry."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    add_common_arguments(parser)
    args = parser.parse_args(argv)
    print_report(run(args.quick, args.seed, random_count(args)))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
