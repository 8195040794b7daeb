"""
The node's parameter schema, and everything derived from it.

One table, :data:`PARAMETERS`, holds every parameter of the ``apf_dwa_planner`` node: the
core's :data:`~apf_dwa_planner.core.CORE_PARAMETERS` (one row per
:class:`~apf_dwa_planner.core.PlannerConfig` field, same names) followed by the node-only
rows of :data:`NODE_PARAMETERS`. From it come

* the ROS declarations (:func:`descriptor`: description with unit, range, read-only flag,
  explicit type, so ``ros2 param describe`` explains each parameter),
* the validation of single values (:func:`value_problem`) and of a whole set
  (:func:`settings_from_values`, which builds the :class:`PlannerConfig` and so applies the
  core's cross-field rules),
* ``config/planner.yaml`` (:func:`yaml_text`) and
* the README's parameter table (:func:`markdown_table`).

``test/test_parameters.py`` keeps the four in step. Regenerate the files with::

    python -m apf_dwa_planner.parameters --yaml > config/planner.yaml
    python -m apf_dwa_planner.parameters --markdown   # the README block
    python -m apf_dwa_planner.parameters --update .   # both, in place
"""

from __future__ import annotations

import argparse
import array
import dataclasses
from dataclasses import dataclass
import math
import os
import sys
import textwrap
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

from apf_dwa_planner.core import CORE_PARAMETERS
from apf_dwa_planner.core import METHODS
from apf_dwa_planner.core import ParameterSpec
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.geometry import as_point
import numpy as np
import numpy.typing as npt
from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.parameter import Parameter

FloatArray = npt.NDArray[np.float64]

NODE_NAME = 'apf_dwa_planner'
"""Name of the node, and the top-level key of ``config/planner.yaml``."""

README_BEGIN = '<!-- parameters:begin -->'
README_END = '<!-- parameters:end -->'

NODE_PARAMETERS: Tuple[ParameterSpec, ...] = (
    ParameterSpec(
        'frame_id', 'string', 'map',
        'Frame of goals, start, obstacle markers and paths; goals in another frame are '
        'refused (FRAME_MISMATCH), an empty frame is taken as this one',
        read_only=True),
    ParameterSpec(
        'start', 'double_array', (0.0, 0.0),
        'Start [x, y] of every plan; initialpose overrides it, and so does a later set',
        'm'),
    ParameterSpec(
        'static_obstacles', 'double_array', (),
        'Circles always present besides the markers, [x1, y1, r1, x2, y2, r2, ...]', 'm'),
    ParameterSpec(
        'method', 'string', 'improved',
        'Planning method: improved (APF with the boundary-following escape) or classic '
        '(plain APF, fails at a local minimum)', choices=tuple(METHODS)),
    ParameterSpec(
        'replan_on_obstacle_change', 'bool', True,
        'Replan to the active goal and publish again when the obstacles change'),
)
"""Rows of the parameters that belong to the node, not to the planning core."""

PARAMETERS: Tuple[ParameterSpec, ...] = tuple(CORE_PARAMETERS) + NODE_PARAMETERS
"""The whole schema: the core's rows, then the node's."""

SPECS: Dict[str, ParameterSpec] = {spec.name: spec for spec in PARAMETERS}
"""Schema rows by parameter name."""

CORE_NAMES: Tuple[str, ...] = tuple(spec.name for spec in CORE_PARAMETERS)
"""Names of the parameters that are :class:`PlannerConfig` fields."""

_ROS_TYPES = {
    'bool': Parameter.Type.BOOL,
    'integer': Parameter.Type.INTEGER,
    'double': Parameter.Type.DOUBLE,
    'string': Parameter.Type.STRING,
    'double_array': Parameter.Type.DOUBLE_ARRAY,
}

_INT64_MIN = -(2 ** 63)
_INT64_MAX = 2 ** 63 - 1


class ParameterError(ValueError):
    """
    A parameter value, or a combination of values, that the node does not accept.

    Parameters
    ----------
    message : str
        Human-readable reason naming the parameter(s) and value(s).
    name : str, optional
        The offending parameter, when a single one is to blame.

    """

    def __init__(self, message: str, name: Optional[str] = None) -> None:
        super().__init__(message)
        self.name = name


@dataclass(frozen=True)
class NodeSettings:
    """
    A validated, complete parameter set of the node.

    Attributes
    ----------
    config : PlannerConfig
        The core's parameters.
    frame_id : str
        Planning frame.
    start : tuple of float
        Start ``(x, y)`` in m given by the parameter ``start``.
    static_obstacles : ndarray, shape (N, 3)
        Circles ``(x, y, r)`` in m from the parameter ``static_obstacles``.
    method : str
        ``'improved'`` or ``'classic'``.
    replan_on_obstacle_change : bool
        Whether an obstacle change triggers a replan to the active goal.

    """

    config: PlannerConfig
    frame_id: str
    start: Tuple[float, float]
    static_obstacles: FloatArray
    method: str
    replan_on_obstacle_change: bool


def ros_type(spec: ParameterSpec) -> Parameter.Type:
    """
    ROS parameter type of a schema row.

    Parameters
    ----------
    spec : ParameterSpec
        The row.

    Returns
    -------
    rclpy.parameter.Parameter.Type
        ``BOOL``, ``INTEGER``, ``DOUBLE``, ``STRING`` or ``DOUBLE_ARRAY``.

    """
    return _ROS_TYPES[spec.kind]


def _number(value: float, integer: bool = False) -> str:
    """Format a bound or default compactly (``5``, ``0.1``, ``1e-09``, ``10000000``)."""
    if integer:
        return str(int(value))
    return f'{value:g}'


def constraints_text(spec: ParameterSpec, with_unit: bool = True) -> str:
    """
    Plain-text constraints of a row: range with unit, choices, array shape.

    Parameters
    ----------
    spec : ParameterSpec
        The row.
    with_unit : bool
        Whether the range carries the unit.

    Returns
    -------
    str
        For example ``'1e-09 to 1e+06 1/s^2'``, ``'one of: paper, farthest, optimal'``;
        empty when unconstrained.

    """
    unit = f' {spec.unit}' if spec.unit and with_unit else ''
    parts = []
    integer = spec.kind == 'integer'
    low = None if spec.minimum is None else _number(spec.minimum, integer)
    high = None if spec.maximum is None else _number(spec.maximum, integer)
    if low is not None and high is not None:
        parts.append(f'{low} to {high}{unit}')
    elif low is not None:
        parts.append(f'>= {low}{unit}')
    elif high is not None:
        parts.append(f'<= {high}{unit}')
    if spec.choices:
        parts.append('one of: ' + ', '.join(spec.choices))
    shape = _ARRAY_SHAPES.get(spec.name)
    if shape:
        parts.append(shape)
    if spec.read_only:
        parts.append('read only (set at start-up)')
    return '; '.join(parts)


_ARRAY_SHAPES = {
    'world_bounds': 'empty, or [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax',
    'start': 'two finite numbers [x, y]',
    'static_obstacles': 'a multiple of 3 numbers, every radius > 0',
}


def descriptor(spec: ParameterSpec) -> ParameterDescriptor:
    """
    ROS descriptor of a row: type, description with unit, range, read-only flag.

    Ranges are inclusive with ``step`` 0 (continuous) for doubles and ``step`` 1 for
    integers, so every value the schema accepts also passes ROS's own range check.

    Parameters
    ----------
    spec : ParameterSpec
        The row.

    Returns
    -------
    rcl_interfaces.msg.ParameterDescriptor
        A descriptor with ``dynamic_typing`` off and an explicit type (which matters for
        arrays whose default is empty).

    """
    unit = f' [{spec.unit}]' if spec.unit else ''
    desc = ParameterDescriptor(
        name=spec.name,
        type=ros_type(spec).value,
        description=f'{spec.description}{unit}',
        additional_constraints=constraints_text(spec),
        read_only=spec.read_only,
        dynamic_typing=False,
    )
    bounded = spec.minimum is not None or spec.maximum is not None
    if bounded and spec.kind == 'double':
        desc.floating_point_range = [FloatingPointRange(
            from_value=-math.inf if spec.minimum is None else float(spec.minimum),
            to_value=math.inf if spec.maximum is None else float(spec.maximum),
            step=0.0)]
    elif bounded and spec.kind == 'integer':
        desc.integer_range = [IntegerRange(
            from_value=_INT64_MIN if spec.minimum is None else int(math.ceil(spec.minimum)),
            to_value=_INT64_MAX if spec.maximum is None else int(math.floor(spec.maximum)),
            step=1)]
    return desc


def coerce(spec: ParameterSpec, value: Any) -> Any:
    """
    Widen a value that ROS typed more narrowly than the schema.

    ``ros2 param set k_att 5`` and ``k_att: 5`` in YAML give an integer, ``start: [0, 0]``
    an integer array, and ``"[]"`` a bool or byte array (an empty YAML list in a params
    file even arrives without any type). Integers become doubles for double rows; any list
    of integers or floats, and any empty list, becomes a tuple of floats for double-array
    rows; ``None`` (unset) becomes an empty tuple for double-array rows. Everything else is
    returned unchanged, for :func:`value_problem` to judge.

    Parameters
    ----------
    spec : ParameterSpec
        The row.
    value : Any
        The value as ROS delivered it.

    Returns
    -------
    Any
        The widened value, or ``value`` itself.

    """
    if spec.kind == 'double':
        if isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        return value
    if spec.kind == 'double_array':
        if value is None:
            return ()
        if isinstance(value, (list, tuple, array.array, np.ndarray)):
            items = list(value)
            if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in items):
                return tuple(float(v) for v in items)
        return value
    return value


def _type_name(value: Any) -> str:
    """Name of a value's parameter type for messages."""
    try:
        return Parameter.Type.from_parameter_value(value).name.lower()
    except TypeError:
        return type(value).__name__


def value_problem(spec: ParameterSpec, value: Any) -> Optional[str]:
    """
    Return why a single (coerced) value is not allowed, or ``None``.

    Applies the row's :meth:`ParameterSpec.check` and the node's per-parameter rules
    (arrays hold real numbers, not bools, bytes or strings; ``start`` has two values,
    ``static_obstacles`` is a multiple of three with positive radii, both within the
    core's +-``MAX_COORDINATE`` = 1e9 m; ``frame_id`` is not empty).

    Parameters
    ----------
    spec : ParameterSpec
        The row.
    value : Any
        Candidate value after :func:`coerce`.

    Returns
    -------
    str or None
        A message naming the parameter and the value.

    """
    if spec.kind in ('double', 'integer') and isinstance(value, (str, list, tuple)):
        return f'{spec.name} must be a {spec.kind}, got {_type_name(value)} {value!r}'
    if spec.kind == 'double_array' and isinstance(value, (list, tuple)) and any(
            isinstance(v, (bool, bytes, str)) for v in value):
        # :func:`coerce` widens every list of real numbers to floats; what is left is a
        # bool, byte or string array, which ``float()`` would otherwise quietly accept.
        return (f'{spec.name} must be a list of numbers, got {_type_name(list(value))} '
                f'{list(value)!r}')
    problem = spec.check(value)
    if problem is not None:
        return problem
    if spec.name == 'frame_id' and not value:
        return 'frame_id must not be empty'
    # The start and the circles must also be what the core accepts: ask the core.
    try:
        if spec.name == 'start':
            as_point(value, 'start')
        if spec.name == 'static_obstacles':
            if len(value) % 3:
                return (f'static_obstacles must be a multiple of 3 numbers [x, y, r, ...], '
                        f'got {len(value)} values')
            as_obstacles(np.reshape(np.asarray(value, dtype=np.float64), (-1, 3)))
    except ValueError as error:
        return f'static_obstacles: {error}' if spec.name == 'static_obstacles' else str(error)
    return None


def default_values() -> Dict[str, Any]:
    """
    Every parameter at its schema default.

    Returns
    -------
    dict of str to Any
        Values by name (tuples for arrays).

    """
    return {spec.name: spec.default for spec in PARAMETERS}


def to_ros_value(spec: ParameterSpec, value: Any) -> Any:
    """
    Convert a schema value to what :class:`rclpy.parameter.Parameter` takes.

    Parameters
    ----------
    spec : ParameterSpec
        The row.
    value : Any
        A valid value (tuples for arrays).

    Returns
    -------
    Any
        A list of floats for arrays, the value itself otherwise.

    """
    if spec.kind == 'double_array':
        return [float(v) for v in value]
    if spec.kind == 'double':
        return float(value)
    return value


def to_parameter(spec: ParameterSpec, value: Any) -> Parameter:
    """
    Typed ROS parameter for a valid schema value (also for empty arrays).

    Parameters
    ----------
    spec : ParameterSpec
        The row.
    value : Any
        A valid value.

    Returns
    -------
    rclpy.parameter.Parameter
        With the row's ROS type.

    """
    return Parameter(spec.name, ros_type(spec), to_ros_value(spec, value))


def settings_from_values(values: Mapping[str, Any],
                         base: Optional[NodeSettings] = None) -> NodeSettings:
    """
    Validate a complete parameter set and build the node's settings from it.

    Parameters
    ----------
    values : mapping of str to Any
        A value for every name in :data:`PARAMETERS` (coerced; unknown names are ignored).
    base : NodeSettings, optional
        Current settings; when given, the new :class:`PlannerConfig` is derived from
        ``base.config`` with :func:`dataclasses.replace` (changed fields only).

    Returns
    -------
    NodeSettings
        The validated settings.

    Raises
    ------
    ParameterError
        With a message naming the parameter and value, or the fields of a broken
        cross-field rule.

    """
    checked: Dict[str, Any] = {}
    for spec in PARAMETERS:
        if spec.name not in values:
            raise ParameterError(f'{spec.name} has no value', spec.name)
        value = coerce(spec, values[spec.name])
        problem = value_problem(spec, value)
        if problem is not None:
            raise ParameterError(problem, spec.name)
        checked[spec.name] = value
    core = {name: checked[name] for name in CORE_NAMES}
    try:
        if base is None:
            config = PlannerConfig(**core)
        else:
            changed = {name: v for name, v in core.items()
                       if getattr(base.config, name) != v}
            config = dataclasses.replace(base.config, **changed) if changed else base.config
    except ValueError as error:
        raise ParameterError(str(error)) from None
    start = checked['start']
    obstacles = np.array(checked['static_obstacles'], dtype=np.float64).reshape(-1, 3)
    obstacles.setflags(write=False)
    return NodeSettings(
        config=config, frame_id=checked['frame_id'],
        start=(float(start[0]), float(start[1])), static_obstacles=obstacles,
        method=checked['method'],
        replan_on_obstacle_change=checked['replan_on_obstacle_change'])


def yaml_scalar(spec: ParameterSpec, value: Any) -> str:
    """
    Format a value as a YAML scalar or flow list of the row's type.

    Doubles always carry a decimal point (``5.0``, ``1.0e-05``) so that both ROS's
    params-file parser and PyYAML read them as floats.

    Parameters
    ----------
    spec : ParameterSpec
        The row.
    value : Any
        The value.

    Returns
    -------
    str
        YAML text.

    """
    def double(v: float) -> str:
        text = repr(float(v))
        mantissa, _, exponent = text.partition('e')
        if '.' not in mantissa and mantissa.lstrip('-').isdigit():
            mantissa += '.0'
        return mantissa + ('e' + exponent if exponent else '')

    if spec.kind == 'bool':
        return 'true' if value else 'false'
    if spec.kind == 'integer':
        return str(int(value))
    if spec.kind == 'double':
        return double(value)
    if spec.kind == 'string':
        return "'" + str(value).replace("'", "''") + "'"
    return '[' + ', '.join(double(v) for v in value) + ']'


def _comment(spec: ParameterSpec) -> str:
    """One-line YAML comment: description, unit and constraints."""
    unit = f' [{spec.unit}]' if spec.unit else ''
    constraints = constraints_text(spec)
    return f'{spec.description}{unit}' + (f'. {spec.kind}: {constraints}' if constraints
                                          else f'. {spec.kind}')


def yaml_text() -> str:
    """
    Content of ``config/planner.yaml``: every parameter at its default, commented.

    Returns
    -------
    str
        A ROS 2 params file for the node ``apf_dwa_planner``.

    """
    lines = [
        f'# Parameters of the {NODE_NAME} node, every one at its default.',
        '# Generated from the schema by `python -m apf_dwa_planner.parameters --yaml`;',
        '# edit apf_dwa_planner/core/config.py or apf_dwa_planner/parameters.py, not this file.',
        f'# Use: ros2 run {NODE_NAME} planner --ros-args --params-file config/planner.yaml',
        f'{NODE_NAME}:',
        '  ros__parameters:',
    ]
    for spec in PARAMETERS:
        lines.extend('    # ' + line for line in textwrap.wrap(_comment(spec), width=89))
        lines.append(f'    {spec.name}: {yaml_scalar(spec, spec.default)}')
    return '\n'.join(lines) + '\n'


def _markdown_default(spec: ParameterSpec) -> str:
    """Format the default value as shown in the README table."""
    if spec.kind == 'double_array':
        return '`[' + ', '.join(_number(v) for v in spec.default) + ']`'
    if spec.kind == 'bool':
        return '`true`' if spec.default else '`false`'
    if spec.kind == 'string':
        return f'`{spec.default}`'
    return f'`{_number(spec.default, spec.kind == "integer")}`'


def markdown_table() -> str:
    """
    Build the README's parameter table (Markdown), one row per parameter.

    Returns
    -------
    str
        A table with name, type, default, unit, constraints and description.

    """
    def cell(text: str) -> str:
        return text.replace('|', '\\|')

    lines = [
        '| Parameter | Type | Default | Unit | Constraints | Description |',
        '|---|---|---|---|---|---|',
    ]
    for spec in PARAMETERS:
        constraints = constraints_text(spec, with_unit=False)
        lines.append('| ' + ' | '.join([
            f'`{spec.name}`', spec.kind, _markdown_default(spec), cell(spec.unit or '-'),
            cell(constraints or '-'), cell(spec.description)]) + ' |')
    return '\n'.join(lines) + '\n'


def replace_readme_block(text: str, table: Optional[str] = None) -> str:
    """
    Put the parameter table between the README's marker lines.

    Parameters
    ----------
    text : str
        README content holding the lines :data:`README_BEGIN` and :data:`README_END`.
    table : str, optional
        The table; :func:`markdown_table` by default.

    Returns
    -------
    str
        The README with the block replaced.

    Raises
    ------
    ValueError
        If the markers are missing or out of order.

    """
    table = markdown_table() if table is None else table
    begin = text.find(README_BEGIN)
    end = text.find(README_END)
    if begin < 0 or end < begin:
        raise ValueError(f'README needs the lines {README_BEGIN} and {README_END}')
    head = text[:begin + len(README_BEGIN)]
    return head + '\n' + table + text[end:]


def readme_block(text: str) -> str:
    """
    Return the text between the README's marker lines (without the markers).

    Parameters
    ----------
    text : str
        README content.

    Returns
    -------
    str
        The block, starting after the begin marker's newline.

    Raises
    ------
    ValueError
        If the markers are missing or out of order.

    """
    begin = text.find(README_BEGIN)
    end = text.find(README_END)
    if begin < 0 or end < begin:
        raise ValueError(f'README needs the lines {README_BEGIN} and {README_END}')
    return text[begin + len(README_BEGIN):end].lstrip('\n')


def main(argv: Optional[Sequence[str]] = None) -> int:
    """
    Print or update the files generated from the schema.

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (``--yaml``, ``--markdown`` or ``--update DIR``).

    Returns
    -------
    int
        Exit code.

    """
    parser = argparse.ArgumentParser(
        prog='python -m apf_dwa_planner.parameters',
        description='Generate config/planner.yaml and the README parameter table from the '
                    'parameter schema.')
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument('--yaml', action='store_true', help='print config/planner.yaml')
    group.add_argument('--markdown', action='store_true', help='print the README table')
    group.add_argument('--update', metavar='DIR',
                       help='rewrite DIR/config/planner.yaml and the block in DIR/README.md')
    args = parser.parse_args(argv)
    if args.yaml:
        sys.stdout.write(yaml_text())
    elif args.markdown:
        sys.stdout.write(markdown_table())
    else:
        config_path = os.path.join(args.update, 'config', 'planner.yaml')
        with open(config_path, 'w', encoding='utf-8') as stream:
            stream.write(yaml_text())
        readme_path = os.path.join(args.update, 'README.md')
        with open(readme_path, encoding='utf-8') as stream:
            text = stream.read()
        with open(readme_path, 'w', encoding='utf-8') as stream:
            stream.write(replace_readme_block(text))
        print(f'wrote {config_path} and the parameter table in {readme_path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
