"""
Start the ``apf_dwa_planner`` node (and, with ``rviz:=true``, RViz) for a robot.

::

    ros2 launch apf_dwa_planner planner.launch.py
    ros2 launch apf_dwa_planner planner.launch.py rviz:=true
    ros2 launch apf_dwa_planner planner.launch.py goal_topic:=apf_goal_pose pose_topic:=amcl_pose

``ros2 launch apf_dwa_planner planner.launch.py --show-args`` lists the arguments. The node
runs the package's ``planner`` executable with the installed ``config/planner.yaml`` (or
``params_file``). Its inputs ``map``, ``goal_pose``, ``initialpose`` and ``pose`` can be
remapped: beside Nav2, whose navigator also subscribes ``goal_pose`` and whose AMCL resets on
``initialpose``, give the planner topics of its own and take the robot's pose from AMCL's
``amcl_pose`` (or slam_toolbox's ``pose``). In a ``namespace`` the params file is rewritten so
that its ``apf_dwa_planner`` section reaches the node there (rcl matches sections by the
node's full name). RViz gets the package's ``rviz/planner.rviz`` (or ``rviz_config``), whose
absolute topics are remapped to the planner's, so that its displays and its *2D Goal Pose*
and *2D Pose Estimate* tools talk to this planner. The helper functions (all but
``_launch_setup`` and :func:`generate_launch_description`) use no launch API: the tests run
them.
"""

import os
import tempfile

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.actions import OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
import yaml

PACKAGE = 'apf_dwa_planner'
EXECUTABLE = 'planner'
NODE_NAME = 'apf_dwa_planner'
CONFIG = ('config', 'planner.yaml')
RVIZ_CONFIG = ('rviz', 'planner.rviz')

REMAPPED = {
    'map': 'map_topic',
    'goal_pose': 'goal_topic',
    'initialpose': 'initialpose_topic',
    'pose': 'pose_topic',
}
"""The planner's remappable inputs and the launch argument that names each one's topic."""

RVIZ_TOPICS = ('map', 'goal_pose', 'initialpose', 'raw_path', 'optimized_path', 'obstacles',
               'planning_markers')
"""The planner's topics that the RViz config names, each as ``/<name>``."""

ARGUMENTS = (
    ('params_file', None, 'Parameters of the planner node (ROS 2 YAML); by default the '
     "package's config/planner.yaml"),
    ('namespace', '', 'Namespace of the planner (and of its topics)'),
    ('use_sim_time', 'false', 'Use the /clock topic (a simulator) as time'),
    ('map_topic', 'map', 'The map (nav_msgs/OccupancyGrid, transient local): map, or a '
     'costmap such as global_costmap/costmap'),
    ('goal_topic', 'goal_pose', 'Goals (geometry_msgs/PoseStamped); beside Nav2, a topic of '
     'its own such as apf_goal_pose'),
    ('initialpose_topic', 'initialpose', 'Starts (PoseWithCovarianceStamped); beside AMCL, a '
     'topic of its own such as apf_initialpose'),
    ('pose_topic', 'pose', "The robot's pose (PoseWithCovarianceStamped): amcl_pose for AMCL, "
     'pose for slam_toolbox'),
    ('log_level', 'info', 'Log level of the planner'),
    ('rviz', 'false', 'Start RViz with rviz_config'),
    ('rviz_config', None, "RViz configuration; by default the package's rviz/planner.rviz"),
)
"""Name, default (``None``: a file of the installed package) and description of each argument."""


def full_name(namespace, name):
    """Return the full name a relative or absolute topic name has in ``namespace``."""
    if name.startswith('/'):
        return name
    return '/'.join(['', *filter(None, namespace.split('/')), name])


def namespaced_parameters(document, namespace):
    """
    Return a params file's content with its planner sections keyed for ``namespace``.

    The sections ``apf_dwa_planner`` and ``/apf_dwa_planner`` apply to a node of that name
    in the root namespace only; here they are merged under ``/<namespace>/apf_dwa_planner``
    (a section already keyed so wins). Other sections (``/**``, other nodes) stay.
    """
    if not namespace.strip('/'):
        return dict(document)
    key = full_name(namespace, NODE_NAME)
    merged = {}
    rest = {}
    for name, section in document.items():
        if name in (NODE_NAME, '/' + NODE_NAME):
            merged.update(section.get('ros__parameters', {}))
        elif name != key:
            rest[name] = section
    merged.update(document.get(key, {}).get('ros__parameters', {}))
    return {**rest, key: {'ros__parameters': merged}}


def planner_remappings(topics):
    """Return the planner's remappings: ``(input, topic)`` for every input renamed."""
    return [(name, topic) for name, topic in topics.items() if topic != name]


def rviz_remappings(namespace, topics):
    """
    Return RViz's remappings: each ``/<name>`` of the config to the planner's full topic.

    Parameters
    ----------
    namespace : str
        The planner's namespace.
    topics : dict of str to str
        The topic of each remapped input (:data:`REMAPPED`'s keys); the other topics of
        :data:`RVIZ_TOPICS` keep their names.

    Returns
    -------
    list of (str, str)
        ``('/goal_pose', '/robot1/apf_goal_pose')``, ...; none for a topic that is already
        the same.

    """
    pairs = []
    for name in RVIZ_TOPICS:
        target = full_name(namespace, topics.get(name, name))
        if target != '/' + name:
            pairs.append(('/' + name, target))
    return pairs


def _launch_setup(context):
    """Build the planner and RViz actions from the launch arguments' values."""
    namespace = '/'.join(filter(None, LaunchConfiguration('namespace').perform(context)
                                .split('/')))
    params_file = LaunchConfiguration('params_file').perform(context)
    topics = {name: LaunchConfiguration(arg).perform(context)
              for name, arg in REMAPPED.items()}
    if namespace:
        with open(params_file, encoding='utf-8') as stream:
            document = yaml.safe_load(stream) or {}
        with tempfile.NamedTemporaryFile('w', prefix='apf_dwa_planner_', suffix='.yaml',
                                         delete=False) as stream:
            yaml.safe_dump(namespaced_parameters(document, namespace), stream)
        params_file = stream.name
    use_sim_time = ParameterValue(LaunchConfiguration('use_sim_time'), value_type=bool)
    planner = Node(
        package=PACKAGE, executable=EXECUTABLE, namespace=namespace, output='screen',
        parameters=[params_file, {'use_sim_time': use_sim_time}],
        remappings=planner_remappings(topics),
        ros_arguments=['--log-level', LaunchConfiguration('log_level')])
    rviz = Node(
        package='rviz2', executable='rviz2', output='screen',
        arguments=['-d', LaunchConfiguration('rviz_config')],
        parameters=[{'use_sim_time': use_sim_time}],
        remappings=rviz_remappings(namespace, topics),
        condition=IfCondition(LaunchConfiguration('rviz')))
    return [planner, rviz]


def generate_launch_description():
    """Declare the arguments; start the planner, and RViz when ``rviz`` is true."""
    share = get_package_share_directory(PACKAGE)
    installed = {'params_file': os.path.join(share, *CONFIG),
                 'rviz_config': os.path.join(share, *RVIZ_CONFIG)}
    arguments = [
        DeclareLaunchArgument(name, default_value=installed[name] if default is None
                              else default, description=description)
        for name, default, description in ARGUMENTS]
    return LaunchDescription([*arguments, OpaqueFunction(function=_launch_setup)])
