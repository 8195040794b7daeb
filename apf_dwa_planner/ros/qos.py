"""
The QoS profiles of the planner's topics: all reliable, keep last, latched or volatile.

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
