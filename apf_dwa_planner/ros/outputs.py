"""
What the node publishes: both paths, the status and the planning markers, in one place.

:class:`Outputs` owns the node's publishers (``raw_path``, ``optimized_path``,
``planning_status``, ``planning_markers``) and publishes an answer in the contract's order:
both paths first, then the status (``apf_dwa_msgs_notes/README.md``), with one log line per
status (info for the ``OK`` codes, a warning otherwise), written by
:class:`~apf_dwa_planner.ros.loglines.LineLogger`.

Paths and statuses go out as serialized bytes (:func:`~apf_dwa_planner.ros.wire.path_bytes`,
:func:`~apf_dwa_planner.ros.wire.status_bytes`: no Python object per pose or key), once
:func:`~apf_dwa_planner.ros.wire.wire_matches` has found at start-up that the middleware reads
them as the message objects; otherwise as message objects. The
marks of :class:`~apf_dwa_planner.ros.timings.AnswerTimes` are taken here as each step ends.
"""

from __future__ import annotations

from typing import Optional, Sequence, Tuple, Union

from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.ros.conversions import path_to_msg
from apf_dwa_planner.ros.loglines import LineLogger
from apf_dwa_planner.ros.plan_markers import clear_markers
from apf_dwa_planner.ros.plan_markers import planning_markers
from apf_dwa_planner.ros.qos import MARKERS_QOS
from apf_dwa_planner.ros.qos import NO_PUBLISHER_EVENTS
from apf_dwa_planner.ros.qos import OUTPUT_QOS
from apf_dwa_planner.ros.status import event_status
from apf_dwa_planner.ros.status import format_point
from apf_dwa_planner.ros.status import OK_CODES
from apf_dwa_planner.ros.status import refusal_status
from apf_dwa_planner.ros.status import result_status
from apf_dwa_planner.ros.status import ResultCode
from apf_dwa_planner.ros.status import status_message
from apf_dwa_planner.ros.status import Trigger
from apf_dwa_planner.ros.timings import AnswerTimes
from apf_dwa_planner.ros.wire import path_bytes
from apf_dwa_planner.ros.wire import status_bytes
from apf_dwa_planner.ros.wire import StatusFields
from apf_dwa_planner.ros.wire import wire_matches
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import Path
import numpy as np
import numpy.typing as npt
from rclpy.node import Node
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

FloatArray = npt.NDArray[np.float64]
KeyValues = Sequence[Tuple[str, str]]


class Outputs:
    """
    The publishers of a planner node.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; its logger writes the one line of each answer.
    frame_id : str
        The planning frame (the frame of every path).

    """

    def __init__(self, node: Node, frame_id: str) -> None:
        self._logger = node.get_logger()
        self._lines = LineLogger(self._logger, 'answer', __file__,
                                 Outputs.answer.__code__.co_firstlineno)
        self.as_bytes = wire_matches(frame_id)
        """Whether paths are published as serialized bytes."""
        if not self.as_bytes:
            self._logger.warning(
                'the middleware does not read paths and statuses serialized as little-endian '
                'CDR as rclpy builds them: publishing message objects (slower for long paths)')
        quiet = NO_PUBLISHER_EVENTS     # no QoS event handlers on outputs (qos.py: why)
        self.raw = node.create_publisher(Path, 'raw_path', OUTPUT_QOS, event_callbacks=quiet)
        self.optimized = node.create_publisher(Path, 'optimized_path', OUTPUT_QOS,
                                               event_callbacks=quiet)
        self.status = node.create_publisher(DiagnosticArray, 'planning_status', OUTPUT_QOS,
                                            event_callbacks=quiet)
        self.markers = node.create_publisher(MarkerArray, 'planning_markers', MARKERS_QOS,
                                             event_callbacks=quiet)

    def path(self, points: FloatArray, header: Header,
             orientation: Optional[Quaternion] = None) -> Union[bytes, Path]:
        """Return a path as the publishers send it: bytes, or the message object."""
        if self.as_bytes:
            return path_bytes(points, header, orientation)
        return path_to_msg(points, header, orientation)

    def paths(self, raw: FloatArray, optimized: FloatArray, header: Header,
              orientation: Optional[Quaternion], times: Optional[AnswerTimes] = None
              ) -> None:
        """Publish the raw and the optimized path (empty arrays give empty paths)."""
        raw_msg = self.path(raw, header, orientation)
        optimized_msg = self.path(optimized, header, orientation)
        if times is not None:
            times.mark('built')
            times.poses = (len(raw), len(optimized))
        self.raw.publish(raw_msg)
        self.optimized.publish(optimized_msg)
        if times is not None:
            times.mark('published')

    def empty_paths(self, header: Header, times: Optional[AnswerTimes] = None) -> None:
        """Clear both paths: nothing stale may be taken for a plan to the new goal."""
        empty = self.path(np.zeros((0, 2)), header)
        if times is not None:
            times.mark('built')
        self.raw.publish(empty)
        self.optimized.publish(empty)
        if times is not None:
            times.mark('published')

    def answer(self, status: StatusFields, line: str, ok: bool,
               times: Optional[AnswerTimes] = None) -> None:
        """Publish a status and log its line (info when ``ok``, else a warning)."""
        self.status.publish(status_bytes(status) if self.as_bytes else status_message(status))
        if times is not None:
            times.mark('status')
        if ok:
            self._lines.info(line)
        else:
            self._lines.warning(line)
        if times is not None:
            times.mark('logged')

    def result(self, result: PlanResult, header: Header, note: str, trigger: Trigger,
               start: Tuple[float, float], goal: Tuple[float, float], obstacles: int,
               map_keys: KeyValues, extra: KeyValues,
               times: Optional[AnswerTimes] = None) -> None:
        """Publish the status of a plan (:func:`~apf_dwa_planner.ros.status.result_status`)."""
        (_, map_text), (_, map_stamp) = map_keys
        status, line = result_status(header, result, note, trigger, start, goal, obstacles,
                                     map_text, map_stamp, extra)
        self.answer(status, line, result.success, times)

    def event(self, header: Header, code: ResultCode, message: str, method: str,
              trigger: Trigger, start: Tuple[float, float], goal: Tuple[float, float],
              extra: KeyValues) -> None:
        """Publish the status of an answer without a plan that names its start and goal."""
        values = [('start', format_point(start)), ('goal', format_point(goal)), *extra]
        status = event_status(header, code, message, method, trigger, values)
        self.answer(status, f'{trigger} {code}: {message}', code in OK_CODES)

    def refusal(self, header: Header, code: ResultCode, reason: str, method: str,
                trigger: Trigger) -> None:
        """Publish the status of a request refused before planning."""
        status, line = refusal_status(header, code, reason, method, trigger)
        self.answer(status, line, False)

    def plan_markers(self, result: PlanResult, header: Header) -> None:
        """Publish the markers of a plan's escapes (replacing the previous ones)."""
        self.markers.publish(planning_markers(result, header))

    def clear_markers(self, header: Header) -> None:
        """Remove every planning marker."""
        self.markers.publish(clear_markers(header))
