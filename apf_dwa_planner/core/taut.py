"""
The taut path round inflated discs, built from tangents (the ``'taut'`` shortening).

A path that keeps ``safety_margin`` from circular obstacles is shortest, in its homotopy
class, when it consists of straight segments tangent to the obstacles inflated by the margin
and of arcs of those inflated circles (the string pulled tight). :func:`taut_path` builds it
directly: from a clear polyline it reads which inflated disc each bend wraps and in which
sense, then computes the tangents between consecutive discs in closed form, drops a disc the
string no longer touches, adds a disc a tangent would cut through, and repeats until no
tangent cuts a disc. The arcs are written as polylines circumscribed about the circles, so
every segment keeps the margin: a segment tangent to the circle of radius ``R`` touches it,
and the vertices lie at ``R / cos(delta / 2)`` for arcs split into pieces of at most
:data:`ARC_STEP`, which lengthens an arc by at most ``tan(delta/2) / (delta/2)`` (0.03 %).

Points and centres are complex numbers ``x + 1j * y`` in m. The inflated radius is ``r +
margin`` plus :data:`CLEARANCE_SLACK`, so that the result keeps the margin by more than the
contract's ties (:data:`~apf_dwa_planner.core.geometry.TIE`).
"""

from __future__ import annotations

import cmath
import math
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core.discindex import _piece_distances
from apf_dwa_planner.core.discindex import disc_arrays
from apf_dwa_planner.core.discindex import DiscIndex
from apf_dwa_planner.core.discindex import segment_distances
import numpy as np
import numpy.typing as npt

ARC_STEP = math.radians(6.0)
"""Largest turn in rad of one piece of an arc."""

CLEARANCE_SLACK = 1e-7
"""Extra clearance in m that every tangent keeps beyond the margin."""

MAX_ROUNDS = 200
"""Largest number of repairs (a disc added or dropped) before giving up."""

CHECK_EVERY = 4
"""Tangents and arcs tested between two looks at the clock."""

WRAP_TURNS = 64
"""Largest number of times :func:`_wrap` turns further from its anchor on one tangent."""

WRAP_BAND = 4.0
"""Width of the band round a tangent's line in which :func:`_wrap` looks for discs that turn
farther, in largest inflated radii beyond each disc's own (chosen on the map bench's pulls
among 0, 1, 2, 4 and 8: 0 creeps along a gently bending wall a disc a look, 8 reaches
discs of other walls and more pulls fail to settle)."""

TURN_TIE = 1e-9
"""Turns in rad closer than this are equal (discs in line) when a chain's contact is chosen."""

Anchor = Tuple[complex, float, int, int]
"""A point the string passes: (centre, inflated radius, sense, disc index); a point has
radius 0, sense 0 and index -1 (the start) or -2 (the goal); a disc sense +1 when the string
goes round it counter-clockwise (the disc on its left), -1 clockwise."""

Cut = Tuple[float, int, int]
"""A disc that cuts the string: (depth in m, insertion position, disc index)."""

_SIGNS = np.array([[1.0], [-1.0]])
"""The two signs of a tangent's normal, the one :func:`tangent` tries first in row 0."""


def _tangent_turns(start: Anchor, centres: npt.NDArray[np.complex128],
                   radii: npt.NDArray[np.float64], sense: int, ahead: complex
                   ) -> npt.NDArray[np.float64]:
    """
    How far the tangent from ``start`` to each disc (in ``sense``) turns away from ``ahead``.

    The turn is counted positive away from the discs (clockwise for discs on the left,
    ``sense`` +1); ``-inf`` where no such tangent exists. As :func:`tangent`, for many discs:
    both signs of the normal at once (row 0 the first that :func:`tangent` tries), each
    element by the same operations as there, the first sign that runs forwards taken.
    """
    ca, ra, sa, _ = start
    offset = centres - ca
    dist = np.abs(offset)
    sr = sense * radii
    k = sr - sa * ra
    with np.errstate(divide='ignore', invalid='ignore'):
        # np.clip(k / dist, -1, 1) without its wrapper: the same values, NaN kept.
        beta = np.arccos(np.minimum(np.maximum(k / dist, -1.0), 1.0))
    base = np.arctan2(offset.imag, offset.real)                  # np.angle(offset)
    unit = ahead / abs(ahead) if ahead != 0 else 1.0 + 0j
    n = np.exp(1j * (base + _SIGNS * beta))                     # shape (2, D)
    u = -1j * n
    forward = (((centres - sr * n) - (ca - sa * ra * n)) * u.conjugate()).real >= 0.0
    exists = (dist > np.abs(k)) & (dist > 0.0)
    turn = np.where(forward[0], u[0], u[1]) * unit.conjugate()
    turns = -sense * np.arctan2(turn.imag, turn.real)              # np.angle(turn)
    out: npt.NDArray[np.float64] = np.where(exists & (forward[0] | forward[1]), turns,
                                            -np.inf)
    return out


def tangent(a: Anchor, b: Anchor) -> Optional[Tuple[complex, complex]]:
    """
    Return the points where the string leaves ``a`` and reaches ``b`` on their common tangent.

    With ``u`` the direction of the tangent, the string leaves ``a`` at ``c_a - s_a R_a i u``
    and reaches ``b`` at ``c_b - s_b R_b i u`` (the centre of a disc taken with sense +1
    lies to the left of the direction of travel). The normal ``n = i u`` then satisfies
    ``(c_b - c_a) . n = s_b R_b - s_a R_a``, a cosine that fixes ``n`` up to one sign, and
    that sign is the one that makes the string run forwards along ``u``.

    Parameters
    ----------
    a, b : Anchor
        The two anchors.

    Returns
    -------
    (complex, complex) or None
        Departure and arrival points, ``None`` when no such tangent exists (discs that
        overlap too much for a crossing tangent, or a point inside a disc).

    """
    ca, ra, sa, _ = a
    cb, rb, sb, _ = b
    d = cb - ca
    dist = abs(d)
    k = sb * rb - sa * ra
    if dist < abs(k) or dist == 0.0:
        return None
    base = _phase(d)
    beta = math.acos(max(-1.0, min(1.0, k / dist)))
    for sign in (1.0, -1.0):
        n = cmath.rect(1.0, base + sign * beta)
        u = -1j * n
        start = ca - sa * ra * n
        end = cb - sb * rb * n
        if ((end - start) * u.conjugate()).real >= 0.0:
            return start, end
    return None


def _phase(z: complex) -> float:
    """
    Angle of ``z`` in rad, in (-pi, pi]: :func:`cmath.phase` without its underflow error.

    ``cmath.phase`` raises :class:`OverflowError` where the angle is subnormal (a goal at
    ``y = 5e-324``); :func:`math.atan2` returns the same angle for every other ``z``.
    """
    return math.atan2(z.imag, z.real)


def _turn(incoming: complex, outgoing: complex) -> float:
    """Signed angle in rad from one direction to the next, in (-pi, pi]."""
    return _phase(outgoing * incoming.conjugate())


def _disc(index: DiscIndex, i: int, sense: int) -> Anchor:
    return (complex(index.centres[i]), float(index.radii[i]), sense, i)


def _seed_anchors(vertices: Sequence[complex], index: DiscIndex,
                  deadline: Optional[Callable[[], None]] = None) -> List[Anchor]:
    """
    Read the anchors of a clear polyline: what each bend wraps, and in which sense.

    A bend ``v_k`` wraps the inflated disc that cuts the shortcut ``v_{k-1} -> v_{k+1}``
    deepest: the legs of the bend keep clear of it, so it pokes into the bend's triangle
    from the shortcut and the string goes round it in the sense of the bend. A bend whose
    shortcut no disc cuts wraps nothing and is dropped. ``deadline`` is called every
    :data:`CHECK_EVERY` bends.
    """
    anchors: List[Anchor] = [(vertices[0], 0.0, 0, -1)]
    for k in range(1, len(vertices) - 1):
        if deadline is not None and k % CHECK_EVERY == 1:
            deadline()
        before, here, after = vertices[k - 1], vertices[k], vertices[k + 1]
        turn = _turn(here - before, after - here)
        cut = index.deepest((before, after), ()) if turn != 0.0 else None
        if cut is not None and anchors[-1][3] != cut[1]:
            anchors.append(_disc(index, cut[1], 1 if turn > 0.0 else -1))
    anchors.append((vertices[-1], 0.0, 0, -2))
    return anchors


def _seed_sides(vertices: Sequence[complex], centres: npt.NDArray[np.complex128]
                ) -> npt.NDArray[np.int64]:
    """Sense in which the seed polyline passes each centre: +1 where it lies on its left."""
    nearest = np.argmin(_piece_distances(vertices, centres), axis=0)   # first of the nearest
    points = np.array(vertices, dtype=np.complex128)
    delta = points[1:] - points[:-1]
    cross = ((centres - points[:-1][nearest]) * delta[nearest].conjugate()).imag
    return np.where(cross > 0.0, 1, -1)


class _SeedSides:
    """
    :func:`_seed_sides` of the discs of one pull, each measured once and then remembered.

    A disc's side is its own column of the pieces' distances (its nearest piece and the sign
    of one cross product), so measuring it alone or among others gives the same value.
    """

    def __init__(self, vertices: Sequence[complex], centres: npt.NDArray[np.complex128]
                 ) -> None:
        self.vertices = vertices
        self.centres = centres
        self.known = np.zeros(len(centres), dtype=np.int64)     # 0: not measured yet

    def of(self, discs: npt.NDArray[np.intp]) -> npt.NDArray[np.int64]:
        """Return the seed's side (+1 or -1) of each of ``discs`` (distinct indices)."""
        out = self.known[discs]
        missing = out == 0
        if missing.any():
            new = discs[missing]
            out[missing] = self.known[new] = _seed_sides(self.vertices, self.centres[new])
        return out


def _wrap(anchors: List[Anchor], k: int, a: complex, b: complex, index: DiscIndex,
          sides: _SeedSides, deadline: Optional[Callable[[], None]] = None
          ) -> Optional[Tuple[float, int, int]]:
    """
    Return the disc to wrap where the tangent ``a -> b`` of anchors ``k, k + 1`` is cut.

    For chains of discs: the depth of the deepest cut in m, the disc and its sense
    (``None`` when nothing cuts).

    Each cutting disc takes the sense that :func:`taut_path` gives a disc on a tangent (the
    seed's side, or an overlapping neighbour's). Among the discs of the deepest's sense, the
    one whose tangent from anchor ``k`` turns farthest from ``a -> b`` is taken (of discs
    in line, turning alike within :data:`TURN_TIE`, the farthest from the anchor). While a
    disc of that sense within :data:`WRAP_BAND` of the line of the tangent from the anchor to
    it (on to abreast of ``b``) turns farther still, the one that turns farthest is taken
    instead (gift wrapping from the anchor, :data:`WRAP_TURNS` times at most, ``deadline``
    called every :data:`CHECK_EVERY` of them). On a chain
    (a map's cells along a wall) that is the disc the string pulled from the anchor touches,
    where the deepest, or the first choice, would leave the next tangent cut by its
    neighbours, the anchor slack, and the string creeping along the chain a cell a round.
    """
    start, end = anchors[k], anchors[k + 1]
    discs, depth = index.cuts((a, b), (start[3], end[3]))
    if len(discs) == 0:
        return None
    senses = _senses(discs, index, (end, start), sides)
    deepest = int(np.argmax(depth))
    sense = int(senses[deepest])
    pick = discs[senses == sense]
    found = _farthest_turn(start, pick, index, sense, b - a)
    if found is None:
        return float(depth[deepest]), int(discs[deepest]), sense
    first, top = found
    for turn in range(WRAP_TURNS):
        if deadline is not None and turn % CHECK_EVERY == CHECK_EVERY - 1:
            deadline()
        leg = tangent(start, _disc(index, first, sense))
        if leg is None or leg[1] == leg[0]:
            break
        # The tangent's line on to abreast of the cut tangent's end: a disc beyond the
        # contact near the line there may turn the string farther (a wall bending away).
        run = leg[1] - leg[0]
        along = ((b - leg[0]) * run.conjugate()).real / abs(run)
        reach = leg[0] + run * max(1.0, along / abs(run))
        more = _within(index, leg[0], reach, WRAP_BAND * index.reach,
                       (start[3], end[3], first))
        if len(more):
            more = more[_senses(more, index, (end, start), sides) == sense]
        found = _farthest_turn(start, more, index, sense, b - a) if len(more) else None
        if found is None or not found[1] > top + TURN_TIE:
            break
        first, top = found
    return float(depth[deepest]), first, sense


def _within(index: DiscIndex, a: complex, b: complex, extra: float, skip: Tuple[int, ...]
            ) -> npt.NDArray[np.intp]:
    """Return the discs within ``extra`` m of ``a -> b`` beyond their radius, but ``skip``."""
    pad = complex(extra, extra)
    low = complex(min(a.real, b.real), min(a.imag, b.imag)) - pad
    high = complex(max(a.real, b.real), max(a.imag, b.imag)) + pad
    near = index.near((low, high))
    if len(near) == 0:
        return near
    gap = segment_distances(a, b, index.centres[near]) - index.radii[near]
    keep = gap < extra
    for k in skip:
        keep &= near != k
    return near[keep]


def _senses(discs: npt.NDArray[np.intp], index: DiscIndex, neighbours: Sequence[Anchor],
            sides: _SeedSides) -> npt.NDArray[np.int64]:
    """Sense of each disc on a tangent: the seed's side, or the first overlapping neighbour's."""
    senses = sides.of(discs)
    if not any(neighbour[2] for neighbour in neighbours):
        return senses
    centres, radii = index.centres[discs], index.radii[discs]
    for neighbour in neighbours:                   # the first that overlaps decides
        if neighbour[2]:
            senses = np.where(np.abs(neighbour[0] - centres) < neighbour[1] + radii,
                              neighbour[2], senses)
    return senses


def _farthest_turn(start: Anchor, discs: npt.NDArray[np.intp], index: DiscIndex, sense: int,
                   ahead: complex) -> Optional[Tuple[int, float]]:
    """
    Return the disc whose tangent from ``start`` turns farthest from ``ahead``, and the turn.

    Of discs in line, turning alike within :data:`TURN_TIE`, the farthest from ``start``;
    ``None`` where no disc has such a tangent.
    """
    centres = index.centres[discs]
    turns = _tangent_turns(start, centres, index.radii[discs], sense, ahead)
    top = float(turns.max())
    if not math.isfinite(top):
        return None
    # Discs in line (a straight wall) turn alike: the string leaves the line at its far end.
    ties = np.flatnonzero(turns >= top - TURN_TIE)
    best = ties[int(np.argmax(np.abs(centres[ties] - start[0])))] if len(ties) > 1 else ties[0]
    return int(discs[best]), float(turns[best])


def _legs(anchors: List[Anchor],
          known: Dict[Tuple[int, int, int, int], Optional[Tuple[complex, complex]]]
          ) -> Optional[List[Tuple[complex, complex]]]:
    """
    Return the tangents between consecutive anchors, ``None`` where one does not exist.

    ``known`` remembers the tangents of the pull by the anchors' discs and senses (an anchor
    is its disc and sense: its centre and radius are the disc's), so that a round computes
    only the tangents of the anchors it added or dropped.
    """
    legs = []
    for a, b in zip(anchors, anchors[1:]):
        key = (a[3], a[2], b[3], b[2])
        if key in known:
            leg = known[key]
        else:
            leg = known[key] = tangent(a, b)
        if leg is None:
            return None
        legs.append(leg)
    return legs


def _slack(anchors: List[Anchor], legs: List[Tuple[complex, complex]], k: int,
           bends: Dict[Tuple[int, ...], bool]) -> bool:
    """
    Whether the string bends at anchor ``k`` against its sense (the anchor is slack).

    ``bends`` remembers the answer by the discs and senses of anchors ``k - 1, k, k + 1``,
    which fix the two legs (see :func:`_legs`).
    """
    before, here, after = anchors[k - 1], anchors[k], anchors[k + 1]
    key = (before[3], before[2], here[3], here[2], after[3], after[2])
    if key not in bends:
        bends[key] = here[2] * _turn(legs[k - 1][1] - legs[k - 1][0],
                                     legs[k][1] - legs[k][0]) < -1e-12
    return bends[key]


def _arc(anchor: Anchor, arrive: complex, leave: complex) -> List[complex]:
    """Vertices of the circumscribed polyline from ``arrive`` to ``leave`` round ``anchor``."""
    centre, radius, sense, _ = anchor
    a0 = _phase(arrive - centre)
    sweep = (sense * (_phase(leave - centre) - a0)) % (2.0 * math.pi)
    if sweep < 1e-12:
        return [arrive]
    pieces = max(1, math.ceil(sweep / ARC_STEP))
    delta = sweep / pieces
    out = radius / math.cos(0.5 * delta)
    return [centre + cmath.rect(out, a0 + sense * (j + 0.5) * delta) for j in range(pieces)]


def taut_path(vertices: Sequence[complex], discs: Sequence[Tuple[complex, float]],
              margin: float, deadline: Optional[Callable[[], None]] = None,
              chains: bool = False) -> Optional[List[complex]]:
    """
    Pull a clear polyline tight round the discs it bends round (see the module docstring).

    Every round drops the discs the string no longer bends round in their sense, or else
    looks, for every tangent and every arc, for the disc that cuts it deepest: on a tangent in
    the sense in which the seed passes it (a disc that overlaps a neighbour in the sense of
    that neighbour: the two are wrapped together), on an arc in the arc's sense; the disc
    that cuts deepest of all is added, one a round. A tangent or arc between the same
    anchors is tested once.

    Parameters
    ----------
    vertices : sequence of complex
        A polyline from start to goal (m) whose segments keep ``margin`` from the discs.
    discs : sequence of (complex, float)
        Obstacles that matter: centres and radii in m (not inflated; :func:`disc_arrays`).
    margin : float
        ``safety_margin`` in m.
    deadline : callable, optional
        Called every round; raises to stop.
    chains : bool
        The discs form chains (the cells of a map): a tangent that is cut wraps the disc
        that :func:`_wrap` picks rather than the deepest, so that the string
        reaches its contact on a chain in one round instead of creeping along it a cell a
        round. The result is the same taut string where both settle.

    Returns
    -------
    list of complex or None
        The vertices of the taut path, first and last those of ``vertices``; ``None`` when
        the construction does not settle (the caller keeps what it had). The caller checks
        the result with the contract's own test.

    """
    if len(vertices) <= 2:
        return list(vertices)
    centres, radii = disc_arrays(discs)
    radii = radii + margin
    # The slack, where the start and the goal leave room for it (the goal may lie on the
    # margin itself).
    room = np.minimum(np.abs(centres - vertices[0]), np.abs(centres - vertices[-1])) - radii
    radii += np.clip(room, 0.0, CLEARANCE_SLACK)
    index = DiscIndex(centres, radii)
    sides = _SeedSides(vertices, centres)
    anchors = _seed_anchors(vertices, index, deadline)
    tested: Dict[Tuple[Tuple[int, int], ...], Optional[Tuple[Any, ...]]] = {}
    known: Dict[Tuple[int, int, int, int], Optional[Tuple[complex, complex]]] = {}
    bends: Dict[Tuple[int, ...], bool] = {}
    for _ in range(MAX_ROUNDS):
        if deadline is not None:
            deadline()
        legs = _legs(anchors, known)
        if legs is None:
            return None
        slack = [k for k in range(1, len(anchors) - 1) if _slack(anchors, legs, k, bends)]
        if slack:
            for k in reversed(slack):
                del anchors[k]
            continue
        cut = _deepest_cut(anchors, legs, index, tested, sides if chains else None, deadline)
        if cut is None:
            out = [vertices[0]]
            for k in range(1, len(anchors) - 1):
                out.extend(_arc(anchors[k], legs[k - 1][1], legs[k][0]))
            out.append(vertices[-1])
            return out
        position, disc, sense = cut
        if sense == 0:
            sense = int(_seed_sides(vertices, centres[disc:disc + 1])[0])
            for neighbour in (anchors[position - 1], anchors[position]):
                if neighbour[2] and abs(neighbour[0] - centres[disc]) < (
                        neighbour[1] + radii[disc]):
                    sense = neighbour[2]          # overlapping discs: wrapped together
                    break
        anchors.insert(position, _disc(index, disc, sense))
    return None


def _deepest_cut(anchors: List[Anchor], legs: List[Tuple[complex, complex]],
                 index: DiscIndex,
                 tested: Dict[Tuple[Tuple[int, int], ...], Optional[Tuple[Any, ...]]],
                 sides: Optional[_SeedSides] = None,
                 deadline: Optional[Callable[[], None]] = None) -> Optional[Tuple[int, int, int]]:
    """
    Return the disc that cuts a tangent or an arc deepest: (position, disc index, sense).

    The sense is 0 for a tangent (to be decided by the caller) and the arc's for an arc;
    ``None`` when nothing is cut. Given the seed's ``sides`` (chains of discs), the disc
    of a tangent and its sense are those of :func:`_wrap` (its depth that of the deepest).
    ``deadline`` is called every :data:`CHECK_EVERY` tangents or arcs tested.
    """
    best: Optional[Tuple[float, int, int, int]] = None
    keys = [(a[3], a[2]) for a in anchors]
    key: Tuple[Tuple[int, int], ...]
    for k, (a, b) in enumerate(legs):
        key = (keys[k], keys[k + 1])
        if key not in tested:
            if deadline is not None and len(tested) % CHECK_EVERY == 0:
                deadline()
            tested[key] = (
                _wrap(anchors, k, a, b, index, sides, deadline) if sides is not None
                else index.deepest((a, b), (anchors[k][3], anchors[k + 1][3])))
        hit = tested[key]
        if hit is not None and (best is None or hit[0] > best[0]):
            best = (hit[0], k + 1, hit[1], hit[2] if len(hit) > 2 else 0)
    for k in range(1, len(anchors) - 1):
        key = (keys[k - 1], keys[k], keys[k + 1])
        arrive, leave = legs[k - 1][1], legs[k][0]
        if key not in tested:
            if deadline is not None and len(tested) % CHECK_EVERY == 0:
                deadline()
            tested[key] = index.deepest([arrive] + _arc(anchors[k], arrive, leave) + [leave],
                                        (anchors[k][3],))
        hit = tested[key]
        if hit is not None and (best is None or hit[0] > best[0]):
            # A disc over the arc: wrapped in the same sense, before or after this one.
            centre, _, sense, _ = anchors[k]
            start = _phase(arrive - centre)
            sweep = (sense * (_phase(leave - centre) - start)) % (2.0 * math.pi)
            where = (sense * (_phase(index.centres[hit[1]] - centre) - start)) \
                % (2.0 * math.pi)
            best = (hit[0], k if where < 0.5 * sweep else k + 1, hit[1], sense)
    return None if best is None else best[1:]
