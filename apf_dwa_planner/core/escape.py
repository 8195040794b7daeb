"""
DWA-style evaluation of escape candidates at a local minimum (Section III.B, eqs. 3-6).

At a local minimum the robot scores ``num_candidates`` points on the circle of radius
``step_size`` around itself and moves to the best feasible one.
"""

from __future__ import annotations

from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import FloatArray
import numpy as np
import numpy.typing as npt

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
    return 1.0 + (heading > 45.0) + (heading > 90.0) + (heading > 135.0)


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
