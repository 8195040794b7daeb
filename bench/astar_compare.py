"""
pyastar2d beside the planner on the bench's maps (issue 16): query times and path lengths.

What a Python user would pick instead of this planner is ``pyastar2d`` (A* in C++ behind a
Python binding, on PyPI; an optional extra of the bench: ``make bench-astar`` installs it
from ``bench/requirements-astar.txt``). On the maps and pairs of :mod:`map_set` (the pairs the
grid reference finds reachable):

* **The grid pyastar2d gets** is the one the planner sees: a cell is free when its centre
  keeps ``safety_margin`` from every occupied cell's disc and from the map's edge, read off
  the planner's own :class:`~apf_dwa_planner.core.grid.PreparedMap` (the exact distance to
  the nearest occupied centre, less the disc radius). Free cells weigh 1, the others inf.
* **Its query** is ``pyastar2d.astar_path(weights, start, goal, allow_diagonal=True)`` as a
  user calls it (the call checks and copies the weights each time): an 8-connected path
  where every move costs 1.
* **The pull** (:func:`pull`) makes that path taut: from each kept cell, the farthest later
  cell of the path whose straight segment to it crosses free cells only (sampled every
  quarter cell, as :mod:`apf_dwa_planner.tools.grid_reference` does), the ends replaced by
  the pair's start and goal.
* **Our plan** is ``plan(start, goal, (), PlannerConfig(), grid=prepared)``, its shortened
  path.

Per pair the three run alternated, ``--repeats`` rounds in one process; each takes its
fastest round. Printed: the median times, the ratio ours / (pyastar2d + pull) of the
medians and the median of the per-pair ratios, and the lengths (ours / pulled pyastar2d,
both / the grid reference). Times come from this run only: quote the ratios.

Run ``python bench/astar_compare.py [--quick] [--repeats N]``; figures go to
``out/bench/astar.json``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.grid import PreparedMap
from common import fmt
from common import out_dir
from common import Progress
from common import stats
from common import table
import map_set
import numpy as np

Cell = Tuple[int, int]


def free_cells(prepared: PreparedMap, margin: float) -> np.ndarray:
    """
    Return the map's cells whose centres keep ``margin`` from the discs and the map's edge.

    Parameters
    ----------
    prepared : PreparedMap
        The map as the planner sees it.
    margin : float
        ``safety_margin`` in m.

    Returns
    -------
    ndarray of bool, shape (rows, cols)

    """
    radius = prepared.grid.resolution * math.sqrt(0.5)
    return prepared.distance[1:-1, 1:-1] - radius >= margin


def cell_of(prepared: PreparedMap, point: Sequence[float]) -> Cell:
    """Row and column of the map's cell holding a world point (the map has no yaw here)."""
    m = prepared.grid.to_map(complex(point[0], point[1]))
    h = prepared.grid.resolution
    return int(math.floor(m.imag / h)), int(math.floor(m.real / h))


def visible(free: np.ndarray, a: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """
    Whether the segments from cell ``a`` to each of ``targets`` cross free cells only.

    Parameters
    ----------
    free : ndarray of bool, shape (rows, cols)
        The free-cell mask.
    a : ndarray of int, shape (2,)
        Row and column.
    targets : ndarray of int, shape (K, 2)
        Rows and columns of the other ends.

    Returns
    -------
    ndarray of bool, shape (K,)

    """
    offsets = (targets - a).astype(np.float64)
    counts = np.ceil(np.hypot(offsets[:, 0], offsets[:, 1]) * 4.0).astype(np.intp) + 1
    first = np.cumsum(counts) - counts
    owner = np.repeat(np.arange(len(targets)), counts)
    share = (np.arange(counts.sum()) - first[owner]) / np.maximum(counts[owner] - 1, 1)
    rows = np.rint(a[0] + offsets[owner, 0] * share).astype(np.intp)
    cols = np.rint(a[1] + offsets[owner, 1] * share).astype(np.intp)
    return np.logical_and.reduceat(free[rows, cols], first)


def pull(free: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """
    Pull an 8-connected path of free cells taut by line of sight on ``free``.

    From the last cell kept, the next one kept is the cell before the first later cell of
    the path that the kept one does not see (so every later cell up to it is seen), looked
    for in growing batches.

    Parameters
    ----------
    free : ndarray of bool, shape (rows, cols)
        The free-cell mask.
    cells : ndarray of int, shape (N, 2)
        Rows and columns, consecutive cells 8-neighbours, all free.

    Returns
    -------
    ndarray of int, shape (M, 2)
        The kept cells, the first and the last included.

    """
    kept = [0]
    k, n = 0, len(cells)
    while k < n - 1:
        best, first, batch = k + 1, k + 2, 32
        while first < n:
            ahead = np.arange(first, min(n, first + batch))
            seen = visible(free, cells[k], cells[ahead])
            blind = np.flatnonzero(~seen)
            if len(blind):
                best = int(ahead[blind[0]]) - 1
                break
            best, first, batch = int(ahead[-1]), int(ahead[-1]) + 1, 2 * batch
        kept.append(best)
        k = best
    return cells[kept]


def polyline_length(points: np.ndarray) -> float:
    """Length in m of a polyline of shape (K, 2)."""
    return float(np.sum(np.hypot(*np.diff(points, axis=0).T)))


def to_world(prepared: PreparedMap, cells: np.ndarray, start: Sequence[float],
             goal: Sequence[float]) -> np.ndarray:
    """Cell centres in m (no yaw), the first and the last replaced by ``start`` and ``goal``."""
    grid = prepared.grid
    h = grid.resolution
    x, y, _ = grid.origin
    points = np.column_stack([x + (cells[:, 1] + 0.5) * h, y + (cells[:, 0] + 0.5) * h])
    points[0], points[-1] = start, goal
    return points


def compare(bench_maps: Sequence[map_set.BenchMap], config: PlannerConfig, repeats: int,
            astar: Any) -> List[Dict[str, Any]]:
    """
    Run pyastar2d, the pull and our plan alternated on every reachable pair.

    Returns
    -------
    list of dict
        One row per pair: times in ms (the fastest of ``repeats`` rounds), lengths in m
        (``inf`` where a planner failed), the reference length.

    """
    rows: List[Dict[str, Any]] = []
    pairs = [(m, p) for m in bench_maps for p in m.pairs if p.reachable]
    progress = Progress('pyastar2d and plan', len(pairs))
    for bench_map in bench_maps:
        prepared = PreparedMap(bench_map.occupancy)
        free = free_cells(prepared, config.safety_margin)
        weights = np.where(free, 1.0, np.inf).astype(np.float32)
        for pair in (p for p in bench_map.pairs if p.reachable):
            start, goal = cell_of(prepared, pair.start), cell_of(prepared, pair.goal)
            best = {'astar': math.inf, 'pull': math.inf, 'ours': math.inf}
            path: Optional[np.ndarray] = None
            taut: Optional[np.ndarray] = None
            for _ in range(max(1, repeats)):
                t0 = time.perf_counter()
                path = astar.astar_path(weights, start, goal, allow_diagonal=True)
                t1 = time.perf_counter()
                taut = pull(free, path) if path is not None else None
                t2 = time.perf_counter()
                result = plan(pair.start, pair.goal, (), config, grid=prepared)
                t3 = time.perf_counter()
                for key, seconds in (('astar', t1 - t0), ('pull', t2 - t1), ('ours', t3 - t2)):
                    best[key] = min(best[key], seconds)
            row: Dict[str, Any] = {'name': pair.name, 'reference': pair.reference.length,
                                   'ours_ok': bool(result.success), 'astar_ok': path is not None}
            row.update({f'{key}_ms': 1e3 * value for key, value in best.items()})
            row['ours_m'] = (polyline_length(result.optimized_path) if result.success
                             else math.inf)
            row['astar_m'] = (polyline_length(to_world(prepared, path, pair.start, pair.goal))
                              if path is not None else math.inf)
            row['pulled_m'] = (polyline_length(to_world(prepared, taut, pair.start, pair.goal))
                               if taut is not None else math.inf)
            rows.append(row)
            progress.step()
    return rows


def summary(rows: Sequence[Dict[str, Any]]) -> Dict[str, Any]:
    """Medians, ratios and length statistics over the pairs both planners solved."""
    both = [r for r in rows if r['ours_ok'] and r['astar_ok']]
    med = {k: stats(r[f'{k}_ms'] for r in both)['median'] for k in ('astar', 'pull', 'ours')}
    per_pair = [r['ours_ms'] / (r['astar_ms'] + r['pull_ms']) for r in both]
    return {
        'pairs': len(rows), 'both_solved': len(both),
        'ours_solved': sum(r['ours_ok'] for r in rows),
        'astar_solved': sum(r['astar_ok'] for r in rows),
        'median_ms': med,
        'ratio_of_medians': med['ours'] / (med['astar'] + med['pull']),
        'per_pair_ratio': stats(per_pair),
        'ours_over_pulled': stats(r['ours_m'] / r['pulled_m'] for r in both),
        'ours_over_reference': stats(r['ours_m'] / r['reference'] for r in both),
        'pulled_over_reference': stats(r['pulled_m'] / r['reference'] for r in both),
        'astar_over_reference': stats(r['astar_m'] / r['reference'] for r in both),
    }


def report(res: Dict[str, Any]) -> str:
    """Return the summary as text: a time table and a length table."""
    med = res['median_ms']
    times = table(['query', 'median ms'], [
        ['pyastar2d astar_path (8-connected)', fmt(med['astar'], 2)],
        ['line-of-sight pull of its path', fmt(med['pull'], 2)],
        ['our plan()', fmt(med['ours'], 2)],
        ['ours / (pyastar2d + pull), ratio of the medians', fmt(res['ratio_of_medians'], 2)],
        ['ours / (pyastar2d + pull), median of per-pair ratios',
         fmt(res['per_pair_ratio']['median'], 2)],
    ])
    lengths = table(['length ratio', 'median', 'p95', 'max'], [
        [name, fmt(res[key]['median'], 4), fmt(res[key]['p95'], 4), fmt(res[key]['max'], 4)]
        for name, key in (('ours / pulled pyastar2d', 'ours_over_pulled'),
                          ('ours / reference', 'ours_over_reference'),
                          ('pulled pyastar2d / reference', 'pulled_over_reference'),
                          ('pyastar2d unpulled / reference', 'astar_over_reference'))])
    counts = (f"{res['both_solved']} of {res['pairs']} reachable pairs solved by both "
              f"(ours {res['ours_solved']}, pyastar2d {res['astar_solved']})")
    return '\n'.join([counts, '', times, '', lengths])


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line: ``python bench/astar_compare.py [--quick] [--repeats N] [--out DIR]``."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--quick', action='store_true', help='three small maps')
    parser.add_argument('--repeats', type=int, default=3, help='rounds per pair (3)')
    parser.add_argument('--out', type=Path, default=None, help='folder of astar.json')
    args = parser.parse_args(argv)
    try:
        import pyastar2d
    except ImportError:
        print('pyastar2d is not installed: make bench-astar installs it '
              '(pip install -r bench/requirements-astar.txt)')
        return 2
    bench_maps = map_set.build(quick=args.quick)
    rows = compare(bench_maps, PlannerConfig(), args.repeats, pyastar2d)
    res = summary(rows)
    path = out_dir(args.out) / 'astar.json'
    path.write_text(json.dumps({'summary': res, 'rows': rows}, indent=1, default=float))
    print(report(res))
    print(f'  wrote {path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
