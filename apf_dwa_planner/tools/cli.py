"""
``apf-dwa-plan``: plan one scene offline (no ROS), print a summary or JSON, draw a PNG.

Examples
--------
::

    apf-dwa-plan --list
    apf-dwa-plan u_trap --method both --png u_trap.png
    apf-dwa-plan scenes/u_trap.yaml --shortening farthest --set step_size=0.05 --json
    apf-dwa-plan --map example --method both --png office.png
    apf-dwa-plan --map office.yaml --start 28.6 15.7 --goal 12.1 18.8 --unknown-free

``--map`` plans on a map_server map (YAML and PGM/PNG, read by map_server's rules, see
:mod:`~apf_dwa_planner.tools.map_io`); ``example`` is the office shipped with the package,
with a start and a goal of its own. Its cells become obstacles by the node's rule
(``--occupied-threshold``, default 65; unknown cells are obstacles unless
``--unknown-free``). With a scene as well, the scene's circles, world bounds and parameters
join the map; ``--start`` and ``--goal`` replace a scene's own.

Exit codes: 0 when the plan succeeded (with ``--method both``: when the improved method
succeeded; the classic method is the baseline and is expected to fail on trap scenes),
1 on a planning failure, 2 on bad input (unknown scene, bad file or map, bad option value). Bad
input is reported on one line, ``apf-dwa-plan: error: ...``; ``--help`` shows the usage.

``--json`` prints one object: ``scene`` and the result of :func:`result_to_dict` (with
``--method both``, one such result under ``classic`` and one under ``improved``). Units are
in the key names (``raw_length_m``, ``planning_time_ms``; the node's ``planning_status``
uses ``planning_time_ms`` too) and coordinates and lengths are rounded to 1e-9 m, so the
numbers carry no float noise (``0.3``, not ``0.30000000000000004``). With ``--map`` the
object has a ``map`` entry too (file, size, resolution, origin, the rule, ``prepare_time_ms``:
reading and preparing the map, which ``planning_time_ms`` does not include).

"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys
from typing import (Callable, cast, Dict, List, Literal, NoReturn, Optional, Sequence, Tuple,
                    Union)

from apf_dwa_planner.core import CORE_PARAMETERS
from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core import SHORTENING_MODES
from apf_dwa_planner.core.grid import DEFAULT_OCCUPIED_THRESHOLD
from apf_dwa_planner.tools.map_input import load_map_input
from apf_dwa_planner.tools.map_input import map_scene
from apf_dwa_planner.tools.map_input import MapInput
from apf_dwa_planner.tools.map_input import with_endpoints
from apf_dwa_planner.tools.scene_io import load_scene
from apf_dwa_planner.tools.scene_io import ParameterValueError
from apf_dwa_planner.tools.scene_io import scene_config
from apf_dwa_planner.tools.scene_io import SCENE_SUFFIXES
from apf_dwa_planner.tools.scene_io import SceneFileError
from apf_dwa_planner.tools.scenes import BUILTIN_SCENES
from apf_dwa_planner.tools.scenes import ParameterValue
from apf_dwa_planner.tools.scenes import Scene
import numpy as np
import numpy.typing as npt

CliMethod = Literal['improved', 'classic', 'both']
"""A value of ``--method``."""

CLI_METHODS: Tuple[CliMethod, ...] = ('improved', 'classic', 'both')
"""Values of ``--method``."""

JSON_DIGITS = 9
"""Decimals kept of coordinates, lengths and ratios in the JSON output (1e-9 m)."""

JsonValue = Union[None, bool, int, float, str, List['JsonValue'], Dict[str, 'JsonValue']]
"""A value :func:`json.dumps` writes."""


class UsageError(ValueError):
    """Bad input on the command line (exit code 2)."""


class ToolParser(argparse.ArgumentParser):
    """
    An argument parser whose errors are a :class:`UsageError`, not the usage block.

    ``--help`` still prints the usage and the help and exits; any other problem (an unknown
    option, an invalid choice, a missing value) raises :class:`UsageError` with argparse's
    message, which the command prints as one line.
    """

    def error(self, message: str) -> NoReturn:
        """Raise :class:`UsageError` with ``message`` instead of printing the usage."""
        raise UsageError(message)


def one_line(text: str) -> str:
    """
    Fold a message onto one line (YAML parse errors, for one, span several).

    Parameters
    ----------
    text : str
        Any message.

    Returns
    -------
    str
        Its non-blank lines, stripped and joined with single spaces.

    """
    return ' '.join(line.strip() for line in text.splitlines() if line.strip())


def _number(value: float) -> Optional[float]:
    """Round to :data:`JSON_DIGITS` decimals; NaN and inf (not JSON) become None."""
    return round(float(value), JSON_DIGITS) if math.isfinite(value) else None


def _points(points: npt.ArrayLike) -> List[JsonValue]:
    return [[_number(x), _number(y)] for x, y in np.asarray(points, dtype=np.float64)]


def result_to_dict(result: PlanResult) -> Dict[str, JsonValue]:
    """
    Describe a plan result with JSON types only, units in the key names.

    Parameters
    ----------
    result : PlanResult
        Any result of :func:`apf_dwa_planner.core.plan`.

    Returns
    -------
    dict
        Keys ``method``, ``status``, ``success``, ``message``; ``raw_path`` and
        ``optimized_path`` (lists of [x, y] in m); ``raw_length_m``, ``optimized_length_m``
        and ``shortening_ratio`` (None where NaN); ``iterations``, ``num_escapes``,
        ``escapes`` (list of dicts with ``point`` [x, y] in m, ``reason``, ``start_index``,
        ``end_index``, ``escaped``) and ``planning_time_ms``. Coordinates, lengths and the
        ratio are rounded to 1e-9 (m), the time to 1e-6 ms.

    """
    return {
        'method': result.method,
        'status': str(result.status),
        'success': result.success,
        'message': result.message,
        'raw_path': _points(result.raw_path),
        'optimized_path': _points(result.optimized_path),
        'raw_length_m': _number(result.raw_length),
        'optimized_length_m': _number(result.optimized_length),
        'shortening_ratio': _number(result.shortening_ratio),
        'iterations': int(result.iterations),
        'num_escapes': int(result.num_escapes),
        'escapes': [{'point': [_number(e.point[0]), _number(e.point[1])],
                     'reason': str(e.reason), 'start_index': int(e.start_index),
                     'end_index': int(e.end_index), 'escaped': bool(e.escaped)}
                    for e in result.escapes],
        'planning_time_ms': round(result.planning_time * 1e3, 6),
    }


def parse_value(name: str, text: str) -> ParameterValue:
    """
    Convert the text of ``--set NAME=VALUE`` to the parameter's type and check it.

    Parameters
    ----------
    name : str
        A :class:`PlannerConfig` field name.
    text : str
        The value: a number, ``true``/``false``, a word, or for ``world_bounds`` a list
        such as ``0,0,10,10`` or ``[0, 0, 10, 10]`` (``[]`` for none).

    Returns
    -------
    bool, int, float, str or tuple of float
        The typed value.

    Raises
    ------
    UsageError
        When the name is unknown or the value does not fit the schema.

    """
    specs = {spec.name: spec for spec in CORE_PARAMETERS}
    if name not in specs:
        raise UsageError(f'--set: {name!r} is not a planner parameter '
                         f'(known: {", ".join(specs)})')
    spec = specs[name]
    raw = text.strip()
    value: ParameterValue
    try:
        if spec.kind == 'double':
            value = float(raw)
        elif spec.kind == 'integer':
            value = int(raw)
        elif spec.kind == 'bool':
            lowered = raw.lower()
            if lowered not in ('true', 'false', '1', '0', 'yes', 'no'):
                raise ValueError(raw)
            value = lowered in ('true', '1', 'yes')
        elif spec.kind == 'double_array':
            inner = raw[1:-1] if raw.startswith('[') and raw.endswith(']') else raw
            value = tuple(float(v) for v in inner.split(',') if v.strip())
        else:
            value = raw
    except ValueError:
        raise UsageError(f'--set {name}: {text!r} is not a valid {spec.kind}') from None
    problem = spec.check(value)
    if problem is not None:
        raise UsageError(f'--set {name}: {problem}')
    return value


def parse_assignments(items: Sequence[str]) -> Dict[str, ParameterValue]:
    """
    Parse repeated ``NAME=VALUE`` options into a field -> value mapping.

    Parameters
    ----------
    items : sequence of str
        Each ``NAME=VALUE``; a later name overrides an earlier one.

    Returns
    -------
    dict
        Typed, schema-checked values.

    Raises
    ------
    UsageError
        When an item has no ``=`` or its value is not allowed.

    """
    out: Dict[str, ParameterValue] = {}
    for item in items:
        name, sep, text = item.partition('=')
        if not sep or not name.strip():
            raise UsageError(f'--set expects NAME=VALUE, got {item!r}')
        out[name.strip()] = parse_value(name.strip(), text)
    return out


def resolve_scene(argument: str) -> Scene:
    """
    Find the scene a command-line argument names.

    Parameters
    ----------
    argument : str
        A built-in scene name, or a path to a ``.yaml``/``.yml``/``.json`` scene file.

    Returns
    -------
    Scene
        The scene, with the file's planner parameters in ``scene.parameters``.

    Raises
    ------
    UsageError
        When the argument is neither a built-in name nor a readable, valid scene file.

    """
    path = Path(argument)
    if path.suffix.lower() in SCENE_SUFFIXES or path.is_file():
        try:
            return load_scene(path)
        except SceneFileError as error:
            raise UsageError(str(error)) from None
    if argument in BUILTIN_SCENES:
        return BUILTIN_SCENES[argument]
    raise UsageError(f'unknown scene {argument!r}: not a scene file '
                     f'({"/".join(SCENE_SUFFIXES)}) and not a built-in scene '
                     f'({", ".join(BUILTIN_SCENES)}); see --list')


def build_parser() -> ToolParser:
    """
    Return the argument parser of ``apf-dwa-plan``.

    Returns
    -------
    ToolParser
        The parser (``prog`` is ``apf-dwa-plan``); its errors raise :class:`UsageError`.

    """
    parser = ToolParser(
        prog='apf-dwa-plan',
        description='Plan one scene with the improved APF planner (Hu et al. 2019), '
                    'without ROS.',
        epilog='Exit codes: 0 success (with --method both: the improved method succeeded), '
               '1 planning failure, 2 bad input. Parameter precedence: defaults, then the '
               "scene file's parameters, then --shortening, then --set.")
    parser.add_argument('scene', nargs='?',
                        help='built-in scene name (see --list) or a .yaml/.yml/.json file')
    parser.add_argument('--method', choices=CLI_METHODS, default='improved',
                        help='planning method (default: %(default)s)')
    parser.add_argument('--shortening', choices=SHORTENING_MODES, default=None,
                        help='path shortening mode (default: the configuration, paper)')
    parser.add_argument('--set', dest='assignments', action='append', default=[],
                        metavar='NAME=VALUE',
                        help='set a planner parameter, e.g. --set step_size=0.05 (repeatable)')
    parser.add_argument('--json', action='store_true',
                        help='print the result as JSON instead of a summary')
    parser.add_argument('--png', metavar='FILE', default=None,
                        help='also draw the scene and the path(s) into this PNG file')
    parser.add_argument('--list', action='store_true', help='list the built-in scenes')
    maps = parser.add_argument_group('occupancy maps')
    maps.add_argument('--map', metavar='YAML', default=None,
                      help="plan on a map_server map (its YAML file; 'example': the office "
                           'shipped with the package)')
    maps.add_argument('--start', nargs=2, type=float, metavar=('X', 'Y'), default=None,
                      help="start in m (needed with --map, but for 'example'; replaces a "
                           "scene's)")
    maps.add_argument('--goal', nargs=2, type=float, metavar=('X', 'Y'), default=None,
                      help="goal in m (needed with --map, but for 'example'; replaces a "
                           "scene's)")
    maps.add_argument('--occupied-threshold', type=int, default=None, metavar='N',
                      help=f'a map value (0..100) at or above N is an obstacle (default: '
                           f"{DEFAULT_OCCUPIED_THRESHOLD}, the node's occupied_threshold)")
    maps.add_argument('--unknown-free', action='store_true',
                      help="unknown map cells (-1) are free (the node's "
                           'unknown_is_obstacle: false); by default they are obstacles')
    return parser


def _summary(scene: Scene, config: PlannerConfig, results: Dict[str, PlanResult],
             map_input: Optional[MapInput] = None) -> str:
    obstacles = len(scene.obstacles)
    lines = [f'scene {scene.name}: start ({scene.start[0]:g}, {scene.start[1]:g}), goal '
             f'({scene.goal[0]:g}, {scene.goal[1]:g}), {obstacles} obstacle(s), '
             f'shortening {config.shortening}']
    if map_input is not None:
        lines.append(f'  {map_input.summary()}')
    for method, result in results.items():
        if result.success:
            ratio = 100.0 * result.shortening_ratio
            numbers = (f'raw {result.raw_length:.3f} m, shortened '
                       f'{result.optimized_length:.3f} m ({ratio:.1f} %)')
        else:
            numbers = f'partial path {result.raw_length:.3f} m'
        lines.append(f'  {method:<8} {result.status}: {numbers}, {result.num_escapes} '
                     f'escape(s), {result.iterations} iterations, '
                     f'{result.planning_time * 1e3:.2f} ms')
        lines.append(f'           {result.message}')
    return '\n'.join(lines)


def _list_scenes() -> str:
    width = max(len(name) for name in BUILTIN_SCENES)
    lines = []
    for name, scene in BUILTIN_SCENES.items():
        flag = 'trap' if scene.trap else '    '
        lines.append(f'{name:<{width}}  {flag}  {scene.description}')
    return '\n'.join(lines)


def run(args: argparse.Namespace) -> int:
    """
    Plan as the parsed arguments ask and print the outcome.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of :func:`build_parser`.

    Returns
    -------
    int
        0 on success, 1 on a planning failure.

    Raises
    ------
    UsageError
        On bad input.

    """
    if args.list:
        print(_list_scenes())
        return 0
    map_input = _map_input(args)
    if args.scene:
        scene = with_endpoints(resolve_scene(args.scene), args.start, args.goal)
    elif map_input is not None:
        try:
            scene = map_scene(map_input, args.start, args.goal)
        except ValueError as error:
            raise UsageError(str(error)) from None
    else:
        raise UsageError('give a scene (a built-in name or a scene file), --map, or --list')
    overrides: Dict[str, ParameterValue] = {}
    if args.shortening is not None:
        overrides['shortening'] = args.shortening
    overrides.update(parse_assignments(args.assignments))
    try:
        config = scene_config(scene, PlannerConfig(), overrides)
    except ParameterValueError as error:
        raise UsageError(str(error)) from None
    methods: List[str] = ['classic', 'improved'] if args.method == 'both' else [args.method]
    grid = None if map_input is None else map_input.prepared
    results = {m: plan(start=scene.start, goal=scene.goal, obstacles=scene.obstacles,
                       config=config, method=m, grid=grid) for m in methods}
    if args.png:
        from apf_dwa_planner.tools.plotting import plot_scene
        plot_scene(scene, results.get('classic'), results.get('improved'), args.png,
                   safety_margin=config.safety_margin,
                   grid=None if map_input is None else map_input.layer())
    if args.json:
        payload: Dict[str, JsonValue] = {'scene': scene.name}
        if map_input is not None:
            payload['map'] = cast(JsonValue, map_input.to_dict())
        if args.method == 'both':
            payload.update({m: result_to_dict(r) for m, r in results.items()})
        else:
            payload.update(result_to_dict(results[args.method]))
        print(json.dumps(payload))
    else:
        print(_summary(scene, config, results, map_input))
        if args.png:
            print(f'picture: {args.png}')
    deciding = results['improved'] if args.method == 'both' else results[args.method]
    return 0 if deciding.success else 1


def _map_input(args: argparse.Namespace) -> Optional[MapInput]:
    """Load ``--map`` (None without it); map options without ``--map`` are bad input."""
    if args.map is None:
        if args.occupied_threshold is not None or args.unknown_free:
            raise UsageError('--occupied-threshold and --unknown-free apply to --map only')
        return None
    try:
        return load_map_input(args.map, args.occupied_threshold, not args.unknown_free)
    except ValueError as error:
        raise UsageError(str(error)) from None


def main(argv: Optional[Sequence[str]] = None) -> int:
    """
    Run ``apf-dwa-plan``.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code: 0 success, 1 planning failure, 2 bad input (printed on one line).

    """
    return run_tool(build_parser(), run, argv)


def run_tool(parser: ToolParser, body: Callable[[argparse.Namespace], int],
             argv: Optional[Sequence[str]] = None) -> int:
    """
    Parse the arguments and run a command, reporting bad input on one line.

    Parameters
    ----------
    parser : ToolParser
        The command's parser.
    body : callable
        Runs the command on the parsed arguments and returns its exit code; raises
        :class:`UsageError` on bad input.
    argv : sequence of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code of ``body``; 0 after ``--help``; 2 on bad input, after printing
        ``<prog>: error: <message>`` as one line on stderr.

    """
    try:
        return body(parser.parse_args(argv))
    except SystemExit as stop:  # --help
        return int(stop.code or 0)
    except UsageError as error:
        print(f'{parser.prog}: error: {one_line(str(error))}', file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
