"""
Paths as bytes (issue 16): :mod:`apf_dwa_planner.ros.wire` against rclpy's own serialization.

The node publishes ``raw_path`` and ``optimized_path`` as CDR bytes written with numpy, and
the client reads them back with numpy. Here those bytes are deserialized by the middleware
(``rclpy.serialization``) and compared field by field with the message objects that
:func:`~apf_dwa_planner.ros.conversions.path_to_msg` builds plainly; the reader is compared
with rclpy's deserializer on bytes rclpy serialized, also of paths the node would never
publish (poses with headers of their own). Maps read from bytes (the cells in one copy)
equal rclpy's deserialization. Over ROS, a subscriber that takes message objects
receives exactly the plainly built path.
"""

import math

from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.conversions import path_to_msg
from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.conversions import unit_quaternion
from apf_dwa_planner.ros.map_conversions import map_msg
from apf_dwa_planner.ros.qos import OUTPUT_QOS
from apf_dwa_planner.ros.wire import occupancy_grid
from apf_dwa_planner.ros.wire import path_bytes
from apf_dwa_planner.ros.wire import path_points
from apf_dwa_planner.ros.wire import wire_matches
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion
from hypothesis import given
from hypothesis import settings
from hypothesis import strategies as st
from nav_msgs.msg import OccupancyGrid
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rclpy.serialization import serialize_message
from ros_harness import harness_factory
from ros_harness import NodeHarness
from std_msgs.msg import Header

FRAMES = ['', 'm', 'ma', 'map', 'odom', 'map_12345', 'wörld', 'a' * 64]
"""Frames of every length modulo 8 (the padding before the poses' numbers), and UTF-8."""


def assert_same_path(got, want):
    """Compare two ``nav_msgs/Path`` field by field (bit for bit for the numbers)."""
    assert got.header.frame_id == want.header.frame_id
    assert (got.header.stamp.sec, got.header.stamp.nanosec) == (
        want.header.stamp.sec, want.header.stamp.nanosec)
    assert len(got.poses) == len(want.poses)
    for a, b in zip(got.poses, want.poses):
        assert a.header == b.header == want.header
        for field in ('position', 'orientation'):
            pa, pb = getattr(a.pose, field), getattr(b.pose, field)
            names = ('x', 'y', 'z') + (('w',) if field == 'orientation' else ())
            assert [getattr(pa, n) for n in names] == [getattr(pb, n) for n in names]
    assert got == want                                  # and rclpy's own comparison


def header(frame, sec=1712, nanosec=500):
    """Return a header in ``frame`` with this stamp."""
    return Header(frame_id=frame, stamp=Time(sec=sec, nanosec=nanosec))


@pytest.mark.parametrize('frame', FRAMES)
@pytest.mark.parametrize('count', [0, 1, 2, 3, 301])
def test_path_bytes_deserialize_to_the_plain_message(frame, count):
    rng = np.random.default_rng(count)
    points = np.cumsum(rng.normal(size=(count, 2)), axis=0)
    for final in (None, Quaternion(x=0.1, y=-0.2, z=0.3, w=0.9)):
        data = path_bytes(points, header(frame), final)
        want = path_to_msg(points, header(frame), final)
        assert_same_path(deserialize_message(data, Path), want)
        assert len(data) == len(serialize_message(want))
        stamp, got_frame, got = path_points(data)
        assert stamp == (1712, 500) and got_frame == frame
        np.testing.assert_array_equal(got, points)


@settings(max_examples=60, deadline=None)
@given(points=st.lists(st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6)), max_size=40),
       frame=st.text(max_size=12).filter(lambda t: '\x00' not in t),
       sec=st.integers(-2 ** 31, 2 ** 31 - 1), nanosec=st.integers(0, 999999999),
       turn=st.floats(-math.pi, math.pi))
def test_any_path_serializes_as_rclpy_reads_it(points, frame, sec, nanosec, turn):
    points = np.array(points, dtype=float).reshape(-1, 2)
    if len(points) > 2:
        points[2] = points[1]                                # a zero-length segment
    final = unit_quaternion(Quaternion(z=math.sin(turn / 2), w=math.cos(turn / 2)))
    data = path_bytes(points, header(frame, sec, nanosec), final)
    assert_same_path(deserialize_message(data, Path),
                     path_to_msg(points, header(frame, sec, nanosec), final))


@pytest.mark.parametrize('frame', FRAMES)
def test_path_points_reads_what_rclpy_serializes(frame):
    msg = path_to_msg(np.array([[0.0, 0.0], [1.0, 0.5], [2.0, -1.0]]), header(frame))
    stamp, got_frame, points = path_points(serialize_message(msg))
    assert stamp == (1712, 500) and got_frame == frame
    np.testing.assert_array_equal(points, path_from_msg(msg))


def test_path_points_reads_any_path_through_rclpy():
    msg = path_to_msg(np.array([[0.0, 0.0], [1.0, 0.5], [2.0, -1.0], [3.0, 0.0]]),
                      header('map'))
    msg.poses[2].header.frame_id = 'odom'                # poses with headers of their own
    msg.poses[3].header.stamp.sec = 9
    _, _, points = path_points(serialize_message(msg))
    np.testing.assert_array_equal(points, path_from_msg(msg))
    empty = Path(header=header('map'))
    assert path_points(serialize_message(empty))[2].shape == (0, 2)


@pytest.mark.parametrize('frame', FRAMES)
@pytest.mark.parametrize('shape', [(1, 1), (3, 5), (7, 7), (200, 240)])
def test_a_map_read_from_bytes_equals_rclpys(frame, shape):
    values = np.random.default_rng(shape[0]).integers(-1, 101, size=shape).astype(np.int8)
    data = serialize_message(map_msg(values, 0.05, (1.5, -2.0, 0.3), frame, (12, 34)))
    got = occupancy_grid(data)
    assert got == deserialize_message(data, OccupancyGrid)
    assert got.data.tobytes() == values.tobytes()
    with pytest.raises(Exception, match='deserialize'):     # cut short: rclpy's own error
        occupancy_grid(data[:-1])


def test_the_middleware_reads_the_bytes():
    assert all(wire_matches(frame) for frame in FRAMES)


@pytest.fixture
def make(ros_domain_id):
    """Make harnesses with parameter overrides; close them after the test."""
    yield from harness_factory(lambda **overrides: NodeHarness(ros_domain_id, overrides))


def test_a_subscriber_of_message_objects_receives_the_plain_path(make):
    h = make(start=[0.0, 0.0])
    assert h.node._out.as_bytes                          # the node publishes bytes
    got = []
    h.probe.create_subscription(Path, 'raw_path', got.append, OUTPUT_QOS)
    h.client.set_obstacles([(3.0, 0.0, 0.5)])
    h.spin_until(lambda: len(h.node.obstacles()) == 1, 'the obstacle')
    q = (0.0, 0.0, math.sin(0.3), math.cos(0.3))
    stamp = h.send_goal(6.0, 0.0, q=q)
    h.spin_until(lambda: any(m.header.stamp == stamp for m in got), 'the raw path')
    msg = next(m for m in got if m.header.stamp == stamp)
    answer = h.client.wait_for_answer(stamp_key(stamp), h.DEADLINE)
    assert answer.success and len(msg.poses) == len(answer.raw) > 2
    final = unit_quaternion(Quaternion(x=q[0], y=q[1], z=q[2], w=q[3]))
    assert_same_path(msg, path_to_msg(answer.raw, Header(stamp=stamp, frame_id='map'), final))
