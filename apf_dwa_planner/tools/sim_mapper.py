"""
Test tooling: a simulated mapper that reveals a hidden ground-truth map around the robot.

Not SLAM: the truth is known and the robot's pose is exact. :class:`Reveal` is the sensor
(plain numpy): from the robot's position it casts rays every half cell of arc at
``sensor_range`` (4 m by default) and marks the cells along each ray as seen, up to and
including the first wall (a truth value >= ``occupied``) or unknown truth cell; the map it
has built shows seen cells with their true value (free or wall) and every other cell as
unknown (-1). :class:`SimMapper` puts it on ROS through the client: it looks from the
robot's position every ``look_period`` and publishes the growing map on ``map`` every
``period`` (1 s by default), like a SLAM node: the whole extent of the truth, or with
``grow`` only the box round what was seen (a new size and origin each time, as
slam_toolbox's map grows).
"""

from __future__ import annotations

import math
from typing import Callable, Optional, Sequence, Tuple

from apf_dwa_planner.core.grid import DEFAULT_OCCUPIED_THRESHOLD
from apf_dwa_planner.ros.client import PlannerClient
from apf_dwa_planner.ros.client import SimLink
import numpy as np
import numpy.typing as npt

Int8Array = npt.NDArray[np.int8]
Origin = Tuple[float, float, float]

SENSOR_RANGE = 4.0
"""Default range in m of the simulated sensor."""


class Reveal:
    """
    The map that a sensor of ``sensor_range`` builds from a hidden truth.

    Parameters
    ----------
    truth : array_like of int, shape (rows, cols)
        The true OccupancyGrid values (row 0 at the origin); -1 cells stay unknown and
        block the view.
    resolution : float
        Cell side in m.
    origin : tuple of float
        ``(x, y, yaw)`` of the map (m, m, rad).
    sensor_range : float
        How far the sensor sees, in m.
    occupied : int
        A truth value at or above it is a wall (stops a ray).

    Attributes
    ----------
    known : ndarray of int8, shape (rows, cols)
        The map so far: true values where seen, -1 elsewhere.

    """

    def __init__(self, truth: npt.ArrayLike, resolution: float, origin: Sequence[float],
                 sensor_range: float = SENSOR_RANGE,
                 occupied: int = DEFAULT_OCCUPIED_THRESHOLD) -> None:
        self.truth = np.asarray(truth, dtype=np.int8)
        self.resolution = float(resolution)
        self.origin: Origin = (float(origin[0]), float(origin[1]), float(origin[2]))
        self.sensor_range = float(sensor_range)
        self.known = np.full(self.truth.shape, -1, dtype=np.int8)
        blocking = (self.truth >= occupied) | (self.truth < 0)
        self._blocking = blocking
        rays = max(16, int(math.ceil(2.0 * math.pi * self.sensor_range
                                     / (0.5 * self.resolution))))
        angles = np.linspace(0.0, 2.0 * math.pi, rays, endpoint=False)
        steps = np.arange(0.0, self.sensor_range + 1e-9, 0.5 * self.resolution)
        self._dx = np.cos(angles)[:, None] * steps[None, :]
        self._dy = np.sin(angles)[:, None] * steps[None, :]

    def to_map(self, x: float, y: float) -> Tuple[float, float]:
        """Return a world point (m) in the map's frame (m)."""
        ox, oy, yaw = self.origin
        c, s = math.cos(yaw), math.sin(yaw)
        return ((x - ox) * c + (y - oy) * s, -(x - ox) * s + (y - oy) * c)

    def look(self, x: float, y: float) -> int:
        """Look from the world point ``(x, y)``; return how many cells were seen anew."""
        mx, my = self.to_map(x, y)
        rows, cols = self.truth.shape
        col = np.floor((mx + self._dx) / self.resolution).astype(np.intp)
        row = np.floor((my + self._dy) / self.resolution).astype(np.intp)
        inside = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
        row, col = np.where(inside, row, 0), np.where(inside, col, 0)
        stop = self._blocking[row, col] | ~inside
        # A ray sees every sample before its first stop, and the stop itself if on the map.
        before = np.cumsum(stop, axis=1) - stop == 0
        seen = before & inside
        rr, cc = row[seen], col[seen]
        fresh = int(np.count_nonzero(self.known[rr, cc] != self.truth[rr, cc]))
        self.known[rr, cc] = self.truth[rr, cc]
        return fresh

    def view(self, grow: bool = False, pad: int = 10) -> Tuple[Int8Array, Origin]:
        """
        Return the map to publish and its origin.

        Parameters
        ----------
        grow : bool
            Only the box round the seen cells (plus ``pad`` cells, within the truth's
            extent) instead of the truth's whole extent.
        pad : int
            Margin of the box in cells.

        Returns
        -------
        values : ndarray of int8, shape (rows, cols)
            OccupancyGrid values.
        origin : tuple of float
            ``(x, y, yaw)`` of the published map's corner.

        """
        if not grow:
            return self.known.copy(), self.origin
        rows, cols = np.nonzero(self.known >= 0)
        if len(rows) == 0:
            return self.known[:1, :1].copy(), self.origin
        height, width = self.truth.shape
        r0, r1 = max(int(rows.min()) - pad, 0), min(int(rows.max()) + pad + 1, int(height))
        c0, c1 = max(int(cols.min()) - pad, 0), min(int(cols.max()) + pad + 1, int(width))
        ox, oy, yaw = self.origin
        dx, dy = c0 * self.resolution, r0 * self.resolution
        corner = (ox + dx * math.cos(yaw) - dy * math.sin(yaw),
                  oy + dx * math.sin(yaw) + dy * math.cos(yaw), yaw)
        return self.known[r0:r1, c0:c1].copy(), corner


class SimMapper:
    """
    The mapper on ROS: looks from the robot's position, publishes the growing map.

    Parameters
    ----------
    client : PlannerClient
        Publishes the map (``set_map``: reliable, transient local, as SLAM does).
    link : SimLink
        The timers.
    reveal : Reveal
        The sensor and the map it builds.
    position : callable
        Returns the robot's position ``(x, y)`` in m.
    period : float
        Seconds between two published maps.
    look_period : float
        Seconds between two looks.
    grow : bool
        Publish the box round the seen cells (see :meth:`Reveal.view`).

    Attributes
    ----------
    stamps : list of tuple of int
        The stamp of every map published, in order.
    on_publish : callable or None
        Called after every map published (a recorder of the mission's frames).

    """

    def __init__(self, client: PlannerClient, link: SimLink, reveal: Reveal,
                 position: Callable[[], Tuple[float, float]], period: float = 1.0,
                 look_period: float = 0.2, grow: bool = False) -> None:
        self.client = client
        self.link = link
        self.reveal = reveal
        self.position = position
        self.period = period
        self.look_period = look_period
        self.grow = grow
        self.stamps: list = []
        self.shapes: list = []
        self.on_publish: Optional[Callable[[], None]] = None
        self._timers: Optional[Tuple[object, object]] = None

    def look(self) -> None:
        """Look from the robot's position now."""
        self.reveal.look(*self.position())

    def publish(self) -> None:
        """Look, then publish the map built so far."""
        self.look()
        values, origin = self.reveal.view(self.grow)
        self.stamps.append(self.client.set_map(values, self.reveal.resolution, origin))
        self.shapes.append(values.shape)
        if self.on_publish is not None:
            self.on_publish()

    def start(self) -> None:
        """Publish the first map now, then look and publish on the timers."""
        self.publish()
        if self._timers is None:
            self._timers = (self.link.every(self.look_period, self.look),
                            self.link.every(self.period, self.publish))
