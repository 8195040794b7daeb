"""
The escape circle of Section III.B: its candidates, their score (eqs. 3-6) and the scan.

At a local minimum the paper scores ``num_candidates`` points on the circle of radius
``step_size`` around the robot with ``G = alpha * heading + beta * dist`` and moves to the
best one. The planner keeps that circle and that score for the choice it makes at the
obstacle (which way to turn, :func:`turning_side`), then follows the obstacle's boundary by
scanning the same circle for its first free candidate (:func:`first_free`). Directions are
angles in rad, counter-clockwise from +x; candidate ``k`` lies at ``2 pi k / num_candidates``.
"""

from __future__ import annotations

import functools
import math
from typing import cast, List, Optional, Sequence, Tuple

from apf_dwa_planner.core.field import Arc
from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import FloatArray
import numpy as np
import numpy.typing as npt

TWO_PI = 2.0 * math.pi

ARC_SLACK = 1e-6
"""Angle in rad by which every blocked arc is widened: a direction outside the widened arcs
keeps the margin by about ``1e-6`` times the distance to the obstacle, far beyond rounding
(the arcs' formulas lose at most about 1e-8 rad near tangency), and far below the candidates'
spacing (1 degree is 1.7e-2 rad)."""

ALPHA = 1.0
"""Weight alpha of the heading term, fixed to 1 by the paper (Section III.B)."""


def candidate_directions(num_candidates: int) -> FloatArray:
    """
    Return unit vectors to the candidate points, one every ``2 pi / num_candidates``.

    The first candidate lies along +x and the angles grow counter-clockwise, so ties in the
    score are broken towards the smallest angle (``numpy.argmax`` takes the first).

    Parameters
    ----------
    num_candidates : int
        Number of points on the circle (360 in the paper: one per degree).

    Returns
    -------
    ndarray, shape (num_candidates, 2)
        Unit vectors.

    """
    angles = np.arange(num_candidates) * (2.0 * np.pi / num_candidates)
    return np.stack([np.cos(angles), np.sin(angles)], axis=1)


def heading_score(q: FloatArray, candidates: FloatArray, goal: FloatArray) -> FloatArray:
    """
    ``heading = 180 - theta`` in degrees (Section III.B, Fig. 5).

    The paper's lines l1 and l2 are not given beyond Fig. 5; as in the DWA of Fox et al.
    we take l1 as the direction of motion (from ``q`` to the candidate) and l2 as the
    direction from the candidate to the goal, so moving straight at the goal scores 180 and
    straight away scores 0. A candidate on the goal scores 180.

    Parameters
    ----------
    q : ndarray, shape (2,)
        Current robot position in m.
    candidates : ndarray, shape (K, 2)
        Candidate points in m.
    goal : ndarray, shape (2,)
        Goal in m.

    Returns
    -------
    ndarray, shape (K,)
        Heading scores in degrees, in [0, 180].

    """
    motion = (candidates[:, 0] - q[0]) + 1j * (candidates[:, 1] - q[1])
    to_goal = (goal[0] - candidates[:, 0]) + 1j * (goal[1] - candidates[:, 1])
    return heading_degrees(motion, to_goal)


def heading_degrees(motion: npt.NDArray[np.complex128], to_goal: npt.NDArray[np.complex128]
                    ) -> FloatArray:
    """
    ``180 - theta`` from complex direction vectors, the kernel of :func:`heading_score`.

    Parameters
    ----------
    motion : ndarray of complex, shape (K,)
        Line l1 as ``dx + 1j * dy``: from the robot to each candidate, in m.
    to_goal : ndarray of complex, shape (K,)
        Line l2: from each candidate to the goal, in m (0 on the goal).

    Returns
    -------
    ndarray, shape (K,)
        Heading scores in degrees, in [0, 180]; 180 where ``to_goal`` is 0.

    """
    # arg(l2 * conj(l1)) is the signed angle from l1 to l2; angle(0) is 0, so 180 on goal.
    theta = np.abs(np.angle(to_goal * np.conj(motion), deg=True))
    return 180.0 - theta


def fuzzy_beta(heading: FloatArray) -> FloatArray:
    """
    Weight beta of the dist term from the heading, the fuzzy table of eq. (4).

    4 above 135 degrees, 3 above 90, 2 above 45, 1 otherwise. The paper lists the last
    row as ``heading > 0``; a heading of exactly 0 (straight away from the goal) also gets
    1, so every candidate has a weight.

    Parameters
    ----------
    heading : ndarray, shape (K,)
        Heading scores in degrees (before normalisation).

    Returns
    -------
    ndarray, shape (K,)
        beta values.

    """
    return np.asarray(1.0 + (heading > 45.0) + (heading > 90.0) + (heading > 135.0),
                      dtype=np.float64)


def evaluate_candidates(heading: FloatArray, dist: FloatArray, feasible: BoolArray,
                        dist_max: float) -> FloatArray:
    """
    Score G of eq. (6) for every candidate; ``-inf`` for infeasible ones.

    ``dist`` is clamped at ``dist_max`` (eq. 3), beta is taken from the raw heading
    (eq. 4), then heading and dist are normalised by their sums over the feasible
    candidates (eq. 5) and combined as ``G = alpha * heading + beta * dist`` (eq. 6) with
    ``alpha = 1``.

    Parameters
    ----------
    heading : ndarray, shape (K,)
        Heading scores in degrees (:func:`heading_score`).
    dist : ndarray, shape (K,)
        Distance in m from each candidate to the closest obstacle surface.
    feasible : ndarray of bool, shape (K,)
        Which candidates may be chosen.
    dist_max : float
        Clamp of the dist term in m.

    Returns
    -------
    ndarray, shape (K,)
        Scores; the best candidate is ``argmax``.

    """
    clamped = np.minimum(dist, dist_max)
    beta = fuzzy_beta(heading)
    heading_sum = float(np.dot(heading, feasible))
    dist_sum = float(np.dot(clamped, feasible))
    score = (ALPHA / heading_sum if heading_sum > 0.0 else 0.0) * heading
    if dist_sum > 0.0:
        score += beta * clamped * (1.0 / dist_sum)
    return np.where(feasible, score, -np.inf)


def wrap_angle(angle: float) -> float:
    """Return ``angle`` wrapped into [-pi, pi) rad."""
    return (angle + math.pi) % TWO_PI - math.pi


def blocked_by(arcs: Sequence[Arc], angle: float) -> Optional[Arc]:
    """
    Return the first arc that contains the direction ``angle``, or ``None`` when it is free.

    Parameters
    ----------
    arcs : sequence of (float, float)
        Open arcs (centre, half-width) in rad, widened by :data:`ARC_SLACK`.
    angle : float
        Direction in rad.

    Returns
    -------
    (float, float) or None
        The blocking arc.

    """
    for arc in arcs:
        offset = (angle - arc[0] + math.pi) % TWO_PI - math.pi       # wrap_angle, inlined
        if abs(offset) < arc[1] + ARC_SLACK:
            return arc
    return None


def first_free(arcs: Sequence[Arc], start: float, turn: int, num_candidates: int
               ) -> Optional[int]:
    """
    Index of the first candidate outside every arc, scanning from ``start`` by ``turn``.

    The scan starts at the candidate at or next after ``start`` in the scan direction
    (counter-clockwise for ``turn = +1``, clockwise for ``-1``) and jumps over blocked arcs,
    so its cost grows with the number of arcs, not of candidates.

    Parameters
    ----------
    arcs : sequence of (float, float)
        Open blocked arcs (centre, half-width) in rad.
    start : float
        Direction in rad where the scan begins.
    turn : {+1, -1}
        Scan direction.
    num_candidates : int
        Candidates on the circle.

    Returns
    -------
    int or None
        The candidate index in ``[0, num_candidates)``, or ``None`` when every candidate is
        blocked.

    """
    spacing = TWO_PI / num_candidates
    position = start / spacing
    k = math.ceil(position) if turn > 0 else math.floor(position)
    travelled = 0
    while travelled <= num_candidates:
        # The test of blocked_by, inlined: the offset of the first arc that holds the
        # candidate is wrap_angle(angle - centre), which the jump needs.
        angle = k * spacing
        for centre, half_width in arcs:
            offset = (angle - centre + math.pi) % TWO_PI - math.pi
            half_width += ARC_SLACK
            if abs(offset) < half_width:
                break
        else:
            return k % num_candidates
        if half_width >= math.pi:
            return None
        # Jump to the first candidate strictly beyond the arc's edge in the scan direction.
        edge = (half_width - offset) if turn > 0 else (half_width + offset)
        jump = math.floor(edge / spacing) + 1
        if jump < 1:
            jump = 1
        k += turn * jump
        travelled += jump
    return None


def first_blocked(arcs: Sequence[Arc], start: float, turn: int, span: float
                  ) -> Optional[float]:
    """
    Return the first blocked direction met turning from ``start`` by ``turn`` within ``span``.

    Parameters
    ----------
    arcs, start, turn
        As for :func:`first_free` (``start`` is where the turn begins).
    span : float
        Largest turn in rad.

    Returns
    -------
    float or None
        A direction inside a blocked arc (just past its edge), or ``None``.

    """
    best = None
    for centre, half_width in arcs:
        half_width += ARC_SLACK
        offset = wrap_angle(turn * (centre - start))       # how far ahead the centre lies
        if abs(offset) < half_width:
            return start                                   # already blocked
        reach = (offset - half_width) % TWO_PI              # turn to the arc's near edge
        if reach <= span and (best is None or reach < best):
            best = reach
    if best is None:
        return None
    return start + turn * (best + 1e-9)


@functools.lru_cache(maxsize=8)
def _candidate_angles(num_candidates: int) -> FloatArray:
    """Angles in rad of the candidates, a read-only array shared by every call."""
    angles: FloatArray = np.arange(num_candidates, dtype=np.float64) * (TWO_PI / num_candidates)
    angles.setflags(write=False)
    return angles


def arcs_mask(arcs: Sequence[Arc], num_candidates: int) -> BoolArray:
    """
    Which candidates lie inside some arc.

    Parameters
    ----------
    arcs : sequence of (float, float)
        Open blocked arcs (centre, half-width) in rad.
    num_candidates : int
        Candidates on the circle.

    Returns
    -------
    ndarray of bool, shape (num_candidates,)
        ``True`` where the candidate is blocked.

    """
    angles = _candidate_angles(num_candidates)
    if len(arcs) == 0:
        return np.zeros(num_candidates, dtype=bool)
    # All arcs at once, one row each: every element by the same IEEE operations as the
    # test of one arc (wrap_angle of the offset, the widened half-width), so the same mask.
    table = np.array(arcs, dtype=np.float64).reshape(-1, 2)
    offset = (angles[None, :] - table[:, :1] + math.pi) % TWO_PI - math.pi
    return cast(BoolArray, (np.abs(offset) < table[:, 1:] + ARC_SLACK).any(axis=0))


def turning_side(motion: npt.NDArray[np.complex128], to_goal: npt.NDArray[np.complex128],
                 clearance: FloatArray, feasible: BoolArray, dist_max: float,
                 goal_direction: complex) -> Tuple[int, int]:
    """
    Which way to turn at an obstacle: towards the candidate with the best score G.

    The paper's score of eqs. (3)-(6) is evaluated on the escape circle; the robot turns to
    the side of the goal direction on which the best feasible candidate lies. A best
    candidate exactly on the goal line (ahead or behind) turns left.

    Parameters
    ----------
    motion : ndarray of complex, shape (K,)
        Line l1 of every candidate: from the robot to it, in m.
    to_goal : ndarray of complex, shape (K,)
        Line l2: from every candidate to the goal, in m.
    clearance : ndarray, shape (K,)
        dist(x, y): clearance of every candidate in m.
    feasible : ndarray of bool, shape (K,)
        Which candidates may be chosen.
    dist_max : float
        Clamp of the dist term in m.
    goal_direction : complex
        Direction from the robot to the goal (any length).

    Returns
    -------
    turn : int
        +1 to turn left (counter-clockwise, the obstacle then on the right), -1 to turn right.
    best : int
        Index of the best candidate (argmax of G; the first one on ties).

    """
    score = evaluate_candidates(heading_degrees(motion, to_goal), clearance, feasible,
                                dist_max)
    best = int(np.argmax(score))
    cross = (goal_direction.conjugate() * complex(motion[best])).imag
    return (1 if cross >= 0.0 else -1), best


def directions_list(num_candidates: int) -> List[complex]:
    """Return the candidates' unit vectors as complex numbers (rows of candidate_directions)."""
    d = candidate_directions(num_candidates)
    return (d[:, 0] + 1j * d[:, 1]).tolist()


def border_arcs(q: complex, length: float, bounds: Optional[Tuple[float, float, float, float]]
                ) -> List[Arc]:
    """
    Directions in which a step of ``length`` from ``q`` would leave the world rectangle.

    Parameters
    ----------
    q : complex
        Robot position in m, inside the rectangle.
    length : float
        Step length in m.
    bounds : tuple of float or None
        ``(xmin, ymin, xmax, ymax)`` in m; ``None`` for an unbounded world.

    Returns
    -------
    list of (float, float)
        Open arcs (centre, half-width) in rad; a step along an arc's edge ends on the border,
        which is inside.

    """
    if bounds is None:
        return []
    xmin, ymin, xmax, ymax = bounds
    x, y = q.real, q.imag
    if (xmax - x >= length and y - ymin >= length and x - xmin >= length
            and ymax - y >= length):
        return []           # every room of the loop below is at least the step: no arc
    arcs = []
    for room, centre in ((xmax - q.real, 0.0), (q.imag - ymin, -0.5 * math.pi),
                         (q.real - xmin, math.pi), (ymax - q.imag, 0.5 * math.pi)):
        if room < length:
            arcs.append((centre, math.acos(max(-1.0, room / length))))
    return arcs
