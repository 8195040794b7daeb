"""
The boundary-following escape along real plans (apf_dwa_planner.core.boundary, issue 8).

Every rule of the planner's docstring is checked on real plans with geometry written here:
the straight walk at the goal, the follow steps on the escape circle with the wall on the
chosen side, the leave rule, one escape per well, the verdicts on unreachable goals, the
reversal at the world border and both fallbacks.
"""

import math

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanStatus
import apf_dwa_planner.core.apf as apf
import apf_dwa_planner.core.boundary as boundary
from apf_dwa_planner.core.ledger import Failure
from apf_dwa_planner.tools.reference import shortest_path
from apf_dwa_planner.tools.scenes import BUILTIN_SCENES
from apf_dwa_planner.tools.scenes import random_scene
from apf_dwa_planner.tools.scenes import u_trap_scene
import numpy as np
import pytest
from test_core_forces import expected_step

WORLD = (0.0, 0.0, 10.0, 10.0)


def clearance(points, obstacles):
    """Smallest distance in m from each point to an obstacle surface."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.min(np.hypot(points[:, None, 0] - obstacles[:, 0],
                           points[:, None, 1] - obstacles[:, 1]) - obstacles[:, 2], axis=1)


def segment_clearance(a, b, obstacles):
    """Smallest distance in m from the segment a-b to an obstacle surface."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    ab = b - a
    t = np.clip(((obstacles[:, :2] - a) @ ab) / max(ab @ ab, 1e-300), 0.0, 1.0)
    closest = a + t[:, None] * ab
    return float(np.min(np.hypot(*(obstacles[:, :2] - closest).T) - obstacles[:, 2]))


def scenes():
    """Collect the built-in scenes, a few U traps and seeded random ones, bounded or not."""
    out = [(name, s.start, s.goal, s.obstacles, s.world_bounds)
           for name, s in sorted(BUILTIN_SCENES.items())]
    for w, d, o, inside in ((2, 3, 0, False), (4, 5, 1, False), (6, 7, 2, False),
                            (3, 4, 3, True)):
        s = u_trap_scene(w, d, o, inside)
        out.append((s.name, s.start, s.goal, s.obstacles, s.world_bounds))
    for seed in range(12):
        s = random_scene(400 + seed, n_obstacles=10 + seed)
        out.append((s.name, s.start, s.goal, s.obstacles, s.world_bounds))
        out.append((s.name + '_unbounded', s.start, s.goal, s.obstacles, ()))
    return out


SCENES = scenes()
IDS = [s[0] for s in SCENES]


def solved(start, goal, obstacles, bounds, **changes):
    """Plan a scene with Table I (and ``changes``); skip scenes without a path."""
    config = PlannerConfig(world_bounds=bounds, **changes)
    result = plan(start, goal, obstacles, config)
    if not result.success:
        ref = shortest_path(start, goal, obstacles, config.safety_margin, bounds or None)
        assert not ref.exists, result.message              # success on every solvable one
        pytest.skip('no path with the safety margin')
    return config, result


def reference_point(result, escape):
    """Where the boundary was met: the hit point, or the local minimum without a hit."""
    raw = result.raw_path
    return raw[escape.hit_index] if escape.hit_index >= 0 else raw[escape.start_index]


@pytest.mark.parametrize('name, start, goal, obstacles, bounds', SCENES, ids=IDS)
def test_escape_steps(name, start, goal, obstacles, bounds):
    """
    Straight steps head for the goal; follow steps are candidates of the circle.

    Until the hit point every escape step goes ``step_size`` straight at the goal (the
    last one may end on it); from the hit point every step goes to a point of the circle
    of ``num_candidates`` candidates. Every step keeps the margin.
    """
    config, result = solved(start, goal, obstacles, bounds)
    raw, goal = result.raw_path, np.asarray(goal, float)
    step, spacing = config.step_size, 2.0 * math.pi / config.num_candidates
    for escape in result.escapes:
        if escape.fallback:
            continue
        hit = escape.hit_index if escape.hit_index >= 0 else escape.end_index
        for i in range(escape.start_index, escape.end_index):
            move = raw[i + 1] - raw[i]
            length = float(np.hypot(*move))
            assert length <= step + 1e-9
            assert segment_clearance(raw[i], raw[i + 1], obstacles) \
                >= config.safety_margin - 1e-9
            if i < hit:
                towards = goal - raw[i]
                np.testing.assert_allclose(move / length, towards / np.hypot(*towards),
                                           atol=1e-9)
                assert length == pytest.approx(step, abs=1e-9) or \
                    np.allclose(raw[i + 1], goal)
            elif not np.allclose(raw[i + 1], goal):
                assert length == pytest.approx(step, abs=1e-9)
                k = math.atan2(move[1], move[0]) / spacing
                assert abs(k - round(k)) < 1e-6, (name, i)


@pytest.mark.parametrize('name, start, goal, obstacles, bounds', SCENES, ids=IDS)
def test_wall_on_the_turning_side(name, start, goal, obstacles, bounds):
    """
    While following, the obstacle stays close and on the side the robot turned away from.

    Turning left puts the nearest obstacle on the right of the motion (and right on the
    left). Where the wall turns a corner the nearest point can lie ahead or behind, so the
    side is checked on nine steps in ten; the distance on every step.
    """
    config, result = solved(start, goal, obstacles, bounds)
    raw = result.raw_path
    reach = config.safety_margin + (boundary.BRIDGE_STEPS + 1) * config.step_size
    for escape in result.escapes:
        if escape.hit_index < 0 or escape.fallback:
            continue
        sign = -1.0 if escape.side == 'left' else 1.0
        agree = total = 0
        for i in range(escape.hit_index, escape.end_index):
            q = raw[i + 1]
            near = int(np.argmin(np.hypot(*(obstacles[:, :2] - q).T) - obstacles[:, 2]))
            assert clearance(q, obstacles)[0] <= reach, (name, i)
            move = raw[i + 1] - raw[i]
            towards = obstacles[near, :2] - q
            cross = move[0] * towards[1] - move[1] * towards[0]
            agree += sign * cross > 0
            total += 1
        assert agree >= 0.9 * total, (name, agree, total)


@pytest.mark.parametrize('name, start, goal, obstacles, bounds', SCENES, ids=IDS)
def test_leave_rule(name, start, goal, obstacles, bounds):
    """
    APF resumes closer to the goal than the hit point, with a free step towards the goal.

    And the next local minimum lies a step closer to the goal than the previous hit point
    (one escape per well).
    """
    config, result = solved(start, goal, obstacles, bounds)
    raw, goal = result.raw_path, np.asarray(goal, float)
    step = config.step_size
    previous = None
    for escape in result.escapes:
        if escape.fallback:
            break
        if previous is not None:
            assert math.dist(escape.point, goal) < math.dist(previous, goal) - step + 1e-9
        leave = raw[escape.end_index]
        if escape.end_index == len(raw) - 1:
            break                                          # it walked onto the goal
        reference = reference_point(result, escape)
        assert math.dist(leave, goal) < math.dist(reference, goal)
        towards = goal - leave
        ahead = leave + towards * min(1.0, step / np.hypot(*towards))
        assert segment_clearance(leave, ahead, obstacles) >= config.safety_margin - 1e-9
        previous = reference


@pytest.mark.parametrize('width, depth', [(2, 3), (3, 4), (4, 5), (5, 6), (6, 7)])
@pytest.mark.parametrize('orientation', [0, 1])
def test_u_traps_are_rounded(width, depth, orientation):
    """
    The escape rounds a U trap: one escape and a raw path at most about twice the optimum.

    The sweep it replaces made the raw length grow with the pocket's area (401 m for a
    7 x 8 m pocket against an optimum of 20 m); rounding it makes it grow with the
    perimeter. The bound 2.1 leaves a little room over the issue's target of 2.
    """
    scene = u_trap_scene(width, depth, orientation)
    config = PlannerConfig()
    result = plan(scene.start, scene.goal, scene.obstacles, config)
    assert result.success, result.message
    ref = shortest_path(scene.start, scene.goal, scene.obstacles, config.safety_margin)
    assert result.num_escapes == 1
    assert result.raw_length <= 2.1 * ref.length


def ring(centre, radius, count, r):
    """Circles of radius r evenly spaced on a circle: a closed wall when they overlap."""
    angles = np.arange(count) * 2.0 * math.pi / count
    return np.array([(centre[0] + radius * math.cos(a), centre[1] + radius * math.sin(a), r)
                     for a in angles])


@pytest.mark.parametrize('case, bounded', [
    ('goal_enclosed', True), ('goal_enclosed', False), ('start_enclosed', True),
    ('start_enclosed', False), ('wall', True),      # a wall needs world_bounds to end on
])
def test_unreachable_goal_is_reported_at_once(case, bounded):
    """
    A boundary that closes on itself, or a wall from border to border: NO_VALID_PATH at once.

    The verdict comes from one round of the boundary (a few hundred steps), not from
    exhausting the free space, and it is confirmed on the grid.
    """
    bounds = WORLD if bounded or case == 'wall' else ()
    if case == 'goal_enclosed':
        start, goal, obstacles = (1.0, 1.0), (6.0, 6.0), ring((6.0, 6.0), 1.6, 14, 0.5)
    elif case == 'start_enclosed':
        start, goal, obstacles = (6.0, 6.0), (1.0, 1.0), ring((6.0, 6.0), 1.6, 14, 0.5)
    else:
        start, goal = (2.0, 5.0), (8.0, 5.0)
        obstacles = np.array([(5.0, y, 0.5) for y in np.arange(0.0, 10.01, 0.8)])
    config = PlannerConfig(world_bounds=bounds)
    result = plan(start, goal, obstacles, config)
    assert result.status is PlanStatus.NO_VALID_PATH, result.message
    assert not shortest_path(start, goal, obstacles, config.safety_margin, bounds or None).exists
    words = 'border to border' if case == 'wall' else 'enclosed'
    assert words in result.message and 'confirmed on a grid' in result.message
    assert result.iterations < 600
    assert clearance(result.raw_path, obstacles).min() >= config.safety_margin - 1e-9


def alike(self, h, turn, reference, bound=math.inf):
    """Stand in for ``_way_round``: both ways round of one length, so the score decides."""
    return 1.0


def wall_across(low, high):
    """Discs of 0.5 m on x = 5 from y = ``low`` to ``high``: across start (2, 4) to goal (8, 4)."""
    return np.array([(5.0, y, 0.5) for y in np.arange(low, high + 0.01, 0.8)])


def test_the_clearly_shorter_way_round_overrules_the_score(monkeypatch):
    """
    Step 2: the score sees only ``dist_max`` ahead; both ways round are followed in thought.

    The wall reaches 2.4 m below the goal line and 4 m above it. The score alone turns up,
    the long way (shown by making both ways round look alike); the look-ahead turns down.
    """
    obstacles = wall_across(1.6, 8.0)
    config = PlannerConfig(world_bounds=())
    result = plan((2.0, 4.0), (8.0, 4.0), obstacles, config)
    assert result.success, result.message
    assert [e.side for e in result.escapes] == ['right']
    assert result.raw_path[:, 1].max() <= 4.0 + 1e-9          # never above the goal line
    assert result.raw_path[:, 1].min() < 1.6 - 0.5            # round the lower end

    monkeypatch.setattr(boundary.BoundaryEscape, '_way_round', alike)
    by_score = plan((2.0, 4.0), (8.0, 4.0), obstacles, config)
    assert [e.side for e in by_score.escapes] == ['left']
    assert by_score.raw_path[:, 1].max() > 8.0 + 0.5          # round the upper end
    assert result.raw_length < 0.85 * by_score.raw_length


@pytest.mark.parametrize('forced', [1, -1])
def test_the_score_decides_between_ways_of_about_the_same_length(monkeypatch, forced):
    """A wall symmetric about the goal line: the side the score gives is kept, either one."""
    monkeypatch.setattr(boundary.BoundaryEscape, '_turning_side',
                        lambda self, q, obstacle_arcs, wall_arcs: forced)
    result = plan((2.0, 4.0), (8.0, 4.0), wall_across(0.8, 7.2), PlannerConfig(world_bounds=()))
    assert result.success, result.message
    assert [e.side for e in result.escapes] == ['left' if forced == 1 else 'right']
    side = np.sign(result.raw_path[:, 1] - 4.0)
    assert set(side[np.abs(result.raw_path[:, 1] - 4.0) > 1e-9]) == {forced}


def test_a_side_without_a_way_round_in_sight_is_overruled(monkeypatch):
    """The wall goes up 16 m, beyond the look-ahead: the score's upward turn is overruled."""
    monkeypatch.setattr(boundary.BoundaryEscape, '_turning_side',
                        lambda self, q, obstacle_arcs, wall_arcs: 1)
    result = plan((2.0, 4.0), (8.0, 4.0), wall_across(1.6, 20.0), PlannerConfig(world_bounds=()))
    assert result.success, result.message
    assert [e.side for e in result.escapes] == ['right']
    assert result.raw_path[:, 1].max() <= 4.0 + 1e-9


def test_the_way_round_is_estimated_by_its_length(monkeypatch):
    """
    The way-round estimate: the length followed to a leave point plus the straight rest.

    Round one disc both ways are alike, and each estimate lies between the straight distance
    from H to the goal and that plus half the inflated circle. With a ``bound`` the search
    gives the same estimate when it is under the bound and inf otherwise.
    """
    seen = []
    original = boundary.BoundaryEscape._way_round

    def spy(self, h, turn, reference, bound=math.inf):
        value = original(self, h, turn, reference)
        seen.append((h, turn, value))
        bounded = original(self, h, turn, reference, bound)
        assert bounded == (value if value < bound else math.inf)
        for cut in (value - 0.01, value + 0.01):
            assert original(self, h, turn, reference, cut) == (value if value < cut
                                                               else math.inf)
        return bounded

    monkeypatch.setattr(boundary.BoundaryEscape, '_way_round', spy)
    config = PlannerConfig(world_bounds=())
    goal = 8.0 + 4.0j
    result = plan((2.0, 4.0), (8.0, 4.0), np.array([(5.0, 4.0, 0.5)]), config)
    assert result.success, result.message
    assert sorted(turn for _, turn, _ in seen) == [-1, 1]
    (h, _, a), (_, _, b) = seen
    assert abs(a - b) < 2.0 * config.step_size
    for value in (a, b):
        assert abs(goal - h) <= value <= (abs(goal - h) + math.pi * (0.5 + config.safety_margin)
                                          + 2.0 * config.step_size)


def test_the_look_ahead_reaches_12_m(monkeypatch):
    """
    A way round about 11 m along the boundary is seen (and overrules the score's other side).

    With the look-ahead cut to 80 steps (8 m) it is not, and the robot goes the long way.
    """
    monkeypatch.setattr(boundary.BoundaryEscape, '_turning_side',
                        lambda self, q, obstacle_arcs, wall_arcs: 1)
    obstacles = wall_across(-1.6, 20.0)
    config = PlannerConfig(world_bounds=())
    result = plan((2.0, 4.0), (8.0, 4.0), obstacles, config)
    assert result.success, result.message
    assert [e.side for e in result.escapes] == ['right']
    assert result.raw_path[:, 1].max() <= 4.0 + 1e-9
    monkeypatch.setattr(boundary, 'SIDE_LOOK_AHEAD', 80)
    short_sighted = plan((2.0, 4.0), (8.0, 4.0), obstacles, config)
    assert [e.side for e in short_sighted.escapes] == ['left']
    assert short_sighted.raw_length > 2.0 * result.raw_length


def test_reversal_at_the_world_border(monkeypatch):
    """
    Where the world border cuts the boundary, the walk rounds the other way from H.

    A wall hangs from the bottom border between start and goal; the turning side is forced
    towards the border, so the robot must meet it, turn back, and pass over the top. The
    way down to the border is a dead end and is not on the raw path: from H the path only
    climbs to the top of the wall.
    """
    obstacles = np.array([(5.0, y, 0.5) for y in np.arange(0.0, 5.7, 0.8)])   # up to 5.6
    start, goal = (2.0, 2.0), (8.0, 2.0)

    def downwards(self, q, obstacle_arcs, wall_arcs):
        return -1                        # turn right: down along the wall, to the border

    monkeypatch.setattr(boundary.BoundaryEscape, '_turning_side', downwards)
    monkeypatch.setattr(boundary.BoundaryEscape, '_way_round', alike)
    config = PlannerConfig(world_bounds=WORLD)
    result = plan(start, goal, obstacles, config)
    assert result.success, result.message
    raw = result.raw_path
    escape = result.escapes[0]
    assert escape.side == 'left' and not escape.fallback   # the side the path rounds
    hit = raw[escape.hit_index]
    rounding = raw[escape.hit_index:escape.end_index + 1]
    assert raw[:, 1].max() > 5.6 + 0.5                     # went over the top
    assert rounding[:, 1].min() >= hit[1] - config.step_size   # never down to the border
    top = escape.hit_index + int(np.argmax(rounding[:, 1]))
    climb = np.diff(raw[escape.hit_index:top + 1, 1])
    assert (climb > -1e-9).all()                           # H to the top: straight up


def test_the_way_to_the_border_is_explored(monkeypatch):
    """The dead end to the border is followed (and dropped): the walk does meet the border."""
    obstacles = np.array([(5.0, y, 0.5) for y in np.arange(0.0, 5.7, 0.8)])
    lowest = []
    original = boundary.BoundaryEscape._follow_step

    def spy(self, q, *args, **kwargs):
        lowest.append(q.imag)
        return original(self, q, *args, **kwargs)

    monkeypatch.setattr(boundary.BoundaryEscape, '_turning_side',
                        lambda self, q, obstacle_arcs, wall_arcs: -1)
    monkeypatch.setattr(boundary.BoundaryEscape, '_way_round', alike)
    monkeypatch.setattr(boundary.BoundaryEscape, '_follow_step', spy)
    result = plan((2.0, 2.0), (8.0, 2.0), obstacles, PlannerConfig(world_bounds=WORLD))
    assert result.success, result.message
    assert min(lowest) < 0.5 < result.raw_path[:, 1].min()


def test_grid_fallback_takes_over_from_a_false_verdict(monkeypatch):
    """A wrong no-path verdict is caught by the grid check, and the grid path is walked."""
    def false_verdict(self, record, hit):
        raise Failure(PlanStatus.NO_VALID_PATH, 'no path: a test', verdict=True)

    monkeypatch.setattr(boundary.BoundaryEscape, '_follow', false_verdict)
    check_fallback('u_trap', 'grid')


def test_bug2_fallback_when_every_look_ahead_fails(monkeypatch):
    """
    When APF could resume nowhere, the boundary closes and the rest of the plan is Bug2.

    Bug2 goes straight at the goal from the first point closer than the hit point with a
    free step towards it.
    """
    monkeypatch.setattr(apf.ApfWalker, 'probe', lambda self, q, reference: None)
    check_fallback('potential_well', 'bug2')


def check_fallback(name, fallback):
    """Plan a built-in scene: reached through ``fallback``, in safe steps of step_size."""
    scene = BUILTIN_SCENES[name]
    config = PlannerConfig(world_bounds=scene.world_bounds)
    result = plan(scene.start, scene.goal, scene.obstacles, config)
    assert result.success, result.message
    assert result.escapes[-1].fallback == fallback
    raw = result.raw_path
    assert clearance(raw, scene.obstacles).min() >= config.safety_margin - 1e-9
    for a, b in zip(raw[:-1], raw[1:]):
        assert math.dist(a, b) <= config.step_size + 1e-9
        assert segment_clearance(a, b, scene.obstacles) >= config.safety_margin - 1e-9


@pytest.mark.parametrize('name', sorted(BUILTIN_SCENES))
def test_no_overshoot_past_the_goal(name):
    """Near the goal (within d_0) the path never moves away from it again."""
    scene = BUILTIN_SCENES[name]
    config, result = solved(scene.start, scene.goal, scene.obstacles, scene.world_bounds)
    dist = np.hypot(*(result.raw_path - scene.goal).T)
    first = int(np.argmax(dist <= config.d_0))
    last_escape = max([e.end_index for e in result.escapes], default=0)
    tail = dist[max(first, last_escape):]
    assert np.all(np.diff(tail) <= 1e-9), name


def test_final_approach_is_straight():
    """
    Reach a goal that APF would pass by in a straight line.

    An obstacle's repulsion displaces the field's minimum from the goal; once the field stops
    bringing the robot closer, it walks straight onto the goal.
    """
    obstacles = np.array([(8.0, 5.0, 0.5)])
    start, goal = (0.5, 5.3), (9.5, 5.0)
    config = PlannerConfig(world_bounds=WORLD)
    result = plan(start, goal, obstacles, config, method='classic')
    assert result.success, result.message
    raw = result.raw_path
    dist = np.hypot(*(raw - goal).T)
    assert np.all(np.diff(dist[dist <= config.d_0]) < 0)
    moves = np.diff(raw[-4:], axis=0)
    towards = goal - raw[-4:-1]
    np.testing.assert_allclose(moves / np.hypot(*moves.T)[:, None],
                               towards / np.hypot(*towards.T)[:, None], atol=1e-9)


def test_apf_slides_along_the_world_border():
    """
    An APF step that would leave the world slides along the border instead of stopping.

    Obstacles below a start close under the top border push the robot up: the steps that
    would cross y = 10 keep their x component only (exactly horizontal), classic APF meets
    no local minimum there, and the path stays inside.
    """
    obstacles = np.array([(x, 8.9, 0.5) for x in (1.0, 2.0, 3.0)])
    start, goal = (2.5, 9.95), (8.0, 9.8)
    config = PlannerConfig(world_bounds=WORLD)
    result = plan(start, goal, obstacles, config, method='classic')
    assert result.success, result.message
    raw = result.raw_path
    assert np.all(raw[:, 1] <= 10.0)
    moves = np.diff(raw, axis=0)
    slid = [i for i in range(len(moves) - 1) if moves[i, 1] == 0.0 and moves[i, 0] > 0.0]
    assert slid, 'no step slid along the border'
    for i in slid:
        expected, _ = expected_step(raw[i], np.asarray(goal), obstacles, config)
        assert expected[1] > 10.0                      # the plain step would have left
        assert math.hypot(*moves[i]) == pytest.approx(config.step_size, abs=1e-9)
