"""
The escapes as interchangeable parts: the :class:`EscapeStrategy` protocol and its record.

An escape strategy takes over at a local minimum of APF and moves the robot on the raw path
until APF can resume (or the goal is reached, or it proves that there is no path). Three
strategies implement it:

* :class:`~apf_dwa_planner.core.paper_escape.PaperEscape`: the paper's Section III.B as
  written: move to the best-scored point of the escape circle, again and again.
* :class:`~apf_dwa_planner.core.boundary.BoundaryEscape`: round the obstacles (Bug2 family),
  the score choosing the side.
* :class:`~apf_dwa_planner.core.navigation.NavigationEscape`: down the navigation function
  of a grid, with a boundary escape as its fallback.

:func:`escape_once` runs one escape: it opens an :class:`EscapeRecord`, lets the strategy
move, has every verdict of no path checked on a grid (:mod:`~apf_dwa_planner.core.fallback`),
and closes the record into the frozen :class:`~apf_dwa_planner.core.result.Escape` of the
result.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Protocol

from apf_dwa_planner.core.apf import ApfWalker
from apf_dwa_planner.core.apf import Run
from apf_dwa_planner.core.apf import Stop
from apf_dwa_planner.core.fallback import walk_grid_path
from apf_dwa_planner.core.ledger import Failure
from apf_dwa_planner.core.result import Escape
from apf_dwa_planner.core.result import Fallback
from apf_dwa_planner.core.result import MinimumReason
from apf_dwa_planner.core.result import Route
from apf_dwa_planner.core.result import Side
from apf_dwa_planner.core.shortening import DeadlineExceeded


@dataclass
class EscapeRecord:
    """
    The escape in progress, as its strategy fills it in.

    Attributes
    ----------
    point : complex
        Where the local minimum was met (m); a navigation escape may move it back to where
        it cut a dead end off.
    reason : MinimumReason
        Why APF stopped there.
    start : int
        Index of ``point`` on the raw path.
    route : str
        How the escape moves (``'paper'``, ``'boundary'`` or ``'navigation'``).
    turn : int
        +1 (left) or -1 (right): the way the robot turned at the obstacle; 0 when it met none.
    hit : int
        Index of the hit point where boundary following began, -1 when none.
    end : int or None
        Index of the point where APF resumed, ``None`` while the escape runs.
    fallback : str
        ``'grid'`` when the grid's path was walked, ``'bug2'`` when the plan was in plain
        Bug2, else empty.

    """

    point: complex
    reason: MinimumReason
    start: int
    route: Route
    turn: int = 0
    hit: int = -1
    end: Optional[int] = None
    fallback: Fallback = ''

    def close(self, last: int, escaped: bool) -> Escape:
        """Return the frozen record, ending at ``end`` or at ``last`` when it never ended."""
        side: Side = 'left' if self.turn == 1 else 'right' if self.turn == -1 else ''
        return Escape(point=(self.point.real, self.point.imag), reason=self.reason,
                      start_index=self.start, end_index=last if self.end is None else self.end,
                      escaped=escaped, side=side, hit_index=self.hit, fallback=self.fallback,
                      route=self.route)


class EscapeStrategy(Protocol):
    """
    One way of escaping from a local minimum.

    Attributes
    ----------
    route : str
        The :attr:`EscapeRecord.route` of the records it opens.

    """

    route: Route

    @property
    def fallback(self) -> Fallback:
        """Return the fallback the plan is in (``'bug2'`` once plain Bug2 took over), or ''."""

    def arrived(self) -> bool:
        """
        Have the last word once the walk is on the goal: whether it changed the raw path.

        Called when the walk reaches the goal; a strategy may replace the stretch walked
        since its last escape ended (the navigation escape's route may win over APF).
        """

    def escape(self, record: EscapeRecord) -> Optional[Run]:
        """
        Move the robot out of the local minimum at the end of the raw path.

        Commits its points to the walker's raw path and fills in ``record``; raises
        :class:`~apf_dwa_planner.core.ledger.Failure` (``verdict=True`` for a claim that no
        path exists).

        Returns
        -------
        (list of complex, Stop) or None
            ``None`` when the goal was reached; else the APF run with which the escape ended
            (its look-ahead, not committed yet).

        """


def escape_once(walker: ApfWalker, strategy: EscapeStrategy, reason: MinimumReason,
                escapes: List[Escape]) -> Optional[Stop]:
    """
    Escape from the local minimum at the current point and commit the APF that resumed.

    Parameters
    ----------
    walker : ApfWalker
        The walk.
    strategy : EscapeStrategy
        How to escape.
    reason : MinimumReason
        Why APF stopped.
    escapes : list of Escape
        The plan's records; this escape's is appended, also when it fails.

    Returns
    -------
    Stop or None
        ``None`` when the goal was reached, else why the resumed APF stopped (the next local
        minimum, or ``LIMIT``).

    """
    path = walker.path
    record = EscapeRecord(point=walker.q, reason=reason, start=len(path) - 1,
                          route=strategy.route)
    try:
        try:
            try:
                run = strategy.escape(record)
            except DeadlineExceeded:             # a shortening inside the escape
                raise path.timed_out() from None
        except Failure as failure:
            record.fallback = record.fallback or strategy.fallback
            if not failure.verdict:
                raise
            record.fallback = 'grid'
            walk_grid_path(walker, failure)
            run = None
    except Failure:
        escapes.append(record.close(len(path) - 1, escaped=False))
        raise
    record.fallback = record.fallback or strategy.fallback
    escapes.append(record.close(len(path) - 1, escaped=True))
    if run is None:
        return None
    points, stop = run
    path.extend(points)
    return stop
