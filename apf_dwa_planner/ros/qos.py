"""
The QoS profiles of the planner's topics: reliable (latched or volatile), poses best effort.

Why each topic has its profile, and what matches it, is described once, in
``apf_dwa_msgs_notes/README.md`` (section "QoS compatibility"), as is which QoS events the
node watches (:func:`input_events`, :data:`NO_PUBLISHER_EVENTS`).
"""

from typing import Callable

from rclpy.event_handler import PublisherEventCallbacks
from rclpy.event_handler import QoSRequestedIncompatibleQoSInfo
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.impl.rcutils_logger import RcutilsLogger
from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
from rclpy.qos import qos_policy_name_from_kind
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy


def reliable_qos(depth: int, latched: bool) -> QoSProfile:
    """
    Return a reliable keep-last QoS profile, transient local when ``latched``, else volatile.

    Parameters
    ----------
    depth : int
        History depth in messages.
    latched : bool
        Transient local (late joiners get the last messages) instead of volatile.

    Returns
    -------
    rclpy.qos.QoSProfile
        The profile.

    """
    durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


OBSTACLE_DEPTH = 10
"""History depth of each obstacle subscription (incremental arrays beyond it are lost)."""

OUTPUT_QOS = reliable_qos(1, latched=True)
"""QoS of ``raw_path``, ``optimized_path`` and ``planning_status`` (latched, last one)."""

GOAL_QOS = reliable_qos(1, latched=False)
"""QoS of ``goal_pose`` and ``initialpose``: matches RViz tools and ``ros2 topic pub``."""

OBSTACLE_LATCHED_QOS = reliable_qos(OBSTACLE_DEPTH, latched=True)
"""QoS of the obstacle subscription that receives what latched publishers sent earlier."""

OBSTACLE_VOLATILE_QOS = reliable_qos(OBSTACLE_DEPTH, latched=False)
"""QoS of the obstacle subscription that matches volatile publishers."""

MAP_QOS = reliable_qos(1, latched=True)
"""QoS of ``map`` (subscription and the client's publisher): what map_server and
slam_toolbox publish, so a map latched before or after the node starts is received."""

POSE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)
"""QoS of ``pose`` and ``odom``: best effort, volatile, the newest only, so that it matches
reliable, best-effort and transient-local publishers (AMCL's ``amcl_pose``, slam_toolbox's
``pose``, a simulator's odometry)."""

MARKERS_QOS = OUTPUT_QOS
"""QoS of ``planning_markers``: reliable, transient local, the last array (RViz's display
gets the markers of the last plan when it joins)."""


NO_PUBLISHER_EVENTS = PublisherEventCallbacks(use_default_callbacks=False)
"""Event callbacks of the node's publishers and the client's: none.

rclpy gives every publisher and subscription two event handlers by default (incompatible QoS,
incompatible type), and its executor visits each of them on every wake-up: 23 handlers cost
the planner node about 190 us of a 360 us wake-up (scratch measure of
``wait_for_ready_callbacks`` with nothing ready). A subscriber that cannot take our outputs
is told so by its own handlers (rclpy's and rclcpp's defaults, RViz's display status)."""

NO_SUBSCRIPTION_EVENTS = SubscriptionEventCallbacks(use_default_callbacks=False)
"""Event callbacks of the client's subscriptions and of the transient-local obstacle
subscription (a volatile publisher is expected to miss it and meets the volatile one): none."""


def input_events(logger: RcutilsLogger, topic: str) -> SubscriptionEventCallbacks:
    """
    Return the event callbacks of an input subscription: a warning on incompatible QoS only.

    A goal, pose, map or obstacle publisher whose QoS the subscription cannot take is the
    silent failure of a ROS node (nothing arrives), so the node says so in its own log; the
    incompatible-type handler, which the peer's defaults also report, is left out
    (:data:`NO_PUBLISHER_EVENTS` says why each handler counts).

    Parameters
    ----------
    logger : rclpy.impl.rcutils_logger.RcutilsLogger
        The node's logger.
    topic : str
        The subscription's topic as created (relative), for the message.

    Returns
    -------
    rclpy.event_handler.SubscriptionEventCallbacks
        The callbacks to pass to ``create_subscription``.

    """
    def warn(event: QoSRequestedIncompatibleQoSInfo) -> None:
        policy = qos_policy_name_from_kind(event.last_policy_kind)
        logger.warning(
            f'{topic}: a publisher offers a QoS this subscription cannot take (policy '
            f'{policy}; {event.total_count} such publisher(s) so far): its messages are not '
            f'received; see the QoS section of apf_dwa_msgs_notes/README.md')
    callback: Callable[[QoSRequestedIncompatibleQoSInfo], None] = warn
    return SubscriptionEventCallbacks(incompatible_qos=callback, use_default_callbacks=False)
