"""
Robustness of the planner as a separate process (issue 5).

Load, memory, bad start-up values, malformed parameter requests and SIGINT in the middle
of a long plan. The planner runs as a child process (as in ``test_node_process.py``) in a
random ROS domain; the project's client talks to it
(:class:`apf_dwa_planner.ros.client.PlannerClient`). Waits are bounded. The rejected
parameter sets and start-up values are the tables of ``ros_tables``.
The memory figure is the child's resident set size (``VmRSS`` in ``/proc/<pid>/status``); the
burst latency is printed, not asserted.
"""

from pathlib import Path
import subprocess
import time

from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.status import status_values
import numpy as np
from process_harness import ANSWER_TIMEOUT
from process_harness import assert_one_error_line
from process_harness import cpu_seconds
from process_harness import error_lines
from process_harness import other_domain
from process_harness import PlannerProcess
from process_harness import probe_in
from process_harness import STARTUP_TIMEOUT
from process_harness import watch
import pytest
from rcl_interfaces.msg import ParameterValue
from ros_harness import assert_valid_path
from ros_harness import PARAMS_FILE
from ros_tables import PARAMETER_REJECTIONS
from ros_tables import parameter_value
from ros_tables import start_up_args
from ros_tables import START_UP_REJECTIONS

MEMORY_GROWTH_LIMIT = 10 * 1024  # kB over 2,000 goals after the warm-up


def rss_kb(pid):
    """Return the resident set size of a process in kB (VmRSS from /proc)."""
    for line in Path(f'/proc/{pid}/status').read_text().splitlines():
        if line.startswith('VmRSS:'):
            return int(line.split()[1])
    raise AssertionError(f'no VmRSS for pid {pid}')


# A random ROS domain for this module's children (not the session's), and a probe in it.
domain = pytest.fixture(scope='module', name='domain')(other_domain)
probe = pytest.fixture(name='probe')(probe_in)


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
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE)) as proc:
        watch(probe, proc)
        rng = np.random.default_rng(11)
        last_goal = (9.0, 0.0)
        # One goal first, so that the latency below is not the first plan's start-up cost.
        first = probe.send_goal(*last_goal)
        probe.spin_until(lambda: probe.statuses_for(first), ANSWER_TIMEOUT, 'the first answer')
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
                probe.set_obstacles(final)
            goal = last_goal if i == 199 else (float(rng.uniform(1.0, 9.0)), 5.5)
            stamps.append(probe.send_goal(*goal))
        sent = time.perf_counter()
        last = stamps[-1]
        probe.spin_until(lambda: probe.arrival(last) is not None, ANSWER_TIMEOUT,
                         'the answer to the last goal')
        latency = probe.arrival(last) - sent

        def final_answer_right():
            answer = probe.answer(last)
            if answer is None or answer.values['obstacles'] != str(len(final)):
                return False
            try:
                for path in (answer.raw, answer.optimized):
                    assert_valid_path(path, (0.0, 0.0), last_goal, final)
            except AssertionError:
                return False
            return answer.status == 'SUCCESS'

        probe.spin_until(final_answer_right, ANSWER_TIMEOUT,
                         'the last goal planned for the final obstacles')
        probe.barrier(ANSWER_TIMEOUT)  # any later replan of the last goal is in now
        assert final_answer_right()
        goal_answers = [stamps.index(stamp_key(s.header.stamp)) for s in probe.statuses
                        if status_values(s).get('trigger') == 'goal'
                        and stamp_key(s.header.stamp) != first]
        assert goal_answers == sorted(goal_answers)  # never an older goal after a newer one
        assert goal_answers[-1] == 199
        # Responsive: both services answer.
        assert probe.get_parameters(['k_att'], ANSWER_TIMEOUT)['k_att'] == 5.0

        # --- memory: warm up with 200 goals, then 2,000 more, each one planned ---
        def goals(count):
            for i in range(count):
                if i % 10 == 0:
                    probe.set_obstacles(random_circles(rng, 10, last_goal))
                goal = last_goal if i % 10 == 9 else (float(rng.uniform(1.0, 9.0)), 5.5)
                stamp = probe.send_goal(*goal)  # its first status is the goal's
                probe.spin_until(lambda: probe.arrival(stamp) is not None, ANSWER_TIMEOUT,
                                 'an answer')

        # The paths are checked above; the probe need not decode 4,400 more of them.
        for sub in probe.path_subscriptions:
            probe.node.destroy_subscription(sub)
        goals(200)
        before = rss_kb(proc.pid)
        received_before = len(probe.statuses)
        goals(2000)
        after = rss_kb(proc.pid)
        plans = len(probe.statuses) - received_before
        print(f'\nburst: {len(goal_answers)} of 200 goals answered, last answer '
              f'{1000.0 * latency:.1f} ms after the last goal was sent; memory: VmRSS '
              f'{before} kB -> {after} kB ({after - before:+d} kB) over 2,000 goals '
              f'({plans} statuses)')
        assert after - before < MEMORY_GROWTH_LIMIT, (before, after)
        assert len(goal_answers) <= 200
        proc.interrupt()


def test_parameter_service_of_the_process(tmp_path, domain, probe):
    """
    Reject bad values through the SetParameters service and survive a malformed request.

    Bad values are rejected with a reason and change nothing (read back with
    GetParameters); a malformed request (an unknown parameter type, on which rclpy's own
    service raises) is refused with the reason and one warning line, not the node.
    """
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE)) as proc:
        watch(probe, proc)
        names = probe.list_parameters(ANSWER_TIMEOUT)

        def read_back():
            return probe.get_parameter_values(names, ANSWER_TIMEOUT)

        def set_one(name, value):
            return probe.set_parameters(ANSWER_TIMEOUT, parameters={name: value})[0]

        before = read_back()
        for name, kind, value, words in PARAMETER_REJECTIONS:
            result = set_one(name, parameter_value(kind, value))
            assert not result.successful, (name, value)
            for word in words:
                assert word in result.reason, (name, value, result.reason)
            assert read_back() == before, name
        # A request rclpy cannot even parse is refused with the reason; the node goes on.
        refused = set_one('k_att', ParameterValue(type=99))
        assert not refused.successful and 'Parameter.Type' in refused.reason, refused.reason
        assert read_back() == before
        good = set_one('k_att', 6.0)
        assert good.successful, good.reason
        assert read_back()['k_att'].double_value == 6.0
        # ... and plans the next goal right.
        rock = (3.0, 0.2, 0.5)
        probe.set_obstacles([rock])
        stamp = probe.send_goal(6.0, 0.0)
        answer = probe.wait_for_answer(stamp, ANSWER_TIMEOUT,
                                       lambda a: a.values['obstacles'] == '1')
        assert answer.status == 'SUCCESS', answer.message
        for path in (answer.raw, answer.optimized):
            assert_valid_path(path, (0.0, 0.0), (6.0, 0.0), [rock])
        code, text = proc.finish()
        assert code == 0, text
        assert error_lines(text) == [] and 'Traceback' not in text, text
        warnings = [line for line in text.splitlines() if line.startswith('[WARN]')]
        assert len(warnings) == 1 and 'Parameter.Type' in warnings[0], warnings


@pytest.fixture(scope='module')
def bad_start_runs(tmp_path_factory, domain):
    """
    Start the planner once per case of :data:`ros_tables.START_UP_REJECTIONS`, a few at a time.

    Returns a dict case -> (exit code, output).
    """
    workdir = tmp_path_factory.mktemp('bad_starts')
    pending = list(START_UP_REJECTIONS)
    running, results = [], {}
    while pending or running:
        while pending and len(running) < 4:
            case = pending.pop(0)
            args = start_up_args(case, workdir)
            running.append((case, time.monotonic(), PlannerProcess(workdir, domain, *args)))
        case, started, proc = running.pop(0)
        with proc:
            try:
                code = proc.wait(max(1.0, STARTUP_TIMEOUT - (time.monotonic() - started)))
            except subprocess.TimeoutExpired:
                code = None
        results[case] = (code, proc.output())
    return results


@pytest.mark.parametrize('case', list(START_UP_REJECTIONS), ids=list(START_UP_REJECTIONS))
def test_bad_start_up_value_exits_with_one_error_line(bad_start_runs, case):
    code, text = bad_start_runs[case]
    _, words = START_UP_REJECTIONS[case]
    assert code == 1, text
    assert_one_error_line(text, words)


def test_sigint_while_planning_a_long_walk_exits_cleanly(tmp_path, domain, probe):
    """
    A goal 100 km away with a huge budget keeps the node busy; SIGINT still ends it at once.

    (An enclosed goal no longer serves: the escape reports it within milliseconds.)
    """
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE),
                        '-p', 'timeout:=600.0', '-p', 'max_iterations:=10000000') as proc:
        watch(probe, proc)
        idle = cpu_seconds(proc.pid)
        probe.send_goal(100000.0, 0.0)
        # The idle node uses almost no CPU; a busy one is planning (a million APF steps).
        probe.spin_until(lambda: cpu_seconds(proc.pid) > idle + 0.5, ANSWER_TIMEOUT,
                         'the plan to run')
        assert probe.statuses == []  # still planning: no answer yet
        text = proc.interrupt()
        assert 'NO_VALID_PATH' not in text and 'TIMEOUT' not in text, text
