"""
Tests of the exact shortest-path reference solver (apf_dwa_planner.tools.reference).

The solver is validated against hand-computed lengths and against an independent fine-grid
search: a 32-connected grid over the world rectangle whose edges are tested exactly against
the inflated circles. Every grid path is itself a collision-free polyline, so its length is an
upper bound of the true optimum that converges from above as the grid is refined; the
reference must lie below it and within a few per cent of it.
"""

import math

from apf_dwa_planner.tools.reference import ReferencePath
from apf_dwa_planner.tools.reference import shortest_path
from apf_dwa_planner.tools.reference import shortest_path_length
from apf_dwa_planner.tools.tangents import barriers as _barriers
import numpy as np
import pytest


def _grid_moves(reach: int = 3):
    """Primitive grid offsets (dx, dy) with max(|dx|, |dy|) <= reach (32 for reach 3)."""
    return [(dx, dy) for dx in range(-reach, reach + 1) for dy in range(-reach, reach + 1)
            if (dx or dy) and math.gcd(abs(dx), abs(dy)) == 1]


def grid_shortest_length(start, goal, obstacles, clearance, box, spacing):
    """
    Length in m of the shortest 32-connected grid path (start and goal on grid nodes).

    Bellman-Ford relaxation over a grid of spacing ``spacing`` covering ``box``; an edge is
    usable only when the segment between its nodes keeps a distance of at least ``r +
    clearance`` from every centre (an exact segment-circle test). Returns inf when the grid
    has no path.
    """
    x0, y0, x1, y1 = box
    nx = int(round((x1 - x0) / spacing)) + 1
    ny = int(round((y1 - y0) / spacing)) + 1
    gx, gy = np.meshgrid(x0 + spacing * np.arange(nx), y0 + spacing * np.arange(ny))
    nodes = np.stack([gx.ravel(), gy.ravel()], axis=1)
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    centres = obstacles[:, :2]
    radii = obstacles[:, 2] + clearance

    def index(p):
        ix, iy = (p[0] - x0) / spacing, (p[1] - y0) / spacing
        assert abs(ix - round(ix)) < 1e-9 and abs(iy - round(iy)) < 1e-9, 'snap to the grid'
        return int(round(iy)), int(round(ix))

    moves = []
    for dx, dy in _grid_moves():
        ab = np.array([dx, dy], dtype=float) * spacing
        ac = centres[None, :, :] - nodes[:, None, :]
        t = np.clip(ac @ ab / (ab @ ab), 0.0, 1.0)
        diff = ac - t[:, :, None] * ab
        clear = np.all(np.sum(diff * diff, axis=2) >= radii ** 2, axis=1).reshape(ny, nx)
        src = (slice(max(0, -dy), ny - max(0, dy)), slice(max(0, -dx), nx - max(0, dx)))
        dst = (slice(max(0, dy), ny + min(0, dy)), slice(max(0, dx), nx + min(0, dx)))
        moves.append((src, dst, clear[src], spacing * math.hypot(dx, dy)))
    dist = np.full((ny, nx), np.inf)
    dist[index(start)] = 0.0
    while True:
        new = dist.copy()
        for src, dst, clear, weight in moves:
            np.minimum(new[dst], np.where(clear, dist[src] + weight, np.inf), out=new[dst])
        if np.array_equal(new, dist):
            return float(dist[index(goal)])
        dist = new


def _assert_path_valid(ref: ReferencePath, start, goal, obstacles, clearance, box=None):
    """Check endpoints, clearance (up to the arc sampling sag) and the polyline length."""
    path = ref.path
    assert path.shape[1] == 2 and len(path) >= 2
    np.testing.assert_allclose(path[0], start, atol=1e-12)
    np.testing.assert_allclose(path[-1], goal, atol=1e-12)
    obstacles = np.asarray(obstacles, dtype=float).reshape(-1, 3)
    # Dense samples along the polyline.
    t = np.linspace(0.0, 1.0, 21)[None, :, None]
    samples = (path[:-1, None, :] + t * (path[1:] - path[:-1])[:, None, :]).reshape(-1, 2)
    if len(obstacles):
        d = np.linalg.norm(samples[:, None, :] - obstacles[None, :, :2], axis=2)
        clearance_left = d - obstacles[None, :, 2] - clearance
        sag = (obstacles[:, 2].max() + clearance) * (1 - math.cos(math.radians(1.0) / 2))
        assert clearance_left.min() >= -sag - 1e-9
    if box is not None:
        assert np.all(samples >= np.array(box[:2]) - 1e-9)
        assert np.all(samples <= np.array(box[2:]) + 1e-9)
    polyline = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    assert polyline <= ref.length + 1e-9
    assert polyline >= ref.length * (1 - 1e-4)


def test_no_obstacles_is_the_straight_line():
    ref = shortest_path((0.5, -1.0), (3.5, 3.0), [], clearance=0.2)
    assert ref.exists and ref.reason == 'ok'
    assert ref.length == pytest.approx(5.0, abs=1e-12)
    np.testing.assert_allclose(ref.path, [[0.5, -1.0], [3.5, 3.0]])


def test_start_equals_goal_has_zero_length():
    ref = shortest_path((1.0, 1.0), (1.0, 1.0), [(3.0, 3.0, 0.5)], clearance=0.2)
    assert ref.exists and ref.length == 0.0


def test_obstacle_off_the_line_is_ignored():
    ref = shortest_path((0.0, 0.0), (4.0, 0.0), [(2.0, 1.0, 0.5)], clearance=0.2)
    assert ref.length == pytest.approx(4.0, abs=1e-12)


def test_one_obstacle_straddling_the_line_by_hand():
    # Inflated radius R = 0.8 + 0.2 = 1 at distance d = 2 from both ends: each tangent has
    # length sqrt(d^2 - R^2) = sqrt(3) and touches the circle pi/3 away from the end's
    # direction, so the arc between the two tangent points spans pi - 2 pi/3 = pi/3.
    obstacles = [(2.0, 0.0, 0.8)]
    ref = shortest_path((0.0, 0.0), (4.0, 0.0), obstacles, clearance=0.2)
    assert ref.exists
    assert ref.length == pytest.approx(2.0 * math.sqrt(3.0) + math.pi / 3.0, rel=1e-12)
    _assert_path_valid(ref, (0.0, 0.0), (4.0, 0.0), obstacles, 0.2)
    assert shortest_path_length((0.0, 0.0), (4.0, 0.0), obstacles, 0.2) == ref.length


def test_endpoints_on_the_inflated_circle_follow_half_of_it():
    # Start and goal touch the inflated circle: the shortest path is half its circumference.
    ref = shortest_path((1.0, 0.0), (3.0, 0.0), [(2.0, 0.0, 0.7)], clearance=0.3)
    assert ref.exists
    assert ref.length == pytest.approx(math.pi, rel=1e-9)


def test_two_overlapping_obstacles_by_hand():
    # Two unit circles 1 m apart overlap; the path wraps the union from above: tangent from
    # the start to the first circle, arc to its top, the outer bitangent y = 1 (length 1),
    # then the mirror image. The notch between the circles is never entered.
    obstacles = [(4.5, 0.0, 1.0), (5.5, 0.0, 1.0)]
    ref = shortest_path((0.0, 0.0), (10.0, 0.0), obstacles)
    half = math.sqrt(4.5 ** 2 - 1.0) + (math.pi / 2.0 - math.acos(1.0 / 4.5))
    assert ref.length == pytest.approx(2.0 * half + 1.0, rel=1e-12)
    _assert_path_valid(ref, (0.0, 0.0), (10.0, 0.0), obstacles, 0.0)


def test_contained_and_duplicate_obstacles_change_nothing():
    base = [(2.0, 0.0, 0.8)]
    extra = base + [(2.0, 0.0, 0.8), (2.1, 0.1, 0.3)]
    a = shortest_path((0.0, 0.0), (4.0, 0.0), base, clearance=0.2)
    b = shortest_path((0.0, 0.0), (4.0, 0.0), extra, clearance=0.2)
    assert b.length == pytest.approx(a.length, rel=1e-12)


def test_start_inside_an_inflated_obstacle_has_no_path():
    # 0.1 m from the surface of a 0.5 m obstacle, with a clearance of 0.2 m.
    ref = shortest_path((0.0, 0.0), (5.0, 0.0), [(0.6, 0.0, 0.5)], clearance=0.2)
    assert not ref.exists and ref.reason == 'start_occupied'
    assert math.isinf(ref.length) and ref.path.shape == (0, 2)


def test_goal_inside_an_inflated_obstacle_has_no_path():
    ref = shortest_path((0.0, 0.0), (5.0, 0.0), [(5.0, 0.65, 0.5)], clearance=0.2)
    assert not ref.exists and ref.reason == 'goal_occupied'


def test_enclosed_goal_has_no_path():
    # Twelve overlapping circles on a ring of radius 1.5 m around the goal.
    angles = np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False)
    ring = [(5.0 + 1.5 * math.cos(a), 5.0 + 1.5 * math.sin(a), 0.35) for a in angles]
    ref = shortest_path((0.5, 0.5), (5.0, 5.0), ring, clearance=0.2, bounds=(0, 0, 10, 10))
    assert not ref.exists and ref.reason == 'unreachable'
    # Without the inflation the 12 gaps of 0.08 m are open.
    assert shortest_path((0.5, 0.5), (5.0, 5.0), ring, clearance=0.0).exists


def test_endpoints_outside_bounds_are_reported():
    box = (0.0, 0.0, 10.0, 10.0)
    assert shortest_path((-1.0, 1.0), (5.0, 5.0), [], bounds=box).reason == 'start_out_of_bounds'
    assert shortest_path((1.0, 1.0), (5.0, 11.0), [], bounds=box).reason == 'goal_out_of_bounds'


def test_bounds_force_the_longer_side():
    # The obstacle crosses the lower wall: unbounded, the path would pass below it.
    obstacles = [(5.0, 0.6, 1.0)]
    start, goal, box = (1.0, 0.2), (9.0, 0.2), (0.0, 0.0, 10.0, 5.0)
    free = shortest_path(start, goal, obstacles)
    boxed = shortest_path(start, goal, obstacles, bounds=box)
    assert free.exists and boxed.exists
    assert np.min(free.path[:, 1]) < 0.0  # goes below the wall when allowed to
    assert boxed.length > free.length + 0.1
    _assert_path_valid(boxed, start, goal, obstacles, 0.0, box)
    # An obstacle touching both walls of a corridor blocks it completely.
    wall = [(5.0, 1.0, 1.05)]
    assert not shortest_path(start, goal, wall, bounds=(0.0, 0.0, 10.0, 2.0)).exists
    assert shortest_path(start, goal, wall).exists


@pytest.mark.parametrize('bad', [
    {'start': (math.nan, 0.0)},
    {'goal': (0.0, math.inf)},
    {'obstacles': [(1.0, 1.0, -0.5)]},
    {'obstacles': [(1.0, math.nan, 0.5)]},
    {'obstacles': [(1.0, 1.0)]},
    {'clearance': -0.1},
    {'bounds': (0.0, 0.0, -1.0, 10.0)},
])
def test_invalid_input_raises_a_clear_error(bad):
    args = {'start': (0.0, 0.0), 'goal': (5.0, 5.0), 'obstacles': [(2.0, 2.0, 0.5)],
            'clearance': 0.2, 'bounds': None}
    args.update(bad)
    with pytest.raises(ValueError):
        shortest_path(**args)


def test_result_is_frozen():
    ref = shortest_path((0.0, 0.0), (4.0, 0.0), [(2.0, 0.0, 0.8)], clearance=0.2)
    with pytest.raises(AttributeError):
        ref.length = 0.0
    with pytest.raises(ValueError):
        ref.path[0, 0] = 1.0


def _random_scene(seed, n, radius_range):
    """Seeded 10 x 10 scene; start and goal on the 0.1 m grid, kept clear of obstacles."""
    rng = np.random.default_rng(seed)
    start, goal = np.array([0.5, 0.5]), np.array([9.5, 9.5])
    obstacles = []
    while len(obstacles) < n:
        x, y = rng.uniform(1.0, 9.0, 2)
        r = rng.uniform(*radius_range)
        if min(np.hypot(*(start - (x, y))), np.hypot(*(goal - (x, y)))) > r + 0.5:
            obstacles.append((x, y, r))
    return tuple(start), tuple(goal), np.array(obstacles)


@pytest.mark.parametrize('seed, n, radius_range', [
    (0, 10, (0.5, 0.5)),
    (1, 25, (0.5, 0.5)),
    (2, 25, (0.5, 0.5)),
    (3, 15, (0.2, 1.0)),
    (4, 20, (0.2, 1.0)),
    (5, 8, (0.8, 1.4)),
])
def test_matches_a_fine_grid_search(seed, n, radius_range):
    start, goal, obstacles = _random_scene(seed, n, radius_range)
    box = (0.0, 0.0, 10.0, 10.0)
    clearance = 0.2
    ref = shortest_path(start, goal, obstacles, clearance, box)
    grid = grid_shortest_length(start, goal, obstacles, clearance, box, 0.1)
    assert math.isfinite(grid), f'the grid found no path in scene {seed}'
    assert ref.exists
    # Upper bound: every grid path is a valid path. Lower: 32-connected grid error < 1.4 %
    # plus the discretisation near obstacles.
    assert ref.length <= grid + 1e-9
    assert ref.length >= grid * (1.0 - 0.03)
    _assert_path_valid(ref, start, goal, obstacles, clearance, box)


def test_grid_search_agrees_on_the_hand_case():
    # The grid validator itself, checked against the hand-computed length.
    obstacles = [(2.0, 0.0, 0.8)]
    grid = grid_shortest_length((0.0, 0.0), (4.0, 0.0), obstacles, 0.2, (-1, -2, 5, 2), 0.05)
    exact = 2.0 * math.sqrt(3.0) + math.pi / 3.0
    assert exact <= grid <= exact * 1.02


def test_twenty_five_obstacles_build_a_full_graph():
    start, goal, obstacles = _random_scene(7, 25, (0.5, 0.5))
    ref = shortest_path(start, goal, obstacles, 0.2, (0.0, 0.0, 10.0, 10.0))
    assert ref.exists and ref.num_nodes > 100 and ref.num_edges > ref.num_nodes / 2


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_arc_barriers_mark_every_change_of_blocking(seed):
    # The arcs rely on the barrier angles: along each circle, whether a point is inside
    # another circle or outside the bounds may only change at a barrier.
    rng = np.random.default_rng(seed)
    n = 12
    centres = rng.uniform(0.0, 6.0, (n, 2))
    radii = rng.uniform(0.3, 1.2, n)
    box = np.array([0.0, 0.0, 6.0, 6.0])
    circle, angle = _barriers(centres, radii, box, 1e-9)
    theta = np.linspace(0.0, 2.0 * math.pi, 7201)
    changes = 0
    for i in range(n):
        pts = centres[i] + radii[i] * np.stack([np.cos(theta), np.sin(theta)], axis=1)
        d = np.linalg.norm(pts[:, None, :] - centres[None, :, :], axis=2)
        d[:, i] = np.inf
        blocked = np.any(d < radii[None, :], axis=1)
        blocked |= np.any(pts < box[:2], axis=1) | np.any(pts > box[2:], axis=1)
        mine = np.sort(angle[circle == i])
        for k in np.nonzero(blocked[1:] != blocked[:-1])[0]:
            changes += 1
            assert np.any((mine >= theta[k] - 1e-9) & (mine <= theta[k + 1] + 1e-9)), (i, k)
    assert changes > 10  # the scenes do overlap and cross the bounds
