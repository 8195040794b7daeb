"""
The unsolvable scenes of the benchmark set: rings round the goal or the start, and walls.

Each is a scene the reference solver proves to have no path that keeps ``safety_margin``
(0.2 m) from the obstacles: the goal enclosed by a closed ring of discs, the start enclosed
by a ring (several ring sizes, rings with surface gaps narrower than twice the margin, rings
of small discs, a ring amid random clutter; each bounded and unbounded), and walls of discs
from world border to border between start and goal (bounded only: without bounds a wall can
be walked round). :mod:`scene_set` checks every one with the reference when it builds the
set.
"""

from __future__ import annotations

import math
from typing import Dict, Sequence, Tuple

from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.tools.scenes import PAPER_WORLD
from apf_dwa_planner.tools.scenes import random_scene
from apf_dwa_planner.tools.scenes import Scene
import numpy as np


def ring(centre: Sequence[float], ring_radius: float, radius: float, gap: float
         ) -> FloatArray:
    """
    Return discs of ``radius`` evenly on a circle, at most ``gap`` apart surface to surface.

    Parameters
    ----------
    centre : sequence of float
        Centre (x, y) of the ring in m.
    ring_radius : float
        Radius in m of the circle through the disc centres.
    radius : float
        Disc radius in m.
    gap : float
        Largest free gap in m between neighbouring discs (0 for touching discs).

    Returns
    -------
    ndarray, shape (N, 3)

    """
    n = max(3, math.ceil(math.pi / math.asin(min(1.0, (2 * radius + gap) / (2 * ring_radius)))))
    a = np.arange(n) * 2.0 * math.pi / n
    return np.column_stack([centre[0] + ring_radius * np.cos(a),
                            centre[1] + ring_radius * np.sin(a), np.full(n, radius)])


def chain(polyline: Sequence[Sequence[float]], radii: Sequence[float], gap: float
          ) -> FloatArray:
    """
    Return discs along ``polyline``, neighbours at most ``gap`` apart surface to surface.

    The discs take the radii of ``radii`` in turn; the centres are placed along the polyline
    at arc-length spacing ``r_i + r_j + gap``, so the straight gap is at most ``gap``. The
    first centre is the polyline's first vertex, the last one its last vertex.

    Parameters
    ----------
    polyline : sequence of (x, y)
        Vertices in m.
    radii : sequence of float
        Radii in m, cycled.
    gap : float
        Largest surface gap in m.

    Returns
    -------
    ndarray, shape (N, 3)

    """
    pts = np.asarray(polyline, dtype=float)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    arcs = [0.0]
    k = 0
    while True:
        step = radii[k % len(radii)] + radii[(k + 1) % len(radii)] + gap
        if arcs[-1] + step >= total:
            break
        arcs.append(arcs[-1] + step)
        k += 1
    arcs.append(total)
    xs = np.interp(arcs, cum, pts[:, 0])
    ys = np.interp(arcs, cum, pts[:, 1])
    rs = [radii[i % len(radii)] for i in range(len(arcs))]
    return np.column_stack([xs, ys, rs])


def unsolvable_scenes(seed: int) -> Dict[str, Scene]:
    """
    Return every unsolvable variant by name (see the module docstring).

    Parameters
    ----------
    seed : int
        Base seed of the scene set (the clutter and the zigzag radii depend on it).

    Returns
    -------
    dict of str to Scene
        In a fixed order: rings round the goal, then round the start, then walls.

    """
    world = PAPER_WORLD
    out: Dict[str, Scene] = {}

    def add(name: str, description: str, start: Sequence[float], goal: Sequence[float],
            obstacles: FloatArray, bounded: Tuple[bool, ...] = (False, True)) -> None:
        for b in bounded:
            full = name + ('_bounded' if b else '')
            out[full] = Scene(full, description, start=start, goal=goal, obstacles=obstacles,
                              world_bounds=world if b else ())

    rng = np.random.default_rng(seed * 100000 + 90000)
    for end in ('goal', 'start'):
        start, goal = ((1.0, 5.0), (6.5, 5.0)) if end == 'goal' else ((3.5, 5.0), (9.0, 5.0))
        centre = goal if end == 'goal' else start
        for ring_radius, radius, gap in ((1.0, 0.5, 0.0), (1.5, 0.5, 0.3), (2.5, 0.5, 0.1),
                                         (1.2, 0.2, 0.3)):
            add(f'{end}_ring_R{ring_radius:g}_r{radius:g}_gap{gap:g}',
                f'The {end} enclosed by a ring of radius {ring_radius:g} m of discs r = '
                f'{radius:g} m, surface gaps <= {gap:g} m', start, goal,
                ring(centre, ring_radius, radius, gap))
        # A ring round the corner of a random scene: with bounds the ring and the border
        # close it together.
        clutter = random_scene(seed * 100000 + 90000 + (end == 'start'), n_obstacles=15)
        corner = clutter.goal if end == 'goal' else clutter.start
        closing = ring(corner, 1.5, 0.5, 0.2)
        far = np.hypot(clutter.obstacles[:, 0] - corner[0],
                       clutter.obstacles[:, 1] - corner[1]) > 2.5
        add(f'{end}_ring_clutter', f'The {end} in a corner enclosed by a ring amid 15 random '
            f'discs', clutter.start, clutter.goal,
            np.vstack([clutter.obstacles[far], closing]))
    walls = [
        ('wall_straight', 'A straight wall of touching discs r = 0.5 m at x = 5 m',
         (1.0, 5.0), (9.0, 5.0), chain([(5.0, 0.0), (5.0, 10.0)], [0.5], 0.0)),
        ('wall_straight_gaps', 'A straight wall at x = 5 m with 0.3 m gaps (< 2 x margin)',
         (1.0, 5.0), (9.0, 5.0), chain([(5.0, 0.0), (5.0, 10.0)], [0.5], 0.3)),
        ('wall_diagonal', 'A diagonal wall from (0, 10) to (10, 0) across the corner-to-'
         'corner line', (0.5, 0.5), (9.5, 9.5),
         chain([(0.0, 10.0), (10.0, 0.0)], [0.5], 0.1)),
        ('wall_zigzag', 'A zigzag wall of discs r = 0.3..0.7 m with gaps of 0.25 m',
         (1.0, 5.0), (9.0, 5.0),
         chain([(4.0, 0.0), (6.0, 2.5), (4.0, 5.0), (6.0, 7.5), (4.0, 10.0)],
               list(rng.uniform(0.3, 0.7, 7)), 0.25)),
    ]
    for name, description, start, goal, obstacles in walls:
        add(name, description, start, goal, obstacles, bounded=(True,))
    return out
