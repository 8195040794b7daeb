"""
The ROS 2 node ``apf_dwa_planner``: goals and obstacle markers in, paths and status out.

The node holds the planning core by composition: it converts messages
(:mod:`apf_dwa_planner.conversions`), keeps the state (current start, obstacle store, active
goal, validated settings) and reports; every plan is one call of
:func:`apf_dwa_planner.core.plan`. The interface (all names relative, so they remap):

========================  ===========================================  =====================
name                      type                                         QoS
========================  ===========================================  =====================
sub ``goal_pose``         geometry_msgs/PoseStamped                    reliable, volatile, 1
sub ``initialpose``       geometry_msgs/PoseWithCovarianceStamped      reliable, volatile, 1
sub ``obstacles``         visualization_msgs/MarkerArray               two subscriptions,
                                                                       reliable, 10 each:
                                                                       transient local and
                                                                       volatile
pub ``raw_path``          nav_msgs/Path                                reliable, transient
                                                                       local, 1
pub ``optimized_path``    nav_msgs/Path                                same
pub ``planning_status``   diagnostic_msgs/DiagnosticArray              same
srv ``plan``              nav_msgs/srv/GetPlan
========================  ===========================================  =====================

Choices where the requirements are silent (see ``apf_dwa_msgs_notes/README.md``):

* Obstacles: a transient-local subscription does not match a volatile publisher, and a
  volatile one does not receive what a latched publisher sent before it joined, so the node
  subscribes twice, once with each durability. A transient-local publisher then reaches both
  subscriptions; the store is idempotent per ``(ns, id)``, so a duplicate array changes
  nothing and triggers no replan (a byte-identical copy right after the original is even
  skipped before deserialization, which costs about 50 us per marker in rclpy). The
  incompatible-QoS event of the transient-local subscription with volatile publishers is
  expected and logged at DEBUG only.
* Bursts: ``goal_pose`` has depth 1, so goals that arrive while the node plans replace each
  other in the queue; the node always plans the newest goal and never queues unboundedly
  (older goals that were never taken get no status). Plans take milliseconds, so one
  single-threaded executor serves everything. Subscriptions are created obstacles first,
  then ``initialpose``, then ``goal_pose``: the executor serves ready ones in that order, so
  obstacles and a start that arrived with a goal are applied before it is planned.
* Shutdown: SIGINT and SIGTERM end the process with exit code 0, also during a plan (an
  error raised because the context was shut down mid-callback counts as a clean exit).
  Any other error raised in a callback (for example by rclpy's parameter service for a
  request with an unknown parameter type) is logged as one error line and skipped: the
  process keeps serving.
* Goals: NaN or infinite values are refused (``INVALID_GOAL``); the orientation is not used
  for planning, so any finite quaternion is accepted: a non-normalised one is normalised for
  the last pose, a zero one makes the last pose face along the path, and the status message
  says so. An empty ``header.frame_id`` is taken as ``frame_id`` (the message says so); any
  other frame is refused (``FRAME_MISMATCH``). A refused goal clears the active goal.
* Outputs: on success both paths and the status; on any failure both paths are published
  empty (same header) so that RViz and late subscribers never keep a stale plan that could
  be taken for a plan to the new goal. Pose orientations face along the path; the last pose
  takes the goal's orientation.
* Replanning: the active goal is the last goal that passed the input checks (successful or
  not: a goal that was occupied may become free). An obstacle change (markers or the
  parameter ``static_obstacles``) replans to it when ``replan_on_obstacle_change`` is true;
  the replan's outputs carry the goal's stamp. ``initialpose`` and other parameter changes
  apply to the next plan without replanning.
* ``plan`` service: plans with the current obstacles, publishes one ``planning_status``
  (with ``trigger`` = ``service``) but no paths, and does not change the active goal;
  ``request.tolerance`` is ignored (the planner reaches the goal exactly). An invalid
  request start is reported as ``INVALID_GOAL`` (the request is invalid).
* Parameters: ROS types are widened where harmless (an integer for a double, an integer or
  empty list for a double array), so ``ros2 param set /apf_dwa_planner k_att 5`` works.
  Every set is validated as a whole (single values and the core's cross-field rules) and
  applied at once to the next plan, or rejected with a reason naming the parameter and
  value. A bad value at start-up ends the process with one error line and exit code 1.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import re
import signal
import sys
import traceback
from typing import Any, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.conversions import MarkerStore
from apf_dwa_planner.conversions import orientation_note
from apf_dwa_planner.conversions import path_to_msg
from apf_dwa_planner.conversions import pose_problem
from apf_dwa_planner.conversions import pose_xy
from apf_dwa_planner.conversions import stamp_is_zero
from apf_dwa_planner.conversions import status_array
from apf_dwa_planner.conversions import unit_quaternion
from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.parameters import coerce
from apf_dwa_planner.parameters import descriptor
from apf_dwa_planner.parameters import NODE_NAME
from apf_dwa_planner.parameters import NodeSettings
from apf_dwa_planner.parameters import ParameterError
from apf_dwa_planner.parameters import PARAMETERS
from apf_dwa_planner.parameters import settings_from_values
from apf_dwa_planner.parameters import SPECS
from apf_dwa_planner.parameters import to_parameter
from apf_dwa_planner.parameters import to_ros_value
from apf_dwa_planner.parameters import value_problem
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import PoseWithCovarianceStamped
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.msg import SetParametersResult
import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.executors import SingleThreadedExecutor
from rclpy.logging import get_logger
from rclpy.logging import get_logger_level
from rclpy.logging import LoggingSeverity
from rclpy.logging import set_logger_level
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

OBSTACLE_DEPTH = 10
"""History depth of each obstacle subscription (incremental arrays beyond it are lost)."""

OUTPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""QoS of ``raw_path``, ``optimized_path`` and ``planning_status`` (latched, last one)."""

GOAL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
"""QoS of ``goal_pose`` and ``initialpose``: matches RViz tools and ``ros2 topic pub``."""

OBSTACLE_LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=OBSTACLE_DEPTH,
                                  reliability=ReliabilityPolicy.RELIABLE,
                                  durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""QoS of the obstacle subscription that receives what latched publishers sent earlier."""

OBSTACLE_VOLATILE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=OBSTACLE_DEPTH,
                                   reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.VOLATILE)
"""QoS of the obstacle subscription that matches volatile publishers."""

RESULT_CODES: Tuple[str, ...] = (
    'SUCCESS', 'INVALID_GOAL', 'FRAME_MISMATCH', 'START_OCCUPIED', 'GOAL_OCCUPIED',
    'OUT_OF_BOUNDS', 'NO_VALID_PATH', 'TIMEOUT')
"""Values of the ``result`` key of ``planning_status``."""

WARN_THROTTLE_S = 5.0
"""Smallest interval in s between two warnings about ignored or rejected markers."""


@dataclass(frozen=True)
class ActiveGoal:
    """
    The goal the node last accepted, kept for replanning.

    Attributes
    ----------
    xy : tuple of float
        Goal ``(x, y)`` in m.
    stamp : builtin_interfaces.msg.Time
        The goal's ``header.stamp`` (possibly zero).
    orientation : geometry_msgs.msg.Quaternion or None
        Unit orientation for the last pose, ``None`` to face along the path.
    note : str
        Remarks about the goal message for the status (empty frame, quaternion).

    """

    xy: Tuple[float, float]
    stamp: Time
    orientation: Optional[Quaternion]
    note: str


def _result_code(result: PlanResult) -> str:
    """Return the ``planning_status`` result code of a core result."""
    if result.status is PlanStatus.INVALID_INPUT:
        return 'INVALID_GOAL'
    return str(result.status)


def _format_length(value: float) -> str:
    """Format a length in m for a status value (``nan`` when undefined)."""
    return 'nan' if not math.isfinite(value) else f'{value:.4f}'


def _format_point(xy: Sequence[float]) -> str:
    """Format a point for a status value or a log line."""
    return f'({xy[0]:.3f}, {xy[1]:.3f})'


class PlannerNode(Node):
    """
    ROS 2 node around :func:`apf_dwa_planner.core.plan`.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``,
        ``parameter_overrides``, ``cli_args``, ...).

    Raises
    ------
    ParameterError
        When a parameter given at start-up (params file, ``-p``, overrides) is invalid; the
        node is destroyed before the exception leaves.

    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        _guard_parameter_services(self)
        try:
            self._values, self._settings = self._declare_parameters()
        except ParameterError:
            self.destroy_node()
            raise
        self._start: Tuple[float, float] = self._settings.start
        self._store = MarkerStore(self._settings.frame_id)
        self._obstacles: Optional[np.ndarray] = None
        self._goal: Optional[ActiveGoal] = None
        self._last_obstacle_bytes = b''
        self._rejection: Optional[str] = None
        self._proposed: Optional[Tuple[Dict[str, Any], NodeSettings]] = None

        self.add_pre_set_parameters_callback(self._pre_set_parameters)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._post_set_parameters)

        self._raw_pub = self.create_publisher(Path, 'raw_path', OUTPUT_QOS)
        self._optimized_pub = self.create_publisher(Path, 'optimized_path', OUTPUT_QOS)
        self._status_pub = self.create_publisher(DiagnosticArray, 'planning_status',
                                                 OUTPUT_QOS)
        # The executor serves ready subscriptions in creation order: obstacles and the start
        # that arrived together with a goal are applied before the goal is planned.
        quiet = SubscriptionEventCallbacks(
            incompatible_qos=self._on_incompatible_obstacle_qos, use_default_callbacks=False)
        self.create_subscription(MarkerArray, 'obstacles', self._on_obstacle_bytes,
                                 OBSTACLE_LATCHED_QOS, event_callbacks=quiet, raw=True)
        self.create_subscription(MarkerArray, 'obstacles', self._on_obstacle_bytes,
                                 OBSTACLE_VOLATILE_QOS, raw=True)
        self.create_subscription(PoseWithCovarianceStamped, 'initialpose',
                                 self._on_initial_pose, GOAL_QOS)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, GOAL_QOS)
        self.create_service(GetPlan, 'plan', self._on_plan_service)
        self._warn_unknown_overrides()
        s = self._settings
        self.get_logger().info(
            f'ready: frame {s.frame_id!r}, method {s.method}, start {_format_point(s.start)}, '
            f'{len(s.static_obstacles)} static obstacles')

    def _warn_unknown_overrides(self) -> None:
        """Warn once about given parameters that no schema row declares (a typo, say)."""
        # rclpy keeps the start-up overrides (params files, -p, parameter_overrides) here;
        # it ignores those that are never declared, so a misspelt key would go unnoticed.
        given = getattr(self, '_parameter_overrides', {})
        known = {spec.name for spec in PARAMETERS} | {'use_sim_time'}
        unknown = sorted(name for name in given
                         if name not in known and not name.startswith('qos_overrides.'))
        if unknown:
            self.get_logger().warning(
                f'ignoring unknown parameter(s) {", ".join(unknown)}: not parameters of this '
                f'node (misspelt?); `ros2 param list` shows the known ones')

    # ----------------------------------------------------------------------------------
    # Parameters
    # ----------------------------------------------------------------------------------

    def _initial_value(self, name: str) -> Any:
        """
        Return the start-up value of a parameter as given by the user, or ``None``.

        Declares the parameter with dynamic typing so that any override (params file,
        ``-p``, constructor) is read whatever its type, then undeclares it, so the node can
        widen or reject it with its own message before the typed declaration.
        """
        value = self.declare_parameter(
            name, None, ParameterDescriptor(dynamic_typing=True)).value
        self.undeclare_parameter(name)
        return value

    def _declare_parameters(self) -> Tuple[Dict[str, Any], NodeSettings]:
        """
        Read, validate and declare every parameter of the schema.

        Returns
        -------
        values : dict of str to Any
            Validated values by name.
        settings : NodeSettings
            The settings built from them.

        Raises
        ------
        ParameterError
            Naming the first invalid parameter, or the broken cross-field rule.

        """
        values: Dict[str, Any] = {}
        for spec in PARAMETERS:
            given = self._initial_value(spec.name)
            value = spec.default if given is None else coerce(spec, given)
            problem = value_problem(spec, value)
            if problem is not None:
                raise ParameterError(problem, spec.name)
            values[spec.name] = value
        settings = settings_from_values(values)
        for spec in PARAMETERS:
            value = values[spec.name]
            if spec.kind == 'double_array' and not value:
                # An empty list has no element type; declare the type, then set the value.
                self.declare_parameter(spec.name, Parameter.Type.DOUBLE_ARRAY,
                                       descriptor(spec), ignore_override=True)
                self.set_parameters([to_parameter(spec, value)])
            else:
                self.declare_parameter(spec.name, to_ros_value(spec, value), descriptor(spec),
                                       ignore_override=True)
        return values, settings

    def _pre_set_parameters(self, parameters: List[Parameter]) -> List[Parameter]:
        """
        Widen types and catch single-value problems before ROS checks the descriptors.

        ROS checks type and range before the on-set callback and would answer with its own
        message (a type error without the parameter's name). A value the schema rejects is
        therefore swapped for the current value here, which passes ROS's checks, and the
        schema's reason is kept for :meth:`_on_set_parameters` to return.
        """
        self._rejection = None
        out = []
        for param in parameters:
            spec = SPECS.get(param.name)
            if spec is None or param.type_ == Parameter.Type.NOT_SET:
                out.append(param)
                continue
            value = coerce(spec, param.value)
            problem = value_problem(spec, value)
            if problem is None:
                out.append(to_parameter(spec, value))
                continue
            if self._rejection is None:
                self._rejection = problem
            out.append(self.get_parameter(param.name) if self.has_parameter(param.name)
                       else param)
        return out

    def _on_set_parameters(self, parameters: List[Parameter]) -> SetParametersResult:
        """Validate the whole proposed parameter set; nothing is applied here."""
        self._proposed = None
        if self._rejection is not None:
            reason, self._rejection = self._rejection, None
            return SetParametersResult(successful=False, reason=reason)
        values = dict(self._values)
        for param in parameters:
            spec = SPECS.get(param.name)
            if spec is None:
                continue
            value = coerce(spec, param.value)
            problem = value_problem(spec, value)
            if problem is not None:
                return SetParametersResult(successful=False, reason=problem)
            values[spec.name] = value
        try:
            settings = settings_from_values(values, base=self._settings)
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self._proposed = (values, settings)
        return SetParametersResult(successful=True)

    def _post_set_parameters(self, parameters: List[Parameter]) -> None:
        """Swap in the settings validated by :meth:`_on_set_parameters`."""
        if self._proposed is None or not any(p.name in SPECS for p in parameters):
            return
        values, settings = self._proposed
        self._proposed = None
        old = self._settings
        self._values, self._settings = values, settings
        names = {p.name for p in parameters}
        if 'start' in names:
            self._start = settings.start
        changed = sorted(n for n in names if n in SPECS)
        self.get_logger().info('parameters set: ' + ', '.join(
            f'{n}={self._values[n]!r}' for n in changed))
        if not np.array_equal(old.static_obstacles, settings.static_obstacles):
            self._obstacles = None
            self._replan_if_active()

    # ----------------------------------------------------------------------------------
    # Inputs
    # ----------------------------------------------------------------------------------

    def _frame_problem(self, frame: str, what: str) -> Optional[str]:
        """Return why a message frame is not the planning frame, or ``None`` (empty is fine)."""
        if frame and frame != self._settings.frame_id:
            return (f'{what} is in frame {frame!r} but the planner works in '
                    f'{self._settings.frame_id!r} (no transforms are applied)')
        return None

    def _empty_frame_note(self, frame: str, what: str) -> str:
        """Return the remark for the status when a message frame was empty."""
        if frame:
            return ''
        return f'{what} had an empty frame_id, taken as {self._settings.frame_id!r}'

    def _on_goal(self, msg: PoseStamped) -> None:
        """Plan from the current start to a new goal and publish the results."""
        stamp = msg.header.stamp
        problem = pose_problem(msg.pose, 'goal')
        if problem is not None:
            self._goal = None
            self._report_refusal('INVALID_GOAL', problem, stamp, publish_paths=True)
            return
        problem = self._frame_problem(msg.header.frame_id, 'goal')
        if problem is not None:
            self._goal = None
            self._report_refusal('FRAME_MISMATCH', problem, stamp, publish_paths=True)
            return
        notes = [n for n in (self._empty_frame_note(msg.header.frame_id, 'goal'),
                             orientation_note(msg.pose.orientation)) if n]
        self._goal = ActiveGoal(xy=pose_xy(msg.pose), stamp=stamp,
                                orientation=unit_quaternion(msg.pose.orientation),
                                note='; '.join(notes))
        self._plan_active('goal')

    def _on_initial_pose(self, msg: PoseWithCovarianceStamped) -> None:
        """Set the start of the next plans."""
        problem = pose_problem(msg.pose.pose, 'initialpose')
        if problem is None:
            problem = self._frame_problem(msg.header.frame_id, 'initialpose')
        if problem is not None:
            self.get_logger().warning(f'initialpose ignored: {problem}')
            return
        self._start = pose_xy(msg.pose.pose)
        self.get_logger().info(f'start set to {_format_point(self._start)} by initialpose')

    def _on_obstacle_bytes(self, data: bytes) -> None:
        """
        Take a serialized obstacle array from either subscription.

        A transient-local publisher reaches both subscriptions, which the executor serves
        one after the other, so the copy usually comes right after the original. Applying
        the same array twice in a row never changes anything (the store is idempotent per
        key), so an array byte-identical to the last one is skipped before the costly
        deserialization (about 50 us per marker in rclpy).
        """
        if data == self._last_obstacle_bytes:
            return
        self._last_obstacle_bytes = data
        self.apply_obstacles(deserialize_message(data, MarkerArray))

    def apply_obstacles(self, msg: MarkerArray) -> None:
        """
        Apply an obstacle array; replan to the active goal when the obstacles changed.

        Parameters
        ----------
        msg : visualization_msgs.msg.MarkerArray
            Markers with the semantics of :class:`~apf_dwa_planner.conversions.MarkerStore`.

        """
        update = self._store.apply(msg)
        if update.ignored:
            types = ', '.join(str(t) for t in sorted(update.ignored_types))
            self.get_logger().warning(
                f'ignored {update.ignored} markers of type {types}: only CYLINDER (3) and '
                f'SPHERE (2) are obstacles', throttle_duration_sec=WARN_THROTTLE_S)
        if update.rejected:
            self.get_logger().warning(
                f'rejected {update.rejected} invalid markers, e.g. {update.first_rejection}',
                throttle_duration_sec=WARN_THROTTLE_S)
        self.get_logger().debug(
            f'obstacles: {len(msg.markers)} markers, {len(self._store)} circles now, '
            f'changed={update.changed}, unknown deletes {update.unknown_deletes}')
        if update.changed:
            self._obstacles = None
            self._replan_if_active()

    def _on_incompatible_obstacle_qos(self, event: Any) -> None:
        """Note a volatile obstacle publisher meeting the transient-local subscription."""
        self.get_logger().debug(
            'a volatile obstacles publisher does not match the transient-local '
            'subscription; the volatile subscription receives it')

    def _on_plan_service(self, request: GetPlan.Request,
                         response: GetPlan.Response) -> GetPlan.Response:
        """Answer ``plan``: the optimized path, empty on failure (reason on the status)."""
        goal = request.goal
        stamp = goal.header.stamp
        header = self._output_header(stamp)
        response.plan = Path(header=header)
        problem = pose_problem(goal.pose, 'goal')
        code = 'INVALID_GOAL'
        if problem is None:
            code = 'FRAME_MISMATCH'
            problem = self._frame_problem(goal.header.frame_id, 'goal')
        start = self._start
        start_frame = request.start.header.frame_id
        if problem is None and start_frame:
            code = 'INVALID_GOAL'
            problem = pose_problem(request.start.pose, 'start')
            if problem is None:
                code = 'FRAME_MISMATCH'
                problem = self._frame_problem(start_frame, 'start')
            start = pose_xy(request.start.pose)
        if problem is not None:
            self._report_refusal(code, problem, stamp, publish_paths=False, trigger='service')
            return response
        note = self._empty_frame_note(goal.header.frame_id, 'goal')
        result = self._run_plan(start, pose_xy(goal.pose))
        if result.success:
            response.plan = path_to_msg(result.optimized_path, header,
                                        unit_quaternion(goal.pose.orientation))
        self._report_result(result, header, start, pose_xy(goal.pose), note, 'service')
        return response

    # ----------------------------------------------------------------------------------
    # Planning and reporting
    # ----------------------------------------------------------------------------------

    def obstacles(self) -> np.ndarray:
        """
        Return the current obstacles: ``static_obstacles`` then the markers.

        Returns
        -------
        ndarray, shape (N, 3)
            Circles ``(x, y, r)`` in m (read-only).

        """
        if self._obstacles is None:
            combined = np.concatenate([self._settings.static_obstacles,
                                       self._store.obstacles()], axis=0)
            combined.setflags(write=False)
            self._obstacles = combined
        return self._obstacles

    @property
    def start(self) -> Tuple[float, float]:
        """Return the start ``(x, y)`` in m of the next plan."""
        return self._start

    @property
    def settings(self) -> NodeSettings:
        """Return the validated settings in force."""
        return self._settings

    def _output_header(self, stamp: Time) -> Header:
        """Header of outputs made for a request: its stamp when non-zero, else now."""
        if stamp_is_zero(stamp):
            stamp = self.get_clock().now().to_msg()
        return Header(stamp=stamp, frame_id=self._settings.frame_id)

    def _run_plan(self, start: Tuple[float, float], goal: Tuple[float, float]) -> PlanResult:
        """One call of the core with the settings and obstacles in force."""
        return plan(start=start, goal=goal, obstacles=self.obstacles(),
                    config=self._settings.config, method=self._settings.method)

    def _replan_if_active(self) -> None:
        """Replan to the active goal after an obstacle change, if enabled."""
        if self._goal is not None and self._settings.replan_on_obstacle_change:
            self._plan_active('replan')

    def _plan_active(self, trigger: str) -> None:
        """Plan to the active goal and publish both paths and the status."""
        goal = self._goal
        assert goal is not None
        header = self._output_header(goal.stamp)
        result = self._run_plan(self._start, goal.xy)
        if result.success:
            self._raw_pub.publish(path_to_msg(result.raw_path, header, goal.orientation))
            self._optimized_pub.publish(
                path_to_msg(result.optimized_path, header, goal.orientation))
        else:
            self._publish_empty_paths(header)
        self._report_result(result, header, self._start, goal.xy, goal.note, trigger)

    def _publish_empty_paths(self, header: Header) -> None:
        """Clear both paths: nothing stale may be taken for a plan to the new goal."""
        self._raw_pub.publish(Path(header=header))
        self._optimized_pub.publish(Path(header=header))

    def _report_result(self, result: PlanResult, header: Header, start: Tuple[float, float],
                       goal: Tuple[float, float], note: str, trigger: str) -> None:
        """Publish the status of a core result and log one line."""
        code = _result_code(result)
        message = result.message + (f' ({note})' if note else '')
        ms = 1000.0 * result.planning_time
        values = [
            ('raw_length', _format_length(result.raw_length)),
            ('optimized_length', _format_length(result.optimized_length)),
            ('planning_time_ms', f'{ms:.3f}'),
            ('iterations', str(result.iterations)),
            ('escapes', str(result.num_escapes)),
            ('method', result.method),
            ('trigger', trigger),
            ('start', _format_point(start)),
            ('goal', _format_point(goal)),
            ('obstacles', str(len(self.obstacles()))),
        ]
        self._status_pub.publish(status_array(header, result.success, code, message, values))
        line = f'{trigger} {code} in {ms:.1f} ms: {message}'
        if result.success:
            self.get_logger().info(line)
        else:
            self.get_logger().warning(line)

    def _report_refusal(self, code: str, reason: str, stamp: Time, publish_paths: bool,
                        trigger: str = 'goal') -> None:
        """Publish the status (and empty paths) for a request refused before planning."""
        header = self._output_header(stamp)
        if publish_paths:
            self._publish_empty_paths(header)
        values = [('raw_length', 'nan'), ('optimized_length', 'nan'),
                  ('planning_time_ms', '0.000'), ('iterations', '0'), ('escapes', '0'),
                  ('method', self._settings.method), ('trigger', trigger)]
        message = f'{trigger} refused: {reason}'
        self._status_pub.publish(status_array(header, False, code, message, values))
        self.get_logger().warning(f'{trigger} {code}: {reason}')


def _init_error_line(error: Exception) -> str:
    """
    Shorten rcl's error for a failed ``rclpy.init`` to one readable line.

    Drops the C source locations (``, at /.../parse.c:435``) and, when the error names a
    line of a params file, quotes that line, so the offending parameter is named.

    Parameters
    ----------
    error : Exception
        What ``rclpy.init`` raised.

    Returns
    -------
    str
        One line, for example ``failed to initialize rcl: Couldn't parse params file:
        '--params-file bad.yaml'. Error: Sequence should be of same type. Value type
        'string' do not belong at line_num 3 (line 3 of bad.yaml: start: [1.0, 'a'])``.

    """
    text = re.sub(r', at \S+:\d+', '', ' '.join(str(error).split()))
    where = re.search(r"--params-file (.+?)'", text)
    line = re.search(r'line(?:_num)? (\d+)', text)
    if where is not None and line is not None:
        try:
            with open(where.group(1), encoding='utf-8', errors='replace') as stream:
                lines = stream.read().splitlines()
        except OSError:
            lines = []
        number = int(line.group(1))
        if 1 <= number <= len(lines) and lines[number - 1].strip():
            text += f' (line {number} of {where.group(1)}: {lines[number - 1].strip()})'
    return text


def _guard_parameter_services(node: Node) -> None:
    """
    Answer a malformed set-parameters request with a rejection instead of an exception.

    rclpy's own parameter services raise on a ``ParameterValue`` of unknown type (``99 is
    not a valid Parameter.Type``) inside the executor and leave the request unanswered. The
    guard catches that, logs one warning line naming the problem, and answers every
    parameter of the request as not set, with the reason.
    """
    from rcl_interfaces.srv import SetParameters
    from rcl_interfaces.srv import SetParametersAtomically

    def guarded(callback, atomic):
        def serve(request, response):
            try:
                return callback(request, response)
            except (ValueError, TypeError) as error:
                reason = f'malformed request: {error}'
                node.get_logger().warning(f'set_parameters refused a {reason}')
                if atomic:
                    response.result = SetParametersResult(successful=False, reason=reason)
                else:
                    response.results = [SetParametersResult(successful=False, reason=reason)
                                        for _ in request.parameters]
                return response
        return serve

    for service in node.services:
        if service.srv_type in (SetParameters, SetParametersAtomically):
            service.callback = guarded(service.callback,
                                       service.srv_type is SetParametersAtomically)


SPIN_TIMEOUT = 0.1
"""Longest wait in s of one spin, so that SIGINT and SIGTERM are noticed at once."""


def _spin(node: Node) -> None:
    """
    Serve the node until shutdown; a failing callback is logged, and the node goes on.

    ``rclpy.spin`` ends at the first exception a callback raises, which would take the
    node down for a single malformed request that rclpy itself cannot handle (for
    example a ``SetParameters`` request with an unknown ``ParameterValue.type``, which
    raises in rclpy's parameter service). Here such an error is logged at ERROR with its
    traceback, so that a bug stays visible, and the next callbacks are served. SIGINT, an
    external shutdown, and any error after the context was shut down end the loop.
    """
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok():
            try:
                executor.spin_once(timeout_sec=SPIN_TIMEOUT)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception as error:
                if not rclpy.ok():
                    return
                node.get_logger().error(
                    f'a callback failed and was skipped: {type(error).__name__}: {error}\n'
                    f'{traceback.format_exc()}')
    finally:
        executor.shutdown()


def main(args: Optional[List[str]] = None) -> int:
    """
    Run the node until SIGINT or shutdown.

    Parameters
    ----------
    args : list of str, optional
        Command-line arguments (``--ros-args ...``); ``sys.argv`` when omitted.

    Returns
    -------
    int
        0 after a clean shutdown (SIGINT included), 1 when a parameter given at start-up is
        invalid (one error line names it, no traceback) or the ROS arguments cannot be
        parsed (one error line, quoting the params file line rcl complains about).

    """
    # rcl logs its own "Failed to parse global arguments" line before rclpy.init raises;
    # keep it quiet so that a bad params file gives exactly one error line (ours). Log
    # levels given with --ros-args --log-level are applied by init and win.
    set_logger_level('rcl', LoggingSeverity.FATAL)
    try:
        # rclpy's own SIGINT handling triggers the executors' guard conditions from a thread
        # of its own, which can race the executor's shutdown and crash the process (about 1
        # in 100 SIGINTs here). Without it SIGINT raises KeyboardInterrupt in this thread and
        # SIGTERM is mapped to the same; the spin loop wakes every SPIN_TIMEOUT to notice.
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        signal.signal(signal.SIGTERM, signal.default_int_handler)
    except Exception as error:  # rclpy's RCLError (a private type): bad --ros-args or file
        get_logger(NODE_NAME).fatal(f'cannot start: {_init_error_line(error)}')
        return 1
    finally:
        if get_logger_level('rcl') == LoggingSeverity.FATAL:
            set_logger_level('rcl', LoggingSeverity.UNSET)
    node = None
    try:
        node = PlannerNode()
        _spin(node)
    except ParameterError as error:
        get_logger(NODE_NAME).fatal(f'invalid parameter: {error}')
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # SIGINT or SIGTERM shut the context down while a callback was running (a plan, say)
        # and its next publish failed: that is a normal shutdown, not an error.
    finally:
        if node is not None:
            node.destroy_node()
        try:
            rclpy.try_shutdown()
        except Exception:  # rclpy's RCLError: the SIGINT handler shut the context down
            pass           # between try_shutdown's check and its call; it is down either way
    return 0


if __name__ == '__main__':
    sys.exit(main())
