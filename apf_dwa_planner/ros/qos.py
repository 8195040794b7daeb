"""
The QoS profiles of the planner's topics: reliable (latched or volatile), poses best effort.

Why each topic has its profile, and what matches it, is described once, in
``apf_dwa_msgs_notes/README.md`` (section "QoS compatibility").
"""

from rclpy.qos import DurabilityPolicy
from rclpy.qos import HistoryPolicy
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
