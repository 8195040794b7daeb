"""
Tests of the scene set (apf_dwa_planner.tools.scenes) and of both methods on it.

Classic APF must stop (NO_VALID_PATH) on every scene marked ``trap`` and the improved
method must reach the goal on every scene, with a valid path, in the scene's world.
"""

import dataclasses
import math

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.tools.scenes import BUILTIN_SCENES
from apf_dwa_planner.tools.scenes import get_scene
from apf_dwa_planner.tools.scenes import random_scene
from apf_dwa_planner.tools.scenes import Scene
import numpy as np
import pytest

REQUIRED = ['collinear', 'potential_well', 'u_trap', 'goal_enclosed_near', 'narrow_gap',
            'paper_scene_1', 'paper_scene_2', 'paper_scene_3', 'paper_scene_4']
NAMES = sorted(BUILTIN_SCENES)
TRAPS = sorted(name for name, scene in BUILTIN_SCENES.items() if scene.trap)


def clearance(points, obstacles):
    """Smallest distance in m from each point to an obstacle surface."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.min(np.hypot(points[:, None, 0] - obstacles[:, 0],
                           points[:, None, 1] - obstacles[:, 1]) - obstacles[:, 2], axis=1)


def config_for(scene):
    """Table I with the scene's world rectangle."""
    return PlannerConfig(world_bounds=scene.world_bounds)


def test_required_scenes_exist():
    """The issue's situations and the four Fig. 13-like scenes are all there."""
    for name in REQUIRED:
        assert name in BUILTIN_SCENES, name
    for name in ('collinear', 'potential_well', 'u_trap', 'goal_enclosed_near', 'narrow_gap'):
        assert BUILTIN_SCENES[name].trap, name


@pytest.mark.parametrize('name', NAMES)
def test_scene_is_well_formed(name):
    """Arrays of the right shape, read-only, inside the world, start and goal free."""
    scene = BUILTIN_SCENES[name]
    assert isinstance(scene, Scene) and scene.name == name and scene.description
    assert scene.start.shape == (2,) and scene.goal.shape == (2,)
    assert scene.obstacles.ndim == 2 and scene.obstacles.shape[1] == 3
    assert len(scene.obstacles) >= 1
    for array in (scene.start, scene.goal, scene.obstacles):
        assert array.dtype == np.float64 and not array.flags.writeable
    with pytest.raises(dataclasses.FrozenInstanceError):
        scene.trap = not scene.trap
    assert len(scene.world_bounds) in (0, 4)
    if name in REQUIRED:
        assert scene.world_bounds == (0.0, 0.0, 10.0, 10.0)       # the paper's world
    for p in (scene.start, scene.goal):
        if scene.world_bounds:
            xmin, ymin, xmax, ymax = scene.world_bounds
            assert xmin <= p[0] <= xmax and ymin <= p[1] <= ymax
        assert clearance(p, scene.obstacles)[0] >= PlannerConfig().safety_margin
    assert np.all(scene.obstacles[:, 2] > 0.0)
    if 'radius' not in scene.description and name in REQUIRED:
        assert np.all(scene.obstacles[:, 2] == 0.5)                  # Table I radius


def test_get_scene():
    """get_scene returns the built-in scene; an unknown name lists the known ones."""
    assert get_scene('u_trap') is BUILTIN_SCENES['u_trap']
    with pytest.raises(KeyError) as info:
        get_scene('no_such_scene')
    assert 'no_such_scene' in str(info.value) and 'collinear' in str(info.value)


def test_collinear_geometry():
    """Fig. 2: start, obstacle centre and goal on one line, obstacle between them."""
    scene = BUILTIN_SCENES['collinear']
    (cx, cy, _), = scene.obstacles
    d = scene.goal - scene.start
    cross = d[0] * (cy - scene.start[1]) - d[1] * (cx - scene.start[0])
    assert cross == 0.0
    t = ((cx - scene.start[0]) * d[0] + (cy - scene.start[1]) * d[1]) / float(d @ d)
    assert 0.0 < t < 1.0


def test_narrow_gap_geometry():
    """The two obstacles next to the start-goal line leave a 0.6 m gap across it."""
    scene = BUILTIN_SCENES['narrow_gap']
    on_line = scene.obstacles[np.argsort(np.abs(scene.obstacles[:, 1] - scene.start[1]))[:2]]
    gap = (math.dist(on_line[0, :2], on_line[1, :2]) - on_line[0, 2] - on_line[1, 2])
    assert gap == pytest.approx(0.6)
    assert min(on_line[:, 1]) < scene.start[1] < max(on_line[:, 1])


@pytest.mark.parametrize('name', TRAPS)
def test_classic_fails_on_trap_scenes(name):
    """Classic APF stops at a local minimum on every trap scene (never success)."""
    scene = BUILTIN_SCENES[name]
    result = plan(scene.start, scene.goal, scene.obstacles, config_for(scene), 'classic')
    assert result.status is PlanStatus.NO_VALID_PATH, result.message
    assert 'local minimum' in result.message
    assert result.optimized_path.shape == (0, 2)


@pytest.mark.parametrize('name', NAMES)
def test_improved_reaches_the_goal_on_every_scene(name):
    """The improved method succeeds everywhere with a valid raw and shortened path."""
    scene = BUILTIN_SCENES[name]
    config = config_for(scene)
    result = plan(scene.start, scene.goal, scene.obstacles, config, 'improved')
    assert result.status is PlanStatus.SUCCESS, result.message
    raw, short = result.raw_path, result.optimized_path
    assert raw[0].tolist() == scene.start.tolist()
    assert raw[-1].tolist() == scene.goal.tolist()
    assert np.all(np.hypot(*np.diff(raw, axis=0).T)
                  <= max(config.step_size, config.goal_tolerance) + 1e-9)
    assert np.all(clearance(raw, scene.obstacles) >= config.safety_margin - 1e-9)
    assert segments_clear(raw[:-1], raw[1:], scene.obstacles, config.safety_margin).all()
    assert segments_clear(short[:-1], short[1:], scene.obstacles, config.safety_margin).all()
    assert short[0].tolist() == raw[0].tolist() and short[-1].tolist() == raw[-1].tolist()
    assert result.optimized_length <= result.raw_length + 1e-9
    xmin, ymin, xmax, ymax = scene.world_bounds or (-np.inf, -np.inf, np.inf, np.inf)
    assert np.all((raw[:, 0] >= xmin) & (raw[:, 0] <= xmax)
                  & (raw[:, 1] >= ymin) & (raw[:, 1] <= ymax))
    assert result.optimized_length >= math.dist(scene.start, scene.goal) - 1e-9


@pytest.mark.parametrize('name', [n for n in TRAPS if n != 'goal_enclosed_near'])
def test_escapes_recorded_on_trap_scenes(name):
    """Where classic APF stops, the improved plan records at least one finished escape."""
    scene = BUILTIN_SCENES[name]
    result = plan(scene.start, scene.goal, scene.obstacles, config_for(scene), 'improved')
    assert result.success
    assert result.escapes and result.num_escapes >= 1
    assert all(e.escaped for e in result.escapes)
    classic = plan(scene.start, scene.goal, scene.obstacles, config_for(scene), 'classic')
    first = result.escapes[0]
    # The first escape begins where classic APF stopped.
    np.testing.assert_array_equal(first.point, classic.raw_path[-1])


def test_goal_enclosed_near_is_reached_straight():
    """
    Obstacles close round the goal stop classic APF 1.6 m before it, with the goal in sight.

    That is no escape for the improved method: within d_0 of a goal it can see, it walks
    straight onto it (the arrival rule).
    """
    scene = BUILTIN_SCENES['goal_enclosed_near']
    config = config_for(scene)
    classic = plan(scene.start, scene.goal, scene.obstacles, config, 'classic')
    improved = plan(scene.start, scene.goal, scene.obstacles, config, 'improved')
    assert classic.status is PlanStatus.NO_VALID_PATH
    stop = classic.raw_path[-1]
    assert math.dist(stop, scene.goal) <= config.d_0
    assert improved.success and improved.escapes == ()
    n = len(classic.raw_path)
    np.testing.assert_array_equal(improved.raw_path[:n], classic.raw_path)
    np.testing.assert_allclose(improved.raw_path[n - 1:, 1], scene.goal[1], atol=1e-9)


@pytest.mark.parametrize('name', NAMES)
def test_shortening_modes_on_scenes(name):
    """The mode changes only the shortening; optimal is never longer than the others."""
    scene = BUILTIN_SCENES[name]
    results = {}
    for mode in ('paper', 'farthest', 'optimal'):
        config = dataclasses.replace(config_for(scene), shortening=mode)
        results[mode] = plan(scene.start, scene.goal, scene.obstacles, config)
        assert results[mode].success, mode
        np.testing.assert_array_equal(results[mode].raw_path, results['paper'].raw_path)
    lengths = {mode: result.optimized_length for mode, result in results.items()}
    assert lengths['optimal'] <= lengths['paper'] + 1e-9
    assert lengths['optimal'] <= lengths['farthest'] + 1e-9


def test_random_scene_deterministic_per_seed():
    """The same seed gives the same scene; another seed gives another."""
    a, b, c = random_scene(42), random_scene(42), random_scene(43)
    assert a.name == 'random_42'
    np.testing.assert_array_equal(a.obstacles, b.obstacles)
    np.testing.assert_array_equal(a.start, b.start)
    np.testing.assert_array_equal(a.goal, b.goal)
    assert a.world_bounds == b.world_bounds == (0.0, 0.0, 10.0, 10.0)
    assert not np.array_equal(a.obstacles, c.obstacles)
    pa = plan(a.start, a.goal, a.obstacles, PlannerConfig(world_bounds=a.world_bounds,
                                                          timeout=60.0))
    pb = plan(b.start, b.goal, b.obstacles, PlannerConfig(world_bounds=b.world_bounds,
                                                          timeout=60.0))
    np.testing.assert_array_equal(pa.raw_path, pb.raw_path)


@pytest.mark.parametrize('seed, n, radius, size', [(0, 25, (0.5, 0.5), 10.0),
                                                   (7, 10, (0.2, 1.0), 10.0),
                                                   (3, 100, (0.5, 0.5), 30.0),
                                                   (5, 0, (0.5, 0.5), 10.0)])
def test_random_scene_contents(seed, n, radius, size):
    """Count, radii, world and the clearance kept around start and goal."""
    scene = random_scene(seed, n_obstacles=n, radius=radius, size=size)
    assert scene.obstacles.shape == (n, 3)
    assert scene.start.tolist() == [0.5, 0.5]
    assert scene.goal.tolist() == [size - 0.5, size - 0.5]
    assert scene.world_bounds == (0.0, 0.0, size, size)
    if n:
        assert np.all((scene.obstacles[:, 2] >= radius[0]) & (scene.obstacles[:, 2] <= radius[1]))
        assert np.all((scene.obstacles[:, :2] >= 0.0) & (scene.obstacles[:, :2] <= size))
        for p in (scene.start, scene.goal):
            assert clearance(p, scene.obstacles)[0] >= 0.2 + 0.3 - 1e-12
