"""
The occupancy grid under a plan's picture: occupied cells dark, unknown grey, free white.

A :class:`MapLayer` is what a picture needs of a map: every cell classed as free, unknown or
occupied by the planner's rule (a value at or above ``occupied_threshold`` is occupied; -1
is unknown, an obstacle or not by ``unknown_is_obstacle``), the resolution and the origin.
:func:`draw_map_layer` draws it into matplotlib axes in world coordinates, the map turned by
its origin's yaw. A map larger than the picture's pixels is first reduced by blocks in which
an occupied cell wins over an unknown one and an unknown one over a free one, so that thin
walls never vanish from a small picture.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Optional, Tuple, TYPE_CHECKING, Union

from apf_dwa_planner.core.grid import DEFAULT_OCCUPIED_THRESHOLD
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.tools.map_io import MapFile
import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:  # matplotlib is optional at run time (the ``plot`` extra)
    from matplotlib.axes import Axes

FREE, UNKNOWN, OCCUPIED = 0, 1, 2
"""Classes of a cell in :attr:`MapLayer.classes`."""

OCCUPIED_CELL_COLOUR = '#3b3b3b'
"""Occupied cells (the obstacle fill of the circle scenes)."""
UNKNOWN_OBSTACLE_COLOUR = '#9e9e9e'
"""Unknown cells that are obstacles (``unknown_is_obstacle``)."""
UNKNOWN_FREE_COLOUR = '#d9d9d9'
"""Unknown cells that are free (``unknown_is_obstacle`` false)."""

MAX_IMAGE_CELLS = 1200
"""Largest side in cells drawn as it is; a larger map is reduced by blocks first."""

GridLike = Union['MapLayer', MapFile, OccupancyMap]
"""What a picture takes as its map."""


@dataclass(frozen=True)
class MapLayer:
    """
    A map as a picture shows it.

    Attributes
    ----------
    classes : ndarray of uint8, shape (rows, cols)
        :data:`FREE`, :data:`UNKNOWN` or :data:`OCCUPIED` per cell; row 0 at the origin.
    resolution : float
        Cell side in m.
    origin : (float, float, float)
        ``(x, y, yaw)`` of cell (0, 0)'s outer corner (m, m, rad).
    unknown_is_obstacle : bool
        Whether the planner takes unknown cells as obstacles (they are drawn darker then).

    """

    classes: npt.NDArray[np.uint8]
    resolution: float
    origin: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    unknown_is_obstacle: bool = True

    @classmethod
    def from_values(cls, values: npt.ArrayLike, resolution: float,
                    origin: Tuple[float, float, float] = (0.0, 0.0, 0.0),
                    occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
                    unknown_is_obstacle: bool = True) -> 'MapLayer':
        """
        Class OccupancyGrid values (-1..100, row 0 at the origin) by the planner's rule.

        Parameters
        ----------
        values : array_like of int, shape (rows, cols)
            The cell values.
        resolution : float
            Cell side in m.
        origin : (float, float, float)
            The map's origin.
        occupied_threshold : int
            A value at or above it is occupied.
        unknown_is_obstacle : bool
            Whether -1 is an obstacle.

        Returns
        -------
        MapLayer

        """
        grid = np.asarray(values)
        occupied = OccupancyMap.from_values(grid, resolution, origin, occupied_threshold,
                                            unknown_is_obstacle).occupied
        classes = np.full(grid.shape, FREE, dtype=np.uint8)
        classes[grid == -1] = UNKNOWN
        classes[occupied & (grid != -1)] = OCCUPIED
        return cls(classes, float(resolution), _origin(origin), bool(unknown_is_obstacle))

    @property
    def shape(self) -> Tuple[int, int]:
        """Return (rows, cols)."""
        return int(self.classes.shape[0]), int(self.classes.shape[1])

    def corners(self) -> npt.NDArray[np.float64]:
        """Return the world corners of the map, shape (4, 2) in m, cell (0, 0)'s first."""
        rows, cols = self.shape
        x, y, yaw = self.origin
        local = np.array([[0.0, 0.0], [cols, 0.0], [cols, rows], [0.0, rows]]) * self.resolution
        turn = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
        return local @ turn.T + np.array([x, y])


def _origin(origin: Tuple[float, ...]) -> Tuple[float, float, float]:
    x, y, yaw = (float(v) for v in origin)
    return x, y, yaw


def as_layer(grid: GridLike, occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD,
             unknown_is_obstacle: bool = True) -> MapLayer:
    """
    Return the layer of a map given as a layer, a map file or a core occupancy map.

    Parameters
    ----------
    grid : MapLayer, MapFile or OccupancyMap
        The map. A :class:`~apf_dwa_planner.tools.map_io.MapFile` is classed with the two
        rule parameters; an :class:`~apf_dwa_planner.core.grid.OccupancyMap` knows only
        occupied and free cells.
    occupied_threshold : int
        For a map file: a value at or above it is occupied.
    unknown_is_obstacle : bool
        For a map file: whether -1 is an obstacle.

    Returns
    -------
    MapLayer

    """
    if isinstance(grid, MapLayer):
        return grid
    if isinstance(grid, MapFile):
        return MapLayer.from_values(grid.values, grid.resolution, grid.origin,
                                    occupied_threshold, unknown_is_obstacle)
    classes = np.where(grid.occupied, OCCUPIED, FREE).astype(np.uint8)
    return MapLayer(classes, grid.resolution, _origin(grid.origin), True)


def reduce_classes(classes: npt.NDArray[np.uint8], limit: int = MAX_IMAGE_CELLS
                   ) -> Tuple[npt.NDArray[np.uint8], int]:
    """
    Reduce a class grid by square blocks until no side exceeds ``limit`` cells.

    Parameters
    ----------
    classes : ndarray of uint8, shape (rows, cols)
        Cell classes.
    limit : int
        Largest side wanted.

    Returns
    -------
    tuple of (ndarray, int)
        The reduced grid (a block's class is its largest: occupied over unknown over free;
        the last blocks of a row or column may be partial) and the block side in cells (1:
        not reduced).

    """
    rows, cols = classes.shape
    block = max(1, math.ceil(max(rows, cols) / limit))
    if block == 1:
        return classes, 1
    padded = np.zeros((math.ceil(rows / block) * block, math.ceil(cols / block) * block),
                      dtype=np.uint8)
    padded[:rows, :cols] = classes
    blocks = padded.reshape(padded.shape[0] // block, block, padded.shape[1] // block, block)
    return blocks.max(axis=(1, 3)), block


def draw_map_layer(axes: 'Axes', layer: MapLayer, *, label: bool = True,
                   zorder: float = 0.5) -> None:
    """
    Draw a map into axes in world coordinates, turned by the origin's yaw, and outline it.

    Parameters
    ----------
    axes : matplotlib.axes.Axes
        Where to draw (data coordinates in m).
    layer : MapLayer
        The map.
    label : bool
        Add legend entries for the occupied and unknown cells present.
    zorder : float
        Drawing order of the image (paths and markers lie above 1).

    """
    from matplotlib.colors import to_rgba
    from matplotlib.patches import Polygon
    from matplotlib.patches import Rectangle
    from matplotlib.transforms import Affine2D

    unknown = UNKNOWN_OBSTACLE_COLOUR if layer.unknown_is_obstacle else UNKNOWN_FREE_COLOUR
    colours = [to_rgba('white'), to_rgba(unknown), to_rgba(OCCUPIED_CELL_COLOUR)]
    palette = np.rint(np.array(colours) * 255.0).astype(np.uint8)
    reduced, block = reduce_classes(layer.classes)
    side = layer.resolution * block
    x, y, yaw = layer.origin
    place = Affine2D().rotate(yaw).translate(x, y) + axes.transData
    axes.imshow(palette[reduced], origin='lower', interpolation='nearest', zorder=zorder,
                extent=(0.0, reduced.shape[1] * side, 0.0, reduced.shape[0] * side),
                transform=place)
    axes.add_patch(Polygon(layer.corners(), closed=True, fill=False, edgecolor='black',
                           lw=0.8, zorder=zorder + 0.1))
    if not label:
        return
    present = np.bincount(reduced.ravel(), minlength=3)
    entries = [(OCCUPIED, OCCUPIED_CELL_COLOUR, 'occupied cells'),
               (UNKNOWN, unknown, 'unknown cells' + (' (obstacles)' if layer.unknown_is_obstacle
                                                     else ' (free)'))]
    origin_xy = (float(layer.corners()[0, 0]), float(layer.corners()[0, 1]))
    for kind, colour, text in entries:
        if present[kind]:
            # A patch of no size at the map's corner: a legend entry, nothing drawn.
            axes.add_patch(Rectangle(origin_xy, 0.0, 0.0, facecolor=colour,
                                     edgecolor='black', lw=0.5, label=text))


def map_extent(layer: Optional[MapLayer]) -> Optional[Tuple[float, float, float, float]]:
    """Return the world bounding box ``(xmin, ymin, xmax, ymax)`` of a layer, or None."""
    if layer is None:
        return None
    corners = layer.corners()
    low, high = corners.min(axis=0), corners.max(axis=0)
    return float(low[0]), float(low[1]), float(high[0]), float(high[1])
