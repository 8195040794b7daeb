"""
Tests of the escape circle of Section III.B (apf_dwa_planner.core.escape).

The score G of eqs. (3)-(6) is worked out by hand. The fuzzy beta table (4) uses strict '>'
as printed in the paper, so each boundary belongs to the lower row: heading 0 -> 1, 45 -> 1,
90 -> 2, 135 -> 3 and 180 -> 4. The scan of the circle (blocked arcs, first free candidate)
is checked against brute force over the candidates. The escape's rules along real plans are
in test_core_boundary.py.
"""

import math

from apf_dwa_planner.core.escape import ALPHA
from apf_dwa_planner.core.escape import ARC_SLACK
from apf_dwa_planner.core.escape import arcs_mask
from apf_dwa_planner.core.escape import blocked_by
from apf_dwa_planner.core.escape import border_arcs
from apf_dwa_planner.core.escape import candidate_directions
from apf_dwa_planner.core.escape import evaluate_candidates
from apf_dwa_planner.core.escape import first_blocked
from apf_dwa_planner.core.escape import first_free
from apf_dwa_planner.core.escape import fuzzy_beta
from apf_dwa_planner.core.escape import heading_score
from apf_dwa_planner.core.escape import turning_side
from apf_dwa_planner.core.escape import wrap_angle
from apf_dwa_planner.core.obstacles import DiscField
import numpy as np
import pytest


@pytest.mark.parametrize('heading, beta', [
    (0.0, 1.0),            # "heading > 0" is the paper's last row; 0 also gets 1
    (1e-9, 1.0),
    (30.0, 1.0),
    (45.0, 1.0),           # boundary: not > 45, so still 1
    (45.000001, 2.0),
    (60.0, 2.0),
    (90.0, 2.0),           # boundary: not > 90
    (90.000001, 3.0),
    (120.0, 3.0),
    (135.0, 3.0),          # boundary: not > 135
    (135.000001, 4.0),
    (170.0, 4.0),
    (180.0, 4.0),
])
def test_fuzzy_beta_table(heading, beta):
    """Eq. (4) with strict '>' (each boundary falls to the lower weight)."""
    assert fuzzy_beta(np.array([heading])).tolist() == [beta]


def test_alpha_is_one():
    """The paper fixes alpha = 1."""
    assert ALPHA == 1.0


def test_evaluate_candidates_hand_computed():
    """
    Four feasible candidates and one infeasible one, G of eq. (6) worked out by hand.

    heading = 180, 100, 45, 135 (feasible) and 170 (infeasible); dist = 0.5, 3.0 (clamped
    to dist_max = 2), 1.0, 0.5 and 1.5 (infeasible).
    beta = 4, 3, 1, 3 (eq. 4; 135 is not > 135).
    Sums over the feasible candidates only: heading 460, clamped dist 4.0.
    G = heading / 460 + beta * dist / 4:
      c0 = 180/460 + 4 * 0.5/4 = 9/23 + 1/2
      c1 = 100/460 + 3 * 2/4   = 5/23 + 3/2
      c2 = 45/460  + 1 * 1/4   = 9/92 + 1/4
      c3 = 135/460 + 3 * 0.5/4 = 27/92 + 3/8
      c4 = -inf
    """
    heading = np.array([180.0, 100.0, 45.0, 135.0, 170.0])
    dist = np.array([0.5, 3.0, 1.0, 0.5, 1.5])
    feasible = np.array([True, True, True, True, False])
    score = evaluate_candidates(heading, dist, feasible, dist_max=2.0)
    expected = [9 / 23 + 1 / 2, 5 / 23 + 3 / 2, 9 / 92 + 1 / 4, 27 / 92 + 3 / 8]
    np.testing.assert_allclose(score[:4], expected, rtol=1e-12)
    assert score[4] == -math.inf
    assert int(np.argmax(score)) == 1


def test_infeasible_candidates_excluded_from_the_sums():
    """
    An infeasible candidate with a huge heading and dist neither wins nor shifts the sums.

    Feasible: heading 90, 45 and dist 1, 1 -> sums 135 and 2.
    G0 = 90/135 + 2 * 1/2 = 2/3 + 1; G1 = 45/135 + 1 * 1/2 = 1/3 + 1/2.
    Were the infeasible candidate (180, 2) counted, the sums would be 315 and 4.
    """
    heading = np.array([90.0, 180.0, 45.0])
    dist = np.array([1.0, 50.0, 1.0])
    feasible = np.array([True, False, True])
    score = evaluate_candidates(heading, dist, feasible, dist_max=2.0)
    np.testing.assert_allclose(score[[0, 2]], [2 / 3 + 1.0, 1 / 3 + 0.5], rtol=1e-12)
    assert score[1] == -math.inf
    assert int(np.argmax(score)) == 0


def test_dist_clamped_at_dist_max():
    """Check that dist beyond dist_max scores as dist_max: 2.0, 7.0 and 1e9 tie (max 2)."""
    heading = np.array([100.0, 100.0, 100.0, 100.0])
    dist = np.array([2.0, 7.0, 1e9, 1.0])
    score = evaluate_candidates(heading, dist, np.ones(4, bool), dist_max=2.0)
    # sums: heading 400, clamped dist 7; beta = 3 for heading 100.
    np.testing.assert_allclose(score, [0.25 + 3 * 2 / 7] * 3 + [0.25 + 3 * 1 / 7], rtol=1e-12)
    score = evaluate_candidates(heading, dist, np.ones(4, bool), dist_max=0.5)
    np.testing.assert_allclose(score, [0.25 + 3 * 0.25] * 4, rtol=1e-12)


def test_no_feasible_candidate_scores_all_minus_inf():
    """With nothing feasible every score is -inf (no NaN from empty sums)."""
    score = evaluate_candidates(np.array([10.0, 20.0]), np.array([1.0, 2.0]),
                                np.zeros(2, bool), dist_max=2.0)
    assert score.tolist() == [-math.inf, -math.inf]


def test_zero_heading_sum_gives_finite_scores():
    """All feasible headings 0 (straight away): the heading term is 0, dist decides."""
    score = evaluate_candidates(np.array([0.0, 0.0]), np.array([0.5, 1.5]),
                                np.ones(2, bool), dist_max=2.0)
    np.testing.assert_allclose(score, [0.25, 0.75], rtol=1e-12)


@pytest.mark.parametrize('q, candidate, goal, expected', [
    ((0.0, 0.0), (0.1, 0.0), (5.0, 0.0), 180.0),     # straight at the goal
    ((0.0, 0.0), (-0.1, 0.0), (5.0, 0.0), 0.0),      # straight away
    ((0.0, 0.0), (1.0, 0.0), (1.0, 5.0), 90.0),      # goal perpendicular to the motion
    ((0.0, 0.0), (1.0, 0.0), (1.0, -5.0), 90.0),     # ... on the other side
    ((0.0, 0.0), (1.0, 0.0), (2.0, 1.0), 135.0),     # 45 degrees off
    ((0.0, 0.0), (1.0, 0.0), (0.0, 1.0), 45.0),      # 135 degrees off
    ((2.0, 3.0), (2.0, 3.1), (2.0, 3.1), 180.0),     # the candidate is the goal
])
def test_heading_score_known_geometry(q, candidate, goal, expected):
    """Check heading = 180 - theta, theta between the motion and candidate -> goal."""
    value = heading_score(np.array(q), np.array([candidate]), np.array(goal))
    assert value.shape == (1,)
    assert value[0] == pytest.approx(expected, abs=1e-9)


def test_candidate_directions():
    """360 unit vectors one degree apart, counter-clockwise from +x."""
    d = candidate_directions(360)
    assert d.shape == (360, 2)
    np.testing.assert_allclose(np.hypot(*d.T), 1.0, rtol=1e-12)
    np.testing.assert_allclose(d[0], [1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(d[90], [0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(d[1], [math.cos(math.radians(1)), math.sin(math.radians(1))],
                               atol=1e-12)
    assert candidate_directions(8).shape == (8, 2)


def independent_score(q, candidates, goal, obstacles, feasible, dist_max):
    """
    G of eqs. (3)-(6), written out independently of the core.

    theta comes from the arccos of the normalised dot product (the core uses arctan2).
    """
    motion = candidates - q
    to_goal = goal - candidates
    cos_theta = (np.sum(motion * to_goal, axis=1)
                 / (np.hypot(*motion.T) * np.hypot(*to_goal.T)))
    heading = 180.0 - np.degrees(np.arccos(np.clip(cos_theta, -1.0, 1.0)))
    dist = np.min(np.hypot(candidates[:, None, 0] - obstacles[:, 0],
                           candidates[:, None, 1] - obstacles[:, 1]) - obstacles[:, 2], axis=1)
    dist = np.minimum(dist, dist_max)
    beta = np.select([heading > 135, heading > 90, heading > 45], [4.0, 3.0, 2.0], 1.0)
    score = heading / heading[feasible].sum() + beta * dist / dist[feasible].sum()
    return np.where(feasible, score, -np.inf)


# --- the scan of the circle ------------------------------------------------------------------

SPACING = 2.0 * math.pi / 360


@pytest.mark.parametrize('angle, expected', [
    (0.0, 0.0), (math.pi, -math.pi), (-math.pi, -math.pi), (3.0 * math.pi, -math.pi),
    (0.5, 0.5), (2.0 * math.pi + 0.5, 0.5), (-2.0 * math.pi - 0.5, -0.5),
])
def test_wrap_angle(angle, expected):
    """Angles wrap into [-pi, pi)."""
    assert wrap_angle(angle) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize('arcs, start, turn, expected', [
    ([], 0.3, 1, math.ceil(0.3 / SPACING)),               # nothing blocked: the next candidate
    ([], 0.3, -1, math.floor(0.3 / SPACING)),
    ([(0.0, 0.5)], 0.0, 1, 29),                            # 0.5 rad = 28.6 deg -> candidate 29
    ([(0.0, 0.5)], 0.0, -1, 331),
    ([(0.0, 0.5), (0.8, 0.4)], 0.0, 1, 69),                # chained arcs end at 1.2 rad
    ([(0.0, 0.5), (0.8, 0.4)], 0.0, -1, 331),              # the other way only the first
    ([(math.pi, 0.1)], math.pi, 1, 186),                   # across the wrap at pi
    ([(0.0, math.radians(10.0))], 0.0, 1, 11),             # an edge on a candidate is skipped
])
def test_first_free_hand_cases(arcs, start, turn, expected):
    """The first candidate outside every (open, slightly widened) arc in the scan order."""
    assert first_free(arcs, start, turn, 360) == expected


def test_first_free_fully_blocked():
    """Overlapping arcs that cover the circle leave no candidate."""
    arcs = [(k * 1.0, 0.6) for k in range(7)]
    assert first_free(arcs, 0.0, 1, 360) is None
    assert first_free([(0.0, math.pi)], 0.0, -1, 360) is None


def test_first_free_matches_brute_force():
    """Against a scan over all 360 candidates in order, for random arcs."""
    rng = np.random.default_rng(5)
    angles = np.arange(360) * SPACING
    for _ in range(300):
        arcs = [(rng.uniform(-4, 4), rng.uniform(0.0, 0.9)) for _ in range(rng.integers(0, 5))]
        start = rng.uniform(-4.0, 4.0)
        turn = int(rng.choice([-1, 1]))
        blocked = arcs_mask(arcs, 360)
        first = math.ceil(start / SPACING) if turn > 0 else math.floor(start / SPACING)
        order = [(first + turn * i) % 360 for i in range(360)]
        expected = next((k for k in order if not blocked[k]), None)
        assert first_free(arcs, start, turn, 360) == expected
        for k in range(0, 360, 7):
            assert (blocked_by(arcs, angles[k]) is not None) == blocked[k]


def test_first_blocked():
    """Turning from a free direction, the first blocked one is just past an arc's near edge."""
    arcs = [(1.0, 0.2), (-1.0, 0.3)]
    assert first_blocked(arcs, 0.0, 1, math.pi / 2) == pytest.approx(0.8, abs=1e-6)
    assert first_blocked(arcs, 0.0, -1, math.pi / 2) == pytest.approx(-0.7, abs=1e-6)
    assert first_blocked(arcs, 0.0, 1, 0.5) is None            # beyond the span
    assert first_blocked(arcs, 1.05, 1, 0.5) == 1.05           # already blocked


def test_border_arcs_are_the_steps_that_leave_the_world():
    """A candidate lies in a border arc exactly when its step ends outside the rectangle."""
    bounds = (0.0, 0.0, 10.0, 10.0)
    candidates = candidate_directions(360)
    rng = np.random.default_rng(2)
    points = [complex(0.03, 5.0), complex(9.95, 9.99), complex(5.0, 5.0), complex(0.0, 0.0)]
    points += [complex(*p) for p in rng.uniform(0.0, 0.2, (20, 2))]
    for q in points:
        arcs = border_arcs(q, 0.1, bounds)
        ends = np.array([q.real, q.imag]) + 0.1 * candidates
        outside = ((ends[:, 0] < 0) | (ends[:, 0] > 10) | (ends[:, 1] < 0) | (ends[:, 1] > 10))
        blocked = arcs_mask(arcs, 360)
        angles = np.arange(360) * SPACING
        # Away from the arcs' edges (within the slack) the two agree exactly.
        edge = np.zeros(360, dtype=bool)
        for centre, half_width in arcs:
            offset = np.abs((angles - centre + math.pi) % (2 * math.pi) - math.pi)
            edge |= np.abs(offset - half_width) < 2 * ARC_SLACK
        np.testing.assert_array_equal(blocked[~edge], outside[~edge])
    assert border_arcs(complex(5.0, 5.0), 0.1, None) == []


def capsule_blocked(q, direction, length, obstacles, margin):
    """Whether the step from q of ``length`` along ``direction`` comes within margin."""
    a = np.array([q.real, q.imag])
    b = a + length * np.array([math.cos(direction), math.sin(direction)])
    ab = b - a
    t = np.clip(((obstacles[:, :2] - a) @ ab) / (ab @ ab), 0.0, 1.0)
    closest = a + t[:, None] * ab
    dist = np.hypot(*(obstacles[:, :2] - closest).T)
    return bool(np.any(dist < obstacles[:, 2] + margin))


@pytest.mark.parametrize('seed', range(20))
def test_blocked_arcs_are_exact(seed):
    """A direction lies in a disc's arc exactly when that step breaks the margin."""
    rng = np.random.default_rng(seed)
    obstacles = np.column_stack([rng.uniform(-1, 1, (6, 2)), rng.uniform(0.05, 0.4, 6)])
    margin, length = rng.uniform(0.0, 0.3), rng.uniform(0.05, 0.8)
    field = DiscField(obstacles, reach=5.0, skin=1.0)
    q = complex(*rng.uniform(-1.5, 1.5, 2))
    field.update(q)
    if field.clearance(q) < margin:
        return                                       # the walk never stands there
    arcs = field.blocked_arcs(q, length, margin)
    for direction in np.linspace(-math.pi, math.pi, 720, endpoint=False):
        inside = any(abs(wrap_angle(direction - c)) < w for c, w in arcs)
        near_edge = any(abs(abs(wrap_angle(direction - c)) - w) < 1e-7 for c, w in arcs)
        if not near_edge:
            assert inside == capsule_blocked(q, direction, length, obstacles, margin), \
                (seed, direction)


def test_turning_side_hand_case():
    """
    The score picks the side of the goal line where the best feasible candidate lies.

    From the origin with the goal along +x, candidates within 60 degrees of +x are blocked
    and so are those within 80 degrees of -60 degrees (an obstacle reaching further down):
    the best free candidate, heading towards the goal, is the one just above +60 degrees.
    """
    num = 360
    directions = candidate_directions(num)
    motion = 0.1 * (directions[:, 0] + 1j * directions[:, 1])
    goal = 5.0 + 0j
    to_goal = goal - motion
    blocked = arcs_mask([(0.0, math.radians(60.0)), (math.radians(-60.0), math.radians(80.0))],
                        num)
    clearance = np.full(num, 1.0)
    turn, best = turning_side(motion, to_goal, clearance, ~blocked, 2.0, goal)
    assert turn == 1 and best == 61
    # The mirror image (every direction reflected in the goal line) turns right.
    turn, best = turning_side(motion.conjugate(), to_goal.conjugate(), clearance, ~blocked,
                              2.0, goal)
    assert turn == -1 and best == 61
