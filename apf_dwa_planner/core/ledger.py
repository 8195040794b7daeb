"""
The raw-path ledger of one plan: the points kept, the work done, the closest approach, the clock.

:class:`RawPath` is the record every part of a walk writes to: APF's runs and every escape
commit their points here, and here the plan's two budgets are kept: ``max_iterations``, the
planning steps computed (APF steps, look-aheads included, and escape steps, those explored
in thought included), and ``timeout``. Points are complex numbers ``x + 1j * y`` in m. A
failure found anywhere during the walk is raised as :class:`Failure`, a typed status with
its message; :func:`plan <apf_dwa_planner.core.planner.plan>` turns it into a
:class:`~apf_dwa_planner.core.result.PlanResult`.
"""

from __future__ import annotations

import time
from typing import Iterator, List

from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.geometry import format_point
from apf_dwa_planner.core.result import PlanStatus
import numpy as np


class Failure(Exception):
    """A typed failure found during the walk; ``verdict`` when it claims there is no path."""

    def __init__(self, status: PlanStatus, message: str, verdict: bool = False) -> None:
        super().__init__(message)
        self.status = status
        self.message = message
        self.verdict = verdict


def xy(point: complex) -> str:
    """Format a complex point as ``(x, y)`` for messages."""
    return format_point((point.real, point.imag))


class RawPath:
    """
    The raw path of a walk, with its budgets.

    Parameters
    ----------
    start, goal : complex
        Start and goal in m.
    max_iterations : int
        Largest number of planning steps computed (``max_iterations`` of the config); the
        raw path, whose every step was computed, holds at most as many.
    timeout : float
        The plan's budget in s (for messages).
    deadline : float
        :func:`time.perf_counter` value after which the plan ends in ``TIMEOUT``.

    """

    def __init__(self, start: complex, goal: complex, max_iterations: int, timeout: float,
                 deadline: float) -> None:
        self.points: List[complex] = [start]
        self.goal = goal
        self.max_iterations = max_iterations
        self.timeout = timeout
        self.deadline = deadline
        self.best = abs(goal - start)
        self.work = 0

    def __len__(self) -> int:
        """Return the number of points."""
        return len(self.points)

    def __getitem__(self, index: int) -> complex:
        """Return one point."""
        return self.points[index]

    def __iter__(self) -> Iterator[complex]:
        """Iterate over the points."""
        return iter(self.points)

    @property
    def q(self) -> complex:
        """Return the current position (the last point)."""
        return self.points[-1]

    @property
    def steps(self) -> int:
        """Return the number of steps on the raw path."""
        return len(self.points) - 1

    def extend(self, points: List[complex]) -> None:
        """Commit points already counted as work (an APF run), within ``max_iterations``."""
        room = self.max_iterations - (len(self.points) - 1)
        if len(points) > room:
            self.points.extend(points[:room])
            self.out_of_steps()
        self.points.extend(points)
        goal, best = self.goal, self.best
        for p in points:
            d = abs(goal - p)
            if d < best:
                best = d
        self.best = best

    @property
    def budget(self) -> int:
        """Return the planning steps left before ``max_iterations``."""
        return self.max_iterations - self.work

    def spend(self, steps: int) -> None:
        """Count ``steps`` planning steps computed (:class:`Failure` beyond the budget)."""
        if self.work + steps > self.max_iterations:
            self.work = self.max_iterations
            self.out_of_steps()
        self.work += steps

    def append(self, point: complex) -> None:
        """Commit one point, an escape step computed here (it counts as work)."""
        self.spend(1)
        if len(self.points) - 1 >= self.max_iterations:
            self.out_of_steps()
        self.points.append(point)
        d = abs(self.goal - point)
        if d < self.best:
            self.best = d

    def length_after(self, index: int) -> float:
        """Return the length in m of the raw path from point ``index`` to its end."""
        points = self.points
        return sum(abs(b - a) for a, b in zip(points[index:], points[index + 1:]))

    def drop_after(self, index: int) -> None:
        """Take the points after ``index`` off the raw path (a stretch only explored)."""
        del self.points[index + 1:]
        self.best = min(abs(self.goal - p) for p in self.points)

    def out_of_steps(self) -> None:
        """Raise the ``NO_VALID_PATH`` failure of a spent ``max_iterations``."""
        raise Failure(PlanStatus.NO_VALID_PATH,
                      f'no path to the goal within max_iterations = {self.max_iterations} '
                      f'planning steps (APF steps, look-aheads and escape steps computed; '
                      f'{len(self.points) - 1} on the raw path); {self.closest()}')

    def closest(self) -> str:
        """Describe the closest approach to the goal, for messages."""
        return f'the closest approach was {self.best:.3f} m from the goal'

    def check_time(self) -> None:
        """Raise the ``TIMEOUT`` failure once the deadline has passed."""
        if time.perf_counter() > self.deadline:
            raise self.timed_out()

    def timed_out(self) -> Failure:
        """Return the ``TIMEOUT`` failure, with the steps walked and the closest approach."""
        return Failure(PlanStatus.TIMEOUT,
                       f'planning exceeded timeout = {self.timeout:g} s after '
                       f'{len(self.points) - 1} steps; {self.closest()}')

    def array(self) -> FloatArray:
        """Return the raw path as an array of shape (N, 2) in m."""
        pts = np.array(self.points, dtype=np.complex128)
        return np.stack([pts.real, pts.imag], axis=1)
