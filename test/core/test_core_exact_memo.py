"""The route's fans keep the exact answers on their grid, and answer as the exact tests do."""

from apf_dwa_planner.core import cells
from apf_dwa_planner.core import navfunction
from apf_dwa_planner.core.navfunction import SightShortcuts
import numpy as np
import pytest

from test_core_mapexact import field_of
from test_core_mapexact import MARGIN
from test_core_sight_walk import awkward_point
from test_core_sight_walk import grid_of


class Counting:
    """Stands in for a field's shortcut tests: an answer of each segment's own, counted."""

    listed, chains = [], []

    def __init__(self, margin):
        self.margin = margin
        self.asked = 0

    def fan(self, anchor, targets):
        self.asked += len(targets)
        return np.array([hash((anchor, t, self.margin)) % 3 != 0 for t in targets.tolist()])


@pytest.mark.parametrize('memo', [3, cells.SIGHT_MEMO])
def test_an_exact_answer_is_asked_once_a_grid_and_margin(memo, monkeypatch):
    monkeypatch.setattr(navfunction, 'SIGHT_MEMO', memo)
    rng = np.random.default_rng(11)
    grid = grid_of(12, 12, 1.0, (0.0, 0.0), rng)
    anchors = [awkward_point(grid, rng) for _ in range(6)]
    targets = np.array([awkward_point(grid, rng) for _ in range(40)], dtype=np.complex128)
    first, again = Counting(0.1), Counting(0.1)
    answers = [SightShortcuts(grid, first, lambda: None).fan(a, targets) for a in anchors]
    asked = first.asked
    assert asked > 0
    for a, want in zip(anchors, answers):                  # a later route on the grid
        clear = SightShortcuts(grid, again, lambda: None).fan(a, targets)
        assert clear.tolist() == want.tolist()
        reference = Counting(0.1)
        doubt = np.array([grid.sight(a, t) == 0 for t in targets.tolist()])
        want_exact = reference.fan(a, targets[doubt])
        assert clear[doubt].tolist() == want_exact.tolist()
    assert (again.asked == 0) == (memo > asked)            # all kept unless forgotten
    other = Counting(0.2)                                  # another margin: asked again
    SightShortcuts(grid, other, lambda: None).fan(anchors[0], targets)
    assert other.asked > 0
    assert len(grid.exact_answers) <= max(memo, asked)


@pytest.mark.parametrize('seed', range(3))
def test_the_route_fans_on_a_map_are_the_exact_fans(seed):
    field, points = field_of(seed)
    exact = field.shortcut_tester(MARGIN)
    grid = cells.Grid(field.extent(), 0.1, field.grid_clearance, MARGIN)
    doubts = 0
    for _ in range(2):                                     # the second from the kept answers
        for anchor in points[:10]:
            clear = SightShortcuts(grid, exact, lambda: None).fan(anchor, points)
            sight = np.array([grid.sight(anchor, t) for t in points.tolist()])
            assert clear[sight == 1].all() and not clear[sight == -1].any()
            doubt = sight == 0
            doubts += int(doubt.sum())
            assert clear[doubt].tolist() == exact.fan(anchor, points[doubt]).tolist()
    assert doubts > 0 and grid.exact_answers
