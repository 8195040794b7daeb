"""
Circular obstacles as the planner queries them: clearance, repulsion and clear segments.

:class:`DiscField` answers the walk's single-point questions (the clearance of a point, the
repulsive force there, whether one step keeps the safety margin, which directions of the
escape circle are blocked) over a Verlet neighbour list, and the shortening's array
questions (many segments at once) over all obstacles. Every answer uses the kernels of
:mod:`~apf_dwa_planner.core.forces` and :mod:`~apf_dwa_planner.core.geometry`.

Points are complex numbers ``x + 1j * y`` in m throughout.
"""

from __future__ import annotations

import math
from typing import Iterator, List, Optional, Tuple

from apf_dwa_planner.core.field import Arc
from apf_dwa_planner.core.forces import disc_probe_at
from apf_dwa_planner.core.forces import disc_repulsion_at
from apf_dwa_planner.core.forces import disc_repulsive_potential_at
from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.geometry import segment_gap
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.geometry import surface_distance
from apf_dwa_planner.core.geometry import TIE
from apf_dwa_planner.core.shortcuts import DiscShortcuts
import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.intp]


def nearest_surface(p: complex, discs: List[Tuple[complex, float]], horizon: float) -> float:
    """
    Distance in m from ``p`` to the nearest surface of ``discs``, at most ``horizon``.

    ``p`` is a point in m, ``discs`` centres and radii in m; the result is
    ``min(horizon, min_i(|p - c_i| - r_i))``, negative inside an obstacle.
    """
    best = horizon
    for centre, radius in discs:
        surface = abs(p - centre) - radius
        if surface < best:
            best = surface
    return best


def disc_arcs_pair(q: complex, discs: List[Tuple[complex, float]], length: float,
                   margin: float, long_length: float, long_margin: float
                   ) -> Tuple[List[Arc], List[Arc]]:
    """
    Directions in which a step from ``q`` would break the margin, for two step lengths.

    For a circle of inflated radius ``R = r + margin`` whose centre lies at distance
    ``D > R`` in direction ``phi``, the steps that come closer than ``R`` to the centre are
    those within ``asin(R / D)`` of ``phi`` when the step reaches the tangent point
    (``length**2 >= D**2 - R**2``), and otherwise those whose end point lies inside the
    circle: within ``acos((D**2 + length**2 - R**2) / (2 D length))``. The arcs are open: a
    step exactly along an arc's edge touches the inflated circle. From a point within
    ``margin`` of a surface the half-plane of directions towards that obstacle is blocked.

    Parameters
    ----------
    q : complex
        Robot position in m.
    discs : list of (complex, float)
        Centres and radii in m.
    length, margin : float
        The step and its margin in m.
    long_length, long_margin : float
        A second (longer, or equal) step and its (larger or equal) margin in m.

    Returns
    -------
    (list of (float, float), list of (float, float))
        (centre angle, half-width) in rad of the blocked arcs of each step; one list, twice,
        when both steps and margins are equal (computed once).

    """
    short: List[Arc] = []
    long: List[Arc] = short
    steps: Tuple[Tuple[List[Arc], float, float], ...] = ((short, length, margin),)
    if long_length != length or long_margin != margin:
        long = []
        steps = ((short, length, margin), (long, long_length, long_margin))
    for centre, radius in discs:
        offset = centre - q
        dist = abs(offset)
        if dist - radius - long_margin >= long_length:
            continue
        phi = math.atan2(offset.imag, offset.real)
        for out, step, extra in steps:
            inflated = radius + extra
            if dist - inflated >= step:
                continue
            if dist <= inflated:
                out.append((phi, 0.5 * math.pi))     # the half-plane towards it
            elif step * step >= dist * dist - inflated * inflated:
                out.append((phi, math.asin(inflated / dist)))
            else:
                cosine = (dist * dist + step * step - inflated * inflated) \
                    / (2.0 * dist * step)
                if cosine < 1.0:
                    out.append((phi, math.acos(cosine)))
    return short, long


BLOCKED_WORK = 100_000
"""Points (or segments) times circles above which array questions look at nearby circles."""

SMALL_QUERY = 64
"""Points (or segments) times circles (of :data:`SMALL_LIST`) answered in Python, not numpy.

The same answers at a third to a quarter of the cost for one point or segment (numpy's fixed
cost per call is some 15-55 us): ``abs`` of a complex number and ``numpy.hypot`` are both the
C library's ``hypot``, a minimum does not round, and the rectangle test defers ties to the
array test (:meth:`DiscField.segment_clear_of`)."""

BLOCK = 32
"""Consecutive points (or segments) per block of :func:`_blocks`."""

SMALL_LIST = 64
"""Circles up to which :meth:`DiscField.update` builds its list in plain Python.

A numpy pass costs some 30 us a rebuild whatever the count (about 20 rebuilds a plan);
a Python pass over a few dozen circles, a few microseconds. Both keep the circles in index
order; numpy's ``abs`` of a complex array may differ from Python's in the last bit, which
moves only a circle on the list's edge, about ``reach`` or more from every point queried.
"""


def _blocks(start: FloatArray, end: FloatArray, obstacles: FloatArray, reach: float
            ) -> Iterator[Tuple[slice, IntArray, float]]:
    """
    Yield, per block of :data:`BLOCK` consecutive points or segments, the circles that matter.

    A circle whose surface lies at least ``reach`` from the block's bounding box (of
    ``start`` and ``end``) is at least that far from every point and every segment of the
    block, so it can neither bring a clearance below ``reach`` nor enter a rectangle of
    half-width ``reach`` (which lies inside the box grown by ``reach``). Path points come in
    order, so the boxes are small and most circles drop out: the contract's check of a long
    path among 10,000 circles then costs a few thousand distances per block, not millions.

    Yields
    ------
    rows : slice
        The block's points or segments.
    near : ndarray of int
        The circles whose surface may lie within ``reach`` of the box.
    bound : float
        The least surface distance in m of the other circles to the box (``inf`` if none):
        a lower bound of their clearance at the block's points, at least ``reach``.

    """
    centres, radii = obstacles[:, :2], obstacles[:, 2]
    for first in range(0, len(start), BLOCK):
        rows = slice(first, first + BLOCK)
        ends = np.vstack([start[rows], end[rows]])
        lo, hi = ends.min(axis=0), ends.max(axis=0)
        gap = np.maximum(np.maximum(lo - centres, centres - hi), 0.0)
        surface = np.hypot(gap[:, 0], gap[:, 1]) - radii
        near = surface < reach
        far = surface[~near]
        yield rows, np.flatnonzero(near), float(far.min()) if len(far) else math.inf


class DiscField:
    """
    Circular obstacles (x, y, r) with a neighbour list around the robot.

    Parameters
    ----------
    obstacles : ndarray, shape (N, 3)
        Circles (x, y, r) in m, validated (finite, r > 0).
    reach : float
        Largest surface distance in m at which an obstacle matters to a single-point query
        (the repulsion range ``rho_0``, the score's ``dist_max``, one step plus the margin).
    skin : float
        How far in m a query point may lie from the list's anchor before the list is rebuilt.

    Notes
    -----
    The list holds every obstacle whose surface lies within ``reach + skin`` of the anchor,
    so single-point answers within ``skin`` of the anchor are exact for everything within
    ``reach``; farther obstacles are reported as "at least ``reach`` away" (:attr:`horizon`).

    """

    def __init__(self, obstacles: FloatArray, reach: float, skin: float) -> None:
        self.obstacles = obstacles
        self.reach = reach
        self.skin = skin
        self.anchor = complex(math.inf, math.inf)
        self.near: List[Tuple[complex, float]] = []
        self._near_arrays: Optional[Tuple[ComplexArray, FloatArray]] = None
        self._centres = obstacles[:, 0] + 1j * obstacles[:, 1]
        self._discs: Optional[List[Tuple[complex, float]]] = None
        if len(obstacles) <= SMALL_LIST:
            self._discs = list(zip(self._centres.tolist(), obstacles[:, 2].tolist()))

    @classmethod
    def of(cls, obstacles: FloatArray) -> 'DiscField':
        """
        Return a field of ``obstacles`` that lists every circle, for any query anywhere.

        For the array questions (the shortening's, the grid fallback's); its single-point
        answers are exact everywhere, at the cost of looking at every circle.

        Parameters
        ----------
        obstacles : ndarray, shape (N, 3)
            Circles (x, y, r) in m, validated.

        """
        field = cls(obstacles, math.inf, math.inf)
        field.anchor = 0j
        field._near_arrays = field._centres, obstacles[:, 2]
        field.near = list(zip(field._centres.tolist(), obstacles[:, 2].tolist()))
        return field

    def update(self, q: complex, radius: float = 0.0) -> None:
        """
        Make the list exact for queries within ``radius`` of ``q``.

        Parameters
        ----------
        q : complex
            Query centre in m.
        radius : float
            Largest distance in m from ``q`` of the points about to be queried.

        """
        if abs(q - self.anchor) + radius <= self.skin:
            return
        self.anchor = q
        if len(self.obstacles) == 0:
            return
        limit = self.reach + self.skin
        if self._discs is not None:             # few circles: see SMALL_LIST
            self.near = [(c, r) for c, r in self._discs if abs(c - q) - r <= limit]
            self._near_arrays = None
            return
        surface = np.abs(self._centres - q) - self.obstacles[:, 2]
        keep = np.flatnonzero(surface <= limit)
        self._near_arrays = self._centres[keep], self.obstacles[keep, 2]
        self.near = list(zip(self._near_arrays[0].tolist(), self._near_arrays[1].tolist()))

    @property
    def horizon(self) -> float:
        """Clearance in m reported where no listed obstacle is within ``reach``."""
        return self.reach

    def clearance(self, p: complex) -> float:
        """
        Distance in m from ``p`` to the nearest obstacle surface (at most :attr:`horizon`).

        Negative inside an obstacle. ``p`` must lie within ``skin`` of the list's anchor.
        """
        return nearest_surface(p, self.near, self.reach)

    def nearest(self, p: complex) -> Tuple[float, complex]:
        """
        Clearance of ``p`` and the unit direction from ``p`` towards the nearest surface.

        Returns
        -------
        clearance : float
            As :meth:`clearance`.
        direction : complex
            Unit vector in m/m, 0 when no obstacle is within :attr:`horizon`.

        """
        best, towards = self.reach, 0j
        for centre, radius in self.near:
            offset = centre - p
            dist = abs(offset)
            if dist - radius < best and dist > 0.0:
                best, towards = dist - radius, offset / dist
        return best, towards

    def repulsion(self, q: complex, k_rep: float, inv_rho_0: float) -> complex:
        """Classic repulsive force at ``q`` in m/s^2 (:func:`~forces.disc_repulsion_at`)."""
        return disc_repulsion_at(q, self.near, k_rep, inv_rho_0)

    def probe(self, p: complex, k_rep: float, inv_rho_0: float) -> Tuple[float, complex]:
        """Clearance of ``p`` and the repulsive force there (:func:`~forces.disc_probe_at`)."""
        return disc_probe_at(p, self.near, k_rep, inv_rho_0, self.reach)

    @property
    def listed(self) -> int:
        """Return the number of obstacles in the neighbour list."""
        return len(self.near)

    def repulsive_potential(self, q: complex, k_rep: float, inv_rho_0: float) -> float:
        """Classic repulsive potential at ``q`` (:func:`~forces.disc_repulsive_potential_at`)."""
        return disc_repulsive_potential_at(q, self.near, k_rep, inv_rho_0)

    def step_clear(self, a: complex, b: complex, margin: float,
                   clearance_b: Optional[float] = None) -> bool:
        """
        Whether the step ``a -> b`` keeps ``margin`` from every obstacle (Section IV).

        ``b`` must keep the margin and the rectangle of half-width ``margin`` around the
        segment must pass the test of eqs. (7)-(14); ``a`` is a point of the path, already
        tested. Together these are the test of every point of the segment.

        Parameters
        ----------
        a, b : complex
            Segment end points in m, within ``skin`` of the list's anchor.
        margin : float
            Safety margin (rectangle half-width) in m.
        clearance_b : float, optional
            :meth:`clearance` of ``b`` when already known.

        """
        if clearance_b is None:
            clearance_b = self.clearance(b)
        if clearance_b < margin:
            return False
        if clearance_b >= margin + abs(b - a):
            return True                  # every point of the segment is within |ab| of b
        return self.segment_clear_of(self.near, a, b, margin)

    @staticmethod
    def segment_clear_of(discs: List[Tuple[complex, float]], a: complex, b: complex,
                         margin: float) -> bool:
        """
        Run the rectangle test (eqs. 7-14) of ``a -> b`` against ``discs``.

        A tie within :data:`~geometry.TIE` of rounding is decided by the array test of the
        path's contract (:func:`~geometry.segments_clear`), so that both always agree.
        """
        gap = segment_gap(a, b, discs, margin)
        if abs(gap) > TIE:
            return gap > 0.0
        near = np.array([(c.real, c.imag, r) for c, r in discs]).reshape(-1, 3)
        return bool(segments_clear(np.array([a.real, a.imag]), np.array([b.real, b.imag]),
                                   near, margin)[0])

    def blocked_arcs(self, q: complex, length: float, margin: float) -> List[Arc]:
        """
        Directions in which a step of ``length`` from ``q`` would break the margin.

        See :func:`disc_arcs_pair`; ``q`` within ``skin`` of the list's anchor.
        """
        return disc_arcs_pair(q, self.near, length, margin, length, margin)[0]

    def blocked_arcs_pair(self, q: complex, length: float, margin: float,
                          long_length: float, long_margin: float
                          ) -> Tuple[List[Arc], List[Arc]]:
        """:meth:`blocked_arcs` for a step and a longer look-ahead (one pass)."""
        return disc_arcs_pair(q, self.near, length, margin, long_length, long_margin)

    # --- array queries ---------------------------------------------------------------------

    def clearances(self, points: ComplexArray) -> FloatArray:
        """
        :meth:`clearance` of many points at once, over the listed obstacles.

        Parameters
        ----------
        points : ndarray of complex, shape (K,)
            Points in m within ``skin`` of the list's anchor.

        Returns
        -------
        ndarray, shape (K,)
            Clearances in m, at most :attr:`horizon`.

        """
        out = np.full(len(points), self.reach)
        if self.near:
            if self._near_arrays is None:
                self._near_arrays = (np.array([c for c, _ in self.near]),
                                     np.array([r for _, r in self.near]))
            centres, radii = self._near_arrays
            surface = (np.abs(centres[:, None] - points[None, :]) - radii[:, None]).min(axis=0)
            np.minimum(out, surface, out=out)
        return out

    def global_clearance(self, points: FloatArray, exact_below: Optional[float] = None
                         ) -> FloatArray:
        """
        Clearance of points against every obstacle (not only the listed ones).

        Parameters
        ----------
        points : ndarray, shape (K, 2)
            Points in m.
        exact_below : float, optional
            Where given, a value at or above it may be a lower bound at least as large
            (many points against many circles: see :func:`_blocks`); exact below it.

        Returns
        -------
        ndarray, shape (K,)
            Distance in m to the nearest surface; ``inf`` without obstacles.

        """
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        discs = self._discs
        if discs and len(points) * len(discs) <= SMALL_QUERY:      # see SMALL_QUERY
            return np.array([nearest_surface(complex(x, y), discs, math.inf)
                             for x, y in points.tolist()], dtype=np.float64)
        if exact_below is None or len(points) * len(self.obstacles) < BLOCKED_WORK:
            return surface_distance(points, self.obstacles)
        out = np.empty(len(points))
        for rows, near, bound in _blocks(points, points, self.obstacles, exact_below):
            out[rows] = np.minimum(surface_distance(points[rows], self.obstacles[near]), bound)
        return out

    def grid_clearance(self, xs: FloatArray, ys: FloatArray, cap: float
                       ) -> Tuple[FloatArray, FloatArray]:
        """
        Clearance at the points of a grid, for :mod:`~apf_dwa_planner.core.fallback`.

        Parameters
        ----------
        xs, ys : ndarray, shape (C,) and (R,)
            Increasing grid coordinates in m.
        cap : float
            Values above ``cap`` may be reported as ``cap`` (m).

        Returns
        -------
        lower, upper : ndarray, shape (R, C)
            Distance in m from each grid point to the nearest surface, at most ``cap``
            (exact: both bounds are the same array).

        """
        out = np.full((len(ys), len(xs)), cap)
        for x, y, r in self.obstacles.tolist():
            c0, c1 = np.searchsorted(xs, (x - r - cap, x + r + cap))
            r0, r1 = np.searchsorted(ys, (y - r - cap, y + r + cap))
            if c0 < c1 and r0 < r1:
                patch = out[r0:r1, c0:c1]
                np.minimum(patch, np.hypot(xs[None, c0:c1] - x, ys[r0:r1, None] - y) - r,
                           out=patch)
        return out, out

    def shortcut_tester(self, margin: float) -> DiscShortcuts:
        """Return the shortening's tester for these circles."""
        return DiscShortcuts(self.obstacles, margin)

    def memo(self) -> None:
        """Return ``None``: circles are made for one plan, nothing derived is kept."""
        return None

    def extent(self) -> Optional[Tuple[float, float, float, float]]:
        """Bounding box ``(xmin, ymin, xmax, ymax)`` of the obstacles in m, or ``None``."""
        if len(self.obstacles) == 0:
            return None
        o = self.obstacles
        return (float((o[:, 0] - o[:, 2]).min()), float((o[:, 1] - o[:, 2]).min()),
                float((o[:, 0] + o[:, 2]).max()), float((o[:, 1] + o[:, 2]).max()))

    def segments_clear(self, start: FloatArray, end: FloatArray, margin: float) -> BoolArray:
        """
        Apply the rectangle test to every segment against every obstacle (not only listed ones).

        Parameters
        ----------
        start, end : ndarray, shape (2,) or (S, 2)
            Segment end points in m.
        margin : float
            Rectangle half-width in m.

        Returns
        -------
        ndarray of bool, shape (S,)
            ``True`` where the segment is accepted.

        """
        start = np.asarray(start, dtype=np.float64).reshape(-1, 2)
        end = np.asarray(end, dtype=np.float64).reshape(-1, 2)
        discs = self._discs
        if discs and len(start) == len(end) and len(start) * len(discs) <= SMALL_QUERY:
            return np.array([self.segment_clear_of(discs, complex(ax, ay), complex(bx, by),
                                                   margin)
                             for (ax, ay), (bx, by) in zip(start.tolist(), end.tolist())],
                            dtype=bool)
        if len(start) != len(end) or len(start) * len(self.obstacles) < BLOCKED_WORK:
            return segments_clear(start, end, self.obstacles, margin)
        out = np.empty(len(start), dtype=bool)
        for rows, near, _ in _blocks(start, end, self.obstacles, margin):
            out[rows] = segments_clear(start[rows], end[rows], self.obstacles[near], margin)
        return out
