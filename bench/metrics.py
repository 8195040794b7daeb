"""
Per-path measures shared by the benchmarks and the before/after worker: overshoot, clearance.

This module imports numpy only, never :mod:`apf_dwa_planner`: :mod:`compare_worker` runs it
next to an older revision of the core.

Overshoot
---------
The raw path *overshoots* the goal when, once near it, it goes past it and has to come back:
after the first raw point within ``approach_radius`` (1 m, ten steps of Table I) of the goal,
some later point is farther from the goal than the closest approach so far by more than
``goal_tolerance``. The overshoot of a path is the largest such retreat in m (0 when there
is none). ``paper_scene_3`` of issue 8 before the rewrite went on to x = 9.87 m with the
goal at 9.5 m and came back: an overshoot of about 0.3 m. A path that comes round an obstacle
next to the goal and reaches it from the far side, getting closer all the while, does not
overshoot.

A *local minimum near the goal* is one detected after that first point within
``approach_radius``: the planner should walk onto a goal that close instead.
"""

from __future__ import annotations

import math
from typing import Sequence, Tuple

import numpy as np

APPROACH_RADIUS = 1.0
"""Radius in m around the goal; see the module docstring."""

MICRO_STEPS = 3
"""An escape of fewer steps than this is a micro-escape."""


def approach_index(path: np.ndarray, goal: Sequence[float],
                   approach_radius: float = APPROACH_RADIUS) -> int:
    """
    Return the index of the first raw point within ``approach_radius`` of the goal (-1: none).

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        Raw path in m.
    goal : sequence of float
        Goal (x, y) in m.
    approach_radius : float
        Radius in m.

    Returns
    -------
    int
        The index, or -1.

    """
    pts = np.asarray(path, dtype=float).reshape(-1, 2)
    if len(pts) == 0:
        return -1
    near = np.flatnonzero(np.hypot(pts[:, 0] - goal[0], pts[:, 1] - goal[1])
                          <= approach_radius)
    return int(near[0]) if len(near) else -1


def overshoot(path: np.ndarray, goal: Sequence[float], goal_tolerance: float,
              approach_radius: float = APPROACH_RADIUS) -> Tuple[float, int]:
    """
    Return the overshoot of ``path`` past ``goal`` in m and the index of its worst point.

    Parameters
    ----------
    path, goal
        The raw path (N, 2) and the goal (x, y) in m, as for :func:`approach_index`.
    goal_tolerance : float
        The planner's ``goal_tolerance`` in m: smaller retreats do not count.
    approach_radius : float
        See the module docstring.

    Returns
    -------
    tuple of (float, int)
        ``(0.0, -1)`` when the path does not overshoot.

    """
    k = approach_index(path, goal, approach_radius)
    if k < 0:
        return 0.0, -1
    pts = np.asarray(path, dtype=float).reshape(-1, 2)[k:]
    dist = np.hypot(pts[:, 0] - goal[0], pts[:, 1] - goal[1])
    retreat = dist - np.minimum.accumulate(dist)
    i = int(np.argmax(retreat))
    if retreat[i] <= goal_tolerance:
        return 0.0, -1
    return float(retreat[i]), k + i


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
