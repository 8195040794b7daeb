"""The walk down a :class:`Flood`'s own waves is :func:`cell_path`'s over a copy of them."""

from apf_dwa_planner.core.waves import cell_path
from apf_dwa_planner.core.waves import Flood
from hypothesis import given
from hypothesis import settings
from hypothesis import strategies as st
import numpy as np


@st.composite
def floods(draw):
    rows = draw(st.integers(1, 12))
    cols = draw(st.integers(1, 12))
    free = np.array(draw(st.lists(st.booleans(), min_size=rows * cols,
                                  max_size=rows * cols)), dtype=bool).reshape(rows, cols)
    cells = st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1))
    sources = draw(st.lists(cells, min_size=1, max_size=3))
    return free, sources, draw(st.booleans())


@settings(max_examples=150, deadline=None)
@given(case=floods())
def test_a_flood_walks_down_its_waves_as_cell_path_does(case):
    free, sources, octagonal = case
    flood = Flood(free, sources, octagonal)
    flood.grow()
    waves = flood.waves
    plain = np.array(waves)                    # a contiguous copy, not the flood's frame
    for target in np.ndindex(*waves.shape):    # cells not reached give themselves alone
        path = flood.path(target)
        assert path == cell_path(plain, target) == cell_path(waves, target)
        assert path[-1] == target


def test_the_walk_takes_the_first_neighbour_one_wave_lower():
    # Every cell of the top row is one wave from a source below it: from (0, 1) the walk
    # can step to (1, 0), (1, 1) or (1, 2) and takes (1, 0), the first in the king's order.
    free = np.ones((2, 3), dtype=bool)
    flood = Flood(free, [(1, 0), (1, 1), (1, 2)])
    flood.grow()
    assert flood.path((0, 1)) == [(1, 0), (0, 1)]
    assert cell_path(np.array(flood.waves), (0, 1)) == [(1, 0), (0, 1)]
