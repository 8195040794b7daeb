"""
Statuses as bytes: :func:`~apf_dwa_planner.ros.wire.status_bytes` and ``status_fields``.

The node publishes ``planning_status`` as CDR bytes written with :mod:`struct`, and the client
reads them back the same way. Here the bytes are deserialized by the middleware and compared
with the message object built plainly; the reader is compared with rclpy's serializer's
bytes, also of arrays the node never publishes (no status, two statuses). Over ROS, a
subscriber of message objects receives the status the client read from the bytes.
"""

import random

from apf_dwa_planner.ros.qos import OUTPUT_QOS
from apf_dwa_planner.ros.status import status_array
from apf_dwa_planner.ros.status import status_record
from apf_dwa_planner.ros.status import status_values
from apf_dwa_planner.ros.wire import status_bytes
from apf_dwa_planner.ros.wire import status_fields
from apf_dwa_planner.ros.wire import status_fields_of
from apf_dwa_planner.ros.wire import status_message
from apf_dwa_planner.ros.wire import StatusFields
from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from hypothesis import given
from hypothesis import settings
from hypothesis import strategies as st
import pytest
from rclpy.serialization import deserialize_message
from rclpy.serialization import serialize_message
from ros_harness import harness_factory
from ros_harness import NodeHarness
from std_msgs.msg import Header

TEXT = st.text(st.characters(blacklist_characters='\x00', blacklist_categories=('Cs',)),
               max_size=9)
"""Strings of every length modulo 4 (the padding), UTF-8 of 1 to 4 bytes a character."""

FIELDS = st.builds(
    StatusFields, st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1)),
    TEXT, st.integers(0, 3), TEXT, TEXT, TEXT,
    st.lists(st.tuples(TEXT, TEXT), max_size=6).map(tuple))


@settings(max_examples=300, deadline=None)
@given(FIELDS)
def test_status_bytes_deserialize_to_the_plain_message_and_read_back(fields):
    data = status_bytes(fields)
    assert deserialize_message(data, DiagnosticArray) == status_message(fields)
    assert status_fields(data) == fields


@settings(max_examples=100, deadline=None)
@given(FIELDS)
def test_status_fields_reads_what_rclpy_serializes(fields):
    assert status_fields(serialize_message(status_message(fields))) == fields


def test_the_node_s_status_record_is_the_plain_array():
    head = Header(frame_id='map')
    head.stamp.sec, head.stamp.nanosec = 12, 34
    values = [('raw_length', '1.0000'), ('trigger', 'goal')]
    for ok, code in ((True, 'SUCCESS'), (False, 'TIMEOUT')):
        record = status_record(head, ok, code, 'a message', values)
        plain = status_array(head, ok, code, 'a message', values)
        assert status_message(record) == plain
        assert deserialize_message(status_bytes(record), DiagnosticArray) == plain
        assert record.level == (0 if ok else 2)
        assert status_values(plain) == {'result': code, **dict(values)}


def test_arrays_the_node_never_sends_are_read_through_rclpy():
    empty = DiagnosticArray(header=Header(frame_id='odom'))
    assert status_fields(serialize_message(empty)) == StatusFields(
        (0, 0), 'odom', 0, '', '', '', ())
    two = DiagnosticArray(header=Header(frame_id='m'), status=[
        DiagnosticStatus(level=b'\x01', name='first', message='one'),
        DiagnosticStatus(level=b'\x02', name='second', message='two')])
    got = status_fields(serialize_message(two))
    assert got == status_fields_of(two) and got.name == 'first' and got.level == 1
    with pytest.raises(Exception):
        status_fields(b'\x00\x01\x00\x00\x05')        # not a status at all: rclpy refuses


@pytest.fixture
def make():
    """Planner node + client harnesses in isolated contexts, closed after the test."""
    yield from harness_factory(lambda **overrides: NodeHarness(
        random.randint(161, 200), overrides))


def test_a_subscriber_of_message_objects_receives_the_status_the_client_read(make):
    h = make()
    assert h.node._out.as_bytes                     # the node publishes bytes
    plain = []
    h.probe.create_subscription(DiagnosticArray, 'planning_status', plain.append, OUTPUT_QOS)
    stamp = h.send_goal(2.0, 1.0)
    status = h.wait_status(stamp)
    h.spin_until(lambda: any(m.header.stamp == stamp for m in plain), 'the plain status')
    mine = next(m for m in plain if m.header.stamp == stamp)
    assert mine == status
    answer = h.client.answer((stamp.sec, stamp.nanosec))
    assert answer is not None and answer.values == status_values(mine)
    assert answer.message == mine.status[0].message and answer.level == 0
