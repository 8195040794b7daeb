"""
Tests of the escape score of Section III.B (apf_dwa_planner.core.escape, eqs. 3-6).

The expected scores are worked out by hand in the tests. The fuzzy beta table (4) uses
strict '>' as printed in the paper, so each boundary belongs to the lower row:
heading 0 -> 1, 45 -> 1, 90 -> 2, 135 -> 3 and 180 -> 4.
"""

import math

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.escape import ALPHA
from apf_dwa_planner.core.escape import candidate_directions
from apf_dwa_planner.core.escape import evaluate_candidates
from apf_dwa_planner.core.escape import fuzzy_beta
from apf_dwa_planner.core.escape import heading_score
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.scenes import BUILTIN_SCENES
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
    G of eqs. (3)-(6), written out independently of the core (for the planner check).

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


ESCAPE_SCENES = ['collinear', 'potential_well', 'u_trap', 'narrow_gap', 'goal_enclosed_near',
                 'paper_scene_1', 'paper_scene_4']


@pytest.mark.parametrize('name', ESCAPE_SCENES)
def test_escape_steps_are_the_best_candidates(name):
    """
    Every forward escape step of a plan goes to an argmax of G among feasible candidates.

    At each escape step the 360 candidates on the circle of radius step_size are scored by
    an independent implementation; feasible means a clearance >= safety_margin, inside the
    world, a segment passing the rectangle test and not within step_size of a point an
    escape has stood on so far (the documented tabu), and two steps from the older ones where
    some candidate can (the lane spacing). Steps back onto an earlier point (the
    documented backtracking out of a dead end) and the final step onto the goal are skipped.
    """
    scene = BUILTIN_SCENES[name]
    config = PlannerConfig(world_bounds=scene.world_bounds)
    result = plan(scene.start, scene.goal, scene.obstacles, config)
    assert result.success and result.escapes
    raw = result.raw_path
    obstacles = scene.obstacles
    xmin, ymin, xmax, ymax = scene.world_bounds
    angles = np.arange(360) * (2.0 * math.pi / 360)
    circle = config.step_size * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    checked = 0
    for escape in result.escapes:
        for k in range(escape.start_index, escape.end_index):
            if k + 1 == len(raw) - 1:
                continue                      # arrival onto the goal
            earlier = raw[:k + 1]
            if np.any(np.all(earlier == raw[k + 1], axis=1)):
                continue                      # a step back out of a dead end
            stood = [j for e in result.escapes if e.start_index <= k
                     for j in range(e.start_index, min(e.end_index, k) + 1)]
            explored = raw[stood]
            q = raw[k]
            candidates = q + circle
            clearance = np.min(np.hypot(candidates[:, None, 0] - obstacles[:, 0],
                                        candidates[:, None, 1] - obstacles[:, 1])
                               - obstacles[:, 2], axis=1)
            gap = np.min(np.hypot(candidates[:, None, 0] - explored[:, 0],
                                  candidates[:, None, 1] - explored[:, 1]), axis=1)
            inside = ((candidates[:, 0] >= xmin) & (candidates[:, 0] <= xmax)
                      & (candidates[:, 1] >= ymin) & (candidates[:, 1] <= ymax))
            feasible = ((clearance >= config.safety_margin) & inside
                        & (gap >= config.step_size * (1 - 1e-6)))
            feasible &= segments_clear(q, candidates, obstacles, config.safety_margin)
            # Lane spacing: keep two steps from escape points older than the last four path
            # points, wherever some feasible candidate can.
            older = raw[[j for j in stood if j < k + 1 - 4]]
            if len(older):
                lane_gap = np.min(np.hypot(candidates[:, None, 0] - older[:, 0],
                                           candidates[:, None, 1] - older[:, 1]), axis=1)
                spaced = feasible & (lane_gap >= 2.0 * config.step_size)
                if spaced.any():
                    feasible = spaced
            score = independent_score(q, candidates, scene.goal, obstacles, feasible,
                                      config.dist_max)
            chosen = int(np.argmin(np.hypot(*(candidates - raw[k + 1]).T)))
            assert np.hypot(*(candidates[chosen] - raw[k + 1])) < 1e-9, (name, k)
            assert feasible[chosen], (name, k)
            assert score[chosen] >= np.max(score) - 1e-9, (name, k)
            checked += 1
    assert checked >= len(result.escapes)


@pytest.mark.parametrize('name', ['collinear', 'potential_well', 'u_trap', 'narrow_gap'])
def test_escape_steps_are_feasible(name):
    """Every escape step is step_size long and keeps the safety margin."""
    scene = BUILTIN_SCENES[name]
    config = PlannerConfig(world_bounds=scene.world_bounds)
    result = plan(scene.start, scene.goal, scene.obstacles, config)
    assert result.success and result.escapes
    raw = result.raw_path
    for escape in result.escapes:
        assert 0 <= escape.start_index < escape.end_index < len(raw)
        assert escape.steps == escape.end_index - escape.start_index
        np.testing.assert_array_equal(escape.point, raw[escape.start_index])
        assert escape.reason in ('zero_force', 'oscillation', 'blocked')
        for i in range(escape.start_index, escape.end_index):
            step = np.hypot(*(raw[i + 1] - raw[i]))
            assert step <= max(config.step_size, config.goal_tolerance) + 1e-9
        pts = raw[escape.start_index:escape.end_index + 1]
        clearance = np.min(np.hypot(pts[:, None, 0] - scene.obstacles[:, 0],
                                    pts[:, None, 1] - scene.obstacles[:, 1])
                           - scene.obstacles[:, 2], axis=1)
        assert np.all(clearance >= config.safety_margin - 1e-9)
