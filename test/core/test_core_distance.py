"""
The distance transform of maps (core.distance) and PreparedMap, checked by brute force.

What the planner relies on: the exact distance to the nearest occupied cell centre and a
nearest cell that attains it, outside the map counting as occupied, the float32 rounding
bound that lower bounds subtract, and a preparation that gives up at a deadline.
"""

import threading

from apf_dwa_planner.core import distance as distance_module
from apf_dwa_planner.core import grid as grid_module
from apf_dwa_planner.core.distance import Cancelled
from apf_dwa_planner.core.distance import nearest_occupied
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.core.grid import PreparationTimeout
from apf_dwa_planner.core.grid import PreparedMap
import numpy as np
import pytest


def brute(occupied):
    """Distance in cells to the nearest occupied centre, trying all of them."""
    rows, cols = np.nonzero(occupied)
    grid_r, grid_c = np.indices(occupied.shape)
    d2 = (grid_r[..., None] - rows) ** 2 + (grid_c[..., None] - cols) ** 2
    return np.sqrt(d2.min(axis=-1))


def random_grids(seed, count, max_side=30):
    """Random small grids of all shapes and densities, each with an occupied cell."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        shape = tuple(int(n) for n in rng.integers(1, max_side + 1, 2))
        occupied = rng.random(shape) < rng.choice([0.002, 0.02, 0.1, 0.4, 0.9])
        occupied[rng.integers(shape[0]), rng.integers(shape[1])] = True
        yield occupied


def check(occupied, result, resolution=1.0):
    """Check exact distances (to float32) and nearest cells that are occupied and that near."""
    distance, rows, cols = result
    exact = brute(occupied)
    assert distance.dtype == np.float32 and distance.shape == occupied.shape
    np.testing.assert_allclose(distance, exact * resolution, rtol=2.0 ** -22, atol=0)
    assert occupied[rows, cols].all()
    grid_r, grid_c = np.indices(occupied.shape)
    np.testing.assert_allclose(np.hypot(rows - grid_r, cols - grid_c), exact, rtol=1e-12)


@pytest.fixture
def tiny_strips(monkeypatch):
    """Use strips of 3 rows with a halo of 1: small grids take every path of the transform."""
    monkeypatch.setattr(distance_module, 'STRIP_ROWS', 3)
    monkeypatch.setattr(distance_module, 'HALO_ROWS', 1)


def test_matches_brute_force_with_the_default_strips():
    for occupied in random_grids(0, 200):
        check(occupied, nearest_occupied(occupied, 1.0))


def test_matches_brute_force_when_the_strips_fail_their_check(tiny_strips):
    """Strips, failed checks, deeper windows and the whole-grid fallback all stay exact."""
    for occupied in random_grids(1, 400):
        check(occupied, nearest_occupied(occupied, 0.05), 0.05)


class Windows:
    """Records the windows the transform asks scipy for."""

    def __init__(self, monkeypatch):
        self.spans = []
        original = distance_module._Output.window

        def window(output, lo, hi):
            self.spans.append((lo, hi))
            return original(output, lo, hi)
        monkeypatch.setattr(distance_module._Output, 'window', window)


def test_a_failed_run_is_transformed_again_in_a_deeper_window(tiny_strips, monkeypatch):
    occupied = np.zeros((60, 3), dtype=bool)
    occupied[[0, -1], :] = True
    occupied[:, 0] = True
    occupied[20:24, 0] = False                 # a pocket: up to 3 rows from a wall
    windows = Windows(monkeypatch)
    check(occupied, nearest_occupied(occupied, 1.0))
    first = [(max(0, a - 1), min(60, a + 4)) for a in range(0, 60, 3)]
    assert sorted(windows.spans[:len(first)]) == first
    redone = windows.spans[len(first):]
    assert redone and all(5 < hi - lo < 60 for lo, hi in redone)
    assert all(lo < 21 < hi for lo, hi in redone)


def test_a_grid_that_fails_everywhere_is_transformed_whole(tiny_strips, monkeypatch):
    occupied = np.zeros((12, 40), dtype=bool)
    occupied[0, 0] = True
    windows = Windows(monkeypatch)
    check(occupied, nearest_occupied(occupied, 1.0))
    assert windows.spans[-1] == (0, 12)


def test_threads_and_one_thread_give_the_same_arrays(monkeypatch):
    occupied = np.random.default_rng(3).random((1300, 70)) < 0.01
    occupied[0] = True
    together = nearest_occupied(occupied, 0.05, np.int16)
    monkeypatch.setattr(distance_module, 'WORKERS', 1)
    alone = nearest_occupied(occupied, 0.05, np.int16)
    for a, b in zip(together, alone):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    assert together[1].dtype == np.int16


def test_cancelled_and_bad_grids():
    occupied = np.eye(5, dtype=bool)
    with pytest.raises(Cancelled):
        nearest_occupied(occupied, 1.0, cancelled=lambda: True)
    with pytest.raises(ValueError, match='occupied cell'):
        nearest_occupied(np.zeros((3, 3), dtype=bool), 1.0)
    with pytest.raises(ValueError, match='2-D'):
        nearest_occupied(np.ones((2, 2, 2), dtype=bool), 1.0)


# --- PreparedMap ---------------------------------------------------------------------------

def random_map(seed, shape=(45, 70), resolution=0.05):
    rng = np.random.default_rng(seed)
    return OccupancyMap(rng.random(shape) < 0.03, resolution, (1.0, -2.0, 0.3))


def test_outside_the_map_is_occupied():
    """On an empty map the nearest occupied cells are the frame's, one cell outside."""
    prepared = PreparedMap(OccupancyMap(np.zeros((5, 8), dtype=bool), 0.1))
    framed = prepared.occupied
    assert framed.shape == (7, 10) and framed.sum() == 2 * 7 + 2 * 10 - 4
    rows, cols = np.indices(framed.shape)
    cells = np.minimum.reduce([rows, 6 - rows, cols, 9 - cols])
    np.testing.assert_allclose(prepared.distance, 0.1 * cells, rtol=2.0 ** -22)
    ring = prepared.nearest_row, prepared.nearest_col
    assert ((ring[0] == 0) | (ring[0] == 6) | (ring[1] == 0) | (ring[1] == 9)).all()
    assert prepared.distance.dtype == np.float32 and prepared.nearest_row.dtype == np.int16


@pytest.mark.parametrize('seed', range(3))
def test_a_prepared_map_is_exact(seed):
    """Distances and nearest cells are exact on the framed grid, the map in its middle."""
    grid = random_map(seed)
    prepared = PreparedMap(grid)
    np.testing.assert_array_equal(prepared.occupied[1:-1, 1:-1], grid.occupied)
    check(prepared.occupied, (prepared.distance, prepared.nearest_row, prepared.nearest_col),
          0.05)


def test_the_boundary_is_the_occupied_cells_with_a_free_neighbour():
    prepared = PreparedMap(random_map(5))
    framed = np.pad(prepared.occupied, 1, constant_values=True)
    free_near = np.zeros_like(prepared.occupied)
    rows, cols = prepared.occupied.shape
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            free_near |= ~framed[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols]
    np.testing.assert_array_equal(prepared.boundary, prepared.occupied & free_near)


@pytest.mark.parametrize('resolution', [0.05, 0.03, 0.1, 0.37])
def test_the_rounding_bound_holds_for_the_lower_bounds(resolution):
    """|distance - exact| <= rounding everywhere: the lower bounds of gridfield stay bounds."""
    grid = OccupancyMap(np.random.default_rng(7).random((160, 230)) < 0.002, resolution)
    prepared = PreparedMap(grid)
    exact = brute(prepared.occupied) * resolution
    error = np.abs(prepared.distance.astype(np.float64) - exact)
    assert error.max() <= prepared.rounding
    assert prepared.rounding < 1e-5 * exact.max() + 1e-11


# --- PreparedMap.prepare -------------------------------------------------------------------

def same_arrays(a, b):
    return all(np.array_equal(getattr(a, name), getattr(b, name))
               for name in ('occupied', 'boundary', 'distance', 'nearest_row', 'nearest_col'))


def test_prepare_without_or_with_a_generous_deadline_is_the_constructor():
    grid = random_map(1)
    plain = PreparedMap(grid)
    assert same_arrays(PreparedMap.prepare(grid), plain)
    prepared = PreparedMap.prepare(grid, deadline=grid_module.time.perf_counter() + 3600.0)
    assert isinstance(prepared, PreparedMap) and prepared.grid is grid
    assert same_arrays(prepared, plain) and prepared.rounding == plain.rounding


def test_a_deadline_already_past_raises_at_once_without_work(monkeypatch):
    monkeypatch.setattr(PreparedMap, '_build', lambda *args: pytest.fail('work was started'))
    grid = random_map(2)
    with pytest.raises(PreparationTimeout) as error:
        PreparedMap.prepare(grid, deadline=0.0)
    assert error.value.shape == (45, 70) and error.value.overrun > 0.0
    assert '70 x 45 cells' in str(error.value) and isinstance(error.value, TimeoutError)


def test_a_deadline_during_the_work_returns_and_stops_the_worker(monkeypatch):
    """The caller gets the timeout while the transform still runs; the worker is told."""
    started, asked = threading.Event(), threading.Event()

    def slow(framed, resolution, index_dtype, cancelled):
        started.set()
        while not cancelled():                      # a transform that never finishes
            threading.Event().wait(0.001)
        asked.set()
        raise Cancelled()
    monkeypatch.setattr(grid_module, 'nearest_occupied', slow)
    with pytest.raises(PreparationTimeout):
        PreparedMap.prepare(random_map(3), deadline=grid_module.time.perf_counter() + 0.05)
    assert started.is_set()
    assert asked.wait(10.0)                         # the abandoned worker stopped


def test_an_error_of_the_worker_reaches_the_caller(monkeypatch):
    def broken(*args):
        raise MemoryError('no room')
    monkeypatch.setattr(grid_module, 'nearest_occupied', broken)
    with pytest.raises(MemoryError, match='no room'):
        PreparedMap.prepare(random_map(4), deadline=grid_module.time.perf_counter() + 60.0)
