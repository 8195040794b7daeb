"""
The one ROS client of the project: the planner as a process, and a client node that talks to it.

:class:`PlannerProcess` starts the installed ``planner`` executable (found as ``ros2 run``
finds it) with its output in files; :class:`PlannerClient` owns an rclpy node that publishes
obstacles, maps, starts and goals, calls the ``plan`` and ``cancel`` services and the
parameter services, and collects ``raw_path``, ``optimized_path`` and ``planning_status``;
:class:`SimLink` is the ROS side of the test-tooling simulation. Every wait is bounded: the
client spins only inside its own waits (or its node sits in an executor the caller spins),
and a wait that runs out raises :class:`TimeoutError`. The demo, the benchmark, the tests and
``apf_dwa_msgs_notes/drive_planner.py`` use it; the interface it speaks is described in
``apf_dwa_msgs_notes/README.md``.

Examples
--------
A planner process and a client in a ROS domain of their own::

    with PlannerProcess('-p', 'safety_margin:=0.3', domain=42) as proc:
        with PlannerClient(domain=42, process=proc) as client:
            assert client.wait_for_planner(20.0)
            client.set_obstacles([(3.0, 0.0, 0.5)])
            stamp = client.send_goal(6.0, 0.0)
            answer = client.wait_for_answer(stamp, 10.0,
                                            lambda a: a.values['obstacles'] == '1')
            print(answer.status, answer.message, answer.optimized.shape)

A map (cell values as in ``nav_msgs/OccupancyGrid``, row 0 at the origin) instead::

            scene = apf_dwa_planner.tools.maps.room_with_door()
            map_stamp = client.set_map(scene.values, scene.resolution, scene.origin)
            client.set_start(*scene.start)
            stamp = client.send_goal(*scene.goal)
            answer = client.wait_for_answer(stamp, 10.0, client.uses_map(map_stamp))

"""

from __future__ import annotations

import time
from types import TracebackType
from typing import Callable, List, Optional, Sequence, Tuple, Type, Union

from apf_dwa_planner.ros.answers import Answer
from apf_dwa_planner.ros.answers import make_answer
from apf_dwa_planner.ros.answers import OutputLog
from apf_dwa_planner.ros.conversions import goal_msg
from apf_dwa_planner.ros.conversions import parameter_msg
from apf_dwa_planner.ros.conversions import ParameterInput
from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.conversions import plan_request
from apf_dwa_planner.ros.conversions import Stamp
from apf_dwa_planner.ros.conversions import stamp_text
from apf_dwa_planner.ros.map_conversions import map_msg
from apf_dwa_planner.ros.markers import obstacles_to_markers
from apf_dwa_planner.ros.parameters import NODE_NAME
from apf_dwa_planner.ros.process import planner_command
from apf_dwa_planner.ros.process import PlannerExited
from apf_dwa_planner.ros.process import PlannerProcess
from apf_dwa_planner.ros.qos import MAP_QOS
from apf_dwa_planner.ros.qos import NO_PUBLISHER_EVENTS
from apf_dwa_planner.ros.qos import NO_SUBSCRIPTION_EVENTS
from apf_dwa_planner.ros.qos import reliable_qos
from apf_dwa_planner.ros.services import ServiceCaller
from apf_dwa_planner.ros.sim_link import SimLink
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid
from nav_msgs.msg import Path as PathMsg
from nav_msgs.srv import GetPlan
import numpy as np
import numpy.typing as npt
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from visualization_msgs.msg import MarkerArray

__all__ = ['Answer', 'ParameterInput', 'PlannerClient', 'PlannerExited', 'PlannerProcess',
           'SimLink', 'parameter_msg', 'planner_command', 'reliable_qos']

DEPTH = 1000
"""History depth of the client's publishers and subscriptions (bursts of goals)."""


class PlannerClient(ServiceCaller):
    """
    A client node of the planner: inputs published, outputs collected, services called.

    Received messages are kept in :attr:`statuses`, :attr:`raw_paths` and
    :attr:`optimized_paths` (arrival order) and indexed by stamp; :meth:`answer` pairs the
    k-th goal or replan status of a stamp with the k-th paths of that stamp (the node
    publishes both paths before each such status).

    Parameters
    ----------
    context : rclpy.context.Context, optional
        Context of the client's node; a new isolated one (shut down by :meth:`close`) when
        omitted, initialised in ``domain``.
    namespace : str
        Namespace of the client's node: the planner's, so that relative names meet.
    node_name : str
        Name of the client's node.
    executor : rclpy.executors.Executor, optional
        An executor to add the node to (the caller's, which may also hold the planner
        node); the client's waits spin it. By default the client has its own.
    domain : int, optional
        ROS domain of a new context; ``ROS_DOMAIN_ID`` when omitted.
    planner_name : str
        Node name of the planner (its parameter services are ``<planner_name>/...``).
    frame_id : str
        Default frame of goals, starts, obstacles and service requests.
    latched_obstacles : bool
        Publish obstacles reliable + transient local (they reach both obstacle
        subscriptions of the node and late joiners), else volatile. Maps are always
        published reliable + transient local, depth 1, as map_server does.
    depth : int
        History depth of every publisher and subscription.
    process : PlannerProcess, optional
        The planner process; a wait fails at once with :class:`PlannerExited` when it ends.
    signal_handlers : bool
        Whether a new context installs rclpy's signal handlers. ``False`` leaves Ctrl-C a
        :class:`KeyboardInterrupt` for the caller (a command-line tool that stops its own
        processes).

    """

    def __init__(self, context: Optional[Context] = None, *, namespace: str = '',
                 node_name: str = 'apf_dwa_client', executor: Optional[Executor] = None,
                 domain: Optional[int] = None, planner_name: str = NODE_NAME,
                 frame_id: str = 'map', latched_obstacles: bool = True, depth: int = DEPTH,
                 process: Optional[PlannerProcess] = None, signal_handlers: bool = True
                 ) -> None:
        self._owns_context = context is None
        if context is None:
            context = Context()
            options = SignalHandlerOptions.ALL if signal_handlers else SignalHandlerOptions.NO
            rclpy.init(context=context, domain_id=domain, signal_handler_options=options)
        self.context: Context = context
        # The client's node has no parameters of its own to serve: no parameter services
        # (six fewer entities for its executor to visit on every wake-up).
        node = rclpy.create_node(node_name, context=context, namespace=namespace,
                                 start_parameter_services=False)
        self._owns_executor = executor is None
        if executor is None:
            executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        super().__init__(node, executor, planner_name, process)
        self.frame_id = frame_id
        latched, volatile = reliable_qos(depth, True), reliable_qos(depth, False)
        # No QoS event handlers: the executor visits each on every wake-up (qos.py), and
        # the planner's inputs report a publisher they cannot take in its own log.
        pub, sub = self.node.create_publisher, self.node.create_subscription
        quiet_pub, quiet_sub = NO_PUBLISHER_EVENTS, NO_SUBSCRIPTION_EVENTS
        self.goal_publisher = pub(PoseStamped, 'goal_pose', volatile, event_callbacks=quiet_pub)
        self.start_publisher = pub(PoseWithCovarianceStamped, 'initialpose', volatile,
                                   event_callbacks=quiet_pub)
        self.obstacle_publisher = pub(MarkerArray, 'obstacles',
                                      latched if latched_obstacles else volatile,
                                      event_callbacks=quiet_pub)
        # A transient-local publisher matches both obstacle subscriptions of the node.
        self._obstacle_matches = 2 if latched_obstacles else 1
        self.map_publisher = pub(OccupancyGrid, 'map', MAP_QOS, event_callbacks=quiet_pub)
        self.outputs = OutputLog()
        self.statuses = self.outputs.statuses
        self.raw_paths = self.outputs.raw_paths
        self.optimized_paths = self.outputs.optimized_paths
        # Paths and statuses arrive as bytes (answers.MessageLog): no object per pose or key.
        self.path_subscriptions = [
            sub(PathMsg, topic, self._keeper(topic), latched, raw=True,
                event_callbacks=quiet_sub)
            for topic in ('raw_path', 'optimized_path')]
        self.status_subscription = sub(DiagnosticArray, 'planning_status',
                                       self._keeper('planning_status'), latched, raw=True,
                                       event_callbacks=quiet_sub)
        self.plan_client = self.node.create_client(GetPlan, 'plan')
        self._last_stamp_ns = 0
        self._closed = False

    # -- life cycle ------------------------------------------------------------------------

    def __enter__(self) -> 'PlannerClient':
        """Return the client."""
        return self

    def __exit__(self, kind: Optional[Type[BaseException]], error: Optional[BaseException],
                 trace: Optional[TracebackType]) -> None:
        """:meth:`close` the client."""
        self.close()

    def close(self) -> None:
        """Destroy the node; shut down the executor and context the client made."""
        if self._closed:
            return
        self._closed = True
        if self._owns_executor:
            self.executor.shutdown(timeout_sec=1.0)
        else:
            self.executor.remove_node(self.node)
        self.node.destroy_node()
        if self._owns_context:
            self.context.try_shutdown()

    # -- waiting ---------------------------------------------------------------------------

    def wait_for_planner(self, timeout: float) -> bool:
        """
        Wait until the planner's topics and services are matched.

        Parameters
        ----------
        timeout : float
            Longest wait in s.

        Returns
        -------
        bool
            Whether every subscription, publisher and service of the planner was
            discovered in time (false also when the watched process ended).

        """
        services = (self.plan_client, *self.parameter_clients)

        def ready() -> bool:
            return (self.goal_publisher.get_subscription_count() >= 1
                    and self.start_publisher.get_subscription_count() >= 1
                    and self.map_publisher.get_subscription_count() >= 1
                    and self.obstacle_publisher.get_subscription_count()
                    >= self._obstacle_matches
                    and self.status_subscription.get_publisher_count() >= 1
                    and all(s.get_publisher_count() >= 1 for s in self.path_subscriptions)
                    and all(c.service_is_ready() for c in services))

        try:
            self.spin_until(ready, timeout, 'the planner')
        except (TimeoutError, PlannerExited):
            return False
        return True

    # -- inputs ----------------------------------------------------------------------------

    def next_stamp(self) -> Stamp:
        """Return a fresh stamp: the node clock's now, later than every stamp before."""
        now = self.node.get_clock().now().nanoseconds
        self._last_stamp_ns = max(now, self._last_stamp_ns + 1)
        return divmod(self._last_stamp_ns, 1_000_000_000)

    def set_obstacles(self, circles: npt.ArrayLike, frame_id: Optional[str] = None,
                      ns: str = 'obstacles') -> None:
        """
        Publish the whole obstacle state: ``DELETEALL``, then one cylinder per circle.

        Parameters
        ----------
        circles : array_like, shape (N, 3)
            Circles ``(x, y, r)`` in m (copied as given; the planner checks them).
        frame_id : str, optional
            Frame of the markers; :attr:`frame_id` by default.
        ns : str
            Marker namespace.

        """
        self.publish_markers(obstacles_to_markers(
            circles, self.frame_id if frame_id is None else frame_id, ns=ns))

    def publish_markers(self, markers: Union[MarkerArray, Sequence[object]]) -> None:
        """Publish a ``MarkerArray`` (or a list of markers) as it is, on ``obstacles``."""
        msg = markers if isinstance(markers, MarkerArray) else MarkerArray(
            markers=list(markers))
        self.obstacle_publisher.publish(msg)

    def set_map(self, values: npt.ArrayLike, resolution: float,
                origin: Sequence[float] = (0.0, 0.0, 0.0), frame_id: Optional[str] = None,
                *, stamp: Optional[Stamp] = None) -> Stamp:
        """
        Publish a map on ``map`` (latched: the planner gets it whenever it starts).

        Parameters
        ----------
        values : array_like of int, shape (rows, cols)
            ``nav_msgs/OccupancyGrid`` cell values: -1 unknown, 0..100 occupancy in percent
            (the planner's ``occupied_threshold`` and ``unknown_is_obstacle`` decide which
            are obstacles); row 0 at the origin, column 0 at its side. Copied as given (the
            planner checks them).
        resolution : float
            Cell side in m.
        origin : sequence of float
            ``(x, y, yaw)`` of cell (0, 0)'s outer corner in m, m and rad.
        frame_id : str, optional
            Frame of the map; :attr:`frame_id` by default.
        stamp : tuple of int, optional
            ``header.stamp``; :meth:`next_stamp` by default.

        Returns
        -------
        tuple of int
            The map's stamp: the planner's statuses carry it as ``map_stamp`` once they use
            this map (see :meth:`uses_map`).

        """
        key = self.next_stamp() if stamp is None else (int(stamp[0]), int(stamp[1]))
        frame = self.frame_id if frame_id is None else frame_id
        self.publish_map(map_msg(values, resolution, origin, frame, key))
        return key

    def publish_map(self, msg: OccupancyGrid) -> None:
        """Publish an ``OccupancyGrid`` as it is (also a malformed one), on ``map``."""
        self.map_publisher.publish(msg)

    @staticmethod
    def uses_map(stamp: Optional[Stamp]) -> Callable[[Answer], bool]:
        """
        Return a predicate for :meth:`wait_for_answer`: the answer used the map of ``stamp``.

        Parameters
        ----------
        stamp : tuple of int or None
            What :meth:`set_map` returned; ``None`` for an answer without a map.

        Returns
        -------
        callable
            ``answer -> bool``, true when the status's ``map_stamp`` is that stamp.

        """
        expected = 'none' if stamp is None else stamp_text(stamp)
        return lambda answer: answer.values.get('map_stamp') == expected

    def set_start(self, x: float, y: float, frame_id: Optional[str] = None) -> None:
        """
        Publish an ``initialpose``: the start of the next plans.

        Parameters
        ----------
        x, y : float
            Start in m.
        frame_id : str, optional
            Its frame; :attr:`frame_id` by default.

        """
        msg = PoseWithCovarianceStamped()
        msg.header.frame_id = self.frame_id if frame_id is None else frame_id
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
        msg.pose.pose.orientation.w = 1.0
        self.start_publisher.publish(msg)

    def send_goal(self, x: float, y: float, frame_id: Optional[str] = None, *,
                  z: float = 0.0,
                  orientation: Optional[Tuple[float, float, float, float]] = None,
                  stamp: Optional[Stamp] = None) -> Stamp:
        """
        Publish a goal on ``goal_pose``.

        Parameters
        ----------
        x, y : float
            Goal in m.
        frame_id : str, optional
            Its frame; :attr:`frame_id` by default.
        z : float
            Height in m (ignored by the planner, which refuses a non-finite one).
        orientation : tuple of float, optional
            Quaternion ``(x, y, z, w)``; the identity by default.
        stamp : tuple of int, optional
            ``(sec, nanosec)``; :meth:`next_stamp` by default. A zero stamp makes the
            planner stamp its answer with its own clock.

        Returns
        -------
        tuple of int
            The stamp the answer will carry.

        """
        key = self.next_stamp() if stamp is None else (int(stamp[0]), int(stamp[1]))
        frame = self.frame_id if frame_id is None else frame_id
        self.goal_publisher.publish(goal_msg(x, y, key, frame, z, orientation))
        return key

    # -- outputs ---------------------------------------------------------------------------

    def _keeper(self, topic: str) -> Callable[[object], None]:
        """Return the callback that keeps a message of ``topic`` in :attr:`outputs`."""
        def keep(msg: object) -> None:
            self.outputs.keep(topic, msg)
        return keep

    def arrival(self, stamp: Stamp, topic: str = 'planning_status') -> Optional[float]:
        """Return :func:`time.perf_counter` at the first message of ``topic`` with ``stamp``."""
        return self.outputs.arrival(stamp, topic)

    def received_ns(self, stamp: Stamp, topic: str = 'planning_status'
                    ) -> Optional[Tuple[int, int]]:
        """Return :func:`time.time_ns` when that message's callback began, and when it ended."""
        return self.outputs.received_ns(stamp, topic)

    def statuses_for(self, stamp: Stamp,
                     trigger: Optional[str] = None) -> List[DiagnosticArray]:
        """Return the statuses received with this stamp (and ``trigger``), in order."""
        return self.outputs.statuses_for(stamp, trigger)

    def answer(self, stamp: Stamp) -> Optional[Answer]:
        """Return the latest goal or replan answer with this stamp, ``None`` before."""
        return self.outputs.answer(stamp)

    def wait_for_answer(self, stamp: Stamp, timeout: float,
                        predicate: Optional[Callable[[Answer], bool]] = None) -> Answer:
        """
        Wait for the answer to a goal (or its replan) that satisfies ``predicate``.

        Parameters
        ----------
        stamp : tuple of int
            What :meth:`send_goal` returned.
        timeout : float
            Longest wait in s.
        predicate : callable, optional
            Accepts the latest answer, for example ``lambda a: a.values['obstacles'] ==
            '1'`` (a replan after the obstacles arrived keeps the goal's stamp); any answer
            by default.

        Returns
        -------
        Answer
            The latest answer with this stamp, satisfying ``predicate``.

        Raises
        ------
        TimeoutError
            When no such answer arrived in time.

        """
        found: List[Answer] = []

        def done() -> bool:
            answer = self.answer(stamp)
            if answer is not None and (predicate is None or predicate(answer)):
                found.append(answer)
                return True
            return False

        self.spin_until(done, timeout, f'the answer for stamp {stamp}')
        return found[-1]

    def plan(self, start: Optional[Sequence[float]], goal: Sequence[float], timeout: float,
             frame_id: Optional[str] = None, stamp: Optional[Stamp] = None) -> Answer:
        """
        Ask the ``plan`` service (``nav_msgs/srv/GetPlan``) and wait for its status too.

        Parameters
        ----------
        start : sequence of float or None
            Start ``(x, y)`` in m; ``None`` for the planner's current start.
        goal : sequence of float
            Goal ``(x, y)`` in m.
        timeout : float
            Longest wait in s for the response and its ``planning_status``.
        frame_id : str, optional
            Frame of start and goal; :attr:`frame_id` by default.
        stamp : tuple of int, optional
            Stamp of the goal; :meth:`next_stamp` by default.

        Returns
        -------
        Answer
            With ``optimized`` the response's path (empty on failure) and ``raw`` empty.

        Raises
        ------
        TimeoutError
            When the response or the status did not arrive in time.

        """
        deadline = time.monotonic() + timeout
        key = self.next_stamp() if stamp is None else stamp
        frame = self.frame_id if frame_id is None else frame_id
        request = plan_request(goal, key, start, '' if start is None else frame, frame)
        response: GetPlan.Response = self.call(self.plan_client, request, timeout,
                                               'the plan service')
        self.spin_until(lambda: self.statuses_for(key, 'service'),
                        max(0.0, deadline - time.monotonic()), 'the plan service status')
        return make_answer(self.statuses_for(key, 'service')[-1], np.zeros((0, 2)),
                           path_from_msg(response.plan))

    def barrier(self, timeout: float) -> None:
        """
        Wait until every status the planner published before has been received.

        Calls the ``plan`` service from (0, 0) to (0, 0), a plan of no steps that changes
        nothing, and waits for its status: statuses arrive in publication order.

        Parameters
        ----------
        timeout : float
            Longest wait in s.

        """
        self.plan((0.0, 0.0), (0.0, 0.0), timeout)
