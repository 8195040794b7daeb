"""
Grids of cells over the obstacles, and breadth-first waves over their cells.

:class:`Grid` lays cells of one size over a box and flags every centre by its clearance:
*optimistic* where a path that keeps the margin may pass (the centre's clearance at least
``safety_margin - cell / sqrt(2)``), *conservative* where every point of the cell keeps the
margin (at least ``safety_margin + cell / sqrt(2)``). :class:`Flood` grows waves over free
cells (8-connected, or octagonal), :func:`connected` asks whether two cells are joined and
:func:`cell_path` walks down the waves. The grid check behind every "no path" verdict
(:mod:`~apf_dwa_planner.core.fallback`) and the navigation function of the escape on a map
(:mod:`~apf_dwa_planner.core.navigation`) are built from them.
"""

from __future__ import annotations

from bisect import bisect_left
import math
from typing import Callable, cast, Dict, List, Optional, Tuple

from apf_dwa_planner.core.field import Box
from apf_dwa_planner.core.field import Field
from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import FloatArray
import numpy as np
import numpy.typing as npt

MAX_CELLS = 1_000_000
"""Largest number of grid cells; a larger world gets coarser cells."""

BAND_CELLS = 40_000
"""Cells whose clearance is computed at once, between two looks at the clock."""

ClearanceFn = Callable[[FloatArray, FloatArray, float], Tuple[FloatArray, FloatArray]]
"""``f(xs, ys, cap)``: lower and upper bounds of the clearance in m at the grid points (xs
along columns, ys along rows), shape (len(ys), len(xs)), values above ``cap`` possibly
reported as ``cap`` (:meth:`~apf_dwa_planner.core.field.Field.grid_clearance`)."""

_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


FIRM = 1e-5
"""Clearance in m beyond the margin that every point of a *firm* cell keeps."""

SIGHT_MEMO = 50_000
"""Answers of :meth:`Grid.sight` a grid keeps (all are forgotten when it holds more)."""


def coarsened(box: Box, cell: float) -> float:
    """Return the cell side in m that a :class:`Grid` over ``box`` takes for ``cell``."""
    width, height = box[2] - box[0], box[3] - box[1]
    return max(cell, math.sqrt(max(width, cell) * max(height, cell) / MAX_CELLS))


class Grid:
    """
    Cell centres over a box, with the clearance of every centre.

    Every centre is flagged *optimistic* (a path that keeps the margin may pass it),
    *conservative* (every point of its cell keeps the margin) and *firm* (every point of its
    cell keeps the margin by :data:`FIRM` more, so that a segment over firm cells passes the
    rectangle test with a micrometre to spare: :meth:`sight`).

    Parameters
    ----------
    box : tuple of float
        ``(xmin, ymin, xmax, ymax)`` in m.
    cell : float
        Wanted cell side in m (coarsened to keep at most :data:`MAX_CELLS`).
    clearance : callable
        See :data:`ClearanceFn`.
    margin : float
        Safety margin in m.
    deadline : callable, optional
        Called between bands of :data:`BAND_CELLS` cells; raises to stop.

    """

    def __init__(self, box: Tuple[float, float, float, float], cell: float,
                 clearance: ClearanceFn, margin: float,
                 deadline: Optional[Callable[[], None]] = None) -> None:
        xmin, ymin, xmax, ymax = box
        width, height = xmax - xmin, ymax - ymin
        cell = coarsened(box, cell)
        # Centres spread evenly over the box, the outer ones on its border, at most ``cell``
        # apart.
        self.cols = int(math.ceil(width / cell)) + 1
        self.rows = int(math.ceil(height / cell)) + 1
        self.xs = np.linspace(xmin, xmax, self.cols)
        self.ys = np.linspace(ymin, ymax, self.rows)
        self._xl: List[float] = self.xs.tolist()  # the same centres as Python floats
        self._yl: List[float] = self.ys.tolist()
        self.cell = max(width / max(self.cols - 1, 1), height / max(self.rows - 1, 1), 1e-12)
        reach = self.cell * math.sqrt(0.5)
        self.optimistic: BoolArray = np.zeros((self.rows, self.cols), dtype=bool)
        self.conservative: BoolArray = np.zeros((self.rows, self.cols), dtype=bool)
        self.firm: BoolArray = np.zeros((self.rows, self.cols), dtype=bool)
        self._flags: Optional[bytes] = None
        self._sights: Dict[Tuple[complex, complex], int] = {}
        # The lattice as Python floats (the same values; numpy scalars are slower to add).
        self._x0, self._y0 = self._xl[0], self._yl[0]
        self._dx = float((xmax - xmin) / (self.cols - 1)) if self.cols > 1 else 1.0
        self._dy = float((ymax - ymin) / (self.rows - 1)) if self.rows > 1 else 1.0
        band = max(1, BAND_CELLS // self.cols)
        for r0 in range(0, self.rows, band):
            if deadline is not None:
                deadline()
            lower, upper = clearance(self.xs, self.ys[r0:r0 + band], margin + 2.0 * reach)
            self.optimistic[r0:r0 + band] = upper >= margin - reach
            self.conservative[r0:r0 + band] = lower >= margin + reach
            self.firm[r0:r0 + band] = lower >= margin + reach + FIRM

    def index(self, p: complex) -> Tuple[int, int]:
        """Row and column of the centre closest to ``p`` (the lower of two as close)."""
        return _closest(self._yl, p.imag), _closest(self._xl, p.real)

    def centre(self, row: int, col: int) -> complex:
        """Return the centre of a cell as ``x + 1j * y``."""
        return complex(self._xl[col], self._yl[row])

    def indices(self, points: npt.NDArray[np.complex128]
                ) -> Tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
        """Rows and columns of the centres closest to many points (clipped to the grid)."""
        def nearest(values: FloatArray, axis: FloatArray) -> npt.NDArray[np.intp]:
            if len(axis) == 1:
                return np.zeros(len(values), dtype=np.intp)
            spacing = (axis[-1] - axis[0]) / (len(axis) - 1)
            return np.clip(np.rint((values - axis[0]) / spacing), 0,
                           len(axis) - 1).astype(np.intp)
        return nearest(points.imag, self.ys), nearest(points.real, self.xs)

    def sight(self, a: complex, b: complex) -> int:
        """
        Line of sight over the cells: whether ``a -> b`` keeps the margin, as far as they tell.

        The cells of a centre are the rectangles of the lattice round it (every point of
        one lies within ``cell / sqrt(2)`` of its centre); the segment's cells are visited
        in order, crossing one line of the lattice at a time (a crossing through a corner of
        four cells goes straight to the diagonal one: the other two share only that point
        with the segment). A point outside the grid lies in no cell. The answers are
        remembered by the grid (up to :data:`SIGHT_MEMO` of them): they depend on its flags
        alone, which do not change once it is built, and the route's pull and fans ask some
        segments again, as do later plans on a prepared map.

        Parameters
        ----------
        a, b : complex
            The segment's ends in m.

        Returns
        -------
        int
            ``1`` when every cell on the way is firm: every point of the segment keeps the
            grid's margin by :data:`FIRM` more. ``-1`` when one is not optimistic (or the
            segment leaves the grid): a point of it comes closer than the margin to an
            obstacle, so it fails the rectangle test if its ends keep the margin. ``0``
            when the cells cannot tell.

        """
        key = (a, b)
        known = self._sights.get(key)
        if known is None:
            if len(self._sights) >= SIGHT_MEMO:
                self._sights.clear()
            known = self._sights[key] = self._walk(a, b)
        return known

    def _walk(self, a: complex, b: complex) -> int:
        """Return :meth:`sight` by visiting the cells of ``a -> b`` (see there)."""
        flags = self._flags
        if flags is None:
            # 2: firm, 1: optimistic only, 0: neither (a firm cell is optimistic), in rows of
            # cols + 2 with a frame of 0 round the grid: a walk that leaves the grid moves
            # one row or column at a time, so it meets the frame first and stops there.
            framed = np.zeros((self.rows + 2, self.cols + 2), dtype=np.uint8)
            framed[1:-1, 1:-1] = self.firm.astype(np.uint8) + self.optimistic
            flags = self._flags = framed.tobytes()
        cols, rows, width = self.cols, self.rows, self.cols + 2
        x0, y0, dx, dy = self._x0, self._y0, self._dx, self._dy
        u0, v0 = (a.real - x0) / dx, (a.imag - y0) / dy
        u1, v1 = (b.real - x0) / dx, (b.imag - y0) / dy
        col, row = math.floor(u0 + 0.5), math.floor(v0 + 0.5)
        last_col, last_row = math.floor(u1 + 0.5), math.floor(v1 + 0.5)
        if not (0 <= col < cols and 0 <= row < rows and 0 <= last_col < cols
                and 0 <= last_row < rows):
            return -1
        at = (row + 1) * width + col + 1           # the cell's index in the framed rows
        worst = min(flags[at], flags[(last_row + 1) * width + last_col + 1])
        if worst == 0:
            return -1
        du, dv = u1 - u0, v1 - v0
        step_c, step_r = (1 if du > 0 else -1), (1 if dv > 0 else -1)
        jump_r = width * step_r                    # a row's step in the framed rows
        # Parameter along the segment of the next line between columns (rows), and between
        # consecutive ones.
        next_c = (col + 0.5 * step_c - u0) / du if du else math.inf
        next_r = (row + 0.5 * step_r - v0) / dv if dv else math.inf
        gap_c = abs(1.0 / du) if du else math.inf
        gap_r = abs(1.0 / dv) if dv else math.inf
        remaining = abs(last_col - col) + abs(last_row - row)
        while remaining > 0:
            if next_c < next_r:
                at += step_c
                next_c += gap_c
                remaining -= 1
            elif next_r < next_c:
                at += jump_r
                next_r += gap_r
                remaining -= 1
            else:
                at += step_c + jump_r
                next_c += gap_c
                next_r += gap_r
                remaining -= 2
            flag = flags[at]                       # 0 on the frame: off the grid
            if flag < worst:
                if flag == 0:
                    return -1
                worst = flag
        return 1 if worst == 2 else 0


def _closest(axis: List[float], value: float) -> int:
    """Index of the entry of an increasing ``axis`` closest to ``value`` (the lower of two)."""
    last = len(axis) - 1
    if last == 0:
        return 0
    # The first entry not below the value, as numpy's searchsorted finds it (NaN after all).
    k = min(max(bisect_left(axis, value) if value == value else last, 1), last)
    return k - 1 if abs(axis[k - 1] - value) <= abs(axis[k] - value) else k


def memo_grid(field: Field, box: Box, cell: float, margin: float,
              deadline: Optional[Callable[[], None]] = None) -> Grid:
    """
    Return the :class:`Grid` of ``field`` over ``box``, built once per prepared map.

    A grid depends on its box, cell and margin and on the obstacles alone, so the grids of
    a map without circles besides are kept in its store (:meth:`Field.memo`) and later
    plans on the map take them from there; the others are built for the plan.

    Parameters
    ----------
    field : Field
        The obstacles.
    box, cell, margin, deadline
        As for :class:`Grid`.

    Returns
    -------
    Grid

    """
    store = field.memo()
    key = ('grid', tuple(box), cell, margin)
    if store is not None:
        found = store.get(key)
        if found is not None:
            return cast(Grid, found)
    grid = Grid(box, cell, field.grid_clearance, margin, deadline)
    if store is not None:
        store.put(key, grid)
    return grid


def _steps(free: BoolArray) -> npt.NDArray[np.intp]:
    """Flat-index offsets of the 8 neighbours in a grid framed by one blocked cell."""
    cols = free.shape[1]
    return np.array([dr * cols + dc for dr, dc in _NEIGHBOURS], dtype=np.intp)


def _framed(free: BoolArray) -> BoolArray:
    """``free`` with a frame of blocked cells, so that neighbour offsets never wrap."""
    out = np.zeros((free.shape[0] + 2, free.shape[1] + 2), dtype=bool)
    out[1:-1, 1:-1] = free
    return out


def _flat(cells: List[Tuple[int, int]], cols: int) -> npt.NDArray[np.intp]:
    """Flat indices in the framed grid of (row, col) cells of the plain one."""
    return np.array([(r + 1) * (cols + 2) + (c + 1) for r, c in cells], dtype=np.intp)


def _distinct(cells: npt.NDArray[np.intp], stamp: npt.NDArray[np.intp],
              order: Optional[npt.NDArray[np.intp]] = None) -> npt.NDArray[np.intp]:
    """
    Return ``cells`` without repeats, in linear time (no sort).

    ``stamp`` is scratch space of the grid's size: every occurrence writes its position
    into its cell's entry, one of the writes to each entry stays, and the one occurrence
    that finds its own position there is kept (whichever write stayed). ``order``, when
    given, is ``arange(n)`` for an ``n`` of at least ``len(cells)`` (the positions, kept
    from one call to the next).
    """
    if order is None or len(order) < len(cells):
        order = np.arange(len(cells))
    order = order[:len(cells)]
    stamp[cells] = order
    return cells[stamp[cells] == order]


def _box(cells: npt.NDArray[np.intp], cols: int) -> Tuple[int, int, int, int]:
    """Rows and columns ``(top, bottom, left, right)`` of the box round flat ``cells``."""
    rows, columns = np.divmod(cells, cols)
    return int(rows.min()), int(rows.max()), int(columns.min()), int(columns.max())


def _apart(cells: npt.NDArray[np.intp], cols: int, box: Tuple[int, int, int, int]) -> int:
    """
    Chessboard distance in cells from flat ``cells`` (not empty) to a box (:func:`_box`).

    That is the fewest king's moves from one of the cells into the box; 0 when one is in it.
    """
    top, bottom, left, right = box
    rows, columns = np.divmod(cells, cols)
    down = np.maximum(rows - bottom, top - rows)
    across = np.maximum(columns - right, left - columns)
    return max(0, int(np.maximum(down, across).min()))


class Flood:
    """
    Breadth-first waves over ``free`` cells from ``sources``, grown on demand.

    The flood keeps its frontier as cell indices, so its work grows with the cells it
    reaches, not with the grid, and it can be grown further later. With ``octagonal`` every
    second wave moves along the rows and columns only: the wave count then follows the
    octagonal metric, 0.87 to 1 times the Euclidean distance in cells (a diagonal of k cells
    takes 4k/3 waves), instead of the chessboard metric of plain 8-connected waves (0.71 to
    1 times).

    Parameters
    ----------
    free : ndarray of bool, shape (R, C)
        Cells that may be entered.
    sources : list of (int, int)
        Start cells (entered whether free or not), wave 0.
    octagonal : bool
        Alternate 8- and 4-connected waves (the first wave is 8-connected).

    """

    def __init__(self, free: BoolArray, sources: List[Tuple[int, int]],
                 octagonal: bool = False) -> None:
        self.rows, self.cols = free.shape
        framed = _framed(free)
        self._steps = _steps(framed)
        self._straight = self._steps[[1, 3, 4, 6]] if octagonal else self._steps
        self._octagonal = octagonal
        self._open = framed.reshape(-1)             # free and not reached yet
        self._dist = np.full(framed.size, -1, dtype=np.int32)
        self._stamp = np.zeros(framed.size, dtype=np.intp)
        self._order = np.arange(8 * 1024)           # positions for _distinct
        self._frontier = np.unique(_flat(sources, self.cols))
        self._dist[self._frontier] = 0
        self._open[self._frontier] = False
        self.wave = 0

    @property
    def waves(self) -> npt.NDArray[np.int32]:
        """Waves at every cell, shape (R, C); -1 where not reached (yet)."""
        return self._dist.reshape(self.rows + 2, self.cols + 2)[1:-1, 1:-1]

    @property
    def exhausted(self) -> bool:
        """Whether every cell that the sources can reach has been reached."""
        return len(self._frontier) == 0

    def flat(self, rows: npt.NDArray[np.intp], cols: npt.NDArray[np.intp]
             ) -> npt.NDArray[np.int32]:
        """Waves at cells given by rows and columns (-1 where not reached)."""
        return self._dist[(rows + 1) * (self.cols + 2) + cols + 1]

    def grow(self, targets: Optional[List[Tuple[int, int]]] = None,
             until: Optional[int] = None,
             deadline: Optional[Callable[[], None]] = None) -> None:
        """
        Grow until a target is reached, wave ``until`` is done, or nothing is left.

        ``deadline`` is called every 16 waves and raises to stop.

        Two shortcuts keep a wave's numpy calls few; neither changes a wave:

        * A wave moves the frontier by one row and one column at most, so no target is
          reached before as many waves as the frontier's chessboard distance to the targets'
          bounding box (:func:`_apart`): the targets are looked up only then.
        * A 4-connected wave reaches few cells twice (about one in eight on maps, against
          three in five for an 8-connected one), so its frontier keeps its repeats: the next
          wave's cells are the same, and that 8-connected wave drops them
          (:func:`_distinct`).
        """
        goal = _flat(targets, self.cols) if targets else None
        box = _box(goal, self.cols + 2) if goal is not None else None
        dist, unseen, stamp = self._dist, self._open, self._stamp
        steps, straight, octagonal = self._steps, self._straight, self._octagonal
        frontier, wave = self._frontier, self.wave
        look = wave                             # the wave after which targets are looked up
        while len(frontier):
            if goal is not None and box is not None and wave >= look:
                if (dist[goal] >= 0).any():
                    break
                look = wave + max(1, _apart(frontier, self.cols + 2, box))
            if until is not None and wave >= until:
                break
            wave = self.wave = wave + 1
            if deadline is not None and wave % 16 == 0:
                deadline()
            along = octagonal and wave % 2 == 0
            ahead = (frontier[:, None] + (straight if along else steps)).ravel()
            frontier = ahead[unseen[ahead]]
            if not along:
                if len(frontier) > len(self._order):
                    self._order = np.arange(2 * len(frontier))
                frontier = _distinct(frontier, stamp, self._order)
            unseen[frontier] = False
            dist[frontier] = wave
            self._frontier = frontier


def wavefront(free: BoolArray, sources: List[Tuple[int, int]],
              targets: Optional[List[Tuple[int, int]]] = None,
              deadline: Optional[Callable[[], None]] = None,
              octagonal: bool = False) -> npt.NDArray[np.int32]:
    """
    Breadth-first waves from ``sources`` over ``free`` cells (a whole :class:`Flood`).

    Parameters
    ----------
    free : ndarray of bool, shape (R, C)
        Cells that may be entered.
    sources : list of (int, int)
        Start cells (entered whether free or not).
    targets : list of (int, int), optional
        Stop as soon as one of these cells is reached.
    deadline : callable, optional
        Called every few waves; raises to stop the search.
    octagonal : bool
        See :class:`Flood`.

    Returns
    -------
    ndarray of int32, shape (R, C)
        Waves from the nearest source; -1 where not reached.

    """
    flood = Flood(free, sources, octagonal)
    flood.grow(targets, deadline=deadline)
    return flood.waves


def connected(free: BoolArray, a: Tuple[int, int], b: Tuple[int, int],
              deadline: Optional[Callable[[], None]] = None) -> bool:
    """
    Whether cells ``a`` and ``b`` are joined by 8-connected ``free`` cells.

    Both are flooded a wave at a time, each from its own side, until the floods meet or one
    of them has nowhere left to go: a goal in a closed room is settled as soon as the room
    is full, however large the rest of the map.

    Parameters
    ----------
    free : ndarray of bool, shape (R, C)
        Cells that may be entered.
    a, b : (int, int)
        The two cells (entered whether free or not).
    deadline : callable, optional
        Called every few waves; raises to stop the search.

    Returns
    -------
    bool

    """
    rows, cols = free.shape
    grid = _framed(free).reshape(-1)
    steps = _steps(_framed(free))
    side = np.zeros(grid.size, dtype=np.int8)             # 1: reached from a, 2: from b
    stamp = np.zeros(grid.size, dtype=np.intp)
    fronts = [np.unique(_flat([a], cols)), np.unique(_flat([b], cols))]
    side[fronts[0]] = 1
    if side[fronts[1][0]] == 1:
        return True
    side[fronts[1]] = 2
    wave = 0
    while len(fronts[0]) and len(fronts[1]):
        wave += 1
        if deadline is not None and wave % 16 == 0:
            deadline()
        k = 0 if len(fronts[0]) <= len(fronts[1]) else 1   # grow the smaller flood
        mine, other = k + 1, 2 - k
        ahead = (fronts[k][:, None] + steps[None, :]).reshape(-1)
        ahead = ahead[grid[ahead]]
        if (side[ahead] == other).any():
            return True
        fronts[k] = _distinct(ahead[side[ahead] == 0], stamp)
        side[fronts[k]] = mine
    return False


def sealed(free: BoolArray, cell: Tuple[int, int],
           deadline: Optional[Callable[[], None]] = None) -> bool:
    """
    Whether the 8-connected ``free`` cells joined to ``cell`` stay off the grid's border.

    Then every chain of free cells from ``cell`` stays inside the grid: a larger grid over
    the same cells could join ``cell`` to nothing more.

    Parameters
    ----------
    free : ndarray of bool, shape (R, C)
        Cells that may be entered.
    cell : (int, int)
        The cell (entered whether free or not).
    deadline : callable, optional
        Called every few waves; raises to stop.

    Returns
    -------
    bool

    """
    flood = Flood(free, [cell])
    flood.grow(deadline=deadline)
    waves = flood.waves
    return not ((waves[0] >= 0).any() or (waves[-1] >= 0).any()
                or (waves[:, 0] >= 0).any() or (waves[:, -1] >= 0).any())


def cell_path(dist: npt.NDArray[np.int32], target: Tuple[int, int]) -> List[Tuple[int, int]]:
    """Cells from a source to ``target`` down the wavefront distances (target last)."""
    rows, cols = dist.shape
    wave = dist.item                            # a Python int: cheaper than a numpy scalar
    path = [target]
    row, col = target
    while wave(row, col) > 0:
        below = wave(row, col) - 1
        for dr, dc in _NEIGHBOURS:
            r, c = row + dr, col + dc
            if 0 <= r < rows and 0 <= c < cols and wave(r, c) == below:
                row, col = r, c
                break
        path.append((row, col))
    return path[::-1]
