"""map_server maps: the YAML rules, pixels to OccupancyGrid values, the example office."""

import math

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.tools import maps
from apf_dwa_planner.tools.map_io import decode_occupancy
from apf_dwa_planner.tools.map_io import EXAMPLE_GOAL
from apf_dwa_planner.tools.map_io import EXAMPLE_MAP
from apf_dwa_planner.tools.map_io import example_map_path
from apf_dwa_planner.tools.map_io import EXAMPLE_START
from apf_dwa_planner.tools.map_io import load_map
from apf_dwa_planner.tools.map_io import MapFile
from apf_dwa_planner.tools.map_io import MapFileError
from apf_dwa_planner.tools.map_io import read_map_yaml
from apf_dwa_planner.tools.map_save import save_map
from apf_dwa_planner.tools.map_save import write_image
import numpy as np
from PIL import Image
import pytest


def write_pgm(path, grey):
    """Write an 8-bit binary PGM (Pillow writes maxval 255)."""
    write_image(path, grey)


def write_png(path, samples, palette=None, **options):
    """
    Write a PNG of 8-bit samples (grey, grey + alpha, RGB, RGBA; palette indices).

    16-bit grey from uint16; ``options`` go to Pillow (``transparency``, ``bits``).
    """
    samples = np.asarray(samples)
    image = Image.fromarray(samples.astype(samples.dtype if samples.dtype == np.uint16
                                           else np.uint8))
    if palette is not None:
        image = Image.fromarray(samples.astype(np.uint8), mode='P')
        image.putpalette(np.asarray(palette, dtype=np.uint8).reshape(-1).tolist())
    image.save(path, **options)


def reference_cell(rgb, alpha, mode, negate, occupied, free):
    """
    One pixel by map_server's loop, restated for scalars (``loadMapFromFile``).

    ``rgb`` are 16-bit quanta, ``alpha`` the opacity quantum or None.
    """
    channels = list(rgb)
    if mode == 'trinary' and alpha is not None:
        channels.append(alpha)
    shade = (sum(float(c) for c in channels) / len(channels)) / 65535
    occ = shade if negate else 1.0 - shade
    if mode == 'trinary':
        return 100 if occupied < occ else (0 if occ < free else -1)
    if mode == 'scale':
        if alpha is not None and alpha != 65535:
            return -1
        if occupied < occ:
            return 100
        if occ < free:
            return 0
        return int(np.rint((occ - free) / (occupied - free) * 100.0))
    level = math.floor(shade * 255 + 0.5)
    return level if 0 <= level <= 100 else -1


def write_yaml(folder, image, name='map.yaml', **overrides):
    """Write a map YAML (None drops a key); return its path."""
    doc = {'image': image, 'resolution': 0.05, 'origin': [1.0, -2.0, 0.5], 'negate': 0,
           'occupied_thresh': 0.65, 'free_thresh': 0.196, 'mode': 'trinary'}
    doc.update(overrides)
    path = folder / name
    path.write_text(''.join(f'{key}: {value}\n' for key, value in doc.items()
                            if value is not None))
    return path


@pytest.mark.parametrize('mode', ['trinary', 'scale', 'raw'])
@pytest.mark.parametrize('negate', [False, True])
def test_every_grey_level_by_the_rules(tmp_path, mode, negate):
    """All 256 grey levels of a PGM give map_server's value in every mode, negated or not."""
    levels = np.arange(256).reshape(16, 16)
    write_pgm(tmp_path / 'm.pgm', levels)
    got = decode_occupancy(tmp_path / 'm.pgm', mode=mode, negate=negate,
                           occupied_thresh=0.65, free_thresh=0.25)
    expected = np.array([[reference_cell([v * 257] * 3, None, mode, negate, 0.65, 0.25)
                          for v in row] for row in levels])[::-1]
    np.testing.assert_array_equal(got, expected)
    assert got.dtype == np.int8


def test_the_usual_greys():
    """map_saver's greys: 0 occupied, 254 free, 205 unknown (with free_thresh 0.196)."""
    def cell(v, free):
        return reference_cell([v * 257] * 3, None, 'trinary', False, 0.65, free)
    assert (cell(0, 0.196), cell(254, 0.196), cell(205, 0.196)) == (100, 0, -1)
    assert cell(205, 0.25) == 0
    assert reference_cell([57 * 257] * 3, None, 'raw', False, 0.65, 0.25) == 57
    assert reference_cell([101 * 257] * 3, None, 'raw', False, 0.65, 0.25) == -1


@pytest.mark.parametrize('mode', ['trinary', 'scale', 'raw'])
@pytest.mark.parametrize('kind', ['grey_alpha', 'rgb', 'rgba', 'palette', 'grey16',
                                  'rgb_key'])
def test_colour_and_alpha_follow_the_rules(tmp_path, mode, kind):
    """Colour is averaged, alpha joins in trinary and makes scale unknown, raw ignores it."""
    rng = np.random.default_rng(len(mode) * 7 + len(kind))
    h, w = 9, 13
    path = tmp_path / 'm.png'
    alpha = None
    if kind == 'grey_alpha':
        image = rng.integers(0, 256, (h, w, 2))
        image[..., 1] = rng.choice([0, 128, 255], (h, w))
        write_png(path, image)
        rgb, alpha = np.repeat(image[..., :1], 3, axis=2) * 257, image[..., 1] * 257
    elif kind in ('rgb', 'rgba'):
        image = rng.integers(0, 256, (h, w, 3 if kind == 'rgb' else 4))
        if kind == 'rgba':
            image[..., 3] = rng.choice([0, 200, 255], (h, w))
            alpha = image[..., 3] * 257
        write_png(path, image)
        rgb = image[..., :3] * 257
    elif kind == 'palette':
        palette = rng.integers(0, 256, (7, 3))
        opacity = np.array([255, 0, 30, 255])
        index = rng.integers(0, 7, (h, w))
        write_png(path, index, palette=palette, bits=4, transparency=bytes(opacity.tolist()))
        rgb = palette[index] * 257
        alpha = np.concatenate([opacity, [255, 255, 255]])[index] * 257
    elif kind == 'grey16':
        image = rng.integers(0, 65536, (h, w)).astype(np.uint16)
        write_png(path, image)
        rgb = np.repeat(image[..., None], 3, axis=2)
    else:
        image = rng.integers(0, 4, (h, w, 3)) * 60
        write_png(path, image, transparency=(60, 0, 120))
        rgb = image * 257
        alpha = np.where((image == [60, 0, 120]).all(axis=2), 0, 255) * 257
    got = decode_occupancy(path, mode=mode, occupied_thresh=0.6, free_thresh=0.3)
    expected = np.array([[reference_cell(rgb[y, x], None if alpha is None else alpha[y, x],
                                         mode, False, 0.6, 0.3)
                          for x in range(w)] for y in range(h)])[::-1]
    np.testing.assert_array_equal(got, expected)


def test_row_zero_is_the_bottom_of_the_image(tmp_path):
    """Image row 0 (the top) is the grid's last row; resolution and origin come along."""
    image = np.full((3, 4), 254)
    image[0, 1] = 0
    write_pgm(tmp_path / 'm.pgm', image)
    loaded = load_map(write_yaml(tmp_path, 'm.pgm'))
    assert loaded.shape == (3, 4) and loaded.values[2, 1] == 100
    assert (loaded.values == 100).sum() == 1
    assert loaded.resolution == 0.05 and loaded.origin == (1.0, -2.0, 0.5)
    assert loaded.name == 'map' and loaded.source.mode == 'trinary'
    # The core puts cell (2, 1) at the origin turned by the yaw.
    grid = loaded.occupancy()
    centre = grid.to_world(complex(1.5, 2.5) * 0.05)
    turn = complex(math.cos(0.5), math.sin(0.5))
    corner = complex(1.0, -2.0) + complex(1.5, 2.5) * 0.05 * turn
    assert abs(centre - corner) < 1e-12


@pytest.mark.parametrize('image_format', ['pgm', 'png', 'bmp'])
def test_trinary_round_trip(tmp_path, image_format):
    """save_map then load_map gives the values back, in PGM, PNG and BMP."""
    grid = np.random.default_rng(4).choice(np.array([-1, 0, 100], dtype=np.int8), (37, 53))
    image = save_map(tmp_path / 'm.yaml', grid, resolution=0.1, origin=(0.5, 0.25, 0.0),
                     image_format=image_format)
    assert image == tmp_path / f'm.{image_format}'
    loaded = load_map(tmp_path / 'm.yaml')
    np.testing.assert_array_equal(loaded.values, grid)
    assert loaded.origin == (0.5, 0.25, 0.0) and loaded.resolution == 0.1


def test_trinary_save_classifies_by_the_thresholds(tmp_path):
    """Trinary saving: <= 25 % free, >= 65 % occupied, between and unknown: unknown."""
    grid = np.array([[0, 25, 26, 64, 65, 100, -1]], dtype=np.int8)
    save_map(tmp_path / 'm.yaml', grid, resolution=1.0, origin=(0, 0, 0))
    np.testing.assert_array_equal(load_map(tmp_path / 'm.yaml').values,
                                  [[0, 0, -1, -1, 100, 100, -1]])


def test_scale_and_raw_round_trips(tmp_path):
    """Scale (PNG with transparency for unknown) and raw keep every value -1..100."""
    grid = np.random.default_rng(5).integers(-1, 101, (20, 30)).astype(np.int8)
    save_map(tmp_path / 's.yaml', grid, resolution=0.1, origin=(0, 0, 0), mode='scale',
             image_format='png', occupied_thresh=1.0, free_thresh=0.0)
    np.testing.assert_array_equal(load_map(tmp_path / 's.yaml').values, grid)
    for image_format in ('pgm', 'png', 'bmp'):
        save_map(tmp_path / f'r{image_format}.yaml', grid, resolution=0.1, origin=(0, 0, 0),
                 mode='raw', image_format=image_format)
        np.testing.assert_array_equal(load_map(tmp_path / f'r{image_format}.yaml').values, grid)


def test_negate_swaps_free_and_occupied(tmp_path):
    """Make white occupied with negate 1 (or true)."""
    write_pgm(tmp_path / 'm.pgm', np.array([[0, 254, 205]]))
    plain = load_map(write_yaml(tmp_path, 'm.pgm', name='a.yaml')).values
    negated = load_map(write_yaml(tmp_path, 'm.pgm', name='b.yaml', negate=1)).values
    np.testing.assert_array_equal(plain, [[100, 0, -1]])
    np.testing.assert_array_equal(negated, [[0, 100, 100]])
    as_bool = load_map(write_yaml(tmp_path, 'm.pgm', name='c.yaml', negate='true'))
    np.testing.assert_array_equal(as_bool.values, negated)


def test_image_paths_relative_to_the_yaml(tmp_path):
    """A relative image is looked for beside the YAML, an absolute one where it says."""
    sub = tmp_path / 'maps'
    sub.mkdir()
    write_pgm(sub / 'm.pgm', np.array([[0]]))
    assert load_map(write_yaml(sub, 'm.pgm')).values[0, 0] == 100
    other = tmp_path / 'elsewhere'
    other.mkdir()
    assert load_map(write_yaml(other, str(sub / 'm.pgm'))).values[0, 0] == 100
    with pytest.raises(MapFileError, match='cannot read map image'):
        load_map(write_yaml(other, 'm.pgm', name='rel.yaml'))


def test_mode_is_case_insensitive_and_defaults_to_trinary(tmp_path):
    """No mode means trinary; RAW is raw; unknown keys are ignored as map_server does."""
    write_pgm(tmp_path / 'm.pgm', np.array([[50]]))
    assert read_map_yaml(write_yaml(tmp_path, 'm.pgm', mode=None)).mode == 'trinary'
    assert load_map(write_yaml(tmp_path, 'm.pgm', mode='RAW', comment='hi')).values[0, 0] == 50


BAD_YAML = [
    ({'image': None}, 'missing key.*image'),
    ({'negate': None, 'free_thresh': None}, 'missing key.*negate, free_thresh'),
    ({'mode': 'binary'}, "unknown mode 'binary'"),
    ({'occupied_thresh': 1.2}, 'occupied_thresh must be 1.0 or less'),
    ({'free_thresh': -0.1}, 'free_thresh must be 0.0 or greater'),
    ({'free_thresh': 0.7}, 'must be smaller than occupied_thresh'),
    ({'free_thresh': '"low"'}, 'free_thresh must be a number'),
    ({'resolution': 0}, 'resolution must be positive'),
    ({'resolution': '.nan'}, 'resolution must be finite'),
    ({'origin': '[1, 2]'}, 'origin must be a list'),
    ({'origin': '[1, a, 2]'}, 'origin must be a number'),
    ({'negate': 0.5}, 'negate must be'),
    ({'image': '""'}, 'image must be a non-empty'),
]


@pytest.mark.parametrize('overrides, message', BAD_YAML, ids=[m for _, m in BAD_YAML])
def test_bad_yaml_values(tmp_path, overrides, message):
    """Each bad key is a MapFileError of one line naming the file and the key."""
    write_pgm(tmp_path / 'm.pgm', np.array([[0]]))
    image = overrides.pop('image', 'm.pgm')
    with pytest.raises(MapFileError, match=message) as info:
        load_map(write_yaml(tmp_path, image, **overrides))
    assert '\n' not in str(info.value) and 'map.yaml' in str(info.value)


def test_bad_yaml_files(tmp_path):
    """A missing file, broken YAML and a YAML that is no mapping."""
    with pytest.raises(MapFileError, match='cannot read map YAML'):
        load_map(tmp_path / 'none.yaml')
    (tmp_path / 'bad.yaml').write_text('image: [unclosed\n')
    with pytest.raises(MapFileError, match='not valid YAML') as info:
        load_map(tmp_path / 'bad.yaml')
    assert '\n' not in str(info.value)
    (tmp_path / 'list.yaml').write_text('- 1\n- 2\n')
    with pytest.raises(MapFileError, match='must be a mapping'):
        load_map(tmp_path / 'list.yaml')


def test_a_bad_image_is_a_map_file_error(tmp_path):
    """An image that is no image fails the map with the image's name."""
    (tmp_path / 'x.pgm').write_bytes(b'not an image')
    with pytest.raises(MapFileError, match="x.pgm' is not a PGM, PPM, PBM, PNG or BMP"):
        load_map(write_yaml(tmp_path, 'x.pgm'))


def test_decode_and_save_check_their_arguments(tmp_path):
    """Unknown modes and formats, bad thresholds, scale as PGM: errors, nothing written."""
    write_pgm(tmp_path / 'm.pgm', np.array([[0]]))
    with pytest.raises(MapFileError, match='unknown mode'):
        decode_occupancy(tmp_path / 'm.pgm', mode='ternary')
    with pytest.raises(MapFileError, match='smaller'):
        decode_occupancy(tmp_path / 'm.pgm', occupied_thresh=0.3, free_thresh=0.3)
    (tmp_path / 'm.pgm').unlink()
    for kwargs in ({'mode': 'scale'}, {'mode': 'x'}, {'image_format': 'gif'},
                   {'occupied_thresh': 0.2}):
        with pytest.raises(ValueError):
            save_map(tmp_path / 'a.yaml', np.zeros((2, 2)), resolution=1.0, origin=(0, 0, 0),
                     **kwargs)
    with pytest.raises(ValueError, match='2-D'):
        save_map(tmp_path / 'a.yaml', np.zeros(3), resolution=1.0, origin=(0, 0, 0))
    assert list(tmp_path.iterdir()) == []


def test_occupancy_follows_the_node_rule():
    """occupied_threshold and unknown_is_obstacle decide the obstacles, as in the node."""
    grid = MapFile(np.array([[-1, 0, 40, 64, 65, 100]]), 0.1, (0.0, 0.0, 0.0))
    assert grid.occupancy().occupied.tolist() == [[True, False, False, False, True, True]]
    assert grid.occupancy(40, False).occupied.tolist() == [
        [False, False, True, True, True, True]]
    assert grid.counts() == (1, 1, 4)
    assert 'map map: 6 x 1 cells of 0.1 m' in grid.describe()
    with pytest.raises(ValueError, match='-1..100'):
        MapFile(np.array([[101]]), 0.1).occupancy()
    with pytest.raises(ValueError, match='resolution'):
        MapFile(np.array([[0]]), 0.0).occupancy()
    with pytest.raises(ValueError, match='rows and columns'):
        MapFile(np.zeros(4), 0.1)


def test_the_example_office():
    """The shipped map is office(1) in a 1 m band of unknown space; its endpoints plan."""
    path = example_map_path()
    assert path.is_file() and path.with_suffix('.pgm').is_file()
    assert path.parent.name == 'data' and path.parent.parent.name == 'tools'
    office = load_map(EXAMPLE_MAP)
    drawn = maps.office(1)
    np.testing.assert_array_equal(office.values[20:-20, 20:-20], drawn.values)
    assert (office.values[:20] == -1).all() and (office.values[:, -20:] == -1).all()
    assert office.resolution == drawn.resolution and office.origin == (-1.0, -1.0, 0.0)
    assert office.name == 'office'
    grid = office.occupancy()
    assert grid.extent() == pytest.approx((-1.0, -1.0, 31.0, 21.0))
    for point in (EXAMPLE_START, EXAMPLE_GOAL):
        assert not drawn.occupancy().occupied[int(point[1] / 0.05), int(point[0] / 0.05)]
    result = plan(EXAMPLE_START, EXAMPLE_GOAL, (), PlannerConfig(), 'improved', grid=grid)
    assert result.success, result.message
    classic = plan(EXAMPLE_START, EXAMPLE_GOAL, (), PlannerConfig(), 'classic', grid=grid)
    assert not classic.success  # the start room's wall is a trap for plain APF
