"""
The escape among circles: round the obstacle, of the Bug2 / DistBug family.

:class:`BoundaryEscape` escapes from a local minimum of APF (Section III.B) by following the
boundary of the obstacles inflated by ``safety_margin``, the paper's score G choosing the
side, until APF can resume ("after robot escapes from local minima, we continue to use the
traditional APF method").

The escape, step by step
------------------------
1. *Towards the goal.* From the local minimum the robot steps straight at the goal.
2. *Hit.* Where that step would break the margin, the hit point H, the paper's score
   G = alpha * heading + beta * dist (eqs. 3-6) is evaluated on the escape circle and the
   robot turns to the side of the goal line on which the best candidate lies; a candidate
   counts when its direction stays clear of the obstacles over ``dist_max``, the score's
   own horizon. Both sides are then followed in thought for up to :data:`SIDE_LOOK_AHEAD`
   steps, to the first point closer to the goal than H with the goal in sight (over
   ``dist_max``); a side's way round is the length followed to there plus the straight
   distance on to the goal. The score's side is kept unless the other way round is shorter
   than :data:`SIDE_RATIO` of it (or the score's side shows no such point and the other
   does): the score, which sees only ``dist_max`` ahead, decides between ways of about the
   same length.
3. *Follow.* The robot then follows the boundary of the obstacles inflated by
   ``safety_margin``, with the obstacle on the side it turned away from: every step goes to
   the first free candidate of the circle when the circle is scanned from the wall towards
   open space, or to the first that stays clear (by :data:`BRIDGE_SLACK` steps more) over
   :data:`BRIDGE_STEPS` steps if that turns at most :data:`BRIDGE_TURN` further: the path
   bridges the notches between touching obstacles instead of dipping into each.
4. *Leave.* A point of the escape may end it when it is closer to the goal than H (in
   step 1: than the local minimum) and the step towards the goal is free. It does end it
   when, in addition, APF started there does not undo the progress: a look-ahead of
   ``2 rho_0 / step_size`` APF steps reaches the goal, runs its length without a local
   minimum, or stops at a local minimum a step closer to the goal than H after at least a
   quarter of its length. The look-ahead's steps become the path (APF resumes). Tried again
   only a step closer to the goal than the last try (in step 1 at doubling distances).

Straight steps are ``step_size`` long towards the goal; follow steps go to candidates of the
circle; every escape step keeps the margin, as every APF step does.

One escape per well
-------------------
APF resumes only where it cannot slide back into the well it left, so the next local minimum
lies in another well, a step closer to the goal than the last hit point.

Completeness
------------
The walk is complete in the way Bug2 is (a reachable goal is reached, an unreachable one is
reported), and every verdict of no path is checked on a grid:

* *Loop.* When the boundary comes back to a point the escape has followed, in the same
  direction, it has been followed all round. If no point of it was closer to the goal than H
  with a free step towards the goal, the goal is unreachable (the goal, or the start, is
  enclosed).
* *World border.* When ``world_bounds`` cut the boundary, the way from H to the border is a
  dead end: it is taken off the path, and the robot follows the boundary from H the other
  way (a planner need not drive back what it has only explored; ``Escape.side`` then names
  the second side). Meeting the border a second time without such a point means a wall
  from border to border.
* *Check.* Either verdict is confirmed on the grid of :mod:`~apf_dwa_planner.core.fallback`
  (``NO_VALID_PATH`` at once); where the grid finds a way after all, the robot walks the
  grid's path (``Escape.fallback = 'grid'``).
* *Bug2.* When leave points exist but every look-ahead from them failed, or a local minimum
  lies no closer to the goal than an earlier hit point (APF went back), the rest of the plan
  is plain Bug2 (``Escape.fallback = 'bug2'``): straight at the goal, round what is hit,
  leave at the first point closer than the hit point with a free step towards the goal.
  Bug2 needs no look-ahead and ends at the goal or in a verdict.
"""

from __future__ import annotations

import math
from typing import Dict, List, Optional, Tuple, Union

from apf_dwa_planner.core.apf import ApfWalker
from apf_dwa_planner.core.apf import Run
from apf_dwa_planner.core.escape import arcs_mask
from apf_dwa_planner.core.escape import blocked_by
from apf_dwa_planner.core.escape import border_arcs
from apf_dwa_planner.core.escape import first_blocked
from apf_dwa_planner.core.escape import first_free
from apf_dwa_planner.core.escape import turning_side
from apf_dwa_planner.core.field import Arc
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.ledger import Failure
from apf_dwa_planner.core.ledger import xy
from apf_dwa_planner.core.result import Fallback
from apf_dwa_planner.core.result import PlanStatus
from apf_dwa_planner.core.result import Route
from apf_dwa_planner.core.strategy import EscapeRecord
import numpy as np

BRIDGE_STEPS = 6
"""The follower steps in a direction that stays free for this many steps where it can."""

BRIDGE_TURN = math.radians(60.0)
"""Largest extra turn away from the wall that the look-ahead of the follower may add."""

SIDE_LOOK_AHEAD = 120
"""Follow steps of the look-ahead on each side at the hit point (12 m with Table I's step)."""

SIDE_RATIO = 0.9
"""The other side's way round overrules the score when shorter than this share of its side's."""

BRIDGE_SLACK = 0.2
"""Extra clearance, in steps, that the follower's look-ahead keeps beyond the margin."""

_HALF_PI = 0.5 * math.pi


class BoundaryEscape:
    """
    The escape that rounds the obstacles (steps 1-4 above), one per plan.

    Parameters
    ----------
    walker : ApfWalker
        The walk it escapes for.

    Attributes
    ----------
    bug : bool
        Whether the plan is in plain Bug2 (once entered, to the end).
    progress : float
        Distance to the goal in m of the last hit point (or local minimum) left.

    """

    route: Route = 'boundary'

    def __init__(self, walker: ApfWalker) -> None:
        self.walker = walker
        self.path = walker.path
        self.field = walker.field
        self.config = walker.config
        self.goal, self.step, self.margin = walker.goal, walker.step, walker.margin
        self.bounds = walker.bounds
        self.directions, self.num_candidates = walker.directions, walker.num_candidates
        # The candidates' offsets from the robot (m), the same products at every hit point.
        self.offsets: ComplexArray = self.step * np.array(self.directions, dtype=np.complex128)
        self.bug = False
        self.progress = math.inf

    @property
    def fallback(self) -> Fallback:
        """Return ``'bug2'`` once plain Bug2 has taken over, else empty."""
        return 'bug2' if self.bug else ''

    def arrived(self) -> bool:
        """Return ``False``: the raw path stays what the walk did."""
        return False

    def escape(self, record: EscapeRecord) -> Optional[Run]:
        """Run steps 1-4 of the escape, then the Bug2 fallback if it comes to that."""
        walker, path = self.walker, self.path
        goal = self.goal
        if not self.bug and abs(goal - walker.q) >= self.progress - self.step:
            self.bug = True                # APF went back: Bug2 from here on
        reference = abs(goal - walker.q)          # the local minimum, then the hit point
        try_at = reference - self.step          # next leave try in step 1
        spacing = self.step
        while True:
            # Step 1 (and Bug2's motion to goal): straight at the goal.
            while True:
                path.check_time()
                if walker.try_arrive():
                    return None
                q = walker.q
                dist = abs(goal - q)
                new = goal if dist <= self.step else q + (goal - q) * (self.step / dist)
                if not walker.segment_clear(q, new):
                    break
                path.append(new)
                if not self.bug and abs(goal - new) <= try_at:
                    found = walker.probe(new, reference)
                    if found is not None:
                        record.end = len(path) - 1
                        self.progress = min(self.progress, reference)
                        return found
                    spacing *= 2.0
                    try_at = abs(goal - new) - spacing
            # Steps 2-4: round the obstacle from the hit point.
            hit = len(path) - 1
            if record.hit < 0:
                record.hit = hit
            followed = self._follow(record, hit)
            if followed is None:
                return None                     # arrived
            if not isinstance(followed, bool):
                record.end = len(path) - 1
                self.progress = min(self.progress, abs(goal - path[hit]))
                return followed
            # Bug2 leave: straight at the goal again from here.
            reference = abs(goal - walker.q)

    def _turning_side(self, q: complex, obstacle_arcs: List[Arc], wall_arcs: List[Arc]
                      ) -> int:
        """
        Step 2: the side of the goal line where the score G is best.

        A candidate counts as feasible when its direction stays clear of the obstacles over
        ``dist_max``, the horizon of the score's dist term (and its step stays inside the
        world): the score then sees which way the obstacle ends sooner. Where no direction
        is free that far, the step's own feasibility is used.
        """
        offsets = self.offsets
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

    def _follow(self, record: EscapeRecord, hit: int) -> Union[None, bool, Run]:
        """
        Follow the boundary from the hit point until a leave (steps 2-4).

        Returns ``None`` on arrival, ``True`` for a Bug2 leave (go straight again), or the
        committed look-ahead (points, outcome) when APF resumes.
        """
        walker, path = self.walker, self.path
        goal, step = self.goal, self.step
        h = path[hit]
        reference = abs(goal - h)
        turn = self._turning_side(h, *walker.arcs(h))
        bound = SIDE_RATIO * self._way_round(h, turn, reference)
        if self._way_round(h, -turn, reference, bound) < bound:
            turn = -turn                        # the other way round is clearly shorter
        if record.turn == 0:
            record.turn = turn
        heading: Optional[complex] = None       # direction of the last follow step
        try_at = reference                      # leave tries only closer than this
        saw_leave_point = False
        borders = 0
        visited: Dict[Tuple[int, int], List[Tuple[complex, complex]]] = {}
        cell = step
        field, margin = self.field, self.margin
        look, look_margin = BRIDGE_STEPS * step, margin + BRIDGE_SLACK * step
        while True:
            path.check_time()
            if walker.try_arrive():
                return None
            q = walker.q
            # Every question below is asked at q itself, and a list exact at q holds every
            # obstacle within its reach of q (the look-ahead's arcs need look + look_margin,
            # within it): the same obstacles in the same order as a list made for the
            # look's radius, rebuilt less often.
            field.update(q)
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
                    found = walker.probe(q, reference)
                    if found is not None:
                        return found
            # Step 3: the next step along the boundary.
            k, cut = self._follow_step(q, heading, turn, obstacle_arcs, wall_arcs, long_arcs)
            if k is None:
                raise Failure(PlanStatus.NO_VALID_PATH,
                              f'no path: every step from {xy(q)} breaks safety_margin = '
                              f'{self.margin:g} m or leaves the world; {path.closest()}',
                              verdict=True)
            if cut and heading is not None:
                # The world border cuts the boundary: back to H, and round the other way.
                borders += 1
                if borders >= 2:
                    if not saw_leave_point:
                        raise Failure(
                            PlanStatus.NO_VALID_PATH,
                            f'no path: the obstacles met at {xy(h)} reach world_bounds on '
                            f'both sides, a wall from border to border between the robot '
                            f'and the goal; {path.closest()}', verdict=True)
                    self.bug = True
                    borders = 0
                path.drop_after(hit)            # the way to the border is a dead end
                turn, heading, try_at = -turn, None, reference
                if hit == record.hit:
                    record.turn = turn       # the side the raw path rounds
                visited.clear()
                continue
            new = q + step * self.directions[k]
            motion = new - q
            key = (math.floor(new.real / cell), math.floor(new.imag / cell))
            if heading is not None and self._revisits(visited, key, new, motion):
                if not saw_leave_point or self.bug:
                    raise Failure(
                        PlanStatus.NO_VALID_PATH,
                        f'no path: the boundary of the obstacles met at {xy(h)} closes on '
                        f'itself with no point closer to the goal than '
                        f'{reference:.3f} m that has a free step towards it: the goal, or '
                        f'the robot where APF stopped at {xy(path[record.start])}, is '
                        f'enclosed; {path.closest()}', verdict=True)
                self.bug = True
                visited.clear()
            visited.setdefault(key, []).append((new, motion))
            path.append(new)
            heading = motion

    def _way_round(self, h: complex, turn: int, reference: float, bound: float = math.inf
                   ) -> float:
        """
        Estimate the length in m of the way round from ``h`` by ``turn`` (inf: none seen).

        The robot follows the boundary in thought, without committing, in strides of two
        steps (hugging, without the look-ahead of :meth:`_bridge`) over up to
        :data:`SIDE_LOOK_AHEAD` steps, stopping where the world border cuts it, and looks
        for a point closer to the goal than ``reference`` from which the straight line to
        the goal is free over ``dist_max`` (or to the goal). The estimate is the length
        followed to the first such point plus its straight distance to the goal.

        The search stops (inf) once it cannot come under ``bound``: after ``n`` strides at
        ``q`` every later estimate is at least ``n * stride + |goal - q|``, each stride being
        ``stride`` long (the triangle inequality).
        """
        q, heading = h, None
        goal, stride = self.goal, 2.0 * self.step
        field, margin, bounds = self.field, self.margin, self.bounds
        strides = SIDE_LOOK_AHEAD // 2
        for n in range(strides + 1):
            to_goal = goal - q
            if n * stride + abs(to_goal) >= bound:
                break
            self.path.spend(1)
            if n & 15 == 15:
                self.path.check_time()
            field.update(q)                     # the questions are asked at q
            obstacle_arcs = field.blocked_arcs(q, stride, margin)
            wall_arcs = border_arcs(q, stride, bounds)
            if n and self._leave_point(q, obstacle_arcs + wall_arcs, reference):
                length = min(abs(to_goal), self.config.dist_max)
                if self.walker.segment_clear(q, q + to_goal * (length / abs(to_goal))):
                    return n * stride + abs(to_goal)
            if n == strides:
                break
            k, cut = self._follow_step(q, heading, turn, obstacle_arcs, wall_arcs)
            if k is None or (cut and heading is not None):
                return math.inf
            new = q + stride * self.directions[k]
            heading, q = new - q, new
        return math.inf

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
        x, y = key
        cell = visited.get
        for cx in (x - 1, x, x + 1):
            for cy in (y - 1, y, y + 1):
                for point, previous in cell((cx, cy), ()):
                    if abs(point - new) < limit and (previous.conjugate() * motion).real > 0:
                        return True
        return False
