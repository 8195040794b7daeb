"""
Robustness of the running planner node against bad input and load (issue 5), in process.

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
condition or a deadline). The cases ``test_node.py`` already covers (a NaN goal, ``odom``
frame, the basic marker actions, the burst without obstacle changes) are extended here, not
repeated; the parameter rejections are the one table :data:`ros_harness.PARAMETER_REJECTIONS`.
"""

import itertools
import math

from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.markers import obstacles_to_markers
from apf_dwa_planner.ros.status import RESULT_CODES
from apf_dwa_planner.ros.status import status_values
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from ros_harness import assert_valid_path
from ros_harness import circle_marker
from ros_harness import harness_factory
from ros_harness import MARGIN
from ros_harness import NodeHarness
from ros_harness import PARAMETER_REJECTIONS
from ros_harness import parameter_value
from ros_harness import plan_request
from ros_harness import ring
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


@pytest.fixture
def domain_id(ros_domain_id):
    """Give each test a ROS domain of its own (1..101, never the session's twice running)."""
    return 1 + (ros_domain_id + 7 * (1 + next(_DOMAINS))) % 101


@pytest.fixture
def make_harness(domain_id):
    """Make harnesses with parameter overrides; close them after the test."""
    yield from harness_factory(lambda **overrides: Harness(domain_id, overrides))


@pytest.fixture
def rocky(make_harness):
    """Give a harness whose obstacles are the marker ROCK, with its first plan done."""
    h = make_harness()
    h.set_obstacles([ROCK])
    h.expect_success(h.send_goal(*NORMAL_GOAL), NORMAL_GOAL, [ROCK])
    return h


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
# Markers
# ------------------------------------------------------------------------------------------

BAD_MARKERS = {
    'x nan': {'x': math.nan},
    'y inf': {'y': -math.inf},
    'scale nan': {'scale': (math.nan, 1.0)},
    'scale inf': {'scale': (1.0, math.inf)},
    'scale zero': {'scale': (0.0, 0.0)},
    'scale negative': {'scale': (-1.0, -1.0)},
    'scale y zero': {'scale': (1.0, 0.0)},
    'scale x negative': {'scale': (-2.0, 1.0)},
    'radius 1e300': {'scale': (1e300, 1e300)},
    'centre 1e12': {'x': 1e12},
    'type 999': {'mtype': 999},
    'type -1': {'mtype': -1},
    'type ARROW': {'mtype': Marker.ARROW},
    'type LINE_STRIP': {'mtype': Marker.LINE_STRIP},
    'type MESH': {'mtype': Marker.MESH_RESOURCE},
    'action 1': {'action': 1},
    'action 99': {'action': 99},
    'action -5': {'action': -5},
    'frame odom': {'frame': 'odom'},
}


@pytest.mark.parametrize('case', list(BAD_MARKERS), ids=list(BAD_MARKERS))
def test_bad_marker_changes_nothing(rocky, case):
    """A bad marker (new key, or replacing ROCK's key) keeps the obstacles and replans nothing."""
    goal = rocky.send_goal(*NORMAL_GOAL)
    rocky.expect_success(goal, NORMAL_GOAL, [ROCK])
    fields = dict({'x': 3.0, 'y': 3.0, 'r': 0.5}, **BAD_MARKERS[case])
    batch = [circle_marker('bad', 7, **fields)]
    if 'mtype' not in BAD_MARKERS[case]:
        # A bad ADD over an existing key keeps the old circle (other types replace it,
        # as RViz replaces the shape; that is a real change, tested elsewhere).
        batch.append(circle_marker('obs', 0, **fields))
    rocky.send_markers(batch)
    rocky.sync_markers([ROCK])
    rocky.status_barrier()
    assert rocky.statuses(goal, 'replan') == []
    rocky.assert_next_goal_planned([ROCK])


def test_delete_unknown_empty_array_and_deleteall_alone(rocky):
    goal = rocky.send_goal(*NORMAL_GOAL)
    rocky.expect_success(goal, NORMAL_GOAL, [ROCK])
    # No change: no replan.
    rocky.send_markers([circle_marker('nobody', 42, action=Marker.DELETE),
                        circle_marker('obs', 1, action=Marker.DELETE),
                        circle_marker('', 0, action=Marker.DELETE)])
    rocky.send_markers([])
    rocky.sync_markers([ROCK])
    rocky.status_barrier()
    assert rocky.statuses(goal, 'replan') == []
    # DELETEALL alone clears: one replan without obstacles.
    rocky.send_markers([Marker(action=Marker.DELETEALL)])
    rocky.expect_success(goal, NORMAL_GOAL, [], trigger='replan')
    # DELETEALL on an empty store, and an empty array, change nothing.
    rocky.send_markers([Marker(action=Marker.DELETEALL)])
    rocky.send_markers([])
    rocky.sync_markers([])
    rocky.status_barrier()
    assert len(rocky.statuses(goal, 'replan')) == 1
    rocky.set_obstacles([ROCK])
    rocky.assert_next_goal_planned([ROCK])


def test_duplicate_keys_in_one_array_last_wins(rocky):
    rocky.send_markers([circle_marker('obs', 0, 9.0, 9.0), circle_marker('obs', 0, *ROCK),
                        circle_marker('dup', 1, 1.0, 3.0), circle_marker('dup', 1, 1.0, -3.0)])
    rocky.sync_markers([ROCK, (1.0, -3.0, 0.5)])
    rocky.assert_next_goal_planned([ROCK, (1.0, -3.0, 0.5)])


def test_ten_thousand_markers_in_one_array(rocky):
    """A grid of 10,000 small circles the path must weave through, then cleared again."""
    xs = np.arange(-50.0, 50.0) + 0.5
    gx, gy = np.meshgrid(xs, xs)
    grid = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, 0.1)], axis=1)
    goal = rocky.send_goal(*NORMAL_GOAL)
    rocky.expect_success(goal, NORMAL_GOAL, [ROCK])
    markers = obstacles_to_markers(grid, 'map', ns='grid').markers
    rocky.send_markers(markers)
    status, raw, _ = rocky.expect_success(goal, NORMAL_GOAL, grid, trigger='replan')
    assert status_values(status)['obstacles'] == '10000'
    assert same_circles(rocky.node.obstacles(), grid)
    # Another goal through the grid, then everything cleared at once.
    far = (-20.0, 30.0)
    rocky.expect_success(rocky.send_goal(*far), far, grid)
    rocky.set_obstacles([ROCK])
    rocky.assert_next_goal_planned([ROCK])


def test_overlapping_obstacles(rocky):
    """Duplicates, nested circles and a chain of overlapping circles form one wall."""
    wall = [(3.0, y, 0.5) for y in np.arange(-2.0, 2.01, 0.25)]  # heavily overlapping
    wall += [(3.0, 0.0, 0.5), (3.0, 0.0, 0.5), (3.0, 0.0, 0.2), (3.0, 0.0, 1.0)]
    rocky.set_obstacles(wall)
    rocky.assert_next_goal_planned(wall)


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


# ------------------------------------------------------------------------------------------
# Burst while obstacles change
# ------------------------------------------------------------------------------------------

def test_burst_of_200_goals_while_obstacles_change(make_harness):
    """
    Send 200 goals as fast as possible while the obstacles change.

    A new obstacle array follows every 20 goals and the node is spun now and then: it
    stays responsive, plans the last goal, and its final answer holds for the final
    obstacles.
    """
    h = make_harness()
    h.set_obstacles([ROCK])
    rng = np.random.default_rng(5)
    stamps, goals = [], []
    final = None
    for i in range(200):
        if i % 20 == 0:
            # A fresh set each time; the last one blocks the straight line to the last goal.
            final = np.column_stack([rng.uniform(1.5, 8.0, 6), rng.uniform(-4.0, 4.0, 6),
                                     np.full(6, 0.3)])
            final = final[np.hypot(final[:, 0] - 9.0, final[:, 1]) > 1.0]
            final = np.vstack([final, [(4.5, 0.0, 0.6)]])
            h.send_markers(obstacles_to_markers(final, 'map', ns='obs').markers)
        goal = (9.0, 0.0) if i == 199 else (float(rng.uniform(1.0, 9.0)), 5.5)
        goals.append(goal)
        stamps.append(h.send_goal(*goal))
        if i % 10 == 9:
            h.executor.spin_once(timeout_sec=0.0)
    last = stamps[-1]
    h.spin_until(lambda: same_circles(h.node.obstacles(), final), 'the final obstacles')
    h.wait_status(last, 'goal')
    # Once the barrier's status is in, the latest answer to the last goal is too: its goal
    # status, or a replan when the final obstacles came after it. It must hold for them.
    h.status_barrier()
    answer = [s for s in h.statuses(last) if status_values(s)['trigger'] != 'service'][-1]
    values = status_values(answer)
    assert values['result'] == 'SUCCESS', answer.status[0].message
    assert values['obstacles'] == str(len(final))
    for path in h.paths_for(answer):
        assert_valid_path(path_from_msg(path), (0.0, 0.0), (9.0, 0.0), final)
    # Bounded queue: older goals never overtake newer ones, and not all were kept.
    order = [stamps.index(s.header.stamp) for s in h.status
             if status_values(s).get('trigger') == 'goal' and s.header.stamp in stamps]
    assert order == sorted(order) and len(order) < len(stamps)
    # Responsive: the services answer at once.
    values = h.all_parameter_values()
    assert values['k_att'].double_value == 5.0
    h.audit()
    h.assert_next_goal_planned(final, goal=(9.0, 0.0))


# ------------------------------------------------------------------------------------------
# Parameters through the raw services (as `ros2 param set` sends them)
# ------------------------------------------------------------------------------------------

T = ParameterType


def test_bad_parameter_values_are_rejected_and_change_nothing(rocky):
    """
    Reject every bad value of a raw SetParameters request, changing nothing.

    Each is rejected with a reason naming it (also through SetParametersAtomically), and
    all parameters read back through GetParameters are as before.
    """
    before = rocky.all_parameter_values()
    settings = rocky.node.settings
    for atomically in (False, True):
        for name, kind, value, words in PARAMETER_REJECTIONS:
            case = (name, kind, value, 'atomically' if atomically else 'set')
            result = rocky.set_raw(name, parameter_value(kind, value), atomically)
            assert not result.successful, case
            assert result.reason, case
            for word in words:
                assert word in result.reason, (case, result.reason)
            assert rocky.all_parameter_values() == before, case
            assert rocky.node.settings == settings, case
    # Still alive, still applying good values, still planning right.
    assert rocky.set_raw('k_att', parameter_value(T.PARAMETER_INTEGER, 6)).successful
    assert rocky.all_parameter_values()['k_att'].double_value == 6.0
    rocky.assert_next_goal_planned([ROCK])


def test_mixed_good_and_bad_atomic_set_changes_nothing(rocky):
    before = rocky.all_parameter_values()
    params = [ParameterMsg(name='k_att', value=parameter_value(T.PARAMETER_DOUBLE, 9.0)),
              ParameterMsg(name='method', value=parameter_value(T.PARAMETER_STRING, 'classic')),
              ParameterMsg(name='static_obstacles',
                           value=parameter_value(T.PARAMETER_DOUBLE_ARRAY, [6.0, 0.0, 0.5])),
              ParameterMsg(name='start',
                           value=parameter_value(T.PARAMETER_BOOL_ARRAY, [True, True]))]
    result = rocky.client.set_parameter_messages(params, rocky.DEADLINE, atomically=True)[0]
    assert not result.successful and 'start' in result.reason
    assert rocky.all_parameter_values() == before
    rocky.assert_next_goal_planned([ROCK])
