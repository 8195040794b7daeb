"""
The paper's own escape (``escape: paper``, Section III.B), checked against the paper's rule.

Every escape step must go to the feasible candidate of the circle of radius ``step_size``
with the best score G of eqs. (3)-(6); the score is recomputed here independently (loops
over candidates, the fuzzy table written out, the normalisation by sums over the feasible
candidates) and feasibility from exact geometry (clearance of the point, rectangle test of
the step). The escape ends once the potential falls below the local minimum's, and a cycle
ends the plan as NO_VALID_PATH.
"""

import math

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanStatus
from apf_dwa_planner.core.apf import ApfWalker
from apf_dwa_planner.core.forces import attractive_potential
from apf_dwa_planner.core.forces import repulsive_potential
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.ledger import Failure
from apf_dwa_planner.core.ledger import RawPath
from apf_dwa_planner.core.obstacles import DiscField
from apf_dwa_planner.core.paper_escape import PaperEscape
from apf_dwa_planner.core.strategy import EscapeRecord
from apf_dwa_planner.tools.scenes import BUILTIN_SCENES
from apf_dwa_planner.tools.scenes import u_trap_scene
import numpy as np
import pytest

SUCCEEDS = ('collinear', 'narrow_gap', 'paper_scene_1', 'paper_scene_2', 'paper_scene_3',
            'paper_scene_4')
"""Built-in scenes the paper's escape solves (see test_paper_escape_cycles_in_a_notch)."""


def paper_config(scene, **changes):
    return PlannerConfig(world_bounds=scene.world_bounds, escape='paper', **changes)


def potential(q, goal, obstacles, config):
    """U = U_att + U_rep at one point, from the array API (an independent path)."""
    q = np.asarray(q, dtype=float).reshape(1, 2)
    return float((attractive_potential(q, goal, config.k_att, config.d_0)
                  + repulsive_potential(q, obstacles, config.k_rep, config.rho_0))[0])


def best_candidate(q, goal, obstacles, config):
    """Return the paper's choice at ``q`` and its lead over the next, candidate by candidate."""
    n, step, margin = config.num_candidates, config.step_size, config.safety_margin
    rows = []
    for k in range(n):
        angle = 2.0 * math.pi * k / n
        p = (q[0] + step * math.cos(angle), q[1] + step * math.sin(angle))
        clear = min(math.hypot(p[0] - x, p[1] - y) - r for x, y, r in obstacles)
        xmin, ymin, xmax, ymax = config.world_bounds
        feasible = (xmin <= p[0] <= xmax and ymin <= p[1] <= ymax and clear >= margin
                    and bool(segments_clear(np.array(q), np.array(p), obstacles, margin)[0]))
        l1 = (p[0] - q[0], p[1] - q[1])
        l2 = (goal[0] - p[0], goal[1] - p[1])
        cos = (l1[0] * l2[0] + l1[1] * l2[1]) / (math.hypot(*l1) * math.hypot(*l2))
        heading = 180.0 - math.degrees(math.acos(max(-1.0, min(1.0, cos))))
        beta = 4 if heading > 135 else 3 if heading > 90 else 2 if heading > 45 else 1
        rows.append((feasible, heading, min(clear, config.dist_max), beta, p))
    heading_sum = sum(h for f, h, _, _, _ in rows if f)
    dist_sum = sum(d for f, _, d, _, _ in rows if f)
    scores = [(h / heading_sum + b * d / dist_sum) if f else -math.inf
              for f, h, d, b, _ in rows]
    order = sorted(range(n), key=lambda k: -scores[k])
    return rows[order[0]][4], scores[order[0]] - scores[order[1]]


@pytest.mark.parametrize('name', SUCCEEDS)
def test_every_escape_step_is_the_best_scored_feasible_point(name):
    """Each step of a paper escape goes to the argmax of G among the feasible candidates."""
    scene = BUILTIN_SCENES[name]
    config = paper_config(scene)
    result = plan(scene.start, scene.goal, scene.obstacles, config)
    assert result.success, result.message
    assert result.escapes and all(e.route == 'paper' for e in result.escapes)
    checked = 0
    for escape in result.escapes:
        for i in range(escape.start_index, escape.end_index):
            q, new = result.raw_path[i], result.raw_path[i + 1]
            expected, gap = best_candidate(q, scene.goal, scene.obstacles, config)
            if gap > 1e-9:                      # a near tie may round either way
                assert np.allclose(new, expected, atol=1e-9), (name, i)
                checked += 1
            assert math.dist(q, new) == pytest.approx(config.step_size)
    assert checked > 0


@pytest.mark.parametrize('name', SUCCEEDS)
def test_an_escape_ends_where_the_potential_falls_below_the_minimum(name):
    """The first escape point below U(minimum) ends the escape; none before it is."""
    scene = BUILTIN_SCENES[name]
    config = paper_config(scene)
    result = plan(scene.start, scene.goal, scene.obstacles, config)
    assert result.success, result.message
    goal, obstacles = scene.goal, scene.obstacles
    for escape in result.escapes:
        if escape.end_index == len(result.raw_path) - 1:
            continue                            # ended on the goal
        floor = potential(result.raw_path[escape.start_index], goal, obstacles, config)
        inside = [potential(p, goal, obstacles, config)
                  for p in result.raw_path[escape.start_index + 1:escape.end_index]]
        assert all(u >= floor - 1e-9 for u in inside)
        end = potential(result.raw_path[escape.end_index], goal, obstacles, config)
        assert end < floor + 1e-9


@pytest.mark.parametrize('name', ['potential_well', 'u_trap'])
def test_paper_escape_cycles_in_a_notch(name):
    """
    In the notch between two touching inflated obstacles the memoryless score cycles.

    The robot goes straight at the goal until the margin stops it, slides along the
    obstacle into the notch, and the best point from there leads back: the plan ends as a
    typed NO_VALID_PATH that says the paper's escape cycles, with the partial raw path.
    """
    scene = BUILTIN_SCENES[name]
    result = plan(scene.start, scene.goal, scene.obstacles, paper_config(scene))
    assert result.status is PlanStatus.NO_VALID_PATH
    assert "the paper's escape cycles" in result.message
    assert len(result.escapes) == 1 and not result.escapes[0].escaped
    assert len(result.raw_path) > result.escapes[0].start_index + 2


def test_default_escape_solves_what_the_paper_escape_cannot():
    """The same U trap: the default escape rounds it."""
    scene = u_trap_scene(4.0, 3.0, 0)
    assert plan(scene.start, scene.goal, scene.obstacles,
                PlannerConfig(world_bounds=scene.world_bounds)).success
    assert not plan(scene.start, scene.goal, scene.obstacles, paper_config(scene)).success


def walker_at(q, obstacles, config, goal=(9.0, 5.0)):
    field = DiscField(np.asarray(obstacles, dtype=float), 3.0, 1.0)
    path = RawPath(complex(*q), complex(*goal), config.max_iterations, config.timeout, 1e300)
    return ApfWalker(path, field, config, improved=True)


def test_apf_back_at_an_escaped_minimum_is_a_cycle():
    """A local minimum within half a step of one escaped before ends the plan."""
    config = PlannerConfig(escape='paper')
    walker = walker_at((4.0, 5.0), [(5.0, 5.0, 0.5)], config)
    escape = PaperEscape(walker)
    escape.minima.append(complex(4.0, 5.0) + 0.02)
    record = EscapeRecord(walker.q, 'zero_force', 0, 'paper')
    with pytest.raises(Failure, match="paper's escape cycles: APF led back") as raised:
        escape.escape(record)
    assert raised.value.status is PlanStatus.NO_VALID_PATH


def test_no_feasible_candidate_is_no_valid_path():
    """A robot boxed in with no free point on its circle: NO_VALID_PATH, not an exception."""
    config = PlannerConfig(escape='paper', safety_margin=0.2)
    ring = [(5.0 + 0.75 * math.cos(a), 5.0 + 0.75 * math.sin(a), 0.5)
            for a in np.linspace(0.0, 2.0 * math.pi, 12, endpoint=False)]
    walker = walker_at((5.0, 5.0), ring, config)
    record = EscapeRecord(walker.q, 'blocked', 0, 'paper')
    with pytest.raises(Failure, match='no point of the escape circle'):
        PaperEscape(walker).escape(record)


@pytest.mark.parametrize('rows, cols, solved', [
    ((28, 32), (50, 54), True),                    # a 0.4 m block on the line: round it
    ((20, 40), (50, 52), False),                   # a 2 m wall: it cycles at the wall
])
def test_paper_escape_on_a_map(rows, cols, solved):
    """
    On a map the paper's escape reaches the goal round a small block and cycles at a wall.

    Along a wall the inflated boundary is the scalloped edge of the cells' discs, and the
    memoryless score goes into a scallop and back out: a finding, reported as a cycle.
    """
    from apf_dwa_planner.core.grid import OccupancyMap
    cells = np.zeros((60, 100), dtype=bool)
    cells[rows[0]:rows[1], cols[0]:cols[1]] = True
    grid = OccupancyMap(cells, 0.1, (0.0, 0.0, 0.0))
    result = plan((1.0, 3.0), (9.0, 3.0), (), PlannerConfig(escape='paper'), grid=grid)
    assert result.escapes and all(e.route == 'paper' for e in result.escapes)
    if solved:
        assert result.success, result.message
    else:
        assert result.status is PlanStatus.NO_VALID_PATH
        assert "the paper's escape cycles" in result.message
