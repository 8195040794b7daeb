"""
The planner's questions on a map: clearance, repulsion, blocked directions, segment tests.

:class:`GridField` answers for a :class:`~apf_dwa_planner.core.grid.PreparedMap` (and any
circles besides) what :class:`~apf_dwa_planner.core.obstacles.DiscField` answers for circles,
so the walk, the escapes and the shortening run unchanged on a map. The model (cells as
circumscribed discs, outside occupied, repulsion from the nearest obstacle, bounds then exact
tests) is described in :mod:`~apf_dwa_planner.core.grid`.
"""

from __future__ import annotations

from itertools import repeat
import math
from typing import Any, List, Optional, Tuple

from apf_dwa_planner.core.field import Arc
from apf_dwa_planner.core.forces import repulsive_magnitude
from apf_dwa_planner.core.forces import repulsive_potential_term
from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.core.mapexact import exact_clearance
from apf_dwa_planner.core.mapexact import MapSegments
from apf_dwa_planner.core.mapshortcuts import GridShortcuts
from apf_dwa_planner.core.memo import Memo
from apf_dwa_planner.core.obstacles import disc_arcs_pair
from apf_dwa_planner.core.obstacles import DiscField
import numpy as np
import numpy.typing as npt

REPULSION_DEPTH = 0.25
"""Depth, in cells, of a drawn edge's nearest occupied centre inside the edge (calibrated)."""


def _flat_view(array: npt.NDArray[Any]) -> memoryview:
    """Return a flat memoryview of the array (of a C-contiguous copy where it is not one)."""
    return np.ascontiguousarray(array).reshape(-1).data


class GridField:
    """
    An occupancy map (and circles besides) as the planner queries them.

    Parameters
    ----------
    prepared : PreparedMap
        The map and its distance transform.
    reach : float
        Largest surface distance in m at which an obstacle matters to a single-point query
        (as for :class:`~apf_dwa_planner.core.obstacles.DiscField`).
    skin : float
        How far in m a query may lie from the neighbour list's anchor.
    circles : ndarray, shape (N, 3)
        Further circular obstacles (x, y, r) in m (markers, static obstacles).
    safety_reach : float
        Surface distance in m within which the discs of the map's cells are listed for the
        exact tests of steps and arcs (the follower's look-ahead plus the margin).
    step_reach : float, optional
        Clearance in m below which :meth:`probe` is exact (``safety_reach`` when omitted).
        The walk compares a step's clearance with the margin plus a step only, so beyond
        that the bound of the distance transform serves it as well as the exact value.

    """

    def __init__(self, prepared: PreparedMap, reach: float, skin: float, circles: FloatArray,
                 safety_reach: float, step_reach: Optional[float] = None) -> None:
        grid = prepared.grid
        self.grid = grid
        self.reach = reach
        self.skin = skin
        self.safety_reach = safety_reach
        self.step_reach = safety_reach if step_reach is None else min(step_reach, safety_reach)
        self.h = grid.resolution
        self.disc_radius = grid.resolution * math.sqrt(0.5)
        # rho of the repulsion: the distance to the nearest occupied centre less a quarter
        # cell (REPULSION_DEPTH), from the distance to its disc.
        self._rho_shift = self.disc_radius - REPULSION_DEPTH * grid.resolution
        self.circles = DiscField(circles, reach, skin)
        self.obstacles = circles            # the circles; the map is ``grid``
        self._memo = prepared.memo if len(circles) == 0 else None
        self._occupied = prepared.occupied
        self._boundary = prepared.boundary
        self._distance = prepared.distance
        self._rounding = prepared.rounding
        self._nearest_row = prepared.nearest_row
        self._nearest_col = prepared.nearest_col
        self._origin, self._to_map, self._to_world = grid.frame()
        # Flat views of the per-cell arrays for the walk's single-point questions: an item
        # of a memoryview is a Python number at a third of the cost of indexing the array.
        self._rows, self._cols = prepared.occupied.shape
        self.boundary_cells = prepared.boundary_cells
        """The prepared map's boundary cells and their centres (:class:`PreparedMap`)."""
        self._flat_distance = _flat_view(prepared.distance)
        self._flat_nearest_row = _flat_view(prepared.nearest_row)
        self._flat_nearest_col = _flat_view(prepared.nearest_col)
        self.anchor = complex(math.inf, math.inf)
        self._near: Optional[List[Tuple[complex, float]]] = []
        self._near_circles: List[Tuple[complex, float]] = []
        self._segments = MapSegments(prepared.distance, prepared.nearest_row,
                                     prepared.nearest_col, prepared.boundary, self.h,
                                     self.disc_radius, prepared.rounding, self._origin,
                                     self._to_map, self._to_world, prepared.boundary_cells)

    # --- cells ---------------------------------------------------------------------------

    def _cell(self, p: complex) -> Tuple[int, int, complex]:
        """Return the framed cell (row, col) holding ``p`` and its centre (world frame)."""
        m = (p - self._origin) * self._to_map
        h = self.h
        rows, cols = self._occupied.shape
        col = min(max(int(math.floor(m.real / h)) + 1, 0), cols - 1)
        row = min(max(int(math.floor(m.imag / h)) + 1, 0), rows - 1)
        return row, col, self._centre(row, col)

    def _centre(self, row: int, col: int) -> complex:
        """World-frame centre of the framed cell (row, col)."""
        m = complex((col - 0.5) * self.h, (row - 0.5) * self.h)
        return m * self._to_world + self._origin

    def _cells(self, points: ComplexArray
               ) -> Tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], ComplexArray]:
        """:meth:`_cell` for many points."""
        row, col = self._map_cells((points - self._origin) * self._to_map)
        return row, col, self._centres_of(row, col)

    def _map_cells(self, m: ComplexArray) -> Tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
        """Return the framed cells (rows, cols) of map-frame points ``m``, clamped."""
        row = np.floor(m.imag / self.h).astype(np.intp) + 1
        col = np.floor(m.real / self.h).astype(np.intp) + 1
        # np.clip's values, without its Python wrapper.
        return (np.minimum(np.maximum(row, 0, out=row), self._rows - 1, out=row),
                np.minimum(np.maximum(col, 0, out=col), self._cols - 1, out=col))

    def _centres_of(self, row: npt.NDArray[np.intp], col: npt.NDArray[np.intp]
                    ) -> ComplexArray:
        """World-frame centres in m of framed cells."""
        centres = ((col - 0.5) * self.h + 1j * (row - 0.5) * self.h) * self._to_world
        return centres + self._origin

    def occupied_at(self, point: FloatArray) -> bool:
        """Whether the point (x, y) in m lies in an occupied cell, or off the map."""
        row, col, _ = self._cell(complex(point[0], point[1]))
        return bool(self._occupied[row, col])

    def _centres_near(self, p: complex, radius: float) -> ComplexArray:
        """Return the centres (world frame, m, row-major) of :meth:`discs_near`."""
        row, col, _ = self._cell(p)
        span = int(math.ceil((radius + self.disc_radius) / self.h)) + 1
        rows, cols = self._rows, self._cols
        # The prepared map's boundary cells (increasing flat index, centres by the same
        # arithmetic as a block's) from the first to the last cell of the square of ``span``
        # cells round (row, col): the square's rows at full width. A disc outside the square
        # lies more than radius + 1.5 h away (p is within h / 2 of its cell's centre; a
        # clamped cell only lies farther), so the distance test keeps exactly the square's
        # discs, in its row-major order.
        cells, centres = self.boundary_cells
        first = max(row - span, 0) * cols + max(col - span, 0)
        last = min(row + span, rows - 1) * cols + min(col + span, cols - 1)
        lo, hi = cells.searchsorted((first, last + 1)).tolist()
        near = centres[lo:hi]
        return near[np.abs(near - p) - self.disc_radius <= radius]

    def discs_near(self, p: complex, radius: float) -> List[Tuple[complex, float]]:
        """
        Return the map's obstacle discs (boundary cells) that may lie within ``radius`` of ``p``.

        Parameters
        ----------
        p : complex
            World point in m.
        radius : float
            Surface distance in m.

        Returns
        -------
        list of (complex, float)
            Centres (world frame) and the disc radius, in m, row by row of the map.

        """
        centres = self._centres_near(p, radius).tolist()
        return list(zip(centres, repeat(self.disc_radius, len(centres))))

    # --- the walk's single-point questions -------------------------------------------------

    def update(self, q: complex, radius: float = 0.0) -> None:
        """
        Make the lists exact for queries within ``radius`` of ``q``.

        A move of the anchor only forgets the map's list: :attr:`near` lists the discs round
        the new anchor when it is first read. Most lists never are (the walk reads them only
        for a step within a step of the margin), so building each one at once would cost a
        list per move for nothing; the lists that are read hold the same discs in the same
        order either way.
        """
        self.circles.update(q, radius)
        if abs(q - self.anchor) + radius <= self.skin:
            return
        self.anchor = q
        self._near = None
        self._near_circles = self.circles.near      # the circles' list of this anchor

    @property
    def near(self) -> List[Tuple[complex, float]]:
        """Return the map's discs near the anchor (``safety_reach + skin``), then the circles'."""
        if self._near is None:
            self._near = (self.discs_near(self.anchor, self.safety_reach + self.skin)
                          + self._near_circles)
        return self._near

    def _map_clearance(self, p: complex) -> Tuple[float, float, complex]:
        """
        Bounds of the distance from ``p`` to the map's discs, and the way to the nearest.

        Returns
        -------
        lower, upper : float
            The distance to the nearest disc lies between them (m).
        towards : complex
            Unit vector from ``p`` towards the nearest occupied cell's centre (0 on it).

        """
        # _cell and _centre written out (the walk asks this at every step), the same
        # arithmetic: math.floor gives an int already, and the comparisons clamp as
        # min(max(...)) does.
        origin, to_world = self._origin, self._to_world
        h, rows, cols = self.h, self._rows, self._cols
        m = (p - origin) * self._to_map
        col = math.floor(m.real / h) + 1
        if not 0 <= col < cols:
            col = 0 if col < 0 else cols - 1
        row = math.floor(m.imag / h) + 1
        if not 0 <= row < rows:
            row = 0 if row < 0 else rows - 1
        centre = complex((col - 0.5) * h, (row - 0.5) * h) * to_world + origin
        flat = row * cols + col
        lower = self._flat_distance[flat] - abs(p - centre) - self.disc_radius - self._rounding
        offset = (complex((self._flat_nearest_col[flat] - 0.5) * h,
                          (self._flat_nearest_row[flat] - 0.5) * h) * to_world + origin) - p
        dist = abs(offset)
        return lower, dist - self.disc_radius, (offset / dist if dist > 0.0 else 0j)

    def _exact_map_clearance(self, p: complex, upper: float) -> float:
        """Return the distance from ``p`` to the map discs (m), known to be at most ``upper``."""
        centres = self._centres_near(p, max(upper, 0.0) + self.h)
        if len(centres) == 0:
            return upper
        # The least of |p - c| - r over the discs, as a loop over them would find it: |c - p|
        # is |p - c| (a difference negated exactly, the same hypot), and rounding is monotone,
        # so the least gap is the least distance less r. Python's abs, not np.abs: numpy's
        # complex abs differs from hypot in the last bit for about a third of the values.
        gap = min(map(abs, (centres - p).tolist())) - self.disc_radius
        return gap if gap < upper else upper

    def clearance(self, p: complex) -> float:
        """
        Distance in m from ``p`` to the nearest obstacle (at most :attr:`horizon`).

        Exact wherever it is below the margin plus a step (``safety_reach``), else a lower
        bound.
        """
        lower, upper, _ = self._map_clearance(p)
        value = lower if lower >= self.safety_reach else self._exact_map_clearance(p, upper)
        return min(value, self.circles.clearance(p), self.reach)

    @property
    def horizon(self) -> float:
        """Clearance in m reported where nothing is within ``reach``."""
        return self.reach

    def nearest(self, p: complex) -> Tuple[float, complex]:
        """Clearance of ``p`` and the unit direction towards the nearest obstacle."""
        lower, upper, towards = self._map_clearance(p)
        value, direction = self.circles.nearest(p)
        if upper < value:
            return max(lower, min(upper, self.reach)), towards
        return value, direction

    def repulsion(self, q: complex, k_rep: float, inv_rho_0: float) -> complex:
        """Repulsion of the nearest map obstacle plus that of the circles (m/s^2)."""
        return self.probe(q, k_rep, inv_rho_0)[1]

    def probe(self, p: complex, k_rep: float, inv_rho_0: float) -> Tuple[float, complex]:
        """
        Clearance of ``p`` and the repulsive force there.

        The clearance is exact where it is below ``step_reach``, else a lower bound (at
        least ``step_reach``).
        """
        lower, upper, towards = self._map_clearance(p)
        force = (-repulsive_magnitude(upper + self._rho_shift, k_rep, inv_rho_0) * towards
                 if towards else 0j)
        value = lower if lower >= self.step_reach else self._exact_map_clearance(p, upper)
        if not self.circles.near:           # the circles' pass would give (reach, 0j)
            return min(value, self.reach), force + 0j
        circles, circle_force = self.circles.probe(p, k_rep, inv_rho_0)
        return min(value, circles, self.reach), force + circle_force

    def repulsive_potential(self, q: complex, k_rep: float, inv_rho_0: float) -> float:
        """Repulsive potential of the nearest map obstacle plus that of the circles."""
        _, upper, _ = self._map_clearance(q)
        return (repulsive_potential_term(upper + self._rho_shift, k_rep, inv_rho_0)
                + self.circles.repulsive_potential(q, k_rep, inv_rho_0))

    def step_clear(self, a: complex, b: complex, margin: float,
                   clearance_b: Optional[float] = None) -> bool:
        """
        Whether the step ``a -> b`` keeps ``margin`` from the map's discs and the circles.

        ``b`` within ``skin`` of the list's anchor; as
        :meth:`~apf_dwa_planner.core.obstacles.DiscField.step_clear` over the listed discs.
        """
        if clearance_b is None:
            clearance_b = self.clearance(b)
        if clearance_b < margin:
            return False
        if clearance_b >= margin + abs(b - a):
            return True
        return DiscField.segment_clear_of(self.near, a, b, margin)

    def blocked_arcs(self, q: complex, length: float, margin: float) -> List[Arc]:
        """Directions in which a step of ``length`` from ``q`` would break the margin."""
        if length + margin > self.safety_reach:
            discs = self.discs_near(q, length + margin) + self.circles.near
            return disc_arcs_pair(q, discs, length, margin, length, margin)[0]
        return self.blocked_arcs_pair(q, length, margin, length, margin)[0]

    def blocked_arcs_pair(self, q: complex, length: float, margin: float,
                          long_length: float, long_margin: float
                          ) -> Tuple[List[Arc], List[Arc]]:
        """:meth:`blocked_arcs` for a step and a longer look-ahead, over the listed discs."""
        return disc_arcs_pair(q, self.near, length, margin, long_length, long_margin)

    # --- array questions -----------------------------------------------------------------

    def clearances(self, points: ComplexArray) -> FloatArray:
        """Estimates of the clearance of many points (the score's dist term), in m."""
        row, col = self._map_cells((points - self._origin) * self._to_map)
        nearest = (((self._nearest_col[row, col] - 0.5) * self.h
                    + 1j * (self._nearest_row[row, col] - 0.5) * self.h) * self._to_world
                   + self._origin)
        out = np.abs(points - nearest) - self.disc_radius
        np.minimum(out, self.circles.clearances(points), out=out)
        return np.minimum(out, self.reach)

    def _outside(self, mx: FloatArray, my: FloatArray) -> FloatArray:
        """Distance in m of map-frame coordinates from the map's rectangle (0 inside)."""
        rows, cols = self.grid.shape
        dx = np.maximum(np.maximum(-mx, mx - cols * self.h), 0.0)
        dy = np.maximum(np.maximum(-my, my - rows * self.h), 0.0)
        return np.hypot(dx, dy)

    def clearance_bounds(self, points: ComplexArray) -> Tuple[FloatArray, FloatArray]:
        """
        Lower and upper bounds in m of the distance of many points to the map's discs.

        A point outside the map is in occupied space: both bounds are then minus its
        distance from the map (and at most minus the disc radius).
        """
        lower, upper, _, _ = self._bounds(points)
        return lower, upper

    def _bounds(self, points: ComplexArray
                ) -> Tuple[FloatArray, FloatArray, npt.NDArray[np.intp], npt.NDArray[np.intp]]:
        """:meth:`clearance_bounds` (a new lower array), and the framed cells of the points."""
        m = (points - self._origin) * self._to_map
        row, col = self._map_cells(m)
        centres = self._centres_of(row, col)
        lower = (self._distance[row, col] - np.abs(points - centres) - self.disc_radius
                 - self._rounding).astype(np.float64, copy=False)    # a new array either way
        nearest = (((self._nearest_col[row, col] - 0.5) * self.h
                    + 1j * (self._nearest_row[row, col] - 0.5) * self.h) * self._to_world
                   + self._origin)
        upper = np.abs(points - nearest) - self.disc_radius
        mx, my = m.real, m.imag
        rows, cols = self.grid.shape
        if len(m) and (mx.min() >= 0.0 and mx.max() <= cols * self.h
                       and my.min() >= 0.0 and my.max() <= rows * self.h):
            # Every point on the map: _outside would be 0 everywhere (and a NaN fails the
            # test above, to take the general way).
            return lower, upper, row, col
        outside = self._outside(mx, my)
        out = outside > 0.0
        if out.any():
            value = -outside[out] - self.disc_radius
            lower[out] = np.minimum(lower[out], value)
            upper[out] = np.minimum(upper[out], value)
        return lower, upper, row, col

    def memo(self) -> Optional[Memo]:
        """Return the prepared map's store, or ``None`` when circles are planned besides it."""
        return self._memo

    def extent(self) -> Optional[Tuple[float, float, float, float]]:
        """World-frame bounding box of the map (and the circles) in m."""
        box = self.grid.extent()
        circles = self.circles.extent()
        if circles is None:
            return box
        return (min(box[0], circles[0]), min(box[1], circles[1]), max(box[2], circles[2]),
                max(box[3], circles[3]))

    def segments_clear_map(self, starts: ComplexArray, ends: ComplexArray, margin: float
                           ) -> BoolArray:
        """
        Run the rectangle test of every segment against the map's discs (not the circles).

        Settled by the distance field where it can be, exactly near the weak samples
        elsewhere (:class:`~apf_dwa_planner.core.mapexact.MapSegments`).
        """
        return self._segments.clear(starts, ends, margin)

    def first_clear_map(self, starts: ComplexArray, ends: ComplexArray, margin: float) -> int:
        """Return the first ``k`` where :meth:`segments_clear_map` passes, or -1 where none."""
        return self._segments.first_clear(starts, ends, margin)

    def global_clearance(self, points: FloatArray, exact_below: Optional[float] = None
                         ) -> FloatArray:
        """
        Clearance of points against the map's discs and every circle (m).

        Exact where below ``exact_below`` (``safety_reach`` when omitted), else the distance
        transform's lower bound, at least that.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        z = pts[:, 0] + 1j * pts[:, 1]
        out, upper, rows, cols = self._bounds(z)
        need = np.flatnonzero(out < (self.safety_reach if exact_below is None
                                     else min(exact_below, self.safety_reach)))
        if len(need):
            # Exact where the bound does not settle it.
            out[need] = exact_clearance(z[need], rows[need], cols[need], upper[need],
                                        self._boundary, self.h, self.disc_radius,
                                        self._to_world, self._origin)
        if len(self.obstacles) == 0:        # no circles: their clearance is inf everywhere
            return out
        return np.minimum(out, self.circles.global_clearance(pts))

    def segments_clear(self, start: FloatArray, end: FloatArray, margin: float) -> BoolArray:
        """Run the rectangle test of every segment against the map and every circle."""
        a = np.asarray(start, dtype=np.float64).reshape(-1, 2)
        b = np.asarray(end, dtype=np.float64).reshape(-1, 2)
        a, b = np.broadcast_arrays(a, b)
        clear = self.circles.segments_clear(a, b, margin)
        clear &= self.segments_clear_map(a[:, 0] + 1j * a[:, 1], b[:, 0] + 1j * b[:, 1],
                                         margin)
        return clear

    def grid_clearance(self, xs: FloatArray, ys: FloatArray, cap: float
                       ) -> Tuple[FloatArray, FloatArray]:
        """
        Lower and upper bounds of the clearance at grid points, for the fallback (m).

        For a map without yaw the lattice's rows and columns fall on rows and columns of
        cells, so the bounds of :meth:`clearance_bounds` are gathered row by column.
        """
        shape = (len(ys), len(xs))
        if self._to_map == 1.0:
            h = self.h
            rows, cols = self._occupied.shape
            mx, my = xs - self._origin.real, ys - self._origin.imag
            col = np.clip(np.floor(mx / h).astype(np.intp) + 1, 0, cols - 1)
            row = np.clip(np.floor(my / h).astype(np.intp) + 1, 0, rows - 1)
            dx, dy = mx - (col - 0.5) * h, my - (row - 0.5) * h
            lower = (self._distance[np.ix_(row, col)]
                     - np.hypot(dx[None, :], dy[:, None]) - self.disc_radius - self._rounding)
            near_x = (self._nearest_col[np.ix_(row, col)] - 0.5) * h - mx[None, :]
            near_y = (self._nearest_row[np.ix_(row, col)] - 0.5) * h - my[:, None]
            upper = np.hypot(near_x, near_y) - self.disc_radius
            outside = self._outside(mx[None, :], my[:, None])
            value = np.where(outside > 0.0, -outside - self.disc_radius, np.inf)
            lower, upper = np.minimum(lower, value), np.minimum(upper, value)
        else:
            points = (xs[None, :] + 1j * ys[:, None]).reshape(-1)
            flat_lower, flat_upper = self.clearance_bounds(points)
            lower, upper = flat_lower.reshape(shape), flat_upper.reshape(shape)
        circles, _ = self.circles.grid_clearance(xs, ys, cap)
        return (np.minimum(lower, circles).astype(np.float64),
                np.minimum(np.minimum(upper, circles), cap).astype(np.float64))

    def shortcut_tester(self, margin: float) -> GridShortcuts:
        """Return the shortening's tester for this map and its circles."""
        return GridShortcuts(self, margin)
