"""
Stateless conversions of maps: ``nav_msgs/OccupancyGrid`` to the core's grid and back.

A message becomes :class:`MapValues` (:func:`map_values`, every check before any array is
made, so a message of 10^8 cells is refused without allocating it) and then the core's
:class:`~apf_dwa_planner.core.grid.OccupancyMap` (:meth:`MapValues.occupancy`), under the
node's ``occupied_threshold`` and ``unknown_is_obstacle``. :func:`map_msg` builds a message
(the client's ``set_map``). The rules are described in ``apf_dwa_msgs_notes/README.md``.
"""

from __future__ import annotations

import array
from dataclasses import dataclass
from dataclasses import field
import math
from typing import Optional, Sequence, Tuple

from apf_dwa_planner.core.grid import MAX_CELLS
from apf_dwa_planner.core.grid import ValueGrid
from apf_dwa_planner.ros.conversions import pose_problem
from apf_dwa_planner.ros.conversions import quaternion_norm
from apf_dwa_planner.ros.conversions import QUATERNION_TOLERANCE
from apf_dwa_planner.ros.conversions import Stamp
from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.conversions import stamp_msg
from apf_dwa_planner.ros.conversions import yaw_quaternion
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import OccupancyGrid
import numpy as np
import numpy.typing as npt
from std_msgs.msg import Header

Int8Array = npt.NDArray[np.int8]

Origin = Tuple[float, float, float]
"""A map origin: ``(x, y, yaw)`` in m, m and rad."""

MAP_VALUE_RANGE = (-1, 100)
"""The values an OccupancyGrid cell may hold: -1 unknown, 0..100 occupancy in percent."""


def planar_yaw(q: Quaternion, name: str = 'map origin') -> float:
    """
    Return the yaw of a quaternion that is a rotation about z, or say why it is not.

    Parameters
    ----------
    q : geometry_msgs.msg.Quaternion
        The orientation.
    name : str
        What it belongs to, for the message.

    Returns
    -------
    float
        ``2 atan2(z, w)`` in rad, in (-pi, pi].

    Raises
    ------
    ValueError
        With one line naming the values: a non-finite quaternion, one whose norm is more
        than :data:`QUATERNION_TOLERANCE` from 1, or one with a tilt (``hypot(x, y)`` above
        :data:`QUATERNION_TOLERANCE`: the planner is planar).

    """
    values = f'({q.x:g}, {q.y:g}, {q.z:g}, {q.w:g})'
    if not all(math.isfinite(v) for v in (q.x, q.y, q.z, q.w)):
        raise ValueError(f'{name} orientation must be finite, got {values}')
    norm = quaternion_norm(q)
    if abs(norm - 1.0) > QUATERNION_TOLERANCE:
        raise ValueError(f'{name} orientation must be a unit quaternion (norm within '
                         f'{QUATERNION_TOLERANCE:g} of 1), got {values} of norm {norm:.6g}')
    if math.hypot(q.x, q.y) > QUATERNION_TOLERANCE:
        raise ValueError(f'{name} orientation must be a rotation about z only (x and y '
                         f'within {QUATERNION_TOLERANCE:g} of 0: the planner is planar), '
                         f'got {values}')
    yaw = 2.0 * math.atan2(q.z, q.w)
    # Both q and -q are the same rotation: fold into (-pi, pi].
    return math.atan2(math.sin(yaw), math.cos(yaw))


@dataclass(frozen=True)
class MapValues(ValueGrid):
    """
    The content of a map message that passed every check of :func:`map_values`.

    Attributes
    ----------
    values : ndarray of int8, shape (rows, cols)
        Cell values -1..100 (read-only copy), row 0 at the origin: ``values[row, col]`` is
        ``data[row * width + col]``.
    resolution : float
        Cell side in m: the shortest decimal of the message's float32 (``0.05``, not
        ``0.0500000007``).
    origin : tuple of float
        ``(x, y, yaw)`` of cell (0, 0)'s outer corner in the planning frame (m, m, rad).
    frame_id : str
        The message's ``header.frame_id`` (may be empty).
    stamp : tuple of int
        The message's ``header.stamp`` as ``(sec, nanosec)``.

    """

    values: Int8Array = field(compare=False)
    resolution: float
    origin: Origin
    frame_id: str
    stamp: Stamp

    @property
    def shape(self) -> Tuple[int, int]:
        """Return ``(rows, cols)``: ``(info.height, info.width)``."""
        return (int(self.values.shape[0]), int(self.values.shape[1]))

    def describe(self) -> str:
        """Return the size for logs and the status, e.g. ``'1700 x 1000 cells at 0.05 m'``."""
        rows, cols = self.shape
        return f'{cols} x {rows} cells at {self.resolution:g} m'

    def same_map(self, other: Optional['MapValues']) -> bool:
        """Whether ``other`` holds the same cells, resolution and origin (stamp, frame aside)."""
        return (other is not None and self.resolution == other.resolution
                and self.origin == other.origin
                and np.array_equal(self.values, other.values))


def _float32_decimal(value: float) -> float:
    """Return the shortest decimal that rounds to the same float32 as ``value``."""
    return float(str(np.float32(value)))


def map_values(msg: OccupancyGrid, frame_id: str = '',
               max_cells: int = MAX_CELLS) -> MapValues:
    """
    Check a ``nav_msgs/OccupancyGrid`` and return its content as :class:`MapValues`.

    The checks run cheapest first, and every one that is about the size runs before
    ``data`` is looked at, so a message that claims 10^8 cells costs no array beyond the
    message itself: the frame; ``info.resolution`` a positive finite number; ``info.width``
    and ``info.height`` at least 1; ``width * height`` at most ``max_cells``; ``len(data) ==
    width * height``; ``info.origin`` finite, within +-1e9 m, its orientation a unit
    quaternion about z (:func:`planar_yaw`); every value in -1..100. The values are read
    with :func:`numpy.frombuffer` (no Python loop) and copied once.

    Parameters
    ----------
    msg : nav_msgs.msg.OccupancyGrid
        The map.
    frame_id : str
        The planning frame: a non-empty ``header.frame_id`` must equal it (empty to take
        any frame).
    max_cells : int
        Largest ``width * height`` taken (the core's ``MAX_CELLS``, 25,000,000).

    Returns
    -------
    MapValues
        The checked content.

    Raises
    ------
    ValueError
        With one line that names the problem and the numbers, for example ``data holds 99
        values, but width x height = 10 x 10 = 100``.

    """
    frame = msg.header.frame_id
    if frame_id and frame and frame != frame_id:
        raise ValueError(f'the map is in frame {frame!r} but the planner works in '
                         f'{frame_id!r} (no transforms are applied)')
    info = msg.info
    resolution = float(info.resolution)
    if not (math.isfinite(resolution) and resolution > 0.0):
        raise ValueError(f'resolution must be a positive finite number of m, got '
                         f'{resolution:g}')
    width, height = int(info.width), int(info.height)
    if width == 0 or height == 0:
        raise ValueError(f'width and height must be at least 1 cell, got width {width}, '
                         f'height {height}')
    cells = width * height
    if cells > max_cells:
        raise ValueError(f'width x height = {width} x {height} = {cells} cells, more than '
                         f'the {max_cells} the planner takes')
    if len(msg.data) != cells:
        raise ValueError(f'data holds {len(msg.data)} values, but width x height = '
                         f'{width} x {height} = {cells}')
    origin = info.origin
    problem = pose_problem(origin, 'origin')
    if problem is not None:
        raise ValueError(problem)
    yaw = planar_yaw(origin.orientation, 'origin')
    try:
        flat = np.frombuffer(msg.data, dtype=np.int8)
    except (TypeError, ValueError):   # not a buffer of bytes: a list, say
        flat = np.asarray(msg.data, dtype=np.int64)
    low, high = MAP_VALUE_RANGE
    if int(flat.min()) < low or int(flat.max()) > high:
        index = int(np.flatnonzero((flat < low) | (flat > high))[0])
        row, col = divmod(index, width)
        raise ValueError(f'values must lie in {low}..{high}, got {int(flat[index])} at row '
                         f'{row}, column {col} (data[{index}])')
    values = flat.astype(np.int8, copy=True).reshape(height, width)
    values.setflags(write=False)
    return MapValues(values=values, resolution=_float32_decimal(resolution),
                     origin=(float(origin.position.x), float(origin.position.y), yaw),
                     frame_id=frame, stamp=stamp_key(msg.header.stamp))


def map_msg(values: npt.ArrayLike, resolution: float, origin: Sequence[float] = (0.0, 0.0, 0.0),
            frame_id: str = 'map', stamp: Stamp = (0, 0)) -> OccupancyGrid:
    """
    Build a ``nav_msgs/OccupancyGrid`` from an array of cell values.

    Parameters
    ----------
    values : array_like of int, shape (rows, cols)
        Cell values (-1 unknown, 0..100), row 0 at the origin; copied as given (any int8
        value, so that the planner's checks can be tested), without a Python loop.
    resolution : float
        Cell side in m (sent as float32).
    origin : sequence of float
        ``(x, y, yaw)`` of cell (0, 0)'s outer corner in m, m and rad.
    frame_id : str
        ``header.frame_id``.
    stamp : tuple of int
        ``header.stamp`` and ``info.map_load_time`` as ``(sec, nanosec)``.

    Returns
    -------
    nav_msgs.msg.OccupancyGrid
        The map: ``info.width`` = cols, ``info.height`` = rows, ``data`` row-major.

    Raises
    ------
    ValueError
        When ``values`` is not a 2-D array of integers in -128..127 (the wire type), or
        ``origin`` is not three numbers.

    """
    grid = np.asarray(values)
    if grid.ndim != 2:
        raise ValueError(f'map values must have shape (rows, cols), got {grid.shape}')
    if grid.size and grid.dtype.kind not in 'iub':
        raise ValueError(f'map values must be integers, got dtype {grid.dtype}')
    if grid.size and (int(grid.min()) < -128 or int(grid.max()) > 127):
        raise ValueError(f'map values must fit int8 (-128..127), got {int(grid.min())}..'
                         f'{int(grid.max())}')
    x, y, yaw = (float(v) for v in origin)
    msg = OccupancyGrid(header=Header(frame_id=frame_id, stamp=stamp_msg(stamp)))
    msg.info.map_load_time = stamp_msg(stamp)
    msg.info.resolution = float(resolution)
    msg.info.height, msg.info.width = int(grid.shape[0]), int(grid.shape[1])
    msg.info.origin.position.x, msg.info.origin.position.y = x, y
    msg.info.origin.orientation = yaw_quaternion(yaw)
    data = array.array('b')
    data.frombytes(np.ascontiguousarray(grid, dtype=np.int8).tobytes())
    msg.data = data
    return msg
