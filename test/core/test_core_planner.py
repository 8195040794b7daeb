"""
Edge cases of apf_dwa_planner.core.plan (issue 2), each in its own test.

The tests under "Regressions" pinned core bugs these tests found; each docstring says what
the core used to do.
"""

import dataclasses
import math

from apf_dwa_planner.core import METHODS
from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.tools.scenes import BUILTIN_SCENES
import numpy as np
import pytest

WORLD = (0.0, 0.0, 10.0, 10.0)


def clearance(points, obstacles):
    """Smallest distance in m from each point to an obstacle surface (inf without any)."""
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    if len(obstacles) == 0:
        return np.full(len(points), math.inf)
    return np.min(np.hypot(points[:, None, 0] - obstacles[:, 0],
                           points[:, None, 1] - obstacles[:, 1]) - obstacles[:, 2], axis=1)


def assert_valid_success(result, start, goal, obstacles, config):
    """Assert the SUCCESS contract: exact endpoints, short steps, clearance, clear segments."""
    assert result.status is PlanStatus.SUCCESS, result.message
    assert result.success
    raw, short = result.raw_path, result.optimized_path
    assert raw.dtype == np.float64 and raw.ndim == 2 and raw.shape[1] == 2
    assert np.all(np.isfinite(raw))
    assert raw[0].tolist() == [float(v) for v in start]
    assert raw[-1].tolist() == [float(v) for v in goal]
    steps = np.hypot(*np.diff(raw, axis=0).T)
    assert np.all(steps <= max(config.step_size, config.goal_tolerance) + 1e-9)
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    assert np.all(clearance(raw, obstacles) >= config.safety_margin - 1e-9)
    if len(raw) > 1:
        assert segments_clear(raw[:-1], raw[1:], obstacles, config.safety_margin).all()
    assert short[0].tolist() == raw[0].tolist() and short[-1].tolist() == raw[-1].tolist()
    if len(short) > 1:
        assert segments_clear(short[:-1], short[1:], obstacles, config.safety_margin).all()
    assert result.raw_length == pytest.approx(float(np.sum(steps)), rel=1e-12, abs=1e-12)
    short_steps = np.hypot(*np.diff(short, axis=0).T)
    assert result.optimized_length == pytest.approx(float(np.sum(short_steps)), rel=1e-12,
                                                    abs=1e-12)
    assert result.optimized_length <= result.raw_length + 1e-9


def assert_typed_failure(result, status=None):
    """Assert the failure contract: a typed status, a message, no optimized path."""
    assert isinstance(result, PlanResult)
    assert isinstance(result.status, PlanStatus)
    assert result.status is not PlanStatus.SUCCESS
    assert not result.success
    if status is not None:
        assert result.status is status, result.message
    assert isinstance(result.message, str) and result.message
    assert result.optimized_path.shape == (0, 2)
    assert math.isnan(result.optimized_length)
    assert math.isnan(result.shortening_ratio)


# --- start, goal and the straight line -----------------------------------------------------

@pytest.mark.parametrize('method', METHODS)
def test_start_equals_goal(method):
    """Plan from a start equal to the goal: SUCCESS with one point, zero lengths, no steps."""
    result = plan((2.5, -1.0), (2.5, -1.0), [(6.0, 6.0, 1.0)], PlannerConfig(), method)
    assert result.status is PlanStatus.SUCCESS, result.message
    assert result.raw_path.tolist() == [[2.5, -1.0]]
    assert result.optimized_path.tolist() == [[2.5, -1.0]]
    assert result.raw_length == 0.0 and result.optimized_length == 0.0
    assert result.iterations == 0 and result.escapes == ()


@pytest.mark.parametrize('goal', [(0.07, 0.05), (0.1, 0.0), (0.0, -0.1), (1e-12, 0.0)])
@pytest.mark.parametrize('method', METHODS)
def test_goal_within_one_step(goal, method):
    """A goal within goal_tolerance (= step_size) is reached in one step onto it exactly."""
    config = PlannerConfig()
    result = plan((0.0, 0.0), goal, [], config, method)
    assert_valid_success(result, (0.0, 0.0), goal, [], config)
    assert result.raw_path.tolist() == [[0.0, 0.0], [float(goal[0]), float(goal[1])]]
    assert result.iterations == 1
    assert len(result.optimized_path) == 2


@pytest.mark.parametrize('start, goal', [((0.0, 0.0), (3.0, 4.0)), ((1.0, -2.0), (-7.5, 6.3)),
                                         ((5.0, 5.0), (5.0, 5.35)), ((-3.0, 2.0), (40.0, 2.0))])
@pytest.mark.parametrize('method', METHODS)
def test_no_obstacles_straight_line(start, goal, method):
    """Without obstacles the raw path is the straight segment and shortens to 2 points."""
    config = PlannerConfig()
    result = plan(start, goal, [], config, method)
    assert_valid_success(result, start, goal, [], config)
    raw = result.raw_path
    direction = np.subtract(goal, start) / math.dist(start, goal)
    rel = raw - np.asarray(start)
    off_line = rel[:, 0] * direction[1] - rel[:, 1] * direction[0]
    assert np.all(np.abs(off_line) <= 1e-9)
    along = rel @ direction
    assert np.all(np.diff(along) > 0.0)
    assert result.raw_length == pytest.approx(math.dist(start, goal), rel=1e-12)
    steps = np.hypot(*np.diff(raw, axis=0).T)
    np.testing.assert_allclose(steps[:-1], config.step_size, rtol=1e-9)
    assert result.optimized_path.tolist() == [list(map(float, start)), list(map(float, goal))]
    assert result.escapes == ()
    assert result.iterations == len(raw) - 1


# --- occupied start and goal ---------------------------------------------------------------

OBSTACLES = [(8.0, 8.0, 1.0), (5.0, 5.0, 1.0), (2.0, 0.0, 1.0)]


@pytest.mark.parametrize('method', METHODS)
def test_start_inside_obstacle(method):
    """A start inside an obstacle is START_OCCUPIED; the message names obstacle and numbers."""
    result = plan((2.5, 0.0), (9.0, 1.0), OBSTACLES, PlannerConfig(), method)
    assert_typed_failure(result, PlanStatus.START_OCCUPIED)
    for text in ('start', '(2.500, 0.000)', 'inside', 'obstacle 2', '(2.000, 0.000)',
                 'r = 1', 'safety_margin = 0.2'):
        assert text in result.message
    assert result.raw_path.shape == (0, 2) and result.iterations == 0


@pytest.mark.parametrize('method', METHODS)
def test_start_within_safety_margin(method):
    """A start 0.1 m from a surface (margin 0.2) is START_OCCUPIED with the distance."""
    result = plan((3.1, 0.0), (9.0, 1.0), OBSTACLES, PlannerConfig(), method)
    assert_typed_failure(result, PlanStatus.START_OCCUPIED)
    for text in ('(3.100, 0.000)', '0.100 m', 'obstacle 2', 'r = 1', 'safety_margin = 0.2'):
        assert text in result.message


@pytest.mark.parametrize('method', METHODS)
def test_goal_inside_obstacle(method):
    """A goal inside an obstacle is GOAL_OCCUPIED; the message names obstacle and numbers."""
    result = plan((0.0, 9.0), (5.2, 4.9), OBSTACLES, PlannerConfig(), method)
    assert_typed_failure(result, PlanStatus.GOAL_OCCUPIED)
    for text in ('goal', '(5.200, 4.900)', 'inside', 'obstacle 1', '(5.000, 5.000)', 'r = 1',
                 'safety_margin = 0.2'):
        assert text in result.message


@pytest.mark.parametrize('method', METHODS)
def test_goal_within_safety_margin(method):
    """A goal 0.15 m from a surface (margin 0.2) is GOAL_OCCUPIED with the distance."""
    result = plan((0.0, 9.0), (8.0, 6.85), OBSTACLES, PlannerConfig(), method)
    assert_typed_failure(result, PlanStatus.GOAL_OCCUPIED)
    for text in ('(8.000, 6.850)', '0.150 m', 'obstacle 0', '(8.000, 8.000)'):
        assert text in result.message


def test_occupancy_boundary_is_the_safety_margin():
    """
    Exactly safety_margin from the surface is free; a hair more margin makes it occupied.

    Obstacle r = 0.5 at the origin, start at (0.75, 0): surface distance 0.25 exactly.
    """
    obstacles = [(0.0, 0.0, 0.5)]
    free = plan((0.75, 0.0), (3.0, 0.0), obstacles,
                PlannerConfig(safety_margin=0.25))
    assert free.status is PlanStatus.SUCCESS, free.message
    occupied = plan((0.75, 0.0), (3.0, 0.0), obstacles,
                    PlannerConfig(safety_margin=0.2500001))
    assert occupied.status is PlanStatus.START_OCCUPIED
    goal_side = plan((3.0, 0.0), (0.75, 0.0), obstacles,
                     PlannerConfig(safety_margin=0.2500001))
    assert goal_side.status is PlanStatus.GOAL_OCCUPIED


# --- invalid inputs ------------------------------------------------------------------------

@pytest.mark.parametrize('start, goal, obstacles, words', [
    ((math.nan, 0.0), (1.0, 1.0), [], ['start', 'finite']),
    ((0.0, math.inf), (1.0, 1.0), [], ['start', 'inf']),
    ((0.0, 0.0), (-math.inf, 1.0), [], ['goal', 'inf']),
    ((0.0, 0.0), (math.nan, math.nan), [], ['goal', 'nan']),
    ((0.0, 0.0), (5.0, 5.0), [(2.0, 2.0, 0.5), (math.nan, 3.0, 0.5)], ['obstacle 1', 'nan']),
    ((0.0, 0.0), (5.0, 5.0), [(2.0, math.inf, 0.5)], ['obstacle 0', 'inf']),
    ((0.0, 0.0), (5.0, 5.0), [(2.0, 2.0, math.inf)], ['obstacle 0', 'inf']),
    ((0.0, 0.0), (5.0, 5.0), [(2.0, 2.0, math.nan)], ['obstacle 0', 'nan']),
])
@pytest.mark.parametrize('method', METHODS)
def test_nan_and_inf_are_invalid_input(start, goal, obstacles, words, method):
    """Reject NaN or infinite coordinates or radii as INVALID_INPUT naming what is wrong."""
    result = plan(start, goal, obstacles, PlannerConfig(), method)
    assert_typed_failure(result, PlanStatus.INVALID_INPUT)
    for word in words:
        assert word in result.message


@pytest.mark.parametrize('radius, text', [(0.0, 'r = 0'), (-0.5, 'r = -0.5'),
                                          (-1e-12, 'r = -1e-12')])
@pytest.mark.parametrize('method', METHODS)
def test_zero_or_negative_radius_is_invalid_input(radius, text, method):
    """A radius <= 0 is INVALID_INPUT naming the obstacle and the radius."""
    result = plan((0.0, 0.0), (5.0, 5.0), [(9.0, 9.0, 1.0), (2.0, 2.0, radius)],
                  PlannerConfig(), method)
    assert_typed_failure(result, PlanStatus.INVALID_INPUT)
    assert 'obstacle 1' in result.message and text in result.message


@pytest.mark.parametrize('start, goal, obstacles', [
    ((0.0,), (1.0, 1.0), []),
    ((0.0, 0.0, 0.0), (1.0, 1.0), []),
    (None, (1.0, 1.0), []),
    ((0.0, 0.0), 'goal', []),
    ((0.0, 0.0), (1.0, 1.0), [(1.0, 2.0)]),
    ((0.0, 0.0), (1.0, 1.0), [1.0, 2.0, 3.0]),
    ((0.0, 0.0), (1.0, 1.0), np.zeros((2, 4))),
    ((0.0, 0.0), (1.0, 1.0), 'obstacles'),
])
def test_wrong_shapes_are_invalid_input(start, goal, obstacles):
    """Points that are not two numbers and obstacles that are not (N, 3) rows."""
    assert_typed_failure(plan(start, goal, obstacles), PlanStatus.INVALID_INPUT)


@pytest.mark.parametrize('method', ['Improved', '', 'dwa', 'classic ', None, 5])
def test_invalid_method(method):
    """An unknown method is INVALID_INPUT naming 'method' and the value."""
    result = plan((0.0, 0.0), (1.0, 1.0), [], PlannerConfig(), method)
    assert_typed_failure(result, PlanStatus.INVALID_INPUT)
    assert 'method' in result.message and repr(method) in result.message


@pytest.mark.parametrize('config', ['paper', {}, {'k_att': 5.0}, 1.0,
                                    dataclasses.asdict(PlannerConfig())])
def test_invalid_config(config):
    """A config that is not a PlannerConfig is INVALID_INPUT naming 'config'."""
    result = plan((0.0, 0.0), (1.0, 1.0), [], config)
    assert_typed_failure(result, PlanStatus.INVALID_INPUT)
    assert 'config' in result.message


def test_config_none_means_table_i():
    """config=None plans with the defaults (the same result as PlannerConfig())."""
    a = plan((0.0, 0.0), (3.0, 1.0), [(1.5, 0.3, 0.4)], None)
    b = plan((0.0, 0.0), (3.0, 1.0), [(1.5, 0.3, 0.4)], PlannerConfig())
    assert a.status is PlanStatus.SUCCESS
    np.testing.assert_array_equal(a.raw_path, b.raw_path)


# --- world bounds --------------------------------------------------------------------------

@pytest.mark.parametrize('start, goal, name', [
    ((-0.1, 5.0), (5.0, 5.0), 'start'),
    ((5.0, 10.5), (5.0, 5.0), 'start'),
    ((5.0, 5.0), (11.0, 5.0), 'goal'),
    ((5.0, 5.0), (5.0, -1e-9), 'goal'),
])
@pytest.mark.parametrize('method', METHODS)
def test_outside_world_bounds(start, goal, name, method):
    """A start or goal outside world_bounds is OUT_OF_BOUNDS naming it and the bounds."""
    result = plan(start, goal, [], PlannerConfig(world_bounds=WORLD), method)
    assert_typed_failure(result, PlanStatus.OUT_OF_BOUNDS)
    assert name in result.message and '[0, 0, 10, 10]' in result.message


def test_world_border_is_inside():
    """Start and goal on the border are allowed; the path stays in the world."""
    config = PlannerConfig(world_bounds=WORLD)
    result = plan((0.0, 5.0), (10.0, 5.0), [(5.0, 5.5, 0.8)], config)
    assert_valid_success(result, (0.0, 5.0), (10.0, 5.0), [(5.0, 5.5, 0.8)], config)
    raw = result.raw_path
    assert np.all((raw >= 0.0) & (raw <= 10.0))


def test_world_bounds_keep_the_path_inside():
    """An obstacle whose easy side is outside the world: the path goes the other way."""
    config = PlannerConfig(world_bounds=(0.0, 0.0, 10.0, 3.0))
    obstacles = [(5.0, 1.2, 1.0)]
    result = plan((1.0, 1.0), (9.0, 1.0), obstacles, config)
    assert_valid_success(result, (1.0, 1.0), (9.0, 1.0), obstacles, config)
    raw = result.raw_path
    assert np.all((raw[:, 0] >= 0.0) & (raw[:, 0] <= 10.0))
    assert np.all((raw[:, 1] >= 0.0) & (raw[:, 1] <= 3.0))


# --- obstacles -----------------------------------------------------------------------------

def test_overlapping_obstacles():
    """Overlapping circles form one blob; the plan goes around the union."""
    obstacles = [(5.0, 5.0, 1.0), (5.0, 6.2, 1.0), (5.0, 3.8, 1.0), (5.6, 5.0, 0.8),
                 (4.4, 4.4, 0.9)]
    config = PlannerConfig(world_bounds=WORLD)
    result = plan((1.0, 5.0), (9.0, 5.0), obstacles, config)
    assert_valid_success(result, (1.0, 5.0), (9.0, 5.0), obstacles, config)
    assert result.raw_length > 8.0 + 1.0          # it had to go round the blob


@pytest.mark.parametrize('kind', ['list', 'tuple', 'array'])
def test_obstacles_as_list_tuple_or_array(kind):
    """Triples, a tuple of tuples and an (N, 3) array give bit-identical plans."""
    rows = [(4.0, 4.0, 0.7), (6.0, 7.0, 0.5)]
    obstacles = {'list': [list(r) for r in rows], 'tuple': tuple(rows),
                 'array': np.array(rows)}[kind]
    result = plan((1.0, 1.0), (9.0, 9.0), obstacles)
    reference = plan((1.0, 1.0), (9.0, 9.0), rows)
    np.testing.assert_array_equal(result.raw_path, reference.raw_path)
    np.testing.assert_array_equal(result.optimized_path, reference.optimized_path)


def ring(centre, radius, count, r):
    """Circles of radius r evenly spaced on a circle: they overlap when 2 pi R / n < 2 r."""
    angles = np.arange(count) * 2.0 * math.pi / count
    return [(centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a), r)
            for a in angles]


ENCLOSED = ring((5.0, 5.0), 1.5, 16, 0.5)     # spacing 0.59 m < 1 m: a closed wall


@pytest.mark.parametrize('bounds', [WORLD, ()], ids=['bounded', 'unbounded'])
@pytest.mark.parametrize('method', METHODS)
def test_goal_enclosed_by_obstacles(bounds, method):
    """A goal inside a closed ring: a typed failure within max_iterations, never success."""
    config = PlannerConfig(world_bounds=bounds, max_iterations=600, timeout=30.0)
    result = plan((1.0, 1.0), (5.0, 5.0), ENCLOSED, config, method)
    assert_typed_failure(result)
    assert result.status in (PlanStatus.NO_VALID_PATH, PlanStatus.TIMEOUT)
    assert result.iterations <= config.max_iterations
    raw = result.raw_path
    assert len(raw) >= 1 and raw[0].tolist() == [1.0, 1.0]
    assert np.all(clearance(raw, ENCLOSED) >= config.safety_margin - 1e-9)
    assert np.all(np.hypot(raw[:, 0] - 5.0, raw[:, 1] - 5.0) > 1.5)    # never crossed the wall


def test_goal_enclosed_small_timeout():
    """A tiny timeout with many iterations allowed still ends in a typed failure."""
    config = PlannerConfig(world_bounds=WORLD, max_iterations=10000000, timeout=1e-3)
    result = plan((1.0, 1.0), (5.0, 5.0), ENCLOSED, config)
    assert_typed_failure(result)
    assert result.status in (PlanStatus.NO_VALID_PATH, PlanStatus.TIMEOUT)
    assert result.iterations <= config.max_iterations


def test_max_iterations_bounds_a_long_plan():
    """A goal that needs 100 steps with max_iterations = 20 fails as NO_VALID_PATH."""
    config = PlannerConfig(max_iterations=20)
    result = plan((0.0, 0.0), (10.0, 0.0), [], config)
    assert_typed_failure(result, PlanStatus.NO_VALID_PATH)
    assert 'max_iterations = 20' in result.message
    assert result.iterations <= 20
    assert len(result.raw_path) == result.iterations + 1


# --- the two methods -----------------------------------------------------------------------

@pytest.mark.parametrize('name', ['collinear', 'u_trap', 'potential_well'])
def test_classic_local_minimum(name):
    """Classic APF stops at the local minimum: NO_VALID_PATH with the point in the message."""
    scene = BUILTIN_SCENES[name]
    config = PlannerConfig(world_bounds=scene.world_bounds)
    result = plan(scene.start, scene.goal, scene.obstacles, config, method='classic')
    assert_typed_failure(result, PlanStatus.NO_VALID_PATH)
    stop = result.raw_path[-1]
    assert f'({stop[0]:.3f}, {stop[1]:.3f})' in result.message
    assert 'local minimum' in result.message
    assert math.dist(stop, scene.goal) > config.goal_tolerance
    assert result.escapes == () and result.method == 'classic'
    assert result.raw_path[0].tolist() == scene.start.tolist()


def test_classic_succeeds_without_a_trap():
    """Classic APF reaches a goal when nothing is in the way."""
    config = PlannerConfig()
    result = plan((0.0, 0.0), (4.0, 3.0), [(2.0, 5.0, 0.5)], config, method='classic')
    assert_valid_success(result, (0.0, 0.0), (4.0, 3.0), [(2.0, 5.0, 0.5)], config)
    assert result.method == 'classic'


def test_improved_escapes_where_classic_stops():
    """The collinear scene: classic fails, improved escapes and succeeds."""
    scene = BUILTIN_SCENES['collinear']
    config = PlannerConfig(world_bounds=scene.world_bounds)
    classic = plan(scene.start, scene.goal, scene.obstacles, config, 'classic')
    improved = plan(scene.start, scene.goal, scene.obstacles, config, 'improved')
    assert classic.status is PlanStatus.NO_VALID_PATH
    assert_valid_success(improved, scene.start, scene.goal, scene.obstacles, config)
    assert improved.num_escapes >= 1 and improved.method == 'improved'
    # Both walk the same APF path up to the local minimum.
    k = improved.escapes[0].start_index
    np.testing.assert_array_equal(improved.raw_path[:k + 1], classic.raw_path[:k + 1])


# --- the result object ---------------------------------------------------------------------

def test_result_is_frozen_and_read_only():
    """Check that a PlanResult cannot be changed and its arrays are read-only."""
    ok = plan((0.0, 0.0), (1.0, 1.0), [(0.5, 2.0, 0.3)])
    bad = plan(BUILTIN_SCENES['collinear'].start, BUILTIN_SCENES['collinear'].goal,
               BUILTIN_SCENES['collinear'].obstacles, method='classic')
    for result in (ok, bad):
        with pytest.raises(dataclasses.FrozenInstanceError):
            result.status = PlanStatus.TIMEOUT
        with pytest.raises(dataclasses.FrozenInstanceError):
            result.raw_path = np.zeros((0, 2))
        assert not result.raw_path.flags.writeable
        assert not result.optimized_path.flags.writeable
        with pytest.raises(ValueError):
            result.raw_path[0, 0] = 42.0
        assert isinstance(result.escapes, tuple)
    with pytest.raises(ValueError):
        ok.optimized_path[0, 0] = 42.0


def test_result_fields_on_success():
    """Lengths, ratio, counts and time on a plan that needs an escape."""
    scene = BUILTIN_SCENES['collinear']
    result = plan(scene.start, scene.goal, scene.obstacles,
                  PlannerConfig(world_bounds=scene.world_bounds))
    assert result.success and str(result.status) == 'SUCCESS'
    assert result.shortening_ratio == pytest.approx(
        result.optimized_length / result.raw_length)
    assert 0.0 < result.shortening_ratio <= 1.0
    assert result.num_escapes == sum(1 for e in result.escapes if e.escaped) >= 1
    # Every step of the raw path was computed, and the escape's look-aheads besides.
    assert result.iterations > len(result.raw_path) - 1
    assert math.isfinite(result.planning_time) and result.planning_time >= 0.0
    assert isinstance(result.message, str) and result.message


def test_plan_status_values():
    """The seven str-valued codes of the issue."""
    assert [s.value for s in PlanStatus] == [
        'SUCCESS', 'START_OCCUPIED', 'GOAL_OCCUPIED', 'OUT_OF_BOUNDS', 'NO_VALID_PATH',
        'TIMEOUT', 'INVALID_INPUT']
    assert PlanStatus('TIMEOUT') is PlanStatus.TIMEOUT
    assert PlanStatus.NO_VALID_PATH == 'NO_VALID_PATH'
    assert str(PlanStatus.GOAL_OCCUPIED) == 'GOAL_OCCUPIED'


@pytest.mark.parametrize('method', METHODS)
def test_same_input_same_output(method):
    """Two calls with the same input give bit-identical paths and the same escapes."""
    scene = BUILTIN_SCENES['paper_scene_4']
    config = PlannerConfig(world_bounds=scene.world_bounds, timeout=60.0)
    a = plan(scene.start, scene.goal, scene.obstacles, config, method)
    b = plan(scene.start.copy(), scene.goal.copy(), scene.obstacles.copy(), config, method)
    assert a.status is b.status and a.message == b.message
    np.testing.assert_array_equal(a.raw_path, b.raw_path)
    np.testing.assert_array_equal(a.optimized_path, b.optimized_path)
    assert a.escapes == b.escapes and a.iterations == b.iterations


def test_inputs_are_not_modified():
    """plan() leaves the caller's arrays alone."""
    start, goal = np.array([1.0, 5.0]), np.array([9.0, 5.0])
    obstacles = np.array([[5.0, 5.0, 0.5]])
    copies = start.copy(), goal.copy(), obstacles.copy()
    plan(start, goal, obstacles, PlannerConfig(world_bounds=WORLD))
    for array, copy in zip((start, goal, obstacles), copies):
        np.testing.assert_array_equal(array, copy)


# --- Regressions of core bugs these tests found -------------------------------------------

def test_large_goal_tolerance_arrival_segment_is_checked():
    """
    The arrival step tests the final segment against every obstacle, not only nearby ones.

    With goal_tolerance = 5 m the goal 4.9 m away is within reach at once, but the straight
    segment crosses the obstacle at (4, 0) of r = 0.3: the plan must go round it (it used to
    step straight through, testing only the neighbour list around the robot).
    """
    obstacles = [(4.0, 0.0, 0.3)]
    for tolerance in (5.0, 50.0):
        config = PlannerConfig(goal_tolerance=tolerance)
        result = plan((0.0, 0.0), (4.9, 0.0), obstacles, config)
        assert result.status is PlanStatus.SUCCESS, result.message
        assert_valid_success(result, (0.0, 0.0), (4.9, 0.0), obstacles, config)
        assert len(result.raw_path) > 2


def test_timeout_bounds_the_shortening(monkeypatch):
    """A shortening that runs past ``timeout`` makes the plan a TIMEOUT, never a late SUCCESS."""
    import apf_dwa_planner.core.shortening as shortening
    config = PlannerConfig(shortening='optimal')
    path = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]])
    with pytest.raises(shortening.DeadlineExceeded):
        shortening.shorten_path(path, np.zeros((0, 3)), 0.2, 'optimal', deadline=0.0)
    seen = []

    def late(deadline):
        seen.append(deadline)
        raise shortening.DeadlineExceeded()

    # The walk finishes in time; the shortening finds its deadline (t0 + timeout) passed.
    monkeypatch.setattr(shortening, '_check', late)
    result = plan((0.0, 0.0), (6.0, 0.0), [(3.0, 0.0, 0.5)], config)
    assert seen and seen[0] is not None
    assert_typed_failure(result, PlanStatus.TIMEOUT)
    assert 'shortening (optimal)' in result.message
    assert len(result.raw_path) > 2        # the explored walk is kept for display


def test_huge_integer_coordinate_is_invalid_input():
    """A Python int beyond the float range is INVALID_INPUT (it used to raise OverflowError)."""
    result = plan((10 ** 400, 0), (1.0, 1.0))
    assert_typed_failure(result, PlanStatus.INVALID_INPUT)


@pytest.mark.parametrize('start, goal, obstacles', [
    ((1e308, 0.0), (-1e308, 0.0), []),
    ((1e308, 0.0), (-1e308, 0.0), [(0.0, 0.0, 1.0)]),
    ((-1.7e308, 1.7e308), (1.7e308, -1.7e308), []),
    ((0.0, 0.0), (1.3e308, 1.3e308), []),
])
def test_overflowing_distance_is_no_success(start, goal, obstacles):
    """
    Coordinates whose difference would overflow are INVALID_INPUT, never a NaN SUCCESS.

    Such a goal - start used to make the force inf * 0 = NaN, and the NaN step passed every
    test onto a NaN SUCCESS (or abs() of the difference raised OverflowError). Coordinates
    beyond the core's +-MAX_COORDINATE (1e9 m) are now refused up front.
    """
    config = PlannerConfig(max_iterations=200, timeout=5.0)
    with np.errstate(all='ignore'):
        result = plan(start, goal, obstacles, config)
    assert_typed_failure(result, PlanStatus.INVALID_INPUT)
    assert 'must lie within' in result.message


def test_array_method_does_not_raise():
    """
    A numpy array as method is INVALID_INPUT.

    ``method not in METHODS`` used to compare the array element-wise and raise ValueError
    asking for its truth value.
    """
    result = plan((0.0, 0.0), (1.0, 1.0), [], PlannerConfig(), np.array(['a', 'b']))
    assert_typed_failure(result, PlanStatus.INVALID_INPUT)


def test_an_unprepared_map_takes_the_deadline():
    """A map too big to prepare within timeout gives TIMEOUT, with a hint, and no path."""
    from apf_dwa_planner.core.grid import OccupancyMap
    cells = np.zeros((3000, 3000), dtype=bool)
    cells[1000:2000, 1500] = True
    grid = OccupancyMap(cells, 0.05, (0.0, 0.0, 0.0))
    result = plan((10.0, 75.0), (140.0, 75.0), (), PlannerConfig(timeout=1e-4), grid=grid)
    assert_typed_failure(result, PlanStatus.TIMEOUT)
    assert 'while preparing the map' in result.message and 'PreparedMap' in result.message


def test_a_deadline_inside_an_escape_is_a_timeout(monkeypatch):
    """A deadline met inside the navigation escape's pull is a TIMEOUT, never an exception."""
    import apf_dwa_planner.core.navigation as navigation
    from apf_dwa_planner.core.shortening import DeadlineExceeded

    def late(*args, **kwargs):
        raise DeadlineExceeded()

    monkeypatch.setattr(navigation, 'shortcut_indices', late)
    from apf_dwa_planner.tools.maps import room_with_door
    scene = room_with_door()
    result = plan(scene.start, scene.goal, (), PlannerConfig(), grid=scene.occupancy())
    assert_typed_failure(result, PlanStatus.TIMEOUT)
    assert len(result.raw_path) >= 1 and result.escapes
