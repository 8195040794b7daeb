"""
``make demo``: the built-in scenes planned over ROS 2, a results table and paper-style PNGs.

``python -m apf_dwa_planner.tools.demo`` (console script ``demo``) does this:

1. Starts the ``planner`` node as its own process (found as ``ros2 run`` finds it, else the
   ``planner`` script beside ``sys.executable``, with ``--ros-args --params-file
   config/planner.yaml``) on a private random ``ROS_DOMAIN_ID`` (unless ``ROS_DOMAIN_ID`` is
   already set, so that RViz can watch), its log going to ``<out>/planner.log``.
2. Runs a client node in this process which, for every scene and for three runs, classic
   APF, the improved method with the node's escape (``auto`` by default) and the improved
   method with ``escape: paper`` (the paper's own Section III.B; circle scenes only): sets
   the node's parameters (``method``, ``escape``, ``start``, ``world_bounds``,
   ``static_obstacles`` = [] ) with one atomic SetParameters call, publishes the obstacles
   as a ``visualization_msgs/MarkerArray`` on ``obstacles`` (DELETEALL, then one CYLINDER
   per circle; reliable, transient local), publishes the goal on ``goal_pose`` with a
   unique ``header.stamp`` and waits (bounded) for ``raw_path``, ``optimized_path`` and
   ``planning_status`` carrying that stamp.
3. Plans the same scene in this process with the core and the node's own parameter values,
   to get what ROS does not carry (the escape points) and to check that ROS and the core
   agree (status, lengths, iterations, escapes, raw path); a disagreement is flagged in the
   table and on the picture.
4. Prints the table, writes ``<out>/<scene>.png`` (like the paper's Figs. 10-13: the three
   runs side by side, and the default shortening beside the paper's pass, computed in this
   process) and ``<out>/summary.png`` (like Fig. 14), stops the node with SIGINT and waits
   for it.

Two map scenes follow the circle scenes (:mod:`~apf_dwa_planner.tools.demo_maps`: the
example office read from its map_server files, and a room whose door faces away from the
robot): the map goes to the node as a ``nav_msgs/OccupancyGrid`` on ``map`` (the node keeps
it, so they come last), the core plans on the same cells with the node's
``occupied_threshold`` and ``unknown_is_obstacle``, and the picture shows the grid under the
paths; a line under the table describes each map.

The exploration scene comes last (:mod:`~apf_dwa_planner.tools.demo_explore`, scene
``explore``, over ROS only): the robot drives to a goal in the example office that it has
never seen, the map revealed as it goes; ``explore.png`` and ``explore.gif``.

A scene where a method fails is shown as failed. The exit code is 0 unless the ROS pipeline
itself broke (the node did not start or died, a parameter call was refused, a response
never came): then 1. Bad options exit with 2. ``--no-ros`` plans with the core only and
produces the same table and pictures.

This module parses the options and runs the core side; steps 1 and 2 are
:mod:`~apf_dwa_planner.tools.demo_session` (on the one ROS client,
:mod:`apf_dwa_planner.ros.client`, imported only without ``--no-ros``), the comparison, the
table and the pictures :mod:`~apf_dwa_planner.tools.demo_report`.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time
from typing import Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core import CORE_PARAMETERS
from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.tools.cli import run_tool
from apf_dwa_planner.tools.cli import ToolParser
from apf_dwa_planner.tools.cli import UsageError
from apf_dwa_planner.tools.demo_explore import EXPLORE_SCENE
from apf_dwa_planner.tools.demo_maps import DEFAULT_RULE
from apf_dwa_planner.tools.demo_maps import demo_map
from apf_dwa_planner.tools.demo_maps import DemoMap
from apf_dwa_planner.tools.demo_maps import MAP_SCENES
from apf_dwa_planner.tools.demo_maps import MapRule
from apf_dwa_planner.tools.demo_report import DEMO_METHODS
from apf_dwa_planner.tools.demo_report import format_table
from apf_dwa_planner.tools.demo_report import MAP_METHODS
from apf_dwa_planner.tools.demo_report import method_settings
from apf_dwa_planner.tools.demo_report import MethodOutcome
from apf_dwa_planner.tools.demo_report import paper_pass
from apf_dwa_planner.tools.demo_report import PipelineError
from apf_dwa_planner.tools.demo_report import say
from apf_dwa_planner.tools.demo_report import SceneReport
from apf_dwa_planner.tools.demo_report import Source
from apf_dwa_planner.tools.demo_report import write_pictures
from apf_dwa_planner.tools.scene_io import planner_config
from apf_dwa_planner.tools.scene_io import scene_config
from apf_dwa_planner.tools.scenes import BUILTIN_SCENES
from apf_dwa_planner.tools.scenes import Scene

PACKAGE = 'apf_dwa_planner'
"""The ament package whose share holds ``config/planner.yaml``."""


def find_params_file() -> Optional[Path]:
    """
    Return the node's ``config/planner.yaml``: the installed share, else the repository.

    Returns
    -------
    Path or None
        The file, or None when neither exists.

    """
    candidates: List[Path] = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config'
                          / 'planner.yaml')
    except Exception:  # noqa: B902 - not installed as an ament package: use the repository
        pass
    candidates.append(Path(__file__).resolve().parents[2] / 'config' / 'planner.yaml')
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    return None


def _ros_parameters(path: Optional[Path]) -> Dict[str, object]:
    """Return the ``ros__parameters`` of every section of a parameter file (none: {})."""
    if path is None:
        return {}
    import yaml
    data = yaml.safe_load(path.read_text(encoding='utf-8')) or {}
    values: Dict[str, object] = {}
    for section in data.values() if isinstance(data, dict) else ():
        if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
            values.update(section['ros__parameters'])
    return values


def config_from_params_file(path: Optional[Path]) -> PlannerConfig:
    """
    Read the PlannerConfig fields of a ROS parameter file.

    Parameters
    ----------
    path : Path or None
        A ``--params-file`` YAML (``<node or /**>: ros__parameters: {...}``); None gives
        the defaults.

    Returns
    -------
    PlannerConfig
        Defaults updated with the file's values of the core parameters.

    """
    values = _ros_parameters(path)
    names = {spec.name for spec in CORE_PARAMETERS}
    return planner_config({k: v for k, v in values.items() if k in names})


def map_rule_from_params_file(path: Optional[Path]) -> MapRule:
    """
    Read the node's map rule, ``occupied_threshold`` and ``unknown_is_obstacle``, of a file.

    Parameters
    ----------
    path : Path or None
        A ``--params-file`` YAML; None (or a file without them) gives the node's defaults.

    Returns
    -------
    tuple of (int, bool)

    Raises
    ------
    ValueError
        When a value has the wrong type or the threshold is outside 1..100.

    """
    values = _ros_parameters(path)
    threshold = values.get('occupied_threshold', DEFAULT_RULE[0])
    unknown = values.get('unknown_is_obstacle', DEFAULT_RULE[1])
    if isinstance(threshold, bool) or not isinstance(threshold, int) \
            or not 1 <= threshold <= 100:
        raise ValueError(f'occupied_threshold must be an integer in 1..100, got {threshold!r}')
    if not isinstance(unknown, bool):
        raise ValueError(f'unknown_is_obstacle must be true or false, got {unknown!r}')
    return threshold, unknown


def run_scenes_core(scenes: Sequence[Scene], base: PlannerConfig,
                    maps: Sequence[DemoMap] = (), rule: MapRule = DEFAULT_RULE
                    ) -> List[SceneReport]:
    """
    Plan every scene with both methods in this process (``--no-ros``).

    Parameters
    ----------
    scenes : sequence of Scene
        Circle scenes in order.
    base : PlannerConfig
        Configuration (the node's parameter file); each scene's world bounds replace its own.
    maps : sequence of DemoMap
        Map scenes, planned after the circle scenes.
    rule : tuple of (int, bool)
        How map cells become obstacles (the parameter file's).

    Returns
    -------
    list of SceneReport
        Core numbers in both ``outcomes`` and ``core``.

    """
    reports = []
    for scene, demo in [(s, None) for s in scenes] + [(m.scene, m) for m in maps]:
        config = scene_config(scene, base)
        report = SceneReport(scene=scene, config=config)
        grid = None
        if demo is not None:
            grid = demo.prepared(rule)
            report.grid = demo.layer(rule)
            report.map_line = demo.summary(rule)
        for run in MAP_METHODS if demo is not None else DEMO_METHODS:
            method, run_config = method_settings(run, config)
            result = plan(start=scene.start, goal=scene.goal, obstacles=scene.obstacles,
                          config=run_config, method=method, grid=grid)
            report.core[run] = result
            report.outcomes[run] = MethodOutcome.from_result(result)
            say(f'{scene.name}: {run} -> {result.status} '
                f'({result.planning_time * 1e3:.2f} ms, core)')
        report.paper_pass = paper_pass(scene, config, grid)
        reports.append(report)
    return reports


def _parser() -> ToolParser:
    parser = ToolParser(
        prog='demo', description='Plan the built-in scenes through the ROS 2 planner node, '
        'print a table and write paper-style pictures.')
    parser.add_argument('--out', default=str(Path('out', 'demo')), metavar='DIR',
                        help='output folder for the PNGs and the node log '
                             '(default: %(default)s)')
    parser.add_argument('--scenes', default=None, metavar='A,B',
                        help=f'comma-separated scene names (default: all: '
                             f'{", ".join([*BUILTIN_SCENES, *MAP_SCENES, EXPLORE_SCENE])}; '
                             'the map scenes come last, then the exploration)')
    parser.add_argument('--no-ros', action='store_true',
                        help='plan in-process with the core only (same table and pictures)')
    parser.add_argument('--params-file', default=None, metavar='YAML',
                        help="the planner node's ROS parameter file (default: "
                             'config/planner.yaml of the installed package or the repository)')
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """
    Run the demo: the console script ``demo`` and ``python -m apf_dwa_planner.tools.demo``.

    Parameters
    ----------
    argv : sequence of str, optional
        The options, ``sys.argv[1:]`` by default (see :func:`_parser`).

    Returns
    -------
    int
        0 when the demo ran (failed scenes included), 1 when the ROS pipeline broke,
        2 on bad options (reported on one line, ``demo: error: ...``), 130 on Ctrl-C.

    """
    try:
        return run_tool(_parser(), _run, argv)
    except KeyboardInterrupt:
        print('[demo] interrupted', file=sys.stderr, flush=True)
        return 130


def _scenes(text: Optional[str]) -> Tuple[List[Scene], List[DemoMap]]:
    """Return the circle and the map scenes ``--scenes`` names (all by default)."""
    known = [*BUILTIN_SCENES, *MAP_SCENES, EXPLORE_SCENE]
    names = known if not text else [n.strip() for n in text.split(',') if n.strip()]
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        raise UsageError(f'unknown scene {unknown[0] if unknown else "(none)"!r} '
                         f'(built-in: {", ".join(known)})')
    maps = []
    for name in names:
        demo = demo_map(name)
        if demo is not None:
            maps.append(demo)
    return [BUILTIN_SCENES[n] for n in names if n in BUILTIN_SCENES], maps


def _run(args: argparse.Namespace) -> int:
    """Do what :func:`main` documents, after the options were parsed."""
    scenes, maps = _scenes(args.scenes)
    params_file = Path(args.params_file) if args.params_file else find_params_file()
    if params_file is not None and not params_file.is_file():
        raise UsageError(f'no parameter file {params_file}')
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    if not scenes and not maps:                       # only the exploration
        return _explore(args, out_dir, params_file, started)
    source: Source = 'core' if args.no_ros else 'ROS'
    say(f'{len(scenes) + len(maps)} scene(s), runs {", ".join(DEMO_METHODS)} (the maps '
        f'without paper_escape), numbers from {source}, pictures into {out_dir}')
    try:
        if args.no_ros:
            try:
                base = config_from_params_file(params_file)
                rule = map_rule_from_params_file(params_file)
            except (TypeError, ValueError) as error:
                raise UsageError(f'{params_file}: {error}') from None
            reports = run_scenes_core(scenes, base, maps, rule)
        else:
            # The ROS side (rclpy) is imported only when it is used.
            from apf_dwa_planner.tools.demo_session import run_scenes_ros
            reports = run_scenes_ros(scenes, out_dir, params_file, maps)
    except PipelineError as error:
        print(f'[demo] the ROS pipeline broke: {error}', file=sys.stderr, flush=True)
        return 1
    print()
    print(format_table(reports, source), flush=True)
    print()
    write_pictures(reports, out_dir, source)
    return _explore(args, out_dir, params_file, started)


def _explore(args: argparse.Namespace, out_dir: Path, params_file: Optional[Path],
             started: float) -> int:
    """Run the exploration scene when it was asked for (over ROS only); say done."""
    wanted = not args.scenes or EXPLORE_SCENE in [n.strip() for n in args.scenes.split(',')]
    if wanted and args.no_ros:
        say(f'{EXPLORE_SCENE}: skipped (it needs ROS: the node and the simulated robot)')
    elif wanted:
        from apf_dwa_planner.tools.demo_explore import run_exploration
        try:
            run_exploration(out_dir, params_file)
        except PipelineError as error:
            print(f'[demo] the ROS pipeline broke: {error}', file=sys.stderr, flush=True)
            return 1
    say(f'done in {time.monotonic() - started:.1f} s; the pictures are in '
        f'{out_dir.resolve()}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
