"""
The reference for maps: reachability and path length by a grid search on the inflated map.

Independent of the planner: it shares no code with :mod:`apf_dwa_planner.core` beyond the
map type. A cell is *free* when its centre lies at least ``clearance`` from every occupied
cell's square (exact, by dilating the occupied cells with the set of offsets whose squares
come that close) and on the map, the map's edge counting as a wall (as in the planner's
model). Reachability is 8-connectivity of free cells between the start's and the goal's
cells; the length is that of Dijkstra's path over free cells with chamfer weights 5 and 7
(1 and 7/5 per orthogonal and diagonal move: at most 2 % off the Euclidean length), pulled
straight where the inflated grid allows and measured in m.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core.grid import OccupancyMap
import numpy as np
import numpy.typing as npt

BoolArray = npt.NDArray[np.bool_]

_MOVES = [(-1, -1, 7), (-1, 0, 5), (-1, 1, 7), (0, -1, 5), (0, 1, 5), (1, -1, 7), (1, 0, 5),
          (1, 1, 7)]


@dataclass(frozen=True)
class GridReference:
    """
    What the grid search found.

    Attributes
    ----------
    reachable : bool
        Whether a path keeping the clearance joins start and goal.
    length : float
        Length in m of the pulled grid path; ``inf`` when unreachable.
    path : ndarray, shape (K, 2)
        The pulled path in world coordinates (m), start first; empty when unreachable.
    reason : str
        ``'ok'``, ``'start_blocked'``, ``'goal_blocked'``, ``'off_map'`` or ``'unreachable'``.

    """

    reachable: bool
    length: float
    path: npt.NDArray[np.float64]
    reason: str


def inflated_free(grid: OccupancyMap, clearance: float) -> BoolArray:
    """
    Cells whose centres keep ``clearance`` from every occupied square and the map's edge.

    Parameters
    ----------
    grid : OccupancyMap
        The map.
    clearance : float
        Distance in m.

    Returns
    -------
    ndarray of bool, shape (rows, cols)

    """
    rows, cols = grid.shape
    reach = clearance / grid.resolution                       # in cells
    span = int(math.ceil(reach + 0.5))
    occupied = np.ones((rows + 2 * span, cols + 2 * span), dtype=bool)   # outside: a wall
    occupied[span:-span, span:-span] = grid.occupied
    blocked = np.zeros((rows, cols), dtype=bool)
    for dr in range(-span, span + 1):
        for dc in range(-span, span + 1):
            # Distance from a centre to the square of the cell (dr, dc) away, in cells.
            gap = math.hypot(max(abs(dr) - 0.5, 0.0), max(abs(dc) - 0.5, 0.0))
            if gap < reach:
                blocked |= occupied[span + dr:span + dr + rows, span + dc:span + dc + cols]
    return ~blocked


def _cell(grid: OccupancyMap, point: Sequence[float]) -> Optional[Tuple[int, int]]:
    m = grid.to_map(complex(point[0], point[1]))
    rows, cols = grid.shape
    col = int(math.floor(m.real / grid.resolution))
    row = int(math.floor(m.imag / grid.resolution))
    return (row, col) if 0 <= row < rows and 0 <= col < cols else None


def _dijkstra(free: BoolArray, source: Tuple[int, int], target: Tuple[int, int]
              ) -> npt.NDArray[np.int64]:
    """Chamfer 5-7 distances from ``source`` over ``free`` (Dial's buckets, vectorised)."""
    rows, cols = free.shape
    framed = np.zeros((rows + 2, cols + 2), dtype=bool)
    framed[1:-1, 1:-1] = free
    allowed = framed.reshape(-1)
    w = cols + 2
    moves = [(dr * w + dc, cost) for dr, dc, cost in _MOVES]
    dist = np.full(framed.size, np.iinfo(np.int64).max, dtype=np.int64)
    start = (source[0] + 1) * w + source[1] + 1
    goal = (target[0] + 1) * w + target[1] + 1
    dist[start] = 0
    buckets: Dict[int, npt.NDArray[np.int64]] = {0: np.array([start])}
    d = 0
    top = 0
    while d <= top:
        cells = buckets.pop(d, None)
        d += 1
        if cells is None:
            continue
        cells = np.unique(cells)
        cells = cells[dist[cells] == d - 1]                  # settled at this distance
        if dist[goal] <= d - 1:
            break
        for offset, cost in moves:
            ahead = cells + offset
            ok = allowed[ahead] & (dist[ahead] > d - 1 + cost)
            ahead = ahead[ok]
            if len(ahead):
                dist[ahead] = d - 1 + cost
                key = d - 1 + cost
                buckets[key] = np.concatenate([buckets[key], ahead]) if key in buckets \
                    else ahead
                top = max(top, key)
    return dist.reshape(rows + 2, cols + 2)[1:-1, 1:-1]


def _sees(free: BoolArray, a: Tuple[float, float], b: Tuple[float, float]) -> bool:
    """Whether the straight line between two cell centres (row, col) crosses free cells only."""
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    n = max(2, int(math.ceil(length * 4)) + 1)
    t = np.linspace(0.0, 1.0, n)
    r = np.rint(a[0] + (b[0] - a[0]) * t).astype(int)
    c = np.rint(a[1] + (b[1] - a[1]) * t).astype(int)
    return bool(free[r, c].all())


def shortest_on_map(grid: OccupancyMap, start: Sequence[float], goal: Sequence[float],
                    clearance: float) -> GridReference:
    """
    Reachability and path length between two points of a map (see the module docstring).

    Parameters
    ----------
    grid : OccupancyMap
        The map.
    start, goal : sequence of float
        World points in m.
    clearance : float
        The clearance a path must keep, in m (the planner's ``safety_margin``).

    Returns
    -------
    GridReference

    """
    empty = np.zeros((0, 2))
    a, b = _cell(grid, start), _cell(grid, goal)
    if a is None or b is None:
        return GridReference(False, math.inf, empty, 'off_map')
    free = inflated_free(grid, clearance)
    if not free[a]:
        return GridReference(False, math.inf, empty, 'start_blocked')
    if not free[b]:
        return GridReference(False, math.inf, empty, 'goal_blocked')
    dist = _dijkstra(free, a, b)
    if dist[b] == np.iinfo(np.int64).max:
        return GridReference(False, math.inf, empty, 'unreachable')
    cells: List[Tuple[int, int]] = [b]
    rows, cols = free.shape
    while cells[-1] != a:
        r, c = cells[-1]
        here = dist[r, c]
        for dr, dc, cost in _MOVES:
            rr, cc = r + dr, c + dc
            if 0 <= rr < rows and 0 <= cc < cols and dist[rr, cc] == here - cost:
                cells.append((rr, cc))
                break
        else:                                                  # pragma: no cover
            raise RuntimeError('broken Dijkstra tree')
    cells.reverse()
    pulled = [cells[0]]
    k = 0
    while k < len(cells) - 1:
        j = len(cells) - 1
        while j > k + 1 and not _sees(free, cells[k], cells[j]):
            j -= 1
        pulled.append(cells[j])
        k = j
    h = grid.resolution
    points = np.array([[grid.to_world(complex((c + 0.5) * h, (r + 0.5) * h)).real,
                        grid.to_world(complex((c + 0.5) * h, (r + 0.5) * h)).imag]
                       for r, c in pulled])
    points[0], points[-1] = start, goal
    length = float(np.sum(np.hypot(*np.diff(points, axis=0).T)))
    return GridReference(True, length, points, 'ok')


def square_clearance(grid: OccupancyMap, a: Sequence[float], b: Sequence[float],
                     cap: float = 1.0) -> float:
    """
    Exact distance in m from the segment a-b to the occupied squares and the map's edge.

    For checking plans, independently of the planner's model. Squares farther than ``cap``
    from the segment's bounding box are not looked at (the result is then at most ``cap``).
    For disjoint convex sets the nearest pair involves a vertex of one of them, so the
    distance to a square is the least of its corners' distances to the segment and the
    segment's ends' distances to the square, or 0 when the segment crosses it (Liang and
    Barsky's clipping).
    """
    h = grid.resolution
    rows, cols = grid.shape
    pa, pb = grid.to_map(complex(a[0], a[1])), grid.to_map(complex(b[0], b[1]))
    edge = min(pa.real, pa.imag, pb.real, pb.imag, cols * h - max(pa.real, pb.real),
               rows * h - max(pa.imag, pb.imag))
    c0 = max(int(math.floor((min(pa.real, pb.real) - cap) / h)), 0)
    c1 = min(int(math.ceil((max(pa.real, pb.real) + cap) / h)) + 1, cols)
    r0 = max(int(math.floor((min(pa.imag, pb.imag) - cap) / h)), 0)
    r1 = min(int(math.ceil((max(pa.imag, pb.imag) + cap) / h)) + 1, rows)
    rr, cc = np.nonzero(grid.occupied[r0:r1, c0:c1])
    if len(rr) == 0:
        return float(min(edge, cap))
    lo_x, lo_y = (cc + c0) * h, (rr + r0) * h
    hi_x, hi_y = lo_x + h, lo_y + h

    def to_box(p: complex) -> npt.NDArray[np.float64]:
        dx = np.maximum(np.maximum(lo_x - p.real, p.real - hi_x), 0.0)
        dy = np.maximum(np.maximum(lo_y - p.imag, p.imag - hi_y), 0.0)
        return np.hypot(dx, dy)

    best = np.minimum(to_box(pa), to_box(pb))
    d = pb - pa
    length2 = d.real * d.real + d.imag * d.imag
    for cx, cy in ((lo_x, lo_y), (lo_x, hi_y), (hi_x, lo_y), (hi_x, hi_y)):
        t = np.clip(((cx - pa.real) * d.real + (cy - pa.imag) * d.imag)
                    / max(length2, 1e-300), 0.0, 1.0)
        best = np.minimum(best, np.hypot(pa.real + t * d.real - cx,
                                         pa.imag + t * d.imag - cy))
    # Does the segment cross a square?  Clip the parameter range [0, 1] by the four slabs.
    t_in, t_out = np.zeros(len(rr)), np.ones(len(rr))
    for delta, start, low, high in ((d.real, pa.real, lo_x, hi_x),
                                    (d.imag, pa.imag, lo_y, hi_y)):
        if abs(delta) < 1e-300:
            outside = (start < low) | (start > high)
            t_out = np.where(outside, -1.0, t_out)
        else:
            t1, t2 = (low - start) / delta, (high - start) / delta
            t_in = np.maximum(t_in, np.minimum(t1, t2))
            t_out = np.minimum(t_out, np.maximum(t1, t2))
    best = np.where(t_in <= t_out, 0.0, best)
    return float(min(best.min(), edge, cap))
