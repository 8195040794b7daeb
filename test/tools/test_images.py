"""
The map images read through Pillow: every kind gives GraphicsMagick's 16-bit quanta.

map_server (Nav2's map_io) decodes with GraphicsMagick on 16-bit quanta: an 8-bit sample
``s`` is ``257 s``, a sample ``s`` of ``maxval`` ``M`` is ``round(65535 s / M)``, a 16-bit
sample is itself. These tests hold read_image to that arithmetic, exactly where the module
says it is exact and within its stated bound where Pillow keeps 8 bits a sample.
"""

import struct
import zlib

from apf_dwa_planner.tools.images import DecodedImage
from apf_dwa_planner.tools.images import ImageFileError
from apf_dwa_planner.tools.images import MAX_PIXELS
from apf_dwa_planner.tools.images import read_image
from apf_dwa_planner.tools.map_save import write_image
from matplotlib.image import imsave
import numpy as np
from PIL import Image
import pytest


def planes(decoded: DecodedImage):
    """Return colour and alpha stacked (alpha last), as 16-bit quanta."""
    if decoded.alpha is None:
        return decoded.color
    return np.concatenate([decoded.color, decoded.alpha[..., None]], axis=2)


def magick(samples, maxval):
    """Return the quantum GraphicsMagick makes of a sample of ``maxval``: round(65535 s / M)."""
    return np.floor(np.asarray(samples) * 65535 / maxval + 0.5).astype(np.int64)


def pnm(magic, samples, maxval):
    """Return the bytes of a PNM file (binary for P5/P6, ASCII for P2/P3)."""
    rows, cols = samples.shape[:2]
    head = f'{magic}\n{cols} {rows}\n{maxval}\n'.encode('ascii')
    if magic in ('P5', 'P6'):
        return head + samples.astype('>u2' if maxval > 255 else np.uint8).tobytes()
    return head + ' '.join(str(v) for v in samples.reshape(-1).tolist()).encode('ascii')


def png_chunk(kind, data):
    """One PNG chunk with its CRC."""
    return struct.pack('>I', len(data)) + kind + data + struct.pack('>I', zlib.crc32(kind + data))


def ihdr(width, height, depth=8, ctype=0, interlace=0):
    """Return a PNG signature and an IHDR chunk."""
    return b'\x89PNG\r\n\x1a\n' + png_chunk(
        b'IHDR', struct.pack('>IIBBBBB', width, height, depth, ctype, 0, 0, interlace))


def raw_png(samples, depth, ctype):
    """
    Return a plain PNG (no filter, no interlace), for kinds that Pillow does not write.

    Grey at 2 or 4 bits, RGB, RGBA and grey + alpha at 16 bits.
    """
    samples = np.asarray(samples)
    height, width = samples.shape[:2]
    rows = samples.reshape(height, -1)
    if depth == 16:
        data = rows.astype('>u2').view(np.uint8).reshape(height, -1)
    else:
        bits = (rows[:, :, None] >> np.arange(depth - 1, -1, -1)) & 1
        data = np.packbits(bits.reshape(height, -1).astype(np.uint8), axis=1)
    body = np.concatenate([np.zeros((height, 1), np.uint8), data], axis=1).tobytes()
    return (ihdr(width, height, depth, ctype) + png_chunk(b'IDAT', zlib.compress(body))
            + png_chunk(b'IEND', b''))


@pytest.mark.parametrize('magic', ['P5', 'P2'])
@pytest.mark.parametrize('maxval', [255, 256, 1000, 65535])
def test_pgm_gives_the_quanta_of_graphicsmagick(tmp_path, magic, maxval):
    """Binary and ASCII PGM of maxval 255 and above: exactly round(65535 s / maxval)."""
    image = np.random.default_rng(maxval).integers(0, maxval + 1, (6, 11))
    image[0, :2] = 0, maxval
    (tmp_path / 'm.pgm').write_bytes(pnm(magic, image, maxval))
    decoded = read_image(tmp_path / 'm.pgm')
    assert decoded.alpha is None and decoded.shape == (6, 11)
    np.testing.assert_array_equal(decoded.color[..., 0], magick(image, maxval))


@pytest.mark.parametrize('maxval, exact', [(1, True), (15, True), (85, True), (7, False),
                                           (100, False)])
def test_pnm_below_255_is_exact_when_maxval_divides_255(tmp_path, maxval, exact):
    """Below 255 Pillow keeps 8 bits: exact for divisors of 255, else within 129 quanta."""
    image = np.arange(maxval + 1).reshape(1, -1)
    (tmp_path / 'm.pgm').write_bytes(pnm('P5', image, maxval))
    got = read_image(tmp_path / 'm.pgm').color[0, :, 0].astype(np.int64)
    error = np.abs(got - magick(image[0], maxval))
    assert error.max() <= 129 and (error.max() == 0) == exact


def test_pnm_header_comments_ppm_and_pbm(tmp_path):
    """Comments in a PNM header and in ASCII data; PPM has three channels; PBM 1 is black."""
    (tmp_path / 'a.pgm').write_bytes(b'P2\n# c1\n3 # c2\n1\n# c3\n255\n0 128 # c4\n255\n')
    np.testing.assert_array_equal(read_image(tmp_path / 'a.pgm').color[0, :, 0],
                                  [0, 128 * 257, 65535])
    (tmp_path / 'b.ppm').write_bytes(b'P6 2 1 255\n' + bytes([255, 0, 0, 0, 0, 255]))
    np.testing.assert_array_equal(read_image(tmp_path / 'b.ppm').color[0],
                                  [[65535, 0, 0], [0, 0, 65535]])
    (tmp_path / 'c.ppm').write_bytes(b'P3\n1 1\n15\n15 0 5\n')
    np.testing.assert_array_equal(read_image(tmp_path / 'c.ppm').color[0, 0],
                                  [65535, 0, 5 * 4369])
    (tmp_path / 'd.pbm').write_bytes(b'P1\n3 1\n1 0 1\n')
    np.testing.assert_array_equal(read_image(tmp_path / 'd.pbm').color[0, :, 0],
                                  [0, 65535, 0])


@pytest.mark.parametrize('depth', [1, 2, 4, 8, 16])
def test_png_grey_of_every_bit_depth(tmp_path, depth):
    """Grey PNG: a sample s of d bits is 65535 s / (2**d - 1), exactly."""
    image = np.random.default_rng(depth).integers(0, 1 << depth, (19, 23))
    image[0, :2] = 0, (1 << depth) - 1
    if depth in (2, 4):
        (tmp_path / 'g.png').write_bytes(raw_png(image, depth, 0))
    elif depth == 1:
        Image.fromarray((image * 255).astype(np.uint8)).convert('1').save(tmp_path / 'g.png')
    else:
        Image.fromarray(image.astype(np.uint8 if depth == 8 else np.uint16)).save(
            tmp_path / 'g.png')
    decoded = read_image(tmp_path / 'g.png')
    assert decoded.alpha is None
    np.testing.assert_array_equal(decoded.color[..., 0], magick(image, (1 << depth) - 1))


def test_png_colour_types_and_transparency(tmp_path):
    """RGB, RGBA, grey + alpha, palette with tRNS, and tRNS keys of grey, RGB and 16-bit grey."""
    rng = np.random.default_rng(3)
    rgba = rng.integers(0, 256, (7, 9, 4))
    for mode, channels in (('RGB', 3), ('RGBA', 4), ('LA', 2)):
        Image.fromarray(rgba[..., :channels].astype(np.uint8), mode=mode).save(tmp_path / 'c.png')
        np.testing.assert_array_equal(planes(read_image(tmp_path / 'c.png')),
                                      rgba[..., :channels] * 257)
    palette = rng.integers(0, 256, (5, 3))
    index = rng.integers(0, 5, (7, 9))
    image = Image.fromarray(index.astype(np.uint8), mode='P')
    image.putpalette(palette.astype(np.uint8).reshape(-1).tolist())
    image.save(tmp_path / 'p.png', transparency=bytes([255, 0, 40]))
    decoded = read_image(tmp_path / 'p.png')
    np.testing.assert_array_equal(decoded.color, palette[index] * 257)
    np.testing.assert_array_equal(decoded.alpha, np.array([255, 0, 40, 255, 255])[index] * 257)
    image.save(tmp_path / 'q.png')                          # no tRNS: no alpha
    assert read_image(tmp_path / 'q.png').alpha is None
    grey = rng.integers(0, 4, (7, 9)) * 80
    Image.fromarray(grey.astype(np.uint8), mode='L').save(tmp_path / 'k.png', transparency=80)
    np.testing.assert_array_equal(read_image(tmp_path / 'k.png').alpha,
                                  np.where(grey == 80, 0, 65535))
    colour = rng.integers(0, 4, (7, 9, 3)) * 60
    Image.fromarray(colour.astype(np.uint8), mode='RGB').save(tmp_path / 'r.png',
                                                              transparency=(60, 0, 120))
    np.testing.assert_array_equal(read_image(tmp_path / 'r.png').alpha,
                                  np.where((colour == [60, 0, 120]).all(axis=2), 0, 65535))
    deep = rng.integers(0, 3, (7, 9)) * 30000
    Image.fromarray(deep.astype(np.uint16)).save(tmp_path / 'd.png', transparency=30000)
    decoded = read_image(tmp_path / 'd.png')
    np.testing.assert_array_equal(decoded.color[..., 0], deep)
    np.testing.assert_array_equal(decoded.alpha, np.where(deep == 30000, 0, 65535))


@pytest.mark.parametrize('ctype, channels', [(2, 3), (4, 2), (6, 4)])
def test_16_bit_colour_png_keeps_the_high_byte(tmp_path, ctype, channels):
    """16-bit RGB, grey + alpha and RGBA: Pillow keeps the high byte, within 255 quanta."""
    image = np.random.default_rng(ctype).integers(0, 65536, (5, 8, channels))
    (tmp_path / 'c.png').write_bytes(raw_png(image, 16, ctype))
    decoded = read_image(tmp_path / 'c.png')
    got = planes(decoded).astype(np.int64)
    expected = image if channels != 2 else np.concatenate(
        [np.repeat(image[..., :1], 3, axis=2), image[..., 1:]], axis=2)
    np.testing.assert_array_equal(got, (expected >> 8) * 257)
    assert np.abs(expected - got).max() <= 255


def test_bmp_and_matplotlib_png(tmp_path):
    """8-bit grey and RGB BMP; matplotlib's opaque RGBA PNG: the quanta of the grey levels."""
    rng = np.random.default_rng(8)
    grey = rng.integers(0, 256, (13, 21))
    Image.fromarray(grey.astype(np.uint8), mode='L').save(tmp_path / 'g.bmp')
    np.testing.assert_array_equal(read_image(tmp_path / 'g.bmp').color[..., 0], grey * 257)
    colour = rng.integers(0, 256, (13, 21, 3))
    Image.fromarray(colour.astype(np.uint8), mode='RGB').save(tmp_path / 'c.bmp')
    np.testing.assert_array_equal(read_image(tmp_path / 'c.bmp').color, colour * 257)
    levels = np.zeros((12, 20))
    levels[:, :5] = 1.0
    levels[:, 10:] = 205 / 255
    imsave(tmp_path / 'mpl.png', levels, cmap='gray', vmin=0.0, vmax=1.0)
    decoded = read_image(tmp_path / 'mpl.png')
    assert decoded.alpha is not None and (decoded.alpha == 65535).all()
    np.testing.assert_array_equal(decoded.color[..., 0] // 257, np.rint(levels * 255))


def test_write_image_round_trips_and_refuses_bad_input(tmp_path):
    """write_image writes grey PGM, PNG and BMP (alpha in PNG) that read back the same."""
    grey = np.random.default_rng(9).integers(0, 256, (33, 47))
    for suffix in ('pgm', 'png', 'bmp'):
        write_image(tmp_path / f'o.{suffix}', grey)
        decoded = read_image(tmp_path / f'o.{suffix}')
        assert decoded.alpha is None
        np.testing.assert_array_equal(decoded.color[..., 0], grey * 257)
    assert (tmp_path / 'o.pgm').read_bytes().startswith(b'P5\n47 33\n255\n')
    write_image(tmp_path / 'a.png', grey, 255 - grey)
    np.testing.assert_array_equal(read_image(tmp_path / 'a.png').alpha, (255 - grey) * 257)
    for path, args, words in (('b.pgm', ([[300]],), '0..255'),
                              ('b.pgm', (np.zeros((2, 2, 2)),), '2-D'),
                              ('b.gif', (grey,), '.pgm, .png or .bmp'),
                              ('b.bmp', (grey, grey), 'alpha channel needs a PNG')):
        with pytest.raises(ValueError, match=words):
            write_image(tmp_path / path, *args)
        assert not (tmp_path / path).exists()


def gif_bytes(tmp_path):
    Image.new('L', (2, 2)).save(tmp_path / 'g.gif')
    return (tmp_path / 'g.gif').read_bytes()


BAD_IMAGES = [
    (lambda tmp: b'no image at all', 'is not a PGM, PPM, PBM, PNG or BMP file'),
    (gif_bytes, 'is a GIF file'),
    (lambda tmp: b'P5\n4 4\n255\n\x00\x00', 'corrupt'),
    (lambda tmp: b'P5\n4 x\n255\n', 'corrupt'),
    (lambda tmp: b'P5\n4', 'corrupt'),
    (lambda tmp: b'P2\n2 1\n7\n3 9\n', 'corrupt'),
    (lambda tmp: b'P5\n2 1\n70000\n', 'corrupt'),
    (lambda tmp: b'P5\n100000 100000\n255\n', 'larger than'),
    (lambda tmp: ihdr(2, 2), 'corrupt'),
    (lambda tmp: ihdr(2, 2) + png_chunk(b'IDAT', zlib.compress(b'\x00\x01'))
     + png_chunk(b'IEND', b''), 'corrupt'),
    (lambda tmp: ihdr(1, 1) + png_chunk(b'IDAT', b'not zlib') + png_chunk(b'IEND', b''),
     'corrupt'),
    (lambda tmp: ihdr(6000, 6000) + png_chunk(b'IEND', b''), 'larger than'),
    (lambda tmp: ihdr(60000, 60000) + png_chunk(b'IEND', b''), 'larger than'),
]


@pytest.mark.parametrize('content, message', BAD_IMAGES,
                         ids=[f'{k}-{m}' for k, (_, m) in enumerate(BAD_IMAGES)])
def test_bad_images(tmp_path, content, message):
    """Every bad image is an ImageFileError (a ValueError) of one line naming the file."""
    (tmp_path / 'x.img').write_bytes(content(tmp_path))
    with pytest.raises(ImageFileError, match=message) as info:
        read_image(tmp_path / 'x.img')
    assert '\n' not in str(info.value) and 'x.img' in str(info.value)
    assert isinstance(info.value, ValueError)


def test_missing_image_and_crc_error(tmp_path):
    """A missing file and a chunk failing its CRC are named."""
    with pytest.raises(ImageFileError, match='cannot read map image'):
        read_image(tmp_path / 'none.png')
    write_image(tmp_path / 'c.png', np.zeros((3, 3), dtype=int))
    blob = bytearray((tmp_path / 'c.png').read_bytes())
    blob[20] ^= 0xFF  # inside IHDR's data
    (tmp_path / 'c.png').write_bytes(bytes(blob))
    with pytest.raises(ImageFileError, match='corrupt') as info:
        read_image(tmp_path / 'c.png')
    assert 'c.png' in str(info.value)
    assert MAX_PIXELS >= 4000 * 4000  # the largest map decodes
