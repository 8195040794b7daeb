"""
Grids of cells over the obstacles.

:class:`Grid` lays cells of one size over a box and flags every centre by its clearance:
*optimistic* where a path that keeps the margin may pass (the centre's clearance at least
``safety_margin - cell / sqrt(2)``), *conservative* where every point of the cell keeps the
margin (at least ``safety_margin + cell / sqrt(2)``). The breadth-first waves over a grid's
cells are :mod:`~apf_dwa_planner.core.waves`. The grid check behind every "no path" verdict
(:mod:`~apf_dwa_planner.core.fallback`) and the navigation function of the escape on a map
(:mod:`~apf_dwa_planner.core.navigation`) are built from them.
"""

from __future__ import annotations

from bisect import bisect_left
import math
from typing import Callable, cast, Dict, List, Optional, Tuple

from apf_dwa_planner.core.field import Box
from apf_dwa_planner.core.field import Field
from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import FloatArray
import numpy as np
import numpy.typing as npt

MAX_CELLS = 1_000_000
"""Largest number of grid cells; a larger world gets coarser cells."""

BAND_CELLS = 10_000
"""Cells whose clearance is computed at once, between two looks at the clock."""

ClearanceFn = Callable[[FloatArray, FloatArray, float], Tuple[FloatArray, FloatArray]]
"""``f(xs, ys, cap)``: lower and upper bounds of the clearance in m at the grid points (xs
along columns, ys along rows), shape (len(ys), len(xs)), values above ``cap`` possibly
reported as ``cap`` (:meth:`~apf_dwa_planner.core.field.Field.grid_clearance`)."""


FIRM = 1e-5
"""Clearance in m beyond the margin that every point of a *firm* cell keeps."""

SIGHT_MEMO = 50_000
"""Answers of :meth:`Grid.sight` a grid keeps (all are forgotten when it holds more)."""


def coarsened(box: Box, cell: float) -> float:
    """Return the cell side in m that a :class:`Grid` over ``box`` takes for ``cell``."""
    width, height = box[2] - box[0], box[3] - box[1]
    return max(cell, math.sqrt(max(width, cell) * max(height, cell) / MAX_CELLS))


class Grid:
    """
    Cell centres over a box, with the clearance of every centre.

    Every centre is flagged *optimistic* (a path that keeps the margin may pass it),
    *conservative* (every point of its cell keeps the margin) and *firm* (every point of its
    cell keeps the margin by :data:`FIRM` more, so that a segment over firm cells passes the
    rectangle test with a micrometre to spare: :meth:`sight`).

    Parameters
    ----------
    box : tuple of float
        ``(xmin, ymin, xmax, ymax)`` in m.
    cell : float
        Wanted cell side in m (coarsened to keep at most :data:`MAX_CELLS`).
    clearance : callable
        See :data:`ClearanceFn`.
    margin : float
        Safety margin in m.
    deadline : callable, optional
        Called between bands of :data:`BAND_CELLS` cells; raises to stop.

    """

    def __init__(self, box: Tuple[float, float, float, float], cell: float,
                 clearance: ClearanceFn, margin: float,
                 deadline: Optional[Callable[[], None]] = None) -> None:
        xmin, ymin, xmax, ymax = box
        width, height = xmax - xmin, ymax - ymin
        cell = coarsened(box, cell)
        # Centres spread evenly over the box, the outer ones on its border, at most ``cell``
        # apart.
        self.cols = int(math.ceil(width / cell)) + 1
        self.rows = int(math.ceil(height / cell)) + 1
        self.xs = np.linspace(xmin, xmax, self.cols)
        self.ys = np.linspace(ymin, ymax, self.rows)
        self._xl: List[float] = self.xs.tolist()  # the same centres as Python floats
        self._yl: List[float] = self.ys.tolist()
        self.cell = max(width / max(self.cols - 1, 1), height / max(self.rows - 1, 1), 1e-12)
        reach = self.cell * math.sqrt(0.5)
        self.optimistic: BoolArray = np.zeros((self.rows, self.cols), dtype=bool)
        self.conservative: BoolArray = np.zeros((self.rows, self.cols), dtype=bool)
        self.firm: BoolArray = np.zeros((self.rows, self.cols), dtype=bool)
        self._flags: Optional[bytes] = None
        self._sights: Dict[Tuple[complex, complex], int] = {}
        self.exact_answers: Dict[Tuple[complex, complex, float], bool] = {}
        """The exact tests' answers of shortcuts ``(a, b, margin)`` over the grid's field
        (:class:`~apf_dwa_planner.core.navfunction.SightShortcuts` keeps them)."""
        # The lattice as Python floats (the same values; numpy scalars are slower to add).
        self._x0, self._y0 = self._xl[0], self._yl[0]
        self._dx = float((xmax - xmin) / (self.cols - 1)) if self.cols > 1 else 1.0
        self._dy = float((ymax - ymin) / (self.rows - 1)) if self.rows > 1 else 1.0
        band = max(1, BAND_CELLS // self.cols)
        for r0 in range(0, self.rows, band):
            if deadline is not None:
                deadline()
            lower, upper = clearance(self.xs, self.ys[r0:r0 + band], margin + 2.0 * reach)
            self.optimistic[r0:r0 + band] = upper >= margin - reach
            self.conservative[r0:r0 + band] = lower >= margin + reach
            self.firm[r0:r0 + band] = lower >= margin + reach + FIRM

    def index(self, p: complex) -> Tuple[int, int]:
        """Row and column of the centre closest to ``p`` (the lower of two as close)."""
        return _closest(self._yl, p.imag), _closest(self._xl, p.real)

    def centre(self, row: int, col: int) -> complex:
        """Return the centre of a cell as ``x + 1j * y``."""
        return complex(self._xl[col], self._yl[row])

    def indices(self, points: npt.NDArray[np.complex128]
                ) -> Tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
        """Rows and columns of the centres closest to many points (clipped to the grid)."""
        def nearest(values: FloatArray, axis: FloatArray) -> npt.NDArray[np.intp]:
            if len(axis) == 1:
                return np.zeros(len(values), dtype=np.intp)
            spacing = (axis[-1] - axis[0]) / (len(axis) - 1)
            return np.clip(np.rint((values - axis[0]) / spacing), 0,
                           len(axis) - 1).astype(np.intp)
        return nearest(points.imag, self.ys), nearest(points.real, self.xs)

    def sight(self, a: complex, b: complex) -> int:
        """
        Line of sight over the cells: whether ``a -> b`` keeps the margin, as far as they tell.

        The cells of a centre are the rectangles of the lattice round it (every point of
        one lies within ``cell / sqrt(2)`` of its centre); the segment's cells are visited
        in order, crossing one line of the lattice at a time (a crossing through a corner of
        four cells goes straight to the diagonal one: the other two share only that point
        with the segment). A point outside the grid lies in no cell. The answers are
        remembered by the grid (up to :data:`SIGHT_MEMO` of them): they depend on its flags
        alone, which do not change once it is built, and the route's pull and fans ask some
        segments again, as do later plans on a prepared map.

        Parameters
        ----------
        a, b : complex
            The segment's ends in m.

        Returns
        -------
        int
            ``1`` when every cell on the way is firm: every point of the segment keeps the
            grid's margin by :data:`FIRM` more. ``-1`` when one is not optimistic (or the
            segment leaves the grid): a point of it comes closer than the margin to an
            obstacle, so it fails the rectangle test if its ends keep the margin. ``0``
            when the cells cannot tell.

        """
        key = (a, b)
        known = self._sights.get(key)
        if known is None:
            if len(self._sights) >= SIGHT_MEMO:
                self._sights.clear()
            known = self._sights[key] = self._walk(a, b)
        return known

    def _walk(self, a: complex, b: complex) -> int:
        """Return :meth:`sight` by visiting the cells of ``a -> b`` (see there)."""
        flags = self._flags
        if flags is None:
            # 2: firm, 1: optimistic only, 0: neither (a firm cell is optimistic), in rows of
            # cols + 2 with a frame of 0 round the grid: a walk that leaves the grid moves
            # one row or column at a time, so it meets the frame first and stops there.
            framed = np.zeros((self.rows + 2, self.cols + 2), dtype=np.uint8)
            framed[1:-1, 1:-1] = self.firm.astype(np.uint8) + self.optimistic
            flags = self._flags = framed.tobytes()
        cols, rows, width = self.cols, self.rows, self.cols + 2
        x0, y0, dx, dy = self._x0, self._y0, self._dx, self._dy
        u0, v0 = (a.real - x0) / dx, (a.imag - y0) / dy
        u1, v1 = (b.real - x0) / dx, (b.imag - y0) / dy
        col, row = math.floor(u0 + 0.5), math.floor(v0 + 0.5)
        last_col, last_row = math.floor(u1 + 0.5), math.floor(v1 + 0.5)
        if not (0 <= col < cols and 0 <= row < rows and 0 <= last_col < cols
                and 0 <= last_row < rows):
            return -1
        at = (row + 1) * width + col + 1           # the cell's index in the framed rows
        worst = min(flags[at], flags[(last_row + 1) * width + last_col + 1])
        if worst == 0:
            return -1
        du, dv = u1 - u0, v1 - v0
        step_c, step_r = (1 if du > 0 else -1), (1 if dv > 0 else -1)
        jump_r = width * step_r                    # a row's step in the framed rows
        # Parameter along the segment of the next line between columns (rows), and between
        # consecutive ones.
        next_c = (col + 0.5 * step_c - u0) / du if du else math.inf
        next_r = (row + 0.5 * step_r - v0) / dv if dv else math.inf
        gap_c = abs(1.0 / du) if du else math.inf
        gap_r = abs(1.0 / dv) if dv else math.inf
        remaining = abs(last_col - col) + abs(last_row - row)
        while remaining > 0:
            if next_c < next_r:
                at += step_c
                next_c += gap_c
                remaining -= 1
            elif next_r < next_c:
                at += jump_r
                next_r += gap_r
                remaining -= 1
            else:
                at += step_c + jump_r
                next_c += gap_c
                next_r += gap_r
                remaining -= 2
            flag = flags[at]                       # 0 on the frame: off the grid
            if flag < worst:
                if flag == 0:
                    return -1
                worst = flag
        return 1 if worst == 2 else 0


def _closest(axis: List[float], value: float) -> int:
    """Index of the entry of an increasing ``axis`` closest to ``value`` (the lower of two)."""
    last = len(axis) - 1
    if last == 0:
        return 0
    # The first entry not below the value, as numpy's searchsorted finds it (NaN after all).
    k = min(max(bisect_left(axis, value) if value == value else last, 1), last)
    return k - 1 if abs(axis[k - 1] - value) <= abs(axis[k] - value) else k


def memo_grid(field: Field, box: Box, cell: float, margin: float,
              deadline: Optional[Callable[[], None]] = None) -> Grid:
    """
    Return the :class:`Grid` of ``field`` over ``box``, built once per prepared map.

    A grid depends on its box, cell and margin and on the obstacles alone, so the grids of
    a map without circles besides are kept in its store (:meth:`Field.memo`) and later
    plans on the map take them from there; the others are built for the plan.

    Parameters
    ----------
    field : Field
        The obstacles.
    box, cell, margin, deadline
        As for :class:`Grid`.

    Returns
    -------
    Grid

    """
    store = field.memo()
    key = ('grid', tuple(box), cell, margin)
    if store is not None:
        found = store.get(key)
        if found is not None:
            return cast(Grid, found)
    grid = Grid(box, cell, field.grid_clearance, margin, deadline)
    if store is not None:
        store.put(key, grid)
    return grid
