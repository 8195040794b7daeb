"""
Tests of apf_dwa_planner.core.obstacles: the array questions among many circles.

With many points times many circles, :class:`~apf_dwa_planner.core.obstacles.DiscField`
answers in blocks of consecutive points against the circles near each block's box. These
tests compare those answers with the plain ones (every point against every circle) on
random walks through worlds of 2,000 circles: the segment test must agree exactly, the
clearance must be exact below ``exact_below`` and a lower bound at least that large above, and
the shortening's fans (:class:`~apf_dwa_planner.core.shortcuts.DiscShortcuts`, filtered by a
box and a cone) must answer as against every circle.
"""

from apf_dwa_planner.core.geometry import fan_clear
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.geometry import surface_distance
from apf_dwa_planner.core.obstacles import BLOCKED_WORK
from apf_dwa_planner.core.obstacles import DiscField
from apf_dwa_planner.core.shortcuts import DiscShortcuts
import numpy as np
import pytest

MARGIN = 0.2


def _world(seed: int, count: int = 2000, size: float = 140.0):
    """Return circles in a square world and a wandering path of 0.1 m steps through it."""
    rng = np.random.default_rng(seed)
    circles = np.column_stack([rng.uniform(0.0, size, (count, 2)),
                               rng.uniform(0.2, 1.0, count)])
    heading = np.cumsum(rng.normal(0.0, 0.3, 1500))
    steps = 0.1 * np.column_stack([np.cos(heading), np.sin(heading)])
    path = size / 2 + np.cumsum(steps, axis=0)
    return circles, path


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_segments_clear_in_blocks_agrees_with_every_circle(seed):
    circles, path = _world(seed)
    assert (len(path) - 1) * len(circles) >= BLOCKED_WORK        # the blocked branch runs
    field = DiscField.of(circles)
    got = field.segments_clear(path[:-1], path[1:], MARGIN)
    want = segments_clear(path[:-1], path[1:], circles, MARGIN)
    assert not want.all() and want.any()                          # both answers occur
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize('seed', [0, 1, 2])
@pytest.mark.parametrize('exact_below', [MARGIN, 1.0])
def test_global_clearance_in_blocks_exact_below_and_a_bound_above(seed, exact_below):
    circles, path = _world(seed)
    field = DiscField.of(circles)
    got = field.global_clearance(path, exact_below)
    want = surface_distance(path, circles)
    low = want < exact_below
    assert low.any() and not low.all()
    np.testing.assert_array_equal(got[low], want[low])
    assert np.all(got[~low] >= exact_below)
    assert np.all(got[~low] <= want[~low])
    # Without exact_below every value is exact.
    np.testing.assert_array_equal(field.global_clearance(path), want)


@pytest.mark.parametrize('seed', [0, 1, 2])
@pytest.mark.parametrize('margin', [MARGIN, 1.5])
def test_fan_by_the_cone_agrees_with_every_circle(seed, margin):
    """The shortening's fans, filtered by box and cone, answer as against every circle."""
    circles, path = _world(seed, count=800)
    tester = DiscShortcuts(circles, margin)
    points = path[:, 0] + 1j * path[:, 1]
    seen = set()
    for anchor in range(0, len(points) - 2, 150):
        got = tester.fan(points[anchor], points[anchor + 2:])
        want = fan_clear(points[anchor], points[anchor + 2:], circles[:, 0] + 1j * circles[:, 1],
                         circles[:, 2], margin)
        np.testing.assert_array_equal(got, want)
        seen.update(want.tolist())
    assert seen == {True, False}
