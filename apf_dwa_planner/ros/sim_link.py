"""
The ROS plumbing of the test-tooling simulation: a robot's pose out, the planner's path in.

:class:`SimLink` sits on a :class:`~apf_dwa_planner.ros.client.PlannerClient`'s node (and so
on its executor): it publishes a simulated robot's pose on ``pose``
(``geometry_msgs/PoseWithCovarianceStamped``, as AMCL does) or ``odom``
(``nav_msgs/Odometry``, as a simulator's ground truth), keeps the newest ``optimized_path``,
and runs timers. The simulation itself (:mod:`apf_dwa_planner.tools.sim_robot`,
:mod:`apf_dwa_planner.tools.sim_mapper`) is plain numpy in the tools layer and reaches ROS
only through this class and the client (maps go out with
:meth:`~apf_dwa_planner.ros.client.PlannerClient.set_map`). It is test tooling: the tests,
the demo's exploration scene and the mission benchmark use it.
"""

from __future__ import annotations

import math
from typing import Callable, Optional, Tuple

from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.conversions import Stamp
from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.conversions import stamp_msg
from apf_dwa_planner.ros.conversions import yaw_quaternion
from apf_dwa_planner.ros.qos import OUTPUT_QOS
from apf_dwa_planner.ros.qos import POSE_QOS
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
import numpy as np
import numpy.typing as npt
from rclpy.node import Node
from rclpy.timer import Timer

FloatArray = npt.NDArray[np.float64]


class SimLink:
    """
    A simulated robot's pose publisher and path subscriber, on a client's node.

    Parameters
    ----------
    node : rclpy.node.Node
        The client's node (``PlannerClient.node``), in the planner's namespace.
    frame_id : str
        Frame of the poses (the planner's ``frame_id`` for poses it takes).
    odom : bool
        Publish ``nav_msgs/Odometry`` on ``odom`` instead of a
        ``PoseWithCovarianceStamped`` on ``pose``.
    topic : str, optional
        Another topic name for the poses.

    Attributes
    ----------
    path : ndarray, shape (N, 2) or None
        The newest ``optimized_path`` received (empty: the planner cleared it), ``None``
        before any.
    path_stamp : tuple of int
        Its ``header.stamp``.
    paths : int
        How many paths were received.

    """

    def __init__(self, node: Node, frame_id: str = 'map', odom: bool = False,
                 topic: Optional[str] = None) -> None:
        self.node = node
        self.frame_id = frame_id
        self.odom = odom
        kind = Odometry if odom else PoseWithCovarianceStamped
        name = topic if topic is not None else ('odom' if odom else 'pose')
        self.pose_publisher = node.create_publisher(kind, name, POSE_QOS)
        self.path: Optional[FloatArray] = None
        self.path_stamp: Stamp = (0, 0)
        self.paths = 0
        self.path_subscription = node.create_subscription(PathMsg, 'optimized_path',
                                                          self._on_path, OUTPUT_QOS)
        self._timers: list = []

    def _on_path(self, msg: PathMsg) -> None:
        self.path = path_from_msg(msg)
        self.path_stamp = stamp_key(msg.header.stamp)
        self.paths += 1

    def now_ns(self) -> int:
        """Return the node's clock in ns."""
        return int(self.node.get_clock().now().nanoseconds)

    def publish_pose(self, x: float, y: float, yaw: float = 0.0,
                     stamp: Optional[Stamp] = None, frame_id: Optional[str] = None) -> None:
        """
        Publish the robot's pose.

        Parameters
        ----------
        x, y : float
            Position in m.
        yaw : float
            Heading in rad.
        stamp : tuple of int, optional
            ``header.stamp``; the node's clock now by default (``(0, 0)`` for a zero stamp).
        frame_id : str, optional
            ``header.frame_id``; :attr:`frame_id` by default.

        """
        msg = Odometry() if self.odom else PoseWithCovarianceStamped()
        msg.header.frame_id = self.frame_id if frame_id is None else frame_id
        if stamp is None:
            msg.header.stamp = self.node.get_clock().now().to_msg()
        else:
            msg.header.stamp = stamp_msg(stamp)
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
        msg.pose.pose.orientation = yaw_quaternion(yaw if math.isfinite(yaw) else 0.0)
        self.pose_publisher.publish(msg)

    def every(self, period: float, callback: Callable[[], None]) -> Timer:
        """Call ``callback`` every ``period`` s while the executor spins; return the timer."""
        timer = self.node.create_timer(period, callback)
        self._timers.append(timer)
        return timer

    def close(self) -> None:
        """Destroy the timers, the publisher and the subscription."""
        for timer in self._timers:
            self.node.destroy_timer(timer)
        self._timers = []
        self.node.destroy_publisher(self.pose_publisher)
        self.node.destroy_subscription(self.path_subscription)

    def pose_subscribers(self) -> Tuple[int, int]:
        """Return the subscription counts of the pose topic and the path's publishers."""
        return (self.pose_publisher.get_subscription_count(),
                self.path_subscription.get_publisher_count())
