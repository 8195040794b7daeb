"""
The node's parameters: the schema and the one class that owns them on a node.

:data:`ALL_PARAMETERS` holds every parameter of the ``apf_dwa_planner`` node, in order: the
core's :data:`~apf_dwa_planner.core.CORE_PARAMETERS` (one row per
:class:`~apf_dwa_planner.core.PlannerConfig` field, same names), then the node's own rows
:data:`NODE_PARAMETERS`. :class:`NodeParameters` declares them on a node (with descriptors
for ``ros2 param describe``), validates every proposed set once, and applies it at once or
rejects it with a reason and changes nothing; :attr:`NodeParameters.settings` is the
snapshot in force. ``config/planner.yaml`` and the README's table are generated from the
schema by :mod:`apf_dwa_planner.tools.paramdoc`.

Validation runs once per set: :func:`coerce` widens what ROS typed narrowly, the ROS-level
rules and the node rows' rules of :func:`value_problem` judge each new value, and
:func:`build_settings` hands the core's values to :class:`PlannerConfig`, whose
:meth:`ParameterSpec.check` and cross-field rules are the only ones for the core rows.
"""

from __future__ import annotations

import array
import dataclasses
from dataclasses import dataclass
from typing import Any, Callable, Dict, FrozenSet, List, Mapping, Optional, Tuple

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
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import SetParameters
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.node import Node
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
        'Start [x, y] of every plan; initialpose overrides it, and so does a later set',
        'm'),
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
        'Whether the unknown cells (-1) of the map are obstacles; false: they are free'),
)
"""Rows of the parameters that belong to the node, not to the planning core."""

ALL_PARAMETERS: Tuple[ParameterSpec, ...] = tuple(CORE_PARAMETERS) + NODE_PARAMETERS
"""Every parameter of the node, in order: the core's rows, then the node's."""

SPECS: Dict[str, ParameterSpec] = {spec.name: spec for spec in ALL_PARAMETERS}
"""Schema rows by parameter name."""

CORE_NAMES: FrozenSet[str] = frozenset(spec.name for spec in CORE_PARAMETERS)
"""Names of the parameters that are :class:`PlannerConfig` fields."""

__all__ = [
    'ALL_PARAMETERS', 'CORE_NAMES', 'NODE_NAME', 'NODE_PARAMETERS', 'NodeParameters',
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

    """

    config: PlannerConfig
    frame_id: str
    start: Tuple[float, float]
    static_obstacles: FloatArray = dataclasses.field(compare=False)
    method: str
    replan_on_obstacle_change: bool
    occupied_threshold: int = DEFAULT_OCCUPIED_THRESHOLD
    unknown_is_obstacle: bool = True

    def _key(self) -> Tuple[object, ...]:
        """Every field but the obstacle array, for comparisons."""
        return (self.config, self.frame_id, self.start, self.method,
                self.replan_on_obstacle_change, self.occupied_threshold,
                self.unknown_is_obstacle)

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
    every free cell an obstacle) and ``unknown_is_obstacle`` a bool. The core rows' ranges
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
        unknown_is_obstacle=bool(values['unknown_is_obstacle']))


ChangeCallback = Callable[[NodeSettings, NodeSettings, FrozenSet[str]], None]
"""Called with the old settings, the new ones and the names set, after each applied set."""


class NodeParameters:
    """
    The owner of the schema's parameters on one node.

    Declares every row of :data:`ALL_PARAMETERS` with its descriptor, from the start-up
    values (params files, ``-p``, ``parameter_overrides``) widened by :func:`coerce`; then
    judges every set (``ros2 param set``, the parameter services, ``node.set_parameters``)
    once, before ROS's own type and range checks could answer with a message that does not
    name the parameter: a valid set is applied at once (:attr:`settings`, then
    ``on_change``), an invalid one is rejected with the reason and changes nothing.

    Parameters
    ----------
    node : rclpy.node.Node
        The node to declare the parameters on.
    on_change : callable, optional
        Called as ``on_change(old, new, names)`` after a set was applied.

    Raises
    ------
    ParameterError
        When a start-up value, or the start-up set, is invalid.

    """

    def __init__(self, node: Node, on_change: Optional[ChangeCallback] = None) -> None:
        self._node = node
        self._on_change = on_change
        values = {spec.name: self._initial_value(spec) for spec in ALL_PARAMETERS}
        self._settings = build_settings(values)
        self._values = values
        for spec in ALL_PARAMETERS:
            value = values[spec.name]
            if spec.kind == 'double_array' and not value:
                # An empty list has no element type: declare the type, then set the value.
                node.declare_parameter(spec.name, Parameter.Type.DOUBLE_ARRAY,
                                       descriptor(spec), ignore_override=True)
                node.set_parameters([to_parameter(spec, value)])
            else:
                node.declare_parameter(spec.name, to_parameter(spec, value).value,
                                       descriptor(spec), ignore_override=True)
        # The verdict of the set in progress: new values and settings, or the reason.
        self._proposal: Optional[Tuple[Dict[str, Value], NodeSettings]] = None
        self._rejection: Optional[str] = None
        node.add_pre_set_parameters_callback(self._judge)
        node.add_on_set_parameters_callback(self._verdict)
        node.add_post_set_parameters_callback(self._apply)
        self._guard_services()

    @property
    def settings(self) -> NodeSettings:
        """Return the validated snapshot in force (:class:`PlannerConfig` and node settings)."""
        return self._settings

    @property
    def values(self) -> Dict[str, Value]:
        """Return the values in force by name (tuples for arrays)."""
        return dict(self._values)

    def unknown_overrides(self) -> List[str]:
        """Return the start-up parameters given for the node that no row declares (typos)."""
        # rclpy keeps the start-up overrides here and ignores those that are never declared.
        given = getattr(self._node, '_parameter_overrides', {})
        return sorted(name for name in given if name not in SPECS and name != 'use_sim_time'
                      and not name.startswith('qos_overrides.'))

    def _initial_value(self, spec: ParameterSpec) -> Value:
        """
        Return the start-up value of a row, widened; the default when none was given.

        Declares the parameter with dynamic typing so that any override is read whatever
        its type, then undeclares it, so that a value of another type can be widened or
        rejected with the schema's message before the typed declaration.
        """
        node = self._node
        given = node.declare_parameter(
            spec.name, None, ParameterDescriptor(dynamic_typing=True)).value
        node.undeclare_parameter(spec.name)
        return spec.default if given is None else coerce(spec, given)

    def _judge(self, parameters: List[Parameter]) -> List[Parameter]:
        """
        Pre-set callback: widen the schema's values and judge the whole set, once.

        ROS checks type and range after this and before the on-set callback, with its own
        messages; so a rejected value is swapped for the current one here (which passes
        ROS's checks) and the reason waits for :meth:`_verdict`.
        """
        self._proposal, self._rejection = None, None
        changes = {p.name: coerce(SPECS[p.name], p.value) for p in parameters
                   if p.name in SPECS and p.type_ != Parameter.Type.NOT_SET}
        if not changes:
            return parameters
        values = dict(self._values, **changes)
        try:
            settings = build_settings(values, frozenset(changes), self._settings)
        except ParameterError as error:
            self._rejection = str(error)
            return [self._node.get_parameter(p.name) if p.name in changes else p
                    for p in parameters]
        self._proposal = (values, settings)
        return [to_parameter(SPECS[p.name], changes[p.name]) if p.name in changes else p
                for p in parameters]

    def _verdict(self, parameters: List[Parameter]) -> SetParametersResult:
        """On-set callback: return the verdict of :meth:`_judge`."""
        if self._rejection is not None:
            reason, self._rejection = self._rejection, None
            return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _apply(self, parameters: List[Parameter]) -> None:
        """Post-set callback: swap in the settings judged valid, then tell ``on_change``."""
        if self._proposal is None:
            return
        (values, settings), self._proposal = self._proposal, None
        old, self._values, self._settings = self._settings, values, settings
        names = frozenset(p.name for p in parameters if p.name in SPECS)
        self._node.get_logger().info('parameters set: ' + ', '.join(
            f'{n}={values[n]!r}' for n in sorted(names)))
        if self._on_change is not None:
            self._on_change(old, settings, names)

    def _guard_services(self) -> None:
        """
        Answer a malformed set-parameters request with a rejection instead of an exception.

        rclpy's own parameter services raise on a ``ParameterValue`` of unknown type (``99
        is not a valid Parameter.Type``) inside the executor and leave the request
        unanswered. The guard catches that, logs one warning line naming the problem, and
        answers every parameter of the request as not set, with the reason.
        """
        logger = self._node.get_logger()

        # rclpy's service callbacks take and return its untyped request/response messages.
        def guarded(callback: Callable[[Any, Any], Any],
                    atomic: bool) -> Callable[[Any, Any], Any]:
            def serve(request: Any, response: Any) -> Any:
                try:
                    return callback(request, response)
                except (ValueError, TypeError) as error:
                    reason = f'malformed request: {error}'
                    logger.warning(f'set_parameters refused a {reason}')
                    refusal = SetParametersResult(successful=False, reason=reason)
                    if atomic:
                        response.result = refusal
                    else:
                        response.results = [refusal for _ in request.parameters]
                    return response
            return serve

        for service in self._node.services:
            if service.srv_type in (SetParameters, SetParametersAtomically):
                service.callback = guarded(service.callback,
                                           service.srv_type is SetParametersAtomically)
