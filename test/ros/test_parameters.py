"""
The parameter schema and its owner on the node: declarations, widening, validation, rejection.

Declared descriptors == schema, :class:`PlannerConfig` defaults == schema defaults, every
descriptor valid under ROS's own range check; every row of the one rejection table
:data:`ros_tables.PARAMETER_REJECTIONS` refused with its reason and nothing changed; every
case of :data:`ros_tables.START_UP_REJECTIONS` refused at start-up, in process (the same
cases run through the executable in ``test/process/test_robustness_process.py``).
"""

import dataclasses
from pathlib import Path
import uuid

from apf_dwa_planner.core import CORE_PARAMETERS
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.ros.node import PlannerNode
from apf_dwa_planner.ros.parameters import ALL_PARAMETERS
from apf_dwa_planner.ros.parameters import build_settings
from apf_dwa_planner.ros.parameters import coerce
from apf_dwa_planner.ros.parameters import CORE_NAMES
from apf_dwa_planner.ros.parameters import default_values
from apf_dwa_planner.ros.parameters import descriptor
from apf_dwa_planner.ros.parameters import NODE_PARAMETERS
from apf_dwa_planner.ros.parameters import ParameterError
from apf_dwa_planner.ros.parameters import SPECS
from apf_dwa_planner.ros.parameters import to_parameter
from apf_dwa_planner.ros.parameters import value_problem
from apf_dwa_planner.ros.startup import init_error_line
import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.context import Context
from rclpy.exceptions import ParameterNotDeclaredException
from rclpy.parameter import Parameter
from ros_tables import PARAMETER_REJECTIONS
from ros_tables import parameter_value
from ros_tables import rejection_id
from ros_tables import start_up_args
from ros_tables import START_UP_REJECTIONS
import yaml

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def node(ros_domain_id):
    """Give a planner node with default parameters in its own context."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    planner = PlannerNode(context=ctx, namespace=f'/t{uuid.uuid4().hex[:12]}')
    try:
        yield planner
    finally:
        planner.destroy_node()
        rclpy.shutdown(context=ctx)


def test_schema_is_core_rows_then_node_rows():
    assert ALL_PARAMETERS == tuple(CORE_PARAMETERS) + NODE_PARAMETERS
    names = [spec.name for spec in ALL_PARAMETERS]
    assert len(names) == len(set(names))
    assert [s.name for s in NODE_PARAMETERS] == [
        'frame_id', 'start', 'static_obstacles', 'method', 'replan_on_obstacle_change',
        'occupied_threshold', 'unknown_is_obstacle', 'pose_timeout', 'replan_period',
        'replan_hysteresis', 'arrival_tolerance', 'planning_markers']
    assert SPECS['frame_id'].read_only and SPECS['frame_id'].default == 'map'
    threshold = SPECS['occupied_threshold']
    assert (threshold.kind, threshold.default, threshold.minimum, threshold.maximum) == (
        'integer', 65, 1, 100)
    assert (SPECS['unknown_is_obstacle'].kind, SPECS['unknown_is_obstacle'].default) == (
        'bool', True)


def test_planner_config_defaults_equal_schema_defaults():
    config = PlannerConfig()
    fields = dataclasses.fields(PlannerConfig)
    assert [f.name for f in fields] == [s.name for s in CORE_PARAMETERS]
    for spec in CORE_PARAMETERS:
        assert getattr(config, spec.name) == spec.default, spec.name
    # The whole default set is valid, and gives back the default config.
    settings = build_settings(default_values())
    assert settings.config == config
    assert settings.start == (0.0, 0.0) and settings.static_obstacles.shape == (0, 3)
    assert settings.method == 'improved' and settings.replan_on_obstacle_change
    assert settings.map_rule == (65, True)


def test_declared_parameters_equal_the_schema(node):
    declared = set(node.list_parameters([], 0).names)
    # rclpy itself declares use_sim_time and start_type_description_service.
    assert declared - {'use_sim_time', 'start_type_description_service'} == set(SPECS)
    for spec in ALL_PARAMETERS:
        got = node.describe_parameter(spec.name)
        want = descriptor(spec)
        assert got == want, spec.name
        value = node.get_parameter(spec.name)
        assert value.type_.value == want.type, spec.name
        expected = list(spec.default) if spec.kind == 'double_array' else spec.default
        assert (list(value.value) if spec.kind == 'double_array' else value.value) \
            == expected, spec.name


def test_descriptors_are_valid_and_defaults_pass_ros_checks(node):
    for spec in ALL_PARAMETERS:
        desc = descriptor(spec)
        assert not desc.dynamic_typing
        assert desc.description.startswith(spec.description)
        if spec.unit:
            assert f'[{spec.unit}]' in desc.description
        numeric = spec.kind in ('double', 'integer')
        bounded = spec.minimum is not None or spec.maximum is not None
        assert bool(desc.floating_point_range) == (spec.kind == 'double' and bounded)
        assert bool(desc.integer_range) == (spec.kind == 'integer' and bounded)
        for rng in list(desc.floating_point_range) + list(desc.integer_range):
            assert rng.from_value <= rng.to_value
            assert rng.from_value <= spec.default <= rng.to_value
        if desc.integer_range:
            assert desc.integer_range[0].step == 1
        if desc.floating_point_range:
            assert desc.floating_point_range[0].step == 0.0
        if numeric and bounded:
            # The bounds themselves pass ROS's own check and ours.
            for bound in (spec.minimum, spec.maximum):
                value = int(bound) if spec.kind == 'integer' else float(bound)
                assert spec.check(value) is None and value_problem(spec, value) is None
    # Setting every (writable) default again passes ROS's descriptor checks and ours.
    writable = [to_parameter(s, s.default) for s in ALL_PARAMETERS if not s.read_only]
    result = node.set_parameters_atomically(writable)
    assert result.successful, result.reason


@pytest.mark.parametrize('name, given, expected', [
    ('k_att', 5, 5.0),
    ('k_att', 5.5, 5.5),
    ('start', [1, 2], (1.0, 2.0)),
    ('start', [1.5, 2], (1.5, 2.0)),
    ('world_bounds', [], ()),
    ('world_bounds', None, ()),
    ('static_obstacles', [1, 2, 3], (1.0, 2.0, 3.0)),
    ('num_candidates', 360, 360),
    ('num_candidates', 2.5, 2.5),
    ('k_att', 'x', 'x'),
    ('start', ['a'], ['a']),
    ('start', [True, False], [True, False]),
])
def test_coerce_widens_only_harmless_types(name, given, expected):
    got = coerce(SPECS[name], given)
    assert got == expected and type(got) is type(expected)


@pytest.mark.parametrize('row', PARAMETER_REJECTIONS, ids=rejection_id)
def test_rejected_set_names_parameter_and_value_and_changes_nothing(node, row):
    """Every row of the one rejection table, set on the node directly (no DDS)."""
    name, kind, value, words = row
    before_values = {spec.name: node.get_parameter(spec.name).value for spec in ALL_PARAMETERS}
    before = node.settings
    parameter = Parameter.from_parameter_msg(
        ParameterMsg(name=name, value=parameter_value(kind, value)))
    if name not in SPECS:
        with pytest.raises(ParameterNotDeclaredException):
            node.set_parameters([parameter])
        return
    for result in (node.set_parameters([parameter])[0],
                   node.set_parameters_atomically([parameter])):
        assert not result.successful
        for word in words:
            assert word in result.reason, (word, result.reason)
        assert node.settings == before
        after = {spec.name: node.get_parameter(spec.name).value for spec in ALL_PARAMETERS}
        assert after == before_values


@pytest.mark.parametrize('name, value', [
    ('k_att', 1e-9), ('k_rep', 0.0), ('num_candidates', 8), ('start', (-3.0, 4.5)),
    ('static_obstacles', ()), ('static_obstacles', (1.0, 2.0, 0.1)), ('world_bounds', ()),
    ('frame_id', 'odom'), ('method', 'classic'), ('replan_on_obstacle_change', False),
    ('occupied_threshold', 1), ('occupied_threshold', 100), ('unknown_is_obstacle', False),
])
def test_valid_single_values_are_accepted(name, value):
    values = dict(default_values(), **{name: value})
    settings = build_settings(values)
    assert value_problem(SPECS[name], value) is None
    if name in CORE_NAMES:
        assert getattr(settings.config, name) == value
    elif name in ('occupied_threshold', 'unknown_is_obstacle'):
        assert getattr(settings, name) == value


@pytest.mark.parametrize('changes, words', [
    ({'step_size': 0.5}, ['goal_tolerance', 'step_size']),
    ({'world_bounds': (0.0, 0.0, 1.0)}, ['world_bounds', '3 values']),
    ({'world_bounds': (5.0, 0.0, 1.0, 1.0)}, ['world_bounds', 'xmin < xmax']),
    ({'k_att': -2.0}, ['k_att', '-2']),
])
def test_build_settings_applies_cross_field_rules(changes, words):
    values = default_values()
    values.update(changes)
    with pytest.raises(ParameterError) as info:
        build_settings(values)
    for word in words:
        assert word in str(info.value)
    base = build_settings(default_values())
    with pytest.raises(ParameterError):
        build_settings(values, base=base)


def test_build_settings_with_base_replaces_changed_fields_only():
    base = build_settings(default_values())
    values = default_values()
    assert build_settings(values, base=base).config is base.config
    values.update(step_size=0.5, goal_tolerance=0.5, static_obstacles=(1.0, 2.0, 0.5))
    settings = build_settings(values, base=base)
    assert settings.config == dataclasses.replace(base.config, step_size=0.5,
                                                  goal_tolerance=0.5)
    assert settings.static_obstacles.tolist() == [[1.0, 2.0, 0.5]]
    missing = default_values()
    del missing['method']
    with pytest.raises(ParameterError, match='method'):
        build_settings(missing)


def test_params_file_loads_through_rcl(tmp_path, ros_domain_id):
    """The committed YAML parses with rcl's own parser; empty lists arrive as empty lists."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id,
               args=['--ros-args', '--params-file', str(REPO / 'config' / 'planner.yaml')])
    planner = PlannerNode(context=ctx, namespace=f'/t{uuid.uuid4().hex[:12]}')
    try:
        for spec in ALL_PARAMETERS:
            value = planner.get_parameter(spec.name).value
            if spec.kind == 'double_array':
                assert tuple(value) == tuple(spec.default), spec.name
            else:
                assert value == spec.default, spec.name
        assert planner.settings.config == PlannerConfig()
    finally:
        planner.destroy_node()
        rclpy.shutdown(context=ctx)


def _ros_parameters(args):
    """Return the parameters of a case's params file as rclpy Parameters, when it has one."""
    if '-p' in args:
        return None
    with open(args[args.index('--params-file') + 1], encoding='utf-8') as stream:
        values = yaml.safe_load(stream)['apf_dwa_planner']['ros__parameters']
    try:
        return [Parameter(name, value=value) for name, value in values.items()]
    except TypeError:  # a list of mixed types, which no ROS parameter holds
        return None


@pytest.mark.parametrize('case', list(START_UP_REJECTIONS), ids=list(START_UP_REJECTIONS))
def test_bad_start_up_value_is_refused_naming_it(case, tmp_path, ros_domain_id):
    """In a params file (and, where ROS can type it, as an override), with a reason."""
    _, words = START_UP_REJECTIONS[case]
    args = start_up_args(case, tmp_path)
    ctx = Context()
    try:
        rclpy.init(context=ctx, domain_id=ros_domain_id, args=['--ros-args', *args])
    except Exception as error:  # rcl cannot parse the file: the start-up error line
        reason = init_error_line(error, args)
    else:
        try:
            with pytest.raises(ParameterError) as info:  # the file's key: the root namespace
                PlannerNode(context=ctx)
        finally:
            rclpy.shutdown(context=ctx)
        reason = str(info.value)
    for word in words:
        assert word in reason, (word, reason)
    overrides = _ros_parameters(args)
    if overrides is None:
        return
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        with pytest.raises(ParameterError) as info:
            PlannerNode(context=ctx, parameter_overrides=overrides)
        for word in words:
            if not word.startswith('line '):
                assert word in str(info.value), (word, str(info.value))
    finally:
        rclpy.shutdown(context=ctx)


def test_start_up_values_are_widened(ros_domain_id):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    planner = PlannerNode(context=ctx, parameter_overrides=[
        Parameter('k_att', value=7), Parameter('start', value=[1, 2]),
        Parameter('world_bounds', value=[-10, -10, 10, 10])])
    try:
        assert planner.get_parameter('k_att').type_ == Parameter.Type.DOUBLE
        assert planner.get_parameter('k_att').value == 7.0
        assert list(planner.get_parameter('start').value) == [1.0, 2.0]
        assert planner.settings.config.world_bounds == (-10.0, -10.0, 10.0, 10.0)
        assert planner.describe_parameter('start') == descriptor(SPECS['start'])
    finally:
        planner.destroy_node()
        rclpy.shutdown(context=ctx)


def test_descriptor_type_is_explicit_for_empty_arrays():
    for name in ('world_bounds', 'static_obstacles'):
        desc = descriptor(SPECS[name])
        assert desc.type == Parameter.Type.DOUBLE_ARRAY.value
        assert isinstance(desc, ParameterDescriptor)
