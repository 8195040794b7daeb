"""
Exact shortest paths among circular obstacles: the reference the benchmarks measure against.

The planner's paths are judged against the true optimum: the shortest collision-free path
from ``start`` to ``goal`` among the circles inflated by a clearance ``c`` (radius
``r -> r + c``), optionally inside an axis-aligned world rectangle. This module computes it
exactly with a *tangent visibility graph* and Dijkstra's algorithm.

Method
------
A shortest path among disjoint or overlapping discs consists of straight segments tangent
to the inflated circles (or ending at ``start``/``goal``) joined by arcs of those circles.
The graph therefore has

* nodes: ``start``, ``goal`` and the tangent points of

  - the four bitangents (two outer, two inner) of every pair of circles,
  - the two tangents from ``start`` and from ``goal`` to every circle;

* segment edges: every such tangent segment (and ``start``--``goal``) that does not enter
  the interior of any inflated circle and whose endpoints lie inside the world rectangle;
* arc edges: between angularly consecutive tangent points of one circle, when no part of
  the arc lies inside another inflated circle or outside the rectangle.

All tangents (``O(N^2)`` of them) and all segment-circle tests (segments x circles) are
computed with vectorised numpy; only Dijkstra (:mod:`heapq`) is a Python loop. 25 obstacles
give about 1,300 candidate segments and take a few milliseconds.

Overlapping circles and the world rectangle
-------------------------------------------
Overlaps are handled exactly, not conservatively. A circle lying entirely inside another
one is dropped (its boundary is interior to the obstacle union). For every other pair that
overlaps, the part of circle ``i`` inside circle ``j`` is an angular interval; its two end
angles are inserted as *barriers* among the tangent points of ``i``, and an arc is an edge
only between two consecutive tangent points with no barrier between them (its midpoint is
checked as well, for robustness). Tangent points inside another circle are not nodes. The
points where two circles cross are convex corners of free space, which a shortest path
never bends around, so no further nodes are needed. The world rectangle is convex, so a
segment between two points inside it stays inside; its four lines cut the circles into
further barriers, and tangent points outside it are dropped. ``bounds`` is therefore a
hard constraint, handled exactly.

Conventions
-----------
A point is *free* when its distance to every inflated circle's centre is at least the
inflated radius (minus a tolerance of ``1e-9`` m scaled by the scene size): touching an
inflated circle is allowed, entering it is not. Circles that touch externally leave no gap
(a zero-width gap is never used). The returned ``length`` is exact (segments plus arc
lengths); ``path`` samples the arcs every ``arc_step`` radians, so its chords cut into the
inflated circles by at most ``R * (1 - cos(arc_step / 2))`` (4e-5 m for R = 0.7 m and the
default 1 degree).

"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import get_args, List, Literal, Optional, Sequence, Tuple

from apf_dwa_planner.core.geometry import as_point
from apf_dwa_planner.tools.tangents import barriers
from apf_dwa_planner.tools.tangents import bitangents
from apf_dwa_planner.tools.tangents import dijkstra
from apf_dwa_planner.tools.tangents import FloatArray
from apf_dwa_planner.tools.tangents import in_bounds
from apf_dwa_planner.tools.tangents import point_tangents
from apf_dwa_planner.tools.tangents import points_free
from apf_dwa_planner.tools.tangents import prune_circles
from apf_dwa_planner.tools.tangents import segments_blocked
from apf_dwa_planner.tools.tangents import TWO_PI
import numpy as np
import numpy.typing as npt

ReferenceReason = Literal['ok', 'start_occupied', 'goal_occupied', 'start_out_of_bounds',
                          'goal_out_of_bounds', 'unreachable']
"""Why a :class:`ReferencePath` exists or not."""

REASONS: Tuple[ReferenceReason, ...] = get_args(ReferenceReason)
"""Every reason a :class:`ReferencePath` may report."""


@dataclass(frozen=True)
class ReferencePath:
    """
    The exact shortest path (or why there is none).

    Attributes
    ----------
    exists : bool
        Whether a collision-free path exists.
    length : float
        Exact length in m (segments plus arcs); ``inf`` when ``exists`` is false.
    path : ndarray, shape (K, 2)
        Polyline in m from start to goal, arcs sampled every ``arc_step`` rad; shape (0, 2)
        when ``exists`` is false.
    reason : ReferenceReason
        ``'ok'`` or one of ``'start_occupied'``, ``'goal_occupied'``,
        ``'start_out_of_bounds'``, ``'goal_out_of_bounds'``, ``'unreachable'``.
    num_nodes : int
        Nodes of the visibility graph (0 when it was not needed).
    num_edges : int
        Undirected edges of the visibility graph (segments plus arcs).

    """

    exists: bool
    length: float
    path: FloatArray
    reason: ReferenceReason
    num_nodes: int = 0
    num_edges: int = 0

    def __post_init__(self) -> None:
        """Freeze the path array."""
        path = np.array(self.path, dtype=np.float64).reshape(-1, 2)
        path.setflags(write=False)
        object.__setattr__(self, 'path', path)


def _validate(start: npt.ArrayLike, goal: npt.ArrayLike, obstacles: npt.ArrayLike,
              clearance: float, bounds: Optional[Sequence[float]]
              ) -> Tuple[FloatArray, FloatArray, FloatArray, Optional[FloatArray]]:
    """Convert and check the inputs of :func:`shortest_path`."""
    s = as_point(start, 'start')
    g = as_point(goal, 'goal')
    # Radius 0 is allowed here (a point obstacle, inflated by the clearance), unlike in plan().
    obs = np.asarray(obstacles, dtype=np.float64)
    if obs.size == 0:
        obs = np.zeros((0, 3))
    if obs.ndim != 2 or obs.shape[1] != 3:
        raise ValueError(f'obstacles must have shape (N, 3), got {obs.shape}')
    if not np.all(np.isfinite(obs)):
        raise ValueError('obstacles must be finite')
    if np.any(obs[:, 2] < 0.0):
        raise ValueError(f'obstacle radii must be >= 0, got {float(obs[:, 2].min())!r}')
    if not (math.isfinite(clearance) and clearance >= 0.0):
        raise ValueError(f'clearance must be finite and >= 0, got {clearance!r}')
    box: Optional[FloatArray] = None
    if bounds is not None and len(bounds) > 0:
        box = np.asarray(bounds, dtype=np.float64).reshape(-1)
        if box.shape != (4,) or not np.all(np.isfinite(box)) or not (
                box[0] < box[2] and box[1] < box[3]):
            raise ValueError(f'bounds must be [xmin, ymin, xmax, ymax], got {bounds!r}')
    return s, g, obs, box


def shortest_path(start: npt.ArrayLike, goal: npt.ArrayLike, obstacles: npt.ArrayLike,
                  clearance: float = 0.0, bounds: Optional[Sequence[float]] = None,
                  arc_step: float = math.radians(1.0)) -> ReferencePath:
    """
    Compute the exact shortest collision-free path among inflated circles.

    Parameters
    ----------
    start, goal : array_like, shape (2,)
        Endpoints (x, y) in m.
    obstacles : array_like, shape (N, 3)
        Circles (x, y, r) in m; r >= 0. Overlaps are allowed.
    clearance : float, optional
        Distance in m the path keeps from every obstacle surface (the planner's
        ``safety_margin``); each radius is inflated to ``r + clearance``.
    bounds : sequence of float, shape (4,), optional
        World rectangle ``[xmin, ymin, xmax, ymax]`` in m the path must stay inside (exact,
        see the module docstring). ``None`` or empty for an unbounded plane.
    arc_step : float, optional
        Largest angle in rad between two samples of an arc in the returned polyline (the
        length is exact regardless).

    Returns
    -------
    ReferencePath
        ``exists`` false with a ``reason`` when start or goal is occupied or outside
        ``bounds``, or when no path exists (``'unreachable'``).

    Raises
    ------
    ValueError
        On non-finite coordinates, a negative radius or clearance, or malformed bounds.

    Examples
    --------
    >>> ref = shortest_path((0.0, 0.0), (4.0, 0.0), [(2.0, 0.0, 1.0)])
    >>> round(ref.length, 4)
    4.5113

    """
    s, g, obs, box = _validate(start, goal, obstacles, clearance, bounds)
    if not (math.isfinite(arc_step) and arc_step > 0.0):
        raise ValueError(f'arc_step must be > 0 rad, got {arc_step!r}')
    scale = max(1.0, float(np.max(np.abs(np.concatenate([s, g, obs[:, :2].ravel()])))))
    eps = 1e-9 * scale
    centres, radii = prune_circles(obs[:, :2].copy(), obs[:, 2] + clearance, eps)

    def fail(reason: ReferenceReason) -> ReferencePath:
        return ReferencePath(False, math.inf, np.zeros((0, 2)), reason)

    ends: Tuple[Tuple[FloatArray, ReferenceReason, ReferenceReason], ...] = (
        (s, 'start_out_of_bounds', 'start_occupied'), (g, 'goal_out_of_bounds', 'goal_occupied'))
    for point, outside, occupied in ends:
        if not in_bounds(point[None, :], box, eps)[0]:
            return fail(outside)
        if not points_free(point[None, :], centres, radii, None, eps)[0]:
            return fail(occupied)
    if not segments_blocked(s[None, :], g[None, :], centres, radii, eps)[0]:
        return ReferencePath(True, float(np.linalg.norm(g - s)), np.stack([s, g]), 'ok', 2, 1)

    # Candidate tangent segments: endpoints a/b, circle of each endpoint (-1 = start/goal).
    b1, b2, bc1, bc2 = bitangents(centres, radii, eps)
    ts, tsc = point_tangents(s, centres, radii, eps)
    tg, tgc = point_tangents(g, centres, radii, eps)
    seg_a = np.concatenate([np.repeat(s[None, :], len(ts), 0), np.repeat(g[None, :], len(tg), 0),
                            b1])
    seg_b = np.concatenate([ts, tg, b2])
    kind_a = np.concatenate([np.full(len(ts), -1), np.full(len(tg), -2), bc1]).astype(np.int64)
    kind_b = np.concatenate([tsc, tgc, bc2]).astype(np.int64)
    ok = in_bounds(seg_a, box, eps) & in_bounds(seg_b, box, eps)
    ok[ok] = ~segments_blocked(seg_a[ok], seg_b[ok], centres, radii, eps)
    seg_a, seg_b, kind_a, kind_b = seg_a[ok], seg_b[ok], kind_a[ok], kind_b[ok]
    m = len(seg_a)

    # Nodes: 0 = start, 1 = goal, then both endpoints of every clear segment; endpoints at
    # start/goal map onto nodes 0/1.
    node_a = np.where(kind_a == -1, 0, np.where(kind_a == -2, 1, 2 + 2 * np.arange(m)))
    node_b = 3 + 2 * np.arange(m)
    num_nodes = 2 + 2 * m
    on_circle = np.concatenate([kind_a, kind_b])
    on_node = np.concatenate([node_a, node_b])
    on_point = np.concatenate([seg_a, seg_b])
    sel = on_circle >= 0
    on_circle, on_node, on_point = on_circle[sel], on_node[sel], on_point[sel]
    rel = on_point - centres[on_circle]
    on_angle = np.mod(np.arctan2(rel[:, 1], rel[:, 0]), TWO_PI)

    # Arcs between angularly consecutive entries of one circle, barriers interleaved.
    bar_circle, bar_angle = barriers(centres, radii, box, eps)
    ent_circle = np.concatenate([on_circle, bar_circle])
    ent_angle = np.concatenate([on_angle, bar_angle])
    ent_node = np.concatenate([on_node, np.full(len(bar_circle), -1)])
    order = np.lexsort((ent_angle, ent_circle))
    ent_circle, ent_angle, ent_node = ent_circle[order], ent_angle[order], ent_node[order]
    arc_u = np.zeros(0, np.int64)
    arc_v = np.zeros(0, np.int64)
    arc_c = np.zeros(0, np.int64)
    arc_a0 = np.zeros(0)
    arc_sw = np.zeros(0)
    if len(ent_circle):
        first = np.r_[True, ent_circle[1:] != ent_circle[:-1]]
        group_start = np.maximum.accumulate(np.where(first, np.arange(len(first)), 0))
        last = np.r_[ent_circle[1:] != ent_circle[:-1], True]
        nxt = np.arange(1, len(first) + 1)
        nxt[last] = group_start[last]  # wrap around within each circle
        count = np.bincount(ent_circle)[ent_circle]
        pair = (count >= 2) & (ent_node >= 0) & (ent_node[nxt] >= 0)
        k = np.nonzero(pair)[0]
        sweep = np.mod(ent_angle[nxt[k]] - ent_angle[k], TWO_PI)
        circ = ent_circle[k]
        mid = ent_angle[k] + 0.5 * sweep
        mid_pt = centres[circ] + radii[circ, None] * np.stack([np.cos(mid), np.sin(mid)], 1)
        free = points_free(mid_pt, centres, radii, box, eps)
        k, sweep, circ = k[free], sweep[free], circ[free]
        arc_u, arc_v, arc_c = ent_node[k], ent_node[nxt[k]], circ
        arc_a0, arc_sw = ent_angle[k], sweep

    seg_len = np.linalg.norm(seg_b - seg_a, axis=1)
    eu = np.concatenate([node_a, arc_u]).astype(np.int64)
    ev = np.concatenate([node_b, arc_v]).astype(np.int64)
    ew = np.concatenate([seg_len, radii[arc_c] * arc_sw]) if len(arc_c) else seg_len
    num_edges = len(eu)
    length, pred = dijkstra(num_nodes, eu, ev, ew, 0, 1)
    if not math.isfinite(length):
        return ReferencePath(False, math.inf, np.zeros((0, 2)), 'unreachable', num_nodes,
                             num_edges)

    # Walk back from the goal, then sample the edges forward.
    steps: List[int] = []
    node = 1
    while node != 0:
        step = int(pred[node])
        steps.append(step)
        node = int(eu[step]) if step < num_edges else int(ev[step - num_edges])
    points = [s]
    for step in reversed(steps):
        forward = step < num_edges
        e = step if forward else step - num_edges
        if e < m:  # segment
            points.append(seg_b[e] if forward else seg_a[e])
            continue
        a = e - m
        c = int(arc_c[a])
        a0, sw = float(arc_a0[a]), float(arc_sw[a])
        if not forward:
            a0, sw = a0 + sw, -sw
        n_pts = max(1, int(math.ceil(abs(sw) / arc_step)))
        t = a0 + sw * np.arange(1, n_pts + 1) / n_pts
        arc_pts = centres[c] + radii[c] * np.stack([np.cos(t), np.sin(t)], axis=1)
        points.extend(arc_pts)
    points[-1] = g
    path = np.asarray(points, dtype=np.float64)
    return ReferencePath(True, float(length), path, 'ok', num_nodes, num_edges)


def shortest_path_length(start: npt.ArrayLike, goal: npt.ArrayLike,
                         obstacles: npt.ArrayLike, clearance: float = 0.0,
                         bounds: Optional[Sequence[float]] = None) -> float:
    """
    Return the exact shortest path length in m, ``inf`` when there is no path.

    Parameters
    ----------
    start, goal : array_like, shape (2,)
        Endpoints (x, y) in m.
    obstacles : array_like, shape (N, 3)
        Circles (x, y, r) in m.
    clearance : float, optional
        Inflation of every radius in m.
    bounds : sequence of float, shape (4,), optional
        World rectangle ``[xmin, ymin, xmax, ymax]`` in m, or ``None``.

    Returns
    -------
    float
        See :func:`shortest_path`.

    """
    return shortest_path(start, goal, obstacles, clearance, bounds).length
