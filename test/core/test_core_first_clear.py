"""The first (or last) clear shortcut on a map, found with fewer tests, is that of the tests."""

from apf_dwa_planner.core import mapexact
from apf_dwa_planner.core.shortening import shortcut_indices
import numpy as np
import pytest

from test_core_mapexact import FanOnly
from test_core_mapexact import field_of
from test_core_mapexact import MARGIN


def first_of(clear):
    """Return the index of the first ``True``, or -1."""
    passed = np.flatnonzero(clear)
    return int(passed[0]) if len(passed) else -1


@pytest.mark.parametrize('seed', range(3))
@pytest.mark.parametrize('group', [1, mapexact.FIRST_GROUP, 10 ** 6])
def test_the_first_clear_segment_is_the_first_that_the_test_passes(seed, group, monkeypatch):
    monkeypatch.setattr(mapexact, 'FIRST_GROUP', group)
    field, points = field_of(seed)
    rng = np.random.default_rng(seed)
    found = set()
    for trial in range(40):
        count = int(rng.integers(1, 60))            # below and above the coarse pass's call
        starts = points[rng.integers(0, len(points), count)]
        ends = points[rng.integers(0, len(points), count)]
        clear = field.segments_clear_map(starts, ends, MARGIN)
        ours = field.first_clear_map(starts, ends, MARGIN)
        assert ours == first_of(clear)
        found.add('none' if ours < 0 else 'first' if ours == 0 else 'later')
    assert found == {'none', 'first', 'later'}
    assert field.first_clear_map(points[:0], points[:0], MARGIN) == -1


CIRCLES = np.array([[2.0, 1.5, 0.3], [3.5, 2.5, 0.2]])


@pytest.mark.parametrize('seed', range(3))
@pytest.mark.parametrize('circles', [0, 2])
def test_the_farthest_shortcut_is_the_last_of_the_fan(seed, circles):
    field, points = field_of(seed, CIRCLES[:circles])
    tester = field.shortcut_tester(MARGIN)
    lasts = []
    for anchor in points[:20]:
        fan = tester.fan(anchor, points)
        passed = np.flatnonzero(fan)
        lasts.append(int(passed[-1]) if len(passed) else -1)
        assert tester.farthest(anchor, points) == lasts[-1]
    assert tester.farthest(points[0], points[:0]) == -1
    assert len(set(lasts)) > 2


@pytest.mark.parametrize('seed', range(3))
def test_the_first_pair_is_the_first_that_passes_and_none_beside_circles(seed):
    field, points = field_of(seed)
    tester = field.shortcut_tester(MARGIN)
    starts, ends = points[:30], points[30:]
    alone = [bool(tester.fan(a, ends[k:k + 1])[0]) for k, a in enumerate(starts)]
    assert tester.first_pair(starts, ends) == first_of(alone)
    assert tester.first_pair(starts[::-1], ends[::-1]) == first_of(alone[::-1])
    circled, _ = field_of(seed, CIRCLES[:1])
    assert circled.shortcut_tester(MARGIN).first_pair(starts, ends) is None


@pytest.mark.parametrize('seed', range(4))
def test_the_farthest_pass_keeps_the_points_of_the_fans(seed):
    field, points = field_of(seed)
    tester = field.shortcut_tester(MARGIN)
    # A path wandering through the points, a few steps between them.
    path = np.concatenate([np.linspace(p, q, 7, endpoint=False)
                           for p, q in zip(points[:-1], points[1:])] + [points[-1:]])
    ours = shortcut_indices(np.c_[path.real, path.imag], field, MARGIN, 'farthest',
                            tester=tester)
    assert ours == shortcut_indices(np.c_[path.real, path.imag], field, MARGIN, 'farthest',
                                    tester=FanOnly(tester))
    assert ours[0] == 0 and ours[-1] == len(path) - 1 and len(ours) > 4
    for anchor, after in zip(ours[:-1], ours[1:]):          # the last shortcut that passes
        passed = np.flatnonzero(tester.fan(path[anchor], path[anchor + 2:]))
        assert after == (anchor + 2 + int(passed[-1]) if len(passed) else anchor + 1)
