"""The messages a user meets when something is off: each says what is wrong and what to do."""

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.tools.cli import main
from apf_dwa_planner.tools.map_io import example_map_path
from apf_dwa_planner.tools.scene_io import load_scene
from apf_dwa_planner.tools.scene_io import SceneFileError
import numpy as np
import pytest


def wall_map():
    """Return a 10 x 6 m map of 0.1 m cells, a wall 1 m thick across it, a gap at the top."""
    cells = np.zeros((60, 100), dtype=bool)
    cells[:50, 45:55] = True
    return OccupancyMap(cells, 0.1, (0.0, 0.0, 0.0))


@pytest.mark.parametrize('goal', [(5.0, 2.5), (4.52, 2.5), (5.0, 4.97)])
def test_a_goal_in_a_wall_is_inside_it(goal):
    """A goal in an occupied cell, deep in the wall or at its edge, is inside the wall."""
    result = plan((1.0, 3.0), goal, (), PlannerConfig(), grid=wall_map())
    assert result.status is PlanStatus.GOAL_OCCUPIED
    assert 'is inside an occupied cell' in result.message
    assert '0.000 m' not in result.message


def test_a_goal_near_a_wall_gives_the_distance():
    """A goal beside the wall, closer than the margin, gives its distance to the cells."""
    result = plan((1.0, 3.0), (4.35, 2.5), (), PlannerConfig(), grid=wall_map())
    assert result.status is PlanStatus.GOAL_OCCUPIED
    assert 'm from an occupied cell' in result.message


def test_an_enclosed_robot_is_named_where_apf_stopped():
    """A shut-in goal: the message names the robot where APF stopped, not the start."""
    cells = np.zeros((60, 100), dtype=bool)
    cells[20:40, 70] = cells[20:40, 90] = cells[20, 70:91] = cells[40, 70:91] = True
    grid = OccupancyMap(cells, 0.1, (0.0, 0.0, 0.0))
    result = plan((1.0, 3.0), (8.0, 3.0), (), PlannerConfig(), grid=grid)
    assert result.status is PlanStatus.NO_VALID_PATH
    assert 'where APF stopped' in result.message and 'the start' not in result.message


def test_a_map_yaml_given_as_a_scene_file_suggests_map(tmp_path):
    """A map_server YAML read as a scene says what it is and how to plan on it."""
    path = tmp_path / 'office.yaml'
    path.write_text('image: office.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n'
                    'occupied_thresh: 0.65\nfree_thresh: 0.196\n')
    with pytest.raises(SceneFileError, match='map_server map.*--map FILE'):
        load_scene(path)


def test_an_inverted_map_warns(tmp_path, capsys):
    """The example office read with negate: 1 is almost all occupied: the summary says why."""
    source = example_map_path()
    text = source.read_text().replace('negate: 0', 'negate: 1')
    image = source.parent / [line.split(':', 1)[1].strip() for line in text.splitlines()
                             if line.startswith('image:')][0]
    lines = [f'image: {image}' if line.startswith('image:') else line
             for line in text.splitlines()]
    (tmp_path / 'inverted.yaml').write_text('\n'.join(lines) + '\n')
    main(['--map', str(tmp_path / 'inverted.yaml'), '--start', '28.6', '15.7',
          '--goal', '12.1', '18.8'])
    out = capsys.readouterr().out
    assert 'warning:' in out and 'negate: 1' in out and 'most maps want negate: 0' in out


def test_the_example_map_has_no_warning(capsys):
    """A map that reads as it should gives no warning."""
    assert main(['--map', 'example']) == 0
    assert 'warning' not in capsys.readouterr().out
