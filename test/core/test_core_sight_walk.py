"""
The fast forms of a grid's line of sight and of the route's shortcut fans, against plain ones.

:meth:`~apf_dwa_planner.core.cells.Grid.sight` walks flags framed by a row and a column of
blocked cells and remembers its answers; here it is compared with the plain walk (row and
column bounds checked at every step) on segments through centres, along the lines between
cells and through their corners, and off the grid, where floating point decides ties.
"""

import math

from apf_dwa_planner.core.cells import Grid
from apf_dwa_planner.core.navfunction import SightShortcuts
import numpy as np
import pytest


def plain_sight(grid, a, b):
    """Line of sight by the plain walk: the cells visited one by one, bounds checked each time."""
    flags = grid.firm.astype(int) + grid.optimistic
    dx = (grid.xs[-1] - grid.xs[0]) / (grid.cols - 1) if grid.cols > 1 else 1.0
    dy = (grid.ys[-1] - grid.ys[0]) / (grid.rows - 1) if grid.rows > 1 else 1.0
    u0, v0 = (a.real - grid.xs[0]) / dx, (a.imag - grid.ys[0]) / dy
    u1, v1 = (b.real - grid.xs[0]) / dx, (b.imag - grid.ys[0]) / dy
    col, row = math.floor(u0 + 0.5), math.floor(v0 + 0.5)
    end = (math.floor(v1 + 0.5), math.floor(u1 + 0.5))

    def inside(r, c):
        return 0 <= r < grid.rows and 0 <= c < grid.cols

    if not (inside(row, col) and inside(*end)):
        return -1
    met = [flags[row, col], flags[end]]
    du, dv = u1 - u0, v1 - v0
    sc, sr = (1 if du > 0 else -1), (1 if dv > 0 else -1)
    tc = (col + 0.5 * sc - u0) / du if du else math.inf
    tr = (row + 0.5 * sr - v0) / dv if dv else math.inf
    gc, gr = (abs(1.0 / du) if du else math.inf), (abs(1.0 / dv) if dv else math.inf)
    left = abs(end[1] - col) + abs(end[0] - row)
    while left > 0:
        across, up = int(tc <= tr), int(tr <= tc)   # both: through a corner, to the diagonal cell
        if across:
            col, tc = col + sc, tc + gc
        if up:
            row, tr = row + sr, tr + gr
        left -= across + up
        if not inside(row, col):
            return -1
        met.append(flags[row, col])
    low = min(met)
    return -1 if low == 0 else 1 if low == 2 else 0


def grid_of(rows, cols, cell, origin, rng):
    """Return a grid of ``rows x cols`` centres ``cell`` apart with random flags."""
    x, y = origin
    box = (x, y, x + cell * (cols - 1), y + cell * (rows - 1))
    grid = Grid(box, cell, lambda xs, ys, cap: (np.zeros((len(ys), len(xs))),) * 2, 0.0)
    grid.optimistic = rng.random((grid.rows, grid.cols)) < 0.9
    grid.firm = grid.optimistic & (rng.random((grid.rows, grid.cols)) < 0.8)
    return grid


def awkward_point(grid, rng):
    """Return a centre, a point on a line between cells or a corner of four, or one near."""
    kind = rng.integers(3)
    if kind == 0:
        return complex(rng.choice(grid.xs), rng.choice(grid.ys))
    if kind == 1:
        i, j = rng.integers(-1, [grid.cols + 1, grid.rows + 1])
        half = rng.random(2) < 0.7
        return complex(grid.xs[0] + (i + 0.5 * half[0]) * grid.cell,
                       grid.ys[0] + (j + 0.5 * half[1]) * grid.cell)
    return complex(rng.uniform(grid.xs[0] - grid.cell, grid.xs[-1] + grid.cell),
                   rng.uniform(grid.ys[0] - grid.cell, grid.ys[-1] + grid.cell))


@pytest.mark.parametrize('seed', range(8))
def test_the_framed_walk_answers_as_the_plain_walk(seed):
    rng = np.random.default_rng(seed)
    rows, cols = rng.integers(1, 14, 2)
    cell = float(rng.choice([0.1, 0.25, 0.3, 1.0]))
    grid = grid_of(rows, cols, cell, rng.uniform(-3.0, 3.0, 2), rng)
    seen = {1: 0, 0: 0, -1: 0}
    for k in range(600):
        a, b = awkward_point(grid, rng), awkward_point(grid, rng)
        if k % 7 == 0:
            b = complex(a.real, b.imag)           # along a column
        elif k % 7 == 1:
            b = complex(b.real, a.imag)           # along a row
        want = plain_sight(grid, a, b)
        assert grid.sight(a, b) == want
        assert grid.sight(a, b) == want           # remembered
        seen[want] += 1
    assert seen[-1] > 0


def test_a_full_memory_of_sights_starts_again(monkeypatch):
    monkeypatch.setattr('apf_dwa_planner.core.cells.SIGHT_MEMO', 5)
    rng = np.random.default_rng(3)
    grid = grid_of(9, 11, 1.0, (0.0, 0.0), rng)
    ends = [awkward_point(grid, rng) for _ in range(40)]
    for a, b in zip(ends, ends[1:]):
        assert grid.sight(a, b) == plain_sight(grid, a, b)
        assert len(grid._sights) <= 5


def test_centres_are_the_lattice_points():
    grid = grid_of(7, 5, 0.3, (-1.1, 2.2), np.random.default_rng(0))
    for row in range(grid.rows):
        for col in range(grid.cols):
            assert grid.centre(row, col) == complex(grid.xs[col], grid.ys[row])


class Exact:
    """Stands in for a field's shortcut tests: records what it is asked."""

    margin, listed, chains = 0.1, [], []

    def __init__(self):
        self.asked = []

    def fan(self, anchor, targets):
        self.asked.append(targets.copy())
        return np.arange(len(targets)) % 2 == 0


def test_a_fan_asks_the_exact_tests_only_where_the_cells_cannot_tell():
    rng = np.random.default_rng(5)
    grid = grid_of(12, 12, 1.0, (0.0, 0.0), rng)
    for _ in range(50):
        anchor = awkward_point(grid, rng)
        targets = np.array([awkward_point(grid, rng) for _ in range(int(rng.integers(0, 12)))],
                           dtype=np.complex128)
        exact = Exact()
        clear = SightShortcuts(grid, exact, lambda: None).fan(anchor, targets)
        sights = np.array([plain_sight(grid, anchor, t) for t in targets], dtype=int)
        doubt = sights == 0
        want = sights == 1
        want[doubt] = np.arange(doubt.sum()) % 2 == 0
        assert clear.dtype == bool and clear.shape == targets.shape
        assert (clear == want).all()
        assert len(exact.asked) == int(doubt.any())
        if doubt.any():
            assert (exact.asked[0] == targets[doubt]).all()


def plain_index(grid, p):
    """Row and column by numpy's searchsorted, clipped, then the nearer of the two sides."""
    def nearest(axis, value):
        if len(axis) == 1:
            return 0
        k = int(np.clip(np.searchsorted(axis, value), 1, len(axis) - 1))
        return k - 1 if abs(axis[k - 1] - value) <= abs(axis[k] - value) else k
    return nearest(grid.ys, p.imag), nearest(grid.xs, p.real)


@pytest.mark.parametrize('seed', range(4))
def test_the_closest_centre_is_found_as_by_searchsorted(seed):
    rng = np.random.default_rng(seed)
    rows, cols = rng.integers(1, 9, 2)
    grid = grid_of(rows, cols, float(rng.choice([0.1, 0.3, 1.0])), rng.uniform(-3.0, 3.0, 2),
                   rng)
    points = [awkward_point(grid, rng) for _ in range(300)]
    odd = [math.inf, -math.inf, math.nan, 0.0, -0.0, 1e300]
    points += [complex(x, y) for x in odd for y in odd]
    for p in points + [np.complex128(p) for p in points[:20]]:
        assert grid.index(p) == plain_index(grid, p)
