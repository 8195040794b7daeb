"""
Targets of issue 10: planning on occupancy maps, every figure with a met / NOT met verdict.

Measured on the seeded map set of :mod:`map_set` (offices, warehouses, mazes of 20 to 50 m at
0.03 to 0.05 m, and maps with a closed room), with the planner's defaults
(``PlannerConfig()``, the paper's shortening) on a :class:`~apf_dwa_planner.core.grid.
PreparedMap` made once per map:

* the share of reachable pairs solved (target >= 99 %); reachable as the grid reference says;
* segments of the raw and of the shortened paths closer than ``safety_margin`` to an
  occupied cell's square or the map's edge (target 0), every segment of every successful
  plan checked with :func:`apf_dwa_planner.tools.grid_reference.square_clearance`;
* shortened / reference length (median <= 1.10; p95 and max besides) and raw / reference;
* plan time over the reachable pairs (median <= 50 ms, p95 <= 200 ms): the wall time of
  ``plan()``, the minimum of ``repeats`` runs (a run slower than 0.1 s is not repeated);
* unreachable pairs (into and out of closed rooms): every one ends in ``NO_VALID_PATH``,
  the longest within 200 ms;
* a new map ready to plan: the node-like conversion (``np.asarray`` of the message's int8
  buffer, an ``array.array('b')`` as rclpy hands it, then
  :meth:`~apf_dwa_planner.core.grid.OccupancyMap.from_values`) plus the
  :class:`~apf_dwa_planner.core.grid.PreparedMap`, for the 1,000 x 1,700 cell warehouse of the
  set (<= 0.5 s) and a 4,000 x 4,000 map of tiled offices (<= 3 s, under 1 GB).

How the ready-to-plan times and the memory are measured (in fresh subprocesses):
:mod:`map_prep`; the picture: :mod:`map_plot`.

Run ``python bench/maps.py [--quick]``; figures go to ``out/bench/maps.json``, the picture to
``out/bench/maps_paths.png``. Times come from this run only: quote ratios, never compare
absolute times across runs or machines.
"""

from __future__ import annotations

import argparse
from collections import Counter
import json
import math
from pathlib import Path
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.tools.grid_reference import square_clearance
from common import fmt
from common import out_dir
from common import pct
from common import Progress
from common import stats
from common import table
from map_plot import plot
from map_prep import BIG_SIZE
from map_prep import big_values
from map_prep import measure_ready
from map_prep import prep_worker
from map_prep import SMALL_SIZE
import map_set
from map_set import BenchMap
from map_set import MapPair
from map_set import MARGIN
import numpy as np
import targets

MAP_TARGETS: Dict[str, Tuple[str, float]] = {
    'solved': ('>=', 0.99), 'segments_close': ('<=', 0), 'short_median': ('<=', 1.10),
    'time_median_ms': ('<=', 50.0), 'time_p95_ms': ('<=', 200.0),
    'unreachable_max_ms': ('<=', 200.0), 'ready_small_s': ('<=', 0.5),
    'ready_big_s': ('<=', 3.0), 'memory_big_mb': ('<', 1024.0)}
"""Target of issue 10 per figure: comparison and bound (for :func:`targets.verdict`)."""

CLEARANCE_CAP = MARGIN + 0.05
"""How far in m :func:`square_clearance` looks round a segment; enough to judge the margin."""


# --- planning --------------------------------------------------------------------------------

def time_pair(prepared: PreparedMap, pair: MapPair, config: PlannerConfig, repeats: int
              ) -> Tuple[PlanResult, float, float]:
    """
    Plan ``pair`` ``repeats`` times (once when slower than 0.1 s).

    Returns the first result, the min time and the first run's time (s).
    """
    first: Optional[PlanResult] = None
    best = once = math.inf
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        result = plan(pair.start, pair.goal, (), config, grid=prepared)
        best = min(best, time.perf_counter() - t0)
        if first is None:
            first, once = result, best
        if best > targets.SLOW_RUN:
            break
    assert first is not None
    return first, best, once


def segment_clearances(grid: OccupancyMap, path: np.ndarray) -> np.ndarray:
    """:func:`square_clearance` of every segment of ``path`` (capped, see the module)."""
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    return np.array([square_clearance(grid, a, b, CLEARANCE_CAP)
                     for a, b in zip(pts[:-1].tolist(), pts[1:].tolist())])


def plan_pairs(bench_maps: Sequence[BenchMap], config: PlannerConfig, repeats: int
               ) -> List[Dict[str, Any]]:
    """
    Prepare each map once, plan its pairs and measure each plan against the reference.

    Returns
    -------
    list of dict
        One row per pair: map, kind, reachable, reference, status, time, lengths, the least
        segment clearance of the raw and shortened paths and the segments below the margin.

    """
    rows: List[Dict[str, Any]] = []
    total = sum(len(m.pairs) for m in bench_maps)
    progress = Progress('planning', total)
    warm = True
    for bench_map in bench_maps:
        prepared = PreparedMap(bench_map.occupancy)
        if warm and bench_map.pairs:                 # the process's first plan: not timed
            # (on a map of its own: the timed map starts without the grids plans keep)
            plan(bench_map.pairs[0].start, bench_map.pairs[0].goal, (), config,
                 grid=PreparedMap(bench_map.occupancy))
            warm = False
        for index, pair in enumerate(bench_map.pairs):
            result, seconds, once = time_pair(prepared, pair, config, repeats)
            row: Dict[str, Any] = {
                'name': pair.name, 'map': bench_map.spec.name, 'kind': pair.kind,
                'start': pair.start, 'goal': pair.goal, 'reachable': pair.reachable,
                'reference': pair.reference.length, 'status': result.status.value,
                'time_ms': 1e3 * seconds, 'escapes': len(result.escapes),
                'first_on_map': index == 0, 'once_ms': 1e3 * once,
                'message': result.message, 'raw_path': result.raw_path,
                'path_optimized': result.optimized_path,
                'path_reference': pair.reference.path,
            }
            if result.success:
                raw = segment_clearances(bench_map.occupancy, result.raw_path)
                short = segment_clearances(bench_map.occupancy, result.optimized_path)
                row.update(raw_length=result.raw_length, short_length=result.optimized_length,
                           raw_clearance=float(raw.min(initial=math.inf)),
                           short_clearance=float(short.min(initial=math.inf)),
                           raw_close=int(np.count_nonzero(raw < MARGIN - 1e-9)),
                           short_close=int(np.count_nonzero(short < MARGIN - 1e-9)),
                           segments=len(raw) + len(short))
                if pair.reachable:
                    row['raw_ratio'] = result.raw_length / pair.reference.length
                    row['short_ratio'] = result.optimized_length / pair.reference.length
            rows.append(row)
            progress.step()
    return rows


# --- figures ---------------------------------------------------------------------------------

def evaluate(rows: Sequence[Dict[str, Any]], small: Optional[Dict[str, Any]],
             big: Optional[Dict[str, Any]]) -> Dict[str, Any]:
    """Compute the figures of the targets from the plan rows and the preparation runs."""
    reach = [r for r in rows if r['reachable']]
    unreach = [r for r in rows if not r['reachable']]
    solved = [r for r in reach if r['status'] == PlanStatus.SUCCESS.value]
    planned = [r for r in rows if 'segments' in r]
    res: Dict[str, Any] = {'pairs': len(rows), 'reachable': len(reach),
                           'unreachable': len(unreach), 'solved_count': len(solved)}
    res['solved'] = len(solved) / len(reach) if reach else float('nan')
    res['failures'] = [(r['name'], r['status'], r['message']) for r in reach
                       if r['status'] != PlanStatus.SUCCESS.value]
    res['segments'] = sum(r['segments'] for r in planned)
    res['segments_close'] = sum(r['raw_close'] + r['short_close'] for r in planned)
    res['close_pairs'] = [r['name'] for r in planned if r['raw_close'] + r['short_close']]
    res['raw_clearance_min'] = min((r['raw_clearance'] for r in planned), default=math.nan)
    res['short_clearance_min'] = min((r['short_clearance'] for r in planned), default=math.nan)
    for key in ('short', 'raw'):
        ratios = {r['name']: r[f'{key}_ratio'] for r in solved}
        st = stats(ratios.values())
        res[f'{key}_median'], res[f'{key}_p95'], res[f'{key}_max'] = (
            st['median'], st['p95'], st['max'])
        res[f'{key}_worst'] = max(ratios, key=ratios.get) if ratios else ''
        res[f'{key}_ratios'] = sorted(ratios.values())
    times = {r['name']: r['time_ms'] for r in reach}
    st = stats(times.values())
    res['time_median_ms'], res['time_p95_ms'], res['time_max_ms'] = (
        st['median'], st['p95'], st['max'])
    res['time_worst'] = max(times, key=times.get) if times else ''
    # The first plan on each map builds the grids later plans on it reuse (issue 16): its
    # first run, apart.
    st = stats(r['once_ms'] for r in rows if r['first_on_map'])
    res['first_on_map_median_ms'], res['first_on_map_max_ms'] = st['median'], st['max']
    far = stats(r['time_ms'] for r in reach if r['kind'] == 'far')
    res['time_far_median_ms'], res['time_far_p95_ms'] = far['median'], far['p95']
    res['unreachable_statuses'] = dict(Counter(r['status'] for r in unreach))
    res['unreachable_typed'] = sum(1 for r in unreach
                                   if r['status'] == PlanStatus.NO_VALID_PATH.value)
    res['unreachable_success'] = [r['name'] for r in unreach
                                  if r['status'] == PlanStatus.SUCCESS.value]
    st = stats(r['time_ms'] for r in unreach)
    res['unreachable_median_ms'], res['unreachable_max_ms'] = st['median'], st['max']
    res['maps'] = []
    for name in dict.fromkeys(r['map'] for r in rows):
        mine = [r for r in rows if r['map'] == name]
        good = [r for r in mine if r['reachable'] and r['status'] == 'SUCCESS']
        res['maps'].append({
            'map': name, 'pairs': len(mine), 'reachable': sum(r['reachable'] for r in mine),
            'solved': len(good), 'short': stats(r['short_ratio'] for r in good),
            'raw': stats(r['raw_ratio'] for r in good),
            'time_ms': stats(r['time_ms'] for r in mine if r['reachable']),
            'unreachable_ms': stats(r['time_ms'] for r in mine if not r['reachable']),
            'escapes_mean': stats(r['escapes'] for r in good)['mean']})
    small_map = [r for r in reach if r['map'] == 'warehouse_7_30x51_0.03']
    st = stats(r['time_ms'] for r in small_map)
    res['time_small_map'] = {'n': st['n'], 'median': st['median'], 'p95': st['p95']}
    for key, figures in (('small', small), ('big', big)):
        res[f'prep_{key}'] = figures
        res[f'ready_{key}_s'] = figures['ready_median_s'] if figures else math.nan
    res['memory_big_mb'] = big['growth_mb'] if big else math.nan
    res['targets'] = target_rows(res)
    return res


def target_rows(res: Dict[str, Any]) -> List[List[str]]:
    """Return the rows ``[figure, value, target, verdict]`` of issue 10's targets."""
    rows: List[List[str]] = []

    def add(label: str, key: Optional[str], value: str, target: str,
            ok: Optional[bool] = None) -> None:
        if key is not None:
            ok = targets.verdict(key, res.get(key, math.nan), MAP_TARGETS)
        rows.append([label, value, target,
                     targets.verdict_text(ok) if ok is not None or key else 'info'])

    add('reachable pairs solved', 'solved',
        f'{pct(res["solved"], 1)} ({res["solved_count"]}/{res["reachable"]})', '>= 99 %')
    add('segments closer than safety_margin to an occupied square', 'segments_close',
        f'{res["segments_close"]} of {res["segments"]} (least clearance raw '
        f'{fmt(res["raw_clearance_min"], 4)} m, shortened {fmt(res["short_clearance_min"], 4)}'
        f' m)', '0')
    for key, label in (('short', 'shortened'), ('raw', 'raw')):
        for stat in ('median', 'p95', 'max'):
            value = fmt(res[f'{key}_{stat}']) + (f' ({res[f"{key}_worst"]})'
                                                 if stat == 'max' else '')
            if key == 'short' and stat == 'median':
                add(f'{label} / reference length, {stat}', 'short_median', value, '<= 1.10')
            else:
                add(f'{label} / reference length, {stat}', None, value, '-')
    add('plan time over reachable pairs, median', 'time_median_ms',
        f'{fmt(res["time_median_ms"], 1)} ms (far pairs {fmt(res["time_far_median_ms"], 1)})',
        '<= 50 ms')
    add('plan time over reachable pairs, p95', 'time_p95_ms',
        f'{fmt(res["time_p95_ms"], 1)} ms (max {fmt(res["time_max_ms"], 1)}, '
        f'{res["time_worst"]})', '<= 200 ms')
    sm = res['time_small_map']
    add('plan time on the 1,000 x 1,700 map, median / p95', None,
        f'{fmt(sm["median"], 1)} / {fmt(sm["p95"], 1)} ms ({sm["n"]} pairs)',
        '<= 50 / 200 ms', None)
    n_un = res['unreachable']
    others = {s: n for s, n in res['unreachable_statuses'].items()
              if s != PlanStatus.NO_VALID_PATH.value}
    add('unreachable pairs: typed failure NO_VALID_PATH', None,
        f'{res["unreachable_typed"]}/{n_un}'
        + (' (' + ', '.join(f'{s} {n}' for s, n in others.items()) + ')' if others else ''),
        'all', res['unreachable_typed'] == n_un if n_un else None)
    add('unreachable pairs: max time to the failure', 'unreachable_max_ms',
        f'{fmt(res["unreachable_max_ms"], 1)} ms (median {fmt(res["unreachable_median_ms"], 1)})',
        '<= 200 ms')
    for key, size, bound in (('small', SMALL_SIZE, '<= 0.5 s'), ('big', BIG_SIZE, '<= 3 s')):
        prep = res[f'prep_{key}']
        label = f'{size[0]:,} x {size[1]:,} map ready to plan (conversion + PreparedMap)'
        if not prep:
            rows.append([label, 'not measured', bound, '-'])
            continue
        warm = (f', warm {fmt(float(np.median(prep["warm_s"])), 3)} s' if prep['warm_s']
                else '')
        value = (f'{fmt(prep["ready_median_s"], 3)} s (first map of a process, median of '
                 f'{prep["processes"]}, min {fmt(min(prep["cold_s"]), 3)}{warm}; conversion '
                 f'{fmt(1e3 * prep["convert_median_s"], 1)} ms)')
        if tuple(prep['size']) != size:
            rows.append([label, f'{value} on {prep["size"][0]} x {prep["size"][1]}', bound,
                         '- (other size)'])
        else:
            add(label, f'ready_{key}_s', value, bound)
    big = res['prep_big']
    label = f'{BIG_SIZE[0]:,} x {BIG_SIZE[1]:,} map: peak memory growth'
    if not big:
        rows.append([label, 'not measured', '< 1 GB', '-'])
    else:
        value = (f'{fmt(big["growth_mb"], 0)} MiB ({big["memory_source"]}; tracemalloc peak '
                 f'{fmt(big["tracemalloc_mb"], 0)} MiB, kept {fmt(big["kept_mb"], 0)} MiB)')
        if tuple(big['size']) != BIG_SIZE:
            rows.append([label, f'{value} on {big["size"][0]} x {big["size"][1]}', '< 1 GB',
                         '- (other size)'])
        else:
            add(label, 'memory_big_mb', value, '< 1 GB')
    return rows


def summary_lines(res: Dict[str, Any]) -> List[str]:
    """Lines for ``run_all``'s summary: the targets table of issue 10 and its failures."""
    lines = [f'Targets of issue 10 (maps: {len(res["maps"])} maps, {res["reachable"]} '
             f'reachable and {res["unreachable"]} unreachable pairs; plan times are the min '
             f'of {res.get("repeats", 1)} runs):',
             table(['figure', 'value', 'target', 'verdict'], res['targets'])]
    if res['failures']:
        names = ', '.join(f'{n} ({s})' for n, s, _ in res['failures'][:8])
        lines.append(f'  not solved: {names}' + (' ...' if len(res['failures']) > 8 else ''))
    return lines


# --- the run ---------------------------------------------------------------------------------

def json_text(value: Any) -> str:
    """Return ``value`` as strict JSON: numpy values as numbers or lists, NaN and inf as null."""
    loose = json.dumps(value, default=lambda v: v.tolist())
    return json.dumps(json.loads(loose, parse_constant=lambda _: None), indent=1) + '\n'


def run(quick: bool = False, out: Optional[Path] = None, seed: int = 0, repeats: int = 2,
        prep: bool = True, only: Optional[Sequence[map_set.MapSpec]] = None,
        plot_maps: bool = True) -> Dict[str, Any]:
    """
    Measure the targets of issue 10, print them and the tables behind them.

    Parameters
    ----------
    quick : bool
        Three small maps and a few pairs; the large map is 1,000 x 1,000 (no verdict).
    out : Path, optional
        Output folder (``out/bench`` by default) for ``maps.json`` and the picture.
    seed : int
        Base seed of the pairs.
    repeats : int
        Runs per timed plan (the minimum is kept; a run over 0.1 s is not repeated).
    prep : bool
        Measure the ready-to-plan times and the memory (two subprocesses).
    only : sequence of MapSpec, optional
        Plan on these maps instead of :func:`map_set.specs`.
    plot_maps : bool
        Draw the picture.

    Returns
    -------
    dict
        See :func:`evaluate`; also ``plots``, ``repeats`` and ``seconds``.

    """
    t0 = time.monotonic()
    folder = out_dir(out)
    bench_maps = map_set.build(quick=quick, seed=seed, only=only)
    print(describe(bench_maps))
    config = PlannerConfig()
    rows = plan_pairs(bench_maps, config, repeats)
    small = big = None
    if prep:
        values = next((m.scene.values for m in bench_maps
                       if m.occupancy.shape == SMALL_SIZE[::-1]), None)
        if values is None:
            values = map_set.warehouse(7, 30.0, 51.0, 0.03).values
        print('  preparing the 1,000 x 1,700 map in a subprocess', flush=True)
        small = measure_ready(values, 0.03, 1 if quick else 3, 2 if quick else 3)
        size = (1000, 1000) if quick else BIG_SIZE
        print(f'  preparing a {size[0]} x {size[1]} map in a subprocess', flush=True)
        big = measure_ready(big_values(size)[0], 0.05, 1 if quick else 3, 1)
    res = evaluate(rows, small, big)
    res['repeats'] = repeats
    print('\nper map (ratios over the solved reachable pairs; times over the reachable '
          'pairs, unreachable apart)')
    print(table(['map', 'pairs', 'reachable', 'solved', 'short/ref median', 'max',
                 'raw/ref median', 'max', 'ms median', 'p95', 'unreachable ms max',
                 'escapes'],
                [[m['map'], m['pairs'], m['reachable'], m['solved'],
                  fmt(m['short']['median']), fmt(m['short']['max']), fmt(m['raw']['median']),
                  fmt(m['raw']['max']), fmt(m['time_ms']['median'], 1),
                  fmt(m['time_ms']['p95'], 1), fmt(m['unreachable_ms']['max'], 1),
                  fmt(m['escapes_mean'], 2)] for m in res['maps']]))
    print(f'first plan on each map (it builds the navigation grid that later plans on the map '
          f'reuse; the plan times are the min of {repeats} runs): median '
          f'{fmt(res["first_on_map_median_ms"], 1)} ms, max {fmt(res["first_on_map_max_ms"], 1)}'
          f' ms')
    for label, figures in (('1,000 x 1,700', small), ('large', big)):
        if figures:
            print(f'{label} map {figures["size"][0]} x {figures["size"][1]}: conversion '
                  f'{", ".join(f"{1e3 * v:.1f}" for v in figures["convert_s"])} ms, '
                  f'PreparedMap {", ".join(f"{v:.3f}" for v in figures["prepare_s"])} s '
                  f'({figures["processes"]} processes); '
                  f'resident {figures["baseline_mb"]:.0f} -> peak {figures["peak_mb"]:.0f} '
                  f'MiB (+{figures["growth_mb"]:.0f}, {figures["memory_source"]}), '
                  f'tracemalloc peak {figures["tracemalloc_mb"]:.0f} MiB, kept '
                  f'{figures["kept_mb"]:.0f} MiB')
    if res['failures']:
        print(f'\nreachable pairs not solved ({len(res["failures"])}):')
        for name, status, message in res['failures'][:20]:
            print(f'  {name}: {status}: {message[:150]}')
    if res['unreachable_success']:
        print('unreachable pairs reported SUCCESS: ' + ', '.join(res['unreachable_success']))
    if res['close_pairs']:
        print('segments below safety_margin in: ' + ', '.join(res['close_pairs'][:15]))
    res['plots'] = plot(bench_maps, rows, res, folder) if plot_maps else []
    res['seconds'] = time.monotonic() - t0
    print(f'\ntargets of issue 10{" (QUICK, not for quoting)" if quick else ""}')
    print(table(['figure', 'value', 'target', 'verdict'], res['targets']))
    figures = {k: v for k, v in res.items() if not k.endswith('_ratios')}
    figures['pairs_rows'] = [{k: v for k, v in r.items()
                              if k not in ('raw_path', 'path_optimized', 'path_reference')}
                             for r in rows]
    (folder / 'maps.json').write_text(json_text(figures))
    print(f'wrote {folder / "maps.json"}; maps part {res["seconds"]:.0f} s')
    return res


def describe(bench_maps: Sequence[BenchMap]) -> str:
    """One line per map: size, resolution, pairs and how many the reference joins."""
    return table(['map', 'm', 'cells', 'resolution', 'pairs', 'reachable'],
                 [[m.spec.name, f'{m.size_m[0]:g} x {m.size_m[1]:g}',
                   f'{m.occupancy.shape[1]} x {m.occupancy.shape[0]}',
                   f'{m.occupancy.resolution:g}', len(m.pairs),
                   sum(p.reachable for p in m.pairs)] for m in bench_maps])


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line: ``python bench/maps.py [--quick] [--repeats N] [--no-prep]``."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='three small maps, a few pairs (figures not for quoting)')
    parser.add_argument('--out', type=Path, default=None, help='output folder')
    parser.add_argument('--seed', type=int, default=0, help='base seed of the pairs')
    parser.add_argument('--repeats', type=int, default=2,
                        help='runs per timed plan, the minimum is kept (2)')
    parser.add_argument('--no-prep', action='store_true',
                        help='skip the ready-to-plan and memory measurements')
    parser.add_argument('--prep-worker', default=None, help=argparse.SUPPRESS)
    parser.add_argument('--resolution', type=float, default=0.05, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.prep_worker:
        print(json.dumps(prep_worker(args.prep_worker, args.resolution, args.repeats)))
        return 0
    run(quick=args.quick, out=args.out, seed=args.seed, repeats=args.repeats,
        prep=not args.no_prep)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
