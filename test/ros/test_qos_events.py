"""The QoS event handlers: one warning per input subscription, nothing else (ros/qos.py)."""

import random

from apf_dwa_planner.ros.qos import POSE_QOS
from geometry_msgs.msg import PoseStamped
from map_harness import LogCapture
import pytest
from rclpy.event_handler import QoSSubscriptionEventType
from ros_harness import harness_factory
from ros_harness import NodeHarness

INPUTS = {'goal_pose': 1, 'initialpose': 1, 'pose': 1, 'odom': 1, 'map': 1, 'obstacles': 1}
"""QoS event handlers of each input topic (both obstacle subscriptions together)."""

QOS_EVENT = QoSSubscriptionEventType.RCL_SUBSCRIPTION_REQUESTED_INCOMPATIBLE_QOS


@pytest.fixture
def make():
    """Planner node + client harnesses in isolated contexts, closed after the test."""
    yield from harness_factory(lambda **overrides: NodeHarness(
        random.randint(161, 200), overrides))


def _relative(name, ns):
    return name[len(ns) + 1:] if name.startswith(ns + '/') else name


def test_inputs_watch_incompatible_qos_only_and_outputs_watch_nothing(make):
    h = make()
    handlers = {}
    for sub in h.node.subscriptions:
        topic = _relative(sub.topic_name, h.ns)
        kinds = [e.event_type for e in sub.event_handlers]
        assert all(k == QOS_EVENT for k in kinds), (topic, kinds)
        handlers[topic] = handlers.get(topic, 0) + len(kinds)
    assert handlers == INPUTS
    ours = [p for p in h.node.publishers if p.topic_name.startswith(h.ns + '/')]
    assert {_relative(p.topic_name, h.ns) for p in ours} == {
        'raw_path', 'optimized_path', 'planning_status', 'planning_markers'}
    assert all(not p.event_handlers for p in ours)
    # Only rclpy's own /parameter_events publisher keeps its two default handlers.
    assert len(list(h.node.waitables)) == sum(INPUTS.values()) + 2


def test_the_client_has_no_event_handlers_and_no_parameter_services(make):
    h = make()
    probe = h.client.node
    assert all(not e.event_handlers for e in [*probe.subscriptions, *probe.publishers]
               if e.topic_name.startswith(h.ns + '/'))
    names = [s.srv_name for s in probe.services]
    assert not any('parameter' in n for n in names), names


def test_a_goal_publisher_the_node_cannot_take_is_named_in_a_warning(make, capfd):
    h = make()
    log = LogCapture(capfd)
    # Best effort offered, reliable requested: incompatible (RELIABILITY).
    h.probe.create_publisher(PoseStamped, 'goal_pose', POSE_QOS)
    h.spin_until(lambda: 'goal_pose: a publisher offers a QoS' in log.read(),
                 'the incompatible-QoS warning of goal_pose')
    text = log.read()
    line = next(ln for ln in text.splitlines() if 'goal_pose: a publisher offers' in ln)
    assert '[WARN]' in line and 'RELIABILITY' in line, line
