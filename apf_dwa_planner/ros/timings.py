"""
Where an answer's time goes: the node's own marks on the way from a request to its status.

Each answer of the node (a goal, a replan, a service call) carries an :class:`AnswerTimes`:
the system clock (:func:`time.time_ns`, the clock that the middleware's reception times and
another process on the same machine read too) at each step, from the reception of the
request to the log line. The node keeps the newest ones (``PlannerNode.timings``);
``bench/ros_roundtrip.py`` prints their split beside the round trip it measures.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field
import time
from typing import Dict, Optional, Tuple

from apf_dwa_planner.ros.conversions import Stamp

STEPS: Tuple[str, ...] = ('received', 'entry', 'began', 'planned', 'built', 'published',
                          'status', 'logged')
"""The marks in order: the middleware received the request (goals only), its callback began,
the plan began on the planning thread and returned, the path bytes were built, both paths
were published, the status was published, its log line was written."""


@dataclass
class AnswerTimes:
    """
    The marks of one answer, in ns of the system clock.

    Attributes
    ----------
    trigger : str
        What the answer is for (``goal``, ``replan``, ``service``).
    stamp : tuple of int
        The answer's stamp, set once it is known.
    marks : dict of str to int
        Step name (one of :data:`STEPS`) to :func:`time.time_ns`.
    poses : tuple of int
        The raw and optimized paths' lengths in poses, once published.

    """

    trigger: str
    stamp: Stamp = (0, 0)
    marks: Dict[str, int] = field(default_factory=dict)
    poses: Tuple[int, int] = (0, 0)

    @classmethod
    def start(cls, trigger: str, received_ns: Optional[int] = None) -> 'AnswerTimes':
        """Begin the record in a callback: ``entry`` now, ``received`` when known."""
        times = cls(trigger)
        if received_ns:
            times.marks['received'] = int(received_ns)
        times.mark('entry')
        return times

    def mark(self, step: str) -> None:
        """Record ``step`` at :func:`time.time_ns` (the first time only)."""
        self.marks.setdefault(step, time.time_ns())

    def as_dict(self) -> Dict[str, object]:
        """Return the record as plain values (for a JSON line)."""
        return {'trigger': self.trigger, 'stamp': list(self.stamp), 'poses': list(self.poses),
                **{step: self.marks[step] for step in STEPS if step in self.marks}}
