"""
Geometry of points, circular obstacles and segments, vectorised with numpy.

Obstacles are circles stored as an array of shape (N, 3): centre x, centre y and radius r,
all in metres. The segment test is the rectangle-circle test of Hu et al. 2019,
Section IV, eqs. (7)-(14).
"""

from __future__ import annotations

import math
from typing import Any, cast, Iterable, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]
BoolArray = npt.NDArray[np.bool_]
PointLike = Union[Sequence[float], FloatArray]

_TINY = 1e-150
"""Segment length in m below which a frame's rotation is computed with scaling."""

MAX_COORDINATE = 1e9
"""Largest coordinate or radius magnitude in m; beyond it distances could overflow."""

EMPTY_OBSTACLES: FloatArray = np.zeros((0, 3))
EMPTY_OBSTACLES.setflags(write=False)


def as_point(value: Any, name: str) -> FloatArray:
    """
    Convert ``value`` to a finite 2-D point.

    Parameters
    ----------
    value : array_like, shape (2,)
        Coordinates (x, y) in m.
    name : str
        Name used in the error message (``'start'``, ``'goal'``).

    Returns
    -------
    ndarray, shape (2,)
        The point as float64.

    Raises
    ------
    ValueError
        If the value is not two finite numbers; the message names ``name`` and the value.

    """
    try:
        point = np.asarray(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f'{name} must be two numbers (x, y), got {value!r}')
    if point.shape != (2,):
        raise ValueError(f'{name} must be two numbers (x, y), got {point.size} values')
    if not np.all(np.isfinite(point)):
        raise ValueError(f'{name} must be finite, got ({point[0]:g}, {point[1]:g})')
    if np.any(np.abs(point) > MAX_COORDINATE):
        raise ValueError(f'{name} must lie within +-{MAX_COORDINATE:g} m, got '
                         f'({point[0]:g}, {point[1]:g})')
    return point


def as_obstacles(obstacles: Any) -> FloatArray:
    """
    Validate circular obstacles and return them as an (N, 3) array.

    Parameters
    ----------
    obstacles : array_like, shape (N, 3)
        Rows (x, y, r) in m; any sequence of triples or an (N, 3) array. Empty means none.

    Returns
    -------
    ndarray, shape (N, 3)
        A read-only float64 copy.

    Raises
    ------
    ValueError
        If the shape is wrong, a value is NaN or infinite, or a radius is not positive; the
        message names the obstacle index and its values.

    """
    if obstacles is None:
        return EMPTY_OBSTACLES
    try:
        array = np.array(obstacles, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise ValueError('obstacles must be rows of three numbers (x, y, r)')
    if array.size == 0:
        return EMPTY_OBSTACLES
    if array.ndim != 2 or array.shape[1] != 3:
        raise ValueError(f'obstacles must have shape (N, 3) as (x, y, r), got {array.shape}')
    finite = np.isfinite(array).all(axis=1)
    if not finite.all():
        i = int(np.flatnonzero(~finite)[0])
        raise ValueError(f'obstacle {i} must be finite, got {tuple(array[i].tolist())}')
    positive = array[:, 2] > 0.0
    if not positive.all():
        i = int(np.flatnonzero(~positive)[0])
        raise ValueError(f'obstacle {i} must have a radius > 0 m, got r = {array[i, 2]:g}')
    large = np.abs(array).max(axis=1) > MAX_COORDINATE
    if large.any():
        i = int(np.flatnonzero(large)[0])
        raise ValueError(f'obstacle {i} must lie within +-{MAX_COORDINATE:g} m, got '
                         f'{tuple(array[i].tolist())}')
    array.setflags(write=False)
    return array


def path_length(path: FloatArray) -> float:
    """
    Length of a polyline.

    Parameters
    ----------
    path : ndarray, shape (N, 2)
        Vertices in m.

    Returns
    -------
    float
        Sum of the segment lengths in m (0 for fewer than two points).

    """
    if len(path) < 2:
        return 0.0
    steps = np.diff(path, axis=0)
    return float(np.sum(np.hypot(steps[:, 0], steps[:, 1])))


def surface_distance(points: FloatArray, obstacles: FloatArray) -> FloatArray:
    """
    Distance from each point to the nearest obstacle surface.

    Parameters
    ----------
    points : ndarray, shape (K, 2)
        Query points in m.
    obstacles : ndarray, shape (N, 3)
        Circles (x, y, r) in m.

    Returns
    -------
    ndarray, shape (K,)
        ``min_i(||p - c_i|| - r_i)`` in m; negative inside an obstacle, ``inf`` when
        there are no obstacles.

    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(obstacles) == 0:
        return np.full(len(points), np.inf)
    # Obstacles along the first axis: the minimum over it is an elementwise minimum of rows,
    # much faster than a reduction of short rows for few circles (the same values: a
    # minimum does not round).
    dx = obstacles[:, 0, None] - points[None, :, 0]
    dy = obstacles[:, 1, None] - points[None, :, 1]
    return np.min(np.hypot(dx, dy) - obstacles[:, 2, None], axis=0)


def segment_rectangle_distance(start: FloatArray, end: FloatArray, centres: FloatArray,
                               half_width: float) -> FloatArray:
    """
    Distance from obstacle centres to the rectangle around each segment, eqs. (7)-(14).

    The segment from ``start`` to ``end`` is widened by ``half_width`` to both sides into
    the rectangle ABCD of Fig. 7 (no caps beyond the end points). Each centre P is moved
    into the rectangle's frame: translated by the midpoint O (eq. 7) and rotated by the
    segment angle theta_1 (eqs. 8-9), then folded into the first quadrant (eq. 10). With
    the corner A = (|OT|, half_width) the cases (a)-(d) of eqs. (11)-(14) are the clamped
    distance ``hypot(max(X - X_A, 0), max(Y - Y_A, 0))``.

    Parameters
    ----------
    start : ndarray, shape (2,) or (S, 2)
        Segment start points T_i in m.
    end : ndarray, shape (2,) or (S, 2)
        Segment end points T_{i+k} in m (broadcast against ``start``).
    centres : ndarray, shape (N, 2)
        Obstacle centres P in m.
    half_width : float
        |AT_{i+k}| of eq. (8) in m (the paper uses 0.2).

    Returns
    -------
    ndarray, shape (S, N)
        Distance d in m from each centre to each rectangle; 0 inside the rectangle. A
        segment collides with obstacle j when ``d[:, j] < r_j``.

    """
    start = np.asarray(start, dtype=np.float64).reshape(-1, 2)
    end = np.asarray(end, dtype=np.float64).reshape(-1, 2)
    # Points as complex numbers x + iy: multiplying by exp(-i theta_1) is the rotation.
    mid, rotation, half_length = rectangle_frames(start[:, 0] + 1j * start[:, 1],
                                                  end[:, 0] + 1j * end[:, 1])
    return rectangle_distance_in_frames(centres[:, 0] + 1j * centres[:, 1], mid, rotation,
                                        half_length, half_width)


def rectangle_frames(start: ComplexArray, end: ComplexArray
                     ) -> Tuple[ComplexArray, ComplexArray, FloatArray]:
    """
    Frame of the rectangle around each segment: midpoint, rotation and half-length.

    Parameters
    ----------
    start, end : ndarray of complex, shape (S,)
        Segment end points T_i and T_{i+k} as ``x + 1j * y`` in m.

    Returns
    -------
    mid : ndarray of complex, shape (S,)
        Midpoint O of eq. (7).
    rotation : ndarray of complex, shape (S,)
        ``exp(-1j * theta_1)``, the clockwise rotation by the segment angle (eq. 9); 1 for a
        zero-length segment.
    half_length : ndarray, shape (S,)
        ``|O T_{i+k}|`` = X_A of eq. (8), in m.

    """
    mid = 0.5 * (start + end)                                   # eq. (7), point O
    delta = end - start
    length = np.abs(delta)
    tiny = length < _TINY
    if not tiny.any():
        # No zero-length segment: the plain division (what the masked one computes here).
        return mid, cast(ComplexArray, np.conj(delta) / length), 0.5 * length
    with np.errstate(divide='ignore', invalid='ignore'):
        rotation = cast(ComplexArray, np.conj(delta) / np.where(tiny, 1.0, length))
    # Scale by the larger component first so that even a subnormal delta has a direction
    # (the plain division overflows); a zero-length segment rotates by 1.
    small = delta[tiny]
    scale = np.maximum(np.abs(small.real), np.abs(small.imag))
    nonzero = scale > 0.0
    safe = np.where(nonzero, scale, 1.0)
    ux, uy = small.real / safe, small.imag / safe
    norm = np.where(nonzero, np.hypot(ux, uy), 1.0)
    rotation[tiny] = np.where(nonzero, (ux - 1j * uy) / norm, 1.0)
    return mid, rotation, 0.5 * length


def fold_distance(local: Any, half_length: Any, half_width: float) -> Any:
    """
    Distance d of eqs. (10)-(14) from a point given in a rectangle's frame to the rectangle.

    The point (X_Obs1, Y_Obs1) of eq. (9) is folded into the first quadrant (eq. 10); with the
    corner A = (half_length, half_width) of eq. (8) the four cases (a)-(d) of eqs. (11)-(14)
    are the clamped distance ``hypot(max(X_Obs - X_A, 0), max(Y_Obs - Y_A, 0))``. Written
    with arithmetic only, so the same formula serves one point (Python ``complex`` and
    ``float``) and arrays (numpy, broadcast).

    Parameters
    ----------
    local : complex or ndarray of complex
        The obstacle centre P in the rectangle's frame, ``X_Obs1 + 1j * Y_Obs1``, in m.
    half_length : float or ndarray
        X_A = |O T_{i+k}| in m.
    half_width : float
        Y_A = |T_{i+k} A| in m.

    Returns
    -------
    float or ndarray
        d in m, 0 inside the rectangle; a segment collides with a circle of radius r when
        ``d < r``.

    """
    dx = abs(local.real) - half_length                          # eq. (10), then X - X_A
    dy = abs(local.imag) - half_width
    dx = 0.5 * (dx + abs(dx))                                   # cases (a)-(d): max(., 0)
    dy = 0.5 * (dy + abs(dy))
    return (dx * dx + dy * dy) ** 0.5


def segment_frame(start: complex, end: complex) -> Tuple[complex, complex, float]:
    """
    Frame of the rectangle around one segment, as :func:`rectangle_frames` for arrays.

    Parameters
    ----------
    start, end : complex
        T_i and T_{i+k} in m.

    Returns
    -------
    mid : complex
        Midpoint O of eq. (7).
    rotation : complex
        ``exp(-1j * theta_1)`` (eq. 9); 1 for a zero-length segment.
    half_length : float
        X_A of eq. (8) in m.

    """
    delta = end - start
    length = abs(delta)
    rotation = delta.conjugate() / length if length > 0.0 else 1.0 + 0j
    return 0.5 * (start + end), rotation, 0.5 * length


def rectangle_distance_in_frames(centres: ComplexArray, mid: ComplexArray,
                                 rotation: ComplexArray, half_length: FloatArray,
                                 half_width: float) -> FloatArray:
    """
    Distance d of eqs. (9)-(14) from obstacle centres to rectangles given by their frames.

    Parameters
    ----------
    centres : ndarray of complex, shape (N,)
        Obstacle centres P as ``x + 1j * y`` in m.
    mid, rotation, half_length : ndarray, shape (S,)
        Rectangle frames from :func:`rectangle_frames`.
    half_width : float
        Y_A = |T_{i+k} A| of eq. (8) in m.

    Returns
    -------
    ndarray, shape (S, N)
        Distance in m; 0 inside the rectangle.

    """
    local = (centres[None, :] - mid[:, None]) * rotation[:, None]   # eq. (9): OP rotated
    return fold_distance(local, half_length[:, None], half_width)


def fan_clear(anchor: Union[complex, ComplexArray], targets: ComplexArray,
              centres: ComplexArray, radii: FloatArray, half_width: float) -> BoolArray:
    """
    Apply the rectangle test (eqs. 7-14) to the segments from one point to many points.

    The lean form of :func:`segments_clear` for the shortening, which tests the shortcuts
    from one anchor to many raw points at once (or the segments from as many anchors).

    Parameters
    ----------
    anchor : complex, or ndarray of complex, shape (K,)
        T_i as ``x + 1j * y`` in m: one for every target, or the start of each segment.
    targets : ndarray of complex, shape (K,)
        The points T_{i+k} in m.
    centres : ndarray of complex, shape (N,)
        Obstacle centres in m.
    radii : ndarray, shape (N,)
        Obstacle radii in m.
    half_width : float
        Rectangle half-width in m.

    Returns
    -------
    ndarray of bool, shape (K,)
        ``True`` where ``d >= r`` for every obstacle.

    """
    if len(centres) == 0 or len(targets) == 0:
        return np.ones(len(targets), dtype=bool)
    # The frames of segments_clear, computed the same way: the two tests agree bit for bit.
    starts = anchor if isinstance(anchor, np.ndarray) else np.full(len(targets), anchor)
    mid, rotation, half_length = rectangle_frames(starts, targets)
    d = rectangle_distance_in_frames(centres, mid, rotation, half_length, half_width)
    return cast(BoolArray, (d >= radii[None, :]).all(axis=1))


TIE = 1e-9
"""Distance in m within which a single-segment test defers to :func:`segments_clear`."""


def segment_gap(a: complex, b: complex, discs: Iterable[Tuple[complex, float]],
                half_width: float) -> float:
    """
    Smallest ``d - r`` of the rectangle test of one segment over circles (m).

    Parameters
    ----------
    a, b : complex
        Segment end points in m.
    discs : iterable of (complex, float)
        Centres and radii in m.
    half_width : float
        Rectangle half-width in m.

    Returns
    -------
    float
        Negative when the segment collides; ``inf`` without circles.

    """
    mid, rotation, half_length = segment_frame(a, b)
    gap = math.inf
    for centre, radius in discs:
        value = fold_distance((centre - mid) * rotation, half_length, half_width) - radius
        if value < gap:
            gap = value
    return gap


def segments_clear(start: FloatArray, end: FloatArray, obstacles: FloatArray,
                   half_width: float) -> BoolArray:
    """
    Whether each segment's rectangle keeps clear of every obstacle (Section IV, Step 3).

    Parameters
    ----------
    start, end : ndarray, shape (2,) or (S, 2)
        Segment end points in m.
    obstacles : ndarray, shape (N, 3)
        Circles (x, y, r) in m.
    half_width : float
        Rectangle half-width in m.

    Returns
    -------
    ndarray of bool, shape (S,)
        ``True`` where ``d >= r`` for all obstacles (the segment is accepted).

    """
    start = np.asarray(start, dtype=np.float64).reshape(-1, 2)
    end = np.asarray(end, dtype=np.float64).reshape(-1, 2)
    count = max(len(start), len(end))
    if len(obstacles) == 0:
        return np.ones(count, dtype=bool)
    d = segment_rectangle_distance(start, end, obstacles[:, :2], half_width)
    return np.all(d >= obstacles[None, :, 2], axis=1)


def in_bounds(points: FloatArray, bounds: Tuple[float, float, float, float] | None
              ) -> BoolArray:
    """
    Whether points lie inside the closed world rectangle.

    Parameters
    ----------
    points : ndarray, shape (K, 2)
        Points in m.
    bounds : tuple of float or None
        ``(xmin, ymin, xmax, ymax)`` in m; ``None`` means unbounded.

    Returns
    -------
    ndarray of bool, shape (K,)
        ``True`` inside or on the border.

    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if bounds is None:
        return np.ones(len(points), dtype=bool)
    xmin, ymin, xmax, ymax = bounds
    return ((points[:, 0] >= xmin) & (points[:, 0] <= xmax)
            & (points[:, 1] >= ymin) & (points[:, 1] <= ymax))


def format_point(point: Union[Sequence[float], FloatArray]) -> str:
    """Format a point as ``(x, y)`` with millimetre precision for messages."""
    x, y = float(point[0]), float(point[1])
    return f'({x:.3f}, {y:.3f})' if math.isfinite(x + y) else f'({x}, {y})'
