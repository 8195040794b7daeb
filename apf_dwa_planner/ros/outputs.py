"""
What the node publishes: both paths, the status and the planning markers, in one place.

:class:`Outputs` owns the node's publishers (``raw_path``, ``optimized_path``,
``planning_status``, ``planning_markers``) and publishes an answer in the contract's order:
both paths first, then the status (``apf_dwa_msgs_notes/README.md``), with one log line per
status (info for the ``OK`` codes, a warning otherwise).
"""

from __future__ import annotations

from typing import Optional, Sequence, Tuple

from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.ros.conversions import path_to_msg
from apf_dwa_planner.ros.plan_markers import clear_markers
from apf_dwa_planner.ros.plan_markers import planning_markers
from apf_dwa_planner.ros.qos import MARKERS_QOS
from apf_dwa_planner.ros.qos import OUTPUT_QOS
from apf_dwa_planner.ros.status import event_status
from apf_dwa_planner.ros.status import format_point
from apf_dwa_planner.ros.status import OK_CODES
from apf_dwa_planner.ros.status import refusal_status
from apf_dwa_planner.ros.status import result_status
from apf_dwa_planner.ros.status import ResultCode
from apf_dwa_planner.ros.status import Trigger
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

    """

    def __init__(self, node: Node) -> None:
        self._logger = node.get_logger()
        self.raw = node.create_publisher(Path, 'raw_path', OUTPUT_QOS)
        self.optimized = node.create_publisher(Path, 'optimized_path', OUTPUT_QOS)
        self.status = node.create_publisher(DiagnosticArray, 'planning_status', OUTPUT_QOS)
        self.markers = node.create_publisher(MarkerArray, 'planning_markers', MARKERS_QOS)

    def paths(self, raw: FloatArray, optimized: FloatArray, header: Header,
              orientation: Optional[Quaternion]) -> None:
        """Publish the raw and the optimized path (empty arrays give empty paths)."""
        self.raw.publish(path_to_msg(raw, header, orientation))
        self.optimized.publish(path_to_msg(optimized, header, orientation))

    def empty_paths(self, header: Header) -> None:
        """Clear both paths: nothing stale may be taken for a plan to the new goal."""
        self.raw.publish(Path(header=header))
        self.optimized.publish(Path(header=header))

    def answer(self, msg: DiagnosticArray, line: str, ok: bool) -> None:
        """Publish a status and log its line (info when ``ok``, else a warning)."""
        self.status.publish(msg)
        if ok:
            self._logger.info(line)
        else:
            self._logger.warning(line)

    def result(self, result: PlanResult, header: Header, note: str, trigger: Trigger,
               start: Tuple[float, float], goal: Tuple[float, float], obstacles: int,
               map_keys: KeyValues, extra: KeyValues) -> None:
        """Publish the status of a plan (:func:`~apf_dwa_planner.ros.status.result_status`)."""
        (_, map_text), (_, map_stamp) = map_keys
        msg, line = result_status(header, result, note, trigger, start, goal, obstacles,
                                  map_text, map_stamp, extra)
        self.answer(msg, line, result.success)

    def event(self, header: Header, code: ResultCode, message: str, method: str,
              trigger: Trigger, start: Tuple[float, float], goal: Tuple[float, float],
              extra: KeyValues) -> None:
        """Publish the status of an answer without a plan that names its start and goal."""
        values = [('start', format_point(start)), ('goal', format_point(goal)), *extra]
        msg = event_status(header, code, message, method, trigger, values)
        self.answer(msg, f'{trigger} {code}: {message}', code in OK_CODES)

    def refusal(self, header: Header, code: ResultCode, reason: str, method: str,
                trigger: Trigger) -> None:
        """Publish the status of a request refused before planning."""
        msg, line = refusal_status(header, code, reason, method, trigger)
        self.answer(msg, line, False)

    def plan_markers(self, result: PlanResult, header: Header) -> None:
        """Publish the markers of a plan's escapes (replacing the previous ones)."""
        self.markers.publish(planning_markers(result, header))

    def clear_markers(self, header: Header) -> None:
        """Remove every planning marker."""
        self.markers.publish(clear_markers(header))
