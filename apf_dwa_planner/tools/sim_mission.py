"""
Test tooling: one mission of the simulated robot in a world it has never seen.

:class:`MissionRun` puts the simulated robot (:mod:`~apf_dwa_planner.tools.sim_robot`) and
mapper (:mod:`~apf_dwa_planner.tools.sim_mapper`) on a client's executor, waits until the
planner plans from the robot's pose on the first revealed map, sends the goal, and spins
until the mission ends (:meth:`MissionRun.run`): the planner's answer ``ARRIVED``; or a
failure that stays while the robot stands still for ``settle`` s (the goal is then
cancelled); or the time runs out (``TIMEOUT``, cancelled too). The planner may be in the same
executor (the tests) or another process (the demo, the benchmark); it should run with
``unknown_is_obstacle: false``, the setting for exploration.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import time
from typing import List, Tuple

from apf_dwa_planner.ros.client import PlannerClient
from apf_dwa_planner.ros.client import SimLink
from apf_dwa_planner.tools.sim_mapper import Reveal
from apf_dwa_planner.tools.sim_mapper import SENSOR_RANGE
from apf_dwa_planner.tools.sim_mapper import SimMapper
from apf_dwa_planner.tools.sim_robot import SimRobot
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
Int8Array = npt.NDArray[np.int8]

SPIN = 0.05
"""Longest slice in s of the waits (the executor runs the simulation's timers meanwhile)."""


@dataclass(frozen=True)
class World:
    """
    A hidden world and a mission in it.

    Attributes
    ----------
    name : str
        For reports.
    truth : ndarray of int8, shape (rows, cols)
        The ground-truth OccupancyGrid values, row 0 at the origin.
    resolution : float
        Cell side in m.
    origin : tuple of float
        ``(x, y, yaw)`` of the map.
    start, goal : tuple of float
        Where the robot starts and where it is sent, in m.

    """

    name: str
    truth: Int8Array = field(repr=False)
    resolution: float
    origin: Tuple[float, float, float]
    start: Tuple[float, float]
    goal: Tuple[float, float]


@dataclass
class MissionResult:
    """
    How a mission ended.

    Attributes
    ----------
    outcome : str
        ``ARRIVED``, the planner's failure code (``NO_VALID_PATH``, ...) that stayed, or
        ``TIMEOUT`` (the mission's time ran out).
    message : str
        The planner's last message.
    trajectory : ndarray, shape (K, 2)
        Where the robot drove, in m.
    paths : list of ndarray
        Every path the robot took, in order.
    known : ndarray of int8
        The map revealed at the end (the truth's extent), and ``origin`` its origin.
    seconds : float
        Wall time from the goal to the end.
    replans : int
        ``replan`` answers for the goal; ``kept`` of them republished the current path.
    maps : int
        Maps published during the mission.
    frames : list of tuple
        With ``record``: at every map published, ``(k, n, known)``: the first ``k`` points
        of ``trajectory`` were driven and the first ``n`` of ``paths`` taken, and ``known``
        was the map.

    """

    outcome: str
    message: str
    trajectory: FloatArray
    paths: List[FloatArray]
    known: Int8Array
    origin: Tuple[float, float, float]
    seconds: float
    replans: int
    kept: int
    maps: int
    frames: List[Tuple[int, int, Int8Array]] = field(default_factory=list)

    @property
    def driven(self) -> float:
        """Return the length in m of the trajectory."""
        t = self.trajectory
        return float(np.sum(np.hypot(*np.diff(t, axis=0).T))) if len(t) > 1 else 0.0


class MissionRun:
    """
    The simulated robot and mapper of one world, on a client's executor.

    Parameters
    ----------
    client : PlannerClient
        The client (its executor is spun by the waits).
    world : World
        The hidden world and the mission.
    speed : float
        The robot's speed in m per s of simulated time.
    sensor_range : float
        The mapper's range in m.
    rate : float
        The robot's ticks per s (poses at 20 Hz by default).
    map_period : float
        Seconds between two published maps.
    grow : bool
        Publish only the box round what was seen (a growing map).
    known : bool
        The whole truth is known from the start (a static, fully known map).
    record : bool
        Keep a frame at every map published (:attr:`MissionResult.frames`).

    """

    def __init__(self, client: PlannerClient, world: World, speed: float = 1.0,
                 sensor_range: float = SENSOR_RANGE, rate: float = 20.0,
                 map_period: float = 1.0, grow: bool = False, known: bool = False,
                 record: bool = False) -> None:
        self.client = client
        self.world = world
        self.link = SimLink(client.node, client.frame_id)
        self.robot = SimRobot(self.link, world.start, speed, rate)
        self.reveal = Reveal(world.truth, world.resolution, world.origin, sensor_range)
        if known:
            self.reveal.known[:] = self.reveal.truth
        self.mapper = SimMapper(client, self.link, self.reveal, lambda: self.robot.position,
                                map_period, map_period / 5.0, grow)
        self.frames: List[Tuple[int, int, Int8Array]] = []
        if record:
            self.mapper.on_publish = self._record

    def _record(self) -> None:
        """Keep a frame: how far the robot drove, the paths it took, the map."""
        follower = self.robot.follower
        self.frames.append((len(follower.trajectory), len(follower.taken),
                            self.reveal.known.copy()))

    def close(self) -> None:
        """Stop the robot and the mapper."""
        self.link.close()

    def _pause(self, seconds: float) -> None:
        """Spin the executor for ``seconds`` s."""
        end = time.monotonic() + seconds
        self.client.spin_until(lambda: time.monotonic() >= end, seconds + 1.0, 'a pause')

    def _wait_ready(self, timeout: float) -> None:
        """Wait until the planner plans from the robot's pose on the first map."""
        deadline = time.monotonic() + timeout
        uses = PlannerClient.uses_map(self.mapper.stamps[0])
        while True:
            answer = self.client.plan(None, self.world.start,
                                      max(deadline - time.monotonic(), 1.0))
            if uses(answer) and answer.values.get('start_source') in ('pose', 'odom'):
                return
            if time.monotonic() > deadline:
                raise TimeoutError(f"the planner did not take the robot's pose and map in "
                                   f'{timeout:g} s (last answer: {answer.values})')
            self._pause(SPIN)

    def run(self, timeout: float, settle: float = 3.0, ready: float = 20.0
            ) -> MissionResult:
        """
        Drive the mission to its end.

        Parameters
        ----------
        timeout : float
            Longest time in s from the goal to the end.
        settle : float
            How long in s a failure must stay, the robot standing, to end the mission.
        ready : float
            Longest wait in s for the planner to take the first pose and map.

        Returns
        -------
        MissionResult

        """
        client = self.client
        self.robot.start()
        self.mapper.start()
        self._wait_ready(ready)
        began = time.monotonic()
        stamp = client.send_goal(*self.world.goal)
        failing: List[float] = []        # since when a failure stands, the robot still

        def ended() -> bool:
            answer = client.answer(stamp)
            if answer is None or answer.status in ('SUCCESS', 'ARRIVED', 'CANCELED') \
                    or self.robot.follower.moving:
                failing.clear()
                return answer is not None and answer.status in ('ARRIVED', 'CANCELED')
            if not failing:
                failing.append(time.monotonic())
            return time.monotonic() - failing[0] >= settle

        try:
            client.spin_until(ended, timeout, 'the end of the mission')
            last = client.answer(stamp)
            outcome = last.status if last is not None else 'TIMEOUT'
            message = last.message if last is not None else ''
        except TimeoutError:
            last = client.answer(stamp)
            outcome, message = 'TIMEOUT', last.message if last is not None else ''
        seconds = time.monotonic() - began
        if outcome != 'ARRIVED':
            client.cancel()
        replans = client.statuses_for(stamp, 'replan')
        kept = sum(1 for s in replans
                   if any(kv.key == 'path' and kv.value == 'kept' for kv in s.status[0].values))
        return MissionResult(
            outcome=outcome, message=message,
            trajectory=np.asarray(self.robot.follower.trajectory, dtype=np.float64),
            paths=list(self.robot.follower.taken), known=self.reveal.known.copy(),
            origin=self.reveal.origin, seconds=seconds, replans=len(replans), kept=kept,
            maps=len(self.mapper.stamps), frames=list(self.frames))
