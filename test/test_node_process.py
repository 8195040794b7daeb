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
The child process and the probe are :class:`ros_harness.PlannerProcess` and
:class:`ros_harness.ProcessProbe`.
"""

import signal
import time

from apf_dwa_planner.conversions import path_from_msg
from apf_dwa_planner.conversions import status_values
from builtin_interfaces.msg import Time
import numpy as np
import pytest
from ros_harness import ANSWER_TIMEOUT
from ros_harness import assert_one_error_line
from ros_harness import cpu_seconds
from ros_harness import other_domain
from ros_harness import PARAMS_FILE
from ros_harness import PlannerProcess
from ros_harness import probe_in
from ros_harness import REPO
from ros_harness import run_client
from ros_harness import STARTUP_TIMEOUT


# A random ROS domain for this module's children (not the session's), and a probe in it.
domain = pytest.fixture(scope='module', name='domain')(other_domain)
probe = pytest.fixture(name='probe')(probe_in)


def test_planner_process_plans_and_exits_cleanly_on_sigint(tmp_path, domain, probe):
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE)) as proc:
        probe.wait_ready(proc)
        probe.publish_obstacles([(3.0, 0.0, 0.5)], ns='test')
        stamp = probe.send_goal(6.0, 0.0, stamp=Time(sec=4242))

        # The goal may overtake the obstacles (two topics); the node then replans.
        def answered():
            return [s for s in probe.statuses(stamp)
                    if status_values(s).get('obstacles') == '1']

        probe.spin_until(answered, 'a status with the obstacle', ANSWER_TIMEOUT, proc)
        values = status_values(answered()[-1])
        assert values['result'] == 'SUCCESS', answered()[-1].status[0].message
        probe.spin_until(lambda: any(len(m.poses) and m.header.stamp == stamp
                                     for m in probe.optimized) and probe.raw, 'both paths',
                         ANSWER_TIMEOUT, proc)
        path = path_from_msg(probe.raw[-1])
        np.testing.assert_allclose(path[0], (0.0, 0.0))
        np.testing.assert_allclose(path[-1], (6.0, 0.0))
        assert (np.hypot(path[:, 0] - 3.0, path[:, 1]) - 0.5).min() >= 0.2 - 1e-9
        np.testing.assert_allclose(path_from_msg(probe.optimized[-1])[-1], (6.0, 0.0))
        text = proc.interrupt()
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
    with PlannerProcess(tmp_path, domain, '--params-file', str(params)) as proc:
        code = proc.wait(timeout=STARTUP_TIMEOUT)
    text = proc.output()
    assert code != 0, text
    assert_one_error_line(text, words)


def test_unknown_parameter_in_the_params_file_is_named_in_a_warning(tmp_path, domain):
    params = tmp_path / 'typo.yaml'
    params.write_text('apf_dwa_planner:\n  ros__parameters:\n    kk_att: 1.0\n'
                      '    k_att: 4.0\n', encoding='utf-8')
    with PlannerProcess(tmp_path, domain, '--params-file', str(params)) as proc:
        deadline = time.monotonic() + STARTUP_TIMEOUT
        while 'ready:' not in proc.output():
            assert proc.poll() is None and time.monotonic() < deadline, proc.output()
            time.sleep(0.05)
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
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE),
                        '-p', 'timeout:=1.5', '-p', 'max_iterations:=10000000') as proc:
        probe.wait_ready(proc)
        idle = cpu_seconds(proc.pid)
        probe.send_goal(1e6, 0.0)  # 10 million steps at most: the plan runs into the timeout
        # The idle node uses almost no CPU; a busy one means the plan is running.
        probe.spin_until(lambda: cpu_seconds(proc.pid) > idle + 0.3, 'the plan to start',
                         ANSWER_TIMEOUT, proc)
        proc.interrupt(signum)
