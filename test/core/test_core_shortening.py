"""
Tests of the path shortening of Section IV (apf_dwa_planner.core.shortening).

Hand-worked examples fix which points each mode keeps; on random paths the passes are
compared with literal re-implementations of Fig. 6 written here (over an independent
rectangle distance), and 'optimal' with a brute force over all subsequences.
"""

import itertools
import math

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.config import SHORTENING_MODES
from apf_dwa_planner.core.shortening import INDEX_MODES
from apf_dwa_planner.core.shortening import shortcut_indices
from apf_dwa_planner.core.shortening import shorten_path
from hypothesis import given
from hypothesis import settings
from hypothesis import strategies as st
import numpy as np
import pytest

MARGIN = 0.2


def rect_distance(p, a, b, w):
    """
    Independent distance from ``p`` to the rectangle of half-width ``w`` around ``a``-``b``.

    Written in the segment's frame: u along the segment, v across it; the rectangle is
    [0, L] x [-w, w] (a zero-length segment takes u = +x).
    """
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    ux, uy = ((b[0] - a[0]) / length, (b[1] - a[1]) / length) if length else (1.0, 0.0)
    s = (p[0] - a[0]) * ux + (p[1] - a[1]) * uy
    t = -(p[0] - a[0]) * uy + (p[1] - a[1]) * ux
    ds = max(-s, 0.0, s - length)
    dt = max(abs(t) - w, 0.0)
    return math.hypot(ds, dt)


def accepted(path, i, j, obstacles, w=MARGIN):
    """Whether the shortcut path[i] -> path[j] keeps d >= r for every obstacle."""
    return all(rect_distance((x, y), path[i], path[j], w) >= r for x, y, r in obstacles)


def paper_reference(path, obstacles):
    """Fig. 6 literally: from T_i try T_{i+2}, T_{i+3}, ... until one is rejected."""
    n = len(path)
    kept = [0]
    i = 0
    while i < n - 1:
        k = i + 2
        while k <= n - 1 and accepted(path, i, k, obstacles):
            k += 1
        i = k - 1
        kept.append(i)
    return kept


def farthest_reference(path, obstacles):
    """From each anchor, the farthest accepted point (the next point when none is)."""
    n = len(path)
    kept = [0]
    i = 0
    while i < n - 1:
        nxt = i + 1
        for k in range(n - 1, i + 1, -1):
            if accepted(path, i, k, obstacles):
                nxt = k
                break
        i = nxt
        kept.append(i)
    return kept


def brute_force_optimal_length(path, obstacles):
    """Shortest subsequence from first to last point whose links are accepted or adjacent."""
    n = len(path)
    best = math.inf
    for inner in range(n - 1):
        for middle in itertools.combinations(range(1, n - 1), inner):
            idx = (0,) + middle + (n - 1,)
            if all(b == a + 1 or accepted(path, a, b, obstacles) for a, b in zip(idx, idx[1:])):
                best = min(best, sum(math.dist(path[a], path[b]) for a, b in zip(idx, idx[1:])))
    return best


def length(path):
    """Polyline length in m."""
    return float(np.sum(np.hypot(*np.diff(np.asarray(path), axis=0).T)))


# --- hand-worked examples ------------------------------------------------------------------

# A zig-zag over one obstacle at (2, 0), r = 0.5 (margin 0.2):
#   T0 (0, 0) -> T2 (2, 1): the centre is 2/sqrt(5) = 0.894 from the line, d = 0.694 >= 0.5.
#   T0 -> T3 (3, 1): the centre is 2/sqrt(10) = 0.632 from the line, d = 0.432 < 0.5: rejected.
#   T2 -> T4 (4, 0): d = 0.894 - 0.2 = 0.694: accepted, and T4 is the last point.
ZIGZAG = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 1.0], [3.0, 1.0], [4.0, 0.0]])
ZIGZAG_OBSTACLES = np.array([[2.0, 0.0, 0.5]])

# A detour where the first shortcut is rejected but a later one is not (obstacle at
# (1, 0.6), r = 0.3):
#   T0 (0, 0) -> T2 (2, 1.2) runs through the centre: rejected, so the paper keeps T1.
#   T0 -> T3 (3, 0): the centre is 0.6 above, d = 0.4 >= 0.3: accepted ('farthest' jumps).
#   T1 (1, -0.5) -> T3: the centre is above and 1.1 away from the line: accepted.
DETOUR = np.array([[0.0, 0.0], [1.0, -0.5], [2.0, 1.2], [3.0, 0.0]])
DETOUR_OBSTACLES = np.array([[1.0, 0.6, 0.3]])


@pytest.mark.parametrize('path, obstacles, mode, expected', [
    (ZIGZAG, ZIGZAG_OBSTACLES, 'paper', [0, 2, 4]),
    (ZIGZAG, ZIGZAG_OBSTACLES, 'farthest', [0, 2, 4]),
    (ZIGZAG, ZIGZAG_OBSTACLES, 'optimal', [0, 2, 4]),
    (ZIGZAG, np.zeros((0, 3)), 'paper', [0, 4]),
    (DETOUR, DETOUR_OBSTACLES, 'paper', [0, 1, 3]),
    (DETOUR, DETOUR_OBSTACLES, 'farthest', [0, 3]),
    (DETOUR, DETOUR_OBSTACLES, 'optimal', [0, 3]),
])
def test_hand_worked_examples(path, obstacles, mode, expected):
    """The kept points of each mode on the hand-worked paths."""
    assert shortcut_indices(path, obstacles, MARGIN, mode) == expected
    np.testing.assert_array_equal(shorten_path(path, obstacles, MARGIN, mode), path[expected])


def test_paper_stops_at_first_rejection_in_a_long_path():
    """
    A path lifted over an obstacle: the paper's anchors equal the literal Fig. 6 loop.

    Points along y = 0 from x = 0 to 10 in steps of 0.5, lifted to y = 1.5 between x = 4
    and 6 (indices 8..12) over an obstacle at (5, 0), r = 1, so some shortcuts are
    rejected and the pass must keep more than the two endpoints.
    """
    xs = np.arange(0.0, 10.01, 0.5)
    ys = np.where((xs >= 4.0) & (xs <= 6.0), 1.5, 0.0)
    path = np.stack([xs, ys], axis=1)
    obstacles = np.array([[5.0, 0.0, 1.0]])
    kept = shortcut_indices(path, obstacles, MARGIN, 'paper')
    assert kept == paper_reference(path, obstacles)
    assert kept[0] == 0 and kept[-1] == len(path) - 1
    assert 2 < len(kept) < len(path)


# --- modes on random paths -----------------------------------------------------------------

def random_case(rng, n_points, n_obstacles):
    """Draw a random walk of n_points and circles near it (the walk may cross them)."""
    path = np.cumsum(rng.normal(0.0, 0.6, (n_points, 2)), axis=0)
    picks = rng.integers(0, n_points, n_obstacles)
    centres = path[picks] + rng.normal(0.0, 0.8, (n_obstacles, 2))
    radii = rng.uniform(0.1, 0.6, n_obstacles)
    return path, np.column_stack([centres, radii])


@pytest.mark.parametrize('seed', range(40))
def test_modes_against_references_and_lengths(seed):
    """Check paper and farthest against the literal references; optimal <= both <= raw."""
    rng = np.random.default_rng(seed)
    path, obstacles = random_case(rng, int(rng.integers(3, 40)), int(rng.integers(0, 8)))
    kept = {mode: shortcut_indices(path, obstacles, MARGIN, mode) for mode in INDEX_MODES}
    assert kept['paper'] == paper_reference(path, obstacles)
    assert kept['farthest'] == farthest_reference(path, obstacles)
    lengths = {mode: length(path[idx]) for mode, idx in kept.items()}
    raw = length(path)
    for mode, idx in kept.items():
        assert idx[0] == 0 and idx[-1] == len(path) - 1, mode
        assert all(b > a for a, b in zip(idx, idx[1:])), mode
        assert all(b == a + 1 or accepted(path, a, b, obstacles) for a, b in zip(idx, idx[1:]))
        assert lengths[mode] <= raw + 1e-9, mode
    assert lengths['optimal'] <= lengths['paper'] + 1e-9
    assert lengths['optimal'] <= lengths['farthest'] + 1e-9


@pytest.mark.parametrize('seed', range(25))
def test_optimal_is_the_shortest_subsequence(seed):
    """'optimal' matches a brute force over every subsequence of a short path."""
    rng = np.random.default_rng(1000 + seed)
    path, obstacles = random_case(rng, int(rng.integers(3, 11)), int(rng.integers(1, 6)))
    idx = shortcut_indices(path, obstacles, MARGIN, 'optimal')
    assert length(path[idx]) == pytest.approx(brute_force_optimal_length(path, obstacles),
                                              rel=1e-12, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(points=st.lists(st.tuples(st.floats(0.0, 10.0), st.floats(0.0, 10.0)),
                       min_size=1, max_size=25),
       circles=st.lists(st.tuples(st.floats(0.0, 10.0), st.floats(0.0, 10.0),
                                  st.floats(0.05, 1.5)), max_size=6),
       mode=st.sampled_from(INDEX_MODES))
def test_shortening_properties(points, circles, mode):
    """Any path: endpoints kept, a subsequence, never longer, only accepted shortcuts."""
    path = np.array(points, dtype=float)
    obstacles = np.array(circles, dtype=float).reshape(-1, 3)
    idx = shortcut_indices(path, obstacles, MARGIN, mode)
    assert idx[0] == 0 and idx[-1] == len(path) - 1
    assert all(b > a for a, b in zip(idx, idx[1:]))
    short = shorten_path(path, obstacles, MARGIN, mode)
    np.testing.assert_array_equal(short, path[idx])
    assert length(short) <= length(path) + 1e-9
    for a, b in zip(idx, idx[1:]):
        if b > a + 1:
            d = min((rect_distance((x, y), path[a], path[b], MARGIN) - r
                     for x, y, r in obstacles), default=math.inf)
            assert d >= -1e-9


# --- small inputs and validation -----------------------------------------------------------

@pytest.mark.parametrize('mode', INDEX_MODES)
def test_short_paths(mode):
    """One point stays one point, two points stay two, an empty path stays empty."""
    obstacles = np.array([[0.5, 0.0, 0.1]])
    assert shortcut_indices(np.array([[1.0, 2.0]]), obstacles, MARGIN, mode) == [0]
    assert shortcut_indices(np.array([[0.0, 0.0], [1.0, 0.0]]), obstacles, MARGIN,
                            mode) == [0, 1]
    assert shortcut_indices(np.zeros((0, 2)), obstacles, MARGIN, mode) == []
    # Three collinear points with nothing in the way: the middle one goes.
    assert shortcut_indices(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]), np.zeros((0, 3)),
                            MARGIN, mode) == [0, 2]


@pytest.mark.parametrize('mode', ['', 'Paper', 'greedy', None, 3])
def test_invalid_mode(mode):
    """An unknown mode raises ValueError naming 'shortening' and the value."""
    with pytest.raises(ValueError) as info:
        shortcut_indices(ZIGZAG, ZIGZAG_OBSTACLES, MARGIN, mode)
    assert 'shortening' in str(info.value) and repr(mode) in str(info.value)
    with pytest.raises(ValueError):
        shorten_path(ZIGZAG, ZIGZAG_OBSTACLES, MARGIN, mode)


def test_modes_constant():
    """The four documented modes, the paper's first; taut's vertices are no raw points."""
    assert SHORTENING_MODES == ('paper', 'farthest', 'optimal', 'taut')
    assert INDEX_MODES == ('paper', 'farthest', 'optimal')
    with pytest.raises(ValueError):
        shortcut_indices(ZIGZAG, ZIGZAG_OBSTACLES, MARGIN, 'taut')


@pytest.mark.parametrize('mode', SHORTENING_MODES)
def test_clear_straight_path_shortens_to_its_end_points(mode):
    """Collinear raw points with nothing in the way leave just start and goal, in every mode."""
    path = np.stack([np.linspace(0.0, 7.3, 74), np.linspace(0.0, 2.1, 74)], axis=1)
    obstacles = np.array([[3.0, 5.0, 0.5]])
    np.testing.assert_array_equal(shorten_path(path, obstacles, 0.2, mode), path[[0, 73]])


def test_optimal_prefers_the_direct_shortcut_on_a_tie():
    """A detour through a collinear point is as long as the shortcut: no extra vertex."""
    path = np.array([[0.0, 0.0], [0.1, 0.0], [0.3, 0.0], [0.6, 0.0], [1.0, 0.0]])
    assert shortcut_indices(path, np.zeros((0, 3)), 0.2, 'optimal') == [0, 4]


# --- taut ----------------------------------------------------------------------------------

def around_a_disc(n, r, margin, clearance):
    """Return a raw path from (-3, 0) over a disc at the origin to (3, 0), hugging it."""
    angles = np.linspace(math.pi, 0.0, n)
    arc = np.stack([np.cos(angles), np.sin(angles)], axis=1) * (r + margin + clearance)
    return np.vstack([[[-3.0, 0.0]], arc, [[3.0, 0.0]]])


def tangent_arc_length(distance, radius):
    """Shortest way from (-distance, 0) to (distance, 0) round a disc of ``radius``."""
    tangent = math.sqrt(distance ** 2 - radius ** 2)
    wrapped = math.pi - 2.0 * math.acos(radius / distance)
    return 2.0 * tangent + radius * wrapped


@pytest.mark.parametrize('clearance', [0.05, 0.3, 1.0])
def test_taut_wraps_a_disc_like_a_string(clearance):
    """
    Round one disc the taut path is within 0.1 % of the tangent-arc-tangent optimum.

    It cannot be shorter than the exact optimum with the margin, and each of its segments
    and vertices keeps the margin (with the independent rectangle distance).
    """
    r = 0.5
    obstacles = np.array([[0.0, 0.0, r]])
    path = around_a_disc(40, r, MARGIN, clearance)
    taut = shorten_path(path, obstacles, MARGIN, 'taut')
    best = tangent_arc_length(3.0, r + MARGIN)
    assert best - 1e-9 <= length(taut) <= 1.001 * best
    optimal = path[shortcut_indices(path, obstacles, MARGIN, 'optimal')]
    assert length(taut) <= length(optimal) + 1e-12
    np.testing.assert_array_equal(taut[[0, -1]], path[[0, -1]])
    for a, b in zip(taut[:-1], taut[1:]):
        assert rect_distance((0.0, 0.0), a, b, MARGIN) >= r
    assert np.all(np.hypot(*taut.T) >= r + MARGIN)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10 ** 6))
def test_taut_properties(seed):
    """Random clear paths: taut keeps the ends, is no longer than its seed, and stays clear."""
    rng = np.random.default_rng(seed)
    path, obstacles = random_case(rng, int(rng.integers(3, 30)), int(rng.integers(0, 8)))
    # Keep only obstacles the path clears, so that its own steps are accepted.
    keep = [k for k, (x, y, r) in enumerate(obstacles)
            if all(rect_distance((x, y), a, b, MARGIN) >= r for a, b in zip(path, path[1:]))
            and np.min(np.hypot(path[:, 0] - x, path[:, 1] - y)) >= r + MARGIN]
    obstacles = obstacles[keep]
    taut = shorten_path(path, obstacles, MARGIN, 'taut')
    seed = shorten_path(path, obstacles, MARGIN, 'farthest')
    np.testing.assert_array_equal(taut[[0, -1]], path[[0, -1]])
    assert length(taut) <= length(seed) + 1e-9
    for a, b in zip(taut[:-1], taut[1:]):
        for x, y, r in obstacles:
            assert rect_distance((x, y), a, b, MARGIN) >= r - 1e-12
    for x, y, r in obstacles:
        assert np.all(np.hypot(taut[:, 0] - x, taut[:, 1] - y) >= r + MARGIN - 1e-12)


@pytest.mark.parametrize('obstacles, start, goal', [
    ([(0.0, 0.0, 0.5), (0.6, 0.3, 0.5)], (-3.0, 0.2), (3.5, 0.2)),       # two overlapping
    ([(0.0, 0.0, 0.5), (1.25, 0.0, 0.5), (2.5, 0.0, 0.5)], (-2.5, 0.0), (5.0, 0.0)),
    ([(0.0, 0.0, 0.8), (2.5, 1.2, 0.4), (4.5, -0.5, 0.6)], (-3.0, 0.0), (7.0, 0.5)),
])
def test_taut_is_the_exact_optimum_in_its_way_round(obstacles, start, goal):
    """
    A path hugging discs pulled taut comes within 0.1 % of the exact shortest path.

    The raw path is the exact optimum of the reference solver (tangents and arcs), offset a
    little outwards and sampled in steps of 0.1 m: its way round is the optimum's, so the
    taut path must come back to the optimum's length (less is impossible).
    """
    from apf_dwa_planner.tools.reference import shortest_path
    obstacles = np.array(obstacles)
    best = shortest_path(start, goal, obstacles, clearance=MARGIN)
    loose = shortest_path(start, goal, obstacles, clearance=MARGIN + 0.08)
    points = np.asarray(loose.path)
    pieces = [np.linspace(a, b, max(2, int(math.ceil(math.dist(a, b) / 0.1)) + 1))[:-1]
              for a, b in zip(points[:-1], points[1:])]
    path = np.vstack(pieces + [points[-1:]])
    taut = shorten_path(path, obstacles, MARGIN, 'taut')
    assert best.length - 1e-9 <= length(taut) <= 1.001 * best.length
    for a, b in zip(taut[:-1], taut[1:]):
        for x, y, r in obstacles:
            assert rect_distance((x, y), a, b, MARGIN) >= r - 1e-12


def test_taut_survives_a_subnormal_goal():
    """A goal at y = 5e-324 (found by hypothesis): the taut pull's angles do not raise."""
    result = plan((0.0, 1.0), (3.0, 5e-324), np.array([[1.0, 0.0, 1.0]]),
                  PlannerConfig(world_bounds=(0.0, 0.0, 10.0, 10.0), shortening='taut'))
    assert result.success
    assert tuple(result.optimized_path[-1]) == (3.0, 5e-324)
