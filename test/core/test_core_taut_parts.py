"""
Tests of the parts of the taut pull: apf_dwa_planner.core.taut and core.discindex.

The fast forms (one segment's distances in Python scalars, the seed's sides measured once per
disc, both normals of the tangents at once, the buckets read in Python) against the plain
ones they stand for, bit for bit where the pull depends on it.
"""

import cmath
import math

from apf_dwa_planner.core import taut
from apf_dwa_planner.core.discindex import _piece_distances
from apf_dwa_planner.core.discindex import DiscIndex
from apf_dwa_planner.core.discindex import segment_distances
import numpy as np
import pytest


def random_discs(rng, count, spread=3.0):
    centres = (rng.uniform(-spread, spread, count) + 1j * rng.uniform(-spread, spread, count))
    return centres, rng.uniform(0.05, 0.4, count)


@pytest.mark.parametrize('seed', range(4))
def test_one_segment_is_measured_as_one_piece_of_a_polyline(seed):
    rng = np.random.default_rng(seed)
    centres, _ = random_discs(rng, 200)
    centres[:2] = [0.5 + 0.25j, -1.0 + 2.0j]             # on the ends of the first segment
    for a, b in [(0.5 + 0.25j, -1.0 + 2.0j), (1.0 + 1.0j, 1.0 + 1.0j),
                 (complex(*rng.normal(size=2)), complex(*rng.normal(size=2)))]:
        fast = segment_distances(a, b, centres)
        plain = _piece_distances((a, b), centres)[0]
        assert fast.tobytes() == plain.tobytes()


@pytest.mark.parametrize('seed', range(4))
def test_the_bucketed_cuts_are_those_of_every_disc_measured(seed):
    rng = np.random.default_rng(seed)
    centres, radii = random_discs(rng, 300)
    index = DiscIndex(centres, radii)
    assert index.bucketed
    for _ in range(60):
        points = [complex(*rng.uniform(-3.5, 3.5, size=2))
                  for _ in range(int(rng.integers(2, 6)))]
        skip = tuple(int(k) for k in rng.integers(0, 300, size=2))
        depth = radii - _piece_distances(points, centres).min(axis=0) - 1e-12
        expected = {k: depth[k] for k in np.flatnonzero(depth > 0.0).tolist() if k not in skip}
        discs, depths = index.cuts(points, skip)
        assert dict(zip(discs.tolist(), depths.tolist())) == expected
        assert len(discs) == len(expected)


def test_the_seed_sides_are_remembered_as_measured_together():
    rng = np.random.default_rng(7)
    centres, _ = random_discs(rng, 400)
    vertices = [complex(*p) for p in rng.uniform(-3.0, 3.0, size=(12, 2))]
    together = taut._seed_sides(vertices, centres)
    sides = taut._SeedSides(vertices, centres)
    for part in np.array_split(rng.permutation(400), 7):
        assert np.array_equal(sides.of(part), together[part])
    assert np.array_equal(sides.of(np.arange(400)), together)


@pytest.mark.parametrize('sense', [1, -1])
@pytest.mark.parametrize('start', [(0.0 + 0.0j, 0.0, 0, -1), (0.3 - 0.2j, 0.25, 1, 5),
                                   (0.3 - 0.2j, 0.25, -1, 5)])
def test_the_tangents_turns_are_those_of_the_single_tangents(start, sense):
    rng = np.random.default_rng(3)
    centres, radii = random_discs(rng, 150)
    ahead = 1.0 + 0.5j
    turns = taut._tangent_turns(start, centres, radii, sense, ahead)
    unit = ahead / abs(ahead)
    for centre, radius, turn in zip(centres.tolist(), radii.tolist(), turns.tolist()):
        leg = taut.tangent(start, (centre, radius, sense, 0))
        if leg is None or leg[1] == leg[0]:
            assert turn == -math.inf or leg is not None
            continue
        direction = (leg[1] - leg[0]) / abs(leg[1] - leg[0])
        expected = -sense * cmath.phase(direction * unit.conjugate())
        assert turn == pytest.approx(expected, abs=1e-9)
