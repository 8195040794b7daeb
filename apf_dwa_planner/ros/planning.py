"""
The active goal and its answers: plan, replan, keep or replace the path, arrive, cancel.

:class:`GoalPlanning` holds the goal the node last accepted and answers for it: every plan
is one call of :func:`apf_dwa_planner.core.plan` from the newest start
(:class:`~apf_dwa_planner.ros.start_tracker.StartTracker`) with the obstacles and the map in
force; a replan while a pose stream is fresh goes through
:class:`~apf_dwa_planner.ros.replanning.PathKeeper` (keep the trimmed current path or take
the new one); a start too old ends in ``START_UNKNOWN``; arrival and cancel end the goal
with one ``OK`` status and empty paths. Every answer is published by
:class:`~apf_dwa_planner.ros.outputs.Outputs`: both paths with the goal's stamp, then the
status, and the planning markers of each new plan.

Plans run on the :class:`~apf_dwa_planner.ros.plan_worker.PlanWorker` thread. What a plan
reads is taken on the executor when it is asked for (:class:`PlanInputs`: the settings, the
start, the obstacles, the map) and given to the job, so the executor's callbacks never share
state with a running plan. The goal's state (which goal is active, its paths) changes on the
executor; each new goal counts a *generation*. A job publishes its answer under the answer
lock, so that a status published on the executor (a refusal, the arrival, a cancel) is never
interleaved with a plan's, and only when it still answers a goal (:meth:`GoalPlanning.
answers`): a goal's own plan is published even when a newer goal came while it ran (as Nav2's
planner server finishes the plan in progress; the newer goal is planned next), but nothing
is published for a goal that was refused, cancelled or reached meanwhile, nor a replan of a
goal that was replaced.
"""

from __future__ import annotations

from collections import deque
import dataclasses
from dataclasses import dataclass
import threading
from typing import Callable, Deque, List, Optional, Tuple

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core.geometry import path_length
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.ros.conversions import path_to_msg
from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.map_input import MapInput
from apf_dwa_planner.ros.outputs import Outputs
from apf_dwa_planner.ros.parameters import NodeSettings
from apf_dwa_planner.ros.plan_worker import Job
from apf_dwa_planner.ros.plan_worker import PlanWorker
from apf_dwa_planner.ros.replanning import Choice
from apf_dwa_planner.ros.replanning import PathKeeper
from apf_dwa_planner.ros.replanning import way_out
from apf_dwa_planner.ros.start_tracker import default_start_note
from apf_dwa_planner.ros.start_tracker import Start
from apf_dwa_planner.ros.start_tracker import StartTracker
from apf_dwa_planner.ros.start_tracker import STREAMS
from apf_dwa_planner.ros.status import ResultCode
from apf_dwa_planner.ros.status import Trigger
from apf_dwa_planner.ros.timings import AnswerTimes
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Path
import numpy as np
import numpy.typing as npt
from rclpy.task import Future
from std_msgs.msg import Header

FloatArray = npt.NDArray[np.float64]
KeyValues = List[Tuple[str, str]]

TIMINGS_KEPT = 10000
"""How many answers' :class:`~apf_dwa_planner.ros.timings.AnswerTimes` the node keeps."""


@dataclass(frozen=True)
class ActiveGoal:
    """
    The goal the node last accepted, kept for replanning.

    Attributes
    ----------
    xy : tuple of float
        Goal ``(x, y)`` in m.
    stamp : builtin_interfaces.msg.Time
        The stamp of every answer: the goal's ``header.stamp``, or the node's clock when the
        goal came with a zero stamp.
    orientation : geometry_msgs.msg.Quaternion or None
        Unit orientation for the last pose, ``None`` to face along the path.
    note : str
        Remarks about the goal message for the status (empty frame, quaternion).

    """

    xy: Tuple[float, float]
    stamp: Time
    orientation: Optional[Quaternion]
    note: str


@dataclass(frozen=True)
class PlanInputs:
    """
    What a plan reads, taken on the executor when the plan is asked for.

    Attributes
    ----------
    settings : NodeSettings
        The parameters in force.
    start : Start
        The newest start.
    stream_seen : bool
        Whether a pose stream has been seen (replans then choose between paths).
    stale : str or None
        The ``START_UNKNOWN`` message when the newest start is too old, else ``None``.
    obstacles : ndarray, shape (N, 3)
        The circles in force (read-only).
    prepared : PreparedMap or None
        The map in force.
    map_keys : list of (str, str)
        The status's ``map`` and ``map_stamp`` of that map.

    """

    settings: NodeSettings
    start: Start
    stream_seen: bool
    stale: Optional[str]
    obstacles: FloatArray
    prepared: Optional[PreparedMap]
    map_keys: KeyValues

    def tail(self, path: str = 'none', source: Optional[str] = None) -> KeyValues:
        """Return the last keys of a status: the map, where the start came from, the path."""
        return [*self.map_keys,
                ('start_source', str(self.start.source) if source is None else source),
                ('path', path)]


@dataclass(frozen=True)
class GoalJob:
    """The answer of the active goal (trigger ``goal`` or ``replan``), for the worker."""

    owner: 'GoalPlanning'
    generation: int
    goal: ActiveGoal
    trigger: Trigger
    inputs: PlanInputs
    times: AnswerTimes

    def run(self) -> None:
        """Plan and publish the answer (:meth:`GoalPlanning.answer`)."""
        self.owner.answer(self)

    def fail(self, error: BaseException) -> bool:
        """Keep the failure for the executor (the node raises it in a callback)."""
        return False

    def superseding(self, pending: Optional[Job]) -> 'GoalJob':
        """Keep the ``goal`` trigger of the waiting answer of the same goal, if any."""
        if (isinstance(pending, GoalJob) and pending.generation == self.generation
                and pending.trigger == 'goal'):
            return dataclasses.replace(self, trigger='goal', times=pending.times)
        return self


@dataclass(frozen=True)
class CallJob:
    """One call of the ``plan`` service, for the worker; ``future`` gets the path."""

    owner: 'GoalPlanning'
    start: Tuple[float, float]
    source: str
    goal: Tuple[float, float]
    orientation: Optional[Quaternion]
    header: Header
    note: str
    inputs: PlanInputs
    future: Future
    times: AnswerTimes

    def run(self) -> None:
        """Plan, publish the status and hand the path over (:meth:`GoalPlanning.serve`)."""
        self.owner.serve(self)

    def fail(self, error: BaseException) -> bool:
        """Raise the failure in the service's callback, which awaits the future."""
        self.future.set_exception(error)
        return True

    def superseding(self, pending: Optional[Job]) -> 'CallJob':
        """Return this call: calls are queued, never replaced."""
        return self


class GoalPlanning:
    """
    The active goal of a node and the answers for it.

    Parameters
    ----------
    settings : callable
        Returns the :class:`~apf_dwa_planner.ros.parameters.NodeSettings` in force.
    starts : StartTracker
        Where the start comes from.
    maps : MapInput
        The map in use.
    obstacles : callable
        Returns the circles in force, shape (N, 3).
    out : Outputs
        The publishers.
    node_name : str
        The node's full name, for the messages that say what to send.
    now_ns : callable
        The node's clock, in ns.
    wake : callable
        Wakes the node's executor (a guard condition's ``trigger``), from the worker.

    """

    def __init__(self, settings: Callable[[], NodeSettings], starts: StartTracker,
                 maps: MapInput, obstacles: Callable[[], FloatArray], out: Outputs,
                 node_name: str, now_ns: Callable[[], int], wake: Callable[[], None]) -> None:
        self._settings = settings
        self._starts = starts
        self._maps = maps
        self._obstacles = obstacles
        self._out = out
        self._name = node_name
        self._now_ns = now_ns
        self.goal: Optional[ActiveGoal] = None
        """The active goal, ``None`` before one and after a refusal, arrival or cancel."""
        self.paths = PathKeeper()
        self._stale_told = False
        self._lock = threading.RLock()
        self._generation = 0
        self._ended = 0             # the generation of the last goal refused, reached, cancelled
        self._closed = False
        self.timings: Deque[AnswerTimes] = deque(maxlen=TIMINGS_KEPT)
        """The marks of the newest answers, oldest first."""
        self.worker = PlanWorker(wake)

    # -- on the executor ---------------------------------------------------------------------

    def inputs(self) -> PlanInputs:
        """Take what a plan reads now (on the executor)."""
        settings = self._settings()
        return PlanInputs(settings, self._starts.start, self._starts.stream_seen,
                          self._starts.stale_message(self._now_ns(), settings.pose_timeout,
                                                     self._name),
                          self._obstacles(), self._maps.prepared, self._maps.status_keys())

    def accept(self, goal: ActiveGoal, times: Optional[AnswerTimes] = None) -> None:
        """Make ``goal`` the active goal and answer it (trigger ``goal``)."""
        with self._lock:
            self._generation += 1
            self.goal = goal
            self.paths.clear()
        self._post('goal', times)

    def drop(self) -> None:
        """Forget the active goal (refused, reached or cancelled): its answers are void."""
        with self._lock:
            self._generation += 1
            self._ended = self._generation
            self.goal = None
            self.paths.clear()

    def answers(self, job: 'GoalJob') -> bool:
        """Whether ``job`` still answers a goal (call with the answer lock held)."""
        return not self._closed and job.generation > self._ended and (
            job.generation == self._generation or job.trigger == 'goal')

    def replan_if_active(self) -> None:
        """Replan to the active goal after an obstacle or map change, if enabled."""
        if self.goal is not None and self._settings().replan_on_obstacle_change:
            self._post('replan')

    def on_period(self) -> None:
        """Replan from the newest pose while a pose stream is fresh; say once when it stops."""
        if self.goal is None or not self._starts.stream_seen:
            return
        if self._starts.fresh(self._now_ns(), self._settings().pose_timeout):
            self._stale_told = False
            self._post('replan')
        elif not self._stale_told:
            self._stale_told = True
            self._post('replan')

    def refresh(self) -> None:
        """Give the waiting jobs the inputs in force (after a parameter set was applied)."""
        inputs = self.inputs()

        def renew(job: Job) -> Job:
            if isinstance(job, GoalJob):
                return dataclasses.replace(job, inputs=inputs)
            if isinstance(job, CallJob):
                return dataclasses.replace(job, inputs=dataclasses.replace(
                    inputs, start=job.inputs.start, stale=job.inputs.stale))
            return job
        self.worker.refresh(renew)

    def stale(self, header: Header, goal: Tuple[float, float], inputs: PlanInputs) -> bool:
        """Publish a service call's ``START_UNKNOWN`` when the start is too old; say if so."""
        if inputs.stale is None:
            return False
        with self._lock:
            self._out.event(header, 'START_UNKNOWN', inputs.stale, inputs.settings.method,
                            'service', inputs.start.xy, goal,
                            [('obstacles', str(len(inputs.obstacles))), *inputs.tail()])
        return True

    def call(self, start: Tuple[float, float], source: str, goal: Tuple[float, float],
             orientation: Optional[Quaternion], header: Header, note: str,
             inputs: PlanInputs, times: AnswerTimes) -> Future:
        """Queue a ``plan`` service call; the future gets the optimized path (a ``Path``)."""
        future = Future()
        self.worker.post_call(CallJob(self, start, source, goal, orientation, header, note,
                                      inputs, future, times))
        return future

    def finish(self, code: ResultCode, trigger: Trigger, message: str) -> None:
        """End the active goal (arrival, cancel): empty paths, one ``OK`` status."""
        goal = self.goal
        assert goal is not None
        settings = self._settings()
        header = Header(stamp=goal.stamp, frame_id=settings.frame_id)
        with self._lock:
            self.drop()
            self._out.empty_paths(header)
            self._clear_markers(header, settings)
            self._out.event(header, code, message, settings.method, trigger,
                            self._starts.start.xy, goal.xy, self.inputs().tail())

    def close(self) -> None:
        """Publish nothing more; stop the worker (waiting a while for a plan in progress)."""
        with self._lock:
            self._closed = True
        self.worker.close()

    def _post(self, trigger: Trigger, times: Optional[AnswerTimes] = None) -> None:
        """Post the answer of the active goal to the worker."""
        goal = self.goal
        assert goal is not None
        self.worker.post_goal(GoalJob(self, self._generation, goal, trigger, self.inputs(),
                                      times or AnswerTimes.start(trigger)))

    # -- on the worker -----------------------------------------------------------------------

    def run_plan(self, start: Tuple[float, float], goal: Tuple[float, float],
                 inputs: PlanInputs) -> PlanResult:
        """One call of the core with the settings, obstacles and map of ``inputs``."""
        settings = inputs.settings
        return plan(start=start, goal=goal, obstacles=inputs.obstacles,
                    config=settings.config, method=settings.method, grid=inputs.prepared)

    def start_note(self, result: PlanResult, start: Start) -> str:
        """Say what to send when the start was refused and is the never-set default."""
        if result.status is PlanStatus.START_OCCUPIED or (
                result.status is PlanStatus.OUT_OF_BOUNDS and result.message.startswith('start')):
            return default_start_note(start, self._name)
        return ''

    def answer(self, job: GoalJob) -> None:
        """Plan a goal job and publish its paths and status, if its goal is still current."""
        inputs, goal, times = job.inputs, job.goal, job.times
        settings = inputs.settings
        header = Header(stamp=goal.stamp, frame_id=settings.frame_id)
        times.stamp = stamp_key(goal.stamp)
        times.mark('began')
        start, margin = inputs.start, settings.config.safety_margin
        result, planned_from, out_note = None, start.xy, ''
        if inputs.stale is None:
            result = self.run_plan(start.xy, goal.xy, inputs)
            if result.status is PlanStatus.START_OCCUPIED and start.source in STREAMS \
                    and margin:
                found = way_out(start.xy, margin,
                                lambda p: self.run_plan(p, goal.xy, inputs))
                if found is not None:
                    out_note = (f'the robot is too near an obstacle ({result.message}): '
                                f'planned from ({found[0][0]:.3f}, {found[0][1]:.3f}), the '
                                f'nearest point round it found with the clearance')
                    planned_from, result = found
            times.mark('planned')
        with self._lock:
            if not self.answers(job):
                return                               # its goal ended, or was replaced
            if result is None:
                self._publish_stale(header, job)
            else:
                self._publish(job, result, header, planned_from, out_note)
            self.timings.append(times)

    def _publish_stale(self, header: Header, job: GoalJob) -> None:
        """Publish a goal's ``START_UNKNOWN``: empty paths, no markers, the status."""
        inputs, goal = job.inputs, job.goal
        assert inputs.stale is not None
        if job.generation == self._generation:
            self.paths.clear()
        self._out.empty_paths(header)
        self._clear_markers(header, inputs.settings)
        self._out.event(header, 'START_UNKNOWN', inputs.stale, inputs.settings.method,
                        job.trigger, inputs.start.xy, goal.xy,
                        [('obstacles', str(len(inputs.obstacles))), *inputs.tail()])

    def _publish(self, job: GoalJob, result: PlanResult, header: Header,
                 planned_from: Tuple[float, float], out_note: str) -> None:
        """Choose between the new and the current paths; publish them and the status."""
        inputs, goal, times, trigger = job.inputs, job.goal, job.times, job.trigger
        settings = inputs.settings
        # The paths kept for the hysteresis are the active goal's: an answer of a goal that
        # a newer one replaced while it was planned is published, and leaves them alone.
        paths = self.paths if job.generation == self._generation else PathKeeper()
        choice = Choice(result.raw_path, result.optimized_path, False, '')
        if result.success and trigger == 'replan' and inputs.stream_seen:
            choice = paths.choose(result, inputs.start.xy, settings.replan_hysteresis,
                                  inputs.obstacles, inputs.prepared,
                                  settings.config.safety_margin)
        if result.success:
            self._out.paths(choice.raw, choice.optimized, header, goal.orientation, times)
            paths.keep(choice.raw, choice.optimized)
        else:
            self._out.empty_paths(header, times)
            paths.clear()
        markers = result if not choice.kept and settings.planning_markers else None
        notes = [goal.note, out_note, choice.note, self.start_note(result, inputs.start)]
        if choice.kept:       # the status gives the lengths of the paths published
            result = dataclasses.replace(
                result, raw_path=choice.raw, optimized_path=choice.optimized,
                raw_length=path_length(choice.raw),
                optimized_length=path_length(choice.optimized),
                message=f'new plan: {result.message}')
        path = ('kept' if choice.kept else 'new') if result.success else 'none'
        self.report(result, header, planned_from, goal.xy, notes, trigger, inputs,
                    inputs.tail(path), times)
        if markers is not None:         # after the status: they are for RViz, not the answer
            self._out.plan_markers(markers, header)

    def serve(self, job: CallJob) -> None:
        """Plan a service call, publish its status and hand the path to its future."""
        times, inputs = job.times, job.inputs
        times.stamp = stamp_key(job.header.stamp)
        times.mark('began')
        result = self.run_plan(job.start, job.goal, inputs)
        times.mark('planned')
        response = (path_to_msg(result.optimized_path, job.header, job.orientation)
                    if result.success else Path(header=job.header))
        times.mark('built')
        notes = [job.note, self.start_note(result, inputs.start)
                 if job.source != 'service' else '']
        with self._lock:
            if not self._closed:
                self.report(result, job.header, job.start, job.goal, notes, 'service',
                            inputs, inputs.tail('new' if result.success else 'none',
                                                job.source), times)
                self.timings.append(times)
        job.future.set_result(response)

    def report(self, result: PlanResult, header: Header, start: Tuple[float, float],
               goal: Tuple[float, float], notes: List[str], trigger: Trigger,
               inputs: PlanInputs, tail: KeyValues,
               times: Optional[AnswerTimes] = None) -> None:
        """Publish the status of a core result and log one line."""
        map_keys, extra = tail[:2], tail[2:]
        self._out.result(result, header, '; '.join(n for n in notes if n), trigger, start,
                         goal, len(inputs.obstacles), map_keys, extra, times)

    def _clear_markers(self, header: Header, settings: NodeSettings) -> None:
        """Remove the planning markers (when they are published at all)."""
        if settings.planning_markers:
            self._out.clear_markers(header)
