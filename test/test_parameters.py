"""
The parameter schema and the four things made from it stay in step.

Declared descriptors == schema, ``config/planner.yaml`` == generated text, the README block
== generated table, :class:`PlannerConfig` defaults == schema defaults. Also the validation
helpers, and that every descriptor is valid under ROS's own range check.
"""

import dataclasses
import math
from pathlib import Path
import uuid

from apf_dwa_planner.core import CORE_PARAMETERS
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.node import PlannerNode
from apf_dwa_planner.parameters import coerce
from apf_dwa_planner.parameters import default_values
from apf_dwa_planner.parameters import descriptor
from apf_dwa_planner.parameters import main
from apf_dwa_planner.parameters import markdown_table
from apf_dwa_planner.parameters import NODE_NAME
from apf_dwa_planner.parameters import NODE_PARAMETERS
from apf_dwa_planner.parameters import ParameterError
from apf_dwa_planner.parameters import PARAMETERS
from apf_dwa_planner.parameters import readme_block
from apf_dwa_planner.parameters import replace_readme_block
from apf_dwa_planner.parameters import settings_from_values
from apf_dwa_planner.parameters import SPECS
from apf_dwa_planner.parameters import to_parameter
from apf_dwa_planner.parameters import value_problem
from apf_dwa_planner.parameters import yaml_text
import pytest
from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.context import Context
from rclpy.parameter import Parameter
import yaml

REPO = Path(__file__).resolve().parents[1]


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
    assert PARAMETERS == tuple(CORE_PARAMETERS) + NODE_PARAMETERS
    names = [spec.name for spec in PARAMETERS]
    assert len(names) == len(set(names))
    assert [s.name for s in NODE_PARAMETERS] == [
        'frame_id', 'start', 'static_obstacles', 'method', 'replan_on_obstacle_change']
    assert SPECS['frame_id'].read_only and SPECS['frame_id'].default == 'map'


def test_planner_config_defaults_equal_schema_defaults():
    config = PlannerConfig()
    fields = dataclasses.fields(PlannerConfig)
    assert [f.name for f in fields] == [s.name for s in CORE_PARAMETERS]
    for spec in CORE_PARAMETERS:
        assert getattr(config, spec.name) == spec.default, spec.name
    # The whole default set is valid, and gives back the default config.
    settings = settings_from_values(default_values())
    assert settings.config == config
    assert settings.start == (0.0, 0.0) and settings.static_obstacles.shape == (0, 3)
    assert settings.method == 'improved' and settings.replan_on_obstacle_change


def test_declared_parameters_equal_the_schema(node):
    declared = set(node.list_parameters([], 0).names)
    # rclpy itself declares use_sim_time and start_type_description_service.
    assert declared - {'use_sim_time', 'start_type_description_service'} == set(SPECS)
    for spec in PARAMETERS:
        got = node.describe_parameter(spec.name)
        want = descriptor(spec)
        assert got == want, spec.name
        value = node.get_parameter(spec.name)
        assert value.type_.value == want.type, spec.name
        expected = list(spec.default) if spec.kind == 'double_array' else spec.default
        assert (list(value.value) if spec.kind == 'double_array' else value.value) \
            == expected, spec.name


def test_descriptors_are_valid_and_defaults_pass_ros_checks(node):
    for spec in PARAMETERS:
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
                assert value_problem(spec, value) is None
    # Setting every (writable) default again passes ROS's descriptor checks and ours.
    writable = [to_parameter(s, s.default) for s in PARAMETERS if not s.read_only]
    result = node.set_parameters_atomically(writable)
    assert result.successful, result.reason


def test_config_file_equals_generated_text():
    path = REPO / 'config' / 'planner.yaml'
    assert path.read_text(encoding='utf-8') == yaml_text(), (
        'config/planner.yaml is stale: run python -m apf_dwa_planner.parameters --update .')


def test_generated_yaml_holds_every_default_with_a_comment():
    text = yaml_text()
    data = yaml.safe_load(text)
    params = data[NODE_NAME]['ros__parameters']
    assert list(params) == [s.name for s in PARAMETERS]
    for spec in PARAMETERS:
        value = params[spec.name]
        if spec.kind == 'double_array':
            assert tuple(value) == tuple(spec.default)
            assert all(isinstance(v, float) for v in value)
        else:
            assert value == spec.default and type(value) is type(spec.default), spec.name
    lines = text.splitlines()
    for spec in PARAMETERS:
        index = next(i for i, line in enumerate(lines)
                     if line.startswith(f'    {spec.name}:'))
        assert lines[index - 1].startswith('    # '), spec.name


def test_readme_block_equals_generated_table():
    text = (REPO / 'README.md').read_text(encoding='utf-8')
    assert readme_block(text) == markdown_table(), (
        'the README parameter table is stale: run python -m apf_dwa_planner.parameters '
        '--update .')


def test_markdown_table_has_one_row_per_parameter():
    lines = markdown_table().splitlines()
    assert len(lines) == 2 + len(PARAMETERS)
    for spec, line in zip(PARAMETERS, lines[2:]):
        assert line.startswith(f'| `{spec.name}` | {spec.kind} |')
        assert line.count(' | ') == 5


def test_replace_readme_block_round_trip():
    text = '# T\n\nintro\n<!-- parameters:begin -->\nold\n<!-- parameters:end -->\nrest\n'
    new = replace_readme_block(text)
    assert new.startswith('# T\n\nintro\n<!-- parameters:begin -->\n')
    assert new.endswith('<!-- parameters:end -->\nrest\n')
    assert readme_block(new) == markdown_table()
    with pytest.raises(ValueError):
        replace_readme_block('# no markers\n')


def test_main_prints_yaml_and_markdown(capsys):
    assert main(['--yaml']) == 0
    assert capsys.readouterr().out == yaml_text()
    assert main(['--markdown']) == 0
    assert capsys.readouterr().out == markdown_table()


def test_main_update_rewrites_both_files(tmp_path):
    (tmp_path / 'config').mkdir()
    (tmp_path / 'README.md').write_text(
        '# x\n<!-- parameters:begin -->\n<!-- parameters:end -->\n', encoding='utf-8')
    assert main(['--update', str(tmp_path)]) == 0
    assert (tmp_path / 'config' / 'planner.yaml').read_text(encoding='utf-8') == yaml_text()
    assert readme_block((tmp_path / 'README.md').read_text(encoding='utf-8')) \
        == markdown_table()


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


@pytest.mark.parametrize('name, value, words', [
    ('k_att', -1.0, ['k_att', '-1']),
    ('k_att', 'abc', ['k_att', 'abc']),
    ('k_att', math.nan, ['k_att', 'nan']),
    ('num_candidates', 2.5, ['num_candidates', '2.5']),
    ('num_candidates', 3, ['num_candidates', '3']),
    ('max_iterations', True, ['max_iterations', 'True']),
    ('shortening', 'bogus', ['shortening', 'bogus']),
    ('method', 'astar', ['method', 'astar']),
    ('replan_on_obstacle_change', 'yes', ['replan_on_obstacle_change', 'yes']),
    ('frame_id', '', ['frame_id']),
    ('start', (1.0,), ['start', '1 values']),
    ('start', (0.0, math.inf), ['start', 'inf']),
    ('static_obstacles', (1.0, 2.0, 3.0, 4.0), ['static_obstacles', '4 values']),
    ('static_obstacles', (1.0, 2.0, 0.0), ['static_obstacles', 'radius', '0']),
    ('static_obstacles', (1.0, 2.0, 0.5, 3.0, 4.0, -1.0), ['obstacle 1', '-1']),
])
def test_value_problem_names_parameter_and_value(name, value, words):
    problem = value_problem(SPECS[name], value)
    assert problem is not None
    for word in words:
        assert word in problem, (word, problem)


@pytest.mark.parametrize('name, value', [
    ('k_att', 1e-9), ('k_rep', 0.0), ('num_candidates', 8), ('start', (-3.0, 4.5)),
    ('static_obstacles', ()), ('static_obstacles', (1.0, 2.0, 0.1)), ('world_bounds', ()),
    ('frame_id', 'odom'), ('method', 'classic'), ('replan_on_obstacle_change', False),
])
def test_value_problem_accepts_valid_values(name, value):
    assert value_problem(SPECS[name], value) is None


@pytest.mark.parametrize('changes, words', [
    ({'step_size': 0.5}, ['goal_tolerance', 'step_size']),
    ({'world_bounds': (0.0, 0.0, 1.0)}, ['world_bounds', '3 values']),
    ({'world_bounds': (5.0, 0.0, 1.0, 1.0)}, ['world_bounds', 'xmin < xmax']),
    ({'k_att': -2.0}, ['k_att', '-2']),
])
def test_settings_from_values_applies_cross_field_rules(changes, words):
    values = default_values()
    values.update(changes)
    with pytest.raises(ParameterError) as info:
        settings_from_values(values)
    for word in words:
        assert word in str(info.value)
    base = settings_from_values(default_values())
    with pytest.raises(ParameterError):
        settings_from_values(values, base=base)


def test_settings_from_values_with_base_replaces_changed_fields_only():
    base = settings_from_values(default_values())
    values = default_values()
    assert settings_from_values(values, base=base).config is base.config
    values.update(step_size=0.5, goal_tolerance=0.5, static_obstacles=(1.0, 2.0, 0.5))
    settings = settings_from_values(values, base=base)
    assert settings.config == dataclasses.replace(base.config, step_size=0.5,
                                                  goal_tolerance=0.5)
    assert settings.static_obstacles.tolist() == [[1.0, 2.0, 0.5]]
    missing = default_values()
    del missing['method']
    with pytest.raises(ParameterError, match='method'):
        settings_from_values(missing)


def test_params_file_loads_through_rcl(tmp_path, ros_domain_id):
    """The committed YAML parses with rcl's own parser; empty lists arrive as empty lists."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id,
               args=['--ros-args', '--params-file', str(REPO / 'config' / 'planner.yaml')])
    planner = PlannerNode(context=ctx, namespace=f'/t{uuid.uuid4().hex[:12]}')
    try:
        for spec in PARAMETERS:
            value = planner.get_parameter(spec.name).value
            if spec.kind == 'double_array':
                assert tuple(value) == tuple(spec.default), spec.name
            else:
                assert value == spec.default, spec.name
        assert planner.settings.config == PlannerConfig()
    finally:
        planner.destroy_node()
        rclpy.shutdown(context=ctx)


@pytest.mark.parametrize('override, words', [
    (Parameter('k_att', value=-1.0), ['k_att', '-1']),
    (Parameter('num_candidates', value='many'), ['num_candidates', 'many']),
    (Parameter('step_size', value=0.5), ['goal_tolerance', 'step_size']),
    (Parameter('static_obstacles', value=[1.0, 2.0]), ['static_obstacles']),
    (Parameter('frame_id', value=''), ['frame_id']),
])
def test_bad_start_up_value_raises_parameter_error(override, words, ros_domain_id):
    ctx = Context()
    rclpy.init(context=ctx, domain_id=ros_domain_id)
    try:
        with pytest.raises(ParameterError) as info:
            PlannerNode(context=ctx, parameter_overrides=[override])
        for word in words:
            assert word in str(info.value)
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
