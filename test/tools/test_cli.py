"""The offline tool ``apf-dwa-plan``: scenes by name and by file, JSON, PNG, exit codes."""

import json
import os
from pathlib import Path
import re
import subprocess
import sys

from apf_dwa_planner.tools.cli import main
from apf_dwa_planner.tools.cli import parse_value
from apf_dwa_planner.tools.cli import UsageError
from apf_dwa_planner.tools.scenes import BUILTIN_SCENES
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def run_json(capsys, *argv):
    """Run main with --json and return (exit code, parsed output)."""
    code = main([*argv, '--json'])
    out = capsys.readouterr().out
    return code, json.loads(out)


def test_list_names_every_builtin_scene(capsys):
    """--list prints one line per built-in scene and exits 0."""
    assert main(['--list']) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == list(BUILTIN_SCENES)


def test_builtin_scene_summary(capsys):
    """A built-in trap scene: the improved method succeeds, exit 0, summary names it."""
    assert main(['collinear']) == 0
    out = capsys.readouterr().out
    assert 'scene collinear' in out
    assert 'improved' in out and 'SUCCESS' in out
    assert 'classic' not in out.split('\n', 1)[1]


def test_classic_failure_exits_1(capsys):
    """Classic APF stops in the trap: a planning failure is exit code 1, never hidden."""
    assert main(['collinear', '--method', 'classic']) == 1
    out = capsys.readouterr().out
    assert 'NO_VALID_PATH' in out


def test_json_improved_is_a_plan(capsys):
    """--json prints one JSON object with the result; the path runs start to goal."""
    code, data = run_json(capsys, 'u_trap')
    scene = BUILTIN_SCENES['u_trap']
    assert code == 0
    assert data['scene'] == 'u_trap'
    assert data['method'] == 'improved'
    assert data['status'] == 'SUCCESS' and data['success'] is True
    raw = np.array(data['raw_path'])
    short = np.array(data['optimized_path'])
    np.testing.assert_allclose(raw[0], scene.start)
    np.testing.assert_allclose(raw[-1], scene.goal)
    np.testing.assert_allclose(short[[0, -1]], raw[[0, -1]])
    assert data['optimized_length_m'] <= data['raw_length_m']
    assert data['shortening_ratio'] == pytest.approx(
        data['optimized_length_m'] / data['raw_length_m'])
    assert data['num_escapes'] >= 1 and len(data['escapes']) >= data['num_escapes']
    escape = data['escapes'][0]
    assert set(escape) == {'point', 'reason', 'start_index', 'end_index', 'escaped'}
    assert data['iterations'] > 0 and data['planning_time_ms'] > 0.0
    assert isinstance(data['message'], str) and data['message']


def test_json_both_methods(capsys):
    """--method both gives both results; the exit code follows the improved method."""
    code, data = run_json(capsys, 'collinear', '--method', 'both')
    assert code == 0
    assert set(data) == {'scene', 'classic', 'improved'}
    assert data['classic']['status'] == 'NO_VALID_PATH'
    assert data['classic']['optimized_path'] == []
    assert data['classic']['optimized_length_m'] is None  # NaN is not JSON
    assert len(data['classic']['raw_path']) > 1  # the partial path, for display
    assert data['improved']['status'] == 'SUCCESS'


@pytest.mark.parametrize('suffix', ['yaml', 'json'])
def test_file_scene(tmp_path, capsys, suffix):
    """A scene file plans like the built-in scene it copies; its parameters apply."""
    text = {'start': [0.0, 0.0], 'goal': [4.0, 0.0], 'obstacles': [],
            'parameters': {'step_size': 0.05, 'goal_tolerance': 0.05}}
    path = tmp_path / f'line.{suffix}'
    path.write_text(json.dumps(text))  # JSON is valid YAML too
    code, data = run_json(capsys, str(path))
    assert code == 0
    assert data['scene'] == 'line'
    assert data['raw_length_m'] == pytest.approx(4.0)
    steps = np.linalg.norm(np.diff(np.array(data['raw_path']), axis=0), axis=1)
    assert steps.max() <= 0.05 + 1e-9  # the file's step_size, not the default 0.1 m
    assert len(steps) >= 80


def test_set_and_shortening_change_the_plan(capsys):
    """--set and --shortening reach the planner; --set wins over the scene file."""
    _, paper = run_json(capsys, 'paper_scene_1', '--shortening', 'paper')
    _, optimal = run_json(capsys, 'paper_scene_1', '--shortening', 'optimal')
    _, taut = run_json(capsys, 'paper_scene_1')                 # the default
    assert optimal['raw_path'] == paper['raw_path'] == taut['raw_path']
    assert optimal['optimized_length_m'] <= paper['optimized_length_m'] + 1e-9
    assert taut['optimized_length_m'] < optimal['optimized_length_m']
    _, fine = run_json(capsys, 'paper_scene_1', '--set', 'step_size=0.05',
                       '--set', 'goal_tolerance=0.1')
    assert fine['iterations'] > paper['iterations']


def test_example_scene_file(capsys):
    """The example scenes/u_trap.yaml plans with both methods: classic fails, improved not."""
    code, data = run_json(capsys, str(REPO / 'scenes' / 'u_trap.yaml'), '--method', 'both')
    assert code == 0
    assert data['classic']['success'] is False
    assert data['improved']['success'] is True


def test_png_is_written(tmp_path, capsys):
    """--png writes a real PNG picture."""
    from matplotlib.image import imread
    target = tmp_path / 'pictures' / 'u.png'
    assert main(['u_trap', '--method', 'both', '--png', str(target)]) == 0
    assert 'picture:' in capsys.readouterr().out
    assert target.read_bytes()[:8] == PNG_MAGIC
    image = imread(target)
    assert image.ndim == 3 and image.shape[0] > 300 and image.shape[1] > 300
    assert image.std() > 0.05  # not a blank canvas


BAD_INPUT = [
    (['no_such_scene'], 'unknown scene'),
    (['missing.yaml'], 'cannot read'),
    ([], 'give a scene'),
    (['collinear', '--set', 'speed=1'], "'speed' is not a planner parameter"),
    (['collinear', '--set', 'step_size=fast'], 'not a valid double'),
    (['collinear', '--set', 'step_size=-1'], 'step_size must be >='),
    (['collinear', '--set', 'step_size'], 'NAME=VALUE'),
    (['collinear', '--set', 'goal_tolerance=0.01'], 'goal_tolerance'),
    (['collinear', '--method', 'fast'], 'invalid choice'),
    (['collinear', '--shortening', 'best'], 'invalid choice'),
]


BAD_INPUT_IDS = [' '.join(argv) or '(none)' for argv, _ in BAD_INPUT]


@pytest.mark.parametrize('argv, fragment', BAD_INPUT, ids=BAD_INPUT_IDS)
def test_bad_input_exits_2(capsys, argv, fragment):
    """Bad input exits 2 with one error line on stderr, no usage block, nothing on stdout."""
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert fragment in captured.err
    assert captured.err.startswith('apf-dwa-plan: error: ')
    assert len(captured.err.splitlines()) == 1, captured.err
    assert 'usage:' not in captured.err
    assert captured.out == ''


def test_help_shows_the_usage(capsys):
    """Only --help prints argparse's usage block (with the options), and exits 0."""
    assert main(['--help']) == 0
    out = capsys.readouterr().out
    assert out.startswith('usage: apf-dwa-plan')
    assert '--method' in out and '--set NAME=VALUE' in out


def test_bad_yaml_is_one_line(tmp_path, capsys):
    """A YAML syntax error (several lines from the parser) is still reported on one line."""
    path = tmp_path / 'broken.yaml'
    path.write_text('start: [0, 0\ngoal: [1, 1]\n')
    assert main([str(path)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and 'broken.yaml: not valid YAML' in err


def floats(value):
    """Yield every float in a decoded JSON document."""
    if isinstance(value, float):
        yield value
    elif isinstance(value, dict):
        for item in value.values():
            yield from floats(item)
    elif isinstance(value, list):
        for item in value:
            yield from floats(item)


def test_json_has_units_in_keys_and_no_float_noise(tmp_path, capsys):
    """Lengths end in _m, the time in _ms; numbers are rounded to 1e-9 (no 0.30000000000000004)."""
    scene = {'start': [0.1, 0.2], 'goal': [0.1 + 0.2, 4.0], 'obstacles': [[0.3, 2.0, 0.5]]}
    path = tmp_path / 'noise.json'
    path.write_text(json.dumps(scene))
    code = main([str(path), '--method', 'both', '--json'])
    text = capsys.readouterr().out
    assert code == 0
    data = json.loads(text)
    for method in ('classic', 'improved'):
        result = data[method]
        assert {'raw_length_m', 'optimized_length_m', 'planning_time_ms'} <= set(result)
        assert not {'raw_length', 'optimized_length', 'planning_time'} & set(result)
        assert result['planning_time_ms'] > 0.0
    assert data['improved']['raw_path'][-1] == [0.3, 4.0]  # the goal, without float noise
    numbers = list(floats(data))
    assert len(numbers) > 100
    for number in numbers:
        assert number == round(number, 9)
    assert not re.search(r'\d\.\d{10,}', text), 'a float with more than 9 decimals'


def test_bad_scene_file_exits_2(tmp_path, capsys):
    """A scene file with a bad value exits 2 and names the key and the value."""
    path = tmp_path / 'bad.yaml'
    path.write_text('start: [0, 0]\ngoal: [1, 1]\nobstacles: [[0.5, 0.5, -1]]\n')
    assert main([str(path)]) == 2
    err = capsys.readouterr().err
    assert 'bad.yaml: obstacles[0]: radius must be > 0 m, got -1' in err


@pytest.mark.parametrize('name, text, expected', [
    ('k_att', '3', 3.0),
    ('num_candidates', '90', 90),
    ('shortening', 'farthest', 'farthest'),
    ('world_bounds', '0,0,10,10', (0.0, 0.0, 10.0, 10.0)),
    ('world_bounds', '[-1, -1, 1, 1]', (-1.0, -1.0, 1.0, 1.0)),
    ('world_bounds', '[]', ()),
])
def test_parse_value_types(name, text, expected):
    """--set values are converted to the schema's type."""
    value = parse_value(name, text)
    assert value == expected and type(value) is type(expected)


def test_parse_value_rejects_float_for_integer():
    """An integer parameter does not take 2.5."""
    with pytest.raises(UsageError, match='num_candidates'):
        parse_value('num_candidates', '2.5')


def test_runs_as_a_program(tmp_path):
    """``python -m apf_dwa_planner.tools.cli`` works as its own process, with its exit codes."""
    done = subprocess.run([sys.executable, '-m', 'apf_dwa_planner.tools.cli', 'narrow_gap',
                           '--json'], capture_output=True, text=True, timeout=60, cwd=tmp_path,
                          env={**os.environ, 'PYTHONPATH': str(REPO)})
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)['status'] == 'SUCCESS'
    bad = subprocess.run([sys.executable, '-m', 'apf_dwa_planner.tools.cli', '--method', 'x', 'a'],
                         capture_output=True, text=True, timeout=60, cwd=tmp_path,
                         env={**os.environ, 'PYTHONPATH': str(REPO)})
    assert bad.returncode == 2
