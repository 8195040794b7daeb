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
    any subsequence can do. Dynamic programming over the path order, with the raw path itself
    as the first upper bound: from each point only the shortcuts that could beat the best
    length known so far are tested, so a straight stretch costs one distance per point.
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

import math
import time
from typing import List, Optional

from apf_dwa_planner.core.config import SHORTENING_MODES
from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.geometry import fan_clear
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.geometry import segment_gap
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.geometry import TIE
import numpy as np

_FIRST_CHUNK = 32
_LARGEST_CHUNK = 256
TIE_TOLERANCE = 1e-12
"""Relative length difference below which two subsequences count as equally short."""

INDEX_MODES = tuple(m for m in SHORTENING_MODES if m != 'taut')
"""The modes whose vertices are raw points (:func:`shortcut_indices` accepts these)."""

SPLIT_TURN = math.radians(6.0)
"""A vertex of the taut path that turns by more than this is split in two."""

_TAUT_SWEEPS = 200
_TAUT_TOLERANCE = 1e-7


class DeadlineExceeded(Exception):
    """Raised when shortening runs past the deadline given to it."""


def _check(deadline: Optional[float]) -> None:
    if deadline is not None and time.perf_counter() > deadline:
        raise DeadlineExceeded()


class _Discs:
    """The obstacles as the shortening queries them: shortcut fans and single segments."""

    def __init__(self, obstacles: FloatArray, margin: float) -> None:
        obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
        self.obstacles = obstacles
        self.centres = obstacles[:, 0] + 1j * obstacles[:, 1]
        self.radii = obstacles[:, 2]
        self.margin = margin
        self.listed: List = []

    def fan(self, anchor: complex, targets: ComplexArray) -> BoolArray:
        """Which shortcuts ``anchor -> targets[k]`` pass the rectangle test."""
        if len(self.radii) == 0 or len(targets) == 0:
            return np.ones(len(targets), dtype=bool)
        reach = float(np.abs(targets - anchor).max()) + self.margin
        near = np.abs(self.centres - anchor) - self.radii <= reach
        return fan_clear(anchor, targets, self.centres[near], self.radii[near], self.margin)

    def keep_near(self, points: List[complex], slack: float) -> None:
        """List the obstacles within ``slack`` of the bounding box of ``points``."""
        xs = [p.real for p in points]
        ys = [p.imag for p in points]
        low = complex(min(xs), min(ys))
        high = complex(max(xs), max(ys))
        near = ((self.centres.real + self.radii + slack >= low.real)
                & (self.centres.real - self.radii - slack <= high.real)
                & (self.centres.imag + self.radii + slack >= low.imag)
                & (self.centres.imag - self.radii - slack <= high.imag))
        self.listed = list(zip(self.centres[near].tolist(), self.radii[near].tolist()))

    def clear(self, a: complex, b: complex) -> bool:
        """
        Whether ``b`` keeps the margin and ``a -> b`` passes the rectangle test.

        For the taut path's new vertices: a pass within :data:`~geometry.TIE` of a tie is
        refused, so that the array test of the contract passes them too.
        """
        margin = self.margin
        for centre, radius in self.listed:
            if abs(b - centre) - radius < margin:
                return False
        return segment_gap(a, b, self.listed, margin) > TIE


def _paper_next(points: ComplexArray, anchor: int, discs: _Discs) -> int:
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


def _farthest_next(points: ComplexArray, anchor: int, discs: _Discs) -> int:
    """Farthest point from the anchor whose shortcut is accepted."""
    if anchor + 2 >= len(points):
        return anchor + 1
    clear = discs.fan(points[anchor], points[anchor + 2:])
    visible = np.flatnonzero(clear)
    return anchor + 2 + int(visible[-1]) if len(visible) else anchor + 1


def _optimal_indices(points: ComplexArray, discs: _Discs, deadline: Optional[float]
                     ) -> List[int]:
    """
    Return the shortest subsequence of accepted shortcuts, by dynamic programming.

    ``cost[j]`` starts as the raw length up to ``j`` (provisional: consecutive points are
    accepted). Points are taken in path order, so ``cost[i]`` is final when ``i`` is; a
    shortcut ``i -> j`` is tested only when it could improve ``cost[j]``. A detour through
    collinear points has the same length as the direct shortcut up to rounding, so only an
    improvement beyond a relative :data:`TIE_TOLERANCE` replaces a parent set by an earlier
    point (which is the longer jump), while a provisional length is replaced by any shortcut
    that matches it.
    """
    n = len(points)
    steps = np.abs(np.diff(points))
    cost = np.concatenate([[0.0], np.cumsum(steps)])
    parent = np.arange(-1, n - 1)
    provisional = np.ones(n, dtype=bool)
    provisional[0] = False
    for i in range(n - 1):
        if i & 15 == 0:
            _check(deadline)
        rest = points[i + 1:]
        via = cost[i] + np.abs(rest - points[i])
        current = cost[i + 1:]
        slack = current * TIE_TOLERANCE + TIE_TOLERANCE
        better = via < current - slack
        better |= provisional[i + 1:] & (via <= current + slack)
        candidates = np.flatnonzero(better)
        if len(candidates) == 0:
            continue
        if candidates[0] == 0:             # the next point: checked while planning
            ok = discs.fan(points[i], rest[candidates[1:]])
            ok = np.concatenate([[True], ok])
        else:
            ok = discs.fan(points[i], rest[candidates])
        targets = candidates[ok] + i + 1
        cost[targets] = via[candidates[ok]]
        parent[targets] = i
        provisional[targets] = False
    indices = [n - 1]
    while indices[-1] != 0:
        indices.append(int(parent[indices[-1]]))
    return indices[::-1]


def shortcut_indices(path: FloatArray, obstacles: FloatArray, safety_margin: float,
                     mode: str = 'paper', deadline: Optional[float] = None) -> List[int]:
    """
    Return the indices of the raw points kept by a shortening pass (Section IV, Fig. 6).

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
    discs = _Discs(obstacles, safety_margin)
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


def _pull_taut(vertices: List[complex], discs: _Discs, deadline: Optional[float]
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
            if discs.clear(a, c):
                gained += before - abs(c - a)
                del v[k]
                continue
            target = _closest_on_segment(b, a, c)
            share = 1.0
            for _ in range(12):
                moved = b + (target - b) * share
                after = abs(moved - a) + abs(c - moved)
                if after < before and discs.clear(a, moved) and discs.clear(c, moved):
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
                if (discs.clear(first, second) and discs.clear(a, first)
                        and discs.clear(c, second)):
                    v[k:k + 1] = [first, second]
                    split = True
                    k += 2
                    continue
            k += 1
        if not split:
            break
    return v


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
    discs = _Discs(obstacles, safety_margin)
    taut = _pull_taut((kept[:, 0] + 1j * kept[:, 1]).tolist(), discs, deadline)
    out = np.array([[p.real, p.imag] for p in taut])
    out[0], out[-1] = path[0], path[-1]
    # The contract's own test has the last word (the pull avoids ties within TIE).
    if not segments_clear(out[:-1], out[1:], discs.obstacles, safety_margin).all():
        return kept
    return out
