"""
What the planner answered: :class:`Answer`, and the :class:`OutputLog` of received outputs.

The node publishes ``raw_path`` and ``optimized_path`` before each status of a goal (its
answer, a replan, the arrival, a cancel: the triggers of
:data:`~apf_dwa_planner.ros.status.PATH_TRIGGERS`), all with the goal's stamp; the k-th such
status of a stamp therefore goes with the k-th paths of that stamp (topics may deliver in
any order, so an answer is complete once all three are in).

Paths and statuses are received as serialized bytes and read with numpy and struct
(:func:`~apf_dwa_planner.ros.wire.path_points`, :func:`~apf_dwa_planner.ros.wire.status_fields`):
rclpy would build a Python object per pose (about 28 us each) and per key before the callback
could even see the message. The message objects are built only when asked for
(:class:`MessageLog`).
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import time
from typing import (Any, cast, Dict, Iterator, List, Optional, overload, Sequence, Tuple,
                    TypeVar, Union)

from apf_dwa_planner.ros.conversions import Stamp
from apf_dwa_planner.ros.status import PATH_TRIGGERS
from apf_dwa_planner.ros.wire import path_points
from apf_dwa_planner.ros.wire import status_fields
from apf_dwa_planner.ros.wire import status_fields_of
from apf_dwa_planner.ros.wire import StatusFields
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


def make_answer(status: Union[DiagnosticArray, StatusFields], raw: FloatArray,
                optimized: FloatArray) -> Answer:
    """
    Build the :class:`Answer` of a status and its paths.

    Parameters
    ----------
    status : diagnostic_msgs.msg.DiagnosticArray or StatusFields
        A ``planning_status`` message, or its fields as read from its bytes.
    raw, optimized : ndarray, shape (N, 2)
        Its paths in m.

    Returns
    -------
    Answer
        The answer.

    """
    fields = status if isinstance(status, StatusFields) else status_fields_of(status)
    values = dict(fields.values)
    return Answer(status=values.get('result', ''), message=fields.message, values=values,
                  raw=raw, optimized=optimized, stamp=fields.stamp, level=fields.level)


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


class ReceivedStatus:
    """
    One status as received: its fields (read from its bytes); the message object on demand.

    Parameters
    ----------
    data : bytes or diagnostic_msgs.msg.DiagnosticArray
        The serialized ``planning_status``, or the message (a caller's own subscription).

    """

    __slots__ = ('data', 'fields', 'values', '_msg')

    def __init__(self, data: Union[bytes, DiagnosticArray]) -> None:
        self._msg: Optional[DiagnosticArray] = None
        if isinstance(data, bytes):
            self.data = data
            self.fields: StatusFields = status_fields(data)
        else:
            self._msg, self.data = data, b''
            self.fields = status_fields_of(data)
        self.values: Dict[str, str] = dict(self.fields.values)

    @property
    def stamp(self) -> Stamp:
        """Return the status's ``header.stamp`` as ``(sec, nanosec)``."""
        return self.fields.stamp

    def message(self) -> DiagnosticArray:
        """Return the ``diagnostic_msgs/DiagnosticArray`` (deserialized once, when asked)."""
        if self._msg is None:
            self._msg = deserialize_message(self.data, DiagnosticArray)
        return self._msg


M = TypeVar('M')


class MessageLog(Sequence[M]):
    """
    The messages of one topic in arrival order, read from their bytes.

    Items are :class:`ReceivedPath` or :class:`ReceivedStatus` inside (what the node's code
    reads); indexing and iterating give the message objects, built on first use.
    """

    def __init__(self) -> None:
        self.received: List[Any] = []
        """The messages as received (:class:`ReceivedPath` or :class:`ReceivedStatus`)."""

    def append(self, item: Any) -> None:
        """Add a message received."""
        self.received.append(item)

    def __len__(self) -> int:
        """Return how many messages arrived."""
        return len(self.received)

    @overload
    def __getitem__(self, index: int) -> M: ...

    @overload
    def __getitem__(self, index: slice) -> List[M]: ...

    def __getitem__(self, index: Union[int, slice]) -> Union[M, List[M]]:
        """Return the message (or messages) at ``index``."""
        if isinstance(index, slice):
            return [item.message() for item in self.received[index]]
        return cast(M, self.received[index].message())

    def __iter__(self) -> Iterator[M]:
        """Iterate over the messages."""
        return (item.message() for item in self.received)

    def __add__(self, other: Sequence[M]) -> List[M]:
        """Return the messages of both, as a list (as adding two lists does)."""
        return [*self, *other]

    def __eq__(self, other: object) -> bool:
        """Compare the messages with a list's or another log's, as two lists compare."""
        if isinstance(other, (list, MessageLog)):
            return list(self) == list(other)
        return NotImplemented

    __hash__ = None  # type: ignore[assignment]  # mutable, as a list


PathLog = MessageLog[PathMsg]
"""The paths of one topic (``nav_msgs/Path`` when indexed)."""

StatusLog = MessageLog[DiagnosticArray]
"""The statuses (``diagnostic_msgs/DiagnosticArray`` when indexed)."""


class OutputLog:
    """
    Every ``raw_path``, ``optimized_path`` and ``planning_status`` received, by stamp.

    Attributes
    ----------
    statuses : StatusLog
        The statuses in arrival order (messages when indexed).
    raw_paths, optimized_paths : PathLog
        The paths in arrival order (messages when indexed).

    """

    def __init__(self) -> None:
        self.statuses = StatusLog()
        self.raw_paths = PathLog()
        self.optimized_paths = PathLog()
        self._paths = {'raw_path': self.raw_paths, 'optimized_path': self.optimized_paths}
        self._statuses: Dict[Stamp, List[ReceivedStatus]] = {}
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
            The serialized message (bytes, as the client's raw subscriptions receive it)
            or, from a caller's own subscription, the message object.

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
            status = ReceivedStatus(cast(Union[bytes, DiagnosticArray], msg))
            key = status.stamp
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

    def _received_for(self, stamp: Stamp, trigger: Optional[str]) -> List[ReceivedStatus]:
        """Return the statuses received with this stamp (and ``trigger``), as received."""
        return [s for s in self._statuses.get(stamp, [])
                if trigger is None or s.values.get('trigger') == trigger]

    def statuses_for(self, stamp: Stamp,
                     trigger: Optional[str] = None) -> List[DiagnosticArray]:
        """Return the statuses received with this stamp (and ``trigger``), in order."""
        return [s.message() for s in self._received_for(stamp, trigger)]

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
        mine = [s for s in self._received_for(stamp, None)
                if s.values.get('trigger') in PATH_TRIGGERS]
        index = len(mine) - 1
        if index < 0:
            return None
        if (stamp, index) not in self._answers:
            raws, optimized = self.paths_for(stamp)
            if len(raws) <= index or len(optimized) <= index:
                return None
            self._answers[(stamp, index)] = make_answer(
                mine[index].fields, raws[index].points, optimized[index].points)
        return self._answers[(stamp, index)]
