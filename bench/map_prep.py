"""
A new map ready to plan (issue 10): conversion and preparation times, memory, in subprocesses.

The node-like conversion (``np.asarray`` of the message's int8 buffer, an ``array.array('b')``
as rclpy hands it, then :meth:`~apf_dwa_planner.core.grid.OccupancyMap.from_values`) plus the
:class:`~apf_dwa_planner.core.grid.PreparedMap`, timed and measured in fresh Python processes
by :func:`measure_ready`: each runs :data:`ENTRY` (``bench/maps.py``) in its hidden
``--prep-worker`` mode, which calls :func:`prep_worker`. :func:`big_values` tiles the large
map.

Memory is the growth of the peak resident set of a fresh subprocess across the conversion
and the preparation, the baseline taken with the interpreter, numpy, the planner and the
message buffer loaded: what the operating system really gave the process (numpy's buffers,
the allocator's slack, temporaries at their peak), at no cost to the timing. The peak is the
one ``resource.getrusage`` reports as ``ru_maxrss``, but read per process as ``VmHWM`` of
``/proc/self/status`` after resetting it (``/proc/self/clear_refs``) just before the
conversion: on Linux ``ru_maxrss`` carries the parent's peak across fork and exec (a child of
a 300 MB process starts at 300 MB), which would hide any growth below the parent's size.
Without ``/proc`` it falls back to ``ru_maxrss``. ``tracemalloc``'s peak of one more, untimed
preparation is printed beside it as a check (it sees numpy's allocations only, whether
touched or not, and slows allocation-heavy code).

Each worker also times a fixed reference, :func:`reference_work` (numpy sorting 2**22
floats, the median of five), after its runs: the machine's speed varies by tens of percent
between runs, so the figures to quote are the ratios ready / reference of one run.
``python bench/map_prep.py [--base REV]`` (``make bench-prep``) measures both maps of the issue
that way, and with ``--base`` the same in a checkout of another revision, alternated process
by process (``git archive`` of it in a temporary folder, its ``bench/maps.py`` as the
worker), and prints them side by side; the figures go to ``out/bench/prep.json``. With
``--deadlines`` it measures instead how late
:meth:`~apf_dwa_planner.core.grid.PreparedMap.prepare` returns past deadlines of 1 ms to
0.5 s on both maps (:func:`deadline_sweep`), against the allowance max(2 ms, 5 %) of
issue 14.
"""

from __future__ import annotations

import argparse
import array
import gc
import json
import os
from pathlib import Path
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from typing import Any, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.core.grid import PreparationTimeout
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.tools import maps as map_tools
from common import fmt
from common import out_dir
from common import REPO_ROOT
from common import table
import numpy as np

SMALL_SIZE = (1000, 1700)
"""Columns x rows of the issue's first ready-to-plan map (the warehouse 30 x 51 m, 0.03 m)."""

BIG_SIZE = (4000, 4000)
"""Columns x rows of the issue's large map (tiled 50 x 40 m offices at 0.05 m)."""

ENTRY = Path(__file__).resolve().with_name('maps.py')
"""The script each worker process runs (``maps.py --prep-worker``: :func:`prep_worker`)."""


def big_values(size: Tuple[int, int] = BIG_SIZE) -> Tuple[np.ndarray, float]:
    """Tile 50 x 40 m offices at 0.05 m into a ``cols`` x ``rows`` map: (values, resolution)."""
    cols, rows = size
    tile = map_tools.office(4, 50.0, 40.0, 0.05).values
    reps = (-(-rows // tile.shape[0]), -(-cols // tile.shape[1]))
    return np.ascontiguousarray(np.tile(tile, reps)[:rows, :cols]), 0.05


def reference_work() -> float:
    """Return the median time in s of five numpy sorts of the same 2**22 floats."""
    values = np.random.default_rng(0).random(1 << 22)
    times = []
    for _ in range(5):
        t0 = time.perf_counter()
        np.sort(values)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def _ready_once(data: array.array, rows: int, cols: int, resolution: float
                ) -> Tuple[float, float, Any]:
    """Convert the buffer as the node does and prepare the map: (convert s, prepare s, map)."""
    t0 = time.perf_counter()
    grid = OccupancyMap.from_values(np.asarray(data, dtype=np.int8).reshape(rows, cols),
                                    resolution, (0.0, 0.0, 0.0))
    t1 = time.perf_counter()
    prepared = PreparedMap(grid)
    return t1 - t0, time.perf_counter() - t1, prepared


def _resident(reset: bool = False) -> Tuple[float, float, str]:
    """
    Return this process's resident set now and at its peak (MiB), and where they come from.

    With ``reset`` the peak is first set back to the current size (Linux's ``clear_refs``).
    ``VmRSS`` and ``VmHWM`` of ``/proc/self/status`` where there is one, else ``ru_maxrss``
    for both (see the module docstring).
    """
    try:
        if reset:
            with open('/proc/self/clear_refs', 'w') as refs:
                refs.write('5')
        with open('/proc/self/status') as status:
            fields = dict(line.split(':', 1) for line in status if ':' in line)
        now, peak = (float(fields[k].split()[0]) / 1024.0 for k in ('VmRSS', 'VmHWM'))
        return now, peak, 'VmHWM'
    except (OSError, KeyError, ValueError):
        scale = 1024.0 * 1024.0 if sys.platform == 'darwin' else 1024.0
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / scale
        return peak, peak, 'ru_maxrss'


def prep_worker(path: str, resolution: float, repeats: int) -> Dict[str, Any]:
    """
    Time the conversion and the preparation and measure the peak memory (the subprocess).

    Returns
    -------
    dict
        ``convert_s`` and ``prepare_s`` (one per run), ``baseline_mb``, ``peak_mb`` and
        ``growth_mb`` (the resident set before and its peak after the first run, MiB; see
        :func:`_resident`), ``memory_source``, ``kept_mb`` (the arrays
        the prepared map keeps), ``tracemalloc_mb`` (peak of one more, untimed run) and
        ``reference_s`` (:func:`reference_work`, after the runs).

    """
    values = np.load(path)
    rows, cols = values.shape
    data = array.array('b', values.tobytes())        # msg.data as rclpy delivers it
    del values
    gc.collect()
    baseline, _, source = _resident(reset=True)
    out: Dict[str, Any] = {'convert_s': [], 'prepare_s': [], 'cells': rows * cols,
                           'memory_source': source}
    for k in range(max(1, repeats)):
        convert, prepare, prepared = _ready_once(data, rows, cols, resolution)
        out['convert_s'].append(convert)
        out['prepare_s'].append(prepare)
        if k == 0:
            peak = _resident()[1]
            kept = sum(a.nbytes for a in (prepared.grid.occupied, prepared.occupied,
                                          prepared.boundary, prepared.distance,
                                          prepared.nearest_row, prepared.nearest_col))
        del prepared
        gc.collect()
    tracemalloc.start()
    _ready_once(data, rows, cols, resolution)
    traced = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    out.update(baseline_mb=baseline, peak_mb=peak, growth_mb=peak - baseline,
               kept_mb=kept / 2 ** 20, tracemalloc_mb=traced / 2 ** 20,
               reference_s=reference_work())
    return out


def deadline_sweep(grid: OccupancyMap, budgets: Sequence[float], repeats: int
                   ) -> Dict[str, Any]:
    """
    Call ``PreparedMap.prepare(grid, now + budget)`` ``repeats`` times per budget.

    Returns
    -------
    dict
        ``overrun_ms`` (how late each call that timed out returned), ``within`` (how many of
        them within max(2 ms, 5 % of the budget)), ``timeouts`` and ``calls``.

    """
    late: List[float] = []
    within = calls = 0
    for budget in budgets:
        for _ in range(max(1, repeats)):
            calls += 1
            t0 = time.perf_counter()
            try:
                PreparedMap.prepare(grid, t0 + budget)
                continue
            except PreparationTimeout:
                overrun = time.perf_counter() - t0 - budget
            late.append(1e3 * overrun)
            within += overrun <= max(0.002, 0.05 * budget)
            time.sleep(0.1)                  # the abandoned worker stops before the next
    return {'overrun_ms': late, 'within': within, 'timeouts': len(late), 'calls': calls}


def _worker(path: Path, resolution: float, repeats: int, entry: Path = ENTRY,
            tree: Optional[Path] = None) -> Dict[str, Any]:
    """Run :func:`prep_worker` once in a fresh process (the code of ``tree`` if given)."""
    env = dict(os.environ)
    if tree is not None:
        env['PYTHONPATH'] = os.pathsep.join([str(tree), env.get('PYTHONPATH', '')])
    proc = subprocess.run([sys.executable, str(entry), '--prep-worker', str(path),
                           '--resolution', repr(resolution), '--repeats', str(repeats)],
                          capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        raise RuntimeError(f'the preparation worker failed: {proc.stderr.strip()[-400:]}')
    result: Dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    return result


def _combine(runs: List[Dict[str, Any]], size: Tuple[int, int]) -> Dict[str, Any]:
    """Return the figures of :func:`measure_ready` from the workers' results."""
    res = dict(runs[0])
    ready = [[c + p for c, p in zip(r['convert_s'], r['prepare_s'])] for r in runs]
    res.update(size=size, processes=len(runs), cold_s=[r[0] for r in ready],
               warm_s=[t for r in ready for t in r[1:]],
               growth_mb=max(r['growth_mb'] for r in runs),
               convert_s=[c for r in runs for c in r['convert_s']],
               prepare_s=[p for r in runs for p in r['prepare_s']])
    res.update(ready_median_s=float(np.median(res['cold_s'])),
               convert_median_s=float(np.median(res['convert_s'])))
    if all('reference_s' in r for r in runs):
        res['reference_s'] = float(np.median([r['reference_s'] for r in runs]))
        res['ready_over_reference'] = res['ready_median_s'] / res['reference_s']
    return res


def measure_ready(values: np.ndarray, resolution: float, processes: int, repeats: int
                  ) -> Dict[str, Any]:
    """
    Run :func:`prep_worker` on ``values`` in ``processes`` fresh Python processes.

    The first run of each process is a *cold* one, as for the first map a node receives
    (the memory comes fresh from the operating system); the verdict is on their median. The
    later runs of a process reuse freed memory (*warm*, as for a map replacing another).

    Returns
    -------
    dict
        The first worker's figures (memory: the largest growth of all), ``cold_s`` and
        ``warm_s`` (ready = conversion + preparation, in s), ``ready_median_s`` (median of
        ``cold_s``), ``convert_median_s``, ``size`` (cols, rows), ``reference_s`` (median
        of the workers' :func:`reference_work`) and ``ready_over_reference``.

    """
    return compare_ready(values, resolution, processes, repeats, [None])[0]


def compare_ready(values: np.ndarray, resolution: float, processes: int, repeats: int,
                  trees: Sequence[Optional[Path]]) -> List[Dict[str, Any]]:
    """
    :func:`measure_ready` for the code of each of ``trees`` (None: this one), alternated.

    Process ``k`` of every tree runs before process ``k + 1`` of any, so that a change of the
    machine's speed during the run falls on all of them alike. A worker of a revision without
    :func:`reference_work` gets it timed in this process right after it.
    """
    runs: List[List[Dict[str, Any]]] = [[] for _ in trees]
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / 'map.npy'
        np.save(path, values)
        for _ in range(max(1, processes)):
            for k, tree in enumerate(trees):
                entry = ENTRY if tree is None else tree / 'bench' / 'maps.py'
                run = _worker(path, resolution, repeats, entry, tree)
                if 'reference_s' not in run:           # an older worker: timed here instead
                    run['reference_s'] = reference_work()
                runs[k].append(run)
    rows, cols = values.shape
    return [_combine(r, (cols, rows)) for r in runs]


def _checkout(revision: str, folder: Path) -> Path:
    """Extract ``revision`` of this repository into ``folder`` (``git archive``)."""
    archive = subprocess.run(['git', '-C', str(REPO_ROOT), 'archive', '--format=tar', revision],
                             capture_output=True, check=True)
    subprocess.run(['tar', '-x', '-C', str(folder)], input=archive.stdout, check=True)
    return folder


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line: ``python bench/map_prep.py [--base REV] [--processes N] [--out DIR]``."""
    parser = argparse.ArgumentParser(description='The maps of issue 16 ready to plan.')
    parser.add_argument('--base', default=None, help='also measure this git revision')
    parser.add_argument('--processes', type=int, default=5, help='fresh processes per map (5)')
    parser.add_argument('--repeats', type=int, default=3, help='runs per process (3)')
    parser.add_argument('--out', type=Path, default=None, help='folder of prep.json')
    parser.add_argument('--deadlines', action='store_true',
                        help='how late PreparedMap.prepare returns past its deadline')
    args = parser.parse_args(argv)
    import map_set
    maps = [('1,000 x 1,700', map_set.warehouse(7, 30.0, 51.0, 0.03).values, 0.03),
            ('4,000 x 4,000', big_values()[0], 0.05)]
    if args.deadlines:
        budgets = (0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5)
        lines = []
        for label, values, resolution in maps:
            grid = OccupancyMap.from_values(values, resolution, (0.0, 0.0, 0.0))
            res = deadline_sweep(grid, budgets, args.repeats)
            late = np.array(res['overrun_ms'])
            lines.append([label, f"{res['timeouts']} of {res['calls']}",
                          fmt(float(np.median(late)), 2), fmt(float(np.percentile(late, 90)), 2),
                          fmt(float(late.max()), 2), f"{res['within']} of {res['timeouts']}"])
        print(table(['map', 'timed out', 'overrun median ms', 'p90', 'max',
                     'within max(2 ms, 5 %)'], lines))
        return 0
    with tempfile.TemporaryDirectory() as folder:
        trees: List[Optional[Path]] = [None]
        names = ['this tree']
        if args.base:
            trees.insert(0, _checkout(args.base, Path(folder)))
            names.insert(0, args.base)
        found: Dict[str, Any] = {}
        rows = []
        for label, values, resolution in maps:
            print(f'  {label}: {len(trees)} x {args.processes} processes', flush=True)
            for name, res in zip(names, compare_ready(values, resolution, args.processes,
                                                      args.repeats, trees)):
                found[f'{label} {name}'] = res
                rows.append([label, name, fmt(res['ready_median_s'], 3),
                             fmt(min(res['cold_s']), 3),
                             fmt(float(np.median(res['warm_s'])), 3) if res['warm_s'] else '-',
                             fmt(1e3 * res['convert_median_s'], 1),
                             fmt(res.get('ready_over_reference', float('nan')), 2),
                             fmt(res['growth_mb'], 0), fmt(res['kept_mb'], 0)])
    print(table(['map', 'code', 'ready s (median cold)', 'min', 'warm median',
                 'conversion ms', 'ready / reference', 'peak growth MiB', 'kept MiB'], rows))
    reference = np.median([r['reference_s'] for r in found.values() if 'reference_s' in r])
    print(f'reference: numpy sort of 2**22 floats, median {1e3 * reference:.1f} ms')
    path = out_dir(args.out) / 'prep.json'
    path.write_text(json.dumps(found, indent=1))
    print(f'  wrote {path}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
