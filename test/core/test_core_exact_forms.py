"""
The cheaper forms of the circles' hot questions against the plain ones, answer for answer.

All arcs of :func:`~apf_dwa_planner.core.escape.arcs_mask` in one array pass, the taut pull's
deepest cut in Python (:class:`~apf_dwa_planner.core.discindex.DiscIndex`, few discs), and
a neighbour list made for the point the boundary follow asks about (not for its look-ahead).
"""

import math

from apf_dwa_planner.core.discindex import DiscIndex
from apf_dwa_planner.core.escape import arcs_mask
from apf_dwa_planner.core.escape import blocked_by
from apf_dwa_planner.core.obstacles import DiscField
import numpy as np
import pytest


@pytest.mark.parametrize('count', [8, 36, 360, 720])
def test_the_arcs_mask_blocks_the_candidates_that_an_arc_holds(count):
    rng = np.random.default_rng(count)
    spacing = 2.0 * math.pi / count
    angles = np.arange(count) * spacing
    for _ in range(200):
        arcs = []
        for _ in range(int(rng.integers(0, 8))):
            # Half-widths on candidates (edges that the slack decides), a half-plane, all.
            width = float(rng.choice([rng.uniform(0.0, 3.3), int(rng.integers(0, 6)) * spacing,
                                      0.5 * math.pi, math.pi]))
            arcs.append((float(rng.uniform(-7.0, 7.0)), width))
        blocked = arcs_mask(arcs, count)
        expected = [blocked_by(arcs, angle) is not None for angle in angles.tolist()]
        assert blocked.tolist() == expected


@pytest.mark.parametrize('seed', range(4))
def test_the_deepest_cut_of_few_discs_is_the_deepest_of_every_disc_measured(seed):
    rng = np.random.default_rng(seed)
    count = 30
    centres = rng.uniform(-3.0, 3.0, count) + 1j * rng.uniform(-3.0, 3.0, count)
    radii = rng.uniform(0.05, 0.6, count)
    index = DiscIndex(centres, radii)
    assert not index.bucketed
    for _ in range(200):
        points = [complex(*rng.uniform(-3.5, 3.5, size=2))
                  for _ in range(int(rng.integers(2, 8)))]
        if rng.uniform() < 0.2:
            points.insert(1, points[0])                     # a piece of length 0
        skip = tuple(int(k) for k in rng.integers(0, count, size=2))
        discs, depths = index.cuts(points, skip)
        found = index.deepest(points, skip)
        if len(discs) == 0:
            assert found is None
            continue
        assert found is not None
        k = int(np.argmax(depths))
        assert found[1] == int(discs[k])
        assert found[0] == pytest.approx(float(depths[k]), rel=0.0, abs=1e-12)


def test_a_list_made_at_the_point_asked_gives_the_follows_arcs():
    rng = np.random.default_rng(3)
    obstacles = np.column_stack([rng.uniform(0.0, 12.0, (40, 2)), rng.uniform(0.1, 0.6, 40)])
    step, margin = 0.1, 0.2
    look, look_margin = 6 * step, margin + 0.2 * step
    reach, skin = margin + 6.2 * step, 1.0
    at_point, with_look = DiscField(obstacles, reach, skin), DiscField(obstacles, reach, skin)
    q = complex(1.0, 1.0)
    for _ in range(400):
        q += step * complex(*rng.normal(size=2)) / 1.5
        at_point.update(q)
        with_look.update(q, look)
        assert (at_point.blocked_arcs_pair(q, step, margin, look, look_margin)
                == with_look.blocked_arcs_pair(q, step, margin, look, look_margin))
        assert at_point.nearest(q) == with_look.nearest(q)
        assert at_point.clearance(q) == with_look.clearance(q)
