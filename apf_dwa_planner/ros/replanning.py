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
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Tuple

from apf_dwa_planner.core import PlanResult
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


def arrived(robot: Tuple[float, float], goal: Tuple[float, float], tolerance: float) -> bool:
    """Whether the robot is within ``tolerance`` m of the goal (``arrival_tolerance``)."""
    return math.hypot(robot[0] - goal[0], robot[1] - goal[1]) <= tolerance
