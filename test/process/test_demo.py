"""The ``make demo`` job end to end: node process, ROS round trips, table and pictures."""

import os
from pathlib import Path
import re
import subprocess
import sys

from apf_dwa_planner.tools.demo import main
from matplotlib.image import imread
import pytest

REPO = Path(__file__).resolve().parents[2]
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
SCENES = ('collinear', 'paper_scene_1', 'map_room_door')


def run_demo(tmp_path, *extra, timeout=150):
    """Run the demo as its own process (it starts the planner node as another one)."""
    env = dict(os.environ)
    env['PYTHONPATH'] = os.pathsep.join(
        [str(REPO)] + ([env['PYTHONPATH']] if env.get('PYTHONPATH') else []))
    env['MPLBACKEND'] = 'Agg'
    return subprocess.run([sys.executable, '-m', 'apf_dwa_planner.tools.demo', *extra],
                          capture_output=True, text=True, timeout=timeout, cwd=tmp_path,
                          env=env)


def table_rows(stdout):
    """Return the table's data rows as lists of cells (split on runs of 2+ spaces)."""
    lines = stdout.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith('scene '))
    rows = []
    for line in lines[start + 2:]:
        if not line.strip() or line.startswith('numbers from'):
            break
        rows.append(re.split(r'\s{2,}', line.strip()))
    return lines[start], rows


def assert_png(path):
    """Check that a file is a PNG picture with content."""
    assert path.is_file(), path
    assert path.read_bytes()[:8] == PNG_MAGIC
    image = imread(path)
    assert min(image.shape[:2]) > 200 and image.std() > 0.05


def test_demo_over_ros(tmp_path):
    """Two circle scenes and a map through the node: exit 0, the table, ROS = core, PNGs."""
    out = tmp_path / 'pictures'
    done = run_demo(tmp_path, '--out', str(out), '--scenes', ','.join(SCENES))
    assert done.returncode == 0, done.stdout + done.stderr
    header, rows = table_rows(done.stdout)
    for column in ('classic APF', 'improved', 'escapes', 'raw [m]', 'shortened [m]',
                   'short/raw', 'improved ms', 'ROS = core'):
        assert column in header
    assert [row[0] for row in rows] == list(SCENES)
    for row in rows:
        scene, classic, improved, escapes, raw, short, ratio = row[:7]
        assert classic == 'NO_VALID_PATH'  # all are traps for classic APF
        assert improved == 'SUCCESS'
        assert int(escapes) >= 1
        assert float(short) <= float(raw)
        assert float(ratio.rstrip(' %')) == pytest.approx(100 * float(short) / float(raw),
                                                          abs=0.2)
        assert row[-1] == 'yes', done.stdout  # ROS outputs equal the in-process core
    assert 'MISMATCH' not in done.stdout
    assert re.search(r'map scene map_room_door: 240 x 200 cells of 0.05 m.*; sent as a '
                     r'nav_msgs/OccupancyGrid on map', done.stdout), done.stdout
    assert 'private random ROS_DOMAIN_ID' not in done.stdout  # the test's domain is kept
    assert re.search(r'stopped the planner node with SIGINT \(exit code 0\)', done.stdout)
    for name in SCENES:
        assert_png(out / f'{name}.png')
    assert_png(out / 'summary.png')
    assert str(out.resolve()) in done.stdout.splitlines()[-1]
    log = (out / 'planner.log').read_text()
    assert 'goal SUCCESS' in log and 'goal NO_VALID_PATH' in log


def test_demo_reports_a_broken_pipeline(tmp_path):
    """A planner node that cannot start is a broken pipeline: exit 1 and its log."""
    params = tmp_path / 'bad.yaml'
    params.write_text('apf_dwa_planner:\n  ros__parameters:\n    k_att: -1.0\n')
    done = run_demo(tmp_path, '--out', str(tmp_path / 'o'), '--scenes', 'collinear',
                    '--params-file', str(params), timeout=90)
    assert done.returncode == 1, done.stdout + done.stderr
    assert 'the ROS pipeline broke' in done.stderr
    assert 'k_att' in done.stderr  # the node's own reason, from its log
    assert not (tmp_path / 'o' / 'collinear.png').exists()


def test_demo_without_ros(tmp_path, capsys):
    """--no-ros prints the same table from the core and writes the same pictures."""
    assert main(['--no-ros', '--out', str(tmp_path), '--scenes', 'map_office,narrow_gap']) == 0
    out = capsys.readouterr().out
    header, rows = table_rows(out)
    assert 'ROS = core' not in header
    assert rows[0][:3] == ['narrow_gap', 'NO_VALID_PATH', 'SUCCESS']
    assert rows[1][:3] == ['map_office', 'NO_VALID_PATH', 'SUCCESS']  # maps come last
    assert 'numbers from core' in out
    assert re.search(r'map scene map_office: 640 x 440 cells of 0.05 m.* from \S*office.yaml; '
                     r'obstacles: values >= 65 and unknown cells', out), out
    assert_png(tmp_path / 'narrow_gap.png')
    assert_png(tmp_path / 'map_office.png')
    assert_png(tmp_path / 'summary.png')
    picture = imread(tmp_path / 'map_office.png')[..., :3]
    assert (picture.max(axis=2) < 0.3).mean() > 0.01  # the office's walls are drawn


@pytest.mark.parametrize('argv', [['--scenes', 'nowhere'], ['--scenes', ','],
                                  ['--params-file', 'missing.yaml', '--no-ros'],
                                  ['--bogus']])
def test_demo_bad_options_exit_2(tmp_path, capsys, argv):
    """Unknown scenes, a missing parameter file or an unknown option exit 2."""
    assert main([*argv, '--out', str(tmp_path)]) == 2
    assert 'error' in capsys.readouterr().err


def test_demo_map_rule_from_the_parameter_file(tmp_path, capsys):
    """--no-ros takes occupied_threshold and unknown_is_obstacle from the parameter file."""
    params = tmp_path / 'p.yaml'
    params.write_text('/**:\n  ros__parameters:\n    unknown_is_obstacle: false\n'
                      '    occupied_threshold: 90\n')
    assert main(['--no-ros', '--out', str(tmp_path), '--scenes', 'map_office',
                 '--params-file', str(params)]) == 0
    out = capsys.readouterr().out
    assert 'obstacles: values >= 90 (unknown cells free)' in out
    params.write_text('/**:\n  ros__parameters:\n    occupied_threshold: 0\n')
    assert main(['--no-ros', '--out', str(tmp_path), '--scenes', 'map_office',
                 '--params-file', str(params)]) == 2
    assert 'occupied_threshold must be an integer in 1..100' in capsys.readouterr().err
