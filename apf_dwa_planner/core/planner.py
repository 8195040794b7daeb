"""
The planner: classic APF and the improved APF of Hu et al. 2019 with path shortening.

:func:`plan` walks from the start in steps of ``step_size`` along the resultant force
(Section II.A with the bounded attraction of Section III.A). The ``'classic'`` method stops
at the first local minimum and reports ``NO_VALID_PATH``. The ``'improved'`` method escapes
from it with the DWA-style evaluation of Section III.B and then goes on with APF, as the
paper does ("after robot escapes from local minima, we continue to use the traditional APF
method"). A successful raw path is then shortened (Section IV).

Choices where the paper is silent
---------------------------------
Local minimum
    Detected before an APF step is taken, for one of three reasons: ``'zero_force'`` (the
    resultant force is below ``1e-9``, Fig. 2), ``'blocked'`` (the step would end within
    ``safety_margin`` of an obstacle surface, leave the world rectangle, or its segment would
    fail the rectangle test of Section IV), or ``'oscillation'`` (the step would return within
    ``step_size / 2`` of one of the last ``oscillation_window`` path points: the robot is
    circling in a potential well, Fig. 3, which also covers the back-and-forth of a fixed step
    around an equilibrium).
End of an escape
    The escape ends, and APF resumes, once the robot stands where the total potential
    U = U_att + U_rep is lower than at the local minimum: in practice where the escape has
    rounded the obstacles that made the well. Continuous gradient descent never climbs back to
    the minimum; a fixed step can overshoot, and if APF does slide back, the oscillation test
    fires and a new escape starts on new ground.
Not walking back into the well
    An escape candidate is infeasible when it lies closer than ``step_size`` to a point that an
    escape has stood on (a tabu set over all escapes of the plan), within ``safety_margin`` of
    an obstacle surface, outside the world rectangle, or when its segment fails the rectangle
    test. Points of APF descents are not tabu: a trail of points ``step_size`` apart with a
    tabu radius of ``step_size`` would be a wall, and the approach path could cut off the way
    round the obstacles. Where some feasible candidate keeps ``LANE_SPACING`` (2) steps from
    the escape points older than the last ``RECENT_POINTS`` (4), only those are kept: when
    the score sweeps a pocket, its lanes are two steps apart instead of one, which halves the
    sweep. When APF leads back into a well, the oscillation test fires again and the next
    escape must find new ground.
Dead ends
    The escape is a depth-first search guided by G: when no candidate is feasible, the robot
    steps back one point along its path (the step back is part of the raw path) and scores
    candidates there, backing out of the escape and then out of earlier APF steps if need
    be. The walk fails with ``NO_VALID_PATH`` only when it has backed up to the start with
    nothing left to explore, so a passage wider than the safety margin that the tabu spacing
    can reach is found within ``max_iterations``.
Termination
    The walk ends on reaching the goal (success), after ``max_iterations`` steps or when the
    escape has backed up to the start with nothing left (``NO_VALID_PATH``), or after
    ``timeout`` seconds (``TIMEOUT``). ``timeout`` bounds the whole call, shortening included:
    a shortening that would finish late is a ``TIMEOUT`` too. Nothing but a path that ends
    exactly on the goal is a success.
Arrival
    When the goal is within ``goal_tolerance`` and the straight segment to it passes the
    rectangle test, the goal itself is appended as the last point.
Occupancy
    The start (goal) is occupied when it lies within ``safety_margin`` of an obstacle
    surface, because no segment from (to) it could pass the rectangle test of Section IV.

Performance
-----------
The walk keeps a Verlet neighbour list: the obstacles whose surface lies within
``max(rho_0, dist_max, safety_margin + step_size)`` plus a skin of the list's anchor. It is
rebuilt (one vectorised pass over all obstacles) only when the robot has moved more than
the skin, so a step costs a few numpy operations over the nearby obstacles, whatever the
obstacle count.
"""

from __future__ import annotations

import math
import time
from typing import Any, List, Optional, Sequence, Tuple

from apf_dwa_planner.core.config import PlannerConfig
from apf_dwa_planner.core.escape import candidate_directions
from apf_dwa_planner.core.escape import evaluate_candidates
from apf_dwa_planner.core.escape import heading_degrees
from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.geometry import as_point
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.geometry import format_point
from apf_dwa_planner.core.geometry import in_bounds
from apf_dwa_planner.core.geometry import path_length
from apf_dwa_planner.core.geometry import rectangle_distance_in_frames
from apf_dwa_planner.core.geometry import rectangle_frames
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.result import Escape
from apf_dwa_planner.core.result import PlanResult
from apf_dwa_planner.core.result import PlanStatus
from apf_dwa_planner.core.shortening import DeadlineExceeded
from apf_dwa_planner.core.shortening import shorten_path
import numpy as np

METHODS: Tuple[str, ...] = ('improved', 'classic')
"""Planning methods accepted by :func:`plan`."""

ZERO_FORCE = 1e-9
"""Resultant force magnitude below which the robot is at a local minimum (Fig. 2)."""

LANE_SPACING = 2.0
"""Preferred distance, in steps, of an escape candidate from older escape points."""

RECENT_POINTS = 4
"""Path points behind the robot that the lane spacing leaves out (they are its own track)."""


class _NeighbourList:
    """
    Obstacles near an anchor point, rebuilt when the robot leaves the skin (Verlet list).

    Parameters
    ----------
    obstacles : ndarray, shape (N, 3)
        All circles (x, y, r) in m.
    reach : float
        Largest surface distance in m at which an obstacle matters to the walk.
    skin : float
        How far in m the robot (and its candidates) may move from the anchor before the
        list is rebuilt.

    """

    def __init__(self, obstacles: FloatArray, reach: float, skin: float) -> None:
        self._all = obstacles
        self._reach = reach + skin
        self._skin = skin
        self._anchor = complex(math.inf, math.inf)
        self.centres = np.zeros(0, dtype=np.complex128)
        self.radii = np.zeros(0)
        self.obstacles = obstacles[:0]

    def update(self, q: complex, step: float) -> bool:
        """
        Rebuild the list if ``q`` or a point ``step`` away could leave the skin.

        Parameters
        ----------
        q : complex
            Robot position ``x + 1j * y`` in m.
        step : float
            Largest distance in m from ``q`` at which points will be queried.

        Returns
        -------
        bool
            Whether the list was rebuilt.

        """
        if abs(q - self._anchor) + step <= self._skin:
            return False
        self._anchor = q
        obs = self._all
        surface = np.hypot(obs[:, 0] - q.real, obs[:, 1] - q.imag) - obs[:, 2]
        self.obstacles = obs[surface <= self._reach]
        self.centres = self.obstacles[:, 0] + 1j * self.obstacles[:, 1]
        self.radii = self.obstacles[:, 2]
        return True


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
    """Index and surface distance of the first obstacle closer than ``margin``."""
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


class _Walk:
    """
    State of one APF walk: the raw path, the neighbour list and the escapes.

    Points are complex numbers ``x + 1j * y`` inside the walk: one numpy operation then
    handles both coordinates, which halves the per-step overhead that dominates small scenes.
    """

    def __init__(self, start: FloatArray, goal: FloatArray, obstacles: FloatArray,
                 config: PlannerConfig, improved: bool) -> None:
        self.config = config
        self.improved = improved
        self.obstacles = obstacles
        self.goal = complex(goal[0], goal[1])
        self.step = config.step_size
        self.half_step = 0.5 * config.step_size
        self.tabu = config.step_size * (1.0 - 1e-6)    # tabu radius around path points
        self.margin = config.safety_margin
        self.inv_rho_0 = 1.0 / config.rho_0
        self.score_reach = max(config.dist_max, config.safety_margin) + config.step_size
        self.bounds = config.bounds
        # Path buffer, grown by doubling: one point per APF or escape step.
        self.buffer = np.empty(min(config.max_iterations + 2, 1024), dtype=np.complex128)
        self.q = complex(start[0], start[1])
        self.buffer[0] = self.q
        self.count = 1
        self.best = abs(self.goal - self.q)
        reach = max(config.rho_0, config.dist_max, config.safety_margin + self.step)
        self.near = _NeighbourList(obstacles, reach, skin=max(10.0 * self.step, 0.5))
        directions = candidate_directions(config.num_candidates)
        self.offsets = self.step * (directions[:, 0] + 1j * directions[:, 1])
        self.frame_mid, self.frame_rotation, self.frame_half_length = rectangle_frames(
            np.zeros_like(self.offsets), self.offsets)
        self.escapes: List[Escape] = []
        # Path indices of the forward steps (APF and escape) not yet backed out of: the
        # depth-first stack of the escape. Backtracking pops it.
        self.trail: List[int] = [0]
        # Which path points an escape has stood on: the tabu set of the escape.
        self.explored = np.zeros(len(self.buffer), dtype=bool)
        # Centre distances from the current point to the near obstacles, reused by the
        # force once a step has been accepted (None when not known).
        self._centre_dist: Optional[FloatArray] = None

    def path(self) -> FloatArray:
        """Return the raw path so far, shape (N, 2), in m."""
        pts = self.buffer[:self.count]
        return np.stack([pts.real, pts.imag], axis=1)

    def append(self, point: complex) -> None:
        """Add ``point`` to the path and move there."""
        if self.count == len(self.buffer):
            self.buffer = np.concatenate([self.buffer, np.empty_like(self.buffer)])
            self.explored = np.concatenate([self.explored, np.zeros_like(self.explored)])
        self.buffer[self.count] = point
        self.count += 1
        self.q = point
        self.best = min(self.best, abs(self.goal - point))
        self._centre_dist = None

    def _update_near(self) -> None:
        if self.near.update(self.q, self.step):
            self._centre_dist = None

    def _segment_clear(self, a: complex, b: complex, surface_b: float) -> bool:
        """Whether the step a -> b keeps ``safety_margin`` (b's clearance is given)."""
        if surface_b < self.margin:
            return False
        if surface_b >= self.margin + abs(b - a) or len(self.near.radii) == 0:
            return True            # every point of the segment is within |ab| of b
        return bool(segments_clear(np.array([a.real, a.imag]), np.array([b.real, b.imag]),
                                   self.near.obstacles, self.margin)[0])

    def _inside(self, point: complex) -> bool:
        if self.bounds is None:
            return True
        xmin, ymin, xmax, ymax = self.bounds
        return xmin <= point.real <= xmax and ymin <= point.imag <= ymax

    def try_arrive(self) -> bool:
        """Step onto the goal when it is within ``goal_tolerance`` and the segment is clear."""
        q = self.q
        if abs(self.goal - q) > self.config.goal_tolerance:
            return False
        if q == self.goal:
            return True
        self._update_near()
        if abs(self.goal - q) > self.step:
            # The neighbour list covers only a step around the robot; a longer final segment
            # (goal_tolerance > step_size) is tested against every obstacle.
            a, b = np.array([q.real, q.imag]), np.array([self.goal.real, self.goal.imag])
            if not segments_clear(a, b, self.obstacles, self.margin)[0]:
                return False
        else:
            surface = math.inf
            if len(self.near.radii):
                surface = (np.abs(self.near.centres - self.goal) - self.near.radii).min()
            if not self._segment_clear(q, self.goal, surface):
                return False
        self.append(self.goal)
        return True

    def potential(self) -> float:
        """Total potential U = U_att + U_rep at the current point (eq. 1, classic U_rep)."""
        cfg = self.config
        self._update_near()
        dist_goal = abs(self.goal - self.q)
        if dist_goal <= cfg.d_0:
            total = 0.5 * cfg.k_att * dist_goal * dist_goal
        else:
            total = cfg.k_att * cfg.d_0 * (dist_goal - 0.5 * cfg.d_0)
        if len(self.near.radii):
            rho = np.maximum(np.abs(self.near.centres - self.q) - self.near.radii, 1e-12)
            term = np.maximum(1.0 / rho - self.inv_rho_0, 0.0)
            total += 0.5 * cfg.k_rep * float(np.dot(term, term))
        return total

    def apf_step(self) -> Optional[str]:
        """Take one APF step; return the local-minimum reason instead when stuck."""
        reason, new, new_dist = self.apf_proposal()
        if reason is None:
            self.append(new)
            self.trail.append(self.count - 1)
            self._centre_dist = new_dist
        return reason

    def apf_proposal(self) -> Tuple[Optional[str], complex, Optional[FloatArray]]:
        """
        Propose the next APF step from the current point, or say why there is none.

        The step has length ``step_size`` along the resultant force F = F_att + F_rep:
        the bounded attraction of eq. (2) and the classic repulsion, the same formulas as
        :func:`~apf_dwa_planner.core.forces.resultant_force` written for one point.

        Returns
        -------
        reason : str or None
            ``'zero_force'``, ``'blocked'`` or ``'oscillation'`` at a local minimum.
        new : complex
            The proposed point.
        new_dist : ndarray or None
            Centre distances from ``new`` to the near obstacles, for reuse.

        """
        cfg = self.config
        q = self.q
        self._update_near()
        # Attraction, eq. (2): linear within d_0, constant magnitude k_att * d_0 beyond.
        to_goal = self.goal - q
        dist_goal = abs(to_goal)
        force = cfg.k_att * (to_goal if dist_goal <= cfg.d_0 else to_goal * (cfg.d_0 / dist_goal))
        # Repulsion: k_rep (1/rho - 1/rho_0) / rho^2 away from each obstacle within rho_0.
        centres = self.near.centres
        if len(centres):
            away = q - centres
            centre_dist = self._centre_dist if self._centre_dist is not None else np.abs(away)
            rho = np.maximum(centre_dist - self.near.radii, 1e-12)
            weight = np.maximum(1.0 / rho - self.inv_rho_0, 0.0) / (rho * rho * centre_dist)
            force += cfg.k_rep * complex(np.dot(weight, away))
        size = abs(force)
        if size < ZERO_FORCE:
            return 'zero_force', q, None
        new = q + force * (self.step / size)
        new_dist = None
        surface = math.inf
        if len(centres):
            new_dist = np.abs(centres - new)
            surface = (new_dist - self.near.radii).min()
        if not self._inside(new) or not self._segment_clear(q, new, surface):
            return 'blocked', new, None
        window = self.buffer[max(0, self.count - cfg.oscillation_window):self.count]
        if np.abs(window - new).min() < self.half_step:
            return 'oscillation', new, None
        return None, new, new_dist

    def escape_step(self) -> bool:
        """
        Move to the best feasible candidate, eqs. (3)-(6); ``False`` when exhausted.

        Candidates are the ``num_candidates`` points at distance ``step_size``. A candidate
        is infeasible within ``safety_margin`` of an obstacle, outside the world, when its
        segment fails the rectangle test, or closer than ``step_size`` to a point an escape
        has stood on (and, where some candidate allows it, closer than ``LANE_SPACING`` steps
        to the older such points). With no feasible candidate the robot backs up one point
        along its path.
        """
        cfg = self.config
        q = self.q
        self._update_near()
        candidates = q + self.offsets
        near = self.near
        centres, radii, obstacles = near.centres, near.radii, near.obstacles
        if len(radii):
            # Only obstacles within dist_max (or the margin) of a candidate change its score.
            close = np.abs(centres - q) - radii < self.score_reach
            centres, radii, obstacles = centres[close], radii[close], obstacles[close]
        if len(radii):
            # (obstacles, candidates) layout: numpy reduces fast over the leading axis.
            surface = (np.abs(centres[:, None] - candidates) - radii[:, None]).min(axis=0)
            feasible = surface >= self.margin
        else:
            surface = np.full(len(candidates), math.inf)
            feasible = np.ones(len(candidates), dtype=bool)
        if self.bounds is not None:
            xmin, ymin, xmax, ymax = self.bounds
            if not (xmin + self.step <= q.real <= xmax - self.step
                    and ymin + self.step <= q.imag <= ymax - self.step):
                feasible &= ((candidates.real >= xmin) & (candidates.real <= xmax)
                             & (candidates.imag >= ymin) & (candidates.imag <= ymax))
        # Rectangle test of Section IV only where the clearance alone does not settle it.
        unsure = np.flatnonzero(feasible & (surface < self.margin + self.step))
        if len(unsure):
            # Every candidate segment has length step_size: its frame is fixed up to q.
            d = rectangle_distance_in_frames(centres, q + self.frame_mid[unsure],
                                             self.frame_rotation[unsure],
                                             self.frame_half_length[unsure], self.margin)
            feasible[unsure] = ~(d < radii).any(axis=1)
        # Tabu: never closer than step_size to a point an escape has stood on; and, where
        # some candidate allows it, LANE_SPACING steps from the older ones.
        self.explored[self.count - 1] = True
        older = max(self.count - RECENT_POINTS, 0)
        lane = LANE_SPACING * self.step
        visited = self.buffer[:self.count]
        close = self.explored[:self.count] & (np.abs(visited - q) < self.step + lane)
        if close.any():
            gap = visited[close][:, None] - candidates
            gap2 = gap.real * gap.real + gap.imag * gap.imag
            feasible &= gap2.min(axis=0) >= self.tabu * self.tabu
            is_older = np.flatnonzero(close) < older
            if is_older.any():
                spaced = feasible & (gap2[is_older].min(axis=0) >= lane * lane)
                if spaced.any():
                    feasible = spaced
        if not feasible.any():
            return self._backtrack()
        heading = heading_degrees(self.offsets, self.goal - candidates)
        score = evaluate_candidates(heading, surface, feasible, cfg.dist_max)
        self.append(complex(candidates[int(np.argmax(score))]))
        self.trail.append(self.count - 1)
        self.explored[self.count - 1] = True
        return True

    def _backtrack(self) -> bool:
        """Step back along the path from a dead end; ``False`` once back at the start."""
        self.trail.pop()
        if not self.trail:
            return False
        self.append(complex(self.buffer[self.trail[-1]]))
        return True


def plan(start: Any, goal: Any, obstacles: Any = (), config: Optional[PlannerConfig] = None,
         method: str = 'improved') -> PlanResult:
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
        ``'improved'``: APF with the DWA-style escape of Section III.B; ``'classic'``: plain
        APF that fails at the first local minimum.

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
    problem = _check_inputs(start_xy, goal_xy, obs, config)
    if problem is not None:
        return _failure(problem[0], problem[1], method, t0)

    walk = _Walk(start_xy, goal_xy, obs, config, improved=(method == 'improved'))
    status, message = _run(walk, t0)
    iterations = walk.count - 1
    raw = walk.path()
    if status is not PlanStatus.SUCCESS:
        return _failure(status, message, method, t0, raw, iterations, walk.escapes)
    try:
        optimized = shorten_path(raw, obs, config.safety_margin, config.shortening,
                                 deadline=t0 + config.timeout)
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


def _closest(walk: _Walk) -> str:
    return f'the closest approach was {walk.best:.3f} m from the goal'


def _run(walk: _Walk, t0: float) -> Tuple[PlanStatus, str]:
    """Walk until success or a typed failure; returns the status and its message."""
    cfg = walk.config
    deadline = t0 + cfg.timeout
    escape_start = -1              # index where the current escape began, -1 in APF mode
    escape_reason = ''
    escape_ref = math.inf          # potential U at the current local minimum
    for _ in range(cfg.max_iterations):
        if walk.try_arrive():
            _close_escape(walk, escape_start, escape_reason, escaped=True)
            return PlanStatus.SUCCESS, ''
        if time.perf_counter() > deadline:
            _close_escape(walk, escape_start, escape_reason, escaped=False)
            return (PlanStatus.TIMEOUT,
                    f'planning exceeded timeout = {cfg.timeout:g} s after '
                    f'{walk.count - 1} steps; {_closest(walk)}')
        if escape_start < 0:
            reason = walk.apf_step()
            if reason is None:
                continue
            q = walk.q
            if not walk.improved:
                return (PlanStatus.NO_VALID_PATH,
                        f'classic APF stopped at a local minimum ({reason}) at '
                        f'{format_point((q.real, q.imag))}, {abs(walk.goal - q):.3f} m from '
                        f'the goal, after {walk.count - 1} steps')
            escape_start, escape_reason = walk.count - 1, reason
            escape_ref = walk.potential()
        if not walk.escape_step():
            q = walk.q
            _close_escape(walk, escape_start, escape_reason, escaped=False)
            return (PlanStatus.NO_VALID_PATH,
                    f'no path: the escape backed up to the start after {walk.count - 1} '
                    f'steps with no feasible candidate left (every point within '
                    f'safety_margin = {cfg.safety_margin:g} m of an obstacle, outside the '
                    f'world or already visited); {_closest(walk)}')
        if walk.potential() < escape_ref:
            _close_escape(walk, escape_start, escape_reason, escaped=True)
            escape_start = -1
    if walk.try_arrive():
        _close_escape(walk, escape_start, escape_reason, escaped=True)
        return PlanStatus.SUCCESS, ''
    _close_escape(walk, escape_start, escape_reason, escaped=False)
    return (PlanStatus.NO_VALID_PATH,
            f'no path to the goal within max_iterations = {cfg.max_iterations} steps; '
            f'{_closest(walk)}')


def _close_escape(walk: _Walk, start: int, reason: str, escaped: bool) -> None:
    """Record the escape that began at path index ``start`` (nothing if none is open)."""
    if start < 0:
        return
    point = walk.buffer[start]
    walk.escapes.append(Escape(point=(float(point.real), float(point.imag)), reason=reason,
                               start_index=start, end_index=walk.count - 1, escaped=escaped))
