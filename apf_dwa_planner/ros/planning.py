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
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, List, Optional, Tuple

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core.geometry import path_length
from apf_dwa_planner.ros.map_input import MapInput
from apf_dwa_planner.ros.outputs import Outputs
from apf_dwa_planner.ros.parameters import NodeSettings
from apf_dwa_planner.ros.replanning import Choice
from apf_dwa_planner.ros.replanning import PathKeeper
from apf_dwa_planner.ros.replanning import way_out
from apf_dwa_planner.ros.start_tracker import default_start_note
from apf_dwa_planner.ros.start_tracker import StartTracker
from apf_dwa_planner.ros.start_tracker import STREAMS
from apf_dwa_planner.ros.status import ResultCode
from apf_dwa_planner.ros.status import Trigger
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion
import numpy as np
import numpy.typing as npt
from std_msgs.msg import Header

FloatArray = npt.NDArray[np.float64]
KeyValues = List[Tuple[str, str]]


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

    """

    def __init__(self, settings: Callable[[], NodeSettings], starts: StartTracker,
                 maps: MapInput, obstacles: Callable[[], FloatArray], out: Outputs,
                 node_name: str, now_ns: Callable[[], int]) -> None:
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

    def run_plan(self, start: Tuple[float, float], goal: Tuple[float, float]) -> PlanResult:
        """One call of the core with the settings, obstacles and map in force."""
        settings = self._settings()
        return plan(start=start, goal=goal, obstacles=self._obstacles(),
                    config=settings.config, method=settings.method,
                    grid=self._maps.prepared)

    def accept(self, goal: ActiveGoal) -> None:
        """Make ``goal`` the active goal and answer it (trigger ``goal``)."""
        self.goal = goal
        self.paths.clear()
        self.plan_active('goal')

    def drop(self) -> None:
        """Forget the active goal (a refused goal replaced it)."""
        self.goal = None
        self.paths.clear()

    def replan_if_active(self) -> None:
        """Replan to the active goal after an obstacle or map change, if enabled."""
        if self.goal is not None and self._settings().replan_on_obstacle_change:
            self.plan_active('replan')

    def on_period(self) -> None:
        """Replan from the newest pose while a pose stream is fresh; say once when it stops."""
        if self.goal is None or not self._starts.stream_seen:
            return
        if self._starts.fresh(self._now_ns(), self._settings().pose_timeout):
            self._stale_told = False
            self.plan_active('replan')
        elif not self._stale_told:
            self._stale_told = True
            self.plan_active('replan')

    def stale(self, header: Header, goal: Tuple[float, float], trigger: Trigger) -> bool:
        """Publish ``START_UNKNOWN`` when the newest start is too old; return whether it is."""
        settings = self._settings()
        message = self._starts.stale_message(self._now_ns(), settings.pose_timeout,
                                             self._name)
        if message is None:
            return False
        if trigger != 'service':
            self._out.empty_paths(header)
            self.clear_markers(header)
        self._out.event(header, 'START_UNKNOWN', message, settings.method, trigger,
                        self._starts.start.xy, goal,
                        [('obstacles', str(len(self._obstacles()))), *self.tail()])
        return True

    def tail(self, path: str = 'none', source: Optional[str] = None) -> KeyValues:
        """Return the last keys of a status: the map, where the start came from, the path."""
        return [*self._maps.status_keys(),
                ('start_source', str(self._starts.start.source) if source is None else source),
                ('path', path)]

    def start_note(self, result: PlanResult) -> str:
        """Say what to send when the start was refused and is the never-set default."""
        if result.status is PlanStatus.START_OCCUPIED or (
                result.status is PlanStatus.OUT_OF_BOUNDS and result.message.startswith('start')):
            return default_start_note(self._starts.start, self._name)
        return ''

    def plan_active(self, trigger: Trigger) -> None:
        """Plan to the active goal from the newest start; publish both paths and the status."""
        goal = self.goal
        assert goal is not None
        settings = self._settings()
        header = Header(stamp=goal.stamp, frame_id=settings.frame_id)
        if self.stale(header, goal.xy, trigger):
            self.paths.clear()
            return
        start = self._starts.start
        result = self.run_plan(start.xy, goal.xy)
        planned_from, out_note = start.xy, ''
        margin = settings.config.safety_margin
        if result.status is PlanStatus.START_OCCUPIED and start.source in STREAMS and margin:
            found = way_out(start.xy, margin, lambda p: self.run_plan(p, goal.xy))
            if found is not None:
                out_note = (f'the robot is too near an obstacle ({result.message}): planned '
                            f'from ({found[0][0]:.3f}, {found[0][1]:.3f}), the nearest point '
                            f'round it found with the clearance')
                planned_from, result = found
        choice = Choice(result.raw_path, result.optimized_path, False, '')
        if result.success and trigger == 'replan' and self._starts.stream_seen:
            choice = self.paths.choose(result, start.xy, settings.replan_hysteresis,
                                       self._obstacles(), self._maps.prepared,
                                       settings.config.safety_margin)
        if result.success:
            self._out.paths(choice.raw, choice.optimized, header, goal.orientation)
            self.paths.keep(choice.raw, choice.optimized)
        else:
            self._out.empty_paths(header)
            self.paths.clear()
        if not choice.kept and settings.planning_markers:
            self._out.plan_markers(result, header)
        notes = [goal.note, out_note, choice.note, self.start_note(result)]
        if choice.kept:       # the status gives the lengths of the paths published
            result = dataclasses.replace(
                result, raw_path=choice.raw, optimized_path=choice.optimized,
                raw_length=path_length(choice.raw),
                optimized_length=path_length(choice.optimized),
                message=f'new plan: {result.message}')
        path = ('kept' if choice.kept else 'new') if result.success else 'none'
        self.report(result, header, planned_from, goal.xy, notes, trigger, self.tail(path))

    def finish(self, code: ResultCode, trigger: Trigger, message: str) -> None:
        """End the active goal (arrival, cancel): empty paths, one ``OK`` status."""
        goal = self.goal
        assert goal is not None
        self.drop()
        header = Header(stamp=goal.stamp, frame_id=self._settings().frame_id)
        self._out.empty_paths(header)
        self.clear_markers(header)
        self._out.event(header, code, message, self._settings().method, trigger,
                        self._starts.start.xy, goal.xy, self.tail())

    def clear_markers(self, header: Header) -> None:
        """Remove the planning markers (when they are published at all)."""
        if self._settings().planning_markers:
            self._out.clear_markers(header)

    def report(self, result: PlanResult, header: Header, start: Tuple[float, float],
               goal: Tuple[float, float], notes: List[str], trigger: Trigger,
               tail: KeyValues) -> None:
        """Publish the status of a core result and log one line."""
        map_keys, extra = tail[:2], tail[2:]
        self._out.result(result, header, '; '.join(n for n in notes if n), trigger, start,
                         goal, len(self._obstacles()), map_keys, extra)
