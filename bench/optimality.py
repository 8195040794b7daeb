"""
Optimality: shortened path length over the exact shortest path with the same clearance.

The optimum of every scene is computed by :mod:`apf_dwa_planner.tools.reference` (a tangent
visibility graph among the obstacles inflated by ``safety_margin``, inside the world bounds,
with Dijkstra). For every successful improved plan, each shortening mode's length is divided by
it; medians and p95 per group and mode are printed with the goals (the paper's pass within 5 %
of the optimum at the median, the best variant within 2 %).

A ratio slightly below 1 is possible and is not an error of the reference: the paper's test
accepts a segment when the circle misses the rectangle of half-width ``safety_margin`` around
it, which has square ends, so near the segment's endpoints a path may pass a little closer than
``safety_margin`` to an obstacle, while the reference keeps the full clearance everywhere.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core import SHORTENING_MODES
from common import fmt
from common import out_dir
from common import pct
from common import pyplot
from common import save
from common import stats
from common import table
import numpy as np
import scene_set
from scene_set import BenchScene
import shortening

GOALS: Dict[str, float] = {'paper': 1.05, 'best': 1.02}
"""Median length / optimum the issue asks for: the paper's pass and the best variant."""


def run(scenes: Optional[Sequence[BenchScene]] = None, quick: bool = False,
        out: Optional[Path] = None, improved: Optional[Dict[str, PlanResult]] = None,
        rows: Optional[List[Dict[str, Any]]] = None, seed: int = 0) -> Dict[str, Any]:
    """
    Run the optimality benchmark, print its tables and write its plot.

    Parameters
    ----------
    scenes, quick, out, seed
        As for :func:`shortening.run`.
    rows : list of dict, optional
        Rows of :func:`shortening.shorten_all` already computed (then ``improved`` is not
        needed).
    improved : dict of str to PlanResult, optional
        Improved plans already made, planned here when omitted and ``rows`` is too.

    Returns
    -------
    dict
        ``groups`` (per group and kind: statistics of length / optimum), ``best_mode``,
        ``paper_median``, ``best_median``, ``paper_ok``, ``best_ok``, ``below_one``,
        ``plots``.

    """
    folder = out_dir(out)
    scenes = scene_set.solvable(scene_set.scenes_or_build(scenes, quick, seed))
    print(f'optimality: {len(scenes)} scenes against the exact optimum', flush=True)
    if rows is None:
        improved = scene_set.plans_or_make(improved, scenes, 'improved', 'optimality improved')
        rows = shortening.shorten_all(scenes, improved)
    kinds = ['raw', *SHORTENING_MODES]

    def ratio(row: Dict[str, Any], kind: str) -> float:
        length = row['raw'] if kind == 'raw' else row[f'len_{kind}']
        return length / row['optimum']

    groups: Dict[str, Dict[str, Dict[str, float]]] = {}
    present = scene_set.by_group([s for s in scenes if s.name in {r['name'] for r in rows}])
    for group in list(present) + ['all']:
        members = [r for r in rows if group in ('all', r['group'])]
        groups[group] = {}
        for kind in kinds:
            values = [ratio(r, kind) for r in members]
            st = stats(values)
            st['within_5'] = float(np.mean([v <= 1.05 for v in values])) if values else np.nan
            st['within_2'] = float(np.mean([v <= 1.02 for v in values])) if values else np.nan
            groups[group][kind] = st
    print('\nlength / exact optimum (clearance = safety_margin), successful improved plans')
    print(table(['group', 'path', 'scenes', 'median', 'p95', 'max', 'min', '<= 1.05', '<= 1.02'],
                [[g, k, st['n'], fmt(st['median'], 4), fmt(st['p95'], 4), fmt(st['max'], 4),
                  fmt(st['min'], 4), pct(st['within_5'], 1), pct(st['within_2'], 1)]
                 for g, per_kind in groups.items() for k, st in per_kind.items()]))
    overall = groups['all']
    best_mode = min(SHORTENING_MODES, key=lambda m: overall[m]['median'])
    paper_median = overall['paper']['median']
    best_median = overall[best_mode]['median']
    paper_ok = bool(paper_median <= GOALS['paper'])
    best_ok = bool(best_median <= GOALS['best'])
    below = [(r['name'], m, ratio(r, m)) for r in rows for m in SHORTENING_MODES
             if ratio(r, m) < 1.0 - 1e-9]
    print(f'\ngoal: paper pass within 5 % at the median: {"met" if paper_ok else "NOT met"} '
          f'(median {fmt(paper_median, 4)})')
    print(f'goal: best variant ({best_mode}) within 2 % at the median: '
          f'{"met" if best_ok else "NOT met"} (median {fmt(best_median, 4)}, '
          f'p95 {fmt(overall[best_mode]["p95"], 4)})')
    if below:
        worst = min(below, key=lambda b: b[2])
        print(f'{len(below)} shortened paths are shorter than the optimum (square ends of the '
              f'rectangle test, see the module docstring); lowest {worst[2]:.4f} '
              f'({worst[0]}, {worst[1]})')

    written: List[str] = []
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    for kind in kinds:
        values = np.sort([ratio(r, kind) for r in rows])
        if len(values):
            ax.plot(values, np.linspace(0, 1, len(values)), label=kind)
    ax.axvline(1.05, color='r', ls=':', lw=0.8)
    ax.axvline(1.02, color='g', ls=':', lw=0.8)
    ax.set_xlabel('path length / exact optimum')
    ax.set_ylabel('fraction of scenes')
    ax.set_xlim(0.98, min(1.6, max(1.1, overall['raw']['p95'] * 1.05)))
    ax.set_title('Optimality of the shortened paths (all scenes)')
    ax.legend(fontsize=8)
    save(fig, folder, 'optimality_cdf.png', written)
    return {'groups': groups, 'best_mode': best_mode, 'paper_median': paper_median,
            'best_median': best_median, 'paper_ok': paper_ok, 'best_ok': best_ok,
            'below_one': len(below), 'plots': written}


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line entry: ``python bench/optimality.py [--quick] [--out DIR]``."""
    return scene_set.run_main(__doc__, run, argv)


if __name__ == '__main__':
    raise SystemExit(main())
