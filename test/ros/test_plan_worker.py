"""
Plans off the executor (issue 15): the node's planning thread, held open by the tests.

Each test holds the node's plans at a gate (:class:`Gate`, in place of the one call of the
core) for as long as it wants, a plan that costs whatever the test decides, and checks that
the executor goes on serving poses, parameter sets, cancels, goals and service calls
meanwhile; which answers a held plan still publishes once the gate opens (none for a goal
that was replaced or ended: the newest answer of the active goal wins); that a replan asked
for while the goal's answer waits keeps the ``goal`` trigger; that a parameter set applies to
a plan that waits; and that a failing plan surfaces in the test's executor, for the plan
service too. In-process, an isolated context per test, one executor spun in the test thread,
bounded waits (:class:`ros_harness.NodeHarness`); no timing is asserted.
"""

import threading

from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.status import status_values
import pytest
from ros_harness import harness_factory
from ros_harness import NodeHarness
from ros_harness import plan_request

HOLD = 30.0
"""Longest time in s a plan is held at the gate (a bound, never reached in a passing run)."""


class Gate:
    """Stands in for ``GoalPlanning.run_plan``: each plan waits until the test opens it."""

    def __init__(self, goals):
        self.real = goals.run_plan
        self.opened = threading.Event()
        self.entered = threading.Event()
        self.count = 0

    def __call__(self, *args, **kwargs):
        """Wait for the gate (on the planning thread), then plan."""
        self.count += 1
        self.entered.set()
        assert self.opened.wait(HOLD), 'the gate was never opened'
        return self.real(*args, **kwargs)


@pytest.fixture
def make(ros_domain_id):
    """Make harnesses with parameter overrides; close them after the test."""
    yield from harness_factory(lambda **overrides: NodeHarness(ros_domain_id, overrides))


@pytest.fixture
def held(make, monkeypatch):
    """Give a harness (start (0, 0)) whose plans wait at a closed gate, and the gate."""
    h = make(start=[0.0, 0.0])
    gate = Gate(h.node._goals)
    monkeypatch.setattr(h.node._goals, 'run_plan', gate)
    yield h, gate
    gate.opened.set()                                   # let a held plan end before close


def statuses(h, stamp, trigger=None):
    """Return the result codes received for this stamp (and trigger), in order."""
    return [status_values(s)['result'] for s in h.statuses(stamp, trigger)]


def test_callbacks_are_served_while_a_plan_runs(held):
    h, gate = held
    stamp = h.send_goal(6.0, 0.0)
    h.spin_until(gate.entered.is_set, 'the plan to start')
    assert h.client.set_parameters(h.DEADLINE, k_att=7.5)[0].successful
    assert h.node.settings.config.k_att == 7.5
    h.client.set_start(2.0, 3.0)
    h.spin_until(lambda: h.node.start == (2.0, 3.0), 'the new start')
    success, message = h.client.cancel(h.DEADLINE)
    assert success and 'cancelled' in message
    assert statuses(h, stamp) == ['CANCELED']
    assert h.node.planning_busy and not gate.opened.is_set()   # all while the plan runs
    gate.opened.set()
    h.client.barrier(h.DEADLINE)                      # every status published has arrived
    assert statuses(h, stamp) == ['CANCELED']         # the held answer was dropped
    raws, optimized = h.client.outputs.paths_for(stamp_key(stamp))
    assert raws[-1].points.size == 0 and optimized[-1].points.size == 0


def test_the_plan_in_progress_is_answered_and_the_newest_waiting_goal_wins(held):
    h, gate = held
    first = h.send_goal(6.0, 0.0)
    h.spin_until(gate.entered.is_set, 'the plan to start')
    second, third = h.send_goal(5.0, 1.0), h.send_goal(4.0, 2.0)
    h.spin_until(lambda: h.node._goals.goal is not None
                 and h.node._goals.goal.xy == (4.0, 2.0), 'the third goal accepted')
    gate.opened.set()
    status = h.wait_status(third)
    assert status_values(status)['result'] == 'SUCCESS'
    h.client.barrier(h.DEADLINE)
    assert statuses(h, first) == ['SUCCESS']          # the plan that ran is answered
    assert statuses(h, second) == []                  # never planned: the third replaced it
    assert statuses(h, third) == ['SUCCESS'] and gate.count == 3   # two plans, one barrier
    order = [s.header.stamp for s in h.status]
    assert order.index(first) < order.index(third)
    assert h.optimized[-1].header.stamp == third      # the newest goal's path is the last


def test_a_goal_refused_while_a_plan_runs_voids_its_answer(held):
    h, gate = held
    first = h.send_goal(6.0, 0.0)
    h.spin_until(gate.entered.is_set, 'the plan to start')
    refused = h.send_goal(4.0, 2.0, frame='odom')
    h.spin_until(lambda: statuses(h, refused) == ['FRAME_MISMATCH'], 'the refusal')
    gate.opened.set()
    h.client.barrier(h.DEADLINE)
    assert statuses(h, first) == []                   # the refusal cleared the goal
    assert h.optimized[-1].header.stamp == refused and not h.optimized[-1].poses


def goal_behind_a_held_plan(h, gate):
    """Send a goal whose plan is held, then a second one that waits; return its stamp."""
    h.send_goal(6.0, 0.0)
    h.spin_until(gate.entered.is_set, 'the plan to start')
    waiting = h.send_goal(6.0, 1.0)
    h.spin_until(lambda: h.node._goals.goal is not None
                 and h.node._goals.goal.xy == (6.0, 1.0), 'the goal accepted')
    return waiting


def test_a_replan_while_the_goal_waits_keeps_the_goal_trigger(held):
    h, gate = held
    waiting = goal_behind_a_held_plan(h, gate)
    h.client.set_obstacles([(3.0, 0.5, 0.5)])         # a replan of the waiting goal
    h.spin_until(lambda: len(h.node.obstacles()) == 1, 'the obstacle')
    gate.opened.set()
    status = h.wait_status(waiting)
    h.client.barrier(h.DEADLINE)
    assert status_values(status)['obstacles'] == '1'  # planned round the new obstacle
    assert statuses(h, waiting, 'goal') == ['SUCCESS'] and statuses(h, waiting, 'replan') == []


def test_a_parameter_set_applies_to_the_plan_that_waits(held):
    h, gate = held
    waiting = goal_behind_a_held_plan(h, gate)
    assert h.client.set_parameters(h.DEADLINE, method='classic')[0].successful
    gate.opened.set()
    assert status_values(h.wait_status(waiting))['method'] == 'classic'


def test_the_plan_service_answers_when_its_plan_ends_and_the_executor_goes_on(held):
    h, gate = held
    stamp = h.next_stamp()
    future = h.plan_client.call_async(plan_request((6.0, 0.0), stamp))
    h.spin_until(gate.entered.is_set, 'the plan to start')
    h.client.set_start(1.0, 1.0)
    h.spin_until(lambda: h.node.start == (1.0, 1.0), 'the new start')
    assert not future.done()
    gate.opened.set()
    h.spin_until(future.done, 'the response')
    points = path_from_msg(future.result().plan)
    assert tuple(points[0]) == (0.0, 0.0) and tuple(points[-1]) == (6.0, 0.0)
    assert future.result().plan.header.stamp == stamp
    assert status_values(h.wait_status(stamp, 'service'))['result'] == 'SUCCESS'


def broken(*args, **kwargs):
    """Stand in for the core: raise."""
    raise RuntimeError('boom on the planning thread')


def test_a_failing_service_plan_fails_the_test_and_is_counted(make, monkeypatch):
    h = make()
    monkeypatch.setattr(h.node._goals, 'run_plan', broken)
    h.plan_client.call_async(plan_request((1.0, 1.0), h.next_stamp()))
    with pytest.raises(RuntimeError, match='boom on the planning thread'):
        h.spin_until(lambda: False, 'never', timeout=h.DEADLINE)
    assert h.node.plan_failures == 1


def test_a_failing_goal_plan_is_counted_and_the_next_goal_planned(make, monkeypatch):
    h = make()
    monkeypatch.setattr(h.node._goals, 'run_plan', broken)
    failed = h.send_goal(1.0, 1.0)
    with pytest.raises(RuntimeError, match='boom on the planning thread'):
        h.spin_until(lambda: False, 'never', timeout=h.DEADLINE)
    assert h.node.plan_failures == 1 and statuses(h, failed) == []
    monkeypatch.undo()
    assert status_values(h.wait_status(h.send_goal(1.0, 1.0)))['result'] == 'SUCCESS'
