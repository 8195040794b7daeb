"""
The owner of the node's parameters: declares the schema's rows, judges every set, applies it.

:class:`NodeParameters` declares every row of
:data:`~apf_dwa_planner.ros.parameters.ALL_PARAMETERS` on a node (descriptors for ``ros2
param describe``), validates every proposed set once
(:func:`~apf_dwa_planner.ros.parameters.build_settings`), and applies it at once or rejects it
with a reason and changes nothing; :attr:`NodeParameters.settings` is the snapshot in force.
"""

from __future__ import annotations

from typing import Any, Callable, Dict, FrozenSet, List, Optional, Tuple

from apf_dwa_planner.core import ParameterSpec
from apf_dwa_planner.ros.descriptors import descriptor
from apf_dwa_planner.ros.parameters import ALL_PARAMETERS
from apf_dwa_planner.ros.parameters import build_settings
from apf_dwa_planner.ros.parameters import coerce
from apf_dwa_planner.ros.parameters import NodeSettings
from apf_dwa_planner.ros.parameters import ParameterError
from apf_dwa_planner.ros.parameters import SPECS
from apf_dwa_planner.ros.parameters import to_parameter
from apf_dwa_planner.ros.parameters import Value
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
from rcl_interfaces.srv import SetParameters
from rcl_interfaces.srv import SetParametersAtomically
from rclpy.node import Node
from rclpy.parameter import Parameter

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
        self._given = self._start_up_names(node)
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

    def given_at_start_up(self, name: str) -> bool:
        """Whether a start-up value (params file, ``-p``, overrides) was given for ``name``."""
        return name in self._given

    def unknown_overrides(self) -> List[str]:
        """Return the start-up parameters given for the node that no row declares (typos)."""
        return sorted(name for name in self._given if name not in SPECS
                      and name != 'use_sim_time' and not name.startswith('qos_overrides.'))

    @staticmethod
    def _start_up_names(node: Node) -> FrozenSet[str]:
        """
        Return the names of every start-up value given for the node, declared or not.

        rclpy (Jazzy) has no public way to list them: ``Node`` keeps the params files' and
        ``-p`` values merged with the constructor's ``parameter_overrides`` in the private
        ``_parameter_overrides`` (its public ``get_parameter*`` calls see declared
        parameters only, and ``automatically_declare_parameters_from_overrides`` would
        declare the typos too). So this one place reads the private dict, and an rclpy
        without it gives no names (no typo warning, no "given at start-up").
        """
        return frozenset(getattr(node, '_parameter_overrides', {}))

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
