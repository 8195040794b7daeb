"""Frozen result objects and the typed failure codes of :func:`~apf_dwa_planner.core.plan`."""

from __future__ import annotations

from dataclasses import dataclass
import enum
from typing import Literal, Tuple

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


class PlanStatus(str, enum.Enum):
    """Outcome of one plan, in the spirit of Nav2's ComputePathToPose error codes."""

    SUCCESS = 'SUCCESS'
    START_OCCUPIED = 'START_OCCUPIED'
    GOAL_OCCUPIED = 'GOAL_OCCUPIED'
    OUT_OF_BOUNDS = 'OUT_OF_BOUNDS'
    NO_VALID_PATH = 'NO_VALID_PATH'
    TIMEOUT = 'TIMEOUT'
    INVALID_INPUT = 'INVALID_INPUT'

    def __str__(self) -> str:
        return self.value


class MinimumReason(str, enum.Enum):
    """Why the walk stopped at a local minimum (see :mod:`~apf_dwa_planner.core.planner`)."""

    ZERO_FORCE = 'zero_force'
    BLOCKED = 'blocked'
    OSCILLATION = 'oscillation'

    def __str__(self) -> str:
        return self.value


Side = Literal['left', 'right', '']
"""The way an escape turned at the obstacle (empty: it met nothing)."""

Fallback = Literal['', 'bug2', 'grid']
"""The fallback a plan was in (empty: none)."""

Route = Literal['paper', 'boundary', 'navigation']
"""How an escape moved: to the best-scored points (the paper's), round the obstacles, or
down a map's navigation function."""


@dataclass(frozen=True)
class Escape:
    """
    One local minimum met on the way, and the escape out of it (Section III.B).

    Attributes
    ----------
    point : tuple of float
        Position (x, y) in m where the local minimum was detected.
    reason : MinimumReason
        ``'zero_force'``, ``'oscillation'`` or ``'blocked'`` (a str enum).
    start_index : int
        Index into ``raw_path`` of ``point``.
    end_index : int
        Index into ``raw_path`` of the point where the escape ended (APF resumed), or of the
        last point when the plan ended during the escape.
    escaped : bool
        Whether the escape ended because the robot left the minimum (or reached the goal).
    side : str
        ``'left'`` or ``'right'``: the way the robot turned at the obstacle (the obstacle
        then on its right or left); empty when the straight walk at the goal met nothing.
    hit_index : int
        Index into ``raw_path`` of the hit point where the boundary following began, or -1.
    fallback : str
        Empty, or the fallback the plan was in when this escape ended: ``'bug2'`` (plain
        Bug2 after APF went back) or ``'grid'`` (the grid path of the fallback module).
    route : str
        ``'paper'``: the escape moved to the best-scored points of the escape circle
        (Section III.B, :mod:`~apf_dwa_planner.core.paper_escape`); ``'boundary'``: it
        followed the boundary of the obstacles (:mod:`~apf_dwa_planner.core.boundary`);
        ``'navigation'``: it walked down the navigation function of a map (see
        :mod:`~apf_dwa_planner.core.navigation`).

    """

    point: Tuple[float, float]
    reason: MinimumReason
    start_index: int
    end_index: int
    escaped: bool
    side: Side = ''
    hit_index: int = -1
    fallback: Fallback = ''
    route: Route = 'boundary'

    def __post_init__(self) -> None:
        object.__setattr__(self, 'reason', MinimumReason(self.reason))

    @property
    def steps(self) -> int:
        """Return the number of escape steps taken."""
        return self.end_index - self.start_index


def _frozen(array: FloatArray) -> FloatArray:
    out = np.array(array, dtype=np.float64).reshape(-1, 2)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class PlanResult:
    """
    Everything one call of :func:`~apf_dwa_planner.core.plan` found.

    Attributes
    ----------
    status : PlanStatus
        ``SUCCESS`` only when ``raw_path`` runs from the start exactly to the goal.
    message : str
        Human-readable reason, naming the numbers involved.
    method : str
        ``'improved'`` or ``'classic'``.
    raw_path : ndarray, shape (N, 2)
        APF path in m. On success the start first and the goal last; on failure the partial
        path explored before the planner stopped (for display only, never a plan).
    optimized_path : ndarray, shape (M, 2)
        Shortened path in m (a subsequence of ``raw_path``); empty, shape (0, 2), on failure.
    raw_length, optimized_length : float
        Polyline lengths in m; ``optimized_length`` is NaN on failure.
    iterations : int
        Planning steps computed, the work that ``max_iterations`` bounds: APF steps (the
        leave look-aheads included, and the step that found a local minimum) and escape
        steps (those explored in thought included); at least the raw path's steps.
    escapes : tuple of Escape
        Local minima met, in order.
    planning_time : float
        Wall-clock time of the whole call, shortening included, in s.

    """

    status: PlanStatus
    message: str
    method: str
    raw_path: FloatArray
    optimized_path: FloatArray
    raw_length: float
    optimized_length: float
    iterations: int
    escapes: Tuple[Escape, ...]
    planning_time: float

    def __post_init__(self) -> None:
        object.__setattr__(self, 'raw_path', _frozen(self.raw_path))
        object.__setattr__(self, 'optimized_path', _frozen(self.optimized_path))
        object.__setattr__(self, 'escapes', tuple(self.escapes))

    @property
    def success(self) -> bool:
        """Whether ``status`` is :attr:`PlanStatus.SUCCESS`."""
        return self.status is PlanStatus.SUCCESS

    @property
    def num_escapes(self) -> int:
        """Return the number of local minima escaped from."""
        return sum(1 for e in self.escapes if e.escaped)

    @property
    def shortening_ratio(self) -> float:
        """``optimized_length / raw_length`` (NaN on failure or for a zero-length path)."""
        if not self.success or self.raw_length <= 0.0:
            return float('nan')
        return self.optimized_length / self.raw_length
