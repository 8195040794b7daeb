"""
Writing map_server maps: :func:`save_map` encodes a grid like Nav2's map saver.

The image is written by Pillow as 8-bit grey PGM (binary, ``maxval`` 255), PNG or BMP, the
formats of map_saver's ``image_format``; scale mode adds an alpha channel and needs PNG.
:func:`save_map` made the example office in ``tools/data`` and makes the map fixtures of the
tests.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Optional

from apf_dwa_planner.tools.images import PathLike
from apf_dwa_planner.tools.map_io import check_thresholds
from apf_dwa_planner.tools.map_io import MODES
from apf_dwa_planner.tools.map_io import Origin
import numpy as np
import numpy.typing as npt
from PIL import Image
import yaml

IMAGE_FORMATS = ('pgm', 'png', 'bmp')
"""The image formats :func:`save_map` writes (map_saver's)."""


def write_image(path: PathLike, grey: npt.ArrayLike, alpha: Optional[npt.ArrayLike] = None
                ) -> None:
    """
    Write an 8-bit grey image, with an alpha channel if given; the suffix picks the format.

    Parameters
    ----------
    path : str or os.PathLike
        The file: ``.pgm``, ``.png`` or ``.bmp`` (alpha needs ``.png``).
    grey : array_like of int, shape (height, width)
        Samples in 0..255, row 0 at the top.
    alpha : array_like of int, shape (height, width), optional
        Opacity in 0..255 (255: opaque).

    Raises
    ------
    ValueError
        For an image that is not 2-D, samples outside 0..255, another suffix, or alpha in
        a format other than PNG; nothing is written then.

    """
    pixels = np.asarray(grey)
    suffix = Path(os.fspath(path)).suffix.lower().lstrip('.')
    if pixels.ndim != 2:
        raise ValueError(f'a grey image must be 2-D, got shape {pixels.shape}')
    if suffix not in IMAGE_FORMATS:
        raise ValueError(f'the image must be .pgm, .png or .bmp, got {os.fspath(path)!r}')
    planes = [pixels] if alpha is None else [pixels, np.asarray(alpha)]
    if any(p.size and (int(p.min()) < 0 or int(p.max()) > 255) for p in planes):
        raise ValueError('image samples must be in 0..255')
    if alpha is not None and suffix != 'png':
        raise ValueError('an alpha channel needs a PNG image')
    if alpha is None:
        image = Image.fromarray(pixels.astype(np.uint8))
    else:
        image = Image.fromarray(np.stack(planes, axis=-1).astype(np.uint8))
    image.save(os.fspath(path), format={'pgm': 'PPM'}.get(suffix, suffix.upper()))


def write_map_yaml(path: PathLike, image: str, *, resolution: float, origin: Origin,
                   negate: bool = False, occupied_thresh: float = 0.65,
                   free_thresh: float = 0.196, mode: str = 'trinary') -> None:
    """
    Write a map_server YAML file.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    image : str
        The image file as the YAML names it (relative to its folder, or absolute).
    resolution : float
        Cell side in m.
    origin : (float, float, float)
        ``(x, y, yaw)``.
    negate : bool
        Written as 0 or 1.
    occupied_thresh, free_thresh : float
        The thresholds.
    mode : str
        ``'trinary'``, ``'scale'`` or ``'raw'``.

    """
    doc = {'image': str(image), 'mode': mode, 'resolution': float(resolution),
           'origin': [float(v) for v in origin], 'negate': int(bool(negate)),
           'occupied_thresh': float(occupied_thresh), 'free_thresh': float(free_thresh)}
    with open(path, 'w', encoding='utf-8') as stream:
        yaml.safe_dump(doc, stream, default_flow_style=None, sort_keys=False)


def save_map(path: PathLike, values: npt.ArrayLike, *, resolution: float, origin: Origin,
             mode: str = 'trinary', image_format: str = 'pgm', occupied_thresh: float = 0.65,
             free_thresh: float = 0.25) -> Path:
    """
    Save OccupancyGrid values as a map_server map, encoded like Nav2's map saver.

    Parameters
    ----------
    path : str or os.PathLike
        The YAML file; the image goes beside it with the same stem.
    values : array_like of int, shape (rows, cols)
        Cell values, row 0 at the bottom; values outside 0..100 are unknown.
    resolution : float
        Cell side in m.
    origin : (float, float, float)
        ``(x, y, yaw)``.
    mode : {'trinary', 'scale', 'raw'}
        Trinary: a value at most ``free_thresh`` (in %) is grey 254, at least
        ``occupied_thresh`` 0, others and unknown 205, and the YAML gets the thresholds 0.65
        and 0.196 that read these greys back as 100, 0 and -1 (as the map saver writes
        since ros-navigation/navigation2#5278). Scale: grey ``255 (100 - value) / 100``,
        unknown transparent (PNG only). Raw: grey = value, unknown 255.
    image_format : {'pgm', 'png', 'bmp'}
        The image's format.
    occupied_thresh, free_thresh : float
        Thresholds (how trinary classifies; written to the YAML in the other modes).

    Returns
    -------
    Path
        The image file written.

    Raises
    ------
    ValueError
        For values that are not 2-D, an unknown mode or format, scale mode without PNG, or
        bad thresholds; nothing is written then.

    """
    cells = np.asarray(values)
    if cells.ndim != 2:
        raise ValueError(f'map values must be 2-D, got shape {cells.shape}')
    if mode not in MODES:
        raise ValueError(f'unknown mode {mode!r} (expected trinary, scale or raw)')
    if image_format not in IMAGE_FORMATS:
        raise ValueError(f'image_format must be pgm, png or bmp, got {image_format!r}')
    if mode == 'scale' and image_format != 'png':
        raise ValueError('scale mode needs transparency: use image_format png')
    check_thresholds(float(occupied_thresh), float(free_thresh))
    top_down = cells[::-1].astype(np.int64)
    unknown = (top_down < 0) | (top_down > 100)
    alpha: Optional[npt.NDArray[np.int64]] = None
    thresholds = (float(occupied_thresh), float(free_thresh))
    if mode == 'trinary':
        grey = np.full(top_down.shape, 205, dtype=np.int64)
        grey[top_down <= int(np.rint(free_thresh * 100.0))] = 254
        grey[top_down >= int(np.rint(occupied_thresh * 100.0))] = 0
        grey[unknown] = 205
        thresholds = (0.65, 0.196)
    elif mode == 'scale':
        grey = np.rint((100.0 - top_down) / 100.0 * 255.0).astype(np.int64)
        grey[unknown] = 128
        alpha = np.where(unknown, 0, 255)
    else:
        grey = np.where(unknown, 255, top_down)
    image_path = Path(os.fspath(path)).with_suffix('.' + image_format)
    write_image(image_path, grey, alpha)
    write_map_yaml(path, image_path.name, resolution=resolution, origin=origin,
                   occupied_thresh=thresholds[0], free_thresh=thresholds[1], mode=mode)
    return image_path
