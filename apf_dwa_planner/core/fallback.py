"""
The grid check behind every "no path" verdict, and the last-resort path when it disagrees.

The boundary-following escape concludes that the goal is unreachable when a boundary closes
on itself or a wall runs from border to border. Those conclusions rest on the follower's
steps, so before they are reported they are checked on a grid of cells of side ``cell``:

* *Optimistic* cells are those whose centre has a clearance of at least
  ``safety_margin - cell / sqrt(2)``: every point of a path that keeps the margin lies in
  such a cell, and consecutive points lie in 8-connected cells. When no chain of optimistic
  cells joins the robot to the goal, no path exists: the verdict is confirmed.
* *Conservative* cells are those whose centre has a clearance of at least
  ``safety_margin + cell / sqrt(2)``: the segment between two 8-connected conservative
  centres keeps the margin. When the optimistic grid connects the robot to the goal, the
  fallback walks a breadth-first chain of conservative cells, pulled straight where the
  rectangle test allows, and in steps of at most ``step_size``.

The grid covers ``world_bounds`` or, in an unbounded world, the box around the start, the
goal and the inflated obstacles with a free ring of cells around it, so that no way round
is cut off. Its cell is half a step, coarsened to keep at most :data:`MAX_CELLS` cells.
"""

from __future__ import annotations

import math
from typing import Callable, List, Optional, Tuple

from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import FloatArray
import numpy as np
import numpy.typing as npt

MAX_CELLS = 1_000_000
"""Largest number of grid cells; a larger world gets coarser cells."""

ClearanceFn = Callable[[FloatArray, FloatArray, float], FloatArray]
"""``f(xs, ys, cap)``: clearance in m at the grid points (xs along columns, ys along rows),
shape (len(ys), len(xs)); values above ``cap`` may be reported as ``cap``."""

_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


class Grid:
    """
    Cell centres over a box, with the clearance of every centre.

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

    """

    def __init__(self, box: Tuple[float, float, float, float], cell: float,
                 clearance: ClearanceFn, margin: float) -> None:
        xmin, ymin, xmax, ymax = box
        width, height = xmax - xmin, ymax - ymin
        cell = max(cell, math.sqrt(max(width, cell) * max(height, cell) / MAX_CELLS))
        # Centres spread evenly over the box, the outer ones on its border, at most ``cell``
        # apart.
        self.cols = int(math.ceil(width / cell)) + 1
        self.rows = int(math.ceil(height / cell)) + 1
        self.xs = np.linspace(xmin, xmax, self.cols)
        self.ys = np.linspace(ymin, ymax, self.rows)
        self.cell = max(width / max(self.cols - 1, 1), height / max(self.rows - 1, 1), 1e-12)
        reach = self.cell * math.sqrt(0.5)
        self.clearance = clearance(self.xs, self.ys, margin + 2.0 * reach)
        self.optimistic: BoolArray = self.clearance >= margin - reach
        self.conservative: BoolArray = self.clearance >= margin + reach

    def index(self, p: complex) -> Tuple[int, int]:
        """Row and column of the centre closest to ``p``."""
        col = int(np.clip(np.searchsorted(self.xs, p.real), 1, self.cols - 1)) \
            if self.cols > 1 else 0
        row = int(np.clip(np.searchsorted(self.ys, p.imag), 1, self.rows - 1)) \
            if self.rows > 1 else 0
        if self.cols > 1 and abs(self.xs[col - 1] - p.real) <= abs(self.xs[col] - p.real):
            col -= 1
        if self.rows > 1 and abs(self.ys[row - 1] - p.imag) <= abs(self.ys[row] - p.imag):
            row -= 1
        return row, col

    def centre(self, row: int, col: int) -> complex:
        """Return the centre of a cell as ``x + 1j * y``."""
        return complex(self.xs[col], self.ys[row])


def _dilate(mask: BoolArray) -> BoolArray:
    """Cells 8-connected to ``mask`` (including it)."""
    out = mask.copy()
    out[1:, :] |= mask[:-1, :]
    out[:-1, :] |= mask[1:, :]
    grown = out.copy()
    grown[:, 1:] |= out[:, :-1]
    grown[:, :-1] |= out[:, 1:]
    return grown


def wavefront(free: BoolArray, sources: List[Tuple[int, int]],
              targets: Optional[List[Tuple[int, int]]] = None,
              deadline: Optional[Callable[[], None]] = None) -> npt.NDArray[np.int32]:
    """
    Breadth-first distances (in 8-connected moves) from ``sources`` over ``free`` cells.

    Parameters
    ----------
    free : ndarray of bool, shape (R, C)
        Cells that may be entered.
    sources : list of (int, int)
        Start cells (entered whether free or not).
    targets : list of (int, int), optional
        Stop as soon as one of these cells is reached.
    deadline : callable, optional
        Called every few waves; raises to stop the search.

    Returns
    -------
    ndarray of int32, shape (R, C)
        Moves from the nearest source; -1 where not reached.

    """
    dist = np.full(free.shape, -1, dtype=np.int32)
    frontier = np.zeros(free.shape, dtype=bool)
    for row, col in sources:
        frontier[row, col] = True
    dist[frontier] = 0
    seen = frontier.copy()
    wave = 0
    goal_rows = [t[0] for t in targets] if targets else []
    goal_cols = [t[1] for t in targets] if targets else []
    while frontier.any():
        if goal_rows and seen[goal_rows, goal_cols].any():
            break
        wave += 1
        if deadline is not None and wave % 16 == 0:
            deadline()
        frontier = _dilate(frontier) & free & ~seen
        seen |= frontier
        dist[frontier] = wave
    return dist


def cell_path(dist: npt.NDArray[np.int32], target: Tuple[int, int]) -> List[Tuple[int, int]]:
    """Cells from a source to ``target`` down the wavefront distances (target last)."""
    rows, cols = dist.shape
    path = [target]
    row, col = target
    while dist[row, col] > 0:
        here = dist[row, col]
        for dr, dc in _NEIGHBOURS:
            r, c = row + dr, col + dc
            if 0 <= r < rows and 0 <= c < cols and dist[r, c] == here - 1:
                row, col = r, c
                break
        path.append((row, col))
    return path[::-1]
