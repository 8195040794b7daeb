"""
Missions of the simulated robot in worlds it has never seen (issue 15), without Gazebo.

The planner node, the client and the test tooling's robot and mapper
(:mod:`apf_dwa_planner.tools.sim_mission`) share one executor in the test thread
(:class:`sim_harness.MovingHarness`): the robot follows the newest ``optimized_path`` and
publishes its pose at 20 Hz; the mapper reveals the hidden map within 4 m, with line of
sight, and publishes it twice a second. The planner runs with ``unknown_is_obstacle:
false`` and replans every 0.5 s, the robot drives at 2 m/s (as 1 m/s with 1 s periods, twice
as fast). Every wait is bounded by the mission's timeout; nothing is timed.
"""

from apf_dwa_planner.ros.replanning import way_changed
from apf_dwa_planner.tools import maps
from apf_dwa_planner.tools.sim_mission import World
import pytest
from ros_harness import harness_factory
from ros_harness import MARGIN
from sim_harness import closed_door
from sim_harness import EXPLORE
from sim_harness import MovingHarness
from sim_harness import truth_clearance
from sim_harness import world

UNKNOWN_WORLDS = {
    'office': lambda: world(maps.office(2, 20.0, 14.0)),
    'maze': lambda: world(maps.maze(cells=(4, 3))),
}


@pytest.fixture
def make(ros_domain_id):
    """Make moving-robot harnesses for exploration; close them after the test."""
    yield from harness_factory(lambda **overrides: MovingHarness(
        ros_domain_id, dict(EXPLORE, **overrides)))


def assert_safe(result, hidden):
    """Check that the driven trajectory keeps half the margin from every true wall."""
    clearance = truth_clearance(result, hidden.truth, hidden.resolution, hidden.origin)
    assert clearance >= MARGIN / 2, f'the robot came {clearance:.3f} m near a wall'


@pytest.mark.parametrize('name', sorted(UNKNOWN_WORLDS))
def test_the_robot_reaches_a_goal_in_a_world_it_has_never_seen(make, name):
    hidden = UNKNOWN_WORLDS[name]()
    h = make()
    result = h.mission(hidden)
    assert result.outcome == 'ARRIVED', result.message
    assert_safe(result, hidden)
    assert result.replans >= 3 and len(result.paths) >= 3     # planned again on the way
    assert (result.known == -1).any()                          # and never saw it all
    start_gap = ((result.trajectory[0] - hidden.start) ** 2).sum() ** 0.5
    end_gap = ((result.trajectory[-1] - hidden.goal) ** 2).sum() ** 0.5
    assert start_gap < 1e-9 and end_gap <= 0.25


def test_a_goal_behind_a_door_that_turns_out_shut_ends_in_a_typed_failure(make):
    hidden = closed_door()
    h = make()
    result = h.mission(hidden, settle=2.0)
    assert result.outcome in ('NO_VALID_PATH', 'GOAL_OCCUPIED'), result.message
    assert_safe(result, hidden)
    assert result.driven > 1.0                 # it went to look, and did not go round and
    assert result.trajectory[:, 0].max() < 8.0  # round: the failure stood, the robot still


def test_the_map_grows_while_a_goal_is_active(make):
    canvas = maps.Canvas(10.0, 10.0, 0.05)
    canvas.walls(0.15)
    canvas.box(3.0, 3.0, 3.2, 7.0)              # a wall between start and goal, which lies
    hidden = World('wall', canvas.values, 0.05,  # on the first map (unknown, behind it):
                   (0.0, 0.0, 0.0), (2.0, 5.0), (3.9, 5.0))   # a goal off the map is refused
    h = make()
    result = h.mission(hidden, grow=True)
    assert result.outcome == 'ARRIVED', result.message
    assert_safe(result, hidden)
    statuses = h.client.statuses
    sizes = {v.value for s in statuses for v in s.status[0].values if v.key == 'map'}
    stamps = {v.value for s in statuses for v in s.status[0].values if v.key == 'map_stamp'}
    assert len(sizes) >= 2 and len(stamps) >= 3, (sizes, stamps)


def test_the_way_round_stays_on_a_static_known_map(make):
    hidden = world(maps.office(2, 20.0, 14.0))
    h = make()
    result = h.mission(hidden, known=True)
    assert result.outcome == 'ARRIVED', result.message
    assert result.replans >= 5 and result.kept >= 1
    changes = sum(way_changed(a, b) for a, b in zip(result.paths[:-1], result.paths[1:]))
    assert changes <= max(1, 0.02 * result.replans), (changes, result.replans)
