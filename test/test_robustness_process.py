"""
Robustness of the planner as a separate process (issue 5).

Load, memory, bad start-up values, malformed parameter requests and SIGINT in the middle
of a long plan. The planner runs as a child process (the console script ``planner`` beside this
interpreter, or ``python -m apf_dwa_planner.node`` from a source checkout, as in
``test_node_process.py``) in a random ROS domain; a probe node in the test process talks to
it. Waits are bounded. The memory figure is the child's resident set size (``VmRSS`` in
``/proc/<pid>/status``); the burst latency is printed, not asserted.
"""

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

from apf_dwa_planner.conversions import path_from_msg
from apf_dwa_planner.conversions import status_values
from apf_dwa_planner.core.geometry import segments_clear
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from nav_msgs.srv import GetPlan
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import ParameterValue
from rcl_interfaces.srv import GetParameters
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

REPO = Path(__file__).resolve().parents[1]
PARAMS_FILE = REPO / 'config' / 'planner.yaml'
STARTUP_TIMEOUT = 30.0  # s, until the child's interface is discovered
ANSWER_TIMEOUT = 15.0  # s, for one answer
EXIT_TIMEOUT = 15.0  # s, from SIGINT (or a bad start) until the child has exited
MEMORY_GROWTH_LIMIT = 10 * 1024  # kB over 2,000 goals after the warm-up
MARGIN = 0.2  # m, the default safety_margin
LATCHED = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
VOLATILE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def planner_command():
    """Return the command line that starts the planner's ``main``."""
    script = shutil.which('planner', path=os.path.dirname(sys.executable))
    if script is not None:
        return [script]
    return [sys.executable, '-m', 'apf_dwa_planner.node']


def start_planner(workdir, domain, *ros_args):
    """Start the planner with its output in files; return the process and the files."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1',
               RCUTILS_COLORIZED_OUTPUT='0')
    tag = uuid.uuid4().hex[:8]
    out, err = workdir / f'stdout-{tag}.txt', workdir / f'stderr-{tag}.txt'
    with open(out, 'wb') as stdout, open(err, 'wb') as stderr:
        proc = subprocess.Popen(planner_command() + ['--ros-args', *ros_args], env=env,
                                stdout=stdout, stderr=stderr, cwd=str(workdir))
    return proc, out, err


def output(*paths):
    """Return everything the child wrote."""
    return ''.join(p.read_text(encoding='utf-8', errors='replace') for p in paths)


def stop(proc):
    """Make sure the child is gone (when a test failed before SIGINT)."""
    if proc.poll() is None:
        proc.kill()
        proc.wait(timeout=EXIT_TIMEOUT)


def interrupt(proc, out, err):
    """SIGINT the child; check exit code 0 and no traceback; return its output."""
    proc.send_signal(signal.SIGINT)
    code = proc.wait(timeout=EXIT_TIMEOUT)
    text = output(out, err)
    assert code == 0, text
    assert 'Traceback' not in text, text
    return text


def rss_kb(pid):
    """Return the resident set size of a process in kB (VmRSS from /proc)."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    raise AssertionError(f'no VmRSS for pid {pid}')


def cpu_seconds(pid):
    """Return the CPU time (user + system) in s a process has used, from /proc."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def circle_marker(ns, mid, x=0.0, y=0.0, r=0.5, action=Marker.ADD):
    """Build a CYLINDER marker in ``map``."""
    m = Marker(ns=ns, id=mid, type=Marker.CYLINDER, action=action)
    m.header.frame_id = 'map'
    m.pose.position.x, m.pose.position.y = float(x), float(y)
    m.scale.x = m.scale.y = 2.0 * r
    m.scale.z = 1.0
    return m


def obstacle_array(circles):
    """Return a whole-state MarkerArray: DELETEALL, then one marker per row (x, y, r)."""
    return MarkerArray(markers=[Marker(action=Marker.DELETEALL)] + [
        circle_marker('o', i, x, y, r) for i, (x, y, r) in enumerate(circles)])


def assert_valid_path(points, start, goal, obstacles, margin=MARGIN):
    """Check a path: from ``start`` to ``goal``, every point and segment clear by ``margin``."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    assert len(points) >= 1 and np.all(np.isfinite(points))
    np.testing.assert_allclose(points[0], start, atol=1e-9)
    np.testing.assert_allclose(points[-1], goal, atol=1e-9)
    if len(obstacles):
        surface = np.hypot(points[:, None, 0] - obstacles[None, :, 0],
                           points[:, None, 1] - obstacles[None, :, 1]) - obstacles[None, :, 2]
        assert surface.min() >= margin - 1e-9, surface.min()
        if len(points) > 1:
            assert segments_clear(points[:-1], points[1:], obstacles, margin).all()


@pytest.fixture(scope='module')
def domain():
    """Pick a random ROS domain for this module's children (not the session's)."""
    session = int(os.environ['ROS_DOMAIN_ID'])
    return random.SystemRandom().choice([d for d in range(1, 102) if d != session])


class Probe:
    """A probe node with the planner's inputs, outputs and services, in its own context."""

    def __init__(self, domain):
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain)
        self.node = rclpy.create_node('robustness_probe_' + uuid.uuid4().hex[:8],
                                      context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.raw, self.optimized, self.status = [], [], []
        self.arrival = {}  # stamp (sec, nanosec) -> monotonic time of its first status
        self.path_subs = [
            self.node.create_subscription(PathMsg, 'raw_path', self.raw.append, LATCHED),
            self.node.create_subscription(PathMsg, 'optimized_path', self.optimized.append,
                                          LATCHED)]
        self.node.create_subscription(DiagnosticArray, 'planning_status', self._on_status,
                                      LATCHED)
        self.goal_pub = self.node.create_publisher(PoseStamped, 'goal_pose', VOLATILE)
        self.marker_pub = self.node.create_publisher(MarkerArray, 'obstacles', LATCHED)
        self.plan_client = self.node.create_client(GetPlan, 'plan')
        self.set_client = self.node.create_client(SetParameters,
                                                  'apf_dwa_planner/set_parameters')
        self.get_client = self.node.create_client(GetParameters,
                                                  'apf_dwa_planner/get_parameters')
        self._stamp = 100

    def _on_status(self, msg):
        self.status.append(msg)
        key = (msg.header.stamp.sec, msg.header.stamp.nanosec)
        self.arrival.setdefault(key, time.monotonic())

    def close(self):
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)

    def spin_until(self, condition, what, timeout=ANSWER_TIMEOUT, proc=None):
        """Spin until ``condition()``; fail on the deadline or when the child died."""
        deadline = time.monotonic() + timeout
        while not condition():
            assert proc is None or proc.poll() is None, f'planner exited waiting for {what}'
            assert time.monotonic() < deadline, f'timed out waiting for {what}'
            self.executor.spin_once(timeout_sec=0.01)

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

    def send_goal(self, x, y):
        """Publish a goal with a fresh stamp; return the stamp."""
        self._stamp += 1
        msg = PoseStamped()
        msg.header.frame_id = 'map'
        msg.header.stamp = Time(sec=self._stamp, nanosec=7)
        msg.pose.position.x, msg.pose.position.y = float(x), float(y)
        self.goal_pub.publish(msg)
        return msg.header.stamp

    def statuses(self, stamp, trigger=None):
        """Return the statuses received with this stamp (and trigger)."""
        return [s for s in self.status if s.header.stamp == stamp
                and (trigger is None or status_values(s).get('trigger') == trigger)]

    def barrier(self, proc):
        """Call ``plan`` (start == goal) and wait for its status: all before it are in."""
        self._stamp += 1
        request = GetPlan.Request()
        request.goal.header.frame_id = 'map'
        request.goal.header.stamp = Time(sec=self._stamp, nanosec=9)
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


@pytest.fixture
def probe(domain):
    """Give a probe in the module's domain."""
    p = Probe(domain)
    try:
        yield p
    finally:
        p.close()


def random_circles(rng, count, last_goal):
    """Return circles in the 10 m world that keep the start (0, 0) and ``last_goal`` free."""
    rows = np.column_stack([rng.uniform(1.5, 8.0, count), rng.uniform(-4.0, 4.0, count),
                            rng.uniform(0.2, 0.5, count)])
    for p in ((0.0, 0.0), last_goal):
        rows = rows[np.hypot(rows[:, 0] - p[0], rows[:, 1] - p[1]) - rows[:, 2] > 0.5]
    return rows


def test_burst_while_obstacles_change_and_memory_stays_flat(tmp_path, domain, probe):
    """
    Survive a burst of goals while obstacles change, with memory flat over 2,000 goals.

    200 goals go out as fast as the publisher can send them, with a new obstacle array
    after every 20: the node plans the last goal right (for the final obstacles), stays
    responsive and answers in order. Then 200 goals warm up and 2,000 more, each planned,
    change the node's VmRSS by less than 10 MB.
    """
    proc, out, err = start_planner(tmp_path, domain, '--params-file', str(PARAMS_FILE))
    try:
        probe.wait_ready(proc)
        rng = np.random.default_rng(11)
        last_goal = (9.0, 0.0)
        # One goal first, so that the latency below is not the first plan's start-up cost.
        first = probe.send_goal(*last_goal)
        probe.spin_until(lambda: probe.statuses(first), 'the first answer', proc=proc)
        # --- the burst ---
        stamps, final = [], None
        for i in range(200):
            if i % 20 == 0:
                final = random_circles(rng, 8, last_goal)
                if i == 180:
                    # The final set blocks the straight line to the last goal and has more
                    # circles (>= 9, some overlapping) than any earlier one (<= 8).
                    extra = [(4.5, 3.0 + 0.1 * k, 0.3) for k in range(8)]
                    final = np.vstack([random_circles(rng, 3, last_goal), [(4.5, 0.0, 0.6)],
                                       extra])
                probe.marker_pub.publish(obstacle_array(final))
            goal = last_goal if i == 199 else (float(rng.uniform(1.0, 9.0)), 5.5)
            stamps.append(probe.send_goal(*goal))
        sent = time.monotonic()
        last = stamps[-1]
        key = (last.sec, last.nanosec)
        probe.spin_until(lambda: key in probe.arrival, 'the answer to the last goal',
                         proc=proc)
        latency = probe.arrival[key] - sent

        def final_answer_right():
            status, raw, optimized = probe.answer(last)
            if raw is None or status_values(status)['obstacles'] != str(len(final)):
                return False
            try:
                for path in (raw, optimized):
                    assert_valid_path(path_from_msg(path), (0.0, 0.0), last_goal, final)
            except AssertionError:
                return False
            return status_values(status)['result'] == 'SUCCESS'

        probe.spin_until(final_answer_right, 'the last goal planned for the final obstacles',
                         proc=proc)
        probe.barrier(proc)  # any later replan of the last goal is in now, and still right
        assert final_answer_right()
        goal_answers = [stamps.index(s.header.stamp) for s in probe.status
                        if status_values(s).get('trigger') == 'goal' and s.header.stamp != first]
        assert goal_answers == sorted(goal_answers)  # never an older goal after a newer one
        assert goal_answers[-1] == 199
        # Responsive: both services answer.
        values = probe.call(probe.get_client, GetParameters.Request(names=['k_att']),
                            'get_parameters', proc).values
        assert values[0].double_value == 5.0

        # --- memory: warm up with 200 goals, then 2,000 more, each one planned ---
        def goals(count):
            for i in range(count):
                if i % 10 == 0:
                    probe.marker_pub.publish(
                        obstacle_array(random_circles(rng, 10, last_goal)))
                goal = last_goal if i % 10 == 9 else (float(rng.uniform(1.0, 9.0)), 5.5)
                stamp = probe.send_goal(*goal)
                key = (stamp.sec, stamp.nanosec)  # its first status is the goal's
                probe.spin_until(lambda: key in probe.arrival, 'an answer', proc=proc)

        # The paths are checked above; the probe need not decode 4,400 more of them.
        for sub in probe.path_subs:
            probe.node.destroy_subscription(sub)
        goals(200)
        before = rss_kb(proc.pid)
        received_before = len(probe.status)
        goals(2000)
        after = rss_kb(proc.pid)
        plans = len(probe.status) - received_before
        print(f'\nburst: {len(goal_answers)} of 200 goals answered, last answer '
              f'{1000.0 * latency:.1f} ms after the last goal was sent; memory: VmRSS '
              f'{before} kB -> {after} kB ({after - before:+d} kB) over 2,000 goals '
              f'({plans} statuses)')
        assert after - before < MEMORY_GROWTH_LIMIT, (before, after)
        assert len(goal_answers) <= 200
        interrupt(proc, out, err)
    finally:
        stop(proc)


def test_parameter_service_of_the_process(tmp_path, domain, probe):
    """
    Reject bad values through the SetParameters service and survive a malformed request.

    Bad values are rejected with a reason and change nothing (read back with
    GetParameters); a malformed request (an unknown parameter type, which rclpy's own
    service cannot handle) costs one error line, not the node.
    """
    proc, out, err = start_planner(tmp_path, domain, '--params-file', str(PARAMS_FILE))
    try:
        probe.wait_ready(proc)
        names = ['k_att', 'num_candidates', 'start', 'method', 'static_obstacles',
                 'world_bounds', 'goal_tolerance', 'step_size']

        def read_back():
            return probe.call(probe.get_client, GetParameters.Request(names=names),
                              'get_parameters', proc).values

        def set_one(name, value):
            request = SetParameters.Request(parameters=[ParameterMsg(name=name, value=value)])
            return probe.call(probe.set_client, request, 'set_parameters', proc).results[0]

        T = ParameterType
        before = read_back()
        for name, value, word in (
                ('k_att', ParameterValue(type=T.PARAMETER_DOUBLE, double_value=-1.0), '-1'),
                ('k_att', ParameterValue(type=T.PARAMETER_STRING, string_value='x'), 'x'),
                ('num_candidates', ParameterValue(type=T.PARAMETER_DOUBLE, double_value=8.5),
                 '8.5'),
                ('start', ParameterValue(type=T.PARAMETER_BOOL_ARRAY,
                                         bool_array_value=[True, False]), 'bool'),
                ('method', ParameterValue(type=T.PARAMETER_STRING, string_value='dwa'),
                 'dwa'),
                ('static_obstacles', ParameterValue(type=T.PARAMETER_DOUBLE_ARRAY,
                                                    double_array_value=[1.0, 1.0, -1.0]),
                 '-1'),
                ('step_size', ParameterValue(type=T.PARAMETER_DOUBLE, double_value=0.5),
                 'goal_tolerance')):
            result = set_one(name, value)
            assert not result.successful, (name, value)
            assert name in result.reason and word in result.reason, result.reason
            assert read_back() == before, name
        # A request rclpy cannot even parse: no answer comes, but the node goes on.
        bad = SetParameters.Request(parameters=[ParameterMsg(
            name='k_att', value=ParameterValue(type=99))])
        probe.set_client.call_async(bad)
        probe.spin_until(lambda: 'a callback failed' in output(out, err),
                         'the error line about the malformed request', proc=proc)
        assert read_back() == before
        good = set_one('k_att', ParameterValue(type=T.PARAMETER_DOUBLE, double_value=6.0))
        assert good.successful, good.reason
        assert read_back()[0].double_value == 6.0
        # ... and plans the next goal right.
        rock = (3.0, 0.2, 0.5)
        probe.marker_pub.publish(obstacle_array([rock]))
        stamp = probe.send_goal(6.0, 0.0)

        def planned():
            status, raw, optimized = probe.answer(stamp)
            return raw is not None and status_values(status)['obstacles'] == '1'

        probe.spin_until(planned, 'the next goal', proc=proc)
        status, raw, optimized = probe.answer(stamp)
        assert status_values(status)['result'] == 'SUCCESS', status.status[0].message
        for path in (raw, optimized):
            assert_valid_path(path_from_msg(path), (0.0, 0.0), (6.0, 0.0), [rock])
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=EXIT_TIMEOUT) == 0
        text = output(out, err)
        errors = [ln for ln in text.splitlines() if '[ERROR]' in ln or '[FATAL]' in ln]
        assert len(errors) == 1 and 'Parameter.Type' in errors[0], errors
        # The skipped callback's traceback is logged with it (a bug must stay visible), and
        # it is the only one: the shutdown itself is clean.
        assert text.count('Traceback') == 1, text
    finally:
        stop(proc)


BAD_STARTS = {
    'wrong type string': (['k_att: abc'], ['k_att', 'abc']),
    'wrong type double for integer': (['max_iterations: 1.5'], ['max_iterations', '1.5']),
    'wrong type integer for bool': (['replan_on_obstacle_change: 3'],
                                    ['replan_on_obstacle_change', '3']),
    'wrong type integer for string': (['method: 1'], ['method', '1']),
    'wrong type bools for start': (['start: [true, false]'], ['start', 'bool']),
    'wrong type mixed list': (['start: [1.0, "a"]'], ['start', 'line 3']),
    'wrong type list for double': (['k_att: [1.0, 2.0]'], ['k_att', 'array']),
    'nan': (['k_att: .nan'], ['k_att', 'nan']),
    'inf': (['k_rep: .inf'], ['k_rep', 'inf']),
    'out of range timeout': (['timeout: 0.0'], ['timeout', '0.0001']),
    'out of range num_candidates': (['num_candidates: 2'], ['num_candidates', '8']),
    'out of range safety_margin': (['safety_margin: -0.1'], ['safety_margin', '-0.1']),
    'out of range start': (['start: [1.0e+300, 0.0]'], ['start', '1e+09']),
    'out of range obstacle': (['static_obstacles: [1.0, 1.0, 1.0e+300]'],
                              ['static_obstacles', '1e+09']),
    'zero radius': (['static_obstacles: [1.0, 1.0, 0.0]'], ['static_obstacles', 'radius']),
    'cross-field tolerance': (['goal_tolerance: 0.01'], ['goal_tolerance', 'step_size']),
    'cross-field both given': (['step_size: 0.3', 'goal_tolerance: 0.2'],
                               ['goal_tolerance', 'step_size']),
    'cross-field bounds': (['world_bounds: [5.0, 5.0, 0.0, 0.0]'], ['world_bounds']),
    'unknown method': (['method: astar'], ['method', 'astar', 'improved']),
    'unknown shortening': (['shortening: fastest'], ['shortening', 'fastest', 'paper']),
    'empty frame': (['frame_id: ""'], ['frame_id']),
    'bad -p override': ('-p', ['k_att']),
}


@pytest.fixture(scope='module')
def bad_start_runs(tmp_path_factory, domain):
    """
    Start the planner once per case of :data:`BAD_STARTS`, a few at a time.

    Returns a dict case -> (exit code, output).
    """
    workdir = tmp_path_factory.mktemp('bad_starts')
    pending = list(BAD_STARTS)
    running, results = [], {}
    while pending or running:
        while pending and len(running) < 4:
            case = pending.pop(0)
            lines, _ = BAD_STARTS[case]
            if lines == '-p':
                args = ['--params-file', str(PARAMS_FILE), '-p', 'k_att:=-2.0']
            else:
                params = workdir / f'{len(results) + len(running)}.yaml'
                params.write_text('apf_dwa_planner:\n  ros__parameters:\n' + ''.join(
                    f'    {line}\n' for line in lines), encoding='utf-8')
                args = ['--params-file', str(params)]
            running.append((case, time.monotonic()) + start_planner(workdir, domain, *args))
        case, started, proc, out, err = running.pop(0)
        try:
            code = proc.wait(timeout=max(1.0, STARTUP_TIMEOUT - (time.monotonic() - started)))
        except subprocess.TimeoutExpired:
            code = None
        finally:
            stop(proc)
        results[case] = (code, output(out, err))
    return results


@pytest.mark.parametrize('case', list(BAD_STARTS), ids=list(BAD_STARTS))
def test_bad_start_up_value_exits_with_one_error_line(bad_start_runs, case):
    code, text = bad_start_runs[case]
    _, words = BAD_STARTS[case]
    assert code == 1, text
    assert 'Traceback' not in text, text
    errors = [ln for ln in text.splitlines() if '[ERROR]' in ln or '[FATAL]' in ln]
    assert len(errors) == 1, text
    for word in words:
        assert word in errors[0], (word, errors[0])


def test_sigint_while_planning_an_enclosed_goal_exits_cleanly(tmp_path, domain, probe):
    """An enclosed goal with a huge budget keeps the node busy; SIGINT still ends it at once."""
    angles = np.linspace(0.0, 2.0 * math.pi, 16, endpoint=False)
    ring = np.stack([5.0 + 1.5 * np.cos(angles), 5.0 + 1.5 * np.sin(angles),
                     np.full(16, 0.5)], axis=1)
    flat = ', '.join(f'{v!r}' for v in ring.reshape(-1).tolist())
    proc, out, err = start_planner(
        tmp_path, domain, '--params-file', str(PARAMS_FILE), '-p', 'timeout:=600.0',
        '-p', 'max_iterations:=10000000', '-p', f'static_obstacles:=[{flat}]')
    try:
        probe.wait_ready(proc)
        idle = cpu_seconds(proc.pid)
        probe.send_goal(5.0, 5.0)
        # The idle node uses almost no CPU; a busy one is planning (the escape search).
        probe.spin_until(lambda: cpu_seconds(proc.pid) > idle + 0.5, 'the plan to run',
                         proc=proc)
        assert probe.status == []  # still planning: no answer yet
        text = interrupt(proc, out, err)
        assert 'NO_VALID_PATH' not in text and 'TIMEOUT' not in text, text
    finally:
        stop(proc)
