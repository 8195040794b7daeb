"""Tests of the exact Euclidean distance transform (apf_dwa_planner.core.edt) by brute force."""

import apf_dwa_planner.core.edt as edt_module
from apf_dwa_planner.core.edt import edt
from apf_dwa_planner.core.edt import edt_indices
import numpy as np
import pytest


def brute_edt(occupied):
    """Distance to the nearest occupied centre, trying all of them; shape (r, c)."""
    rows, cols = np.nonzero(occupied)
    if rows.size == 0:
        return np.full(occupied.shape, np.inf)
    grid_r, grid_c = np.indices(occupied.shape)
    d2 = (grid_r[..., None] - rows) ** 2 + (grid_c[..., None] - cols) ** 2
    return np.sqrt(d2.min(axis=-1))


def random_grids(seed, count, max_side=16):
    """Random small grids of random shapes and densities."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        shape = tuple(rng.integers(1, max_side + 1, 2))
        density = rng.choice([0.002, 0.02, 0.1, 0.3, 0.7, 0.97])
        yield rng.random(shape) < density


def check_indices(occupied, distance, indices):
    """Check that the indices name occupied cells at the returned distance."""
    assert indices.shape == (2,) + occupied.shape
    assert occupied[indices[0], indices[1]].all()
    grid_r, grid_c = np.indices(occupied.shape)
    np.testing.assert_allclose(np.hypot(indices[0] - grid_r, indices[1] - grid_c), distance,
                               rtol=0, atol=1e-9)


def test_matches_brute_force_on_many_small_grids():
    """Exact distances and nearest cells on 800 random grids of all shapes and densities."""
    for occupied in random_grids(0, 800):
        distance, indices = edt_indices(occupied)
        np.testing.assert_allclose(distance, brute_edt(occupied), rtol=0, atol=1e-9)
        if occupied.any():
            check_indices(occupied, distance, indices)
        np.testing.assert_array_equal(edt(occupied), distance)


@pytest.mark.parametrize('linear_pops', [0, 1])
def test_binary_search_path_is_exact(monkeypatch, linear_pops):
    """The envelope's binary search (forced early) gives the same exact result."""
    monkeypatch.setattr(edt_module, '_LINEAR_POPS', linear_pops)
    for occupied in random_grids(1, 300, max_side=24):
        np.testing.assert_allclose(edt(occupied), brute_edt(occupied), rtol=0, atol=1e-9)


def test_deep_pops():
    """A long concave envelope hidden almost at once by one close obstacle."""
    occupied = np.zeros((60, 200), dtype=bool)
    occupied[0, :] = True
    occupied[59, 199] = True
    occupied[45, 150] = True
    np.testing.assert_allclose(edt(occupied), brute_edt(occupied), rtol=0, atol=1e-9)
    np.testing.assert_allclose(edt(occupied.T), brute_edt(occupied.T), rtol=0, atol=1e-9)


@pytest.mark.parametrize('shape', [(1, 9), (9, 1), (1, 1), (2, 7), (7, 2)])
def test_thin_grids(shape):
    """One-cell-wide grids, both ways."""
    rng = np.random.default_rng(len(shape) * shape[0] + shape[1])
    for _ in range(20):
        occupied = rng.random(shape) < 0.3
        distance, indices = edt_indices(occupied)
        np.testing.assert_allclose(distance, brute_edt(occupied), rtol=0, atol=1e-9)
        if occupied.any():
            check_indices(occupied, distance, indices)


def test_no_and_all_occupied():
    """Without an occupied cell everything is inf (indices -1); all occupied is all 0."""
    distance, indices = edt_indices(np.zeros((4, 6), dtype=bool))
    assert np.isinf(distance).all() and (indices == -1).all()
    distance, indices = edt_indices(np.ones((5, 3), dtype=bool))
    assert (distance == 0).all()
    np.testing.assert_array_equal(indices[0], np.indices((5, 3))[0])


def test_non_boolean_input_and_bad_shape():
    """Non-zero values count as occupied; anything but 2-D is refused."""
    values = np.array([[0, 5, 0], [0, 0, -1]])
    np.testing.assert_allclose(edt(values), brute_edt(values != 0))
    assert edt(np.zeros((0, 5), dtype=bool)).shape == (0, 5)
    with pytest.raises(ValueError):
        edt(np.zeros((2, 2, 2), dtype=bool))


@pytest.mark.parametrize('shape', [(37, 61), (61, 37)])
def test_narrow_types_give_the_same_transform(shape):
    """float32 distances and int16 indices (a map's preparation) round the exact values once."""
    rng = np.random.default_rng(5)
    occupied = rng.random(shape) < 0.05
    exact, indices = edt_indices(occupied)
    narrow, narrow_indices = edt_indices(occupied, np.float32, np.int16)
    assert narrow.dtype == np.float32 and narrow_indices.dtype == np.int16
    assert np.array_equal(narrow, exact.astype(np.float32))
    check_indices(occupied, exact, narrow_indices.astype(np.int64))
    assert np.array_equal(brute_edt(occupied), exact)
