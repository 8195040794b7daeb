"""
map_server maps (a YAML file and its PGM, PNG or BMP image) read by map_server's rules.

:func:`load_map` reads a map the way ROS 2 Nav2's ``nav2_map_server`` does (``loadMapYaml``
and ``loadMapFromFile`` of ``map_io.cpp``) and returns a :class:`MapFile`: the
``nav_msgs/OccupancyGrid`` values the map server would publish, its resolution and origin.
:meth:`MapFile.occupancy` turns them into the planner's
:class:`~apf_dwa_planner.core.grid.OccupancyMap` with the node's rule (``occupied_threshold``,
``unknown_is_obstacle``).

The YAML file
-------------
``image``, ``resolution``, ``origin`` ``[x, y, yaw]``, ``negate`` (0/1 or a bool),
``occupied_thresh`` and ``free_thresh`` are required; ``mode`` (``trinary``, ``scale`` or
``raw``, any case) defaults to ``trinary``; other keys are ignored, as map_server does. A
relative ``image`` is relative to the YAML file's folder. map_server does not check the
thresholds; here they must satisfy its map saver's rule ``0 <= free_thresh <
occupied_thresh <= 1``.

The pixels
----------
Nav2 decodes with GraphicsMagick on 16-bit quanta; :mod:`~apf_dwa_planner.tools.images`
reads the image with Pillow and gives the same numbers for every image map_saver writes (the
rare kinds it rounds to 8 bits a sample are listed there). The rules are this module's; per
pixel:

* ``shade`` is the mean of R, G and B over 65535 (grey counts as R = G = B); in trinary mode
  an image with alpha (grey + alpha, RGBA, ``tRNS``) averages the opacity in as a fourth
  channel;
* ``occ = shade`` with ``negate``, else ``1 - shade`` (8-bit grey ``v``: ``(255 - v) / 255``);
* trinary: ``occ > occupied_thresh`` gives 100, else ``occ < free_thresh`` 0, else -1;
* scale: a pixel that is not fully opaque is -1; otherwise as trinary, but between the
  thresholds ``rint(100 (occ - free_thresh) / (occupied_thresh - free_thresh))``;
* raw: ``round(255 shade)`` when it is at most 100, else -1 (no negate, no alpha);
* image row 0 is the top of the picture and the last row of the grid: grid row 0 is the
  bottom row of the image, and ``origin`` is the pose of the bottom-left pixel's outer corner.

Every problem is a :class:`MapFileError` (a :class:`ValueError`) with one line naming the
file. :func:`~apf_dwa_planner.tools.map_save.save_map` writes a grid the way Nav2's map saver
does, for fixtures and for the example map shipped in ``apf_dwa_planner/tools/data``
(:func:`example_map_path`).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path
from typing import Mapping, Optional, Tuple

from apf_dwa_planner.core.grid import ValueGrid
from apf_dwa_planner.tools.images import DecodedImage
from apf_dwa_planner.tools.images import PathLike
from apf_dwa_planner.tools.images import QUANTUM_MAX
from apf_dwa_planner.tools.images import read_image
import numpy as np
import numpy.typing as npt
import yaml

Int8Array = npt.NDArray[np.int8]
Origin = Tuple[float, float, float]

MODES: Tuple[str, ...] = ('trinary', 'scale', 'raw')
"""The values of a map YAML's ``mode``."""

REQUIRED_KEYS: Tuple[str, ...] = (
    'image', 'resolution', 'origin', 'negate', 'occupied_thresh', 'free_thresh')
"""Keys a map YAML must have."""

EXAMPLE_MAP = 'example'
"""The name that stands for the example map (``apf-dwa-plan --map example``)."""

EXAMPLE_START: Tuple[float, float] = (28.6, 15.7)
"""A start in the example office (m), in the east end of the north row of rooms."""

EXAMPLE_GOAL: Tuple[float, float] = (12.1, 18.8)
"""A goal in the example office (m), in a room of the north row further west."""

_DATA = Path(__file__).resolve().parent / 'data'


class MapFileError(ValueError):
    """A map file that cannot be used; the one-line message names the file and the problem."""


@dataclass(frozen=True)
class MapYaml:
    """
    The checked contents of a map_server YAML file.

    Attributes
    ----------
    path : str
        The YAML file.
    image : str
        The image file, resolved against the YAML file's folder.
    resolution : float
        Cell side in m.
    origin : (float, float, float)
        ``(x, y, yaw)`` of the bottom-left pixel's outer corner (m, m, rad).
    negate : bool
        Whether white means occupied.
    occupied_thresh, free_thresh : float
        Thresholds on the occupancy probability.
    mode : str
        ``'trinary'``, ``'scale'`` or ``'raw'``.

    """

    path: str
    image: str
    resolution: float
    origin: Origin
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str = 'trinary'


@dataclass(frozen=True)
class MapFile(ValueGrid):
    """
    A map as ``nav_msgs/OccupancyGrid`` would carry it.

    Attributes
    ----------
    values : ndarray of int8, shape (rows, cols)
        Cell values: 100 occupied, 0 free, -1 unknown, 1..99 in scale mode; row 0 at the
        origin (the bottom of the image), so ``values.ravel()`` is the message's ``data``.
    resolution : float
        Cell side in m.
    origin : (float, float, float)
        ``(x, y, yaw)`` of cell (0, 0)'s outer corner (m, m, rad).
    name : str
        A name for messages and pictures (the YAML file's stem).
    source : MapYaml or None
        The YAML the map was read from.

    """

    values: Int8Array
    resolution: float
    origin: Origin = (0.0, 0.0, 0.0)
    name: str = 'map'
    source: Optional[MapYaml] = None

    def __post_init__(self) -> None:
        values = np.array(self.values, dtype=np.int8)
        if values.ndim != 2:
            raise ValueError(f'map values must form rows and columns, got shape '
                             f'{values.shape}')
        values.setflags(write=False)
        object.__setattr__(self, 'values', values)
        object.__setattr__(self, 'resolution', float(self.resolution))
        x, y, yaw = (float(v) for v in self.origin)
        object.__setattr__(self, 'origin', (x, y, yaw))

    @property
    def shape(self) -> Tuple[int, int]:
        """Return (rows, cols)."""
        return int(self.values.shape[0]), int(self.values.shape[1])

    def counts(self) -> Tuple[int, int, int]:
        """Return the numbers of cells that are 100 (occupied), -1 (unknown) and the rest."""
        occupied = int(np.count_nonzero(self.values == 100))
        unknown = int(np.count_nonzero(self.values == -1))
        return occupied, unknown, self.values.size - occupied - unknown

    def details(self) -> str:
        """Size, resolution, origin and cell counts, for messages."""
        rows, cols = self.shape
        x, y, yaw = self.origin
        occupied, unknown, _ = self.counts()
        return (f'{cols} x {rows} cells of {self.resolution:g} m, origin ({x:g}, {y:g}, yaw '
                f'{yaw:g}), {occupied} occupied, {unknown} unknown')

    def describe(self) -> str:
        """One line for messages: the name and :meth:`details`."""
        return f'map {self.name}: {self.details()}'


def example_map_path() -> Path:
    """
    Return the example map's YAML file, ``office.yaml`` beside this module.

    The office is ``apf_dwa_planner.tools.maps.office(1)``, 30 x 20 m at 0.05 m, in a band of
    1 m of unknown space as a SLAM map has, saved as a trinary PGM by
    ``save_map(path, np.pad(office(1).values, 20, constant_values=-1), resolution=0.05,
    origin=(-1.0, -1.0, 0.0))``; :data:`EXAMPLE_START` and :data:`EXAMPLE_GOAL` are a start
    and a goal on it. ``ros2 run nav2_map_server map_server --ros-args -p
    yaml_filename:=<this file>`` serves it.

    Returns
    -------
    Path
        The file (in the source tree, the installed wheel or colcon's install space).

    """
    return _DATA / 'office.yaml'


def resolve_map(argument: PathLike) -> Path:
    """Return the map YAML an argument names: :data:`EXAMPLE_MAP` or a path."""
    return example_map_path() if os.fspath(argument) == EXAMPLE_MAP else Path(argument)


def _number(doc: Mapping[str, object], key: str, where: str) -> float:
    value = doc[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise MapFileError(f'{where}: {key} must be a number, got {value!r}')
    if not math.isfinite(float(value)):
        raise MapFileError(f'{where}: {key} must be finite, got {value!r}')
    return float(value)


def check_thresholds(occupied: float, free: float, where: str = 'thresholds') -> None:
    """
    Check ``0 <= free < occupied <= 1`` (the rule of Nav2's map saver).

    Raises
    ------
    MapFileError
        Naming the threshold at fault, prefixed with ``where``.

    """
    if not (math.isfinite(occupied) and math.isfinite(free)):
        raise MapFileError(f'{where}: the thresholds must be finite numbers')
    if occupied > 1.0:
        raise MapFileError(f'{where}: occupied_thresh must be 1.0 or less, got {occupied:g}')
    if free < 0.0:
        raise MapFileError(f'{where}: free_thresh must be 0.0 or greater, got {free:g}')
    if not free < occupied:
        raise MapFileError(f'{where}: free_thresh ({free:g}) must be smaller than '
                           f'occupied_thresh ({occupied:g})')


def read_map_yaml(path: PathLike) -> MapYaml:
    """
    Read and check a map_server YAML file.

    Parameters
    ----------
    path : str or os.PathLike
        The YAML file.

    Returns
    -------
    MapYaml
        Its checked contents, ``image`` resolved against the file's folder.

    Raises
    ------
    MapFileError
        When the file cannot be read or parsed, a key is missing or a value is bad.

    """
    name = os.fspath(path)
    where = f'map YAML {name!r}'
    try:
        with open(name, 'rb') as stream:
            doc = yaml.safe_load(stream)
    except OSError as error:
        raise MapFileError(f'cannot read map YAML {name!r}: {error.strerror}') from None
    except yaml.YAMLError as error:
        raise MapFileError(f'{where} is not valid YAML: {" ".join(str(error).split())}'
                           ) from None
    if not isinstance(doc, dict):
        raise MapFileError(f'{where} must be a mapping of keys, got {type(doc).__name__}')
    missing = [key for key in REQUIRED_KEYS if key not in doc]
    if missing:
        raise MapFileError(f'{where} is missing key(s): {", ".join(missing)}')
    image = doc['image']
    if not isinstance(image, str) or not image:
        raise MapFileError(f'{where}: image must be a non-empty file name, got {image!r}')
    if not os.path.isabs(image):
        image = os.path.join(os.path.dirname(os.path.abspath(name)), image)
    resolution = _number(doc, 'resolution', where)
    if not resolution > 0.0:
        raise MapFileError(f'{where}: resolution must be positive, got {resolution:g}')
    origin = doc['origin']
    if not isinstance(origin, (list, tuple)) or len(origin) != 3:
        raise MapFileError(f'{where}: origin must be a list [x, y, yaw] of 3 numbers, got '
                           f'{origin!r}')
    x, y, yaw = (_number({'origin': v}, 'origin', where) for v in origin)
    negate = doc['negate']
    if not isinstance(negate, (bool, int)):
        raise MapFileError(f'{where}: negate must be 0, 1, true or false, got {negate!r}')
    occupied = _number(doc, 'occupied_thresh', where)
    free = _number(doc, 'free_thresh', where)
    check_thresholds(occupied, free, where)
    mode = doc.get('mode', 'trinary')
    if not isinstance(mode, str) or mode.lower() not in MODES:
        raise MapFileError(f'{where}: unknown mode {mode!r} (expected trinary, scale or raw)')
    return MapYaml(path=name, image=image, resolution=resolution, origin=(x, y, yaw),
                   negate=bool(negate), occupied_thresh=occupied, free_thresh=free,
                   mode=mode.lower())


def load_map(path: PathLike) -> MapFile:
    """
    Load a map_server map: the YAML file and its image, decoded by map_server's rules.

    Parameters
    ----------
    path : str or os.PathLike
        The YAML file (:data:`EXAMPLE_MAP` for the example office).

    Returns
    -------
    MapFile
        The OccupancyGrid values (row 0 at the bottom of the image), resolution, origin.

    Raises
    ------
    MapFileError
        For a bad YAML file or an unreadable, unsupported or corrupt image.

    """
    meta = read_map_yaml(resolve_map(path))
    try:
        image = read_image(meta.image)
    except ValueError as error:
        raise MapFileError(str(error)) from None
    values = decode_pixels(image, meta.mode, meta.negate, meta.occupied_thresh,
                           meta.free_thresh)
    return MapFile(values, meta.resolution, meta.origin, Path(meta.path).stem, meta)


def decode_occupancy(image_path: PathLike, *, mode: str = 'trinary', negate: bool = False,
                     occupied_thresh: float = 0.65, free_thresh: float = 0.25) -> Int8Array:
    """
    Turn an image file into OccupancyGrid values by map_server's rules.

    Parameters
    ----------
    image_path : str or os.PathLike
        PGM, PPM, PBM, PNG or BMP file.
    mode : {'trinary', 'scale', 'raw'}
        How pixels become values.
    negate : bool
        Whether white means occupied.
    occupied_thresh, free_thresh : float
        Thresholds on the occupancy probability, ``0 <= free < occupied <= 1``.

    Returns
    -------
    ndarray of int8, shape (height, width)
        Values, row 0 at the bottom of the image.

    Raises
    ------
    MapFileError
        For an unknown mode, bad thresholds or an unreadable image.

    """
    if not isinstance(mode, str) or mode.lower() not in MODES:
        raise MapFileError(f'unknown mode {mode!r} (expected trinary, scale or raw)')
    check_thresholds(float(occupied_thresh), float(free_thresh))
    try:
        image = read_image(image_path)
    except ValueError as error:
        raise MapFileError(str(error)) from None
    return decode_pixels(image, mode.lower(), bool(negate), float(occupied_thresh),
                         float(free_thresh))


def decode_pixels(image: DecodedImage, mode: str, negate: bool, occupied_thresh: float,
                  free_thresh: float) -> Int8Array:
    """
    Apply map_server's per-pixel rules (see the module docstring) to a decoded image.

    Parameters
    ----------
    image : DecodedImage
        Quanta, row 0 at the top.
    mode : str
        ``'trinary'``, ``'scale'`` or ``'raw'``.
    negate : bool
        Whether white means occupied.
    occupied_thresh, free_thresh : float
        The thresholds.

    Returns
    -------
    ndarray of int8, shape (height, width)
        Values, row 0 at the bottom.

    """
    # The sum of R, G and B (grey three times) in float64 like map_server's double
    # accumulator, divided in the same order.
    total = image.color.sum(axis=2, dtype=np.float64)
    if image.color.shape[2] == 1:
        total *= 3
    if mode == 'trinary' and image.alpha is not None:
        shade = (total + image.alpha) / 4 / QUANTUM_MAX
    else:
        shade = total / 3 / QUANTUM_MAX
    if mode == 'raw':
        level = np.floor(shade * 255 + 0.5)                  # std::round of a shade >= 0
        return np.where(level <= 100, level, -1).astype(np.int8)[::-1].copy()
    occ = shade if negate else 1.0 - shade
    if mode == 'trinary':
        cells = np.full(occ.shape, -1, dtype=np.int8)
    else:
        scaled = np.rint((occ - free_thresh) / (occupied_thresh - free_thresh) * 100.0)
        cells = np.clip(scaled, -1, 100).astype(np.int8)
    cells[occ < free_thresh] = 0
    cells[occupied_thresh < occ] = 100
    if mode == 'scale' and image.alpha is not None:
        cells[image.alpha != QUANTUM_MAX] = -1
    return cells[::-1].copy()
