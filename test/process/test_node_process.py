"""
The installed ``planner`` executable, driven from another process.

The planner runs as a child process with ``--ros-args --params-file config/planner.yaml`` in
a ROS domain of its own (no namespace remap: the params file's key ``apf_dwa_planner`` only
matches the node at the root namespace); a probe node in the test process publishes
obstacles and a goal and receives both paths and the status; SIGINT must end the child with
exit code 0 and no traceback. A params file with a bad value must end it at start-up with one
error line naming the parameter.

The executable is found as ``ros2 run`` would (:func:`apf_dwa_planner.ros.client.planner_command`:
the install prefix's ``lib/apf_dwa_planner/planner``, or the console script beside this
interpreter, or ``python -m apf_dwa_planner.ros.node`` from a source checkout); the colcon
layout is checked by ``test_layout.py``. The child process and the probe are the project's
client, :class:`apf_dwa_planner.ros.client.PlannerProcess` and
:class:`~apf_dwa_planner.ros.client.PlannerClient`. Bad start-up values are the table
:data:`ros_tables.START_UP_REJECTIONS`, run in ``test_robustness_process.py``.
"""

import signal
import sys

from apf_dwa_planner.ros import client
from apf_dwa_planner.ros.client import planner_command
import numpy as np
from process_harness import ANSWER_TIMEOUT
from process_harness import cpu_seconds
from process_harness import EXIT_TIMEOUT
from process_harness import other_domain
from process_harness import PlannerProcess
from process_harness import probe_in
from process_harness import run_client
from process_harness import STARTUP_TIMEOUT
from process_harness import watch
import pytest
from ros_harness import PARAMS_FILE
from ros_harness import REPO


# A random ROS domain for this module's children (not the session's), and a probe in it.
domain = pytest.fixture(scope='module', name='domain')(other_domain)
probe = pytest.fixture(name='probe')(probe_in)


def test_planner_process_plans_and_exits_cleanly_on_sigint(tmp_path, domain, probe):
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE)) as proc:
        watch(probe, proc)
        probe.set_obstacles([(3.0, 0.0, 0.5)], ns='test')
        stamp = probe.send_goal(6.0, 0.0, stamp=(4242, 0))
        # The goal may overtake the obstacles (two topics); the node then replans.
        answer = probe.wait_for_answer(stamp, ANSWER_TIMEOUT,
                                       lambda a: a.values['obstacles'] == '1')
        assert answer.status == 'SUCCESS', answer.message
        assert answer.stamp == stamp
        path = answer.raw
        np.testing.assert_allclose(path[0], (0.0, 0.0))
        np.testing.assert_allclose(path[-1], (6.0, 0.0))
        assert (np.hypot(path[:, 0] - 3.0, path[:, 1]) - 0.5).min() >= 0.2 - 1e-9
        np.testing.assert_allclose(answer.optimized[-1], (6.0, 0.0))
        text = proc.interrupt()
    assert 'goal SUCCESS' in text or 'replan SUCCESS' in text, text


def test_planner_started_with_sigint_ignored_still_stops_on_sigint(tmp_path, domain, probe):
    # A shell without job control starts a background job (``make demo &`` in a script)
    # with SIGINT ignored, and its children inherit that; Python then installs no handler
    # of its own. The node must stop on SIGINT all the same, as rclpy's handler would.
    ignore = ('import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_IGN); '
              'os.execvp(sys.argv[1], sys.argv[1:])')
    command = [sys.executable, '-c', ignore, *planner_command()]
    with client.PlannerProcess('--params-file', str(PARAMS_FILE), domain=domain,
                               workdir=tmp_path, command=command,
                               env={'PYTHONPATH': str(REPO)}) as proc:
        watch(probe, proc)
        code, text = proc.stop(signal.SIGINT, EXIT_TIMEOUT)
    assert code == 0, f'exit code {code} after SIGINT\n{text}'
    assert 'Traceback' not in text, text


def test_unknown_parameter_in_the_params_file_is_named_in_a_warning(tmp_path, domain):
    params = tmp_path / 'typo.yaml'
    params.write_text('apf_dwa_planner:\n  ros__parameters:\n    kk_att: 1.0\n'
                      '    k_att: 4.0\n', encoding='utf-8')
    with PlannerProcess(tmp_path, domain, '--params-file', str(params)) as proc:
        assert proc.wait_for_output('ready:', STARTUP_TIMEOUT), proc.output()
        code, text = proc.finish()
    assert code == 0, text
    warnings = [ln for ln in text.splitlines() if '[WARN]' in ln and 'kk_att' in ln]
    # Only the misspelt key is named; the known k_att beside it is not.
    assert len(warnings) == 1 and 'unknown parameter(s) kk_att:' in warnings[0], text


def test_documented_client_example_runs_against_the_planner(tmp_path, domain):
    """``apf_dwa_msgs_notes/drive_planner.py`` (the documented example) works as described."""
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE)) as proc:
        example = run_client(REPO / 'apf_dwa_msgs_notes' / 'drive_planner.py', domain,
                             STARTUP_TIMEOUT + 3 * ANSWER_TIMEOUT)
        code, text = proc.finish()
    assert example.returncode == 0, example.stdout + example.stderr
    assert example.stdout.startswith('SUCCESS: reached the goal (6.000, 0.000)'), example.stdout
    assert 'plan service: ' in example.stdout
    assert code == 0 and 'Traceback' not in text


@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_signal_during_planning_exits_cleanly(tmp_path, domain, probe, signum):
    """A signal in the middle of a plan ends the process at once, with code 0."""
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE),
                        '-p', 'timeout:=1.5', '-p', 'max_iterations:=10000000') as proc:
        watch(probe, proc)
        idle = cpu_seconds(proc.pid)
        stamp = probe.send_goal(1e6, 0.0)  # 10 million steps at most: runs into the timeout
        # The idle node uses almost no CPU; a busy one means the plan is running.
        probe.spin_until(lambda: cpu_seconds(proc.pid) > idle + 0.3, ANSWER_TIMEOUT,
                         'the plan to start')
        assert probe.statuses_for(stamp) == []  # still planning: no answer yet
        code, text = proc.finish(signum)
    assert code == 0, text
    assert 'Traceback' not in text, text
    # The plan was cut short by the signal: it neither timed out nor was reported.
    assert 'goal TIMEOUT' not in text and 'goal NO_VALID_PATH' not in text, text
