"""
The map publisher's node in process: the map it latches, its parameters, its refusals.

:class:`~apf_dwa_planner.ros.map_publisher.MapPublisherNode` with the executable's loader
(:func:`apf_dwa_planner.tools.map_io.load_map`) in an isolated context; a probe subscribes
as the planner does (:data:`~apf_dwa_planner.ros.qos.MAP_QOS`) after the map was published,
so it gets the map only because the publisher latches it. The executable as a process, with
the planner, is tested in ``test/process/test_map_publisher_process.py``.
"""

import time
import uuid

from apf_dwa_planner.ros.map_conversions import map_values
from apf_dwa_planner.ros.map_publisher import MapPublisherError
from apf_dwa_planner.ros.map_publisher import MapPublisherNode
from apf_dwa_planner.ros.qos import MAP_QOS
from apf_dwa_planner.tools import maps
from apf_dwa_planner.tools.map_io import load_map
from apf_dwa_planner.tools.map_save import save_map
from nav_msgs.msg import OccupancyGrid
import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy
from rclpy.qos import ReliabilityPolicy

DEADLINE = 15.0  # s, for the latched map to reach the probe (milliseconds normally)


@pytest.fixture
def ros(ros_domain_id):
    """Give an isolated context and a fresh namespace; destroy the nodes made in it after."""
    context = Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    made = []

    class Ros:
        namespace = '/mp' + uuid.uuid4().hex[:10]

        def publisher(self, option=None, **parameters):
            """Make a map publisher: ``option`` is what ``--map`` gave, then parameters."""
            node = MapPublisherNode(
                load_map, option, context=context, namespace=self.namespace,
                parameter_overrides=[Parameter(k, value=v) for k, v in parameters.items()])
            made.append(node)
            return node

        def receive(self, topic='map'):
            """Subscribe as the planner does and wait for the first map; return it."""
            probe = rclpy.create_node('probe', context=context, namespace=self.namespace)
            made.append(probe)
            got = []
            probe.create_subscription(OccupancyGrid, topic, got.append, MAP_QOS)
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(probe)
            deadline = time.monotonic() + DEADLINE
            while not got and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.05)
            executor.shutdown()
            assert got, f'no map on {topic} within {DEADLINE} s'
            return got[0]

    yield Ros()
    for node in made:
        node.destroy_node()
    rclpy.shutdown(context=context)


def test_the_example_office_is_latched_as_map_server_latches_it(ros):
    node = ros.publisher(yaml_filename='example')
    qos = node.publisher.qos_profile
    assert (qos.reliability, qos.durability, qos.depth) == (
        ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL, 1)
    assert node.publisher.topic_name == ros.namespace + '/map'
    msg = ros.receive()
    office = load_map('example')
    assert msg.header.frame_id == 'map'
    assert (msg.info.width, msg.info.height) == (640, 440)
    # The planner's own reading of the message gives the file's cells back.
    values = map_values(msg)
    np.testing.assert_array_equal(values.values, office.values)
    assert values.resolution == pytest.approx(0.05)
    assert values.origin == pytest.approx((-1.0, -1.0, 0.0))
    assert msg.header.stamp == msg.info.map_load_time
    assert msg.header.stamp.sec > 0  # the node clock's time of loading


def test_own_map_in_another_frame_on_another_topic(ros, tmp_path):
    room = maps.room_with_door()
    path = tmp_path / 'room.yaml'
    save_map(path, room.values, resolution=room.resolution, origin=room.origin)
    ros.publisher(yaml_filename=str(path), frame_id='odom', topic_name='grid')
    msg = ros.receive('grid')
    assert msg.header.frame_id == 'odom'
    np.testing.assert_array_equal(map_values(msg).values, load_map(path).values)


def test_the_map_given_twice_the_same_is_fine(ros):
    node = ros.publisher('example', yaml_filename='example')
    assert node.message.info.width == 640


@pytest.mark.parametrize('given, parameters, words', [
    (None, {}, ['no map given', '--map', 'yaml_filename']),
    ('example', {'yaml_filename': 'other.yaml'}, ['two maps', 'other.yaml']),
    ('example', {'frame_id': ''}, ['frame_id']),
    ('example', {'topic_name': ''}, ['topic_name']),
    ('example', {'frame_id': 5}, ['frame_id', 'string']),
    ('missing.yaml', {}, ['missing.yaml']),
])
def test_no_map_is_published_without_a_good_file_and_settings(ros, given, parameters, words):
    with pytest.raises(MapPublisherError) as error:
        ros.publisher(given, **parameters)
    message = str(error.value)
    assert '\n' not in message
    for word in words:
        assert word in message, message


def test_a_bad_yaml_names_the_file(ros, tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text('image: bad.pgm\nresolution: 0.05\n')
    with pytest.raises(MapPublisherError, match='bad.yaml.*missing key'):
        ros.publisher(str(path))
