"""
Robustness of the running planner node against bad goals and starts (issue 5), in process.

Bad goals on the topic (non-finite, out of range, a foreign frame, occupied), any finite
goal orientation, an empty goal frame, an occupied or out-of-bounds start, start == goal, a
bad ``initialpose``, a far goal, bad requests of the ``plan`` service, and an enclosed goal
that ends at the timeout. Every case ends with the checks of :mod:`robustness_harness` (the
node alive, every status keeps the contract, the next normal goal planned correctly). The
cases ``test_node.py`` already covers (a NaN goal, ``odom`` frame) are extended here, not
repeated.
"""

import math

from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.status import status_values
import numpy as np
import pytest
from robustness_harness import harnesses
from robustness_harness import NORMAL_GOAL
from robustness_harness import own_domain
from robustness_harness import ROCK
from robustness_harness import rocky_harness
from ros_harness import assert_valid_path
from ros_harness import circle_marker
from ros_harness import MARGIN
from ros_harness import plan_request
from ros_harness import ring
from visualization_msgs.msg import Marker

domain_id = pytest.fixture(name='domain_id')(own_domain)
make_harness = pytest.fixture(name='make_harness')(harnesses)
rocky = pytest.fixture(name='rocky')(rocky_harness)

# ------------------------------------------------------------------------------------------
# Goals
# ------------------------------------------------------------------------------------------

BAD_GOALS = {
    'x nan': ({'x': math.nan, 'y': 1.0}, 'INVALID_GOAL', ['finite']),
    'y -inf': ({'x': 1.0, 'y': -math.inf}, 'INVALID_GOAL', ['finite']),
    'z nan': ({'x': 1.0, 'y': 1.0, 'z': math.nan}, 'INVALID_GOAL', ['finite']),
    'z inf': ({'x': 1.0, 'y': 1.0, 'z': math.inf}, 'INVALID_GOAL', ['finite']),
    'w inf': ({'x': 1.0, 'y': 1.0, 'q': (0.0, 0.0, 0.0, math.inf)}, 'INVALID_GOAL',
              ['orientation']),
    'x nan q nan': ({'x': math.nan, 'y': math.nan, 'q': (math.nan,) * 4}, 'INVALID_GOAL',
                    ['finite']),
    'huge x': ({'x': 1e300, 'y': 0.0}, 'INVALID_GOAL', ['1e+09']),
    'max float y': ({'x': 0.0, 'y': -1.7976931348623157e308}, 'INVALID_GOAL', ['1e+09']),
    'frame odom': ({'x': 1.0, 'y': 1.0, 'frame': 'odom'}, 'FRAME_MISMATCH', ["'odom'"]),
    'frame /map': ({'x': 1.0, 'y': 1.0, 'frame': '/map'}, 'FRAME_MISMATCH', ["'/map'"]),
    'frame map+space': ({'x': 1.0, 'y': 1.0, 'frame': 'map '}, 'FRAME_MISMATCH', ["'map '"]),
    'frame long': ({'x': 1.0, 'y': 1.0, 'frame': 'f' * 5000}, 'FRAME_MISMATCH', ['fff']),
    'goal at rock centre': ({'x': ROCK[0], 'y': ROCK[1]}, 'GOAL_OCCUPIED', ['inside']),
    'goal on rock surface': ({'x': ROCK[0] + ROCK[2], 'y': ROCK[1]}, 'GOAL_OCCUPIED',
                             ['safety_margin']),
    'goal just inside margin': ({'x': ROCK[0], 'y': ROCK[1] + ROCK[2] + MARGIN - 1e-6},
                                'GOAL_OCCUPIED', ['safety_margin']),
}


@pytest.mark.parametrize('case', list(BAD_GOALS), ids=list(BAD_GOALS))
def test_bad_goal_is_refused_and_the_next_goal_is_planned(rocky, case):
    goal, code, words = BAD_GOALS[case]
    goal = dict(goal)
    stamp = rocky.send_goal(goal.pop('x'), goal.pop('y'), **goal)
    status = rocky.expect_failure(stamp, {code})
    for word in words:
        assert word in status.status[0].message, (word, status.status[0].message)
    # A refused goal clears the active goal (an occupied one stays active).
    replans = rocky.replans()
    rocky.set_obstacles([ROCK, (3.0, 4.0, 0.5)])
    rocky.set_obstacles([ROCK])
    rocky.status_barrier()
    expected = 0 if code in ('INVALID_GOAL', 'FRAME_MISMATCH') else 2
    assert rocky.replans() - replans == expected
    assert len(rocky.statuses(stamp, 'replan')) == expected
    rocky.assert_next_goal_planned([ROCK])


QUATERNIONS = {
    'zero': ((0.0, 0.0, 0.0, 0.0), 'zero quaternion'),
    'tiny': ((0.0, 0.0, 1e-200, 0.0), 'zero quaternion'),
    'long': ((0.0, 0.0, 0.0, 2.0), 'normalised'),
    'huge': ((0.0, 0.0, 1e300, 1e300), 'normalised'),
    'max float': ((1.7e308, -1.7e308, 1.7e308, 1.7e308), 'normalised'),
    'subnormal': ((0.0, 0.0, 5e-324, 5e-324), 'zero quaternion'),
}


@pytest.mark.parametrize('case', list(QUATERNIONS), ids=list(QUATERNIONS))
def test_any_finite_goal_orientation_plans_with_unit_poses(rocky, case):
    """A finite quaternion of any norm is accepted; every pose published is a unit one."""
    q, note = QUATERNIONS[case]
    stamp = rocky.send_goal(*NORMAL_GOAL, q=q)
    status, _, optimized = rocky.expect_success(stamp, NORMAL_GOAL, [ROCK])
    assert note in status.status[0].message
    last = optimized.poses[-1].pose.orientation
    if note == 'normalised':
        v = np.array(q) / np.max(np.abs(q))
        v /= np.linalg.norm(v)
        np.testing.assert_allclose((last.x, last.y, last.z, last.w), v, atol=1e-12)
    rocky.assert_next_goal_planned([ROCK])


def test_empty_goal_frame_plans_and_says_so(rocky):
    stamp = rocky.send_goal(*NORMAL_GOAL, frame='')
    status, raw, _ = rocky.expect_success(stamp, NORMAL_GOAL, [ROCK])
    assert 'empty frame_id' in status.status[0].message
    assert raw.header.frame_id == 'map'
    rocky.assert_next_goal_planned([ROCK])


def test_start_inside_an_obstacle_then_freed(rocky):
    # initialpose into the rock: the next goal is START_OCCUPIED.
    rocky.set_start(ROCK[0], ROCK[1] + 0.1)
    stamp = rocky.send_goal(*NORMAL_GOAL)
    status = rocky.expect_failure(stamp, {'START_OCCUPIED'})
    assert 'start' in status.status[0].message and 'inside' in status.status[0].message
    # The occupied goal stays active: when the rock moves away, the replan succeeds.
    moved = (3.0, 3.0, 0.5)
    rocky.set_obstacles([moved])
    rocky.expect_success(stamp, NORMAL_GOAL, [moved], trigger='replan')
    rocky.set_start(0.0, 0.0)
    rocky.set_obstacles([ROCK])
    rocky.assert_next_goal_planned([ROCK])


def test_obstacle_dropped_onto_the_start_and_goal_during_an_active_goal(rocky):
    stamp = rocky.send_goal(*NORMAL_GOAL)
    rocky.expect_success(stamp, NORMAL_GOAL, [ROCK])
    on_start = (0.0, 0.3, 0.4)
    rocky.set_obstacles([ROCK, on_start])
    rocky.expect_failure(stamp, {'START_OCCUPIED'}, trigger='replan')
    on_goal = (NORMAL_GOAL[0], NORMAL_GOAL[1] - 0.5, 0.45)
    rocky.set_obstacles([ROCK, on_goal])
    rocky.expect_failure(stamp, {'GOAL_OCCUPIED'}, trigger='replan', count=2)
    rocky.set_obstacles([ROCK])
    rocky.expect_success(stamp, NORMAL_GOAL, [ROCK], trigger='replan', count=3)
    rocky.assert_next_goal_planned([ROCK])


def test_goal_and_start_outside_world_bounds(make_harness):
    h = make_harness(world_bounds=[-1.0, -2.0, 7.0, 2.0])
    h.set_obstacles([ROCK])
    status = h.expect_failure(h.send_goal(7.5, 0.0), {'OUT_OF_BOUNDS'})
    assert 'goal' in status.status[0].message and 'world_bounds' in status.status[0].message
    h.expect_failure(h.send_goal(0.0, -2.000001), {'OUT_OF_BOUNDS'})
    # The border belongs to the world.
    h.expect_success(h.send_goal(7.0, 0.0), (7.0, 0.0), [ROCK])
    h.set_start(-3.0, 0.0)
    status = h.expect_failure(h.send_goal(*NORMAL_GOAL), {'OUT_OF_BOUNDS'})
    assert 'start' in status.status[0].message
    h.set_start(0.0, 0.0)
    h.assert_next_goal_planned([ROCK])


def test_start_equals_goal(rocky):
    stamp = rocky.send_goal(0.0, 0.0)
    status, raw, optimized = rocky.expect_success(stamp, (0.0, 0.0), [ROCK])
    assert len(raw.poses) == len(optimized.poses) == 1
    assert status_values(status)['optimized_length'] == '0.0000'
    # From an occupied start, start == goal is no success either.
    rocky.set_start(ROCK[0], ROCK[1])
    rocky.expect_failure(rocky.send_goal(ROCK[0], ROCK[1]), {'START_OCCUPIED'})
    rocky.set_start(0.0, 0.0)
    rocky.assert_next_goal_planned([ROCK])


def test_bad_initialpose_is_ignored(rocky):
    """A non-finite, out-of-range or foreign-frame initialpose leaves the start as it was."""
    rocky.set_start(0.0, -1.0)
    # Record the node's start after each initialpose it takes (the executor reads the
    # subscription's callback when it runs it).
    starts = []
    sub = next(s for s in rocky.node.subscriptions if s.topic_name.endswith('/initialpose'))
    take = sub.callback

    def recording(msg):
        take(msg)
        starts.append(rocky.node.start)

    sub.callback = recording
    bad = ((math.nan, 0.0, 'map'), (0.0, math.inf, 'map'), (1e300, 0.0, 'map'),
           (1.0, 1.0, 'odom'))
    for count, (x, y, frame) in enumerate(bad, start=1):
        # One at a time: the subscription keeps only the last message (depth 1).
        rocky.send_start(x, y, frame)
        rocky.spin_until(lambda: len(starts) == count, f'initialpose {count} taken')
    assert starts == [(0.0, -1.0)] * len(bad)
    rocky.set_start(0.5, -1.0)  # and a good one is still taken
    assert starts[-1] == (0.5, -1.0)
    rocky.assert_next_goal_planned([ROCK])


def test_far_goal_within_range_is_a_typed_failure(make_harness):
    h = make_harness(timeout=0.2, max_iterations=10_000_000)
    h.set_obstacles([ROCK])
    status = h.expect_failure(h.send_goal(5e8, -5e8), {'TIMEOUT', 'NO_VALID_PATH'})
    assert float(status_values(status)['planning_time_ms']) >= 0.0
    h.assert_next_goal_planned([ROCK])


def test_plan_service_with_bad_requests(rocky):
    """The ``plan`` service survives bad requests too, and answers the next one right."""
    def request(goal, start=None, start_frame='', goal_frame='map'):
        return plan_request(goal, rocky.next_stamp(), start, start_frame, goal_frame)

    for req, code in ((request((1e300, 0.0)), 'INVALID_GOAL'),
                      (request((1.0, 0.0), (math.inf, 0.0), 'map'), 'INVALID_GOAL'),
                      (request((1.0, 0.0), (-1e12, 0.0), 'map'), 'INVALID_GOAL'),
                      (request((1.0, 0.0), (ROCK[0], ROCK[1]), 'map'), 'START_OCCUPIED'),
                      (request((1.0, 0.0), goal_frame='/map'), 'FRAME_MISMATCH')):
        response = rocky.call(rocky.plan_client, req, 'plan')
        assert response.plan.poses == []
        rocky.expect_failure(req.goal.header.stamp, {code}, trigger='service')
    req = request(NORMAL_GOAL)
    response = rocky.call(rocky.plan_client, req, 'plan')
    assert_valid_path(path_from_msg(response.plan), (0.0, 0.0), NORMAL_GOAL, [ROCK])
    rocky.assert_next_goal_planned([ROCK])


# ------------------------------------------------------------------------------------------
# Enclosed goal, timeout
# ------------------------------------------------------------------------------------------

def test_enclosed_goal_is_a_typed_failure_within_timeout(make_harness):
    timeout = 0.25
    h = make_harness(timeout=timeout, max_iterations=10_000_000)
    walls = ring((5.0, 5.0), 1.5, 16, 0.5)  # centres 0.59 m apart: closed
    h.set_obstacles(walls)
    stamp = h.send_goal(5.0, 5.0)
    status = h.expect_failure(stamp, {'TIMEOUT', 'NO_VALID_PATH'})
    values = status_values(status)
    # The plan stops at the timeout (checked every step), not whenever it is done.
    assert float(values['planning_time_ms']) <= 1000.0 * timeout + 1000.0, values
    if values['result'] == 'TIMEOUT':
        assert float(values['planning_time_ms']) >= 1000.0 * timeout
        assert 'timeout' in status.status[0].message
    # Open a 1.3 m gap (delete three neighbours): the active goal is replanned and reached.
    h.send_markers([circle_marker('obs', i, action=Marker.DELETE) for i in (10, 11, 12)])
    opened = np.delete(walls, [10, 11, 12], axis=0)
    h.start = (0.0, 0.0)
    h.expect_success(stamp, (5.0, 5.0), opened, trigger='replan')
    h.set_obstacles([ROCK])
    h.assert_next_goal_planned([ROCK])
