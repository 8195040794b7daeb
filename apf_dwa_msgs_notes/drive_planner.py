"""
Drive a running ``apf_dwa_planner`` node with the project's client: obstacles and a goal in.

Start the planner first (``ros2 run apf_dwa_planner planner`` or ``.venv/bin/planner``), then
run ``python drive_planner.py`` in the same ROS domain. It publishes one obstacle (a latched
MarkerArray), sends a stamped goal, waits for the answer with that stamp, then asks the same
question through the ``plan`` service. Exit code 0 when both answers are a success, 1
otherwise (or when the planner does not answer in time).
"""

import sys

from apf_dwa_planner.ros.client import PlannerClient

TIMEOUT = 10.0  # s, for each wait


def main():
    """Send obstacles and a goal, print the answers; return the exit code."""
    with PlannerClient(node_name='planner_client') as client:
        if not client.wait_for_planner(TIMEOUT):
            print(f'no planner within {TIMEOUT:g} s; is it running in this ROS domain?')
            return 1
        # The whole obstacle state: DELETEALL, then a cylinder of radius 0.5 m at (3, 0).
        client.set_obstacles([(3.0, 0.0, 0.5)])
        stamp = client.send_goal(6.0, 0.0)  # the answers carry this stamp
        # One answer per goal; if the obstacles reach the planner after the goal, a replan
        # follows with the same stamp. Wait for the answer that saw the obstacle.
        answer = client.wait_for_answer(stamp, TIMEOUT,
                                        lambda a: a.values['obstacles'] == '1')
        print(f'{answer.status}: {answer.message}')
        if answer.success:
            print('optimized path:', ', '.join(f'({x:.2f}, {y:.2f})'
                                               for x, y in answer.optimized))
        # The same question through the service, from the planner's current start. The
        # reason of a failure is on planning_status; the path is then empty.
        service = client.plan(None, (6.0, 0.0), TIMEOUT)
        print(f'plan service: {len(service.optimized)} poses')
        return 0 if answer.success and service.success else 1


if __name__ == '__main__':
    sys.exit(main())
