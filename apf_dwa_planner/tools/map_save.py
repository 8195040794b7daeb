"""
Writing map_server maps: :func:`save_map` encodes a grid like Nav2's map saver.

The image writers (:func:`write_pgm`, and :func:`write_png` for every PNG colour type, bit
depth, row filter and Adam7 interlacing) are the reference encoders of the tests of
:mod:`~apf_dwa_planner.tools.images`; :func:`save_map` made the example office in
``tools/data`` and makes the map fixtures of the tests.
"""

from __future__ import annotations

import os
from pathlib import Path
import struct
from typing import Optional, Sequence, Union
import zlib

from apf_dwa_planner.tools.images import PathLike
from apf_dwa_planner.tools.images import PNG_ADAM7
from apf_dwa_planner.tools.images import PNG_DEPTHS
from apf_dwa_planner.tools.images import PNG_SIGNATURE
from apf_dwa_planner.tools.images import QUANTUM_MAX
from apf_dwa_planner.tools.map_io import check_thresholds
from apf_dwa_planner.tools.map_io import MODES
from apf_dwa_planner.tools.map_io import Origin
import numpy as np
import numpy.typing as npt
import yaml


def write_pgm(path: PathLike, image: npt.ArrayLike, *, maxval: int = 255,
              binary: bool = True) -> None:
    """
    Write a greyscale PGM file.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    image : array_like of int, shape (height, width)
        Samples in ``0..maxval``, row 0 at the top.
    maxval : int
        Largest sample, 1..65535 (two big-endian bytes a sample above 255).
    binary : bool
        ``P5`` (default) or ASCII ``P2``.

    Raises
    ------
    ValueError
        For an image that is not 2-D, a bad ``maxval`` or samples outside ``0..maxval``.

    """
    pixels = np.asarray(image)
    if pixels.ndim != 2:
        raise ValueError(f'a PGM image must be 2-D, got shape {pixels.shape}')
    if not 1 <= maxval <= QUANTUM_MAX:
        raise ValueError(f'maxval must be 1..{QUANTUM_MAX}, got {maxval}')
    if pixels.size and (int(pixels.min()) < 0 or int(pixels.max()) > maxval):
        raise ValueError(f'PGM samples must be in 0..{maxval}')
    height, width = pixels.shape
    header = f'P{5 if binary else 2}\n{width} {height}\n{maxval}\n'.encode('ascii')
    if binary:
        body = pixels.astype('>u2' if maxval > 255 else np.uint8).tobytes()
    else:
        body = ''.join(' '.join(map(str, row)) + '\n'
                       for row in pixels.astype(np.int64).tolist()).encode('ascii')
    with open(path, 'wb') as stream:
        stream.write(header + body)


def write_png(path: PathLike, image: npt.ArrayLike, *, bit_depth: int = 8,
              palette: Optional[npt.ArrayLike] = None,
              palette_alpha: Optional[npt.ArrayLike] = None,
              transparent: Union[None, int, Sequence[int]] = None,
              filters: Union[None, int, Sequence[int]] = None,
              interlace: bool = False) -> None:
    """
    Write a PNG file of any colour type (the reference encoder of the tests).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    image : array_like of int, shape (height, width) or (height, width, channels)
        Samples in ``0 .. 2**bit_depth - 1``, row 0 at the top: grey (2-D or one channel),
        grey + alpha (2), RGB (3) or RGBA (4); palette indices when ``palette`` is given.
    bit_depth : int
        1, 2, 4, 8 or 16, as PNG allows for the colour type.
    palette : array_like of uint8, shape (n, 3), optional
        Write a palette image with these RGB entries.
    palette_alpha : array_like of uint8, shape (m,), optional
        Opacity of the first ``m`` palette entries (a ``tRNS`` chunk).
    transparent : int or sequence of int, optional
        Grey level or RGB colour that is fully transparent (a ``tRNS`` chunk).
    filters : int or sequence of int, optional
        Row filter types 0..4, cycled over the rows; by default all five in turn.
    interlace : bool
        Write Adam7 interlaced.

    Raises
    ------
    ValueError
        For a bit depth the colour type does not allow or samples out of range.

    """
    pixels = np.asarray(image)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    height, width, channels = pixels.shape
    if palette is not None and channels != 1:
        raise ValueError('a palette image takes a 2-D array of indices')
    ctype = 3 if palette is not None else {1: 0, 2: 4, 3: 2, 4: 6}[channels]
    if bit_depth not in PNG_DEPTHS[ctype]:
        raise ValueError(f'bit depth {bit_depth} is not allowed for PNG colour type {ctype}')
    if pixels.size and (int(pixels.min()) < 0 or int(pixels.max()) >= 1 << bit_depth):
        raise ValueError(f'PNG samples must be in 0..{(1 << bit_depth) - 1}')
    cycle = [int(k) for k in np.atleast_1d(range(5) if filters is None else filters)]
    chunks = [(b'IHDR', struct.pack('>IIBBBBB', width, height, bit_depth, ctype, 0, 0,
                                    int(interlace)))]
    if palette is not None:
        chunks.append((b'PLTE', np.asarray(palette, dtype=np.uint8).tobytes()))
        if palette_alpha is not None:
            chunks.append((b'tRNS', np.asarray(palette_alpha, dtype=np.uint8).tobytes()))
    elif transparent is not None:
        chunks.append((b'tRNS', np.atleast_1d(transparent).astype('>u2').tobytes()))
    if interlace:
        parts = [pixels[y0::dy, x0::dx] for x0, y0, dx, dy in PNG_ADAM7]
        body = b''.join(_png_filter(part, bit_depth, cycle) for part in parts if part.size)
    else:
        body = _png_filter(pixels, bit_depth, cycle)
    chunks += [(b'IDAT', zlib.compress(body, 9)), (b'IEND', b'')]
    with open(path, 'wb') as stream:
        stream.write(PNG_SIGNATURE)
        for kind, data in chunks:
            stream.write(struct.pack('>I', len(data)) + kind + data
                         + struct.pack('>I', zlib.crc32(kind + data)))


def _png_filter(pixels: npt.NDArray[np.integer], depth: int, cycle: Sequence[int]) -> bytes:
    """Pack and filter one (sub-)image; return its scanlines with their filter bytes."""
    height = pixels.shape[0]
    channels = pixels.shape[2]
    if depth == 16:
        data = pixels.astype('>u2').view(np.uint8).reshape(height, -1)
    elif depth == 8:
        data = pixels.astype(np.uint8).reshape(height, -1)
    else:
        values = pixels.reshape(height, -1).astype(np.uint8)
        shifts = np.arange(depth - 1, -1, -1, dtype=np.uint8)
        data = np.packbits(((values[:, :, None] >> shifts) & 1).reshape(height, -1), axis=1)
    bpp = max(1, channels * depth // 8)
    x = data.astype(np.int16)
    left, up, up_left = np.zeros_like(x), np.zeros_like(x), np.zeros_like(x)
    left[:, bpp:] = x[:, :-bpp]
    up[1:] = x[:-1]
    up_left[1:, bpp:] = x[:-1, :-bpp]
    pa, pb, pc = np.abs(up - up_left), np.abs(left - up_left), np.abs(left + up - 2 * up_left)
    paeth = np.where((pa <= pb) & (pa <= pc), left, np.where(pb <= pc, up, up_left))
    predictions = [np.zeros_like(x), left, up, (left + up) >> 1, paeth]
    kinds = np.array([cycle[r % len(cycle)] for r in range(height)], dtype=np.uint8)
    out = np.empty((height, data.shape[1] + 1), dtype=np.uint8)
    out[:, 0] = kinds
    for kind, predicted in enumerate(predictions):
        rows = kinds == kind
        out[rows, 1:] = ((x[rows] - predicted[rows]) & 0xFF).astype(np.uint8)
    return out.tobytes()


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
    image_format : {'pgm', 'png'}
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
        For values that are not 2-D, an unknown mode or format, scale mode as PGM, or bad
        thresholds; nothing is written then.

    """
    cells = np.asarray(values)
    if cells.ndim != 2:
        raise ValueError(f'map values must be 2-D, got shape {cells.shape}')
    if mode not in MODES:
        raise ValueError(f'unknown mode {mode!r} (expected trinary, scale or raw)')
    if image_format not in ('pgm', 'png'):
        raise ValueError(f'image_format must be pgm or png, got {image_format!r}')
    if mode == 'scale' and image_format != 'png':
        raise ValueError('scale mode needs transparency: use image_format png')
    check_thresholds(float(occupied_thresh), float(free_thresh))
    top_down = cells[::-1].astype(np.int64)
    unknown = (top_down < 0) | (top_down > 100)
    alpha: Union[None, npt.NDArray[np.int64]] = None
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
    if image_format == 'pgm':
        write_pgm(image_path, grey)
    else:
        write_png(image_path, grey if alpha is None else np.stack([grey, alpha], axis=-1))
    write_map_yaml(path, image_path.name, resolution=resolution, origin=origin,
                   occupied_thresh=thresholds[0], free_thresh=thresholds[1], mode=mode)
    return image_path
