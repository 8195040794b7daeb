"""
The inflated discs of the taut pull (:mod:`~apf_dwa_planner.core.taut`) and their distances.

:class:`DiscIndex` answers which discs cut a polyline and how deep; the distances from
centres to the pieces of a polyline are measured here for it and for the seed's sides.
Points and centres are complex numbers ``x + 1j * y`` in m.
"""

from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt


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

    def __init__(self, centres: npt.NDArray[np.complex128], radii: npt.NDArray[np.float64]
                 ) -> None:
        self.centres = centres
        self.radii = radii
        self.reach = float(radii.max()) if len(radii) else 0.0
        self.all = np.arange(len(radii))
        self.size = max(2.0 * self.reach, 1e-9)
        self.bucketed = len(radii) > self.SMALL
        self.listed = list(zip(centres.tolist(), radii.tolist()))
        if self.bucketed:
            keys = np.floor(np.stack([centres.real, centres.imag]) / self.size).astype(np.int64)
            self.low = (int(keys[0].min()), int(keys[1].min()))
            self.rows = int(keys[1].max()) - self.low[1] + 1      # buckets in a column
            flat = (keys[0] - self.low[0]) * self.rows + (keys[1] - self.low[1])
            self.order = np.argsort(flat, kind='stable')
            self.keys = flat[self.order]
            self.columns = np.unique(keys[0] - self.low[0])

    def near(self, points: Sequence[complex]) -> npt.NDArray[np.intp]:
        """Return the indices of the discs that may touch the bounding box of ``points``."""
        if not self.bucketed:
            return self.all
        size, reach = self.size, self.reach
        x0 = math.floor((min(p.real for p in points) - reach) / size) - self.low[0]
        x1 = math.floor((max(p.real for p in points) + reach) / size) - self.low[0]
        y0 = max(math.floor((min(p.imag for p in points) - reach) / size) - self.low[1], 0)
        y1 = min(math.floor((max(p.imag for p in points) + reach) / size) - self.low[1],
                 self.rows - 1)
        if y0 > y1:
            return self.all[:0]
        if x1 - x0 + 1 <= len(self.columns):
            columns = np.arange(max(x0, 0), x1 + 1)
        else:
            columns = self.columns[(self.columns >= x0) & (self.columns <= x1)]
        begin = np.searchsorted(self.keys, columns * self.rows + y0, 'left')
        end = np.searchsorted(self.keys, columns * self.rows + y1, 'right')
        counts = end - begin
        total = int(counts.sum())
        if total == 0:
            return self.all[:0]
        # The slices order[begin[k]:end[k]], one after the other.
        shift = np.repeat(begin - (np.cumsum(counts) - counts), counts)
        return self.order[np.arange(total) + shift]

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
        depth = self.radii[near] - _polyline_distances(points, self.centres[near]) - 1e-12
        for index in skip:
            depth[near == index] = -1.0
        cut = depth > 0.0
        return near[cut], depth[cut]

    def deepest(self, points: Sequence[complex], skip: Tuple[int, ...]
                ) -> Optional[Tuple[float, int]]:
        """
        Return the depth (m) and index of the disc that cuts a polyline deepest, or None.

        Few discs and vertices are measured in plain Python (:func:`_deepest_plain`), the same
        arithmetic as :meth:`cuts` without the cost of numpy calls on tiny arrays.
        """
        if not self.bucketed and len(points) <= self.PLAIN:
            return _deepest_plain(points, self.listed, skip)
        discs, depth = self.cuts(points, skip)
        if len(discs) == 0:
            return None
        k = int(np.argmax(depth))
        return float(depth[k]), int(discs[k])


def _deepest_plain(points: Sequence[complex], discs: Sequence[Tuple[complex, float]],
                   skip: Tuple[int, ...]) -> Optional[Tuple[float, int]]:
    """
    :meth:`DiscIndex.deepest` over all ``discs`` (centres, inflated radii in m), in Python.

    Every step is the one of :func:`_piece_distances` on Python ``complex`` and ``float``
    (IEEE arithmetic alike, so the depths agree bit for bit), and the first of equal depths
    wins, as :func:`numpy.argmax` picks it.
    """
    pieces = []
    for a, b in zip(points, points[1:]):
        delta = b - a
        length2 = delta.real * delta.real + delta.imag * delta.imag
        pieces.append((a, delta, delta.conjugate(), length2 if length2 != 0.0 else 1.0))
    x0, x1 = min(p.real for p in points), max(p.real for p in points)
    y0, y1 = min(p.imag for p in points), max(p.imag for p in points)
    best: Optional[Tuple[float, int]] = None
    for i, (centre, radius) in enumerate(discs):
        # A disc beyond its radius from the polyline's box is farther than that from the
        # polyline, by far more than rounding: its depth is negative.
        if (centre.real + radius < x0 or centre.real - radius > x1
                or centre.imag + radius < y0 or centre.imag - radius > y1 or i in skip):
            continue
        distance = math.inf
        for a, delta, conjugate, length2 in pieces:
            t = min(max(((centre - a) * conjugate).real / length2, 0.0), 1.0)
            d = abs(centre - (a + t * delta))
            if d < distance:
                distance = d
        depth = radius - distance - 1e-12
        if depth > 0.0 and (best is None or depth > best[0]):
            best = (depth, i)
    return best


def _piece_distances(points: Sequence[complex], centres: npt.NDArray[np.complex128]
                     ) -> npt.NDArray[np.float64]:
    """Distance in m from every centre to every piece of the polyline, shape (pieces, D)."""
    vertices = np.array(points, dtype=np.complex128)
    a = vertices[:-1, None]
    delta = vertices[1:] - vertices[:-1]
    length2 = delta.real * delta.real + delta.imag * delta.imag
    # A piece of length 0 is its point: t = 0 there.
    along = ((centres[None, :] - a) * delta.conjugate()[:, None]).real \
        / np.where(length2 == 0.0, 1.0, length2)[:, None]
    t = np.clip(along, 0.0, 1.0)
    distances: npt.NDArray[np.float64] = np.abs(centres[None, :] - (a + t * delta[:, None]))
    return distances


def _polyline_distances(points: Sequence[complex], centres: npt.NDArray[np.complex128]
                        ) -> npt.NDArray[np.float64]:
    """Distance in m from every centre to the polyline through ``points`` (all pieces at once)."""
    distances: npt.NDArray[np.float64] = _piece_distances(points, centres).min(axis=0)
    return distances
