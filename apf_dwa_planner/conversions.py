"""
Pure conversions between ROS messages and numpy arrays, and the obstacle marker store.

Nothing here creates a node or spins: every function takes and returns plain messages,
tuples and arrays, so the ROS glue can be unit-tested without DDS.

Obstacle markers (``visualization_msgs/MarkerArray`` on ``obstacles``) follow RViz's
semantics, applied in order within an array and across arrays:

* ``CYLINDER`` and ``SPHERE`` markers with action ``ADD`` (= ``MODIFY``) insert or replace
  the circle keyed by ``(ns, id)``: centre ``pose.position`` (x, y), radius
  ``max(scale.x, scale.y) / 2`` (a conservative circle around an elliptic footprint).
* ``DELETE`` removes the key, whatever its type; deleting an unknown key is a no-op
  (counted).
* ``DELETEALL`` clears every earlier marker, including those of earlier arrays; markers
  after it in the same array are applied.
* An ``ADD`` of any other type is ignored and counted; if its key held a circle, that circle
  is removed, as RViz would replace the shape.
* An ``ADD`` with a NaN or infinite position or scale, a zero or negative ``scale.x`` or
  ``scale.y``, a centre or radius beyond the core's ``MAX_COORDINATE`` (1e9 m, which the
  planner refuses), a frame other than the planning frame, or an unknown action is rejected
  and counted; the previous state of its key is kept.
* Only ``pose.position.x/y``, ``scale.x/y``, ``ns``, ``id``, ``type``, ``action`` and
  ``header.frame_id`` are read; orientation, ``lifetime`` and ``frame_locked`` are ignored
  (obstacles never expire).
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import math
from typing import Dict, Optional, Sequence, Set, Tuple

from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.geometry import as_point
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from diagnostic_msgs.msg import KeyValue
from geometry_msgs.msg import Pose
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Path
import numpy as np
import numpy.typing as npt
from std_msgs.msg import ColorRGBA
from std_msgs.msg import Header
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

FloatArray = npt.NDArray[np.float64]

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


def path_headings(path: FloatArray) -> FloatArray:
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


def path_to_msg(path: FloatArray, header: Header,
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


def status_array(header: Header, ok: bool, result: str, message: str,
                 values: Sequence[Tuple[str, str]], name: str = 'apf_dwa_planner',
                 hardware_id: str = '') -> DiagnosticArray:
    """
    Build the ``planning_status`` message: one ``DiagnosticStatus`` in an array.

    Parameters
    ----------
    header : std_msgs.msg.Header
        Header of the array (the goal's stamp, the planning frame).
    ok : bool
        Level ``OK`` when true, ``ERROR`` otherwise.
    result : str
        The result code (``SUCCESS``, ``GOAL_OCCUPIED``, ...), stored under key ``result``.
    message : str
        Human-readable reason.
    values : sequence of (str, str)
        Further key/value pairs, after ``result``.
    name : str
        ``DiagnosticStatus.name``.
    hardware_id : str
        ``DiagnosticStatus.hardware_id``.

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticArray
        The array with exactly one status.

    """
    status = DiagnosticStatus(
        level=DiagnosticStatus.OK if ok else DiagnosticStatus.ERROR,
        name=name, message=message, hardware_id=hardware_id)
    status.values = [KeyValue(key='result', value=result)] + [
        KeyValue(key=str(k), value=str(v)) for k, v in values]
    return DiagnosticArray(header=header, status=[status])


def status_values(msg: DiagnosticArray) -> Dict[str, str]:
    """
    Key/value pairs of the first status of a ``planning_status`` array.

    Parameters
    ----------
    msg : diagnostic_msgs.msg.DiagnosticArray
        A ``planning_status`` message.

    Returns
    -------
    dict of str to str
        Empty when the array holds no status.

    """
    if not msg.status:
        return {}
    return {kv.key: kv.value for kv in msg.status[0].values}


@dataclass
class MarkerUpdate:
    """
    What applying one ``MarkerArray`` did to a :class:`MarkerStore`.

    Attributes
    ----------
    changed : bool
        Whether the set of circles differs from before.
    applied : int
        Markers that inserted, replaced or deleted a key (no-ops included).
    cleared : int
        Number of ``DELETEALL`` markers.
    ignored : int
        ``ADD`` markers of a type other than CYLINDER or SPHERE.
    ignored_types : set of int
        The marker types that were ignored.
    rejected : int
        Invalid markers (non-finite or non-positive values, wrong frame, unknown action).
    first_rejection : str
        Why the first rejected marker was rejected, empty when none was.
    unknown_deletes : int
        ``DELETE`` markers whose key was not in the store.

    """

    changed: bool = False
    applied: int = 0
    cleared: int = 0
    ignored: int = 0
    ignored_types: Set[int] = field(default_factory=set)
    rejected: int = 0
    first_rejection: str = ''
    unknown_deletes: int = 0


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


class MarkerStore:
    """
    Circular obstacles accumulated from ``MarkerArray`` messages, keyed by ``(ns, id)``.

    Parameters
    ----------
    frame_id : str
        Planning frame; markers stamped with another non-empty frame are rejected. Empty
        accepts every frame.

    Examples
    --------
    >>> from visualization_msgs.msg import Marker, MarkerArray
    >>> store = MarkerStore('map')
    >>> m = Marker(ns='o', id=1, type=Marker.CYLINDER, action=Marker.ADD)
    >>> m.scale.x = m.scale.y = 1.0
    >>> store.apply(MarkerArray(markers=[m])).changed
    True
    >>> store.obstacles().tolist()
    [[0.0, 0.0, 0.5]]

    """

    def __init__(self, frame_id: str = '') -> None:
        self.frame_id = frame_id
        self._circles: Dict[Tuple[str, int], Circle] = {}
        self._array: Optional[FloatArray] = None

    def __len__(self) -> int:
        """Return the number of circles in the store."""
        return len(self._circles)

    def keys(self) -> Tuple[Tuple[str, int], ...]:
        """Keys ``(ns, id)`` of the circles, in insertion order."""
        return tuple(self._circles)

    def clear(self) -> bool:
        """Remove every circle; return whether there was any."""
        had = bool(self._circles)
        self._circles.clear()
        self._array = None
        return had

    def obstacles(self) -> FloatArray:
        """
        All circles as a read-only array.

        Returns
        -------
        ndarray, shape (N, 3)
            Rows ``(x, y, r)`` in m, in insertion order of their keys.

        """
        if self._array is None:
            array = np.array(list(self._circles.values()), dtype=np.float64).reshape(-1, 3)
            array.setflags(write=False)
            self._array = array
        return self._array

    def apply(self, msg: MarkerArray) -> MarkerUpdate:
        """
        Apply the markers of one array in order.

        Parameters
        ----------
        msg : visualization_msgs.msg.MarkerArray
            The array; may be empty.

        Returns
        -------
        MarkerUpdate
            Counts of what was applied, ignored and rejected, and whether anything changed.

        """
        update = MarkerUpdate()
        before = dict(self._circles)
        circles = self._circles
        for marker in msg.markers:
            action = marker.action
            key = (marker.ns, marker.id)
            if action == Marker.DELETEALL:
                circles.clear()
                update.cleared += 1
                update.applied += 1
            elif action == Marker.DELETE:
                if circles.pop(key, None) is None:
                    update.unknown_deletes += 1
                update.applied += 1
            elif action == Marker.ADD:
                if marker.type not in CIRCLE_TYPES:
                    circles.pop(key, None)
                    update.ignored += 1
                    update.ignored_types.add(int(marker.type))
                    continue
                circle, reason = marker_circle(marker, self.frame_id)
                if circle is None:
                    update.rejected += 1
                    if not update.first_rejection:
                        update.first_rejection = reason
                    continue
                circles[key] = circle
                update.applied += 1
            else:
                update.rejected += 1
                if not update.first_rejection:
                    update.first_rejection = (
                        f'marker ({marker.ns!r}, {marker.id}) has unknown action {action}')
        update.changed = before != circles
        if update.changed or list(before) != list(circles):
            self._array = None
        return update


def obstacles_to_markers(obstacles: npt.ArrayLike, frame_id: str, ns: str = 'obstacles',
                         stamp: Optional[Time] = None, clear: bool = True,
                         height: float = 1.0,
                         color: Tuple[float, float, float, float] = (0.25, 0.25, 0.25, 1.0)
                         ) -> MarkerArray:
    """
    Build the ``MarkerArray`` that describes circular obstacles: the inverse of the store.

    Applying the result to an empty :class:`MarkerStore` in ``frame_id`` (or, with
    ``clear``, to any store) leaves exactly these circles in it, in this order.

    Parameters
    ----------
    obstacles : array_like, shape (N, 3)
        Circles ``(x, y, r)`` in m; anything that reshapes to rows of three. The values are
        copied as given, not checked: a receiver validates them (:func:`marker_circle`).
    frame_id : str
        ``header.frame_id`` of every marker.
    ns : str
        Namespace of the circle markers.
    stamp : builtin_interfaces.msg.Time, optional
        ``header.stamp`` of every marker; zero (unset) by default.
    clear : bool
        Start with a ``DELETEALL`` marker, so that the array replaces the whole obstacle
        state (earlier markers of every namespace) instead of adding to it.
    height : float
        ``scale.z`` of the cylinders in m (display only; the planner is 2-D).
    color : tuple of float
        ``(r, g, b, a)`` in [0, 1] for display.

    Returns
    -------
    visualization_msgs.msg.MarkerArray
        The ``DELETEALL`` marker when ``clear``, then for circle ``i`` a ``CYLINDER`` with
        action ``ADD``, ``id`` ``i``, centre ``(x, y, 0)``, identity orientation and
        ``scale = (2 r, 2 r, height)``.

    """
    rows = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
    sec, nanosec = (stamp.sec, stamp.nanosec) if stamp is not None else (0, 0)
    red, green, blue, alpha = (float(c) for c in color)

    def header() -> Header:
        # A fresh header (and colour) per marker: messages share assigned sub-messages.
        return Header(frame_id=frame_id, stamp=Time(sec=sec, nanosec=nanosec))

    markers = []
    if clear:
        markers.append(Marker(header=header(), action=Marker.DELETEALL))
    for i, (x, y, r) in enumerate(rows.tolist()):
        marker = Marker(header=header(), ns=ns, id=i, type=Marker.CYLINDER,
                        action=Marker.ADD, color=ColorRGBA(r=red, g=green, b=blue, a=alpha))
        marker.pose.position.x = x
        marker.pose.position.y = y
        marker.pose.orientation.w = 1.0
        marker.scale.x = marker.scale.y = 2.0 * r
        marker.scale.z = float(height)
        markers.append(marker)
    return MarkerArray(markers=markers)
