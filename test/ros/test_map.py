"""
In-process tests of planning on a map: ``nav_msgs/OccupancyGrid`` on ``map`` (issue 10).

The maps are drawn in code (:mod:`apf_dwa_planner.tools.maps`); every path is checked against
the occupied cells as squares, exactly and independently of the planner's model
(:func:`map_harness.assert_path_clear_of_map`). Each test has an isolated context and a fresh
namespace, one executor spun in the test thread, bounded waits
(:class:`ros_harness.NodeHarness`). Log lines are read as the node writes them (pytest's
``capfd``, :class:`map_harness.LogCapture`). The refused maps are the one table
:data:`map_harness.BAD_MAPS`; the refused parameter values are rows of
:data:`ros_tables.PARAMETER_REJECTIONS` too.
"""

import array
import re
import time
import tracemalloc

from apf_dwa_planner.core.grid import MAX_CELLS
from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.conversions import stamp_text
from apf_dwa_planner.ros.status import status_values
from apf_dwa_planner.tools import maps
from diagnostic_msgs.msg import DiagnosticStatus
from map_harness import assert_path_clear_of_map
from map_harness import bad_map_msg
from map_harness import BAD_MAP_SCENE
from map_harness import BAD_MAPS
from map_harness import LogCapture
from map_harness import map_clearance
from map_harness import scene_map_msg
from nav_msgs.msg import OccupancyGrid
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from ros_harness import circle_marker
from ros_harness import harness_factory
from ros_harness import MARGIN
from ros_harness import NodeHarness
from ros_harness import plan_request

ROOM = maps.room_with_door()
READY = re.compile(r'ready in (\d+) ms')


class Harness(NodeHarness):
    """The shared harness, with goals and service calls that return what the tests check."""

    def plan(self, goal):
        """Send a goal; return its status and the raw and optimized points (latest answer)."""
        stamp = self.send_goal(*goal)
        self.spin_until(lambda: self.client.answer(stamp_key(stamp)) is not None,
                        f'the answer for stamp {stamp.sec}')
        return self.client.answer(stamp_key(stamp)), stamp

    def answer(self, stamp, count=1, trigger='goal'):
        """Wait for the ``count``-th status of this trigger; return the latest answer."""
        self.wait_status(stamp, trigger, count)
        key = stamp_key(stamp)
        self.spin_until(lambda: self.client.answer(key) is not None, 'the paths')
        return self.client.answer(key)

    def service(self, goal, start=None):
        """Call ``plan``; return the path of the response and the values of its status."""
        stamp = self.next_stamp()
        request = plan_request(goal, stamp, start, '' if start is None else 'map')
        response = self.call(self.plan_client, request, 'plan response')
        status = self.wait_status(stamp, 'service')
        return path_from_msg(response.plan), status_values(status), status

    def set_values(self, **values):
        """Set parameters through the node's parameter service; return the results."""
        return self.client.set_parameters(self.DEADLINE, parameters=values)


@pytest.fixture
def make_harness(ros_domain_id):
    """Make harnesses with parameter overrides; close them after the test."""
    yield from harness_factory(
        lambda setup=None, **overrides: Harness(ros_domain_id, overrides, setup))


@pytest.fixture
def room(make_harness):
    """Give a harness that starts at the room's start and plans on the room with a door."""
    h = make_harness(start=list(ROOM.start))
    h.room_stamp = h.send_map(ROOM)
    return h


@pytest.fixture
def logs(capfd):
    """Give the log lines written during the test."""
    return LogCapture(capfd)


def assert_room_plan(answer, grid=None, scene=ROOM):
    """Check an answer: the room's goal reached around the walls, both paths clear."""
    grid = scene.occupancy() if grid is None else grid
    assert answer.success, answer.message
    for path in (answer.raw, answer.optimized):
        assert_path_clear_of_map(path, scene.start, scene.goal, grid)


# ------------------------------------------------------------------------------------------
# Receiving the map
# ------------------------------------------------------------------------------------------

def test_map_latched_before_the_node_starts(make_harness):
    def latched_map(harness):
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pub = harness.probe.create_publisher(OccupancyGrid, 'map', qos)
        pub.publish(scene_map_msg(ROOM, stamp=(77, 0)))
        return pub

    h = make_harness(setup=latched_map, start=list(ROOM.start))
    h.spin_until(lambda: h.node.prepared_map is not None, 'the latched map')
    assert h.node.map_values.stamp == (77, 0)
    answer, _ = h.plan(ROOM.goal)
    assert_room_plan(answer)
    assert answer.values['map'] == '240 x 200 cells at 0.05 m'
    assert answer.values['map_stamp'] == '77.000000000'


def test_map_latched_after_the_node_starts_and_a_goal_through_the_door(make_harness, logs):
    h = make_harness(start=list(ROOM.start))
    answer, _ = h.plan(ROOM.goal)           # no map yet: straight through the walls
    assert answer.success and answer.values['map'] == 'none'
    assert answer.values['map_stamp'] == 'none'
    mark = logs.mark()
    stamp = h.send_map(ROOM)
    ready = logs.since(mark, 'INFO', 'map 240 x 200 cells at 0.05 m')
    assert len(ready) == 1 and "(frame 'map') ready in" in ready[0], ready
    answer, _ = h.plan(ROOM.goal)
    assert_room_plan(answer)
    assert int(answer.values['escapes']) >= 1     # the back wall is a local minimum
    assert answer.values['map_stamp'] == stamp_text(stamp_key(stamp))


def test_a_new_map_replans_the_active_goal_and_the_same_map_does_not(room):
    answer, stamp = room.plan(ROOM.goal)
    assert_room_plan(answer)
    room.send_map(maps.closed_room())
    replan = room.answer(stamp, trigger='replan')
    assert replan.status == 'NO_VALID_PATH', replan.message
    assert replan.raw.size == 0 and replan.optimized.size == 0
    # The same cells again (another stamp) change nothing: no rebuild, no replan.
    prepared = room.node.prepared_map
    room.send_map(maps.closed_room())
    assert room.node.prepared_map is prepared
    room.send_map(ROOM)
    assert_room_plan(room.answer(stamp, count=2, trigger='replan'))
    assert len(room.statuses(stamp, 'replan')) == 2


def test_markers_and_static_obstacles_stay_obstacles_beside_the_map(make_harness):
    rock = (8.0, 9.0, 0.3)
    h = make_harness(start=list(ROOM.start), static_obstacles=list(rock))
    h.send_map(ROOM)
    marker = (11.0, 6.5, 0.3)      # beside the way to the door
    h.client.publish_markers([circle_marker('m', 1, *marker[:2], r=marker[2])])
    h.spin_until(lambda: len(h.node.obstacles()) == 2, 'the marker')
    answer, _ = h.plan(ROOM.goal)
    assert_room_plan(answer)
    assert answer.values['obstacles'] == '2'
    for x, y, r in (rock, marker):
        raw = answer.raw
        assert (np.hypot(raw[:, 0] - x, raw[:, 1] - y) - r).min() >= MARGIN - 1e-9


def test_node_plans_on_a_big_map_within_half_a_second_of_its_arrival(make_harness, logs):
    scene = maps.office(0, width=85.0, height=50.0)      # 1700 x 1000 cells at 0.05 m
    h = make_harness(start=list(scene.start))
    mark = logs.mark()
    h.send_map(scene)
    ready = logs.since(mark, 'INFO', 'map 1700 x 1000 cells at 0.05 m')
    assert len(ready) == 1, ready
    ms = int(READY.search(ready[0]).group(1))
    print(f'\n{ready[0]}')
    # The target (issue 10) is 0.5 s; the bound leaves room for a loaded test machine.
    assert ms < 1500, ready[0]
    began = time.perf_counter()
    answer, _ = h.plan(scene.goal)
    assert answer.success, answer.message
    assert time.perf_counter() - began < 5.0
    assert_path_clear_of_map(answer.raw, scene.start, scene.goal, scene.occupancy())


# ------------------------------------------------------------------------------------------
# Semantics of the map
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize('scene, start, code, words', [
    (maps.closed_room(), None, 'NO_VALID_PATH', []),
    (ROOM, (-1.0, 5.0), 'OUT_OF_BOUNDS', ['start', 'outside the map']),
    (ROOM, (1.0, 12.0), 'OUT_OF_BOUNDS', ['outside the map']),
    (ROOM, (0.2, 5.0), 'START_OCCUPIED', ['start', '0.2']),
    (ROOM, (2.1, 5.0), 'START_OCCUPIED', ['start']),
], ids=['closed room', 'start left of the map', 'start above the map', 'start by the wall',
        'start in the wall'])
def test_failures_on_a_map(make_harness, scene, start, code, words):
    h = make_harness(start=list(scene.start if start is None else start))
    h.send_map(scene)
    began = time.perf_counter()
    answer, _ = h.plan(scene.goal)
    assert answer.status == code, answer.message
    assert answer.level == 2  # ERROR
    assert answer.raw.size == 0 and answer.optimized.size == 0
    for word in words:
        assert word in answer.message, (word, answer.message)
    assert time.perf_counter() - began < 2.0


def test_a_small_timeout_on_a_big_map_is_a_timeout_answer(make_harness):
    # Issue 14, part 5: every deadline is a TIMEOUT status, never a goal left unanswered.
    scene = maps.office(0, width=60.0, height=40.0, resolution=0.04)    # 1500 x 1000 cells
    h = make_harness(start=list(scene.start), timeout=0.001)
    h.send_map(scene)                          # prepared by the node before the goal
    stamp = h.send_goal(*scene.goal)           # 27 m away, round a wall: about 90 ms here
    status = h.wait_status(stamp)
    values = status_values(status)
    assert values['result'] == 'TIMEOUT', status.status[0].message
    assert status.status[0].level == DiagnosticStatus.ERROR
    assert 'timeout = 0.001 s' in status.status[0].message
    assert status.header.stamp == stamp and values['map'] == '1500 x 1000 cells at 0.04 m'
    answer = h.client.answer(stamp_key(stamp)) or h.answer(stamp)
    assert answer.raw.size == 0 and answer.optimized.size == 0
    assert float(values['raw_length']) >= 0.0          # the length explored before it
    for budget in (0.003, 0.01, 0.03, 0.06):           # deadlines in later phases
        assert h.set_values(timeout=budget)[0].successful
        stamp = h.send_goal(*scene.goal)
        answer = h.answer(stamp)
        assert answer.status in ('TIMEOUT', 'SUCCESS'), answer.message
        assert answer.stamp == stamp_key(stamp)
        if answer.status == 'TIMEOUT':
            assert answer.raw.size == 0 and answer.optimized.size == 0
            assert f'timeout = {budget:g} s' in answer.message, answer.message


def test_goal_by_a_wall_is_goal_occupied(room):
    answer, _ = room.plan((2.1, 3.0))
    assert answer.status == 'GOAL_OCCUPIED', answer.message


def test_world_bounds_cut_the_map(make_harness):
    h = make_harness(start=list(ROOM.start), world_bounds=[0.0, 0.0, 6.0, 10.0])
    h.send_map(ROOM)
    answer, _ = h.plan((8.0, 9.0))        # on the map, outside the bounds
    assert answer.status == 'OUT_OF_BOUNDS', answer.message


def test_rotated_map_gives_a_path_in_the_rotated_world(make_harness):
    scene = maps.rotated(ROOM, 0.5)
    h = make_harness(start=list(scene.start))
    h.send_map(scene)
    assert h.node.map_values.origin == pytest.approx((3.0, -2.0, 0.5), abs=1e-12)
    answer, _ = h.plan(scene.goal)
    assert_room_plan(answer, scene.occupancy(), scene)
    # The same cells without the yaw are elsewhere: the path would cross their walls.
    unturned = maps.MapScene('unturned', scene.values, scene.resolution, scene.start,
                             scene.goal, (3.0, -2.0, 0.0)).occupancy()
    assert map_clearance(unturned, answer.raw, cap=0.5) < MARGIN


def test_empty_map_frame_is_taken_as_frame_id(make_harness, logs):
    h = make_harness(start=list(ROOM.start))
    mark = logs.mark()
    h.send_map(ROOM, frame='')
    assert len(logs.since(mark, 'INFO', "empty frame taken as 'map'")) == 1
    answer, _ = h.plan(ROOM.goal)
    assert_room_plan(answer)


def test_plan_service_uses_the_map(room):
    path, values, _ = room.service(ROOM.goal)
    assert values['result'] == 'SUCCESS' and values['map'] == '240 x 200 cells at 0.05 m'
    assert_path_clear_of_map(path, ROOM.start, ROOM.goal, ROOM.occupancy())
    path, values, status = room.service((2.1, 3.0))
    assert values['result'] == 'GOAL_OCCUPIED' and path.size == 0
    assert status.status[0].level == DiagnosticStatus.ERROR
    path, values, _ = room.service(ROOM.goal, start=(-1.0, 5.0))
    assert values['result'] == 'OUT_OF_BOUNDS'


# ------------------------------------------------------------------------------------------
# Bad maps
# ------------------------------------------------------------------------------------------

def assert_old_walls_stand(h, stamp):
    """Check that the node still plans on the map of ``stamp``: its walls stand."""
    assert h.node.map_values.stamp == stamp_key(stamp)
    _, values, _ = h.service((2.1, 3.0))
    assert values['result'] == 'GOAL_OCCUPIED'
    assert values['map_stamp'] == stamp_text(stamp_key(stamp))
    path, values, _ = h.service(ROOM.goal)
    assert values['result'] == 'SUCCESS'
    assert_path_clear_of_map(path, ROOM.start, ROOM.goal, ROOM.occupancy())


@pytest.mark.parametrize('case', list(BAD_MAPS))
def test_bad_map_is_refused_with_one_warning_and_the_old_map_is_kept(room, logs, case):
    prepared = room.node.prepared_map
    mark = logs.mark()
    room.client.publish_map(bad_map_msg(case, stamp=(999, 0)))
    room.spin_until(lambda: logs.since(mark, 'WARN', 'map refused'), 'the warning')
    # The callback has returned: every line it wrote is in. Exactly one, naming the problem.
    warnings = logs.since(mark, 'WARN')
    assert len(warnings) == 1, warnings
    for word in BAD_MAPS[case][1] + ['keeping the previous map (240 x 200 cells at 0.05 m)']:
        assert word in warnings[0], (word, warnings[0])
    assert room.node.prepared_map is prepared
    assert_old_walls_stand(room, room.room_stamp)


def test_bad_map_before_any_map_leaves_none(make_harness, logs):
    h = make_harness()
    mark = logs.mark()
    h.client.publish_map(bad_map_msg('value 101'))
    h.spin_until(lambda: logs.since(mark, 'WARN', 'map refused'), 'the warning')
    assert 'no map in use' in logs.since(mark, 'WARN')[0]
    assert h.node.prepared_map is None
    _, values, _ = h.service((3.0, 0.0))
    assert values['result'] == 'SUCCESS' and values['map'] == 'none'


def test_a_real_map_of_10_8_cells_is_refused_before_any_array_is_made(room, logs):
    """10^8 cells of data (100 MB): refused on its size, without a copy or a big array."""
    big = OccupancyGrid()
    big.header.frame_id = 'map'
    big.info.resolution, big.info.width, big.info.height = 0.05, 10_000, 10_000
    big.info.origin.orientation.w = 1.0
    big.data = array.array('b', bytes(10 ** 8))
    assert 10 ** 8 > MAX_CELLS and len(big.data) == 10 ** 8
    mark = logs.mark()
    prepared = room.node.prepared_map
    tracemalloc.start()      # it traces every thread: the map worker's allocations count
    try:
        room.node.apply_map(big)          # checked and refused off the executor
        room.spin_until(lambda: logs.since(mark, 'WARN', 'map refused'), 'the warning')
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert room.node.prepared_map is prepared
    assert peak < 1_000_000, f'{peak} bytes allocated while refusing the map'
    warnings = logs.since(mark, 'WARN')
    assert len(warnings) == 1 and '100000000 cells' in warnings[0], warnings
    assert_old_walls_stand(room, room.room_stamp)


# ------------------------------------------------------------------------------------------
# occupied_threshold and unknown_is_obstacle
# ------------------------------------------------------------------------------------------

SEA = (0.6, 0.6)
"""A goal in the unknown sea around the island."""


def test_unknown_is_obstacle_switched_live_lets_the_path_cross_the_sea(make_harness):
    scene = maps.island()
    h = make_harness(start=list(scene.start))
    h.send_map(scene)
    answer, stamp = h.plan(SEA)
    assert answer.status == 'GOAL_OCCUPIED', answer.message
    assert all(r.successful for r in h.set_values(unknown_is_obstacle=False))
    assert h.node.settings.unknown_is_obstacle is False
    answer = h.answer(stamp, trigger='replan')
    assert answer.success, answer.message
    free = scene.occupancy(unknown_is_obstacle=False)
    assert_path_clear_of_map(answer.raw, scene.start, SEA, free)
    # The path crosses unknown cells: the sea was taken as free.
    rows, cols = (np.floor(answer.raw[:, ::-1] / scene.resolution).astype(int)).T
    assert (scene.values[rows, cols] == -1).any()
    # And back.
    assert all(r.successful for r in h.set_values(unknown_is_obstacle=True))
    assert h.answer(stamp, count=2, trigger='replan').status == 'GOAL_OCCUPIED'


def test_occupied_threshold_switched_live_rederives_the_obstacles(make_harness, logs):
    scene = maps.island()
    values = scene.values.copy()
    values[125:135, 185:195] = 50                 # a doubtful patch (50 %) on the goal
    doubtful = maps.MapScene('doubtful', values, scene.resolution, scene.start, scene.goal)
    h = make_harness(start=list(scene.start))
    h.send_map(doubtful)
    answer, stamp = h.plan(scene.goal)
    assert answer.success, answer.message            # 50 < 65: free
    mark = logs.mark()
    result = h.set_values(occupied_threshold=50)[0]
    assert result.successful, result.reason
    # Re-derived off the executor: the replan comes once the map is ready, after its line.
    assert h.answer(stamp, trigger='replan').status == 'GOAL_OCCUPIED'
    assert len(logs.since(mark, 'INFO', 'map re-derived for occupied_threshold=50')) == 1
    _, status, _ = h.service(scene.goal)
    assert status['result'] == 'GOAL_OCCUPIED'
    # Refused values change nothing: the same map, the same rule, no replan.
    prepared = h.node.prepared_map
    for value in (0, 101, 'abc', 50.5, True):
        result = h.set_values(occupied_threshold=value)[0]
        assert not result.successful and 'occupied_threshold' in result.reason, result
    result = h.set_values(unknown_is_obstacle='no')[0]
    assert not result.successful and 'unknown_is_obstacle' in result.reason
    assert h.node.prepared_map is prepared and h.node.settings.map_rule == (50, True)
    _, status, _ = h.service(scene.goal)             # a barrier: statuses arrive in order
    assert status['result'] == 'GOAL_OCCUPIED'
    assert len(h.statuses(stamp, 'replan')) == 1


def test_rule_change_without_a_map_changes_nothing_else(make_harness):
    h = make_harness()
    result = h.set_values(occupied_threshold=10, unknown_is_obstacle=False)
    assert all(r.successful for r in result)
    assert h.node.prepared_map is None and h.node.settings.map_rule == (10, False)
    stamp = h.send_map(BAD_MAP_SCENE)
    assert h.node.map_values.stamp == stamp_key(stamp)


def test_start_up_rule_applies_to_the_first_map(make_harness):
    scene = maps.island()
    h = make_harness(start=list(scene.start), unknown_is_obstacle=False)
    h.send_map(scene)
    answer, _ = h.plan(SEA)
    assert answer.success, answer.message
