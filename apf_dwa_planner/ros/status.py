"""
The ``planning_status`` message: built by the node, read by the client.

One ``diagnostic_msgs/DiagnosticArray`` holding one ``DiagnosticStatus`` per answer (goal,
replan or service call); its keys and the result codes are described once, in
``apf_dwa_msgs_notes/README.md`` (section ``planning_status``).
"""

from __future__ import annotations

import math
from typing import cast, Dict, List, Literal, Sequence, Tuple

from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.ros.wire import status_message
from apf_dwa_planner.ros.wire import StatusFields
from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus
from std_msgs.msg import Header

STATUS_NAME = 'apf_dwa_planner'
"""``DiagnosticStatus.name`` of every status."""

ResultCode = Literal['SUCCESS', 'INVALID_GOAL', 'FRAME_MISMATCH', 'START_UNKNOWN',
                     'START_OCCUPIED', 'GOAL_OCCUPIED', 'OUT_OF_BOUNDS', 'NO_VALID_PATH',
                     'TIMEOUT', 'ARRIVED', 'CANCELED']
"""A value of the ``result`` key."""

RESULT_CODES: Tuple[ResultCode, ...] = (
    'SUCCESS', 'INVALID_GOAL', 'FRAME_MISMATCH', 'START_UNKNOWN', 'START_OCCUPIED',
    'GOAL_OCCUPIED', 'OUT_OF_BOUNDS', 'NO_VALID_PATH', 'TIMEOUT', 'ARRIVED', 'CANCELED')
"""Every value of the ``result`` key."""

OK_CODES: Tuple[ResultCode, ...] = ('SUCCESS', 'ARRIVED', 'CANCELED')
"""The codes of level ``OK``: every other one is a failure (level ``ERROR``)."""

Trigger = Literal['goal', 'replan', 'service', 'pose', 'cancel']
"""A value of the ``trigger`` key: what the answer is for (``pose``: the arrival)."""

PATH_TRIGGERS: Tuple[Trigger, ...] = ('goal', 'replan', 'pose', 'cancel')
"""The triggers whose status follows both paths (with the goal's stamp)."""

KeyValues = Sequence[Tuple[str, str]]


def status_record(header: Header, ok: bool, result: str, message: str,
                  values: KeyValues, name: str = STATUS_NAME,
                  hardware_id: str = '') -> StatusFields:
    """
    Return the fields of a ``planning_status`` message: one ``DiagnosticStatus`` in an array.

    Parameters
    ----------
    header : std_msgs.msg.Header
        Header of the array (the goal's stamp, the planning frame).
    ok : bool
        Level ``OK`` when true, ``ERROR`` otherwise.
    result : str
        The result code (``SUCCESS``, ``GOAL_OCCUPIED``, ...), stored under key ``result``.
    message : str
        Human-readable reason.
    values : sequence of (str, str)
        Further key/value pairs, after ``result``.
    name : str
        ``DiagnosticStatus.name``.
    hardware_id : str
        ``DiagnosticStatus.hardware_id``.

    Returns
    -------
    StatusFields
        What :func:`~apf_dwa_planner.ros.wire.status_message` builds and
        :func:`~apf_dwa_planner.ros.wire.status_bytes` serializes.

    """
    level = DiagnosticStatus.OK if ok else DiagnosticStatus.ERROR
    level = level[0] if isinstance(level, bytes) else int(level)
    pairs = (('result', result), *((str(k), str(v)) for k, v in values))
    return StatusFields((int(header.stamp.sec), int(header.stamp.nanosec)), header.frame_id,
                        level, name, message, hardware_id, pairs)


def status_array(header: Header, ok: bool, result: str, message: str,
                 values: KeyValues, name: str = STATUS_NAME,
                 hardware_id: str = '') -> DiagnosticArray:
    """
    Build the ``planning_status`` message: one ``DiagnosticStatus`` in an array.

    The message of :func:`status_record` (same parameters).

    Returns
    -------
    diagnostic_msgs.msg.DiagnosticArray
        The array with exactly one status.

    """
    return status_message(status_record(header, ok, result, message, values, name,
                                        hardware_id))


def status_values(msg: DiagnosticArray) -> Dict[str, str]:
    """
    Key/value pairs of the first status of a ``planning_status`` array.

    Parameters
    ----------
    msg : diagnostic_msgs.msg.DiagnosticArray
        A ``planning_status`` message.

    Returns
    -------
    dict of str to str
        Empty when the array holds no status.

    """
    if not msg.status:
        return {}
    return {kv.key: kv.value for kv in msg.status[0].values}


def result_code(result: PlanResult) -> ResultCode:
    """
    Return the ``result`` code of a core result.

    Parameters
    ----------
    result : PlanResult
        What :func:`apf_dwa_planner.core.plan` returned.

    Returns
    -------
    str
        The core's status, except ``INVALID_INPUT``, which the node reports as
        ``INVALID_GOAL`` (the request was invalid).

    """
    if result.status is PlanStatus.INVALID_INPUT:
        return 'INVALID_GOAL'
    return cast(ResultCode, str(result.status))


def format_length(value: float) -> str:
    """Format a length in m for a status value (``nan`` when undefined)."""
    return 'nan' if not math.isfinite(value) else f'{value:.4f}'


def format_point(xy: Sequence[float]) -> str:
    """Format a point for a status value or a log line."""
    return f'({xy[0]:.3f}, {xy[1]:.3f})'


NO_MAP = 'none'
"""Value of the ``map`` and ``map_stamp`` keys when no map is in use."""


def result_status(header: Header, result: PlanResult, note: str, trigger: Trigger,
                  start: Sequence[float], goal: Sequence[float], obstacles: int,
                  map_description: str = NO_MAP, map_stamp: str = NO_MAP,
                  extra: KeyValues = ()) -> Tuple[StatusFields, str]:
    """
    Build the status of a plan.

    Parameters
    ----------
    header : std_msgs.msg.Header
        The answer's header (planning frame, the request's stamp).
    result : PlanResult
        The core's result.
    note : str
        Remarks about the request (empty frame, quaternion), appended to the message.
    trigger : str
        ``'goal'``, ``'replan'`` or ``'service'``.
    start, goal : sequence of float
        The ``(x, y)`` planned between, in m.
    obstacles : int
        Number of circles planned around.
    map_description : str
        The map planned on, e.g. ``'1700 x 1000 cells at 0.05 m'``; ``'none'`` without one.
    map_stamp : str
        Its ``header.stamp`` as ``'sec.nanosec'``; ``'none'`` without a map.
    extra : sequence of (str, str)
        Further keys, last (``start_source``, ``path``).

    Returns
    -------
    status : StatusFields
        The status (:func:`status_record`).
    line : str
        The log line, for example ``goal SUCCESS in 1.2 ms: reached the goal ...``.

    """
    code = result_code(result)
    message = result.message + (f' ({note})' if note else '')
    ms = 1000.0 * result.planning_time
    values: List[Tuple[str, str]] = [
        ('raw_length', format_length(result.raw_length)),
        ('optimized_length', format_length(result.optimized_length)),
        ('planning_time_ms', f'{ms:.3f}'),
        ('iterations', str(result.iterations)),
        ('escapes', str(result.num_escapes)),
        ('method', result.method),
        ('trigger', trigger),
        ('start', format_point(start)),
        ('goal', format_point(goal)),
        ('obstacles', str(obstacles)),
        ('map', map_description),
        ('map_stamp', map_stamp),
        *extra,
    ]
    status = status_record(header, result.success, code, message, values)
    return status, f'{trigger} {code} in {ms:.1f} ms: {message}'


def event_status(header: Header, code: ResultCode, message: str, method: str,
                 trigger: Trigger, extra: KeyValues = ()) -> StatusFields:
    """
    Build the status of an answer without a plan: a refusal, an arrival, a cancel, no start.

    Parameters
    ----------
    header : std_msgs.msg.Header
        The answer's header.
    code : str
        The result code; level ``OK`` for the codes of :data:`OK_CODES`, else ``ERROR``.
    message : str
        The human-readable message.
    method : str
        The planning method in force.
    trigger : str
        What the answer is for.
    extra : sequence of (str, str)
        Further keys (``start``, ``goal``, ``map``, ...), after ``trigger``.

    Returns
    -------
    StatusFields
        The status (:func:`status_record`), lengths ``nan`` and no plan's numbers.

    """
    values = [('raw_length', 'nan'), ('optimized_length', 'nan'),
              ('planning_time_ms', '0.000'), ('iterations', '0'), ('escapes', '0'),
              ('method', method), ('trigger', trigger), *extra]
    return status_record(header, code in OK_CODES, code, message, values)


def refusal_status(header: Header, code: ResultCode, reason: str, method: str,
                   trigger: Trigger) -> Tuple[StatusFields, str]:
    """
    Build the status of a request refused before planning.

    Parameters
    ----------
    header : std_msgs.msg.Header
        The answer's header.
    code : str
        ``'INVALID_GOAL'`` or ``'FRAME_MISMATCH'``.
    reason : str
        Why, naming the values.
    method : str
        The planning method in force.
    trigger : str
        ``'goal'`` or ``'service'``.

    Returns
    -------
    status : StatusFields
        The status (:func:`event_status`: lengths ``nan``, no ``start``, ``goal``,
        ``obstacles`` or ``map`` keys).
    line : str
        The log line, for example ``goal FRAME_MISMATCH: goal is in frame 'odom' ...``.

    """
    msg = event_status(header, code, f'{trigger} refused: {reason}', method, trigger)
    return msg, f'{trigger} {code}: {reason}'
