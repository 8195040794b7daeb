"""
Helpers of the moving-robot tests (issue 15): a harness with a robot's pose, worlds, checks.

Not a test module, imported as ``from sim_harness import ...`` like :mod:`ros_harness`.

* :class:`MovingHarness`: the shared :class:`ros_harness.NodeHarness` with a
  :class:`~apf_dwa_planner.ros.client.SimLink` on the client's node (poses on ``pose``, the
  newest ``optimized_path``) and a second one on ``odom``; :meth:`MovingHarness.mission`
  runs :class:`~apf_dwa_planner.tools.sim_mission.MissionRun` on its executor.
* Worlds: :func:`world` (a drawn map as a :class:`~apf_dwa_planner.tools.sim_mission.World`),
  :func:`closed_door` (two rooms, the door between them shut).
* Checks: :func:`truth_clearance` (the driven trajectory against the true walls).
"""

import time

from apf_dwa_planner.ros.client import SimLink
from apf_dwa_planner.tools import maps
from apf_dwa_planner.tools.sim_mission import MissionRun
from apf_dwa_planner.tools.sim_mission import World
from map_harness import map_clearance
import numpy as np
from ros_harness import NodeHarness

EXPLORE = {'unknown_is_obstacle': False, 'replan_period': 0.5}
"""Parameters of the planner for exploration in the tests (the period halved, the speed
doubled: the same metres between two replans as 1 m/s and 1 s)."""

SPEED = 2.0
"""The simulated robot's speed in the tests, m/s."""

MAP_PERIOD = 0.5
"""Seconds between two maps of the simulated mapper in the tests."""


class MovingHarness(NodeHarness):
    """The shared harness with a robot's pose on ``pose`` and ``odom`` (SimLinks)."""

    DEADLINE = 30.0

    def __init__(self, domain_id, overrides, setup=None):
        super().__init__(domain_id, overrides, setup)
        self.link = SimLink(self.probe)
        self.odom = SimLink(self.probe, odom=True)
        self.spin_until(lambda: self.link.pose_subscribers()[0] >= 1
                        and self.odom.pose_subscribers()[0] >= 1, 'the pose subscriptions')

    def pose(self, x, y, stamp=None, frame='map', odom=False):
        """Publish a pose of the robot (now by default) and let the node take it."""
        (self.odom if odom else self.link).publish_pose(x, y, 0.0, stamp, frame)

    def wait_start(self, xy):
        """Wait until the node's newest start is ``xy``."""
        self.spin_until(lambda: self.node.start == tuple(float(v) for v in xy),
                        f'the start {xy}')

    def pause(self, seconds):
        """Spin the executor for ``seconds`` (timers run meanwhile)."""
        end = time.monotonic() + seconds
        self.spin_until(lambda: time.monotonic() >= end, 'a pause', timeout=seconds + 5.0)

    def mission(self, world_, timeout=90.0, settle=3.0, **kwargs):
        """Run a mission of the simulated robot and mapper; return its result."""
        options = {'speed': SPEED, 'map_period': MAP_PERIOD}
        options.update(kwargs)
        run = MissionRun(self.client, world_, **options)
        try:
            return run.run(timeout, settle)
        finally:
            run.close()


def world(scene):
    """Return a drawn map scene as a hidden world, its start and goal the mission's."""
    return World(scene.name, scene.values, scene.resolution, scene.origin, scene.start,
                 scene.goal)


def closed_door(resolution=0.05):
    """
    Draw two rooms of 8 x 6 m side by side, the door between them shut; the goal in the far one.

    The robot starts in the west room 6.5 m from the dividing wall, beyond the sensor's range:
    it drives towards the goal, sees the wall and its shut door, tries round the wall's ends
    that it has not seen yet, and finds every way shut.
    """
    canvas = maps.Canvas(16.15, 6.15, resolution)
    canvas.walls(0.15)
    canvas.box(8.0, 0.0, 8.15, 6.15)              # the dividing wall
    canvas.box(8.0, 2.5, 8.15, 3.5, 100)          # its door, shut
    return World('closed_door', canvas.values, resolution, (0.0, 0.0, 0.0), (1.5, 3.0),
                 (12.0, 3.0))


def truth_clearance(result, scene_values, resolution, origin=(0.0, 0.0, 0.0)):
    """Return the least distance in m from the driven trajectory to a true occupied cell."""
    grid = maps.MapScene('truth', np.asarray(scene_values, dtype=np.int8), resolution,
                         (0.0, 0.0), (0.0, 0.0), origin).occupancy()
    return map_clearance(grid, result.trajectory, cap=1.0)
