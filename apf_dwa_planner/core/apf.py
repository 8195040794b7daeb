"""
The APF walker: steps along the resultant force, and the geometry of single steps.

:class:`ApfWalker` walks APF along F = F_att + F_rep (Section II.A with the bounded
attraction of Section III.A, eq. 2), tests single steps and straight runs against a
:class:`~apf_dwa_planner.core.field.Field`, arrives on the goal, and runs the leave
look-ahead that the escapes share. It commits to the raw-path ledger
(:class:`~apf_dwa_planner.core.ledger.RawPath`); how an escape moves is the business of the
escape strategies (:mod:`~apf_dwa_planner.core.strategy`). The choices are described in
:mod:`~apf_dwa_planner.core.planner`.
"""

from __future__ import annotations

import enum
import math
from typing import List, Optional, Tuple

from apf_dwa_planner.core.config import PlannerConfig
from apf_dwa_planner.core.escape import border_arcs
from apf_dwa_planner.core.escape import directions_list
from apf_dwa_planner.core.field import Arc
from apf_dwa_planner.core.field import Field
from apf_dwa_planner.core.forces import attractive_force_at
from apf_dwa_planner.core.forces import attractive_potential_at
from apf_dwa_planner.core.geometry import TIE
from apf_dwa_planner.core.ledger import RawPath
from apf_dwa_planner.core.result import MinimumReason
import numpy as np

ZERO_FORCE = 1e-9
"""Resultant force magnitude below which the robot is at a local minimum (Fig. 2)."""

CHATTER = 0.5
"""Cosine of the turn between the forces at both ends of a step beyond which it is corrected."""

LOOK_AHEAD = 2.0
"""Length of the leave test's APF look-ahead, in units of ``rho_0``."""


class Stop(str, enum.Enum):
    """Why an APF run ended: arrival, its step limit, or a local minimum (three reasons)."""

    ARRIVED = 'arrived'
    LIMIT = 'limit'
    ZERO_FORCE = 'zero_force'
    BLOCKED = 'blocked'
    OSCILLATION = 'oscillation'

    @property
    def reason(self) -> MinimumReason:
        """Return the local-minimum reason of a run that stopped at one."""
        return MinimumReason(self.value)


Run = Tuple[List[complex], Stop]
"""An APF run that was not committed yet: its points and why it stopped."""


class ApfWalker:
    """
    APF on a field, committing to a raw path.

    Parameters
    ----------
    path : RawPath
        The ledger to commit to; its last point is the robot.
    field : Field
        The obstacles.
    config : PlannerConfig
        The parameters.
    improved : bool
        Whether local minima are escaped (the improved method) or end the plan (classic).

    """

    def __init__(self, path: RawPath, field: Field, config: PlannerConfig, improved: bool
                 ) -> None:
        self.path = path
        self.config = config
        self.field = field
        self.improved = improved
        self.goal = path.goal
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
        self.look_ahead = min(max(8, math.ceil(LOOK_AHEAD * config.rho_0 / self.step)), 400)
        self.look_ahead_min = max(2, self.look_ahead // 4)

    @property
    def q(self) -> complex:
        """Return the current position."""
        return self.path.q

    # --- geometry of single steps ----------------------------------------------------------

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
        field = self.field
        if length <= field.skin:
            field.update(a, length)
            clearance = field.clearance(b)
            return clearance >= margin and field.step_clear(a, b, self.margin, clearance)
        ends = np.array([[a.real, a.imag], [b.real, b.imag]])
        return bool(field.global_clearance(ends[1:], margin)[0] >= margin
                    and field.segments_clear(ends[:1], ends[1:], self.margin)[0])

    def straight_points(self, q: complex, target: complex) -> List[complex]:
        """Points ``step_size`` apart from ``q`` (excluded) to ``target`` (included)."""
        delta = target - q
        length = abs(delta)
        n = max(1, math.ceil(length / self.step - 1e-9))
        return [q + delta * (k / n) for k in range(1, n)] + [target]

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

    def potential(self, q: complex) -> float:
        """Return the total potential U = U_att + U_rep at ``q`` (eq. 1 and the repulsion)."""
        self.field.update(q)
        return (attractive_potential_at(q - self.goal, self.k_att, self.d_0)
                + self.field.repulsive_potential(q, self.k_rep, self.inv_rho_0))

    # --- APF -------------------------------------------------------------------------------

    def apf_run(self, q: complex, limit: int) -> Run:
        """
        Walk APF from ``q`` without committing: the points and why the run stopped.

        Each step goes ``step_size`` along F = F_att + F_rep (eq. 2 and the classic
        repulsion). The clearance and the repulsion of the new point come from one pass over
        the nearby obstacles, and the repulsion is reused for the next step.

        Returns
        -------
        points : list of complex
            The steps taken (the goal last when it arrived).
        stop : Stop
            ``ARRIVED``, ``LIMIT`` (``limit`` steps taken, or ``max_iterations`` spent) or
            the local-minimum reason.

        """
        goal, step, margin = self.goal, self.step, self.margin
        field, k_att, d_0 = self.field, self.k_att, self.d_0
        k_rep, inv_rho_0 = self.k_rep, self.inv_rho_0
        bounds, skin, tolerance = self.bounds, field.skin, self.tolerance
        xmin, ymin, xmax, ymax = bounds if bounds is not None else (0.0, 0.0, 0.0, 0.0)
        probe = field.probe
        # |new - goal| and |F| of the new point are kept for the next step.
        blocked_near, step_near = margin + TIE, margin + step
        points: List[complex] = []
        path = self.path
        limit = min(limit, path.budget)         # max_iterations may end this run first
        spent = 0
        recent = path.points[-self.window:]
        window, half = self.window, self.half_step
        field.update(q, step)
        force = (attractive_force_at(q - goal, k_att, d_0)
                 + field.repulsion(q, k_rep, inv_rho_0))
        size = abs(force)
        dist = abs(q - goal)
        for n in range(limit):
            if dist <= tolerance and self.segment_clear(q, goal):
                points.append(goal)
                path.spend(n + 1 - spent)
                return points, Stop.ARRIVED
            if size < ZERO_FORCE:
                path.spend(n - spent)
                return self._stopped(points, q, dist, Stop.ZERO_FORCE)
            direction = force / size
            new = q + step * direction
            if abs(q - field.anchor) + step > skin:
                field.update(q, step)
            clearance, repulsion = probe(new, k_rep, inv_rho_0)
            ahead = attractive_force_at(new - goal, k_att, d_0) + repulsion
            dist_new = abs(new - goal)
            size = abs(ahead)
            if (ahead * direction.conjugate()).real < CHATTER * size:
                # The step overshoots the floor of a valley: take the bisector of the
                # directions at both ends (Heun's correction of the fixed step).
                bisector = direction + ahead / size
                if abs(bisector) > ZERO_FORCE:
                    new = q + bisector * (step / abs(bisector))
                    clearance, repulsion = probe(new, k_rep, inv_rho_0)
                    ahead = attractive_force_at(new - goal, k_att, d_0) + repulsion
                    dist_new, size = abs(new - goal), abs(ahead)
            if bounds is not None and not (xmin <= new.real <= xmax
                                           and ymin <= new.imag <= ymax):
                slid = self._slide(q, new)
                if slid is None:
                    path.spend(n + 1 - spent)
                    return self._stopped(points, q, dist, Stop.BLOCKED)
                new = slid
                clearance, repulsion = probe(new, k_rep, inv_rho_0)
                ahead = attractive_force_at(new - goal, k_att, d_0) + repulsion
                dist_new, size = abs(new - goal), abs(ahead)
            if clearance < step_near and (clearance < blocked_near or not field.step_clear(
                    q, new, margin, clearance)):
                path.spend(n + 1 - spent)
                return self._stopped(points, q, dist, Stop.BLOCKED)
            # Oscillation: back within step_size / 2 of one of the last points. Consecutive
            # points are at most a step apart, so a point at distance d is followed by
            # (d - half) / step points that are all at least half away: skip them.
            end = len(recent)
            i = end - window if end > window else 0
            while i < end:
                d = abs(recent[i] - new)
                if d < half:
                    path.spend(n + 1 - spent)
                    return self._stopped(points, q, dist, Stop.OSCILLATION)
                i += 1 if d < half + step else int((d - half) / step)
            if dist <= d_0 and dist_new >= dist:
                # Final approach: the field would not bring the robot closer to a goal it
                # can reach in a straight line.
                run = self.straight_run(q, goal)
                if run is not None:
                    points.extend(run)
                    path.spend(n + len(run) - spent)
                    return points, Stop.ARRIVED
            points.append(new)
            recent.append(new)
            q, force, dist = new, ahead, dist_new
            if n & 63 == 63:
                path.spend(n + 1 - spent)
                spent = n + 1
                path.check_time()
                del recent[:-window]
        path.spend(limit - spent)
        return points, Stop.LIMIT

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

    def _stopped(self, points: List[complex], q: complex, dist: float, stop: Stop) -> Run:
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
                self.path.spend(len(run))
                return points, Stop.ARRIVED
        return points, stop

    # --- arrival and the leave look-ahead --------------------------------------------------

    def try_arrive(self) -> bool:
        """Step onto the goal when it is within ``goal_tolerance`` and the segment is clear."""
        q = self.q
        if q == self.goal:
            return True
        if abs(self.goal - q) <= self.tolerance and self.segment_clear(q, self.goal):
            self.path.append(self.goal)
            return True
        return False

    def probe(self, q: complex, reference: float) -> Optional[Run]:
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
        (list of complex, Stop) or None
            The look-ahead's points and why it stopped, when the escape may end here: it
            arrived, ran its length, or stopped a step closer to the goal than
            ``reference`` after at least a quarter of its length.

        """
        points, stop = self.apf_run(q, self.look_ahead)
        if stop in (Stop.ARRIVED, Stop.LIMIT):
            return points, stop
        end = points[-1] if points else q
        if (len(points) >= self.look_ahead_min
                and abs(self.goal - end) < min(reference, abs(self.goal - q)) - self.step):
            return points, stop
        return None
