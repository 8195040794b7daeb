"""
``make demo``: the built-in scenes planned over ROS 2, a results table and paper-style PNGs.

``python -m apf_dwa_planner.demo`` (console script ``demo``) does this:

1. Starts the ``planner`` node as its own process (the ``planner`` script beside
   ``sys.executable``, with ``--ros-args --params-file config/planner.yaml``) on a private
   random ``ROS_DOMAIN_ID`` (unless ``ROS_DOMAIN_ID`` is already set, so that RViz can
   watch), its log going to ``<out>/planner.log``.
2. Runs a client node in this process which, for every scene and for ``method`` classic
   and improved: sets the node's parameters (``method``, ``start``, ``world_bounds``,
   ``static_obstacles`` = [] ) with one atomic SetParameters call, publishes the obstacles
   as a ``visualization_msgs/MarkerArray`` on ``obstacles`` (DELETEALL, then one CYLINDER
   per circle; reliable, transient local), publishes the goal on ``goal_pose`` with a
   unique ``header.stamp`` and waits (bounded) for ``raw_path``, ``optimized_path`` and
   ``planning_status`` carrying that stamp.
3. Plans the same scene in this process with the core and the node's own parameter values,
   to get what ROS does not carry (the escape points) and to check that ROS and the core
   agree (status, lengths, iterations, escapes, raw path); a disagreement is flagged in the
   table and on the picture.
4. Prints the table, writes ``<out>/<scene>.png`` (like the paper's Figs. 10-13) and
   ``<out>/summary.png`` (like Fig. 14), stops the node with SIGINT and waits for it.

A scene where a method fails is shown as failed. The exit code is 0 unless the ROS pipeline
itself broke (the node did not start or died, a parameter call was refused, a response
never came): then 1. Bad options exit with 2. ``--no-ros`` plans with the core only and
produces the same table and pictures.
"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass, field
import math
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core import CORE_PARAMETERS
from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core.scenes import BUILTIN_SCENES
from apf_dwa_planner.core.scenes import Scene
from apf_dwa_planner.scene_io import scene_config
import numpy as np

NODE_NAME = 'apf_dwa_planner'
"""Name of the planner node the demo talks to."""
DEMO_METHODS: Tuple[str, str] = ('classic', 'improved')
"""Methods run for every scene, in this order."""
STARTUP_TIMEOUT = 30.0
"""Seconds to wait for the planner node's parameter services."""
RESPONSE_TIMEOUT = 10.0
"""Seconds to wait for the outputs of one goal."""


class PipelineError(RuntimeError):
    """The ROS pipeline broke: the node is gone or a response never came."""


@dataclass
class MethodOutcome:
    """
    What one method gave on one scene (from ROS, or from the core with ``--no-ros``).

    Attributes
    ----------
    status : str
        ``SUCCESS`` or the failure code (the node's ``result`` value).
    message : str
        Human-readable reason.
    raw_length, optimized_length : float
        Path lengths in m (NaN where absent).
    planning_ms : float
        Planning time in ms as reported by the planner.
    iterations : int
        Planning steps.
    escapes : int
        Local minima escaped from.
    raw_path, optimized_path : ndarray, shape (N, 2)
        The paths in m (empty when not received).

    """

    status: str
    message: str
    raw_length: float
    optimized_length: float
    planning_ms: float
    iterations: int
    escapes: int
    raw_path: np.ndarray
    optimized_path: np.ndarray

    @property
    def success(self) -> bool:
        """Whether the status is SUCCESS."""
        return self.status == 'SUCCESS'

    @classmethod
    def from_result(cls, result: PlanResult) -> 'MethodOutcome':
        """
        Describe a core result.

        Parameters
        ----------
        result : PlanResult
            Result of :func:`apf_dwa_planner.core.plan`.

        Returns
        -------
        MethodOutcome
            The same numbers.

        """
        return cls(status=str(result.status), message=result.message,
                   raw_length=float(result.raw_length),
                   optimized_length=float(result.optimized_length),
                   planning_ms=result.planning_time * 1e3, iterations=int(result.iterations),
                   escapes=int(result.num_escapes), raw_path=np.array(result.raw_path),
                   optimized_path=np.array(result.optimized_path))


@dataclass
class SceneReport:
    """
    Everything the demo learned about one scene.

    Attributes
    ----------
    scene : Scene
        The scene.
    config : PlannerConfig
        Configuration used (the node's values, with the scene's world bounds).
    outcomes : dict
        Method name -> :class:`MethodOutcome` (the numbers shown in the table).
    core : dict
        Method name -> in-process :class:`PlanResult` (drawn in the picture).
    mismatches : list of str
        Differences between ROS and the core, empty when they agree (or with ``--no-ros``).
    picture : Path or None
        The PNG written for the scene.

    """

    scene: Scene
    config: PlannerConfig
    outcomes: Dict[str, MethodOutcome] = field(default_factory=dict)
    core: Dict[str, PlanResult] = field(default_factory=dict)
    mismatches: List[str] = field(default_factory=list)
    picture: Optional[Path] = None


def _say(text: str) -> None:
    print(f'[demo] {text}', flush=True)


def find_params_file() -> Optional[Path]:
    """
    Return the node's ``config/planner.yaml``: the installed share, else the repository.

    Returns
    -------
    Path or None
        The file, or None when neither exists.

    """
    candidates = []
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory(NODE_NAME)) / 'config'
                          / 'planner.yaml')
    except Exception:  # noqa: B902 - not installed as an ament package: use the repository
        pass
    candidates.append(Path(__file__).resolve().parents[1] / 'config' / 'planner.yaml')
    for candidate in candidates:
        if candidate.is_file():
            return candidate
    return None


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
    if path is None:
        return PlannerConfig()
    import yaml
    data = yaml.safe_load(path.read_text(encoding='utf-8')) or {}
    values: Dict[str, Any] = {}
    for section in data.values() if isinstance(data, dict) else ():
        if isinstance(section, dict) and isinstance(section.get('ros__parameters'), dict):
            values.update(section['ros__parameters'])
    names = {spec.name for spec in CORE_PARAMETERS}
    changes = {k: (tuple(v) if isinstance(v, list) else v)
               for k, v in values.items() if k in names}
    return dataclasses.replace(PlannerConfig(), **changes)


def planner_command(params_file: Optional[Path]) -> List[str]:
    """
    Return the command line that starts the planner node.

    Parameters
    ----------
    params_file : Path or None
        Parameter file passed with ``--ros-args --params-file``.

    Returns
    -------
    list of str
        The ``planner`` script beside ``sys.executable``; when there is none (package not
        installed), ``python -m apf_dwa_planner.node``.

    """
    script = os.path.join(os.path.dirname(sys.executable), 'planner')
    if os.path.isfile(script) and os.access(script, os.X_OK):
        command = [script]
    else:
        command = [sys.executable, '-m', 'apf_dwa_planner.node']
    if params_file is not None:
        command += ['--ros-args', '--params-file', str(params_file)]
    return command


def _nan(text: Optional[str]) -> float:
    try:
        return float(text) if text is not None else float('nan')
    except ValueError:
        return float('nan')


def _int(text: Optional[str]) -> int:
    try:
        return int(float(text)) if text is not None else -1
    except ValueError:
        return -1


def compare(ros: MethodOutcome, core: PlanResult) -> List[str]:
    """
    List the differences between a ROS outcome and the in-process core result.

    Parameters
    ----------
    ros : MethodOutcome
        Numbers and paths received over ROS.
    core : PlanResult
        The core's result for the same scene, method and configuration.

    Returns
    -------
    list of str
        Empty when they agree: the same status, and on success the same iteration and
        escape counts, the same raw and shortened paths (within 1e-9 m point by point) and
        the status lengths within their printed precision (1e-4 m).

    """
    if ros.status != str(core.status):
        return [f'status ROS {ros.status} vs core {core.status}']
    if not core.success:
        return []
    problems = []
    if ros.iterations != core.iterations:
        problems.append(f'iterations ROS {ros.iterations} vs core {core.iterations}')
    if ros.escapes != core.num_escapes:
        problems.append(f'escapes ROS {ros.escapes} vs core {core.num_escapes}')
    for name, mine, theirs in (('raw length', ros.raw_length, core.raw_length),
                               ('shortened length', ros.optimized_length,
                                core.optimized_length)):
        if not abs(mine - theirs) <= 1e-4:
            problems.append(f'{name} ROS {mine:.4f} vs core {theirs:.4f} m')
    for name, mine, theirs in (('raw path', ros.raw_path, core.raw_path),
                               ('shortened path', ros.optimized_path, core.optimized_path)):
        if mine.shape != theirs.shape:
            problems.append(f'{name} ROS {len(mine)} vs core {len(theirs)} points')
        elif not np.allclose(mine, theirs, rtol=0.0, atol=1e-9):
            gap = float(np.max(np.abs(mine - theirs)))
            problems.append(f'{name} differs by up to {gap:.3g} m')
    return problems


class RosSession:
    """
    The planner node process plus the demo's client node, for one demo run.

    Parameters
    ----------
    out_dir : Path
        Where ``planner.log`` is written.
    params_file : Path or None
        Parameter file given to the node.

    """

    def __init__(self, out_dir: Path, params_file: Optional[Path]) -> None:
        self.out_dir = out_dir
        self.params_file = params_file
        self.process: Optional[subprocess.Popen] = None
        self.log_path = out_dir / 'planner.log'
        self._log: Any = None
        self.context: Any = None
        self.node: Any = None
        self.executor: Any = None
        self.frame_id = 'map'
        self._last_stamp_ns = 0
        self._received: Dict[str, Dict[int, Any]] = {
            'raw_path': {}, 'optimized_path': {}, 'planning_status': {}}

    # -- process -------------------------------------------------------------------------

    def start(self) -> None:
        """
        Start the node process and the client node, and wait for the node (bounded).

        Raises
        ------
        PipelineError
            When the node exits or its services do not appear within
            :data:`STARTUP_TIMEOUT`.

        """
        env = dict(os.environ)
        if env.get('ROS_DOMAIN_ID', '').strip():
            try:
                domain = int(env['ROS_DOMAIN_ID'])
            except ValueError:
                raise PipelineError(f'ROS_DOMAIN_ID must be an integer, got '
                                    f'{env["ROS_DOMAIN_ID"]!r}') from None
            where = 'ROS_DOMAIN_ID from the environment'
        else:
            domain = random.SystemRandom().randint(1, 101)
            env['ROS_DOMAIN_ID'] = str(domain)
            if not env.get('ROS_AUTOMATIC_DISCOVERY_RANGE'):
                # Both processes: the demo's traffic stays on this machine.
                env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
                os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
            where = 'private random ROS_DOMAIN_ID'
        env['PYTHONUNBUFFERED'] = '1'
        command = planner_command(self.params_file)
        _say(f'starting the planner node ({where} {domain}): {" ".join(command)}')
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self._log = open(self.log_path, 'w', encoding='utf-8')
        self.process = subprocess.Popen(command, env=env, stdout=self._log,
                                        stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        self._start_client(domain)
        started = time.monotonic()
        from rclpy.parameter_client import AsyncParameterClient
        self.parameters = AsyncParameterClient(self.node, NODE_NAME)
        deadline = started + STARTUP_TIMEOUT
        while not self.parameters.services_are_ready():
            self._check_alive()
            if time.monotonic() > deadline:
                raise PipelineError(f'the planner node did not come up within '
                                    f'{STARTUP_TIMEOUT:.0f} s (log: {self.log_path})')
            self.executor.spin_once(timeout_sec=0.2)
        self._wait_matched(deadline)
        self.frame_id = str(self.get_parameters(['frame_id'])['frame_id'])
        _say(f'the planner node is up after {time.monotonic() - started:.1f} s '
             f'(frame {self.frame_id!r}, log {self.log_path})')

    def _start_client(self, domain: int) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped
        from nav_msgs.msg import Path as PathMsg
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import DurabilityPolicy
        from rclpy.qos import QoSProfile
        from rclpy.qos import ReliabilityPolicy
        from rclpy.signals import SignalHandlerOptions
        from visualization_msgs.msg import MarkerArray

        self.context = Context()
        # Ctrl-C stays a KeyboardInterrupt here; main() stops the node and exits 130.
        rclpy.init(context=self.context, domain_id=domain,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('apf_dwa_demo', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.marker_pub = self.node.create_publisher(MarkerArray, 'obstacles', latched)
        self.goal_pub = self.node.create_publisher(
            PoseStamped, 'goal_pose',
            QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
        self.subscriptions = [
            self.node.create_subscription(PathMsg, 'raw_path',
                                          self._keep('raw_path'), latched),
            self.node.create_subscription(PathMsg, 'optimized_path',
                                          self._keep('optimized_path'), latched),
            self.node.create_subscription(DiagnosticArray, 'planning_status',
                                          self._keep('planning_status'), latched),
        ]

    def _keep(self, topic: str) -> Any:
        def callback(msg: Any) -> None:
            stamp = msg.header.stamp
            self._received[topic][stamp.sec * 1_000_000_000 + stamp.nanosec] = msg
        return callback

    def _check_alive(self) -> None:
        if self.process is not None and self.process.poll() is not None:
            raise PipelineError(f'the planner node exited with code {self.process.returncode}')

    def _wait_matched(self, deadline: float) -> None:
        while True:
            ready = (self.goal_pub.get_subscription_count() > 0
                     and self.marker_pub.get_subscription_count() > 0
                     and all(s.get_publisher_count() > 0 for s in self.subscriptions))
            if ready:
                return
            self._check_alive()
            if time.monotonic() > deadline:
                raise PipelineError('the planner node does not subscribe to goal_pose and '
                                    'obstacles or does not publish raw_path, optimized_path '
                                    'and planning_status')
            self.executor.spin_once(timeout_sec=0.1)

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
        if self._log is not None:
            self._log.flush()
        try:
            text = self.log_path.read_text(encoding='utf-8', errors='replace')
        except OSError:
            return '    (no log)'
        return '\n'.join('    ' + line for line in text.splitlines()[-lines:])

    def stop(self) -> Optional[int]:
        """
        Shut the client down, stop the node with SIGINT and wait for it (bounded).

        Returns
        -------
        int or None
            The node's exit code, None when it was never started.

        """
        if self.node is not None:
            self.node.destroy_node()
            self.node = None
        if self.executor is not None:
            self.executor.shutdown(timeout_sec=1.0)
            self.executor = None
        if self.context is not None:
            self.context.try_shutdown()
            self.context = None
        code = None
        if self.process is not None:
            if self.process.poll() is None:
                self.process.send_signal(signal.SIGINT)
                try:
                    self.process.wait(timeout=10.0)
                except subprocess.TimeoutExpired:
                    _say('the planner node ignored SIGINT for 10 s; terminating it')
                    self.process.terminate()
                    try:
                        self.process.wait(timeout=5.0)
                    except subprocess.TimeoutExpired:
                        self.process.kill()
                        self.process.wait(timeout=5.0)
            code = self.process.returncode
            self.process = None
        if self._log is not None:
            self._log.close()
            self._log = None
        return code

    # -- requests ------------------------------------------------------------------------

    def _wait_future(self, future: Any, what: str, timeout: float = RESPONSE_TIMEOUT) -> Any:
        deadline = time.monotonic() + timeout
        while not future.done():
            self._check_alive()
            if time.monotonic() > deadline:
                raise PipelineError(f'no answer to {what} within {timeout:.0f} s')
            self.executor.spin_once(timeout_sec=0.1)
        return future.result()

    def get_parameters(self, names: Sequence[str]) -> Dict[str, Any]:
        """
        Read parameters of the node.

        Parameters
        ----------
        names : sequence of str
            Parameter names.

        Returns
        -------
        dict
            Name -> Python value.

        """
        from rclpy.parameter import parameter_value_to_python
        response = self._wait_future(self.parameters.get_parameters(list(names)),
                                     'GetParameters')
        return {name: parameter_value_to_python(value)
                for name, value in zip(names, response.values)}

    def set_parameters(self, values: Dict[str, Any]) -> None:
        """
        Set parameters of the node in one atomic call.

        Parameters
        ----------
        values : dict
            Name -> value; lists are sent as double arrays (empty ones too).

        Raises
        ------
        PipelineError
            When the node refuses the change.

        """
        from rclpy.parameter import Parameter
        params = []
        for name, value in values.items():
            if isinstance(value, (list, tuple)):
                params.append(Parameter(name, Parameter.Type.DOUBLE_ARRAY,
                                        [float(v) for v in value]))
            else:
                params.append(Parameter(name, value=value))
        response = self._wait_future(self.parameters.set_parameters_atomically(params),
                                     'SetParametersAtomically')
        result = response.result
        if not result.successful:
            raise PipelineError(f'the node refused parameters {sorted(values)}: '
                                f'{result.reason}')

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
        names = [spec.name for spec in CORE_PARAMETERS]
        values = self.get_parameters(names)
        changes = {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items()}
        try:
            return dataclasses.replace(PlannerConfig(), **changes)
        except (TypeError, ValueError) as error:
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
        from apf_dwa_planner.conversions import obstacles_to_markers

        array = obstacles_to_markers(scene.obstacles, self.frame_id, ns=f'demo/{scene.name}',
                                     stamp=self.node.get_clock().now().to_msg(), height=0.5)
        self.marker_pub.publish(array)
        # A service round trip after publishing: the single-threaded node takes messages in
        # arrival order, so it has, in practice, stored the markers before it answers. The
        # comparison with the core (and one retry) verifies it for every plan.
        self.get_parameters(['method'])

    def plan_goal(self, scene: Scene) -> MethodOutcome:
        """
        Publish the scene's goal and wait for the node's three outputs for it.

        Parameters
        ----------
        scene : Scene
            Its goal (2,) in m is published in the node's frame.

        Returns
        -------
        MethodOutcome
            What the node reported.

        Raises
        ------
        PipelineError
            When the outputs do not all arrive within :data:`RESPONSE_TIMEOUT`.

        """
        from geometry_msgs.msg import PoseStamped

        now = self.node.get_clock().now().nanoseconds
        stamp_ns = max(now, self._last_stamp_ns + 1)
        self._last_stamp_ns = stamp_ns
        goal = PoseStamped()
        goal.header.frame_id = self.frame_id
        goal.header.stamp.sec = stamp_ns // 1_000_000_000
        goal.header.stamp.nanosec = stamp_ns % 1_000_000_000
        goal.pose.position.x = float(scene.goal[0])
        goal.pose.position.y = float(scene.goal[1])
        goal.pose.orientation.w = 1.0
        self.goal_pub.publish(goal)
        deadline = time.monotonic() + RESPONSE_TIMEOUT
        topics = ('raw_path', 'optimized_path', 'planning_status')
        while not all(stamp_ns in self._received[t] for t in topics):
            self._check_alive()
            if time.monotonic() > deadline:
                missing = [t for t in topics if stamp_ns not in self._received[t]]
                raise PipelineError(f'{scene.name}: no {", ".join(missing)} for the goal '
                                    f'stamped {stamp_ns} ns within {RESPONSE_TIMEOUT:.0f} s')
            self.executor.spin_once(timeout_sec=0.05)
        msgs = {t: self._received[t].pop(stamp_ns) for t in topics}
        status = msgs['planning_status'].status[0]
        values = {kv.key: kv.value for kv in status.values}
        return MethodOutcome(
            status=values.get('result', 'UNKNOWN'), message=status.message,
            raw_length=_nan(values.get('raw_length')),
            optimized_length=_nan(values.get('optimized_length')),
            planning_ms=_nan(values.get('planning_time_ms')),
            iterations=_int(values.get('iterations')), escapes=_int(values.get('escapes')),
            raw_path=_path_points(msgs['raw_path']),
            optimized_path=_path_points(msgs['optimized_path']))


def _path_points(msg: Any) -> np.ndarray:
    points = [(p.pose.position.x, p.pose.position.y) for p in msg.poses]
    return np.array(points, dtype=np.float64).reshape(-1, 2)


def run_scenes_ros(scenes: Sequence[Scene], out_dir: Path,
                   params_file: Optional[Path]) -> List[SceneReport]:
    """
    Plan every scene with both methods through the planner node.

    Parameters
    ----------
    scenes : sequence of Scene
        Scenes in order.
    out_dir : Path
        Output folder (for the node's log).
    params_file : Path or None
        Parameter file for the node.

    Returns
    -------
    list of SceneReport
        One per scene, ROS numbers in ``outcomes`` and core results in ``core``.

    Raises
    ------
    PipelineError
        When the pipeline broke; the node has been stopped.

    """
    session = RosSession(out_dir, params_file)
    reports = []
    try:
        session.start()
        # One goal per scene and method: no replanning when the next scene's markers come.
        session.set_parameters({'replan_on_obstacle_change': False})
        for scene in scenes:
            session.set_parameters({'start': [float(v) for v in scene.start],
                                    'world_bounds': list(scene.world_bounds or ()),
                                    'static_obstacles': []})
            session.publish_obstacles(scene)
            config = session.node_config(scene)
            report = SceneReport(scene=scene, config=config)
            for method in DEMO_METHODS:
                session.set_parameters({'method': method})
                core = plan(start=scene.start, goal=scene.goal, obstacles=scene.obstacles,
                            config=config, method=method)
                outcome = session.plan_goal(scene)
                problems = compare(outcome, core)
                if problems:
                    # The node may have planned before it took the new markers: ask once more.
                    _say(f'{scene.name}: {method}: ROS and the core differ '
                         f'({"; ".join(problems)}); sending the goal again')
                    outcome = session.plan_goal(scene)
                    problems = compare(outcome, core)
                report.outcomes[method] = outcome
                report.core[method] = core
                report.mismatches += [f'{method}: {p}' for p in problems]
                _say(f'{scene.name}: {method} -> {outcome.status} '
                     f'({outcome.planning_ms:.2f} ms){_agree(report, method)}')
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
    _say(f'stopped the planner node with SIGINT (exit code {code})')
    return reports


def _agree(report: SceneReport, method: str) -> str:
    mine = [m for m in report.mismatches if m.startswith(method + ':')]
    return '; MISMATCH with the core: ' + '; '.join(mine) if mine else ', core agrees'


def run_scenes_core(scenes: Sequence[Scene], base: PlannerConfig) -> List[SceneReport]:
    """
    Plan every scene with both methods in this process (``--no-ros``).

    Parameters
    ----------
    scenes : sequence of Scene
        Scenes in order.
    base : PlannerConfig
        Configuration (the node's parameter file); each scene's world bounds replace its own.

    Returns
    -------
    list of SceneReport
        Core numbers in both ``outcomes`` and ``core``.

    """
    reports = []
    for scene in scenes:
        config = scene_config(scene, base)
        report = SceneReport(scene=scene, config=config)
        for method in DEMO_METHODS:
            result = plan(start=scene.start, goal=scene.goal, obstacles=scene.obstacles,
                          config=config, method=method)
            report.core[method] = result
            report.outcomes[method] = MethodOutcome.from_result(result)
            _say(f'{scene.name}: {method} -> {result.status} '
                 f'({result.planning_time * 1e3:.2f} ms, core)')
        reports.append(report)
    return reports


def _cell(value: float, digits: int = 2, suffix: str = '') -> str:
    return '-' if not math.isfinite(value) else f'{value:.{digits}f}{suffix}'


def format_table(reports: Sequence[SceneReport], source: str) -> str:
    """
    Return the results table, one line per scene.

    Parameters
    ----------
    reports : sequence of SceneReport
        The scenes planned.
    source : str
        Where the numbers come from (``'ROS'`` or ``'core'``), stated under the table.

    Returns
    -------
    str
        A fixed-width text table.

    """
    header: Tuple[str, ...] = (
        'scene', 'classic APF', 'improved', 'escapes', 'raw [m]', 'shortened [m]',
        'short/raw', 'classic ms', 'improved ms')
    if source == 'ROS':
        header += ('ROS = core',)
    rows = []
    for report in reports:
        classic = report.outcomes['classic']
        improved = report.outcomes['improved']
        ratio = (100.0 * improved.optimized_length / improved.raw_length
                 if improved.success and improved.raw_length > 0 else float('nan'))
        nan = float('nan')
        row: Tuple[str, ...] = (
            report.scene.name, classic.status, improved.status, str(improved.escapes),
            _cell(improved.raw_length if improved.success else nan),
            _cell(improved.optimized_length if improved.success else nan),
            _cell(ratio, 1, ' %'), _cell(classic.planning_ms), _cell(improved.planning_ms))
        if source == 'ROS':
            row += ('yes' if not report.mismatches else 'MISMATCH',)
        rows.append(row)
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    lines = ['  '.join(h.ljust(w) for h, w in zip(header, widths)).rstrip(),
             '  '.join('-' * w for w in widths)]
    lines += ['  '.join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.append(f'numbers from {source}; planning ms includes shortening; lengths of the '
                 'improved method; "-" where a plan failed.')
    for report in reports:
        for mismatch in report.mismatches:
            lines.append(f'MISMATCH {report.scene.name}: {mismatch}')
    return '\n'.join(lines)


def write_pictures(reports: Sequence[SceneReport], out_dir: Path, source: str) -> Path:
    """
    Write one PNG per scene and ``summary.png`` into ``out_dir``.

    Parameters
    ----------
    reports : sequence of SceneReport
        The scenes planned; ``picture`` is filled in.
    out_dir : Path
        Output folder (created).
    source : str
        ``'ROS'`` or ``'core'``, for the footnotes.

    Returns
    -------
    Path
        The summary chart.

    """
    from apf_dwa_planner.plotting import plot_scene
    from apf_dwa_planner.plotting import plot_summary
    from apf_dwa_planner.plotting import SummaryRow

    rows = []
    for report in reports:
        if source == 'ROS':
            note = ('Paths and escape markers drawn from the in-process core with the '
                    "node's parameters; " + ('they match the ROS outputs.'
                                             if not report.mismatches else
                                             'MISMATCH with ROS: '
                                             + '; '.join(report.mismatches)))
        else:
            note = 'Planned in-process with the core (--no-ros).'
        report.picture = plot_scene(
            report.scene, report.core['classic'], report.core['improved'],
            out_dir / f'{report.scene.name}.png',
            safety_margin=report.config.safety_margin, note=note)
        _say(f'picture {report.picture}')
        classic = report.outcomes['classic']
        improved = report.outcomes['improved']
        nan = float('nan')
        rows.append(SummaryRow(
            scene=report.scene.name, classic_status=classic.status,
            classic_time_ms=classic.planning_ms,
            classic_length=classic.raw_length if classic.success else nan,
            improved_status=improved.status, improved_time_ms=improved.planning_ms,
            raw_length=improved.raw_length if improved.success else nan,
            shortened_length=improved.optimized_length if improved.success else nan))
    summary = plot_summary(rows, out_dir / 'summary.png',
                           note=f'Numbers from {source}, one run per scene and method.')
    _say(f'picture {summary}')
    return summary


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='demo', description='Plan the built-in scenes through the ROS 2 planner node, '
        'print a table and write paper-style pictures.')
    parser.add_argument('--out', default=os.path.join('out', 'demo'), metavar='DIR',
                        help='output folder for the PNGs and the node log '
                             '(default: %(default)s)')
    parser.add_argument('--scenes', default=None, metavar='A,B',
                        help=f'comma-separated scene names (default: all: '
                             f'{", ".join(BUILTIN_SCENES)})')
    parser.add_argument('--no-ros', action='store_true',
                        help='plan in-process with the core only (same table and pictures)')
    parser.add_argument('--params-file', default=None, metavar='YAML',
                        help="the planner node's ROS parameter file (default: "
                             'config/planner.yaml of the installed package or the repository)')
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    """
    Run the demo.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 when the demo ran (failed scenes included), 1 when the ROS pipeline broke,
        2 on bad options.

    """
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as stop:
        return int(stop.code or 0)
    try:
        return _run(parser, args)
    except KeyboardInterrupt:
        print('[demo] interrupted', file=sys.stderr, flush=True)
        return 130


def _run(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Do what :func:`main` documents, after the options were parsed."""
    names = list(BUILTIN_SCENES) if not args.scenes else [
        n.strip() for n in args.scenes.split(',') if n.strip()]
    unknown = [n for n in names if n not in BUILTIN_SCENES]
    if unknown or not names:
        parser.print_usage(sys.stderr)
        print(f'demo: error: unknown scene {unknown[0] if unknown else "(none)"!r} '
              f'(built-in: {", ".join(BUILTIN_SCENES)})', file=sys.stderr)
        return 2
    params_file = Path(args.params_file) if args.params_file else find_params_file()
    if params_file is not None and not params_file.is_file():
        parser.print_usage(sys.stderr)
        print(f'demo: error: no parameter file {params_file}', file=sys.stderr)
        return 2
    scenes = [BUILTIN_SCENES[n] for n in names]
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    source = 'core' if args.no_ros else 'ROS'
    _say(f'{len(scenes)} scene(s), methods {" and ".join(DEMO_METHODS)}, numbers from '
         f'{source}, pictures into {out_dir}')
    try:
        if args.no_ros:
            try:
                base = config_from_params_file(params_file)
            except (TypeError, ValueError) as error:
                print(f'demo: error: {params_file}: {error}', file=sys.stderr)
                return 2
            reports = run_scenes_core(scenes, base)
        else:
            reports = run_scenes_ros(scenes, out_dir, params_file)
    except PipelineError as error:
        print(f'[demo] the ROS pipeline broke: {error}', file=sys.stderr, flush=True)
        return 1
    print()
    print(format_table(reports, source), flush=True)
    print()
    write_pictures(reports, out_dir, source)
    _say(f'done in {time.monotonic() - started:.1f} s; the pictures are in '
         f'{out_dir.resolve()}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
