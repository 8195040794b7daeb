"""
The ROS 2 node ``apf_dwa_planner``: goals, obstacle markers and a map in, paths and status out.

:class:`PlannerNode` is wiring only: it subscribes, publishes, serves ``plan``, keeps the
state (current start, obstacle store, the map and its distance transform, active goal) and
reports, while its parameters belong to
:class:`~apf_dwa_planner.ros.parameters.NodeParameters`, a map message becomes the core's map
in :mod:`~apf_dwa_planner.ros.conversions`, and every plan is one call of
:func:`apf_dwa_planner.core.plan`. :func:`main` is the ``planner`` executable. The interface
(topics, QoS, frames, stamps, failure semantics, services, parameters) is described once, in
the message contract: ``apf_dwa_msgs_notes/README.md``.
"""

from __future__ import annotations

from dataclasses import dataclass
import signal
import sys
import time
from typing import Dict, FrozenSet, List, Optional, Tuple

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.ros.conversions import orientation_note
from apf_dwa_planner.ros.conversions import path_to_msg
from apf_dwa_planner.ros.conversions import pose_problem
from apf_dwa_planner.ros.conversions import pose_xy
from apf_dwa_planner.ros.conversions import stamp_is_zero
from apf_dwa_planner.ros.conversions import stamp_text
from apf_dwa_planner.ros.conversions import unit_quaternion
from apf_dwa_planner.ros.map_conversions import map_values
from apf_dwa_planner.ros.map_conversions import MapValues
from apf_dwa_planner.ros.markers import MarkerStore
from apf_dwa_planner.ros.parameters import NODE_NAME
from apf_dwa_planner.ros.parameters import NodeParameters
from apf_dwa_planner.ros.parameters import NodeSettings
from apf_dwa_planner.ros.parameters import ParameterError
from apf_dwa_planner.ros.qos import GOAL_QOS
from apf_dwa_planner.ros.qos import MAP_QOS
from apf_dwa_planner.ros.qos import OBSTACLE_LATCHED_QOS
from apf_dwa_planner.ros.qos import OBSTACLE_VOLATILE_QOS
from apf_dwa_planner.ros.qos import OUTPUT_QOS
from apf_dwa_planner.ros.startup import init_error_line
from apf_dwa_planner.ros.startup import spin
from apf_dwa_planner.ros.status import format_point
from apf_dwa_planner.ros.status import NO_MAP
from apf_dwa_planner.ros.status import refusal_status
from apf_dwa_planner.ros.status import result_status
from apf_dwa_planner.ros.status import ResultCode
from apf_dwa_planner.ros.status import Trigger
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import PoseWithCovarianceStamped
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import OccupancyGrid
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import numpy as np
import numpy.typing as npt
import rclpy
from rclpy.event_handler import QoSRequestedIncompatibleQoSInfo
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger
from rclpy.logging import get_logger_level
from rclpy.logging import LoggingSeverity
from rclpy.logging import set_logger_level
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

FloatArray = npt.NDArray[np.float64]

WARN_THROTTLE_S = 5.0
"""Smallest interval in s between two warnings about ignored or rejected markers."""

LONGEST_ARRIVAL_S = 3600.0
"""A reception time further in the past (or in the future) is taken as a clock mismatch."""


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

    def __init__(self, **kwargs: object) -> None:
        super().__init__(NODE_NAME, **kwargs)  # type: ignore[arg-type]
        try:
            self._owner = NodeParameters(self, self._on_parameters_set)
        except ParameterError:
            self.destroy_node()
            raise
        settings = self._owner.settings
        self._start: Tuple[float, float] = settings.start
        self._store = MarkerStore(settings.frame_id)
        self._obstacles: Optional[FloatArray] = None
        self._goal: Optional[ActiveGoal] = None
        self._last_obstacle_bytes = b''
        self._map_values: Optional[MapValues] = None
        self._map: Optional[PreparedMap] = None

        self._raw_pub = self.create_publisher(Path, 'raw_path', OUTPUT_QOS)
        self._optimized_pub = self.create_publisher(Path, 'optimized_path', OUTPUT_QOS)
        self._status_pub = self.create_publisher(DiagnosticArray, 'planning_status',
                                                 OUTPUT_QOS)
        # The executor serves ready subscriptions in creation order: a map, obstacles and
        # the start that arrived together with a goal are applied before the goal is planned.
        # rclpy passes the message info (its reception time) to a two-argument callback;
        # its annotation knows only the one-argument kind.
        self.create_subscription(OccupancyGrid, 'map', self._on_map,  # type: ignore[arg-type]
                                 MAP_QOS)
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
        unknown = self._owner.unknown_overrides()
        if unknown:
            self.get_logger().warning(
                f'ignoring unknown parameter(s) {", ".join(unknown)}: not parameters of this '
                f'node (misspelt?); `ros2 param list` shows the known ones')
        self.get_logger().info(
            f'ready: frame {settings.frame_id!r}, method {settings.method}, start '
            f'{format_point(settings.start)}, {len(settings.static_obstacles)} static '
            f'obstacles')

    @property
    def settings(self) -> NodeSettings:
        """Return the validated settings in force."""
        return self._owner.settings

    @property
    def start(self) -> Tuple[float, float]:
        """Return the start ``(x, y)`` in m of the next plan."""
        return self._start

    @property
    def prepared_map(self) -> Optional[PreparedMap]:
        """Return the map plans use (with its distance transform), ``None`` before one."""
        return self._map

    @property
    def map_values(self) -> Optional[MapValues]:
        """Return the content of the last accepted map message, ``None`` before one."""
        return self._map_values

    def _on_parameters_set(self, old: NodeSettings, new: NodeSettings,
                           names: FrozenSet[str]) -> None:
        """Follow an applied parameter set: a new ``start``, an obstacle or map rule change."""
        if 'start' in names:
            self._start = new.start
        changed = False
        if not np.array_equal(old.static_obstacles, new.static_obstacles):
            self._obstacles = None
            changed = True
        if old.map_rule != new.map_rule and self._map_values is not None:
            began = time.perf_counter()
            self._map = self._prepare(self._map_values)
            self.get_logger().info(
                f'map re-derived for occupied_threshold={new.occupied_threshold}, '
                f'unknown_is_obstacle={new.unknown_is_obstacle}: '
                f'{self._map_values.describe()} ready in '
                f'{1000.0 * (time.perf_counter() - began):.0f} ms')
            changed = True
        if changed:
            self._replan_if_active()

    # ----------------------------------------------------------------------------------
    # Inputs
    # ----------------------------------------------------------------------------------

    def _frame_problem(self, frame: str, what: str) -> Optional[str]:
        """Return why a message frame is not the planning frame, or ``None`` (empty is fine)."""
        if frame and frame != self.settings.frame_id:
            return (f'{what} is in frame {frame!r} but the planner works in '
                    f'{self.settings.frame_id!r} (no transforms are applied)')
        return None

    def _empty_frame_note(self, frame: str, what: str) -> str:
        """Return the remark for the status when a message frame was empty."""
        if frame:
            return ''
        return f'{what} had an empty frame_id, taken as {self.settings.frame_id!r}'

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
        self.get_logger().info(f'start set to {format_point(self._start)} by initialpose')

    def _on_map(self, msg: OccupancyGrid, info: Dict[str, object]) -> None:
        """Take a map from the subscription, with the time the middleware received it."""
        received = info.get('received_timestamp') if isinstance(info, dict) else None
        self.apply_map(msg, received if isinstance(received, int) else None)

    def apply_map(self, msg: OccupancyGrid, received_ns: Optional[int] = None) -> bool:
        """
        Check a map and plan on it from now on; replan to the active goal when it changed.

        The map is checked whole (:func:`~apf_dwa_planner.ros.map_conversions.map_values`, the
        size before any array is made), its cells become obstacles by ``occupied_threshold``
        and ``unknown_is_obstacle``, and its distance transform is computed once, here, for
        every later plan. A refused map leaves the previous one in use and logs one warning
        line naming the problem; an accepted one logs one info line with the time from its
        arrival to ready. A map identical to the one in use (cells, resolution, origin)
        changes nothing.

        Parameters
        ----------
        msg : nav_msgs.msg.OccupancyGrid
            The map.
        received_ns : int, optional
            When the middleware received it (system clock, ns since the epoch); the time
            is measured from this call when omitted.

        Returns
        -------
        bool
            Whether the map was accepted (also when it was the one in use).

        """
        began_ns = time.time_ns()
        if received_ns is None or not (
                0 <= began_ns - received_ns <= LONGEST_ARRIVAL_S * 1e9):
            received_ns = began_ns
        settings = self.settings
        try:
            values = map_values(msg, settings.frame_id)
            if values.same_map(self._map_values):
                self._map_values = values
                self.get_logger().debug(f'map {values.describe()} unchanged')
                return True
            prepared = self._prepare(values)
        except (ValueError, MemoryError) as error:
            kept = (f'keeping the previous map ({self._map_values.describe()})'
                    if self._map_values is not None else 'no map in use')
            self.get_logger().warning(f'map refused: {error}; {kept}')
            return False
        self._map_values, self._map = values, prepared
        x, y, yaw = values.origin
        frame = (f'frame {values.frame_id!r}' if values.frame_id
                 else f'empty frame taken as {settings.frame_id!r}')
        self.get_logger().info(
            f'map {values.describe()}, origin ({x:.3f}, {y:.3f}, yaw {yaw:.4f}) ({frame}) '
            f'ready in {(time.time_ns() - received_ns) / 1e6:.0f} ms')
        self._replan_if_active()
        return True

    def _prepare(self, values: MapValues) -> PreparedMap:
        """Return the core's map of ``values`` under the rule in force, its distance transform."""
        threshold, unknown = self.settings.map_rule
        return PreparedMap(values.occupancy(threshold, unknown))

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
            Markers with the semantics of :class:`~apf_dwa_planner.ros.markers.MarkerStore`.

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

    def _on_incompatible_obstacle_qos(self, event: QoSRequestedIncompatibleQoSInfo
                                      ) -> None:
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
        code: ResultCode = 'INVALID_GOAL'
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

    def obstacles(self) -> FloatArray:
        """
        Return the current obstacles: ``static_obstacles`` then the markers.

        Returns
        -------
        ndarray, shape (N, 3)
            Circles ``(x, y, r)`` in m (read-only).

        """
        if self._obstacles is None:
            combined = np.concatenate([self.settings.static_obstacles,
                                       self._store.obstacles()], axis=0)
            combined.setflags(write=False)
            self._obstacles = combined
        return self._obstacles

    def _output_header(self, stamp: Time) -> Header:
        """Header of outputs made for a request: its stamp when non-zero, else now."""
        if stamp_is_zero(stamp):
            stamp = self.get_clock().now().to_msg()
        return Header(stamp=stamp, frame_id=self.settings.frame_id)

    def _run_plan(self, start: Tuple[float, float], goal: Tuple[float, float]) -> PlanResult:
        """One call of the core with the settings and obstacles in force."""
        return plan(start=start, goal=goal, obstacles=self.obstacles(),
                    config=self.settings.config, method=self.settings.method,
                    grid=self._map)

    def _replan_if_active(self) -> None:
        """Replan to the active goal after an obstacle or map change, if enabled."""
        if self._goal is not None and self.settings.replan_on_obstacle_change:
            self._plan_active('replan')

    def _plan_active(self, trigger: Trigger) -> None:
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
                       goal: Tuple[float, float], note: str, trigger: Trigger) -> None:
        """Publish the status of a core result and log one line."""
        values = self._map_values
        msg, line = result_status(
            header, result, note, trigger, start, goal, len(self.obstacles()),
            NO_MAP if values is None else values.describe(),
            NO_MAP if values is None else stamp_text(values.stamp))
        self._status_pub.publish(msg)
        if result.success:
            self.get_logger().info(line)
        else:
            self.get_logger().warning(line)

    def _report_refusal(self, code: ResultCode, reason: str, stamp: Time,
                        publish_paths: bool, trigger: Trigger = 'goal') -> None:
        """Publish the status (and empty paths) for a request refused before planning."""
        header = self._output_header(stamp)
        if publish_paths:
            self._publish_empty_paths(header)
        msg, line = refusal_status(header, code, reason, self.settings.method, trigger)
        self._status_pub.publish(msg)
        self.get_logger().warning(line)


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
        0 after a clean shutdown (SIGINT or SIGTERM included), 1 when a parameter given at
        start-up is invalid (one error line names it, no traceback) or the ROS arguments
        cannot be parsed (one error line, quoting the params file line at fault).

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
        line = init_error_line(error, sys.argv if args is None else args)
        get_logger(NODE_NAME).fatal(f'cannot start: {line}')
        return 1
    finally:
        if get_logger_level('rcl') == LoggingSeverity.FATAL:
            set_logger_level('rcl', LoggingSeverity.UNSET)
    node = None
    try:
        node = PlannerNode()
        spin(node)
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
