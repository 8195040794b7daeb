"""
The ROS 2 node ``apf_dwa_planner``: goals, poses, obstacle markers and a map in; paths out.

:class:`PlannerNode` is wiring only: it subscribes, serves ``plan`` and ``cancel``, keeps the
active goal and the obstacles, and hands each job to its part: the parameters to
:class:`~apf_dwa_planner.ros.parameter_owner.NodeParameters`, the start to
:class:`~apf_dwa_planner.ros.start_tracker.StartTracker`, maps to
:class:`~apf_dwa_planner.ros.map_input.MapInput` (prepared off the executor by its worker
thread), the answers of the active goal to :class:`~apf_dwa_planner.ros.planning.GoalPlanning`
(plans run on its worker thread, off the executor), the publishing to
:class:`~apf_dwa_planner.ros.outputs.Outputs`; every plan is one call of
:func:`apf_dwa_planner.core.plan`. :func:`main` is the ``planner`` executable. The interface
(topics, QoS, frames, stamps, failure semantics, services, parameters) is described once, in
the message contract: ``apf_dwa_msgs_notes/README.md``.
"""

from __future__ import annotations

import sys
from typing import Deque, Dict, FrozenSet, List, Optional, Tuple

from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.ros.conversions import orientation_note
from apf_dwa_planner.ros.conversions import pose_problem
from apf_dwa_planner.ros.conversions import pose_xy
from apf_dwa_planner.ros.conversions import stamp_is_zero
from apf_dwa_planner.ros.conversions import stamp_text
from apf_dwa_planner.ros.conversions import unit_quaternion
from apf_dwa_planner.ros.map_conversions import MapValues
from apf_dwa_planner.ros.map_input import MapInput
from apf_dwa_planner.ros.map_worker import MapMessage
from apf_dwa_planner.ros.markers import MarkerStore
from apf_dwa_planner.ros.outputs import Outputs
from apf_dwa_planner.ros.parameter_owner import NodeParameters
from apf_dwa_planner.ros.parameters import NODE_NAME
from apf_dwa_planner.ros.parameters import NodeSettings
from apf_dwa_planner.ros.parameters import ParameterError
from apf_dwa_planner.ros.planning import ActiveGoal
from apf_dwa_planner.ros.planning import GoalPlanning
from apf_dwa_planner.ros.qos import GOAL_QOS
from apf_dwa_planner.ros.qos import input_events
from apf_dwa_planner.ros.qos import MAP_QOS
from apf_dwa_planner.ros.qos import NO_SUBSCRIPTION_EVENTS
from apf_dwa_planner.ros.qos import OBSTACLE_LATCHED_QOS
from apf_dwa_planner.ros.qos import OBSTACLE_VOLATILE_QOS
from apf_dwa_planner.ros.qos import POSE_QOS
from apf_dwa_planner.ros.replanning import arrived
from apf_dwa_planner.ros.start_tracker import StartSource
from apf_dwa_planner.ros.start_tracker import StartTracker
from apf_dwa_planner.ros.startup import run_node
from apf_dwa_planner.ros.status import format_point
from apf_dwa_planner.ros.status import ResultCode
from apf_dwa_planner.ros.status import Trigger
from apf_dwa_planner.ros.timings import AnswerTimes
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import numpy as np
import numpy.typing as npt
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from rclpy.timer import Timer
from std_msgs.msg import Header
from std_srvs.srv import Trigger as TriggerSrv
from visualization_msgs.msg import MarkerArray

FloatArray = npt.NDArray[np.float64]

WARN_THROTTLE_S = 5.0
"""Smallest interval in s between two warnings about ignored markers or refused poses."""

ODOM_FRAME_THROTTLE_S = 60.0
"""Smallest interval in s between two warnings about odometry in another frame."""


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
            super().destroy_node()
            raise
        settings = self._owner.settings
        self._starts = StartTracker(settings.frame_id, settings.start,
                                    self._owner.given_at_start_up('start'), self._now_ns())
        self._store = MarkerStore(settings.frame_id)
        self._obstacles: Optional[FloatArray] = None
        self._last_obstacle_bytes = b''
        self._out = Outputs(self, settings.frame_id)
        self._maps = MapInput(self, settings.frame_id, settings.map_rule, self._replan)
        worker_guard = self.create_guard_condition(self._on_worker_event)
        self._goals = GoalPlanning(lambda: self._owner.settings, self._starts, self._maps,
                                   self.obstacles, self._out, self.get_fully_qualified_name(),
                                   self._now_ns, worker_guard.trigger)
        # The executor serves ready subscriptions in creation order: obstacles and the start
        # that arrived together with a goal are applied before the goal's plan takes them.
        # rclpy passes the message info (its reception time) to a two-argument callback; its
        # annotation knows only the one-argument kind. A map is taken as bytes: the worker
        # deserializes it (about 90 ms for 4,000 x 4,000 cells).
        log = self.get_logger()
        self.create_subscription(OccupancyGrid, 'map', self._on_map,  # type: ignore[arg-type]
                                 MAP_QOS, raw=True, event_callbacks=input_events(log, 'map'))
        # A volatile obstacle publisher misses the transient-local subscription by design
        # and meets the volatile one: only the latter watches QoS (qos.py says why).
        self.create_subscription(MarkerArray, 'obstacles', self._on_obstacle_bytes,
                                 OBSTACLE_LATCHED_QOS, event_callbacks=NO_SUBSCRIPTION_EVENTS,
                                 raw=True)
        self.create_subscription(MarkerArray, 'obstacles', self._on_obstacle_bytes,
                                 OBSTACLE_VOLATILE_QOS, raw=True,
                                 event_callbacks=input_events(log, 'obstacles'))
        for kind, topic, callback, qos in (
                (PoseWithCovarianceStamped, 'initialpose', self._on_initial_pose, GOAL_QOS),
                (PoseWithCovarianceStamped, 'pose', self._on_pose, POSE_QOS),
                (Odometry, 'odom', self._on_odom, POSE_QOS),
                (PoseStamped, 'goal_pose', self._on_goal, GOAL_QOS)):
            self.create_subscription(kind, topic, callback, qos,  # type: ignore[arg-type]
                                     event_callbacks=input_events(log, topic))
        # The plan service is a coroutine that awaits its plan: in a group of its own, so
        # that the node's default (mutually exclusive) group goes on serving the rest.
        self.create_service(GetPlan, 'plan', self._on_plan_service,
                            callback_group=ReentrantCallbackGroup())
        self.create_service(TriggerSrv, 'cancel', self._on_cancel)
        self._timer: Optional[Timer] = None
        self._set_timer(settings.replan_period)
        unknown = self._owner.unknown_overrides()
        if unknown:
            self.get_logger().warning(
                f'ignoring unknown parameter(s) {", ".join(unknown)}: not parameters of this '
                f'node (misspelt?); `ros2 param list` shows the known ones')
        self.get_logger().info(
            f'ready: frame {settings.frame_id!r}, method {settings.method}, start '
            f'{format_point(settings.start)}, {len(settings.static_obstacles)} static '
            f'obstacles')

    def destroy_node(self) -> None:
        """Stop the workers (a plan in progress publishes nothing), then the node."""
        if hasattr(self, '_goals'):
            self._goals.close()
        if hasattr(self, '_maps'):
            self._maps.close()
        super().destroy_node()

    @property
    def timings(self) -> Deque[AnswerTimes]:
        """Return the marks of the newest answers (oldest first), for the benchmarks."""
        return self._goals.timings

    @property
    def plan_failures(self) -> int:
        """Return how many plan jobs raised (each also raised in a callback, or logged)."""
        return self._goals.worker.failures

    @property
    def planning_busy(self) -> bool:
        """Whether a plan waits or runs on the worker thread."""
        return self._goals.worker.busy

    @property
    def settings(self) -> NodeSettings:
        """Return the validated settings in force."""
        return self._owner.settings

    @property
    def start(self) -> Tuple[float, float]:
        """Return the newest start ``(x, y)`` in m (the start of the next plan)."""
        return self._starts.start.xy

    @property
    def prepared_map(self) -> Optional[PreparedMap]:
        """Return the map plans use (with its distance transform), ``None`` before one."""
        return self._maps.prepared

    @property
    def map_values(self) -> Optional[MapValues]:
        """Return the content of the map plans use, ``None`` before one."""
        return self._maps.values

    @property
    def map_busy(self) -> bool:
        """Whether a map is waiting for, or in, preparation."""
        return self._maps.busy

    def _now_ns(self) -> int:
        return int(self.get_clock().now().nanoseconds)

    def _set_timer(self, period: float) -> None:
        """Replan every ``period`` s (none for 0)."""
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        if period > 0.0:
            self._timer = self.create_timer(period, self._goals.on_period)

    def _on_parameters_set(self, old: NodeSettings, new: NodeSettings,
                           names: FrozenSet[str]) -> None:
        """Follow an applied parameter set: start, obstacles, map rule, period, markers."""
        if 'start' in names:
            self._starts.set_parameter(new.start, self._now_ns())
        if old.replan_period != new.replan_period:
            self._set_timer(new.replan_period)
        if old.planning_markers and not new.planning_markers:
            self._out.clear_markers(Header(stamp=self.get_clock().now().to_msg(),
                                           frame_id=new.frame_id))
        if old.map_rule != new.map_rule:
            self._maps.rederive(new.map_rule)            # replans once it is ready
        if not np.array_equal(old.static_obstacles, new.static_obstacles):
            self._obstacles = None
            self._replan()
        self._goals.refresh()      # waiting plans take the new settings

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

    def _on_goal(self, msg: PoseStamped, info: Dict[str, object]) -> None:
        """Plan from the newest start to a new goal and publish the results."""
        received = info.get('received_timestamp') if isinstance(info, dict) else None
        times = AnswerTimes.start('goal', received if isinstance(received, int) else None)
        stamp = msg.header.stamp
        problem = pose_problem(msg.pose, 'goal')
        code: ResultCode = 'INVALID_GOAL'
        if problem is None:
            code, problem = 'FRAME_MISMATCH', self._frame_problem(msg.header.frame_id, 'goal')
        if problem is not None:
            self._goals.drop()
            self._report_refusal(code, problem, stamp, publish_paths=True)
            return
        notes = [n for n in (self._empty_frame_note(msg.header.frame_id, 'goal'),
                             orientation_note(msg.pose.orientation)) if n]
        if stamp_is_zero(stamp):
            stamp = self.get_clock().now().to_msg()
        self._goals.accept(ActiveGoal(xy=pose_xy(msg.pose), stamp=stamp,
                                      orientation=unit_quaternion(msg.pose.orientation),
                                      note='; '.join(notes)), times)

    def _on_initial_pose(self, msg: PoseWithCovarianceStamped) -> None:
        """Take an ``initialpose`` as the newest start."""
        if self._take_pose(msg.pose.pose, msg.header, 'initialpose'):
            self.get_logger().info(f'start set to {format_point(self.start)} by initialpose')

    def _on_pose(self, msg: PoseWithCovarianceStamped) -> None:
        """Take a pose of the robot's localisation as the newest start."""
        self._take_pose(msg.pose.pose, msg.header, 'pose')

    def _on_odom(self, msg: Odometry) -> None:
        """Take odometry in the planning frame (a simulator's ground truth) as the start."""
        self._take_pose(msg.pose.pose, msg.header, 'odom')

    def _take_pose(self, pose: Pose, header: Header, source: StartSource) -> bool:
        """Take a pose as the start unless refused (a warning); end the goal on arrival."""
        problem = self._starts.take(pose, header, source, self._now_ns())
        if problem is not None:
            logger = self.get_logger()    # a throttle per call site: one per source
            if source == 'initialpose':
                logger.warning(f'initialpose ignored: {problem}')
            elif source == 'odom':
                frame = problem.startswith('odom is in frame')
                logger.warning(f'odom ignored: {problem}', throttle_duration_sec=(
                    ODOM_FRAME_THROTTLE_S if frame else WARN_THROTTLE_S))
            else:
                logger.warning(f'pose ignored: {problem}', throttle_duration_sec=WARN_THROTTLE_S)
            return False
        goal, tolerance = self._goals.goal, self.settings.arrival_tolerance
        if goal is not None and arrived(self.start, goal.xy, tolerance) \
                and self._starts.fresh(self._now_ns(), self.settings.pose_timeout):
            distance = float(np.hypot(self.start[0] - goal.xy[0], self.start[1] - goal.xy[1]))
            self._goals.finish('ARRIVED', 'pose', f'arrived: the robot at '
                               f'{format_point(self.start)} ({source}) is {distance:.3f} m from '
                               f'the goal {format_point(goal.xy)}, within arrival_tolerance = '
                               f'{tolerance:g} m')
        return True

    def _on_cancel(self, request: TriggerSrv.Request,
                   response: TriggerSrv.Response) -> TriggerSrv.Response:
        """Drop the active goal: empty paths and a ``CANCELED`` status (the goal's stamp)."""
        goal = self._goals.goal
        if goal is None:
            response.success, response.message = False, 'no active goal to cancel'
            return response
        message = (f'cancelled the goal {format_point(goal.xy)} of stamp '
                   f'{stamp_text((goal.stamp.sec, goal.stamp.nanosec))}')
        self._goals.finish('CANCELED', 'cancel', message)
        response.success, response.message = True, message
        return response

    def _on_map(self, data: bytes, info: Dict[str, object]) -> None:
        """Take a serialized map from the subscription, with its reception time."""
        received = info.get('received_timestamp') if isinstance(info, dict) else None
        self.apply_map(data, received if isinstance(received, int) else None)

    def apply_map(self, msg: MapMessage, received_ns: Optional[int] = None) -> None:
        """
        Hand a map to the worker: once ready it is planned on and the active goal replanned.

        Until then plans use the previous map; see :meth:`MapInput.submit
        <apf_dwa_planner.ros.map_input.MapInput.submit>` and
        :class:`~apf_dwa_planner.ros.map_worker.MapWorker` for the checks, the newest-only
        rule and the log lines.
        """
        self._maps.submit(msg, received_ns)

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
            self._replan()

    async def _on_plan_service(self, request: GetPlan.Request,
                               response: GetPlan.Response) -> GetPlan.Response:
        """
        Answer ``plan``: the optimized path, empty on failure (reason on the status).

        A coroutine: the plan runs on the worker thread, and the executor serves other
        callbacks until it ends; rclpy sends the response when the coroutine returns.
        """
        times = AnswerTimes.start('service')
        goal = request.goal
        stamp = goal.header.stamp
        header = self._output_header(stamp)
        response.plan = Path(header=header)
        problem = pose_problem(goal.pose, 'goal')
        code: ResultCode = 'INVALID_GOAL'
        if problem is None:
            code, problem = 'FRAME_MISMATCH', self._frame_problem(goal.header.frame_id, 'goal')
        start, source = self.start, str(self._starts.start.source)
        start_frame = request.start.header.frame_id
        if problem is None and start_frame:
            code, problem = 'INVALID_GOAL', pose_problem(request.start.pose, 'start')
            if problem is None:
                code, problem = 'FRAME_MISMATCH', self._frame_problem(start_frame, 'start')
            start, source = pose_xy(request.start.pose), 'service'
        if problem is not None:
            self._report_refusal(code, problem, stamp, publish_paths=False, trigger='service')
            return response
        inputs = self._goals.inputs()
        if not start_frame and self._goals.stale(header, pose_xy(goal.pose), inputs):
            return response
        response.plan = await self._goals.call(
            start, source, pose_xy(goal.pose), unit_quaternion(goal.pose.orientation), header,
            self._empty_frame_note(goal.header.frame_id, 'goal'), inputs, times)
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

    def _on_worker_event(self) -> None:
        """Raise here what a plan job raised on the worker thread (it failed, was counted)."""
        errors = self._goals.worker.take_errors()
        for error in errors[1:]:
            self.get_logger().error(f'a plan failed: {type(error).__name__}: {error}')
        if errors:
            raise errors[0]

    def _replan(self) -> None:
        """Replan to the active goal after an obstacle or map change, if enabled."""
        self._goals.replan_if_active()

    def _report_refusal(self, code: ResultCode, reason: str, stamp: Time,
                        publish_paths: bool, trigger: Trigger = 'goal') -> None:
        """Publish the status (and empty paths) for a request refused before planning."""
        header = self._output_header(stamp)
        if publish_paths:
            self._out.empty_paths(header)
        self._out.refusal(header, code, reason, self.settings.method, trigger)


def main(args: Optional[List[str]] = None) -> int:
    """
    Run the ``planner`` node until SIGINT, SIGTERM or shutdown; return the exit code.

    ``args`` are the command-line arguments (``sys.argv`` when omitted); the exit codes are
    :func:`~apf_dwa_planner.ros.startup.run_node`'s: 0 after a clean shutdown, 1 for an
    invalid start-up parameter or unparsable ROS arguments (one error line).
    """
    return run_node(PlannerNode, args)


if __name__ == '__main__':
    sys.exit(main())
