"""
The exact distance from every cell of a grid to the nearest occupied cell, and that cell.

:func:`nearest_occupied` serves :class:`~apf_dwa_planner.core.grid.PreparedMap`. The
transform is scipy's exact Euclidean feature transform
(:func:`scipy.ndimage.distance_transform_edt` with ``return_indices``: Maurer's linear-time
algorithm, in C), run on strips of the grid and checked:

* **Strips.** The grid is cut into strips of :data:`STRIP_ROWS` rows; each is transformed
  with :data:`HALO_ROWS` rows above and below it (its *window*). On a window of a few
  hundred rows scipy's working set stays in the processor's cache, and it takes much less
  time a cell than on a whole 4,000 x 4,000 grid, so the overlap costs less than it saves
  (``make bench-prep PREP_BASE=<revision>`` compares the whole preparation with an older
  one). Each window is handed to scipy transposed (a view, no copy), so that its passes run
  along the rows as they lie in memory, which is faster again. Up to :data:`WORKERS`
  threads transform windows at once (scipy and numpy release the GIL while they work).
* **Exact, checked.** A window holds every occupied cell of its own rows. An occupied cell
  outside it lies beyond the first or the last row of the window, at least ``g`` rows from
  a cell of the strip (``g``: the rows from the cell to the first row outside, on each side
  where the window was cut short of the grid's edge). Where the distance found in the window
  is at most ``g``, no cell outside is nearer, and the cell found is a nearest occupied cell
  of the whole grid. Runs of rows that fail this check are transformed again in windows
  reaching as far as the largest distance found in them (which is at least the true
  distance, so the true nearest cell lies inside), or, if those windows together would be
  as large as the grid, taken from one transform of the whole grid. Every result is exact;
  the strips only make it faster.

An occupied cell is its own nearest cell, at distance 0.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import math
import os
from typing import Callable, List, Optional, Tuple

from apf_dwa_planner.core.geometry import BoolArray
import numpy as np
import numpy.typing as npt
from scipy import ndimage

STRIP_ROWS = 512
"""Rows of the grid each window of the transform answers for."""

HALO_ROWS = 64
"""Rows transformed above and below a strip: a distance up to ``HALO_ROWS + 1`` cells
passes the check at once."""

WORKERS = 2
"""Most threads transforming windows at once (fewer on a machine with fewer cores)."""

_EXACT_FLOAT32 = 1 << 24
"""Integers below this are exact in float32."""

Arrays = Tuple[npt.NDArray[np.float32], npt.NDArray[np.integer], npt.NDArray[np.integer]]
Runs = List[Tuple[int, int]]


class Cancelled(Exception):
    """Raised by :func:`nearest_occupied` before a window once ``cancelled()`` is true."""


def nearest_occupied(occupied: BoolArray, resolution: float,
                     index_dtype: npt.DTypeLike = np.int32,
                     cancelled: Optional[Callable[[], bool]] = None) -> Arrays:
    """
    Distance from every cell centre to the nearest occupied cell centre, and that cell.

    Parameters
    ----------
    occupied : ndarray of bool, shape (rows, cols)
        The grid; it must have an occupied cell (a framed map has its ring).
    resolution : float
        Cell side in m; the distances are scaled by it.
    index_dtype : numpy dtype
        Integer type of the returned indices (it must hold ``max(rows, cols) - 1``).
    cancelled : callable, optional
        Asked before each window; once it returns True the work stops with
        :class:`Cancelled`.

    Returns
    -------
    distance : ndarray of float32, shape (rows, cols)
        ``resolution`` times the exact distance in cells, in float32: the square root of the
        exact integer square (itself exact in float32 below ``2**24``) rounded once, times
        ``float32(resolution)`` rounded once, so within ``3 * 2**-24`` of the exact value
        relative to it. 0 on occupied cells.
    rows, cols : ndarray of ``index_dtype``, shape (rows, cols)
        Row and column of a nearest occupied cell (the cell itself when occupied); of
        several equally near, any one.

    Raises
    ------
    ValueError
        For a grid that is not 2-D or has no occupied cell.
    Cancelled
        See ``cancelled``.

    """
    grid = np.asarray(occupied, dtype=bool)
    if grid.ndim != 2 or not grid.any():
        raise ValueError('the grid must be 2-D and have an occupied cell')
    out = _Output(~grid, resolution, index_dtype, cancelled)
    total = grid.shape[0]
    strips = [(a, min(total, a + STRIP_ROWS)) for a in range(0, total, STRIP_ROWS)]
    cores = len(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else os.cpu_count()
    workers = max(1, min(WORKERS, cores or 1, len(strips)))
    if workers == 1:
        for a, b in strips:
            out.strip(a, b)
    else:
        with ThreadPoolExecutor(workers, thread_name_prefix='distance') as pool:
            for done in [pool.submit(out.strip, a, b) for a, b in strips]:
                done.result()
    runs = _runs(np.flatnonzero(out.failed))
    # A run needs a window as deep as the largest distance found in it.
    halos = [int(math.ceil(math.sqrt(int(out.worst[a:b].max())))) for a, b in runs]
    if sum(b - a + 2 * halo for (a, b), halo in zip(runs, halos)) >= total:
        whole = out.window(0, total)
        for a, b in runs:
            out.store(a, b, 0, whole)
    else:
        for (a, b), halo in zip(runs, halos):
            lo = max(0, a - halo)
            out.store(a, b, lo, out.window(lo, min(total, b + halo)))
    return out.distance, out.rows, out.cols


def _runs(rows: npt.NDArray[np.intp]) -> Runs:
    """Return sorted row indices as runs ``(first, last + 1)`` of consecutive rows."""
    if len(rows) == 0:
        return []
    breaks = np.flatnonzero(np.diff(rows) > 1)
    firsts = np.concatenate([rows[:1], rows[breaks + 1]])
    lasts = np.concatenate([rows[breaks], rows[-1:]])
    return [(int(first), int(last) + 1) for first, last in zip(firsts, lasts)]


class _Output:
    """The arrays :func:`nearest_occupied` fills, and the work on one window."""

    def __init__(self, free: BoolArray, resolution: float, index_dtype: npt.DTypeLike,
                 cancelled: Optional[Callable[[], bool]]) -> None:
        self.free = free
        self.cancelled = cancelled
        rows, cols = free.shape
        self.distance = np.empty(free.shape, dtype=np.float32)
        self.rows = np.empty(free.shape, dtype=index_dtype)
        self.cols = np.empty(free.shape, dtype=index_dtype)
        self.beyond = rows * rows + cols * cols
        """More than any squared distance in cells within the grid."""
        self.worst = np.zeros(rows, dtype=np.int64)
        """Largest squared distance found in each row."""
        self.failed = np.zeros(rows, dtype=bool)
        """Rows with a distance that failed the check."""
        # Squares below 2**31 are worked out in int32, in place; larger ones in int64.
        self.work = np.int32 if self.beyond < 1 << 31 else np.int64
        self.column = np.arange(cols, dtype=self.work)
        self.scale = np.float32(resolution)

    def window(self, lo: int, hi: int) -> npt.NDArray[np.int32]:
        """
        Feature transform of the rows ``lo:hi``, in the window's coordinates.

        Returns
        -------
        ndarray of int32, shape (2, hi - lo, cols)
            ``[0]``: column, ``[1]``: row counted from ``lo`` of a nearest occupied cell of
            the window, for each of its cells.

        """
        if self.cancelled is not None and self.cancelled():
            raise Cancelled()
        found = np.empty((2, hi - lo, self.free.shape[1]), dtype=np.int32)
        # Transposed, scipy's first index is the column and its second the row.
        ndimage.distance_transform_edt(self.free[lo:hi].T, return_distances=False,
                                       return_indices=True, indices=found.transpose(0, 2, 1))
        return found

    def strip(self, a: int, b: int) -> None:
        """Transform the rows ``a:b`` in their window and check them (see the module)."""
        total = self.free.shape[0]
        lo, hi = max(0, a - HALO_ROWS), min(total, b + HALO_ROWS)
        if self.free[lo:hi].all():                 # nothing to find here (never on a map)
            self.worst[a:b] = self.beyond
            self.failed[a:b] = True
            return
        self.store(a, b, lo, self.window(lo, hi))
        here = np.arange(a, b, dtype=np.int64)
        gap = np.full(b - a, self.beyond, dtype=np.int64)
        if lo > 0:
            gap = np.minimum(gap, (here - lo + 1) ** 2)
        if hi < total:
            gap = np.minimum(gap, (hi - here) ** 2)
        self.failed[a:b] = self.worst[a:b] > gap

    def store(self, a: int, b: int, lo: int, found: npt.NDArray[np.int32]) -> None:
        """Write the rows ``a:b`` from the window ``found`` (of :meth:`window`) at ``lo``."""
        row, col = found[1, a - lo:b - lo], found[0, a - lo:b - lo]
        self.rows[a:b] = row
        self.rows[a:b] += lo
        self.cols[a:b] = col
        # The squared distance, in place in ``found`` where int32 holds it.
        square = row.astype(self.work, copy=False)
        square -= np.arange(a - lo, b - lo, dtype=self.work)[:, None]
        square *= square
        across = col.astype(self.work, copy=False)
        across -= self.column
        across *= across
        square += across
        self.worst[a:b] = square.max(axis=1)
        distance = self.distance[a:b]
        if int(self.worst[a:b].max()) < _EXACT_FLOAT32:
            np.sqrt(square, out=distance, dtype=np.float32)
        else:                                   # pragma: no cover (4,096 cells from a wall)
            distance[...] = np.sqrt(square, dtype=np.float64)
        distance *= self.scale
