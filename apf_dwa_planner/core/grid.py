"""
Occupancy maps as the planner sees them: a grid of cells becomes obstacles for APF.

:class:`OccupancyMap` holds the cells in the layout of ``nav_msgs/OccupancyGrid``: row 0 at
the map origin (the bottom of a map_server image), cell ``(row, col)`` the square of side
``resolution`` whose corner nearest the origin is at ``(col, row) * resolution`` in the map
frame, the map frame placed by ``origin = (x, y, yaw)``.

The model (how a grid becomes obstacles)
----------------------------------------
* **Cells as discs.** Every occupied cell counts as the disc that circumscribes its square
  (radius ``resolution / sqrt(2)``, centred on the cell). The square lies inside the disc,
  so a path that keeps ``safety_margin`` from every disc keeps it from every square: the
  model errs on the safe side by at most ``(sqrt(2) - 1) / 2`` of a cell (1 cm at 5 cm).
  The discs are tested with the planner's exact disc geometry (blocked arcs, the rectangle
  test of Section IV), over the *boundary* cells only (occupied cells with a free
  neighbour): the discs of the other cells lie inside the occupied squares around them.
* **Outside is occupied.** The map is framed by a ring of occupied cells, so the plan keeps
  the margin from the map's edge too, and a start or goal outside the map is out of bounds.
* **Unknown beside a wall is a wall** (:func:`unknown_beside_walls`). When unknown cells are
  free (``unknown_is_obstacle`` false, the setting for exploration), an unknown cell that
  touches an occupied cell (one of its 8 neighbours) is occupied all the same: it is the
  hidden side of a wall seen from one side, and a path rounding the wall's end keeps the
  margin from it instead of cutting into the side that no sensor has seen yet.
* **Repulsion from the nearest obstacle.** The repulsive field is Khatib's, as for discs,
  ``F_rep = k_rep (1/rho - 1/rho_0) / rho**2``, pushing away from the nearest occupied cell's
  centre, with ``rho`` the distance to that centre less a quarter cell
  (:data:`~apf_dwa_planner.core.gridfield.REPULSION_DEPTH`): the occupied centres along a
  drawn edge lie up to a cell inside it, the nearest of them about a quarter cell
  (calibrated on drawn discs, where it halves the error of half a cell;
  ``test_core_grid`` states how close the field comes). The
  nearest cell comes from an exact Euclidean distance transform
  (:mod:`~apf_dwa_planner.core.edt`). A wall is one obstacle, not hundreds of cells, so the
  field does not grow with the resolution. Unlike the circles' field, which sums the
  obstacles within ``rho_0``, only the nearest one pushes: a map has no separate obstacles
  to sum (two drawn discs close together push like the nearer one).
* **Bounds, then exact tests.** For a point ``p`` in the cell with centre ``m``, the
  distance transform ``D(m)`` gives ``D(m) - |p - m|`` as a lower bound of the distance to
  the nearest occupied centre. Where that bound already settles a question (the step keeps
  the margin) it is used; otherwise the question is settled exactly against the discs
  nearby.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence, Tuple

from apf_dwa_planner.core.edt import edt_indices
from apf_dwa_planner.core.geometry import BoolArray
import numpy as np
import numpy.typing as npt

MAX_CELLS = 25_000_000
"""Largest map in cells (5,000 x 5,000); a larger one is refused (the distance transform
needs about 40 bytes a cell)."""

Origin = Tuple[float, float, float]
"""Pose of the map's corner: x and y in m, yaw in rad."""


@dataclass(frozen=True)
class OccupancyMap:
    """
    Occupied cells of a map, in the layout of ``nav_msgs/OccupancyGrid``.

    Attributes
    ----------
    occupied : ndarray of bool, shape (rows, cols)
        ``occupied[row, col]``; row 0 at the origin.
    resolution : float
        Side of a cell in m.
    origin : (float, float, float)
        The map frame's corner (cell (0, 0)'s outer corner) as x, y in m and yaw in rad.

    Raises
    ------
    ValueError
        For a bad map, with one line naming the problem: an empty grid, more than
        :data:`MAX_CELLS` cells, a resolution that is not a positive finite number, or an
        origin that is not three finite numbers.

    """

    occupied: BoolArray
    resolution: float
    origin: Origin = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        grid = np.asarray(self.occupied)
        if grid.ndim != 2 or grid.shape[0] == 0 or grid.shape[1] == 0:
            raise ValueError(f'the map must have rows and columns, got shape {grid.shape}')
        if grid.size > MAX_CELLS:
            raise ValueError(f'the map has {grid.size} cells ({grid.shape[1]} x '
                             f'{grid.shape[0]}); at most {MAX_CELLS} are planned on')
        resolution = float(self.resolution)
        if not (math.isfinite(resolution) and resolution > 0.0):
            raise ValueError(f'the map resolution must be a positive number of m, got '
                             f'{self.resolution!r}')
        try:
            origin = tuple(float(v) for v in self.origin)
        except (TypeError, ValueError):
            raise ValueError(f'the map origin must be (x, y, yaw), got {self.origin!r}')
        if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
            raise ValueError(f'the map origin must be three finite numbers (x, y, yaw), got '
                             f'{self.origin!r}')
        cells = np.array(grid, dtype=bool)
        cells.setflags(write=False)
        object.__setattr__(self, 'occupied', cells)
        object.__setattr__(self, 'resolution', resolution)
        object.__setattr__(self, 'origin', origin)

    @classmethod
    def from_values(cls, values: npt.ArrayLike, resolution: float, origin: Sequence[float],
                    occupied_threshold: int = 65, unknown_is_obstacle: bool = True
                    ) -> 'OccupancyMap':
        """
        Read ``nav_msgs/OccupancyGrid`` values: 0..100 occupancy in percent, -1 unknown.

        Parameters
        ----------
        values : array_like of int, shape (rows, cols)
            Cell values, row 0 at the origin.
        resolution : float
            Cell side in m.
        origin : sequence of float
            ``(x, y, yaw)`` of the map frame (m, m, rad).
        occupied_threshold : int
            A value at or above it is occupied.
        unknown_is_obstacle : bool
            Whether -1 (unknown) is occupied; when false, the unknown cells that touch an
            occupied cell are occupied all the same (:func:`unknown_beside_walls`).

        Returns
        -------
        OccupancyMap

        Raises
        ------
        ValueError
            For values outside -1..100 (naming the first one and its cell), or a bad map.

        """
        grid = np.asarray(values)
        if grid.ndim != 2:
            raise ValueError(f'the map values must form rows and columns, got shape '
                             f'{grid.shape}')
        bad = (grid < -1) | (grid > 100)
        if bad.any():
            row, col = (int(v) for v in np.argwhere(bad)[0])
            raise ValueError(f'map values must lie in -1..100, got {int(grid[row, col])} at '
                             f'row {row}, column {col}')
        occupied = grid >= occupied_threshold
        unknown = grid == -1
        occupied |= unknown if unknown_is_obstacle else unknown_beside_walls(unknown, occupied)
        return cls(occupied, resolution, tuple(origin))  # type: ignore[arg-type]

    @property
    def shape(self) -> Tuple[int, int]:
        """Return (rows, cols)."""
        return self.occupied.shape[0], self.occupied.shape[1]

    def to_map(self, p: complex) -> complex:
        """Return the point ``p`` (world frame, m) in the map frame."""
        x, y, yaw = self.origin
        return (p - complex(x, y)) * complex(math.cos(yaw), -math.sin(yaw))

    def to_world(self, m: complex) -> complex:
        """Return the map-frame point ``m`` (m) in the world frame."""
        x, y, yaw = self.origin
        return m * complex(math.cos(yaw), math.sin(yaw)) + complex(x, y)

    def contains(self, p: complex) -> bool:
        """Whether ``p`` (world frame) lies on the map."""
        m = self.to_map(p)
        rows, cols = self.shape
        return (0.0 <= m.real <= cols * self.resolution
                and 0.0 <= m.imag <= rows * self.resolution)

    def extent(self) -> Tuple[float, float, float, float]:
        """Return the world-frame bounding box ``(xmin, ymin, xmax, ymax)`` of the map in m."""
        rows, cols = self.shape
        w, h = cols * self.resolution, rows * self.resolution
        corners = [self.to_world(c)
                   for c in (0j, complex(w, 0.0), complex(w, h), complex(0.0, h))]
        xs, ys = [c.real for c in corners], [c.imag for c in corners]
        return min(xs), min(ys), max(xs), max(ys)

    def describe(self) -> str:
        """One line for messages: size, resolution, origin."""
        rows, cols = self.shape
        x, y, yaw = self.origin
        return (f'{cols} x {rows} cells of {self.resolution:g} m at ({x:g}, {y:g}, yaw '
                f'{yaw:g})')


def _dilate8(mask: BoolArray) -> BoolArray:
    """Cells 8-connected to ``mask`` (itself included)."""
    out = mask.copy()
    out[1:, :] |= mask[:-1, :]
    out[:-1, :] |= mask[1:, :]
    grown = out.copy()
    grown[:, 1:] |= out[:, :-1]
    grown[:, :-1] |= out[:, 1:]
    return grown


def unknown_beside_walls(unknown: BoolArray, occupied: BoolArray) -> BoolArray:
    """
    Return the unknown cells that touch an occupied cell: the hidden side of a wall.

    Parameters
    ----------
    unknown, occupied : ndarray of bool, shape (rows, cols)
        The unknown cells (value -1) and the occupied ones (at or above the threshold).

    Returns
    -------
    ndarray of bool, shape (rows, cols)
        ``unknown`` cells with an occupied cell among their 8 neighbours (edge or corner);
        the cells outside the map do not count.

    Examples
    --------
    >>> unknown = np.array([[1, 1, 0, 1]], dtype=bool)
    >>> occupied = np.array([[0, 0, 1, 0]], dtype=bool)
    >>> unknown_beside_walls(unknown, occupied).astype(int).tolist()
    [[0, 1, 0, 1]]

    """
    return unknown & _dilate8(occupied)


class PreparedMap:
    """
    An occupancy map with its distance transform, made once and planned on many times.

    Building it costs the distance transform (about 0.2 s for a million cells); the node
    builds it when a map arrives and every plan reuses it.

    Parameters
    ----------
    grid : OccupancyMap
        The map.

    """

    def __init__(self, grid: OccupancyMap) -> None:
        self.grid = grid
        rows, cols = grid.shape
        framed = np.ones((rows + 2, cols + 2), dtype=bool)     # outside the map: occupied
        framed[1:-1, 1:-1] = grid.occupied
        self.occupied = framed
        self.boundary = framed & _dilate8(~framed)
        index_type = np.int16 if max(rows, cols) + 2 < 32767 else np.int32
        distance, nearest = edt_indices(framed, np.float32, index_type)
        distance *= np.float32(grid.resolution)
        self.distance = distance
        # In float32 the distance is rounded twice (the square root, the scaling), each by
        # at most half an ulp: lower bounds give up two ulps of the largest value.
        largest = float(distance.max()) if distance.size else 0.0
        self.rounding = largest * 2.0 ** -22 + 1e-12
        self.nearest_row = nearest[0]
        self.nearest_col = nearest[1]
