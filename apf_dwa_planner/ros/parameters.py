"""
The node's parameters: the one schema, its validation and the snapshot plans use.

:data:`ALL_PARAMETERS` holds every parameter of the ``apf_dwa_planner`` node, in order: the
core's :data:`~apf_dwa_planner.core.CORE_PARAMETERS` (one row per
:class:`~apf_dwa_planner.core.PlannerConfig` field, same names), then the node's own rows
:data:`NODE_PARAMETERS`. :class:`~apf_dwa_planner.ros.parameter_owner.NodeParameters`
declares them on a node (with descriptors for ``ros2 param describe``), validates every
proposed set once with :func:`build_settings`, and applies it at once or rejects it with a
reason and changes nothing; :class:`NodeSettings` is the snapshot in force.
``config/planner.yaml`` and the README's table are generated from the schema by
:mod:`apf_dwa_planner.tools.paramdoc`.

Validation runs once per set: :func:`coerce` widens what ROS typed narrowly, the ROS-level
rules and the node rows' rules of :func:`value_problem` judge each new value, and
:func:`build_settings` hands the core's values to :class:`PlannerConfig`, whose
:meth:`ParameterSpec.check` and cross-field rules are the only ones for the core rows.
"""

from __future__ import annotations

import array
import dataclasses
from dataclasses import dataclass
from typing import Dict, FrozenSet, Mapping, Optional, Tuple

from apf_dwa_planner.core import CORE_PARAMETERS
from apf_dwa_planner.core import METHODS
from apf_dwa_planner.core import ParameterSpec
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.geometry import as_point
from apf_dwa_planner.core.grid import DEFAULT_OCCUPIED_THRESHOLD
from apf_dwa_planner.ros.descriptors import constraints_text
from apf_dwa_planner.ros.descriptors import descriptor
from apf_dwa_planner.ros.descriptors import format_number
from apf_dwa_planner.ros.descriptors import ros_type
import numpy as np
import numpy.typing as npt
from rclpy.parameter import Parameter

FloatArray = npt.NDArray[np.float64]
Value = object
"""A parameter value as ROS delivers it (bool, int, float, str, sequence, or ``None``)."""

NODE_NAME = 'apf_dwa_planner'
"""Name of the node, and the top-level key of ``config/planner.yaml``."""

NODE_PARAMETERS: Tuple[ParameterSpec, ...] = (
    ParameterSpec(
        'frame_id', 'string', 'map',
        'Frame of goals, start, obstacle markers and paths; goals in another frame are '
        'refused (FRAME_MISMATCH), an empty frame is taken as this one',
        read_only=True),
    ParameterSpec(
        'start', 'double_array', (0.0, 0.0),
        'Start [x, y] of the plans until a pose comes (pose, odom, initialpose); the newest '
        'of these and of a set of start is the start of every plan', 'm'),
    ParameterSpec(
        'static_obstacles', 'double_array', (),
        'Circles always present besides the markers, [x1, y1, r1, x2, y2, r2, ...]', 'm'),
    ParameterSpec(
        'method', 'string', 'improved',
        'Planning method: improved (APF with the escape from local minima, see escape) or '
        'classic (plain APF, fails at a local minimum)', choices=tuple(METHODS)),
    ParameterSpec(
        'replan_on_obstacle_change', 'bool', True,
        'Replan to the active goal and publish again when the obstacles (markers, '
        'static_obstacles, the map) change'),
    ParameterSpec(
        'occupied_threshold', 'integer', DEFAULT_OCCUPIED_THRESHOLD,
        'A cell of the map (nav_msgs/OccupancyGrid on map) whose occupancy value (0..100, '
        'percent) is at or above this is an obstacle; below it the cell is free',
        minimum=1, maximum=100),
    ParameterSpec(
        'unknown_is_obstacle', 'bool', True,
        'Whether the unknown cells (-1) of the map are obstacles; false (the setting for '
        'exploration): they are free, except those that touch an occupied cell (the hidden '
        'side of a wall)'),
    ParameterSpec(
        'pose_timeout', 'double', 1.0,
        'Once a pose stream (pose, odom) has been seen, a start older than this is not used: '
        'the plan ends START_UNKNOWN; 0: no limit', 's', minimum=0.0, maximum=3600.0),
    ParameterSpec(
        'replan_period', 'double', 1.0,
        'Replan the active goal from the newest pose every this many s while a pose stream '
        'is fresh; 0: only on events (goal, obstacle or map change)', 's', minimum=0.0,
        maximum=3600.0),
    ParameterSpec(
        'replan_hysteresis', 'double', 0.1,
        'While a pose stream is fresh, a replan replaces the published path only when the '
        'current one (trimmed at the robot) is blocked or the new one is shorter by more '
        'than this share of the rest of the current one', minimum=0.0, maximum=1.0),
    ParameterSpec(
        'arrival_tolerance', 'double', 0.25,
        'The first pose this close to the goal ends it: result ARRIVED, empty paths, no more '
        'replans', 'm', minimum=0.0, maximum=1000.0),
    ParameterSpec(
        'planning_markers', 'bool', True,
        'Publish planning_markers (local minima, escape segments, hit points) after each '
        'plan'),
)
"""Rows of the parameters that belong to the node, not to the planning core."""

ALL_PARAMETERS: Tuple[ParameterSpec, ...] = tuple(CORE_PARAMETERS) + NODE_PARAMETERS
"""Every parameter of the node, in order: the core's rows, then the node's."""

SPECS: Dict[str, ParameterSpec] = {spec.name: spec for spec in ALL_PARAMETERS}
"""Schema rows by parameter name."""

CORE_NAMES: FrozenSet[str] = frozenset(spec.name for spec in CORE_PARAMETERS)
"""Names of the parameters that are :class:`PlannerConfig` fields."""

__all__ = [
    'ALL_PARAMETERS', 'CORE_NAMES', 'NODE_NAME', 'NODE_PARAMETERS',
    'NodeSettings', 'ParameterError', 'SPECS', 'build_settings', 'coerce',
    'constraints_text', 'default_values', 'descriptor', 'format_number', 'ros_type',
    'to_parameter', 'value_problem']


class ParameterError(ValueError):
    """A parameter value, or a combination of values, that the node does not accept."""


@dataclass(frozen=True)
class NodeSettings:
    """
    A validated, complete parameter set of the node: the snapshot plans use.

    Attributes
    ----------
    config : PlannerConfig
        The core's parameters.
    frame_id : str
        Planning frame.
    start : tuple of float
        Start ``(x, y)`` in m given by the parameter ``start``.
    static_obstacles : ndarray, shape (N, 3)
        Circles ``(x, y, r)`` in m from the parameter ``static_obstacles`` (read-only).
    method : str
        ``'improved'`` or ``'classic'``.
    replan_on_obstacle_change : bool
        Whether an obstacle change (markers, ``static_obstacles``, the map) triggers a
        replan to the active goal.
    occupied_threshold : int
        A map cell whose value is at or above it is an obstacle (1..100).
    unknown_is_obstacle : bool
        Whether unknown map cells (-1) are obstacles.
    pose_timeout : float
        Oldest start in s used once a pose stream has been seen; 0 for no limit.
    replan_period : float
        Period in s of the replans from the newest pose; 0 for none.
    replan_hysteresis : float
        Share of the current path's rest by which a replan must be shorter to replace it.
    arrival_tolerance : float
        Distance in m from the goal at which a pose ends the goal (``ARRIVED``).
    planning_markers : bool
        Whether ``planning_markers`` are published.

    """

    config: PlannerConfig
    frame_id: str
    start: Tuple[float, float]
    static_obstacles: FloatArray = dataclasses.field(compare=False)
    method: str
    replan_on_obstacle_change: bool
    occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD
    unknown_is_obstacle: bool = True
    pose_timeout: float = 1.0
    replan_period: float = 1.0
    replan_hysteresis: float = 0.1
    arrival_tolerance: float = 0.25
    planning_markers: bool = True

    def _key(self) -> Tuple[object, ...]:
        """Every field but the obstacle array, for comparisons."""
        return tuple(getattr(self, f.name) for f in dataclasses.fields(self)
                     if f.name != 'static_obstacles')

    @property
    def map_rule(self) -> Tuple[int, bool]:
        """Return how map cells become obstacles: ``(occupied_threshold, unknown_is_obstacle)``."""
        return (self.occupied_threshold, self.unknown_is_obstacle)

    def __eq__(self, other: object) -> bool:
        """Compare every field, the obstacle arrays by value."""
        if not isinstance(other, NodeSettings):
            return NotImplemented
        return self._key() == other._key() and np.array_equal(
            self.static_obstacles, other.static_obstacles)

    __hash__ = None  # type: ignore[assignment]


def _is_real(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def coerce(spec: ParameterSpec, value: Value) -> Value:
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
    value : object
        The value as ROS delivered it.

    Returns
    -------
    object
        The widened value, or ``value`` itself.

    """
    if spec.kind == 'double' and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if spec.kind == 'double_array':
        if value is None:
            return ()
        if isinstance(value, (list, tuple, array.array, np.ndarray)):
            items = list(value)
            if all(_is_real(v) for v in items):
                return tuple(float(v) for v in items)
    return value


def _type_name(value: Value) -> str:
    """Name of a value's parameter type for messages."""
    try:
        return Parameter.Type.from_parameter_value(value).name.lower()
    except TypeError:
        return type(value).__name__


def value_problem(spec: ParameterSpec, value: Value) -> Optional[str]:
    """
    Return why a single (coerced) value is not allowed, as far as the node judges it.

    Every row: the type ROS delivered must fit (no string or list for a number; arrays
    hold real numbers, not bools, bytes or strings). Node rows: the row's
    :meth:`ParameterSpec.check`, and ``frame_id`` is not empty, ``start`` is a point and
    ``static_obstacles`` are circles the core accepts (within +-``MAX_COORDINATE`` = 1e9 m,
    radii > 0); ``occupied_threshold`` is an integer in 1..100 (its row's range: 0 would make
    every free cell an obstacle), the bools are bools and the other numbers lie in their
    rows' ranges. The core rows' ranges
    and cross-field rules are :class:`PlannerConfig`'s, applied by :func:`build_settings`.

    Parameters
    ----------
    spec : ParameterSpec
        The row.
    value : object
        Candidate value after :func:`coerce`.

    Returns
    -------
    str or None
        A message naming the parameter and the value, or ``None``.

    """
    if spec.kind in ('double', 'integer') and isinstance(
            value, (str, list, tuple, array.array)):
        return f'{spec.name} must be a {spec.kind}, got {_type_name(value)} {value!r}'
    if spec.kind == 'double_array' and isinstance(value, (list, tuple)) and any(
            isinstance(v, (bool, bytes, str)) for v in value):
        # coerce() widens every list of real numbers to floats; what is left is a bool,
        # byte or string array, which float() would otherwise quietly accept.
        return (f'{spec.name} must be a list of numbers, got {_type_name(list(value))} '
                f'{list(value)!r}')
    if spec.name in CORE_NAMES:
        return None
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
            circles = np.asarray(value, dtype=np.float64)
            if circles.size % 3:
                return (f'static_obstacles must be a multiple of 3 numbers [x, y, r, ...], '
                        f'got {circles.size} values')
            as_obstacles(circles.reshape(-1, 3))
    except ValueError as error:
        return f'static_obstacles: {error}' if spec.name == 'static_obstacles' else str(error)
    return None


def default_values() -> Dict[str, Value]:
    """Return every parameter at its schema default (tuples for arrays), by name."""
    return {spec.name: spec.default for spec in ALL_PARAMETERS}


def to_parameter(spec: ParameterSpec, value: Value) -> Parameter:
    """
    Typed ROS parameter for a valid schema value (also for empty arrays).

    Parameters
    ----------
    spec : ParameterSpec
        The row.
    value : object
        A valid value (tuples for arrays).

    Returns
    -------
    rclpy.parameter.Parameter
        With the row's ROS type: a list of floats for arrays, a float for doubles.

    """
    if spec.kind == 'double_array':
        value = [float(v) for v in value]  # type: ignore[attr-defined]
    elif spec.kind == 'double':
        value = float(value)  # type: ignore[arg-type]
    return Parameter(spec.name, ros_type(spec), value)


def build_settings(values: Mapping[str, Value], changed: Optional[FrozenSet[str]] = None,
                   base: Optional[NodeSettings] = None) -> NodeSettings:
    """
    Validate a complete parameter set and build its snapshot.

    Parameters
    ----------
    values : mapping of str to object
        A (coerced) value for every name of :data:`ALL_PARAMETERS`; others are ignored.
    changed : frozenset of str, optional
        The names whose values are new; every name when omitted. Only these are judged by
        :func:`value_problem` (the others were, when they were set).
    base : NodeSettings, optional
        The settings in force; the new :class:`PlannerConfig` is then derived from
        ``base.config`` with :func:`dataclasses.replace` (changed core fields only).

    Returns
    -------
    NodeSettings
        The validated snapshot.

    Raises
    ------
    ParameterError
        With a message naming the parameter and value, or the fields of a broken
        cross-field rule.

    """
    for spec in ALL_PARAMETERS:
        if spec.name not in values:
            raise ParameterError(f'{spec.name} has no value')
        if changed is None or spec.name in changed:
            problem = value_problem(spec, values[spec.name])
            if problem is not None:
                raise ParameterError(problem)
    core = {spec.name: values[spec.name] for spec in CORE_PARAMETERS}
    try:
        if base is None:
            config = PlannerConfig(**core)  # type: ignore[arg-type]
        else:
            new = {name: v for name, v in core.items() if getattr(base.config, name) != v}
            config = (dataclasses.replace(base.config, **new)  # type: ignore[arg-type]
                      if new else base.config)
    except ValueError as error:
        raise ParameterError(str(error)) from None
    start = values['start']
    obstacles = np.array(values['static_obstacles'], dtype=np.float64).reshape(-1, 3)
    obstacles.setflags(write=False)
    return NodeSettings(
        config=config, frame_id=str(values['frame_id']),
        start=(float(start[0]), float(start[1])),  # type: ignore[index]
        static_obstacles=obstacles, method=str(values['method']),
        replan_on_obstacle_change=bool(values['replan_on_obstacle_change']),
        occupied_threshold=int(values['occupied_threshold']),  # type: ignore[call-overload]
        unknown_is_obstacle=bool(values['unknown_is_obstacle']),
        pose_timeout=float(values['pose_timeout']),  # type: ignore[arg-type]
        replan_period=float(values['replan_period']),  # type: ignore[arg-type]
        replan_hysteresis=float(values['replan_hysteresis']),  # type: ignore[arg-type]
        arrival_tolerance=float(values['arrival_tolerance']),  # type: ignore[arg-type]
        planning_markers=bool(values['planning_markers']))
