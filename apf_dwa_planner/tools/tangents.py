"""
Vectorised geometry of the tangent visibility graph among circles, and its Dijkstra search.

The building blocks of :func:`apf_dwa_planner.tools.reference.shortest_path` (see its module
for the method): pruning of contained circles, segment and point tests against circle
interiors, the bitangents of every pair of circles, the tangents from a point, the angles
where a circle crosses another circle or a bounds line (arc barriers), and Dijkstra over an
undirected edge list. Every function takes and returns float64 arrays in m (angles in rad)
and a tolerance ``eps`` in m.
"""

from __future__ import annotations

import heapq
import math
from typing import List, Optional, Tuple

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

TWO_PI = 2.0 * math.pi
"""A full turn in rad."""

_CHUNK = 2_000_000
"""Largest number of segment x circle distance entries evaluated at once (memory bound)."""


def prune_circles(centres: FloatArray, radii: FloatArray,
                  eps: float) -> Tuple[FloatArray, FloatArray]:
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


def in_bounds(points: FloatArray, box: Optional[FloatArray], eps: float) -> BoolArray:
    """Return whether each point of ``points`` (M, 2) lies inside ``box`` (inclusive)."""
    if box is None:
        return np.ones(len(points), dtype=bool)
    return ((points[:, 0] >= box[0] - eps) & (points[:, 0] <= box[2] + eps)
            & (points[:, 1] >= box[1] - eps) & (points[:, 1] <= box[3] + eps))


def segments_blocked(a: FloatArray, b: FloatArray, centres: FloatArray, radii: FloatArray,
                     eps: float) -> BoolArray:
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


def bitangents(centres: FloatArray, radii: FloatArray,
               eps: float) -> Tuple[FloatArray, FloatArray, IntArray, IntArray]:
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


def point_tangents(point: FloatArray, centres: FloatArray, radii: FloatArray,
                   eps: float) -> Tuple[FloatArray, IntArray]:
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


def barriers(centres: FloatArray, radii: FloatArray, box: Optional[FloatArray],
             eps: float) -> Tuple[IntArray, FloatArray]:
    """
    Return the angles where each circle crosses another circle or a bounds line.

    Returns
    -------
    circle : ndarray of int, shape (B,)
        Circle index of each barrier.
    angle : ndarray, shape (B,)
        Angle in rad on that circle, in [0, 2 pi).

    """
    circles: List[IntArray] = []
    angles: List[FloatArray] = []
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
            np.mod(np.concatenate(angles), TWO_PI))


def points_free(points: FloatArray, centres: FloatArray, radii: FloatArray,
                box: Optional[FloatArray], eps: float) -> BoolArray:
    """Return whether each point is in bounds and outside every circle's interior."""
    free = in_bounds(points, box, eps)
    if len(radii) and len(points):
        d = np.linalg.norm(points[:, None, :] - centres[None, :, :], axis=2)
        free &= ~np.any(d < radii[None, :] - eps, axis=1)
    return free


def dijkstra(num_nodes: int, eu: IntArray, ev: IntArray, ew: FloatArray, source: int,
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
