"""
Map helpers of the node tests: map messages, the refused maps, path checks on a map, logs.

Not a test module, imported as ``from map_harness import ...`` like :mod:`ros_harness`.

* Messages: :func:`scene_map_msg` (the ``OccupancyGrid`` of a scene), :data:`BAD_MAPS` (every
  refused map message, changes of :data:`BAD_MAP_SCENE`) and :func:`bad_map_msg`.
* Checks: :func:`map_clearance`, :func:`assert_path_clear_of_map`.
* Logs: :class:`LogCapture` (the log lines written in this process), :func:`log_lines`.
"""

import math

from apf_dwa_planner.ros.map_conversions import map_msg
from apf_dwa_planner.tools.grid_reference import square_clearance
from apf_dwa_planner.tools.maps import room_with_door
import numpy as np
from ros_harness import MARGIN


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
