"""
The shortening's questions on a map: fans of shortcuts, single segments, a final check.

:class:`GridShortcuts` is the tester of a :class:`~apf_dwa_planner.core.gridfield.GridField`
(``field.shortcut_tester(margin)``); :func:`discs_in_box` lists the map's discs round a path
for the taut pull, as a :class:`~apf_dwa_planner.core.discindex.DiscList`.
"""

from __future__ import annotations

import math
from typing import List, Optional, Tuple, TYPE_CHECKING

from apf_dwa_planner.core.discindex import disc_arrays
from apf_dwa_planner.core.discindex import DiscList
from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.shortcuts import DiscShortcuts
import numpy as np

if TYPE_CHECKING:                   # the field imports this module to make its testers
    from apf_dwa_planner.core.gridfield import GridField


class GridShortcuts(DiscShortcuts):
    """
    The shortening's questions on a map: fans of shortcuts, single segments, a final check.

    Fans are certified by the distance field where they can be and tested against the
    cells' discs in their bounding box otherwise; the taut pull lists the discs round its
    path as for circles, their cells as chains of discs.
    """

    chains = True

    def __init__(self, field: GridField, margin: float) -> None:
        super().__init__(field.obstacles, margin)
        self.field = field

    def fan(self, anchor: complex, targets: ComplexArray) -> BoolArray:
        """Which shortcuts ``anchor -> targets[k]`` keep the margin from map and circles."""
        clear = super().fan(anchor, targets)
        if len(targets) == 0:
            return clear
        starts = np.full(len(targets), anchor, dtype=np.complex128)
        clear &= self.field.segments_clear_map(starts, targets, self.margin)
        return clear

    def farthest(self, anchor: complex, targets: ComplexArray) -> int:
        """
        Return the last ``k`` where :meth:`fan` passes ``anchor -> targets[k]``, or -1.

        The map's test only of the shortcuts that the circles pass, from the last
        (:meth:`~apf_dwa_planner.core.mapexact.MapSegments.first_clear`: the same answers,
        fewer fine tests).
        """
        among = np.flatnonzero(super().fan(anchor, targets))[::-1]
        if len(among) == 0:
            return -1
        first = self.field.first_clear_map(np.full(len(among), anchor, dtype=np.complex128),
                                           targets[among], self.margin)
        return int(among[first]) if first >= 0 else -1

    def first_pair(self, starts: ComplexArray, ends: ComplexArray) -> Optional[int]:
        """
        Return the first ``k`` where the shortcut ``starts[k] -> ends[k]`` keeps the margin.

        The answers of :meth:`fan` (each segment's own), -1 where none passes
        (:meth:`~apf_dwa_planner.core.mapexact.MapSegments.first_clear`); ``None`` on a map
        with circles, whose tests go by fans.
        """
        if len(self.radii):
            return None
        return self.field.first_clear_map(starts, ends, self.margin)

    def fans(self, anchors: ComplexArray, targets: ComplexArray) -> BoolArray:
        """
        Which shortcuts ``anchors[i] -> targets[k]`` keep the margin, shape (A, K).

        Row ``i`` is :meth:`fan` of ``anchors[i]``: the circles' fans one by one, the map's
        segments of every row in one call (each segment's answer is its own, whichever
        segments share the call).
        """
        clear = np.ones((len(anchors), len(targets)), dtype=bool)
        if clear.size == 0:
            return clear
        for row, anchor in zip(clear, anchors):
            row &= super().fan(anchor, targets)
        clear &= self.field.segments_clear_map(np.repeat(anchors, len(targets)),
                                               np.tile(targets, len(anchors)),
                                               self.margin).reshape(clear.shape)
        return clear

    def keep_near(self, points: List[complex], slack: float) -> None:
        """
        List the circles and the map's discs within ``slack`` of the box of ``points``.

        The list is a :class:`~apf_dwa_planner.core.discindex.DiscList`: the circles' discs,
        then the map's, also as arrays.
        """
        super().keep_near(points, slack)
        circle_centres, circle_radii = disc_arrays(self.listed)     # a new list every call
        centres, radii = discs_in_box(self.field, np.array(points), slack)
        listed = DiscList(self.listed, np.concatenate([circle_centres, centres]),
                          np.concatenate([circle_radii, radii]))
        listed.extend(zip(centres.tolist(), radii.tolist()))
        self.listed = listed

    def verify(self, path: FloatArray) -> bool:
        """Whether every segment of ``path`` keeps the margin from the map and the circles."""
        return bool(self.field.segments_clear(path[:-1], path[1:], self.margin).all())


def discs_in_box(field: GridField, points: ComplexArray, pad: float
                 ) -> Tuple[ComplexArray, FloatArray]:
    """
    Return the map's discs (boundary cells) within the map-frame bounding box of ``points``.

    Parameters
    ----------
    field : GridField
        The map.
    points : ndarray of complex, shape (K,)
        World points in m.
    pad : float
        Extra distance in m around the box.

    Returns
    -------
    centres : ndarray of complex, shape (D,)
        World-frame centres in m, row by row of the map (the prepared map's
        :attr:`~apf_dwa_planner.core.grid.PreparedMap.boundary_cells`).
    radii : ndarray, shape (D,)
        The disc radius, once per centre.

    """
    origin, to_map, _ = field.grid.frame()
    m = (points - origin) * to_map
    h = field.h
    rows, cols = field.grid.shape[0] + 2, field.grid.shape[1] + 2      # framed
    grow = (pad + field.disc_radius) / h + 1.0
    c0 = max(int(math.floor(m.real.min() / h - grow)) + 1, 0)
    c1 = min(int(math.ceil(m.real.max() / h + grow)) + 2, cols)
    r0 = max(int(math.floor(m.imag.min() / h - grow)) + 1, 0)
    r1 = min(int(math.ceil(m.imag.max() / h + grow)) + 2, rows)
    if c1 <= c0 or r1 <= r0:
        return np.zeros(0, dtype=np.complex128), np.zeros(0)
    # The boundary cells from the box's first cell to its last, those in its columns.
    cells, centres = field.boundary_cells
    lo, hi = cells.searchsorted((r0 * cols + c0, (r1 - 1) * cols + c1)).tolist()
    column = cells[lo:hi] % cols
    inside = centres[lo:hi][(column >= c0) & (column < c1)]
    return inside, np.full(len(inside), field.disc_radius)
