"""
The ``map_publisher`` process: one map on ``map``, latched, where no map_server is installed.

Nav2's ``map_server`` is not on PyPI, so a venv has nothing that reads a map_server map and
publishes it. :class:`MapPublisherNode` publishes one ``nav_msgs/OccupancyGrid`` reliable,
transient local, depth 1 (:data:`~apf_dwa_planner.ros.qos.MAP_QOS`, what map_server offers
and the planner's ``map`` subscription asks for), so a planner started before or after it
receives the map; :func:`run` is the process around it, with the ``planner`` executable's
shutdown rules: it serves until SIGINT or SIGTERM, then exits 0.

This layer reads no map files: the caller passes a loader, a function from a file name to a
:class:`GridMap` that raises :class:`ValueError` with one line on a bad file. The
``map_publisher`` executable (:mod:`apf_dwa_planner.tools.map_publisher`) passes
:func:`apf_dwa_planner.tools.map_io.load_map`, which reads YAML + PGM/PNG by map_server's rules.

Parameters (read only, with map_server's names): ``yaml_filename`` (the map YAML; the
``--map`` option gives it too), ``frame_id`` (``header.frame_id``, default ``map``),
``topic_name`` (default ``map``; ``-r map:=...`` remaps it as well). A map that cannot be
published (no file named, a file the loader refuses, an empty ``frame_id``, a parameter of
the wrong type) gives one FATAL line and exit code 2, as does a bad command line.
"""

from __future__ import annotations

import argparse
import sys
from typing import Callable, List, Optional, Protocol, Sequence, Tuple

from apf_dwa_planner.ros.map_conversions import map_msg
from apf_dwa_planner.ros.qos import MAP_QOS
from apf_dwa_planner.ros.startup import init_error_line
from apf_dwa_planner.ros.startup import raise_on_signals
from apf_dwa_planner.ros.startup import spin
from nav_msgs.msg import OccupancyGrid
import numpy as np
import numpy.typing as npt
from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.executors import ExternalShutdownException
from rclpy.logging import get_logger
from rclpy.logging import get_logger_level
from rclpy.logging import LoggingSeverity
from rclpy.logging import set_logger_level
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.utilities import remove_ros_args

NODE_NAME = 'map_publisher'
"""Name of the node and of the executable."""

BAD_START = 2
"""Exit code when no map can be published (bad file, bad parameter, bad command line)."""

PARAMETERS: Tuple[Tuple[str, str, str], ...] = (
    ('yaml_filename', '', 'The map_server YAML file of the map (the --map option gives it '
     'too)'),
    ('frame_id', 'map', 'header.frame_id of the published map: the frame_id of the planner'),
    ('topic_name', 'map', 'Topic of the map (a relative name resolves in the namespace of '
     'the node; remapping applies too)'),
)
"""Name, default and description of each parameter (all strings, all read only)."""


class GridMap(Protocol):
    """A map as ``nav_msgs/OccupancyGrid`` carries it, e.g. ``tools.map_io.MapFile``."""

    @property
    def values(self) -> npt.NDArray[np.int8]:
        """Cell values, shape (rows, cols): -1 unknown, 0..100; row 0 at the origin."""

    @property
    def resolution(self) -> float:
        """Cell side in m."""

    @property
    def origin(self) -> Tuple[float, float, float]:
        """``(x, y, yaw)`` of cell (0, 0)'s outer corner (m, m, rad)."""

    def describe(self) -> str:
        """One line naming the map, its size and its cells, for the log."""


MapLoader = Callable[[str], GridMap]
"""Reads the map a file name names; raises :class:`ValueError` with one line if it cannot."""


class MapPublisherError(ValueError):
    """No map can be published; the message says why in one line."""


class MapPublisherNode(Node):
    """
    Publish one map, latched (reliable, transient local, depth 1), as map_server does.

    The map is loaded and published in the constructor; ``header.stamp`` and
    ``info.map_load_time`` are the node clock's time of loading.

    Parameters
    ----------
    load : callable
        The :data:`MapLoader`: file name -> :class:`GridMap`.
    yaml_filename : str, optional
        The map file given outside the parameters (the ``--map`` option); a different
        ``yaml_filename`` parameter as well is an error.
    **kwargs
        Passed to :class:`rclpy.node.Node` (``context``, ``namespace``,
        ``parameter_overrides``, ``cli_args``, ...).

    Raises
    ------
    MapPublisherError
        When no map can be published; the node is destroyed before it leaves.

    """

    def __init__(self, load: MapLoader, yaml_filename: Optional[str] = None,
                 **kwargs: object) -> None:
        super().__init__(NODE_NAME, **kwargs)  # type: ignore[arg-type]
        try:
            filename, frame_id, topic = self._settings(yaml_filename)
            try:
                grid = load(filename)
                msg = map_msg(grid.values, grid.resolution, grid.origin, frame_id,
                              divmod(self.get_clock().now().nanoseconds, 1_000_000_000))
            except ValueError as error:
                raise MapPublisherError(str(error)) from None
        except MapPublisherError:
            self.destroy_node()
            raise
        self.map: GridMap = grid
        self.message: OccupancyGrid = msg
        self.publisher = self.create_publisher(OccupancyGrid, topic, MAP_QOS)
        self.publisher.publish(msg)
        self.get_logger().info(
            f'publishing {grid.describe()} from {filename} on {self.publisher.topic_name} '
            f'in frame {frame_id!r} (reliable, transient local, depth 1) until Ctrl-C')

    def _settings(self, yaml_filename: Optional[str]) -> Tuple[str, str, str]:
        """Declare the parameters; return the map file, the frame and the topic."""
        values: List[str] = []
        for name, default, description in PARAMETERS:
            descriptor = ParameterDescriptor(description=description, read_only=True)
            try:
                value = self.declare_parameter(name, default, descriptor).value
            except InvalidParameterTypeException as error:
                raise MapPublisherError(f'parameter {name} must be a string: {error}'
                                        ) from None
            values.append(value)
        filename, frame_id, topic = values
        if yaml_filename and filename and yaml_filename != filename:
            raise MapPublisherError(f'two maps given: --map {yaml_filename} and '
                                    f'yaml_filename {filename}; give one')
        filename = yaml_filename or filename
        if not filename:
            raise MapPublisherError('no map given: --map FILE.yaml, or --ros-args -p '
                                    'yaml_filename:=FILE.yaml')
        if not frame_id:
            raise MapPublisherError('frame_id must not be empty (the planner refuses a map '
                                    'in another frame than its own)')
        if not topic:
            raise MapPublisherError('topic_name must not be empty')
        return filename, frame_id, topic


def run(load: MapLoader, args: Optional[Sequence[str]] = None, *,
        map_help: str = 'the map_server YAML file of the map') -> int:
    """
    Run the ``map_publisher`` process: publish the map, serve until SIGINT or SIGTERM.

    Parameters
    ----------
    load : callable
        The :data:`MapLoader`.
    args : sequence of str, optional
        Command-line arguments without the program name (``--map FILE`` and ``--ros-args
        ...``); ``sys.argv[1:]`` when omitted.
    map_help : str
        What ``--help`` says about ``--map``.

    Returns
    -------
    int
        0 after ``--help`` or a clean shutdown (SIGINT or SIGTERM), :data:`BAD_START` (2)
        when no map can be published (one FATAL line says why) or the command line is bad.

    """
    argv = list(sys.argv[1:] if args is None else args)
    parser = argparse.ArgumentParser(
        prog=NODE_NAME, description='Publish a map_server map on map (nav_msgs/OccupancyGrid, '
        'reliable, transient local, depth 1) until Ctrl-C. ROS parameters after --ros-args: '
        + ', '.join(f'{name} (default {default!r})' for name, default, _ in PARAMETERS) + '.')
    parser.add_argument('--map', metavar='YAML', help=map_help)
    # rcl logs its own line before rclpy.init raises on bad --ros-args: keep the one ours.
    set_logger_level('rcl', LoggingSeverity.FATAL)
    try:
        options = parser.parse_args(remove_ros_args(argv))
        # As in the planner: no rclpy signal thread; SIGINT and SIGTERM raise
        # KeyboardInterrupt here, and the spin loop wakes often enough to notice.
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
        raise_on_signals()
    except SystemExit as stop:  # --help (0) or a bad option (2; argparse said why)
        return int(stop.code or 0)
    except Exception as error:  # rclpy's RCLError (a private type): bad --ros-args
        get_logger(NODE_NAME).fatal(f'cannot start: {init_error_line(error, argv)}')
        return BAD_START
    finally:
        if get_logger_level('rcl') == LoggingSeverity.FATAL:
            set_logger_level('rcl', LoggingSeverity.UNSET)
    node: Optional[MapPublisherNode] = None
    try:
        node = MapPublisherNode(load, options.map)
        spin(node)
    except MapPublisherError as error:
        get_logger(NODE_NAME).fatal(f'cannot publish a map: {error}')
        return BAD_START
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
