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
from typing import Dict, Tuple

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
    """World centres of framed cells, as :meth:`GridField.discs_in_box` computes them."""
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


def segments_exact(starts: ComplexArray, ends: ComplexArray, segment: IntArray,
                   rows: IntArray, cols: IntArray, reach: float, boundary: BoolArray,
                   h: float, disc_radius: float, margin: float, to_world: complex,
                   origin: complex) -> BoolArray:
    """
    Run the rectangle test of segments against the boundary discs near their weak samples.

    Parameters
    ----------
    starts, ends : ndarray of complex, shape (S,)
        The segments in m.
    segment : ndarray of int, shape (W,)
        Segment of every weak sample, non-decreasing, the samples of a segment in order.
    rows, cols : ndarray of int, shape (W,)
        Framed cell of every weak sample.
    reach : float
        Distance in cells from a weak sample's cell within which a disc's centre must lie
        to fail the test near it.
    boundary : ndarray of bool, shape (R, C)
        The framed map's boundary cells.
    h, disc_radius, margin : float
        Cell side, disc radius and the rectangle's half-width in m.
    to_world, origin : complex
        The map frame's rotation and origin.

    Returns
    -------
    ndarray of bool, shape (S,)
        ``True`` where every disc near a weak sample passes the test (``d >= r``).

    """
    clear = np.ones(len(starts), dtype=bool)
    if len(segment) == 0:
        return clear
    # Boxes: every CHUNK consecutive weak samples of a segment, grown by the reach.
    first, count = _groups(segment, len(starts))
    _, place = _ranges(count)
    box = np.flatnonzero(place % CHUNK == 0)
    lo_r = np.minimum.reduceat(rows, box)
    hi_r = np.maximum.reduceat(rows, box)
    lo_c = np.minimum.reduceat(cols, box)
    hi_c = np.maximum.reduceat(cols, box)
    n_rows, n_cols = boundary.shape
    grow = int(math.ceil(reach))
    lo_r, lo_c = np.maximum(lo_r - grow, 0), np.maximum(lo_c - grow, 0)
    hi_r, hi_c = np.minimum(hi_r + grow, n_rows - 1), np.minimum(hi_c + grow, n_cols - 1)
    height, width = hi_r - lo_r + 1, hi_c - lo_c + 1
    owner, place = _ranges(height * width)
    across = width[owner]
    down = place // across
    r = lo_r[owner] + down
    c = lo_c[owner] + (place - down * across)
    hit = np.flatnonzero(boundary[r, c])
    if len(hit) == 0:
        return clear
    seg = segment[box][owner[hit]]
    mid, rotation, half_length = rectangle_frames(starts, ends)
    local = (_centres(r[hit], c[hit], h, to_world, origin) - mid[seg]) * rotation[seg]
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

    """

    def __init__(self, distance: npt.NDArray[np.float32], nearest_row: npt.NDArray[np.integer],
                 nearest_col: npt.NDArray[np.integer], boundary: BoolArray, h: float,
                 disc_radius: float, rounding: float, origin: complex, to_map: complex,
                 to_world: complex) -> None:
        self.rows, self.cols = distance.shape
        self.distance = distance.reshape(-1)
        self.nearest_row = nearest_row.reshape(-1)
        self.nearest_col = nearest_col.reshape(-1)
        self.boundary = boundary
        self.h, self.disc_radius, self.rounding = h, disc_radius, rounding
        self.origin, self.to_map, self.to_world = origin, to_map, to_world

    def _samples(self, a: ComplexArray, d: ComplexArray, step: float
                 ) -> Tuple[FloatArray, FloatArray, IntArray, IntArray, IntArray, IntArray]:
        """
        Sample segments ``a + t d`` (framed cell units) at most ``step`` cells apart.

        Returns their coordinates, the index of each segment's first sample, the samples
        per segment and every sample's flat framed cell.
        """
        counts = np.ceil(np.abs(d) / step).astype(np.intp) + 1
        first = np.cumsum(counts) - counts
        owner = np.repeat(np.arange(len(a)), counts)
        share = (np.arange(len(owner)) - first[owner]) / np.maximum(counts - 1, 1)[owner]
        u = a.real[owner] + d.real[owner] * share
        v = a.imag[owner] + d.imag[owner] * share
        cell = (np.clip(v, 0.0, self.rows - 0.5).astype(np.intp) * self.cols
                + np.clip(u, 0.0, self.cols - 0.5).astype(np.intp))
        return u, v, first, counts, owner, cell

    def clear(self, starts: ComplexArray, ends: ComplexArray, margin: float) -> BoolArray:
        """
        Run the rectangle test of every segment ``starts[k] -> ends[k]`` (m) with ``margin``.

        Returns
        -------
        ndarray of bool, shape (S,)
            ``True`` where the segment passes against every disc of the map.

        """
        h, r = self.h, self.disc_radius
        # Framed cell units: framed cell (row, col) spans [col, col + 1) x [row, row + 1).
        a = (starts - self.origin) * (self.to_map / h) + (1 + 1j)
        d = (ends - starts) * (self.to_map / h)
        clear = np.zeros(len(starts), dtype=bool)
        open_ = np.arange(len(starts))
        if len(starts) == 0:
            return clear
        if margin > h and len(starts) >= COARSE:
            _, _, first, _, _, cell = self._samples(a, d, margin / h)
            low = np.minimum.reduceat(self.distance[cell], first)
            half = h * math.sqrt(0.5)
            clear = low >= margin + 0.5 * margin + half + r + self.rounding
            open_ = np.flatnonzero(~clear & (low >= margin + r - half))
            if len(open_) == 0:
                return clear
        a, d = a[open_], d[open_]
        u, v, first, counts, owner, cell = self._samples(a, d, 1.0)
        col, row = cell % self.cols, cell // self.cols
        lower = (self.distance[cell] - h * np.hypot(u - col - 0.5, v - row - 0.5) - r
                 - self.rounding)
        upper = h * np.hypot(u - self.nearest_col[cell] - 0.5,
                             v - self.nearest_row[cell] - 0.5) - r
        ends_u = np.concatenate([a.real, (a + d).real])
        ends_v = np.concatenate([a.imag, (a + d).imag])
        if not (ends_u.min() >= 1.0 and ends_u.max() <= self.cols - 1.0
                and ends_v.min() >= 1.0 and ends_v.max() <= self.rows - 1.0):
            # Off the map (its rectangle, framed cells 1 to C - 2) is occupied.
            off = (u < 1.0) | (u > self.cols - 1.0) | (v < 1.0) | (v > self.rows - 1.0)
            lower[off] = upper[off] = -math.inf
        gaps = h * np.abs(d) / np.maximum(counts - 1, 1)
        sure = np.minimum.reduceat(lower, first) - 0.5 * gaps >= margin
        blocked = np.minimum.reduceat(upper, first) < margin
        clear[open_[sure]] = True
        keep = ~(sure | blocked)
        if not keep.any():
            return clear
        weak = np.flatnonzero((lower - 0.5 * gaps[owner] < margin) & keep[owner])
        segment = (np.cumsum(keep) - 1)[owner[weak]]
        reach = (margin + 0.5 * h + r) / h + math.sqrt(0.5)
        open_ = open_[keep]
        clear[open_] = segments_exact(starts[open_], ends[open_], segment, row[weak], col[weak],
                                      reach, self.boundary, h, r, margin, self.to_world,
                                      self.origin)
        return clear
