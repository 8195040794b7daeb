"""
Exact answers on a map for many points and segments at once: clearances, rectangle tests.

The map's obstacles are the discs of its boundary cells (:mod:`~apf_dwa_planner.core.grid`).
Bounds from the distance transform settle most questions
(:meth:`~apf_dwa_planner.core.gridfield.GridField.clearance_bounds`); what they leave open is
settled here against the discs that can matter, for all the open points or segments of a
call in a few array operations (no loop over them):

* :func:`exact_clearance`: the distance from each point to the nearest disc, known to lie
  below an upper bound ``U`` (the distance to one disc): the discs within ``U`` of a point
  have their centres in a window of cells round the point's cell, taken from a list of cell
  offsets sorted by distance.
* :func:`segments_exact`: the rectangle test (eqs. 7-14) of each segment against the discs
  near its weak samples (those whose bound leaves the margin open), the discs of a box of
  cells round every few consecutive weak samples.

Both compute every distance with the same arithmetic as the tests of one segment
(:func:`~apf_dwa_planner.core.geometry.fan_clear`) and the point-by-point minimum, over a set
of discs that contains every disc that can decide the answer: the answers are the same bits.
"""

from __future__ import annotations

import math
from typing import Dict, Optional, Tuple

from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.geometry import fold_distance
from apf_dwa_planner.core.geometry import rectangle_frames
import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.intp]

CHUNK = 8
"""Consecutive weak samples of a segment that share one box of cells in :func:`segments_exact`."""

COARSE = 16
"""Segments in a call from which the coarse first pass of :class:`MapSegments` pays."""

SPARSE = 16384
"""Samples in a coarse pass from which its sparse look (:data:`STRIDE`) pays."""

STRIDE = 8
"""Stride of the coarse pass's sparse look, before it looks at every sample."""

FIRST_GROUP = 8
"""Open segments in the first fine test of :meth:`MapSegments.first_clear` (then doubling)."""

_OFFSETS: Dict[int, Tuple[FloatArray, IntArray, IntArray]] = {}


def offsets(radius: float) -> Tuple[FloatArray, IntArray, IntArray]:
    """
    Cell offsets ``(dr, dc)`` within at least ``radius`` cells, sorted by their length.

    Parameters
    ----------
    radius : float
        Largest length needed, in cells.

    Returns
    -------
    length : ndarray, shape (K,)
        ``hypot(dr, dc)``, increasing (the order of equal lengths is fixed).
    dr, dc : ndarray of int, shape (K,)
        Row and column offsets.

    """
    size = max(8, 1 << max(0, math.ceil(radius) - 1).bit_length())     # a power of two
    found = _OFFSETS.get(size)
    if found is None:
        span = np.arange(-size, size + 1)
        dr, dc = (a.ravel() for a in np.meshgrid(span, span, indexing='ij'))
        length = np.hypot(dr, dc)
        order = np.argsort(length, kind='stable')
        found = (length[order], dr[order].astype(np.intp), dc[order].astype(np.intp))
        _OFFSETS[size] = found
    return found


def _groups(owner: IntArray, count: int) -> Tuple[IntArray, IntArray]:
    """Start and size of each owner's run in ``owner`` (sorted, values in ``range(count)``)."""
    sizes = np.bincount(owner, minlength=count)
    return np.cumsum(sizes) - sizes, sizes


def _ranges(sizes: IntArray) -> Tuple[IntArray, IntArray]:
    """For runs of ``sizes``: the run of every element and its place in the run."""
    owner = np.repeat(np.arange(len(sizes)), sizes)
    place = np.arange(len(owner)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
    return owner, place


def _centres(rows: IntArray, cols: IntArray, h: float, to_world: complex, origin: complex
             ) -> ComplexArray:
    """World centres of framed cells: cell (r, c) has ((c - 0.5) h, (r - 0.5) h) on the map."""
    m = (cols - 0.5) * h + 1j * ((rows - 0.5) * h)
    return m * to_world + origin


def exact_clearance(points: ComplexArray, rows: IntArray, cols: IntArray, upper: FloatArray,
                    boundary: BoolArray, h: float, disc_radius: float, to_world: complex,
                    origin: complex) -> FloatArray:
    """
    Distance from each point to the nearest boundary disc, or ``upper`` if that is less.

    Parameters
    ----------
    points : ndarray of complex, shape (K,)
        World points in m.
    rows, cols : ndarray of int, shape (K,)
        Framed cell of each point.
    upper : ndarray, shape (K,)
        An upper bound of each answer in m (the distance to one occupied cell's disc).
    boundary : ndarray of bool, shape (R, C)
        The framed map's boundary cells.
    h, disc_radius : float
        Cell side and disc radius in m.
    to_world, origin : complex
        The map frame's rotation and origin.

    Returns
    -------
    ndarray, shape (K,)
        ``min(upper, min_d |p - c_d| - disc_radius)`` over every boundary disc ``d``.

    """
    out = upper.astype(np.float64)
    if len(points) == 0:
        return out
    # A disc closer than upper has its centre within upper + disc_radius of the point, and
    # the point lies within h / sqrt(2) of its cell's centre.
    reach = (np.maximum(upper, 0.0) + disc_radius) / h + math.sqrt(0.5)
    length, dr, dc = offsets(float(reach.max()))
    sizes = np.searchsorted(length, reach, 'right')
    owner, place = _ranges(sizes)
    r = rows[owner] + dr[place]
    c = cols[owner] + dc[place]
    n_rows, n_cols = boundary.shape
    inside = (r >= 0) & (r < n_rows) & (c >= 0) & (c < n_cols)
    hit = np.flatnonzero(inside)
    hit = hit[boundary[r[hit], c[hit]]]
    if len(hit) == 0:
        return out
    owner = owner[hit]
    gap = np.abs(points[owner] - _centres(r[hit], c[hit], h, to_world, origin))
    first, count = _groups(owner, len(points))
    some = count > 0
    nearest = np.minimum.reduceat(gap, first[some])
    out[some] = np.minimum(out[some], nearest - disc_radius)
    return out


def boundary_cells(boundary: BoolArray, h: float, to_world: complex, origin: complex
                   ) -> Tuple[IntArray, ComplexArray]:
    """
    Find the cells of ``boundary`` and their world centres.

    A prepared map finds them once (:class:`~apf_dwa_planner.core.grid.PreparedMap`), in its
    own frame, for every plan's exact tests.

    Returns
    -------
    cells : ndarray of int, shape (B,)
        ``np.flatnonzero(boundary)``, increasing.
    centres : ndarray of complex, shape (B,)
        Their centres in m, computed as :func:`_centres` does (the same bits).

    """
    cells = np.flatnonzero(boundary)
    rows, cols = np.divmod(cells, boundary.shape[1])
    return cells, _centres(rows, cols, h, to_world, origin)


def segments_exact(starts: ComplexArray, ends: ComplexArray, segment: IntArray,
                   cells: IntArray, reach: float, boundary: BoolArray, h: float,
                   disc_radius: float, margin: float, to_world: complex, origin: complex,
                   table: Optional[Tuple[IntArray, ComplexArray]] = None) -> BoolArray:
    """
    Run the rectangle test of segments against the boundary discs near their weak samples.

    Parameters
    ----------
    starts, ends : ndarray of complex, shape (S,)
        The segments in m.
    segment : ndarray of int, shape (W,)
        Segment of every weak sample, non-decreasing, the samples of a segment in order.
    cells : ndarray of int, shape (2, W)
        Framed cell of every weak sample: columns, then rows.
    reach : float
        Distance in cells from a weak sample's cell within which a disc's centre must lie
        to fail the test near it.
    boundary : ndarray of bool, shape (R, C)
        The framed map's boundary cells.
    h, disc_radius, margin : float
        Cell side, disc radius and the rectangle's half-width in m.
    to_world, origin : complex
        The map frame's rotation and origin.
    table : (ndarray of int, ndarray of complex), optional
        :func:`boundary_cells` of ``boundary`` in this frame, found here when omitted.

    Returns
    -------
    ndarray of bool, shape (S,)
        ``True`` where every disc near a weak sample passes the test (``d >= r``).

    """
    clear = np.ones(len(starts), dtype=bool)
    if len(segment) == 0:
        return clear
    flat, centres = boundary_cells(boundary, h, to_world, origin) if table is None else table
    # Boxes: every CHUNK consecutive weak samples of a segment, grown by the reach.
    first, _ = _groups(segment, len(starts))
    box = np.flatnonzero((np.arange(len(segment)) - first[segment]) % CHUNK == 0)
    n_rows, n_cols = boundary.shape
    grow = int(math.ceil(reach))
    lo = np.minimum.reduceat(cells, box, axis=1)
    lo -= grow
    np.maximum(lo, 0, out=lo)
    hi = np.maximum.reduceat(cells, box, axis=1)
    hi += grow
    np.minimum(hi, ((n_cols - 1,), (n_rows - 1,)), out=hi)
    # The boundary cells of a box, row by row: the run of ``flat`` (sorted) between the
    # row's first and last cell in the box, the same cells in the same order as a scan of
    # the box would find.
    owner, down = _ranges(hi[1] - lo[1] + 1)
    line = lo[1][owner]
    line += down
    line *= n_cols
    begin = np.searchsorted(flat, line + lo[0][owner])
    sizes = np.searchsorted(flat, line + hi[0][owner], 'right') - begin
    which, place = _ranges(sizes)
    if len(which) == 0:
        return clear
    seg = segment[box][owner[which]]
    mid, rotation, half_length = rectangle_frames(starts, ends)
    local = (centres[begin[which] + place] - mid[seg]) * rotation[seg]
    fails = fold_distance(local, half_length[seg], margin) < disc_radius
    clear[seg[fails]] = False
    return clear


class MapSegments:
    """
    The rectangle test of many segments against a map's discs, settled by its distance field.

    Samples along each segment are judged by the distance transform ``D`` at their framed
    cell (cells of side ``h``; the clearance is 1-Lipschitz along a segment): first, for a
    call of at least :data:`COARSE` segments, on samples ``margin`` apart by ``D`` alone (a
    point of the cell keeps at least ``D - h / sqrt(2)`` less the disc radius, and one of
    the cell comes closer than ``D + h / sqrt(2)`` less it); then, for the segments left
    open, on samples a cell apart by the point's own bounds (``D`` less its distance from
    the cell's centre, and its distance to the nearest occupied centre). A segment is clear
    when every sample keeps the margin plus half the spacing, blocked when one comes closer
    than the margin to a disc (a point off the map is in occupied space). What is still
    open is tested exactly (:func:`segments_exact`) against the discs near its weak samples.

    Parameters
    ----------
    distance : ndarray of float32, shape (R, C)
        The framed map's distance transform (m, between centres).
    nearest_row, nearest_col : ndarray of int, shape (R, C)
        The framed cell of a nearest occupied centre of each cell.
    boundary : ndarray of bool, shape (R, C)
        The framed map's boundary cells.
    h, disc_radius, rounding : float
        Cell side, disc radius and the rounding bound of ``distance``, in m.
    origin, to_map, to_world : complex
        The map frame's origin and rotations.
    table : (ndarray of int, ndarray of complex), optional
        :func:`boundary_cells` of ``boundary`` in this frame (a prepared map's); found
        here when omitted.

    """

    def __init__(self, distance: npt.NDArray[np.float32], nearest_row: npt.NDArray[np.integer],
                 nearest_col: npt.NDArray[np.integer], boundary: BoolArray, h: float,
                 disc_radius: float, rounding: float, origin: complex, to_map: complex,
                 to_world: complex, table: Optional[Tuple[IntArray, ComplexArray]] = None
                 ) -> None:
        self.rows, self.cols = distance.shape
        self.distance = distance.reshape(-1)
        self.nearest_row = nearest_row.reshape(-1)
        self.nearest_col = nearest_col.reshape(-1)
        self.boundary = boundary
        self.h, self.disc_radius, self.rounding = h, disc_radius, rounding
        self.origin, self.to_map, self.to_world = origin, to_map, to_world
        self.table = table if table is not None else boundary_cells(boundary, h, to_world,
                                                                    origin)
        self._top = np.array([[self.cols - 0.5], [self.rows - 0.5]])   # frame's far side
        self._edge = np.array([self.cols - 1.0, self.rows - 1.0])      # map's far side

    def _samples(self, a: ComplexArray, d: ComplexArray, counts: IntArray, stride: int = 1,
                 keep: bool = True) -> Tuple[FloatArray, IntArray, IntArray, bool]:
        """
        Sample segments ``a + t d`` (framed cell units) at samples ``0, stride, ...``.

        Sample ``j`` of a segment of ``counts`` samples is at ``t = j / max(counts - 1, 1)``,
        computed as ``a + d t`` whatever the stride.

        Returns
        -------
        uv : ndarray, shape (2, N)
            The samples (column coordinates, then row coordinates); moved onto the frame
            unless ``keep``.
        first : ndarray of int, shape (S,)
            The index of each segment's first sample.
        cell : ndarray of int, shape (2, N)
            Every sample's framed cell (column, row), that of the point moved onto the frame.
        within : bool
            Whether every sample lies in the map's rectangle, by its segment's end points
            (``False`` unless ``keep``).

        """
        n = counts if stride == 1 else (counts - 1) // stride + 1
        first = n.cumsum()
        first -= n
        # The samples span their segments' end points (rounding is monotone, so a + d t
        # lies between a and a + d for 0 <= t <= 1): inside the map's rectangle when both
        # end points of every segment are (then no clip moves a sample: see clear).
        ends = (a + d).view(np.float64).reshape(-1, 2)
        ours = a.view(np.float64).reshape(-1, 2)
        within = bool(min(ours.min(), ends.min()) >= 1.0) and bool(
            (np.maximum(ours.max(axis=0), ends.max(axis=0)) <= self._edge).all())
        # j / max(counts - 1, 1) in float64, exactly as from integers (all below 2**53).
        share = np.arange(float(first[-1] + n[-1]))
        share -= first.repeat(n)
        if stride > 1:
            share *= stride
        share /= np.maximum(counts - 1, 1).repeat(n)
        # Both coordinates at once, as two rows (a complex array is its (real, imag) pairs
        # in memory: their transpose), each with the same operations as alone:
        # a.real + d.real * t. Rows keep every operation on contiguous runs of samples.
        uv = d.view(np.float64).reshape(-1, 2).T.repeat(n, axis=1)
        uv *= share
        uv += ours.T.repeat(n, axis=1)
        if within:
            return uv, first, uv.astype(np.intp), keep
        if not keep:
            np.maximum(uv, 0.0, out=uv)
            return uv, first, np.minimum(uv, self._top, out=uv).astype(np.intp), False
        return uv, first, np.minimum(np.maximum(uv, 0.0), self._top).astype(np.intp), False

    def _flat(self, cell: IntArray) -> IntArray:
        """Return the flat indices of framed cells (column, row), shape (2, N)."""
        flat = cell[1] * self.cols
        flat += cell[0]
        return flat

    def _lowest(self, a: ComplexArray, d: ComplexArray, counts: IntArray, bar: float
                ) -> npt.NDArray[np.float32]:
        """
        Return the lowest ``D`` at each segment's samples, or one below ``bar`` if any.

        On a call of at least :data:`SPARSE` samples every :data:`STRIDE` th sample is looked
        at first: a segment with one below ``bar`` has its lowest below it too, and the
        look at every sample skips it.
        """
        if int(counts.sum()) < SPARSE:
            _, first, cell, _ = self._samples(a, d, counts, keep=False)
            return np.minimum.reduceat(self.distance[self._flat(cell)], first)
        _, first, cell, _ = self._samples(a, d, counts, STRIDE, keep=False)
        low = np.minimum.reduceat(self.distance[self._flat(cell)], first)
        alive = np.flatnonzero(low >= bar)
        if len(alive):
            _, first, cell, _ = self._samples(a[alive], d[alive], counts[alive], keep=False)
            low[alive] = np.minimum.reduceat(self.distance[self._flat(cell)], first)
        return low

    def clear(self, starts: ComplexArray, ends: ComplexArray, margin: float) -> BoolArray:
        """
        Run the rectangle test of every segment ``starts[k] -> ends[k]`` (m) with ``margin``.

        Returns
        -------
        ndarray of bool, shape (S,)
            ``True`` where the segment passes against every disc of the map.

        """
        if len(starts) == 0:
            return np.zeros(0, dtype=bool)
        a, d = self._frame(starts, ends)
        if not (margin > self.h and len(starts) >= COARSE):
            return self._fine(starts, ends, a, d, margin)
        clear, open_ = self._coarse(a, d, margin)
        if len(open_):
            clear[open_] = self._fine(starts[open_], ends[open_], a[open_], d[open_], margin)
        return clear

    def first_clear(self, starts: ComplexArray, ends: ComplexArray, margin: float) -> int:
        """
        Return the first ``k`` where :meth:`clear` passes segment ``k``, or -1 where none.

        Each segment's answer is its own whichever segments share the call, so the answer
        is that of :meth:`clear`; it tests less: after the coarse pass only the open
        segments before the first one that it finds clear are tested finely (a later one
        cannot be the first), in order, in groups of doubling size until one passes.
        """
        count = len(starts)
        if count == 0:
            return -1
        a, d = self._frame(starts, ends)
        if not (margin > self.h and count >= COARSE):
            passed = np.flatnonzero(self._fine(starts, ends, a, d, margin))
            return int(passed[0]) if len(passed) else -1
        clear, open_ = self._coarse(a, d, margin)
        passed = np.flatnonzero(clear)
        first = int(passed[0]) if len(passed) else -1
        if first >= 0:
            open_ = open_[:int(np.searchsorted(open_, first))]
        done, size = 0, FIRST_GROUP
        while done < len(open_):
            group = open_[done:done + size]
            fine = np.flatnonzero(self._fine(starts[group], ends[group], a[group], d[group],
                                             margin))
            if len(fine):
                return int(group[fine[0]])
            done += size
            size *= 2
        return first

    def _frame(self, starts: ComplexArray, ends: ComplexArray
               ) -> Tuple[ComplexArray, ComplexArray]:
        """Return the start ``a`` and the step ``d`` of every segment in framed cell units."""
        h = self.h
        # Framed cell units: framed cell (row, col) spans [col, col + 1) x [row, row + 1).
        return (starts - self.origin) * (self.to_map / h) + (1 + 1j), \
            (ends - starts) * (self.to_map / h)

    def _coarse(self, a: ComplexArray, d: ComplexArray, margin: float
                ) -> Tuple[BoolArray, IntArray]:
        """
        Run the coarse pass of :meth:`clear` (for ``margin > h``): samples ``margin`` apart.

        Returns
        -------
        clear : ndarray of bool, shape (S,)
            The segments that it finds clear.
        open_ : ndarray of int
            The segments that it leaves open (neither clear nor blocked), increasing.

        """
        h, r = self.h, self.disc_radius
        half = h * math.sqrt(0.5)
        bar = margin + r - half
        low = self._lowest(a, d, np.ceil(np.abs(d) / (margin / h)).astype(np.intp) + 1, bar)
        clear = low >= margin + 0.5 * margin + half + r + self.rounding
        return clear, np.flatnonzero(~clear & (low >= bar))

    def _fine(self, starts: ComplexArray, ends: ComplexArray, a: ComplexArray, d: ComplexArray,
              margin: float) -> BoolArray:
        """
        Run the test of :meth:`clear` on samples a cell apart, then near weak ones.

        A segment's own constant subtracted from its samples and a scaling by ``h > 0`` are
        monotone under rounding: where only a segment's lowest sample counts, they are
        applied to that lowest (or once to every sample and kept for both uses), the same
        bits as applied sample by sample.
        """
        h, r = self.h, self.disc_radius
        length = np.abs(d)
        counts = np.ceil(length).astype(np.intp)
        counts += 1                                               # a cell apart at most
        uv, first, cell, within = self._samples(a, d, counts)
        flat = self._flat(cell)
        part = uv - cell
        part -= 0.5
        lower = self.distance[flat] - h * np.hypot(part[0], part[1])
        lower -= r
        lower -= self.rounding
        # The distance to the nearest occupied centre, in cells (times h less r: the upper).
        near = np.hypot(uv[0] - self.nearest_col[flat] - 0.5,
                        uv[1] - self.nearest_row[flat] - 0.5)
        if not within:
            # Off the map (its rectangle, framed cells 1 to C - 2) is occupied.
            off = (uv < 1.0).any(axis=0) | (uv > self._edge[:, None]).any(axis=0)
            lower[off] = near[off] = -math.inf
        gaps = h * length / np.maximum(counts - 1, 1)
        lower -= (0.5 * gaps).repeat(counts)                      # less half the spacing
        clear = np.minimum.reduceat(lower, first) >= margin                   # sure
        keep = ~(clear | (h * np.minimum.reduceat(near, first) - r < margin))   # nor blocked
        open_ = np.flatnonzero(keep)
        if len(open_) == 0:
            return clear
        weak = np.flatnonzero(lower < margin)
        owner = first.searchsorted(weak, 'right') - 1
        mine = keep[owner]
        weak = weak[mine]
        segment = (keep.cumsum() - 1)[owner[mine]]
        reach = (margin + 0.5 * h + r) / h + math.sqrt(0.5)
        clear[open_] = segments_exact(starts[open_], ends[open_], segment, cell[:, weak], reach,
                                      self.boundary, h, r, margin, self.to_world, self.origin,
                                      self.table)
        return clear
