"""The exact rectangle test of segments on maps: its shortcuts and batches keep the answers."""

from apf_dwa_planner.core import mapexact
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.core.gridfield import GridField
from apf_dwa_planner.core.shortening import drop_pockets
import numpy as np
import pytest

MARGIN = PlannerConfig().safety_margin


def office(seed):
    """Make a 6 m x 5 m map at 0.05 m of a dozen random walls."""
    rng = np.random.default_rng(seed)
    values = np.zeros((100, 120), dtype=np.int8)
    for _ in range(12):
        r, c = rng.integers(0, 96), rng.integers(0, 116)
        if rng.random() < 0.5:
            values[r:r + 2, c:c + rng.integers(10, 40)] = 100
        else:
            values[r:r + rng.integers(10, 40), c:c + 2] = 100
    return OccupancyMap.from_values(values, 0.05, (0.3, -0.2, 0.3))


def cell_discs(grid):
    """Return every occupied cell's disc as (x, y, r) rows (world frame)."""
    h = grid.resolution
    rows, cols = np.nonzero(grid.occupied)
    centres = [grid.to_world(complex((c + 0.5) * h, (r + 0.5) * h)) for r, c in zip(rows, cols)]
    return np.array([[z.real, z.imag, h * np.sqrt(0.5)] for z in centres])


@pytest.mark.parametrize('seed', range(3))
def test_the_sparse_look_of_a_large_call_keeps_every_answer(seed, monkeypatch):
    grid = office(seed)
    prepared = PreparedMap(grid)
    field = GridField(prepared, 2.5, 1.0, np.zeros((0, 3)), safety_reach=1.0)
    rng = np.random.default_rng(seed)
    inside = np.array([grid.to_world(complex(x, y)) for x, y in
                       rng.uniform([0.3, 0.3], [5.7, 4.7], size=(5000, 2))])
    a, b = inside[:2500], inside[2500:]
    keep = ((field.global_clearance(np.c_[a.real, a.imag]) >= MARGIN)
            & (field.global_clearance(np.c_[b.real, b.imag]) >= MARGIN))
    a, b = a[keep], b[keep]
    samples = np.ceil(np.abs(b - a) / MARGIN).sum()
    assert samples >= mapexact.SPARSE                          # the sparse look runs
    ours = field.segments_clear_map(a, b, MARGIN)
    monkeypatch.setattr(mapexact, 'SPARSE', 10 ** 12)          # every sample at once
    assert field.segments_clear_map(a, b, MARGIN).tolist() == ours.tolist()
    # and as the rectangle test against the cell discs (ends keep the margin)
    reference = segments_clear(np.c_[a.real, a.imag], np.c_[b.real, b.imag],
                               cell_discs(grid), MARGIN)
    assert ours.tolist() == reference.tolist()
    assert 0 < ours.sum() < len(ours)


def test_the_boundary_cells_and_their_centres_in_the_frame():
    boundary = np.zeros((6, 7), dtype=bool)
    boundary[2, 3] = boundary[4, 1] = True
    cells, centres = mapexact.boundary_cells(boundary, 0.1, 1.0, 0.0)
    assert cells.tolist() == [2 * 7 + 3, 4 * 7 + 1]
    assert np.allclose(centres, [0.25 + 0.15j, 0.05 + 0.35j])
    turned = mapexact.boundary_cells(boundary, 0.1, 1j, 0.0)[1]
    assert np.allclose(turned, centres * 1j)


def test_a_prepared_map_finds_its_boundary_cells_once_in_its_own_frame():
    occupied = np.zeros((9, 12), dtype=bool)
    occupied[3:5, 4:9] = True
    grid = OccupancyMap(occupied, 0.05, (1.5, -2.0, 0.7))
    prepared = PreparedMap(grid)
    origin, _, to_world = grid.frame()
    cells, centres = prepared.boundary_cells
    again = mapexact.boundary_cells(prepared.boundary, 0.05, to_world, origin)
    assert cells.tolist() == again[0].tolist() == np.flatnonzero(prepared.boundary).tolist()
    assert centres.tobytes() == again[1].tobytes()
    # the centres are the cells' own, in the world frame (framed cell (r, c) is (r-1, c-1))
    rows, cols = np.divmod(cells, prepared.boundary.shape[1])
    for r, c, z in zip(rows.tolist(), cols.tolist(), centres.tolist()):
        assert abs(z - grid.to_world(complex((c - 0.5) * 0.05, (r - 0.5) * 0.05))) < 1e-12


def field_of(seed, circles=np.zeros((0, 3))):
    """Return the map's field with ``circles`` and points of the map (some off it)."""
    grid = office(seed)
    field = GridField(PreparedMap(grid), 2.5, 1.0, circles, safety_reach=1.0)
    rng = np.random.default_rng(seed)
    points = np.array([grid.to_world(complex(x, y)) for x, y in
                       rng.uniform([-0.2, -0.2], [6.2, 5.2], size=(60, 2))])
    return field, points


class FanOnly:
    """A tester that answers one anchor's fan at a time (no ``fans``)."""

    def __init__(self, tester):
        self.tester = tester
        self.margin = tester.margin

    def fan(self, anchor, targets):
        return self.tester.fan(anchor, targets)


@pytest.mark.parametrize('seed', range(3))
@pytest.mark.parametrize('circles', [np.zeros((0, 3)),
                                     np.array([[2.0, 1.5, 0.3], [3.5, 2.5, 0.2]])])
def test_the_fans_of_many_anchors_are_the_fans_one_by_one(seed, circles):
    field, points = field_of(seed, circles)
    tester = field.shortcut_tester(MARGIN)
    anchors, targets = points[:12], points[12:]
    together = tester.fans(anchors, targets)
    assert together.shape == (12, 48)
    alone = np.array([tester.fan(a, targets) for a in anchors])
    assert together.tolist() == alone.tolist()
    assert 0 < together.sum() < together.size
    # and each segment by itself, one call each (no coarse pass)
    single = [[bool(tester.fan(a, targets[k:k + 1])[0]) for k in range(len(targets))]
              for a in anchors[:3]]
    assert single == together[:3].tolist()
    assert tester.fans(anchors[:0], targets).shape == (0, 48)
    assert tester.fans(anchors, targets[:0]).shape == (12, 0)


@pytest.mark.parametrize('seed', range(4))
def test_the_pockets_cut_in_one_test_are_those_cut_anchor_by_anchor(seed):
    field, points = field_of(seed)
    tester = field.shortcut_tester(MARGIN)
    rng = np.random.default_rng(seed)
    # A wandering path through the points, several escapes along it.
    path = np.concatenate([np.linspace(p, q, 5, endpoint=False)
                           for p, q in zip(points[:-1], points[1:])] + [points[-1:]])
    cuts = sorted(rng.choice(np.arange(3, len(path) - 3), size=8, replace=False).tolist())
    spans = [(cuts[k], cuts[k + 1]) for k in range(0, 8, 2)]
    ours = drop_pockets(path, spans, tester)
    assert ours == drop_pockets(path, spans, FanOnly(tester))
    assert ours[0] == 0 and ours[-1] == len(path) - 1 and len(ours) < len(path)
