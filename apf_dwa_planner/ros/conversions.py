"""
Stateless conversions between ROS messages and plain values: poses, paths, circles, maps.

Nothing here keeps state, creates a node or spins: every function takes and returns
messages, tuples and numpy arrays, so the node's message handling is unit-tested without
DDS. Maps (``nav_msgs/OccupancyGrid``) are :mod:`apf_dwa_planner.ros.map_conversions`. The obstacle
store (and its inverse, circles to markers) is :mod:`apf_dwa_planner.ros.markers`; the
``planning_status`` message is :mod:`apf_dwa_planner.ros.status`. What the node reads from
each message is described once, in ``apf_dwa_msgs_notes/README.md``.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple, Union

from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.geometry import as_point
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import Quaternion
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


def path_orientations(points: FloatArray,
                      final_orientation: Optional[Quaternion] = None) -> FloatArray:
    """
    Orientation ``(x, y, z, w)`` of every pose of a path, as :func:`path_to_msg` gives them.

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        Points in m.
    final_orientation : geometry_msgs.msg.Quaternion, optional
        Orientation of the last pose; by default it faces along the path.

    Returns
    -------
    ndarray, shape (N, 4)
        The unit quaternion of each :func:`path_headings` yaw, ``(0, 0, sin(yaw/2),
        cos(yaw/2))``, the last row ``final_orientation`` when given.

    """
    half = 0.5 * path_headings(points)
    quaternions = np.zeros((len(half), 4))
    quaternions[:, 2], quaternions[:, 3] = np.sin(half), np.cos(half)
    if len(half) and final_orientation is not None:
        q = final_orientation
        quaternions[-1] = (q.x, q.y, q.z, q.w)
    return quaternions


def path_to_msg(path: npt.ArrayLike, header: Header,
                final_orientation: Optional[Quaternion] = None) -> Path:
    """
    Build a ``nav_msgs/Path`` whose poses all carry the path's header.

    The node publishes the same content as bytes (:func:`apf_dwa_planner.ros.wire.
    path_bytes`); this is the message object, for the ``plan`` service's response.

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
        One pose per point; each pose faces along the segment leaving it
        (:func:`path_orientations`).

    """
    points = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    poses = []
    for (x, y), (qx, qy, qz, qw) in zip(points.tolist(),
                                        path_orientations(points, final_orientation).tolist()):
        pose = PoseStamped(header=header)
        pose.pose.position.x, pose.pose.position.y = x, y
        pose.pose.orientation = Quaternion(x=qx, y=qy, z=qz, w=qw)
        poses.append(pose)
    return Path(header=header, poses=poses)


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


def stamp_text(stamp: Stamp) -> str:
    """Format a ``(sec, nanosec)`` stamp as ``'sec.nanosec'`` (9 digits), as the status does."""
    return f'{int(stamp[0])}.{int(stamp[1]):09d}'
