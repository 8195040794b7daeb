"""
The image files of map_server maps, read with Pillow: PGM, PPM, PBM, PNG and BMP.

:func:`read_image` returns every image as 16-bit *quanta* (an 8-bit sample ``s`` is
``257 s``, full intensity 65535), the numbers of GraphicsMagick with 16-bit quanta that
Nav2's map_server decodes with, so that :mod:`~apf_dwa_planner.tools.map_io` applies
map_server's rules to the same numbers. Pillow decodes; this module only turns Pillow's
pixel modes into quanta and an opacity, and its errors into one line naming the file.

The numbers are map_server's exactly for grey PNGs of every bit depth (1, 2, 4, 8, 16),
8-bit RGB, RGBA, grey + alpha and palette PNGs, with or without a ``tRNS`` chunk (a
transparent grey level, colour or palette entry), PGM, PPM and PBM with ``maxval`` 255, PGM
with ``maxval`` 256 to 65535 (binary or ASCII), and 8-bit BMP: every image map_saver
writes (pgm, png, bmp) and the usual image editors' output. Pillow reduces three rarer
kinds to 8 bits a sample, so their quanta can differ from GraphicsMagick's:

* 16-bit RGB, RGBA and grey + alpha PNGs: Pillow keeps the high byte of each sample (a
  quantum ``q`` becomes ``257 (q >> 8)``, within 255 of ``q``);
* PGM and PPM with a ``maxval`` below 255 that does not divide 255, and PPM with a ``maxval``
  above 255: Pillow rounds each sample to 8 bits (within 129 quanta of GraphicsMagick's).

A shade then differs from map_server's by at most 255 / 65535 (0.4 %), which changes a cell
only where a pixel lies that close to a threshold.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from typing import Optional, Tuple, Union
import warnings

from apf_dwa_planner.core.grid import MAX_CELLS
import numpy as np
import numpy.typing as npt
from PIL import Image
from PIL import UnidentifiedImageError

PathLike = Union[str, 'os.PathLike[str]']
U16Array = npt.NDArray[np.uint16]

QUANTUM_MAX = 65535
"""Full intensity (and full opacity) of a 16-bit quantum."""

MAX_PIXELS = MAX_CELLS
"""Largest image decoded, in pixels (the largest map the planner takes)."""

FORMATS = ('PPM', 'PNG', 'BMP')
"""Pillow's names of the formats read (its PPM reader reads PGM, PPM and PBM)."""

_SIGNATURES = (b'\x89PNG\r\n\x1a\n', b'P1', b'P2', b'P3', b'P4', b'P5', b'P6', b'BM')
"""How files of these formats start: one Pillow cannot open is corrupt, not foreign."""

_EIGHT_BIT = {'L': 1, 'LA': 2, 'RGB': 3, 'RGBA': 4}
"""Pillow modes of 8-bit samples, with their number of channels (alpha last)."""


class ImageFileError(ValueError):
    """An image that cannot be read: missing, of another format, corrupt or too large."""


@dataclass(frozen=True)
class DecodedImage:
    """
    An image as 16-bit quanta, row 0 at the top.

    Attributes
    ----------
    color : ndarray of uint16, shape (height, width, 1 or 3)
        Grey or RGB quanta (65535: full intensity).
    alpha : ndarray of uint16, shape (height, width), or None
        Opacity quanta (65535: opaque); None when the image has no alpha channel or ``tRNS``.

    """

    color: U16Array
    alpha: Optional[U16Array] = None

    @property
    def shape(self) -> Tuple[int, int]:
        """Return (height, width) in pixels."""
        return int(self.color.shape[0]), int(self.color.shape[1])


def _one_line(error: BaseException) -> str:
    return ' '.join(str(error).split()) or type(error).__name__


def read_image(path: PathLike) -> DecodedImage:
    """
    Decode a PGM, PPM, PBM, PNG or BMP file (recognised by its content, not its name).

    Parameters
    ----------
    path : str or os.PathLike
        The image file.

    Returns
    -------
    DecodedImage
        Colour and alpha as 16-bit quanta, row 0 at the top.

    Raises
    ------
    ImageFileError
        With one line naming the file: unreadable, of another format, corrupt, or larger
        than :data:`MAX_PIXELS`.

    """
    name = os.fspath(path)
    kinds = 'PGM, PPM, PBM, PNG or BMP'
    too_large = f'map image {name!r} is larger than the {MAX_PIXELS} pixels a map may have'
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('error', Image.DecompressionBombWarning)
            with Image.open(name) as image:
                if image.format not in FORMATS:
                    raise ImageFileError(f'map image {name!r} is a {image.format} file, not '
                                         f'{kinds}')
                width, height = image.size
                if width * height > MAX_PIXELS:
                    raise ImageFileError(f'{too_large} ({width} x {height})')
                image.load()
                return _quanta(image, name)
    except ImageFileError:
        raise
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        raise ImageFileError(too_large) from None
    except UnidentifiedImageError:
        if _looks_like(name):
            raise ImageFileError(f'map image {name!r} is corrupt: Pillow cannot read it'
                                 ) from None
        raise ImageFileError(f'map image {name!r} is not a {kinds} file') from None
    except OSError as error:
        if error.errno is not None:
            raise ImageFileError(f'cannot read map image {name!r}: {error.strerror}') from None
        raise ImageFileError(f'map image {name!r} is corrupt: {_one_line(error)}') from None
    except (SyntaxError, ValueError, EOFError, IndexError, TypeError) as error:
        raise ImageFileError(f'map image {name!r} is corrupt: {_one_line(error)}') from None


def _looks_like(name: str) -> bool:
    """Whether the file starts like one of :data:`FORMATS`."""
    try:
        with open(name, 'rb') as stream:
            return stream.read(8).startswith(_SIGNATURES)
    except OSError:
        return False


def _quanta(image: Image.Image, name: str) -> DecodedImage:
    """Turn a loaded Pillow image into quanta and opacity (see the module docstring)."""
    key = image.info.get('transparency')
    if image.mode in ('P', 'PA'):                  # palette entries, opaque unless tRNS
        image = image.convert('RGBA' if image.mode == 'PA' or key is not None else 'RGB')
        key = None
    elif image.mode == '1':
        image = image.convert('L')
    mode = image.mode
    samples = np.asarray(image)
    if mode in _EIGHT_BIT:
        pixels = samples.reshape(samples.shape[0], samples.shape[1], _EIGHT_BIT[mode])
        quanta = pixels.astype(np.uint16) * np.uint16(257)
    elif mode.startswith('I'):                    # 16-bit grey (PNG), or PGM above 255
        if int(samples.min()) < 0 or int(samples.max()) > QUANTUM_MAX:
            raise ImageFileError(f'map image {name!r} has samples beyond 16 bits')
        pixels = samples.astype(np.uint16)[:, :, None]
        quanta = pixels
    else:
        raise ImageFileError(f'map image {name!r} has pixels of mode {mode}, which map '
                             f'files do not use')
    if mode in ('LA', 'RGBA'):
        return DecodedImage(np.ascontiguousarray(quanta[:, :, :-1]), quanta[:, :, -1].copy())
    if key is None:
        return DecodedImage(quanta)
    clear = (pixels == np.asarray(key, dtype=pixels.dtype)).all(axis=2)
    return DecodedImage(quanta, np.where(clear, 0, QUANTUM_MAX).astype(np.uint16))
