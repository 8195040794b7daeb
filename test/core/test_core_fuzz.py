"""
Core-level fuzzing of :func:`apf_dwa_planner.core.plan` with degenerate scenes (issue 5).

``test_core_properties.py`` fuzzes well-formed 10 m x 10 m scenes and checks that garbage
input never raises. This file aims at the geometry in between, where a planner is most
likely to be wrong without noticing:

* start and goal exactly on an obstacle surface, exactly at ``safety_margin`` from it (and
  one ulp either side), equal to each other, or a hair apart;
* duplicated, nested, tangent and heavily overlapping circles, gaps of exactly twice the
  margin, tiny (1e-9 m) and huge (hundreds of m) radii;
* whole scenes moved far from the origin (up to 1e6 m), world bounds through the start or
  goal, a zero margin;
* the same data as lists, tuples, float32, int, Fortran-ordered or strided arrays;
* one corrupted value (NaN, inf, a radius <= 0, beyond 1e9 m, a wrong shape) in an
  otherwise valid input.

For every result: no exception escapes ``plan()``; a SUCCESS has a valid path (start first,
goal last, every raw and optimized segment passes
:func:`~apf_dwa_planner.core.geometry.segments_clear` with ``safety_margin``, every point's
surface distance >= ``safety_margin - 1e-9``), anything else is a typed failure with a
message and an empty optimized path; and the status agrees with an independent check of the
input (bounds, occupancy, validity) wherever the input is not within 1e-9 m of a boundary.
Budgets are small (``max_iterations`` 600, ``timeout`` 0.1 s) so that enclosed cases end fast.
"""

import math
import warnings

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
import numpy as np
import pytest

MAX_ITERATIONS = 600
TIMEOUT = 0.1  # s
BOUNDARY = 1e-9  # m: occupancy within this of the margin may go either way
OFFSETS = [(0.0, 0.0), (1e3, -1e3), (-2.5e5, 7.5e5), (1e6, 1e6)]
unit = st.floats(0.0, 1.0)
angle = st.floats(0.0, 2.0 * math.pi)


def _on_circle(centre, radius, theta):
    """Return the point at angle ``theta`` on the circle, as floats."""
    return (centre[0] + radius * math.cos(theta), centre[1] + radius * math.sin(theta))


def _nudge(value, way):
    """Move a float by one ulp up (way > 0), down (way < 0) or not at all."""
    if way == 0:
        return value
    return float(np.nextafter(value, math.inf if way > 0 else -math.inf))


@st.composite
def degenerate_scenes(draw):
    """
    Draw (start, goal, obstacles (N, 3), world_bounds, margin, step) of a degenerate scene.

    Built in a 10 m box around the origin, then moved by one of :data:`OFFSETS`.
    """
    margin = draw(st.sampled_from([0.0, 0.05, 0.2]))
    step = draw(st.sampled_from([0.05, 0.1, 0.25]))
    start = (draw(st.floats(0.0, 10.0)), draw(st.floats(0.0, 10.0)))
    goal_kind = draw(st.sampled_from(['random', 'random', 'random', 'same', 'hair', 'step']))
    if goal_kind == 'random':
        goal = (draw(st.floats(0.0, 10.0)), draw(st.floats(0.0, 10.0)))
    elif goal_kind == 'same':
        goal = start
    elif goal_kind == 'hair':
        goal = (start[0] + draw(st.sampled_from([1e-12, 5e-324, -1e-9])), start[1])
    else:
        goal = _on_circle(start, step * draw(st.floats(0.5, 1.0)), draw(angle))
    event(f'goal {goal_kind}')
    circles = []
    for _ in range(draw(st.integers(0, 10))):
        kind = draw(st.sampled_from([
            'random', 'random', 'tiny', 'huge', 'duplicate', 'nested', 'tangent', 'gap',
            'between']))
        r = draw(st.floats(0.05, 1.5))
        if kind == 'random':
            circles.append((draw(st.floats(0.0, 10.0)), draw(st.floats(0.0, 10.0)), r))
        elif kind == 'tiny':
            circles.append((draw(st.floats(0.0, 10.0)), draw(st.floats(0.0, 10.0)),
                            draw(st.sampled_from([1e-9, 1e-6, 1e-3]))))
        elif kind == 'huge':
            # A huge circle whose surface passes just beside the start.
            big = draw(st.floats(5.0, 500.0))
            centre = _on_circle(start, big + draw(st.floats(0.0, 3.0)), draw(angle))
            circles.append((centre[0], centre[1], big))
        elif kind in ('duplicate', 'nested', 'tangent') and circles:
            x, y, r0 = circles[draw(st.integers(0, len(circles) - 1))]
            if kind == 'duplicate':
                circles.append((x, y, r0))
            elif kind == 'nested':
                circles.append((x, y, r0 * draw(st.floats(0.01, 1.0))))
            else:
                centre = _on_circle((x, y), r0 + r, draw(angle))
                circles.append((centre[0], centre[1], r))
        elif kind == 'gap':
            # Two circles across the start-goal line, their surfaces 2 margin (+ eps) apart.
            mid = (0.5 * (start[0] + goal[0]), 0.5 * (start[1] + goal[1]))
            theta = draw(angle)
            eps = draw(st.sampled_from([-1e-9, 0.0, 1e-9, 1e-3, 0.05]))
            half = margin + 0.5 * eps
            for sign in (1.0, -1.0):
                centre = _on_circle(mid, sign * (half + r), theta)
                circles.append((centre[0], centre[1], r))
        else:  # 'between' (or a copy of nothing yet): on the straight line
            t = draw(unit)
            circles.append((start[0] + t * (goal[0] - start[0]),
                            start[1] + t * (goal[1] - start[1]), r))
        event(f'circle {kind}')
    if circles and draw(st.integers(0, 2)):
        # Two thirds of the scenes keep start and goal free of the clutter, so plans run.
        rows = np.array(circles)
        keep = np.ones(len(rows), dtype=bool)
        for p in (start, goal):
            keep &= np.hypot(rows[:, 0] - p[0], rows[:, 1] - p[1]) - rows[:, 2] >= margin + 0.01
        circles = [c for c, k in zip(circles, keep) if k]
    # Then, maybe, one circle exactly touching the start or the goal, or exactly at the
    # margin from it, or one ulp either side of those.
    for name, anchor in (('start', start), ('goal', goal)):
        kind = draw(st.sampled_from(['none', 'none', 'none', 'surface', 'margin']))
        if kind != 'none':
            r = draw(st.floats(0.05, 1.5))
            distance = _nudge(r if kind == 'surface' else r + margin,
                              draw(st.sampled_from([-1, 0, 1])))
            centre = _on_circle(anchor, distance, draw(angle))
            circles.append((centre[0], centre[1], r))
        event(f'{name} {kind}')
    obstacles = np.array(circles, dtype=np.float64).reshape(-1, 3)
    bounds_kind = draw(st.sampled_from(['none', 'none', 'none', 'box', 'tight', 'cut']))
    if bounds_kind == 'box':
        bounds = (-1.0, -1.0, 11.0, 11.0)
    elif bounds_kind == 'tight':
        # The border runs through the start and the goal (a sliver when they share x).
        bounds = (min(start[0], goal[0]), min(start[1], goal[1]) - 1.0,
                  max(start[0], goal[0]), max(start[1], goal[1]) + 1.0)
    elif bounds_kind == 'cut':
        bounds = (2.0, 2.0, 8.0, 8.0)  # start or goal may lie outside
    else:
        bounds = ()
    ox, oy = draw(st.sampled_from(OFFSETS))
    start = (start[0] + ox, start[1] + oy)
    goal = start if goal_kind == 'same' else (goal[0] + ox, goal[1] + oy)
    obstacles = obstacles + np.array([ox, oy, 0.0])
    if bounds:
        xmin, ymin, xmax, ymax = (bounds[0] + ox, bounds[1] + oy, bounds[2] + ox,
                                  bounds[3] + oy)
        # The config needs xmin < xmax: widen a zero-width world by one ulp.
        bounds = (xmin, ymin, max(xmax, _nudge(xmin, 1)), ymax)
    return start, goal, obstacles, bounds, margin, step


def _containers(draw_from, obstacles, start, goal):
    """Return (obstacles, start, goal) in the container chosen by ``draw_from``."""
    if draw_from == 'list':
        return obstacles.tolist(), list(start), list(goal)
    if draw_from == 'tuple':
        return tuple(map(tuple, obstacles.tolist())), tuple(start), tuple(goal)
    if draw_from == 'float32':
        return (obstacles.astype(np.float32), np.array(start, dtype=np.float32),
                np.array(goal, dtype=np.float32))
    if draw_from == 'fortran':
        return np.asfortranarray(obstacles), np.array(start), np.array(goal)
    if draw_from == 'strided':
        doubled = np.repeat(obstacles, 2, axis=0)[::2]
        pts = np.array([start[0], -1.0, start[1]])[::2]
        return doubled, pts, np.array(goal)
    if draw_from == 'readonly':
        frozen = obstacles.copy()
        frozen.setflags(write=False)
        return frozen, np.array(start), np.array(goal)
    return obstacles, start, goal


def surface(points, obstacles):
    """Return the distance from each point to the nearest surface, shape (K,) (inf if none)."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(obstacles) == 0:
        return np.full(len(points), math.inf)
    return np.min(np.hypot(obstacles[None, :, 0] - points[:, None, 0],
                           obstacles[None, :, 1] - points[:, None, 1]) - obstacles[None, :, 2],
                  axis=1)


def check_contract(result, start, goal, obstacles, config):
    """
    Check one result: a valid path on SUCCESS, a typed failure otherwise.

    ``start``, ``goal`` and ``obstacles`` are float64 arrays of what ``plan`` was given.
    """
    assert isinstance(result, PlanResult)
    assert isinstance(result.status, PlanStatus)
    assert isinstance(result.message, str) and result.message.strip()
    assert result.iterations <= config.max_iterations
    assert result.planning_time >= 0.0
    assert result.num_escapes == sum(1 for e in result.escapes if e.escaped)
    raw, short = result.raw_path, result.optimized_path
    for e in result.escapes:
        assert 0 <= e.start_index <= e.end_index < len(raw)
    margin = config.safety_margin
    # 1e-9 m, widened by the rounding of coordinates far from the origin (8 ulp of the
    # largest one: 2e-9 m at 1e6 m).
    scale = max([abs(float(v)) for v in (*start, *goal)] + [0.0])
    tol = 1e-9 + 8.0 * float(np.spacing(scale))
    shrunk = obstacles.copy()
    shrunk[:, 2] -= tol
    if not result.success:
        assert short.shape == (0, 2)
        assert math.isnan(result.optimized_length)
        return
    for path in (raw, short):
        assert path.ndim == 2 and path.shape[1] == 2 and len(path) >= 1
        assert np.all(np.isfinite(path))
        assert path[0].tolist() == start.tolist(), (path[0], start)
        assert path[-1].tolist() == goal.tolist(), (path[-1], goal)
        gaps = surface(path, obstacles)
        assert np.all(gaps >= margin - tol), (
            f'point {path[np.argmin(gaps)]} is {gaps.min()!r} m from a surface')
        if len(path) > 1 and len(obstacles):
            # The same tolerance as for the points: a segment that starts exactly
            # on a surface with a zero margin has d = r exactly, which rounding may put an
            # ulp below r.
            clear = segments_clear(path[:-1], path[1:], shrunk, margin)
            assert clear.all(), f'segments {np.flatnonzero(~clear)} fail the rectangle test'
        if config.bounds is not None:
            xmin, ymin, xmax, ymax = config.bounds
            assert np.all((path[:, 0] >= xmin) & (path[:, 0] <= xmax)
                          & (path[:, 1] >= ymin) & (path[:, 1] <= ymax))
    steps = np.hypot(*np.diff(raw, axis=0).T)
    assert np.all(steps <= max(config.step_size, config.goal_tolerance) + tol)
    assert math.isfinite(result.raw_length) and math.isfinite(result.optimized_length)
    assert result.optimized_length <= result.raw_length + tol * len(raw)


def check_status_agrees(result, start, goal, obstacles, config):
    """Check the status against an independent reading of a valid input."""
    status = result.status
    assert status is not PlanStatus.INVALID_INPUT, result.message
    bounds = config.bounds

    def inside(p):
        return bounds is None or (bounds[0] <= p[0] <= bounds[2]
                                  and bounds[1] <= p[1] <= bounds[3])

    outside = not (inside(start) and inside(goal))
    assert (status is PlanStatus.OUT_OF_BOUNDS) == outside, result.message
    if outside:
        return
    margin = config.safety_margin
    checks = ((start, PlanStatus.START_OCCUPIED), (goal, PlanStatus.GOAL_OCCUPIED))
    for point, code in checks:
        gap = float(surface(point, obstacles)[0])
        if abs(gap - margin) <= BOUNDARY:
            return  # on the boundary: either reading is right, later codes undecidable
        if gap < margin:
            assert status is code, (result.message, gap)
            return
        assert status is not code, (result.message, gap)
    if start.tolist() == goal.tolist():
        assert status is PlanStatus.SUCCESS, result.message
        assert result.raw_path.tolist() == [start.tolist()]
    if len(obstacles) == 0 and bounds is None:
        assert status in (PlanStatus.SUCCESS, PlanStatus.TIMEOUT), result.message


def run(start, goal, obstacles, config, method):
    """Call ``plan`` with numpy warnings silenced (overflow is not an error here)."""
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        return plan(start, goal, obstacles, config, method)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@example(scene=((5.0, 5.0), (5.0, 5.0), np.array([[5.0, 5.7, 0.5]]), (), 0.2, 0.1),
         method='improved', mode='paper', container='array')
@example(scene=((1.0, 5.0), (9.0, 5.0), np.array([[5.0, 4.3, 0.5], [5.0, 5.7, 0.5]]), (),
                0.2, 0.1), method='improved', mode='optimal', container='list')
# Start and goal exactly on the surface with a zero margin: the first segment has d = r.
@example(scene=((0.0, 0.0), (0.0, 2.0), np.array([[0.0, 1.0, 1.0]]), (), 0.0, 0.05),
         method='improved', mode='paper', container='array')
@given(scene=degenerate_scenes(), method=st.sampled_from(METHODS),
       mode=st.sampled_from(SHORTENING_MODES),
       container=st.sampled_from(['array', 'list', 'tuple', 'float32', 'fortran', 'strided',
                                  'readonly']))
def test_degenerate_scenes_keep_the_contract(scene, method, mode, container):
    """Valid but degenerate scenes: a valid path or a typed failure that fits the input."""
    start, goal, obstacles, bounds, margin, step = scene
    config = PlannerConfig(safety_margin=margin, step_size=step, goal_tolerance=step,
                           world_bounds=bounds, shortening=mode,
                           max_iterations=MAX_ITERATIONS, timeout=TIMEOUT)
    given_obstacles, given_start, given_goal = _containers(container, obstacles, start, goal)
    result = run(given_start, given_goal, given_obstacles, config, method)
    event(f'{method} {result.status.value}')
    # What plan() saw, independently converted.
    seen_obstacles = np.asarray(given_obstacles, dtype=np.float64).reshape(-1, 3)
    seen_start = np.asarray(given_start, dtype=np.float64).reshape(-1)
    seen_goal = np.asarray(given_goal, dtype=np.float64).reshape(-1)
    check_contract(result, seen_start, seen_goal, seen_obstacles, config)
    check_status_agrees(result, seen_start, seen_goal, seen_obstacles, config)


CORRUPTIONS = ['nan', 'inf', '-inf', 'zero_radius', 'negative_radius', 'huge_centre',
               'huge_radius', 'two_columns', 'four_columns', 'ragged', 'three_dims',
               'string', 'start_nan', 'goal_inf', 'start_huge', 'goal_three', 'goal_none',
               'start_text']


@st.composite
def corrupted_inputs(draw):
    """Draw a valid 10 m scene with exactly one corruption; return it and its kind."""
    n = draw(st.integers(1, 8))
    rows = [[draw(st.floats(0.0, 10.0)), draw(st.floats(0.0, 10.0)),
             draw(st.floats(0.1, 1.0))] for _ in range(n)]
    start = [draw(st.floats(0.0, 10.0)), draw(st.floats(0.0, 10.0))]
    goal = [draw(st.floats(0.0, 10.0)), draw(st.floats(0.0, 10.0))]
    kind = draw(st.sampled_from(CORRUPTIONS))
    i = draw(st.integers(0, n - 1))
    j = draw(st.integers(0, 2))
    obstacles = rows
    if kind in ('nan', 'inf', '-inf'):
        rows[i][j] = float(kind)
    elif kind == 'zero_radius':
        rows[i][2] = draw(st.sampled_from([0.0, -0.0]))
    elif kind == 'negative_radius':
        rows[i][2] = -draw(st.floats(5e-324, 1e300))
    elif kind == 'huge_centre':
        rows[i][draw(st.integers(0, 1))] = draw(st.sampled_from([1.0000001e9, -1e12, 1e300]))
    elif kind == 'huge_radius':
        rows[i][2] = draw(st.sampled_from([1.0000001e9, 1e300, 1.7976931348623157e308]))
    elif kind == 'two_columns':
        obstacles = np.array(rows)[:, :2]
    elif kind == 'four_columns':
        obstacles = np.hstack([np.array(rows), np.ones((n, 1))])
    elif kind == 'ragged':
        obstacles = rows + [[1.0, 2.0]]
    elif kind == 'three_dims':
        obstacles = np.array(rows)[None, :, :].repeat(2, axis=0)
    elif kind == 'string':
        rows[i][j] = 'x'
    elif kind == 'start_nan':
        start[draw(st.integers(0, 1))] = math.nan
    elif kind == 'goal_inf':
        goal[draw(st.integers(0, 1))] = -math.inf
    elif kind == 'start_huge':
        start[draw(st.integers(0, 1))] = draw(st.sampled_from([2e9, -1e300]))
    elif kind == 'goal_three':
        goal = goal + [0.0]
    elif kind == 'goal_none':
        goal = [None, goal[1]]
    elif kind == 'start_text':
        start = 'origin'
    return start, goal, obstacles, kind


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=corrupted_inputs(), method=st.sampled_from(METHODS),
       bounds=st.sampled_from([(), (0.0, 0.0, 10.0, 10.0)]))
def test_one_corrupted_value_is_invalid_input(data, method, bounds):
    """A single bad value anywhere makes the whole plan INVALID_INPUT, saying where."""
    start, goal, obstacles, kind = data
    event(kind)
    config = PlannerConfig(world_bounds=bounds, max_iterations=MAX_ITERATIONS,
                           timeout=TIMEOUT)
    result = run(start, goal, obstacles, config, method)
    assert result.status is PlanStatus.INVALID_INPUT, (kind, result.status, result.message)
    assert result.message.strip()
    word = 'start' if kind.startswith('start') else 'goal' if kind.startswith('goal') \
        else 'obstacle'
    assert word in result.message, (kind, result.message)
    assert result.optimized_path.shape == (0, 2) and math.isnan(result.optimized_length)
    assert result.iterations == 0


@pytest.mark.parametrize('margin', [0.0, 0.2])
@pytest.mark.parametrize('method', METHODS)
def test_enclosed_start_and_goal_end_within_the_budget(margin, method):
    """Start or goal inside a closed ring: a typed failure within max_iterations."""
    angles = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
    ring = np.stack([5.0 + 1.5 * np.cos(angles), 5.0 + 1.5 * np.sin(angles),
                     np.full(24, 0.45)], axis=1)
    config = PlannerConfig(safety_margin=margin, max_iterations=MAX_ITERATIONS, timeout=30.0)
    for start, goal in (((5.0, 5.0), (0.5, 0.5)), ((0.5, 0.5), (5.0, 5.0))):
        result = run(start, goal, ring, config, method)
        check_contract(result, np.array(start), np.array(goal), ring, config)
        assert result.status is PlanStatus.NO_VALID_PATH, result.message
        inner = np.hypot(result.raw_path[:, 0] - 5.0, result.raw_path[:, 1] - 5.0) < 1.5
        assert inner.all() or not inner.any()  # never crossed the wall
