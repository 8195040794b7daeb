"""
In-process tests of the planner of a moving robot (issue 15): poses, replans, arrival, cancel.

Each test has an isolated context, a planner node and a probe in a fresh namespace, one
executor spun in the test thread, bounded waits (:class:`sim_harness.MovingHarness`). The
robot's poses are published like AMCL's (``pose``) or a simulator's (``odom``), by the
project's :class:`~apf_dwa_planner.ros.client.SimLink`. Where a test shows that something
does *not* happen (no replan without a pose stream, none after arrival), it spins several
replan periods and then looks: a bounded wait, not a timed assertion.
"""

from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.status import status_values
from apf_dwa_planner.tools import maps
from builtin_interfaces.msg import Time
from map_harness import LogCapture
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from ros_harness import harness_factory
from sim_harness import MovingHarness
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

ROCK = [(3.0, 0.0, 0.5)]
OK, ERROR = 0, 2   # DiagnosticStatus levels, as the client's Answer gives them


@pytest.fixture
def make(ros_domain_id):
    """Make moving-robot harnesses with parameter overrides; close them after the test."""
    yield from harness_factory(lambda setup=None, **overrides: MovingHarness(
        ros_domain_id, overrides, setup))


@pytest.fixture
def logs(capfd):
    """Give the log lines written during the test."""
    return LogCapture(capfd)


def service_values(h, goal=(1.0, 1.0)):
    """Call ``plan`` from the current start; return the status values."""
    return h.client.plan(None, goal, h.DEADLINE).values


def latest(h, stamp, trigger=None, count=1):
    """Wait for ``count`` statuses of this stamp (and trigger); return the last one's values."""
    h.spin_until(lambda: len(h.statuses(stamp, trigger)) >= count,
                 f'{count} statuses ({trigger}) of stamp {stamp.sec}')
    return status_values(h.statuses(stamp, trigger)[-1])


def answer(h, stamp, predicate=lambda a: True):
    """Wait for the latest complete answer of a goal that satisfies ``predicate``."""
    return h.client.wait_for_answer(stamp_key(stamp), h.DEADLINE, predicate)


def underway(make, goal, **overrides):
    """Return a harness whose robot, at (0, 0) on its pose stream, has a goal planned."""
    h = make(**overrides)
    h.pose(0.0, 0.0)
    h.wait_start((0.0, 0.0))
    stamp = h.send_goal(*goal)
    assert answer(h, stamp).success
    return h, stamp


# --- where the start comes from -----------------------------------------------------------

def test_the_newest_of_pose_odom_initialpose_and_a_set_start_is_the_start(make):
    h = make(start=[0.5, 0.5])
    assert service_values(h)['start_source'] == 'parameter'
    h.pose(2.0, 1.0)
    h.wait_start((2.0, 1.0))
    values = service_values(h)
    assert values['start'] == '(2.000, 1.000)' and values['start_source'] == 'pose'
    h.pose(3.0, 1.0, odom=True)                    # odometry in the planning frame
    h.wait_start((3.0, 1.0))
    assert service_values(h)['start_source'] == 'odom'
    h.client.set_start(4.0, 1.0)
    h.wait_start((4.0, 1.0))
    assert service_values(h)['start_source'] == 'initialpose'
    assert h.client.set_parameters(h.DEADLINE, start=[5.0, 1.0])[0].successful
    assert service_values(h)['start_source'] == 'parameter' and h.node.start == (5.0, 1.0)
    h.pose(-300.0, 40.0)                            # a jump (relocalised): accepted
    h.wait_start((-300.0, 40.0))


def test_odometry_in_another_frame_is_refused_with_one_warning_a_minute(make, logs):
    h = make(start=[0.5, 0.5])
    mark = logs.mark()
    for k in range(4):
        h.pose(1.0 + k, 1.0, frame='odom', odom=True)
        h.client.barrier(h.DEADLINE)
    warnings = logs.since(mark, 'WARN', 'odom ignored')
    assert len(warnings) == 1, warnings
    assert "odom is in frame 'odom', not the planning frame 'map'" in warnings[0]
    assert h.node.start == (0.5, 0.5)
    h.pose(7.0, 7.0, frame='odom')                  # a pose in the wrong frame: refused too
    h.spin_until(lambda: logs.since(mark, 'WARN', 'pose ignored'), 'the pose warning')
    assert "pose is in frame 'odom'" in logs.since(mark, 'WARN', 'pose ignored')[0]
    assert h.node.start == (0.5, 0.5)


def test_poses_that_are_not_finite_or_too_far_are_refused_as_goals_are(make, logs):
    h = make(start=[0.5, 0.5])
    mark = logs.mark()
    h.pose(float('nan'), 1.0)
    h.spin_until(lambda: logs.since(mark, 'WARN', 'pose ignored'), 'the warning')
    assert 'pose position must be finite' in logs.since(mark, 'WARN', 'pose ignored')[0]
    h.pose(2e9, 1.0, odom=True)
    h.spin_until(lambda: logs.since(mark, 'WARN', 'odom ignored'), 'the warning')
    assert '1e+09' in logs.since(mark, 'WARN', 'odom ignored')[0]
    h.client.barrier(h.DEADLINE)
    assert h.node.start == (0.5, 0.5)


def test_a_stale_pose_ends_in_start_unknown_until_a_fresh_one_comes(make):
    h = make(pose_timeout=1.0, replan_period=0.2)
    now = h.probe.get_clock().now().nanoseconds
    old = divmod(now - 10 * 1_000_000_000, 1_000_000_000)       # stamped 10 s ago
    h.pose(1.0, 1.0, stamp=old)
    h.wait_start((1.0, 1.0))
    stamp = h.send_goal(6.0, 1.0)
    first = answer(h, stamp)
    assert first.status == 'START_UNKNOWN' and first.level == ERROR
    for words in ('is 10', 's old, older than pose_timeout = 1 s', 'localisation stopped',
                  'pose, odom or initialpose', 'ros2 param set'):
        assert words in first.message, (words, first.message)
    assert first.raw.size == 0 and first.optimized.size == 0
    assert first.values['start_source'] == 'pose' and first.values['goal'] == '(6.000, 1.000)'
    assert service_values(h)['result'] == 'START_UNKNOWN'       # the service too
    h.pose(1.5, 1.0)                                # fresh again: the next period replans
    replan = answer(h, stamp, lambda a: a.success)
    assert replan.trigger == 'replan' and replan.values['start'] == '(1.500, 1.000)'


def test_the_stream_that_stops_is_told_once(make):
    h = make(pose_timeout=0.3, replan_period=0.1)
    h.pose(1.0, 1.0)
    h.wait_start((1.0, 1.0))
    stamp = h.send_goal(6.0, 1.0)
    assert latest(h, stamp, 'goal')['result'] == 'SUCCESS'
    h.spin_until(lambda: any(status_values(s)['result'] == 'START_UNKNOWN'
                             for s in h.statuses(stamp, 'replan')), 'START_UNKNOWN')
    h.pause(0.6)                                     # six periods more, no pose
    unknown = [s for s in h.statuses(stamp) if status_values(s)['result'] == 'START_UNKNOWN']
    assert len(unknown) == 1


def test_without_a_pose_stream_each_goal_gets_one_answer(make):
    h = make(start=[0.5, 0.5], replan_period=0.1)
    h.client.set_start(1.0, 1.0)                    # initialpose is no stream
    h.wait_start((1.0, 1.0))
    stamp = h.send_goal(6.0, 1.0)
    assert latest(h, stamp)['result'] == 'SUCCESS'
    h.pause(0.6)
    h.client.barrier(h.DEADLINE)
    assert len(h.statuses(stamp)) == 1


# --- replans ------------------------------------------------------------------------------

def test_replans_come_every_period_from_the_newest_pose_with_the_goals_stamp(make):
    h = make(replan_period=0.2)
    h.pose(0.0, 0.0)
    h.wait_start((0.0, 0.0))
    h.client.set_obstacles(ROCK)
    h.spin_until(lambda: len(h.node.obstacles()) == 1, 'the rock')
    h.send_goal(6.0, 0.0, stamp=Time())             # a zero stamp: the node's clock, kept
    h.spin_until(lambda: h.link.path is not None and len(h.link.path) > 2, 'a path')
    path, key = h.link.path, h.link.path_stamp
    stamp = Time(sec=key[0], nanosec=key[1])
    assert key != (0, 0) and latest(h, stamp, 'goal')['result'] == 'SUCCESS'
    for k, share in enumerate((0.1, 0.2, 0.3)):     # the robot drives along the first leg
        point = path[0] + share * (path[1] - path[0])
        h.pose(*point)
        h.spin_until(lambda: any(status_values(s)['start'] == '(%.3f, %.3f)' % tuple(point)
                                 for s in h.statuses(stamp, 'replan')), f'replan {k}')
        values = status_values(h.statuses(stamp, 'replan')[-1])
        assert values['result'] == 'SUCCESS' and values['path'] == 'kept', values
        assert values['start_source'] == 'pose'
        kept = h.client.wait_for_answer(key, h.DEADLINE, lambda a: a.values == values)
        np.testing.assert_allclose(kept.optimized[0], point, atol=1e-9)   # trimmed
        np.testing.assert_allclose(kept.optimized[1:], path[1:], atol=1e-9)
    replans = h.statuses(stamp, 'replan')
    assert {stamp_key(s.header.stamp) for s in replans} == {key}


def test_a_blocked_or_clearly_longer_path_is_replaced(make):
    h = make(replan_period=0.0)                    # replans on events only
    h.pose(0.0, 0.0)
    h.wait_start((0.0, 0.0))
    big = [(3.0, 0.0, 1.2)]
    h.client.set_obstacles(big)
    h.spin_until(lambda: len(h.node.obstacles()) == 1, 'the rock')
    stamp = h.send_goal(6.0, 0.0)
    first = answer(h, stamp)
    assert first.success and float(first.values['optimized_length']) > 6.0 / 0.9   # long
    side = 1.0 if first.optimized[:, 1].max() > 0.5 else -1.0   # the way round taken
    h.client.set_obstacles(big + [(3.0, 2.2 * side, 0.8)])     # that way shut
    blocked = answer(h, stamp, lambda a: a.trigger == 'replan')
    assert blocked.success and blocked.values['path'] == 'new'
    assert 'blocked' in blocked.message
    assert blocked.optimized[:, 1].max() * side < 0.5        # round the other side
    h.client.set_obstacles([(3.0, -2.2 * side, 0.1)])        # the rock gone: far shorter
    clear = answer(h, stamp, lambda a: a.values['obstacles'] == '1')
    assert clear.values['path'] == 'new' and len(clear.optimized) == 2
    assert 'shorter than the rest of the current one' in clear.message
    h.client.set_obstacles([(3.0, -0.4, 0.1)])               # a pebble beside: kept
    kept = answer(h, stamp, lambda a: a.values['obstacles'] == '1' and a is not clear)
    assert kept.values['path'] == 'kept', kept.message


def test_a_failed_replan_keeps_the_goal_active(make):
    h, stamp = underway(make, (6.0, 0.0), replan_period=0.2)
    h.client.set_obstacles([(6.0, 0.0, 0.5)])              # the goal inside an obstacle
    failed = answer(h, stamp, lambda a: a.status == 'GOAL_OCCUPIED')
    assert failed.raw.size == 0 and failed.optimized.size == 0
    h.client.set_obstacles([])                              # gone again: planned again
    assert answer(h, stamp, lambda a: a.success and a.trigger == 'replan').optimized.size


def test_a_robot_found_too_near_an_obstacle_plans_from_the_nearest_point_out(make):
    h = make(replan_period=0.0)
    h.client.set_obstacles([(0.0, 0.0, 1.0)])
    h.spin_until(lambda: len(h.node.obstacles()) == 1, 'the rock')
    h.client.set_start(1.16, 0.0)                   # a set start: refused as before
    h.wait_start((1.16, 0.0))
    assert latest(h, h.send_goal(4.0, 0.0))['result'] == 'START_OCCUPIED'
    h.pose(1.16, 0.0)                                # the robot itself, from its pose stream
    h.wait_start((1.16, 0.0))
    stamp = h.send_goal(4.0, 0.0)
    out = answer(h, stamp)
    assert out.success and out.values['start'] == '(1.210, 0.000)', out.values
    assert 'the robot is too near an obstacle' in out.message
    np.testing.assert_allclose(out.optimized[0], (1.21, 0.0), atol=1e-9)


# --- arrival and cancel ---------------------------------------------------------------------

def test_the_first_pose_within_arrival_tolerance_ends_the_goal(make):
    h, stamp = underway(make, (4.0, 0.0), replan_period=0.1, arrival_tolerance=0.3)
    h.pose(3.6, 0.0)                               # 0.4 m: not yet
    h.pose(3.75, 0.1)                              # 0.27 m: arrived
    done = answer(h, stamp, lambda a: a.status == 'ARRIVED')
    assert done.trigger == 'pose' and done.level == OK
    assert done.raw.size == 0 and done.optimized.size == 0 and done.stamp == stamp_key(stamp)
    assert 'within arrival_tolerance = 0.3 m' in done.message
    count = len(h.statuses(stamp))
    h.pose(3.9, 0.0)
    h.pause(0.5)                                   # five periods: no more replans
    h.client.barrier(h.DEADLINE)
    assert len(h.statuses(stamp)) == count
    assert h.client.cancel(h.DEADLINE) == (False, 'no active goal to cancel')


def test_cancel_drops_the_active_goal(make):
    h, stamp = underway(make, (4.0, 0.0), replan_period=0.1)
    success, message = h.client.cancel(h.DEADLINE)
    assert success and 'cancelled the goal (4.000, 0.000)' in message
    done = answer(h, stamp, lambda a: a.status == 'CANCELED')
    assert done.trigger == 'cancel' and done.level == OK
    assert done.raw.size == 0 and done.optimized.size == 0
    count = len(h.statuses(stamp))
    h.pause(0.5)
    h.client.barrier(h.DEADLINE)
    assert len(h.statuses(stamp)) == count
    assert h.client.cancel(h.DEADLINE)[0] is False


# --- what to send -----------------------------------------------------------------------------

def test_a_start_never_set_in_a_wall_corner_says_what_to_send(make):
    room = maps.room_with_door()                   # origin (0, 0): (0, 0) is a wall corner
    h = make()
    h.send_map(room)
    stamp = h.send_goal(*room.goal)
    assert latest(h, stamp)['result'] == 'START_OCCUPIED'
    text = h.statuses(stamp)[-1].status[0].message
    for words in ('the start is the default of the parameter start, (0.000, 0.000), which '
                  'was never set', 'pose, odom or initialpose', 'ros2 param set',
                  'start "[x, y]"'):
        assert words in text, (words, text)
    assert h.client.set_parameters(h.DEADLINE, start=[0.1, 0.1])[0].successful
    answer = h.client.plan(None, room.goal, h.DEADLINE)    # a start set: no such remark
    assert answer.status == 'START_OCCUPIED' and 'never set' not in answer.message


# --- planning markers -------------------------------------------------------------------------

def test_planning_markers_are_latched_and_can_be_turned_off(make):
    h = make(start=[0.0, 0.0])
    got = []
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    h.probe.create_subscription(MarkerArray, 'planning_markers', got.append, qos)
    h.client.set_obstacles(ROCK)
    h.spin_until(lambda: len(h.node.obstacles()) == 1, 'the rock')
    stamp = h.send_goal(6.0, 0.0)
    assert int(latest(h, stamp)['escapes']) >= 1
    h.spin_until(lambda: got and len(got[-1].markers) > 1, 'the markers')
    namespaces = {m.ns for m in got[-1].markers[1:]}
    assert {'local_minima', 'escape_boundary'} <= namespaces
    assert got[-1].markers[0].action == Marker.DELETEALL
    assert all(m.header.stamp == stamp for m in got[-1].markers)
    assert h.client.set_parameters(h.DEADLINE, planning_markers=False)[0].successful
    h.spin_until(lambda: len(got[-1].markers) == 1, 'the markers cleared')
    count = len(got)
    latest(h, h.send_goal(6.0, 0.5))
    h.client.barrier(h.DEADLINE)
    assert len(got) == count
