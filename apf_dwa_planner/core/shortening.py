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
    at the first rejected shortcut ``L_{i,k+1}``; ``T_k`` becomes the next anchor. It works
    on the raw path as it is.
``'farthest'``
    From the anchor jump to the farthest point whose shortcut is accepted, even when some
    nearer shortcut is rejected. Both passes are greedy and neither is always the shorter.
``'optimal'``
    The shortest path through the graph of accepted shortcuts among the raw points: the best
    any subsequence can do, found by A* (exact; it tests only the shortcuts that could lie on
    a shortest route, so a long raw path costs little more than a short one).
``'taut'``
    Beyond the paper: the ``'farthest'`` path pulled tight like a string round the obstacles
    inflated by the margin (:mod:`~apf_dwa_planner.core.taut`: tangents and circumscribed
    arcs, built directly), so its vertices leave the raw points. It keeps the way round of
    the ``'farthest'`` path and is never longer than it; the contract's own test has the
    last word, and where the construction does not settle the ``'farthest'`` path is
    returned.

Before ``'farthest'`` and ``'taut'`` shorten, each escape's pocket is cut off
(:func:`drop_pockets`): the stretch of the raw path from a point before the local minimum to
a point of the escape is replaced by the clear link between them that saves the most. The
greedy ``farthest`` pass need not find that link; ``'optimal'`` finds it anyway (its graph
has every clear link between raw points, the pocket's included), and dropping points before
it could only make it longer, so it works on the raw path as it is. The raw path itself is
not changed: it stays what the walk did.
"""

from __future__ import annotations

import heapq
import time
from typing import Callable, List, Optional, Sequence, Tuple, Union

from apf_dwa_planner.core.config import SHORTENING_MODES
from apf_dwa_planner.core.field import as_field
from apf_dwa_planner.core.field import Box
from apf_dwa_planner.core.field import Field
from apf_dwa_planner.core.field import Shortcuts
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.geometry import in_bounds
from apf_dwa_planner.core.geometry import path_length
from apf_dwa_planner.core.taut import taut_path
import numpy as np
import numpy.typing as npt
from numpy.typing import ArrayLike

Obstacles = Union[Field, ArrayLike]
"""What the shortening tests against: a field, or circles (x, y, r) in m, shape (N, 3)."""

_FIRST_CHUNK = 32
_LARGEST_CHUNK = 256
TIE_TOLERANCE = 1e-12
"""Relative length difference below which two subsequences count as equally short."""

INDEX_MODES = tuple(m for m in SHORTENING_MODES if m != 'taut')
"""The modes whose vertices are raw points (:func:`shortcut_indices` accepts these)."""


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


def _farthest_next(points: ComplexArray, anchor: int, discs: Shortcuts,
                   deadline: Optional[float] = None) -> int:
    """
    Farthest point from the anchor whose shortcut is accepted.

    A tester with a ``farthest`` method (a map's,
    :meth:`~apf_dwa_planner.core.mapshortcuts.GridShortcuts.farthest`) gives the last
    accepted point of the rest of the path at once (the answer of its fan, with fewer
    tests); the others fan chunks from the end until one has an accepted shortcut.
    """
    farthest = getattr(discs, 'farthest', None)
    if farthest is not None:
        _check(deadline)
        last = farthest(points[anchor], points[anchor + 2:]) if anchor + 2 < len(points) else -1
        return anchor + 2 + last if last >= 0 else anchor + 1
    stop = len(points)
    while stop > anchor + 2:
        _check(deadline)
        start = max(anchor + 2, stop - _LARGEST_CHUNK)
        visible = np.flatnonzero(discs.fan(points[anchor], points[start:stop]))
        if len(visible):
            return start + int(visible[-1])
        stop = start
    return anchor + 1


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
                     mode: str = 'paper', deadline: Optional[float] = None,
                     tester: Optional[Shortcuts] = None) -> List[int]:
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
    tester : Shortcuts, optional
        Shortcut tests to use instead of the obstacles' own, giving the same answers another
        way (the navigation route's line of sight over its grid first).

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
    discs = tester if tester is not None else as_field(obstacles).shortcut_tester(safety_margin)
    if mode == 'optimal':
        return _optimal_indices(points, discs, deadline)
    indices = [0]
    while indices[-1] < n - 1:
        _check(deadline)
        indices.append(_paper_next(points, indices[-1], discs) if mode == 'paper'
                       else _farthest_next(points, indices[-1], discs, deadline))
    return indices


def _fans(discs: Shortcuts, anchors: ComplexArray, targets: ComplexArray,
          deadline: Optional[float]) -> npt.NDArray[np.bool_]:
    """
    Which shortcuts ``anchors[i] -> targets[k]`` pass the test, shape (A, K).

    A tester with a ``fans`` method (a map's,
    :meth:`~apf_dwa_planner.core.mapshortcuts.GridShortcuts.fans`) answers them all in one
    call, with the answers of its fans one anchor at a time; the circles' tester answers
    small fans in one test too (:meth:`~apf_dwa_planner.core.shortcuts.DiscShortcuts.
    fan_rows`, the same answers); the rest fan by anchor.
    """
    fans = getattr(discs, 'fans', None)
    if fans is not None:
        _check(deadline)
        return fans(anchors, targets)
    fan_rows = getattr(discs, 'fan_rows', None)
    if fan_rows is not None:
        _check(deadline)
        clear = fan_rows(anchors, targets)
        if clear is not None:
            return clear
    rows = []
    for anchor in anchors:
        _check(deadline)
        rows.append(discs.fan(anchor, targets))
    return np.array(rows, dtype=bool).reshape(len(anchors), len(targets))


def drop_pockets(points: ComplexArray, spans: Sequence[Tuple[int, int]], discs: Shortcuts,
                 deadline: Optional[float] = None) -> List[int]:
    """
    Return the raw points kept once every escape's pocket is cut off.

    For an escape that began at the local minimum ``s`` and handed back to APF at ``t``,
    the link ``T_i -> T_j`` from a point of the walk before the minimum (``i <= s``, after
    the previous escape) to a point of the escape (``s < j <= t``) that passes the
    rectangle test and saves the most length replaces the stretch between them: the raw
    path's visit to the pocket where APF got stuck. The points before the minimum are tried
    at doubling distances back from it (``s - 1, s - 2, s - 4, ...`` and the first point
    after the previous escape), all against every point of the escape at once (in one
    test on a map, :func:`_fans`); escapes are cut from the last to the first.

    Parameters
    ----------
    points : ndarray of complex, shape (N,)
        The raw path in m.
    spans : sequence of (int, int)
        ``(start_index, end_index)`` of every escape (:class:`~apf_dwa_planner.core.
        result.Escape`), in order.
    discs : Shortcuts
        The obstacles' shortcut tester.
    deadline : float, optional
        As for :func:`shorten_path`.

    Returns
    -------
    list of int
        Increasing indices of the points kept, the first and the last among them.

    """
    n = len(points)
    keep = np.ones(n, dtype=bool)
    arc = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(points)))])
    ends = [0] + [min(max(t, 0), n - 1) for _, t in spans]
    for (s, t), begin in reversed(list(zip(spans, ends))):
        _check(deadline)
        s, t = min(max(s, 0), n - 1), min(max(t, 0), n - 1)
        if t <= s + 1 or s <= begin:
            continue
        backs, back = [], 1
        while back < s - begin:
            backs.append(back)
            back *= 2
        anchors = np.array([s - b for b in backs] + [begin])
        targets = points[s + 1:t + 1]
        saving = (arc[s + 1:t + 1] - arc[anchors, None]
                  - np.abs(targets - points[anchors, None]))
        first_pair = getattr(discs, 'first_pair', None)
        best = (_best_pair(first_pair, points[anchors], targets, saving)
                if first_pair is not None else None)
        if best is None:
            clear = _fans(discs, points[anchors], targets, deadline)
            saving = np.where(clear, saving, -np.inf)
            # The largest saving, the first anchor and then the first target among equals:
            # the choice of trying the anchors in turn and keeping a strictly larger saving.
            best = int(np.argmax(saving))
            if not saving.flat[best] > 0.0:
                best = -1
        if best >= 0:
            row, j = divmod(best, len(targets))
            keep[int(anchors[row]) + 1:s + 1 + j] = False
    return np.flatnonzero(keep).tolist()


def _best_pair(first_pair: Callable[[ComplexArray, ComplexArray], Optional[int]],
               anchors: ComplexArray, targets: ComplexArray, saving: FloatArray
               ) -> Optional[int]:
    """
    Flat index of the link ``anchors[i] -> targets[k]`` that :func:`drop_pockets` cuts.

    The link of the largest positive ``saving`` (shape (A, K)) among those that pass, the
    first in flat order among equals, or -1 where none passes: the savings are known
    before the tests, so the links are handed over in that order and the first that
    passes is the answer (``first_pair``, which tests fewer). ``None`` where the tester
    cannot test single links.
    """
    flat = saving.reshape(-1)
    order = np.flatnonzero(flat > 0.0)
    order = order[np.argsort(-flat[order], kind='stable')]    # equal savings in flat order
    rows, cols = np.divmod(order, len(targets))
    first = first_pair(anchors[rows], targets[cols])
    if first is None:
        return None
    return int(order[first]) if first >= 0 else -1


def shorten_path(path: FloatArray, obstacles: Obstacles, safety_margin: float,
                 mode: str = 'paper', deadline: Optional[float] = None,
                 spans: Sequence[Tuple[int, int]] = (),
                 bounds: Optional[Box] = None) -> FloatArray:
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
    spans : sequence of (int, int)
        The escapes' ``(start_index, end_index)``: ``'farthest'`` and ``'taut'`` first cut
        their pockets off (:func:`drop_pockets`).
    bounds : tuple of float, optional
        ``world_bounds`` ``(xmin, ymin, xmax, ymax)``: the taut path's vertices stay inside.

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
    if len(path) <= 2:
        return path.copy()
    if mode == 'paper':
        return path[shortcut_indices(path, obstacles, safety_margin, mode, deadline)]
    field = as_field(obstacles)
    discs = field.shortcut_tester(safety_margin)
    points = path[:, 0] + 1j * path[:, 1]
    kept = path[drop_pockets(points, spans, discs, deadline)] \
        if spans and mode != 'optimal' else path
    seed = kept[shortcut_indices(kept, field, safety_margin,
                                 'farthest' if mode == 'taut' else mode, deadline, discs)]
    if mode != 'taut' or len(seed) <= 2:
        return seed
    _check(deadline)
    vertices = (seed[:, 0] + 1j * seed[:, 1]).tolist()
    discs.keep_near(vertices, safety_margin)
    taut = taut_path(vertices, discs.listed, safety_margin, lambda: _check(deadline),
                     discs.chains)
    _check(deadline)
    if taut is None:
        return seed
    out = np.array([[p.real, p.imag] for p in taut])
    out[0], out[-1] = path[0], path[-1]
    # The contract's own test has the last word.
    inside = bounds is None or bool(in_bounds(out, bounds).all())
    good = (inside and path_length(out) <= path_length(seed)
            and bool((field.global_clearance(out[1:-1], safety_margin) >= safety_margin).all())
            and discs.verify(out))
    _check(deadline)
    return out if good else seed
