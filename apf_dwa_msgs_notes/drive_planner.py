"""
Drive a running ``apf_dwa_planner`` node from rclpy: obstacles and a goal in, answers out.

Start the planner first (``ros2 run apf_dwa_planner planner`` or ``planner``), then run
``python drive_planner.py`` in the same ROS domain. It publishes one obstacle as a latched
MarkerArray, sends a stamped goal, waits for the ``planning_status`` with that stamp and the
optimized path, then asks the same question through the ``plan`` service. Exit code 0 when
both answers are a success, 1 otherwise (or when the planner does not answer in time).
"""

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from nav_msgs.srv import GetPlan
import rclpy
from rclpy.qos import DurabilityPolicy
from rclpy.qos import QoSProfile
from rclpy.qos import ReliabilityPolicy
from visualization_msgs.msg import Marker
from visualization_msgs.msg import MarkerArray

# Reliable + transient local: matches the planner's outputs (so the last answer is received
# even when it was published before this subscription existed) and latches the obstacles.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
TIMEOUT = 10.0  # s, for each wait


def spin_until(node, condition, what):
    """Spin ``node`` until ``condition()`` holds; raise ``TimeoutError`` after TIMEOUT."""
    deadline = time.monotonic() + TIMEOUT
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f'no {what} within {TIMEOUT:g} s; is the planner running?')
        rclpy.spin_once(node, timeout_sec=0.05)


def obstacle_markers():
    """Return the whole obstacle state: DELETEALL, then one cylinder of radius 0.5 m."""
    clear = Marker(action=Marker.DELETEALL)
    rock = Marker(ns='rocks', id=1, type=Marker.CYLINDER, action=Marker.ADD)
    rock.header.frame_id = 'map'
    rock.pose.position.x, rock.pose.position.y = 3.0, 0.0
    rock.pose.orientation.w = 1.0
    rock.scale.x = rock.scale.y = 1.0  # diameter in m: radius = max(x, y) / 2
    rock.scale.z = 0.5
    return MarkerArray(markers=[clear, rock])


def main():
    """Send obstacles and a goal, print the answers; return the exit code."""
    rclpy.init()
    node = rclpy.create_node('planner_client')
    try:
        obstacles = node.create_publisher(MarkerArray, 'obstacles', LATCHED)
        goals = node.create_publisher(PoseStamped, 'goal_pose', 10)
        paths, statuses = [], []
        node.create_subscription(Path, 'optimized_path', paths.append, LATCHED)
        node.create_subscription(DiagnosticArray, 'planning_status', statuses.append, LATCHED)

        obstacles.publish(obstacle_markers())
        spin_until(node, lambda: goals.get_subscription_count() > 0
                   and obstacles.get_subscription_count() > 0, 'planner subscriptions')

        goal = PoseStamped()
        goal.header.frame_id = 'map'
        goal.header.stamp = node.get_clock().now().to_msg()  # the answers carry this stamp
        goal.pose.position.x, goal.pose.position.y = 6.0, 0.0
        goal.pose.orientation.w = 1.0
        goals.publish(goal)

        # One status per goal; if the obstacles reach the planner after the goal, a replan
        # follows with the same stamp. Wait for the answer that saw the obstacle.
        def answer():
            for status in reversed(statuses):
                values = {kv.key: kv.value for kv in status.status[0].values}
                if status.header.stamp == goal.header.stamp and values['obstacles'] == '1':
                    return status.status[0], values
            return None

        spin_until(node, answer, 'planning_status for the goal')
        status, values = answer()
        print(f"{values['result']}: {status.message}")
        ok = values['result'] == 'SUCCESS'
        if ok:
            spin_until(node, lambda: paths and paths[-1].header.stamp == goal.header.stamp
                       and len(paths[-1].poses) > 0, 'optimized_path')
            points = [(p.pose.position.x, p.pose.position.y) for p in paths[-1].poses]
            print('optimized path:', ', '.join(f'({x:.2f}, {y:.2f})' for x, y in points))

        # The same question through the service; an empty start frame means the current
        # start. The reason of a failure is on planning_status, the path is then empty.
        client = node.create_client(GetPlan, 'plan')
        spin_until(node, client.service_is_ready, 'plan service')
        request = GetPlan.Request()
        request.goal = goal
        future = client.call_async(request)
        spin_until(node, future.done, 'plan response')
        poses = future.result().plan.poses
        print(f'plan service: {len(poses)} poses')
        ok = ok and len(poses) > 0
        return 0 if ok else 1
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
