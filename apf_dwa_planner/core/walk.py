"""
One walk of the planner: the raw path, APF's steps and what every escape shares.

:class:`Walk` holds the raw path as a list of complex points ``x + 1j * y`` (m), walks APF
along the resultant force (Section II.A, the bounded attraction of Section III.A), and keeps
the bookkeeping of the escapes (:class:`~apf_dwa_planner.core.result.Escape`). How an
escape moves is the business of its subclass: :class:`~apf_dwa_planner.core.boundary.
BoundaryWalk` rounds the obstacles (circles), :class:`~apf_dwa_planner.core.navigation.
NavigationWalk` walks down the navigation function of a map. The choices are described in
:mod:`~apf_dwa_planner.core.planner`.
"""

from __future__ import annotations

import math
import time
from typing import Dict, List, Optional, Tuple, Union

from apf_dwa_planner.core.config import PlannerConfig
from apf_dwa_planner.core.escape import Arc
from apf_dwa_planner.core.escape import border_arcs
from apf_dwa_planner.core.escape import directions_list
from apf_dwa_planner.core.fallback import cell_path
from apf_dwa_planner.core.fallback import connected
from apf_dwa_planner.core.fallback import Grid
from apf_dwa_planner.core.fallback import wavefront
from apf_dwa_planner.core.forces import attractive_force_at
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.geometry import format_point
from apf_dwa_planner.core.geometry import in_bounds
from apf_dwa_planner.core.geometry import TIE
from apf_dwa_planner.core.gridfield import GridField
from apf_dwa_planner.core.obstacles import DiscField
from apf_dwa_planner.core.result import Escape
from apf_dwa_planner.core.result import Fallback
from apf_dwa_planner.core.result import MinimumReason
from apf_dwa_planner.core.result import PlanStatus
from apf_dwa_planner.core.result import Route
from apf_dwa_planner.core.result import Side
from apf_dwa_planner.core.shortening import shortcut_indices
import numpy as np

ZERO_FORCE = 1e-9
"""Resultant force magnitude below which the robot is at a local minimum (Fig. 2)."""

CHATTER = 0.5
"""Cosine of the turn between the forces at both ends of a step beyond which it is corrected."""

LOOK_AHEAD = 2.0
"""Length of the leave test's APF look-ahead, in units of ``rho_0``."""

Field = Union[DiscField, GridField]
"""The obstacles a walk sees: circles, or a map with circles."""


class Failure(Exception):
    """A typed failure found during the walk; ``verdict`` when it claims there is no path."""

    def __init__(self, status: PlanStatus, message: str, verdict: bool = False) -> None:
        super().__init__(message)
        self.status = status
        self.message = message
        self.verdict = verdict


def xy(point: complex) -> str:
    """Format a complex point as ``(x, y)`` for messages."""
    return format_point((point.real, point.imag))


class Walk:
    """
    One APF walk with its escapes: the raw path and the state of the current escape.

    Points are complex numbers ``x + 1j * y`` in m; the raw path is a Python list of them.
    Subclasses implement :meth:`_escape` and name their :attr:`route`.
    """

    route: Route = 'boundary'
    """How this walk's escapes move (recorded in every :class:`Escape`)."""

    def __init__(self, start: FloatArray, goal: FloatArray, field: Field,
                 config: PlannerConfig, improved: bool, deadline: float) -> None:
        self.config = config
        self.field = field
        self.improved = improved
        self.deadline = deadline
        self.goal = complex(goal[0], goal[1])
        self.step = config.step_size
        self.half_step = 0.5 * config.step_size
        self.margin = config.safety_margin
        self.k_att, self.d_0 = config.k_att, config.d_0
        self.k_rep, self.inv_rho_0 = config.k_rep, 1.0 / config.rho_0
        self.window = config.oscillation_window
        self.tolerance = config.goal_tolerance
        self.bounds = config.bounds
        self.num_candidates = config.num_candidates
        self.directions = directions_list(config.num_candidates)
        self.path: List[complex] = [complex(start[0], start[1])]
        self.best = abs(self.goal - self.path[0])
        self.escapes: List[Escape] = []
        self.bug = False                   # the Bug2 fallback, once entered, to the end
        self.progress = math.inf           # distance to the goal of the last hit point
        self.look_ahead = min(max(8, math.ceil(LOOK_AHEAD * config.rho_0 / self.step)), 400)
        self.look_ahead_min = max(2, self.look_ahead // 4)

    # --- the raw path ----------------------------------------------------------------------

    @property
    def q(self) -> complex:
        """Return the current position."""
        return self.path[-1]

    def extend(self, points: List[complex]) -> None:
        """Commit points to the raw path, within ``max_iterations``."""
        room = self.config.max_iterations - (len(self.path) - 1)
        if len(points) > room:
            self.path.extend(points[:room])
            self._out_of_steps()
        self.path.extend(points)
        for p in points:
            d = abs(self.goal - p)
            if d < self.best:
                self.best = d

    def append(self, point: complex) -> None:
        """Commit one point."""
        if len(self.path) - 1 >= self.config.max_iterations:
            self._out_of_steps()
        self.path.append(point)
        d = abs(self.goal - point)
        if d < self.best:
            self.best = d

    def drop_after(self, index: int) -> None:
        """Take the points after ``index`` off the raw path (a dead end only explored)."""
        del self.path[index + 1:]
        self.best = min(abs(self.goal - p) for p in self.path)

    def _out_of_steps(self) -> None:
        raise Failure(PlanStatus.NO_VALID_PATH,
                      f'no path to the goal within max_iterations = '
                      f'{self.config.max_iterations} steps; {self.closest()}')

    def closest(self) -> str:
        """Describe the closest approach to the goal, for messages."""
        return f'the closest approach was {self.best:.3f} m from the goal'

    def check_time(self) -> None:
        """Raise the TIMEOUT failure once the deadline has passed."""
        if time.perf_counter() > self.deadline:
            raise Failure(PlanStatus.TIMEOUT,
                          f'planning exceeded timeout = {self.config.timeout:g} s after '
                          f'{len(self.path) - 1} steps; {self.closest()}')

    def array(self) -> FloatArray:
        """Return the raw path as an array of shape (N, 2) in m."""
        pts = np.array(self.path, dtype=np.complex128)
        return np.stack([pts.real, pts.imag], axis=1)

    # --- geometry --------------------------------------------------------------------------

    def inside(self, p: complex) -> bool:
        """Whether ``p`` lies inside the closed world rectangle."""
        if self.bounds is None:
            return True
        xmin, ymin, xmax, ymax = self.bounds
        return xmin <= p.real <= xmax and ymin <= p.imag <= ymax

    def segment_clear(self, a: complex, b: complex) -> bool:
        """
        Whether ``a -> b`` stays inside and keeps the margin, for any length.

        A new point ``b`` (anything but the goal) must keep the margin by :data:`TIE` more,
        so that no later segment starts on a tie; the goal itself may lie on the margin.
        """
        if not self.inside(b):
            return False
        length = abs(b - a)
        margin = self.margin if b == self.goal else self.margin + TIE
        if length <= self.field.skin:
            self.field.update(a, length)
            clearance = self.field.clearance(b)
            return clearance >= margin and self.field.step_clear(a, b, self.margin, clearance)
        ends = np.array([[a.real, a.imag], [b.real, b.imag]])
        return bool(self.field.global_clearance(ends[1:])[0] >= margin
                    and self.field.segments_clear(ends[:1], ends[1:], self.margin)[0])

    def straight_run(self, a: complex, b: complex) -> Optional[List[complex]]:
        """Return the points of :meth:`straight_points` if every one of their steps is clear."""
        points = self.straight_points(a, b)
        previous = a
        for p in points:
            if not self.segment_clear(previous, p):
                return None
            previous = p
        return points

    def arcs(self, q: complex) -> Tuple[List[Arc], List[Arc]]:
        """Blocked directions of a step from ``q``: (obstacles, world border)."""
        self.field.update(q, self.step)
        return (self.field.blocked_arcs(q, self.step, self.margin),
                border_arcs(q, self.step, self.bounds))

    def straight_points(self, q: complex, target: complex) -> List[complex]:
        """Points ``step_size`` apart from ``q`` (excluded) to ``target`` (included)."""
        delta = target - q
        length = abs(delta)
        n = max(1, math.ceil(length / self.step - 1e-9))
        return [q + delta * (k / n) for k in range(1, n)] + [target]

    # --- APF -------------------------------------------------------------------------------

    def apf_run(self, q: complex, limit: int) -> Tuple[List[complex], str]:
        """
        Walk APF from ``q`` without committing: the points and why the run stopped.

        Each step goes ``step_size`` along F = F_att + F_rep (eq. 2 and the classic
        repulsion). The clearance and the repulsion of the new point come from one pass over
        the nearby obstacles, and the repulsion is reused for the next step.

        Returns
        -------
        points : list of complex
            The steps taken (the goal last when it arrived).
        outcome : str
            ``'arrived'``, ``'limit'`` (``limit`` steps taken) or the local-minimum reason
            (``'zero_force'``, ``'blocked'``, ``'oscillation'``).

        """
        goal, step, margin = self.goal, self.step, self.margin
        field, k_att, d_0 = self.field, self.k_att, self.d_0
        k_rep, inv_rho_0 = self.k_rep, self.inv_rho_0
        bounds, skin, tolerance = self.bounds, field.skin, self.tolerance
        points: List[complex] = []
        recent = self.path[-self.window:]
        window, half = self.window, self.half_step
        field.update(q, step)
        force = (attractive_force_at(q - goal, k_att, d_0)
                 + field.repulsion(q, k_rep, inv_rho_0))
        for n in range(limit):
            dist = abs(q - goal)
            if dist <= tolerance and self.segment_clear(q, goal):
                points.append(goal)
                return points, 'arrived'
            size = abs(force)
            if size < ZERO_FORCE:
                return self._stopped(points, q, dist, 'zero_force')
            direction = force / size
            new = q + step * direction
            if abs(q - field.anchor) + step > skin:
                field.update(q, step)
            clearance, repulsion = field.probe(new, k_rep, inv_rho_0)
            ahead = attractive_force_at(new - goal, k_att, d_0) + repulsion
            if (ahead * direction.conjugate()).real < CHATTER * abs(ahead):
                # The step overshoots the floor of a valley: take the bisector of the
                # directions at both ends (Heun's correction of the fixed step).
                bisector = direction + ahead / abs(ahead)
                if abs(bisector) > ZERO_FORCE:
                    new = q + bisector * (step / abs(bisector))
                    clearance, repulsion = field.probe(new, k_rep, inv_rho_0)
                    ahead = attractive_force_at(new - goal, k_att, d_0) + repulsion
            if bounds is not None and not (bounds[0] <= new.real <= bounds[2]
                                           and bounds[1] <= new.imag <= bounds[3]):
                slid = self._slide(q, new)
                if slid is None:
                    return self._stopped(points, q, dist, 'blocked')
                new = slid
                clearance, repulsion = field.probe(new, k_rep, inv_rho_0)
                ahead = attractive_force_at(new - goal, k_att, d_0) + repulsion
            if clearance < margin + step and (clearance < margin + TIE or not field.step_clear(
                    q, new, margin, clearance)):
                return self._stopped(points, q, dist, 'blocked')
            # Oscillation: back within step_size / 2 of one of the last points. Consecutive
            # points are at most a step apart, so a point at distance d is followed by
            # (d - half) / step points that are all at least half away: skip them.
            i, end = max(0, len(recent) - window), len(recent)
            while i < end:
                d = abs(recent[i] - new)
                if d < half:
                    return self._stopped(points, q, dist, 'oscillation')
                i += 1 if d < half + step else int((d - half) / step)
            if dist <= d_0 and abs(new - goal) >= dist:
                # Final approach: the field would not bring the robot closer to a goal it
                # can reach in a straight line.
                run = self.straight_run(q, goal)
                if run is not None:
                    points.extend(run)
                    return points, 'arrived'
            points.append(new)
            recent.append(new)
            q, force = new, ahead
            if n & 63 == 63:
                self.check_time()
                del recent[:-window]
        return points, 'limit'

    def _slide(self, q: complex, new: complex) -> Optional[complex]:
        """
        Slide a step that would leave the world along the border it meets.

        The step's components that point out of ``world_bounds`` are dropped and the rest
        is rescaled to ``step_size``; ``None`` when nothing is left (the step points straight
        out) or the slid step still leaves the world.
        """
        assert self.bounds is not None
        xmin, ymin, xmax, ymax = self.bounds
        move = new - q
        dx, dy = move.real, move.imag
        if (new.real > xmax and dx > 0.0) or (new.real < xmin and dx < 0.0):
            dx = 0.0
        if (new.imag > ymax and dy > 0.0) or (new.imag < ymin and dy < 0.0):
            dy = 0.0
        size = math.hypot(dx, dy)
        if size < ZERO_FORCE * self.step:
            return None
        slid = q + complex(dx, dy) * (self.step / size)
        return slid if self.inside(slid) else None

    def _stopped(self, points: List[complex], q: complex, dist: float, reason: str
                 ) -> Tuple[List[complex], str]:
        """
        End an APF run at a local minimum, or walk onto a goal in sight close by.

        A local minimum within ``d_0`` of a goal that the robot can reach in a straight line
        is not an escape for the improved method: it walks straight onto the goal (part of
        the arrival). The classic method stops there.
        """
        if self.improved and dist <= self.d_0:
            run = self.straight_run(q, self.goal)
            if run is not None:
                points.extend(run)
                return points, 'arrived'
        return points, reason

    # --- the escape ------------------------------------------------------------------------

    def try_arrive(self) -> bool:
        """Step onto the goal when it is within ``goal_tolerance`` and the segment is clear."""
        q = self.q
        if q == self.goal:
            return True
        if abs(self.goal - q) <= self.tolerance and self.segment_clear(q, self.goal):
            self.append(self.goal)
            return True
        return False

    def probe(self, q: complex, reference: float) -> Optional[Tuple[List[complex], str]]:
        """
        Run the leave test's look-ahead from ``q``: its APF steps if they keep the progress.

        Parameters
        ----------
        q : complex
            The candidate leave point (the current position).
        reference : float
            Distance to the goal of the hit point (or of the local minimum) in m.

        Returns
        -------
        (list of complex, str) or None
            The look-ahead's points and outcome when the escape may end here.

        """
        points, outcome = self.apf_run(q, self.look_ahead)
        if outcome in ('arrived', 'limit'):
            return points, outcome
        stop = points[-1] if points else q
        if (len(points) >= self.look_ahead_min
                and abs(self.goal - stop) < min(reference, abs(self.goal - q)) - self.step):
            return points, outcome
        return None

    def escape(self, reason: str) -> Optional[str]:
        """
        Escape from the local minimum at the current point.

        Returns
        -------
        str or None
            ``None`` when the goal was reached, else the local-minimum reason at which the
            APF that resumed stopped (the next escape), or ``'limit'`` when it was cut.

        """
        start = len(self.path) - 1
        record = {'point': self.q, 'reason': reason, 'start': start, 'side': 0,
                  'hit': -1, 'fallback': ''}
        try:
            try:
                outcome = self._escape(record)
            except Failure as failure:
                if not failure.verdict:
                    raise
                record['fallback'] = 'grid'
                self.grid_fallback(failure)
                outcome = None
        except Failure:
            self._record(record, escaped=False)
            raise
        self._record(record, escaped=True)
        if outcome is None:
            return None
        points, next_reason = outcome
        self.extend(points)
        return next_reason

    def _record(self, record: Dict, escaped: bool) -> None:
        point = record['point']
        end = record.get('end', len(self.path) - 1)
        side: Side = 'left' if record['side'] == 1 else 'right' if record['side'] == -1 else ''
        fallback: Fallback = record['fallback'] or ('bug2' if self.bug else '')
        self.escapes.append(Escape(point=(point.real, point.imag),
                                   reason=MinimumReason(record['reason']),
                                   start_index=record['start'], end_index=end,
                                   escaped=escaped, side=side, hit_index=record['hit'],
                                   fallback=fallback, route=record.get('route', self.route)))

    def _escape(self, record: Dict) -> Optional[Tuple[List[complex], str]]:
        """Run the escape from the current point: ``None`` on arrival, else the look-ahead."""
        raise NotImplementedError

    def grid_fallback(self, failure: Failure) -> None:
        """
        Check a no-path verdict on the grid of :mod:`~apf_dwa_planner.core.fallback`.

        Raises the verdict, confirmed, when the optimistic grid does not join the robot to
        the goal; otherwise walks the conservative grid's path to the goal (or raises
        ``NO_VALID_PATH`` when only a passage finer than the grid could remain).
        """
        q, goal, step, margin = self.q, self.goal, self.step, self.margin
        grid = Grid(self._grid_box(), 0.5 * step, self.field.grid_clearance, margin)
        where = f'a grid of {grid.cell:.3g} m'
        if not connected(grid.optimistic, grid.index(q), grid.index(goal), self.check_time):
            raise Failure(failure.status, f'{failure.message} (confirmed on {where})')
        sources = self._entry_cells(grid, q)
        targets = self._entry_cells(grid, goal)
        if sources and targets:
            dist = wavefront(grid.conservative, sources, targets, self.check_time)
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
        keep = shortcut_indices(array, self.field, margin + 1e-6, 'paper')
        polyline = [polyline[i] for i in keep]
        points: List[complex] = []
        for a, b in zip(polyline, polyline[1:]):
            run = self.straight_run(a, b)
            if run is None:
                raise Failure(PlanStatus.NO_VALID_PATH,
                              f'no path found: the grid path of {where} meets a tie with '
                              f'safety_margin = {margin:g} m at {xy(b)}')
            points.extend(run)
        self.extend(points)

    def _grid_box(self) -> Tuple[float, float, float, float]:
        """Return the fallback grid's box: the world, or everything with a free ring round it."""
        if self.bounds is not None:
            return self.bounds
        pad = self.margin + 4.0 * self.step
        xs = [self.q.real, self.goal.real]
        ys = [self.q.imag, self.goal.imag]
        extent = self.field.extent()
        if extent is not None:
            xs += [extent[0], extent[2]]
            ys += [extent[1], extent[3]]
        return min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad

    def _entry_cells(self, grid: Grid, p: complex) -> List[Tuple[int, int]]:
        """
        Conservative cells within three of ``p``'s joined to it by a clear segment.

        A centre must keep the margin by :data:`TIE` more, like every new point; the segment
        passes the rectangle test (it is symmetric, so this serves ``p`` as either end).
        """
        row, col = grid.index(p)
        r0, c0 = max(0, row - 3), max(0, col - 3)
        rows, cols = np.nonzero(grid.conservative[r0:row + 4, c0:col + 4])
        rows, cols = rows + r0, cols + c0
        centres = np.stack([grid.xs[cols], grid.ys[rows]], axis=1)
        if self.bounds is not None:
            inside = in_bounds(centres, self.bounds)
            rows, cols, centres = rows[inside], cols[inside], centres[inside]
        if len(centres) == 0:
            return []
        keep = self.field.global_clearance(centres) >= self.margin + TIE
        ends = np.broadcast_to(np.array([p.real, p.imag]), centres.shape)
        keep[keep] = self.field.segments_clear(ends[keep], centres[keep], self.margin)
        return [(int(r), int(c)) for r, c in zip(rows[keep], cols[keep])]
