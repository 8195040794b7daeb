"""
The ``planning_markers`` of a plan: its local minima, escape segments and hit points, for RViz.

One ``visualization_msgs/MarkerArray`` per plan (:func:`planning_markers`), from the core's
:attr:`~apf_dwa_planner.core.PlanResult.escapes` records (``point``, ``start_index``,
``end_index``, ``hit_index``, ``route``): a ``DELETEALL`` first (the previous plan's markers
go), then one namespace per kind, so that each can be shown or hidden in RViz:

* ``local_minima``: one ``SPHERE_LIST`` (id 0), a red sphere at every local minimum met;
* ``hit_points``: one ``SPHERE_LIST`` (id 0), an orange sphere where each escape that followed
  the obstacles' boundary began to follow it;
* ``escape_<route>`` (``escape_paper``, ``escape_boundary``, ``escape_navigation``, one per
  kind of escape):
  a ``LINE_STRIP`` per escape (id: its place among the plan's escapes), the raw path from the
  local minimum to where APF resumed.
"""

from __future__ import annotations

from typing import Iterable, List, Sequence, Tuple

from apf_dwa_planner.core import PlanResult
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from std_msgs.msg import Header
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

SPHERE = 0.15
"""Diameter in m of the spheres."""
LINE = 0.04
"""Width in m of the escape segments."""

COLOURS = {
    'local_minima': (0.9, 0.1, 0.1, 1.0),
    'hit_points': (1.0, 0.55, 0.0, 1.0),
    'escape_boundary': (0.8, 0.1, 0.8, 0.9),
    'escape_navigation': (0.0, 0.7, 0.8, 0.9),
    'escape_paper': (0.56, 0.27, 0.68, 0.9),
}
"""Colour ``(r, g, b, a)`` of each namespace; another escape route is drawn grey."""


def _marker(header: Header, ns: str, mid: int, kind: int, size: float,
            points: Iterable[Tuple[float, float]]) -> Marker:
    """Return one marker of the given type through the given points."""
    red, green, blue, alpha = COLOURS.get(ns, (0.5, 0.5, 0.5, 0.9))
    marker = Marker(header=Header(stamp=header.stamp, frame_id=header.frame_id), ns=ns,
                    id=mid, type=kind, action=Marker.ADD,
                    color=ColorRGBA(r=red, g=green, b=blue, a=alpha))
    marker.pose.orientation.w = 1.0
    marker.scale.x = marker.scale.y = marker.scale.z = size
    marker.points = [Point(x=float(x), y=float(y)) for x, y in points]
    return marker


def clear_markers(header: Header) -> MarkerArray:
    """Return the array that removes every planning marker (a ``DELETEALL``)."""
    return MarkerArray(markers=[Marker(header=Header(stamp=header.stamp,
                                                     frame_id=header.frame_id),
                                       action=Marker.DELETEALL)])


def planning_markers(result: PlanResult, header: Header) -> MarkerArray:
    """
    Return the markers of a plan's escapes (see the module docstring).

    Parameters
    ----------
    result : PlanResult
        A plan, successful or not (a failed plan's escapes show where it stopped).
    header : std_msgs.msg.Header
        The answer's header (planning frame, the goal's stamp).

    Returns
    -------
    visualization_msgs.msg.MarkerArray
        ``DELETEALL``, then the markers; nothing else when the plan met no local minimum.

    """
    array = clear_markers(header)
    raw = result.raw_path
    last = len(raw) - 1
    escapes = result.escapes
    minima = [(float(e.point[0]), float(e.point[1])) for e in escapes]
    hits = [tuple(raw[e.hit_index]) for e in escapes if 0 <= e.hit_index <= last]
    markers: List[Marker] = array.markers
    for ns, points in (('local_minima', minima), ('hit_points', hits)):
        if points:
            markers.append(_marker(header, ns, 0, Marker.SPHERE_LIST, SPHERE, points))
    for k, escape in enumerate(escapes):
        first, end = max(escape.start_index, 0), min(escape.end_index, last)
        segment: Sequence[Tuple[float, float]] = [tuple(p) for p in raw[first:end + 1]]
        if len(segment) >= 2:
            markers.append(_marker(header, f'escape_{escape.route}', k, Marker.LINE_STRIP,
                                   LINE, segment))
    return array
