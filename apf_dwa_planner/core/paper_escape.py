"""
The paper's own escape (Hu et al. 2019, Section III.B), as the paper writes it.

At a local minimum the robot takes its current position as the centre of a circle of radius
``step_size``, places ``num_candidates`` points on it (360, one per degree, in the paper),
scores every feasible point with ``G = alpha * heading + beta * dist`` (eqs. 3-6, the fuzzy
beta of eq. 4 and the normalisation of eq. 5, :func:`~apf_dwa_planner.core.escape.
evaluate_candidates`), moves to the best one, and repeats "until robot escapes from local
minima"; then APF takes over again. :class:`PaperEscape` does exactly that and nothing more:
no memory of where it has been, no sweep, no look-ahead.

Where the paper is silent
-------------------------
Feasible point
    The point keeps ``safety_margin`` from every obstacle (by
    :data:`~apf_dwa_planner.core.geometry.TIE` more, like every new point of the planner),
    stays inside ``world_bounds``, and the step to it passes the rectangle test of Section IV
    (the blocked arcs of the step; the chosen step is confirmed by the exact test).
heading and dist
    ``heading = 180 - theta`` with theta the angle between the motion to the point (l1) and
    the line from the point to the goal (l2), in degrees; ``dist`` the point's distance to
    the nearest obstacle surface, clamped at ``dist_max`` (see
    :mod:`~apf_dwa_planner.core.escape`).
Escaped
    The robot has escaped once the total potential U = U_att + U_rep at its new point is
    below U at the local minimum. A point of lower potential lies outside the basin of the
    minimum, so APF, which descends U, does not slide back into it. This is the smallest
    rule that ends an escape without adding memory: it compares with one number, the
    potential where the escape began.
Cycles
    The score has no memory, so the robot can come back to where it was and repeat itself.
    When a step of an escape returns within ``step_size / 2`` of a point the same escape
    already visited, or when APF leads the robot back within ``step_size / 2`` of a local
    minimum it already escaped from, the plan ends ``NO_VALID_PATH`` with a message that says
    that the paper's escape cycles, and where. Nothing else stops it but ``max_iterations``
    and ``timeout``. In deep traps (a U whose pocket holds the minimum) this is what
    happens: the paper's method does not get out of them, and the planner reports it.
"""

from __future__ import annotations

import math
from typing import Dict, List, Optional, Tuple

from apf_dwa_planner.core.apf import ApfWalker
from apf_dwa_planner.core.apf import Run
from apf_dwa_planner.core.apf import Stop
from apf_dwa_planner.core.escape import arcs_mask
from apf_dwa_planner.core.escape import evaluate_candidates
from apf_dwa_planner.core.escape import heading_degrees
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.ledger import Failure
from apf_dwa_planner.core.ledger import xy
from apf_dwa_planner.core.result import Fallback
from apf_dwa_planner.core.result import PlanStatus
from apf_dwa_planner.core.result import Route
from apf_dwa_planner.core.strategy import EscapeRecord
import numpy as np

Cell = Tuple[int, int]


class PaperEscape:
    """
    Section III.B: move to the best-scored point of the escape circle until escaped.

    Parameters
    ----------
    walker : ApfWalker
        The walk it escapes for (one escape object per plan).

    """

    route: Route = 'paper'
    fallback: Fallback = ''

    def __init__(self, walker: ApfWalker) -> None:
        self.walker = walker
        directions = np.array(walker.directions, dtype=np.complex128)
        self.offsets: ComplexArray = walker.step * directions
        self.minima: List[complex] = []        # the local minima escaped so far

    def arrived(self) -> bool:
        """Return ``False``: the raw path stays what the walk did."""
        return False

    def best_point(self, q: complex) -> Optional[complex]:
        """
        Return the feasible candidate around ``q`` with the highest score G (eqs. 3-6).

        Ties go to the smallest angle (the first in :func:`numpy.argmax`); a candidate whose
        step the exact test refuses (a tie with the margin) gives way to the next best.

        Parameters
        ----------
        q : complex
            The robot, in m.

        Returns
        -------
        complex or None
            The point, ``None`` when no candidate is feasible.

        """
        walker = self.walker
        obstacle_arcs, wall_arcs = walker.arcs(q)
        feasible = ~arcs_mask(obstacle_arcs + wall_arcs, walker.num_candidates)
        candidates = q + self.offsets
        dist = walker.field.clearances(candidates)
        score = evaluate_candidates(heading_degrees(self.offsets, walker.goal - candidates),
                                    dist, feasible, walker.config.dist_max)
        while True:
            k = int(np.argmax(score))
            if score[k] == -math.inf:
                return None
            point = complex(candidates[k])
            if walker.segment_clear(q, point):
                return point
            score[k] = -math.inf

    def escape(self, record: EscapeRecord) -> Optional[Run]:
        """Move to best-scored points until the potential is below the minimum's."""
        walker, path = self.walker, self.walker.path
        half = walker.half_step
        start = walker.q
        for minimum in self.minima:
            if abs(minimum - start) < half:
                raise Failure(PlanStatus.NO_VALID_PATH,
                              f"no path: the paper's escape cycles: APF led back to the local "
                              f'minimum at {xy(minimum)}, escaped from before, '
                              f'{abs(walker.goal - start):.3f} m from the goal; '
                              f'{path.closest()}')
        self.minima.append(start)
        floor = walker.potential(start)
        visited: Dict[Cell, List[complex]] = {}
        self._visit(visited, start)
        while True:
            path.check_time()
            if walker.try_arrive():
                return None
            q = walker.q
            new = self.best_point(q)
            if new is None:
                raise Failure(PlanStatus.NO_VALID_PATH,
                              f'no path: no point of the escape circle around {xy(q)} keeps '
                              f'safety_margin = {walker.margin:g} m; {path.closest()}')
            again = self._revisit(visited, new)
            if again is not None:
                raise Failure(PlanStatus.NO_VALID_PATH,
                              f"no path: the paper's escape cycles: from the local minimum at "
                              f'{xy(start)} the best-scored point leads back to {xy(again)} '
                              f'after {len(path) - 1 - record.start} escape steps (the score '
                              f'G has no memory); {path.closest()}')
            path.append(new)
            self._visit(visited, new)
            if walker.potential(new) < floor:
                record.end = len(path) - 1
                return [], Stop.LIMIT              # escaped: APF resumes here

    def _key(self, p: complex) -> Cell:
        step = self.walker.step
        return math.floor(p.real / step), math.floor(p.imag / step)

    def _visit(self, visited: Dict[Cell, List[complex]], p: complex) -> None:
        visited.setdefault(self._key(p), []).append(p)

    def _revisit(self, visited: Dict[Cell, List[complex]], p: complex) -> Optional[complex]:
        """Return a visited point within half a step of ``p``, or ``None``."""
        half = self.walker.half_step
        row, col = self._key(p)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                for point in visited.get((row + dr, col + dc), ()):
                    if abs(point - p) < half:
                        return point
        return None
