"""Tests of apf_dwa_planner.core.config: Table I defaults, validation and the schema rows."""

import dataclasses
import math

from apf_dwa_planner.core import CORE_PARAMETERS
from apf_dwa_planner.core import ParameterSpec
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import SHORTENING_MODES
import pytest

# Table I of Hu et al. 2019 plus the documented extra parameters.
DEFAULTS = {
    'k_att': 5.0,
    'k_rep': 15.0,
    'step_size': 0.1,
    'rho_0': 2.0,
    'd_0': 2.0,
    'dist_max': 2.0,
    'safety_margin': 0.2,
    'num_candidates': 360,
    'goal_tolerance': 0.1,
    'max_iterations': 10000,
    'timeout': 1.0,
    'world_bounds': (),
    'shortening': 'taut',
    'escape': 'auto',
    'oscillation_window': 20,
}

KINDS = {float: 'double', int: 'integer', str: 'string', tuple: 'double_array'}


@pytest.mark.parametrize('name, value', sorted(DEFAULTS.items()))
def test_defaults(name, value):
    """Every default equals Table I (and the documented extras), with the right type."""
    config = PlannerConfig()
    assert getattr(config, name) == value
    assert type(getattr(config, name)) is type(value)


def test_core_parameters_match_the_dataclass():
    """One ParameterSpec row per field, in field order, with the field's default and kind."""
    fields = dataclasses.fields(PlannerConfig)
    assert [spec.name for spec in CORE_PARAMETERS] == [f.name for f in fields]
    assert [spec.name for spec in CORE_PARAMETERS] == list(DEFAULTS)
    for spec in CORE_PARAMETERS:
        assert isinstance(spec, ParameterSpec)
        assert spec.default == DEFAULTS[spec.name], spec.name
        assert spec.kind == KINDS[type(DEFAULTS[spec.name])], spec.name
        assert spec.description and spec.description[0].isupper(), spec.name
        assert spec.check(spec.default) is None, spec.name
        assert not spec.read_only
    shortening = {spec.name: spec for spec in CORE_PARAMETERS}['shortening']
    assert shortening.choices == SHORTENING_MODES
    units = {spec.name: spec.unit for spec in CORE_PARAMETERS}
    for name in ('step_size', 'rho_0', 'd_0', 'dist_max', 'safety_margin', 'goal_tolerance',
                 'world_bounds'):
        assert units[name] == 'm', name
    assert units['timeout'] == 's'


# (field, bad value, text that must appear besides the field name)
BAD_VALUES = [
    ('k_att', 0.0, '0.0'),
    ('k_att', -5.0, '-5.0'),
    ('k_att', math.nan, 'nan'),
    ('k_att', math.inf, 'inf'),
    ('k_att', 2e6, '2000000.0'),
    ('k_att', 'five', "'five'"),
    ('k_att', True, 'True'),
    ('k_att', None, 'None'),
    ('k_rep', -0.1, '-0.1'),
    ('k_rep', -math.inf, '-inf'),
    ('step_size', 0.0, '0.0'),
    ('step_size', 5e-5, '5e-05'),
    ('step_size', -0.1, '-0.1'),
    ('rho_0', 0.0, '0.0'),
    ('rho_0', -2.0, '-2.0'),
    ('d_0', 0.0, '0.0'),
    ('d_0', math.nan, 'nan'),
    ('dist_max', 0.0, '0.0'),
    ('dist_max', -1.0, '-1.0'),
    ('safety_margin', -0.01, '-0.01'),
    ('safety_margin', 11.0, '11.0'),
    ('num_candidates', 7, '7'),
    ('num_candidates', 0, '0'),
    ('num_candidates', 360.0, '360.0'),
    ('num_candidates', True, 'True'),
    ('goal_tolerance', 0.0, '0.0'),
    ('goal_tolerance', -1.0, '-1.0'),
    ('max_iterations', 0, '0'),
    ('max_iterations', -10, '-10'),
    ('max_iterations', 1.5, '1.5'),
    ('timeout', 0.0, '0.0'),
    ('timeout', -1.0, '-1.0'),
    ('timeout', math.inf, 'inf'),
    ('world_bounds', ('a', 0, 1, 1), "'a'"),
    ('world_bounds', (0.0, 0.0, math.nan, 1.0), 'nan'),
    ('world_bounds', 5.0, '5.0'),
    ('shortening', 'shortest', "'shortest'"),
    ('shortening', '', "''"),
    ('shortening', 1, '1'),
    ('oscillation_window', 1, '1'),
    ('oscillation_window', 0, '0'),
]


@pytest.mark.parametrize('name, value, text', BAD_VALUES,
                         ids=[f'{n}={v!r}' for n, v, _ in BAD_VALUES])
def test_out_of_range_raises_naming_field_and_value(name, value, text):
    """Each field rejects bad values with a ValueError naming the field and the value."""
    with pytest.raises(ValueError) as info:
        PlannerConfig(**{name: value})
    message = str(info.value)
    assert name in message
    assert text in message


@pytest.mark.parametrize('name, value', [
    ('k_att', 1e-9), ('k_att', 1e6), ('k_rep', 0.0), ('step_size', 1e-4), ('rho_0', 1e-3),
    ('d_0', 1e3), ('dist_max', 1e-3), ('safety_margin', 0.0), ('safety_margin', 10.0),
    ('num_candidates', 8), ('max_iterations', 1), ('timeout', 1e-4),
    ('oscillation_window', 2), ('shortening', 'farthest'), ('shortening', 'optimal'),
    ('shortening', 'paper'),
])
def test_range_limits_are_inclusive(name, value):
    """The documented limits themselves are accepted."""
    assert getattr(PlannerConfig(**{name: value}), name) == value


def test_integers_become_floats_for_double_fields():
    """k_att = 5 is stored as 5.0 (ROS double parameters may arrive as int)."""
    config = PlannerConfig(k_att=5, rho_0=3)
    assert type(config.k_att) is float and config.k_att == 5.0
    assert type(config.rho_0) is float


def test_goal_tolerance_cross_field_rule():
    """goal_tolerance must be >= step_size; equal is fine; the message names both."""
    assert PlannerConfig(step_size=0.3, goal_tolerance=0.3).goal_tolerance == 0.3
    with pytest.raises(ValueError) as info:
        PlannerConfig(step_size=0.3, goal_tolerance=0.2)
    message = str(info.value)
    assert 'goal_tolerance' in message and 'step_size' in message
    assert '0.2' in message and '0.3' in message
    with pytest.raises(ValueError):
        PlannerConfig(step_size=0.2)          # default goal_tolerance 0.1 < 0.2


@pytest.mark.parametrize('bounds, text', [
    ((0.0, 0.0, 10.0), '3 values'),
    ((0.0, 0.0, 10.0, 10.0, 1.0), '5 values'),
    ((1.0,), '1 values'),
    ((5.0, 0.0, 5.0, 10.0), 'xmin < xmax'),
    ((6.0, 0.0, 5.0, 10.0), 'xmin < xmax'),
    ((0.0, 10.0, 10.0, 10.0), 'ymin < ymax'),
    ((0.0, 11.0, 10.0, 10.0), 'ymin < ymax'),
])
def test_world_bounds_rules(bounds, text):
    """world_bounds is empty or [xmin, ymin, xmax, ymax] with xmin < xmax, ymin < ymax."""
    with pytest.raises(ValueError) as info:
        PlannerConfig(world_bounds=bounds)
    assert 'world_bounds' in str(info.value) and text in str(info.value)


def test_world_bounds_accepted_forms():
    """A list becomes a float tuple; bounds gives the rectangle or None."""
    config = PlannerConfig(world_bounds=[0, -1, 10, 5])
    assert config.world_bounds == (0.0, -1.0, 10.0, 5.0)
    assert all(type(v) is float for v in config.world_bounds)
    assert config.bounds == (0.0, -1.0, 10.0, 5.0)
    assert PlannerConfig().bounds is None
    assert PlannerConfig(world_bounds=[]).world_bounds == ()


def test_replace_validates():
    """dataclasses.replace re-validates single values and cross-field rules."""
    config = PlannerConfig()
    changed = dataclasses.replace(config, k_rep=30.0, step_size=0.05)
    assert changed.k_rep == 30.0 and changed.step_size == 0.05 and config.k_rep == 15.0
    with pytest.raises(ValueError, match='k_rep'):
        dataclasses.replace(config, k_rep=-1.0)
    with pytest.raises(ValueError, match='goal_tolerance'):
        dataclasses.replace(config, step_size=0.5)
    with pytest.raises(ValueError, match='world_bounds'):
        dataclasses.replace(config, world_bounds=(0.0, 0.0, 0.0, 1.0))
    assert dataclasses.replace(config, step_size=0.5, goal_tolerance=0.5).step_size == 0.5


def test_config_is_frozen_and_hashable():
    """A configuration cannot be changed in place and compares by value."""
    config = PlannerConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.k_att = 1.0
    assert config == PlannerConfig()
    assert hash(config) == hash(PlannerConfig())
    assert config != PlannerConfig(k_att=6.0)


@pytest.mark.parametrize('kind, good, bad', [
    ('bool', [True, False], [1, 0, 'true', None]),
    ('string', ['x', ''], [1, None, b'x']),
    ('double_array', [[], [1, 2.5], (0.0,)], [['a'], [math.nan], 3.0, None]),
    ('integer', [0, -3, 10 ** 9], [1.0, True, 'a', None]),
    ('double', [0.0, 1, -2.5], [True, 'a', None, math.nan, math.inf]),
])
def test_parameter_spec_check_kinds(kind, good, bad):
    """ParameterSpec.check accepts values of its kind and names itself when rejecting."""
    spec = ParameterSpec(name='p', kind=kind, default=None, description='A parameter.')
    for value in good:
        assert spec.check(value) is None, value
    for value in bad:
        reason = spec.check(value)
        assert reason is not None and reason.startswith('p '), value


def test_parameter_spec_range_and_choices():
    """Inclusive minimum/maximum with the unit in the message; choices listed."""
    spec = ParameterSpec('gain', 'double', 1.0, 'A gain.', unit='m', minimum=0.5,
                         maximum=2.0)
    assert spec.check(0.5) is None and spec.check(2.0) is None
    assert spec.check(0.4) == 'gain must be >= 0.5 m, got 0.4'
    assert spec.check(2.5) == 'gain must be <= 2 m, got 2.5'
    choice = ParameterSpec('mode', 'string', 'a', 'A mode.', choices=('a', 'b'))
    assert choice.check('b') is None
    assert 'a, b' in choice.check('c') and "'c'" in choice.check('c')
