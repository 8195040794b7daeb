"""
The inflated discs of the taut pull (:mod:`~apf_dwa_planner.core.taut`) and their distances.

:class:`DiscIndex` answers which discs cut a polyline and how deep; the distances from
centres to the pieces of a polyline are measured here for it and for the seed's sides.
:class:`DiscList` is a list of discs that holds them as arrays too (:func:`disc_arrays`).
Points and centres are complex numbers ``x + 1j * y`` in m.
"""

from __future__ import annotations

import bisect
import math
from typing import List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

Box = Tuple[complex, float, float, float, float, float]
"""A disc and its box: (centre, radius, x - r, x + r, y - r, y + r) in m."""


class DiscList(List[Tuple[complex, float]]):
    """
    A list of discs (centres and radii in m) that holds the same numbers as arrays too.

    ``centres`` (complex) and ``radii`` are the list's values in its order, the same bits,
    so that the taut pull takes the thousands of a map's discs without reading the list
    back a tuple at a time (:func:`disc_arrays`). Made whole and not changed after.
    """

    def __init__(self, discs: List[Tuple[complex, float]],
                 centres: npt.NDArray[np.complex128], radii: npt.NDArray[np.float64]) -> None:
        super().__init__(discs)
        self.centres = centres
        self.radii = radii


def disc_arrays(discs: Sequence[Tuple[complex, float]]
                ) -> Tuple[npt.NDArray[np.complex128], npt.NDArray[np.float64]]:
    """Return the centres and radii of discs as arrays: a :class:`DiscList`'s own, else read."""
    if isinstance(discs, DiscList):
        return discs.centres, discs.radii
    return (np.array([c for c, _ in discs], dtype=np.complex128),
            np.array([r for _, r in discs], dtype=np.float64))


class DiscIndex:
    """
    The inflated discs in buckets of a square grid, for the discs near a polyline.

    The buckets are squares of side twice the largest radius. The discs are sorted by
    bucket, buckets by column and then by row (discs by index within a bucket), so the discs
    of a box of buckets are one slice of that order per column of buckets, found by
    bisection.

    Parameters
    ----------
    centres : ndarray of complex, shape (D,)
        Centres in m.
    radii : ndarray, shape (D,)
        Inflated radii in m.

    """

    SMALL = 64
    """Up to this many discs every question looks at all of them."""

    PLAIN = 16
    """Up to this many vertices :meth:`deepest` works in plain Python (with few discs)."""

    TABLE = 16
    """Buckets per disc up to which the index keeps where every bucket begins."""

    def __init__(self, centres: npt.NDArray[np.complex128], radii: npt.NDArray[np.float64]
                 ) -> None:
        self.centres = centres
        self.radii = radii
        self.reach = float(radii.max()) if len(radii) else 0.0
        self.all = np.arange(len(radii))
        self.size = max(2.0 * self.reach, 1e-9)
        self.bucketed = len(radii) > self.SMALL
        # The plain Python questions of :meth:`deepest` are for few discs only.
        self.listed = [] if self.bucketed else list(zip(centres.tolist(), radii.tolist()))
        # With each disc its box (the same sums as the box test would form at every call).
        self.boxes = [(c, r, c.real - r, c.real + r, c.imag - r, c.imag + r)
                      for c, r in self.listed]
        if self.bucketed:
            keys = np.floor(np.stack([centres.real, centres.imag]) / self.size).astype(np.int64)
            self.low = (int(keys[0].min()), int(keys[1].min()))
            self.rows = int(keys[1].max()) - self.low[1] + 1      # buckets in a column
            flat = (keys[0] - self.low[0]) * self.rows + (keys[1] - self.low[1])
            self.order = np.argsort(flat, kind='stable')
            # Python lists, bisected in Python: a question looks at a few columns only.
            self.keys: List[int] = flat[self.order].tolist()
            self.columns: List[int] = np.unique(keys[0] - self.low[0]).tolist()
            # Where every bucket's discs begin in that order (bisect_left of its key, and
            # the end as the next bucket's begin), unless the box of buckets is far larger
            # than the discs are many (circles far apart): then the keys are bisected.
            buckets = (self.columns[-1] + 1) * self.rows
            self.starts: Optional[List[int]] = (
                np.searchsorted(flat[self.order], np.arange(buckets + 1)).tolist()
                if buckets <= self.TABLE * len(radii) else None)

    def near(self, points: Sequence[complex]) -> npt.NDArray[np.intp]:
        """
        Return the indices of the discs that may touch the bounding box of ``points``.

        The discs come column of buckets by column, in the order of the index; the array
        may be a view of the index's own, not to be written.
        """
        if not self.bucketed:
            return self.all
        size, reach = self.size, self.reach
        xs = [p.real for p in points]
        ys = [p.imag for p in points]
        x0 = math.floor((min(xs) - reach) / size) - self.low[0]
        # Columns past the last with discs hold none.
        x1 = min(math.floor((max(xs) + reach) / size) - self.low[0], self.columns[-1])
        y0 = max(math.floor((min(ys) - reach) / size) - self.low[1], 0)
        y1 = min(math.floor((max(ys) + reach) / size) - self.low[1], self.rows - 1)
        if y0 > y1:
            return self.all[:0]
        columns: Sequence[int]
        if x1 - x0 + 1 <= len(self.columns):
            columns = range(max(x0, 0), x1 + 1)
        else:
            columns = self.columns[bisect.bisect_left(self.columns, x0):
                                   bisect.bisect_right(self.columns, x1)]
        keys, rows, starts = self.keys, self.rows, self.starts
        slices = []
        for column in columns:
            if starts is not None:
                begin, end = starts[column * rows + y0], starts[column * rows + y1 + 1]
            else:
                begin = bisect.bisect_left(keys, column * rows + y0)
                end = bisect.bisect_right(keys, column * rows + y1, begin)
            if begin < end:
                slices.append(self.order[begin:end])
        if not slices:
            return self.all[:0]
        return slices[0] if len(slices) == 1 else np.concatenate(slices)

    def cuts(self, points: Sequence[complex], skip: Tuple[int, ...]
             ) -> Tuple[npt.NDArray[np.intp], npt.NDArray[np.float64]]:
        """
        Return the discs that cut a polyline and their depths (m), in the order of :meth:`near`.

        Parameters
        ----------
        points : sequence of complex
            The polyline's vertices (two for a segment).
        skip : tuple of int
            Discs not to consider (those the polyline is tangent to).

        """
        near = self.near(points)
        centres = self.centres[near]
        distances = (segment_distances(points[0], points[1], centres) if len(points) == 2
                     else _polyline_distances(points, centres))
        depth = self.radii[near] - distances - 1e-12
        cut = depth > 0.0
        found, depth = near[cut], depth[cut]
        if len(found) and skip:
            listed = found.tolist()
            if any(index in skip for index in listed):
                keep = np.array([index not in skip for index in listed])
                found, depth = found[keep], depth[keep]
        return found, depth

    def deepest(self, points: Sequence[complex], skip: Tuple[int, ...]
                ) -> Optional[Tuple[float, int]]:
        """
        Return the depth (m) and index of the disc that cuts a polyline deepest, or None.

        Few discs and vertices are measured in plain Python (:func:`_deepest_plain`), the
        steps of :meth:`cuts` without the cost of numpy calls on tiny arrays.
        """
        if not self.bucketed and len(points) <= self.PLAIN:
            return _deepest_plain(points, self.boxes, skip)
        discs, depth = self.cuts(points, skip)
        if len(discs) == 0:
            return None
        k = int(np.argmax(depth))
        return float(depth[k]), int(discs[k])


def _deepest_plain(points: Sequence[complex], boxes: Sequence[Box],
                   skip: Tuple[int, ...]) -> Optional[Tuple[float, int]]:
    """
    :meth:`DiscIndex.deepest` over all discs (centres, inflated radii in m), in Python.

    ``boxes`` holds every disc as (centre, radius, x - r, x + r, y - r, y + r), in the
    index's order. Every step is the one of :func:`_piece_distances` on Python ``complex``
    and ``float`` (the clamp of the nearest point's parameter written as the comparisons of
    ``min(max(t, 0.0), 1.0)``, which keep ``-0.0`` and NaN as they do), and the first of
    equal depths wins, as :func:`numpy.argmax` picks it. numpy's complex ``abs`` and
    products can differ from Python's in the last bit, so a depth may differ from the numpy
    path's by that rounding, and the disc picked only where two depths tie within it.
    """
    pieces = []
    for a, b in zip(points, points[1:]):
        delta = b - a
        length2 = delta.real * delta.real + delta.imag * delta.imag
        pieces.append((a, delta, delta.conjugate(), length2 if length2 != 0.0 else 1.0))
    xs = [p.real for p in points]
    ys = [p.imag for p in points]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    best: Optional[Tuple[float, int]] = None
    for i, (centre, radius, left, right, bottom, top) in enumerate(boxes):
        # A disc beyond its radius from the polyline's box is farther than that from the
        # polyline, by far more than rounding: its depth is negative.
        if right < x0 or left > x1 or top < y0 or bottom > y1 or i in skip:
            continue
        distance = math.inf
        for a, delta, conjugate, length2 in pieces:
            t = ((centre - a) * conjugate).real / length2
            if 0.0 > t:                             # max(t, 0.0)
                t = 0.0
            if 1.0 < t:                             # min(t, 1.0)
                t = 1.0
            d = abs(centre - (a + t * delta))
            if d < distance:
                distance = d
        depth = radius - distance - 1e-12
        if depth > 0.0 and (best is None or depth > best[0]):
            best = (depth, i)
    return best


def _piece_distances(points: Sequence[complex], centres: npt.NDArray[np.complex128]
                     ) -> npt.NDArray[np.float64]:
    """
    Distance in m from every centre to every piece of the polyline, shape (pieces, D).

    The parameter of the nearest point is clamped to [0, 1] by :func:`numpy.maximum` and
    :func:`numpy.minimum` (cheaper than :func:`numpy.clip`); they keep ``-0.0`` where the clip
    gives ``0.0``, which changes only the signs of zeros in the nearest point, not the
    distances.
    """
    vertices = np.array(points, dtype=np.complex128)
    a = vertices[:-1, None]
    delta = vertices[1:] - vertices[:-1]
    length2 = delta.real * delta.real + delta.imag * delta.imag
    # A piece of length 0 is its point: t = 0 there.
    along = ((centres[None, :] - a) * delta.conjugate()[:, None]).real \
        / np.where(length2 == 0.0, 1.0, length2)[:, None]
    t = np.minimum(np.maximum(along, 0.0), 1.0)
    distances: npt.NDArray[np.float64] = np.abs(centres[None, :] - (a + t * delta[:, None]))
    return distances


def segment_distances(a: complex, b: complex, centres: npt.NDArray[np.complex128]
                      ) -> npt.NDArray[np.float64]:
    """
    Distance in m from every centre to the segment ``a -> b``, shape (D,).

    :func:`_piece_distances` of one piece, the same values: its scalars (the piece, its
    conjugate and squared length) by the same IEEE operations in Python, one at a time, and
    every operation with the centres in numpy as there.
    """
    delta = b - a
    length2 = delta.real * delta.real + delta.imag * delta.imag
    along = ((centres - a) * delta.conjugate()).real / (length2 if length2 != 0.0 else 1.0)
    t = np.minimum(np.maximum(along, 0.0), 1.0)
    distances: npt.NDArray[np.float64] = np.abs(centres - (a + t * delta))
    return distances


def _polyline_distances(points: Sequence[complex], centres: npt.NDArray[np.complex128]
                        ) -> npt.NDArray[np.float64]:
    """Distance in m from every centre to the polyline through ``points`` (all pieces at once)."""
    distances: npt.NDArray[np.float64] = _piece_distances(points, centres).min(axis=0)
    return distances
