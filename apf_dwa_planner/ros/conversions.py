"""
Stateless conversions between ROS messages and plain values: poses, paths, circles, maps.

Nothing here keeps state, creates a node or spins: every function takes and returns
messages, tuples and numpy arrays, so the node's message handling is unit-tested without
DDS. A ``nav_msgs/OccupancyGrid`` becomes :class:`MapValues` (:func:`map_values`, every
check before any array is made) and then the core's
:class:`~apf_dwa_planner.core.grid.OccupancyMap` (:meth:`MapValues.occupancy`). The obstacle
store (and its inverse, circles to markers) is :mod:`apf_dwa_planner.ros.markers`; the
``planning_status`` message is :mod:`apf_dwa_planner.ros.status`. What the node reads from
each message is described once, in ``apf_dwa_msgs_notes/README.md``.
"""

from __future__ import annotations

import array
from dataclasses import dataclass
from dataclasses import field
import math
from typing import Optional, Sequence, Tuple, Union

from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.geometry import as_point
from apf_dwa_planner.core.grid import MAX_CELLS
from apf_dwa_planner.core.grid import OccupancyMap
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import OccupancyGrid
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import numpy as np
import numpy.typing as npt
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterValue
from rclpy.parameter import Parameter
from std_msgs.msg import Header
from visualization_msgs.msg import Marker

FloatArray = npt.NDArray[np.float64]
Int8Array = npt.NDArray[np.int8]

Stamp = Tuple[int, int]
"""A ``builtin_interfaces/Time`` as ``(sec, nanosec)``: hashable, comparable."""

CIRCLE_TYPES: Tuple[int, ...] = (Marker.CYLINDER, Marker.SPHERE)
"""Marker types read as circular obstacles."""

QUATERNION_TOLERANCE = 1e-3
"""Largest deviation of a quaternion's norm from 1 that counts as normalised."""


def stamp_is_zero(stamp: Time) -> bool:
    """
    Whether a ``builtin_interfaces/Time`` is the zero time (unset).

    Parameters
    ----------
    stamp : builtin_interfaces.msg.Time
        The stamp to test.

    Returns
    -------
    bool
        ``True`` when both ``sec`` and ``nanosec`` are zero.

    """
    return stamp.sec == 0 and stamp.nanosec == 0


def stamp_key(stamp: Time) -> Stamp:
    """
    Return the hashable ``(sec, nanosec)`` of a stamp.

    Parameters
    ----------
    stamp : builtin_interfaces.msg.Time
        A stamp.

    Returns
    -------
    tuple of int
        ``(stamp.sec, stamp.nanosec)``.

    """
    return (int(stamp.sec), int(stamp.nanosec))


def stamp_msg(stamp: Stamp) -> Time:
    """
    Return the ``builtin_interfaces/Time`` of a ``(sec, nanosec)`` pair.

    Parameters
    ----------
    stamp : tuple of int
        ``(sec, nanosec)``.

    Returns
    -------
    builtin_interfaces.msg.Time
        The message.

    """
    return Time(sec=int(stamp[0]), nanosec=int(stamp[1]))


def pose_xy(pose: Pose) -> Tuple[float, float]:
    """
    Planar position of a pose.

    Parameters
    ----------
    pose : geometry_msgs.msg.Pose
        Any pose; ``z`` and the orientation are ignored.

    Returns
    -------
    tuple of float
        ``(x, y)`` in m.

    """
    return (float(pose.position.x), float(pose.position.y))


def pose_problem(pose: Pose, name: str = 'goal') -> Optional[str]:
    """
    Return why a pose cannot be planned to, or ``None`` when it can.

    Every position and orientation value must be finite, and ``x`` and ``y`` within
    +-``MAX_COORDINATE`` (1e9 m) as the core requires. The orientation need not be
    normalised (the planner is a 2-D point planner and reads only x and y); see
    :func:`orientation_note`.

    Parameters
    ----------
    pose : geometry_msgs.msg.Pose
        The pose to check.
    name : str
        Name used in the message (``'goal'``, ``'start'``).

    Returns
    -------
    str or None
        A message naming the offending values, or ``None``.

    """
    p, q = pose.position, pose.orientation
    if not math.isfinite(p.z):
        return f'{name} position must be finite, got ({p.x:g}, {p.y:g}, {p.z:g})'
    try:
        # The core's own check (finite, within +-MAX_COORDINATE): refuse here what it would.
        as_point((p.x, p.y), f'{name} position')
    except ValueError as error:
        return str(error)
    orientation = (q.x, q.y, q.z, q.w)
    if not all(math.isfinite(v) for v in orientation):
        return (f'{name} orientation must be finite, got '
                f'({q.x:g}, {q.y:g}, {q.z:g}, {q.w:g})')
    return None


def quaternion_norm(q: Quaternion) -> float:
    """
    Euclidean norm of a quaternion message.

    Parameters
    ----------
    q : geometry_msgs.msg.Quaternion
        The quaternion.

    Returns
    -------
    float
        ``sqrt(x^2 + y^2 + z^2 + w^2)``, computed without intermediate overflow or
        underflow (``inf`` only when the norm itself exceeds the float range).

    """
    return math.hypot(q.x, q.y, q.z, q.w)


def orientation_note(q: Quaternion) -> Optional[str]:
    """
    Describe how a goal orientation that is not a unit quaternion is handled.

    Parameters
    ----------
    q : geometry_msgs.msg.Quaternion
        The goal's (finite) orientation.

    Returns
    -------
    str or None
        ``None`` for a unit quaternion, else a sentence for the status message.

    """
    norm = quaternion_norm(q)
    if abs(norm - 1.0) <= QUATERNION_TOLERANCE:
        return None
    if norm < 1e-9:
        return 'goal orientation is a zero quaternion; the last pose faces along the path'
    return f'goal orientation had norm {norm:.4g}; it was normalised for the last pose'


def yaw_quaternion(yaw: float) -> Quaternion:
    """
    Quaternion of a rotation by ``yaw`` about z.

    Parameters
    ----------
    yaw : float
        Heading in rad.

    Returns
    -------
    geometry_msgs.msg.Quaternion
        The unit quaternion ``(0, 0, sin(yaw/2), cos(yaw/2))``.

    """
    return Quaternion(x=0.0, y=0.0, z=math.sin(0.5 * yaw), w=math.cos(0.5 * yaw))


def unit_quaternion(q: Quaternion) -> Optional[Quaternion]:
    """
    Normalise a quaternion, or return ``None`` for a (near) zero one.

    Parameters
    ----------
    q : geometry_msgs.msg.Quaternion
        A finite quaternion.

    Returns
    -------
    geometry_msgs.msg.Quaternion or None
        ``q / |q|``, or ``None`` when ``|q| < 1e-9``.

    """
    norm = quaternion_norm(q)
    if norm < 1e-9:
        return None
    # Divide by the largest component first: the norm of huge components can overflow
    # (1e308 each), and dividing by an infinite norm would give a zero quaternion.
    scale = max(abs(q.x), abs(q.y), abs(q.z), abs(q.w))
    x, y, z, w = q.x / scale, q.y / scale, q.z / scale, q.w / scale
    norm = math.hypot(x, y, z, w)
    return Quaternion(x=x / norm, y=y / norm, z=z / norm, w=w / norm)


def path_headings(path: npt.ArrayLike) -> FloatArray:
    """
    Heading of every path point: the direction of the segment leaving it.

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        Points in m.

    Returns
    -------
    ndarray, shape (N,)
        Yaw in rad. A point followed by zero-length segments takes the heading of the next
        non-zero segment; where none follows, that of the last non-zero segment. The last
        point repeats the heading of the point before it, and a path without any non-zero
        segment has heading 0.

    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    n = len(path)
    headings = np.zeros(n)
    if n < 2:
        return headings
    delta = np.diff(path, axis=0)
    moving = np.hypot(delta[:, 0], delta[:, 1]) > 0.0
    if not moving.any():
        return headings
    yaw = np.arctan2(delta[:, 1], delta[:, 0])
    segments = np.arange(n - 1)
    # Index of the first moving segment at or after each segment (n - 1 where none is):
    # a running minimum over the reversed indices of the moving segments.
    following = np.where(moving, segments, n - 1)
    following = np.minimum.accumulate(following[::-1])[::-1]
    # Trailing zero-length segments keep the heading of the last moving one.
    following[following == n - 1] = segments[moving][-1]
    headings[:-1] = yaw[following]
    headings[-1] = headings[-2]
    return headings


def path_to_msg(path: npt.ArrayLike, header: Header,
                final_orientation: Optional[Quaternion] = None) -> Path:
    """
    Build a ``nav_msgs/Path`` whose poses all carry the path's header.

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        Points (x, y) in m, in the header's frame; may be empty.
    header : std_msgs.msg.Header
        Frame and stamp of the path and of every pose.
    final_orientation : geometry_msgs.msg.Quaternion, optional
        Orientation of the last pose (the goal's); by default it faces along the path.

    Returns
    -------
    nav_msgs.msg.Path
        One pose per point; each pose faces along the segment leaving it.

    """
    msg = Path(header=header)
    points = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    headings = path_headings(points)
    poses = []
    for (x, y), yaw in zip(points.tolist(), headings.tolist()):
        pose = PoseStamped(header=header)
        pose.pose.position.x = x
        pose.pose.position.y = y
        pose.pose.orientation = yaw_quaternion(yaw)
        poses.append(pose)
    if poses and final_orientation is not None:
        poses[-1].pose.orientation = final_orientation
    msg.poses = poses
    return msg


def path_from_msg(msg: Path) -> FloatArray:
    """
    Planar points of a ``nav_msgs/Path``.

    Parameters
    ----------
    msg : nav_msgs.msg.Path
        Any path.

    Returns
    -------
    ndarray, shape (N, 2)
        ``(x, y)`` of every pose in m.

    """
    return np.array([pose_xy(p.pose) for p in msg.poses], dtype=np.float64).reshape(-1, 2)


def goal_msg(x: float, y: float, stamp: Stamp = (0, 0), frame_id: str = 'map', z: float = 0.0,
             orientation: Optional[Tuple[float, float, float, float]] = None) -> PoseStamped:
    """
    Build a goal (or any stamped pose) at ``(x, y, z)``.

    Parameters
    ----------
    x, y, z : float
        Position in m; the values are copied as given, not checked.
    stamp : tuple of int
        ``header.stamp`` as ``(sec, nanosec)``; zero (unset) by default.
    frame_id : str
        ``header.frame_id``.
    orientation : tuple of float, optional
        Quaternion ``(x, y, z, w)``; the identity when omitted.

    Returns
    -------
    geometry_msgs.msg.PoseStamped
        The pose.

    """
    msg = PoseStamped(header=Header(frame_id=frame_id, stamp=stamp_msg(stamp)))
    position = msg.pose.position
    position.x, position.y, position.z = float(x), float(y), float(z)
    qx, qy, qz, qw = (0.0, 0.0, 0.0, 1.0) if orientation is None else orientation
    msg.pose.orientation = Quaternion(x=float(qx), y=float(qy), z=float(qz), w=float(qw))
    return msg


def plan_request(goal: Sequence[float], stamp: Stamp = (0, 0),
                 start: Optional[Sequence[float]] = None, start_frame: str = '',
                 goal_frame: str = 'map') -> GetPlan.Request:
    """
    Build a request of the ``plan`` service (``nav_msgs/srv/GetPlan``).

    Parameters
    ----------
    goal : sequence of float
        Goal ``(x, y)`` in m.
    stamp : tuple of int
        ``(sec, nanosec)`` of the goal; the status of the answer carries it.
    start : sequence of float, optional
        Start ``(x, y)`` in m; the origin when omitted.
    start_frame : str
        Frame of the start; empty means the planner's current start.
    goal_frame : str
        Frame of the goal.

    Returns
    -------
    nav_msgs.srv.GetPlan.Request
        The request (``tolerance`` 0, which the planner ignores).

    """
    request = GetPlan.Request()
    request.goal = goal_msg(goal[0], goal[1], stamp, goal_frame)
    request.start.header.frame_id = start_frame
    if start is not None:
        request.start.pose.position.x, request.start.pose.position.y = map(float, start[:2])
    return request


Circle = Tuple[float, float, float]


def marker_circle(marker: Marker, frame_id: str = '') -> Tuple[Optional[Circle], str]:
    """
    Circle of a CYLINDER or SPHERE marker, or why it is invalid.

    Parameters
    ----------
    marker : visualization_msgs.msg.Marker
        A marker of a circle type.
    frame_id : str
        Planning frame; a marker in another, non-empty frame is invalid. Empty to accept any.

    Returns
    -------
    circle : tuple of float or None
        ``(x, y, r)`` in m, ``None`` when invalid.
    reason : str
        Why the marker is invalid, empty when valid.

    """
    key = f'marker ({marker.ns!r}, {marker.id})'
    frame = marker.header.frame_id
    if frame_id and frame and frame != frame_id:
        return None, f'{key} is in frame {frame!r}, expected {frame_id!r}'
    x, y = marker.pose.position.x, marker.pose.position.y
    sx, sy = marker.scale.x, marker.scale.y
    if not (math.isfinite(sx) and math.isfinite(sy)):
        return None, f'{key} has a non-finite scale ({sx:g}, {sy:g})'
    if sx <= 0.0 or sy <= 0.0:
        return None, f'{key} needs scale.x and scale.y > 0 m, got ({sx:g}, {sy:g})'
    r = 0.5 * float(max(sx, sy))
    try:
        # The core's own check: one circle it refuses would make every plan INVALID_INPUT.
        as_obstacles([(x, y, r)])
    except ValueError as error:
        return None, f'{key}: {error}'
    return (float(x), float(y), r), ''


ParameterInput = Union[bool, int, float, str, Sequence[object], ParameterValue]


def parameter_msg(name: str, value: ParameterInput) -> ParameterMsg:
    """
    Build the ``rcl_interfaces/Parameter`` that sets ``name`` to ``value``.

    Parameters
    ----------
    name : str
        Parameter name.
    value : bool, int, float, str, sequence or rcl_interfaces.msg.ParameterValue
        A list of numbers (or an empty one) is sent as a double array; a
        ``ParameterValue`` as it is (also a malformed one); anything else with the type
        rclpy infers. The planner widens integers to doubles itself.

    Returns
    -------
    rcl_interfaces.msg.Parameter
        The message.

    """
    if isinstance(value, ParameterValue):
        return ParameterMsg(name=name, value=value)
    if isinstance(value, (list, tuple, np.ndarray)) and all(
            isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
            for v in value):
        return Parameter(name, Parameter.Type.DOUBLE_ARRAY,
                         [float(v) for v in value]).to_parameter_msg()
    return Parameter(name, value=value).to_parameter_msg()


# ------------------------------------------------------------------------------------------
# Maps: nav_msgs/OccupancyGrid
# ------------------------------------------------------------------------------------------

Origin = Tuple[float, float, float]
"""A map origin: ``(x, y, yaw)`` in m, m and rad."""

MAP_VALUE_RANGE = (-1, 100)
"""The values an OccupancyGrid cell may hold: -1 unknown, 0..100 occupancy in percent."""


def stamp_text(stamp: Stamp) -> str:
    """Format a ``(sec, nanosec)`` stamp as ``'sec.nanosec'`` (9 digits), as the status does."""
    return f'{int(stamp[0])}.{int(stamp[1]):09d}'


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
class MapValues:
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

    def occupancy(self, occupied_threshold: int = 65,
                  unknown_is_obstacle: bool = True) -> OccupancyMap:
        """
        Return the core's map: a cell is occupied when its value >= ``occupied_threshold``.

        Parameters
        ----------
        occupied_threshold : int
            The parameter of the same name (1..100).
        unknown_is_obstacle : bool
            Whether -1 (unknown) is occupied.

        Returns
        -------
        apf_dwa_planner.core.grid.OccupancyMap
            The occupied cells, the resolution and the origin.

        """
        return OccupancyMap.from_values(self.values, self.resolution, self.origin,
                                        occupied_threshold, unknown_is_obstacle)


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
