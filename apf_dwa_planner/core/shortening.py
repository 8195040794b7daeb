"""
Path shortening with a safety margin (Hu et al. 2019, Section IV).

Every vertex of a shortened path is a vertex of the input path and the end points are kept,
so by the triangle inequality a shortened path is never longer than its input. A shortcut
``T_i -> T_j`` is accepted when the rectangle of half-width ``safety_margin`` around it keeps
clear of every obstacle (:func:`~apf_dwa_planner.core.geometry.segments_clear`, eqs. 7-14).

Modes
-----
``'paper'``
    The greedy pass of Fig. 6: from the anchor ``T_i`` try ``T_{i+2}, T_{i+3}, ...`` and stop
    at the first rejected shortcut ``L_{i,k+1}``; ``T_k`` becomes the next anchor.
``'farthest'``
    From the anchor jump to the farthest point whose shortcut is accepted, even when some
    nearer shortcut is rejected. Both passes are greedy and neither is always the shorter;
    ``bench/`` measures both.
``'optimal'``
    The shortest path through the graph of accepted shortcuts among the input vertices
    (dynamic programming over the vertex order); the best any subsequence can do.
"""

from __future__ import annotations

import time
from typing import Optional

from apf_dwa_planner.core.config import SHORTENING_MODES
from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.geometry import segments_clear
import numpy as np

_FIRST_CHUNK = 64
_LARGEST_CHUNK = 256
TIE_TOLERANCE = 1e-12
"""Relative length difference below which two subsequences count as equally short."""


class DeadlineExceeded(Exception):
    """Raised when shortening runs past the deadline given to it."""


def _check(deadline: Optional[float]) -> None:
    if deadline is not None and time.perf_counter() > deadline:
        raise DeadlineExceeded()


def _near(obstacles: FloatArray, anchor: FloatArray, reach: float,
          safety_margin: float) -> FloatArray:
    """Obstacles that a segment of length <= ``reach`` from ``anchor`` can touch."""
    if len(obstacles) == 0:
        return obstacles
    dist = np.hypot(obstacles[:, 0] - anchor[0], obstacles[:, 1] - anchor[1])
    return obstacles[dist - obstacles[:, 2] <= reach + safety_margin]


def _clear_from(path: FloatArray, anchor: int, targets: np.ndarray, obstacles: FloatArray,
                safety_margin: float) -> BoolArray:
    """Accept or reject the shortcuts ``path[anchor] -> path[targets]``."""
    ends = path[targets]
    reach = float(np.max(np.hypot(*(ends - path[anchor]).T))) if len(ends) else 0.0
    near = _near(obstacles, path[anchor], reach, safety_margin)
    return segments_clear(path[anchor], ends, near, safety_margin)


def _paper_next(path: FloatArray, anchor: int, obstacles: FloatArray,
                safety_margin: float) -> int:
    """Next anchor of the greedy pass (Fig. 6), testing shortcuts in growing chunks."""
    last = len(path) - 1
    best = anchor + 1                      # L_{i,i+1} was checked while planning
    start = anchor + 2
    chunk = _FIRST_CHUNK
    while start <= last:
        targets = np.arange(start, min(start + chunk, last + 1))
        clear = _clear_from(path, anchor, targets, obstacles, safety_margin)
        if not clear.all():
            return int(targets[0]) - 1 + int(np.argmin(clear))
        best = int(targets[-1])
        start = best + 1
        chunk = min(2 * chunk, _LARGEST_CHUNK)
    return best


def _farthest_next(path: FloatArray, anchor: int, obstacles: FloatArray,
                   safety_margin: float) -> int:
    """Farthest point from the anchor whose shortcut is accepted."""
    targets = np.arange(anchor + 2, len(path))
    if len(targets) == 0:
        return anchor + 1
    clear = _clear_from(path, anchor, targets, obstacles, safety_margin)
    visible = np.flatnonzero(clear)
    return int(targets[visible[-1]]) if len(visible) else anchor + 1


def _optimal_indices(path: FloatArray, obstacles: FloatArray, safety_margin: float,
                     deadline: Optional[float]) -> list[int]:
    """
    Return the shortest subsequence of accepted shortcuts, by dynamic programming.

    A detour through collinear points has the same length as the direct shortcut up to
    rounding, so only an improvement beyond a relative 1e-12 replaces a parent found earlier
    (anchors are taken in path order, so the earlier parent is the longer jump).
    """
    n = len(path)
    cost = np.full(n, np.inf)
    parent = np.zeros(n, dtype=np.int64)
    cost[0] = 0.0
    for i in range(n - 1):
        _check(deadline)
        targets = np.arange(i + 1, n)
        clear = _clear_from(path, i, targets, obstacles, safety_margin)
        clear[0] = True                    # consecutive points: checked while planning
        ends = targets[clear]
        via = cost[i] + np.hypot(*(path[ends] - path[i]).T)
        better = via < cost[ends] * (1.0 - TIE_TOLERANCE) - TIE_TOLERANCE
        cost[ends[better]] = via[better]
        parent[ends[better]] = i
    indices = [n - 1]
    while indices[-1] != 0:
        indices.append(int(parent[indices[-1]]))
    return indices[::-1]


def shortcut_indices(path: FloatArray, obstacles: FloatArray, safety_margin: float,
                     mode: str = 'paper', deadline: Optional[float] = None) -> list[int]:
    """
    Return the indices of the raw points kept by the shortening pass (Section IV, Fig. 6).

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        Raw path T_1 ... T_n in m; consecutive segments are assumed accepted, as the
        paper does ("L_{i,i+1} has been checked when planning the path").
    obstacles : ndarray, shape (M, 3)
        Circles (x, y, r) in m.
    safety_margin : float
        Rectangle half-width |AT_{i+k}| in m (0.2 in the paper).
    mode : {'paper', 'farthest', 'optimal'}
        Shortening strategy (see the module docstring).
    deadline : float, optional
        :func:`time.perf_counter` value after which to stop with :class:`DeadlineExceeded`.

    Returns
    -------
    list of int
        Increasing indices starting at 0 and ending at N - 1 (just ``[0]`` when N == 1).

    """
    if mode not in SHORTENING_MODES:
        raise ValueError(f'shortening must be one of {", ".join(SHORTENING_MODES)}, '
                         f'got {mode!r}')
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    n = len(path)
    if n <= 2:
        return list(range(n))
    if mode == 'optimal':
        return _optimal_indices(path, obstacles, safety_margin, deadline)
    step = _paper_next if mode == 'paper' else _farthest_next
    indices = [0]
    while indices[-1] < n - 1:
        _check(deadline)
        indices.append(step(path, indices[-1], obstacles, safety_margin))
    return indices


def shorten_path(path: FloatArray, obstacles: FloatArray, safety_margin: float,
                 mode: str = 'paper', deadline: Optional[float] = None) -> FloatArray:
    """
    Shorten a path by connecting its points with accepted shortcuts (Section IV).

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        Raw path in m.
    obstacles : ndarray, shape (M, 3)
        Circles (x, y, r) in m.
    safety_margin : float
        Rectangle half-width in m.
    mode : {'paper', 'farthest', 'optimal'}
        Shortening strategy.
    deadline : float, optional
        :func:`time.perf_counter` value after which to stop with :class:`DeadlineExceeded`.

    Returns
    -------
    ndarray, shape (K, 2)
        The kept points, ``K <= N``, first and last equal to the input's.

    """
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    return path[shortcut_indices(path, obstacles, safety_margin, mode, deadline)]
