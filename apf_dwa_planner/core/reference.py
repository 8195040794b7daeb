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
import heapq
import math
from typing import Optional, Sequence, Tuple, Union

from apf_dwa_planner.core.geometry import as_point
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

#: Reasons a :class:`ReferencePath` may report.
REASONS: Tuple[str, ...] = (
    'ok', 'start_occupied', 'goal_occupied', 'start_out_of_bounds', 'goal_out_of_bounds',
    'unreachable',
)

_TWO_PI = 2.0 * math.pi
# Largest number of segment x circle distance entries evaluated at once (memory bound).
_CHUNK = 2_000_000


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
    reason : str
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
    reason: str
    num_nodes: int = 0
    num_edges: int = 0

    def __post_init__(self) -> None:
        """Freeze the path array."""
        path = np.array(self.path, dtype=np.float64).reshape(-1, 2)
        path.setflags(write=False)
        object.__setattr__(self, 'path', path)


def _validate(start: Sequence[float], goal: Sequence[float],
              obstacles: Union[Sequence[Sequence[float]], FloatArray], clearance: float,
              bounds: Optional[Sequence[float]]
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


def _prune_circles(centres: FloatArray, radii: FloatArray, eps: float
                   ) -> Tuple[FloatArray, FloatArray]:
    """Drop zero-radius circles, duplicates and circles lying inside another circle."""
    keep = radii > eps
    centres, radii = centres[keep], radii[keep]
    n = len(radii)
    if n < 2:
        return centres, radii
    d = np.linalg.norm(centres[:, None, :] - centres[None, :, :], axis=2)
    # inside[i, j]: circle i lies within circle j.
    inside = d + radii[:, None] <= radii[None, :] + eps
    np.fill_diagonal(inside, False)
    # Identical circles contain each other: keep the one with the lowest index.
    same = inside & inside.T
    later = np.triu(np.ones((n, n), dtype=bool), 1).T  # later[i, j]: j < i
    drop = np.any(inside & ~same, axis=1) | np.any(same & later, axis=1)
    return centres[~drop], radii[~drop]


def _in_bounds(points: FloatArray, box: Optional[FloatArray], eps: float) -> npt.NDArray:
    """Return whether each point of ``points`` (M, 2) lies inside ``box`` (inclusive)."""
    if box is None:
        return np.ones(len(points), dtype=bool)
    return ((points[:, 0] >= box[0] - eps) & (points[:, 0] <= box[2] + eps)
            & (points[:, 1] >= box[1] - eps) & (points[:, 1] <= box[3] + eps))


def _segments_blocked(a: FloatArray, b: FloatArray, centres: FloatArray, radii: FloatArray,
                      eps: float) -> npt.NDArray:
    """
    Return whether each segment a[m]-b[m] enters the interior of any circle.

    Parameters
    ----------
    a, b : ndarray, shape (M, 2)
        Segment endpoints in m.
    centres : ndarray, shape (N, 2)
        Circle centres in m.
    radii : ndarray, shape (N,)
        Circle radii in m.
    eps : float
        Tolerance in m: a distance of at least ``radius - eps`` counts as clear.

    Returns
    -------
    ndarray of bool, shape (M,)

    """
    m = len(a)
    blocked = np.zeros(m, dtype=bool)
    if m == 0 or len(radii) == 0:
        return blocked
    step = max(1, _CHUNK // len(radii))
    limit2 = (np.clip(radii - eps, 0.0, None) ** 2)[None, :]
    for lo in range(0, m, step):
        hi = min(m, lo + step)
        pa = a[lo:hi, None, :]
        ab = (b[lo:hi] - a[lo:hi])[:, None, :]
        ac = centres[None, :, :] - pa
        den = np.sum(ab * ab, axis=2)
        t = np.where(den > 0.0, np.sum(ac * ab, axis=2) / np.where(den > 0.0, den, 1.0), 0.0)
        t = np.clip(t, 0.0, 1.0)
        diff = ac - t[:, :, None] * ab
        dist2 = np.sum(diff * diff, axis=2)
        blocked[lo:hi] = np.any(dist2 < limit2, axis=1)
    return blocked


def _bitangents(centres: FloatArray, radii: FloatArray, eps: float
                ) -> Tuple[FloatArray, FloatArray, IntArray, IntArray]:
    """
    Return all outer and inner bitangent segments of every pair of circles.

    Returns
    -------
    p1, p2 : ndarray, shape (M, 2)
        Tangent points on the first and second circle of each segment, in m.
    c1, c2 : ndarray of int, shape (M,)
        Indices of the two circles.

    """
    n = len(radii)
    ii, jj = np.triu_indices(n, 1)
    if len(ii) == 0:
        empty = np.zeros((0, 2))
        return empty, empty, np.zeros(0, np.int64), np.zeros(0, np.int64)
    ci, cj = centres[ii], centres[jj]
    ri, rj = radii[ii], radii[jj]
    delta = cj - ci
    d = np.linalg.norm(delta, axis=1)
    v = delta / d[:, None]
    out_p1, out_p2, out_c1, out_c2 = [], [], [], []
    for s in (1.0, -1.0):
        c = (ri - s * rj) / d
        if s > 0:
            ok = np.abs(c) < 1.0
        else:
            ok = d > ri + rj + eps  # inner tangents need a real gap
        h = np.sqrt(np.clip(1.0 - c * c, 0.0, None))
        for k in (1.0, -1.0):
            nx = v[:, 0] * c - k * h * v[:, 1]
            ny = v[:, 1] * c + k * h * v[:, 0]
            normal = np.stack([nx, ny], axis=1)[ok]
            out_p1.append(ci[ok] + ri[ok, None] * normal)
            out_p2.append(cj[ok] + s * rj[ok, None] * normal)
            out_c1.append(ii[ok])
            out_c2.append(jj[ok])
    return (np.concatenate(out_p1), np.concatenate(out_p2),
            np.concatenate(out_c1).astype(np.int64), np.concatenate(out_c2).astype(np.int64))


def _point_tangents(point: FloatArray, centres: FloatArray, radii: FloatArray, eps: float
                    ) -> Tuple[FloatArray, IntArray]:
    """
    Return the tangent points from ``point`` to every circle not containing it.

    Returns
    -------
    touch : ndarray, shape (M, 2)
        Tangent points in m (two per circle; one point repeated when ``point`` lies on the
        circle).
    circle : ndarray of int, shape (M,)
        Index of the circle of each tangent point.

    """
    delta = point[None, :] - centres
    d = np.linalg.norm(delta, axis=1)
    ok = d >= radii - eps
    idx = np.nonzero(ok)[0]
    phi = np.arctan2(delta[idx, 1], delta[idx, 0])
    beta = np.arccos(np.clip(radii[idx] / np.maximum(d[idx], 1e-300), -1.0, 1.0))
    ang = np.concatenate([phi + beta, phi - beta])
    cc = np.concatenate([idx, idx])
    touch = centres[cc] + radii[cc, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    return touch, cc.astype(np.int64)


def _barriers(centres: FloatArray, radii: FloatArray, box: Optional[FloatArray], eps: float
              ) -> Tuple[IntArray, FloatArray]:
    """
    Return the angles where each circle crosses another circle or a bounds line.

    Returns
    -------
    circle : ndarray of int, shape (B,)
        Circle index of each barrier.
    angle : ndarray, shape (B,)
        Angle in rad on that circle, in [0, 2 pi).

    """
    circles: list = []
    angles: list = []
    n = len(radii)
    if n >= 2:
        delta = centres[None, :, :] - centres[:, None, :]
        d = np.linalg.norm(delta, axis=2)
        ri = radii[:, None]
        rj = radii[None, :]
        cross = (d < ri + rj - eps) & (d > np.abs(ri - rj))
        np.fill_diagonal(cross, False)
        i, j = np.nonzero(cross)
        if len(i):
            dij = d[i, j]
            phi = np.arctan2(delta[i, j, 1], delta[i, j, 0])
            cos_a = (radii[i] ** 2 + dij ** 2 - radii[j] ** 2) / (2.0 * radii[i] * dij)
            alpha = np.arccos(np.clip(cos_a, -1.0, 1.0))
            circles += [i, i]
            angles += [phi + alpha, phi - alpha]
    if box is not None and n:
        idx = np.arange(n)
        for axis, line in ((0, box[0]), (0, box[2]), (1, box[1]), (1, box[3])):
            u = (line - centres[:, axis]) / radii
            hit = np.abs(u) < 1.0 - eps / np.maximum(radii, eps)
            base = np.arccos(u[hit]) if axis == 0 else np.arcsin(u[hit])
            other = -base if axis == 0 else math.pi - base
            circles += [idx[hit], idx[hit]]
            angles += [base, other]
    if not circles:
        return np.zeros(0, np.int64), np.zeros(0)
    return (np.concatenate(circles).astype(np.int64),
            np.mod(np.concatenate(angles), _TWO_PI))


def _points_free(points: FloatArray, centres: FloatArray, radii: FloatArray,
                 box: Optional[FloatArray], eps: float) -> npt.NDArray:
    """Return whether each point is in bounds and outside every circle's interior."""
    free = _in_bounds(points, box, eps)
    if len(radii) and len(points):
        d = np.linalg.norm(points[:, None, :] - centres[None, :, :], axis=2)
        free &= ~np.any(d < radii[None, :] - eps, axis=1)
    return free


def _dijkstra(num_nodes: int, eu: IntArray, ev: IntArray, ew: FloatArray, source: int,
              target: int) -> Tuple[float, IntArray]:
    """
    Shortest path over undirected edges; return (length, predecessor directed edge).

    The predecessor array holds, for every settled node, the index of the directed edge
    used to reach it (edges ``k`` and ``k + E`` are the two directions of undirected edge
    ``k``), or -1.
    """
    src = np.concatenate([eu, ev])
    dst = np.concatenate([ev, eu])
    wt = np.concatenate([ew, ew])
    order = np.argsort(src, kind='stable')
    starts = np.searchsorted(src[order], np.arange(num_nodes + 1))
    dst_l = dst[order].tolist()
    wt_l = wt[order].tolist()
    ord_l = order.tolist()
    st_l = starts.tolist()
    dist = [math.inf] * num_nodes
    pred = [-1] * num_nodes
    done = [False] * num_nodes
    dist[source] = 0.0
    heap = [(0.0, source)]
    while heap:
        du, u = heapq.heappop(heap)
        if done[u]:
            continue
        done[u] = True
        if u == target:
            break
        for k in range(st_l[u], st_l[u + 1]):
            v = dst_l[k]
            nd = du + wt_l[k]
            if nd < dist[v]:
                dist[v] = nd
                pred[v] = ord_l[k]
                heapq.heappush(heap, (nd, v))
    return dist[target], np.asarray(pred, dtype=np.int64)


def shortest_path(start: Sequence[float], goal: Sequence[float],
                  obstacles: Union[Sequence[Sequence[float]], FloatArray],
                  clearance: float = 0.0, bounds: Optional[Sequence[float]] = None,
                  arc_step: float = math.radians(1.0)) -> ReferencePath:
    """
    Compute the exact shortest collision-free path among inflated circles.

    Parameters
    ----------
    start, goal : sequence of float, shape (2,)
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
    centres, radii = _prune_circles(obs[:, :2].copy(), obs[:, 2] + clearance, eps)

    def fail(reason: str) -> ReferencePath:
        return ReferencePath(False, math.inf, np.zeros((0, 2)), reason)

    for name, point in (('start', s), ('goal', g)):
        if not _in_bounds(point[None, :], box, eps)[0]:
            return fail(f'{name}_out_of_bounds')
        if not _points_free(point[None, :], centres, radii, None, eps)[0]:
            return fail(f'{name}_occupied')
    if not _segments_blocked(s[None, :], g[None, :], centres, radii, eps)[0]:
        return ReferencePath(True, float(np.linalg.norm(g - s)), np.stack([s, g]), 'ok', 2, 1)

    # Candidate tangent segments: endpoints a/b, circle of each endpoint (-1 = start/goal).
    b1, b2, bc1, bc2 = _bitangents(centres, radii, eps)
    ts, tsc = _point_tangents(s, centres, radii, eps)
    tg, tgc = _point_tangents(g, centres, radii, eps)
    seg_a = np.concatenate([np.repeat(s[None, :], len(ts), 0), np.repeat(g[None, :], len(tg), 0),
                            b1])
    seg_b = np.concatenate([ts, tg, b2])
    kind_a = np.concatenate([np.full(len(ts), -1), np.full(len(tg), -2), bc1]).astype(np.int64)
    kind_b = np.concatenate([tsc, tgc, bc2]).astype(np.int64)
    ok = _in_bounds(seg_a, box, eps) & _in_bounds(seg_b, box, eps)
    ok[ok] = ~_segments_blocked(seg_a[ok], seg_b[ok], centres, radii, eps)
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
    on_angle = np.mod(np.arctan2(rel[:, 1], rel[:, 0]), _TWO_PI)

    # Arcs between angularly consecutive entries of one circle, barriers interleaved.
    bar_circle, bar_angle = _barriers(centres, radii, box, eps)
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
        sweep = np.mod(ent_angle[nxt[k]] - ent_angle[k], _TWO_PI)
        circ = ent_circle[k]
        mid = ent_angle[k] + 0.5 * sweep
        mid_pt = centres[circ] + radii[circ, None] * np.stack([np.cos(mid), np.sin(mid)], 1)
        free = _points_free(mid_pt, centres, radii, box, eps)
        k, sweep, circ = k[free], sweep[free], circ[free]
        arc_u, arc_v, arc_c = ent_node[k], ent_node[nxt[k]], circ
        arc_a0, arc_sw = ent_angle[k], sweep

    seg_len = np.linalg.norm(seg_b - seg_a, axis=1)
    eu = np.concatenate([node_a, arc_u]).astype(np.int64)
    ev = np.concatenate([node_b, arc_v]).astype(np.int64)
    ew = np.concatenate([seg_len, radii[arc_c] * arc_sw]) if len(arc_c) else seg_len
    num_edges = len(eu)
    length, pred = _dijkstra(num_nodes, eu, ev, ew, 0, 1)
    if not math.isfinite(length):
        return ReferencePath(False, math.inf, np.zeros((0, 2)), 'unreachable', num_nodes,
                             num_edges)

    # Walk back from the goal, then sample the edges forward.
    steps = []
    node = 1
    while node != 0:
        k = int(pred[node])
        steps.append(k)
        node = int(eu[k]) if k < num_edges else int(ev[k - num_edges])
    points = [s]
    for k in reversed(steps):
        forward = k < num_edges
        e = k if forward else k - num_edges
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


def shortest_path_length(start: Sequence[float], goal: Sequence[float],
                         obstacles: Union[Sequence[Sequence[float]], FloatArray],
                         clearance: float = 0.0,
                         bounds: Optional[Sequence[float]] = None) -> float:
    """
    Return the exact shortest path length in m, ``inf`` when there is no path.

    Parameters
    ----------
    start, goal : sequence of float, shape (2,)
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
