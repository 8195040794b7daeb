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
is cut off (:func:`grid_box`). Its cell is half a step, coarsened to keep at most
:data:`~apf_dwa_planner.core.cells.MAX_CELLS` cells (:mod:`~apf_dwa_planner.core.cells`).
:func:`walk_grid_path` is the whole check and fallback; the grid,
its floods and :func:`entry_cells` also serve the navigation escape's navigation function.
"""

from __future__ import annotations

from typing import List, Optional, Tuple, TYPE_CHECKING

from apf_dwa_planner.core.cells import Grid
from apf_dwa_planner.core.cells import memo_grid
from apf_dwa_planner.core.field import Box
from apf_dwa_planner.core.field import Field
from apf_dwa_planner.core.geometry import in_bounds
from apf_dwa_planner.core.geometry import TIE
from apf_dwa_planner.core.ledger import Failure
from apf_dwa_planner.core.ledger import xy
from apf_dwa_planner.core.result import PlanStatus
from apf_dwa_planner.core.shortening import shortcut_indices
from apf_dwa_planner.core.waves import cell_path
from apf_dwa_planner.core.waves import connected
from apf_dwa_planner.core.waves import wavefront
import numpy as np

if TYPE_CHECKING:  # the walker imports nothing of this module; only its type is named
    from apf_dwa_planner.core.apf import ApfWalker


def grid_box(q: complex, goal: complex, field: Field, margin: float, step: float,
             bounds: Optional[Box]) -> Box:
    """
    Return a fallback grid's box: the world, or everything with a free ring round it.

    Parameters
    ----------
    q, goal : complex
        The robot and the goal in m.
    field : Field
        The obstacles (their extent).
    margin, step : float
        ``safety_margin`` and ``step_size`` in m: the ring is ``margin + 4 step`` wide.
    bounds : tuple of float or None
        ``world_bounds``.

    Returns
    -------
    (float, float, float, float)
        ``(xmin, ymin, xmax, ymax)`` in m.

    """
    if bounds is not None:
        return bounds
    pad = margin + 4.0 * step
    xs = [q.real, goal.real]
    ys = [q.imag, goal.imag]
    extent = field.extent()
    if extent is not None:
        xs += [extent[0], extent[2]]
        ys += [extent[1], extent[3]]
    return min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad


def entry_cells(grid: Grid, p: complex, field: Field, margin: float, bounds: Optional[Box]
                ) -> List[Tuple[int, int]]:
    """
    Conservative cells within three of ``p``'s joined to it by a clear segment.

    A centre must keep the margin by :data:`~apf_dwa_planner.core.geometry.TIE` more, like
    every new point; the segment passes the rectangle test (it is symmetric, so this serves
    ``p`` as either end).

    Parameters
    ----------
    grid : Grid
        The cells.
    p : complex
        The point in m.
    field : Field
        The obstacles.
    margin : float
        ``safety_margin`` in m.
    bounds : tuple of float or None
        ``world_bounds``: centres outside are not entered.

    Returns
    -------
    list of (int, int)
        Rows and columns.

    """
    row, col = grid.index(p)
    r0, c0 = max(0, row - 3), max(0, col - 3)
    rows, cols = np.nonzero(grid.conservative[r0:row + 4, c0:col + 4])
    rows, cols = rows + r0, cols + c0
    centres = np.stack([grid.xs[cols], grid.ys[rows]], axis=1)
    if bounds is not None:
        inside = in_bounds(centres, bounds)
        rows, cols, centres = rows[inside], cols[inside], centres[inside]
    if len(centres) == 0:
        return []
    keep = field.global_clearance(centres, margin + TIE) >= margin + TIE
    ends = np.broadcast_to(np.array([p.real, p.imag]), centres.shape)
    keep[keep] = field.segments_clear(ends[keep], centres[keep], margin)
    return [(int(r), int(c)) for r, c in zip(rows[keep], cols[keep])]


def walk_grid_path(walker: 'ApfWalker', failure: Failure) -> None:
    """
    Check a no-path verdict on the grid, and walk the grid's path where it disagrees.

    Raises the verdict, confirmed, when the optimistic grid does not join the robot to the
    goal; otherwise walks the conservative grid's path to the goal, pulled straight, in steps
    of ``step_size`` (or raises ``NO_VALID_PATH`` when only a passage finer than the grid
    could remain).

    Parameters
    ----------
    walker : ApfWalker
        The walk; its raw path ends at the robot.
    failure : Failure
        The verdict to check.

    """
    path, field, margin = walker.path, walker.field, walker.margin
    q, goal = walker.q, walker.goal
    grid = memo_grid(field, grid_box(q, goal, field, margin, walker.step, walker.bounds),
                     0.5 * walker.step, margin, path.check_time)
    where = f'a grid of {grid.cell:.3g} m'
    if not connected(grid.optimistic, grid.index(q), grid.index(goal), path.check_time):
        raise Failure(failure.status, f'{failure.message} (confirmed on {where})')
    sources = entry_cells(grid, q, field, margin, walker.bounds)
    targets = entry_cells(grid, goal, field, margin, walker.bounds)
    if sources and targets:
        dist = wavefront(grid.conservative, sources, targets, path.check_time)
        reached = [t for t in targets if dist[t] >= 0]
    else:
        reached = []
    if not reached:
        raise Failure(PlanStatus.NO_VALID_PATH,
                      f'no path found: {failure.message.split(": ", 1)[-1]}; on {where} '
                      f'only a passage narrower than the grid resolves may remain')
    cells = cell_path(dist, min(reached, key=lambda t: dist[t]))
    polyline = [q] + [grid.centre(*c) for c in cells] + [goal]
    array = np.array([[p.real, p.imag] for p in polyline])
    # Pulled straight with a micrometre to spare, so that no point of it lies on a tie.
    keep = shortcut_indices(array, field, margin + 1e-6, 'paper')
    polyline = [polyline[i] for i in keep]
    points: List[complex] = []
    for a, b in zip(polyline, polyline[1:]):
        run = walker.straight_run(a, b)
        if run is None:
            raise Failure(PlanStatus.NO_VALID_PATH,
                          f'no path found: the grid path of {where} meets a tie with '
                          f'safety_margin = {margin:g} m at {xy(b)}')
        points.extend(run)
    path.spend(len(points))
    path.extend(points)
