"""
Smoke tests of the pyastar2d comparison (bench/astar_compare.py) without pyastar2d.

pyastar2d is an optional extra of the bench: these tests check the parts that are ours (the
grid it is given, the line-of-sight pull, the summary) with a breadth-first stand-in for its
query, and that the script says how to install it when it is missing.
"""

import importlib
import math
from pathlib import Path
import sys

from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.core.grid import PreparedMap
import numpy as np
import pytest

BENCH_DIR = Path(__file__).resolve().parents[2] / 'bench'
OWN_MODULES = ('astar_compare', 'map_set', 'common', 'maps', 'map_prep', 'map_plot', 'targets',
               'metrics', 'scene_set', 'shortening', 'unsolvable')


@pytest.fixture
def bench(monkeypatch):
    """Return the module ``astar_compare`` (bench/ on sys.path as for a script)."""
    monkeypatch.syspath_prepend(str(BENCH_DIR))
    yield importlib.import_module('astar_compare')
    for name in OWN_MODULES:
        sys.modules.pop(name, None)


class Breadth:
    """A stand-in for pyastar2d: an 8-connected breadth-first path over finite weights."""

    @staticmethod
    def astar_path(weights, start, goal, allow_diagonal):
        assert allow_diagonal and weights.dtype == np.float32
        rows, cols = weights.shape
        before = {start: None}
        frontier = [start]
        while frontier and goal not in before:
            ahead = []
            for r, c in frontier:
                for dr in (-1, 0, 1):
                    for dc in (-1, 0, 1):
                        cell = (r + dr, c + dc)
                        if (0 <= cell[0] < rows and 0 <= cell[1] < cols and cell not in before
                                and math.isfinite(weights[cell])):
                            before[cell] = (r, c)
                            ahead.append(cell)
            frontier = ahead
        if goal not in before:
            return None
        path = [goal]
        while before[path[-1]] is not None:
            path.append(before[path[-1]])
        return np.array(path[::-1], dtype=np.int32)


def l_corridor():
    """Return a 3 m x 2 m map at 0.05 m with a wall that leaves a way round its end."""
    occupied = np.zeros((40, 60), dtype=bool)
    occupied[:28, 28:32] = True
    return PreparedMap(OccupancyMap(occupied, 0.05))


def test_the_grid_is_the_planners_inflated_map(bench):
    prepared = l_corridor()
    free = bench.free_cells(prepared, 0.3)
    assert free.shape == (40, 60)
    centre = (np.indices((40, 60)) + 0.5) * 0.05
    occupied = np.argwhere(prepared.grid.occupied) + 0.5
    gaps = np.hypot(centre[0][..., None] - occupied[:, 0] * 0.05,
                    centre[1][..., None] - occupied[:, 1] * 0.05).min(axis=-1)
    edge = np.minimum.reduce([centre[0], 2.0 - centre[0], centre[1], 3.0 - centre[1]])
    truth = (np.minimum(gaps, edge + 0.025) - 0.05 * math.sqrt(0.5) >= 0.3 - 1e-9)
    assert (free == truth).all()
    assert bench.cell_of(prepared, (1.01, 0.52)) == (10, 20)


def test_the_pull_keeps_line_of_sight_and_shortens(bench):
    prepared = l_corridor()
    free = bench.free_cells(prepared, 0.2)
    path = Breadth.astar_path(np.where(free, 1.0, np.inf).astype(np.float32), (5, 10), (5, 50),
                              True)
    taut = bench.pull(free, path)
    assert (taut[0] == path[0]).all() and (taut[-1] == path[-1]).all()
    assert 3 <= len(taut) < len(path)
    for a, b in zip(taut[:-1], taut[1:]):             # a move of the path, or a sight line
        assert np.abs(b - a).max() <= 1 or bench.visible(free, a, b[None, :])[0]
    assert not bench.visible(free, taut[0], taut[-1][None, :])[0]   # the wall is in the way
    start, goal = (0.525, 0.275), (2.525, 0.275)
    pulled = bench.polyline_length(bench.to_world(prepared, taut, start, goal))
    unpulled = bench.polyline_length(bench.to_world(prepared, path, start, goal))
    assert pulled < unpulled


def test_the_comparison_runs_with_a_stand_in(bench):
    map_set = importlib.import_module('map_set')
    spec = map_set.MapSpec('office', 'office_0_20x15_0.05', (0, 20.0, 15.0, 0.05), 1, 1)
    bench_maps = map_set.build(seed=2, verbose=False, only=[spec])
    rows = bench.compare(bench_maps, PlannerConfig(), 1, Breadth)
    res = bench.summary(rows)
    assert res['pairs'] == len(rows) == 2 and res['both_solved'] == 2
    assert all(r['pulled_m'] <= r['astar_m'] for r in rows)
    assert 0.9 < res['pulled_over_reference']['max'] < 1.2
    text = bench.report(res)
    assert 'ours / (pyastar2d + pull), ratio of the medians' in text


def test_without_pyastar2d_the_script_says_how_to_install_it(bench, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, 'pyastar2d', None)
    assert bench.main(['--quick']) == 2
    assert 'make bench-astar' in capsys.readouterr().out
