"""
What the planner answered: :class:`Answer`, and the :class:`OutputLog` of received outputs.

The node publishes ``raw_path`` and ``optimized_path`` before each status of a goal (its
answer, a replan, the arrival, a cancel: the triggers of
:data:`~apf_dwa_planner.ros.status.PATH_TRIGGERS`), all with the goal's stamp; the k-th such
status of a stamp therefore goes with the k-th paths of that stamp (topics may deliver in
any order, so an answer is complete once all three are in).
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import time
from typing import Dict, List, Optional, Tuple

from apf_dwa_planner.ros.conversions import path_from_msg
from apf_dwa_planner.ros.conversions import Stamp
from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.status import PATH_TRIGGERS
from apf_dwa_planner.ros.status import status_values
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
TOPICS = ('raw_path', 'optimized_path', 'planning_status')
"""The planner's output topics."""


@dataclass(frozen=True)
class Answer:
    """
    The planner's answer to one request: a ``planning_status`` and its paths.

    Attributes
    ----------
    status : str
        The result code (``SUCCESS``, ``GOAL_OCCUPIED``, ...).
    message : str
        The human-readable reason.
    values : dict of str to str
        Every key/value of the status (``result``, ``raw_length``, ``trigger``, ...).
    raw : ndarray, shape (N, 2)
        ``raw_path`` in m; empty on failure and for the ``plan`` service.
    optimized : ndarray, shape (M, 2)
        ``optimized_path`` (the service's ``response.plan``) in m; empty on failure.
    stamp : tuple of int
        ``(sec, nanosec)`` of the answer's header.
    level : int
        ``DiagnosticStatus.level``: 0 (OK) on success, 2 (ERROR) otherwise.

    """

    status: str
    message: str
    values: Dict[str, str]
    raw: FloatArray = field(compare=False)
    optimized: FloatArray = field(compare=False)
    stamp: Stamp
    level: int = 0

    @property
    def success(self) -> bool:
        """Whether the result is ``SUCCESS``."""
        return self.status == 'SUCCESS'

    @property
    def trigger(self) -> str:
        """Return what the answer is for: goal, replan, service, pose (arrival) or cancel."""
        return self.values.get('trigger', '')


def make_answer(status: DiagnosticArray, raw: FloatArray, optimized: FloatArray) -> Answer:
    """
    Build the :class:`Answer` of a status message and its paths.

    Parameters
    ----------
    status : diagnostic_msgs.msg.DiagnosticArray
        A ``planning_status`` message.
    raw, optimized : ndarray, shape (N, 2)
        Its paths in m.

    Returns
    -------
    Answer
        The answer.

    """
    values = status_values(status)
    message, level = '', 0
    if status.status:
        first = status.status[0]
        message = first.message
        # A byte field: rclpy gives bytes of length one.
        level = first.level[0] if isinstance(first.level, bytes) else int(first.level)
    return Answer(status=values.get('result', ''), message=message, values=values, raw=raw,
                  optimized=optimized, stamp=stamp_key(status.header.stamp), level=level)


class OutputLog:
    """
    Every ``raw_path``, ``optimized_path`` and ``planning_status`` received, by stamp.

    Attributes
    ----------
    statuses, raw_paths, optimized_paths : list
        The messages in arrival order.

    """

    def __init__(self) -> None:
        self.statuses: List[DiagnosticArray] = []
        self.raw_paths: List[PathMsg] = []
        self.optimized_paths: List[PathMsg] = []
        self._lists = {'raw_path': self.raw_paths, 'optimized_path': self.optimized_paths,
                       'planning_status': self.statuses}
        self._by_stamp: Dict[str, Dict[Stamp, list]] = {topic: {} for topic in TOPICS}
        self._arrival: Dict[str, Dict[Stamp, float]] = {topic: {} for topic in TOPICS}
        self._answers: Dict[Tuple[Stamp, int], Answer] = {}

    def keep(self, topic: str, msg: object) -> None:
        """Keep a message of ``topic`` (one of :data:`TOPICS`)."""
        key = stamp_key(msg.header.stamp)  # type: ignore[attr-defined]
        self._lists[topic].append(msg)
        self._by_stamp[topic].setdefault(key, []).append(msg)
        self._arrival[topic].setdefault(key, time.perf_counter())

    def arrival(self, stamp: Stamp, topic: str = 'planning_status') -> Optional[float]:
        """Return :func:`time.perf_counter` at the first message of ``topic`` with ``stamp``."""
        return self._arrival[topic].get(stamp)

    def statuses_for(self, stamp: Stamp,
                     trigger: Optional[str] = None) -> List[DiagnosticArray]:
        """Return the statuses received with this stamp (and ``trigger``), in order."""
        return [s for s in self._by_stamp['planning_status'].get(stamp, [])
                if trigger is None or status_values(s).get('trigger') == trigger]

    def paths_for(self, stamp: Stamp) -> Tuple[List[PathMsg], List[PathMsg]]:
        """Return the raw and the optimized paths received with this stamp, in order."""
        return (list(self._by_stamp['raw_path'].get(stamp, [])),
                list(self._by_stamp['optimized_path'].get(stamp, [])))

    def answer(self, stamp: Stamp) -> Optional[Answer]:
        """
        Return the latest answer of a goal with this stamp (goal, replan, arrival, cancel).

        Parameters
        ----------
        stamp : tuple of int
            ``(sec, nanosec)`` of the goal.

        Returns
        -------
        Answer or None
            ``None`` before the status and both its paths arrived.

        """
        mine = [s for s in self.statuses_for(stamp)
                if status_values(s).get('trigger') in PATH_TRIGGERS]
        index = len(mine) - 1
        if index < 0:
            return None
        if (stamp, index) not in self._answers:
            raws, optimized = self.paths_for(stamp)
            if len(raws) <= index or len(optimized) <= index:
                return None
            self._answers[(stamp, index)] = make_answer(
                mine[index], path_from_msg(raws[index]), path_from_msg(optimized[index]))
        return self._answers[(stamp, index)]
