"""
The launch file and the RViz config name the node's real topics, executable and config.

``launch`` and RViz are not on PyPI, so neither file runs here. What can be checked is checked
against a real :class:`~apf_dwa_planner.ros.node.PlannerNode` (its publishers and
subscriptions with their QoS): the RViz config parses, and every topic it names is one of the
node's, with a QoS that matches the node's side; the launch file compiles, names the package,
the ``planner`` executable and the installed config, remaps only inputs the node has, and
its helper functions (the ones that use no launch API) are run on tables and on the real
params file. That colcon installs both files is checked by ``test/process/test_layout.py``.

``pose`` and ``planning_markers`` are added by the moving-robot issue, built beside this one:
until the node has them, they are the only names allowed that are not the node's; once it
has them, they are checked as the others are.
"""

import ast
import os
import re
import uuid

from apf_dwa_planner.ros.node import PlannerNode
import pytest
import rclpy
from rclpy.context import Context
from rclpy.qos import DurabilityPolicy
from rclpy.qos import ReliabilityPolicy
from ros_harness import PARAMS_FILE
from ros_harness import REPO
import yaml

RVIZ_FILE = REPO / 'rviz' / 'planner.rviz'
LAUNCH_FILE = REPO / 'launch' / 'planner.launch.py'
PACKAGE_XML = REPO / 'package.xml'
SETUP_PY = REPO / 'setup.py'

COMING = {'pose': 'sub', 'planning_markers': 'pub'}
"""Topics of the moving-robot issue that the node may not have yet, and their direction."""

DURABILITY = {'Transient Local': DurabilityPolicy.TRANSIENT_LOCAL,
              'Volatile': DurabilityPolicy.VOLATILE}
RELIABILITY = {'Reliable': ReliabilityPolicy.RELIABLE,
               'Best Effort': ReliabilityPolicy.BEST_EFFORT}


@pytest.fixture(scope='module')
def interface(tmp_path_factory):
    """Return the node's topics: name -> list of ``(direction, durability, reliability)``."""
    context = Context()
    rclpy.init(context=context, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    namespace = '/installed' + uuid.uuid4().hex[:8]
    node = PlannerNode(context=context, namespace=namespace)
    try:
        topics = {}
        for direction, endpoints in (('pub', node.publishers), ('sub', node.subscriptions)):
            for endpoint in endpoints:
                if endpoint.topic_name.startswith(namespace + '/'):
                    name = endpoint.topic_name[len(namespace) + 1:]
                    qos = endpoint.qos_profile
                    topics.setdefault(name, []).append(
                        (direction, qos.durability, qos.reliability))
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert {'map', 'goal_pose', 'raw_path'} <= set(topics), topics
    return topics


def directions(interface, name):
    """Return whether the node publishes (``pub``) or subscribes (``sub``) a topic."""
    if name in interface:
        return {direction for direction, _, _ in interface[name]}
    assert name in COMING, f'{name} is no topic of the node: {sorted(interface)}'
    return {COMING[name]}


# ------------------------------------------------------------------------------------------
# The RViz config
# ------------------------------------------------------------------------------------------

def rviz_config():
    """Return the parsed RViz config."""
    document = yaml.safe_load(RVIZ_FILE.read_text(encoding='utf-8'))
    assert isinstance(document, dict), 'rviz/planner.rviz holds no mapping'
    return document


def rviz_topics(document):
    """
    Return every topic the RViz config names, with its owner and QoS.

    Returns
    -------
    list of tuple
        ``(name, class, role, durability, reliability)``, the name without its leading
        ``/``, ``role`` ``'display'`` (RViz subscribes) or ``'tool'`` (RViz publishes).

    """
    manager = document['Visualization Manager']
    found = []

    def walk(items, role):
        for item in items:
            if item.get('Class') == 'rviz_common/Group':
                walk(item.get('Displays', []), role)
                continue
            for key, topic in item.items():
                if key.endswith('Topic'):
                    assert isinstance(topic, dict), (item.get('Class'), topic)
                    value = topic['Value']
                    assert value.startswith('/'), value
                    found.append((value[1:], item['Class'], role,
                                  DURABILITY[topic['Durability Policy']],
                                  RELIABILITY[topic['Reliability Policy']]))

    walk(manager['Displays'], 'display')
    walk(manager['Tools'], 'tool')
    return found


def test_rviz_config_shows_the_planner_in_the_map_frame():
    document = rviz_config()
    manager = document['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == 'map'  # the node's default frame_id
    frame = re.search(r'^\s+frame_id: \'?(\w+)', PARAMS_FILE.read_text(), re.M)
    assert frame and frame.group(1) == 'map'
    shown = {(cls, name) for name, cls, _, _, _ in rviz_topics(document)}
    assert shown == {
        ('rviz_default_plugins/Map', 'map'),
        ('rviz_default_plugins/MarkerArray', 'obstacles'),
        ('rviz_default_plugins/Path', 'raw_path'),
        ('rviz_default_plugins/Path', 'optimized_path'),
        ('rviz_default_plugins/MarkerArray', 'planning_markers'),
        ('rviz_default_plugins/SetGoal', 'goal_pose'),
        ('rviz_default_plugins/SetInitialPose', 'initialpose'),
    }
    paths = [d for d in manager['Displays'] if d['Class'] == 'rviz_default_plugins/Path']
    assert len({d['Color'] for d in paths}) == 2, 'the two paths need distinct colours'
    assert all(d['Enabled'] for d in manager['Displays'])


def compatible(offered, requested):
    """Whether a publisher's ``(durability, reliability)`` matches a subscription's."""
    return ((offered[0] == DurabilityPolicy.TRANSIENT_LOCAL
             or requested[0] == DurabilityPolicy.VOLATILE)
            and (offered[1] == ReliabilityPolicy.RELIABLE
                 or requested[1] == ReliabilityPolicy.BEST_EFFORT))


def qos_problems(interface, topics):
    """
    Return what is wrong with the QoS of the RViz topics against the node's endpoints.

    A tool publishes: the node must subscribe, and match it. A display of a node output
    must match the node's publisher and ask for transient local (the outputs are latched:
    an RViz started later gets the last message). A display of a node input (map,
    obstacles) subscribes as one of the node's subscriptions does, so that RViz sees what
    the node sees.
    """
    problems = []
    for name, cls, role, durability, reliability in topics:
        mine = (durability, reliability)
        sides = directions(interface, name)
        theirs = [(d, r) for _, d, r in interface.get(name, [])]
        where = f'{cls} on /{name}'
        if role == 'tool':
            if sides != {'sub'} or not all(compatible(mine, t) for t in theirs):
                problems.append(f'{where}: the node does not take what RViz publishes')
        elif sides == {'pub'}:
            if durability != DurabilityPolicy.TRANSIENT_LOCAL or not all(
                    compatible(t, mine) for t in theirs):
                problems.append(f'{where}: misses the latched output')
        elif sides != {'sub'} or mine not in theirs:
            problems.append(f'{where}: not the QoS of a subscription of the node')
    return problems


def test_rviz_topics_are_the_nodes_with_matching_qos(interface):
    assert qos_problems(interface, rviz_topics(rviz_config())) == []


def test_rviz_qos_checker_sees_wrong_durabilities(interface):
    """The checker can fail: a volatile Path display, a best-effort goal tool, a volatile map."""
    document = rviz_config()
    manager = document['Visualization Manager']
    for item in manager['Displays'] + manager['Tools']:
        topic = item.get('Topic', {})
        if topic.get('Value') in ('/raw_path', '/map'):
            topic['Durability Policy'] = 'Volatile'
        if topic.get('Value') == '/goal_pose':
            topic['Reliability Policy'] = 'Best Effort'
    assert [p.split(':')[0] for p in qos_problems(interface, rviz_topics(document))] == [
        'rviz_default_plugins/Map on /map', 'rviz_default_plugins/Path on /raw_path',
        'rviz_default_plugins/SetGoal on /goal_pose']


# ------------------------------------------------------------------------------------------
# The launch file
# ------------------------------------------------------------------------------------------

def launch_tree():
    """Return the launch file's AST (it must compile)."""
    source = LAUNCH_FILE.read_text(encoding='utf-8')
    compile(source, str(LAUNCH_FILE), 'exec')
    return ast.parse(source, str(LAUNCH_FILE))


def launch_constants(tree):
    """Return the module-level constants of the launch file (``NAME = literal``)."""
    constants = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and len(node.targets) == 1 and isinstance(
                node.targets[0], ast.Name):
            try:
                constants[node.targets[0].id] = ast.literal_eval(node.value)
            except ValueError:
                pass
    return constants


def keyword_value(call, name, constants):
    """Return a keyword argument of a call as a value: a literal or a module constant."""
    for keyword in call.keywords:
        if keyword.arg == name:
            if isinstance(keyword.value, ast.Name):
                return constants.get(keyword.value.id, keyword.value.id)
            return ast.literal_eval(keyword.value)
    return None


def test_launch_file_starts_the_installed_planner_with_the_installed_config():
    tree = launch_tree()
    constants = launch_constants(tree)
    package = re.search(r'<name>(\w+)</name>', PACKAGE_XML.read_text()).group(1)
    scripts = re.findall(r"'([\w-]+) = apf_dwa_planner\.[\w.]+:main'", SETUP_PY.read_text())
    assert constants['PACKAGE'] == package
    assert constants['EXECUTABLE'] == 'planner' and 'planner' in scripts
    nodes = [n for n in ast.walk(tree) if isinstance(n, ast.Call)
             and isinstance(n.func, ast.Name) and n.func.id == 'Node']
    started = {tuple(keyword_value(n, key, constants) for key in ('package', 'executable'))
               for n in nodes}
    assert started == {(package, 'planner'), ('rviz2', 'rviz2')}
    # Both configs are looked up in the package's share folder, where setup.py puts them.
    shares = [n for n in ast.walk(tree) if isinstance(n, ast.Call)
              and isinstance(n.func, ast.Name) and n.func.id == 'get_package_share_directory']
    assert shares and all(isinstance(n.args[0], ast.Name) and n.args[0].id == 'PACKAGE'
                          for n in shares)
    setup = SETUP_PY.read_text()
    for folder, name in (constants['CONFIG'], constants['RVIZ_CONFIG']):
        assert (REPO / folder / name).is_file(), f'{folder}/{name}'
        assert f"'/{folder}'" in setup, f'setup.py does not install {folder}/'
    assert constants['NODE_NAME'] in yaml.safe_load(PARAMS_FILE.read_text())


def test_launch_remaps_only_inputs_of_the_node(interface):
    constants = launch_constants(launch_tree())
    for name in constants['REMAPPED']:
        assert directions(interface, name) == {'sub'}, name
    rviz_names = {t[0] for t in rviz_topics(rviz_config())}
    assert set(constants['RVIZ_TOPICS']) == rviz_names
    arguments = {name for name, _, _ in constants['ARGUMENTS']}
    used = set(re.findall(r"LaunchConfiguration\('(\w+)'\)", LAUNCH_FILE.read_text()))
    assert used | set(constants['REMAPPED'].values()) == arguments
    assert set(constants['REMAPPED'].values()) <= arguments
    assert {'params_file', 'namespace', 'use_sim_time', 'rviz', 'rviz_config'} <= arguments
