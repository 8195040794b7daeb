"""
The installed ``planner`` executable planning on a map published by another process (issue 10).

As in ``test_node_process.py``: the planner runs as a child process in a ROS domain of its
own, and a probe in the test process (the project's client) publishes the map, latched as
map_server does (:meth:`apf_dwa_planner.ros.client.PlannerClient.set_map`), before or after
the child starts. Paths are checked against the occupied cells as squares
(:func:`map_harness.assert_path_clear_of_map`); the warning lines are read from the child's
output. Two children only: each start costs seconds.
"""

import re

from apf_dwa_planner.ros.conversions import stamp_text
from apf_dwa_planner.tools import maps
from map_harness import assert_path_clear_of_map
from map_harness import bad_map_msg
from map_harness import BAD_MAPS
from map_harness import log_lines
from process_harness import ANSWER_TIMEOUT
from process_harness import other_domain
from process_harness import PlannerProcess
from process_harness import probe_in
from process_harness import run_client
from process_harness import watch
import pytest
from ros_harness import PARAMS_FILE
from ros_harness import REPO

ROOM = maps.room_with_door()
START = ('-p', f'start:=[{ROOM.start[0]}, {ROOM.start[1]}]')
IN_THE_WALL = (2.1, 3.0)

NOTES = REPO / 'apf_dwa_msgs_notes' / 'README.md'


BOUNDED_SPIN = f"""
import time
from rclpy.duration import Duration
end = time.monotonic() + {ANSWER_TIMEOUT}
while publisher.get_subscription_count() < 1 and time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.1)
assert publisher.wait_for_all_acked(Duration(seconds={ANSWER_TIMEOUT}))
#"""


def notes_map_example():
    """Return the latched-map example of the message contract, ending once the map is taken."""
    text = NOTES.read_text(encoding='utf-8')
    code = re.search(r'```python\n(import array\n.*?)```', text, re.S)
    assert code, 'the map example of apf_dwa_msgs_notes/README.md is gone'
    forever = 'rclpy.spin(node)'
    assert forever in code.group(1)
    return code.group(1).replace(forever, BOUNDED_SPIN)


# A random ROS domain for this module's children (not the session's), and a probe in it.
domain = pytest.fixture(scope='module', name='domain')(other_domain)
probe = pytest.fixture(name='probe')(probe_in)


def test_map_latched_before_the_planner_starts_and_bad_maps_keep_it(tmp_path, domain, probe):
    first = probe.set_map(ROOM.values, ROOM.resolution, ROOM.origin)
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE), *START) as proc:
        watch(probe, proc)
        stamp = probe.send_goal(*ROOM.goal)
        # The goal may overtake the latched map; the node then replans on the map.
        answer = probe.wait_for_answer(stamp, ANSWER_TIMEOUT, probe.uses_map(first))
        assert answer.status == 'SUCCESS', answer.message
        assert answer.values['map'] == '240 x 200 cells at 0.05 m'
        for path in (answer.raw, answer.optimized):
            assert_path_clear_of_map(path, ROOM.start, ROOM.goal, ROOM.occupancy())
        # Bad maps: one warning line each; the node keeps planning on the first map.
        cases = ['value 101', '10^8 cells', 'frame odom', 'origin tilted']
        for count, case in enumerate(cases, 1):
            # One at a time: the map topic keeps only the last message (depth 1).
            probe.publish_map(bad_map_msg(case, probe.next_stamp()))
            probe.spin_until(
                lambda: len(log_lines(proc.output(), 'WARN', 'map refused')) >= count,
                ANSWER_TIMEOUT, f'the warning about {case}')
        service = probe.plan(None, IN_THE_WALL, ANSWER_TIMEOUT)
        assert service.status == 'GOAL_OCCUPIED', service.message
        assert service.values['map_stamp'] == stamp_text(first)
        service = probe.plan(None, ROOM.goal, ANSWER_TIMEOUT)
        assert service.status == 'SUCCESS', service.message
        assert_path_clear_of_map(service.optimized, ROOM.start, ROOM.goal, ROOM.occupancy())
        text = proc.interrupt()
    refused = log_lines(text, 'WARN', 'map refused')
    assert len(refused) == len(cases), refused
    for line, case in zip(refused, cases):
        for word in BAD_MAPS[case][1] + ['keeping the previous map']:
            assert word in line, (word, line)
    # The only other warning is the plan into the wall.
    others = [ln for ln in log_lines(text, 'WARN') if ln not in refused]
    assert len(others) == 1 and 'GOAL_OCCUPIED' in others[0], others


def test_map_latched_after_the_planner_starts_replaces_and_replans(tmp_path, domain, probe):
    with PlannerProcess(tmp_path, domain, '--params-file', str(PARAMS_FILE), *START) as proc:
        watch(probe, proc)
        stamp = probe.send_goal(*ROOM.goal)
        answer = probe.wait_for_answer(stamp, ANSWER_TIMEOUT)
        assert answer.success and answer.values['map'] == 'none', answer.message
        room = probe.set_map(ROOM.values, ROOM.resolution, ROOM.origin)
        answer = probe.wait_for_answer(stamp, ANSWER_TIMEOUT, probe.uses_map(room))
        assert answer.status == 'SUCCESS' and answer.trigger == 'replan', answer.message
        for path in (answer.raw, answer.optimized):
            assert_path_clear_of_map(path, ROOM.start, ROOM.goal, ROOM.occupancy())
        closed = maps.closed_room()
        shut = probe.set_map(closed.values, closed.resolution, closed.origin)
        answer = probe.wait_for_answer(stamp, ANSWER_TIMEOUT, probe.uses_map(shut))
        assert answer.status == 'NO_VALID_PATH', answer.message
        assert answer.raw.size == 0
        # A live rule change re-derives the cells: with the unknown sea free, the path may
        # cross it.
        island = maps.island()
        probe.set_map(island.values, island.resolution, island.origin)
        # The parameter, not initialpose: the goal below must not overtake the start.
        assert probe.set_parameters(ANSWER_TIMEOUT, start=list(island.start))[0].successful
        sea = (0.6, 0.6)
        goal = probe.send_goal(*sea)
        answer = probe.wait_for_answer(goal, ANSWER_TIMEOUT,
                                       lambda a: a.values['map'].startswith('240 x 240'))
        assert answer.status == 'GOAL_OCCUPIED', answer.message
        result = probe.set_parameters(ANSWER_TIMEOUT, unknown_is_obstacle=False)[0]
        assert result.successful, result.reason
        answer = probe.wait_for_answer(goal, ANSWER_TIMEOUT, lambda a: a.success)
        assert_path_clear_of_map(answer.raw, island.start, sea,
                                 island.occupancy(unknown_is_obstacle=False))
        # A map of 1700 x 1000 cells (85 x 50 m at 0.05 m) is ready within half a second.
        office = maps.office(0, width=85.0, height=50.0)
        probe.set_map(office.values, office.resolution, office.origin)
        assert proc.wait_for_output('map 1700 x 1000 cells', ANSWER_TIMEOUT), proc.output()
        # The message contract's example of a map latched from another node.
        script = tmp_path / 'map_source.py'
        script.write_text(notes_map_example(), encoding='utf-8')
        example = run_client(script, domain, 3 * ANSWER_TIMEOUT)
        assert example.returncode == 0, example.stdout + example.stderr
        assert proc.wait_for_output('map 300 x 200 cells at 0.05 m', ANSWER_TIMEOUT), \
            proc.output()
        text = proc.interrupt()
    ready = log_lines(text, 'INFO', 'map 1700 x 1000 cells at 0.05 m')
    assert len(ready) == 1, text
    print(f'\n{ready[0]}')
    ms = int(re.search(r'ready in (\d+) ms', ready[0]).group(1))
    assert ms < 1500, ready[0]      # the target is 0.5 s; room for a loaded test machine
    assert len(log_lines(text, 'WARN', 'map refused')) == 0, text
