"""
The installed ``planner`` executable, driven from another process.

The planner runs as a child process with ``--ros-args --params-file config/planner.yaml`` in
a ROS domain of its own (no namespace remap: the params file's key ``apf_dwa_planner`` only
matches the node at the root namespace); a probe node in the test process publishes
obstacles and a goal and receives both paths and the status; SIGINT must end the child with
exit code 0 and no traceback. A params file with a bad value must end it at start-up with one
error line naming the parameter.

The executable is the console script ``planner`` next to this interpreter (the venv's bin).
When the package is only on ``PYTHONPATH`` (a source checkout, no ``pip install -e``), there
is no such script and ``python -m apf_dwa_planner.node`` runs the same ``main``; the console
script and the ``ros2 run`` layout are checked by ``test_layout.py`` after a colcon build.
"""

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
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
import numpy as np
import pytest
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
STARTUP_TIMEOUT = 30.0  # s, until the child's subscriptions are discovered
ANSWER_TIMEOUT = 15.0  # s, from the goal to the status and both paths
EXIT_TIMEOUT = 15.0  # s, from SIGINT (or a bad start) until the child has exited
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


def planner_command():
    """Return the command line that starts the planner's ``main``."""
    script = shutil.which('planner', path=os.path.dirname(sys.executable))
    if script is not None:
        return [script]
    return [sys.executable, '-m', 'apf_dwa_planner.node']


def start_planner(tmp_path, domain, *ros_args):
    """Start the planner with output to files; return the process and the output paths."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1',
               RCUTILS_COLORIZED_OUTPUT='0')
    out, err = tmp_path / 'stdout.txt', tmp_path / 'stderr.txt'
    with open(out, 'wb') as stdout, open(err, 'wb') as stderr:
        proc = subprocess.Popen(planner_command() + ['--ros-args', *ros_args], env=env,
                                stdout=stdout, stderr=stderr, cwd=str(tmp_path))
    return proc, out, err


def output(*paths):
    """Return everything the child wrote."""
    return ''.join(p.read_text(encoding='utf-8', errors='replace') for p in paths)


def cpu_seconds(pid):
    """Return the CPU time (user + system) in s a process has used, from /proc."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def stop(proc):
    """Make sure the child is gone (the test failed before SIGINT)."""
    if proc.poll() is None:
        proc.kill()
        proc.wait(timeout=EXIT_TIMEOUT)


@pytest.fixture(scope='module')
def domain(ros_domain_id_module):
    """Pick a random ROS domain for the child processes, not the in-process one."""
    choices = [d for d in range(1, 102) if d != ros_domain_id_module]
    return random.SystemRandom().choice(choices)


@pytest.fixture(scope='module')
def ros_domain_id_module():
    """Return the session's ROS domain (set by conftest.py)."""
    return int(os.environ['ROS_DOMAIN_ID'])


@pytest.fixture
def probe(domain):
    """Give a probe node in its own context, with an executor."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node('process_probe_' + uuid.uuid4().hex[:8], context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)


def spin_until(executor, condition, what, timeout, proc=None):
    """Spin until ``condition()``; fail on the deadline or when the child died."""
    deadline = time.monotonic() + timeout
    while not condition():
        assert proc is None or proc.poll() is None, f'planner exited while waiting for {what}'
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        executor.spin_once(timeout_sec=0.05)


def test_planner_process_plans_and_exits_cleanly_on_sigint(tmp_path, domain, probe):
    node, executor = probe
    proc, out, err = start_planner(tmp_path, domain, '--params-file', str(PARAMS_FILE))
    try:
        raw, optimized, status = [], [], []
        node.create_subscription(PathMsg, 'raw_path', raw.append, LATCHED)
        node.create_subscription(PathMsg, 'optimized_path', optimized.append, LATCHED)
        node.create_subscription(DiagnosticArray, 'planning_status', status.append, LATCHED)
        goal_pub = node.create_publisher(PoseStamped, 'goal_pose', 10)
        marker_pub = node.create_publisher(MarkerArray, 'obstacles', LATCHED)
        spin_until(executor, lambda: goal_pub.get_subscription_count() >= 1
                   and marker_pub.get_subscription_count() >= 1, 'the planner to start',
                   STARTUP_TIMEOUT, proc)

        obstacle = Marker(ns='test', id=1, type=Marker.CYLINDER, action=Marker.ADD)
        obstacle.header.frame_id = 'map'
        obstacle.pose.position.x = 3.0
        obstacle.scale.x = obstacle.scale.y = obstacle.scale.z = 1.0
        marker_pub.publish(MarkerArray(markers=[obstacle]))
        goal = PoseStamped()
        goal.header.frame_id = 'map'
        goal.header.stamp.sec = 4242
        goal.pose.position.x = 6.0
        goal_pub.publish(goal)

        # The goal may overtake the obstacles (two topics); the node then replans.
        def answered():
            return [s for s in status if s.header.stamp == goal.header.stamp
                    and status_values(s).get('obstacles') == '1']

        spin_until(executor, answered, 'a status with the obstacle', ANSWER_TIMEOUT, proc)
        values = status_values(answered()[-1])
        assert values['result'] == 'SUCCESS', answered()[-1].status[0].message
        spin_until(executor, lambda: any(len(m.poses) and m.header.stamp == goal.header.stamp
                                         for m in optimized) and raw, 'both paths',
                   ANSWER_TIMEOUT, proc)
        path = path_from_msg(raw[-1])
        np.testing.assert_allclose(path[0], (0.0, 0.0))
        np.testing.assert_allclose(path[-1], (6.0, 0.0))
        assert (np.hypot(path[:, 0] - 3.0, path[:, 1]) - 0.5).min() >= 0.2 - 1e-9
        np.testing.assert_allclose(path_from_msg(optimized[-1])[-1], (6.0, 0.0))

        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=EXIT_TIMEOUT)
    finally:
        stop(proc)
    text = output(out, err)
    assert code == 0, text
    assert 'Traceback' not in text, text
    assert 'goal SUCCESS' in text or 'replan SUCCESS' in text, text


@pytest.mark.parametrize('line, words', [
    ('k_att: -1.0', ['k_att', '-1']),
    ('num_candidates: many', ['num_candidates', 'many']),
    ('step_size: 0.5', ['step_size', 'goal_tolerance']),
    ('static_obstacles: [1.0, 2.0]', ['static_obstacles']),
])
def test_bad_params_file_ends_the_start_with_one_error_line(tmp_path, domain, line, words):
    params = tmp_path / 'bad.yaml'
    params.write_text(f'apf_dwa_planner:\n  ros__parameters:\n    {line}\n', encoding='utf-8')
    proc, out, err = start_planner(tmp_path, domain, '--params-file', str(params))
    try:
        code = proc.wait(timeout=STARTUP_TIMEOUT)
    finally:
        stop(proc)
    text = output(out, err)
    assert code != 0, text
    assert 'Traceback' not in text, text
    errors = [ln for ln in text.splitlines() if '[ERROR]' in ln or '[FATAL]' in ln]
    assert len(errors) == 1, text
    for word in words:
        assert word in errors[0], (word, errors[0])


def test_documented_client_example_runs_against_the_planner(tmp_path, domain):
    """``apf_dwa_msgs_notes/drive_planner.py`` (the documented example) works as described."""
    proc, out, err = start_planner(tmp_path, domain, '--params-file', str(PARAMS_FILE))
    try:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        example = subprocess.run(
            [sys.executable, str(REPO / 'apf_dwa_msgs_notes' / 'drive_planner.py')], env=env,
            capture_output=True, text=True, timeout=STARTUP_TIMEOUT + 3 * ANSWER_TIMEOUT)
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=EXIT_TIMEOUT)
    finally:
        stop(proc)
    assert example.returncode == 0, example.stdout + example.stderr
    assert example.stdout.startswith('SUCCESS: reached the goal (6.000, 0.000)'), example.stdout
    assert 'plan service: ' in example.stdout
    assert code == 0 and 'Traceback' not in output(out, err)


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_signal_during_planning_exits_cleanly(tmp_path, domain, probe, signum):
    node, executor = probe
    proc, out, err = start_planner(tmp_path, domain, '--params-file', str(PARAMS_FILE),
                                   '-p', 'timeout:=1.5', '-p', 'max_iterations:=10000000')
    try:
        goal_pub = node.create_publisher(PoseStamped, 'goal_pose', 10)
        spin_until(executor, lambda: goal_pub.get_subscription_count() >= 1,
                   'the planner to start', STARTUP_TIMEOUT, proc)
        idle = cpu_seconds(proc.pid)
        goal = PoseStamped()
        goal.header.frame_id = 'map'
        goal.pose.position.x = 1e6  # 10 million steps at most: the plan runs into the timeout
        goal_pub.publish(goal)
        # The idle node uses almost no CPU; a busy one means the plan is running.
        spin_until(executor, lambda: cpu_seconds(proc.pid) > idle + 0.3, 'the plan to start',
                   ANSWER_TIMEOUT, proc)
        proc.send_signal(signum)
        code = proc.wait(timeout=EXIT_TIMEOUT)
    finally:
        stop(proc)
    text = output(out, err)
    assert code == 0, text
    assert 'Traceback' not in text, text
