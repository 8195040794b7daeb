"""
Tests of apf_dwa_planner.core.forces: eqs. (1)-(2) and the classic repulsion.

Expected values are computed by hand in the tables (Table I gains: k_att = 5, k_rep = 15,
d_0 = 2 m, rho_0 = 2 m) and the forces are checked to be the negative gradients of the
potentials by central finite differences. The planner's steps are checked against
:func:`~apf_dwa_planner.core.forces.resultant_force` along real plans.
"""

import math

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
import apf_dwa_planner.core.apf as walk
from apf_dwa_planner.core.forces import attractive_force
from apf_dwa_planner.core.forces import attractive_potential
from apf_dwa_planner.core.forces import repulsive_force
from apf_dwa_planner.core.forces import repulsive_potential
from apf_dwa_planner.core.forces import resultant_force
from apf_dwa_planner.tools.scenes import BUILTIN_SCENES
import numpy as np
import pytest

K_ATT, K_REP, D_0, RHO_0 = 5.0, 15.0, 2.0, 2.0
GOAL = np.array([1.0, 2.0])


# --- attraction, eq. (2) -------------------------------------------------------------------

@pytest.mark.parametrize('offset, k_att, d_0, expected', [
    # At the goal the force vanishes.
    ((0.0, 0.0), K_ATT, D_0, (0.0, 0.0)),
    # Inside d_0: -k_att (q - q_g), magnitude k_att * dist.
    ((0.6, 0.8), K_ATT, D_0, (-3.0, -4.0)),
    ((-0.3, 0.0), K_ATT, D_0, (1.5, 0.0)),
    ((1.9999999, 0.0), K_ATT, D_0, (-9.9999995, 0.0)),
    # On d_0 both branches agree: magnitude k_att * d_0 = 10.
    ((-1.2, 1.6), K_ATT, D_0, (6.0, -8.0)),
    ((0.0, -2.0), K_ATT, D_0, (0.0, 10.0)),
    # Beyond d_0: constant magnitude k_att * d_0 = 10 towards the goal.
    ((2.0000001, 0.0), K_ATT, D_0, (-10.0, 0.0)),
    ((3.0, 4.0), K_ATT, D_0, (-6.0, -8.0)),
    ((0.0, -100.0), K_ATT, D_0, (0.0, 10.0)),
    ((-3000.0, -4000.0), K_ATT, D_0, (6.0, 8.0)),
    # Other gains: k_att = 2, d_0 = 0.5 -> magnitude 1 beyond, 2 * dist inside.
    ((3.0, 4.0), 2.0, 0.5, (-0.6, -0.8)),
    ((0.15, 0.2), 2.0, 0.5, (-0.3, -0.4)),
])
def test_attractive_force_table(offset, k_att, d_0, expected):
    """Direction towards the goal; magnitude k_att * dist inside d_0, k_att * d_0 beyond."""
    q = GOAL + np.array(offset)
    force = attractive_force(q, GOAL, k_att, d_0)
    assert force.shape == (1, 2)
    np.testing.assert_allclose(force[0], expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize('offset, expected', [
    ((0.0, 0.0), 0.0),
    ((0.6, 0.8), 2.5),               # k_att dist^2 / 2 = 5 * 1 / 2
    ((0.0, 2.0), 10.0),              # at d_0: k_att d_0^2 / 2
    ((3.0, 4.0), 40.0),              # k_att d_0 dist - k_att d_0^2 / 2 = 50 - 10
    ((0.0, -10.0), 90.0),            # 100 - 10
])
def test_attractive_potential_table(offset, expected):
    """Quadratic inside d_0 and the continuous conical branch beyond (documented form)."""
    value = attractive_potential(GOAL + np.array(offset), GOAL, K_ATT, D_0)
    assert value.shape == (1,)
    assert value[0] == pytest.approx(expected, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize('angle', np.linspace(0.0, 2.0 * np.pi, 7, endpoint=False))
@pytest.mark.parametrize('k_att, d_0', [(K_ATT, D_0), (0.7, 3.5), (20.0, 0.1)])
def test_attractive_potential_continuous_at_d0(angle, k_att, d_0):
    """U_att has no jump at d_0: both sides match k_att d_0^2 / 2 within the slope."""
    direction = np.array([math.cos(angle), math.sin(angle)])
    eps = 1e-9
    inner = attractive_potential(GOAL + direction * d_0 * (1.0 - eps), GOAL, k_att, d_0)[0]
    outer = attractive_potential(GOAL + direction * d_0 * (1.0 + eps), GOAL, k_att, d_0)[0]
    at = 0.5 * k_att * d_0 ** 2
    slope = k_att * d_0               # |grad U| at d_0
    assert abs(inner - at) <= 2.0 * slope * eps * d_0 + 1e-12
    assert abs(outer - at) <= 2.0 * slope * eps * d_0 + 1e-12


def numeric_gradient(function, q, h):
    """Central finite-difference gradient of a scalar field at points q, shape (K, 2)."""
    grad = np.zeros_like(q)
    for axis in range(2):
        step = np.zeros(2)
        step[axis] = h
        grad[:, axis] = (function(q + step) - function(q - step)) / (2.0 * h)
    return grad


def test_attractive_force_is_negative_gradient():
    """F_att = -grad U_att on both sides of d_0 (finite differences, 400 random points)."""
    rng = np.random.default_rng(11)
    q = GOAL + rng.uniform(-6.0, 6.0, (400, 2))
    dist = np.hypot(*(q - GOAL).T)
    q = q[np.abs(dist - D_0) > 1e-4]
    assert np.any(np.hypot(*(q - GOAL).T) < D_0) and np.any(np.hypot(*(q - GOAL).T) > D_0)
    grad = numeric_gradient(lambda p: attractive_potential(p, GOAL, K_ATT, D_0), q, 1e-6)
    np.testing.assert_allclose(attractive_force(q, GOAL, K_ATT, D_0), -grad,
                               rtol=1e-6, atol=1e-6)


# --- repulsion -----------------------------------------------------------------------------

OBSTACLE = np.array([[0.0, 0.0, 0.5]])
UNIT = np.array([0.6, 0.8])


@pytest.mark.parametrize('rho, magnitude', [
    # k_rep (1/rho - 1/rho_0) / rho^2 with k_rep = 15, rho_0 = 2.
    (0.1, 14250.0),                  # 15 * (10 - 0.5) / 0.01
    (0.5, 90.0),                     # 15 * (2 - 0.5) / 0.25
    (1.0, 7.5),                      # 15 * (1 - 0.5) / 1
    (1.5, 10.0 / 9.0),               # 15 * (1/6) / 2.25
    (1.999, 15.0 * (1.0 / 1.999 - 0.5) / 1.999 ** 2),
    # At and beyond rho_0 from the surface: no force.
    (2.0, 0.0),
    (2.001, 0.0),
    (3.0, 0.0),
    (50.0, 0.0),
])
def test_repulsive_force_table(rho, magnitude):
    """Zero beyond rho_0 from the surface; inside, the hand value pointing away."""
    q = UNIT * (0.5 + rho)
    force = repulsive_force(q, OBSTACLE, K_REP, RHO_0)
    assert force.shape == (1, 2)
    np.testing.assert_allclose(force[0], magnitude * UNIT, rtol=1e-9, atol=1e-12)
    if magnitude > 0.0:
        assert float(np.dot(force[0], UNIT)) > 0.0


def test_repulsive_force_points_away_inside_rho0():
    """For random points inside rho_0 the force is positive along centre -> q, else zero."""
    rng = np.random.default_rng(5)
    centre = np.array([3.0, -1.0])
    obstacle = np.array([[centre[0], centre[1], 0.8]])
    angles = rng.uniform(0.0, 2.0 * np.pi, 300)
    rho = rng.uniform(0.01, 4.0, 300)
    away = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    q = centre + away * (0.8 + rho)[:, None]
    force = repulsive_force(q, obstacle, K_REP, RHO_0)
    for f, u, r in zip(force, away, rho):
        if r < RHO_0:
            expected = K_REP * (1.0 / r - 1.0 / RHO_0) / r ** 2
            assert float(np.dot(f, u)) == pytest.approx(expected, rel=1e-9)
            assert abs(float(f[0] * u[1] - f[1] * u[0])) <= 1e-9 * expected
        else:
            assert f.tolist() == [0.0, 0.0]


def test_repulsive_force_summed_over_obstacles():
    """Two obstacles in range add their forces; one out of range adds nothing."""
    q = np.array([0.0, 0.0])
    obstacles = np.array([[1.5, 0.0, 0.5],     # rho = 1.0: 7.5 towards -x
                          [0.0, -2.0, 0.5],    # rho = 1.5: 10/9 towards +y
                          [10.0, 10.0, 0.5]])  # far beyond rho_0
    force = repulsive_force(q, obstacles, K_REP, RHO_0)
    np.testing.assert_allclose(force[0], [-7.5, 10.0 / 9.0], rtol=1e-12)
    rng = np.random.default_rng(9)
    many = np.column_stack([rng.uniform(0.0, 10.0, (30, 2)), rng.uniform(0.2, 1.0, 30)])
    points = rng.uniform(0.0, 10.0, (200, 2))
    outside = np.all(np.hypot(points[:, None, 0] - many[:, 0], points[:, None, 1] - many[:, 1])
                     - many[:, 2] > 0.05, axis=1)
    points = points[outside]
    total = repulsive_force(points, many, K_REP, RHO_0)
    parts = sum(repulsive_force(points, many[i:i + 1], K_REP, RHO_0) for i in range(len(many)))
    np.testing.assert_allclose(total, parts, rtol=1e-9, atol=1e-9)


def test_repulsive_potential_table_and_no_obstacles():
    """U_rep = k_rep / 2 (1/rho - 1/rho_0)^2 inside rho_0, 0 beyond, inf inside an obstacle."""
    values = repulsive_potential(np.array([UNIT * 1.5, UNIT * 3.0, UNIT * 0.2]), OBSTACLE,
                                 K_REP, RHO_0)
    assert values[0] == pytest.approx(7.5 * 0.25)     # rho = 1: 7.5 * (1 - 0.5)^2
    assert values[1] == 0.0                           # rho = 2.5 > rho_0
    assert values[2] == math.inf
    assert repulsive_potential(np.ones((3, 2)), np.zeros((0, 3)), K_REP, RHO_0).tolist() == \
        [0.0, 0.0, 0.0]
    assert repulsive_force(np.ones((3, 2)), np.zeros((0, 3)), K_REP, RHO_0).tolist() == \
        [[0.0, 0.0]] * 3


def test_repulsive_force_is_negative_gradient():
    """F_rep = -grad U_rep (summed over three obstacles) by central finite differences."""
    obstacles = np.array([[2.0, 2.0, 0.5], [4.0, 2.5, 1.0], [3.0, 5.0, 0.3]])
    rng = np.random.default_rng(13)
    q = rng.uniform(0.0, 7.0, (1500, 2))
    rho = (np.hypot(q[:, None, 0] - obstacles[:, 0], q[:, None, 1] - obstacles[:, 1])
           - obstacles[:, 2])
    keep = np.all(rho > 0.1, axis=1) & np.all(np.abs(rho - RHO_0) > 1e-3, axis=1)
    q = q[keep]
    assert len(q) > 300
    grad = numeric_gradient(lambda p: repulsive_potential(p, obstacles, K_REP, RHO_0), q, 1e-7)
    force = repulsive_force(q, obstacles, K_REP, RHO_0)
    assert np.any(np.hypot(*force.T) > 1.0)     # the sample does reach into the fields
    np.testing.assert_allclose(force, -grad, rtol=1e-4, atol=1e-5)


def test_resultant_is_sum():
    """F = F_att + F_rep, vectorised over positions (row K equals a single call)."""
    obstacles = np.array([[2.0, 2.0, 0.5], [4.0, 2.5, 1.0]])
    rng = np.random.default_rng(17)
    q = rng.uniform(-1.0, 8.0, (50, 2))
    goal = np.array([6.0, 6.0])
    total = resultant_force(q, goal, obstacles, K_ATT, K_REP, D_0, RHO_0)
    assert total.shape == (50, 2)
    np.testing.assert_allclose(
        total, attractive_force(q, goal, K_ATT, D_0)
        + repulsive_force(q, obstacles, K_REP, RHO_0), rtol=1e-12, atol=1e-12)
    for k in (0, 17, 49):
        np.testing.assert_allclose(
            resultant_force(q[k], goal, obstacles, K_ATT, K_REP, D_0, RHO_0)[0], total[k],
            rtol=1e-12, atol=1e-12)


def test_force_balance_collinear():
    """
    In front of an obstacle on the start-goal line the forces cancel at the hand point.

    Goal 5 m beyond the obstacle's centre (attraction 10, towards +x); repulsion of an
    obstacle of r = 0.5 equals 10 where 15 (1/rho - 1/2) / rho^2 = 10 (rho ~ 1.0); the
    resultant is zero there (the local minimum of Fig. 2).
    """
    obstacle = np.array([[5.0, 0.0, 0.5]])
    goal = np.array([10.0, 0.0])
    lo, hi = 0.01, 1.99                       # bisection on the hand formula
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if K_REP * (1.0 / mid - 1.0 / RHO_0) / mid ** 2 > K_ATT * D_0:
            lo = mid
        else:
            hi = mid
    q = np.array([5.0 - 0.5 - lo, 0.0])
    force = resultant_force(q, goal, obstacle, K_ATT, K_REP, D_0, RHO_0)[0]
    assert np.hypot(*force) < 1e-9
    assert force[1] == 0.0


# --- the planner's APF step ------------------------------------------------------------------

def apf_step_indices(result):
    """Return the i whose step raw[i] -> raw[i + 1] is an APF step (not escape, arrival)."""
    n = len(result.raw_path)
    escape_steps = set()
    for escape in result.escapes:
        escape_steps.update(range(escape.start_index, escape.end_index))
    last = n - 2                       # the final step onto the goal is the arrival step
    return [i for i in range(last) if i not in escape_steps]


def expected_step(q, goal, obstacles, config):
    """
    Return the documented APF step from q, with the forces of resultant_force.

    ``step_size`` along F(q); when F at the end of that step turns by more than 60 degrees
    from F(q) (the cosine below walk.CHATTER), along the bisector of the two directions,
    unless they are opposite.
    """
    def force(p):
        return resultant_force(p, goal, obstacles, config.k_att, config.k_rep, config.d_0,
                               config.rho_0)[0]

    first = force(q)
    first = first / np.hypot(*first)
    ahead = force(q + config.step_size * first)
    ahead = ahead / np.hypot(*ahead)
    bisector = first + ahead
    if first @ ahead < walk.CHATTER and np.hypot(*bisector) > walk.ZERO_FORCE:
        return q + config.step_size * bisector / np.hypot(*bisector), True
    return q + config.step_size * first, False


def final_approach_start(raw, goal, config):
    """Index from which the path runs straight onto the goal (the final approach)."""
    k = len(raw) - 1
    while k > 0:
        move, towards = raw[k] - raw[k - 1], goal - raw[k - 1]
        cross = move[0] * towards[1] - move[1] * towards[0]
        if np.hypot(*towards) > config.d_0 or abs(cross) > 1e-9:
            break
        k -= 1
    return k


PLANS = [(name, scene.start, scene.goal, scene.obstacles, scene.world_bounds)
         for name, scene in sorted(BUILTIN_SCENES.items())]
PLANS += [('open', (0.0, 0.0), (6.0, 1.0), [], ()),
          ('offset', (1.0, 1.0), (9.0, 8.0), [(4.0, 4.5, 0.8), (6.5, 5.5, 0.6)], ())]


@pytest.mark.parametrize('name, start, goal, obstacles, bounds', PLANS,
                         ids=[p[0] for p in PLANS])
def test_planner_steps_follow_resultant_force(name, start, goal, obstacles, bounds):
    """Every APF step of a plan is the documented step along resultant_force."""
    config = PlannerConfig(world_bounds=bounds)
    result = plan(start, goal, obstacles, config, method='improved')
    raw = result.raw_path
    goal = np.asarray(goal, float)
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    approach = final_approach_start(raw, goal, config)
    indices = [i for i in apf_step_indices(result) if i < approach]
    first_escape = result.escapes[0].start_index if result.escapes else approach
    assert len([i for i in indices if i < first_escape]) >= min(first_escape, 5)
    for i in indices:
        expected, _ = expected_step(raw[i], goal, obstacles, config)
        np.testing.assert_allclose(raw[i + 1], expected, atol=1e-9, err_msg=f'{name}: {i}')


def test_classic_steps_follow_resultant_force():
    """The classic method's steps follow the same rule until it stops."""
    scene = BUILTIN_SCENES['u_trap']
    config = PlannerConfig(world_bounds=scene.world_bounds)
    result = plan(scene.start, scene.goal, scene.obstacles, config, method='classic')
    raw = result.raw_path
    assert len(raw) > 10
    for i in range(len(raw) - 1):
        expected, _ = expected_step(raw[i], scene.goal, scene.obstacles, config)
        np.testing.assert_allclose(raw[i + 1], expected, atol=1e-9)


def test_steps_in_a_valley_are_corrected():
    """
    Between two obstacles the fixed step would zig-zag across the valley floor.

    The correction takes the bisector there, so consecutive APF steps never turn by more
    than 90 degrees, while some steps of the plan do use the bisector.
    """
    obstacles = np.array([(4.0, 4.3, 0.5), (4.0, 5.7, 0.5), (5.0, 4.2, 0.5),
                          (5.0, 5.8, 0.5)])
    start, goal = (1.0, 5.05), (9.0, 5.0)
    config = PlannerConfig(world_bounds=(0.0, 0.0, 10.0, 10.0))
    result = plan(start, goal, obstacles, config, method='improved')
    raw = result.raw_path
    indices = apf_step_indices(result)
    corrected = [expected_step(raw[i], np.asarray(goal), obstacles, config)[1]
                 for i in indices]
    assert any(corrected)
    moves = np.diff(raw, axis=0)
    for i, j in zip(indices, indices[1:]):
        if j == i + 1:
            assert moves[i] @ moves[j] > 0.0, i


def test_field_potential_is_the_sum_of_the_kernels():
    """Check DiscField's potential and probe against the array functions of this module."""
    from apf_dwa_planner.core.obstacles import DiscField
    obstacles = np.array([[3.0, 0.5, 0.5], [5.0, -1.0, 0.7], [20.0, 20.0, 1.0]])
    field = DiscField(obstacles, reach=5.0, skin=100.0)
    rng = np.random.default_rng(3)
    for point in rng.uniform(-1.0, 9.0, (40, 2)):
        if np.min(np.hypot(*(obstacles[:, :2] - point).T) - obstacles[:, 2]) <= 0.05:
            continue
        q = complex(*point)
        field.update(q)
        potential = field.repulsive_potential(q, K_REP, 1.0 / RHO_0)
        assert potential == pytest.approx(
            repulsive_potential(point, obstacles, K_REP, RHO_0)[0], rel=1e-12, abs=1e-12)
        clear, force = field.probe(q, K_REP, 1.0 / RHO_0)
        expected = repulsive_force(point, obstacles, K_REP, RHO_0)[0]
        assert force.real == pytest.approx(expected[0], rel=1e-12, abs=1e-12)
        assert force.imag == pytest.approx(expected[1], rel=1e-12, abs=1e-12)
        surface = np.min(np.hypot(*(obstacles[:, :2] - point).T) - obstacles[:, 2])
        assert clear == pytest.approx(min(surface, 5.0), abs=1e-12)
