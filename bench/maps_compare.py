"""
Before/after on the bench's maps: plan times and lengths of an older revision and of this one.

``python bench/maps_compare.py [--base REV] [--rounds N] [--quick]``
(``make bench-maps-compare``) extracts ``apf_dwa_planner/`` of ``--base`` (default
``12415ce``, the last commit before the map plans were sped up) with ``git archive``, builds
the maps and pairs of :mod:`map_set` once, in this process, and hands them as plain data to
a worker process per revision (this file run with ``--worker``, ``PYTHONPATH`` at the
revision's tree). Each worker prepares every map, plans every pair twice with the default
parameters (the time is the minimum of the two) and once with classic APF, the reference
that the speed ratios are taken to. The workers alternate, ``--rounds`` times each (2):
base, working tree, base, working tree, so that a change of the machine's speed during the
run falls on both; a pair's time is the minimum over the rounds.

The table gives per revision the plan time (median, p95, max over the pairs both solve),
classic APF's median on the same pairs, and the median over the pairs of the time after /
before; then the lengths after / before. Times come from this run on this machine: quote the
ratios. Nothing is written into the repository except ``out/bench/maps_compare.txt``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import pickle
import subprocess
import sys
import tempfile
import time
from typing import Any, Dict, List, Optional, Sequence

from common import out_dir
from common import table
from compare import extract
import map_set
import numpy as np

DEFAULT_BASE = '12415ce'
"""The revision before the map plans' speed-up (its merge is the next commit on main)."""


def _plan_all(data_file: Path, out_file: Path) -> None:
    """Worker: plan every pair of ``data_file`` with the importable planner; write times."""
    from apf_dwa_planner.core import plan
    from apf_dwa_planner.core import PlannerConfig
    from apf_dwa_planner.core.grid import PreparedMap
    with open(data_file, 'rb') as f:
        maps = pickle.load(f)
    config = PlannerConfig()
    warm_name, warm_grid, warm_pairs = maps[0]
    plan(warm_pairs[0][1], warm_pairs[0][2], (), config, grid=PreparedMap(warm_grid))
    out: Dict[str, List[Any]] = {}
    for name, grid, pairs in maps:
        prepared = PreparedMap(grid)
        for k, (kind, start, goal) in enumerate(pairs):
            best = np.inf
            for _ in range(2):
                t0 = time.perf_counter()
                result = plan(start, goal, (), config, grid=prepared)
                best = min(best, time.perf_counter() - t0)
            t0 = time.perf_counter()
            plan(start, goal, (), config, grid=prepared, method='classic')
            classic = time.perf_counter() - t0
            out[f'{name}/{kind}{k}'] = [result.status.name, best * 1e3,
                                        result.optimized_length if result.success else None,
                                        classic * 1e3]
    with open(out_file, 'w') as f:
        json.dump(out, f)


def _merge(rounds: Sequence[Dict[str, List[Any]]]) -> Dict[str, List[Any]]:
    """Per pair: the first round's status and length, the least times over the rounds."""
    return {key: [rounds[0][key][0], min(r[key][1] for r in rounds), rounds[0][key][2],
                  min(r[key][3] for r in rounds)] for key in rounds[0]}


def compare_table(before: Dict[str, List[Any]], after: Dict[str, List[Any]], base: str
                  ) -> str:
    """Format the before/after table of the pairs both revisions solve."""
    keys = [k for k in before if before[k][2] is not None and after[k][2] is not None]
    rows = []
    for label, rec in ((base, before), ('working tree', after)):
        t = np.array([rec[k][1] for k in keys])
        c = np.array([rec[k][3] for k in keys])
        rows.append([label, f'{sum(r[2] is not None for r in rec.values())}/{len(rec)}',
                     f'{np.median(t):.1f}', f'{np.percentile(t, 95):.1f}', f'{t.max():.1f}',
                     f'{np.median(c):.2f}', f'{np.median(t / c):.1f}'])
    ratio = np.array([after[k][1] / before[k][1] for k in keys])
    length = np.array([after[k][2] / before[k][2] for k in keys])
    lines = [table(['revision', 'solved', 'plan ms median', 'p95', 'max',
                    'classic ms median', 'plan / classic median'], rows),
             f'time after / before, per pair over the {len(keys)} pairs both solve: median '
             f'{np.median(ratio):.3f}, p95 {np.percentile(ratio, 95):.3f}',
             f'shortened length after / before: median {np.median(length):.4f}, min '
             f'{length.min():.4f}, max {length.max():.4f}']
    return '\n'.join(lines)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the comparison and print the table (or, with ``--worker``, one revision's plans)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--base', default=DEFAULT_BASE, help='the older revision')
    parser.add_argument('--rounds', type=int, default=2, help='rounds of each revision (2)')
    parser.add_argument('--quick', action='store_true', help='three small maps')
    parser.add_argument('--worker', nargs=2, type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        _plan_all(*args.worker)
        return 0
    data = []
    for spec in map_set.specs(quick=args.quick):
        bench_map = map_set.draw_map(spec)
        data.append((spec.name, bench_map.occupancy,
                     [(k, s, g) for k, s, g in map_set.draw_pairs(bench_map, 0)]))
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        data_file = folder / 'maps.pkl'
        with open(data_file, 'wb') as f:
            pickle.dump(data, f)
        trees = {'before': str(extract(args.base, folder / 'base')),
                 'after': str(Path(__file__).resolve().parents[1])}
        records: Dict[str, List[Dict[str, List[Any]]]] = {'before': [], 'after': []}
        for r in range(args.rounds):
            for label, tree in trees.items():
                out_file = folder / f'{label}{r}.json'
                subprocess.run([sys.executable, __file__, '--worker', str(data_file),
                                str(out_file)], env={**os.environ, 'PYTHONPATH': tree},
                               check=True)
                with open(out_file) as f:
                    records[label].append(json.load(f))
                print(f'  {label} round {r + 1}/{args.rounds} done', flush=True)
    text = (f'map plans before/after ({len(data)} maps; before = {args.base}, after = the '
            f'working tree; default parameters; times: min of 2 plans and of {args.rounds} '
            f'alternating rounds, this machine, one run)\n'
            + compare_table(_merge(records['before']), _merge(records['after']), args.base))
    print(text)
    path = out_dir(None) / 'maps_compare.txt'
    path.write_text(text + '\n')
    print(f'wrote {path}; total {time.perf_counter() - started:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
