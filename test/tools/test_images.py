"""The image codecs of map files: PGM/PPM/PNG decoded to 16-bit quanta, errors on one line."""

import struct
import zlib

from apf_dwa_planner.tools.images import DecodedImage
from apf_dwa_planner.tools.images import ImageFileError
from apf_dwa_planner.tools.images import MAX_PIXELS
from apf_dwa_planner.tools.images import read_image
from apf_dwa_planner.tools.map_save import write_pgm
from apf_dwa_planner.tools.map_save import write_png
from matplotlib.image import imsave
import numpy as np
from PIL import Image  # matplotlib's own dependency: always there with the plot extra
import pytest


def planes(decoded: DecodedImage):
    """Return colour and alpha stacked (alpha last), as 16-bit quanta."""
    if decoded.alpha is None:
        return decoded.color
    return np.concatenate([decoded.color, decoded.alpha[..., None]], axis=2)


@pytest.mark.parametrize('binary', [True, False])
@pytest.mark.parametrize('maxval', [255, 1000, 65535])
def test_pgm_variants(tmp_path, binary, maxval):
    """Binary and ASCII PGM, 8 and 16 bits: samples scaled so that maxval is 65535."""
    image = np.random.default_rng(maxval).integers(0, maxval + 1, (6, 11))
    write_pgm(tmp_path / 'm.pgm', image, maxval=maxval, binary=binary)
    decoded = read_image(tmp_path / 'm.pgm')
    assert decoded.alpha is None and decoded.shape == (6, 11)
    np.testing.assert_array_equal(decoded.color[..., 0],
                                  np.rint(image * (65535 / maxval)).astype(np.uint16))


def test_pnm_header_comments_and_ppm(tmp_path):
    """Comments anywhere in a PNM header and in ASCII data; PPM gives three channels."""
    (tmp_path / 'a.pgm').write_bytes(b'P2\n# c1\n3 # c2\n1\n# c3\n255\n0 128 # c4\n255\n')
    np.testing.assert_array_equal(read_image(tmp_path / 'a.pgm').color[0, :, 0],
                                  [0, 128 * 257, 65535])
    (tmp_path / 'b.ppm').write_bytes(b'P6 2 1 255\n' + bytes([255, 0, 0, 0, 0, 255]))
    np.testing.assert_array_equal(read_image(tmp_path / 'b.ppm').color[0],
                                  [[65535, 0, 0], [0, 0, 65535]])
    (tmp_path / 'c.ppm').write_bytes(b'P3\n1 1\n15\n15 0 5\n')
    np.testing.assert_array_equal(read_image(tmp_path / 'c.ppm').color[0, 0],
                                  [65535, 0, 5 * 4369])


@pytest.mark.parametrize('depth', [1, 2, 4, 8, 16])
@pytest.mark.parametrize('interlace', [False, True])
@pytest.mark.parametrize('filters', [None, 0, 1, 2, 3, 4])
def test_png_grey_every_depth_and_filter(tmp_path, depth, interlace, filters):
    """Grey PNG of every bit depth, row filter and interlacing decodes to its samples."""
    rng = np.random.default_rng(depth * 10 + int(interlace))
    image = rng.integers(0, 1 << depth, (19, 23))
    write_png(tmp_path / 'g.png', image, bit_depth=depth, filters=filters, interlace=interlace)
    decoded = read_image(tmp_path / 'g.png')
    expected = (image * (65535 // ((1 << depth) - 1))).astype(np.uint16)
    np.testing.assert_array_equal(decoded.color[..., 0], expected)


@pytest.mark.parametrize('filters', [None, 3, 4])
def test_png_colour_types(tmp_path, filters):
    """RGB, RGBA, grey + alpha, palette with tRNS and grey with a tRNS key."""
    rng = np.random.default_rng(3)
    rgba = rng.integers(0, 256, (7, 9, 4))
    write_png(tmp_path / 'rgba.png', rgba, filters=filters)
    np.testing.assert_array_equal(planes(read_image(tmp_path / 'rgba.png')), rgba * 257)
    write_png(tmp_path / 'la.png', rgba[..., :2], filters=filters, interlace=True)
    np.testing.assert_array_equal(planes(read_image(tmp_path / 'la.png')),
                                  rgba[..., :2] * 257)
    palette = rng.integers(0, 256, (5, 3))
    index = rng.integers(0, 5, (7, 9))
    write_png(tmp_path / 'p.png', index, bit_depth=4, palette=palette,
              palette_alpha=[255, 0, 40], filters=filters)
    decoded = read_image(tmp_path / 'p.png')
    np.testing.assert_array_equal(decoded.color, palette[index] * 257)
    np.testing.assert_array_equal(decoded.alpha, np.array([255, 0, 40, 255, 255])[index] * 257)
    grey = rng.integers(0, 4, (7, 9)) * 80
    write_png(tmp_path / 'k.png', grey, transparent=80)
    decoded = read_image(tmp_path / 'k.png')
    np.testing.assert_array_equal(decoded.alpha, np.where(grey == 80, 0, 65535))


def test_png_from_pillow_matches(tmp_path):
    """Decode PNGs written by Pillow (an independent encoder) to the same samples."""
    rng = np.random.default_rng(8)
    arrays = {'L': rng.integers(0, 256, (57, 91)), 'RGB': rng.integers(0, 256, (40, 33, 3)),
              'RGBA': rng.integers(0, 256, (31, 64, 4)), 'LA': rng.integers(0, 256, (20, 9, 2))}
    for mode, array in arrays.items():
        Image.fromarray(array.astype(np.uint8), mode=mode).save(tmp_path / 'p.png')
        decoded = read_image(tmp_path / 'p.png')
        np.testing.assert_array_equal(planes(decoded), array.reshape(planes(decoded).shape)
                                      * 257)
    Image.fromarray(arrays['L'].astype(np.uint8)).save(tmp_path / 'i.png', interlace=True)
    np.testing.assert_array_equal(read_image(tmp_path / 'i.png').color[..., 0],
                                  arrays['L'] * 257)
    Image.fromarray(arrays['L'].astype(np.uint8)).save(tmp_path / 'p.pgm')
    np.testing.assert_array_equal(read_image(tmp_path / 'p.pgm').color[..., 0],
                                  arrays['L'] * 257)


def test_our_png_reads_back_in_pillow(tmp_path):
    """What write_png writes, Pillow reads as the same samples (every filter in turn)."""
    image = np.random.default_rng(9).integers(0, 256, (33, 47, 3))
    write_png(tmp_path / 'o.png', image)
    with Image.open(tmp_path / 'o.png') as opened:
        np.testing.assert_array_equal(np.asarray(opened), image)


def test_matplotlib_rgba_png(tmp_path):
    """Read matplotlib's opaque RGBA PNG: the colour quanta are the grey levels."""
    grey = np.zeros((12, 20))
    grey[:, :5] = 1.0
    grey[:, 10:] = 205 / 255
    imsave(tmp_path / 'mpl.png', grey, cmap='gray', vmin=0.0, vmax=1.0)
    decoded = read_image(tmp_path / 'mpl.png')
    assert decoded.alpha is not None and (decoded.alpha == 65535).all()
    np.testing.assert_array_equal(decoded.color[..., 0] // 257, np.rint(grey * 255))


def png_chunk(kind, data):
    """One PNG chunk with its CRC."""
    return struct.pack('>I', len(data)) + kind + data + struct.pack('>I', zlib.crc32(kind + data))


def ihdr(width, height, depth=8, ctype=0, interlace=0):
    """Return a PNG signature and an IHDR chunk."""
    return b'\x89PNG\r\n\x1a\n' + png_chunk(
        b'IHDR', struct.pack('>IIBBBBB', width, height, depth, ctype, 0, 0, interlace))


BAD_IMAGES = [
    (b'GIF89a....', 'not a PGM, PPM or PNG'),
    (b'P5\n4 4\n255\n\x00\x00', 'truncated PNM data'),
    (b'P5\n4 x\n255\n', 'bad PNM header'),
    (b'P5\n4', 'truncated PNM header'),
    (b'P2\n2 1\n7\n3 9\n', 'PNM samples must be in 0..7'),
    (b'P2\n2 1\n7\n3 x\n', 'not an integer'),
    (b'P5\n2 1\n70000\n', 'maxval'),
    (b'P5\n0 1\n255\n', 'size must be positive'),
    (b'P5\n100000 100000\n255\n', 'larger than'),
    (ihdr(2, 2), 'no IEND'),
    (ihdr(2, 2, depth=3) + png_chunk(b'IEND', b''), 'bit depth 3 is not valid'),
    (ihdr(2, 2) + png_chunk(b'IDAT', zlib.compress(b'\x00\x01')) + png_chunk(b'IEND', b''),
     'truncated'),
    (ihdr(1, 1) + png_chunk(b'IDAT', zlib.compress(b'\x07\x01')) + png_chunk(b'IEND', b''),
     'row filter 7'),
    (ihdr(1, 1) + png_chunk(b'IDAT', zlib.compress(b'\x00\x01\x02'))
     + png_chunk(b'IEND', b''), 'expected 2'),
    (ihdr(1, 1) + png_chunk(b'IDAT', b'not zlib') + png_chunk(b'IEND', b''), 'corrupt'),
    (ihdr(1, 1, ctype=3) + png_chunk(b'IEND', b''), 'no PLTE'),
    (ihdr(1, 1) + png_chunk(b'ABcD', b'') + png_chunk(b'IEND', b''), 'unknown critical'),
    (b'\x89PNG\r\n\x1a\n' + png_chunk(b'IDAT', b''), 'does not start with an IHDR'),
    (ihdr(60000, 60000) + png_chunk(b'IEND', b''), 'larger than'),
]


@pytest.mark.parametrize('content, message', BAD_IMAGES,
                         ids=[m for _, m in BAD_IMAGES])
def test_bad_images(tmp_path, content, message):
    """Every bad image is an ImageFileError (a ValueError) of one line naming the file."""
    (tmp_path / 'x.img').write_bytes(content)
    with pytest.raises(ImageFileError, match=message) as info:
        read_image(tmp_path / 'x.img')
    assert '\n' not in str(info.value) and 'x.img' in str(info.value)
    assert isinstance(info.value, ValueError)


def test_missing_image_and_crc_error(tmp_path):
    """A missing file and a chunk failing its CRC are named."""
    with pytest.raises(ImageFileError, match='cannot read map image'):
        read_image(tmp_path / 'none.png')
    write_png(tmp_path / 'c.png', np.zeros((3, 3), dtype=int))
    blob = bytearray((tmp_path / 'c.png').read_bytes())
    blob[20] ^= 0xFF  # inside IHDR's data
    (tmp_path / 'c.png').write_bytes(bytes(blob))
    with pytest.raises(ImageFileError, match='CRC'):
        read_image(tmp_path / 'c.png')


def test_writers_reject_bad_input(tmp_path):
    """Samples out of range, a 3-D PGM, a bit depth the colour type lacks: nothing written."""
    with pytest.raises(ValueError):
        write_pgm(tmp_path / 'a.pgm', np.array([[300]]))
    with pytest.raises(ValueError):
        write_pgm(tmp_path / 'a.pgm', np.zeros((2, 2, 2)))
    with pytest.raises(ValueError):
        write_png(tmp_path / 'a.png', np.array([[300]]))
    with pytest.raises(ValueError, match='bit depth 4'):
        write_png(tmp_path / 'a.png', np.zeros((2, 2, 3), dtype=int), bit_depth=4)
    assert list(tmp_path.iterdir()) == []
    assert MAX_PIXELS >= 4000 * 4000  # the largest map decodes
