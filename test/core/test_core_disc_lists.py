"""A :class:`DiscIndex`'s table of buckets finds what bisecting its keys finds; disc lists."""

from apf_dwa_planner.core.discindex import disc_arrays
from apf_dwa_planner.core.discindex import DiscIndex
from apf_dwa_planner.core.discindex import DiscList
from hypothesis import given
from hypothesis import settings
from hypothesis import strategies as st
import numpy as np

coordinates = st.floats(-20.0, 20.0, allow_nan=False)


@settings(max_examples=100, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(200, 400),
       corners=st.lists(st.tuples(coordinates, coordinates), min_size=1, max_size=6))
def test_the_bucket_table_finds_the_discs_that_bisecting_finds(seed, count, corners):
    """Every box's discs are the same indices in the same order either way."""
    rng = np.random.default_rng(seed)
    centres = rng.uniform(-15, 15, count) + 1j * rng.uniform(-15, 15, count)
    index = DiscIndex(centres, rng.uniform(0.2, 0.4, count))
    assert index.starts is not None            # 200 or more in a 30 m square: a small table
    points = [complex(x, y) for x, y in corners]
    found = index.near(points)
    index.starts = None                        # bisect the keys instead
    assert np.array_equal(index.near(points), found)


def test_discs_far_apart_are_bisected():
    """Circles kilometres apart would need a table of millions of buckets: none is kept."""
    centres = np.array([0.0, 5000.0 + 3000.0j] + [k * 0.1 for k in range(70)])
    index = DiscIndex(centres.astype(np.complex128), np.full(len(centres), 0.2))
    assert index.starts is None
    assert index.near([5000.0 + 3000.0j]).tolist() == [1]


def test_a_disc_list_holds_its_discs_as_arrays_too():
    """disc_arrays gives a DiscList's arrays, and reads any other list into the same."""
    pairs = [(1.0 + 2.0j, 0.5), (-3.0 + 0.25j, 0.125)]
    centres, radii = disc_arrays(pairs)
    listed = DiscList(pairs, centres, radii)
    assert listed == pairs
    held = disc_arrays(listed)
    assert held[0] is centres and held[1] is radii
    assert centres.tolist() == [c for c, _ in pairs] and radii.tolist() == [r for _, r in pairs]
