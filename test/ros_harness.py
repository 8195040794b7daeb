"""
Shared helpers of the node tests: the in-process harness, the child-process probe, checks.

Not a test module (pytest collects ``test_*.py`` only): ``test_node.py``,
``test_robustness.py``, ``test_node_process.py``, ``test_robustness_process.py`` and
``test_readme.py`` import it as ``from ros_harness import ...`` (pytest puts this folder on
``sys.path``). Every wait here is bounded: spin until a condition holds or a deadline passes.

* Messages and checks: :func:`goal_msg`, :func:`plan_request`, :func:`circle_marker`,
  :func:`statuses_for`, :func:`same_circles`, :func:`ring`, :func:`assert_valid_path`.
* In process: :class:`NodeHarness`, a planner node and a probe node in a fresh namespace of
  an isolated :class:`rclpy.context.Context`, spun by one executor in the test thread; and
  :func:`harness_factory`, the body of a fixture that closes every harness it made.
* Child processes: :class:`PlannerProcess` (the ``planner`` executable with its output in
  files), :class:`ProcessProbe` (a probe node talking to it), :func:`other_domain`,
  :func:`probe_in`, :func:`cpu_seconds`, :func:`error_lines`, :func:`run_client`.
"""

import itertools
import math
import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import sys
import time
import uuid

from apf_dwa_planner.conversions import obstacles_to_markers
from apf_dwa_planner.conversions import status_values
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.node import PlannerNode
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import PoseWithCovarianceStamped
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Path as PathMsg
from nav_msgs.srv import GetPlan
import numpy as np
from rcl_interfaces.srv import GetParameters
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

REPO = Path(__file__).resolve().parents[1]
PARAMS_FILE = REPO / 'config' / 'planner.yaml'
STARTUP_TIMEOUT = 30.0  # s, until a child's interface is discovered
ANSWER_TIMEOUT = 15.0  # s, for one answer of a child
EXIT_TIMEOUT = 15.0  # s, from SIGINT (or a bad start) until a child has exited
MARGIN = 0.2  # m, the default safety_margin


def reliable_qos(depth, latched):
    """
    Return a reliable QoS profile, transient local when ``latched``, else volatile.

    Parameters
    ----------
    depth : int
        History depth in messages.
    latched : bool
        Transient local (late joiners get the last messages) instead of volatile.

    Returns
    -------
    rclpy.qos.QoSProfile
        The profile.

    """
    durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=durability)


def spin_until(executor, condition, what, timeout, step=0.05, proc=None):
    """
    Spin ``executor`` until ``condition()`` holds; fail on the deadline or when ``proc`` died.

    Parameters
    ----------
    executor : rclpy.executors.Executor
        Spun with ``spin_once(timeout_sec=step)``; an exception of a callback propagates.
    condition : callable
        Checked before every spin.
    what : str
        What is awaited, for the failure message.
    timeout : float
        Deadline in s from now.
    step : float
        Timeout of one ``spin_once`` in s.
    proc : object with ``poll()``, optional
        A child process (:class:`subprocess.Popen` or :class:`PlannerProcess`) that must stay
        alive while waiting.

    """
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc is None or proc.poll() is None, f'planner exited while waiting for {what}'
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        executor.spin_once(timeout_sec=step)


def stamp_sequence(first_sec, nanosec=500):
    """Return an endless iterator of distinct non-zero stamps, seconds from ``first_sec``."""
    return (Time(sec=sec, nanosec=nanosec) for sec in itertools.count(first_sec))


# ------------------------------------------------------------------------------------------
# Messages and checks
# ------------------------------------------------------------------------------------------

def goal_msg(x, y, stamp, z=0.0, frame='map', q=None):
    """
    Build a goal pose.

    Parameters
    ----------
    x, y, z : float
        Position in m.
    stamp : builtin_interfaces.msg.Time
        ``header.stamp``.
    frame : str
        ``header.frame_id``.
    q : tuple of float, optional
        Orientation ``(x, y, z, w)``; identity when omitted.

    Returns
    -------
    geometry_msgs.msg.PoseStamped
        The goal.

    """
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.header.stamp = stamp
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (
        float(x), float(y), float(z))
    if q is not None:
        msg.pose.orientation = Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])
    return msg


def plan_request(goal, stamp, start=None, start_frame='', goal_frame='map'):
    """
    Build a request of the ``plan`` service (nav_msgs/srv/GetPlan).

    Parameters
    ----------
    goal : tuple of float
        Goal ``(x, y)`` in m.
    stamp : builtin_interfaces.msg.Time
        Stamp of the goal (the status of the answer carries it).
    start : tuple of float, optional
        Start ``(x, y)`` in m; left at the origin when omitted.
    start_frame, goal_frame : str
        ``header.frame_id`` of the start (empty: the node's start) and of the goal.

    Returns
    -------
    nav_msgs.srv.GetPlan.Request
        The request.

    """
    request = GetPlan.Request()
    request.goal.header.frame_id = goal_frame
    request.goal.header.stamp = stamp
    request.goal.pose.position.x, request.goal.pose.position.y = map(float, goal)
    request.start.header.frame_id = start_frame
    if start is not None:
        request.start.pose.position.x, request.start.pose.position.y = map(float, start)
    return request


def circle_marker(ns='obs', mid=0, x=0.0, y=0.0, r=0.5, action=Marker.ADD,
                  mtype=Marker.CYLINDER, frame='map', scale=None):
    """
    Build one marker of the circle ``(x, y, r)`` with this key, type and action.

    Built by :func:`apf_dwa_planner.conversions.obstacles_to_markers` (which copies values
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
    A planner node, a probe node in the same fresh namespace, and the executor of both.

    The probe subscribes to both paths and the status (into the lists ``raw``,
    ``optimized``, ``status``) and has publishers of goals, initial poses and markers and a
    client of the ``plan`` service. A subclass adds what its tests need and ends its
    constructor with ``self.spin_until(self.discovered, 'discovery')`` (or a stricter
    condition). The class attributes tune it.

    Parameters
    ----------
    domain_id : int
        ROS domain of the isolated context.
    overrides : dict
        Parameter overrides of the planner node, name -> value.
    setup : callable, optional
        Called with the harness after the probe exists and before the planner node is
        created; its result is kept as ``kept``.

    """

    DEADLINE = 15.0
    """Longest wait for any one condition in s (normally milliseconds)."""
    SPIN_STEP = 0.05
    """Timeout of one ``spin_once`` in s."""
    DEPTH = 100
    """History depth of the probe's subscriptions and publishers."""
    LATCHED_MARKERS = True
    """Publish markers transient local (both obstacle subscriptions), else volatile (one)."""
    PREFIX = '/t'
    """Start of the random namespace."""
    FIRST_STAMP = 1001
    """Seconds of the first stamp of :meth:`next_stamp`."""

    def __init__(self, domain_id, overrides, setup=None):
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.ns = self.PREFIX + uuid.uuid4().hex[:12]
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.probe = rclpy.create_node('probe', context=self.ctx, namespace=self.ns)
        self.executor.add_node(self.probe)
        self.kept = setup(self) if setup is not None else None
        params = [Parameter(name, value=value) for name, value in overrides.items()]
        self.node = PlannerNode(context=self.ctx, namespace=self.ns,
                                parameter_overrides=params)
        self.executor.add_node(self.node)
        latched = reliable_qos(self.DEPTH, latched=True)
        volatile = reliable_qos(self.DEPTH, latched=False)
        self.raw, self.optimized, self.status = [], [], []
        self.subs = [
            self.probe.create_subscription(PathMsg, 'raw_path', self.raw.append, latched),
            self.probe.create_subscription(PathMsg, 'optimized_path', self.optimized.append,
                                           latched),
            self.probe.create_subscription(DiagnosticArray, 'planning_status',
                                           self.status.append, latched),
        ]
        self.goal_pub = self.probe.create_publisher(PoseStamped, 'goal_pose', volatile)
        self.pose_pub = self.probe.create_publisher(PoseWithCovarianceStamped, 'initialpose',
                                                    volatile)
        self.marker_pub = self.probe.create_publisher(
            MarkerArray, 'obstacles', latched if self.LATCHED_MARKERS else volatile)
        self.plan_client = self.probe.create_client(GetPlan, 'plan')
        self._stamps = stamp_sequence(self.FIRST_STAMP)

    def discovered(self):
        """Whether the probe's publishers and subscriptions have matched the node's."""
        return (self.goal_pub.get_subscription_count() >= 1
                and self.pose_pub.get_subscription_count() >= 1
                and self.marker_pub.get_subscription_count() >= 1
                and all(s.get_publisher_count() >= 1 for s in self.subs))

    def close(self):
        """Destroy both nodes and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        self.probe.destroy_node()
        rclpy.shutdown(context=self.ctx)

    def spin_until(self, condition, what='a condition', timeout=None):
        """Spin until ``condition()`` holds; fail after ``timeout`` s (:attr:`DEADLINE`)."""
        spin_until(self.executor, condition, what,
                   self.DEADLINE if timeout is None else timeout, self.SPIN_STEP)

    def result_of(self, future, what='a service answer'):
        """Spin until a future is done; return its result."""
        self.spin_until(future.done, what)
        return future.result()

    def next_stamp(self):
        """Return a fresh, unique, non-zero stamp."""
        return next(self._stamps)

    def send_goal(self, x, y, z=0.0, frame='map', q=None, stamp=None):
        """Publish a goal (:func:`goal_msg`, a fresh stamp by default); return its stamp."""
        stamp = self.next_stamp() if stamp is None else stamp
        self.goal_pub.publish(goal_msg(x, y, stamp, z=z, frame=frame, q=q))
        return stamp

    def statuses(self, stamp, trigger=None):
        """Return the received statuses with this stamp (and trigger)."""
        return statuses_for(self.status, stamp, trigger)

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


# ------------------------------------------------------------------------------------------
# Child processes
# ------------------------------------------------------------------------------------------

def planner_command():
    """
    Return the command line that starts the planner's ``main``.

    The console script ``planner`` next to this interpreter (the venv's bin) when it is
    there; else (the package only on ``PYTHONPATH``) ``python -m apf_dwa_planner.node``.
    """
    script = shutil.which('planner', path=os.path.dirname(sys.executable))
    if script is not None:
        return [script]
    return [sys.executable, '-m', 'apf_dwa_planner.node']


def other_domain(session=None):
    """Return a random ROS domain in 1..101 other than ``session`` (default: this run's)."""
    session = int(os.environ['ROS_DOMAIN_ID']) if session is None else session
    return random.SystemRandom().choice([d for d in range(1, 102) if d != session])


def probe_in(domain):
    """
    Give a :class:`ProcessProbe` in the ROS domain of the fixture ``domain``; close it after.

    The body of the ``probe`` fixture of the process tests, which declare both fixtures as
    ``domain = pytest.fixture(scope='module', name='domain')(other_domain)`` and
    ``probe = pytest.fixture(name='probe')(probe_in)``.
    """
    with ProcessProbe(domain) as probe:
        yield probe


def cpu_seconds(pid):
    """Return the CPU time (user + system) in s a process has used, from /proc."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def error_lines(text):
    """Return the ``[ERROR]`` and ``[FATAL]`` lines of a log."""
    return [ln for ln in text.splitlines() if '[ERROR]' in ln or '[FATAL]' in ln]


def assert_one_error_line(text, words):
    """Check a log: no traceback, exactly one error line, and it names every word."""
    assert 'Traceback' not in text, text
    errors = error_lines(text)
    assert len(errors) == 1, text
    for word in words:
        assert word in errors[0], (word, errors[0])


def run_client(script, domain, timeout):
    """Run a Python client script in ``domain``; return the completed process (text output)."""
    return subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          env=dict(os.environ, ROS_DOMAIN_ID=str(domain)), timeout=timeout)


class PlannerProcess:
    """
    The planner as a child process in ``domain``, its stdout and stderr in files.

    A context manager: leaving it kills the child if it still runs (a test failed before
    it ended the child).

    Parameters
    ----------
    workdir : pathlib.Path
        Working folder of the child, also for the output files (uniquely named).
    domain : int
        ``ROS_DOMAIN_ID`` of the child.
    *ros_args : str
        Arguments after ``--ros-args``.

    """

    def __init__(self, workdir, domain, *ros_args):
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1',
                   RCUTILS_COLORIZED_OUTPUT='0')
        tag = uuid.uuid4().hex[:8]
        self.out, self.err = workdir / f'stdout-{tag}.txt', workdir / f'stderr-{tag}.txt'
        with open(self.out, 'wb') as stdout, open(self.err, 'wb') as stderr:
            self.proc = subprocess.Popen(planner_command() + ['--ros-args', *ros_args],
                                         env=env, stdout=stdout, stderr=stderr,
                                         cwd=str(workdir))

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.stop()

    @property
    def pid(self):
        """Process id of the child."""
        return self.proc.pid

    def poll(self):
        """Return the exit code, or None while the child runs."""
        return self.proc.poll()

    def wait(self, timeout):
        """Wait at most ``timeout`` s for the child to exit; return its exit code."""
        return self.proc.wait(timeout=timeout)

    def output(self):
        """Return everything the child wrote so far (stdout, then stderr)."""
        return ''.join(p.read_text(encoding='utf-8', errors='replace')
                       for p in (self.out, self.err))

    def stop(self):
        """Make sure the child is gone."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(timeout=EXIT_TIMEOUT)

    def finish(self, signum=signal.SIGINT):
        """Send ``signum``, wait for the exit; return the exit code and the output."""
        self.proc.send_signal(signum)
        code = self.proc.wait(timeout=EXIT_TIMEOUT)
        return code, self.output()

    def interrupt(self, signum=signal.SIGINT):
        """:meth:`finish`; check exit code 0 and no traceback; return the output."""
        code, text = self.finish(signum)
        assert code == 0, text
        assert 'Traceback' not in text, text
        return text


class ProcessProbe:
    """
    A probe node with the planner's inputs, outputs and services, in its own context.

    Receives both paths (``raw``, ``optimized``) and the statuses (``status``, and in
    ``arrival`` the monotonic time of the first status of each stamp); publishes goals and
    (latched) markers; has clients of ``plan`` and of the planner's parameter services.

    Parameters
    ----------
    domain : int
        ROS domain of the planner process.

    """

    DEPTH = 1000
    """History depth of the subscriptions and publishers."""
    SPIN_STEP = 0.01
    """Timeout of one ``spin_once`` in s."""

    def __init__(self, domain):
        latched = reliable_qos(self.DEPTH, latched=True)
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node('process_probe_' + uuid.uuid4().hex[:8],
                                      context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.raw, self.optimized, self.status = [], [], []
        self.arrival = {}  # stamp (sec, nanosec) -> monotonic time of its first status
        self.path_subs = [
            self.node.create_subscription(PathMsg, 'raw_path', self.raw.append, latched),
            self.node.create_subscription(PathMsg, 'optimized_path', self.optimized.append,
                                          latched)]
        self.node.create_subscription(DiagnosticArray, 'planning_status', self._on_status,
                                      latched)
        self.goal_pub = self.node.create_publisher(PoseStamped, 'goal_pose',
                                                   reliable_qos(self.DEPTH, latched=False))
        self.marker_pub = self.node.create_publisher(MarkerArray, 'obstacles', latched)
        self.plan_client = self.node.create_client(GetPlan, 'plan')
        self.set_client = self.node.create_client(SetParameters,
                                                  'apf_dwa_planner/set_parameters')
        self.get_client = self.node.create_client(GetParameters,
                                                  'apf_dwa_planner/get_parameters')
        self._stamps = stamp_sequence(101, nanosec=7)

    def _on_status(self, msg):
        self.status.append(msg)
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        self.arrival.setdefault(key, time.monotonic())

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()

    def close(self):
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)

    def spin_until(self, condition, what, timeout=ANSWER_TIMEOUT, proc=None):
        """Spin until ``condition()``; fail on the deadline or when the child ``proc`` died."""
        spin_until(self.executor, condition, what, timeout, self.SPIN_STEP, proc)

    def wait_ready(self, proc):
        """Wait until the child's subscriptions and services are discovered."""
        self.spin_until(lambda: self.goal_pub.get_subscription_count() >= 1
                        and self.marker_pub.get_subscription_count() >= 1
                        and self.plan_client.service_is_ready()
                        and self.set_client.service_is_ready()
                        and self.get_client.service_is_ready(),
                        'the planner to start', STARTUP_TIMEOUT, proc)

    def call(self, client, request, what, proc):
        """Call a service of the child; return the answer."""
        future = client.call_async(request)
        self.spin_until(future.done, what, proc=proc)
        return future.result()

    def send_goal(self, x, y, stamp=None):
        """Publish a goal in ``map`` (a fresh stamp by default); return the stamp."""
        stamp = next(self._stamps) if stamp is None else stamp
        self.goal_pub.publish(goal_msg(x, y, stamp))
        return stamp

    def publish_obstacles(self, circles, ns='o'):
        """Publish the whole obstacle state: DELETEALL, then one marker per row (x, y, r)."""
        self.marker_pub.publish(obstacles_to_markers(circles, 'map', ns=ns))

    def statuses(self, stamp, trigger=None):
        """Return the statuses received with this stamp (and trigger)."""
        return statuses_for(self.status, stamp, trigger)

    def barrier(self, proc):
        """Call ``plan`` (start == goal) and wait for its status: all before it are in."""
        request = plan_request((0.0, 0.0), next(self._stamps))
        self.call(self.plan_client, request, 'the plan service', proc)
        self.spin_until(lambda: self.statuses(request.goal.header.stamp, 'service'),
                        'the service status', proc=proc)

    def answer(self, stamp):
        """Return the latest goal or replan status with this stamp and its paths."""
        mine = [s for s in self.statuses(stamp)
                if status_values(s).get('trigger') in ('goal', 'replan')]
        if not mine:
            return None, None, None
        index = len(mine) - 1
        raws = [p for p in self.raw if p.header.stamp == stamp]
        optimized = [p for p in self.optimized if p.header.stamp == stamp]
        if len(raws) <= index or len(optimized) <= index:
            return mine[-1], None, None
        return mine[-1], raws[index], optimized[index]
