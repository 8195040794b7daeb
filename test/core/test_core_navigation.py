"""
Plans on maps (apf_dwa_planner.core.navigation and the map model, issue 10).

Maps drawn in code (apf_dwa_planner.tools.maps): rooms with doors, a corridor that turns, an
aisle with a dead end, a maze, unknown space round a known island, an origin yaw. Every
verdict of reachability comes from the grid reference (tools.grid_reference), not from the
planner, and every segment is checked against the occupied squares by exact geometry.
"""

import math

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.core.grid import PreparedMap
import apf_dwa_planner.core.navigation as navigation
from apf_dwa_planner.core.waves import Flood
from apf_dwa_planner.core.waves import wavefront
from apf_dwa_planner.tools import maps
from apf_dwa_planner.tools.grid_reference import shortest_on_map
from apf_dwa_planner.tools.grid_reference import square_clearance
from hypothesis import given
from hypothesis import HealthCheck
from hypothesis import settings
from hypothesis import strategies as st
import numpy as np
import pytest

MARGIN = PlannerConfig().safety_margin


def worst_clearance(grid, path):
    """Least exact distance in m of the path's segments from the occupied squares."""
    return min([square_clearance(grid, a, b, 1.0) for a, b in zip(path[:-1], path[1:])]
               or [square_clearance(grid, path[0], path[0], 1.0)])


def check_plan(grid, result, start, goal):
    """Check the path contract on a map: ends kept, every segment clear of every square."""
    for path in (result.raw_path, result.optimized_path):
        assert np.array_equal(path[0], start) and np.array_equal(path[-1], goal)
        assert worst_clearance(grid, path) >= MARGIN - 1e-9
    assert result.optimized_length <= result.raw_length + 1e-9


SCENES = {
    'room, door behind the robot': (maps.room_with_door(), 1.10),
    'room at 0.1 m': (maps.room_with_door(0.1), 1.10),
    'room, door in front': (maps.room_with_door(behind=False), 1.10),
    'corridor that turns': (maps.corridor_turn(), 1.10),
    'aisle with a dead end': (maps.aisles(), 1.12),
    'maze': (maps.maze(), 1.12),
    'island in unknown space': (maps.island(), 1.05),
    'office': (maps.office(1), 1.10),
    'room with an origin yaw': (maps.rotated(maps.room_with_door(), 0.7), 1.10),
}


@pytest.mark.parametrize('name', sorted(SCENES))
def test_reachable_goals_on_maps_are_reached_safely_and_tightly(name):
    scene, bound = SCENES[name]
    grid = scene.occupancy()
    reference = shortest_on_map(grid, scene.start, scene.goal, MARGIN)
    assert reference.reachable, reference.reason
    result = plan(scene.start, scene.goal, [], PlannerConfig(), grid=grid)
    assert result.success, result.message
    check_plan(grid, result, scene.start, scene.goal)
    assert result.optimized_length <= bound * reference.length
    assert all(e.route == 'navigation' for e in result.escapes)


def test_a_closed_room_is_no_valid_path_with_the_reason():
    scene = maps.closed_room()
    grid = scene.occupancy()
    assert not shortest_on_map(grid, scene.start, scene.goal, MARGIN).reachable
    result = plan(scene.start, scene.goal, [], PlannerConfig(), grid=grid)
    assert result.status is PlanStatus.NO_VALID_PATH
    assert 'shut in' in result.message and 'confirmed on a grid' in result.message
    assert len(result.raw_path) < 50                 # settled at the wall, not by a search


def test_the_unknown_sea_is_an_obstacle_only_when_asked():
    scene = maps.island()
    across = ((scene.start[0], 0.5), (scene.goal[0], 0.5))    # both in the unknown sea
    strict = plan(*across, [], PlannerConfig(), grid=scene.occupancy())
    lax = plan(*across, [], PlannerConfig(), grid=scene.occupancy(unknown_is_obstacle=False))
    assert strict.status is PlanStatus.START_OCCUPIED
    assert lax.success


def test_a_yaw_turns_the_plan_with_the_map():
    scene = maps.room_with_door()
    turned = maps.rotated(scene, 0.7)
    flat = plan(scene.start, scene.goal, [], PlannerConfig(), grid=scene.occupancy())
    rotated = plan(turned.start, turned.goal, [], PlannerConfig(), grid=turned.occupancy())
    assert flat.success and rotated.success
    check_plan(turned.occupancy(), rotated, turned.start, turned.goal)
    assert rotated.optimized_length == pytest.approx(flat.optimized_length, rel=0.03)


def pocket_map():
    """Draw a 3 m wide pocket open towards the start, the goal behind its back wall."""
    canvas = maps.Canvas(14.0, 10.0, 0.05)
    canvas.walls(0.15)
    canvas.box(5.0, 3.35, 9.0, 3.5)                    # the pocket's sides
    canvas.box(5.0, 6.5, 9.0, 6.65)
    canvas.box(8.85, 3.35, 9.0, 6.65)                  # its back wall
    return OccupancyMap.from_values(canvas.values, 0.05, (0.0, 0.0, 0.0))


def test_a_dead_end_is_cut_from_the_raw_path():
    """
    APF runs into the pocket; the raw path keeps no more than DETOUR of it.

    The goal lies behind the pocket: classic APF walks to the back wall and stops there,
    the improved walk cuts that run back to its best point on the navigation function.
    """
    grid = pocket_map()
    start, goal = (1.5, 5.0), (11.5, 5.0)
    classic = plan(start, goal, [], PlannerConfig(), 'classic', grid=grid)
    assert classic.status is PlanStatus.NO_VALID_PATH
    assert classic.raw_path[:, 0].max() > 7.5          # APF alone: deep in, at the back wall
    result = plan(start, goal, [], PlannerConfig(), grid=grid)
    assert result.success, result.message
    check_plan(grid, result, start, goal)
    inside = result.raw_path[(result.raw_path[:, 1] > 3.5) & (result.raw_path[:, 1] < 6.5)
                             & (result.raw_path[:, 0] < 9.0)]
    assert inside[:, 0].max() < 5.0 + navigation.DETOUR + 0.2
    reference = shortest_on_map(grid, start, goal, MARGIN)
    assert result.raw_length < 1.2 * reference.length


def test_the_escape_can_be_chosen():
    scene = maps.room_with_door()
    grid = PreparedMap(scene.occupancy())
    routes = {}
    for escape in ('auto', 'boundary', 'navigation'):
        result = plan(scene.start, scene.goal, [], PlannerConfig(escape=escape), grid=grid)
        assert result.success, result.message
        check_plan(scene.occupancy(), result, scene.start, scene.goal)
        routes[escape] = {e.route for e in result.escapes}
    assert routes == {'auto': {'navigation'}, 'boundary': {'boundary'},
                      'navigation': {'navigation'}}
    circles = plan((1.0, 5.0), (9.0, 5.0), [(5.0, 5.0, 1.0)],
                   PlannerConfig(escape='navigation'))
    assert circles.success and {e.route for e in circles.escapes} == {'navigation'}


def test_a_passage_finer_than_the_grid_is_rounded_by_the_boundary_escape():
    """
    A gap of 0.46 m at 0.02 m cells: wide enough for the margin, too narrow for the cells.

    The navigation function's cells (a step, then half a step) do not pass it, the optimistic
    grid does, so the escape rounds the obstacles as among circles and goes through.
    """
    canvas = maps.Canvas(8.0, 6.0, 0.02)
    canvas.walls(0.1)
    canvas.box(3.9, 0.0, 4.1, 2.77)
    canvas.box(3.9, 3.23, 4.1, 6.0)                    # the gap: y in (2.77, 3.23)
    grid = OccupancyMap.from_values(canvas.values, 0.02, (0.0, 0.0, 0.0))
    start, goal = (1.5, 3.0), (6.5, 3.0)
    assert shortest_on_map(grid, start, goal, MARGIN).reachable
    result = plan(start, goal, [], PlannerConfig(), grid=grid)
    assert result.success, result.message
    check_plan(grid, result, start, goal)
    assert 'boundary' in {e.route for e in result.escapes}


def test_a_map_plan_ends_in_timeout_when_the_budget_is_tiny():
    scene = maps.office(1)
    result = plan(scene.start, scene.goal, [], PlannerConfig(timeout=1e-4),
                  grid=PreparedMap(scene.occupancy()))
    assert result.status is PlanStatus.TIMEOUT
    assert 'timeout = 0.0001 s' in result.message


# --- the wavefront -------------------------------------------------------------------------

def test_octagonal_waves_follow_the_euclidean_distance_closely():
    free = np.ones((81, 81), dtype=bool)
    waves = wavefront(free, [(40, 40)], octagonal=True)
    rows, cols = np.indices(free.shape)
    euclid = np.hypot(rows - 40, cols - 40)
    far = euclid >= 10
    ratio = waves[far] / euclid[far]
    assert ratio.min() > 0.86 and ratio.max() <= 1.0
    chess = wavefront(free, [(40, 40)])
    assert (chess[far] / euclid[far]).min() < 0.72     # the plain waves are far off


def test_a_flood_grown_in_parts_equals_one_grown_at_once():
    rng = np.random.default_rng(3)
    free = rng.random((60, 70)) > 0.25
    whole = wavefront(free, [(5, 5)], octagonal=True)
    flood = Flood(free, [(5, 5)], octagonal=True)
    for until in (3, 10, 11, 40):
        flood.grow(until=until)
        assert flood.wave == until or flood.exhausted
    flood.grow()
    assert flood.exhausted
    assert np.array_equal(flood.waves, whole)


def test_a_flood_stops_at_its_targets():
    free = np.ones((30, 30), dtype=bool)
    flood = Flood(free, [(0, 0)])
    flood.grow([(0, 12)])
    assert flood.waves[0, 12] == 12 and flood.waves[0, 13] == -1


# --- properties ----------------------------------------------------------------------------

@st.composite
def drawn_maps(draw):
    """Draw a 6 x 5 m map of random boxes and discs at 0.05 m, with a start and a goal."""
    canvas = maps.Canvas(6.0, 5.0, 0.05)
    for _ in range(draw(st.integers(0, 7))):
        x, y = draw(st.floats(0.0, 6.0)), draw(st.floats(0.0, 5.0))
        if draw(st.booleans()):
            canvas.box(x, y, x + draw(st.floats(0.1, 2.5)), y + draw(st.floats(0.1, 2.5)))
        else:
            canvas.disc(x, y, draw(st.floats(0.1, 0.8)))
    point = st.tuples(st.floats(0.3, 5.7), st.floats(0.3, 4.7))
    yaw = draw(st.sampled_from([0.0, 0.5]))
    grid = OccupancyMap.from_values(canvas.values, 0.05, (0.0, 0.0, yaw))
    turn = complex(math.cos(yaw), math.sin(yaw))
    start, goal = (complex(*draw(point)) * turn for _ in range(2))
    return grid, (start.real, start.imag), (goal.real, goal.imag)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=drawn_maps(), escape=st.sampled_from(['auto', 'boundary']))
def test_plans_on_drawn_maps_never_collide_and_keep_their_ends(case, escape):
    grid, start, goal = case
    config = PlannerConfig(escape=escape, timeout=5.0)
    result = plan(start, goal, [], config, grid=grid)
    again = plan(start, goal, [], config, grid=PreparedMap(grid))
    assert np.array_equal(result.raw_path, again.raw_path)        # deterministic
    if result.success:
        check_plan(grid, result, start, goal)
    elif result.status is PlanStatus.NO_VALID_PATH:
        reference = shortest_on_map(grid, start, goal, MARGIN + 2.0 * grid.resolution)
        assert not reference.reachable, result.message         # no false verdicts
    else:
        assert result.status in (PlanStatus.START_OCCUPIED, PlanStatus.GOAL_OCCUPIED,
                                 PlanStatus.OUT_OF_BOUNDS), result.message
