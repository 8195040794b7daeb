"""
The obstacle store, circles kept from ``MarkerArray`` messages by ``(ns, id)``, and its inverse.

Markers follow RViz's semantics, applied in order within an array and across arrays; the
rules (which types are obstacles, what ``DELETE`` and ``DELETEALL`` do, what is rejected)
are given once in ``apf_dwa_msgs_notes/README.md`` (section ``obstacles``). A single
marker is read by :func:`apf_dwa_planner.ros.conversions.marker_circle`.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
from typing import Dict, Optional, Set, Tuple


from apf_dwa_planner.ros.conversions import Circle
from apf_dwa_planner.ros.conversions import CIRCLE_TYPES
from apf_dwa_planner.ros.conversions import marker_circle
from builtin_interfaces.msg import Time
import numpy as np
import numpy.typing as npt
from std_msgs.msg import ColorRGBA
from std_msgs.msg import Header
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

FloatArray = npt.NDArray[np.float64]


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
