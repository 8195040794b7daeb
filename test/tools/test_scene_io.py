"""Scene files: YAML/JSON round trips, the example files, and every validation error."""

import json
from pathlib import Path

from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.tools.scene_io import load_scene
from apf_dwa_planner.tools.scene_io import save_scene
from apf_dwa_planner.tools.scene_io import scene_config
from apf_dwa_planner.tools.scene_io import scene_from_mapping
from apf_dwa_planner.tools.scene_io import scene_to_mapping
from apf_dwa_planner.tools.scene_io import SceneFileError
from apf_dwa_planner.tools.scenes import BUILTIN_SCENES
from apf_dwa_planner.tools.scenes import Scene
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]

VALID = {'start': [0.0, 0.0], 'goal': [4.0, 3.0], 'obstacles': [[2.0, 1.0, 0.5]]}


def assert_same_scene(a: Scene, b: Scene) -> None:
    """Check that two scenes describe the same world."""
    assert a.name == b.name
    assert a.description == b.description
    np.testing.assert_array_equal(a.start, b.start)
    np.testing.assert_array_equal(a.goal, b.goal)
    np.testing.assert_array_equal(a.obstacles, b.obstacles)
    assert tuple(a.world_bounds) == tuple(b.world_bounds)
    assert a.trap == b.trap
    assert dict(a.parameters) == dict(b.parameters)


@pytest.mark.parametrize('suffix', ['.yaml', '.yml', '.json'])
@pytest.mark.parametrize('name', sorted(BUILTIN_SCENES))
def test_round_trip_builtin(tmp_path, name, suffix):
    """Every built-in scene survives save and load exactly, in every format."""
    scene = BUILTIN_SCENES[name]
    path = save_scene(scene, tmp_path / f'{name}{suffix}')
    assert path.is_file()
    assert_same_scene(load_scene(path), scene)


@pytest.mark.parametrize('suffix', ['.yaml', '.json'])
def test_round_trip_parameters_and_unbounded(tmp_path, suffix):
    """Parameters, an empty world and awkward floats round-trip; JSON is plain JSON."""
    scene = Scene('odd', 'thirds and no bounds', start=(1 / 3, -2.0), goal=(1e-7, 12.5),
                  obstacles=[(0.1 + 0.2, 3.0, 0.7)], world_bounds=(), trap=False,
                  parameters={'step_size': 0.05, 'num_candidates': 90,
                              'shortening': 'optimal'})
    path = save_scene(scene, tmp_path / 'sub' / f'odd{suffix}')
    loaded = load_scene(path)
    assert_same_scene(loaded, scene)
    assert loaded.world_bounds == ()
    if suffix == '.json':
        data = json.loads(path.read_text())
        assert data['parameters']['num_candidates'] == 90
        assert 'world_bounds' not in data


def test_mapping_round_trip_and_defaults():
    """A minimal mapping gets the default name, no description, no bounds, no trap."""
    scene = scene_from_mapping({'start': [0, 0], 'goal': [1, 2]}, default_name='tiny')
    assert scene.name == 'tiny'
    assert scene.description == ''
    assert scene.obstacles.shape == (0, 3)
    assert scene.world_bounds == ()
    assert scene.trap is False
    assert scene.parameters == {}
    again = scene_from_mapping(scene_to_mapping(scene))
    assert_same_scene(again, scene)


@pytest.mark.parametrize('path', sorted((REPO / 'scenes').glob('*.*')), ids=lambda p: p.name)
def test_example_files_load(path):
    """Every example under scenes/ is valid and named."""
    scene = load_scene(path)
    assert scene.name
    assert scene.start.shape == (2,)
    config = scene_config(scene)
    assert config.world_bounds == tuple(scene.world_bounds)


def test_example_files_cover_both_formats():
    """The examples show YAML and JSON."""
    suffixes = {p.suffix for p in (REPO / 'scenes').iterdir()}
    assert {'.yaml', '.json'} <= suffixes


def test_file_name_is_default_name(tmp_path):
    """A file without ``name`` is named after the file."""
    path = tmp_path / 'my_world.json'
    path.write_text(json.dumps(VALID))
    assert load_scene(path).name == 'my_world'


def test_yaml_file_with_comments(tmp_path):
    """YAML comments and flow lists are fine."""
    path = tmp_path / 'c.yml'
    path.write_text('# a comment\nstart: [0, 0]  # m\ngoal: [3, 0]\nobstacles:\n'
                    '  - [1.5, 1.0, 0.25]\nworld_bounds: [-1, -2, 5, 2]\ntrap: false\n')
    scene = load_scene(path)
    np.testing.assert_array_equal(scene.obstacles, [[1.5, 1.0, 0.25]])
    assert scene.world_bounds == (-1.0, -2.0, 5.0, 2.0)


def with_(**changes):
    """Return VALID with some keys replaced (a value of None removes the key)."""
    data = dict(VALID)
    for key, value in changes.items():
        if value is None:
            data.pop(key, None)
        else:
            data[key] = value
    return data


BAD_MAPPINGS = [
    ('not a mapping', [1, 2, 3], ['mapping', 'list']),
    ('unknown key', with_(goals=[1, 1]), ['goals', 'unknown key']),
    ('missing start', with_(start=None), ['start', 'required']),
    ('missing goal', with_(goal=None), ['goal', 'required']),
    ('start too short', with_(start=[1.0]), ['start', '[1.0]']),
    ('start not a list', with_(start='0,0'), ['start', "'0,0'"]),
    ('start not a number', with_(start=[0.0, 'x']), ['start[1]', "'x'"]),
    ('start nan', with_(start=[float('nan'), 0.0]), ['start[0]', 'finite', 'nan']),
    ('goal bool', with_(goal=[True, 0.0]), ['goal[0]', 'True']),
    ('goal infinite', with_(goal=[0.0, float('inf')]), ['goal[1]', 'inf']),
    ('obstacles not a list', with_(obstacles={'x': 1}), ['obstacles', "{'x': 1}"]),
    ('obstacle too short', with_(obstacles=[[1.0, 2.0]]), ['obstacles[0]', '[1.0, 2.0]']),
    ('obstacle radius zero', with_(obstacles=[[1, 1, 0.5], [2, 2, 0]]),
     ['obstacles[1]', 'radius', '> 0']),
    ('obstacle radius negative', with_(obstacles=[[1, 1, -0.5]]),
     ['obstacles[0]', '-0.5']),
    ('obstacle not finite', with_(obstacles=[[1, float('inf'), 0.5]]),
     ['obstacles[0][1]', 'inf']),
    ('bounds wrong length', with_(world_bounds=[0, 0, 10]), ['world_bounds', '[0, 0, 10]']),
    ('bounds inverted', with_(world_bounds=[0, 10, 10, 0]),
     ['world_bounds', 'ymin < ymax', '[0, 10, 10, 0]']),
    ('name empty', with_(name='  '), ['name', "'  '"]),
    ('name not a string', with_(name=7), ['name', '7']),
    ('description not a string', with_(description=['a']), ['description', "['a']"]),
    ('trap not a bool', with_(trap='yes'), ['trap', "'yes'"]),
    ('parameters not a mapping', with_(parameters=[1]), ['parameters', '[1]']),
    ('unknown parameter', with_(parameters={'speed': 1.0}),
     ['parameters.speed', 'not a planner parameter']),
    ('parameter out of range', with_(parameters={'step_size': -1.0}),
     ['parameters.step_size', '-1.0']),
    ('parameter wrong type', with_(parameters={'num_candidates': 3.5}),
     ['parameters.num_candidates', '3.5']),
    ('parameter bad choice', with_(parameters={'shortening': 'best'}),
     ['parameters.shortening', "'best'"]),
    ('parameters cross-field', with_(parameters={'step_size': 0.5, 'goal_tolerance': 0.2}),
     ['parameters', 'goal_tolerance', 'step_size']),
    ('world_bounds as parameter', with_(parameters={'world_bounds': [0, 0, 1, 1]}),
     ['parameters.world_bounds', 'top-level']),
]


@pytest.mark.parametrize('data, fragments', [(d, f) for _, d, f in BAD_MAPPINGS],
                         ids=[i for i, _, _ in BAD_MAPPINGS])
def test_validation_errors_name_key_and_value(data, fragments):
    """Each bad mapping is refused with a message naming the source, the key and the value."""
    with pytest.raises(SceneFileError) as caught:
        scene_from_mapping(data, source='here.yaml')
    message = str(caught.value)
    assert message.startswith('here.yaml: ')
    for fragment in fragments:
        assert fragment in message, message


def test_bad_suffix(tmp_path):
    """Only .yaml, .yml and .json are scene files, on reading and on writing."""
    path = tmp_path / 'scene.txt'
    path.write_text('start: [0, 0]\ngoal: [1, 1]\n')
    with pytest.raises(SceneFileError, match=r"scene\.txt.*'\.txt'"):
        load_scene(path)
    with pytest.raises(SceneFileError, match=r"'\.toml'"):
        save_scene(BUILTIN_SCENES['collinear'], tmp_path / 'scene.toml')


def test_missing_file(tmp_path):
    """A missing file names the path."""
    with pytest.raises(SceneFileError, match='nothere.yaml: cannot read'):
        load_scene(tmp_path / 'nothere.yaml')


def test_invalid_yaml(tmp_path):
    """YAML syntax errors name the file."""
    path = tmp_path / 'broken.yaml'
    path.write_text('start: [0, 0\ngoal: [1, 1]\n')
    with pytest.raises(SceneFileError, match='broken.yaml: not valid YAML'):
        load_scene(path)


def test_invalid_json(tmp_path):
    """JSON syntax errors name the file and the line."""
    path = tmp_path / 'broken.json'
    path.write_text('{\n  "start": [0, 0],\n  "goal": [1, 1],,\n}\n')
    with pytest.raises(SceneFileError, match='broken.json: not valid JSON.*line 3'):
        load_scene(path)


def test_empty_yaml_file(tmp_path):
    """An empty document is not a scene."""
    path = tmp_path / 'empty.yaml'
    path.write_text('')
    with pytest.raises(SceneFileError, match='must be a mapping'):
        load_scene(path)


def test_save_refuses_bad_parameters(tmp_path):
    """Saving validates the parameters like loading would."""
    scene = Scene('p', '', start=(0, 0), goal=(1, 1), obstacles=[],
                  parameters={'k_att': -5.0})
    with pytest.raises(SceneFileError, match='parameters.k_att'):
        save_scene(scene, tmp_path / 'p.yaml')
    assert not (tmp_path / 'p.yaml').exists()


def test_scene_config_precedence():
    """Scene bounds, then scene parameters, then explicit overrides."""
    scene = scene_from_mapping(with_(world_bounds=[-1, -1, 5, 5],
                                     parameters={'step_size': 0.05, 'k_att': 3}))
    assert scene.parameters == {'step_size': 0.05, 'k_att': 3.0}
    config = scene_config(scene, PlannerConfig(k_rep=7.0), {'k_att': 4.0})
    assert config.world_bounds == (-1.0, -1.0, 5.0, 5.0)
    assert config.step_size == 0.05
    assert config.k_att == 4.0
    assert config.k_rep == 7.0
    unbounded = scene_config(scene_from_mapping(VALID),
                             PlannerConfig(world_bounds=(0, 0, 1, 1)))
    assert unbounded.world_bounds == ()


def test_scene_config_rejects_unknown_and_bad_overrides():
    """Overrides are checked: unknown names and bad values raise ValueError."""
    scene = scene_from_mapping(VALID)
    with pytest.raises(ValueError, match='speed is not a planner parameter'):
        scene_config(scene, None, {'speed': 1.0})
    with pytest.raises(ValueError, match='step_size'):
        scene_config(scene, None, {'step_size': -2.0})
