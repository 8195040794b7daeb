"""
``make demo``'s exploration scene: the robot drives to a goal in an office it has never seen.

The scene ``explore`` of the demo (:mod:`~apf_dwa_planner.tools.demo`, last after the other
scenes): the planner node runs as its own process with the demo's parameter file and
``unknown_is_obstacle: false`` (the setting for exploration), ``replan_period`` 0.5 s; the
test tooling's simulated robot and mapper (:mod:`~apf_dwa_planner.tools.sim_mission`) drive
from :data:`~apf_dwa_planner.tools.map_io.EXAMPLE_START` to
:data:`~apf_dwa_planner.tools.map_io.EXAMPLE_GOAL` in the example office
(``tools/data/office.yaml``), revealing it within 4 m with line of sight. The simulation
runs at twice real time (2 m/s, maps and replans every 0.5 s: the metres between two
replans of 1 m/s and 1 s).

Pictures: ``<out>/explore.png``, the driven trajectory over the final revealed map (unknown
grey) with every path the robot took on the way, and ``<out>/explore.gif``, the same as it
happened, map by map, when matplotlib's Pillow writer is there (Pillow comes with
matplotlib). One line goes under the demo's table.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
import signal
from typing import Optional, TYPE_CHECKING

from apf_dwa_planner.core.grid import DEFAULT_OCCUPIED_THRESHOLD
from apf_dwa_planner.tools.demo_report import PipelineError
from apf_dwa_planner.tools.demo_report import say
from apf_dwa_planner.tools.map_io import EXAMPLE_GOAL
from apf_dwa_planner.tools.map_io import example_map_path
from apf_dwa_planner.tools.map_io import EXAMPLE_START
from apf_dwa_planner.tools.map_io import load_map
from apf_dwa_planner.tools.map_layer import draw_map_layer
from apf_dwa_planner.tools.map_layer import MapLayer
import numpy as np

if TYPE_CHECKING:  # matplotlib is optional; the ROS side is imported only when it runs
    from apf_dwa_planner.tools.sim_mission import MissionResult
    from apf_dwa_planner.tools.sim_mission import World
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

EXPLORE_SCENE = 'explore'
"""The scene's name for ``--scenes``."""

TIME_SCALE = 2.0
"""Simulated seconds per real second."""

TIMEOUT = 300.0
"""Longest mission in s."""


@dataclass(frozen=True)
class Exploration:
    """The mission and its pictures (``gif`` is ``None`` without Pillow)."""

    world: 'World'
    result: 'MissionResult'
    png: Path
    gif: Optional[Path]

    def line(self) -> str:
        """One line for under the demo's table."""
        r = self.result
        return (f'{EXPLORE_SCENE}: {r.outcome} after {r.driven:.1f} m in {r.seconds:.0f} s '
                f'({TIME_SCALE:g} x real time), {r.maps} maps, {r.replans} replans '
                f'({r.kept} kept the path), {len(r.paths)} paths taken; pictures '
                f'{self.png.name}' + (f' and {self.gif.name}' if self.gif else ''))


def office_world() -> 'World':
    """Return the example office as a hidden world, from its start to its goal."""
    from apf_dwa_planner.tools.sim_mission import World
    map_file = load_map(example_map_path())
    return World('example office', map_file.values, map_file.resolution, map_file.origin,
                 EXAMPLE_START, EXAMPLE_GOAL)


def _draw(axes: 'Axes', world: 'World', result: 'MissionResult', known: np.ndarray,
          driven: int, taken: int) -> None:
    """Draw the map known then, the paths taken so far, the trajectory so far."""
    draw_map_layer(axes, MapLayer.from_values(known, world.resolution, world.origin,
                                              DEFAULT_OCCUPIED_THRESHOLD, False))
    for k, path in enumerate(result.paths[:taken]):
        newest = k == taken - 1
        axes.plot(path[:, 0], path[:, 1], color='tab:red' if newest else 'tab:orange',
                  lw=1.6 if newest else 0.7, alpha=1.0 if newest else 0.35, zorder=2,
                  label=('newest optimized_path' if newest else
                         ('paths replanned on the way' if k == 0 else None)))
    trail = result.trajectory[:max(driven, 1)]
    axes.plot(trail[:, 0], trail[:, 1], color='tab:blue', lw=2.2, zorder=3,
              label='driven trajectory')
    axes.plot(*world.start, 'o', color='tab:green', ms=7, zorder=4, label='start')
    axes.plot(*world.goal, '*', color='gold', mec='black', ms=13, zorder=4, label='goal')
    axes.set_aspect('equal')
    axes.set_xlabel('x [m]')
    axes.set_ylabel('y [m]')


def exploration_figure(world: 'World', result: 'MissionResult') -> 'Figure':
    """Return the picture of the whole mission over the final revealed map."""
    from matplotlib.figure import Figure
    figure = Figure(figsize=(10.0, 7.6), dpi=110)
    axes = figure.add_subplot(1, 1, 1)
    _draw(axes, world, result, result.known, len(result.trajectory), len(result.paths))
    axes.set_title(f'Exploring the example office, never seen before: {result.outcome}, '
                   f'{result.driven:.1f} m driven, {result.replans} replans\n(sensor range '
                   f'4 m; unknown grey; unknown_is_obstacle: false)', fontsize=10)
    axes.legend(loc='lower left', fontsize=8, framealpha=0.9)
    figure.tight_layout()
    return figure


def write_gif(world: 'World', result: 'MissionResult', path: Path) -> Optional[Path]:
    """Write the mission map by map as an animated GIF; ``None`` without Pillow."""
    from matplotlib import animation
    from matplotlib.figure import Figure
    if not result.frames or not animation.writers.is_available('pillow'):
        return None
    figure = Figure(figsize=(7.0, 5.4))
    writer = animation.PillowWriter(fps=4)
    with writer.saving(figure, str(path), dpi=70):
        for driven, taken, known in result.frames + [result.frames[-1]] * 4:
            figure.clear()
            axes = figure.add_subplot(1, 1, 1)
            _draw(axes, world, result, known, driven, taken)
            axes.set_title(f'{driven / max(len(result.trajectory), 1):.0%} of the drive',
                           fontsize=9)
            writer.grab_frame()
    return path


def run_exploration(out_dir: Path, params_file: Optional[Path]) -> Exploration:
    """
    Run the exploration scene against a planner process; write its pictures.

    Raises
    ------
    PipelineError
        When the node did not start or the mission could not be run.

    """
    from apf_dwa_planner.ros.client import PlannerClient
    from apf_dwa_planner.ros.client import PlannerProcess
    from apf_dwa_planner.tools.demo_session import demo_domain
    from apf_dwa_planner.tools.demo_session import STARTUP_TIMEOUT
    from apf_dwa_planner.tools.sim_mission import MissionRun
    domain, where = demo_domain()
    args = ['--params-file', str(params_file)] if params_file else []
    args += ['-p', 'unknown_is_obstacle:=false', '-p', f'replan_period:={1.0 / TIME_SCALE}']
    world = office_world()
    log = out_dir / 'planner_explore.log'
    say(f'{EXPLORE_SCENE}: a planner for exploration ({where} {domain}); the robot drives '
        f'from {world.start} to {world.goal} in the example office it has never seen')
    with PlannerProcess(*args, domain=domain, log=log) as proc:
        with PlannerClient(node_name='apf_dwa_demo_explore', domain=domain, process=proc,
                           signal_handlers=False) as client:
            if not client.wait_for_planner(STARTUP_TIMEOUT):
                raise PipelineError(f'the planner for {EXPLORE_SCENE} did not come up (log '
                                    f'{log})')
            run = MissionRun(client, world, speed=TIME_SCALE, rate=20.0 * TIME_SCALE,
                             map_period=1.0 / TIME_SCALE, record=True)
            try:
                result = run.run(TIMEOUT)
            except TimeoutError as error:
                raise PipelineError(f'{EXPLORE_SCENE}: {error}') from None
            finally:
                run.close()
        proc.stop(signal.SIGINT)
    png = out_dir / 'explore.png'
    exploration_figure(world, result).savefig(png, format='png')
    gif = write_gif(world, result, out_dir / 'explore.gif')
    exploration = Exploration(world, result, png, gif)
    say(exploration.line())
    return exploration
