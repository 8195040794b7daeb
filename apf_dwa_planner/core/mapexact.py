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
