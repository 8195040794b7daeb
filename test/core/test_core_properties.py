"""
Hypothesis properties of apf_dwa_planner.core.plan over random scenes and bad inputs.

Random scenes live in the paper's 10 m x 10 m world with 0 to 25 circles of radius 0.2 to
1.0 m and a random start and goal. Every property is checked with independent geometry
(clearances by hand, rectangle test through segments_clear, which test_core_geometry checks
against an independent polygon distance).
"""

import math
import warnings

from apf_dwa_planner.core import ESCAPE_MODES
from apf_dwa_planner.core import METHODS
from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core import SHORTENING_MODES
from apf_dwa_planner.core.geometry import segments_clear
from hypothesis import event
from hypothesis import example
from hypothesis import given
from hypothesis import HealthCheck
from hypothesis import settings
from hypothesis import strategies as st
import hypothesis.extra.numpy as hnp
import numpy as np

WORLD = (0.0, 0.0, 10.0, 10.0)
coordinate = st.floats(0.0, 10.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coordinate, coordinate)


@st.composite
def scenes(draw):
    """
    (start, goal, obstacles (N, 3), world_bounds) of a random 10 x 10 scene.

    Half of the scenes drop the circles that would occupy the start or the goal, so that
    many plans get past the occupancy check.
    """
    n = draw(st.integers(0, 25))
    rows = draw(st.lists(st.tuples(coordinate, coordinate, st.floats(0.2, 1.0)),
                         min_size=n, max_size=n))
    start, goal = draw(point), draw(point)
    obstacles = np.array(rows, dtype=float).reshape(-1, 3)
    if draw(st.booleans()):
        keep = np.ones(len(obstacles), dtype=bool)
        for p in (start, goal):
            keep &= np.hypot(obstacles[:, 0] - p[0], obstacles[:, 1] - p[1]) \
                - obstacles[:, 2] >= 0.25
        obstacles = obstacles[keep]
    bounds = draw(st.sampled_from([WORLD, ()]))
    return start, goal, obstacles, bounds


def clearance(points, obstacles):
    """Smallest distance in m from each point to an obstacle surface (inf without any)."""
    if len(obstacles) == 0:
        return np.full(len(points), math.inf)
    return np.min(np.hypot(points[:, None, 0] - obstacles[:, 0],
                           points[:, None, 1] - obstacles[:, 1]) - obstacles[:, 2], axis=1)


def is_subsequence(short, raw):
    """Whether the rows of ``short`` occur in ``raw`` in the same order (exact equality)."""
    j = 0
    for row in short:
        while j < len(raw) and not np.array_equal(raw[j], row):
            j += 1
        if j == len(raw):
            return False
        j += 1
    return True


def check_result(result, start, goal, obstacles, config):
    """Assert the contract of one PlanResult (success or typed failure)."""
    assert isinstance(result, PlanResult)
    assert isinstance(result.status, PlanStatus)
    assert isinstance(result.message, str) and result.message
    raw, short = result.raw_path, result.optimized_path
    if not result.success:
        assert short.shape == (0, 2)
        assert math.isnan(result.optimized_length)
        assert result.iterations <= config.max_iterations
        return
    assert raw[0].tolist() == [float(start[0]), float(start[1])]
    assert raw[-1].tolist() == [float(goal[0]), float(goal[1])]
    assert math.dist(raw[-1], goal) <= config.goal_tolerance
    steps = np.hypot(*np.diff(raw, axis=0).T)
    assert np.all(steps <= max(config.step_size, config.goal_tolerance) + 1e-9)
    assert np.all(clearance(raw, obstacles) >= config.safety_margin - 1e-9)
    if len(raw) > 1:
        assert segments_clear(raw[:-1], raw[1:], obstacles, config.safety_margin).all()
    if config.bounds is not None:
        xmin, ymin, xmax, ymax = config.bounds
        assert np.all((raw[:, 0] >= xmin) & (raw[:, 0] <= xmax)
                      & (raw[:, 1] >= ymin) & (raw[:, 1] <= ymax))
    assert short[0].tolist() == raw[0].tolist() and short[-1].tolist() == raw[-1].tolist()
    if config.shortening == 'taut':
        # Taut vertices may leave the raw points; they keep the margin themselves.
        assert np.all(clearance(short, obstacles) >= config.safety_margin - 1e-9)
        if config.bounds is not None:
            xmin, ymin, xmax, ymax = config.bounds
            assert np.all((short[:, 0] >= xmin) & (short[:, 0] <= xmax)
                          & (short[:, 1] >= ymin) & (short[:, 1] <= ymax))
    else:
        assert is_subsequence(short, raw)
    if len(short) > 1:
        assert segments_clear(short[:-1], short[1:], obstacles, config.safety_margin).all()
    short_length = float(np.sum(np.hypot(*np.diff(short, axis=0).T)))
    assert short_length <= float(np.sum(steps)) + 1e-9
    assert result.optimized_length <= result.raw_length + 1e-9


@settings(max_examples=250, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(scene=((5.0, 5.0), (5.0, 5.0), np.zeros((0, 3)), WORLD), method='improved')
@example(scene=((1.0, 5.0), (9.0, 5.0), np.array([[5.0, 5.0, 0.5]]), WORLD), method='improved')
@given(scene=scenes(), method=st.sampled_from(METHODS))
def test_random_scenes_all_modes(scene, method):
    """
    On every random scene and for all three modes the result keeps its contract.

    SUCCESS: exact endpoints, short steps, clearance >= safety_margin, clear raw segments;
    the shortened path keeps both endpoints, is a subsequence of the raw points, is never
    longer and its segments pass the rectangle test. Failure: a typed status, a message,
    an empty optimized path. The mode does not change the raw path, and 'optimal' is never
    longer than 'paper' or 'farthest'.
    """
    start, goal, obstacles, bounds = scene
    results = {}
    for mode in SHORTENING_MODES:
        config = PlannerConfig(world_bounds=bounds, shortening=mode, max_iterations=3000,
                               timeout=60.0)
        results[mode] = plan(start, goal, obstacles, config, method)
        check_result(results[mode], start, goal, obstacles, config)
    event(f'{method} {results["paper"].status.value}')
    first = results['paper']
    for result in results.values():
        assert result.status is first.status
        np.testing.assert_array_equal(result.raw_path, first.raw_path)
    if first.success:
        assert results['optimal'].optimized_length <= first.optimized_length + 1e-9
        assert results['optimal'].optimized_length <= \
            results['farthest'].optimized_length + 1e-9


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=scenes(), method=st.sampled_from(METHODS),
       mode=st.sampled_from(SHORTENING_MODES), escape=st.sampled_from(ESCAPE_MODES))
def test_same_input_same_output(scene, method, mode, escape):
    """Two calls with equal input give bit-identical paths, statuses and escapes."""
    start, goal, obstacles, bounds = scene
    config = PlannerConfig(world_bounds=bounds, shortening=mode, escape=escape,
                           max_iterations=3000, timeout=60.0)
    a = plan(start, goal, obstacles, config, method)
    b = plan(tuple(start), tuple(goal), obstacles.copy(), config, method)
    assert a.status is b.status and a.message == b.message
    np.testing.assert_array_equal(a.raw_path, b.raw_path)
    np.testing.assert_array_equal(a.optimized_path, b.optimized_path)
    assert a.escapes == b.escapes and a.iterations == b.iterations


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene=scenes())
def test_classic_path_is_a_prefix_of_improved(scene):
    """
    Both methods walk the same APF path until the first local minimum.

    When classic APF succeeds the improved method meets no minimum either and returns the
    same raw path; when classic stops at a local minimum its path is the beginning of the
    improved one, whose first escape starts at that point, unless the goal is within d_0 and
    in sight: then the improved method walks straight onto it (part of the arrival).
    """
    start, goal, obstacles, bounds = scene
    config = PlannerConfig(world_bounds=bounds, max_iterations=3000, timeout=60.0)
    classic = plan(start, goal, obstacles, config, 'classic')
    improved = plan(start, goal, obstacles, config, 'improved')
    event(f'classic {classic.status.value}')
    if classic.success:
        assert improved.success
        np.testing.assert_array_equal(improved.raw_path, classic.raw_path)
        assert improved.escapes == ()
    elif classic.status is PlanStatus.NO_VALID_PATH and 'local minimum' in classic.message:
        n = len(classic.raw_path)
        np.testing.assert_array_equal(improved.raw_path[:n], classic.raw_path)
        if improved.escapes:
            assert improved.escapes[0].start_index == n - 1
        else:
            stop, goal = classic.raw_path[-1], np.asarray(goal, float)
            assert improved.success and math.dist(stop, goal) <= config.d_0
            towards = improved.raw_path[n - 1:] - stop
            cross = towards[:, 0] * (goal - stop)[1] - towards[:, 1] * (goal - stop)[0]
            assert np.all(np.abs(cross) <= 1e-9)          # a straight line onto the goal
    else:
        assert improved.status is classic.status
        assert improved.message == classic.message


@st.composite
def configs(draw):
    """Draw a valid PlannerConfig: step, margins, gains, tolerances and the escape varied."""
    step = draw(st.floats(0.02, 0.5))
    return PlannerConfig(
        k_att=draw(st.floats(0.5, 20.0)), k_rep=draw(st.floats(0.0, 50.0)),
        step_size=step, rho_0=draw(st.floats(0.3, 4.0)), d_0=draw(st.floats(0.3, 4.0)),
        dist_max=draw(st.floats(0.3, 4.0)), safety_margin=draw(st.floats(0.0, 0.5)),
        num_candidates=draw(st.integers(8, 400)),
        goal_tolerance=step + draw(st.sampled_from([0.0, 0.5, 1.0])) * draw(st.floats(0.0, 3.0)),
        oscillation_window=draw(st.integers(2, 40)), max_iterations=2000, timeout=60.0,
        world_bounds=WORLD, shortening=draw(st.sampled_from(SHORTENING_MODES)),
        escape=draw(st.sampled_from(ESCAPE_MODES)))


# Pinned example (a regression, see test_core_planner.test_large_goal_tolerance_arrival_...):
# the arrival step from the start onto the goal 1.95 m away used to run through the obstacle.
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(scene=((1.0, 5.0), (2.95, 5.0), np.array([[2.3, 5.0, 0.3]]), WORLD),
         config=PlannerConfig(step_size=0.05, goal_tolerance=2.0, rho_0=0.3, dist_max=0.3,
                              world_bounds=WORLD),
         method='improved')
@given(scene=scenes(), config=configs(), method=st.sampled_from(METHODS))
def test_random_configs(scene, config, method):
    """The contract also holds for other valid parameters than Table I."""
    start, goal, obstacles, _ = scene
    result = plan(start, goal, obstacles, config, method)
    event(f'{method} {result.status.value}')
    check_result(result, start, goal, obstacles, config)


# --- degenerate inputs: plan() never raises ------------------------------------------------

scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e-300, 1e-300),
    st.sampled_from([1e308, -1e308, 1.7e308, 5e-324, 0.0, -0.0]),
    st.integers(-10 ** 6, 10 ** 6),
    st.none(),
    st.booleans(),
    st.text(max_size=3),
)
point_like = st.one_of(
    st.tuples(scalars, scalars),
    st.lists(scalars, max_size=4),
    scalars,
    hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, max_side=3)),
    st.tuples(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6)),
)
obstacles_like = st.one_of(
    st.none(),
    scalars,
    st.lists(st.lists(scalars, max_size=4), max_size=4),
    st.lists(st.tuples(st.floats(-20.0, 20.0), st.floats(-20.0, 20.0), st.floats(-2.0, 2.0)),
             max_size=5),
    st.lists(st.tuples(scalars, scalars, scalars), max_size=3),
    hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, max_side=4)),
)
# Table I apart from a small budget (huge-coordinate walks would use the whole 1 s).
config_like = st.one_of(
    st.just(PlannerConfig(max_iterations=300, timeout=0.2)),
    st.just(PlannerConfig(max_iterations=300, timeout=0.2, world_bounds=WORLD)),
    st.sampled_from(['paper', {}, 0, 1.5]),
)
method_like = st.one_of(st.sampled_from(METHODS), st.none(), st.text(max_size=8),
                        st.integers(), st.sampled_from(['Improved', 'dwa', '']))


# Pinned examples (regressions, see test_core_planner): an int beyond the float range used to
# raise OverflowError, a numpy array as method ValueError.
@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(start=(10 ** 400, 0), goal=(1.0, 1.0), obstacles=[],
         config=PlannerConfig(max_iterations=300, timeout=0.2), method='improved')
@example(start=(0.0, 0.0), goal=(1.0, 1.0), obstacles=[],
         config=PlannerConfig(max_iterations=300, timeout=0.2), method=np.array(['a', 'b']))
@given(start=point_like, goal=point_like, obstacles=obstacles_like, config=config_like,
       method=method_like)
def test_degenerate_inputs_never_raise(start, goal, obstacles, config, method):
    """
    NaN, inf, huge or tiny numbers, wrong shapes, None, bad radii: a typed result.

    A SUCCESS must still be a real plan: finite points from the start exactly to the goal.
    """
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        result = plan(start, goal, obstacles, config, method)
    assert isinstance(result, PlanResult)
    assert isinstance(result.status, PlanStatus)
    event(result.status.value)
    assert isinstance(result.message, str) and result.message
    if result.success:
        raw = result.raw_path
        assert np.all(np.isfinite(raw)), result.message
        start_xy = np.asarray(start, dtype=float).reshape(-1)
        goal_xy = np.asarray(goal, dtype=float).reshape(-1)
        assert raw[0].tolist() == start_xy.tolist()
        assert raw[-1].tolist() == goal_xy.tolist()
        assert math.isfinite(result.raw_length) and math.isfinite(result.optimized_length)
        assert result.optimized_path[0].tolist() == start_xy.tolist()
        assert result.optimized_path[-1].tolist() == goal_xy.tolist()
    else:
        assert result.optimized_path.shape == (0, 2)


finite = st.floats(allow_nan=False, allow_infinity=False)


# Pinned examples (regressions, see test_core_planner.test_overflowing_distance_is_no_success):
# the first used to overflow goal - start into a NaN SUCCESS, the second to raise OverflowError.
@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(start=(0.0, 1.7976931348623155e308), goal=(0.0, -3e292), obstacles=[],
         method='improved')
@example(start=(0.0, 0.0), goal=(1.3e308, 1.3e308), obstacles=[], method='improved')
@given(start=st.tuples(finite, finite), goal=st.tuples(finite, finite),
       obstacles=st.lists(st.tuples(finite, finite, finite), max_size=4),
       method=st.sampled_from(METHODS))
def test_extreme_finite_inputs(start, goal, obstacles, method):
    """
    Finite numbers of any magnitude: a typed result, and a SUCCESS is a real plan.

    A SUCCESS must have finite points, start and goal exactly at its ends and every point
    clear of the obstacles; a non-positive radius is INVALID_INPUT.
    """
    config = PlannerConfig(max_iterations=300, timeout=0.2)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        result = plan(start, goal, obstacles, config, method)
    assert isinstance(result.status, PlanStatus)
    event(result.status.value)
    assert isinstance(result.message, str) and result.message
    if any(r <= 0.0 for _, _, r in obstacles):
        assert result.status is PlanStatus.INVALID_INPUT
    if result.success:
        raw = result.raw_path
        assert np.all(np.isfinite(raw)), raw
        assert raw[0].tolist() == list(start) and raw[-1].tolist() == list(goal)
        assert math.isfinite(result.raw_length)
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            gaps = clearance(raw, np.array(obstacles, dtype=float).reshape(-1, 3))
        assert np.all(gaps >= config.safety_margin - 1e-9)
    else:
        assert result.optimized_path.shape == (0, 2)
