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
  nearest cell comes from an exact Euclidean distance transform (scipy's, in
  :mod:`~apf_dwa_planner.core.distance`). A wall is one obstacle, not hundreds of cells, so the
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
import os
import sys
import threading
import time
from typing import Any, Callable, Dict, Optional, Sequence, Tuple

from apf_dwa_planner.core.distance import nearest_occupied
from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.mapexact import boundary_cells
from apf_dwa_planner.core.memo import Memo
import numpy as np
import numpy.typing as npt

MAX_CELLS = 25_000_000
"""Largest map in cells (5,000 x 5,000); a larger one is refused (a prepared map keeps about
11 bytes a cell and needs about 17 at its peak, as ``make bench-prep`` measures)."""

Origin = Tuple[float, float, float]
"""Pose of the map's corner: x and y in m, yaw in rad."""

DEFAULT_OCCUPIED_THRESHOLD = 65
"""A value (0..100, percent) at or above it is occupied unless told otherwise: map_server's
``occupied_thresh`` of 0.65 on the same scale."""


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
                    occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
                    unknown_is_obstacle: bool = True) -> 'OccupancyMap':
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

    def frame(self) -> Tuple[complex, complex, complex]:
        """
        Return the map frame as complex numbers: its origin, and the rotations both ways.

        Returns
        -------
        origin : complex
            ``x + 1j * y`` of the origin in m.
        to_map, to_world : complex
            ``exp(-1j * yaw)`` and ``exp(1j * yaw)``: a world point ``p`` is
            ``(p - origin) * to_map`` in the map frame, a map point ``m`` is
            ``m * to_world + origin`` in the world.

        """
        x, y, yaw = self.origin
        return (complex(x, y), complex(math.cos(yaw), -math.sin(yaw)),
                complex(math.cos(yaw), math.sin(yaw)))

    def to_map(self, p: complex) -> complex:
        """Return the point ``p`` (world frame, m) in the map frame."""
        origin, to_map, _ = self.frame()
        return (p - origin) * to_map

    def to_world(self, m: complex) -> complex:
        """Return the map-frame point ``m`` (m) in the world frame."""
        origin, _, to_world = self.frame()
        return m * to_world + origin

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


class ValueGrid:
    """
    A map given as ``nav_msgs/OccupancyGrid`` values, with the one conversion to occupancy.

    The classes that hold a map's values (the node's map message, a map_server file, a map
    drawn in code) inherit :meth:`occupancy` from here. They provide ``values`` (int8, shape
    (rows, cols), row 0 at the origin), ``resolution`` (m) and ``origin`` (x, y, yaw).
    """

    values: npt.NDArray[np.int8]
    resolution: float
    origin: Origin

    def occupancy(self, occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
                  unknown_is_obstacle: bool = True) -> OccupancyMap:
        """
        Return the cells the planner treats as obstacles (:meth:`OccupancyMap.from_values`).

        Parameters
        ----------
        occupied_threshold : int
            The node's parameter of the same name: a value at or above it is occupied.
        unknown_is_obstacle : bool
            The node's parameter of the same name: whether -1 (unknown) is occupied.

        Returns
        -------
        OccupancyMap

        Raises
        ------
        ValueError
            When the core refuses the map (values, size, resolution, origin).

        """
        return OccupancyMap.from_values(self.values, self.resolution, self.origin,
                                        occupied_threshold, unknown_is_obstacle)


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


class PreparationTimeout(TimeoutError):
    """
    :meth:`PreparedMap.prepare` gave up: its deadline passed before the map was ready.

    Attributes
    ----------
    shape : (int, int)
        Rows and columns of the map.
    overrun : float
        How late, in s, the call returned past its deadline.

    """

    def __init__(self, shape: Tuple[int, int], overrun: float) -> None:
        super().__init__(f'the deadline passed while preparing the map of {shape[1]} x '
                         f'{shape[0]} cells (its distance transform)')
        self.shape = shape
        self.overrun = overrun


def _step_aside() -> None:
    """Raise the calling thread's nice value by 10 (Linux only; threads it starts inherit it)."""
    if not sys.platform.startswith('linux'):
        return
    try:
        thread = threading.get_native_id()
        nice = os.getpriority(os.PRIO_PROCESS, thread)
        os.setpriority(os.PRIO_PROCESS, thread, min(19, nice + 10))
    except OSError:                                # not allowed here: run as it is
        pass


class PreparedMap:
    """
    An occupancy map with its distance transform, made once and planned on many times.

    Building it costs the distance transform (``make bench-prep`` measures it: about 0.1 s
    for 1,000 x 1,700 cells); the node builds it when a map arrives and every plan reuses
    it. :meth:`prepare` builds it under a deadline.

    Parameters
    ----------
    grid : OccupancyMap
        The map.

    Attributes
    ----------
    grid : OccupancyMap
        The map.
    occupied : ndarray of bool, shape (rows + 2, cols + 2)
        The map framed by a ring of occupied cells (outside the map is occupied); the
        *framed* cell ``(r, c)`` is the map's cell ``(r - 1, c - 1)``.
    boundary : ndarray of bool, shape (rows + 2, cols + 2)
        Framed cells that are occupied and have a free 8-neighbour.
    distance : ndarray of float32, shape (rows + 2, cols + 2)
        Distance in m from each framed cell's centre to the nearest occupied centre
        (:func:`~apf_dwa_planner.core.distance.nearest_occupied`: exact, rounded to float32).
    rounding : float
        A bound in m of the rounding of ``distance`` (``|distance - exact| <= rounding``
        everywhere), which lower bounds subtract.
    nearest_row, nearest_col : ndarray of int16 (int32 beyond 32,764 cells a side)
        Framed row and column of a nearest occupied cell of each framed cell (the cell
        itself when occupied).
    boundary_cells : (ndarray of int, ndarray of complex)
        The flat indices of the framed boundary cells, increasing, and their centres in the
        world frame in m (:func:`~apf_dwa_planner.core.mapexact.boundary_cells`): the exact
        tests of every plan look their discs up there.
    memo : Memo
        What plans on this map derived from it and may reuse (its navigation grids).

    """

    grid: OccupancyMap
    occupied: BoolArray
    boundary: BoolArray
    distance: npt.NDArray[np.float32]
    rounding: float
    nearest_row: npt.NDArray[np.integer]
    nearest_col: npt.NDArray[np.integer]
    boundary_cells: Tuple[npt.NDArray[np.intp], npt.NDArray[np.complex128]]
    memo: Memo

    def __init__(self, grid: OccupancyMap) -> None:
        self._build(grid, None)

    @classmethod
    def prepare(cls, grid: OccupancyMap, deadline: Optional[float] = None) -> 'PreparedMap':
        """
        Build the prepared map, giving up once ``time.perf_counter()`` passes ``deadline``.

        Without a deadline this is the constructor. With one, the work runs in a worker
        thread (scipy's transform releases the GIL, so the caller's clock keeps running) and
        the call returns as soon as the map is ready or the deadline passes, whichever comes
        first. A deadline already past raises at once, before any work. The call returns
        late by the time its thread takes to wake and take the GIL back (``python
        bench/map_prep.py --deadlines`` measures it); on Linux the worker and the
        transform's threads run at a nice value 10 above the caller's, so that on a busy
        machine the caller, not the work it abandons, gets a core at its deadline.

        Parameters
        ----------
        grid : OccupancyMap
            The map.
        deadline : float, optional
            A :func:`time.perf_counter` value.

        Returns
        -------
        PreparedMap
            The same arrays as ``PreparedMap(grid)``.

        Raises
        ------
        PreparationTimeout
            When the deadline passed first. The abandoned worker stops at its next check
            (before each window of the transform, so after at most one window: a few
            hundred rows of the map, tens of ms on the largest maps, or one transform of the
            whole map in the rare case :mod:`~apf_dwa_planner.core.distance` falls back to
            it); it is a daemon thread, keeps nothing, and its arrays are freed when it
            stops. Nothing is cached: the next call starts again.
        Exception
            Whatever the constructor raises, re-raised in the caller's thread.

        """
        if deadline is None:
            return cls(grid)
        shape = grid.shape
        late = time.perf_counter() - deadline
        if late >= 0.0:
            raise PreparationTimeout(shape, late)
        stop = threading.Event()
        done = threading.Event()
        box: Dict[str, Any] = {}
        prepared = cls.__new__(cls)

        def work() -> None:
            try:
                _step_aside()
                prepared._build(grid, stop.is_set)
                box['ok'] = True
            except BaseException as error:             # handed to the caller below
                box['error'] = error
            finally:
                done.set()

        threading.Thread(target=work, name='prepare-map', daemon=True).start()
        if not done.wait(max(0.0, deadline - time.perf_counter())):
            stop.set()
            raise PreparationTimeout(shape, time.perf_counter() - deadline)
        if 'error' in box:
            raise box['error']
        return prepared

    def _build(self, grid: OccupancyMap, cancelled: Optional[Callable[[], bool]]) -> None:
        """Make the arrays (see the class); ``cancelled`` as for ``nearest_occupied``."""
        self.grid = grid
        self.memo = Memo()
        rows, cols = grid.shape
        framed = np.ones((rows + 2, cols + 2), dtype=bool)     # outside the map: occupied
        framed[1:-1, 1:-1] = grid.occupied
        self.occupied = framed
        self.boundary = framed & _dilate8(~framed)
        index_type = np.int16 if max(rows, cols) + 2 < 32767 else np.int32
        self.distance, self.nearest_row, self.nearest_col = nearest_occupied(
            framed, grid.resolution, index_type, cancelled)
        # Each distance is within 3 * 2**-24 of its exact value relative to itself
        # (nearest_occupied): lower bounds give up 2**-22 of the largest.
        largest = float(self.distance.max())
        self.rounding = largest * 2.0 ** -22 + 1e-12
        origin, _, to_world = grid.frame()
        self.boundary_cells = boundary_cells(self.boundary, grid.resolution, to_world, origin)
