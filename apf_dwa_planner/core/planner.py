"""
The planner: classic APF and the improved APF of Hu et al. 2019 with path shortening.

:func:`plan` walks from the start in steps of ``step_size`` along the resultant force
(Section II.A with the bounded attraction of Section III.A). The ``'classic'`` method stops at
the first local minimum and reports ``NO_VALID_PATH``. The ``'improved'`` method escapes from
it on the paper's circle of ``num_candidates`` points (Section III.B) and then goes on with
APF, as the paper does ("after robot escapes from local minima, we continue to use the
traditional APF method"). A successful raw path is then shortened (Section IV).

Choices where the paper is silent
---------------------------------
APF step
    ``step_size`` along the resultant force F(q). Where F at the end of that step turns by
    more than 60 degrees from F(q) (``CHATTER``: the fixed step overshoots the floor of a
    valley between obstacles and would zig-zag across it), the step goes along the bisector
    of the two directions instead (Heun's correction; opposite directions keep F(q)). A step
    that would leave ``world_bounds`` slides along the border it meets (its outward
    component dropped, the rest ``step_size`` long); one that points straight out is blocked.
Local minimum
    Detected before an APF step is taken, for one of three reasons: ``'zero_force'`` (the
    resultant force is below ``1e-9``, Fig. 2), ``'blocked'`` (the step would end within
    ``safety_margin`` of an obstacle, leave ``world_bounds``, or fail the rectangle test of
    Section IV), or ``'oscillation'`` (the step would return within ``step_size / 2`` of one
    of the last ``oscillation_window`` path points: the robot circles in a potential well,
    Fig. 3).
The escape rounds the obstacle (boundary following, of the Bug2 / DistBug family)
    1. *Towards the goal.* From the local minimum the robot steps straight at the goal.
    2. *Hit.* Where that step would break the margin, the hit point H, the paper's score
       G = alpha * heading + beta * dist (eqs. 3-6) is evaluated on the escape circle and the
       robot turns to the side of the goal line on which the best candidate lies; a
       candidate counts when its direction stays clear of the obstacles over ``dist_max``,
       the score's own horizon. The score's side is kept unless following it in thought for
       ``SIDE_LOOK_AHEAD`` steps shows no point with the goal in sight (over ``dist_max``)
       while the other side does.
    3. *Follow.* The robot then follows the boundary of the obstacles inflated by
       ``safety_margin``, with the obstacle on the side it turned away from: every step goes
       to the first free candidate of the circle when the circle is scanned from the wall
       towards open space, or to the first that stays clear (by ``BRIDGE_SLACK`` steps more)
       over ``BRIDGE_STEPS`` steps if that turns at most ``BRIDGE_TURN`` further: the path
       bridges the notches between touching obstacles instead of dipping into each.
    4. *Leave.* A point of the escape may end it when it is closer to the goal than H (in
       step 1: than the local minimum) and the step towards the goal is free. It does end it
       when, in addition, APF started there does not undo the progress: a look-ahead of
       ``2 rho_0 / step_size`` APF steps reaches the goal, runs its length without a local
       minimum, or stops at a local minimum a step closer to the goal than H after at least
       a quarter of its length. The look-ahead's steps become the path (APF resumes). Tried
       again only a step closer to the goal than the last try (in step 1 at doubling
       distances).
    Straight steps are ``step_size`` long towards the goal; follow steps go to candidates of
    the circle; every escape step keeps the margin, as every APF step does.
One escape per well
    APF resumes only where it cannot slide back into the well it left, so the next local
    minimum lies in another well, a step closer to the goal than the last hit point.
Completeness
    The walk is complete in the way Bug2 is (a reachable goal is reached, an unreachable one
    is reported), and every verdict of no path is checked on a grid:

    * *Loop.* When the boundary comes back to a point the escape has followed, in the same
      direction, it has been followed all round. If no point of it was closer to the goal
      than H with a free step towards the goal, the goal is unreachable (the goal, or the
      start, is enclosed).
    * *World border.* When ``world_bounds`` cut the boundary, the robot turns back and
      follows the boundary the other way; meeting the border a second time without such a
      point means a wall from border to border.
    * *Check.* Either verdict is confirmed on the grid of
      :mod:`~apf_dwa_planner.core.fallback` (``NO_VALID_PATH`` at once); where the grid
      finds a way after all, the robot walks the grid's path (``Escape.fallback = 'grid'``).
    * *Bug2.* When leave points exist but every look-ahead from them failed, or a local
      minimum lies no closer to the goal than an earlier hit point (APF went back), the rest
      of the plan is plain Bug2 (``Escape.fallback = 'bug2'``): straight at the goal, round
      what is hit, leave at the first point closer than the hit point with a free step
      towards the goal. Bug2 needs no look-ahead and ends at the goal or in a verdict.
Arrival
    When the goal is within ``goal_tolerance`` and the straight segment to it passes the
    rectangle test, the goal itself is appended as the last point. Within ``d_0`` of a goal
    that the robot can reach in a straight line, it walks straight onto it when an APF step
    would not bring it closer (a nearby obstacle's repulsion displaces the field's minimum
    from the goal): no overshoot past the goal. For the improved method a local minimum
    within ``d_0`` of a goal in straight sight is part of the arrival too, not an escape.
Ties
    A new point keeps the margin by ``1e-9`` m (:data:`~geometry.TIE`) more, and a step whose
    clearance is within that of the margin is decided by the array test of the path's
    contract (:func:`~geometry.segments_clear`): the single-point and array arithmetic may
    round a tangency differently.
Termination
    The walk ends on reaching the goal (success), after ``max_iterations`` committed steps
    (``NO_VALID_PATH``), in one of the verdicts above, or after ``timeout`` seconds
    (``TIMEOUT``). ``timeout`` bounds the whole call, shortening included. Nothing but a
    path that ends exactly on the goal is a success.
Occupancy
    The start (goal) is occupied when it lies within ``safety_margin`` of an obstacle
    surface, because no segment from (to) it could pass the rectangle test of Section IV.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Dict, List, Literal, Optional, Sequence, Tuple, Union

from apf_dwa_planner.core.config import PlannerConfig
from apf_dwa_planner.core.escape import Arc
from apf_dwa_planner.core.escape import arcs_mask
from apf_dwa_planner.core.escape import blocked_by
from apf_dwa_planner.core.escape import border_arcs
from apf_dwa_planner.core.escape import directions_list
from apf_dwa_planner.core.escape import first_blocked
from apf_dwa_planner.core.escape import first_free
from apf_dwa_planner.core.escape import turning_side
from apf_dwa_planner.core.fallback import cell_path
from apf_dwa_planner.core.fallback import connected
from apf_dwa_planner.core.fallback import Grid
from apf_dwa_planner.core.fallback import wavefront
from apf_dwa_planner.core.forces import attractive_force_at
from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.geometry import as_point
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.geometry import format_point
from apf_dwa_planner.core.geometry import in_bounds
from apf_dwa_planner.core.geometry import path_length
from apf_dwa_planner.core.geometry import TIE
from apf_dwa_planner.core.grid import GridField
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.core.obstacles import DiscField
from apf_dwa_planner.core.result import Escape
from apf_dwa_planner.core.result import Fallback
from apf_dwa_planner.core.result import MinimumReason
from apf_dwa_planner.core.result import PlanResult
from apf_dwa_planner.core.result import PlanStatus
from apf_dwa_planner.core.result import Side
from apf_dwa_planner.core.shortening import DeadlineExceeded
from apf_dwa_planner.core.shortening import shortcut_indices
from apf_dwa_planner.core.shortening import shorten_path
import numpy as np
from numpy.typing import ArrayLike

Method = Literal['improved', 'classic']
"""A planning method."""

METHODS: Tuple[Method, ...] = ('improved', 'classic')
"""Planning methods accepted by :func:`plan`."""

ZERO_FORCE = 1e-9
"""Resultant force magnitude below which the robot is at a local minimum (Fig. 2)."""

CHATTER = 0.5
"""Cosine of the turn between the forces at both ends of a step beyond which it is corrected."""

LOOK_AHEAD = 2.0
"""Length of the leave test's APF look-ahead, in units of ``rho_0``."""

BRIDGE_STEPS = 6
"""The follower steps in a direction that stays free for this many steps where it can."""

BRIDGE_TURN = math.radians(60.0)
"""Largest extra turn away from the wall that the look-ahead of the follower may add."""

SIDE_LOOK_AHEAD = 80
"""Follow steps of the turning side's look-ahead (8 m with Table I's step)."""

BRIDGE_SLACK = 0.2
"""Extra clearance, in steps, that the follower's look-ahead keeps beyond the margin."""

_HALF_PI = 0.5 * math.pi


class _Failure(Exception):
    """A typed failure found during the walk; ``verdict`` when it claims there is no path."""

    def __init__(self, status: PlanStatus, message: str, verdict: bool = False) -> None:
        super().__init__(message)
        self.status = status
        self.message = message
        self.verdict = verdict


def _failure(status: PlanStatus, message: str, method: str, t0: float,
             path: Optional[FloatArray] = None, iterations: int = 0,
             escapes: Sequence[Escape] = ()) -> PlanResult:
    raw = np.zeros((0, 2)) if path is None else path
    return PlanResult(status=status, message=message, method=method, raw_path=raw,
                      optimized_path=np.zeros((0, 2)), raw_length=path_length(raw),
                      optimized_length=math.nan, iterations=iterations,
                      escapes=tuple(escapes), planning_time=time.perf_counter() - t0)


def _occupancy(point: FloatArray, obstacles: FloatArray, margin: float
               ) -> Optional[Tuple[int, float]]:
    """Index and surface distance of the closest obstacle nearer than ``margin``."""
    if len(obstacles) == 0:
        return None
    surface = np.hypot(obstacles[:, 0] - point[0], obstacles[:, 1] - point[1]) - obstacles[:, 2]
    close = np.flatnonzero(surface < margin)
    if len(close) == 0:
        return None
    i = int(close[np.argmin(surface[close])])
    return i, float(surface[i])


def _occupied_message(name: str, point: FloatArray, obstacles: FloatArray, index: int,
                      surface: float, margin: float) -> str:
    x, y, r = obstacles[index]
    where = 'inside' if surface < 0.0 else f'{surface:.3f} m from the surface of'
    return (f'{name} {format_point(point)} is {where} obstacle {index} at '
            f'{format_point((x, y))} with r = {r:g} m; it needs a clearance of at least '
            f'safety_margin = {margin:g} m')


def _check_inputs(start: FloatArray, goal: FloatArray, obstacles: FloatArray,
                  config: PlannerConfig) -> Optional[Tuple[PlanStatus, str]]:
    """Return the failure for inputs that cannot be planned, or ``None``."""
    bounds = config.bounds
    for name, point in (('start', start), ('goal', goal)):
        if not in_bounds(point, bounds)[0]:
            return (PlanStatus.OUT_OF_BOUNDS,
                    f'{name} {format_point(point)} is outside world_bounds '
                    f'[{", ".join(f"{v:g}" for v in config.world_bounds)}]')
    for name, point, status in (('start', start, PlanStatus.START_OCCUPIED),
                                ('goal', goal, PlanStatus.GOAL_OCCUPIED)):
        hit = _occupancy(point, obstacles, config.safety_margin)
        if hit is not None:
            return status, _occupied_message(name, point, obstacles, hit[0], hit[1],
                                             config.safety_margin)
    return None


def _check_map(start: FloatArray, goal: FloatArray, field: GridField, config: PlannerConfig
               ) -> Optional[Tuple[PlanStatus, str]]:
    """Return the failure for a start or goal off the map or too close to a cell, or None."""
    grid = field.grid
    for name, point, status in (('start', start, PlanStatus.START_OCCUPIED),
                                ('goal', goal, PlanStatus.GOAL_OCCUPIED)):
        if not grid.contains(complex(point[0], point[1])):
            return (PlanStatus.OUT_OF_BOUNDS,
                    f'{name} {format_point(point)} is outside the map ({grid.describe()})')
        clearance = float(field.global_clearance(point.reshape(1, 2))[0])
        if clearance < config.safety_margin:
            where = 'inside an occupied cell' if clearance < 0.0 else (
                f'{clearance:.3f} m from an occupied cell (cells count as their '
                f"circumscribed discs) or the map's edge")
            return status, (f'{name} {format_point(point)} is {where}; it needs a clearance '
                            f'of at least safety_margin = {config.safety_margin:g} m')
    return None


def _xy(point: complex) -> str:
    return format_point((point.real, point.imag))


class _Walk:
    """
    One APF walk with its escapes: the raw path and the state of the current escape.

    Points are complex numbers ``x + 1j * y`` in m; the raw path is a Python list of them.
    """

    def __init__(self, start: FloatArray, goal: FloatArray, field: Union[DiscField, GridField],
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

    def _out_of_steps(self) -> None:
        raise _Failure(PlanStatus.NO_VALID_PATH,
                       f'no path to the goal within max_iterations = '
                       f'{self.config.max_iterations} steps; {self.closest()}')

    def closest(self) -> str:
        """Describe the closest approach to the goal, for messages."""
        return f'the closest approach was {self.best:.3f} m from the goal'

    def check_time(self) -> None:
        """Raise the TIMEOUT failure once the deadline has passed."""
        if time.perf_counter() > self.deadline:
            raise _Failure(PlanStatus.TIMEOUT,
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
        minimum = self.q
        if not self.bug and abs(self.goal - minimum) >= self.progress - self.step:
            self.bug = True                # APF went back: Bug2 from here on
        record = {'point': minimum, 'reason': reason, 'start': start, 'side': 0,
                  'hit': -1, 'fallback': ''}
        try:
            try:
                outcome = self._escape(record)
            except _Failure as failure:
                if not failure.verdict:
                    raise
                record['fallback'] = 'grid'
                self.grid_fallback(failure)
                outcome = None
        except _Failure:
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
                                   fallback=fallback))

    def _escape(self, record: Dict) -> Optional[Tuple[List[complex], str]]:
        """Run steps 1-4 of the escape, then the Bug2 fallback if it comes to that."""
        goal = self.goal
        reference = abs(goal - self.q)          # the local minimum, then the hit point
        try_at = reference - self.step          # next leave try in step 1
        spacing = self.step
        while True:
            # Step 1 (and Bug2's motion to goal): straight at the goal.
            while True:
                self.check_time()
                if self.try_arrive():
                    return None
                q = self.q
                dist = abs(goal - q)
                new = goal if dist <= self.step else q + (goal - q) * (self.step / dist)
                if not self.segment_clear(q, new):
                    break
                self.append(new)
                if not self.bug and abs(goal - new) <= try_at:
                    found = self.probe(new, reference)
                    if found is not None:
                        record['end'] = len(self.path) - 1
                        self.progress = min(self.progress, reference)
                        return found
                    spacing *= 2.0
                    try_at = abs(goal - new) - spacing
            # Steps 2-4: round the obstacle from the hit point.
            hit = len(self.path) - 1
            if record['hit'] < 0:
                record['hit'] = hit
            followed = self._follow(record, hit)
            if followed is None:
                return None                     # arrived
            if not isinstance(followed, bool):
                record['end'] = len(self.path) - 1
                self.progress = min(self.progress, abs(goal - self.path[hit]))
                return followed
            # Bug2 leave: straight at the goal again from here.
            reference = abs(goal - self.q)

    def grid_fallback(self, failure: _Failure) -> None:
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
            raise _Failure(failure.status, f'{failure.message} (confirmed on {where})')
        sources = self._entry_cells(grid, q, lambda c: self.segment_clear(q, c))
        targets = self._entry_cells(grid, goal, lambda c: self.segment_clear(c, goal))
        if sources and targets:
            dist = wavefront(grid.conservative, sources, targets, self.check_time)
            reached = [t for t in targets if dist[t] >= 0]
        else:
            reached = []
        if not reached:
            raise _Failure(PlanStatus.NO_VALID_PATH,
                           f'no path found: {failure.message.split(": ", 1)[-1]}; on {where} '
                           f'only a passage narrower than the grid resolves may remain')
        cells = cell_path(dist, min(reached, key=lambda t: dist[t]))
        polyline = [q] + [grid.centre(*c) for c in cells] + [goal]
        array = np.array([[p.real, p.imag] for p in polyline])
        # Pulled straight with a micrometre to spare, so that no point of it lies on a tie.
        shortcut_obstacles = (self.field if isinstance(self.field, GridField)
                              else self.field.obstacles)
        keep = shortcut_indices(array, shortcut_obstacles, margin + 1e-6, 'paper')
        polyline = [polyline[i] for i in keep]
        points: List[complex] = []
        for a, b in zip(polyline, polyline[1:]):
            run = self.straight_run(a, b)
            if run is None:
                raise _Failure(PlanStatus.NO_VALID_PATH,
                               f'no path found: the grid path of {where} meets a tie with '
                               f'safety_margin = {margin:g} m at {_xy(b)}')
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

    def _entry_cells(self, grid: Grid, p: complex, clear: Callable[[complex], bool]
                     ) -> List[Tuple[int, int]]:
        """Conservative cells near ``p`` joined to it by a clear segment."""
        row, col = grid.index(p)
        cells = []
        for r in range(max(0, row - 3), min(grid.rows, row + 4)):
            for c in range(max(0, col - 3), min(grid.cols, col + 4)):
                if grid.conservative[r, c] and clear(grid.centre(r, c)):
                    cells.append((r, c))
        return cells

    def _turning_side(self, q: complex, obstacle_arcs: List[Arc], wall_arcs: List[Arc]
                      ) -> int:
        """
        Step 2: the side of the goal line where the score G is best.

        A candidate counts as feasible when its direction stays clear of the obstacles over
        ``dist_max``, the horizon of the score's dist term (and its step stays inside the
        world): the score then sees which way the obstacle ends sooner. Where no direction
        is free that far, the step's own feasibility is used.
        """
        offsets: ComplexArray = self.step * np.array(self.directions, dtype=np.complex128)
        candidates: ComplexArray = q + offsets
        horizon = self.config.dist_max
        far = (self.field.blocked_arcs(q, horizon, self.margin)
               + border_arcs(q, self.step, self.bounds))
        feasible = ~arcs_mask(far, self.num_candidates)
        if not feasible.any():
            feasible = ~arcs_mask(obstacle_arcs + wall_arcs, self.num_candidates)
        clearance = self.field.clearances(candidates)
        turn, _ = turning_side(offsets, self.goal - candidates, clearance, feasible,
                               self.config.dist_max, self.goal - q)
        return turn

    def _follow(self, record: Dict, hit: int) -> Union[None, bool, Tuple[List[complex], str]]:
        """
        Follow the boundary from the hit point until a leave (steps 2-4).

        Returns ``None`` on arrival, ``True`` for a Bug2 leave (go straight again), or the
        committed look-ahead (points, outcome) when APF resumes.
        """
        goal, step = self.goal, self.step
        h = self.path[hit]
        reference = abs(goal - h)
        turn = self._turning_side(h, *self.arcs(h))
        if not self._way_round(h, turn, reference) and self._way_round(h, -turn, reference):
            turn = -turn                        # the score's side shows no way round
        if record['side'] == 0:
            record['side'] = turn
        heading: Optional[complex] = None       # direction of the last follow step
        try_at = reference                      # leave tries only closer than this
        saw_leave_point = False
        borders = 0
        armed = True                            # the border may turn the robot back
        visited: Dict[Tuple[int, int], List[Tuple[complex, complex]]] = {}
        cell = step
        field, margin = self.field, self.margin
        look, look_margin = BRIDGE_STEPS * step, margin + BRIDGE_SLACK * step
        while True:
            self.check_time()
            if self.try_arrive():
                return None
            q = self.q
            field.update(q, look)
            obstacle_arcs, long_arcs = field.blocked_arcs_pair(q, step, margin, look,
                                                               look_margin)
            wall_arcs = border_arcs(q, step, self.bounds)
            # Step 4: a point closer than H with a free step towards the goal may end it.
            if self._leave_point(q, obstacle_arcs + wall_arcs, reference):
                saw_leave_point = True
                if self.bug:
                    return True
                dist = abs(goal - q)
                if dist < try_at - step:
                    try_at = dist
                    found = self.probe(q, reference)
                    if found is not None:
                        return found
            # Step 3: the next step along the boundary.
            k, cut = self._follow_step(q, heading, turn, obstacle_arcs, wall_arcs, long_arcs)
            if k is None:
                raise _Failure(PlanStatus.NO_VALID_PATH,
                               f'no path: every step from {_xy(q)} breaks safety_margin = '
                               f'{self.margin:g} m or leaves the world; {self.closest()}',
                               verdict=True)
            if cut and armed and heading is not None:
                # The world border cuts the boundary: turn back along it.
                armed = False
                borders += 1
                if borders >= 2:
                    if not saw_leave_point:
                        raise _Failure(
                            PlanStatus.NO_VALID_PATH,
                            f'no path: the obstacles met at {_xy(h)} reach world_bounds on '
                            f'both sides, a wall from border to border between the robot '
                            f'and the goal; {self.closest()}', verdict=True)
                    self.bug = True
                    borders = 0
                turn, heading = -turn, -heading
                visited.clear()
                continue
            armed = armed or not cut
            new = q + step * self.directions[k]
            motion = new - q
            key = (math.floor(new.real / cell), math.floor(new.imag / cell))
            if heading is not None and self._revisits(visited, key, new, motion):
                if not saw_leave_point or self.bug:
                    raise _Failure(
                        PlanStatus.NO_VALID_PATH,
                        f'no path: the boundary of the obstacles met at {_xy(h)} closes on '
                        f'itself with no point closer to the goal than '
                        f'{reference:.3f} m that has a free step towards it: the goal (or '
                        f'the start) is enclosed; {self.closest()}', verdict=True)
                self.bug = True
                visited.clear()
            visited.setdefault(key, []).append((new, motion))
            self.append(new)
            heading = motion

    def _way_round(self, h: complex, turn: int, reference: float) -> bool:
        """
        Whether following the boundary from ``h`` by ``turn`` soon shows the goal.

        The robot follows the boundary in thought, without committing, in strides of two
        steps (hugging, without the look-ahead of :meth:`_bridge`) over up to
        :data:`SIDE_LOOK_AHEAD` steps, stopping where the world border cuts it, and looks
        for a point closer to the goal than ``reference`` from which the straight line to
        the goal is free over ``dist_max`` (or to the goal).
        """
        q, heading = h, None
        goal, stride = self.goal, 2.0 * self.step
        field, margin, bounds = self.field, self.margin, self.bounds
        for n in range(SIDE_LOOK_AHEAD // 2):
            field.update(q, stride)
            obstacle_arcs = field.blocked_arcs(q, stride, margin)
            wall_arcs = border_arcs(q, stride, bounds)
            if n and self._leave_point(q, obstacle_arcs + wall_arcs, reference):
                to_goal = goal - q
                length = min(abs(to_goal), self.config.dist_max)
                if self.segment_clear(q, q + to_goal * (length / abs(to_goal))):
                    return True
            k, cut = self._follow_step(q, heading, turn, obstacle_arcs, wall_arcs)
            if k is None or (cut and heading is not None):
                return False
            new = q + stride * self.directions[k]
            heading, q = new - q, new
        return False

    def _leave_point(self, q: complex, arcs: List[Arc], reference: float) -> bool:
        """Whether ``q`` is closer to the goal than ``reference`` with a free step to it."""
        to_goal = self.goal - q
        if abs(to_goal) >= reference:
            return False
        return blocked_by(arcs, math.atan2(to_goal.imag, to_goal.real)) is None

    def _follow_step(self, q: complex, heading: Optional[complex], turn: int,
                     obstacle_arcs: List[Arc], wall_arcs: List[Arc],
                     long_arcs: Optional[List[Arc]] = None) -> Tuple[Optional[int], bool]:
        """
        Return the next boundary-following candidate, and whether the border cut it.

        The scan starts from the wall: at the hit point from the goal direction (blocked
        there), later from the side of the last step's direction where the wall is (turned
        further back when that side is free, or towards the nearest obstacle), and turns
        towards open space (:func:`~apf_dwa_planner.core.escape.first_free`); given the arcs
        of the look-ahead, :meth:`_bridge` may turn it a little further. ``cut`` says that the
        world border, not an obstacle, decided the hugging candidate.
        """
        arcs = obstacle_arcs + wall_arcs
        if heading is None:
            to_goal = self.goal - q
            start = math.atan2(to_goal.imag, to_goal.real)
        else:
            start = math.atan2(heading.imag, heading.real) - turn * _HALF_PI
            if blocked_by(arcs, start) is None:
                behind = first_blocked(arcs, start, -turn, _HALF_PI)
                if behind is not None:
                    start = behind
                else:
                    _, towards = self.field.nearest(q)
                    if towards:
                        start = math.atan2(towards.imag, towards.real)
        k = self._scan(q, arcs, start, turn)
        if k is None:
            return None, False
        cut = bool(wall_arcs) and self._scan(q, obstacle_arcs, start, turn) != k
        if long_arcs is not None:
            k = self._bridge(k, start, turn, long_arcs + wall_arcs)
        return k, cut

    def _bridge(self, k: int, start: float, turn: int, long_arcs: List[Arc]) -> int:
        """
        Prefer a direction free for ``BRIDGE_STEPS`` steps to the hugging candidate ``k``.

        Scanning the circle with the arcs of a longer step gives the first direction, from
        the wall, that stays clear over the look-ahead: it bridges the notches between
        touching obstacles and rounds corners early. It is taken when it turns at most
        ``BRIDGE_TURN`` further from the wall than ``k`` (a narrow passage keeps ``k``).
        """
        k_long = first_free(long_arcs, start, turn, self.num_candidates)
        if k_long is None or k_long == k:
            return k
        extra = ((k_long - k) * turn) % self.num_candidates
        return k if extra * (2.0 * math.pi / self.num_candidates) > BRIDGE_TURN else k_long

    def _scan(self, q: complex, arcs: List[Arc], start: float, turn: int) -> Optional[int]:
        """First free candidate from ``start`` (the arcs are exact, widened by ARC_SLACK)."""
        return first_free(arcs, start, turn, self.num_candidates)

    def _revisits(self, visited: Dict, key: Tuple[int, int], new: complex,
                  motion: complex) -> bool:
        """Whether ``new`` repeats a followed point in the same direction of motion."""
        limit = 0.6 * self.step
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                for point, previous in visited.get((key[0] + dx, key[1] + dy), ()):
                    if abs(point - new) < limit and (previous.conjugate() * motion).real > 0:
                        return True
        return False


def plan(start: ArrayLike, goal: ArrayLike, obstacles: ArrayLike = (),
         config: Optional[PlannerConfig] = None, method: str = 'improved',
         grid: Union[OccupancyMap, PreparedMap, None] = None) -> PlanResult:
    """
    Plan a collision-free path with classic or improved APF, then shorten it.

    Parameters
    ----------
    start, goal : array_like, shape (2,)
        Start and goal (x, y) in m.
    obstacles : array_like, shape (N, 3)
        Circles (x, y, r) in m, as triples or an (N, 3) array; may be empty.
    config : PlannerConfig, optional
        Parameters; the paper's Table I when omitted.
    method : {'improved', 'classic'}
        ``'improved'``: APF with the escape of Section III.B; ``'classic'``: plain APF that
        fails at the first local minimum.
    grid : OccupancyMap or PreparedMap, optional
        A map to plan on besides the circles (see :mod:`~apf_dwa_planner.core.grid` for
        how its cells become obstacles). A :class:`~apf_dwa_planner.core.grid.PreparedMap`
        is reused as it is; an ``OccupancyMap`` is prepared for this call (its distance
        transform).

    Returns
    -------
    PlanResult
        ``SUCCESS`` with ``raw_path`` from start to goal (every point and segment clear of
        obstacles by ``safety_margin``) and ``optimized_path`` its shortening; otherwise a
        typed failure whose message names the numbers. Never raises for bad input.

    Notes
    -----
    The walk, its local-minimum test and its escape are described in the module
    docstring; :mod:`apf_dwa_planner.core.shortening` describes the shortening.

    """
    t0 = time.perf_counter()
    if config is None:
        config = PlannerConfig()
    if not isinstance(config, PlannerConfig):
        return _failure(PlanStatus.INVALID_INPUT,
                        f'config must be a PlannerConfig, got {type(config).__name__}',
                        str(method), t0)
    if not isinstance(method, str) or method not in METHODS:
        return _failure(PlanStatus.INVALID_INPUT,
                        f'method must be one of {", ".join(METHODS)}, got {method!r}',
                        str(method), t0)
    try:
        start_xy = as_point(start, 'start')
        goal_xy = as_point(goal, 'goal')
        obs = as_obstacles(obstacles)
    except ValueError as error:
        return _failure(PlanStatus.INVALID_INPUT, str(error), method, t0)
    if grid is not None and not isinstance(grid, (OccupancyMap, PreparedMap)):
        return _failure(PlanStatus.INVALID_INPUT,
                        f'grid must be an OccupancyMap or a PreparedMap, got '
                        f'{type(grid).__name__}', method, t0)
    problem = _check_inputs(start_xy, goal_xy, obs, config)
    if problem is not None:
        return _failure(problem[0], problem[1], method, t0)

    step = config.step_size
    reach = max(config.rho_0, config.dist_max + config.safety_margin,
                config.safety_margin + (BRIDGE_STEPS + BRIDGE_SLACK) * step)
    skin = max(10.0 * step, 0.5)
    field: Union[DiscField, GridField]
    if grid is None:
        field = DiscField(obs, reach, skin)
    else:
        prepared = grid if isinstance(grid, PreparedMap) else PreparedMap(grid)
        field = GridField(prepared, reach, skin, obs,
                          safety_reach=config.safety_margin + (BRIDGE_STEPS + 1) * step)
        problem = _check_map(start_xy, goal_xy, field, config)
        if problem is not None:
            return _failure(problem[0], problem[1], method, t0)
    deadline = t0 + config.timeout
    walk = _Walk(start_xy, goal_xy, field, config, method == 'improved', deadline)
    try:
        _run(walk)
    except _Failure as failure:
        return _failure(failure.status, failure.message, method, t0, walk.array(),
                        len(walk.path) - 1, walk.escapes)
    raw = walk.array()
    iterations = len(raw) - 1
    try:
        optimized = shorten_path(raw, obs if grid is None else field, config.safety_margin,
                                 config.shortening, deadline=deadline)
    except DeadlineExceeded:
        return _failure(PlanStatus.TIMEOUT,
                        f'planning exceeded timeout = {config.timeout:g} s while shortening '
                        f'({config.shortening}) a raw path of {len(raw)} points',
                        method, t0, raw, iterations, walk.escapes)
    raw_length = path_length(raw)
    optimized_length = path_length(optimized)
    escaped = sum(1 for e in walk.escapes if e.escaped)
    message = (f'reached the goal {format_point(goal_xy)}: raw path {raw_length:.3f} m in '
               f'{len(raw)} points, shortened to {optimized_length:.3f} m in '
               f'{len(optimized)} points, {escaped} local minima escaped')
    return PlanResult(status=PlanStatus.SUCCESS, message=message, method=method,
                      raw_path=raw, optimized_path=optimized, raw_length=raw_length,
                      optimized_length=optimized_length, iterations=iterations,
                      escapes=tuple(walk.escapes), planning_time=time.perf_counter() - t0)


def _run(walk: _Walk) -> None:
    """Walk until the goal is reached; raises :class:`_Failure` otherwise."""
    cfg = walk.config
    pending: Optional[str] = None            # a local minimum found by a look-ahead
    while True:
        if pending is None:
            if walk.try_arrive():
                return
            walk.check_time()
            limit = cfg.max_iterations - (len(walk.path) - 1)
            points, outcome = walk.apf_run(walk.q, max(limit, 0))
            walk.extend(points)
            if outcome == 'arrived':
                return
            if outcome == 'limit':
                walk._out_of_steps()
            reason = outcome
        else:
            reason = pending
        if reason == 'limit':
            pending = None
            continue
        if not walk.improved:
            q = walk.q
            raise _Failure(PlanStatus.NO_VALID_PATH,
                           f'classic APF stopped at a local minimum ({reason}) at {_xy(q)}, '
                           f'{abs(walk.goal - q):.3f} m from the goal, after '
                           f'{len(walk.path) - 1} steps')
        pending = walk.escape(reason)
        if pending is None:
            return
        if pending == 'arrived':
            return
