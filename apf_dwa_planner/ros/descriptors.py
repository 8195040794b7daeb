"""
How the parameter schema is shown: ROS descriptors and the plain-text constraints.

:func:`descriptor` gives what ``ros2 param describe`` prints (type, description with unit,
range, read-only flag); :func:`constraints_text` is also the constraints column of
``config/planner.yaml`` and the README table (:mod:`apf_dwa_planner.tools.paramdoc`).
"""

from __future__ import annotations

import math
from typing import Dict

from apf_dwa_planner.core import ParameterSpec
from rcl_interfaces.msg import FloatingPointRange
from rcl_interfaces.msg import IntegerRange
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.parameter import Parameter

ARRAY_SHAPES: Dict[str, str] = {
    'world_bounds': 'empty, or [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax',
    'start': 'two finite numbers [x, y]',
    'static_obstacles': 'a multiple of 3 numbers, every radius > 0',
}
"""The shape rule of each double-array parameter, in words."""

_ROS_TYPES = {
    'bool': Parameter.Type.BOOL,
    'integer': Parameter.Type.INTEGER,
    'double': Parameter.Type.DOUBLE,
    'string': Parameter.Type.STRING,
    'double_array': Parameter.Type.DOUBLE_ARRAY,
}

_INT64_MIN = -(2 ** 63)
_INT64_MAX = 2 ** 63 - 1


def ros_type(spec: ParameterSpec) -> Parameter.Type:
    """Return the ROS parameter type of a schema row (``BOOL``, ``DOUBLE_ARRAY``, ...)."""
    return _ROS_TYPES[spec.kind]


def format_number(value: float, integer: bool = False) -> str:
    """Format a bound or default compactly (``5``, ``0.1``, ``1e-09``, ``10000000``)."""
    return str(int(value)) if integer else f'{value:g}'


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
    low = None if spec.minimum is None else format_number(spec.minimum, integer)
    high = None if spec.maximum is None else format_number(spec.maximum, integer)
    if low is not None and high is not None:
        parts.append(f'{low} to {high}{unit}')
    elif low is not None:
        parts.append(f'>= {low}{unit}')
    elif high is not None:
        parts.append(f'<= {high}{unit}')
    if spec.choices:
        parts.append('one of: ' + ', '.join(spec.choices))
    if spec.name in ARRAY_SHAPES:
        parts.append(ARRAY_SHAPES[spec.name])
    if spec.read_only:
        parts.append('read only (set at start-up)')
    return '; '.join(parts)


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
        name=spec.name, type=ros_type(spec).value, description=f'{spec.description}{unit}',
        additional_constraints=constraints_text(spec), read_only=spec.read_only,
        dynamic_typing=False)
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
