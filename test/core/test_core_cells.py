"""The waves of :class:`Flood` and the walk of :func:`cell_path` against plain references."""

from typing import Dict, List, Optional, Set, Tuple

from apf_dwa_planner.core.waves import cell_path
from apf_dwa_planner.core.waves import Flood
from hypothesis import given
from hypothesis import HealthCheck
from hypothesis import settings
from hypothesis import strategies as st
import numpy as np

Cell = Tuple[int, int]
KING = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]
ROOK = [(-1, 0), (0, -1), (0, 1), (1, 0)]


class ReferenceFlood:
    """Breadth-first waves one cell at a time, in plain Python (what :class:`Flood` does)."""

    def __init__(self, free: np.ndarray, sources: List[Cell], octagonal: bool) -> None:
        self.free, self.octagonal = free, octagonal
        self.dist: Dict[Cell, int] = dict.fromkeys(sources, 0)
        self.frontier: Set[Cell] = set(sources)
        self.wave = 0

    def grow(self, targets: Optional[List[Cell]], until: Optional[int]) -> None:
        rows, cols = self.free.shape
        while self.frontier:
            if targets and any(cell in self.dist for cell in targets):
                break
            if until is not None and self.wave >= until:
                break
            self.wave += 1
            moves = ROOK if self.octagonal and self.wave % 2 == 0 else KING
            ahead = set()
            for row, col in self.frontier:
                for dr, dc in moves:
                    r, c = row + dr, col + dc
                    if (0 <= r < rows and 0 <= c < cols and self.free[r, c]
                            and (r, c) not in self.dist):
                        ahead.add((r, c))
            for cell in ahead:
                self.dist[cell] = self.wave
            self.frontier = ahead

    def waves(self) -> np.ndarray:
        out = np.full(self.free.shape, -1, dtype=np.int32)
        for cell, wave in self.dist.items():
            out[cell] = wave
        return out


@st.composite
def grids(draw):
    """Draw a random grid, its sources, and the calls of grow (targets, until) to make."""
    rows, cols = draw(st.integers(1, 24)), draw(st.integers(1, 24))
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    free = rng.random((rows, cols)) < draw(st.floats(0.3, 1.0))
    cell = st.tuples(st.integers(0, rows - 1), st.integers(0, cols - 1))
    sources = draw(st.lists(cell, min_size=1, max_size=4))
    calls = draw(st.lists(st.tuples(
        st.one_of(st.none(), st.lists(cell, min_size=1, max_size=8)),
        st.one_of(st.none(), st.integers(0, 40))), min_size=1, max_size=4))
    return free, sources, calls


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(case=grids(), octagonal=st.booleans())
def test_a_flood_grows_the_waves_of_a_plain_breadth_first_search(case, octagonal):
    free, sources, calls = case
    flood = Flood(free, sources, octagonal)
    reference = ReferenceFlood(free, sources, octagonal)
    for targets, until in calls:
        flood.grow(targets, until)
        reference.grow(targets, until)
        assert flood.wave == reference.wave
        assert np.array_equal(flood.waves, reference.waves())
        assert flood.exhausted == (not reference.frontier)


def test_a_flood_calls_its_deadline_every_sixteen_waves():
    free = np.ones((3, 60), dtype=bool)
    calls = []
    flood = Flood(free, [(1, 0)], octagonal=True)
    flood.grow([(1, 59)], deadline=lambda: calls.append(flood.wave))
    assert flood.waves[1, 59] == 59
    assert calls == [16, 32, 48]


@settings(max_examples=100, deadline=None)
@given(case=grids(), octagonal=st.booleans())
def test_the_cell_path_steps_down_to_the_first_neighbour_one_wave_lower(case, octagonal):
    free, sources, _ = case
    flood = Flood(free, sources, octagonal)
    flood.grow()
    waves = flood.waves
    rows, cols = waves.shape
    for target in zip(*np.nonzero(waves >= 0)):
        target = (int(target[0]), int(target[1]))
        path = cell_path(waves, target)
        assert path[-1] == target and waves[path[0]] == 0
        for (row, col), (r, c) in zip(path[::-1], path[-2::-1]):
            lower = [(row + dr, col + dc) for dr, dc in KING
                     if 0 <= row + dr < rows and 0 <= col + dc < cols
                     and waves[row + dr, col + dc] == waves[row, col] - 1]
            assert (r, c) == lower[0]
