"""
Where the start of a plan comes from: the parameter, ``initialpose``, ``pose`` and ``odom``.

:class:`StartTracker` keeps the newest start the node was given and what gave it. The newest
of a ``start`` set, an ``initialpose``, a ``pose`` and an ``odom`` message is the start of
every plan (newest by arrival). Once a pose stream (``pose`` or ``odom``) has been seen, a
start older than ``pose_timeout`` is not used: the plan ends ``START_UNKNOWN``
(:meth:`StartTracker.stale_message`). A pose's age is taken from its ``header.stamp``, or
from its arrival when the stamp is zero; a start set by the parameter is as old as the set.
The messages that say what to send when the node has no usable start are made here too
(:func:`start_hint`), for ``START_UNKNOWN`` and for a ``START_OCCUPIED`` start that is the
parameter's default because ``start`` was never set.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Optional, Tuple

from apf_dwa_planner.ros.conversions import pose_problem
from apf_dwa_planner.ros.conversions import pose_xy
from apf_dwa_planner.ros.status import format_point
from geometry_msgs.msg import Pose
from std_msgs.msg import Header

StartSource = Literal['parameter', 'initialpose', 'pose', 'odom']
"""What gave a start: the ``start`` parameter (default or set) or a pose message."""

STREAMS: Tuple[StartSource, ...] = ('pose', 'odom')
"""The sources that are pose streams (a localisation or a simulator publishing at a rate)."""

CLOCK_MISMATCH_S = 3600.0
"""An age beyond this (either way) is named as a likely clock mismatch in the message."""


@dataclass(frozen=True)
class Start:
    """
    A start the node was given.

    Attributes
    ----------
    xy : tuple of float
        The start ``(x, y)`` in m.
    source : str
        ``'parameter'``, ``'initialpose'``, ``'pose'`` or ``'odom'``.
    time_ns : int
        When it held, in ns of the node's clock: the message's stamp, its arrival when the
        stamp is zero, or the time of the parameter set.
    default : bool
        Whether it is the ``start`` parameter's default, never given nor set.

    """

    xy: Tuple[float, float]
    source: StartSource
    time_ns: int
    default: bool = False


def stamp_ns(header: Header) -> int:
    """Return a header's stamp in ns (0 for a zero stamp)."""
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


class StartTracker:
    """
    The newest start of the node, and whether a pose stream has been seen.

    Parameters
    ----------
    frame_id : str
        The planning frame.
    start : tuple of float
        The ``start`` parameter in force at start-up.
    given : bool
        Whether ``start`` was given at start-up (else it is the default, "never set").
    now_ns : int
        The node's clock at start-up, in ns.

    """

    def __init__(self, frame_id: str, start: Tuple[float, float], given: bool,
                 now_ns: int) -> None:
        self.frame_id = frame_id
        self.start = Start(start, 'parameter', now_ns, default=not given)
        self.stream_seen = False

    def set_parameter(self, xy: Tuple[float, float], now_ns: int) -> None:
        """Take a set of the ``start`` parameter as the newest start."""
        self.start = Start(xy, 'parameter', now_ns)

    def problem(self, pose: Pose, header: Header, source: StartSource) -> Optional[str]:
        """
        Return why a pose message cannot be a start, or ``None``.

        Non-finite values or a position beyond +-1e9 m (as for goals); a frame other than
        the planning frame (``odom`` must name it: its frame is otherwise the odometry's);
        ``pose`` and ``initialpose`` may leave the frame empty.
        """
        problem = pose_problem(pose, source)
        if problem is not None:
            return problem
        frame = header.frame_id
        if source == 'odom' and frame != self.frame_id:
            return (f'odom is in frame {frame!r}, not the planning frame {self.frame_id!r}: '
                    f"only odometry in {self.frame_id!r} (a simulator's ground truth) is a "
                    f'start; remap a localisation to pose instead')
        if frame and frame != self.frame_id:
            return (f'{source} is in frame {frame!r} but the planner works in '
                    f'{self.frame_id!r} (no transforms are applied)')
        return None

    def take(self, pose: Pose, header: Header, source: StartSource, now_ns: int
             ) -> Optional[str]:
        """
        Take a pose message as the newest start, unless :meth:`problem` refuses it.

        Parameters
        ----------
        pose : geometry_msgs.msg.Pose
            Its pose (``x`` and ``y`` are used).
        header : std_msgs.msg.Header
            Its header (frame and stamp).
        source : str
            ``'initialpose'``, ``'pose'`` or ``'odom'``.
        now_ns : int
            The node's clock now, in ns (the age of a zero stamp starts here).

        Returns
        -------
        str or None
            Why it was refused (the start is then unchanged), or ``None``.

        """
        problem = self.problem(pose, header, source)
        if problem is not None:
            return problem
        stamp = stamp_ns(header)
        self.start = Start(pose_xy(pose), source, stamp if stamp else now_ns)
        if source in STREAMS:
            self.stream_seen = True
        return None

    def age(self, now_ns: int) -> float:
        """Return the age in s of the newest start (negative for a stamp ahead of the clock)."""
        return (now_ns - self.start.time_ns) / 1e9

    def fresh(self, now_ns: int, timeout: float) -> bool:
        """Whether the newest start may be used: no stream seen, no limit, or young enough."""
        return not self.stream_seen or timeout <= 0.0 or self.age(now_ns) <= timeout

    def stale_message(self, now_ns: int, timeout: float, node_name: str) -> Optional[str]:
        """
        Return the ``START_UNKNOWN`` message when the newest start may not be used, else None.

        Parameters
        ----------
        now_ns : int
            The node's clock now, in ns.
        timeout : float
            ``pose_timeout`` in s.
        node_name : str
            The node's full name, for the ``ros2 param set`` hint.

        Returns
        -------
        str or None
            For example ``no start: the newest pose (pose, at (1.000, 2.000)) is 3.2 s old,
            older than pose_timeout = 1 s: has the robot's localisation stopped? Send ...``.

        """
        if self.fresh(now_ns, timeout):
            return None
        age = self.age(now_ns)
        start = self.start
        what = 'pose' if start.source in STREAMS or start.source == 'initialpose' else 'start'
        text = (f'no start: the newest {what} ({start.source}, at {format_point(start.xy)}) '
                f"is {age:.3g} s old, older than pose_timeout = {timeout:g} s: has the robot's "
                f'localisation stopped?')
        if abs(age) > CLOCK_MISMATCH_S:
            text += (" (an age this large is a clock mismatch: the poses' stamps and this "
                     "node's clock differ; use_sim_time?)")
        return f'{text} {start_hint(node_name)}'


def start_hint(node_name: str) -> str:
    """Return the sentence that says what to send for a start."""
    return ("Send the robot's pose on pose, odom or initialpose (RViz's 2D Pose Estimate), "
            f'or ros2 param set {node_name} start "[x, y]"')


def default_start_note(start: Start, node_name: str) -> str:
    """
    Return the remark for a start refused by the map or the obstacles, when it is the default.

    Parameters
    ----------
    start : Start
        The start that was planned from.
    node_name : str
        The node's full name.

    Returns
    -------
    str
        Empty unless ``start`` is the ``start`` parameter's default, never given nor set
        (a first plan on one's own map otherwise starts in its corner at (0, 0)).

    """
    if not start.default:
        return ''
    return (f'the start is the default of the parameter start, {format_point(start.xy)}, '
            f'which was never set. {start_hint(node_name)}')
