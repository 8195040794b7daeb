"""
The demo's ROS side: the planner node as a process and the demo's client of it.

:class:`DemoSession` is a thin layer over the project's one ROS client,
:class:`~apf_dwa_planner.ros.client.PlannerProcess` and
:class:`~apf_dwa_planner.ros.client.PlannerClient`: it starts the node (log in
``<out>/planner.log``) in the demo's ROS domain, turns every failure into a
:class:`~apf_dwa_planner.tools.demo_report.PipelineError` and every answer into a
:class:`~apf_dwa_planner.tools.demo_report.MethodOutcome`. The client's context is made
without rclpy's signal handlers, so that Ctrl-C stays a :class:`KeyboardInterrupt` and the
demo stops the node itself.
"""

from __future__ import annotations

import os
from pathlib import Path
import random
import signal
import time
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

from apf_dwa_planner.core import CORE_PARAMETERS
from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.ros.client import Answer
from apf_dwa_planner.ros.client import ParameterInput
from apf_dwa_planner.ros.client import PlannerClient
from apf_dwa_planner.ros.client import PlannerExited
from apf_dwa_planner.ros.client import PlannerProcess
from apf_dwa_planner.tools.demo_maps import DemoMap
from apf_dwa_planner.tools.demo_maps import MapRule
from apf_dwa_planner.tools.demo_report import agreement
from apf_dwa_planner.tools.demo_report import compare
from apf_dwa_planner.tools.demo_report import DEMO_METHODS
from apf_dwa_planner.tools.demo_report import MAP_METHODS
from apf_dwa_planner.tools.demo_report import method_settings
from apf_dwa_planner.tools.demo_report import MethodOutcome
from apf_dwa_planner.tools.demo_report import paper_pass
from apf_dwa_planner.tools.demo_report import PipelineError
from apf_dwa_planner.tools.demo_report import say
from apf_dwa_planner.tools.demo_report import SceneReport
from apf_dwa_planner.tools.scene_io import ParameterValueError
from apf_dwa_planner.tools.scene_io import planner_config
from apf_dwa_planner.tools.scenes import Scene

Stamp = Tuple[int, int]
"""A ``header.stamp`` as (sec, nanosec), as the client gives it."""

STARTUP_TIMEOUT = 30.0
"""Seconds to wait for the planner node's topics and services."""
RESPONSE_TIMEOUT = 10.0
"""Seconds to wait for the outputs of one goal (and for one service call)."""
STOP_TIMEOUT = 10.0
"""Seconds the node has to exit after SIGINT before it is killed."""


def demo_domain() -> Tuple[int, str]:
    """
    Choose the ROS domain of the demo: ``ROS_DOMAIN_ID`` if set, else a private random one.

    A random domain also keeps discovery on this machine
    (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, for this process and the node) unless the
    range is set.

    Returns
    -------
    tuple of (int, str)
        The domain id and where it came from, for the progress line.

    Raises
    ------
    PipelineError
        When ``ROS_DOMAIN_ID`` is set but not an integer.

    """
    text = os.environ.get('ROS_DOMAIN_ID', '').strip()
    if text:
        try:
            return int(text), 'ROS_DOMAIN_ID from the environment'
        except ValueError:
            raise PipelineError(f'ROS_DOMAIN_ID must be an integer, got '
                                f'{os.environ["ROS_DOMAIN_ID"]!r}') from None
    if not os.environ.get('ROS_AUTOMATIC_DISCOVERY_RANGE'):
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return random.SystemRandom().randint(1, 101), 'private random ROS_DOMAIN_ID'


def _number(values: Mapping[str, str], key: str) -> float:
    """Read a float status value (NaN when absent or not a number)."""
    try:
        return float(values[key])
    except (KeyError, ValueError):
        return float('nan')


def _count(values: Mapping[str, str], key: str) -> int:
    """Read an integer status value (-1 when absent or not a number)."""
    try:
        return int(float(values[key]))
    except (KeyError, ValueError):
        return -1


def outcome_from_answer(answer: Answer) -> MethodOutcome:
    """
    Describe the planner node's answer to a goal.

    Parameters
    ----------
    answer : Answer
        The ``planning_status`` and both paths of one goal.

    Returns
    -------
    MethodOutcome
        The status values (``result``, ``raw_length``, ``optimized_length``,
        ``planning_time_ms``, ``iterations``, ``escapes``) and the paths in m.

    """
    values = answer.values
    return MethodOutcome(
        status=values.get('result', 'UNKNOWN'), message=answer.message,
        raw_length=_number(values, 'raw_length'),
        optimized_length=_number(values, 'optimized_length'),
        planning_ms=_number(values, 'planning_time_ms'),
        iterations=_count(values, 'iterations'), escapes=_count(values, 'escapes'),
        raw_path=answer.raw, optimized_path=answer.optimized)


class DemoSession:
    """
    The planner node process plus the demo's client node, for one demo run.

    Parameters
    ----------
    out_dir : Path
        Where ``planner.log`` is written.
    params_file : Path or None
        Parameter file given to the node (``--ros-args --params-file``).

    """

    def __init__(self, out_dir: Path, params_file: Optional[Path]) -> None:
        self.out_dir = out_dir
        self.params_file = params_file
        self.log_path = out_dir / 'planner.log'
        self.process: Optional[PlannerProcess] = None
        self.client: Optional[PlannerClient] = None

    def start(self) -> None:
        """
        Start the node process and the client node, and wait for the node (bounded).

        Raises
        ------
        PipelineError
            When the node exits or its topics and services do not appear within
            :data:`STARTUP_TIMEOUT`.

        """
        domain, where = demo_domain()
        ros_args = ['--params-file', str(self.params_file)] if self.params_file else []
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.process = PlannerProcess(*ros_args, domain=domain, log=self.log_path)
        say(f'starting the planner node ({where} {domain}): {" ".join(self.process.command)}')
        started = time.monotonic()
        # Ctrl-C stays a KeyboardInterrupt here; main() stops the node and exits 130.
        self.client = PlannerClient(node_name='apf_dwa_demo', domain=domain,
                                    process=self.process, signal_handlers=False)
        if not self.client.wait_for_planner(STARTUP_TIMEOUT):
            code = self.process.poll()
            if code is not None:
                raise PipelineError(f'the planner node exited with code {code}')
            raise PipelineError(f'the planner node did not come up within '
                                f'{STARTUP_TIMEOUT:.0f} s (log: {self.log_path})')
        self.client.frame_id = str(self.get_parameters(['frame_id'])['frame_id'])
        say(f'the planner node is up after {time.monotonic() - started:.1f} s '
            f'(frame {self.client.frame_id!r}, log {self.log_path})')

    def _client(self) -> PlannerClient:
        if self.client is None:
            raise PipelineError('the demo session is not started')
        return self.client

    def get_parameters(self, names: Sequence[str]) -> Dict[str, object]:
        """
        Read parameters of the node.

        Parameters
        ----------
        names : sequence of str
            Parameter names.

        Returns
        -------
        dict
            Name -> Python value (lists for arrays).

        Raises
        ------
        PipelineError
            When the node does not answer within :data:`RESPONSE_TIMEOUT`.

        """
        try:
            return self._client().get_parameters(names, RESPONSE_TIMEOUT)
        except (TimeoutError, PlannerExited) as error:
            raise PipelineError(f'no answer to GetParameters: {error}') from None

    def set_parameters(self, values: Mapping[str, ParameterInput]) -> None:
        """
        Set parameters of the node in one atomic call.

        Parameters
        ----------
        values : mapping of str to value
            Name -> value; lists are sent as double arrays (empty ones too).

        Raises
        ------
        PipelineError
            When the node refuses the change or does not answer.

        """
        try:
            results = self._client().set_parameters(RESPONSE_TIMEOUT, atomically=True,
                                                    parameters=values)
        except (TimeoutError, PlannerExited) as error:
            raise PipelineError(f'no answer to SetParametersAtomically: {error}') from None
        if not results[0].successful:
            raise PipelineError(f'the node refused parameters {sorted(values)}: '
                                f'{results[0].reason}')

    def node_config(self, scene: Scene) -> PlannerConfig:
        """
        Return the node's current core parameters as a configuration.

        Parameters
        ----------
        scene : Scene
            Only used to name the scene in errors.

        Returns
        -------
        PlannerConfig
            The values the node plans with.

        """
        values = self.get_parameters([spec.name for spec in CORE_PARAMETERS])
        try:
            return planner_config(values)
        except ParameterValueError as error:
            raise PipelineError(f'{scene.name}: the node has parameters the core rejects: '
                                f'{error}') from None

    def publish_obstacles(self, scene: Scene) -> None:
        """
        Publish the scene's circles as markers (DELETEALL first), then sync with the node.

        Parameters
        ----------
        scene : Scene
            Its obstacles (N, 3) become CYLINDER markers of diameter 2 r.

        """
        self._client().set_obstacles(scene.obstacles, ns=f'demo/{scene.name}')
        # A service round trip after publishing: the single-threaded node takes messages in
        # arrival order, so it has, in practice, stored the markers before it answers. The
        # comparison with the core (and one retry) verifies it for every plan.
        self.get_parameters(['method'])

    def publish_map(self, demo: DemoMap) -> Stamp:
        """
        Publish a map scene's map on ``map`` (an OccupancyGrid in the node's frame).

        Parameters
        ----------
        demo : DemoMap
            Its values, resolution and origin.

        Returns
        -------
        tuple of int
            The map's stamp, which the node's statuses carry once it plans on this map.

        """
        grid = demo.map_file
        stamp = self._client().set_map(grid.values, grid.resolution, grid.origin)
        self.get_parameters(['method'])  # a round trip, as after the markers
        return stamp

    def map_rule(self) -> MapRule:
        """
        Return the node's ``occupied_threshold`` and ``unknown_is_obstacle``.

        Raises
        ------
        PipelineError
            When the node does not answer or the values have the wrong types.

        """
        values = self.get_parameters(['occupied_threshold', 'unknown_is_obstacle'])
        threshold, unknown = values.get('occupied_threshold'), values.get('unknown_is_obstacle')
        if isinstance(threshold, bool) or not isinstance(threshold, int) \
                or not isinstance(unknown, bool):
            raise PipelineError(f'the node has no map parameters: occupied_threshold '
                                f'{threshold!r}, unknown_is_obstacle {unknown!r}')
        return threshold, unknown

    def plan_goal(self, scene: Scene, map_stamp: Optional[Stamp] = None,
                  attempts: int = 3) -> MethodOutcome:
        """
        Publish the scene's goal and wait for the node's three outputs for it.

        Parameters
        ----------
        scene : Scene
            Its goal (2,) in m is published in the node's frame.
        map_stamp : tuple of int, optional
            For a map scene, the stamp of its map: an answer planned before the node took
            that map is not the scene's, and the goal is sent again.
        attempts : int
            Goals sent at most for a map scene.

        Returns
        -------
        MethodOutcome
            What the node reported.

        Raises
        ------
        PipelineError
            When the outputs do not all arrive within :data:`RESPONSE_TIMEOUT`, or the node
            never planned on the scene's map.

        """
        client = self._client()
        uses_map = None if map_stamp is None else client.uses_map(map_stamp)
        for attempt in range(1, attempts + 1):
            stamp = client.send_goal(float(scene.goal[0]), float(scene.goal[1]))
            try:
                answer = client.wait_for_answer(stamp, RESPONSE_TIMEOUT)
            except TimeoutError:
                raise PipelineError(f'{scene.name}: no raw_path, optimized_path and '
                                    f'planning_status for the goal stamped {stamp[0]}.'
                                    f'{stamp[1]:09d} s within {RESPONSE_TIMEOUT:.0f} s'
                                    ) from None
            except PlannerExited as error:
                raise PipelineError(str(error).splitlines()[0]) from None
            if uses_map is None or uses_map(answer):
                return outcome_from_answer(answer)
            say(f'{scene.name}: the node planned without the new map (map_stamp '
                f'{answer.values.get("map_stamp")!r}); sending the goal again')
            time.sleep(0.2 * attempt)
        raise PipelineError(f'{scene.name}: the node did not plan on the map sent '
                            f'(map_stamp {answer.values.get("map_stamp")!r} after {attempts} '
                            f'goals; status {answer.values.get("result")!r}: {answer.message})')

    def log_tail(self, lines: int = 30) -> str:
        """
        Return the last lines of the node's log.

        Parameters
        ----------
        lines : int
            How many lines.

        Returns
        -------
        str
            The text, indented.

        """
        if self.process is None:
            return '    (no log)'
        text = self.process.output()
        return '\n'.join('    ' + line for line in text.splitlines()[-lines:]) or '    (no log)'

    def stop(self) -> Optional[int]:
        """
        Shut the client down, stop the node with SIGINT and wait for it (bounded).

        Returns
        -------
        int or None
            The node's exit code, None when it was never started.

        """
        if self.client is not None:
            self.client.close()                 # and its context
            self.client = None
        if self.process is None:
            return None
        code, _ = self.process.stop(signal.SIGINT, STOP_TIMEOUT)
        self.process.close()
        return code


def run_scenes_ros(scenes: Sequence[Scene], out_dir: Path, params_file: Optional[Path],
                   maps: Sequence[DemoMap] = ()) -> List[SceneReport]:
    """
    Plan every scene with both methods through the planner node.

    Parameters
    ----------
    scenes : sequence of Scene
        Circle scenes in order.
    out_dir : Path
        Output folder (for the node's log).
    params_file : Path or None
        Parameter file for the node.
    maps : sequence of DemoMap
        Map scenes, planned after the circle scenes (the node keeps a map until the next).

    Returns
    -------
    list of SceneReport
        One per scene, ROS numbers in ``outcomes`` and core results in ``core``.

    Raises
    ------
    PipelineError
        When the pipeline broke; the node has been stopped.

    """
    session = DemoSession(out_dir, params_file)
    reports = []
    try:
        session.start()
        # One goal per scene and method: no replanning when the next scene's markers come.
        session.set_parameters({'replan_on_obstacle_change': False})
        for scene, demo in [(s, None) for s in scenes] + [(m.scene, m) for m in maps]:
            session.set_parameters({'start': [float(v) for v in scene.start],
                                    'world_bounds': list(scene.world_bounds or ()),
                                    'static_obstacles': []})
            session.publish_obstacles(scene)
            map_stamp: Optional[Stamp] = None
            grid = None
            config = session.node_config(scene)
            report = SceneReport(scene=scene, config=config)
            if demo is not None:
                map_stamp = session.publish_map(demo)
                rule = session.map_rule()
                grid = demo.prepared(rule)
                report.grid = demo.layer(rule)
                report.map_line = demo.summary(rule) + '; sent as a nav_msgs/OccupancyGrid on map'
            for run in MAP_METHODS if demo is not None else DEMO_METHODS:
                method, run_config = method_settings(run, config)
                session.set_parameters({'method': method, 'escape': run_config.escape})
                core = plan(start=scene.start, goal=scene.goal, obstacles=scene.obstacles,
                            config=run_config, method=method, grid=grid)
                outcome = session.plan_goal(scene, map_stamp)
                problems = compare(outcome, core)
                if problems:
                    # The node may have planned before it took the new markers: ask once more.
                    say(f'{scene.name}: {run}: ROS and the core differ '
                        f'({"; ".join(problems)}); sending the goal again')
                    outcome = session.plan_goal(scene, map_stamp)
                    problems = compare(outcome, core)
                report.outcomes[run] = outcome
                report.core[run] = core
                report.mismatches += [f'{run}: {p}' for p in problems]
                say(f'{scene.name}: {run} -> {outcome.status} '
                    f'({outcome.planning_ms:.2f} ms){agreement(report, run)}')
            session.set_parameters({'escape': config.escape})
            report.paper_pass = paper_pass(scene, config, grid)
            reports.append(report)
    except PipelineError as error:
        code = session.stop()
        raise PipelineError(f'{error}\n  planner log ({session.log_path}, exit code {code}):'
                            f'\n{session.log_tail()}') from None
    except BaseException:
        session.stop()
        raise
    code = session.stop()
    if code not in (0, -signal.SIGINT, 128 + signal.SIGINT):
        raise PipelineError(f'the planner node exited with code {code} after SIGINT:\n'
                            f'{session.log_tail()}')
    say(f'stopped the planner node with SIGINT (exit code {code})')
    return reports
