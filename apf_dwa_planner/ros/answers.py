"""
What the planner answered: :class:`Answer`, and the :class:`OutputLog` of received outputs.

The node publishes ``raw_path`` and ``optimized_path`` before each status of a goal (its
answer, a replan, the arrival, a cancel: the triggers of
:data:`~apf_dwa_planner.ros.status.PATH_TRIGGERS`), all with the goal's stamp; the k-th such
status of a stamp therefore goes with the k-th paths of that stamp (topics may deliver in
any order, so an answer is complete once all three are in).

Paths are received as serialized bytes and read with numpy
(:func:`~apf_dwa_planner.ros.wire.path_points`): rclpy would build a Python object per pose,
about 28 us each, before the callback could even see the path. The message objects are built
only when asked for (:class:`PathLog`).
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import time
from typing import Dict, Iterator, List, Optional, overload, Sequence, Tuple, Union

from apf_dwa_planner.ros.conversions import Stamp
from apf_dwa_planner.ros.conversions import stamp_key
from apf_dwa_planner.ros.status import PATH_TRIGGERS
from apf_dwa_planner.ros.status import status_values
from apf_dwa_planner.ros.wire import path_points
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Path as PathMsg
import numpy as np
import numpy.typing as npt
from rclpy.serialization import deserialize_message
from rclpy.serialization import serialize_message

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


class ReceivedPath:
    """
    One path as received: its bytes, stamp and points; the message object on demand.

    Parameters
    ----------
    data : bytes
        The serialized ``nav_msgs/Path``.

    """

    __slots__ = ('data', 'stamp', 'points', '_msg')

    def __init__(self, data: bytes) -> None:
        self.data = data
        stamp, _, points = path_points(data)
        self.stamp: Stamp = stamp
        self.points: FloatArray = points
        self._msg: Optional[PathMsg] = None

    def message(self) -> PathMsg:
        """Return the ``nav_msgs/Path`` (deserialized once, on the first call)."""
        if self._msg is None:
            self._msg = deserialize_message(self.data, PathMsg)
        return self._msg


class PathLog(Sequence[PathMsg]):
    """
    The paths of one topic in arrival order: a sequence of ``nav_msgs/Path``.

    Items are :class:`ReceivedPath` inside; indexing and iterating give the messages.
    """

    def __init__(self) -> None:
        self.received: List[ReceivedPath] = []
        """The paths as received (bytes, stamp, points)."""

    def append(self, path: ReceivedPath) -> None:
        """Add a path received."""
        self.received.append(path)

    def __len__(self) -> int:
        """Return how many paths arrived."""
        return len(self.received)

    @overload
    def __getitem__(self, index: int) -> PathMsg: ...

    @overload
    def __getitem__(self, index: slice) -> List[PathMsg]: ...

    def __getitem__(self, index: Union[int, slice]) -> Union[PathMsg, List[PathMsg]]:
        """Return the message (or messages) at ``index``."""
        if isinstance(index, slice):
            return [path.message() for path in self.received[index]]
        return self.received[index].message()

    def __iter__(self) -> Iterator[PathMsg]:
        """Iterate over the messages."""
        return (path.message() for path in self.received)

    def __add__(self, other: Sequence[PathMsg]) -> List[PathMsg]:
        """Return the messages of both, as a list (as adding two lists does)."""
        return [*self, *other]


class OutputLog:
    """
    Every ``raw_path``, ``optimized_path`` and ``planning_status`` received, by stamp.

    Attributes
    ----------
    statuses : list
        The status messages in arrival order.
    raw_paths, optimized_paths : PathLog
        The paths in arrival order (messages when indexed).

    """

    def __init__(self) -> None:
        self.statuses: List[DiagnosticArray] = []
        self.raw_paths = PathLog()
        self.optimized_paths = PathLog()
        self._paths = {'raw_path': self.raw_paths, 'optimized_path': self.optimized_paths}
        self._statuses: Dict[Stamp, List[DiagnosticArray]] = {}
        self._by_stamp: Dict[str, Dict[Stamp, List[ReceivedPath]]] = {
            topic: {} for topic in self._paths}
        self._arrival: Dict[str, Dict[Stamp, float]] = {topic: {} for topic in TOPICS}
        self._received_ns: Dict[str, Dict[Stamp, Tuple[int, int]]] = {
            topic: {} for topic in TOPICS}
        self._answers: Dict[Tuple[Stamp, int], Answer] = {}

    def keep(self, topic: str, msg: object) -> None:
        """
        Keep a message of ``topic`` (one of :data:`TOPICS`).

        Parameters
        ----------
        topic : str
            ``'planning_status'``, ``'raw_path'`` or ``'optimized_path'``.
        msg : object
            A ``DiagnosticArray`` for the status; for a path the serialized
            ``nav_msgs/Path`` (bytes) or, from a caller's own subscription, the message.

        """
        received_ns = time.time_ns()
        if topic in self._paths:
            if not isinstance(msg, bytes):
                msg = serialize_message(msg)
            path = ReceivedPath(msg)
            key = path.stamp
            self._paths[topic].append(path)
            self._by_stamp[topic].setdefault(key, []).append(path)
        else:
            status: DiagnosticArray = msg
            key = stamp_key(status.header.stamp)
            self.statuses.append(status)
            self._statuses.setdefault(key, []).append(status)
        self._arrival[topic].setdefault(key, time.perf_counter())
        self._received_ns[topic].setdefault(key, (received_ns, time.time_ns()))

    def arrival(self, stamp: Stamp, topic: str = 'planning_status') -> Optional[float]:
        """Return :func:`time.perf_counter` once the first such message was kept (read)."""
        return self._arrival[topic].get(stamp)

    def received_ns(self, stamp: Stamp, topic: str = 'planning_status'
                    ) -> Optional[Tuple[int, int]]:
        """Return :func:`time.time_ns` when that message's callback began, and when it was kept."""
        return self._received_ns[topic].get(stamp)

    def statuses_for(self, stamp: Stamp,
                     trigger: Optional[str] = None) -> List[DiagnosticArray]:
        """Return the statuses received with this stamp (and ``trigger``), in order."""
        return [s for s in self._statuses.get(stamp, [])
                if trigger is None or status_values(s).get('trigger') == trigger]

    def paths_for(self, stamp: Stamp) -> Tuple[List[ReceivedPath], List[ReceivedPath]]:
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
                mine[index], raws[index].points, optimized[index].points)
        return self._answers[(stamp, index)]
