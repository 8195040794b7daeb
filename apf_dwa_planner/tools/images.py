"""
The image files of map_server maps, without an imaging library: PGM, PPM and PNG.

Readers: binary and ASCII PGM (``P5``, ``P2``) and PPM (``P6``, ``P3``) of any ``maxval`` up to
65535, and PNG of every colour type and bit depth (grey 1/2/4/8/16, grey + alpha, RGB, RGBA,
palette, with or without ``tRNS``), interlaced or not, inflated with :mod:`zlib` and
unfiltered in numpy. The Average and Paeth filters need the pixel to the left, above and
above-left, so they are undone along the anti-diagonals of the image (all pixels with the
same ``row + column`` are independent): the Python loop runs ``rows + columns`` times, each
pass vectorised.

Every image is returned as 16-bit *quanta* (an 8-bit sample ``s`` is ``257 s``, ``maxval``
becomes 65535), the arithmetic of GraphicsMagick with 16-bit quanta that Nav2's map_server
decodes with, so that :mod:`~apf_dwa_planner.tools.map_io` can apply map_server's rules to the
same numbers.

The writers are in :mod:`~apf_dwa_planner.tools.map_save`.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
import struct
from typing import List, Optional, Tuple, Union
import zlib

from apf_dwa_planner.core.grid import MAX_CELLS
import numpy as np
import numpy.typing as npt

PathLike = Union[str, 'os.PathLike[str]']
U8Array = npt.NDArray[np.uint8]
U16Array = npt.NDArray[np.uint16]
I16Array = npt.NDArray[np.int16]

QUANTUM_MAX = 65535
"""Full intensity (and full opacity) of a 16-bit quantum."""

MAX_PIXELS = MAX_CELLS
"""Largest image decoded, in pixels (the largest map the planner takes)."""

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
_PNM_MAGICS = (b'P2', b'P3', b'P5', b'P6')
PNG_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4),
             (1, 0, 2, 2), (0, 1, 1, 2))
"""The Adam7 passes: first column, first row, column step, row step."""
PNG_DEPTHS = {0: (1, 2, 4, 8, 16), 2: (8, 16), 3: (1, 2, 4, 8), 4: (8, 16), 6: (8, 16)}
"""Bit depths PNG allows by colour type (0 grey, 2 RGB, 3 palette, 4 grey + alpha, 6 RGBA)."""
_PNG_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}


class ImageFileError(ValueError):
    """An image that cannot be read: missing, not PGM/PPM/PNG, corrupt or too large."""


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
    return ' '.join(str(error).split())


def read_image(path: PathLike) -> DecodedImage:
    """
    Decode a PGM, PPM or PNG file; the format is recognised from its first bytes.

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
        With one line naming the file: unreadable, not a supported format, corrupt, or
        larger than :data:`MAX_PIXELS`.

    """
    name = os.fspath(path)
    try:
        with open(name, 'rb') as stream:
            blob = stream.read()
    except OSError as error:
        raise ImageFileError(f'cannot read map image {name!r}: {error.strerror}') from None
    try:
        if blob.startswith(PNG_SIGNATURE):
            return _read_png(blob)
        if blob[:2] in _PNM_MAGICS:
            return _read_pnm(blob)
    except ValueError as error:
        raise ImageFileError(f'map image {name!r}: {_one_line(error)}') from None
    except (zlib.error, struct.error, IndexError) as error:
        raise ImageFileError(f'map image {name!r} is corrupt: {_one_line(error)}') from None
    raise ImageFileError(f'map image {name!r} is not a PGM, PPM or PNG file')


def _check_size(width: int, height: int, kind: str) -> None:
    if width < 1 or height < 1:
        raise ValueError(f'{kind} size must be positive, got {width} x {height}')
    if width * height > MAX_PIXELS:
        raise ValueError(f'{kind} of {width} x {height} pixels is larger than the '
                         f'{MAX_PIXELS} pixels a map may have')


def _to_quanta(samples: npt.NDArray[np.integer], maxval: int) -> U16Array:
    """Scale integer samples in ``0..maxval`` to 16-bit quanta (``maxval`` -> 65535)."""
    if maxval == QUANTUM_MAX:
        return samples.astype(np.uint16)
    if QUANTUM_MAX % maxval == 0:
        return (samples.astype(np.uint32) * (QUANTUM_MAX // maxval)).astype(np.uint16)
    return np.rint(samples.astype(np.float64) * (QUANTUM_MAX / maxval)).astype(np.uint16)


# --------------------------------------------------------------------------------- PNM


def _pnm_header(blob: bytes) -> Tuple[List[int], int]:
    """Read width, height and maxval (comments allowed); return them and the end offset."""
    fields: List[int] = []
    pos = 2
    size = len(blob)
    while len(fields) < 3:
        while pos < size and (blob[pos:pos + 1].isspace() or blob[pos:pos + 1] == b'#'):
            if blob[pos:pos + 1] == b'#':
                end = blob.find(b'\n', pos)
                pos = size if end < 0 else end + 1
            else:
                pos += 1
        first = pos
        while pos < size and not blob[pos:pos + 1].isspace() and blob[pos:pos + 1] != b'#':
            pos += 1
        if first == pos:
            raise ValueError('truncated PNM header')
        token = blob[first:pos]
        if not token.isdigit():
            raise ValueError(f'bad PNM header field {token[:20]!r}')
        fields.append(int(token))
    return fields, pos


def _read_pnm(blob: bytes) -> DecodedImage:
    """Decode P2, P3, P5 or P6 (``blob`` is the whole file)."""
    magic = blob[:2]
    channels = 3 if magic in (b'P3', b'P6') else 1
    (width, height, maxval), pos = _pnm_header(blob)
    _check_size(width, height, 'PNM')
    if not 1 <= maxval <= QUANTUM_MAX:
        raise ValueError(f'PNM maxval must be 1..{QUANTUM_MAX}, got {maxval}')
    count = width * height * channels
    samples: npt.NDArray[np.integer]
    if magic in (b'P5', b'P6'):
        pos += 1  # exactly one whitespace byte ends a binary header
        dtype = np.dtype('>u2') if maxval > 255 else np.dtype(np.uint8)
        need = count * dtype.itemsize
        if len(blob) - pos < need:
            raise ValueError(f'truncated PNM data ({len(blob) - pos} of {need} bytes)')
        samples = np.frombuffer(blob, dtype=dtype, count=count, offset=pos)
    else:
        text = blob[pos:]
        if b'#' in text:
            text = b'\n'.join(line.split(b'#', 1)[0] for line in text.split(b'\n'))
        parts = text.split()
        if len(parts) < count:
            raise ValueError(f'truncated PNM data ({len(parts)} of {count} values)')
        try:
            samples = np.array(parts[:count], dtype=np.int64)
        except ValueError:
            raise ValueError('PNM data holds a value that is not an integer') from None
    if samples.size and (int(samples.min()) < 0 or int(samples.max()) > maxval):
        raise ValueError(f'PNM samples must be in 0..{maxval}, got '
                         f'{int(samples.min())}..{int(samples.max())}')
    return DecodedImage(color=_to_quanta(samples, maxval).reshape(height, width, channels))


# --------------------------------------------------------------------------------- PNG


def _png_chunks(blob: bytes) -> Tuple[Tuple[int, ...], Optional[U8Array], Optional[bytes],
                                      bytes]:
    """Walk the chunks; return IHDR's fields, the palette, tRNS and the joined IDAT data."""
    pos = len(PNG_SIGNATURE)
    header: Optional[Tuple[int, ...]] = None
    palette: Optional[U8Array] = None
    transparency: Optional[bytes] = None
    data_parts: List[bytes] = []
    while True:
        if pos + 8 > len(blob):
            raise ValueError('truncated PNG (no IEND chunk)')
        length, kind = struct.unpack('>I4s', blob[pos:pos + 8])
        data = blob[pos + 8:pos + 8 + length]
        crc = blob[pos + 8 + length:pos + 12 + length]
        if len(data) != length or len(crc) != 4:
            raise ValueError(f'truncated PNG chunk {kind!r}')
        if zlib.crc32(kind + data) != struct.unpack('>I', crc)[0]:
            raise ValueError(f'PNG chunk {kind.decode("latin-1")!r} fails its CRC check')
        pos += 12 + length
        if kind == b'IHDR':
            header = struct.unpack('>IIBBBBB', data)
        elif kind == b'IEND':
            break
        elif header is None:
            raise ValueError('PNG does not start with an IHDR chunk')
        elif kind == b'PLTE':
            palette = np.frombuffer(data, dtype=np.uint8).reshape(-1, 3)
        elif kind == b'tRNS':
            transparency = data
        elif kind == b'IDAT':
            data_parts.append(data)
        elif not kind[0] & 0x20:
            raise ValueError(f'PNG has an unknown critical chunk {kind!r}')
    if header is None:
        raise ValueError('PNG has no IHDR chunk')
    return header, palette, transparency, b''.join(data_parts)


def _read_png(blob: bytes) -> DecodedImage:
    """Decode a PNG file (``blob`` is the whole file)."""
    header, palette, transparency, compressed = _png_chunks(blob)
    width, height, depth, ctype, compression, filtering, interlace = header
    if ctype not in _PNG_CHANNELS or depth not in PNG_DEPTHS[ctype]:
        raise ValueError(f'PNG colour type {ctype} with bit depth {depth} is not valid')
    if compression != 0 or filtering != 0 or interlace not in (0, 1):
        raise ValueError('PNG uses an unknown compression, filter or interlace method')
    _check_size(width, height, 'PNG')
    if ctype == 3 and palette is None:
        raise ValueError('palette PNG has no PLTE chunk')
    raw = zlib.decompress(compressed)
    channels = _PNG_CHANNELS[ctype]
    if interlace:
        samples = np.zeros((height, width, channels), dtype=np.uint16)
        offset = 0
        for x0, y0, dx, dy in PNG_ADAM7:
            sub_w = (width - x0 + dx - 1) // dx
            sub_h = (height - y0 + dy - 1) // dy
            if sub_w > 0 and sub_h > 0:
                sub, used = _png_pass(raw, offset, sub_w, sub_h, depth, channels)
                samples[y0::dy, x0::dx] = sub
                offset += used
    else:
        samples, offset = _png_pass(raw, 0, width, height, depth, channels)
    if offset != len(raw):
        raise ValueError(f'PNG image data has {len(raw)} bytes, expected {offset}')
    return _png_image(samples, ctype, depth, palette, transparency)


def _png_pass(raw: bytes, offset: int, width: int, height: int, depth: int,
              channels: int) -> Tuple[U16Array, int]:
    """Unfilter and unpack one (sub-)image at ``offset``; return its samples, bytes used."""
    stride = (width * channels * depth + 7) // 8
    used = height * (stride + 1)
    if len(raw) - offset < used:
        raise ValueError(f'PNG image data is truncated ({len(raw) - offset} of {used} bytes)')
    rows = np.frombuffer(raw, dtype=np.uint8, count=used, offset=offset).reshape(height, -1)
    kinds = rows[:, 0]
    if int(kinds.max()) > 4:
        raise ValueError(f'PNG row filter {int(kinds.max())} is not valid')
    data = _unfilter(rows[:, 1:], kinds, max(1, channels * depth // 8))
    if depth == 16:
        samples = data.view('>u2').reshape(height, width, channels)
    elif depth == 8:
        samples = data.reshape(height, width, channels)
    else:
        bits = np.unpackbits(data, axis=1).reshape(height, -1, depth)
        weights = (1 << np.arange(depth - 1, -1, -1)).astype(np.uint8)
        values = (bits * weights).sum(axis=2)
        samples = values[:, :width * channels].reshape(height, width, channels)
    return samples.astype(np.uint16), used


def _unfilter(filtered: U8Array, kinds: U8Array, bpp: int) -> U8Array:
    """
    Undo the PNG row filters (0 None, 1 Sub, 2 Up, 3 Average, 4 Paeth).

    Without Average or Paeth rows each row follows from the one above at once (Sub is a
    running sum modulo 256). Otherwise the image is skewed so that every anti-diagonal is
    one contiguous row of a buffer, and the diagonals are reconstructed in turn, each from the
    two before it.
    """
    height, stride = filtered.shape
    if not ((kinds == 3) | (kinds == 4)).any():
        out = np.empty_like(filtered)
        pixels = filtered.reshape(height, -1, bpp)
        above = np.zeros(stride, dtype=np.uint8)
        for r in range(height):
            if kinds[r] == 1:
                out[r] = np.cumsum(pixels[r], axis=0, dtype=np.uint8).reshape(-1)
            elif kinds[r] == 2:
                out[r] = filtered[r] + above
            else:
                out[r] = filtered[r]
            above = out[r]
        return out
    width = stride // bpp
    diagonals = height + width - 1
    # skew[d + 2, r + 1] is pixel (r, d - r); row and column 0 stay zero, as do the slots
    # of pixels outside the image (PNG reads those as zero). ``slots`` views the pixels.
    skew = np.zeros((diagonals + 2, height + 1, bpp), dtype=np.int16)
    item = skew.itemsize
    slots: I16Array = np.lib.stride_tricks.as_strided(
        skew.reshape(-1)[2 * (height + 1) * bpp + bpp:], shape=(height, width, bpp),
        strides=((height + 2) * bpp * item, (height + 1) * bpp * item, item), writeable=True)
    slots[...] = filtered.reshape(height, width, bpp)
    kind_of = np.zeros((height + 1, 1), dtype=np.intp)
    kind_of[1:, 0] = kinds
    uniform = int(kinds[0]) if bool((kinds == kinds[0]).all()) else None
    zero = np.zeros((1, 1), dtype=np.int16)
    for d in range(diagonals):
        r_lo, r_hi = max(0, d - width + 1), min(height - 1, d)
        here, up_rows = slice(r_lo + 1, r_hi + 2), slice(r_lo, r_hi + 1)
        left, up, up_left = skew[d + 1, here], skew[d + 1, up_rows], skew[d, up_rows]
        paeth = zero
        if uniform in (None, 4):
            pa, pb = np.abs(up - up_left), np.abs(left - up_left)
            pc = np.abs(left + up - 2 * up_left)
            paeth = np.where((pa <= pb) & (pa <= pc), left, np.where(pb <= pc, up, up_left))
        if uniform == 4:
            predicted = paeth
        elif uniform == 3:
            predicted = (left + up) >> 1
        else:
            predicted = np.choose(kind_of[here], [zero, left, up, (left + up) >> 1, paeth])
        target = skew[d + 2, here]
        target += predicted
        target &= 0xFF
    return slots.astype(np.uint8).reshape(height, stride)


def _png_image(samples: U16Array, ctype: int, depth: int, palette: Optional[U8Array],
               transparency: Optional[bytes]) -> DecodedImage:
    """Turn PNG samples (uint16, shape (h, w, channels)) into quanta and opacity."""
    maxval = (1 << depth) - 1
    if ctype == 3:
        assert palette is not None
        index = samples[..., 0]
        if int(index.max()) >= len(palette):
            raise ValueError('palette PNG uses an index beyond its PLTE chunk')
        alpha = None
        if transparency is not None:
            table = np.full(len(palette), 255, dtype=np.uint8)
            given = np.frombuffer(transparency, dtype=np.uint8)[:len(palette)]
            table[:len(given)] = given
            alpha = _to_quanta(table[index], 255)
        return DecodedImage(_to_quanta(palette[index], 255), alpha)
    if ctype in (4, 6):
        return DecodedImage(_to_quanta(samples[..., :-1], maxval),
                            _to_quanta(samples[..., -1], maxval))
    if transparency is None:
        return DecodedImage(_to_quanta(samples, maxval))
    key = np.array(struct.unpack(f'>{len(transparency) // 2}H', transparency), dtype=np.uint16)
    if key.size != samples.shape[2]:
        raise ValueError('PNG tRNS chunk does not match the colour type')
    clear = (samples == key).all(axis=2)
    return DecodedImage(_to_quanta(samples, maxval),
                        np.where(clear, 0, QUANTUM_MAX).astype(np.uint16))
