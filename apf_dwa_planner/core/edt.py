"""
Exact Euclidean distance transform of 2-D boolean grids, in pure numpy.

The transform is separable (Felzenszwalb & Huttenlocher, "Distance Transforms of
Sampled Functions", Theory of Computing 8, 2012).  For a grid ``occ`` (True =
occupied) the squared distance from cell ``(r, c)`` to the nearest occupied cell
centre is::

    D(r, c) = min over occupied (r', c') of (r - r')**2 + (c - c')**2
            = min over c' of (c - c')**2 + g(r, c')**2,

where ``g(r, c')`` is the distance from ``r`` to the nearest occupied cell in
column ``c'``.

Pass 1 computes ``g`` (and the row of that nearest cell) without any Python loop:
the last occupied index at or before each cell and the first one at or after it
are running maxima / minima (``np.maximum.accumulate``).

Pass 2 is, for every row, the lower envelope of the parabolas
``x -> (x - c')**2 + g(r, c')**2``.  All rows (the "lanes") are processed at
once: one Python iteration per column ``c'`` pushes parabola ``c'`` onto every
lane's envelope stack.  Removing the parabolas it hides is the data-dependent part
of the algorithm; here it is done by at most ``_LINEAR_POPS`` vectorised pop steps
followed, for the lanes that still need popping, by a vectorised binary search on
the stack (the set of hidden parabolas is always a suffix of the stack, see
:func:`_build_envelope`).  The Python-level loop count is therefore bounded by
``n * (1 + _LINEAR_POPS + log2(n))`` with ``n`` the length of the transformed
axis, independent of the data, and in practice is about ``n``.  The envelope is
then evaluated for all lanes at once with ``np.repeat`` (lane chunks bound the
temporaries).  Pass 2 runs along the shorter axis, so the loop count is
``O(min(rows, cols))``.

All arithmetic on squared distances is done in integers; the envelope breakpoints
are float64 quotients of integers below 2**53, which is exact enough to select the
correct parabola at every integer query (two breakpoints that differ differ by at
least ``1 / (4 n**2)``, far above the rounding error).  The returned distances are
therefore exact: ``sqrt`` of the exact integer squared distance.

It serves :mod:`~apf_dwa_planner.core.grid`, which turns an occupancy grid into the
distance field of its occupied cells; written in numpy, so that the core needs nothing else
(scipy.ndimage.distance_transform_edt does the same about 1.2 to 2.4 times faster).
"""

from __future__ import annotations

from typing import Iterator, Optional, Tuple

import numpy as np
import numpy.typing as npt

__all__ = ['edt', 'edt_indices']

IntArray = npt.NDArray[np.integer]

#: Linear pop steps tried before the binary search on the envelope stack.
_LINEAR_POPS = 4
#: Target number of elements of the temporaries built per chunk.
_CHUNK_ELEMENTS = 1 << 20
_INT32_MAX = np.iinfo(np.int32).max


def _as_grid(occupied: npt.ArrayLike) -> npt.NDArray[np.bool_]:
    """
    Return ``occupied`` as a 2-D boolean array.

    Parameters
    ----------
    occupied : array_like, shape (rows, cols)
        Occupancy; any non-zero value counts as occupied.

    Returns
    -------
    numpy.ndarray of bool, shape (rows, cols)
        The occupancy grid.

    Raises
    ------
    ValueError
        If ``occupied`` is not two-dimensional.

    """
    occ = np.asarray(occupied)
    if occ.ndim != 2:
        raise ValueError(f'occupancy grid must be 2-D, got {occ.ndim}-D')
    if occ.dtype != np.bool_:
        occ = occ != 0
    return occ


def _int_dtype(max_value: int) -> np.dtype:
    """
    Return the smallest of int32 and int64 holding ``max_value``.

    Parameters
    ----------
    max_value : int
        Largest value to be stored.

    Returns
    -------
    numpy.dtype
        ``int32`` or ``int64``.

    """
    return np.dtype(np.int32) if max_value <= _INT32_MAX else np.dtype(np.int64)


def nearest_in_lines(lines: npt.NDArray[np.bool_], need_index: bool
                     ) -> Tuple[IntArray, Optional[IntArray]]:
    """
    Distance along each line to the nearest True element of that line.

    Parameters
    ----------
    lines : numpy.ndarray of bool, shape (n, m)
        ``n`` independent lines of length ``m``.
    need_index : bool
        Also return the index of the nearest True element.

    Returns
    -------
    offset : numpy.ndarray of int, shape (n, m)
        ``|j - j*|`` in elements, where ``j*`` is the nearest True element of the
        same line (ties go to the smaller index).  Undefined in lines without any
        True element.
    index : numpy.ndarray of int, shape (n, m) or None
        ``j*``; None unless ``need_index``.  Undefined in lines without any True
        element.

    """
    n, m = lines.shape
    dtype = _int_dtype(2 * m + 2)
    far = dtype.type(m + 1)
    pos = np.arange(m, dtype=dtype)
    offset = np.empty((n, m), dtype=dtype)
    index = np.empty((n, m), dtype=dtype) if need_index else None
    step = max(1, _CHUNK_ELEMENTS // max(m, 1))
    for a in range(0, n, step):
        block = lines[a:a + step]
        before = np.where(block, pos, -far)
        np.maximum.accumulate(before, axis=1, out=before)
        after = np.where(block[:, ::-1], pos[::-1], 2 * far)
        np.minimum.accumulate(after, axis=1, out=after)
        after = after[:, ::-1]
        to_before = pos - before
        to_after = after - pos
        use_after = to_after < to_before
        offset[a:a + step] = np.where(use_after, to_after, to_before)
        if index is not None:
            index[a:a + step] = np.where(use_after, after, before)
    return offset, index


def _build_envelope(h2: IntArray, rows: IntArray, work: np.dtype
                    ) -> Tuple[IntArray, npt.NDArray[np.float64], IntArray]:
    """
    Lower envelopes of parabolas for many lanes at once.

    Lane ``l`` holds one parabola per position ``p`` in ``rows``:
    ``x -> (x - p)**2 + h2[p, l]``.

    Parameters
    ----------
    h2 : numpy.ndarray of int, shape (n_pos, lanes)
        Squared heights; row ``p`` belongs to position ``p`` (in the caller's
        integer coordinate along the transformed axis).
    rows : numpy.ndarray of int, shape (k,)
        Strictly increasing positions that take part (``k >= 1``); other rows of
        ``h2`` are ignored.
    work : numpy.dtype
        Integer dtype holding ``max(rows)**2 + max(h2)`` (and so every squared
        distance at a query point inside ``[0, max(rows)]``).

    Returns
    -------
    v : numpy.ndarray of int, shape (k, lanes)
        ``v[j, l]``: position of the ``j``-th parabola of lane ``l``'s envelope.
    z : numpy.ndarray of float64, shape (k, lanes)
        ``z[j, l]``: left end of the interval where that parabola is lowest
        (``z[0] = -inf``); strictly increasing in ``j``.
    size : numpy.ndarray of int64, shape (lanes,)
        Number of parabolas on each lane's envelope; entries ``j >= size`` are
        garbage.

    Notes
    -----
    Parabola ``q`` enters last (largest position).  ``new - env`` is strictly
    decreasing in ``x`` (every ``new - p_j`` is linear with slope
    ``-2 (q - v_j) < 0``), so the envelope entries it hides, those with
    ``new(z_j) <= env(z_j)``, i.e. with ``s(q, v_j) <= z_j``, form a suffix of
    the stack.  That makes the binary search valid.

    """
    k = rows.size
    lanes = h2.shape[1]
    pos_dtype = _int_dtype(int(rows[-1]))
    v = np.empty((k, lanes), dtype=pos_dtype)
    w = np.empty((k, lanes), dtype=work)
    z = np.empty((k, lanes), dtype=np.float64)
    vf = v.reshape(-1)
    wf = w.reshape(-1)
    zf = z.reshape(-1)
    lane = np.arange(lanes, dtype=np.int64)
    p0 = int(rows[0])
    v[0] = p0
    w[0] = h2[p0].astype(work) + p0 * p0
    z[0] = -np.inf
    top = lane.copy()  # flat index j * lanes + l of each lane's top entry
    # Every step pushes its parabola onto every lane, so before the next push each lane's
    # top is the last parabola pushed: its position, w and left end are the same for all
    # lanes (p_top) or the last step's arrays (w_top, z_top), with no gather from the stack.
    p_top, w_top, z_top = p0, w[0], z[0]
    for p in rows[1:].tolist():
        wq = h2[p].astype(work)
        wq += p * p
        s = (wq - w_top) / (2 * (p - p_top))
        hidden = s <= z_top
        if hidden.any():
            _pop_hidden(vf, wf, zf, top, s, wq, p, np.flatnonzero(hidden), lanes)
        top += lanes
        vf[top] = p
        wf[top] = wq
        zf[top] = s
        p_top, w_top, z_top = p, wq, s
    return v, z, top // lanes + 1


def _pop_hidden(vf: IntArray, wf: IntArray, zf: npt.NDArray[np.float64], top: IntArray,
                s: npt.NDArray[np.float64], wq: IntArray, p: int, idx: IntArray,
                lanes: int) -> None:
    """
    Remove, in place, the envelope entries hidden by the parabola at ``p``.

    Parameters
    ----------
    vf, wf, zf : numpy.ndarray, shape (k * lanes,)
        Flat views of the envelope arrays (positions, ``h2 + v**2``, left ends).
    top : numpy.ndarray of int64, shape (lanes,)
        Flat index of each lane's top entry; updated.
    s : numpy.ndarray of float64, shape (lanes,)
        Intersection of the new parabola with the top entry; updated to the
        intersection with the new top.
    wq : numpy.ndarray of int, shape (lanes,)
        ``h2 + p**2`` of the new parabola.
    p : int
        Position of the new parabola.
    idx : numpy.ndarray of int64, shape (m,)
        Lanes whose top entry is hidden.
    lanes : int
        Number of lanes.

    """
    for _ in range(_LINEAR_POPS):
        t = top[idx] - lanes
        top[idx] = t
        st = (wq[idx] - wf[t]) / (2 * (p - vf[t]))
        s[idx] = st
        idx = idx[st <= zf[t]]
        if idx.size == 0:
            return
    # Binary search for the last visible entry: entry 0 is never hidden (z = -inf),
    # the current top is.
    lo = np.zeros(idx.size, dtype=np.int64)
    hi = top[idx] // lanes
    wi = wq[idx]
    while True:
        open_ = hi - lo > 1
        if not open_.any():
            break
        mid = (lo + hi) // 2
        t = mid * lanes + idx
        hidden = (wi - wf[t]) / (2 * (p - vf[t])) <= zf[t]
        hi = np.where(open_ & hidden, mid, hi)
        lo = np.where(open_ & ~hidden, mid, lo)
    t = lo * lanes + idx
    top[idx] = t
    s[idx] = (wi - wf[t]) / (2 * (p - vf[t]))


def envelope_min(h2: IntArray, rows: IntArray, n_query: int, step: int, work: np.dtype
                 ) -> Iterator[Tuple[int, int, IntArray, IntArray]]:
    """
    Evaluate lower envelopes of parabolas at evenly spaced integer queries.

    For every lane ``l`` and query ``x`` in ``range(n_query)`` this finds
    ``min over p in rows of (step * x - p)**2 + h2[p, l]`` and the minimising
    ``p``.

    Parameters
    ----------
    h2 : numpy.ndarray of int, shape (n_pos, lanes)
        Squared heights, row ``p`` for position ``p``.
    rows : numpy.ndarray of int, shape (k,)
        Strictly increasing positions taking part, ``k >= 1``.
    n_query : int
        Number of queries; query ``x`` is at position ``step * x``.
    step : int
        Query spacing (1 or 2) in position units.
    work : numpy.dtype
        Integer dtype holding every squared distance involved.

    Yields
    ------
    l0, l1 : int
        The chunk covers lanes ``l0:l1``.
    arg : numpy.ndarray of int, shape (l1 - l0, n_query)
        Minimising position.
    d2 : numpy.ndarray of int, shape (l1 - l0, n_query)
        Minimum (squared distance in position units).

    """
    v, z, size = _build_envelope(h2, rows, work)
    k, lanes = v.shape
    h2f = h2.reshape(-1)
    query = np.arange(n_query, dtype=work) * step
    chunk = max(1, _CHUNK_ELEMENTS // max(k, n_query, 1))
    j = np.arange(k)[:, None]
    for l0 in range(0, lanes, chunk):
        l1 = min(lanes, l0 + chunk)
        # Query x goes to entry j when z[j] < step * x <= z[j + 1].
        with np.errstate(invalid='ignore', over='ignore'):  # garbage above the stack top
            start = np.floor(z[:, l0:l1] / step)
            start += 1
            np.clip(start, 0, n_query, out=start)
        start[j >= size[l0:l1]] = n_query
        first = start.astype(np.int64)
        counts = np.empty((l1 - l0, k), dtype=np.int64)
        counts[:, :-1] = (first[1:] - first[:-1]).T
        counts[:, -1] = n_query - first[-1]
        repeated = np.repeat(v[:, l0:l1].T.reshape(-1), counts.reshape(-1))
        arg = repeated.reshape(l1 - l0, n_query)
        flat = arg.astype(np.int64) * lanes
        flat += np.arange(l0, l1, dtype=np.int64)[:, None]
        d2 = (query - arg.astype(work)) ** 2
        d2 += h2f[flat]
        yield l0, l1, arg, d2


def edt(occupied: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """
    Exact Euclidean distance in cells from every cell centre to the nearest occupied one.

    Parameters
    ----------
    occupied : array_like of bool, shape (rows, cols)
        True (or non-zero) marks an occupied cell.

    Returns
    -------
    numpy.ndarray of float64, shape (rows, cols)
        0 on occupied cells, ``inf`` everywhere if no cell is occupied.

    """
    distance = _transform(occupied, False, False)[0]
    return distance.astype(np.float64, copy=False)


def edt_indices(occupied: npt.ArrayLike, dtype: npt.DTypeLike = np.float64,
                index_dtype: Optional[npt.DTypeLike] = None
                ) -> Tuple[npt.NDArray[np.floating], IntArray]:
    """
    :func:`edt` and, for every cell, the row and column of a nearest occupied cell.

    Parameters
    ----------
    occupied : array_like of bool, shape (rows, cols)
        As :func:`edt`.
    dtype, index_dtype : numpy dtype
        Types of the distances (float64) and of the indices (int32 unless the grid is too
        large): a map's preparation asks for float32 and int16 and saves the copies.

    Returns
    -------
    distance : numpy.ndarray of float64, shape (rows, cols)
        As :func:`edt`.
    indices : numpy.ndarray of int, shape (2, rows, cols)
        Row (``[0]``) and column (``[1]``) of a nearest occupied cell; -1 without any.

    """
    distance, indices = _transform(occupied, True, False, dtype, index_dtype)
    assert indices is not None
    return distance, indices


def _transform(occupied: npt.ArrayLike, return_indices: bool, squared: bool,
               dtype: npt.DTypeLike = np.float64, index_dtype: Optional[npt.DTypeLike] = None
               ) -> Tuple[npt.NDArray[np.floating], Optional[IntArray]]:
    """
    Exact Euclidean distance from every cell centre to the nearest occupied one.

    Parameters
    ----------
    occupied : array_like of bool, shape (rows, cols)
        True (or non-zero) marks an occupied cell.
    return_indices : bool
        Also return the nearest occupied cell of every cell.
    squared : bool
        Return squared distances (exact integers stored as float64).
    dtype : numpy dtype
        Float type of the distances (float32 halves the memory; the exact distance is
        then rounded once).
    index_dtype : numpy dtype, optional
        Integer type of the indices; by default int32 unless the grid is too large.

    Returns
    -------
    distance : numpy.ndarray of float, shape (rows, cols)
        Distance in cells (cell-centre to cell-centre), 0 on occupied cells and
        ``inf`` everywhere if no cell is occupied. The result may be a transposed
        (Fortran-ordered) array: it is written lane by lane.
    indices : numpy.ndarray of int, shape (2, rows, cols)
        Only if ``return_indices``: ``indices[0]`` is the row and ``indices[1]``
        the column of a nearest occupied cell (one of them when several are
        equally near), ``-1`` if no cell is occupied.

    Notes
    -----
    Equivalent to ``scipy.ndimage.distance_transform_edt(~occupied)`` (which
    measures the distance to the nearest zero), except for the empty-grid case.
    Run time is ``O(rows * cols)`` numpy work (plus a small logarithmic term in
    the rare lanes that need a binary search) with a Python loop over the shorter
    axis only.  Measured peak memory (numpy allocations, outputs included) is about
    27 bytes per cell, 38 with indices (4000 x 4000: 428 MB and 613 MB).

    """
    occ = _as_grid(occupied)
    n_rows, n_cols = occ.shape
    if index_dtype is None:
        index_dtype = _int_dtype(max(n_rows, n_cols))
    if occ.size == 0 or not occ.any():
        indices = (np.full((2, n_rows, n_cols), -1, dtype=index_dtype) if return_indices
                   else None)
        return np.full((n_rows, n_cols), np.inf, dtype=dtype), indices
    # Pass 2 runs along the shorter axis; lanes are the longer one.  lines[p, l] is
    # the cell at coordinate p along the pass-2 axis and l along the lanes.
    lanes_are_cols = n_rows <= n_cols
    lines = occ if lanes_are_cols else np.ascontiguousarray(occ.T)
    n_pos, n_lanes = lines.shape
    # The outputs are written lane by lane, so they are laid out by lane (contiguous
    # writes) and every lane is written (no fill needed).
    by_lane = np.empty((n_lanes, n_pos), dtype=dtype)
    distance = by_lane.T if lanes_are_cols else by_lane
    indices = None
    if return_indices:
        lane_major = np.empty((2, n_lanes, n_pos), dtype=index_dtype)
        indices = lane_major.transpose(0, 2, 1) if lanes_are_cols else lane_major
    offset, near = nearest_in_lines(lines, return_indices)
    work = _int_dtype((n_pos - 1) ** 2 + (n_lanes - 1) ** 2)
    h2 = offset.astype(work, copy=False)
    h2 *= h2
    del offset
    rows = np.flatnonzero(lines.any(axis=1))
    out = distance.T if lanes_are_cols else distance
    if indices is not None:
        assert near is not None
        pos_out = indices[0].T if lanes_are_cols else indices[1]
        lane_out = indices[1].T if lanes_are_cols else indices[0]
        near_f = near.reshape(-1)
    for l0, l1, arg, d2 in envelope_min(h2, rows, n_pos, 1, work):
        if squared:
            out[l0:l1] = d2
        else:
            out[l0:l1] = np.sqrt(d2, dtype=np.float64)
        if indices is not None:
            pos_out[l0:l1] = arg
            flat = arg.astype(np.int64) * n_lanes
            flat += np.arange(l0, l1, dtype=np.int64)[:, None]
            lane_out[l0:l1] = near_f[flat]
    return distance, indices
