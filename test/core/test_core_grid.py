"""
Occupancy maps in the core (apf_dwa_planner.core.grid, issue 10): the model and its tests.

The cells' values and the map's frame, the exactness of the clearance and rectangle tests
against the cells' discs, the resolution-independence of the field (a disc drawn into a grid
against the disc itself), and the start and goal checks of a plan on a map.
"""

import math

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.grid import MAX_CELLS
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.core.gridfield import GridField
from apf_dwa_planner.core.obstacles import DiscField
from apf_dwa_planner.tools import maps
from apf_dwa_planner.tools.grid_reference import square_clearance
import numpy as np
import pytest

MARGIN = PlannerConfig().safety_margin


def field_of(grid, circles=()):
    """Build a GridField as plan() does, for direct questions."""
    circles = np.asarray(circles, dtype=np.float64).reshape(-1, 3)
    return GridField(PreparedMap(grid), 2.5, 1.0, circles, safety_reach=1.0)


def cell_discs(grid, frame=False):
    """
    Every occupied cell's circumscribed disc as (x, y, r) rows, in the world frame.

    With ``frame``, the ring of cells just outside the map too (outside counts as occupied).
    """
    h = grid.resolution
    occupied = grid.occupied
    if frame:
        occupied = np.ones((grid.shape[0] + 2, grid.shape[1] + 2), dtype=bool)
        occupied[1:-1, 1:-1] = grid.occupied
    rows, cols = np.nonzero(occupied)
    shift = 1 if frame else 0
    centres = [grid.to_world(complex((c - shift + 0.5) * h, (r - shift + 0.5) * h))
               for r, c in zip(rows, cols)]
    return np.array([[z.real, z.imag, h / math.sqrt(2.0)] for z in centres]).reshape(-1, 3)


def random_map(seed, shape=(40, 50), resolution=0.1, origin=(0.0, 0.0, 0.0)):
    rng = np.random.default_rng(seed)
    values = np.zeros(shape, dtype=np.int8)
    for _ in range(6):
        r, c = rng.integers(0, shape[0] - 4), rng.integers(0, shape[1] - 4)
        values[r:r + rng.integers(1, 6), c:c + rng.integers(1, 6)] = 100
    return OccupancyMap.from_values(values, resolution, origin)


# --- the cells' values ---------------------------------------------------------------------

@pytest.mark.parametrize('threshold, unknown, expected', [
    (65, True, [[False, False, True, True], [True, False, False, True]]),
    (65, False, [[False, False, True, True], [False, False, False, True]]),
    (50, True, [[False, True, True, True], [True, False, True, True]]),
    (100, False, [[False, False, False, True], [False, False, False, False]]),
])
def test_values_follow_the_threshold_and_the_unknown_rule(threshold, unknown, expected):
    values = [[0, 50, 65, 100], [-1, 10, 64, 99]]
    grid = OccupancyMap.from_values(values, 0.05, (0.0, 0.0, 0.0), threshold, unknown)
    assert grid.occupied.tolist() == expected


def test_unknown_beside_a_wall_is_occupied_when_unknown_is_free():
    """With unknown_is_obstacle false, unknown cells touching an occupied one (8 ways) are."""
    values = np.array([[-1, -1, -1, -1, 0],
                       [-1, 100, -1, -1, -1],
                       [0, -1, -1, -1, 70],
                       [-1, 0, 0, -1, -1]])
    free = OccupancyMap.from_values(values, 0.05, (0.0, 0.0, 0.0), 65, False).occupied
    touching = [[1, 1, 1, 0, 0],
                [1, 1, 1, 1, 1],
                [0, 1, 1, 1, 1],
                [0, 0, 0, 1, 1]]
    assert free.astype(int).tolist() == touching
    # Known cells keep their value; with unknown_is_obstacle every unknown cell is occupied.
    known = values >= 0
    assert (free[known] == (values[known] >= 65)).all()
    blocked = OccupancyMap.from_values(values, 0.05, (0.0, 0.0, 0.0), 65, True).occupied
    assert (blocked == ((values == -1) | (values >= 65))).all()
    # Below the threshold a value is no wall: the unknown cells beside it stay free.
    assert not OccupancyMap.from_values(values, 0.05, (0.0, 0.0, 0.0), 80, False).occupied[
        2:, 3:].any()


def test_a_path_round_a_wall_seen_from_one_side_keeps_the_margin_from_its_hidden_side():
    """A wall seen from the south only: the plan round its end keeps off the unknown side."""
    values = np.full((60, 80), -1, dtype=np.int8)         # 4 x 3 m at 0.05 m, all unknown
    values[:20, :] = 0                                    # seen: free south of y = 1 m
    values[20, :60] = 100                                 # the seen face of a wall, x < 3 m
    start, goal = (1.0, 0.5), (1.0, 1.6)                  # round the wall's east end
    result = plan(start, goal, config=PlannerConfig(),
                  grid=OccupancyMap.from_values(values, 0.05, (0.0, 0.0, 0.0), 65, False))
    assert result.success, result.message
    hidden = np.zeros_like(values)
    hidden[21, :61] = 100                                 # the unknown row behind the face
    hidden[20, 60] = 100                                  # and beside its end
    grid = OccupancyMap.from_values(hidden, 0.05, (0.0, 0.0, 0.0))
    for path in (result.raw_path, result.optimized_path):
        assert min(square_clearance(grid, a, b, 1.0)
                   for a, b in zip(path[:-1], path[1:])) >= MARGIN - 1e-9


@pytest.mark.parametrize('values, resolution, origin, words', [
    ([[0, 101]], 0.05, (0, 0, 0), 'got 101 at row 0, column 1'),
    ([[0, -2]], 0.05, (0, 0, 0), 'got -2 at row 0, column 1'),
    ([0, 1, 2], 0.05, (0, 0, 0), 'rows and columns'),
    (np.zeros((0, 3)), 0.05, (0, 0, 0), 'rows and columns'),
    ([[0]], 0.0, (0, 0, 0), 'positive number'),
    ([[0]], float('nan'), (0, 0, 0), 'positive number'),
    ([[0]], -0.05, (0, 0, 0), 'positive number'),
    ([[0]], 0.05, (0, 0), 'three finite numbers'),
    ([[0]], 0.05, (0, float('inf'), 0), 'three finite numbers'),
    ([[0]], 0.05, ('a', 0, 0), 'origin must be'),
])
def test_bad_maps_are_refused_with_one_line_naming_the_problem(values, resolution, origin,
                                                               words):
    with pytest.raises(ValueError) as error:
        OccupancyMap.from_values(values, resolution, origin)
    assert words in str(error.value) and '\n' not in str(error.value)


def test_a_map_beyond_max_cells_is_refused_before_it_is_copied():
    huge = np.broadcast_to(np.False_, (MAX_CELLS // 4000 + 1, 4000))   # a view, no memory
    with pytest.raises(ValueError, match='at most 25000000'):
        OccupancyMap(huge, 0.05)


def test_the_map_is_frozen():
    grid = OccupancyMap.from_values([[0, 100]], 0.05, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError):
        grid.occupied[0, 0] = True


# --- the frame -----------------------------------------------------------------------------

@pytest.mark.parametrize('yaw', [0.0, 0.7, -2.5, math.pi])
def test_map_and_world_frames_are_inverse_and_the_origin_is_the_corner(yaw):
    grid = OccupancyMap(np.zeros((20, 30), dtype=bool), 0.1, (3.0, -2.0, yaw))
    assert grid.to_world(0j) == pytest.approx(3.0 - 2.0j)
    for m in (1.0 + 0.5j, 2.9 + 1.9j, 0.05 + 1.0j):
        assert grid.to_map(grid.to_world(m)) == pytest.approx(m)
        assert grid.contains(grid.to_world(m))
    assert not grid.contains(grid.to_world(-0.01 + 1.0j))
    assert not grid.contains(grid.to_world(1.0 + 2.01j))
    # The first column runs along the x axis of the map frame, turned by the yaw.
    assert grid.to_world(1.0 + 0j) - grid.to_world(0j) == pytest.approx(
        complex(math.cos(yaw), math.sin(yaw)))
    xmin, ymin, xmax, ymax = grid.extent()
    for corner in (0j, 3.0 + 0j, 3.0 + 2.0j, 2.0j):
        z = grid.to_world(corner)
        assert xmin - 1e-9 <= z.real <= xmax + 1e-9 and ymin - 1e-9 <= z.imag <= ymax + 1e-9


# --- exact against the cells' discs --------------------------------------------------------

@pytest.mark.parametrize('seed', range(4))
@pytest.mark.parametrize('yaw', [0.0, 0.6])
def test_clearance_is_exact_against_the_cell_discs_and_safe_for_the_squares(seed, yaw):
    grid = random_map(seed, origin=(1.0, -1.0, yaw))
    field = field_of(grid)
    discs = cell_discs(grid, frame=True)
    rng = np.random.default_rng(seed)
    local = rng.uniform([0.0, 0.0], [5.0, 4.0], size=(80, 2))
    points = np.array([[z.real, z.imag] for z in (grid.to_world(complex(*p)) for p in local)])
    exact = field.global_clearance(points)
    truth = np.min(np.hypot(points[:, None, 0] - discs[None, :, 0],
                            points[:, None, 1] - discs[None, :, 1]) - discs[None, :, 2], axis=1)
    # Exact below safety_reach (where the margin is decided), a lower bound beyond it.
    near = truth < field.safety_reach
    assert near.sum() > 40
    assert np.allclose(exact[near], truth[near], atol=1e-9)
    assert np.all(exact <= truth + 1e-9)
    squares = np.array([square_clearance(grid, p, p, 6.0) for p in points])
    assert np.all(exact <= squares + 1e-9)                     # the discs hold the squares
    slack = grid.resolution * (math.sqrt(0.5) - 0.5)           # and err by at most this
    outside = near & (squares > 0.0)
    assert np.all(exact[outside] >= squares[outside] - slack - 1e-9)


@pytest.mark.parametrize('seed', range(4))
def test_the_rectangle_test_on_a_map_is_the_rectangle_test_against_its_cell_discs(seed):
    grid = random_map(seed)
    field = field_of(grid)
    rng = np.random.default_rng(10 + seed)
    a = rng.uniform([0.3, 0.3], [4.7, 3.7], size=(300, 2))
    b = a + rng.normal(0.0, 1.5, size=(300, 2))
    b = np.clip(b, 0.3, [4.7, 3.7])
    # Ends that keep the margin, as every point of a path does (the map's test also refuses
    # an end within the margin, which the rectangle alone does not look at).
    ends_clear = ((field.global_clearance(a) >= MARGIN) & (field.global_clearance(b) >= MARGIN))
    a, b = a[ends_clear], b[ends_clear]
    ours = field.segments_clear(a, b, MARGIN)
    reference = segments_clear(a, b, cell_discs(grid), MARGIN)
    # Inside the map the only other obstacle is the frame of outside cells; a segment kept
    # 0.3 m from the edge never meets it.
    assert ours.tolist() == reference.tolist()
    assert 0 < ours.sum() < len(ours) and len(ours) > 100      # both outcomes, many cases


def test_a_segment_leaving_the_map_is_blocked():
    grid = OccupancyMap(np.zeros((20, 20), dtype=bool), 0.1)
    field = field_of(grid)
    clear = field.segments_clear(np.array([[1.0, 1.0], [1.0, 1.0]]),
                                 np.array([[1.5, 1.5], [1.0, 2.5]]), MARGIN)
    assert clear.tolist() == [True, False]


@pytest.mark.parametrize('yaw', [0.0, 0.4])
def test_fallback_grid_bounds_match_the_pointwise_bounds(yaw):
    """The row-by-column gathering of an unturned map gives the pointwise bounds."""
    grid = maps.office(1).occupancy()
    grid = OccupancyMap(grid.occupied, grid.resolution, (0.5, 0.2, yaw))
    field = field_of(grid, [(5.0, 5.0, 0.4)])
    xs, ys = np.linspace(-1.0, 31.0, 97), np.linspace(-1.0, 21.0, 71)
    lower, upper = field.grid_clearance(xs, ys, 4.0)
    points = (xs[None, :] + 1j * ys[:, None]).reshape(-1)
    lo, up = field.clearance_bounds(points)
    circles = field.circles.grid_clearance(xs, ys, 4.0)[0].reshape(-1)
    assert np.allclose(lower.reshape(-1), np.minimum(lo, circles))
    assert np.allclose(upper.reshape(-1), np.minimum(np.minimum(up, circles), 4.0))
    truth = field.global_clearance(np.stack([points.real, points.imag], axis=1))
    assert np.all(lower.reshape(-1) <= truth + 1e-9)
    assert np.all(upper.reshape(-1) >= np.minimum(truth, 4.0) - 1e-9)


# --- a disc drawn into a grid behaves like the disc ----------------------------------------

DISC = (5.0, 5.0, 1.0)


REPULSION_TOLERANCE = {
    # (resolution, distance from the surface in m): (relative size, turn in degrees)
    (0.05, 0.25): (0.17, 19.0), (0.05, 0.5): (0.10, 11.0), (0.05, 1.0): (0.07, 8.0),
    (0.05, 1.5): (0.07, 5.0),
    (0.1, 0.25): (0.32, 17.0), (0.1, 0.5): (0.18, 10.0), (0.1, 1.0): (0.12, 12.0),
    (0.1, 1.5): (0.12, 9.0),
}


@pytest.mark.parametrize('resolution, distance', sorted(REPULSION_TOLERANCE))
def test_a_rasterised_disc_repels_like_the_disc(resolution, distance):
    """
    The repulsion of a drawn disc against the disc's, all round it: how close, stated here.

    Near a drawn edge the nearest cell follows the staircase of the cells, so the push turns
    by up to about 20 degrees a quarter metre away and less further out; the size follows
    the distance, off by a fraction of a cell, which matters most close to the surface.
    """
    grid = OccupancyMap.from_values(maps.discs([DISC], 10.0, resolution), resolution,
                                    (0.0, 0.0, 0.0))
    field = field_of(grid)
    disc = DiscField(np.array([DISC]), 2.5, 1.0)
    cfg = PlannerConfig()
    sizes, turns = [], []
    for angle in np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False):
        p = complex(5.0, 5.0) + (1.0 + distance) * complex(math.cos(angle), math.sin(angle))
        field.update(p, 0.0)
        disc.update(p, 0.0)
        ours = field.repulsion(p, cfg.k_rep, 1.0 / cfg.rho_0)
        theirs = disc.repulsion(p, cfg.k_rep, 1.0 / cfg.rho_0)
        sizes.append(abs(abs(ours) / abs(theirs) - 1.0))
        turns.append(math.degrees(abs(np.angle(ours / theirs))))
    size, turn = REPULSION_TOLERANCE[(resolution, distance)]
    assert max(sizes) < size and max(turns) < turn
    assert np.median(sizes) < 0.75 * size                # the worst case is not the rule


SINGLE_DISC_SCENES = {
    # APF alone rounds the disc (no local minimum on the way).
    'apf_only': ((1.0, 4.2), (9.0, 5.6)),
    # Start, disc and goal in line: the force vanishes in front of the disc (Fig. 2).
    'escape': ((1.0, 5.0), (9.0, 5.0)),
}


@pytest.mark.parametrize('resolution', [0.05, 0.1])
@pytest.mark.parametrize('scene', sorted(SINGLE_DISC_SCENES))
def test_a_rasterised_disc_gives_about_the_path_of_the_disc(resolution, scene):
    """
    The same walk on the drawn disc as on the disc: how close is stated here.

    With the boundary-following escape (the one used among circles) the raw path is within
    5 % and the shortened within 2 % (in line, either way round is as long). With the
    default escape on a map (the navigation function) the shortened path is within 4 %: its
    route keeps the margin plus half a cell's diagonal from the cells it passes.
    """
    start, goal = SINGLE_DISC_SCENES[scene]
    grid = OccupancyMap.from_values(maps.discs([DISC], 10.0, resolution), resolution,
                                    (0.0, 0.0, 0.0))
    circles = plan(start, goal, [DISC], PlannerConfig(world_bounds=(0.0, 0.0, 10.0, 10.0)))
    drawn = plan(start, goal, [], PlannerConfig(escape='boundary'), grid=grid)
    default = plan(start, goal, [], PlannerConfig(), grid=grid)
    assert circles.success and drawn.success and default.success
    assert len(drawn.escapes) == len(circles.escapes) == (1 if scene == 'escape' else 0)
    assert drawn.raw_length == pytest.approx(circles.raw_length, rel=0.05)
    assert drawn.optimized_length == pytest.approx(circles.optimized_length, rel=0.02)
    assert default.optimized_length == pytest.approx(circles.optimized_length, rel=0.04)


# --- the start and the goal on a map -------------------------------------------------------

def room():
    return maps.room_with_door()


@pytest.mark.parametrize('start, goal, status, words', [
    ((-0.5, 5.0), (4.0, 5.0), PlanStatus.OUT_OF_BOUNDS, 'start (-0.500, 5.000) is outside'),
    ((1.0, 5.0), (12.5, 5.0), PlanStatus.OUT_OF_BOUNDS, 'goal (12.500, 5.000) is outside'),
    ((2.05, 5.0), (4.0, 5.0), PlanStatus.START_OCCUPIED, 'inside an occupied cell'),
    ((1.0, 5.0), (2.3, 3.0), PlanStatus.GOAL_OCCUPIED, 'm from an occupied cell'),
    ((0.2, 5.0), (4.0, 5.0), PlanStatus.START_OCCUPIED, 'safety_margin = 0.2 m'),
])
def test_start_and_goal_checks_on_a_map(start, goal, status, words):
    result = plan(start, goal, [], PlannerConfig(), grid=room().occupancy())
    assert result.status is status
    assert words in result.message


def test_world_bounds_cut_the_map():
    """With both, the world is the intersection: inside the map but outside the bounds."""
    cfg = PlannerConfig(world_bounds=(0.0, 0.0, 6.0, 10.0))
    result = plan((1.0, 5.0), (8.0, 5.0), [], cfg, grid=room().occupancy())
    assert result.status is PlanStatus.OUT_OF_BOUNDS
    assert 'world_bounds' in result.message


def test_circles_beside_the_map_are_obstacles_too():
    scene = room()
    door = (10.0 - 0.075, 5.0, 0.45)                    # a circle in the doorway
    open_door = plan(scene.start, scene.goal, [], PlannerConfig(), grid=scene.occupancy())
    blocked = plan(scene.start, scene.goal, [door], PlannerConfig(), grid=scene.occupancy())
    assert open_door.success
    assert blocked.status is PlanStatus.NO_VALID_PATH


def test_a_prepared_map_is_reused_and_plans_are_deterministic():
    scene = maps.aisles()
    grid = scene.occupancy()
    prepared = PreparedMap(grid)
    first = plan(scene.start, scene.goal, [], PlannerConfig(), grid=grid)
    again = plan(scene.start, scene.goal, [], PlannerConfig(), grid=prepared)
    third = plan(scene.start, scene.goal, [], PlannerConfig(), grid=prepared)
    assert first.success
    for other in (again, third):
        assert np.array_equal(other.raw_path, first.raw_path)
        assert np.array_equal(other.optimized_path, first.optimized_path)


def test_a_bad_grid_argument_is_invalid_input():
    result = plan((1.0, 1.0), (2.0, 2.0), [], PlannerConfig(), grid=np.zeros((3, 3)))
    assert result.status is PlanStatus.INVALID_INPUT
    assert 'OccupancyMap or a PreparedMap' in result.message
