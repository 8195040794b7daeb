"""
The replanning policy of a moving robot: keep the current path, or take the new one.

While a pose stream is fresh the node replans the active goal from the robot's newest pose
(every ``replan_period``, and on a change of obstacles or map). :class:`PathKeeper` holds the
paths last published for the active goal and decides, for each successful replan, which
paths go out (:meth:`PathKeeper.choose`):

* The current paths are *trimmed* at the robot: each starts at the robot's projection on it
  (the closest point of the polyline, :func:`project`) and goes on with the vertices after
  it (:func:`trim`).
* The *rest* of the current path is the distance from the robot to that projection plus the
  trimmed optimized path's length.
* The new plan replaces the current one when the current one is *blocked* (a segment of the
  trimmed optimized path, or the step from the robot onto it, comes closer than
  ``safety_margin`` to the newest obstacles or map: :func:`path_blocked`), or when the new
  optimized path is shorter than the rest by more than ``replan_hysteresis`` of the rest.
  Otherwise the trimmed current paths are published again, so that a controller does not see
  the path flicker between ways round.

A robot that a new map or new obstacles find within ``safety_margin`` of an obstacle (its
pose is then ``START_OCCUPIED`` for the core) would stand still for good: nothing moves it,
so nothing changes. For a start from a pose stream, :func:`way_out` plans instead from the
nearest point round the robot, up to ``safety_margin`` away, that keeps the margin; the
path then begins there, clear by the margin like every path, and the status says so.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Callable, Optional, Tuple

from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core.geometry import path_length
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.core.gridfield import GridField
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def project(path: FloatArray, point: Tuple[float, float]) -> Tuple[int, FloatArray, float]:
    """
    Return the closest point of a polyline to ``point``.

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        The polyline in m, N >= 1.
    point : tuple of float
        The point in m.

    Returns
    -------
    index : int
        The segment ``path[index] -> path[index + 1]`` that holds the closest point (the
        first such segment; ``N - 1`` for a single point).
    closest : ndarray, shape (2,)
        The closest point in m.
    distance : float
        Its distance from ``point`` in m.

    Examples
    --------
    >>> index, closest, distance = project(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]),
    ...                                    (1.0, 0.5))
    >>> index, closest.tolist(), distance
    (0, [1.0, 0.0], 0.5)

    """
    p = np.asarray(point, dtype=np.float64)
    if len(path) == 1:
        return 0, path[0].copy(), float(np.hypot(*(path[0] - p)))
    a, b = path[:-1], path[1:]
    d = b - a
    length2 = np.einsum('ij,ij->i', d, d)
    t = np.clip(np.einsum('ij,ij->i', p - a, d) / np.maximum(length2, 1e-300), 0.0, 1.0)
    closest = a + t[:, None] * d
    gaps = np.hypot(*(closest - p).T)
    index = int(np.argmin(gaps))
    return index, closest[index], float(gaps[index])


def trim(path: FloatArray, point: Tuple[float, float]) -> Tuple[FloatArray, float]:
    """
    Return a polyline from ``point``'s projection on it to its end, and that distance.

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        The polyline in m.
    point : tuple of float
        The robot in m.

    Returns
    -------
    trimmed : ndarray, shape (K, 2)
        The projection, then the vertices after it (K >= 1; the last vertex stays last).
    distance : float
        The distance in m from ``point`` to the projection.

    """
    index, closest, distance = project(path, point)
    rest = path[index + 1:]
    if len(rest) and float(np.hypot(*(rest[0] - closest))) < 1e-9:
        rest = rest[1:]
    return np.vstack([closest[None, :], rest]), distance


def path_blocked(path: FloatArray, circles: FloatArray, prepared: Optional[PreparedMap],
                 margin: float) -> bool:
    """
    Whether a segment of ``path`` comes closer than ``margin`` to the circles or the map.

    The planner's own rectangle test (Section IV) against the circles
    (:func:`~apf_dwa_planner.core.geometry.segments_clear`) and, with a map, against its
    cells and its edge (:meth:`~apf_dwa_planner.core.gridfield.GridField.segments_clear`).

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        The polyline in m; a single point has no segment and is never blocked.
    circles : ndarray, shape (M, 3)
        Circles ``(x, y, r)`` in m.
    prepared : PreparedMap or None
        The map in use.
    margin : float
        ``safety_margin`` in m.

    Returns
    -------
    bool

    """
    if len(path) < 2:
        return False
    a, b = path[:-1], path[1:]
    if prepared is None:
        return not bool(segments_clear(a, b, circles, margin).all())
    field = GridField(prepared, margin, margin, circles, safety_reach=margin)
    return not bool(field.segments_clear(a, b, margin).all())


@dataclass(frozen=True)
class Choice:
    """
    The paths a replan publishes.

    Attributes
    ----------
    raw, optimized : ndarray, shape (N, 2)
        The paths in m.
    kept : bool
        Whether they are the current paths trimmed (else the new plan's).
    note : str
        Why, for the status message (empty for a new plan without a current one).

    """

    raw: FloatArray
    optimized: FloatArray
    kept: bool
    note: str


class PathKeeper:
    """The paths last published for the active goal, and the choice of :meth:`choose`."""

    def __init__(self) -> None:
        self.raw: Optional[FloatArray] = None
        self.optimized: Optional[FloatArray] = None

    def clear(self) -> None:
        """Forget the current paths (a new goal, a failure, arrival, cancel)."""
        self.raw = self.optimized = None

    def keep(self, raw: FloatArray, optimized: FloatArray) -> None:
        """Remember the paths just published (non-empty ones; empty ones clear)."""
        if len(optimized) == 0:
            self.clear()
        else:
            self.raw, self.optimized = raw, optimized

    def choose(self, result: PlanResult, robot: Tuple[float, float], hysteresis: float,
               circles: FloatArray, prepared: Optional[PreparedMap], margin: float) -> Choice:
        """
        Decide between the new plan and the current paths trimmed at the robot.

        Parameters
        ----------
        result : PlanResult
            A successful plan from ``robot``.
        robot : tuple of float
            The start it was planned from, in m.
        hysteresis : float
            ``replan_hysteresis``: the share of the rest by which the new path must be
            shorter.
        circles : ndarray, shape (M, 3)
            The obstacles in force.
        prepared : PreparedMap or None
            The map in force.
        margin : float
            ``safety_margin`` in m.

        Returns
        -------
        Choice
            The paths to publish (then :meth:`keep` them).

        """
        new = Choice(result.raw_path, result.optimized_path, False, '')
        if self.optimized is None or self.raw is None:
            return new
        trimmed, gap = trim(self.optimized, robot)
        rest = gap + path_length(trimmed)
        step = np.vstack([np.asarray(robot, dtype=np.float64)[None, :], trimmed[:1]])
        if path_blocked(trimmed, circles, prepared, margin) or (
                gap > 1e-9 and path_blocked(step, circles, prepared, margin)):
            return Choice(new.raw, new.optimized, False,
                          'the current path is blocked by the newest obstacles or map')
        length = result.optimized_length
        if length < (1.0 - hysteresis) * rest:
            return Choice(new.raw, new.optimized, False,
                          f'the new path ({length:.3f} m) is shorter than the rest of the '
                          f'current one ({rest:.3f} m) by more than replan_hysteresis = '
                          f'{hysteresis:g}')
        raw, _ = trim(self.raw, robot)
        return Choice(raw, trimmed, True,
                      f'kept the current path trimmed at the robot ({rest:.3f} m to go): the '
                      f'new one ({length:.3f} m) is not shorter by more than '
                      f'replan_hysteresis = {hysteresis:g} of it')


WAY_OUT_RINGS = (0.25, 0.5, 0.75, 1.0)
"""Radii of the rings :func:`way_out` tries, as shares of ``safety_margin``."""
WAY_OUT_POINTS = 16
"""Points on each ring."""


def way_out(robot: Tuple[float, float], margin: float,
            plan_from: Callable[[Tuple[float, float]], PlanResult]
            ) -> Optional[Tuple[Tuple[float, float], PlanResult]]:
    """
    Plan from the nearest point round a robot whose own pose is too near an obstacle.

    The points of rings of :data:`WAY_OUT_RINGS` x ``margin`` round the robot, the nearest
    ring first (:data:`WAY_OUT_POINTS` on each, from east anticlockwise), are tried as the
    start until the core takes one (its answer is neither ``START_OCCUPIED`` nor a start
    off the map or the world).

    Parameters
    ----------
    robot : tuple of float
        The robot's position in m (the core's ``START_OCCUPIED`` start).
    margin : float
        ``safety_margin`` in m.
    plan_from : callable
        ``plan_from(start) -> PlanResult``: the plan to the goal from another start.

    Returns
    -------
    tuple or None
        The start taken and its plan (a success or another failure), or ``None`` when no
        point within ``margin`` of the robot keeps the margin.

    """
    for share in WAY_OUT_RINGS:
        radius = share * margin
        for k in range(WAY_OUT_POINTS):
            angle = 2.0 * math.pi * k / WAY_OUT_POINTS
            start = (robot[0] + radius * math.cos(angle), robot[1] + radius * math.sin(angle))
            result = plan_from(start)
            if result.status is PlanStatus.START_OCCUPIED or (
                    result.status is PlanStatus.OUT_OF_BOUNDS
                    and result.message.startswith('start')):
                continue
            return start, result
    return None


def way_changed(previous: FloatArray, new: FloatArray, length_share: float = 0.15,
                midpoint_gap: float = 1.0) -> bool:
    """
    Whether a new path goes another way round than the rest of the previous one.

    The measure of path stability (issue 15's targets): ``previous`` is trimmed at the new
    path's first point (the robot); the way changed when the new path's length differs
    from that rest's by more than ``length_share`` of the rest, or when their midpoints (half
    way along each) lie more than ``midpoint_gap`` m apart.

    Parameters
    ----------
    previous, new : ndarray, shape (N, 2)
        The previous published path and the new one, in m.
    length_share : float
        Largest relative length difference of the same way round.
    midpoint_gap : float
        Largest distance in m between the midpoints of the same way round.

    Returns
    -------
    bool

    Examples
    --------
    >>> straight = np.array([[0.0, 0.0], [4.0, 0.0]])
    >>> detour = np.array([[0.0, 0.0], [2.0, 2.0], [4.0, 0.0]])
    >>> way_changed(straight, straight[::-1][::-1]), way_changed(straight, detour)
    (False, True)

    """
    rest, _ = trim(previous, (float(new[0][0]), float(new[0][1])))
    a, b = path_length(rest), path_length(new)
    if abs(b - a) > length_share * max(a, 1e-9):
        return True
    return float(np.hypot(*(_midpoint(rest) - _midpoint(new)))) > midpoint_gap


def _midpoint(path: FloatArray) -> FloatArray:
    """Return the point half way along a polyline."""
    if len(path) == 1:
        return path[0]
    steps = np.hypot(*np.diff(path, axis=0).T)
    along = np.concatenate([[0.0], np.cumsum(steps)])
    half = 0.5 * along[-1]
    return np.array([np.interp(half, along, path[:, 0]), np.interp(half, along, path[:, 1])])


def arrived(robot: Tuple[float, float], goal: Tuple[float, float], tolerance: float) -> bool:
    """Whether the robot is within ``tolerance`` m of the goal (``arrival_tolerance``)."""
    return math.hypot(robot[0] - goal[0], robot[1] - goal[1]) <= tolerance
