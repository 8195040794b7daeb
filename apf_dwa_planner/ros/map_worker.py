"""
Maps prepared off the executor: the :class:`MapWorker` thread.

A map message (or its serialized bytes, as the node's subscription takes it, read by
:func:`~apf_dwa_planner.ros.wire.occupancy_grid` here rather than in a callback) is checked
(:func:`~apf_dwa_planner.ros.map_conversions.map_values`), turned into obstacles by the
node's rule (``occupied_threshold``, ``unknown_is_obstacle``) and prepared
(:class:`~apf_dwa_planner.core.grid.PreparedMap`: its distance transform, about 2 s for 4,000
x 4,000 cells) in a thread of its own, so that the node's executor goes on serving goals,
poses and replans with the previous map meanwhile. numpy's heavy calls release the
GIL, so the executor keeps its share of the interpreter while a map is prepared.

* **The newest only.** One map waits at a time: a map that arrives while another waits
  replaces it, and the one being prepared is finished and used (a SLAM map every 1-5 s
  would otherwise never be ready).
* **Back on the executor.** Each finished job becomes a :class:`MapOutcome`, and the worker
  wakes the node (a guard condition's ``trigger``, which is thread-safe); the node takes the
  outcomes in order (:meth:`MapWorker.outcomes`) on its executor, swaps the map in, logs,
  and replans. Nothing of the node is touched from the worker.
* **Rule changes** (:meth:`MapWorker.rederive`) re-derive the newest accepted map the same
  way.
"""

from __future__ import annotations

from dataclasses import dataclass
import threading
import time
from typing import Callable, List, Literal, Optional, Tuple, Union

from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.ros.map_conversions import map_values
from apf_dwa_planner.ros.map_conversions import MapValues
from apf_dwa_planner.ros.wire import occupancy_grid
from nav_msgs.msg import OccupancyGrid

MapRule = Tuple[int, bool]
"""``(occupied_threshold, unknown_is_obstacle)``."""

OutcomeKind = Literal['ready', 'unchanged', 'rederived', 'refused']
"""What a job gave: a new map, the same cells again, the last map under a new rule, none."""

MapMessage = Union[OccupancyGrid, bytes]
"""A map as a message or serialized."""

JOIN_TIMEOUT = 30.0
"""Longest wait in s for a preparation in progress when the worker is closed."""


@dataclass(frozen=True)
class MapOutcome:
    """
    One finished job of the worker.

    Attributes
    ----------
    kind : str
        ``'ready'`` (a new map, prepared), ``'unchanged'`` (the cells, resolution and origin
        of the last accepted map again, under the same rule: nothing was prepared),
        ``'rederived'`` (the last map under a new rule) or ``'refused'``.
    values : MapValues or None
        The map's content (``None`` when refused).
    prepared : PreparedMap or None
        The map to plan on (``None`` when refused or unchanged).
    rule : tuple of (int, bool)
        The rule it was derived by.
    error : str
        Why it was refused, empty otherwise.
    received_ns : int
        When its message arrived (system clock, ns); when the rule changed for a re-derive.
    ready_ns : int
        When the job ended (system clock, ns).

    """

    kind: OutcomeKind
    values: Optional[MapValues]
    prepared: Optional[PreparedMap]
    rule: MapRule
    error: str
    received_ns: int
    ready_ns: int

    @property
    def ready_ms(self) -> float:
        """Return the time in ms from arrival (or the rule change) to ready."""
        return (self.ready_ns - self.received_ns) / 1e6


class MapWorker:
    """
    The thread that prepares maps, the newest one at a time.

    Parameters
    ----------
    frame_id : str
        The planning frame (a map in another frame is refused).
    rule : tuple of (int, bool)
        The rule in force.
    wake : callable
        Called from the worker thread after each job (the node's guard condition's
        ``trigger``).

    """

    def __init__(self, frame_id: str, rule: MapRule, wake: Callable[[], None]) -> None:
        self._frame_id = frame_id
        self._rule = rule
        self._wake = wake
        self._lock = threading.Condition()
        self._pending: Optional[Tuple[MapMessage, int]] = None
        self._rederive_ns: Optional[int] = None
        self._working = False
        self._closed = False
        self._done: List[MapOutcome] = []
        self._latest: Optional[MapValues] = None     # the newest accepted map, its rule
        self._latest_rule: MapRule = rule
        self._thread = threading.Thread(target=self._run, name='apf_dwa_map_worker',
                                        daemon=True)
        self._thread.start()

    @property
    def busy(self) -> bool:
        """Whether a map waits or is being prepared."""
        with self._lock:
            return self._working or self._pending is not None or self._rederive_ns is not None

    def submit(self, msg: MapMessage, received_ns: int) -> None:
        """Hand a map message over (it replaces a waiting one); returns at once."""
        with self._lock:
            self._pending = (msg, received_ns)
            self._lock.notify()

    def rederive(self, rule: MapRule, now_ns: int) -> None:
        """Take a new rule: re-derive the newest accepted map by it (if there is one)."""
        with self._lock:
            self._rule = rule
            self._rederive_ns = now_ns
            self._lock.notify()

    def outcomes(self) -> List[MapOutcome]:
        """Return the finished jobs since the last call, in order."""
        with self._lock:
            done, self._done = self._done, []
        return done

    def close(self) -> None:
        """Stop the thread (a preparation in progress is finished first) and wait for it."""
        with self._lock:
            self._closed = True
            self._lock.notify()
        self._thread.join(JOIN_TIMEOUT)

    def _run(self) -> None:
        """Take the newest job, do it, hand the outcome over and wake the node, until closed."""
        while True:
            with self._lock:
                while (not self._closed and self._pending is None
                       and self._rederive_ns is None):
                    self._lock.wait()
                if self._closed:
                    return
                job, self._pending = self._pending, None
                rederive_ns, self._rederive_ns = self._rederive_ns, None
                rule, self._working = self._rule, True
            outcomes = []
            try:
                if job is not None:
                    outcomes.append(self._prepare(job[0], job[1], rule))
                if rederive_ns is not None and (self._latest is not None
                                                and self._latest_rule != rule):
                    outcomes.append(self._derive(self._latest, rule, rederive_ns, 'rederived'))
            except Exception as error:  # a bug must not end the thread: say it, go on
                outcomes.append(MapOutcome('refused', None, None, rule,
                                           f'{type(error).__name__}: {error}',
                                           time.time_ns(), time.time_ns()))
            with self._lock:
                self._done.extend(outcomes)
                self._working = False
                closed = self._closed
            if outcomes and not closed:
                self._wake()

    def _prepare(self, msg: MapMessage, received_ns: int, rule: MapRule) -> MapOutcome:
        """Check a message and prepare its map, unless it is the last accepted one again."""
        try:
            if isinstance(msg, bytes):
                msg = occupancy_grid(msg)
            values = map_values(msg, self._frame_id)
        except (ValueError, MemoryError) as error:
            return MapOutcome('refused', None, None, rule, str(error), received_ns,
                              time.time_ns())
        if values.same_map(self._latest) and rule == self._latest_rule:
            self._latest = values
            return MapOutcome('unchanged', values, None, rule, '', received_ns,
                              time.time_ns())
        return self._derive(values, rule, received_ns, 'ready')

    def _derive(self, values: MapValues, rule: MapRule, since_ns: int,
                kind: OutcomeKind) -> MapOutcome:
        """Turn checked values into the map to plan on, by ``rule``."""
        try:
            prepared = PreparedMap(values.occupancy(*rule))
        except (ValueError, MemoryError) as error:
            return MapOutcome('refused', None, None, rule, str(error), since_ns,
                              time.time_ns())
        self._latest, self._latest_rule = values, rule
        return MapOutcome(kind, values, prepared, rule, '', since_ns, time.time_ns())
