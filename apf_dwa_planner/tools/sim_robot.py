"""
Test tooling: a simulated point robot that follows the planner's newest ``optimized_path``.

Not a robot model: a point that moves along a polyline at a set speed, for the tests, the
demo's exploration scene and the mission benchmark, without Gazebo. :class:`PathFollower` is
the geometry (plain numpy); :class:`SimRobot` puts it on ROS through the client's
:class:`~apf_dwa_planner.ros.client.SimLink`: every tick (20 Hz by default) it takes the
newest path if one came, moves ``speed / rate`` m along it, and publishes its pose on
``pose`` (or ``odom``).

Taking a path: the robot goes on from its projection on the new path (the closest point
among the segments that begin within 1 m plus its distance from the path's first point, so
that a path that comes back past the robot is not cut short), first straight onto it. An
empty path stops it where it is.
"""

from __future__ import annotations

import math
from typing import List, Optional, Tuple

from apf_dwa_planner.ros.client import SimLink
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]

LOOK_AHEAD = 1.0
"""How far in m beyond its distance from the path's start the robot looks for its place."""


class PathFollower:
    """
    A point that follows a polyline, and where it has been.

    Parameters
    ----------
    start : tuple of float
        The first position in m.

    Attributes
    ----------
    trajectory : list of tuple of float
        Every position, the start first.
    taken : list of ndarray
        Every non-empty path taken, in order.

    """

    def __init__(self, start: Tuple[float, float]) -> None:
        self.position = np.array(start, dtype=np.float64)
        self.heading = 0.0
        self._route = np.zeros((0, 2))
        self.trajectory: List[Tuple[float, float]] = [(float(start[0]), float(start[1]))]
        self.taken: List[FloatArray] = []

    @property
    def moving(self) -> bool:
        """Whether some of the path is left to drive."""
        return len(self._route) > 0

    def take(self, path: FloatArray) -> None:
        """Follow ``path`` from the robot's place on it on (an empty path stops the robot)."""
        path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
        if len(path) == 0:
            self._route = np.zeros((0, 2))
            return
        self.taken.append(path)
        if len(path) == 1:
            self._route = path.copy()
            return
        a, b = path[:-1], path[1:]
        d = b - a
        lengths = np.hypot(*d.T)
        begins = np.concatenate([[0.0], np.cumsum(lengths)[:-1]])
        reach = float(np.hypot(*(path[0] - self.position))) + LOOK_AHEAD
        t = np.clip(np.einsum('ij,ij->i', self.position - a, d)
                    / np.maximum(lengths ** 2, 1e-300), 0.0, 1.0)
        closest = a + t[:, None] * d
        gaps = np.where(begins <= reach, np.hypot(*(closest - self.position).T), np.inf)
        k = int(np.argmin(gaps))
        self._route = np.vstack([closest[k][None, :], path[k + 1:]])

    def advance(self, distance: float) -> float:
        """Move up to ``distance`` m along the route; return how far it moved."""
        moved = 0.0
        while distance - moved > 1e-12 and len(self._route):
            target = self._route[0]
            gap = float(np.hypot(*(target - self.position)))
            step = min(gap, distance - moved)
            if gap > 1e-12:
                self.heading = math.atan2(target[1] - self.position[1],
                                          target[0] - self.position[0])
                self.position = self.position + (target - self.position) * (step / gap)
            moved += step
            if step >= gap - 1e-12:
                self.position = target.copy()
                self._route = self._route[1:]
                if len(self._route) and moved < distance:    # a corner passed: keep it
                    self.trajectory.append((float(target[0]), float(target[1])))
        if moved > 0.0:
            self.trajectory.append((float(self.position[0]), float(self.position[1])))
        return moved

    def driven(self) -> float:
        """Return the length in m of the trajectory so far."""
        points = np.asarray(self.trajectory)
        return float(np.sum(np.hypot(*np.diff(points, axis=0).T))) if len(points) > 1 else 0.0


class SimRobot:
    """
    The point robot on ROS: takes the newest ``optimized_path``, publishes its pose.

    Parameters
    ----------
    link : SimLink
        The client-side plumbing (pose out, path in, timers).
    start : tuple of float
        Where the robot is, in m.
    speed : float
        m per s of simulated time.
    rate : float
        Ticks (pose messages) per s; each tick moves ``speed / rate`` m, however late it
        comes (a busy executor slows the robot down rather than making it jump).

    """

    def __init__(self, link: SimLink, start: Tuple[float, float], speed: float = 1.0,
                 rate: float = 20.0) -> None:
        self.link = link
        self.follower = PathFollower(start)
        self.speed = float(speed)
        self.rate = float(rate)
        self.ticks = 0
        self._seen = link.paths
        self._timer: Optional[object] = None

    @property
    def position(self) -> Tuple[float, float]:
        """Return where the robot is, in m."""
        return (float(self.follower.position[0]), float(self.follower.position[1]))

    def start(self) -> None:
        """Publish the first pose and start ticking."""
        self.tick(move=False)
        if self._timer is None:
            self._timer = self.link.every(1.0 / self.rate, self.tick)

    def tick(self, move: bool = True) -> None:
        """Take a new path if one came, move one step, publish the pose."""
        if self.link.paths != self._seen and self.link.path is not None:
            self._seen = self.link.paths
            self.follower.take(self.link.path)
        if move:
            self.follower.advance(self.speed / self.rate)
        x, y = self.position
        self.link.publish_pose(x, y, self.follower.heading)
        self.ticks += 1
