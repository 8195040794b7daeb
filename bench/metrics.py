"""
Per-path measures shared by the benchmarks and the before/after worker: overshoot, clearance.

This module imports numpy only, never :mod:`apf_dwa_planner`: :mod:`compare_worker` runs it
next to an older revision of the core.

Overshoot
---------
The raw path *overshoots* the goal when, after it first came near the goal, it goes past it.
"Past" is judged along the directions of :func:`overshoot_directions`: the direction from the
start to the goal and the direction in which the exact shortest path arrives at the goal (the
unit vector of its last segment). Let ``k`` be the first raw point within ``approach_radius``
(1 m, ten steps of Table I) of the goal ``g``. A raw point ``p`` from ``k`` on overshoots when
it is farther than ``goal_tolerance`` from ``g`` and lies more than ``goal_tolerance`` beyond
``g`` along every one of these directions ``u``: ``min_u (p - g) . u > goal_tolerance``. The
overshoot of a path is the largest such ``min_u (p - g) . u`` (0 when there is none).

Why so: detours before the path first came near the goal are not overshoot; a path that
swings round the goal and comes back into it from the far side is (``paper_scene_3`` of
issue 8 before the rewrite: up to x = 9.87 m with the goal at 9.5 m, entering from +x), which
the path's own final heading would call an approach; and a path that passes an obstacle next
to the goal on the other side than the optimum, and so arrives from another side, is not
flagged unless it is also beyond the goal as seen from the start. Without any direction the
path's own approach direction is used (from the point before ``k`` to ``g``).

An escape *marked beyond the goal* is a local minimum detected during the final approach (at
raw index ``k`` or later) whose point lies beyond the goal by the same rule.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

import numpy as np

APPROACH_RADIUS = 1.0
"""Radius in m around the goal at whose first entry the final approach direction is taken."""

MICRO_STEPS = 3
"""An escape of fewer steps than this is a micro-escape."""


def overshoot_directions(start: Sequence[float], goal: Sequence[float],
                         reference_path: Optional[np.ndarray] = None) -> np.ndarray:
    """
    Return the directions along which overshoot is judged (see the module docstring).

    Parameters
    ----------
    start, goal : sequence of float
        Start and goal (x, y) in m.
    reference_path : ndarray, shape (K, 2), optional
        The exact shortest path, start to goal.

    Returns
    -------
    ndarray, shape (D, 2)
        Start-to-goal unit vector and the optimum's arrival direction (those defined).

    """
    out = []
    d = np.asarray(goal, dtype=float) - np.asarray(start, dtype=float)
    norm = math.hypot(d[0], d[1])
    if norm > 1e-9:
        out.append(d / norm)
    if reference_path is not None:
        u = arrival_direction(reference_path)
        if u is not None:
            out.append(u)
    return np.asarray(out, dtype=float).reshape(-1, 2)


def arrival_direction(reference_path: np.ndarray) -> Optional[np.ndarray]:
    """
    Return the unit direction of the last segment of a polyline (None if it has none).

    Parameters
    ----------
    reference_path : ndarray, shape (K, 2)
        The exact shortest path, start to goal.

    Returns
    -------
    ndarray, shape (2,), or None

    """
    pts = np.asarray(reference_path, dtype=float).reshape(-1, 2)
    for i in range(len(pts) - 2, -1, -1):
        d = pts[-1] - pts[i]
        norm = math.hypot(d[0], d[1])
        if norm > 1e-9:
            return d / norm
    return None


def approach_direction(path: np.ndarray, goal: Sequence[float],
                       approach_radius: float = APPROACH_RADIUS,
                       directions: Optional[np.ndarray] = None
                       ) -> Tuple[Optional[np.ndarray], int]:
    """
    Return the final approach direction of ``path`` and the index where the approach begins.

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        Raw path in m.
    goal : sequence of float
        Goal (x, y) in m.
    approach_radius : float
        See the module docstring.
    directions : ndarray, shape (D, 2), optional
        Directions of :func:`overshoot_directions`, returned as they are when given (and
        D > 0); otherwise the path's own approach direction is returned, shape (1, 2).

    Returns
    -------
    tuple
        ``(u, k)``: the directions, shape (D, 2) (None when the path never comes within
        ``approach_radius`` of the goal, or starts on it and no direction is given) and the
        index of the first point within ``approach_radius`` (-1 when there is none).

    """
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    g = np.asarray(goal, dtype=float)
    if len(pts) == 0:
        return None, -1
    dist = np.hypot(pts[:, 0] - g[0], pts[:, 1] - g[1])
    near = np.nonzero(dist <= approach_radius)[0]
    if len(near) == 0:
        return None, -1
    k = int(near[0])
    if directions is not None and len(directions):
        return np.asarray(directions, dtype=float).reshape(-1, 2), k
    before = pts[max(0, k - 1)]
    d = g - before
    norm = math.hypot(d[0], d[1])
    if norm <= 1e-12:
        return None, k
    return (d / norm).reshape(1, 2), k


def beyond_goal(points: np.ndarray, goal: Sequence[float], directions: np.ndarray,
                goal_tolerance: float) -> np.ndarray:
    """
    Return how far each point lies beyond the goal along all ``directions`` (0 if not).

    Parameters
    ----------
    points : ndarray, shape (N, 2)
        Points in m.
    goal : sequence of float
        Goal (x, y) in m.
    directions : ndarray, shape (D, 2) or (2,)
        Unit directions.
    goal_tolerance : float
        Points within this distance of the goal, or at most this far beyond it, count 0.

    Returns
    -------
    ndarray, shape (N,)
        ``min_u (p - g) . u`` where the point overshoots (see the module docstring), else 0.

    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    g = np.asarray(goal, dtype=float)
    rel = pts - g
    along = (rel @ np.asarray(directions, dtype=float).reshape(-1, 2).T).min(axis=1)
    far = np.hypot(rel[:, 0], rel[:, 1]) > goal_tolerance
    return np.where(far & (along > goal_tolerance), along, 0.0)


def overshoot(path: np.ndarray, goal: Sequence[float], goal_tolerance: float,
              directions: Optional[np.ndarray] = None,
              approach_radius: float = APPROACH_RADIUS) -> Tuple[float, int]:
    """
    Return the overshoot of ``path`` past ``goal`` in m and the index of its worst point.

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        Raw path in m.
    goal : sequence of float
        Goal (x, y) in m.
    goal_tolerance : float
        The planner's ``goal_tolerance`` in m.
    directions : ndarray, shape (D, 2), optional
        :func:`overshoot_directions`; the path's own approach direction when omitted.
    approach_radius : float
        See the module docstring.

    Returns
    -------
    tuple of (float, int)
        ``(0.0, -1)`` when the path does not overshoot.

    """
    u, k = approach_direction(path, goal, approach_radius, directions)
    if u is None:
        return 0.0, -1
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    past = beyond_goal(pts[k:], goal, u, goal_tolerance)
    if len(past) == 0 or past.max() <= 0.0:
        return 0.0, -1
    i = int(np.argmax(past))
    return float(past[i]), k + i


def min_clearance(path: np.ndarray, obstacles: np.ndarray) -> float:
    """
    Return the smallest distance in m from the polyline ``path`` to an obstacle surface.

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        Polyline in m (a single point is allowed).
    obstacles : ndarray, shape (M, 3)
        Circles (x, y, r) in m.

    Returns
    -------
    float
        Negative when the path enters an obstacle; ``inf`` without obstacles or points.

    """
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    obs = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    if len(pts) == 0 or len(obs) == 0:
        return math.inf
    a = pts[:-1] if len(pts) > 1 else pts
    b = pts[1:] if len(pts) > 1 else pts
    best = math.inf
    chunk = max(1, 200000 // len(obs))
    for i in range(0, len(a), chunk):
        sa, sb = a[i:i + chunk, None, :], b[i:i + chunk, None, :]
        d = sb - sa
        c = obs[None, :, :2]
        dd = np.maximum((d ** 2).sum(-1), 1e-300)
        t = np.clip(((c - sa) * d).sum(-1) / dd, 0.0, 1.0)
        near = sa + t[..., None] * d
        gap = np.hypot(*(near - c).transpose(2, 0, 1)) - obs[None, :, 2]
        best = min(best, float(gap.min()))
    return best
