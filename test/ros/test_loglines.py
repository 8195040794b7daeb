"""The answer's log line: the same record as rclpy's logger writes, without its caller search."""

import inspect
import os
import random
import time
import uuid

from apf_dwa_planner.ros.loglines import LineLogger
import pytest
from rcl_interfaces.msg import Log
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.logging import LoggingSeverity
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy


@pytest.fixture
def ros():
    """Give an isolated context, a node with a namespace of its own, and an executor."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=random.randint(120, 160))
    node = rclpy.create_node('line_logger_test', namespace='/t' + uuid.uuid4().hex[:10],
                             context=ctx)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _lines(node):
    return LineLogger(node.get_logger(), 'answer', __file__, 1)


def test_lines_reach_rosout_with_the_node_logger_name_level_and_caller(ros):
    node, executor = ros
    got = []
    qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    node.create_subscription(Log, '/rosout', got.append, qos)
    lines = _lines(node)
    assert lines.direct
    name = node.get_logger().name
    mine = []
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and len(mine) < 2:
        lines.info('goal SUCCESS: 1.250 m')           # again until the subscription matched
        lines.warning('goal NO_VALID_PATH: the goal is 0.120 m from an obstacle')
        executor.spin_once(timeout_sec=0.1)
        mine = [m for m in got if m.name == name]
    assert len(mine) >= 2, f'no line of {name} on /rosout within 10 s: {got}'
    info = next(m for m in mine if m.level == Log.INFO)
    warn = next(m for m in mine if m.level == Log.WARN)
    assert info.msg == 'goal SUCCESS: 1.250 m'
    assert warn.msg == 'goal NO_VALID_PATH: the goal is 0.120 m from an obstacle'
    assert info.function == 'answer' and os.path.samefile(info.file, __file__)


def test_the_logger_level_filters_the_lines(ros, capfd):
    node, _ = ros
    logger = node.get_logger()
    lines = _lines(node)
    logger.set_level(LoggingSeverity.WARN)
    lines.info('an info line that the level hides')
    lines.warning('a warning line that passes')
    out, err = capfd.readouterr()
    text = out + err
    assert 'an info line that the level hides' not in text
    assert 'a warning line that passes' in text and '[WARN]' in text
    logger.set_level(LoggingSeverity.INFO)
    lines.info('an info line again')
    out, err = capfd.readouterr()
    assert 'an info line again' in out + err


def test_lines_do_not_search_for_their_caller(ros, capfd, monkeypatch):
    # rclpy's logger calls inspect.getframeinfo on every line (most of a line's cost): with
    # it broken, node.get_logger().info fails, the line logger does not.
    node, _ = ros

    def broken(*args, **kwargs):
        raise AssertionError('inspect.getframeinfo called')

    monkeypatch.setattr(inspect, 'getframeinfo', broken)
    with pytest.raises(AssertionError):
        node.get_logger().info('through rclpy')
    _lines(node).info('without the caller search')
    out, err = capfd.readouterr()
    assert 'without the caller search' in out + err
