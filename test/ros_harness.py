"""
Shared helpers of the node tests: thin fixtures on the one client, messages and checks.

Not a test module (pytest collects ``test_*.py`` only): the tests of ``test/ros`` and
``test/process`` import it as ``from ros_harness import ...``; pytest puts this folder, the
one of ``test/conftest.py``, on ``sys.path`` (its default ``prepend`` import mode, no
``__init__.py``), so its neighbours import the same way. Every wait is bounded: the client
spins until a condition holds or a deadline passes
(:meth:`apf_dwa_planner.ros.client.PlannerClient.spin_until`).

* Here: :data:`REPO`, :data:`PARAMS_FILE`, :data:`MARGIN`; messages and checks
  (:func:`plan_request`, :func:`circle_marker`, :func:`statuses_for`,
  :func:`same_circles`, :func:`ring`, :func:`assert_valid_path`); in process
  :class:`NodeHarness`, a planner node and a
  :class:`~apf_dwa_planner.ros.client.PlannerClient` in a fresh namespace of an isolated
  context, spun by one executor in the test thread, and :func:`harness_factory`.
* :mod:`ros_tables`: the rejection tables ``PARAMETER_REJECTIONS`` and
  ``START_UP_REJECTIONS``.
* :mod:`map_harness`: map messages, the refused maps ``BAD_MAPS``, path checks on a map,
  ``LogCapture``.
* :mod:`process_harness`: the planner as a child process and a client watching it.
* :mod:`robustness_harness`: the harness of the robustness tests (issue 5).
"""

import itertools
import math
from pathlib import Path
import uuid

from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.ros.client import PlannerClient
from apf_dwa_planner.ros.conversions import plan_request as plan_request_of
from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.markers import obstacles_to_markers
from apf_dwa_planner.ros.node import PlannerNode
from apf_dwa_planner.ros.status import status_values
from builtin_interfaces.msg import Time
import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from visualization_msgs.msg import Marker

REPO = Path(__file__).resolve().parents[1]
PARAMS_FILE = REPO / 'config' / 'planner.yaml'
MARGIN = 0.2  # m, the default safety_margin


def stamp_sequence(first_sec, nanosec=500):
    """Return an endless iterator of distinct non-zero stamps, seconds from ``first_sec``."""
    return (Time(sec=sec, nanosec=nanosec) for sec in itertools.count(first_sec))


# ------------------------------------------------------------------------------------------
# Messages and checks
# ------------------------------------------------------------------------------------------

def plan_request(goal, stamp, start=None, start_frame='', goal_frame='map'):
    """Build a ``plan`` request (:func:`apf_dwa_planner.ros.conversions.plan_request`)."""
    return plan_request_of(goal, stamp_key(stamp), start, start_frame, goal_frame)


def circle_marker(ns='obs', mid=0, x=0.0, y=0.0, r=0.5, action=Marker.ADD,
                  mtype=Marker.CYLINDER, frame='map', scale=None):
    """
    Build one marker of the circle ``(x, y, r)`` with this key, type and action.

    Built by :func:`apf_dwa_planner.ros.markers.obstacles_to_markers` (which copies values
    without checking them, so this also builds the invalid markers of the robustness tests).

    Parameters
    ----------
    ns : str
        Namespace (first half of the key).
    mid : int
        Id (second half of the key).
    x, y, r : float
        Centre and radius in m.
    action, mtype : int
        ``Marker`` action and type.
    frame : str
        ``header.frame_id``.
    scale : tuple of float, optional
        ``(scale.x, scale.y)`` in m instead of ``(2 r, 2 r)``.

    Returns
    -------
    visualization_msgs.msg.Marker
        The marker (``scale.z`` 1 m).

    """
    marker = obstacles_to_markers([(x, y, r)], frame, ns=ns, clear=False).markers[0]
    marker.id, marker.type, marker.action = mid, mtype, action
    if scale is not None:
        marker.scale.x, marker.scale.y = scale
    return marker


def statuses_for(messages, stamp, trigger=None):
    """Return the ``planning_status`` messages with this stamp (and ``trigger`` value)."""
    return [s for s in messages if s.header.stamp == stamp and (
        trigger is None or status_values(s).get('trigger') == trigger)]


def same_circles(a, b):
    """Whether two obstacle arrays hold the same rows ``(x, y, r)``, in any order."""
    rows_a = sorted(map(tuple, np.asarray(a, dtype=float).reshape(-1, 3).tolist()))
    rows_b = sorted(map(tuple, np.asarray(b, dtype=float).reshape(-1, 3).tolist()))
    return rows_a == rows_b


def ring(centre, radius, count, r):
    """Return ``count`` circles of radius ``r`` in m evenly on a circle, shape (count, 3)."""
    angles = np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
    return np.stack([centre[0] + radius * np.cos(angles), centre[1] + radius * np.sin(angles),
                     np.full(count, float(r))], axis=1)


def assert_valid_path(points, start, goal, obstacles, margin=MARGIN):
    """
    Check a planned path: from ``start`` exactly to ``goal``, clear by ``margin``.

    Every point keeps a surface distance of at least ``margin`` to every obstacle and every
    segment passes the paper's rectangle test (:func:`segments_clear`) with half-width
    ``margin``.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        The path in m.
    start, goal : tuple of float
        Expected first and last point in m.
    obstacles : array_like, shape (M, 3)
        Circles ``(x, y, r)`` in m.
    margin : float
        Clearance in m.

    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    assert len(points) >= 1
    assert np.all(np.isfinite(points))
    np.testing.assert_allclose(points[0], start, atol=1e-9)
    np.testing.assert_allclose(points[-1], goal, atol=1e-9)
    if len(obstacles):
        surface = np.hypot(points[:, None, 0] - obstacles[None, :, 0],
                           points[:, None, 1] - obstacles[None, :, 1]) - obstacles[None, :, 2]
        worst = np.unravel_index(np.argmin(surface), surface.shape)
        assert surface.min() >= margin - 1e-9, (
            f'point {points[worst[0]]} is {surface.min():.4f} m from obstacle '
            f'{obstacles[worst[1]]}')
        if len(points) > 1:
            clear = segments_clear(points[:-1], points[1:], obstacles, margin)
            assert clear.all(), f'segments {np.flatnonzero(~clear)} fail the rectangle test'


# ------------------------------------------------------------------------------------------
# In process
# ------------------------------------------------------------------------------------------

class NodeHarness:
    """
    A planner node and a :class:`PlannerClient` in one fresh namespace, on one executor.

    Both live in an isolated context and are spun by one executor in the test thread, only
    inside the client's bounded waits. The lists ``raw``, ``optimized`` and ``status`` are
    the client's message logs; ``probe`` is the client's node (for extra publishers and
    subscriptions). A subclass adds what its tests need. The class attributes tune it.

    Parameters
    ----------
    domain_id : int
        ROS domain of the isolated context.
    overrides : dict
        Parameter overrides of the planner node, name -> value.
    setup : callable, optional
        Called with the harness after the client exists and before the planner node is
        created; its result is kept as ``kept``.

    """

    DEADLINE = 15.0
    """Longest wait for any one condition in s (normally milliseconds)."""
    DEPTH = 100
    """History depth of the client's subscriptions and publishers."""
    LATCHED_MARKERS = True
    """Publish markers transient local (both obstacle subscriptions), else volatile (one)."""
    PREFIX = '/t'
    """Start of the random namespace."""
    FIRST_STAMP = 1001
    """Seconds of the first stamp of :meth:`next_stamp`."""
    NODE_ARGS = None
    """Command-line arguments of the planner node (``['--ros-args', '-r', ...]``), if any."""

    def __init__(self, domain_id, overrides, setup=None):
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.ns = self.PREFIX + uuid.uuid4().hex[:12]
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.client = PlannerClient(self.ctx, namespace=self.ns, node_name='probe',
                                    executor=self.executor, depth=self.DEPTH,
                                    latched_obstacles=self.LATCHED_MARKERS)
        self.probe = self.client.node
        self.kept = setup(self) if setup is not None else None
        params = [Parameter(name, value=value) for name, value in overrides.items()]
        self.node = PlannerNode(context=self.ctx, namespace=self.ns,
                                parameter_overrides=params, cli_args=self.NODE_ARGS)
        self.executor.add_node(self.node)
        self.raw = self.client.raw_paths
        self.optimized = self.client.optimized_paths
        self.status = self.client.statuses
        self.goal_pub = self.client.goal_publisher
        self.pose_pub = self.client.start_publisher
        self.marker_pub = self.client.obstacle_publisher
        self.plan_client = self.client.plan_client
        self._stamps = stamp_sequence(self.FIRST_STAMP)
        assert self.client.wait_for_planner(self.DEADLINE), 'the planner was not discovered'

    def close(self):
        """Close the client, destroy the node and shut the context down."""
        self.client.close()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)

    def spin_until(self, condition, what='a condition', timeout=None):
        """Spin until ``condition()`` holds; fail after ``timeout`` s (:attr:`DEADLINE`)."""
        self.client.spin_until(condition, self.DEADLINE if timeout is None else timeout, what)

    def call(self, client, request, what='a service answer'):
        """Call a service of the planner and wait for the answer; return it."""
        return self.client.call(client, request, self.DEADLINE, what)

    def next_stamp(self):
        """Return a fresh, unique, non-zero stamp."""
        return next(self._stamps)

    def send_goal(self, x, y, z=0.0, frame='map', q=None, stamp=None):
        """Publish a goal (a fresh stamp by default); return its stamp as a Time."""
        stamp = self.next_stamp() if stamp is None else stamp
        self.client.send_goal(x, y, frame, z=z, orientation=q, stamp=stamp_key(stamp))
        return stamp

    def statuses(self, stamp, trigger=None):
        """Return the received statuses with this stamp (and trigger)."""
        return self.client.statuses_for(stamp_key(stamp), trigger)

    def send_map(self, scene, frame='map', stamp=None, wait=True):
        """Publish a scene's map (latched), by default wait until the node uses it; stamp."""
        stamp = self.next_stamp() if stamp is None else stamp
        self.client.set_map(scene.values, scene.resolution, scene.origin, frame,
                            stamp=stamp_key(stamp))
        if wait:
            self.wait_map(stamp)
        return stamp

    def wait_map(self, stamp):
        """Wait until the node plans on the map with this stamp."""
        def arrived():
            values = self.node.map_values
            return values is not None and values.stamp == stamp_key(stamp)
        self.spin_until(arrived, f'the map of stamp {stamp.sec}')

    def wait_status(self, stamp, trigger='goal', count=1):
        """Wait for the ``count``-th status with this stamp and trigger; return it."""
        self.spin_until(lambda: len(self.statuses(stamp, trigger)) >= count,
                        f'status {count} ({trigger}) for stamp {stamp.sec}')
        return self.statuses(stamp, trigger)[count - 1]


def harness_factory(make):
    """
    Body of a fixture that makes harnesses and closes them all after the test.

    Use as ``yield from harness_factory(lambda **overrides: Harness(...))``.

    Parameters
    ----------
    make : callable
        Builds one harness from the arguments the test passes.

    Yields
    ------
    callable
        ``make`` that also records the harness, to be closed at teardown.

    """
    made = []

    def build(*args, **kwargs):
        harness = make(*args, **kwargs)
        made.append(harness)
        return harness

    yield build
    for harness in made:
        harness.close()
