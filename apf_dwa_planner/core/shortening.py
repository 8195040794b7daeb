"""
Path shortening with a safety margin (Hu et al. 2019, Section IV).

A shortcut ``T_i -> T_j`` is accepted when the rectangle of half-width ``safety_margin``
around it keeps clear of every obstacle (the test of eqs. 7-14,
:func:`~apf_dwa_planner.core.geometry.fan_clear`). Every mode keeps the end points and, by
the triangle inequality, never lengthens the path.

Modes
-----
``'paper'``
    The greedy pass of Fig. 6: from the anchor ``T_i`` try ``T_{i+2}, T_{i+3}, ...`` and stop
    at the first rejected shortcut ``L_{i,k+1}``; ``T_k`` becomes the next anchor.
``'farthest'``
    From the anchor jump to the farthest point whose shortcut is accepted, even when some
    nearer shortcut is rejected. Both passes are greedy and neither is always the shorter.
``'optimal'``
    The shortest path through the graph of accepted shortcuts among the raw points: the best
    any subsequence can do, found by A* (exact; it tests only the shortcuts that could lie on
    a shortest route, so a long raw path costs little more than a short one).
``'taut'``
    Beyond the paper: the ``'optimal'`` path pulled taut. Its vertices may leave the raw
    points: each is moved towards the straight line between its neighbours as far as both
    segments pass the rectangle test (halving the move until they do), a vertex whose
    neighbours see each other is dropped, and a vertex that turns by more than
    :data:`SPLIT_TURN` is split in two on its segments, so the path wraps the obstacles
    inflated by the margin like a string. It keeps the homotopy of the ``'optimal'`` path.
    The vertices of the other modes are raw points; those of ``'taut'`` need not be.
"""

from __future__ import annotations

import heapq
import math
import time
from typing import List, Optional, Union

from apf_dwa_planner.core.config import SHORTENING_MODES
from apf_dwa_planner.core.field import as_field
from apf_dwa_planner.core.field import Field
from apf_dwa_planner.core.field import Shortcuts
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.geometry import FloatArray
import numpy as np
from numpy.typing import ArrayLike

Obstacles = Union[Field, ArrayLike]
"""What the shortening tests against: a field, or circles (x, y, r) in m, shape (N, 3)."""

_FIRST_CHUNK = 32
_LARGEST_CHUNK = 256
TIE_TOLERANCE = 1e-12
"""Relative length difference below which two subsequences count as equally short."""

INDEX_MODES = tuple(m for m in SHORTENING_MODES if m != 'taut')
"""The modes whose vertices are raw points (:func:`shortcut_indices` accepts these)."""

SPLIT_TURN = math.radians(6.0)
"""A vertex of the taut path that turns by more than this is split in two."""

_TAUT_SWEEPS = 200
_TAUT_TOLERANCE = 1e-6


class DeadlineExceeded(Exception):
    """Raised when shortening runs past the deadline given to it."""


def _check(deadline: Optional[float]) -> None:
    if deadline is not None and time.perf_counter() > deadline:
        raise DeadlineExceeded()


def _paper_next(points: ComplexArray, anchor: int, discs: Shortcuts) -> int:
    """Next anchor of the greedy pass (Fig. 6), testing shortcuts in growing chunks."""
    last = len(points) - 1
    best = anchor + 1                      # L_{i,i+1} was checked while planning
    start = anchor + 2
    chunk = _FIRST_CHUNK
    while start <= last:
        stop = min(start + chunk, last + 1)
        clear = discs.fan(points[anchor], points[start:stop])
        if not clear.all():
            return start - 1 + int(np.argmin(clear))
        best = stop - 1
        start = stop
        chunk = min(2 * chunk, _LARGEST_CHUNK)
    return best


def _farthest_next(points: ComplexArray, anchor: int, discs: Shortcuts) -> int:
    """Farthest point from the anchor whose shortcut is accepted."""
    if anchor + 2 >= len(points):
        return anchor + 1
    clear = discs.fan(points[anchor], points[anchor + 2:])
    visible = np.flatnonzero(clear)
    return anchor + 2 + int(visible[-1]) if len(visible) else anchor + 1


def _optimal_indices(points: ComplexArray, discs: Shortcuts, deadline: Optional[float]
                     ) -> List[int]:
    """
    Return the shortest subsequence of accepted shortcuts, by A* over the raw points.

    The graph has an edge ``i -> j`` (``j > i``) for every accepted shortcut and for every
    pair of consecutive points (accepted while planning). A* with the straight distance to
    the last point as its heuristic (consistent, so the first time the last point is taken
    its length is the shortest) takes the points in order of their best possible length, and
    from each point tests only the shortcuts that could shorten the best length known for
    their end: a long raw path is searched near its shortest route only. A detour through
    collinear points has the same length as the direct shortcut up to rounding, so a length
    within a relative :data:`TIE_TOLERANCE` of the best known replaces it only when it comes
    from an earlier point (the longer jump).
    """
    n = len(points)
    heuristic = np.abs(points - points[-1])
    cost = np.full(n, np.inf)
    cost[0] = 0.0
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=bool)
    # Keys are lengths in quanta of the tie tolerance, later points first among equals: on a
    # straight stretch every point has the same length and the last one is taken at once.
    quantum = TIE_TOLERANCE * (float(heuristic[0]) + 1.0)
    heap = [(round(float(heuristic[0]) / quantum), 0)]
    expanded = 0
    while heap:
        _, i = heapq.heappop(heap)
        i = -i
        if closed[i]:
            continue
        if i == n - 1:
            break
        closed[i] = True
        if expanded & 15 == 0:
            _check(deadline)                # on the first point and every 16th
        expanded += 1
        rest = points[i + 1:]
        via = cost[i] + np.abs(rest - points[i])
        current = cost[i + 1:]
        slack = np.where(np.isfinite(current), current * TIE_TOLERANCE + TIE_TOLERANCE, 0.0)
        better = via < current - slack
        tie = (via <= current + slack) & ~better & (parent[i + 1:] > i)
        better &= ~closed[i + 1:]
        candidates = np.flatnonzero(better | tie)
        if len(candidates) == 0:
            continue
        if candidates[0] == 0:             # the next point: checked while planning
            ok = np.concatenate([[True], discs.fan(points[i], rest[candidates[1:]])])
        else:
            ok = discs.fan(points[i], rest[candidates])
        accepted = candidates[ok]
        targets = accepted + i + 1
        improved = better[accepted]
        cost[targets[improved]] = via[accepted[improved]]
        parent[targets] = i
        for j in targets[improved].tolist():
            heapq.heappush(heap, (round(float(cost[j] + heuristic[j]) / quantum), -j))
    indices = [n - 1]
    while indices[-1] != 0:
        indices.append(int(parent[indices[-1]]))
    return indices[::-1]


def shortcut_indices(path: FloatArray, obstacles: Obstacles, safety_margin: float,
                     mode: str = 'paper', deadline: Optional[float] = None) -> List[int]:
    """
    Return the indices of the raw points kept by a shortening pass (Section IV, Fig. 6).

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        Raw path T_1 ... T_n in m; consecutive segments are assumed accepted, as the
        paper does ("L_{i,i+1} has been checked when planning the path").
    obstacles : Field or array_like, shape (M, 3)
        A field (:class:`~apf_dwa_planner.core.field.Field`), or circles (x, y, r) in m.
    safety_margin : float
        Rectangle half-width |AT_{i+k}| in m (0.2 in the paper).
    mode : {'paper', 'farthest', 'optimal'}
        Shortening strategy (see the module docstring); ``'taut'`` moves vertices off the
        raw points and has no indices (use :func:`shorten_path`).
    deadline : float, optional
        :func:`time.perf_counter` value after which to stop with :class:`DeadlineExceeded`.

    Returns
    -------
    list of int
        Increasing indices starting at 0 and ending at N - 1 (just ``[0]`` when N == 1).

    """
    if mode not in INDEX_MODES:
        raise ValueError(f'shortening indices need one of {", ".join(INDEX_MODES)}, '
                         f'got {mode!r}')
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    n = len(path)
    if n <= 2:
        return list(range(n))
    points = path[:, 0] + 1j * path[:, 1]
    discs = as_field(obstacles).shortcut_tester(safety_margin)
    if mode == 'optimal':
        return _optimal_indices(points, discs, deadline)
    step = _paper_next if mode == 'paper' else _farthest_next
    indices = [0]
    while indices[-1] < n - 1:
        _check(deadline)
        indices.append(step(points, indices[-1], discs))
    return indices


def _closest_on_segment(p: complex, a: complex, c: complex) -> complex:
    delta = c - a
    length2 = delta.real * delta.real + delta.imag * delta.imag
    if length2 <= 0.0:
        return a
    t = ((p - a) * delta.conjugate()).real / length2
    return a + delta * min(1.0, max(0.0, t))


def _turn(a: complex, b: complex, c: complex) -> float:
    first, second = b - a, c - b
    if first == 0 or second == 0:
        return 0.0
    return abs(math.atan2((second * first.conjugate()).imag, (second * first.conjugate()).real))


def _pull_taut(vertices: List[complex], discs: Shortcuts, deadline: Optional[float]
               ) -> List[complex]:
    """Pull a clear polyline taut (see ``'taut'`` in the module docstring)."""
    v = list(vertices)
    length = sum(abs(v[k + 1] - v[k]) for k in range(len(v) - 1))
    tolerance = _TAUT_TOLERANCE * max(length, 1e-9)
    discs.keep_near(v, discs.margin)
    for _ in range(_TAUT_SWEEPS):
        _check(deadline)
        gained = 0.0
        k = 1
        while k < len(v) - 1:
            a, b, c = v[k - 1], v[k], v[k + 1]
            before = abs(b - a) + abs(c - b)
            near = discs.local([a, b, c])        # every move stays in this triangle
            if discs.clear(a, c, near):
                gained += before - abs(c - a)
                del v[k]
                continue
            target = _closest_on_segment(b, a, c)
            share = 1.0
            for _ in range(12):
                moved = b + (target - b) * share
                after = abs(moved - a) + abs(c - moved)
                if after < before and discs.clear(a, moved, near) \
                        and discs.clear(c, moved, near):
                    v[k] = moved
                    gained += before - after
                    break
                share *= 0.5
            k += 1
        if gained > tolerance:
            continue
        split = False
        k = 1
        while k < len(v) - 1:
            a, b, c = v[k - 1], v[k], v[k + 1]
            if _turn(a, b, c) > SPLIT_TURN:
                cut = min(abs(b - a), abs(c - b)) / 3.0
                first = b + (a - b) * (cut / abs(b - a))
                second = b + (c - b) * (cut / abs(c - b))
                near = discs.local([a, b, c])
                if (discs.clear(first, second, near) and discs.clear(a, first, near)
                        and discs.clear(c, second, near)):
                    v[k:k + 1] = [first, second]
                    split = True
                    k += 2
                    continue
            k += 1
        if not split:
            break
    return v


def shorten_path(path: FloatArray, obstacles: Obstacles, safety_margin: float,
                 mode: str = 'paper', deadline: Optional[float] = None) -> FloatArray:
    """
    Shorten a path by connecting its points with accepted shortcuts (Section IV).

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        Raw path in m.
    obstacles : Field or array_like, shape (M, 3)
        A field (:class:`~apf_dwa_planner.core.field.Field`), or circles (x, y, r) in m.
    safety_margin : float
        Rectangle half-width in m.
    mode : {'paper', 'farthest', 'optimal', 'taut'}
        Shortening strategy.
    deadline : float, optional
        :func:`time.perf_counter` value after which to stop with :class:`DeadlineExceeded`.

    Returns
    -------
    ndarray, shape (K, 2)
        The vertices, first and last equal to the input's; raw points except in
        ``'taut'`` mode.

    """
    if mode not in SHORTENING_MODES:
        raise ValueError(f'shortening must be one of {", ".join(SHORTENING_MODES)}, '
                         f'got {mode!r}')
    path = np.asarray(path, dtype=np.float64).reshape(-1, 2)
    if mode != 'taut':
        return path[shortcut_indices(path, obstacles, safety_margin, mode, deadline)]
    kept = path[shortcut_indices(path, obstacles, safety_margin, 'optimal', deadline)]
    if len(kept) <= 2:
        return kept
    discs = as_field(obstacles).shortcut_tester(safety_margin)
    taut = _pull_taut((kept[:, 0] + 1j * kept[:, 1]).tolist(), discs, deadline)
    out = np.array([[p.real, p.imag] for p in taut])
    out[0], out[-1] = path[0], path[-1]
    # The contract's own test has the last word (the pull avoids ties within TIE).
    return out if discs.verify(out) else kept
