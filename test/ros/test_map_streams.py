"""
Maps that stream (issue 15): prepared off the executor, and Nav2 costmaps on ``map``.

A 4,000 x 4,000 map takes the worker about 2 s; goals are answered on the previous map
meanwhile, each answer naming the map it used (``map_stamp``), and the active goal is
replanned once the new map is ready. A Nav2 global costmap remapped to ``map`` plans with
the settings the message contract gives (``occupied_threshold: 99``, a small
``safety_margin``), without inflating twice. In-process, an isolated context per test,
bounded waits (:class:`ros_harness.NodeHarness`).
"""

from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.conversions import stamp_text
from apf_dwa_planner.ros.qos import MAP_QOS
from apf_dwa_planner.tools import maps
from map_harness import map_clearance
from nav_msgs.msg import OccupancyGrid
import numpy as np
import pytest
from ros_harness import harness_factory
from ros_harness import NodeHarness

ROOM = maps.room_with_door()


class CostmapHarness(NodeHarness):
    """The planner with ``map`` remapped to ``global_costmap/costmap``, as on a Nav2 robot."""

    NODE_ARGS = ['--ros-args', '-r', 'map:=global_costmap/costmap']


def costmap_publisher(harness):
    """Publish the client's maps where Nav2's global costmap goes (reliable, latched)."""
    harness.client.map_publisher = harness.probe.create_publisher(
        OccupancyGrid, 'global_costmap/costmap', MAP_QOS)


@pytest.fixture
def make(ros_domain_id):
    """Make harnesses with parameter overrides; close them after the test."""
    yield from harness_factory(lambda **overrides: NodeHarness(ros_domain_id, overrides))


@pytest.fixture
def make_nav2(ros_domain_id):
    """Make harnesses whose planner takes the costmap as its map."""
    yield from harness_factory(lambda **overrides: CostmapHarness(
        ros_domain_id, overrides, costmap_publisher))


def test_a_4000_x_4000_map_arrives_while_goals_are_served(make):
    h = make(start=list(ROOM.start))
    room_stamp = stamp_text(stamp_key(h.send_map(ROOM)))
    key = h.client.send_goal(*ROOM.goal)
    first = h.client.wait_for_answer(key, h.DEADLINE)
    assert first.success and first.values['map_stamp'] == room_stamp
    big = np.zeros((4000, 4000), dtype=np.int8)
    big[::400, :] = 100                                   # walls every 20 m, a door in each
    big[:, ::400] = 100
    big[200::400, :] = 0
    big[:, 200::400] = 0
    big_key = h.client.set_map(big, 0.05, (-100.0, -100.0, 0.0))
    h.spin_until(lambda: h.node.map_busy, 'the worker busy with the big map')
    served = []
    while h.node.map_busy:                               # goals go on being answered
        answer = h.client.plan(None, ROOM.goal, h.DEADLINE)
        if h.node.map_busy:
            served.append(answer)
    assert served, 'no goal was answered while the big map was prepared'
    assert all(a.success and a.values['map_stamp'] == room_stamp for a in served)
    replan = h.client.wait_for_answer(key, 60.0, h.client.uses_map(big_key))
    assert replan.trigger == 'replan' and replan.values['map'] == '4000 x 4000 cells at 0.05 m'
    assert h.node.prepared_map.grid.shape == (4000, 4000)


# --- Nav2 costmaps ----------------------------------------------------------------------------

INSCRIBED = 0.22
"""The robot's inscribed radius of the costmap, m (a TurtleBot's)."""
INFLATION = 0.55
"""Nav2's inflation_radius, m."""
SCALING = 3.0
"""Nav2's cost_scaling_factor, 1/m."""


def costmap(resolution=0.05, door=0.8):
    """
    Draw a Nav2 global costmap as ``global_costmap/costmap`` publishes it (OccupancyGrid).

    A 10 x 6 m room split by a wall with a door ``door`` m wide; lethal cells 100, cells
    whose centres lie within the inscribed radius of a lethal one 99 (Nav2's 253), beyond
    it Nav2's exponential decay ``252 exp(-SCALING (d - INSCRIBED))`` out to the inflation
    radius, translated to 1..98 as Nav2's costmap publisher does (``1 + 97 (cost - 1) /
    251``), and 0 beyond.
    """
    canvas = maps.Canvas(10.0, 6.0, resolution)
    canvas.walls(0.1)
    canvas.box(4.95, 0.0, 5.05, 6.0)
    canvas.box(4.95, 3.0 - door / 2, 5.05, 3.0 + door / 2, 0)
    lethal = canvas.values == 100
    grid = OccupancyMap(lethal, resolution)
    rows, cols = np.nonzero(lethal)
    ys, xs = (np.indices(lethal.shape) + 0.5) * resolution
    distance = np.full(lethal.shape, np.inf)
    for r, c in zip(rows.tolist(), cols.tolist()):   # brute force, small map
        r0, r1 = max(r - 12, 0), r + 13
        c0, c1 = max(c - 12, 0), c + 13
        d = np.hypot(xs[r0:r1, c0:c1] - (c + 0.5) * resolution,
                     ys[r0:r1, c0:c1] - (r + 0.5) * resolution)
        np.minimum(distance[r0:r1, c0:c1], d, out=distance[r0:r1, c0:c1])
    cost = np.where(distance <= INSCRIBED, 253.0,
                    252.0 * np.exp(-SCALING * (distance - INSCRIBED)))
    cost = np.where(distance > INFLATION, 0.0, cost)
    values = np.where(cost >= 253, 99, np.where(cost >= 1, 1 + 97 * (cost - 1) // 251, 0))
    values = np.where(lethal, 100, values).astype(np.int8)
    return values, grid


@pytest.mark.parametrize('settings, passes', [
    ({'occupied_threshold': 99, 'safety_margin': 0.05}, True),    # the contract's settings
    ({}, False),                                                  # 65 and 0.2: twice
])
def test_a_nav2_costmap_on_map_plans_through_the_door_without_inflating_twice(
        make_nav2, settings, passes):
    values, lethal = costmap()
    assert values.max() == 100 and (values == 99).any() and ((values > 0) & (values < 99)).any()
    start, goal = (2.0, 1.2), (8.0, 4.8)          # through the door, at a slant
    h = make_nav2(start=list(start), **settings)
    key = h.client.set_map(values, 0.05, (0.0, 0.0, 0.0))
    h.spin_until(lambda: h.node.map_values is not None, 'the costmap')
    answer = h.client.plan(start, goal, h.DEADLINE)
    assert answer.values['map_stamp'] == stamp_text(key)
    if not passes:       # the costmap's inflation and the margin on top shut the door
        assert answer.status == 'NO_VALID_PATH', answer.message
        return
    assert answer.success, answer.message
    clearance = map_clearance(lethal, answer.optimized, cap=1.0)
    # The robot's centre keeps out of the inscribed band (its footprint off the lethal
    # cells) and goes through the inflation band, which only the costmap's cost would
    # keep it out of: the obstacles were inflated once.
    assert INSCRIBED <= clearance <= INSCRIBED + 0.05 + 0.05, clearance
