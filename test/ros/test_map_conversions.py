"""
Unit tests of the map conversions (no DDS, no spinning): ``nav_msgs/OccupancyGrid`` to cells.

:func:`apf_dwa_planner.ros.map_conversions.map_values` checks a message and reads its cells,
:meth:`~apf_dwa_planner.ros.map_conversions.MapValues.occupancy` makes the core's map, and
:func:`~apf_dwa_planner.ros.map_conversions.map_msg` (the client's) builds a message. The refused
messages are the table :data:`map_harness.BAD_MAPS`, which the node tests send over ROS.
"""

import array
import math
import time
import tracemalloc

from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.ros.conversions import stamp_text
from apf_dwa_planner.ros.conversions import yaw_quaternion
from apf_dwa_planner.ros.map_conversions import map_msg
from apf_dwa_planner.ros.map_conversions import map_values
from apf_dwa_planner.ros.map_conversions import planar_yaw
from apf_dwa_planner.tools import maps
from geometry_msgs.msg import Quaternion
from map_harness import bad_map_msg
from map_harness import BAD_MAPS
from map_harness import scene_map_msg
from nav_msgs.msg import OccupancyGrid
import numpy as np
import pytest


def test_values_keep_the_grid_layout_and_the_placement():
    values = np.arange(-1, 11, dtype=np.int8).reshape(3, 4)
    msg = map_msg(values, 0.1, (1.0, 2.0, 0.25), 'map', (5, 6))
    assert (msg.info.width, msg.info.height) == (4, 3)
    assert list(msg.data[4:8]) == [3, 4, 5, 6]              # row 1, row-major
    assert (msg.header.stamp.sec, msg.info.map_load_time.nanosec) == (5, 6)
    got = map_values(msg, 'map')
    np.testing.assert_array_equal(got.values, values)
    assert not got.values.flags.writeable
    assert got.resolution == 0.1                            # not float32's 0.10000000149
    assert got.origin == pytest.approx((1.0, 2.0, 0.25), abs=1e-12)
    assert (got.frame_id, got.stamp, got.shape) == ('map', (5, 6), (3, 4))
    assert got.describe() == '4 x 3 cells at 0.1 m'
    # The cells are a copy: changing the message afterwards changes nothing.
    msg.data[0] = 100
    assert got.values[0, 0] == -1


def test_occupancy_follows_the_threshold_and_the_unknown_rule():
    values = np.array([[-1, 0, 64, 65, 100]], dtype=np.int8)
    got = map_values(map_msg(values, 0.05))
    assert got.occupancy().occupied.tolist() == [[True, False, False, True, True]]
    assert got.occupancy(65, False).occupied.tolist() == [[False, False, False, True, True]]
    assert got.occupancy(1, False).occupied.tolist() == [[False, False, True, True, True]]
    assert got.occupancy(100, True).occupied.tolist() == [[True, False, False, False, True]]
    grid = got.occupancy()
    assert grid.resolution == 0.05 and grid.origin == (0.0, 0.0, 0.0)


def test_same_map_ignores_stamp_and_frame():
    a = map_values(scene_map_msg(maps.room_with_door(), 'map', (1, 0)))
    b = map_values(scene_map_msg(maps.room_with_door(), '', (2, 0)))
    c = map_values(scene_map_msg(maps.closed_room(), 'map', (1, 0)))
    assert a.same_map(b) and not a.same_map(c) and not a.same_map(None)
    turned = map_values(scene_map_msg(maps.rotated(maps.room_with_door(), 0.1)))
    assert not a.same_map(turned)


@pytest.mark.parametrize('case', list(BAD_MAPS))
def test_every_bad_map_is_refused_naming_the_problem(case):
    with pytest.raises(ValueError) as info:
        map_values(bad_map_msg(case), 'map')
    message = str(info.value)
    assert '\n' not in message
    for word in BAD_MAPS[case][1]:
        assert word in message, (word, message)


def test_any_frame_is_taken_without_a_planning_frame():
    msg = bad_map_msg('frame odom')
    assert map_values(msg).frame_id == 'odom'
    msg.header.frame_id = ''
    assert map_values(msg, 'map').frame_id == ''


def test_a_data_list_is_read_too():
    msg = map_msg(np.zeros((2, 2), dtype=np.int8), 1.0)
    msg._data = [0, 100, -1, 0]      # as a message built without field checks holds it
    np.testing.assert_array_equal(map_values(msg).values, [[0, 100], [-1, 0]])


@pytest.mark.parametrize('yaw', [0.0, 0.5, -2.0, math.pi, -math.pi + 1e-9, 3.0])
def test_planar_yaw_inverts_yaw_quaternion(yaw):
    got = planar_yaw(yaw_quaternion(yaw))
    assert math.cos(got) == pytest.approx(math.cos(yaw)) and \
        math.sin(got) == pytest.approx(math.sin(yaw), abs=1e-9)
    assert -math.pi < got <= math.pi


def test_planar_yaw_takes_both_signs_and_a_slightly_unnormalised_quaternion():
    q = yaw_quaternion(0.7)
    negative = Quaternion(x=0.0, y=0.0, z=-q.z, w=-q.w)
    assert planar_yaw(negative) == pytest.approx(0.7)
    scaled = Quaternion(x=0.0, y=0.0, z=q.z * 1.0005, w=q.w * 1.0005)
    assert planar_yaw(scaled) == pytest.approx(0.7)


@pytest.mark.parametrize('q, words', [
    ((0.0, 0.0, 0.0, 1.01), ['unit quaternion', 'norm 1.01']),
    ((0.0, 0.0, 0.0, 0.0), ['norm 0']),
    ((0.0, 0.01, 0.0, 0.99995), ['rotation about z']),
    ((0.0, 0.0, math.nan, 1.0), ['finite', 'nan']),
])
def test_planar_yaw_refuses_what_is_not_a_planar_rotation(q, words):
    with pytest.raises(ValueError) as info:
        planar_yaw(Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]), 'map origin')
    assert str(info.value).startswith('map origin orientation')
    for word in words:
        assert word in str(info.value), (word, str(info.value))


def test_map_msg_refuses_what_the_wire_cannot_carry():
    for values, words in ((np.zeros(4), 'shape'), (np.full((2, 2), 0.5), 'integers'),
                          (np.full((2, 2), 200), 'int8')):
        with pytest.raises(ValueError, match=words):
            map_msg(values, 0.05)
    # Values outside -1..100 within int8 are sent as they are, for the planner to refuse.
    assert list(map_msg(np.full((1, 2), 101), 0.05).data) == [101, 101]


def test_a_map_of_10_8_cells_is_refused_before_any_array_is_made():
    msg = OccupancyGrid()
    msg.info.resolution, msg.info.width, msg.info.height = 0.05, 10_000, 10_000
    msg.data = array.array('b', bytes(10 ** 8))
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match='10000 x 10000 = 100000000 cells'):
            map_values(msg)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 100_000, peak


def test_big_map_converts_in_milliseconds():
    """1700 x 1000 cells: the conversion is a few numpy passes, the transform dominates."""
    values = np.zeros((1000, 1700), dtype=np.int8)
    values[::50, :] = 100
    values[:, :20] = -1
    msg = map_msg(values, 0.05)
    began = time.perf_counter()
    grid = map_values(msg, 'map').occupancy()
    converted = time.perf_counter() - began
    PreparedMap(grid)
    prepared = time.perf_counter() - began
    print(f'\nconversion {1000 * converted:.1f} ms, with the distance transform '
          f'{1000 * prepared:.0f} ms')
    assert converted < 0.1
    assert grid.occupied.sum() == 20 * 1000 + 20 * (1700 - 20)


def test_stamp_text():
    assert stamp_text((12, 5)) == '12.000000005'
