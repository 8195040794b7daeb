"""
The node's map: what arrives on ``map``, prepared off the executor, and the map plans use.

:class:`MapInput` hands each map message to the :class:`~apf_dwa_planner.ros.map_worker.
MapWorker` thread and, woken by the worker through a guard condition, swaps each finished
map in on the node's executor, logs one line for it (ready, re-derived or refused) and tells
the node when the obstacles changed. Until then every plan uses the previous map, and every
answer names the map it used (``map`` and ``map_stamp``, :meth:`MapInput.status_keys`).
"""

from __future__ import annotations

import time
from typing import Callable, List, Optional, Tuple

from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.ros.conversions import stamp_text
from apf_dwa_planner.ros.map_conversions import MapValues
from apf_dwa_planner.ros.map_worker import MapMessage
from apf_dwa_planner.ros.map_worker import MapOutcome
from apf_dwa_planner.ros.map_worker import MapRule
from apf_dwa_planner.ros.map_worker import MapWorker
from apf_dwa_planner.ros.status import NO_MAP
from rclpy.node import Node

LONGEST_ARRIVAL_S = 3600.0
"""A reception time further in the past (or in the future) is taken as a clock mismatch."""


class MapInput:
    """
    The map of a node: the one in use, and the worker that prepares the next.

    Parameters
    ----------
    node : rclpy.node.Node
        The node (its guard condition wakes it, its logger writes the lines).
    frame_id : str
        The planning frame.
    rule : tuple of (int, bool)
        ``(occupied_threshold, unknown_is_obstacle)`` in force.
    on_change : callable
        Called on the executor after a new map or a new rule came into use.

    """

    def __init__(self, node: Node, frame_id: str, rule: MapRule,
                 on_change: Callable[[], None]) -> None:
        self._logger = node.get_logger()
        self._frame_id = frame_id
        self._on_change = on_change
        self.values: Optional[MapValues] = None
        """The content of the map plans use, ``None`` before one."""
        self.prepared: Optional[PreparedMap] = None
        """The map plans use (with its distance transform), ``None`` before one."""
        self._guard = node.create_guard_condition(self._on_ready)
        self._worker: Optional[MapWorker] = MapWorker(frame_id, rule, self._guard.trigger)

    @property
    def busy(self) -> bool:
        """Whether a map is waiting for, or in, preparation."""
        return self._worker is not None and self._worker.busy

    def submit(self, msg: MapMessage, received_ns: Optional[int] = None) -> None:
        """
        Hand a map to the worker; plans use the previous map until it is ready.

        Parameters
        ----------
        msg : nav_msgs.msg.OccupancyGrid or bytes
            The map, or the map serialized.
        received_ns : int, optional
            When the middleware received it (system clock, ns since the epoch), for the
            ``ready in`` time; this call's time when omitted or implausible.

        """
        now_ns = time.time_ns()
        if received_ns is None or not 0 <= now_ns - received_ns <= LONGEST_ARRIVAL_S * 1e9:
            received_ns = now_ns
        if self._worker is not None:
            self._worker.submit(msg, received_ns)

    def rederive(self, rule: MapRule) -> None:
        """Re-derive the newest map by a new rule (off the executor; ``on_change`` after)."""
        if self._worker is not None:
            self._worker.rederive(rule, time.time_ns())

    def close(self) -> None:
        """Stop the worker (a preparation in progress is finished first)."""
        worker, self._worker = self._worker, None
        if worker is not None:
            worker.close()

    def status_keys(self) -> List[Tuple[str, str]]:
        """Return the status's ``map`` and ``map_stamp`` values for the map in use."""
        if self.values is None:
            return [('map', NO_MAP), ('map_stamp', NO_MAP)]
        return [('map', self.values.describe()), ('map_stamp', stamp_text(self.values.stamp))]

    def _on_ready(self) -> None:
        """Swap in what the worker finished, in order; tell the node once if it changed."""
        changed = False
        for outcome in self._worker.outcomes() if self._worker is not None else ():
            changed |= self._take(outcome)
        if changed:
            self._on_change()

    def _take(self, outcome: MapOutcome) -> bool:
        """Apply one finished job and log it; return whether the obstacles changed."""
        values = outcome.values
        if outcome.kind == 'refused' or values is None:
            kept = (f'keeping the previous map ({self.values.describe()})'
                    if self.values is not None else 'no map in use')
            self._logger.warning(f'map refused: {outcome.error}; {kept}')
            return False
        self.values = values
        if outcome.kind == 'unchanged':
            self._logger.debug(f'map {values.describe()} unchanged')
            return False
        self.prepared = outcome.prepared
        threshold, unknown = outcome.rule
        if outcome.kind == 'rederived':
            self._logger.info(f'map re-derived for occupied_threshold={threshold}, '
                              f'unknown_is_obstacle={unknown}: {values.describe()} ready in '
                              f'{outcome.ready_ms:.0f} ms')
            return True
        x, y, yaw = values.origin
        frame = (f'frame {values.frame_id!r}' if values.frame_id
                 else f'empty frame taken as {self._frame_id!r}')
        self._logger.info(f'map {values.describe()}, origin ({x:.3f}, {y:.3f}, yaw {yaw:.4f}) '
                          f'({frame}) ready in {outcome.ready_ms:.0f} ms')
        return True
