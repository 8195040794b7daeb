"""
Tests of apf_dwa_planner.core.geometry: validation, lengths and the rectangle test.

The rectangle-circle test of Hu et al. 2019, Section IV (eqs. 7-14) is checked against an
independent implementation written here: the rectangle's four corners are built from the
segment and the half-width, a point inside the convex polygon has distance 0, and a point
outside has the smallest point-to-segment distance to its four edges.
"""

import math

from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.geometry import as_point
from apf_dwa_planner.core.geometry import in_bounds
from apf_dwa_planner.core.geometry import path_length
from apf_dwa_planner.core.geometry import segment_rectangle_distance
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.geometry import surface_distance
from hypothesis import example
from hypothesis import given
from hypothesis import settings
from hypothesis import strategies as st
import numpy as np
import pytest


# --- the independent reference -------------------------------------------------------------

def point_segment_distance(p, a, b):
    """Distance in m from point ``p`` to the closed segment ``a``-``b`` (all shape (2,))."""
    px, py = p
    ax, ay = a
    bx, by = b
    vx, vy = bx - ax, by - ay
    length_sq = vx * vx + vy * vy
    if length_sq == 0.0:
        return math.hypot(px - ax, py - ay)
    t = ((px - ax) * vx + (py - ay) * vy) / length_sq
    t = min(1.0, max(0.0, t))
    return math.hypot(px - (ax + t * vx), py - (ay + t * vy))


def rectangle_corners(a, b, half_width):
    """
    Corners (4, 2) of the rectangle of half-width ``half_width`` around ``a``-``b``.

    The corners go round the polygon. A zero-length segment takes the +x axis as its
    direction (the rectangle degenerates to a segment of length 2 * half_width along y).
    """
    ax, ay = a
    bx, by = b
    length = math.hypot(bx - ax, by - ay)
    ux, uy = ((bx - ax) / length, (by - ay) / length) if length > 0.0 else (1.0, 0.0)
    nx, ny = -uy * half_width, ux * half_width
    return [(ax + nx, ay + ny), (bx + nx, by + ny), (bx - nx, by - ny), (ax - nx, ay - ny)]


def inside_convex(p, corners):
    """Whether ``p`` lies inside or on the convex polygon ``corners`` (any orientation)."""
    signs = []
    for i in range(len(corners)):
        (x0, y0), (x1, y1) = corners[i], corners[(i + 1) % len(corners)]
        cross = (x1 - x0) * (p[1] - y0) - (y1 - y0) * (p[0] - x0)
        if (x1, y1) != (x0, y0):
            signs.append(cross)
    return all(s >= 0.0 for s in signs) or all(s <= 0.0 for s in signs)


def rectangle_distance(p, a, b, half_width):
    """Independent distance in m from ``p`` to the rectangle around ``a``-``b``."""
    corners = rectangle_corners(a, b, half_width)
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    # A (nearly) zero-area rectangle has no interior to test: its edges give the distance.
    if length * half_width > 1e-12 and inside_convex(p, corners):
        return 0.0
    return min(point_segment_distance(p, corners[i], corners[(i + 1) % 4]) for i in range(4))


def core_distance(p, a, b, half_width):
    """Return the core's distance for one centre and one segment, as a float."""
    d = segment_rectangle_distance(np.array(a, float), np.array(b, float),
                                   np.array([p], float), half_width)
    assert d.shape == (1, 1)
    return float(d[0, 0])


# --- the paper's four cases (Fig. 9, eqs. 11-14) -------------------------------------------

# Segment from (-1, 0) to (1, 0): O = (0, 0), theta_1 = 0, A = (|OT|, 0.2) = (1, 0.2).
PAPER_CASES = [
    # (a) X_obs - X_A > 0 and Y_obs - Y_A > 0: the corner A is closest, d = hypot(3, 4).
    ((4.0, 4.2), 5.0),
    # (b) X_obs - X_A < 0 and Y_obs - Y_A > 0: above the long side, d = Y_obs - Y_A.
    ((0.5, 3.2), 3.0),
    # (c) X_obs - X_A > 0 and Y_obs - Y_A < 0: beyond the short side, d = X_obs - X_A.
    ((3.0, 0.1), 2.0),
    # (d) both negative: inside the rectangle, d = 0.
    ((0.5, 0.1), 0.0),
    # The same four in the other quadrants: eq. (10) folds them into the first.
    ((-4.0, -4.2), 5.0),
    ((-0.5, 3.2), 3.0),
    ((3.0, -0.1), 2.0),
    ((-0.5, -0.1), 0.0),
    # On the rectangle's border d is 0 (the boundaries of the four cases).
    ((1.0, 0.2), 0.0),
    ((0.0, 0.2), 0.0),
    ((1.0, 0.0), 0.0),
]


@pytest.mark.parametrize('centre, expected', PAPER_CASES)
def test_paper_cases_axis_aligned(centre, expected):
    """The four relative positions of Fig. 9 give the hand-computed d of eqs. (11)-(14)."""
    assert core_distance(centre, (-1.0, 0.0), (1.0, 0.0), 0.2) == pytest.approx(
        expected, abs=1e-12)


@pytest.mark.parametrize('centre, expected', PAPER_CASES)
@pytest.mark.parametrize('angle_deg, shift', [(30.0, (2.0, 3.0)), (-100.0, (-5.0, 0.5)),
                                              (180.0, (0.0, 0.0))])
def test_paper_cases_rotated(centre, expected, angle_deg, shift):
    """Translation and rotation (eqs. 7-9) leave d unchanged, also for a reversed segment."""
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))

    def move(p):
        return (c * p[0] - s * p[1] + shift[0], s * p[0] + c * p[1] + shift[1])

    a, b, p = move((-1.0, 0.0)), move((1.0, 0.0)), move(centre)
    assert core_distance(p, a, b, 0.2) == pytest.approx(expected, abs=1e-9)
    assert core_distance(p, b, a, 0.2) == pytest.approx(expected, abs=1e-9)


# --- against the independent implementation -----------------------------------------------

def test_rectangle_distance_matches_independent_numpy_random():
    """2,000 seeded random segments, widths and centres agree with the polygon reference."""
    rng = np.random.default_rng(20190707)
    starts = rng.uniform(-5.0, 5.0, (2000, 2))
    ends = starts + rng.normal(0.0, 2.0, (2000, 2)) * rng.choice([0.01, 1.0], (2000, 1))
    widths = rng.uniform(0.0, 1.0, 2000)
    centres = rng.uniform(-8.0, 8.0, (2000, 2))
    for a, b, w, p in zip(starts, ends, widths, centres):
        assert core_distance(p, a, b, w) == pytest.approx(
            rectangle_distance(p, a, b, w), abs=1e-9)


def test_rectangle_distance_vectorised_shape_and_values():
    """S segments x N centres give an (S, N) array equal to the one-by-one values."""
    rng = np.random.default_rng(7)
    starts = rng.uniform(0.0, 10.0, (6, 2))
    ends = rng.uniform(0.0, 10.0, (6, 2))
    centres = rng.uniform(0.0, 10.0, (9, 2))
    d = segment_rectangle_distance(starts, ends, centres, 0.2)
    assert d.shape == (6, 9)
    for i in range(6):
        for j in range(9):
            assert d[i, j] == pytest.approx(
                rectangle_distance(centres[j], starts[i], ends[i], 0.2), abs=1e-9)
    # A single start broadcasts against many ends.
    d_fan = segment_rectangle_distance(starts[0], ends, centres, 0.2)
    for i in range(6):
        for j in range(9):
            assert d_fan[i, j] == pytest.approx(
                rectangle_distance(centres[j], starts[0], ends[i], 0.2), abs=1e-9)


coordinate = st.floats(-20.0, 20.0, allow_nan=False, allow_infinity=False)
point = st.tuples(coordinate, coordinate)


# Pinned example (a regression, see test_subnormal_length_segment).
@settings(max_examples=300, deadline=None)
@example(a=(0.0, 0.0), b=(1e-310, 1e-310), p=(1.0, 1.0), half_width=0.2)
@given(a=point, b=point, p=point, half_width=st.floats(0.0, 2.0))
def test_rectangle_distance_matches_independent_hypothesis(a, b, p, half_width):
    """Any segment, width and centre: the core's d equals the polygon reference."""
    expected = rectangle_distance(p, a, b, half_width)
    assert core_distance(p, a, b, half_width) == pytest.approx(expected, abs=1e-7)


@settings(max_examples=200, deadline=None)
@given(a=point, b=point, p=point, radius=st.floats(0.01, 3.0), half_width=st.floats(0.0, 1.0))
def test_segments_clear_matches_independent(a, b, p, radius, half_width):
    """segments_clear accepts exactly when the reference distance is >= r."""
    expected = rectangle_distance(p, a, b, half_width)
    if abs(expected - radius) < 1e-7:
        return  # too close to the boundary d == r to decide independently of rounding
    clear = segments_clear(np.array(a), np.array(b), np.array([[p[0], p[1], radius]]),
                           half_width)
    assert clear.shape == (1,)
    assert bool(clear[0]) == (expected >= radius)


def test_segments_clear_all_obstacles_must_be_clear():
    """A segment is rejected when any one of several obstacles touches its rectangle."""
    start, end = np.array([0.0, 0.0]), np.array([4.0, 0.0])
    far = [(2.0, 3.0, 0.5), (-3.0, 0.0, 0.5)]
    touching = (2.0, -0.6, 0.5)      # d = 0.6 - 0.2 = 0.4 < 0.5
    grazing = (2.0, 0.75, 0.5)       # with w = 0.25: d = 0.5 exactly, not < r: accepted
    assert segments_clear(start, end, np.array(far), 0.2).tolist() == [True]
    assert segments_clear(start, end, np.array(far + [touching]), 0.2).tolist() == [False]
    assert segments_clear(start, end, np.array(far + [grazing]), 0.25).tolist() == [True]
    assert segments_clear(start, end, np.array(far + [grazing]), 0.2500001).tolist() == [False]


def test_segments_clear_without_obstacles_and_broadcast():
    """No obstacles accept every segment; one start fans out against many ends."""
    ends = np.array([[1.0, 0.0], [0.0, 1.0], [5.0, 5.0]])
    assert segments_clear(np.zeros(2), ends, np.zeros((0, 3)), 0.2).tolist() == [True] * 3
    obstacles = np.array([[0.0, 2.0, 0.5]])
    # Towards +x: d = 2 - 0.2 = 1.8; towards +y the centre lies on the segment's line
    # beyond its end: d = 2 - 1 = 1.0; to (5, 5) the centre is sqrt(2) from the line
    # and inside its span: d = 1.414 - 0.2 = 1.214.
    assert segments_clear(np.zeros(2), ends, obstacles, 0.2).tolist() == [True, True, True]
    assert segments_clear(np.zeros(2), ends, np.array([[0.0, 2.0, 1.1]]),
                          0.2).tolist() == [True, False, True]
    assert segments_clear(np.zeros(2), ends, np.array([[0.0, 2.0, 1.3]]),
                          0.2).tolist() == [True, False, False]


def test_zero_length_segment():
    """
    A zero-length segment is the rectangle's limit along +x: a strip of length 2 w in y.

    Documented choice of the core (theta_1 = 0 when the segment has no direction): the
    distance lies between |PA| - w and |PA|, is 0 at the point itself, never NaN, and equals
    the limit of a tiny segment along +x.
    """
    a = (2.0, 3.0)
    rng = np.random.default_rng(3)
    for p in rng.uniform(-2.0, 8.0, (200, 2)):
        d = core_distance(p, a, a, 0.2)
        dist = math.hypot(p[0] - a[0], p[1] - a[1])
        assert math.isfinite(d)
        assert dist - 0.2 - 1e-12 <= d <= dist + 1e-12
        assert d == pytest.approx(rectangle_distance(p, a, a, 0.2), abs=1e-12)
        tiny = core_distance(p, a, (a[0] + 1e-9, a[1]), 0.2)
        assert d == pytest.approx(tiny, abs=1e-8)
    assert core_distance(a, a, a, 0.2) == 0.0
    assert core_distance((2.0, 3.5), a, a, 0.2) == pytest.approx(0.3)
    assert core_distance((2.5, 3.0), a, a, 0.2) == pytest.approx(0.5)
    assert segments_clear(np.array(a), np.array(a), np.array([[2.0, 3.5, 0.4]]),
                          0.2).tolist() == [False]
    assert segments_clear(np.array(a), np.array(a), np.array([[2.0, 3.5, 0.25]]),
                          0.2).tolist() == [True]


def test_subnormal_length_segment():
    """
    A segment of subnormal length has a direction, so its d is finite and right.

    segment_rectangle_distance used to divide conj(delta) by |delta|; for |delta| ~ 1e-310
    the division overflowed, d became inf, and segments_clear accepted the segment
    (0, 0) -> (1e-310, 1e-310) although it lies inside the obstacle at the origin.
    The distance must be the reference's: the rectangle is a strip of length 0.4 across
    the diagonal and (1, 1) lies on the diagonal, so d = hypot(1, 1).
    """
    a, b = np.array([0.0, 0.0]), np.array([1e-310, 1e-310])
    with np.errstate(all='ignore'):
        d = core_distance((1.0, 1.0), a, b, 0.2)
        clear = segments_clear(a, b, np.array([[0.0, 0.0, 1.0]]), 0.2)
    assert d == pytest.approx(rectangle_distance((1.0, 1.0), a, b, 0.2), abs=1e-9)
    assert d == pytest.approx(math.sqrt(2.0), abs=1e-9)
    assert clear.tolist() == [False]


# --- validation and small helpers ----------------------------------------------------------

@pytest.mark.parametrize('obstacles', [None, [], (), np.zeros((0, 3)), np.zeros(0)])
def test_as_obstacles_empty(obstacles):
    """Nothing means no obstacles: an empty (0, 3) array."""
    out = as_obstacles(obstacles)
    assert out.shape == (0, 3)


def test_as_obstacles_rows_and_read_only():
    """Triples or an (N, 3) array give a read-only float64 (N, 3) copy."""
    source = np.array([[1.0, 2.0, 0.5], [3.0, 4.0, 1.0]])
    out = as_obstacles(source)
    assert out.dtype == np.float64 and out.shape == (2, 3)
    np.testing.assert_array_equal(out, source)
    assert not out.flags.writeable
    source[0, 0] = 99.0
    assert out[0, 0] == 1.0
    np.testing.assert_array_equal(as_obstacles([(1, 2, 0.5), (3, 4, 1)]), out)


@pytest.mark.parametrize('obstacles, words', [
    ([(1.0, 2.0)], ['(N, 3)']),
    ([1.0, 2.0, 3.0], ['(N, 3)']),
    (np.zeros((2, 3, 1)), ['(N, 3)']),
    ([(0.0, 0.0, 1.0), (1.0, 2.0)], ['three numbers']),
    ([(0.0, 0.0, 1.0), (math.nan, 0.0, 1.0)], ['obstacle 1', 'finite', 'nan']),
    ([(0.0, 0.0, 1.0), (1.0, 0.0, 1.0), (0.0, math.inf, 1.0)], ['obstacle 2', 'inf']),
    ([(0.0, 0.0, math.inf)], ['obstacle 0', 'inf']),
    ([(0.0, 0.0, 1.0), (5.0, 5.0, 0.0)], ['obstacle 1', 'r = 0']),
    ([(5.0, 5.0, -0.5)], ['obstacle 0', 'r = -0.5']),
    ('abc', ['three numbers']),
])
def test_as_obstacles_rejects(obstacles, words):
    """Bad obstacles raise ValueError naming the obstacle index and the value."""
    with pytest.raises(ValueError) as info:
        as_obstacles(obstacles)
    for word in words:
        assert word in str(info.value)


@pytest.mark.parametrize('value, words', [
    ((1.0,), ['start', '1 values']),
    ((1.0, 2.0, 3.0), ['start', '3 values']),
    ((math.nan, 0.0), ['start', 'finite', 'nan']),
    ((0.0, -math.inf), ['start', 'finite', 'inf']),
    ('xy', ['start']),
    (None, ['start']),
])
def test_as_point_rejects(value, words):
    """A point must be two finite numbers; the message names the point."""
    with pytest.raises(ValueError) as info:
        as_point(value, 'start')
    for word in words:
        assert word in str(info.value)


def test_as_point_accepts():
    """Lists, tuples, (1, 2) and (2,) arrays become a float64 (2,) point."""
    for value in [(1, 2), [1.0, 2.0], np.array([1.0, 2.0]), np.array([[1, 2]])]:
        out = as_point(value, 'goal')
        assert out.dtype == np.float64 and out.tolist() == [1.0, 2.0]


def test_path_length():
    """A 3-4-5 polyline is 5 + 5 m long; fewer than two points have length 0."""
    assert path_length(np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 9.0]])) == pytest.approx(10.0)
    assert path_length(np.zeros((1, 2))) == 0.0
    assert path_length(np.zeros((0, 2))) == 0.0


def test_surface_distance():
    """Distance to the nearest surface: negative inside, inf without obstacles."""
    obstacles = np.array([[0.0, 0.0, 1.0], [10.0, 0.0, 2.0]])
    points = np.array([[3.0, 0.0], [0.5, 0.0], [10.0, 5.0], [7.0, 0.0]])
    np.testing.assert_allclose(surface_distance(points, obstacles), [2.0, -0.5, 3.0, 1.0])
    assert surface_distance(points, np.zeros((0, 3))).tolist() == [math.inf] * 4


def test_in_bounds_border_is_inside():
    """The world rectangle is closed: its border counts as inside."""
    bounds = (0.0, -1.0, 10.0, 5.0)
    points = np.array([[0.0, -1.0], [10.0, 5.0], [5.0, 2.0], [-1e-12, 0.0], [5.0, 5.0 + 1e-9],
                       [10.000001, 0.0], [3.0, -1.5]])
    assert in_bounds(points, bounds).tolist() == [True, True, True, False, False, False,
                                                  False]
    assert in_bounds(points, None).tolist() == [True] * 7
