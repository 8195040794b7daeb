"""
The test tooling's simulation without ROS traffic: the sensor's reveal and the path follower.

:class:`apf_dwa_planner.tools.sim_mapper.Reveal` (line of sight, range, walls seen, the
growing box) and :class:`apf_dwa_planner.tools.sim_robot.PathFollower` (speed, the place
taken on a new path, stopping). Both modules import the client (rclpy's message packages),
so these tests carry the ``ros`` marker; they start no node.
"""

import math

from apf_dwa_planner.tools.maps import Canvas
from apf_dwa_planner.tools.sim_mapper import Reveal
from apf_dwa_planner.tools.sim_robot import PathFollower
import numpy as np
import pytest

pytestmark = pytest.mark.ros


def cell(reveal, x, y):
    """Return the revealed value of the cell holding the world point (x, y)."""
    return int(reveal.known[int(y / reveal.resolution), int(x / reveal.resolution)])


def test_the_sensor_sees_free_cells_and_walls_in_range_and_not_behind_walls():
    canvas = Canvas(12.0, 9.0, 0.05)
    canvas.box(4.0, 2.0, 4.2, 6.0)                      # a wall east of the robot
    reveal = Reveal(canvas.values, 0.05, (0.0, 0.0, 0.0), sensor_range=4.0)
    assert (reveal.known == -1).all()
    assert reveal.look(2.0, 4.0) > 0
    assert cell(reveal, 2.0, 4.0) == 0 and cell(reveal, 3.5, 4.0) == 0   # free, in range
    assert cell(reveal, 4.02, 4.0) == 100                                 # the wall's face
    assert cell(reveal, 4.15, 4.0) == -1 and cell(reveal, 5.0, 4.0) == -1  # behind it
    assert cell(reveal, 2.0, 7.5) == 0                                    # 3.5 m north
    assert cell(reveal, 6.5, 4.0) == -1 and cell(reveal, 2.0, 8.6) == -1   # out of range
    seen = reveal.known.copy()
    assert reveal.look(2.0, 4.0) == 0                   # nothing new from the same place
    assert (reveal.known == seen).all()
    reveal.look(6.0, 4.0)                               # the far side
    assert cell(reveal, 4.15, 4.0) == 100 and cell(reveal, 5.0, 4.0) == 0
    assert ((reveal.known == -1) | (reveal.known == reveal.truth)).all()  # never a lie


def test_the_growing_view_is_the_box_round_the_seen_cells():
    reveal = Reveal(np.zeros((160, 240), dtype=np.int8), 0.05, (10.0, -3.0, 0.0), 2.0)
    reveal.look(14.0, 1.0)                              # map frame (4, 4)
    values, origin = reveal.view(grow=True, pad=0)
    assert (values >= 0).any() and origin[0] >= 10.0 + 1.9 and origin[1] >= -3.0 + 1.9
    height, width = values.shape
    assert width * 0.05 == pytest.approx(4.0, abs=0.11) and height * 0.05 == pytest.approx(
        4.0, abs=0.11)
    whole, same = reveal.view()
    assert whole.shape == (160, 240) and same == (10.0, -3.0, 0.0)


def test_a_turned_map_is_revealed_in_its_own_frame():
    yaw = math.pi / 2                                    # the map's x along the world's y
    reveal = Reveal(np.zeros((100, 100), dtype=np.int8), 0.05, (0.0, 0.0, yaw), 1.0)
    reveal.look(-2.5, 2.5)                               # map frame (2.5, 2.5)
    assert cell(reveal, 2.5, 2.5) == 0 and cell(reveal, 0.5, 0.5) == -1


def test_the_follower_moves_at_its_speed_and_stops_at_the_end():
    robot = PathFollower((0.0, 0.0))
    robot.take(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]))
    assert robot.advance(0.5) == pytest.approx(0.5)
    np.testing.assert_allclose(robot.position, (0.5, 0.0))
    assert robot.advance(1.0) == pytest.approx(1.0)
    np.testing.assert_allclose(robot.position, (1.0, 0.5))
    assert robot.heading == pytest.approx(math.pi / 2)
    assert robot.advance(2.0) == pytest.approx(0.5) and not robot.moving
    assert robot.driven() == pytest.approx(2.0)


def test_a_new_path_is_taken_from_the_robots_place_and_an_empty_one_stops_it():
    robot = PathFollower((2.0, 0.1))
    hairpin = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 0.2], [0.0, 0.2]])   # back past it
    robot.take(hairpin)
    robot.advance(0.1)                                  # onto the first leg, not the last
    np.testing.assert_allclose(robot.position, (2.0, 0.0))
    robot.advance(0.5)
    np.testing.assert_allclose(robot.position, (2.5, 0.0))
    robot.take(np.zeros((0, 2)))
    assert not robot.moving and robot.advance(1.0) == 0.0
    assert len(robot.taken) == 1
