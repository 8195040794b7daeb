"""
``map_publisher``: a map_server map on ``map`` for the planner, without Nav2's map_server.

Examples
--------
::

    map_publisher --map example        # the office shipped with the package
    map_publisher --map my_map.yaml    # any map_server map (YAML + PGM/PNG)
    map_publisher --ros-args -p yaml_filename:=my_map.yaml -p frame_id:=map -r __ns:=/robot1

The map is read by map_server's rules (:func:`~apf_dwa_planner.tools.map_io.load_map`;
``example`` is :func:`~apf_dwa_planner.tools.map_io.example_map_path`) and published by
:class:`~apf_dwa_planner.ros.map_publisher.MapPublisherNode`: reliable, transient local,
depth 1, in frame ``frame_id`` (default ``map``), until SIGINT or SIGTERM (exit code 0). A
bad map file gives one FATAL line and exit code 2.

"""

from __future__ import annotations

import sys
from typing import Optional, Sequence

from apf_dwa_planner.ros.map_publisher import run
from apf_dwa_planner.tools.map_io import EXAMPLE_MAP
from apf_dwa_planner.tools.map_io import load_map

MAP_HELP = (f'the map_server YAML file of the map, or {EXAMPLE_MAP!r} for the office shipped '
            f'with the package (the parameter yaml_filename takes the same)')


def main(args: Optional[Sequence[str]] = None) -> int:
    """
    Run the ``map_publisher`` executable (see the module docstring).

    Parameters
    ----------
    args : sequence of str, optional
        Command-line arguments without the program name; ``sys.argv[1:]`` when omitted.

    Returns
    -------
    int
        0 after a clean shutdown or ``--help``, 2 when no map can be published.

    """
    return run(load_map, args, map_help=MAP_HELP)


if __name__ == '__main__':
    sys.exit(main())
