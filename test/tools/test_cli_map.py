"""``apf-dwa-plan --map``: map_server maps offline, the node's rule, bad maps on one line."""

import cmath
import json
import math
import os
from pathlib import Path
import subprocess
import sys

from apf_dwa_planner.tools import maps
from apf_dwa_planner.tools.cli import main
from apf_dwa_planner.tools.map_io import EXAMPLE_GOAL
from apf_dwa_planner.tools.map_io import example_map_path
from apf_dwa_planner.tools.map_io import EXAMPLE_START
from apf_dwa_planner.tools.map_io import load_map
from apf_dwa_planner.tools.map_save import save_map
from matplotlib.image import imread
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
YAW = 0.5
ORIGIN = (3.0, -2.0, YAW)


def run_json(capsys, *argv):
    """Run the tool with --json; return the exit code and the parsed output."""
    code = main([*argv, '--json'])
    captured = capsys.readouterr()
    assert captured.err == '', captured.err
    return code, json.loads(captured.out)


def bad_input(capsys, *argv):
    """Run the tool on bad input: exit 2, one error line, nothing on stdout; return the line."""
    assert main(list(argv)) == 2
    captured = capsys.readouterr()
    assert captured.out == ''
    assert len(captured.err.splitlines()) == 1, captured.err
    assert captured.err.startswith('apf-dwa-plan: error: ')
    return captured.err


def xy(point):
    """Format a point for the command line."""
    return [repr(float(point[0])), repr(float(point[1]))]


@pytest.fixture(scope='module')
def turned_room(tmp_path_factory):
    """Save the room with a door behind the robot with an origin yaw of 0.5 rad."""
    scene = maps.rotated(maps.room_with_door(), YAW, ORIGIN[0], ORIGIN[1])
    path = tmp_path_factory.mktemp('maps') / 'room.yaml'
    save_map(path, scene.values, resolution=scene.resolution, origin=scene.origin)
    return path, scene


def test_the_example_map(capsys):
    """--map example plans from its own start to its own goal; JSON has a map entry."""
    code, data = run_json(capsys, '--map', 'example')
    assert code == 0, data['message']
    assert data['scene'] == 'office' and data['status'] == 'SUCCESS'
    assert data['raw_path'][0] == list(EXAMPLE_START)
    assert data['raw_path'][-1] == list(EXAMPLE_GOAL)
    assert data['optimized_length_m'] <= data['raw_length_m']
    entry = data['map']
    assert entry['file'] == str(example_map_path())
    assert (entry['width_cells'], entry['height_cells']) == (640, 440)
    assert entry['resolution_m'] == 0.05 and entry['origin'] == [-1.0, -1.0, 0.0]
    assert entry['occupied_threshold'] == 65 and entry['unknown_is_obstacle'] is True
    assert entry['unknown_cells'] > 0 and entry['occupied_cells'] > 0
    assert entry['prepare_time_ms'] > 0.0 and data['planning_time_ms'] > 0.0


def test_example_by_its_path_with_both_methods(capsys):
    """The example by its YAML path needs a start and a goal; classic fails, improved not."""
    code, data = run_json(capsys, '--map', str(example_map_path()), '--method', 'both',
                          '--start', *xy(EXAMPLE_START), '--goal', *xy(EXAMPLE_GOAL))
    assert code == 0
    assert set(data) == {'scene', 'map', 'classic', 'improved'}
    assert data['classic']['status'] == 'NO_VALID_PATH'
    assert data['improved']['status'] == 'SUCCESS'


def test_summary_names_the_map(capsys):
    """The text summary has a line on the map, the rule and the preparation time."""
    assert main(['--map', 'example', '--unknown-free']) == 0
    out = capsys.readouterr().out
    assert out.startswith('scene office: start (28.6, 15.7), goal (12.1, 18.8), 0 obstacle(s)')
    line = out.splitlines()[1]
    assert 'map office: 640 x 440 cells of 0.05 m, origin (-1, -1, yaw 0)' in line
    assert 'obstacles: values >= 65, unknown cells free' in line
    assert 'read and prepared in' in line
    assert 'improved SUCCESS' in out


def test_origin_yaw_is_honoured(capsys, turned_room):
    """A map turned by its origin's yaw: the plan stays on the turned map."""
    path, scene = turned_room
    code, data = run_json(capsys, '--map', str(path), '--start', *xy(scene.start),
                          '--goal', *xy(scene.goal))
    assert code == 0, data['message']
    assert data['map']['origin'] == [3.0, -2.0, 0.5]
    raw = np.array(data['raw_path'])
    np.testing.assert_allclose(raw[[0, -1]], [scene.start, scene.goal], atol=1e-9)
    turn = cmath.exp(-1j * YAW)
    local = [(complex(x, y) - complex(*ORIGIN[:2])) * turn for x, y in raw]
    assert all(0.15 < p.real < 11.85 and 0.15 < p.imag < 9.85 for p in local)
    # The same room without the yaw: a path of about the same length.
    plain = maps.room_with_door()
    straight = tuple(run_json(capsys, '--map', str(write_plain(path, plain)),
                              '--start', *xy(plain.start), '--goal', *xy(plain.goal)))[1]
    assert straight['status'] == 'SUCCESS'
    assert data['raw_length_m'] == pytest.approx(straight['raw_length_m'], rel=0.15)


def write_plain(beside, scene):
    """Save a map scene without a yaw beside another file; return the YAML."""
    path = beside.with_name('plain.yaml')
    save_map(path, scene.values, resolution=scene.resolution, origin=scene.origin)
    return path


def test_a_point_off_the_turned_map_is_out_of_bounds(capsys, turned_room):
    """Inside the turned map's bounding box but off the map itself: OUT_OF_BOUNDS (exit 1)."""
    path, scene = turned_room
    grid = load_map(path).occupancy()
    off = grid.to_world(complex(-0.5, 2.0))  # just off the map's left edge
    xmin, ymin, xmax, ymax = grid.extent()
    assert xmin < off.real < xmax and ymin < off.imag < ymax
    code, data = run_json(capsys, '--map', str(path), '--start', *xy((off.real, off.imag)),
                          '--goal', *xy(scene.goal))
    assert code == 1
    assert data['status'] == 'OUT_OF_BOUNDS' and 'outside the map' in data['message']


def island_map(tmp_path):
    """Save the known island in unknown space as a map file."""
    scene = maps.island(0.1)
    path = tmp_path / 'island.yaml'
    save_map(path, scene.values, resolution=scene.resolution, origin=scene.origin)
    return path, scene


def test_unknown_free_opens_the_unknown(tmp_path, capsys):
    """A goal in unknown space is occupied by default and reachable with --unknown-free."""
    path, scene = island_map(tmp_path)
    argv = ['--map', str(path), '--start', *xy(scene.start), '--goal', '1.0', '1.0']
    code, data = run_json(capsys, *argv)
    assert code == 1 and data['status'] == 'GOAL_OCCUPIED'
    assert data['map']['unknown_is_obstacle'] is True
    code, data = run_json(capsys, *argv, '--unknown-free')
    assert code == 0 and data['status'] == 'SUCCESS', data['message']
    assert data['map']['unknown_is_obstacle'] is False


def test_occupied_threshold_decides_the_walls(tmp_path, capsys):
    """A wall of value 50 is free at the default 65 and a wall at --occupied-threshold 50."""
    values = np.zeros((60, 100), dtype=np.int8)
    values[:45, 49:51] = 50  # x = 4.9..5.1 m, y = 0..4.5 m; the top 1.5 m are open
    path = tmp_path / 'soft.yaml'
    save_map(path, values, resolution=0.1, origin=(0.0, 0.0, 0.0), mode='raw')
    argv = ['--map', str(path), '--start', '2', '2', '--goal', '8', '2']
    code, soft = run_json(capsys, *argv)
    assert code == 0 and soft['optimized_length_m'] == pytest.approx(6.0, abs=0.01)
    code, hard = run_json(capsys, *argv, '--occupied-threshold', '50')
    assert code == 0, hard['message']
    assert hard['map']['occupied_threshold'] == 50
    assert hard['optimized_length_m'] > 7.0  # round the wall's top
    assert max(y for _, y in hard['raw_path']) > 4.5


def test_a_scene_joins_the_map(tmp_path, capsys):
    """A scene with --map: its circles, bounds and parameters and the map's cells together."""
    values = np.zeros((120, 120), dtype=np.int8)
    path = tmp_path / 'open.yaml'
    save_map(path, values, resolution=0.1, origin=(-1.0, -1.0, 0.0))
    code, data = run_json(capsys, 'collinear', '--map', str(path))
    assert code == 0 and data['scene'] == 'collinear' and 'map' in data
    code, moved = run_json(capsys, 'collinear', '--map', str(path), '--start', '1', '1',
                           '--goal', '9', '9')
    assert code == 0 and moved['raw_path'][0] == [1.0, 1.0]
    assert moved['raw_path'][-1] == [9.0, 9.0]


def test_png_shows_the_map(tmp_path, capsys):
    """--png with --map writes a picture with the grid's dark cells and grey unknown."""
    target = tmp_path / 'office.png'
    assert main(['--map', 'example', '--method', 'both', '--png', str(target)]) == 0
    assert f'picture: {target}' in capsys.readouterr().out
    image = imread(target)[..., :3]
    dark = (image.max(axis=2) < 0.3).mean()
    grey = (np.abs(image - 0.62).max(axis=2) < 0.03).mean()
    assert dark > 0.01 and grey > 0.01


def test_bad_map_files_are_one_line(tmp_path, capsys):
    """Missing, broken and corrupt maps, and maps the core refuses: exit 2, one line."""
    assert 'cannot read map YAML' in bad_input(capsys, '--map', str(tmp_path / 'no.yaml'))
    (tmp_path / 'broken.yaml').write_text('image: [x\nresolution: 0.05\n')
    assert 'not valid YAML' in bad_input(capsys, '--map', str(tmp_path / 'broken.yaml'),
                                         '--start', '0', '0', '--goal', '1', '1')
    (tmp_path / 'keys.yaml').write_text('image: m.pgm\nresolution: 0.05\n')
    missing = bad_input(capsys, '--map', str(tmp_path / 'keys.yaml'))
    assert 'missing key(s): origin, negate' in missing
    text = ('image: {}\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n'
            'occupied_thresh: 0.65\nfree_thresh: 0.196\n')
    (tmp_path / 'lost.yaml').write_text(text.format('lost.pgm'))
    assert 'cannot read map image' in bad_input(capsys, '--map', str(tmp_path / 'lost.yaml'))
    (tmp_path / 'bad.pgm').write_bytes(b'P5\n4 4\n255\n\x00')
    (tmp_path / 'bad.yaml').write_text(text.format('bad.pgm'))
    assert 'is corrupt: image file is truncated' in bad_input(capsys, '--map',
                                                              str(tmp_path / 'bad.yaml'))
    (tmp_path / 'huge.pgm').write_bytes(b'P5\n6000 5000\n255\n')
    (tmp_path / 'huge.yaml').write_text(text.format('huge.pgm'))
    assert 'larger than' in bad_input(capsys, '--map', str(tmp_path / 'huge.yaml'))
    (tmp_path / 'thresh.yaml').write_text(text.format('bad.pgm').replace('0.196', '0.9'))
    assert 'must be smaller than occupied_thresh' in bad_input(
        capsys, '--map', str(tmp_path / 'thresh.yaml'))


@pytest.mark.parametrize('argv, fragment', [
    (['--map', 'example', '--occupied-threshold', '0'], 'must be in 1..100, got 0'),
    (['--map', 'example', '--occupied-threshold', '101'], 'must be in 1..100, got 101'),
    (['--map', 'example', '--occupied-threshold', 'high'], 'invalid int value'),
    (['collinear', '--unknown-free'], 'apply to --map only'),
    (['collinear', '--occupied-threshold', '50'], 'apply to --map only'),
    (['--map', str(example_map_path())], 'needs --start X Y and --goal X Y'),
    (['--map', str(example_map_path()), '--start', '1', '2'], 'needs --start'),
    (['--map', 'example', '--start', '1'], 'expected 2 arguments'),
    (['--start', '1', '2', '--goal', '3', '4'], 'give a scene'),
])
def test_bad_map_options_exit_2(capsys, argv, fragment):
    """Bad map options exit 2 with one line."""
    assert fragment in bad_input(capsys, *argv)


def test_runs_as_a_program_on_the_example(tmp_path):
    """``python -m apf_dwa_planner.tools.cli --map example`` finds the shipped map anywhere."""
    done = subprocess.run([sys.executable, '-m', 'apf_dwa_planner.tools.cli', '--map',
                           'example', '--json'], capture_output=True, text=True, timeout=60,
                          cwd=tmp_path, env={**os.environ, 'PYTHONPATH': str(REPO)})
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data['status'] == 'SUCCESS' and math.isfinite(data['planning_time_ms'])
