"""
The escape on a map: down the navigation function, and APF again where it makes headway.

On a floor plan the walls of every room join into one boundary, so the boundary following of
:mod:`~apf_dwa_planner.core.boundary` would follow a wall from a trap through every doorway
on its way, round each room behind it (Bug's known weakness indoors). On a map the planner
knows the whole floor, so the escape uses it, in the manner of the global dynamic window
approach (Brock and Khatib 1999), whose goal term is a navigation function rather than the
straight-line distance:

* *Navigation function.* Over the conservative cells of a grid of
  :mod:`~apf_dwa_planner.core.cells` (cells of one ``step_size``, every segment between
  neighbours keeping ``safety_margin``), the distance to the goal along the map, NF1 of
  Latombe's book, by a wavefront from the cells that see the goal; its metric is octagonal
  (0.87 to 1 times the Euclidean length). The grid's cells and their flags are built at
  the first local minimum and kept with a prepared map for the later plans on it
  (:func:`~apf_dwa_planner.core.cells.memo_grid`); the wavefront is the plan's own.
* *Window.* On a large map (more than :data:`WINDOW_CELLS` cells of a step) the grid covers
  a window: the bounding box of the ellipse with foci at the robot and the goal that holds
  every path up to :data:`WINDOW_REACH` times their distance, grown to a lattice of
  :data:`WINDOW_SNAP` steps. Once the route is found, the window must hold every path as
  long as the route (a shorter way round cannot leave it); else it grows to hold them and
  the route is found again. Where the window does not join the robot to the goal, a
  window for paths twice as long is tried, then the whole map, unless the robot's or the
  goal's part of the optimistic cells lies within the window
  (:func:`~apf_dwa_planner.core.waves.sealed`): then the window decides, as the whole map
  would.
* *Cut back from dead ends.* Where an APF run reached its local minimum after going more
  than :data:`DETOUR` m up the navigation function from its best point (into a dead end, a
  room off the way), the run is cut back to that point: the raw path keeps no visit to a
  dead end.
* *Route.* From the escape's start the robot walks the steepest descent of the navigation
  function to the goal, pulled taut and walked in steps of ``step_size``. The pull keeps,
  from each point kept, a farthest point of the descent in the grid's line of sight (every
  cell on the way firm, so the route keeps the margin with a micrometre to spare: found by
  doubling, then halving, the step ahead), then the ``'optimal'`` shortening of what that
  kept, with the rectangle test and that micrometre (the cells first, exact tests where they
  cannot tell): :mod:`~apf_dwa_planner.core.navfunction`.
* *Leave.* At every corner of the route a look-ahead of ``2 rho_0 / step_size`` APF steps is
  tried, as in the escape among circles. It ends the escape when it reaches the goal, or
  when it makes headway: at least a quarter of its length, ending :data:`HEADWAY` of its
  length lower on the navigation function, and never :data:`DETOUR` above its start. A
  corner is tried only when it lies a step lower than every earlier escape's start. APF
  after a leave may still climb again; when the next local minimum lies no step lower than
  the last escape's start, the run is cut back to its lowest point (as from a dead end), so
  every escape starts at least a step lower than the one before and the walk ends.
* *The route wins.* APF after a leave must not make the path worse than the route the leave
  was checked against. At the next local minimum (the APF stretch since the leave followed
  by the new route from there) and on the goal (the stretch alone), the APF way is compared
  with the rest of that route: where the two go different ways round an obstacle (one lies
  in the polygon they close, :func:`~apf_dwa_planner.core.navfunction.encloses`) and the APF
  way is the longer, the stretch is taken off the raw path back to the leave's corner and
  the rest of the route is walked from there (later corners may leave again). The same way
  round, APF stays even when its raw stretch is longer: the shortening pulls both alike.
* *Verdicts.* When no cell next to the robot reaches the goal on the grid, a grid of half a
  step is tried. When that fails too, the optimistic grid (every cell a path could pass)
  decides: where it does not join the robot to the goal, ``NO_VALID_PATH`` (the goal, or
  the robot, is shut in); where it does, a passage narrower than the grid resolves may
  remain, and this escape rounds the obstacles as among circles: it holds a
  :class:`~apf_dwa_planner.core.boundary.BoundaryEscape` for that
  (``Escape.route = 'boundary'``).
"""

from __future__ import annotations

import math
from typing import List, Optional, Tuple

from apf_dwa_planner.core.apf import ApfWalker
from apf_dwa_planner.core.apf import Run
from apf_dwa_planner.core.apf import Stop
from apf_dwa_planner.core.boundary import BoundaryEscape
from apf_dwa_planner.core.cells import coarsened
from apf_dwa_planner.core.cells import Grid
from apf_dwa_planner.core.cells import memo_grid
from apf_dwa_planner.core.fallback import entry_cells
from apf_dwa_planner.core.fallback import grid_box
from apf_dwa_planner.core.field import Box
from apf_dwa_planner.core.geometry import TIE
from apf_dwa_planner.core.ledger import Failure
from apf_dwa_planner.core.ledger import xy
from apf_dwa_planner.core.navfunction import Cell
from apf_dwa_planner.core.navfunction import DETOUR
from apf_dwa_planner.core.navfunction import encloses
from apf_dwa_planner.core.navfunction import Navigation
from apf_dwa_planner.core.navfunction import pull
from apf_dwa_planner.core.navfunction import route_length
from apf_dwa_planner.core.navfunction import SightShortcuts
from apf_dwa_planner.core.navfunction import window_box
from apf_dwa_planner.core.result import Fallback
from apf_dwa_planner.core.result import PlanStatus
from apf_dwa_planner.core.result import Route
from apf_dwa_planner.core.shortening import shortcut_indices
from apf_dwa_planner.core.strategy import EscapeRecord
from apf_dwa_planner.core.waves import connected
from apf_dwa_planner.core.waves import sealed
import numpy as np

HEADWAY = 0.7
"""Share of its length by which a leave look-ahead must descend the navigation function."""


WINDOW_CELLS = 400_000
"""Cells of a step in the grid's box beyond which the navigation function covers a window."""

WINDOW_SNAP = 64
"""Steps to whose multiples a window's sides are grown."""

WINDOW_REACH = 1.5
"""A first window holds the paths up to this many times the straight distance to the goal."""


class NavigationEscape:
    """
    The escape on a map, down the navigation function, one per plan.

    Parameters
    ----------
    walker : ApfWalker
        The walk it escapes for.
    boundary : BoundaryEscape
        The escape that rounds the obstacles where only a passage finer than the grid may
        remain (with the walker's raw path).

    """

    route: Route = 'navigation'

    def __init__(self, walker: ApfWalker, boundary: BoundaryEscape) -> None:
        self.walker = walker
        self.path = walker.path
        self.field = walker.field
        self.goal, self.step, self.margin = walker.goal, walker.step, walker.margin
        self.bounds = walker.bounds
        self.boundary = boundary
        self.navigation: Optional[Navigation] = None
        self.window: Optional[Box] = None       # the navigation function's box (None: all)
        self.apf_start = 0                  # index where the current APF run began
        self.bar = math.inf                 # lowest start of an escape so far (m of NF)
        # The last leave: its index on the raw path, the rest of its route from there (the
        # leave's corner first, the goal last) and that rest's length in m.
        self.left: Optional[Tuple[int, List[complex], float]] = None
        # The last cells next to a point that _sources found: their grid, point and cells.
        self._entered: Optional[Tuple[Grid, complex, List[Cell]]] = None

    @property
    def fallback(self) -> Fallback:
        """Return the boundary fallback's: ``'bug2'`` once plain Bug2 has taken over."""
        return self.boundary.fallback

    # --- the navigation function -----------------------------------------------------------

    def _box(self) -> Box:
        """Return the grid's box: the map (and circles) with a ring, cut to the world."""
        walker = self.walker
        xmin, ymin, xmax, ymax = grid_box(walker.q, self.goal, self.field, self.margin,
                                          self.step, self.bounds)
        if self.bounds is not None:
            extent = self.field.extent()
            if extent is not None:
                pad = self.margin + 4.0 * self.step
                xmin, ymin = max(xmin, extent[0] - pad), max(ymin, extent[1] - pad)
                xmax, ymax = min(xmax, extent[2] + pad), min(ymax, extent[3] + pad)
        return xmin, ymin, xmax, ymax

    def _window(self, q: complex, length: float) -> Optional[Box]:
        """
        Return a window of the grid's box that holds every path from ``q`` of ``length``.

        ``None`` (the whole box) where the box holds at most :data:`WINDOW_CELLS` cells of a
        step. Otherwise the bounding box of the ellipse with foci ``q`` and the goal whose
        points are ``length`` away from both together (no path of that length from ``q`` to
        the goal leaves it), with a ring of the margin and four steps, grown to multiples
        of :data:`WINDOW_SNAP` steps (so that replans to one goal share their grids) and cut
        to the box; ``None`` where that is the box.
        """
        full = self._box()
        step = self.step
        if (full[2] - full[0]) * (full[3] - full[1]) <= WINDOW_CELLS * step * step:
            return None
        box = window_box(q, self.goal, length, full, self.margin + 4.0 * step,
                         WINDOW_SNAP * step)
        return None if box == full else box

    def _holds(self, q: complex, length: float) -> bool:
        """Whether the navigation function's box holds every path of ``length`` from ``q``."""
        if self.window is None:
            return True
        wanted = self._window(q, length)
        if wanted is None:
            return False
        box = self.window
        return (box[0] <= wanted[0] and box[1] <= wanted[1] and wanted[2] <= box[2]
                and wanted[3] <= box[3])

    def _entry_cells(self, grid: Grid, p: complex) -> List[Cell]:
        return entry_cells(grid, p, self.field, self.margin, self.bounds)

    def _built(self, cell: float) -> bool:
        """
        Whether the navigation function has cells of ``cell`` or finer over its box.

        Or as fine as a grid over that box gets (:func:`~apf_dwa_planner.core.cells.coarsened`).
        """
        if self.navigation is None:
            return False
        grid = self.navigation.grid
        box = self._box() if self.window is None else self.window
        return (grid.cell <= coarsened(box, cell) * 1.000001
                and (grid.xs[0], grid.ys[0], grid.xs[-1], grid.ys[-1]) == box)

    def _build(self, cell: float) -> Navigation:
        box = self._box() if self.window is None else self.window
        grid = memo_grid(self.field, box, cell, self.margin, self.path.check_time)
        targets = self._entry_cells(grid, self.goal)
        return Navigation(grid, targets, self.path.check_time)

    def _sources(self, navigation: Navigation, q: complex) -> List[Cell]:
        """
        Cells next to ``q``, joined to it by a clear segment, from which the goal is reached.

        The last cells next to ``q`` are remembered: an escape asks again for the same point
        (the same object, the raw path's last) on the same grid where the cut back moved
        nothing, and they depend on the grid and the point alone. Which of them are reached
        is asked of the flood every time (it may have grown since).
        """
        grid = navigation.grid
        last = self._entered
        if last is not None and last[0] is grid and last[1] is q:
            cells = last[2]
        else:
            cells = self._entry_cells(grid, q)
            self._entered = (grid, q, cells)
        return navigation.reach(list(cells))

    def _navigation_from(self, q: complex) -> Optional[Tuple[Navigation, List[Cell]]]:
        """
        Return the navigation function and the cells by which ``q`` enters it.

        Built at a step's cells (over a window grown as needed), refined to half a step where
        ``q`` does not enter it. When neither grid joins ``q`` to the goal, raises the
        verdict if the optimistic grid does not either, and returns ``None`` if it does (a
        passage too narrow for the grid).
        """
        if self.navigation is not None:
            sources = self._sources(self.navigation, q)
            if sources:
                return self.navigation, sources
        elif self.window is None:
            self.window = self._window(q, WINDOW_REACH * abs(self.goal - q))
        reach = first = WINDOW_REACH * abs(self.goal - q)
        while True:                         # a step's cells, the window grown as needed
            if not self._built(self.step):
                self.navigation = self._build(self.step)
            assert self.navigation is not None
            sources = self._sources(self.navigation, q)
            if sources:
                return self.navigation, sources
            grid = self.navigation.grid
            if self.window is None or any(
                    sealed(grid.optimistic, grid.index(p), self.path.check_time)
                    for p in (q, self.goal)):
                break
            # Not joined within the window, and both the robot's and the goal's parts of it
            # may go on outside: once a window for paths twice as long, then the whole box.
            reach = 2.0 * reach if reach < 2.0 * first else math.inf
            self.window = self._window(q, reach) if math.isfinite(reach) else None
        if not self._built(0.5 * self.step):
            self.navigation = self._build(0.5 * self.step)
            sources = self._sources(self.navigation, q)
            if sources:
                return self.navigation, sources
        assert self.navigation is not None
        grid = self.navigation.grid
        where = f'a grid of {grid.cell:.3g} m'
        if not connected(grid.optimistic, grid.index(q), grid.index(self.goal),
                         self.path.check_time):
            raise Failure(PlanStatus.NO_VALID_PATH,
                          f'no path: no chain of free cells joins the robot where APF stopped, '
                          f'at {xy(q)}, to the goal {xy(self.goal)} with safety_margin = '
                          f'{self.margin:g} m: the goal, or the part of the map the robot is '
                          f'in, is shut in; {self.path.closest()} (confirmed on {where})')
        return None

    # --- the escape ------------------------------------------------------------------------

    def _cut_back(self, navigation: Navigation, record: EscapeRecord) -> None:
        """
        Cut the APF run that led here back to its best point, where it ends in a detour.

        Also where it ends no step lower than the last escape's start: then every escape
        starts at least a step lower on the navigation function than the one before.
        """
        path = self.path
        run = np.array(path.points[self.apf_start:], dtype=np.complex128)
        cost = navigation.at(run)
        best = int(np.argmin(cost))
        if best < len(run) - 1 and (cost[-1] > cost[best] + DETOUR
                                    or cost[-1] >= self.bar - self.step):
            path.drop_after(self.apf_start + best)
            record.start = len(path) - 1
            record.point = path.q

    def _route(self, navigation: Navigation, q: complex, sources: List[Cell]
               ) -> List[complex]:
        """Return the corners of the pulled route from ``q`` to the goal."""
        grid = navigation.grid
        source = min(sources, key=lambda c: navigation.cost(c) + abs(grid.centre(*c) - q))
        polyline = [q] + [grid.centre(*c) for c in navigation.descent(source)] + [self.goal]
        keep = pull(grid, polyline, self.path.check_time)
        polyline = [polyline[i] for i in keep]
        # Then the best of what it kept, with the rectangle test (the cells first).
        array = np.array([[p.real, p.imag] for p in polyline])
        tester = SightShortcuts(grid, self.field.shortcut_tester(self.margin + 1e-6),
                                self.path.check_time)
        keep = shortcut_indices(array, self.field, tester.margin, 'optimal',
                                self.path.deadline, tester)
        return [polyline[i] for i in keep]

    def _routed(self, q: complex) -> Optional[Tuple[Navigation, List[complex]]]:
        """
        Return the navigation function and the route from ``q``, over a box that holds it.

        Where the navigation function covers a window and a path as long as the route could
        leave it (a shorter way round might lie outside), the window grows to hold that
        path and the route is found again. ``None`` as from :meth:`_navigation_from`.
        """
        while True:
            entry = self._navigation_from(q)
            if entry is None:
                return None
            navigation, sources = entry
            corners = self._route(navigation, q, sources)
            length = route_length(corners)
            if self._holds(q, length):
                return navigation, corners
            wanted = self._window(q, length)
            if wanted is not None and self.window is not None:
                wanted = (min(wanted[0], self.window[0]), min(wanted[1], self.window[1]),
                          max(wanted[2], self.window[2]), max(wanted[3], self.window[3]))
            self.window = None if wanted == self._box() else wanted
            self.navigation = None

    def escape(self, record: EscapeRecord) -> Optional[Run]:
        """Walk the route down the navigation function, leaving where APF makes headway."""
        walker, path = self.walker, self.path
        found = self._navigation_from(walker.q)
        entry = None
        if found is not None:
            self._cut_back(found[0], record)
            entry = self._routed(walker.q)
        if entry is None:
            # Only a passage finer than the grid may remain: round the obstacles instead.
            self.left = None
            record.route = 'boundary'
            run = self.boundary.escape(record)
            self.apf_start = len(path) - 1 if record.end is None else record.end
            return run
        navigation, corners = entry
        q = walker.q
        self.bar = min(self.bar, navigation.value(q))
        if self._route_wins(navigation.grid, corners):
            record.start, record.point = len(path) - 1, path.q
            corners = self.left[1] if self.left is not None else corners
        return self._follow(navigation, corners, record)

    def arrived(self) -> bool:
        """
        On the goal: walk the route of the last leave where APF went another, longer way.

        Returns whether the raw path changed (the stretch after the leave replaced by the
        rest of that route).
        """
        if self.navigation is None or not self._route_wins(self.navigation.grid, []):
            return False
        assert self.left is not None
        self._walk_corners(self.left[1])
        self.left = None
        return True

    def _route_wins(self, grid: Grid, onwards: List[complex]) -> bool:
        """
        Whether the route of the last leave beats the APF walked since; if so, go back.

        The APF stretch since the last leave, followed by ``onwards`` (the new route from its
        end; nothing on the goal), is compared with the rest of the route that the leave
        was checked against. When the two go different ways round an obstacle (one lies in
        the polygon they close, :func:`~apf_dwa_planner.core.navfunction.encloses`) and the
        APF way is the longer, the stretch is taken off the raw path, back to the leave's
        corner; the caller walks the rest of the old route from there.
        """
        if self.left is None:
            return False
        index, rest, length = self.left
        path = self.path
        stretch = path.points[index:]
        if path.length_after(index) + route_length(onwards) <= length:
            self.left = None
            return False
        loop = np.array(stretch + onwards[1:] + rest[::-1][1:-1], dtype=np.complex128)
        if not encloses(grid, loop):
            self.left = None
            return False
        path.drop_after(index)
        return True

    def _follow(self, navigation: Navigation, corners: List[complex], record: EscapeRecord
                ) -> Optional[Run]:
        """Walk the route's corners, trying to leave at each; its APF run if one is taken."""
        path = self.path
        legs = zip(corners, corners[1:], self._capsules_clear(corners))
        for k, (a, b, sure) in enumerate(legs):
            self._walk_leg(a, b, sure)
            if b == self.goal:
                self.left = None
                return None
            found = self._leave(navigation, b)
            if found is not None:
                record.end = self.apf_start = len(path) - 1
                rest = corners[k + 1:]
                self.left = (record.end, rest, route_length(rest))
                return found
        return None

    def _walk_corners(self, corners: List[complex]) -> None:
        """Walk the legs between corners in steps."""
        for a, b, sure in zip(corners, corners[1:], self._capsules_clear(corners)):
            self._walk_leg(a, b, sure)

    def _walk_leg(self, a: complex, b: complex, sure: bool) -> None:
        """Walk one leg in steps, each tested unless the leg is ``sure`` to keep the margin."""
        walker, path = self.walker, self.path
        path.check_time()
        run = walker.straight_points(a, b) if sure else walker.straight_run(a, b)
        if run is None:
            raise Failure(PlanStatus.NO_VALID_PATH,
                          f'no path found: the route down the navigation function meets a '
                          f'tie with safety_margin = {self.margin:g} m at {xy(b)}')
        path.spend(len(run))
        path.extend(run)

    def _capsules_clear(self, corners: List[complex]) -> List[bool]:
        """
        Whether each leg keeps the margin by :data:`TIE` more at every point (ends included).

        Such a leg is walked without testing its steps one by one; the others are tested
        step by step (the goal itself may lie on the margin).
        """
        ends = np.array([[c.real, c.imag] for c in corners])
        caps = self.field.global_clearance(ends, self.margin + TIE) >= self.margin + TIE
        rectangles = self.field.segments_clear(ends[:-1], ends[1:], self.margin + TIE)
        return (rectangles & caps[:-1] & caps[1:]).tolist()

    def _leave(self, navigation: Navigation, p: complex) -> Optional[Run]:
        """Run the leave look-ahead from the corner ``p``: its steps if APF makes headway."""
        walker = self.walker
        start = navigation.value(p)
        if not start < self.bar - self.step:
            return None
        points, outcome = walker.apf_run(p, walker.look_ahead)
        if outcome is Stop.ARRIVED:
            return points, outcome
        if len(points) < walker.look_ahead_min:
            return None
        cost = navigation.at(np.array(points, dtype=np.complex128))
        if (cost[-1] <= start - HEADWAY * self.step * len(points)
                and float(cost.max()) <= start + DETOUR):
            return points, outcome
        return None
