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
The escape (``escape``)
    ``'boundary'``: the robot rounds the obstacle, boundary following of the Bug2 / DistBug
    family with the paper's score G choosing the side (:mod:`~apf_dwa_planner.core.boundary`).
    ``'navigation'``: it walks down the navigation function of a grid and hands back to APF
    where APF makes headway along it (:mod:`~apf_dwa_planner.core.navigation`). ``'auto'``
    (the default) rounds circles and uses the navigation function on a map, whose walls join
    into one boundary round every room that following them would sweep. Either way every
    verdict of no path is checked on a grid (:mod:`~apf_dwa_planner.core.fallback`).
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
    The walk ends on reaching the goal (success), after ``max_iterations`` planning steps
    computed (APF steps, look-aheads included, and escape steps, those explored in thought
    included: ``NO_VALID_PATH``), in one of the verdicts above, or after ``timeout``
    seconds (``TIMEOUT``). ``timeout`` bounds the whole call, the map's preparation, the
    escapes' grids and the shortening included: every phase looks at the clock at least
    every few milliseconds. Nothing but a path that ends exactly on the goal is a success,
    and a success is checked before it is returned (both paths run from the start to the
    goal inside the world, keep the margin point by point and pass the rectangle test
    segment by segment); a path that fails the check is a bug and is reported as
    ``NO_VALID_PATH`` with what it breaks, never returned.
Occupancy
    The start (goal) is occupied when it lies within ``safety_margin`` of an obstacle
    surface, because no segment from (to) it could pass the rectangle test of Section IV.
"""

from __future__ import annotations

from dataclasses import replace
import math
import time
from typing import List, Literal, Optional, Sequence, Tuple, Union

from apf_dwa_planner.core.apf import ApfWalker
from apf_dwa_planner.core.apf import Stop
from apf_dwa_planner.core.boundary import BoundaryEscape
from apf_dwa_planner.core.boundary import BRIDGE_SLACK
from apf_dwa_planner.core.boundary import BRIDGE_STEPS
from apf_dwa_planner.core.config import PlannerConfig
from apf_dwa_planner.core.field import Field
from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.geometry import as_point
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.geometry import format_point
from apf_dwa_planner.core.geometry import in_bounds
from apf_dwa_planner.core.geometry import path_length
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.core.grid import PreparationTimeout
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.core.gridfield import GridField
from apf_dwa_planner.core.ledger import Failure
from apf_dwa_planner.core.ledger import RawPath
from apf_dwa_planner.core.ledger import xy
from apf_dwa_planner.core.navigation import NavigationEscape
from apf_dwa_planner.core.obstacles import DiscField
from apf_dwa_planner.core.paper_escape import PaperEscape
from apf_dwa_planner.core.result import Escape
from apf_dwa_planner.core.result import PlanResult
from apf_dwa_planner.core.result import PlanStatus
from apf_dwa_planner.core.shortening import DeadlineExceeded
from apf_dwa_planner.core.shortening import shorten_path
from apf_dwa_planner.core.strategy import escape_once
from apf_dwa_planner.core.strategy import EscapeStrategy
import numpy as np
from numpy.typing import ArrayLike

Method = Literal['improved', 'classic']
"""A planning method."""

METHODS: Tuple[Method, ...] = ('improved', 'classic')
"""Planning methods accepted by :func:`plan`."""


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
        clearance = float(field.global_clearance(point.reshape(1, 2), config.safety_margin)[0])
        if clearance < config.safety_margin:
            gap = f'{clearance:.3f} m' if clearance >= 0.001 else 'less than 1 mm'
            where = ('inside an occupied cell' if clearance < 0.0 or field.occupied_at(point)
                     else f'{gap} from an occupied cell (cells count as their circumscribed '
                          f"discs) or the map's edge")
            return status, (f'{name} {format_point(point)} is {where}; it needs a clearance '
                            f'of at least safety_margin = {config.safety_margin:g} m')
    return None


def _xy(point: complex) -> str:
    return format_point((point.real, point.imag))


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
    field: Field
    if grid is None:
        field = DiscField(obs, reach, skin)
    else:
        if isinstance(grid, PreparedMap):
            prepared = grid
        else:
            try:
                prepared = PreparedMap.prepare(grid, t0 + config.timeout)
            except PreparationTimeout as late:
                return _failure(PlanStatus.TIMEOUT,
                                f'planning exceeded timeout = {config.timeout:g} s while '
                                f'preparing the map ({late}); prepare it once with '
                                f'PreparedMap and plan on that', method, t0)
        field = GridField(prepared, reach, skin, obs,
                          safety_reach=config.safety_margin + (BRIDGE_STEPS + 1) * step,
                          step_reach=config.safety_margin + step)
        problem = _check_map(start_xy, goal_xy, field, config)
        if problem is not None:
            return _failure(problem[0], problem[1], method, t0)
    deadline = t0 + config.timeout
    path = RawPath(complex(start_xy[0], start_xy[1]), complex(goal_xy[0], goal_xy[1]),
                   config.max_iterations, config.timeout, deadline)
    walker = ApfWalker(path, field, config, method == 'improved')
    strategy = _strategy(walker, config.escape, grid is None)
    escapes: List[Escape] = []
    try:
        _walk(walker, strategy, escapes)
    except Failure as failure:
        return _failure(failure.status, failure.message, method, t0, path.array(),
                        path.work, escapes)
    except DeadlineExceeded:                # a shortening inside the walk ran out of time
        overdue = path.timed_out()
        return _failure(overdue.status, overdue.message, method, t0, path.array(), path.work,
                        escapes)
    raw = path.array()
    iterations = path.work
    try:
        optimized = shorten_path(raw, field, config.safety_margin, config.shortening,
                                 deadline=deadline, bounds=config.bounds,
                                 spans=[(e.start_index, e.end_index) for e in escapes])
        if time.perf_counter() > deadline:       # the last look at the clock
            raise DeadlineExceeded()
    except DeadlineExceeded:
        return _failure(PlanStatus.TIMEOUT,
                        f'planning exceeded timeout = {config.timeout:g} s while shortening '
                        f'({config.shortening}) a raw path of {len(raw)} points',
                        method, t0, raw, iterations, escapes)
    broken = _broken_contract(raw, optimized, start_xy, goal_xy, field, config)
    if broken is not None:
        return _failure(PlanStatus.NO_VALID_PATH,
                        f'the planner found a path that breaks its own contract, so it is '
                        f'not returned (a bug: please report it with this scene): {broken}',
                        method, t0, raw, iterations, escapes)
    raw_length = path_length(raw)
    optimized_length = path_length(optimized)
    escaped = sum(1 for e in escapes if e.escaped)
    message = (f'reached the goal {format_point(goal_xy)}: raw path {raw_length:.3f} m in '
               f'{len(raw)} points, shortened to {optimized_length:.3f} m in '
               f'{len(optimized)} points, {escaped} local minima escaped')
    return PlanResult(status=PlanStatus.SUCCESS, message=message, method=method,
                      raw_path=raw, optimized_path=optimized, raw_length=raw_length,
                      optimized_length=optimized_length, iterations=iterations,
                      escapes=tuple(escapes), planning_time=time.perf_counter() - t0)


def _broken_contract(raw: FloatArray, optimized: FloatArray, start: FloatArray,
                     goal: FloatArray, field: Field, config: PlannerConfig) -> Optional[str]:
    """
    Check a success before it is returned: what it breaks, or ``None``.

    Both paths run from the start exactly to the goal, stay inside ``world_bounds``, their
    points keep ``safety_margin`` (the goal may lie on it) and their segments pass the
    rectangle test against every obstacle. The two paths are checked as one array of points
    (the raw path's, then the optimized path's), so that each array question of the field is
    asked once a plan: on circles most of its cost is the fixed cost of a numpy call.
    """
    margin = config.safety_margin
    ends = (start.tolist(), goal.tolist())
    for name, path in (('raw', raw), ('optimized', optimized)):
        if (path[0].tolist(), path[-1].tolist()) != ends:
            return f'the {name} path runs from {format_point(path[0])} to ' \
                   f'{format_point(path[-1])}, not from the start to the goal'
    n = len(raw)
    points = np.concatenate((raw, optimized))

    def where(k: int) -> str:
        return f'{k} of the raw path' if k < n else f'{k - n} of the optimized path'

    inside = in_bounds(points, config.bounds)
    if not inside.all():
        k = int(np.argmin(inside))
        return f'point {where(k)} {format_point(points[k])} lies outside world_bounds'
    clearance = field.global_clearance(points, margin)     # exact where below it
    kept = clearance.copy()
    kept[n - 1] = kept[-1] = np.inf                         # the goals may lie on the margin
    k = int(np.argmin(kept))
    if kept[k] < margin:
        return (f'point {where(k)} {format_point(points[k])} is '
                f'{float(clearance[k]):.6f} m from an obstacle')
    # A segment whose ends keep the margin by half its length more is clear: no point of it
    # is farther from an end. The others get the rectangle test. Points n - 1 and n (the raw
    # path's goal, the optimized path's start) do not bound a segment.
    steps = points[1:] - points[:-1]
    half = 0.5 * np.hypot(steps[:, 0], steps[:, 1])
    doubt = np.flatnonzero(np.minimum(clearance[:-1], clearance[1:]) - half < margin)
    doubt = doubt[doubt != n - 1]
    if len(doubt) == 0:                                     # most plans: no call at all
        return None
    clear = field.segments_clear(points[doubt], points[doubt + 1], margin)
    if not clear.all():
        k = int(doubt[np.argmin(clear)])
        return (f'segment {where(k)}, {format_point(points[k])} to '
                f'{format_point(points[k + 1])}, breaks the rectangle test')
    return None


def _strategy(walker: ApfWalker, escape: str, circles: bool) -> EscapeStrategy:
    """Return the escape of the ``escape`` parameter: ``auto`` rounds circles, navigates maps."""
    if escape == 'paper':
        return PaperEscape(walker)
    boundary = BoundaryEscape(walker)
    if escape == 'boundary' or (escape == 'auto' and circles):
        return boundary
    return NavigationEscape(walker, boundary)


def _walk(walker: ApfWalker, strategy: EscapeStrategy, escapes: List[Escape]) -> None:
    """Walk until the goal is reached; raises :class:`Failure` otherwise."""
    _walk_to_goal(walker, strategy, escapes)
    if strategy.arrived() and escapes:      # the last escape's route won over APF
        escapes[-1] = replace(escapes[-1], end_index=len(walker.path) - 1)


def _walk_to_goal(walker: ApfWalker, strategy: EscapeStrategy, escapes: List[Escape]
                  ) -> None:
    """Walk APF and escapes until the goal is reached; raises :class:`Failure` otherwise."""
    path = walker.path
    pending: Optional[Stop] = None           # a local minimum found by a look-ahead
    while True:
        if pending is None:
            if walker.try_arrive():
                return
            path.check_time()
            limit = path.max_iterations - path.steps
            points, stop = walker.apf_run(walker.q, max(limit, 0))
            path.extend(points)
            if stop is Stop.ARRIVED:
                return
            if stop is Stop.LIMIT:
                path.out_of_steps()
        else:
            stop = pending
        if stop is Stop.LIMIT:
            pending = None
            continue
        if not walker.improved:
            q = walker.q
            raise Failure(PlanStatus.NO_VALID_PATH,
                          f'classic APF stopped at a local minimum ({stop.value}) at {xy(q)}, '
                          f'{abs(walker.goal - q):.3f} m from the goal, after '
                          f'{path.steps} steps')
        pending = escape_once(walker, strategy, stop.reason, escapes)
        if pending is None or pending is Stop.ARRIVED:
            return
