"""
The launch file's own logic, run here against recording stand-ins of the launch API.

``launch`` and ``launch_ros`` are not on PyPI, so ``launch/planner.launch.py`` is executed
with stand-ins that only record what they are given (:class:`Recorded`): this runs every line
of the file, its helper functions on tables, and ``_launch_setup`` on argument values, and
checks what it hands to ``launch_ros``'s ``Node`` (package, executable, namespace, params
file, remappings). It does not check the launch API itself. The rewritten params file is
checked against a real :class:`~apf_dwa_planner.ros.node.PlannerNode` in that namespace.
"""

import os
from pathlib import Path
import sys
import types

from apf_dwa_planner.ros.node import PlannerNode
import pytest
import rclpy
from rclpy.context import Context
from ros_harness import PARAMS_FILE
from ros_harness import REPO
import yaml

LAUNCH_FILE = REPO / 'launch' / 'planner.launch.py'


class Recorded:
    """A stand-in for a class of the launch API: keeps its arguments."""

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs

    def __eq__(self, other):
        return (type(self) is type(other) and self.args == other.args
                and self.kwargs == other.kwargs)

    def __repr__(self):
        return f'{type(self).__name__}{self.args}{self.kwargs}'


class LaunchConfiguration(Recorded):
    """A stand-in for ``launch.substitutions.LaunchConfiguration``."""

    def perform(self, context):
        """Return the argument's value in ``context`` (a dict here)."""
        return context[self.args[0]]


SHARE = Path('/opt/ws/install/apf_dwa_planner/share')
STAND_INS = {
    'ament_index_python.packages': {
        'get_package_share_directory': lambda package: str(SHARE / package)},
    'launch': {'LaunchDescription': type('LaunchDescription', (Recorded,), {})},
    'launch.actions': {'DeclareLaunchArgument': type('DeclareLaunchArgument', (Recorded,), {}),
                       'OpaqueFunction': type('OpaqueFunction', (Recorded,), {})},
    'launch.conditions': {'IfCondition': type('IfCondition', (Recorded,), {})},
    'launch.substitutions': {'LaunchConfiguration': LaunchConfiguration},
    'launch_ros.actions': {'Node': type('Node', (Recorded,), {})},
    'launch_ros.parameter_descriptions': {
        'ParameterValue': type('ParameterValue', (Recorded,), {})},
}


@pytest.fixture
def launch(monkeypatch):
    """Execute the launch file with the stand-ins; return its module namespace."""
    namespace = {'__name__': 'planner_launch', '__file__': str(LAUNCH_FILE)}
    # The stand-ins are in sys.modules only while the file's imports run.
    with monkeypatch.context() as patch:
        modules = {}
        for name, members in STAND_INS.items():
            parts = name.split('.')
            for depth in range(1, len(parts) + 1):
                module = '.'.join(parts[:depth])
                if module not in modules:
                    modules[module] = types.ModuleType(module)
                    patch.setitem(sys.modules, module, modules[module])
            for member, value in members.items():
                setattr(modules[name], member, value)
        source = LAUNCH_FILE.read_text(encoding='utf-8')
        exec(compile(source, str(LAUNCH_FILE), 'exec'), namespace)
    return types.SimpleNamespace(**namespace)


def run_setup(launch, **values):
    """Run ``_launch_setup`` on the declared defaults changed by ``values``; return the nodes."""
    description = launch.generate_launch_description()
    actions = description.args[0]
    context = {a.args[0]: a.kwargs['default_value'] for a in actions[:-1]}
    context.update(values)
    planner, rviz = actions[-1].kwargs['function'](context)
    return planner.kwargs, rviz.kwargs


def test_the_declared_arguments_default_to_the_installed_files(launch):
    actions = launch.generate_launch_description().args[0]
    defaults = {a.args[0]: a.kwargs['default_value'] for a in actions[:-1]}
    assert defaults['params_file'] == str(SHARE / 'apf_dwa_planner' / 'config' / 'planner.yaml')
    assert defaults['rviz_config'] == str(SHARE / 'apf_dwa_planner' / 'rviz' / 'planner.rviz')
    assert defaults['namespace'] == '' and defaults['rviz'] == 'false'
    assert all(a.kwargs['description'] for a in actions[:-1])
    assert type(actions[-1]).__name__ == 'OpaqueFunction'


def test_the_planner_and_rviz_as_launched_by_default(launch):
    planner, rviz = run_setup(launch, params_file=str(PARAMS_FILE))
    assert (planner['package'], planner['executable']) == ('apf_dwa_planner', 'planner')
    assert planner['namespace'] == '' and planner['remappings'] == []
    assert planner['parameters'][0] == str(PARAMS_FILE)
    sim_time = planner['parameters'][1]['use_sim_time']
    assert sim_time.args == (LaunchConfiguration('use_sim_time'),)
    assert sim_time.kwargs == {'value_type': bool}
    assert planner['ros_arguments'] == ['--log-level', LaunchConfiguration('log_level')]
    assert (rviz['package'], rviz['executable']) == ('rviz2', 'rviz2')
    assert rviz['arguments'] == ['-d', LaunchConfiguration('rviz_config')]
    assert rviz['condition'].args == (LaunchConfiguration('rviz'),)
    assert rviz['remappings'] == []


def test_a_namespaced_planner_beside_nav2(launch):
    planner, rviz = run_setup(launch, params_file=str(PARAMS_FILE), namespace='/robot1/',
                              goal_topic='apf_goal_pose', pose_topic='/amcl_pose')
    rewritten = Path(planner['parameters'][0])
    try:
        assert rewritten != PARAMS_FILE
        assert list(yaml.safe_load(rewritten.read_text())) == ['/robot1/apf_dwa_planner']
    finally:
        os.unlink(rewritten)
    assert planner['namespace'] == 'robot1'
    assert planner['remappings'] == [('goal_pose', 'apf_goal_pose'), ('pose', '/amcl_pose')]
    remaps = dict(rviz['remappings'])
    assert remaps['/goal_pose'] == '/robot1/apf_goal_pose'
    assert remaps['/raw_path'] == '/robot1/raw_path'
    assert '/pose' not in remaps  # RViz shows no pose


@pytest.mark.parametrize('namespace, name, expected', [
    ('', 'map', '/map'),
    ('robot1', 'map', '/robot1/map'),
    ('/robot1/', 'global_costmap/costmap', '/robot1/global_costmap/costmap'),
    ('/a/b', 'goal_pose', '/a/b/goal_pose'),
    ('robot1', '/amcl_pose', '/amcl_pose'),
])
def test_launch_full_name(launch, namespace, name, expected):
    assert launch.full_name(namespace, name) == expected


def test_launch_remappings_follow_the_arguments(launch):
    same = {name: name for name in launch.REMAPPED}
    assert launch.planner_remappings(same) == []
    assert launch.rviz_remappings('', same) == []
    beside_nav2 = dict(same, goal_pose='apf_goal_pose', pose='amcl_pose',
                       map='global_costmap/costmap')
    assert launch.planner_remappings(beside_nav2) == [
        ('map', 'global_costmap/costmap'), ('goal_pose', 'apf_goal_pose'),
        ('pose', 'amcl_pose')]
    assert launch.rviz_remappings('', beside_nav2) == [
        ('/map', '/global_costmap/costmap'), ('/goal_pose', '/apf_goal_pose')]
    remaps = dict(launch.rviz_remappings('robot1', dict(same, initialpose='/initialpose')))
    assert remaps == {'/map': '/robot1/map', '/goal_pose': '/robot1/goal_pose',
                      '/raw_path': '/robot1/raw_path',
                      '/optimized_path': '/robot1/optimized_path',
                      '/obstacles': '/robot1/obstacles',
                      '/planning_markers': '/robot1/planning_markers'}


def test_launch_namespaced_parameters_reach_a_node_in_that_namespace(launch, tmp_path):
    """
    Rewritten, the params file sets the planner's parameters in a namespace.

    As installed it does not: rcl matches its ``apf_dwa_planner`` section in the root only.
    """
    document = yaml.safe_load(PARAMS_FILE.read_text())
    document['apf_dwa_planner']['ros__parameters']['k_att'] = 7.5
    document['/robot1/apf_dwa_planner'] = {'ros__parameters': {'k_rep': 12.5}}
    document['/**'] = {'ros__parameters': {'use_sim_time': False}}
    original = tmp_path / 'planner.yaml'
    original.write_text(yaml.safe_dump(document))
    rewritten = tmp_path / 'namespaced.yaml'
    rewritten.write_text(yaml.safe_dump(launch.namespaced_parameters(document, 'robot1')))
    assert launch.namespaced_parameters(document, '') == document

    def values(params_file):
        context = Context()
        rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
        node = PlannerNode(context=context, namespace='/robot1',
                           cli_args=['--ros-args', '--params-file', str(params_file)])
        try:
            return node.get_parameter('k_att').value, node.get_parameter('k_rep').value
        finally:
            node.destroy_node()
            rclpy.shutdown(context=context)

    assert values(rewritten) == (7.5, 12.5)
    assert values(original) == (5.0, 12.5)  # k_att stays at its default
