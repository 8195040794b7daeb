"""
A map_server map as the offline tool plans on it: ``apf-dwa-plan --map office.yaml``.

:func:`load_map_input` reads the YAML file and its image (:mod:`~apf_dwa_planner.tools.map_io`),
turns the values into obstacles by the node's rule (``--occupied-threshold``, like the node's
``occupied_threshold``, default 65; ``--unknown-free``, the node's ``unknown_is_obstacle``
false) and prepares the map once (its distance transform), as the node does when a map
arrives; every method planned then reuses it. The preparation is timed on its own: the
result's ``planning_time_ms`` is the plan alone, as in the node's ``planning_status``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import time
from typing import Dict, Optional, Sequence, Union

from apf_dwa_planner.core.grid import DEFAULT_OCCUPIED_THRESHOLD
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.tools.map_io import EXAMPLE_GOAL
from apf_dwa_planner.tools.map_io import EXAMPLE_MAP
from apf_dwa_planner.tools.map_io import EXAMPLE_START
from apf_dwa_planner.tools.map_io import load_map
from apf_dwa_planner.tools.map_io import MapFile
from apf_dwa_planner.tools.map_io import resolve_map
from apf_dwa_planner.tools.map_layer import MapLayer
from apf_dwa_planner.tools.scenes import Scene

MOSTLY_OCCUPIED = 0.9
"""Share of occupied known cells above which the summary warns of an inverted image."""

THRESHOLD_RANGE = (1, 100)
"""Allowed ``--occupied-threshold`` values (the node's parameter range)."""

MapJson = Dict[str, Union[None, bool, int, float, str, list]]


@dataclass(frozen=True)
class MapInput:
    """
    A map loaded and prepared for planning.

    Attributes
    ----------
    argument : str
        What ``--map`` said (a path, or ``example``).
    path : Path
        The YAML file read.
    map_file : MapFile
        Its values, resolution and origin.
    occupied_threshold : int
        A value at or above it is an obstacle.
    unknown_is_obstacle : bool
        Whether unknown cells are obstacles.
    prepared : PreparedMap
        The core's map with its distance transform.
    prepare_time : float
        Seconds the reading and the preparation took.

    """

    argument: str
    path: Path
    map_file: MapFile
    occupied_threshold: int
    unknown_is_obstacle: bool
    prepared: PreparedMap
    prepare_time: float

    @property
    def is_example(self) -> bool:
        """Whether this is the example map."""
        return self.argument == EXAMPLE_MAP

    def layer(self) -> MapLayer:
        """Return the map as pictures draw it, classed by the same rule."""
        return MapLayer.from_values(self.map_file.values, self.map_file.resolution,
                                    self.map_file.origin, self.occupied_threshold,
                                    self.unknown_is_obstacle)

    def rule(self) -> str:
        """Describe the obstacle rule in words."""
        unknown = 'obstacles' if self.unknown_is_obstacle else 'free'
        return (f'obstacles: values >= {self.occupied_threshold}, unknown cells {unknown}')

    def summary(self) -> str:
        """One line for the summary: the map, the rule and the preparation time (and a hint)."""
        hint = self.hint()
        return (f'{self.map_file.describe()} ({self.path}); {self.rule()}; read and prepared '
                f'in {self.prepare_time * 1e3:.1f} ms' + (f'; {hint}' if hint else ''))

    def hint(self) -> str:
        """Return a warning when nearly every known cell is occupied (an inverted image?)."""
        occupied, _, free = self.map_file.counts()
        if occupied + free == 0 or occupied < MOSTLY_OCCUPIED * (occupied + free):
            return ''
        share = f'{100.0 * occupied / (occupied + free):.0f} % of the known cells are occupied'
        source = self.map_file.source
        if source is not None and source.negate:
            return (f'warning: {share} with negate: 1, which makes black free and white '
                    f'occupied; most maps want negate: 0')
        return (f'warning: {share}; an image with white obstacles on black needs negate: 1 '
                f'in the YAML')

    def to_dict(self) -> MapJson:
        """Describe the map with JSON types, units in the key names."""
        rows, cols = self.map_file.shape
        occupied, unknown, _ = self.map_file.counts()
        return {'file': str(self.path), 'name': self.map_file.name, 'width_cells': cols,
                'height_cells': rows, 'resolution_m': self.map_file.resolution,
                'origin': [float(v) for v in self.map_file.origin],
                'occupied_cells': occupied, 'unknown_cells': unknown,
                'occupied_threshold': self.occupied_threshold,
                'unknown_is_obstacle': self.unknown_is_obstacle,
                'prepare_time_ms': round(self.prepare_time * 1e3, 6)}


def load_map_input(argument: str, occupied_threshold: Optional[int] = None,
                   unknown_is_obstacle: bool = True) -> MapInput:
    """
    Read a map_server map and prepare it for planning.

    Parameters
    ----------
    argument : str
        The YAML file, or ``example`` for the example office.
    occupied_threshold : int, optional
        A value at or above it is an obstacle (1..100; default 65, the node's).
    unknown_is_obstacle : bool
        Whether unknown cells are obstacles (the node's default: true).

    Returns
    -------
    MapInput

    Raises
    ------
    ValueError
        With one line: a bad threshold, a bad map file (naming it) or a map the core refuses.

    """
    threshold = DEFAULT_OCCUPIED_THRESHOLD if occupied_threshold is None else occupied_threshold
    low, high = THRESHOLD_RANGE
    if not low <= threshold <= high:
        raise ValueError(f'--occupied-threshold must be in {low}..{high}, got {threshold}')
    started = time.perf_counter()
    path = resolve_map(argument)
    map_file = load_map(path)
    try:
        occupancy = map_file.occupancy(threshold, unknown_is_obstacle)
    except ValueError as error:
        raise ValueError(f'map {str(path)!r}: {error}') from None
    prepared = PreparedMap(occupancy)
    return MapInput(argument, path, map_file, threshold, unknown_is_obstacle, prepared,
                    time.perf_counter() - started)


def map_scene(map_input: MapInput, start: Optional[Sequence[float]],
              goal: Optional[Sequence[float]]) -> Scene:
    """
    Return the scene of a map planned on its own: no circles, no world bounds (the map's).

    Parameters
    ----------
    map_input : MapInput
        The map.
    start, goal : sequence of two floats, optional
        Where to plan from and to, in m; for the example map they default to
        :data:`~apf_dwa_planner.tools.map_io.EXAMPLE_START` and ``EXAMPLE_GOAL``.

    Returns
    -------
    Scene

    Raises
    ------
    ValueError
        When a start or a goal is missing (other maps have no default).

    """
    if map_input.is_example:
        start = EXAMPLE_START if start is None else start
        goal = EXAMPLE_GOAL if goal is None else goal
    if start is None or goal is None:
        raise ValueError('--map needs --start X Y and --goal X Y (in m, in the map frame)')
    rows, cols = map_input.map_file.shape
    return Scene(map_input.map_file.name,
                 f'{map_input.path.name}: {cols} x {rows} cells of '
                 f'{map_input.map_file.resolution:g} m; {map_input.rule()}',
                 start, goal, (), world_bounds=())


def with_endpoints(scene: Scene, start: Optional[Sequence[float]],
                   goal: Optional[Sequence[float]]) -> Scene:
    """Return the scene with its start and/or goal replaced (``--start``, ``--goal``)."""
    if start is None and goal is None:
        return scene
    return Scene(scene.name, scene.description, scene.start if start is None else start,
                 scene.goal if goal is None else goal, scene.obstacles, scene.world_bounds,
                 scene.trap, scene.parameters)
