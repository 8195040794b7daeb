"""
Shared helpers of the node tests: thin fixtures on the one client, checks, rejection tables.

Not a test module (pytest collects ``test_*.py`` only): the tests of ``test/ros`` and
``test/process`` import it as ``from ros_harness import ...`` (``test/conftest.py`` puts this
folder on ``sys.path``). Every wait is bounded: the client spins until a condition holds or a
deadline passes (:meth:`apf_dwa_planner.ros.client.PlannerClient.spin_until`).

* Messages and checks: :func:`goal_msg`, :func:`plan_request`, :func:`circle_marker`,
  :func:`statuses_for`, :func:`same_circles`, :func:`ring`, :func:`assert_valid_path`.
* Tables: :data:`PARAMETER_REJECTIONS` (every rejected parameter set, by type and value),
  :data:`START_UP_REJECTIONS` (every rejected start-up value), each used in process and
  through a child process, and :data:`BAD_MAPS` (every refused map message).
* Maps: :func:`scene_map_msg`, :func:`bad_map_msg`, :func:`map_clearance`,
  :func:`assert_path_clear_of_map`, :class:`LogCapture` (the log lines written in this
  process), :func:`log_lines`.
* In process: :class:`NodeHarness`, a planner node and a
  :class:`~apf_dwa_planner.ros.client.PlannerClient` in a fresh namespace of an isolated
  context, spun by one executor in the test thread; :func:`harness_factory`.
* Child processes: :class:`PlannerProcess` (the client's, started in a folder and domain),
  :func:`probe_in` and :func:`watch` (a client watching it), :func:`other_domain`,
  :func:`cpu_seconds`, :func:`error_lines`, :func:`run_client`.
"""

import itertools
import math
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import uuid

from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.ros import client
from apf_dwa_planner.ros.client import PlannerClient
from apf_dwa_planner.ros.conversions import plan_request as plan_request_of
from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.map_conversions import map_msg
from apf_dwa_planner.ros.markers import obstacles_to_markers
from apf_dwa_planner.ros.node import PlannerNode
from apf_dwa_planner.ros.status import status_values
from apf_dwa_planner.tools.grid_reference import square_clearance
from apf_dwa_planner.tools.maps import room_with_door
from builtin_interfaces.msg import Time
import numpy as np
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.msg import ParameterValue
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from visualization_msgs.msg import Marker

REPO = Path(__file__).resolve().parents[1]
PARAMS_FILE = REPO / 'config' / 'planner.yaml'
STARTUP_TIMEOUT = 30.0  # s, until a child's interface is discovered
ANSWER_TIMEOUT = 15.0  # s, for one answer of a child
EXIT_TIMEOUT = 15.0  # s, from SIGINT (or a bad start) until a child has exited
MARGIN = 0.2  # m, the default safety_margin


def stamp_sequence(first_sec, nanosec=500):
    """Return an endless iterator of distinct non-zero stamps, seconds from ``first_sec``."""
    return (Time(sec=sec, nanosec=nanosec) for sec in itertools.count(first_sec))


# ------------------------------------------------------------------------------------------
# Messages and checks
# ------------------------------------------------------------------------------------------

def plan_request(goal, stamp, start=None, start_frame='', goal_frame='map'):
    """Build a ``plan`` request (:func:`apf_dwa_planner.ros.conversions.plan_request`)."""
    return plan_request_of(goal, stamp_key(stamp), start, start_frame, goal_frame)


def circle_marker(ns='obs', mid=0, x=0.0, y=0.0, r=0.5, action=Marker.ADD,
                  mtype=Marker.CYLINDER, frame='map', scale=None):
    """
    Build one marker of the circle ``(x, y, r)`` with this key, type and action.

    Built by :func:`apf_dwa_planner.ros.markers.obstacles_to_markers` (which copies values
    without checking them, so this also builds the invalid markers of the robustness tests).

    Parameters
    ----------
    ns : str
        Namespace (first half of the key).
    mid : int
        Id (second half of the key).
    x, y, r : float
        Centre and radius in m.
    action, mtype : int
        ``Marker`` action and type.
    frame : str
        ``header.frame_id``.
    scale : tuple of float, optional
        ``(scale.x, scale.y)`` in m instead of ``(2 r, 2 r)``.

    Returns
    -------
    visualization_msgs.msg.Marker
        The marker (``scale.z`` 1 m).

    """
    marker = obstacles_to_markers([(x, y, r)], frame, ns=ns, clear=False).markers[0]
    marker.id, marker.type, marker.action = mid, mtype, action
    if scale is not None:
        marker.scale.x, marker.scale.y = scale
    return marker


def statuses_for(messages, stamp, trigger=None):
    """Return the ``planning_status`` messages with this stamp (and ``trigger`` value)."""
    return [s for s in messages if s.header.stamp == stamp and (
        trigger is None or status_values(s).get('trigger') == trigger)]


def same_circles(a, b):
    """Whether two obstacle arrays hold the same rows ``(x, y, r)``, in any order."""
    rows_a = sorted(map(tuple, np.asarray(a, dtype=float).reshape(-1, 3).tolist()))
    rows_b = sorted(map(tuple, np.asarray(b, dtype=float).reshape(-1, 3).tolist()))
    return rows_a == rows_b


def ring(centre, radius, count, r):
    """Return ``count`` circles of radius ``r`` in m evenly on a circle, shape (count, 3)."""
    angles = np.linspace(0.0, 2.0 * math.pi, count, endpoint=False)
    return np.stack([centre[0] + radius * np.cos(angles), centre[1] + radius * np.sin(angles),
                     np.full(count, float(r))], axis=1)


def assert_valid_path(points, start, goal, obstacles, margin=MARGIN):
    """
    Check a planned path: from ``start`` exactly to ``goal``, clear by ``margin``.

    Every point keeps a surface distance of at least ``margin`` to every obstacle and every
    segment passes the paper's rectangle test (:func:`segments_clear`) with half-width
    ``margin``.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        The path in m.
    start, goal : tuple of float
        Expected first and last point in m.
    obstacles : array_like, shape (M, 3)
        Circles ``(x, y, r)`` in m.
    margin : float
        Clearance in m.

    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    assert len(points) >= 1
    assert np.all(np.isfinite(points))
    np.testing.assert_allclose(points[0], start, atol=1e-9)
    np.testing.assert_allclose(points[-1], goal, atol=1e-9)
    if len(obstacles):
        surface = np.hypot(points[:, None, 0] - obstacles[None, :, 0],
                           points[:, None, 1] - obstacles[None, :, 1]) - obstacles[None, :, 2]
        worst = np.unravel_index(np.argmin(surface), surface.shape)
        assert surface.min() >= margin - 1e-9, (
            f'point {points[worst[0]]} is {surface.min():.4f} m from obstacle '
            f'{obstacles[worst[1]]}')
        if len(points) > 1:
            clear = segments_clear(points[:-1], points[1:], obstacles, margin)
            assert clear.all(), f'segments {np.flatnonzero(~clear)} fail the rectangle test'


# ------------------------------------------------------------------------------------------
# Maps
# ------------------------------------------------------------------------------------------

def scene_map_msg(scene, frame='map', stamp=(0, 0)):
    """Build the ``OccupancyGrid`` of a :class:`~apf_dwa_planner.tools.maps.MapScene`."""
    return map_msg(scene.values, scene.resolution, scene.origin, frame, stamp)


def map_clearance(grid, points, cap=1.0):
    """
    Return the least distance in m from a path to the occupied squares and the map's edge.

    Exact for every segment (:func:`apf_dwa_planner.tools.grid_reference.square_clearance`,
    independent of the planner's model of cells as discs), capped at ``cap``.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(points) == 1:
        return square_clearance(grid, points[0], points[0], cap)
    return min(square_clearance(grid, a, b, cap) for a, b in zip(points[:-1], points[1:]))


def assert_path_clear_of_map(points, start, goal, grid, margin=MARGIN):
    """Check a path on a map: from ``start`` to ``goal``, every segment clear by ``margin``."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    assert len(points) >= 1 and np.all(np.isfinite(points))
    np.testing.assert_allclose(points[0], start, atol=1e-9)
    np.testing.assert_allclose(points[-1], goal, atol=1e-9)
    clearance = map_clearance(grid, points, cap=margin + 0.5)
    assert clearance >= margin - 1e-9, f'the path comes {clearance:.4f} m near an occupied cell'


BAD_MAP_SCENE = room_with_door()
"""The map the rows of :data:`BAD_MAPS` spoil: 240 x 200 cells of 0.05 m."""


def _poke(index, value):
    """Return a change of a map message that sets ``data[index]`` to ``value``."""
    def change(msg):
        msg.data[index] = value
    return change


def _orientation(x, y, z, w):
    """Return a change of a map message that sets its origin's orientation."""
    def change(msg):
        q = msg.info.origin.orientation
        q.x, q.y, q.z, q.w = x, y, z, w
    return change


BAD_MAPS = {
    # case: (change of a good map message of BAD_MAP_SCENE, words of the one warning line).
    # Used by test/ros/test_map.py (in process) and test/process/test_map_process.py.
    'resolution 0': (lambda m: setattr(m.info, 'resolution', 0.0), ['resolution', 'got 0']),
    'resolution negative': (lambda m: setattr(m.info, 'resolution', -0.05),
                            ['resolution', 'got -0.05']),
    'resolution nan': (lambda m: setattr(m.info, 'resolution', math.nan),
                       ['resolution', 'got nan']),
    'resolution inf': (lambda m: setattr(m.info, 'resolution', math.inf),
                       ['resolution', 'got inf']),
    'width 0': (lambda m: (setattr(m.info, 'width', 0), setattr(m, 'data', [])),
                ['width 0, height 200']),
    'height 0': (lambda m: (setattr(m.info, 'height', 0), setattr(m, 'data', [])),
                 ['width 240, height 0']),
    'data one short': (lambda m: setattr(m, 'data', m.data[:-1]),
                       ['data holds 47999 values', '240 x 200 = 48000']),
    'data one long': (lambda m: m.data.append(0), ['data holds 48001 values', '48000']),
    'value 101': (_poke(3 * 240 + 7, 101),
                  ['-1..100', 'got 101 at row 3, column 7 (data[727])']),
    'value -2': (_poke(48000 - 1, -2), ['-1..100', 'got -2 at row 199, column 239']),
    'value -128': (_poke(0, -128), ['got -128 at row 0, column 0']),
    '10^8 cells': (lambda m: (setattr(m.info, 'width', 10_000),
                              setattr(m.info, 'height', 10_000)),
                   ['10000 x 10000 = 100000000 cells', '25000000']),
    'frame odom': (lambda m: setattr(m.header, 'frame_id', 'odom'), ["'odom'", "'map'"]),
    'origin not normalised': (_orientation(0.0, 0.0, 0.0, 2.0), ['unit quaternion', 'norm 2']),
    'origin zero quaternion': (_orientation(0.0, 0.0, 0.0, 0.0), ['unit quaternion', 'norm 0']),
    'origin tilted': (_orientation(math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)),
                      ['rotation about z', '0.707107']),
    'origin nan': (lambda m: setattr(m.info.origin.position, 'x', math.nan),
                   ['origin position', 'nan']),
}
"""Every kind of map message the node refuses, keeping the map it had."""


def bad_map_msg(case, stamp=(0, 0)):
    """Return the map message of a case of :data:`BAD_MAPS`."""
    msg = scene_map_msg(BAD_MAP_SCENE, stamp=stamp)
    BAD_MAPS[case][0](msg)
    return msg


def log_lines(text, level='WARN', contains=''):
    """Return the lines of a log at ``level`` (``'INFO'``, ``'WARN'``...) holding ``contains``."""
    return [ln for ln in text.splitlines() if f'[{level}]' in ln and contains in ln]


class LogCapture:
    """
    The log lines the nodes of this process write (rcutils writes them to stderr).

    Parameters
    ----------
    capfd : pytest fixture
        pytest's capture of the file descriptors 1 and 2.

    """

    def __init__(self, capfd):
        self._capfd = capfd
        self.text = ''

    def read(self):
        """Return everything written so far in the test."""
        out, err = self._capfd.readouterr()
        self.text += out + err
        return self.text

    def mark(self):
        """Return a position: :meth:`since` gives the lines written after it."""
        return len(self.read())

    def since(self, mark, level='WARN', contains=''):
        """Return the lines of ``level`` holding ``contains`` written after ``mark``."""
        return log_lines(self.read()[mark:], level, contains)


# ------------------------------------------------------------------------------------------
# Rejection tables
# ------------------------------------------------------------------------------------------

T = ParameterType
_FIELDS = {
    T.PARAMETER_BOOL: 'bool_value', T.PARAMETER_INTEGER: 'integer_value',
    T.PARAMETER_DOUBLE: 'double_value', T.PARAMETER_STRING: 'string_value',
    T.PARAMETER_BYTE_ARRAY: 'byte_array_value', T.PARAMETER_BOOL_ARRAY: 'bool_array_value',
    T.PARAMETER_INTEGER_ARRAY: 'integer_array_value',
    T.PARAMETER_DOUBLE_ARRAY: 'double_array_value',
    T.PARAMETER_STRING_ARRAY: 'string_array_value',
}


def parameter_value(kind, value):
    """Build a ParameterValue of ROS type ``kind`` holding ``value`` (any type, even 99)."""
    msg = ParameterValue(type=kind)
    if kind in _FIELDS:
        setattr(msg, _FIELDS[kind], value)
    return msg


PARAMETER_REJECTIONS = [
    # (name, ROS type, value, words the reason must hold): every set the node must refuse,
    # changing nothing. Used by test/ros/test_parameters.py (node.set_parameters),
    # test/ros/test_robustness.py (the raw services, set and atomically) and
    # test/process/test_robustness_process.py (the services of a planner process).
    ('k_att', T.PARAMETER_DOUBLE, -1.0, ['k_att', '-1', '1/s^2']),
    ('k_att', T.PARAMETER_DOUBLE, math.nan, ['k_att', 'nan']),
    ('k_rep', T.PARAMETER_DOUBLE, -math.inf, ['k_rep', 'inf']),
    ('k_att', T.PARAMETER_DOUBLE, 1e7, ['k_att', '1e+06']),
    ('k_att', T.PARAMETER_BOOL, True, ['k_att', 'True']),
    ('k_att', T.PARAMETER_STRING, 'abc', ['k_att', 'abc']),
    ('k_att', T.PARAMETER_STRING, '5.0', ['k_att', '5.0']),
    ('k_att', T.PARAMETER_DOUBLE_ARRAY, [5.0], ['k_att', 'array']),
    ('k_att', T.PARAMETER_NOT_SET, None, []),  # `ros2 param delete`: rclpy's own reason
    ('step_size', T.PARAMETER_DOUBLE, 0.0, ['step_size', '0.0001']),
    ('step_size', T.PARAMETER_DOUBLE, 0.5, ['goal_tolerance', 'step_size']),
    ('safety_margin', T.PARAMETER_DOUBLE, -0.1, ['safety_margin', '-0.1']),
    ('timeout', T.PARAMETER_DOUBLE, 1e9, ['timeout', '3600']),
    ('num_candidates', T.PARAMETER_BOOL, True, ['num_candidates', 'True']),
    ('num_candidates', T.PARAMETER_INTEGER, -360, ['num_candidates', '-360']),
    ('num_candidates', T.PARAMETER_INTEGER, 3, ['num_candidates', '3', '8']),
    ('num_candidates', T.PARAMETER_DOUBLE, 2.5, ['num_candidates', '2.5']),
    ('num_candidates', T.PARAMETER_DOUBLE, 8.5, ['num_candidates', '8.5']),
    ('max_iterations', T.PARAMETER_INTEGER, 0, ['max_iterations', '0']),
    ('max_iterations', T.PARAMETER_INTEGER, 10 ** 12, ['max_iterations', '1000000000000']),
    ('max_iterations', T.PARAMETER_INTEGER, 2 ** 63 - 1, ['max_iterations']),
    ('max_iterations', T.PARAMETER_DOUBLE, 100.0, ['max_iterations', '100.0']),
    ('max_iterations', T.PARAMETER_BOOL, True, ['max_iterations', 'True']),
    ('oscillation_window', T.PARAMETER_INTEGER_ARRAY, [20], ['oscillation_window']),
    ('method', T.PARAMETER_INTEGER, 1, ['method', '1']),
    ('method', T.PARAMETER_STRING, '', ['method', 'improved']),
    ('method', T.PARAMETER_STRING, 'Improved', ['method', 'Improved']),
    ('method', T.PARAMETER_STRING, 'astar', ['method', 'astar']),
    ('method', T.PARAMETER_STRING, 'dwa', ['method', 'dwa']),
    ('shortening', T.PARAMETER_STRING, 'none', ['shortening', 'none']),
    ('shortening', T.PARAMETER_STRING, 'bogus', ['shortening', 'bogus']),
    ('shortening', T.PARAMETER_STRING_ARRAY, ['paper'], ['shortening']),
    ('replan_on_obstacle_change', T.PARAMETER_INTEGER, 1, ['replan_on_obstacle_change']),
    ('replan_on_obstacle_change', T.PARAMETER_STRING, 'true', ['replan_on_obstacle_change']),
    ('replan_on_obstacle_change', T.PARAMETER_STRING, 'yes',
     ['replan_on_obstacle_change', 'yes']),
    ('start', T.PARAMETER_BOOL_ARRAY, [True, False], ['start', 'bool', 'True']),
    ('start', T.PARAMETER_BYTE_ARRAY, [b'\x01', b'\x02'], ['start']),
    ('start', T.PARAMETER_STRING_ARRAY, ['1', '2'], ['start']),
    ('start', T.PARAMETER_DOUBLE_ARRAY, [1.0], ['start', '1 values']),
    ('start', T.PARAMETER_DOUBLE_ARRAY, [math.nan, 0.0], ['start', 'nan']),
    ('start', T.PARAMETER_DOUBLE_ARRAY, [0.0, math.inf], ['start', 'inf']),
    ('start', T.PARAMETER_DOUBLE_ARRAY, [1e300, 0.0], ['start', '1e+09']),
    ('start', T.PARAMETER_DOUBLE_ARRAY, [1.0, 2.0, 3.0], ['start', '3 values']),
    ('start', T.PARAMETER_DOUBLE, 1.0, ['start']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 2.0, -1.0], ['static_obstacles', '-1']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 1.0, math.inf], ['static_obstacles']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 1.0, 1e300],
     ['static_obstacles', '1e+09']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 2.0, 0.0],
     ['static_obstacles', 'radius', '0']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 2.0, 3.0, 4.0],
     ['static_obstacles', '4 values']),
    ('static_obstacles', T.PARAMETER_DOUBLE_ARRAY, [1.0, 2.0, 0.5, 3.0, 4.0, -1.0],
     ['static_obstacles', 'obstacle 1', '-1']),
    ('static_obstacles', T.PARAMETER_BOOL_ARRAY, [True, True, True], ['static_obstacles']),
    ('world_bounds', T.PARAMETER_DOUBLE_ARRAY, [5.0, 5.0, 0.0, 0.0], ['world_bounds']),
    ('world_bounds', T.PARAMETER_DOUBLE_ARRAY, [0.0, 0.0, 1.0], ['world_bounds', '3 values']),
    ('world_bounds', T.PARAMETER_DOUBLE_ARRAY, [0.0, 0.0, math.inf, 1.0], ['world_bounds']),
    ('goal_tolerance', T.PARAMETER_DOUBLE, 0.05, ['goal_tolerance', 'step_size']),
    ('occupied_threshold', T.PARAMETER_INTEGER, 0, ['occupied_threshold', '>= 1', '0']),
    ('occupied_threshold', T.PARAMETER_INTEGER, 101, ['occupied_threshold', '<= 100', '101']),
    ('occupied_threshold', T.PARAMETER_INTEGER, -1, ['occupied_threshold', '-1']),
    ('occupied_threshold', T.PARAMETER_STRING, 'abc', ['occupied_threshold', 'abc']),
    ('occupied_threshold', T.PARAMETER_DOUBLE, 50.5, ['occupied_threshold', '50.5']),
    ('occupied_threshold', T.PARAMETER_BOOL, True, ['occupied_threshold', 'True']),
    ('unknown_is_obstacle', T.PARAMETER_INTEGER, 0, ['unknown_is_obstacle', '0']),
    ('unknown_is_obstacle', T.PARAMETER_STRING, 'false', ['unknown_is_obstacle', 'false']),
    ('frame_id', T.PARAMETER_STRING, 'odom', ['frame_id', 'read-only']),
    ('frame_id', T.PARAMETER_STRING, '', ['frame_id']),
    ('no_such_parameter', T.PARAMETER_DOUBLE, 1.0, []),
]


def rejection_id(row):
    """Return a test id for a row of :data:`PARAMETER_REJECTIONS`."""
    name, kind, value, _ = row
    return f'{name}-{kind}-{value!r}'[:60]


START_UP_REJECTIONS = {
    # case: (lines under ros__parameters of a params file, or '-p', words of the one error
    # line). Used in process by test/ros/test_parameters.py and through the planner
    # executable by test/process/test_robustness_process.py.
    'out of range k_att': (['k_att: -1.0'], ['k_att', '-1']),
    'wrong type string': (['k_att: abc'], ['k_att', 'abc']),
    'wrong type string for integer': (['num_candidates: many'], ['num_candidates', 'many']),
    'wrong type double for integer': (['max_iterations: 1.5'], ['max_iterations', '1.5']),
    'wrong type integer for bool': (['replan_on_obstacle_change: 3'],
                                    ['replan_on_obstacle_change', '3']),
    'wrong type integer for string': (['method: 1'], ['method', '1']),
    'wrong type bools for start': (['start: [true, false]'], ['start', 'bool']),
    'wrong type mixed list': (['start: [1.0, "a"]'], ['start', 'line 3']),
    'wrong type list for double': (['k_att: [1.0, 2.0]'], ['k_att', 'array']),
    'nan': (['k_att: .nan'], ['k_att', 'nan']),
    'inf': (['k_rep: .inf'], ['k_rep', 'inf']),
    'out of range timeout': (['timeout: 0.0'], ['timeout', '0.0001']),
    'out of range num_candidates': (['num_candidates: 2'], ['num_candidates', '8']),
    'out of range safety_margin': (['safety_margin: -0.1'], ['safety_margin', '-0.1']),
    'out of range start': (['start: [1.0e+300, 0.0]'], ['start', '1e+09']),
    'out of range obstacle': (['static_obstacles: [1.0, 1.0, 1.0e+300]'],
                              ['static_obstacles', '1e+09']),
    'zero radius': (['static_obstacles: [1.0, 1.0, 0.0]'], ['static_obstacles', 'radius']),
    'obstacle not a triple': (['static_obstacles: [1.0, 2.0]'], ['static_obstacles']),
    'cross-field step_size': (['step_size: 0.5'], ['step_size', 'goal_tolerance']),
    'cross-field tolerance': (['goal_tolerance: 0.01'], ['goal_tolerance', 'step_size']),
    'cross-field both given': (['step_size: 0.3', 'goal_tolerance: 0.2'],
                               ['goal_tolerance', 'step_size']),
    'cross-field bounds': (['world_bounds: [5.0, 5.0, 0.0, 0.0]'], ['world_bounds']),
    'unknown method': (['method: astar'], ['method', 'astar', 'improved']),
    'unknown shortening': (['shortening: fastest'], ['shortening', 'fastest', 'paper']),
    'out of range occupied_threshold': (['occupied_threshold: 0'], ['occupied_threshold', '0']),
    'empty frame': (['frame_id: ""'], ['frame_id']),
    'bad -p override': ('-p', ['k_att']),
}


def start_up_args(case, folder):
    """Return the ``--ros-args`` of a case of :data:`START_UP_REJECTIONS` (writes its file)."""
    lines, _ = START_UP_REJECTIONS[case]
    if lines == '-p':
        return ['--params-file', str(PARAMS_FILE), '-p', 'k_att:=-2.0']
    params = Path(folder) / f'{uuid.uuid4().hex[:8]}.yaml'
    params.write_text('apf_dwa_planner:\n  ros__parameters:\n' + ''.join(
        f'    {line}\n' for line in lines), encoding='utf-8')
    return ['--params-file', str(params)]


# ------------------------------------------------------------------------------------------
# In process
# ------------------------------------------------------------------------------------------

class NodeHarness:
    """
    A planner node and a :class:`PlannerClient` in one fresh namespace, on one executor.

    Both live in an isolated context and are spun by one executor in the test thread, only
    inside the client's bounded waits. The lists ``raw``, ``optimized`` and ``status`` are
    the client's message logs; ``probe`` is the client's node (for extra publishers and
    subscriptions). A subclass adds what its tests need. The class attributes tune it.

    Parameters
    ----------
    domain_id : int
        ROS domain of the isolated context.
    overrides : dict
        Parameter overrides of the planner node, name -> value.
    setup : callable, optional
        Called with the harness after the client exists and before the planner node is
        created; its result is kept as ``kept``.

    """

    DEADLINE = 15.0
    """Longest wait for any one condition in s (normally milliseconds)."""
    DEPTH = 100
    """History depth of the client's subscriptions and publishers."""
    LATCHED_MARKERS = True
    """Publish markers transient local (both obstacle subscriptions), else volatile (one)."""
    PREFIX = '/t'
    """Start of the random namespace."""
    FIRST_STAMP = 1001
    """Seconds of the first stamp of :meth:`next_stamp`."""

    def __init__(self, domain_id, overrides, setup=None):
        self.ctx = Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.ns = self.PREFIX + uuid.uuid4().hex[:12]
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.client = PlannerClient(self.ctx, namespace=self.ns, node_name='probe',
                                    executor=self.executor, depth=self.DEPTH,
                                    latched_obstacles=self.LATCHED_MARKERS)
        self.probe = self.client.node
        self.kept = setup(self) if setup is not None else None
        params = [Parameter(name, value=value) for name, value in overrides.items()]
        self.node = PlannerNode(context=self.ctx, namespace=self.ns,
                                parameter_overrides=params)
        self.executor.add_node(self.node)
        self.raw = self.client.raw_paths
        self.optimized = self.client.optimized_paths
        self.status = self.client.statuses
        self.goal_pub = self.client.goal_publisher
        self.pose_pub = self.client.start_publisher
        self.marker_pub = self.client.obstacle_publisher
        self.plan_client = self.client.plan_client
        self._stamps = stamp_sequence(self.FIRST_STAMP)
        assert self.client.wait_for_planner(self.DEADLINE), 'the planner was not discovered'

    def close(self):
        """Close the client, destroy the node and shut the context down."""
        self.client.close()
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)

    def spin_until(self, condition, what='a condition', timeout=None):
        """Spin until ``condition()`` holds; fail after ``timeout`` s (:attr:`DEADLINE`)."""
        self.client.spin_until(condition, self.DEADLINE if timeout is None else timeout, what)

    def call(self, client, request, what='a service answer'):
        """Call a service of the planner and wait for the answer; return it."""
        return self.client.call(client, request, self.DEADLINE, what)

    def next_stamp(self):
        """Return a fresh, unique, non-zero stamp."""
        return next(self._stamps)

    def send_goal(self, x, y, z=0.0, frame='map', q=None, stamp=None):
        """Publish a goal (a fresh stamp by default); return its stamp as a Time."""
        stamp = self.next_stamp() if stamp is None else stamp
        self.client.send_goal(x, y, frame, z=z, orientation=q, stamp=stamp_key(stamp))
        return stamp

    def statuses(self, stamp, trigger=None):
        """Return the received statuses with this stamp (and trigger)."""
        return self.client.statuses_for(stamp_key(stamp), trigger)

    def send_map(self, scene, frame='map', stamp=None, wait=True):
        """Publish a scene's map (latched), by default wait until the node uses it; stamp."""
        stamp = self.next_stamp() if stamp is None else stamp
        self.client.set_map(scene.values, scene.resolution, scene.origin, frame,
                            stamp=stamp_key(stamp))
        if wait:
            self.wait_map(stamp)
        return stamp

    def wait_map(self, stamp):
        """Wait until the node plans on the map with this stamp."""
        def arrived():
            values = self.node.map_values
            return values is not None and values.stamp == stamp_key(stamp)
        self.spin_until(arrived, f'the map of stamp {stamp.sec}')

    def wait_status(self, stamp, trigger='goal', count=1):
        """Wait for the ``count``-th status with this stamp and trigger; return it."""
        self.spin_until(lambda: len(self.statuses(stamp, trigger)) >= count,
                        f'status {count} ({trigger}) for stamp {stamp.sec}')
        return self.statuses(stamp, trigger)[count - 1]


def harness_factory(make):
    """
    Body of a fixture that makes harnesses and closes them all after the test.

    Use as ``yield from harness_factory(lambda **overrides: Harness(...))``.

    Parameters
    ----------
    make : callable
        Builds one harness from the arguments the test passes.

    Yields
    ------
    callable
        ``make`` that also records the harness, to be closed at teardown.

    """
    made = []

    def build(*args, **kwargs):
        harness = make(*args, **kwargs)
        made.append(harness)
        return harness

    yield build
    for harness in made:
        harness.close()


# ------------------------------------------------------------------------------------------
# Child processes
# ------------------------------------------------------------------------------------------

def other_domain(session=None):
    """Return a random ROS domain in 1..101 other than ``session`` (default: this run's)."""
    session = int(os.environ['ROS_DOMAIN_ID']) if session is None else session
    return random.SystemRandom().choice([d for d in range(1, 102) if d != session])


def probe_in(domain):
    """
    Give a :class:`PlannerClient` in the ROS domain of the fixture ``domain``; close it after.

    The body of the ``probe`` fixture of the process tests, which declare both fixtures as
    ``domain = pytest.fixture(scope='module', name='domain')(other_domain)`` and
    ``probe = pytest.fixture(name='probe')(probe_in)``. Start it with :func:`watch`.
    """
    name = 'process_probe_' + uuid.uuid4().hex[:8]
    with PlannerClient(domain=domain, node_name=name) as probe:
        yield probe


def watch(client, proc):
    """Let ``client`` watch the planner process ``proc`` and wait until it is discovered."""
    client.process = proc
    assert client.wait_for_planner(STARTUP_TIMEOUT), f'the planner did not come up:\n' \
        f'{proc.output()}'


class PlannerProcess(client.PlannerProcess):
    """
    The client's :class:`~apf_dwa_planner.ros.client.PlannerProcess` as the tests start it.

    Parameters
    ----------
    workdir : pathlib.Path
        Working folder of the child and of its output files.
    domain : int
        ``ROS_DOMAIN_ID`` of the child.
    *ros_args : str
        Arguments after ``--ros-args``.

    """

    def __init__(self, workdir, domain, *ros_args):
        super().__init__(*ros_args, domain=domain, workdir=workdir)

    def finish(self, signum=signal.SIGINT):
        """Send ``signum``, wait for the exit; return the exit code and the output."""
        return self.stop(signum, EXIT_TIMEOUT)

    def interrupt(self, signum=signal.SIGINT):
        """:meth:`finish`; check exit code 0 and no traceback; return the output."""
        code, text = self.finish(signum)
        assert code == 0, text
        assert 'Traceback' not in text, text
        return text


def cpu_seconds(pid):
    """Return the CPU time (user + system) in s a process has used, from /proc."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def error_lines(text):
    """Return the ``[ERROR]`` and ``[FATAL]`` lines of a log."""
    return [ln for ln in text.splitlines() if '[ERROR]' in ln or '[FATAL]' in ln]


def assert_one_error_line(text, words):
    """Check a log: no traceback, exactly one error line, and it names every word."""
    assert 'Traceback' not in text, text
    errors = error_lines(text)
    assert len(errors) == 1, text
    for word in words:
        assert word in errors[0], (word, errors[0])


def run_client(script, domain, timeout):
    """Run a Python client script in ``domain``; return the completed process (text output)."""
    return subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          env=dict(os.environ, ROS_DOMAIN_ID=str(domain)), timeout=timeout)
