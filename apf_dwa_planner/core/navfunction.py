"""
The navigation function of a map's escape: NF1 over a grid, its pulled route, its window.

:class:`Navigation` is the distance to the goal along the grid's conservative cells (a
wavefront from the cells that see the goal, grown on demand); :func:`pull` pulls a descent
of it straight over the grid's firm cells, and :class:`SightShortcuts` gives the route's
shortcut tests (the cells first, exact tests where they cannot tell); :func:`window_box`
is the part of a large map that holds every path up to a length, and :func:`encloses`
tells whether two paths go different ways round an obstacle. The escape that uses them
is :mod:`~apf_dwa_planner.core.navigation`.
"""

from __future__ import annotations

import math
from typing import Callable, List, Tuple

from apf_dwa_planner.core.cells import Grid
from apf_dwa_planner.core.cells import SIGHT_MEMO
from apf_dwa_planner.core.field import Box
from apf_dwa_planner.core.field import Shortcuts
from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.waves import Flood
import numpy as np

DETOUR = 0.5
"""Rise in m on the navigation function beyond which an APF run counts as a detour."""

Cell = Tuple[int, int]


def window_box(q: complex, goal: complex, length: float, full: Box, pad: float, snap: float
               ) -> Box:
    """
    Return the part of ``full`` that holds every path from ``q`` to ``goal`` of ``length``.

    The bounding box of the ellipse with foci ``q`` and ``goal`` whose points lie ``length``
    away from both together (no such path leaves it), grown by ``pad`` and then to
    multiples of ``snap`` (m), cut to ``full``.
    """
    half = 0.5 * max(length, abs(goal - q))
    focus = 0.5 * abs(goal - q)
    minor = math.sqrt(max(half * half - focus * focus, 0.0))
    axis = goal - q
    angle = math.atan2(axis.imag, axis.real)   # cmath.phase raises on a subnormal angle
    ex = math.hypot(half * math.cos(angle), minor * math.sin(angle))
    ey = math.hypot(half * math.sin(angle), minor * math.cos(angle))
    centre = 0.5 * (q + goal)
    return (max(full[0], math.floor((centre.real - ex - pad) / snap) * snap),
            max(full[1], math.floor((centre.imag - ey - pad) / snap) * snap),
            min(full[2], math.ceil((centre.real + ex + pad) / snap) * snap),
            min(full[3], math.ceil((centre.imag + ey + pad) / snap) * snap))


def route_length(corners: List[complex]) -> float:
    """Return the length in m of the polyline through ``corners``."""
    return sum(abs(b - a) for a, b in zip(corners, corners[1:]))


class Navigation:
    """
    Distance to the goal along the map (NF1) over the conservative cells of a grid.

    The wavefront from the goal grows on demand (:meth:`reach`): far enough to reach the
    robot and :data:`DETOUR` beyond, which is all that the escape compares; cells beyond
    count as not reached (``inf``), that is, as higher than anything compared.

    Parameters
    ----------
    grid : Grid
        The cells, with their conservative flags.
    targets : list of (int, int)
        Conservative cells joined to the goal by a clear segment.
    deadline : callable
        Called every few waves; raises to stop.

    """

    def __init__(self, grid: Grid, targets: List[Cell], deadline: Callable[[], None]
                 ) -> None:
        self.grid = grid
        self.flood = Flood(grid.conservative, targets, octagonal=True)
        self.deadline = deadline

    def reach(self, sources: List[Cell]) -> List[Cell]:
        """
        Grow the flood to the first of ``sources`` and :data:`DETOUR` beyond it.

        Returns the sources reached (empty when the flood ran out first: no way on the
        conservative cells).
        """
        flood, waves = self.flood, self.flood.waves
        flood.grow(sources, deadline=self.deadline)
        found = [int(waves[c]) for c in sources]
        reached = [c for c, wave in zip(sources, found) if wave >= 0]
        if reached:
            low = min(wave for wave in found if wave >= 0)
            flood.grow(until=low + math.ceil(DETOUR / self.grid.cell) + 3,
                       deadline=self.deadline)
        return reached

    def at(self, points: ComplexArray) -> FloatArray:
        """Return the navigation function at the cells nearest to many points (m)."""
        waves = self.flood.flat(*self.grid.indices(points))
        return np.where(waves >= 0, waves * self.grid.cell, np.inf)

    def value(self, p: complex) -> float:
        """Return the navigation function at the cell nearest to ``p`` (m)."""
        return float(self.at(np.array([p]))[0])

    def cost(self, cell: Cell) -> float:
        """Return the navigation function at a cell (m; ``inf`` where not reached)."""
        waves = int(self.flood.waves[cell])
        return waves * self.grid.cell if waves >= 0 else math.inf

    def descent(self, source: Cell) -> List[Cell]:
        """Cells from a reached ``source`` down to a target (steepest descent of the waves)."""
        return self.flood.path(source)[::-1]


def pull(grid: Grid, polyline: List[complex], deadline: Callable[[], None]) -> List[int]:
    """
    Pull a polyline straight over the grid's firm cells: the indices of the points kept.

    From each point kept, the next is the farthest in sight
    (:meth:`~apf_dwa_planner.core.cells.Grid.sight` over firm cells) found by doubling the
    step ahead until a point is out of sight, then halving the interval between the last in
    sight and the first out of it (consecutive points are taken to be in sight, as the
    cells of a descent are). The legs kept are in sight: they keep the grid's margin with a
    micrometre to spare.
    """
    keep, last = [0], len(polyline) - 1
    while keep[-1] < last:
        deadline()
        anchor = keep[-1]
        seen, step = anchor + 1, 1
        ahead = min(anchor + 2, last)
        while ahead > seen and grid.sight(polyline[anchor], polyline[ahead]) == 1:
            seen = ahead
            step *= 2
            ahead = min(anchor + 1 + step, last)
        while ahead - seen > 1:                     # seen in sight, ahead not
            middle = (seen + ahead) // 2
            if grid.sight(polyline[anchor], polyline[middle]) == 1:
                seen = middle
            else:
                ahead = middle
        keep.append(seen)
    return keep


class SightShortcuts:
    """
    The route's shortcut tests: the grid's line of sight first, the rectangle test after.

    A shortcut over firm cells keeps the margin by
    :data:`~apf_dwa_planner.core.cells.FIRM` more at every point, so it passes the
    rectangle test with the route's micrometre to spare; one through a cell that is not
    optimistic comes closer than the margin to an obstacle and fails it (the route's points
    keep the margin) (:meth:`~apf_dwa_planner.core.cells.Grid.sight`). Only the others are
    tested exactly: the answers are those of the exact tests. The grid keeps the exact
    answers (:attr:`~apf_dwa_planner.core.cells.Grid.exact_answers`, up to
    :data:`~apf_dwa_planner.core.cells.SIGHT_MEMO` of them): a grid serves the field it was
    built from alone (a plan's, or a prepared map's without circles, whose map alone
    answers), and later routes ask some shortcuts again.

    Parameters
    ----------
    grid : Grid
        The navigation function's grid (its margin the plan's).
    exact : Shortcuts
        The field's tests, with the route's margin.
    deadline : callable
        Called before every fan; raises to stop.

    """

    def __init__(self, grid: Grid, exact: Shortcuts, deadline: Callable[[], None]) -> None:
        self.grid = grid
        self.exact = exact
        self.deadline = deadline
        self.margin = exact.margin
        self.listed = exact.listed
        self.chains = exact.chains

    def fan(self, anchor: complex, targets: ComplexArray) -> BoolArray:
        """Which shortcuts ``anchor -> targets[k]`` pass the rectangle test."""
        self.deadline()
        sight = self.grid.sight
        ends = targets.tolist()
        seen = [sight(anchor, t) for t in ends]
        clear = np.array([s == 1 for s in seen], dtype=bool)
        if 0 in seen:
            # The exact answers that the grid keeps for its field, the others asked.
            known = self.grid.exact_answers
            margin = self.margin
            answers = [known.get((anchor, ends[k], margin)) if s == 0 else True
                       for k, s in enumerate(seen)]
            ask = [k for k, s in enumerate(seen) if s == 0 and answers[k] is None]
            if ask:
                if len(known) >= SIGHT_MEMO:
                    known.clear()
                for k, passed in zip(ask, self.exact.fan(anchor, targets[ask]).tolist()):
                    answers[k] = known[(anchor, ends[k], margin)] = passed
            doubt = [k for k, s in enumerate(seen) if s == 0]
            clear[doubt] = [answers[k] for k in doubt]
        return clear

    def keep_near(self, points: List[complex], slack: float) -> None:
        """List the obstacles near ``points`` (the exact tests')."""
        self.exact.keep_near(points, slack)
        self.listed = self.exact.listed

    def verify(self, path: FloatArray) -> bool:
        """Whether every segment of ``path`` passes the contract's test (exactly)."""
        return self.exact.verify(path)


def encloses(grid: Grid, loop: ComplexArray) -> bool:
    """
    Whether a cell that is not optimistic has its centre inside a closed polygon.

    Inside by the even-odd rule: a centre is inside when a ray from it towards ``-x``
    crosses the polygon's edges an odd number of times (an edge counts for the rows in
    ``[min(y), max(y))`` of its ends). When the polygon is made of two paths that keep
    the margin, such a cell is near an obstacle that lies inside too (the paths cannot
    cross what keeps it within the margin): the two go different ways round it.

    Parameters
    ----------
    grid : Grid
        The cells.
    loop : ndarray of complex, shape (K,)
        The polygon's vertices in m (closed from the last back to the first).

    Returns
    -------
    bool

    """
    if len(loop) < 3:
        return False
    a = loop
    b = np.roll(loop, -1)
    y0, y1 = np.minimum(a.imag, b.imag), np.maximum(a.imag, b.imag)
    # Rows whose centre line y = ys[r] each edge crosses: y0 <= ys[r] < y1.
    r0 = np.searchsorted(grid.ys, y0, 'left')
    r1 = np.searchsorted(grid.ys, y1, 'left')
    count = r1 - r0
    edge = np.repeat(np.arange(len(a)), count)
    row = r0[edge] + (np.arange(len(edge)) - np.repeat(np.cumsum(count) - count, count))
    if len(row) == 0:
        return False
    ya, yb = a.imag[edge], b.imag[edge]
    x = a.real[edge] + (grid.ys[row] - ya) * (b.real[edge] - a.real[edge]) / (yb - ya)
    col = np.searchsorted(grid.xs, x, 'right')        # first centre right of the crossing
    low_r, high_r = int(row.min()), int(row.max()) + 1
    low_c, high_c = int(col.min()), min(int(col.max()), grid.cols)
    if high_c <= low_c:
        return False
    flips = np.zeros((high_r - low_r, high_c - low_c + 1), dtype=np.int32)
    np.add.at(flips, (row - low_r, np.minimum(col, high_c) - low_c), 1)
    inside = (np.cumsum(flips, axis=1)[:, :-1] & 1).astype(bool)
    return bool((inside & ~grid.optimistic[low_r:high_r, low_c:high_c]).any())
