"""
In-process tests of the planner node through its real ROS interface.

Each test gets an isolated :class:`rclpy.context.Context`, a planner node and a probe node in
a fresh namespace, on one :class:`SingleThreadedExecutor` spun in the test thread until a
condition holds or a deadline passes (:class:`ros_harness.NodeHarness`, on the project's
client :class:`apf_dwa_planner.ros.client.PlannerClient`). An exception raised in any callback
leaves ``spin_once`` and fails the test (see ``test_callback_exceptions_fail_the_test``).
Parameter rejections are enumerated once, in :data:`ros_tables.PARAMETER_REJECTIONS`
(``test_robustness_parameters.py`` and ``test_parameters.py`` run them).
"""

import math

from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.status import status_values
from apf_dwa_planner.tools.scenes import get_scene
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from ros_harness import circle_marker
from ros_harness import harness_factory
from ros_harness import NodeHarness
from ros_harness import plan_request
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

CONTRACT_KEYS = ('result', 'raw_length', 'optimized_length', 'planning_time_ms', 'iterations',
                 'escapes')


def clearance(path, obstacles):
    """Return the smallest distance in m from path points to obstacle surfaces."""
    path = np.asarray(path).reshape(-1, 2)
    obstacles = np.asarray(obstacles).reshape(-1, 3)
    d = np.hypot(path[:, None, 0] - obstacles[None, :, 0],
                 path[:, None, 1] - obstacles[None, :, 1]) - obstacles[None, :, 2]
    return float(d.min())


class Harness(NodeHarness):
    """The shared harness (markers latched, so both obstacle subscriptions match)."""

    def paths(self, stamp):
        """Return the last raw and optimized paths with this stamp (wait for both)."""
        def last(msgs):
            found = [m for m in msgs if m.header.stamp == stamp]
            return found[-1] if found else None
        self.spin_until(lambda: last(self.raw) is not None and last(self.optimized) is not None,
                        f'paths for stamp {stamp.sec}')
        return last(self.raw), last(self.optimized)

    def plan(self, x, y, **kwargs):
        """Send a goal and return its status, raw path and optimized path."""
        stamp = self.send_goal(x, y, **kwargs)
        status = self.wait_status(stamp)
        raw, optimized = self.paths(stamp)
        return status, raw, optimized

    def send_markers(self, *markers, wait_for=None):
        """Publish a MarkerArray; optionally wait until ``wait_for(obstacles)`` holds."""
        self.client.publish_markers(markers)
        if wait_for is not None:
            self.spin_until(lambda: wait_for(self.node.obstacles()), 'obstacles applied')

    def set_parameters(self, *params, atomically=False):
        """Set rclpy Parameters (types as given) through the node's parameter services."""
        return self.client.set_parameter_messages([p.to_parameter_msg() for p in params],
                                                  self.DEADLINE, atomically)

    def get_plan(self, goal_xy, start=None, start_frame='', goal_frame='map', stamp=None):
        """Call the ``plan`` service; return the response and the request's stamp."""
        request = plan_request(goal_xy, self.next_stamp() if stamp is None else stamp,
                               start, start_frame, goal_frame)
        response = self.call(self.plan_client, request, 'plan response')
        return response, request.goal.header.stamp


@pytest.fixture
def make_harness(ros_domain_id):
    """Make harnesses with parameter overrides; close them after the test."""
    yield from harness_factory(
        lambda setup=None, **overrides: Harness(ros_domain_id, overrides, setup))


@pytest.fixture
def h(make_harness):
    """Give a harness with the default parameters."""
    return make_harness()


def assert_success(status, raw, optimized, start, goal):
    """Check what every successful plan must satisfy."""
    s = status.status[0]
    values = status_values(status)
    assert s.level == DiagnosticStatus.OK, s.message
    assert s.name == 'apf_dwa_planner'
    assert values['result'] == 'SUCCESS'
    for key in CONTRACT_KEYS:
        assert key in values
    for path in (raw, optimized):
        assert path.header == status.header
        assert path.header.frame_id == 'map'
        assert all(p.header == path.header for p in path.poses)
        points = path_from_msg(path)
        assert len(points) >= 2
        np.testing.assert_allclose(points[0], start, atol=1e-9)
        np.testing.assert_allclose(points[-1], goal, atol=1e-9)
    assert float(values['raw_length']) >= float(values['optimized_length']) - 1e-6
    assert float(values['planning_time_ms']) >= 0.0
    assert int(values['iterations']) >= 1


def assert_failure(status, raw, optimized, code):
    """Check a failed goal: ERROR, the code, a reason, empty paths."""
    s = status.status[0]
    values = status_values(status)
    assert s.level == DiagnosticStatus.ERROR
    assert values['result'] == code, s.message
    assert s.message
    for key in CONTRACT_KEYS:
        assert key in values
    assert values['optimized_length'] == 'nan'
    assert raw.poses == [] and optimized.poses == []
    assert raw.header == status.header == optimized.header


# ------------------------------------------------------------------------------------------
# Goals and outputs
# ------------------------------------------------------------------------------------------

def test_goal_without_obstacles(h):
    status, raw, optimized = h.plan(3.0, 4.0)
    assert_success(status, raw, optimized, (0.0, 0.0), (3.0, 4.0))
    values = status_values(status)
    assert float(values['optimized_length']) == pytest.approx(5.0, abs=1e-3)
    assert values['escapes'] == '0' and values['obstacles'] == '0'
    assert values['method'] == 'improved' and values['trigger'] == 'goal'
    # The last pose takes the goal's orientation (identity); earlier poses face the path.
    heading = math.atan2(4.0, 3.0)
    q = optimized.poses[0].pose.orientation
    assert (q.z, q.w) == pytest.approx((math.sin(heading / 2), math.cos(heading / 2)))
    last = optimized.poses[-1].pose.orientation
    assert (last.x, last.y, last.z, last.w) == (0.0, 0.0, 0.0, 1.0)


def test_outputs_carry_the_goal_stamp(h):
    for stamp, goal in ((Time(sec=123, nanosec=456), (2.0, 0.0)),
                        (Time(sec=124, nanosec=789), (0.0, 2.0))):
        h.send_goal(*goal, stamp=stamp)
        status = h.wait_status(stamp)
        raw, optimized = h.paths(stamp)
        assert status.header.stamp == raw.header.stamp == optimized.header.stamp == stamp
        np.testing.assert_allclose(path_from_msg(optimized)[-1], goal)


def test_zero_stamp_takes_the_node_clock(h):
    before = h.node.get_clock().now().to_msg()
    stamp = h.send_goal(1.0, 1.0, stamp=Time())
    h.spin_until(lambda: len(h.status) >= 1, 'a status')
    status = h.status[-1]
    after = h.node.get_clock().now().to_msg()

    def ns(t):
        return t.sec * 10 ** 9 + t.nanosec

    assert stamp == Time()
    assert ns(before) <= ns(status.header.stamp) <= ns(after)
    raw, optimized = h.paths(status.header.stamp)
    assert raw.header.stamp == optimized.header.stamp == status.header.stamp


def test_goal_orientation_zero_or_not_normalised_is_accepted_with_a_note(h):
    status, _, optimized = h.plan(0.0, 3.0, q=(0.0, 0.0, 0.0, 0.0))
    assert status_values(status)['result'] == 'SUCCESS'
    assert 'zero quaternion' in status.status[0].message
    last = optimized.poses[-1].pose.orientation  # faces along the path: +y
    assert (last.z, last.w) == pytest.approx((math.sqrt(0.5), math.sqrt(0.5)))
    status, _, optimized = h.plan(0.0, 3.0, q=(0.0, 0.0, 3.0, 4.0))
    assert status_values(status)['result'] == 'SUCCESS'
    assert 'normalised' in status.status[0].message
    last = optimized.poses[-1].pose.orientation
    assert (last.z, last.w) == pytest.approx((0.6, 0.8))


def test_empty_goal_frame_is_taken_as_frame_id(h):
    status, raw, optimized = h.plan(2.0, 2.0, frame='')
    assert_success(status, raw, optimized, (0.0, 0.0), (2.0, 2.0))
    assert 'empty frame_id' in status.status[0].message


def test_frame_mismatch_is_refused_and_clears_the_paths(h):
    h.plan(1.0, 0.0)
    status, raw, optimized = h.plan(2.0, 0.0, frame='odom')
    assert_failure(status, raw, optimized, 'FRAME_MISMATCH')
    assert "'odom'" in status.status[0].message and "'map'" in status.status[0].message


def test_goal_at_the_start_is_a_one_pose_plan(h):
    status = h.wait_status(h.send_goal(0.0, 0.0))
    assert status_values(status)['result'] == 'SUCCESS', status.status[0].message
    raw, optimized = h.paths(status.header.stamp)
    for path in (raw, optimized):
        np.testing.assert_allclose(path_from_msg(path), [(0.0, 0.0)])


U_TRAP = get_scene('u_trap')


@pytest.mark.parametrize('code, overrides, goal', [
    ('INVALID_GOAL', {}, {'x': math.nan, 'y': 1.0}),
    ('INVALID_GOAL', {}, {'x': 1.0, 'y': math.inf}),
    ('INVALID_GOAL', {}, {'x': 1.0, 'y': 1.0, 'q': (0.0, 0.0, math.nan, 1.0)}),
    ('FRAME_MISMATCH', {}, {'x': 1.0, 'y': 1.0, 'frame': 'base_link'}),
    ('START_OCCUPIED', {'static_obstacles': [0.0, 0.3, 0.5]}, {'x': 5.0, 'y': 0.0}),
    ('GOAL_OCCUPIED', {'static_obstacles': [5.0, 0.0, 0.5]}, {'x': 5.0, 'y': 0.2}),
    ('OUT_OF_BOUNDS', {'world_bounds': [-1.0, -1.0, 5.0, 5.0]}, {'x': 8.0, 'y': 0.0}),
    ('NO_VALID_PATH', {'method': 'classic', 'start': [float(v) for v in U_TRAP.start],
                       'static_obstacles': [float(v) for v in U_TRAP.obstacles.reshape(-1)]},
     {'x': float(U_TRAP.goal[0]), 'y': float(U_TRAP.goal[1])}),
    ('TIMEOUT', {'timeout': 1e-4, 'max_iterations': 10_000_000}, {'x': 500.0, 'y': 0.0}),
])
def test_every_failure_code_reaches_planning_status(make_harness, code, overrides, goal):
    h = make_harness(**overrides)
    if code in ('INVALID_GOAL', 'FRAME_MISMATCH'):
        h.plan(0.5, 0.5)  # a refused goal also clears the previous plan
    goal = dict(goal)
    x, y = goal.pop('x'), goal.pop('y')
    status, raw, optimized = h.plan(x, y, **goal)
    assert_failure(status, raw, optimized, code)


def test_node_survives_failures_and_plans_the_next_goal(h):
    for x in (math.nan, math.inf):
        status = h.wait_status(h.send_goal(x, 0.0))
        assert status_values(status)['result'] == 'INVALID_GOAL'
    status, raw, optimized = h.plan(2.0, 0.0)
    assert_success(status, raw, optimized, (0.0, 0.0), (2.0, 0.0))


# ------------------------------------------------------------------------------------------
# Obstacles
# ------------------------------------------------------------------------------------------

def test_markers_add_modify_delete_deleteall(h):
    def has(*rows):
        return lambda obs: sorted(map(tuple, obs.tolist())) == sorted(rows)

    h.send_markers(circle_marker('a', 1, 3.0, 0.0), circle_marker('b', 1, 3.0, 3.0, r=0.25),
                   wait_for=has((3.0, 0.0, 0.5), (3.0, 3.0, 0.25)))
    status, raw, optimized = h.plan(6.0, 0.0)
    assert_success(status, raw, optimized, (0.0, 0.0), (6.0, 0.0))
    assert status_values(status)['obstacles'] == '2'
    obstacles = h.node.obstacles()
    assert clearance(path_from_msg(raw), obstacles) >= 0.2 - 1e-9
    # MODIFY replaces by (ns, id).
    h.send_markers(circle_marker('a', 1, 3.0, -3.0, action=Marker.MODIFY),
                   wait_for=has((3.0, -3.0, 0.5), (3.0, 3.0, 0.25)))
    # DELETE by (ns, id); an unknown key is a no-op.
    h.send_markers(circle_marker('b', 1, action=Marker.DELETE),
                   circle_marker('zz', 9, action=Marker.DELETE),
                   wait_for=has((3.0, -3.0, 0.5)))
    # Another array adds; DELETEALL then clears all earlier arrays but keeps what follows it.
    h.send_markers(circle_marker('c', 1, 1.0, 1.0), wait_for=lambda obs: len(obs) == 2)
    h.send_markers(circle_marker(action=Marker.DELETEALL), circle_marker('d', 4, 2.0, 2.0),
                   wait_for=has((2.0, 2.0, 0.5)))
    h.send_markers(circle_marker(action=Marker.DELETEALL), wait_for=lambda obs: len(obs) == 0)


def test_unsupported_and_invalid_markers_change_nothing(h):
    h.send_markers(circle_marker('keep', 0, 4.0, 4.0), wait_for=lambda obs: len(obs) == 1)
    bad = [circle_marker('x', 1, mtype=Marker.ARROW),
           circle_marker('x', 2, mtype=Marker.TEXT_VIEW_FACING),
           circle_marker('x', 3, x=math.nan), circle_marker('x', 4, r=0.0),
           circle_marker('x', 5, r=-1.0), circle_marker('x', 6, frame='odom')]
    h.send_markers(*bad)
    # Arrays on one topic arrive in order: once this one is applied, the bad one was too.
    h.send_markers(circle_marker('sync', 0, -4.0, -4.0), wait_for=lambda obs: len(obs) == 2)
    assert sorted(map(tuple, h.node.obstacles().tolist())) == [(-4.0, -4.0, 0.5),
                                                               (4.0, 4.0, 0.5)]


def test_static_obstacles_are_always_present(make_harness):
    h = make_harness(static_obstacles=[3.0, 0.0, 0.5, 6.0, 0.5, 0.4])
    status, raw, optimized = h.plan(9.0, 0.0)
    assert_success(status, raw, optimized, (0.0, 0.0), (9.0, 0.0))
    assert status_values(status)['obstacles'] == '2'
    static = np.array([[3.0, 0.0, 0.5], [6.0, 0.5, 0.4]])
    assert clearance(path_from_msg(raw), static) >= 0.2 - 1e-9
    # Markers come on top, and DELETEALL does not remove the static ones.
    h.send_markers(circle_marker('m', 1, 0.0, 5.0), wait_for=lambda obs: len(obs) == 3)
    h.send_markers(circle_marker(action=Marker.DELETEALL), wait_for=lambda obs: len(obs) == 2)
    np.testing.assert_array_equal(h.node.obstacles(), static)


def test_latched_obstacle_publisher_started_before_the_node(make_harness):
    def latched_publisher(harness):
        qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        pub = harness.probe.create_publisher(MarkerArray, 'obstacles', qos)
        pub.publish(MarkerArray(markers=[circle_marker('latched', 1, 3.0, 0.0)]))
        return pub

    h = make_harness(setup=latched_publisher)
    h.spin_until(lambda: len(h.node.obstacles()) == 1, 'the latched obstacles')
    np.testing.assert_array_equal(h.node.obstacles(), [[3.0, 0.0, 0.5]])
    # A transient-local publisher reaches both obstacle subscriptions; the duplicate array
    # changes nothing, so an active goal is replanned exactly once per change.
    assert h.kept.get_subscription_count() == 2
    stamp = h.send_goal(6.0, 0.0)
    h.wait_status(stamp)
    h.kept.publish(MarkerArray(markers=[circle_marker('latched', 1, 3.0, 2.0)]))
    replan = h.wait_status(stamp, 'replan')
    assert status_values(replan)['result'] == 'SUCCESS'
    sync = h.send_goal(6.0, 1.0)
    h.wait_status(sync)
    assert len(h.statuses(stamp, 'replan')) == 1


def test_volatile_obstacle_publisher_is_received(h):
    """A default-QoS (volatile) publisher matches the node's volatile subscription."""
    pub = h.probe.create_publisher(MarkerArray, 'obstacles', 10)
    h.spin_until(lambda: pub.get_subscription_count() == 1, 'the volatile subscription')
    stamp = h.send_goal(6.0, 0.0)
    h.wait_status(stamp)
    pub.publish(MarkerArray(markers=[circle_marker('v', 1, 3.0, 0.0)]))
    replan = h.wait_status(stamp, 'replan')
    assert status_values(replan)['obstacles'] == '1'
    np.testing.assert_array_equal(h.node.obstacles(), [[3.0, 0.0, 0.5]])


def test_replan_on_obstacle_change(h):
    stamp = h.send_goal(6.0, 0.0)
    first = h.wait_status(stamp)
    assert status_values(first)['obstacles'] == '0'
    raw_before, _ = h.paths(stamp)
    assert len(path_from_msg(raw_before)) >= 2
    h.send_markers(circle_marker('o', 1, 3.0, 0.0))
    replan = h.wait_status(stamp, 'replan')
    values = status_values(replan)
    assert values['result'] == 'SUCCESS' and values['obstacles'] == '1'
    assert replan.header.stamp == stamp
    h.spin_until(lambda: clearance(path_from_msg(h.paths(stamp)[0]), [[3.0, 0.0, 0.5]]) > 0.0,
                 'the replanned path')
    raw, optimized = h.paths(stamp)
    assert clearance(path_from_msg(raw), [[3.0, 0.0, 0.5]]) >= 0.2 - 1e-9
    np.testing.assert_allclose(path_from_msg(optimized)[-1], (6.0, 0.0))
    # The parameter static_obstacles is an obstacle change too.
    results = h.set_parameters(Parameter('static_obstacles', value=[4.5, 0.0, 0.3]))
    assert results[0].successful, results[0].reason
    second = h.wait_status(stamp, 'replan', count=2)
    assert status_values(second)['obstacles'] == '2'


def test_replanning_can_be_switched_off(make_harness):
    h = make_harness(replan_on_obstacle_change=False)
    stamp = h.send_goal(6.0, 0.0)
    h.wait_status(stamp)
    h.send_markers(circle_marker('o', 1, 3.0, 0.0), wait_for=lambda obs: len(obs) == 1)
    # Statuses arrive in publication order: none may come between the goal and this one.
    sync = h.send_goal(6.0, 1.0)
    status = h.wait_status(sync)
    assert status_values(status)['obstacles'] == '1'
    assert h.statuses(stamp, 'replan') == []


def test_refused_goal_ends_replanning(h):
    stamp = h.send_goal(6.0, 0.0)
    h.wait_status(stamp)
    refused = h.send_goal(6.0, 0.0, frame='odom')
    h.wait_status(refused)
    h.send_markers(circle_marker('o', 1, 3.0, 0.0), wait_for=lambda obs: len(obs) == 1)
    sync = h.wait_status(h.send_goal(1.0, 1.0))
    assert status_values(sync)['result'] == 'SUCCESS'
    assert h.statuses(stamp, 'replan') == [] and h.statuses(refused, 'replan') == []


# ------------------------------------------------------------------------------------------
# Start, service, late subscribers, bursts
# ------------------------------------------------------------------------------------------

def test_initialpose_sets_the_start(h):
    msg = PoseWithCovarianceStamped()
    msg.header.frame_id = 'map'
    msg.pose.pose.position.x, msg.pose.pose.position.y = 2.0, 3.0
    h.pose_pub.publish(msg)
    h.spin_until(lambda: h.node.start == (2.0, 3.0), 'the new start')
    status, raw, optimized = h.plan(5.0, 3.0)
    assert_success(status, raw, optimized, (2.0, 3.0), (5.0, 3.0))
    # Non-finite values or another frame are ignored with a warning.
    bad = PoseWithCovarianceStamped()
    bad.header.frame_id = 'map'
    bad.pose.pose.position.x = math.nan
    h.node._on_initial_pose(bad)
    other = PoseWithCovarianceStamped()
    other.header.frame_id = 'odom'
    h.node._on_initial_pose(other)
    assert h.node.start == (2.0, 3.0)
    # A later set of the parameter start wins again.
    assert h.set_parameters(Parameter('start', value=[-1.0, 0.0]))[0].successful
    assert h.node.start == (-1.0, 0.0)


def test_get_plan_service(make_harness):
    h = make_harness(static_obstacles=[8.0, 8.0, 0.5])
    response, stamp = h.get_plan((3.0, 0.0))
    points = path_from_msg(response.plan)
    np.testing.assert_allclose(points[0], (0.0, 0.0))
    np.testing.assert_allclose(points[-1], (3.0, 0.0))
    assert response.plan.header.stamp == stamp and response.plan.header.frame_id == 'map'
    assert all(p.header == response.plan.header for p in response.plan.poses)
    status = h.wait_status(stamp, 'service')
    assert status_values(status)['result'] == 'SUCCESS'
    # An explicit start in the planning frame.
    response, stamp = h.get_plan((3.0, 0.0), start=(1.0, 1.0), start_frame='map')
    np.testing.assert_allclose(path_from_msg(response.plan)[0], (1.0, 1.0))
    # Failures: an empty path, the reason on planning_status.
    for kwargs, code in (({'goal_xy': (8.0, 8.2)}, 'GOAL_OCCUPIED'),
                         ({'goal_xy': (1.0, 0.0), 'start': (1.0, 1.0), 'start_frame': 'odom'},
                          'FRAME_MISMATCH'),
                         ({'goal_xy': (1.0, 0.0), 'goal_frame': 'odom'}, 'FRAME_MISMATCH'),
                         ({'goal_xy': (math.nan, 0.0)}, 'INVALID_GOAL')):
        response, stamp = h.get_plan(**kwargs)
        assert response.plan.poses == []
        status = h.wait_status(stamp, 'service')
        assert status_values(status)['result'] == code
        assert status.status[0].level == DiagnosticStatus.ERROR
    # The service publishes no paths and leaves the active goal alone.
    sync = h.send_goal(2.0, 0.0)
    h.wait_status(sync)
    assert {m.header.stamp.sec for m in h.optimized} == {sync.sec}


def test_late_subscriber_receives_the_last_path(h):
    h.plan(1.0, 0.0)
    stamp = h.send_goal(2.0, 1.0)
    h.wait_status(stamp)
    late_raw, late_opt, late_status = [], [], []
    qos = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    h.probe.create_subscription(Path, 'raw_path', late_raw.append, qos)
    h.probe.create_subscription(Path, 'optimized_path', late_opt.append, qos)
    h.probe.create_subscription(DiagnosticArray, 'planning_status', late_status.append, qos)
    h.spin_until(lambda: late_raw and late_opt and late_status, 'the latched outputs')
    assert late_raw[0].header.stamp == late_opt[0].header.stamp == stamp
    assert late_status[0].header.stamp == stamp
    np.testing.assert_allclose(path_from_msg(late_opt[0])[-1], (2.0, 1.0))


def test_burst_of_goals_plans_the_latest(h):
    stamps = [h.send_goal(1.0 + 0.01 * i, 2.0) for i in range(100)]
    last = stamps[-1]
    status = h.wait_status(last)
    raw, optimized = h.paths(last)
    assert_success(status, raw, optimized, (0.0, 0.0), (1.99, 2.0))
    answered = [s for s in h.status if status_values(s).get('trigger') == 'goal']
    # Goals that arrived while the node was busy replaced each other (depth 1).
    assert len(answered) < len(stamps)
    assert answered[-1].header.stamp == last


# ------------------------------------------------------------------------------------------
# Parameters through the real parameter services
# ------------------------------------------------------------------------------------------

def test_parameter_changes_are_accepted_and_applied(h):
    results = h.set_parameters(Parameter('k_att', value=7.5), Parameter('k_rep', value=20))
    assert all(r.successful for r in results), [r.reason for r in results]
    assert h.node.settings.config.k_att == 7.5
    assert h.node.settings.config.k_rep == 20.0  # an integer is accepted for a double
    assert h.node.get_parameter('k_rep').type_ == Parameter.Type.DOUBLE
    # Cross-field rules are checked on the whole set: both at once is fine.
    result = h.set_parameters(Parameter('step_size', value=0.5),
                              Parameter('goal_tolerance', value=0.5), atomically=True)[0]
    assert result.successful, result.reason
    assert (h.node.settings.config.step_size, h.node.settings.config.goal_tolerance) \
        == (0.5, 0.5)
    result = h.set_parameters(Parameter('world_bounds', value=[-20.0, -20.0, 20.0, 20.0]))[0]
    assert result.successful, result.reason
    result = h.set_parameters(Parameter('world_bounds', value=[]))[0]
    assert result.successful, result.reason
    assert h.node.settings.config.world_bounds == ()
    status, raw, optimized = h.plan(4.0, 0.0)
    assert_success(status, raw, optimized, (0.0, 0.0), (4.0, 0.0))
    assert int(status_values(status)['iterations']) <= 10  # steps of 0.5 m


def test_rejected_atomic_set_changes_nothing(h):
    result = h.set_parameters(Parameter('k_att', value=9.0), Parameter('k_rep', value=-3.0),
                              atomically=True)[0]
    assert not result.successful and 'k_rep' in result.reason
    assert h.node.get_parameter('k_att').value == 5.0
    assert h.node.settings.config == PlannerConfig()


def test_method_change_applies_to_the_next_plan(make_harness):
    h = make_harness(start=[float(v) for v in U_TRAP.start],
                     static_obstacles=[float(v) for v in U_TRAP.obstacles.reshape(-1)])
    goal = (float(U_TRAP.goal[0]), float(U_TRAP.goal[1]))
    assert h.set_parameters(Parameter('method', value='classic'))[0].successful
    status, raw, optimized = h.plan(*goal)
    assert_failure(status, raw, optimized, 'NO_VALID_PATH')
    assert status_values(status)['method'] == 'classic'
    assert h.set_parameters(Parameter('method', value='improved'))[0].successful
    status, raw, optimized = h.plan(*goal)
    assert_success(status, raw, optimized, tuple(U_TRAP.start), goal)
    assert int(status_values(status)['escapes']) >= 1


def test_callback_exceptions_fail_the_test(h, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError('boom in a callback')

    monkeypatch.setattr(h.node._goals, 'run_plan', broken)   # the one call of the core
    h.send_goal(1.0, 1.0)
    with pytest.raises(RuntimeError, match='boom in a callback'):
        h.spin_until(lambda: False, 'never', timeout=h.DEADLINE)
