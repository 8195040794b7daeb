"""
Breadth-first waves over the cells of a grid.

:class:`Flood` grows waves over free cells (8-connected, or octagonal), :func:`wavefront`
runs one to the end, :func:`connected` asks whether two cells are joined, :func:`sealed`
whether a cell's part stays off the grid's border, and :func:`cell_path` walks down the
waves. The cells are those of a :class:`~apf_dwa_planner.core.cells.Grid` (its flags), or
any boolean array.
"""

from __future__ import annotations

from typing import Callable, List, Optional, Tuple

from apf_dwa_planner.core.geometry import BoolArray
import numpy as np
import numpy.typing as npt

_NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]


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
        # Offsets as a column: a wave's cells are the frontier moved by each offset in turn,
        # one contiguous row of the frontier's length per offset (the cells' order does not
        # matter: a wave is the set of cells it enters).
        self._steps = _steps(framed)[:, None]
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

    def path(self, target: Tuple[int, int]) -> List[Tuple[int, int]]:
        """:func:`cell_path` of the flood's waves to ``target`` (the same cells, no copy)."""
        width = self.cols + 2
        return _cells(_walk_down(self._dist, width, int(_flat([target], self.cols)[0])),
                      width)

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
            ahead = ((straight if along else steps) + frontier).ravel()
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


def _walk_down(dist: npt.NDArray[np.integer], width: int, at: int) -> List[int]:
    """
    Flat cells from ``at`` down the waves of a framed grid to a source (``at`` first).

    ``dist`` holds the waves of a grid framed by a ring of ``-1``, flat (C-contiguous), rows
    of ``width``: a neighbour on the ring is never a wave lower, so no bounds are checked.
    The first neighbour (in the order of :data:`_NEIGHBOURS`) one wave lower is taken.
    """
    steps = [dr * width + dc for dr, dc in _NEIGHBOURS]
    wave = dist.data                            # a memoryview: its items are Python ints
    path = [at]
    here = wave[at]
    while here > 0:
        below = here - 1
        for step in steps:
            if wave[at + step] == below:
                at += step
                break
        here = wave[at]
        path.append(at)
    return path


def cell_path(dist: npt.NDArray[np.int32], target: Tuple[int, int]) -> List[Tuple[int, int]]:
    """Cells from a source to ``target`` down the wavefront distances (target last)."""
    framed = np.full((dist.shape[0] + 2, dist.shape[1] + 2), -1, dtype=np.int64)
    framed[1:-1, 1:-1] = dist
    start = int(_flat([target], dist.shape[1])[0])
    return _cells(_walk_down(framed.reshape(-1), framed.shape[1], start), framed.shape[1])


def _cells(flat: List[int], width: int) -> List[Tuple[int, int]]:
    """Rows and columns of the plain grid of a walk's framed flat cells, in reverse order."""
    return [(at // width - 1, at % width - 1) for at in reversed(flat)]
