"""
The harness of the robustness tests (issue 5): a node, checks of every answer, fixtures.

Not a test module, imported as ``from robustness_harness import ...`` like
:mod:`ros_harness`, by ``test/ros/test_robustness_goals.py``, ``test_robustness_markers.py``
and ``test_robustness_parameters.py``.

Every case drives the node only through its ROS interface (topics, the ``plan`` service and
the parameter services) and ends the same way: the node is still alive (no callback raised,
which would leave ``spin_once``), every ``planning_status`` received keeps the contract
(:meth:`Harness.audit`: level OK exactly for SUCCESS, a known result code, a reason; a
non-empty path only for a stamp whose answer was SUCCESS), and the NEXT normal goal is
planned correctly (:meth:`Harness.assert_next_goal_planned`: a path from the start to the
goal, every point and segment clear of the independently known obstacles by
``safety_margin``, checked with :func:`ros_harness.assert_valid_path`).

Each test has an isolated :class:`rclpy.context.Context` in a ROS domain of its own and a
fresh namespace (:class:`ros_harness.NodeHarness`); waits are bounded (spin until a
condition or a deadline). The fixtures' bodies are :func:`own_domain` (``domain_id``),
:func:`harnesses` (``make_harness``) and :func:`rocky_harness` (``rocky``); a test module
declares them as ``rocky = pytest.fixture(name='rocky')(rocky_harness)``.
"""

import itertools
import math

from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.status import RESULT_CODES
from apf_dwa_planner.ros.status import status_values
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
import numpy as np
from rcl_interfaces.msg import Parameter as ParameterMsg
from ros_harness import assert_valid_path
from ros_harness import circle_marker
from ros_harness import harness_factory
from ros_harness import NodeHarness
from ros_harness import plan_request
from ros_harness import same_circles
from visualization_msgs.msg import Marker

# One circle between the default start (0, 0) and the normal goal: every follow-up plan
# has to go around something.
ROCK = (3.0, 0.2, 0.5)
NORMAL_GOAL = (6.0, 0.0)
_DOMAINS = itertools.count()


def unit_orientations(path_msg):
    """Return the norms of every pose orientation of a path message."""
    return [math.hypot(p.pose.orientation.x, p.pose.orientation.y, p.pose.orientation.z,
                       p.pose.orientation.w) for p in path_msg.poses]


class Harness(NodeHarness):
    """The shared harness (markers volatile), raw parameter clients and the checks of issue 5."""

    DEADLINE = 20.0
    DEPTH = 1000
    LATCHED_MARKERS = False
    PREFIX = '/r'
    FIRST_STAMP = 5000

    def __init__(self, domain_id, overrides):
        super().__init__(domain_id, overrides)
        # Record the namespaces of every array the node applies (a public method, wrapped):
        # an unknown-key DELETE in a fresh namespace is then a barrier that changes nothing.
        self.applied_ns = set()
        apply = self.node.apply_obstacles

        def recording_apply(msg):
            self.applied_ns.update(m.ns for m in msg.markers)
            apply(msg)

        self.node.apply_obstacles = recording_apply
        self._tokens = itertools.count()
        self.start = tuple(float(v) for v in overrides.get('start', (0.0, 0.0)))

    # --- inputs -------------------------------------------------------------------------

    def send_start(self, x, y, frame='map'):
        """Publish an initialpose and wait until the node took it (when it must)."""
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = frame
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
        self.pose_pub.publish(msg)

    def set_start(self, x, y):
        """Move the start with initialpose; wait until the node uses it."""
        self.send_start(x, y)
        self.spin_until(lambda: self.node.start == (float(x), float(y)), 'the new start')
        self.start = (float(x), float(y))

    def send_markers(self, markers):
        """Publish one MarkerArray."""
        self.client.publish_markers(markers)

    def set_obstacles(self, circles, ns='obs'):
        """Replace every marker obstacle by ``circles``; wait until the node has them."""
        circles = np.asarray(circles, dtype=float).reshape(-1, 3)
        self.client.set_obstacles(circles, ns=ns)
        self.spin_until(lambda: same_circles(self.node.obstacles(), circles),
                        'the obstacles to be applied')

    def sync_markers(self, expected):
        """
        Wait until every array sent before has been applied; check the obstacles.

        Arrays on one topic arrive in order, so once an array holding only a DELETE of an
        unknown key in a fresh namespace (which changes nothing and replans nothing) has
        been applied, all earlier ones were. The node's obstacles must then be ``expected``.
        """
        token = f'sync{next(self._tokens)}'
        self.send_markers([circle_marker(token, 0, action=Marker.DELETE)])
        self.spin_until(lambda: token in self.applied_ns, 'the marker barrier')
        assert same_circles(self.node.obstacles(), expected), self.node.obstacles()

    def status_barrier(self):
        """
        Wait until every status published before has been received.

        Calls the ``plan`` service (start == goal, no paths, active goal untouched) and waits
        for its status: statuses arrive in publication order on their one topic.
        """
        req = plan_request(self.start, self.next_stamp())
        self.call(self.plan_client, req, 'the plan service')
        self.wait_status(req.goal.header.stamp, 'service')

    def replans(self):
        """Return how many replan statuses have been received."""
        return sum(status_values(s).get('trigger') == 'replan' for s in self.status)

    # --- outputs ------------------------------------------------------------------------

    def paths_for(self, status):
        """
        Wait for the raw and optimized paths published with a goal or replan status.

        The node publishes one raw and one optimized path before every such status; the
        k-th status with a stamp goes with the k-th paths with that stamp (the topics may
        deliver in any order, so wait until they are there).
        """
        stamp = status.header.stamp
        mine = [s for s in self.statuses(stamp)
                if status_values(s).get('trigger') != 'service']
        index = next(i for i, s in enumerate(mine) if s is status)

        def nth(msgs):
            found = [m for m in msgs if m.header.stamp == stamp]
            return found[index] if len(found) > index else None

        self.spin_until(lambda: nth(self.raw) is not None and nth(self.optimized) is not None,
                        f'paths {index} for stamp {stamp.sec}')
        return nth(self.raw), nth(self.optimized)

    def expect_failure(self, stamp, codes, trigger='goal', count=1):
        """Wait for a failure status; check it, and that both paths are empty."""
        status = self.wait_status(stamp, trigger, count)
        s, values = status.status[0], status_values(status)
        assert values['result'] in codes, (values['result'], s.message)
        assert s.level == DiagnosticStatus.ERROR, s.message
        assert s.message and values['optimized_length'] == 'nan'
        if trigger != 'service':
            raw, optimized = self.paths_for(status)
            assert raw.poses == [] and optimized.poses == []
            assert raw.header == optimized.header == status.header
        return status

    def expect_success(self, stamp, goal, obstacles, start=None, trigger='goal', count=1):
        """Wait for a SUCCESS status; check it and validate both paths."""
        start = self.start if start is None else start
        status = self.wait_status(stamp, trigger, count)
        s, values = status.status[0], status_values(status)
        assert values['result'] == 'SUCCESS', s.message
        assert s.level == DiagnosticStatus.OK
        assert values['obstacles'] == str(len(obstacles))
        raw, optimized = self.paths_for(status)
        for path in (raw, optimized):
            assert path.header == status.header
            assert_valid_path(path_from_msg(path), start, goal, obstacles)
            assert np.allclose(unit_orientations(path), 1.0, atol=1e-9)
        return status, raw, optimized

    def assert_next_goal_planned(self, obstacles, goal=NORMAL_GOAL):
        """Check the node is alive and plans a normal goal correctly around ``obstacles``."""
        assert same_circles(self.node.obstacles(), obstacles), self.node.obstacles()
        stamp = self.send_goal(*goal)
        self.expect_success(stamp, goal, obstacles)
        self.audit()

    def audit(self):
        """
        Check every status received so far, and every path against the statuses.

        A status holds one DiagnosticStatus named ``apf_dwa_planner`` with a known result
        code and a reason; its level is OK exactly when the result is SUCCESS. A path with
        poses carries the stamp of some SUCCESS status: nothing but a success is published
        as a plan.
        """
        successes = set()
        for msg in self.status:
            assert len(msg.status) == 1
            s, values = msg.status[0], status_values(msg)
            assert s.name == 'apf_dwa_planner' and s.message
            assert values['result'] in RESULT_CODES, values
            assert (s.level == DiagnosticStatus.OK) == (values['result'] == 'SUCCESS'), s
            if values['result'] == 'SUCCESS':
                successes.add((msg.header.stamp.sec, msg.header.stamp.nanosec))
        for path in self.raw + self.optimized:
            if path.poses:
                key = (path.header.stamp.sec, path.header.stamp.nanosec)
                assert key in successes, f'a path for stamp {key} without a SUCCESS status'

    # --- parameter services -----------------------------------------------------------

    def all_parameter_values(self):
        """Read every parameter back through the ListParameters and GetParameters services."""
        names = self.client.list_parameters(self.DEADLINE)
        return self.client.get_parameter_values(names, self.DEADLINE)

    def set_raw(self, name, value, atomically=False):
        """Send one SetParameters (or SetParametersAtomically) request; return the result."""
        return self.client.set_parameter_messages([ParameterMsg(name=name, value=value)],
                                                  self.DEADLINE, atomically)[0]


def own_domain(ros_domain_id):
    """Give each test a ROS domain of its own (1..101, never the session's twice running)."""
    return 1 + (ros_domain_id + 7 * (1 + next(_DOMAINS))) % 101


def harnesses(domain_id):
    """Make harnesses with parameter overrides; close them after the test."""
    yield from harness_factory(lambda **overrides: Harness(domain_id, overrides))


def rocky_harness(make_harness):
    """Give a harness whose obstacles are the marker ROCK, with its first plan done."""
    h = make_harness()
    h.set_obstacles([ROCK])
    h.expect_success(h.send_goal(*NORMAL_GOAL), NORMAL_GOAL, [ROCK])
    return h
