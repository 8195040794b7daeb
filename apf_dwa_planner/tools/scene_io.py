"""
Read and write scene files (YAML or JSON) for the offline tool, the demo and the tests.

A scene file is a mapping with these keys (the obstacle convention is the node's: circles
``[x, y, r]`` in metres, ``r`` the radius)::

    name: u_trap                      # optional, defaults to the file name without suffix
    description: A U-shaped trap      # optional
    start: [0.0, 5.0]                 # required, m
    goal: [9.0, 5.0]                  # required, m
    obstacles:                        # optional, default none
      - [5.0, 4.0, 0.5]
      - [5.0, 5.0, 0.5]
    world_bounds: [0, 0, 10, 10]      # optional [xmin, ymin, xmax, ymax], m
    trap: true                        # optional: classic APF is expected to fail here
    parameters:                       # optional PlannerConfig fields (ROS parameter names)
      step_size: 0.05

The format is chosen by the suffix: ``.yaml``/``.yml`` or ``.json``. Every problem is
reported as a :class:`SceneFileError` naming the file, the key and the offending value.
A file without ``world_bounds`` describes an unbounded world (the built-in scenes use the
paper's 10 m x 10 m square).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any, cast, Dict, List, Mapping, Optional, Sequence, Tuple, Union

from apf_dwa_planner.core import CORE_PARAMETERS
from apf_dwa_planner.core import ParameterSpec
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.tools.scenes import ParameterValue
from apf_dwa_planner.tools.scenes import Scene
import numpy as np

SCENE_SUFFIXES: Tuple[str, ...] = ('.yaml', '.yml', '.json')
"""File suffixes understood by :func:`read_scene_file` and :func:`save_scene`."""

SCENE_KEYS: Tuple[str, ...] = (
    'name', 'description', 'start', 'goal', 'obstacles', 'world_bounds', 'trap', 'parameters')
"""Top-level keys allowed in a scene file."""

PathLike = Union[str, Path]

PLANNER_SPECS: Dict[str, ParameterSpec] = {spec.name: spec for spec in CORE_PARAMETERS}
"""The core's schema rows by :class:`~apf_dwa_planner.core.PlannerConfig` field name."""


class SceneFileError(ValueError):
    """A scene file or mapping that cannot be used; the message names the key and value."""


class ParameterValueError(ValueError):
    """
    A planner parameter value, or a combination of values, that the core refuses.

    Parameters
    ----------
    message : str
        The core's reason, naming the field(s) and value(s).
    name : str, optional
        The field at fault; ``None`` when a cross-field rule is broken.

    """

    def __init__(self, message: str, name: Optional[str] = None) -> None:
        super().__init__(message)
        self.name = name


def planner_config(changes: Mapping[str, object],
                   base: Optional[PlannerConfig] = None) -> PlannerConfig:
    """
    Apply field values to a configuration, validated by the core's schema.

    This is the one validation of planner parameters in the tools layer (scene files,
    ``--set`` options, the demo's parameter file and the node's values all come here): each
    name must be a :class:`~apf_dwa_planner.core.PlannerConfig` field and each value pass
    its :meth:`~apf_dwa_planner.core.ParameterSpec.check`, then the configuration is built,
    which widens integers to floats where the field is a double and applies the core's
    cross-field rules.

    Parameters
    ----------
    changes : mapping of str to value
        Field name -> value, applied in order.
    base : PlannerConfig, optional
        Starting configuration (default: Table I defaults).

    Returns
    -------
    PlannerConfig
        The validated configuration.

    Raises
    ------
    ParameterValueError
        Naming the field (``name``) and the value, or the fields of a cross-field rule.

    """
    for name, value in changes.items():
        spec = PLANNER_SPECS.get(name)
        if spec is None:
            raise ParameterValueError(f'{name} is not a planner parameter (known: '
                                      f'{", ".join(PLANNER_SPECS)})', name)
        problem = spec.check(value)
        if problem is not None:
            raise ParameterValueError(problem, name)
    fields: Dict[str, Any] = dict(changes)  # checked above; PlannerConfig checks again
    try:
        return dataclasses.replace(base if base is not None else PlannerConfig(), **fields)
    except ValueError as error:
        raise ParameterValueError(str(error)) from None


def _fail(source: str, key: str, problem: str) -> SceneFileError:
    return SceneFileError(f'{source}: {key}: {problem}')


def _number(value: object, source: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(source, key, f'must be a number, got {value!r}')
    number = float(value)
    if not math.isfinite(number):
        raise _fail(source, key, f'must be finite, got {value!r}')
    return number


def _numbers(value: object, count: int, source: str, key: str, what: str) -> List[float]:
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise _fail(source, key, f'must be a list {what}, got {value!r}')
    if len(value) != count:
        raise _fail(source, key, f'must be a list {what} ({count} numbers), got {list(value)!r}')
    return [_number(v, source, f'{key}[{i}]') for i, v in enumerate(value)]


def _point(data: Mapping[str, object], key: str, source: str) -> FloatArray:
    if key not in data:
        raise _fail(source, key, 'is required ([x, y] in m)')
    return np.array(_numbers(data[key], 2, source, key, '[x, y]'), dtype=np.float64)


def _obstacles(value: object, source: str) -> FloatArray:
    if value is None:
        return np.zeros((0, 3), dtype=np.float64)
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise _fail(source, 'obstacles', f'must be a list of [x, y, r], got {value!r}')
    rows: List[Tuple[float, float, float]] = []
    for i, item in enumerate(value):
        key = f'obstacles[{i}]'
        x, y, r = _numbers(item, 3, source, key, '[x, y, r]')
        if r <= 0.0:
            raise _fail(source, key, f'radius must be > 0 m, got {item[2]!r}')
        rows.append((x, y, r))
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


def _bounds(value: object, source: str) -> Tuple[float, ...]:
    if value is None:
        return ()
    if isinstance(value, Sequence) and not isinstance(value, (str, bytes)) and not value:
        return ()
    xmin, ymin, xmax, ymax = _numbers(value, 4, source, 'world_bounds',
                                      '[xmin, ymin, xmax, ymax]')
    if not (xmin < xmax and ymin < ymax):
        given = list(cast(Sequence[object], value))
        raise _fail(source, 'world_bounds', f'needs xmin < xmax and ymin < ymax, got {given!r}')
    return (xmin, ymin, xmax, ymax)


def _parameters(value: object, source: str) -> Dict[str, ParameterValue]:
    """Check a scene's ``parameters`` and return them as the core stores them."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise _fail(source, 'parameters', f'must be a mapping of name: value, got {value!r}')
    if 'world_bounds' in value:
        raise _fail(source, 'parameters.world_bounds',
                    'give the world rectangle as the top-level world_bounds')
    try:
        config = planner_config(value)
    except ParameterValueError as error:
        key = 'parameters' if error.name is None else f'parameters.{error.name}'
        raise _fail(source, key, str(error)) from None
    return {str(name): getattr(config, name) for name in value}


def scene_from_mapping(data: object, source: str = '<mapping>',
                       default_name: str = 'scene') -> Scene:
    """
    Validate a decoded scene mapping and build the scene.

    Parameters
    ----------
    data : object
        The decoded YAML or JSON document; must be a mapping with the keys of
        :data:`SCENE_KEYS` (``start`` and ``goal`` required).
    source : str
        Name used in error messages (usually the file path).
    default_name : str
        Scene name when the mapping has no ``name``.

    Returns
    -------
    Scene
        The scene; the file's planner parameters are in ``scene.parameters``.

    Raises
    ------
    SceneFileError
        Naming the source, the key and the value at fault.

    """
    if not isinstance(data, Mapping):
        raise SceneFileError(
            f'{source}: the document must be a mapping with start, goal and obstacles, '
            f'got {type(data).__name__}')
    unknown = [str(k) for k in data if k not in SCENE_KEYS]
    if unknown:
        if {'image', 'resolution'} <= set(map(str, data)):
            raise _fail(source, unknown[0],
                        'unknown key: this is a map_server map (image, resolution), not a '
                        'scene file; plan on it with --map FILE --start X Y --goal X Y')
        raise _fail(source, unknown[0], f'unknown key (allowed: {", ".join(SCENE_KEYS)})')
    name = data.get('name', default_name)
    if not isinstance(name, str) or not name.strip():
        raise _fail(source, 'name', f'must be a non-empty string, got {name!r}')
    description = data.get('description', '')
    if description is None:
        description = ''
    if not isinstance(description, str):
        raise _fail(source, 'description', f'must be a string, got {description!r}')
    trap = data.get('trap', False)
    if not isinstance(trap, bool):
        raise _fail(source, 'trap', f'must be true or false, got {trap!r}')
    return Scene(
        name=name.strip(), description=description,
        start=_point(data, 'start', source), goal=_point(data, 'goal', source),
        obstacles=_obstacles(data.get('obstacles'), source),
        world_bounds=_bounds(data.get('world_bounds'), source), trap=trap,
        parameters=_parameters(data.get('parameters'), source))


def scene_to_mapping(scene: Scene) -> Dict[str, object]:
    """
    Turn a scene into plain Python data (the inverse of :func:`scene_from_mapping`).

    Parameters
    ----------
    scene : Scene
        The scene to describe; its ``parameters`` are stored under ``parameters``.

    Returns
    -------
    dict
        Only built-in types (str, float, bool, list), ready for YAML or JSON.

    """
    data: Dict[str, object] = {
        'name': scene.name,
        'description': scene.description,
        'start': [float(v) for v in np.asarray(scene.start).reshape(2)],
        'goal': [float(v) for v in np.asarray(scene.goal).reshape(2)],
        'obstacles': [[float(v) for v in row]
                      for row in np.asarray(scene.obstacles, dtype=np.float64).reshape(-1, 3)],
    }
    if scene.world_bounds:
        data['world_bounds'] = [float(v) for v in scene.world_bounds]
    data['trap'] = bool(scene.trap)
    if scene.parameters:
        data['parameters'] = {k: (list(v) if isinstance(v, tuple) else v)
                              for k, v in scene.parameters.items()}
    return data


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SCENE_SUFFIXES:
        raise SceneFileError(
            f'{path}: unknown scene file type {path.suffix!r} (use {", ".join(SCENE_SUFFIXES)})')
    return suffix


def load_scene(path: PathLike) -> Scene:
    """
    Read and validate a YAML or JSON scene file.

    Parameters
    ----------
    path : str or Path
        File ending in ``.yaml``, ``.yml`` or ``.json``.

    Returns
    -------
    Scene
        The scene (named after the file when it has no ``name``); the file's planner
        parameters are in ``scene.parameters``.

    Raises
    ------
    SceneFileError
        When the file is missing, cannot be parsed or has a bad key or value.

    """
    path = Path(path)
    suffix = _suffix(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as error:
        raise SceneFileError(f'{path}: cannot read: {error.strerror or error}') from None
    if suffix == '.json':
        try:
            data = json.loads(text)
        except json.JSONDecodeError as error:
            raise SceneFileError(
                f'{path}: not valid JSON: {error.msg} at line {error.lineno} '
                f'column {error.colno}') from None
    else:
        import yaml
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as error:
            raise SceneFileError(f'{path}: not valid YAML: {error}') from None
    return scene_from_mapping(data, source=str(path), default_name=path.stem)


def save_scene(scene: Scene, path: PathLike) -> Path:
    """
    Write a scene file, YAML or JSON by the suffix of ``path``.

    Parameters
    ----------
    scene : Scene
        The scene to write, with its planner ``parameters`` (validated like on reading).
    path : str or Path
        Target file ending in ``.yaml``, ``.yml`` or ``.json``; parent folders are created.

    Returns
    -------
    Path
        The path written.

    """
    path = Path(path)
    suffix = _suffix(path)
    data = scene_to_mapping(scene)
    if 'parameters' in data:
        _parameters(data['parameters'], str(path))
    if suffix == '.json':
        text = json.dumps(data, indent=2) + '\n'
    else:
        import yaml
        text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding='utf-8')
    return path


def scene_config(scene: Scene, base: Optional[PlannerConfig] = None,
                 parameters: Optional[Mapping[str, object]] = None) -> PlannerConfig:
    """
    Return the configuration to plan ``scene`` with.

    Parameters
    ----------
    scene : Scene
        Its ``world_bounds`` (empty: none) replaces the configuration's, then its
        ``parameters`` are applied.
    base : PlannerConfig, optional
        The configuration these changes apply to; Table I when omitted.
    parameters : mapping, optional
        Field overrides applied last (e.g. from the command line).

    Returns
    -------
    PlannerConfig
        Built and checked by :func:`planner_config`, whose :class:`ParameterValueError` (a
        :class:`ValueError`) it raises when an override is unknown or not allowed.

    """
    changes: Dict[str, object] = {'world_bounds': tuple(scene.world_bounds)}
    changes.update(scene.parameters)
    changes.update(parameters or {})
    return planner_config(changes, base)
