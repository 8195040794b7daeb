"""
The parts that make plans on maps fast (issue 16), each against its plain definition.

Line of sight over a grid's cells, the polygon test of the route's rule, the navigation grids
kept with a prepared map, the windows of large maps, clearances exact only below a bound,
the disc index of the taut pull, and the rule that the navigation route wins over an APF
stretch that goes another, longer way round.
"""

import math

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core.apf import ApfWalker
from apf_dwa_planner.core.boundary import BoundaryEscape
from apf_dwa_planner.core.cells import Grid
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.core.gridfield import GridField
from apf_dwa_planner.core.ledger import RawPath
from apf_dwa_planner.core.navfunction import encloses
from apf_dwa_planner.core.navigation import NavigationEscape
from apf_dwa_planner.core.navigation import WINDOW_CELLS
from apf_dwa_planner.core.taut import DiscIndex
from apf_dwa_planner.tools.grid_reference import square_clearance
import numpy as np
import pytest

MARGIN = PlannerConfig().safety_margin


def lattice(rows, cols, firm, optimistic=None):
    """Return a grid of unit cells over [0, cols - 1] x [0, rows - 1] with the given flags."""
    grid = Grid((0.0, 0.0, cols - 1.0, rows - 1.0), 1.0,
                lambda xs, ys, cap: (np.zeros((len(ys), len(xs))),) * 2, 0.0)
    grid.firm = firm
    grid.optimistic = firm if optimistic is None else optimistic
    return grid


def cells_on(grid, a, b):
    """Return the cells a dense sampling of ``a -> b`` meets (corners of four cells left out)."""
    t = np.linspace(0.0, 1.0, 20001)
    p = a + (b - a) * t
    u, v = p.real, p.imag
    corner = ((np.abs(u - np.floor(u) - 0.5) < 1e-7) & (np.abs(v - np.floor(v) - 0.5) < 1e-7))
    col = np.floor(u[~corner] + 0.5).astype(int)
    row = np.floor(v[~corner] + 0.5).astype(int)
    inside = (col >= 0) & (col < grid.cols) & (row >= 0) & (row < grid.rows)
    return inside.all(), row[inside], col[inside]


@pytest.mark.parametrize('seed', range(6))
def test_line_of_sight_over_cells_is_what_a_dense_sampling_sees(seed):
    rng = np.random.default_rng(seed)
    rows, cols = rng.integers(4, 25, 2)
    firm = rng.random((rows, cols)) < 0.8
    optimistic = firm | (rng.random((rows, cols)) < 0.6)
    grid = lattice(rows, cols, firm, optimistic)
    seen = {1: 0, 0: 0, -1: 0}
    for k in range(300):
        if k % 3 == 0:           # through lattice corners and along lines
            a = complex(rng.integers(0, cols), rng.integers(0, rows))
            b = a + complex(rng.integers(-4, 5), rng.integers(-4, 5))
        else:
            a = complex(*rng.uniform(-1.0, [cols, rows]))
            b = complex(*rng.uniform(-1.0, [cols, rows]))
        sight = grid.sight(a, b)
        seen[sight] += 1
        inside, row, col = cells_on(grid, a, b)
        if sight == 1:                       # in sight: every cell met is firm
            assert inside and firm[row, col].all()
        if sight == -1 and k % 3:            # blocked: it leaves, or meets a cell not free
            assert not inside or not optimistic[row, col].all()
        if inside and optimistic[row, col].all() and k % 3:
            assert sight != -1
    assert seen[1] > 20 and seen[-1] > 20


def test_a_segment_in_sight_stays_in_firm_cells_and_a_blocked_one_meets_a_free_less_cell():
    firm = np.ones((5, 7), dtype=bool)
    optimistic = firm.copy()
    firm[2, 3] = False                       # a cell near an obstacle: not firm, optimistic
    grid = lattice(5, 7, firm, optimistic)
    assert grid.sight(0j, 6 + 0j) == 1
    assert grid.sight(0 + 2j, 6 + 2j) == 0   # through the weak cell: the cells cannot tell
    optimistic[2, 3] = False
    grid = lattice(5, 7, firm, optimistic)
    assert grid.sight(0 + 2j, 6 + 2j) == -1
    assert grid.sight(0 + 1j, 6 + 1j) == 1   # the next row is clear
    assert grid.sight(2 + 1j, 4 + 3j) == -1  # through the corner into the blocked cell
    assert grid.sight(-1j, 3 + 0j) == -1     # off the grid


def test_a_polygon_encloses_the_cells_that_are_not_optimistic_inside_it():
    optimistic = np.ones((30, 40), dtype=bool)
    optimistic[10:14, 20:23] = False         # an obstacle's cells
    grid = lattice(30, 40, optimistic, optimistic)
    around = np.array([15 + 5j, 28 + 5j, 28 + 20j, 15 + 20j])
    beside = np.array([2 + 2j, 12 + 2j, 12 + 25j, 2 + 25j])
    assert encloses(grid, around)
    assert not encloses(grid, beside)
    # Two paths round the obstacle, one either side, close a polygon holding it; two on one
    # side do not.
    below = [10 + 12j, 21 + 5j, 32 + 12j]
    above = [32 + 12j, 21 + 20j, 10 + 12j]
    under = [32 + 12j, 21 + 7j, 10 + 12j]
    assert encloses(grid, np.array(below + above[1:-1]))
    assert not encloses(grid, np.array(below + under[1:-1]))


def test_navigation_grids_are_kept_with_the_map_and_give_the_same_plans():
    values = np.zeros((100, 200), dtype=np.int8)
    values[20:100, 95:105] = 100             # a wall with a way round at the bottom
    grid = OccupancyMap.from_values(values, 0.05, (0.0, 0.0, 0.0))
    start, goal = (3.0, 3.0), (7.0, 3.0)
    prepared = PreparedMap(grid)
    first = plan(start, goal, (), PlannerConfig(), grid=prepared)
    assert first.success and first.escapes
    assert len(prepared.memo) >= 1           # the navigation grid is kept
    again = plan(start, goal, (), PlannerConfig(), grid=prepared)
    fresh = plan(start, goal, (), PlannerConfig(), grid=PreparedMap(grid))
    for other in (again, fresh):
        assert np.array_equal(first.raw_path, other.raw_path)
        assert np.array_equal(first.optimized_path, other.optimized_path)
    with_circle = plan(start, goal, [(1.0, 1.0, 0.2)], PlannerConfig(), grid=PreparedMap(grid))
    assert with_circle.success                # circles besides: grids built for the plan


def test_a_large_map_is_navigated_on_a_window_and_a_shut_goal_decided_on_the_whole_map():
    # 100 x 50 m at 0.1 m: more cells of a step than WINDOW_CELLS.
    values = np.zeros((500, 1000), dtype=np.int8)
    values[100:500, 495:505] = 100            # a wall, its way round at the bottom
    values[300:360, 800:860] = 100            # a closed room: its walls
    values[306:354, 806:854] = 0
    grid = OccupancyMap.from_values(values, 0.1, (0.0, 0.0, 0.0))
    assert 100.0 * 50.0 / 0.01 > WINDOW_CELLS
    prepared = PreparedMap(grid)
    start, goal = (45.0, 20.0), (56.0, 20.0)
    result = plan(start, goal, (), PlannerConfig(), grid=prepared)
    assert result.success, result.message
    assert result.escapes
    for path in (result.raw_path, result.optimized_path):
        pts = path.tolist()
        assert min(square_clearance(grid, a, b, 1.0) for a, b in zip(pts[:-1], pts[1:])) \
            >= MARGIN - 1e-9
    boxes = [key[1] for key in prepared.memo._entries]
    width = max(b[2] - b[0] for b in boxes)
    assert width < 60.0                       # a window, not the 100 m map
    shut = plan(start, (83.0, 33.0), (), PlannerConfig(), grid=prepared)
    assert shut.status is PlanStatus.NO_VALID_PATH
    assert 'shut in' in shut.message


def test_clearances_are_exact_below_the_bound_asked_for():
    rng = np.random.default_rng(3)
    values = (rng.random((60, 80)) < 0.04).astype(np.int8) * 100
    grid = OccupancyMap.from_values(values, 0.05, (0.0, 0.0, 0.0))
    field = GridField(PreparedMap(grid), 2.5, 1.0, np.zeros((0, 3)), safety_reach=1.0)
    points = rng.uniform([0.2, 0.2], [3.8, 2.8], size=(300, 2))
    exact = field.global_clearance(points)
    bound = field.global_clearance(points, MARGIN)
    below = exact < MARGIN
    assert below.any() and (~below).any()
    assert np.array_equal(bound[below], exact[below])
    assert np.all(bound[~below] >= MARGIN) and np.all(bound <= exact + 1e-12)


@pytest.mark.parametrize('seed', range(4))
def test_the_disc_index_lists_every_disc_that_may_touch_a_box_once(seed):
    rng = np.random.default_rng(seed)
    count = int(rng.integers(65, 400))
    centres = (rng.normal(size=count) + 1j * rng.normal(size=count)) * rng.choice([1, 10, 1e4])
    radii = rng.uniform(0.05, 1.0, count)
    index = DiscIndex(centres, radii)
    for _ in range(40):
        points = [complex(*rng.normal(size=2) * abs(centres).max() / 2) for _ in range(3)]
        near = index.near(points)
        assert len(set(near.tolist())) == len(near)
        xs, ys = [p.real for p in points], [p.imag for p in points]
        reach = radii.max()
        touching = np.flatnonzero((centres.real >= min(xs) - reach)
                                  & (centres.real <= max(xs) + reach)
                                  & (centres.imag >= min(ys) - reach)
                                  & (centres.imag <= max(ys) + reach))
        assert set(touching.tolist()) <= set(near.tolist())


def escape_on_a_pillar():
    """Return a walker and its navigation escape by a pillar, the robot left of it at (2, 3)."""
    values = np.zeros((120, 200), dtype=np.int8)
    values[50:70, 90:110] = 100              # the pillar: x 4.5-5.5, y 2.5-3.5
    grid = OccupancyMap.from_values(values, 0.05, (0.0, 0.0, 0.0))
    config = PlannerConfig()
    field = GridField(PreparedMap(grid), 2.5, 1.0, np.zeros((0, 3)), safety_reach=0.9)
    path = RawPath(2 + 3j, 8 + 3j, config.max_iterations, 10.0, math.inf)
    walker = ApfWalker(path, field, config, True)
    escape = NavigationEscape(walker, BoundaryEscape(walker))
    assert escape._navigation_from(path.q) is not None
    return grid, path, escape


def walk(path, corners, step=0.1):
    """Commit a polyline to the raw path in steps of at most ``step``."""
    for a, b in zip(corners, corners[1:]):
        n = max(1, math.ceil(abs(b - a) / step))
        path.extend([a + (b - a) * (k / n) for k in range(1, n + 1)])


def test_the_route_wins_over_apf_that_went_the_other_longer_way_round():
    _, path, escape = escape_on_a_pillar()
    route = [2 + 3j, 5 + 1.8j, 8 + 3j]                 # below the pillar
    escape.left = (0, route, abs(route[1] - route[0]) + abs(route[2] - route[1]))
    walk(path, [2 + 3j, 5 + 4.6j, 8 + 3j])             # APF went above it, longer
    assert escape.arrived()
    raw = np.array(path.points)
    assert raw[-1] == 8 + 3j
    assert raw.imag.max() <= 3.0 + 1e-9                # the stretch above is gone
    assert path.length_after(0) == pytest.approx(escape_length(route), abs=1e-9)


def escape_length(corners):
    return sum(abs(b - a) for a, b in zip(corners, corners[1:]))


def test_apf_that_went_the_same_way_round_is_kept_even_when_longer():
    _, path, escape = escape_on_a_pillar()
    route = [2 + 3j, 5 + 1.8j, 8 + 3j]
    escape.left = (0, route, escape_length(route))
    stretch = [2 + 3j, 3.5 + 1.5j, 5 + 2.0j, 6.5 + 1.5j, 8 + 3j]   # below too, wigglier
    walk(path, stretch)
    assert path.length_after(0) > escape_length(route)
    before = list(path.points)
    assert not escape.arrived()
    assert path.points == before
