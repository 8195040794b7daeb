"""
Tests of the small questions among few circles, answered in Python or in one numpy call.

:class:`~apf_dwa_planner.core.obstacles.DiscField` answers the clearance of a few points and
the rectangle test of a few segments among few circles in Python (``SMALL_QUERY``), and the
shortening's fans from many anchors go through one numpy test
(:meth:`~apf_dwa_planner.core.shortcuts.DiscShortcuts.fan_rows`). These tests compare those
answers bit for bit with the array kernels and the fans one by one, on points near tangency
as well as at random, and check that :func:`~apf_dwa_planner.core.obstacles.disc_arcs_pair`
gives one step's arcs alike whether asked for one step or for two.
"""

from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.geometry import surface_distance
from apf_dwa_planner.core.obstacles import disc_arcs_pair
from apf_dwa_planner.core.obstacles import DiscField
from apf_dwa_planner.core.obstacles import SMALL_QUERY
from apf_dwa_planner.core.shortcuts import DiscShortcuts
import numpy as np
import pytest

MARGIN = 0.2


def _circles(rng: np.random.Generator, count: int) -> np.ndarray:
    """Return ``count`` circles in a 10 m square."""
    return np.column_stack([rng.uniform(0.0, 10.0, (count, 2)), rng.uniform(0.2, 1.0, count)])


def _near_tangent(rng: np.random.Generator, circles: np.ndarray, count: int) -> np.ndarray:
    """Return points on the margin's circle round random circles (the ties of the tests)."""
    which = rng.integers(0, len(circles), count)
    angle = rng.uniform(0.0, 2.0 * np.pi, count)
    reach = circles[which, 2] + MARGIN
    return circles[which, :2] + reach[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])


@pytest.mark.parametrize('seed', range(6))
def test_few_point_clearance_is_the_array_kernels(seed):
    """The Python clearance of one or a few points is surface_distance's, bit for bit."""
    rng = np.random.default_rng(seed)
    circles = _circles(rng, int(rng.integers(1, 30)))
    assert len(circles) <= SMALL_QUERY              # one point: the Python branch
    field = DiscField.of(circles)
    points = np.vstack([rng.uniform(-1.0, 11.0, (40, 2)), _near_tangent(rng, circles, 40)])
    for size in (1, 2, 3):
        for first in range(0, len(points) - size, size):
            chunk = points[first:first + size]
            got = field.global_clearance(chunk, MARGIN)
            want = surface_distance(chunk, circles)
            assert got.dtype == want.dtype and got.shape == want.shape
            assert got.tobytes() == want.tobytes()


@pytest.mark.parametrize('seed', range(6))
def test_few_segment_test_is_the_array_test(seed):
    """The rectangle test of one or a few segments agrees with segments_clear everywhere."""
    rng = np.random.default_rng(seed)
    circles = _circles(rng, int(rng.integers(1, 30)))
    field = DiscField.of(circles)
    ends = np.vstack([rng.uniform(-1.0, 11.0, (60, 2)), _near_tangent(rng, circles, 60)])
    starts = ends + rng.normal(0.0, 0.2, ends.shape)
    seen = set()
    for size in (1, 2):
        for first in range(0, len(ends) - size, size):
            rows = slice(first, first + size)
            got = field.segments_clear(starts[rows], ends[rows], MARGIN)
            want = segments_clear(starts[rows], ends[rows], circles, MARGIN)
            np.testing.assert_array_equal(got, want)
            seen.update(want.tolist())
    assert seen == {True, False}


@pytest.mark.parametrize('seed', range(4))
def test_fan_rows_are_the_fans_one_by_one(seed):
    """One numpy test of the fans of many anchors answers as each anchor's own fan."""
    rng = np.random.default_rng(seed)
    circles = _circles(rng, 12)
    tester = DiscShortcuts(circles, MARGIN)
    points = rng.uniform(0.0, 10.0, 40) + 1j * rng.uniform(0.0, 10.0, 40)
    anchors, targets = points[:7], points[7:]
    rows = tester.fan_rows(anchors, targets)
    assert rows is not None and rows.shape == (7, 33)
    for row, anchor in zip(rows, anchors):
        np.testing.assert_array_equal(row, tester.fan(anchor, targets))
    assert set(rows.ravel().tolist()) == {True, False}
    assert tester.fan_rows(anchors, targets[:0]).shape == (7, 0)
    assert DiscShortcuts(_circles(rng, 400), MARGIN).fan_rows(anchors, targets) is None


@pytest.mark.parametrize('seed', range(4))
def test_one_step_arcs_are_those_of_the_pair(seed):
    """disc_arcs_pair with equal steps gives the arcs that the first of two steps gets."""
    rng = np.random.default_rng(seed)
    circles = _circles(rng, 25)
    discs = [(complex(x, y), r) for x, y, r in circles.tolist()]
    for q in rng.uniform(0.0, 10.0, (50, 2)):
        p = complex(*q)
        short, same = disc_arcs_pair(p, discs, 0.3, MARGIN, 0.3, MARGIN)
        first, _ = disc_arcs_pair(p, discs, 0.3, MARGIN, 0.9, MARGIN + 0.1)
        assert same == short
        assert short == first
