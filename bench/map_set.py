"""
The seeded map set of issue 10's benchmark: indoor maps with start/goal pairs and references.

Maps (``nav_msgs/OccupancyGrid`` values drawn in code, every one seeded)
-------------------------------------------------------------------------
``office``
    :func:`apf_dwa_planner.tools.maps.office` floors of 30 x 20, 40 x 30 and 50 x 40 m at
    0.03 to 0.05 m (rooms on both sides of a corridor, a door each, furniture and clutter).
``warehouse``
    :func:`warehouse` below: blocks of double racks along y with aisles between them,
    cross aisles and a loading dock, racks with pass-throughs, dead-end aisles, pallets and
    pillars; 40 x 30 and 50 x 40 m, and the issue's 1,000 x 1,700 cell map (30 x 51 m at
    0.03 m).
``maze``
    :func:`apf_dwa_planner.tools.maps.maze` of 30 x 24 m: 15 x 12 rooms of 2 m at 0.04 m and
    10 x 8 rooms of 3 m at 0.05 m (corridors 1.85 and 2.85 m wide). Finer mazes are left out
    because the grid reference's pulling grows with the square of a winding path's cells
    (several seconds a pair at 0.03 m).
``closed``
    Maps with a closed room: :func:`apf_dwa_planner.tools.maps.closed_room` (12 x 10 m)
    and an office with a walled room without a door (:func:`office_with_closed_room`).

Pairs
-----
Per map, seeded start/goal pairs on free space: cell centres (jittered within the cell)
whose cell keeps ``safety_margin`` plus one cell from every occupied cell's square and from
the map's edge, the extra cell covering the jitter and the planner's model of a cell as the
disc round its square (which reaches (sqrt(2) - 1) / 2 of a cell beyond the square), so
that every drawn point is a valid start for the planner. Start and goal lie at least 2 m
apart. *Random* pairs are drawn anywhere; *far* pairs have the start in the first and the
goal in the last fifth of the map's longer side (or the other way round); *closed* pairs (on
maps with a closed room) join a point inside the room (the cells connected to the room's
centre) to one outside it, both ways. Whether a pair is reachable, and the reference
length, come from the grid reference (:func:`apf_dwa_planner.tools.grid_reference.
shortest_on_map` with ``clearance = safety_margin``), never from the planner.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import List, Optional, Sequence, Tuple

from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.tools import maps
from apf_dwa_planner.tools.grid_reference import GridReference
from apf_dwa_planner.tools.grid_reference import inflated_free
from apf_dwa_planner.tools.grid_reference import shortest_on_map
from common import Progress
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

MARGIN = PlannerConfig().safety_margin
"""The planner's default ``safety_margin`` (m): the clearance of the pairs and the reference."""

MIN_SEPARATION = 2.0
"""Least distance in m between the start and the goal of a pair."""

Point = Tuple[float, float]


class Sketch(maps.Canvas):
    """
    A :class:`~apf_dwa_planner.tools.maps.Canvas` that draws by slices, for large maps.

    The same cells as the canvas (those whose centres lie in the shape), without its
    full-map coordinate arrays: a box costs its own cells, not the map's.
    """

    def __init__(self, width: float, height: float, resolution: float, fill: int = 0,
                 values: Optional[np.ndarray] = None) -> None:
        self.resolution = resolution
        if values is not None:
            self.values = np.array(values, dtype=np.int8)
        else:
            self.values = np.full((int(round(height / resolution)),
                                   int(round(width / resolution))), fill, dtype=np.int8)

    def _span(self, lo: float, hi: float, count: int) -> slice:
        """Return the indices k, 0 <= k < count, whose centres (k + 0.5) h lie in [lo, hi]."""
        h = self.resolution
        first = max(int(math.ceil(min(lo, hi) / h - 0.5 - 1e-9)), 0)
        last = min(int(math.floor(max(lo, hi) / h - 0.5 + 1e-9)), count - 1)
        return slice(first, max(first, last + 1))

    def box(self, x0: float, y0: float, x1: float, y1: float, value: int = 100) -> None:
        """Set the cells whose centres lie in the rectangle [x0, x1] x [y0, y1] (m)."""
        rows, cols = self.values.shape
        self.values[self._span(y0, y1, rows), self._span(x0, x1, cols)] = value

    def _window(self, x: float, y: float, r: float
                ) -> Tuple[slice, slice, np.ndarray]:
        rows, cols = self.values.shape
        sr, sc = self._span(y - r, y + r, rows), self._span(x - r, x + r, cols)
        h = self.resolution
        ys = (np.arange(sr.start, sr.stop) + 0.5) * h
        xs = (np.arange(sc.start, sc.stop) + 0.5) * h
        return sr, sc, np.hypot(xs[None, :] - x, ys[:, None] - y) <= r

    def disc(self, x: float, y: float, r: float, value: int = 100) -> None:
        """Set the cells whose centres lie in the disc of radius ``r`` at (x, y) (m)."""
        sr, sc, inside = self._window(x, y, r)
        self.values[sr, sc][inside] = value

    def occupied_within(self, x: float, y: float, r: float) -> bool:
        """Whether an occupied cell's centre lies within ``r`` m of (x, y)."""
        sr, sc, inside = self._window(x, y, r)
        return bool((self.values[sr, sc][inside] == maps.OCCUPIED).any())


def warehouse(seed: int = 0, width: float = 40.0, height: float = 30.0,
              resolution: float = 0.05, wall: float = 0.15) -> maps.MapScene:
    """
    Draw a warehouse: blocks of racks with aisles, cross aisles, a dock, pallets and pillars.

    A 4 m loading dock runs along the bottom. Above it, blocks of double racks (1 m deep,
    7 to 11 m long, along y) stand in rows separated by cross aisles of 2.5 to 3.5 m; the
    aisles between racks are 1.5 to 2.2 m wide (one width per block). About a quarter of the
    racks have a 1.2 m pass-through, about a fifth of the aisles are closed at one end (dead
    ends). Pallets (1.2 x 0.8 m) stand in the dock and the cross aisles, pillars (0.4 m
    square) every 10 m along the cross aisles. Start and goal: the dock's left end and the
    top right corner.
    """
    rng = np.random.default_rng(seed)
    canvas = Sketch(width, height, resolution)
    canvas.walls(wall)
    dock, rack = 4.0, 1.0
    y = dock
    cross_aisles: List[Tuple[float, float]] = [(wall, dock)]
    while True:
        length = float(rng.uniform(7.0, 11.0))
        if y + length > height - 2.5:
            break
        aisle = float(rng.uniform(1.5, 2.2))
        x = 1.5
        while x + rack <= width - 1.5:
            if rng.random() < 0.25:                       # a pass-through
                cut = float(rng.uniform(y + 1.5, y + length - 2.7))
                canvas.box(x, y, x + rack, cut)
                canvas.box(x, cut + 1.2, x + rack, y + length)
            else:
                canvas.box(x, y, x + rack, y + length)
            right = x + rack + aisle
            if right + rack <= width - 1.5 and rng.random() < 0.2:      # a dead end
                end = y if rng.random() < 0.5 else y + length - 0.3
                canvas.box(x + rack, end, right, end + 0.3)
            x = right + rack
        gap = float(rng.uniform(2.5, 3.5))
        cross_aisles.append((y + length, min(y + length + gap, height - wall)))
        y += length + gap
    for y0, y1 in cross_aisles:
        if y1 - y0 < 2.0:
            continue
        for px in np.arange(10.0, width - 1.0, 10.0):
            py = 0.5 * (y0 + y1)
            canvas.box(px - 0.2, py - 0.2, px + 0.2, py + 0.2)
        for _ in range(int(rng.integers(1, 4)) + int(width // 15)):
            px = float(rng.uniform(1.0, width - 2.2))
            py = float(rng.uniform(y0 + 0.3, max(y0 + 0.3, y1 - 1.1)))
            if rng.random() < 0.5:
                canvas.box(px, py, px + 1.2, py + 0.8)
            else:
                canvas.box(px, py, px + 0.8, py + 1.2)
    h = resolution
    return maps.MapScene(f'warehouse_{seed}_{width:g}x{height:g}_{h:g}', canvas.values, h,
                         (1.0, 1.0), (width - 1.0, height - 1.0))


def office_with_closed_room(seed: int = 0, width: float = 30.0, height: float = 20.0,
                            resolution: float = 0.05, wall: float = 0.15
                            ) -> Tuple[maps.MapScene, Point]:
    """
    Draw :func:`~apf_dwa_planner.tools.maps.office` with a 4 x 3.5 m walled room, no door.

    The room stands in the upper row of rooms, 1.5 m above the corridor wall; whatever was
    there is cleared first. Returns the map and the room's centre.
    """
    base = maps.office(seed, width, height, resolution, wall)
    canvas = Sketch(width, height, resolution, values=base.values)
    x0 = round(0.35 * width, 1)
    y0 = height / 2 + 1.0 + wall + 1.5
    x1, y1 = x0 + 4.0, y0 + 3.5
    canvas.box(x0, y0, x1, y1, 0)
    for box in ((x0, y0, x1, y0 + wall), (x0, y1 - wall, x1, y1), (x0, y0, x0 + wall, y1),
                (x1 - wall, y0, x1, y1)):
        canvas.box(*box)
    centre = (0.5 * (x0 + x1), 0.5 * (y0 + y1))
    return (maps.MapScene(f'office_closed_{seed}_{width:g}x{height:g}_{resolution:g}',
                          canvas.values, resolution, base.start, centre), centre)


@dataclass(frozen=True)
class MapSpec:
    """
    One map of the set: how to draw it and how many pairs to draw on it.

    Attributes
    ----------
    kind : str
        ``office``, ``warehouse``, ``maze`` or ``closed``.
    name : str
        Identifier (size and resolution in it).
    random, far, closed : int
        Pairs of each kind (see the module docstring).

    """

    kind: str
    name: str
    args: Tuple[float, ...]
    random: int
    far: int
    closed: int = 0


@dataclass
class BenchMap:
    """
    A drawn map with its occupancy, the free cells pairs are drawn from and its pairs.

    Attributes
    ----------
    spec : MapSpec
        What was drawn.
    scene : MapScene
        The values, resolution and the generator's own start and goal.
    occupancy : OccupancyMap
        The map as the planner reads it (default threshold, unknown as obstacle).
    pocket : ndarray of bool or None
        The drawable cells inside the closed room (closed maps only).
    pairs : list of MapPair
        Filled by :func:`draw_pairs`.

    """

    spec: MapSpec
    scene: maps.MapScene
    occupancy: OccupancyMap
    pocket: Optional[np.ndarray]
    pairs: List['MapPair']

    @property
    def size_m(self) -> Tuple[float, float]:
        """Width and height in m."""
        rows, cols = self.occupancy.shape
        return cols * self.scene.resolution, rows * self.scene.resolution


@dataclass(frozen=True)
class MapPair:
    """
    A start/goal pair on a map with the grid reference's verdict.

    Attributes
    ----------
    name : str
        ``<map>/<kind><index>``.
    kind : str
        ``random``, ``far`` or ``closed``.
    reference : GridReference
        Reference path and length (``inf`` when unreachable).
    reachable : bool
        Whether the grid reference joins start and goal (``reference.reachable``).

    """

    name: str
    kind: str
    start: Point
    goal: Point
    reference: GridReference
    reachable: bool


def specs(quick: bool = False) -> List[MapSpec]:
    """Return the maps of the set: the full set, or three small ones with ``quick``."""
    if quick:
        return [MapSpec('office', 'office_0_20x15_0.05', (0, 20.0, 15.0, 0.05), 2, 1),
                MapSpec('maze', 'maze_8x6_0.05', (0.05, 8, 6, 2.0, 0), 1, 1),
                MapSpec('closed', 'closed_room_0.05', (0.05,), 0, 0, 2)]
    return [
        MapSpec('office', 'office_0_30x20_0.05', (0, 30.0, 20.0, 0.05), 15, 5),
        MapSpec('office', 'office_1_30x20_0.03', (1, 30.0, 20.0, 0.03), 15, 5),
        MapSpec('office', 'office_2_40x30_0.05', (2, 40.0, 30.0, 0.05), 15, 5),
        MapSpec('office', 'office_3_40x30_0.04', (3, 40.0, 30.0, 0.04), 15, 5),
        MapSpec('office', 'office_4_50x40_0.05', (4, 50.0, 40.0, 0.05), 15, 5),
        MapSpec('office', 'office_5_50x40_0.03', (5, 50.0, 40.0, 0.03), 15, 5),
        MapSpec('warehouse', 'warehouse_6_40x30_0.05', (6, 40.0, 30.0, 0.05), 15, 5),
        MapSpec('warehouse', 'warehouse_7_30x51_0.03', (7, 30.0, 51.0, 0.03), 15, 5),
        MapSpec('warehouse', 'warehouse_8_50x40_0.04', (8, 50.0, 40.0, 0.04), 15, 5),
        MapSpec('maze', 'maze_15x12_0.04', (0.04, 15, 12, 2.0, 9), 15, 5),
        MapSpec('maze', 'maze_10x8_0.05', (0.05, 10, 8, 3.0, 10), 15, 5),
        MapSpec('closed', 'office_closed_11_30x20_0.05', (11, 30.0, 20.0, 0.05), 4, 2, 10),
        MapSpec('closed', 'closed_room_0.05', (0.05,), 0, 0, 8),
    ]


def _flood(free: np.ndarray, seed_cell: Tuple[int, int], limit: int = 100_000) -> np.ndarray:
    """Return the cells of ``free`` 8-connected to ``seed_cell`` (a 3 x 3 window per round)."""
    region = np.zeros_like(free)
    region[seed_cell] = bool(free[seed_cell])
    for _ in range(limit):
        windows = sliding_window_view(np.pad(region, 1), (3, 3))
        grown = windows.any(axis=(2, 3)) & free
        if np.array_equal(grown, region):
            break
        region = grown
    return region


def draw_map(spec: MapSpec) -> BenchMap:
    """Draw the map of ``spec`` (and find the inside of its closed room)."""
    pocket_centre: Optional[Point] = None
    if spec.kind in ('office',):
        seed, width, height, h = spec.args
        scene = maps.office(int(seed), width, height, h)
    elif spec.kind == 'warehouse':
        seed, width, height, h = spec.args
        scene = warehouse(int(seed), width, height, h)
    elif spec.kind == 'maze':
        h, nx, ny, cell, seed = spec.args
        scene = maps.maze(h, (int(nx), int(ny)), cell, seed=int(seed))
    elif spec.name.startswith('closed_room'):
        scene = maps.closed_room(spec.args[0])
        pocket_centre = scene.goal
    else:
        seed, width, height, h = spec.args
        scene, pocket_centre = office_with_closed_room(int(seed), width, height, h)
    occupancy = scene.occupancy()
    pocket = None
    if pocket_centre is not None:
        free = drawable(occupancy)
        h = occupancy.resolution
        cell = (int(pocket_centre[1] / h), int(pocket_centre[0] / h))
        pocket = _flood(free, cell)
    return BenchMap(spec, scene, occupancy, pocket, [])


def drawable(occupancy: OccupancyMap, margin: float = MARGIN) -> np.ndarray:
    """Cells a start or goal may be drawn in: ``margin`` plus one cell clear (docstring)."""
    return inflated_free(occupancy, margin + occupancy.resolution)


def _point(rng: np.random.Generator, cells: np.ndarray, h: float) -> Point:
    """Draw a cell of the (K, 2) array of (row, col) ``cells``; return a point jittered in it."""
    row, col = cells[int(rng.integers(len(cells)))]
    jitter = rng.uniform(-0.45, 0.45, 2) * h
    return (float((col + 0.5) * h + jitter[0]), float((row + 0.5) * h + jitter[1]))


def _pair(rng: np.random.Generator, a: np.ndarray, b: np.ndarray, h: float,
          tries: int = 200) -> Optional[Tuple[Point, Point]]:
    """Draw a start from cells ``a`` and a goal from cells ``b`` at least 2 m apart."""
    if len(a) == 0 or len(b) == 0:
        return None
    for _ in range(tries):
        start, goal = _point(rng, a, h), _point(rng, b, h)
        if math.dist(start, goal) >= MIN_SEPARATION:
            return start, goal
    return None


def draw_pairs(bench_map: BenchMap, seed: int = 0) -> List[Tuple[str, Point, Point]]:
    """Draw the pairs of a map (seeded by ``seed`` and the map's name): (kind, start, goal)."""
    spec = bench_map.spec
    name_seed = sum(ord(c) * (i + 1) for i, c in enumerate(spec.name))
    rng = np.random.default_rng([seed, name_seed])
    grid = bench_map.occupancy
    h = grid.resolution
    free = drawable(grid)
    anywhere = np.argwhere(free if bench_map.pocket is None else free & ~bench_map.pocket)
    out: List[Tuple[str, Point, Point]] = []
    for _ in range(spec.random):
        pair = _pair(rng, anywhere, anywhere, h)
        if pair:
            out.append(('random', *pair))
    rows, cols = grid.shape
    axis, length = (1, cols) if cols >= rows else (0, rows)
    low = anywhere[anywhere[:, axis] < 0.2 * length]
    high = anywhere[anywhere[:, axis] >= 0.8 * length]
    for k in range(spec.far):
        pair = _pair(rng, low, high, h) if k % 2 == 0 else _pair(rng, high, low, h)
        if pair:
            out.append(('far', *pair))
    if bench_map.pocket is not None:
        inside = np.argwhere(free & bench_map.pocket)
        for k in range(spec.closed):
            ends = (anywhere, inside) if k % 2 == 0 else (inside, anywhere)
            pair = _pair(rng, *ends, h)
            if pair:
                out.append(('closed', *pair))
    return out


def build(quick: bool = False, seed: int = 0, verbose: bool = True,
          only: Optional[Sequence[MapSpec]] = None) -> List[BenchMap]:
    """
    Draw the maps and their pairs, and solve every pair with the grid reference.

    Parameters
    ----------
    quick : bool
        Three small maps instead of the full set.
    seed : int
        Base seed of the pairs (the maps have their own seeds in :func:`specs`).
    verbose : bool
        Print a progress line now and then.
    only : sequence of MapSpec, optional
        These maps instead of :func:`specs`.

    Returns
    -------
    list of BenchMap

    """
    chosen = list(only) if only is not None else specs(quick)
    drawn = [draw_map(spec) for spec in chosen]
    todo = [(m, kind, s, g) for m in drawn for kind, s, g in draw_pairs(m, seed)]
    progress = Progress('grid reference', len(todo)) if verbose else None
    counts = {id(m): 0 for m in drawn}
    for bench_map, kind, start, goal in todo:
        reference = shortest_on_map(bench_map.occupancy, start, goal, MARGIN)
        counts[id(bench_map)] += 1
        bench_map.pairs.append(MapPair(f'{bench_map.spec.name}/{kind}'
                                       f'{counts[id(bench_map)]}', kind, start, goal,
                                       reference, reference.reachable))
        if progress is not None:
            progress.step()
    return drawn
