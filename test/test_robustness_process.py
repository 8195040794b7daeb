"""
Robustness of the planner as a separate process (issue 5).

Load, memory, bad start-up values, malformed parameter requests and SIGINT in the middle
of a long plan. The planner runs as a child process (the console script ``planner`` beside this
interpreter, or ``python -m apf_dwa_planner.node`` from a source checkout, as in
``test_node_process.py``: :class:`ros_harness.PlannerProcess`) in a random ROS domain; a probe
node in the test process talks to it (:class:`ros_harness.ProcessProbe`). Waits are bounded.
The memory figure is the child's resident set size (``VmRSS`` in ``/proc/<pid>/status``); the
burst latency is printed, not asserted.
"""

from pathlib import Path
import subprocess
import time

from apf_dwa_planner.conversions import path_from_msg
from apf_dwa_planner.conversions import status_values
import numpy as np
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import ParameterValue
from rcl_interfaces.srv import GetParameters
from rcl_interfaces.srv import SetParameters
from ros_harness import assert_one_error_line
from ros_harness import assert_valid_path
from ros_harness import cpu_seconds
from ros_harness import error_lines
from ros_harness import other_domain
from ros_harness import PARAMS_FILE
from ros_harness import PlannerProcess
from ros_harness import probe_in
from ros_harness import STARTUP_TIMEOUT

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
                probe.publish_obstacles(final)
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
                    probe.publish_obstacles(random_circles(rng, 10, last_goal))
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
        proc.interrupt()


def test_parameter_service_of_the_process(tmp_path, domain, probe):
    """
    Reject bad values through the SetParameters service and survive a malformed request.

    Bad values are rejected with a reason and change nothing (read back with
    GetParameters); a malformed request (an unknown parameter type, on which rclpy's own
    service raises) is refused with the reason and one warning line, not the node.
    """
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE)) as proc:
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
        # A request rclpy cannot even parse is refused with the reason; the node goes on.
        bad = SetParameters.Request(parameters=[ParameterMsg(
            name='k_att', value=ParameterValue(type=99))])
        refused = probe.call(probe.set_client, bad, 'set_parameters', proc).results[0]
        assert not refused.successful and 'Parameter.Type' in refused.reason, refused.reason
        assert read_back() == before
        good = set_one('k_att', ParameterValue(type=T.PARAMETER_DOUBLE, double_value=6.0))
        assert good.successful, good.reason
        assert read_back()[0].double_value == 6.0
        # ... and plans the next goal right.
        rock = (3.0, 0.2, 0.5)
        probe.publish_obstacles([rock])
        stamp = probe.send_goal(6.0, 0.0)

        def planned():
            status, raw, optimized = probe.answer(stamp)
            return raw is not None and status_values(status)['obstacles'] == '1'

        probe.spin_until(planned, 'the next goal', proc=proc)
        status, raw, optimized = probe.answer(stamp)
        assert status_values(status)['result'] == 'SUCCESS', status.status[0].message
        for path in (raw, optimized):
            assert_valid_path(path_from_msg(path), (0.0, 0.0), (6.0, 0.0), [rock])
        code, text = proc.finish()
        assert code == 0, text
        assert error_lines(text) == [] and 'Traceback' not in text, text
        warnings = [line for line in text.splitlines() if line.startswith('[WARN]')]
        assert len(warnings) == 1 and 'Parameter.Type' in warnings[0], warnings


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
            running.append((case, time.monotonic(), PlannerProcess(workdir, domain, *args)))
        case, started, proc = running.pop(0)
        with proc:
            try:
                code = proc.wait(max(1.0, STARTUP_TIMEOUT - (time.monotonic() - started)))
            except subprocess.TimeoutExpired:
                code = None
        results[case] = (code, proc.output())
    return results


@pytest.mark.parametrize('case', list(BAD_STARTS), ids=list(BAD_STARTS))
def test_bad_start_up_value_exits_with_one_error_line(bad_start_runs, case):
    code, text = bad_start_runs[case]
    _, words = BAD_STARTS[case]
    assert code == 1, text
    assert_one_error_line(text, words)


def test_sigint_while_planning_a_long_walk_exits_cleanly(tmp_path, domain, probe):
    """
    A goal 100 km away with a huge budget keeps the node busy; SIGINT still ends it at once.

    (An enclosed goal no longer serves: the escape reports it within milliseconds.)
    """
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE),
                        '-p', 'timeout:=600.0', '-p', 'max_iterations:=10000000') as proc:
        probe.wait_ready(proc)
        idle = cpu_seconds(proc.pid)
        probe.send_goal(100000.0, 0.0)
        # The idle node uses almost no CPU; a busy one is planning (a million APF steps).
        probe.spin_until(lambda: cpu_seconds(proc.pid) > idle + 0.5, 'the plan to run',
                         proc=proc)
        assert probe.status == []  # still planning: no answer yet
        text = proc.interrupt()
        assert 'NO_VALID_PATH' not in text and 'TIMEOUT' not in text, text
