"""
Occupancy maps drawn in code, for the tests, the demo and the benchmarks.

Every map is an ``(rows, cols)`` array of ``nav_msgs/OccupancyGrid`` values (100 occupied,
0 free, -1 unknown; row 0 at the origin) with its resolution, seeded where it is random.
Walls are ``wall`` m thick; doors and gaps are at least ``door`` m wide.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import List, Tuple

from apf_dwa_planner.core.grid import ValueGrid
import numpy as np
import numpy.typing as npt

Int8Array = npt.NDArray[np.int8]

OCCUPIED = np.int8(100)
FREE = np.int8(0)
UNKNOWN = np.int8(-1)


@dataclass(frozen=True)
class MapScene(ValueGrid):
    """
    A map with a start and a goal.

    ``name`` identifies it; ``values`` are its OccupancyGrid values (int8, shape (rows,
    cols), row 0 at the origin), ``resolution`` the cell side in m, ``start`` and ``goal``
    world points in m, ``origin`` the map's pose (x, y, yaw).
    """

    name: str
    values: Int8Array
    resolution: float
    start: Tuple[float, float]
    goal: Tuple[float, float]
    origin: Tuple[float, float, float] = (0.0, 0.0, 0.0)


class Canvas:
    """
    A map being drawn: rectangles and discs in metres onto a grid of cells.

    Parameters
    ----------
    width, height : float
        Size of the map in m.
    resolution : float
        Cell side in m.
    fill : int
        Initial value of every cell.

    """

    def __init__(self, width: float, height: float, resolution: float,
                 fill: int = 0) -> None:
        self.resolution = resolution
        self.values = np.full((int(round(height / resolution)), int(round(width / resolution))),
                              fill, dtype=np.int8)
        rows, cols = self.values.shape
        self._ys, self._xs = (np.indices((rows, cols)) + 0.5) * resolution

    def box(self, x0: float, y0: float, x1: float, y1: float, value: int = 100) -> None:
        """Set the cells whose centres lie in the rectangle [x0, x1] x [y0, y1] (m)."""
        inside = ((self._xs >= min(x0, x1)) & (self._xs <= max(x0, x1))
                  & (self._ys >= min(y0, y1)) & (self._ys <= max(y0, y1)))
        self.values[inside] = value

    def disc(self, x: float, y: float, r: float, value: int = 100) -> None:
        """Set the cells whose centres lie in the disc of radius ``r`` at (x, y) (m)."""
        self.values[np.hypot(self._xs - x, self._ys - y) <= r] = value

    def occupied_within(self, x: float, y: float, r: float) -> bool:
        """Whether an occupied cell's centre lies within ``r`` m of (x, y)."""
        near = np.hypot(self._xs - x, self._ys - y) <= r
        return bool((self.values[near] == OCCUPIED).any())

    def walls(self, wall: float) -> None:
        """Wall the map in: a frame of ``wall`` m along its edges."""
        rows, cols = self.values.shape
        w, h = cols * self.resolution, rows * self.resolution
        for box in ((0, 0, w, wall), (0, h - wall, w, h), (0, 0, wall, h), (w - wall, 0, w, h)):
            self.box(*box)


def discs(obstacles: npt.ArrayLike, size: float, resolution: float) -> Int8Array:
    """
    Circles ``(x, y, r)`` drawn into a ``size`` x ``size`` m map of free cells.

    A cell is occupied when its centre lies in a circle.
    """
    canvas = Canvas(size, size, resolution)
    for x, y, r in np.asarray(obstacles, dtype=np.float64).reshape(-1, 3).tolist():
        canvas.disc(x, y, r)
    return canvas.values


def room_with_door(resolution: float = 0.05, door: float = 1.0, wall: float = 0.15,
                   behind: bool = True) -> MapScene:
    """
    Draw an 8 x 6 m room inside a 12 x 10 m walled area, its door facing away from the start.

    The start is outside, on the side opposite the door (with ``behind``) so that APF walks
    into the room's back wall and the escape must round the room; the goal is inside.
    """
    canvas = Canvas(12.0, 10.0, resolution)
    canvas.walls(wall)
    x0, y0, x1, y1 = 2.0, 2.0, 10.0, 8.0
    for box in ((x0, y0, x1, y0 + wall), (x0, y1 - wall, x1, y1), (x0, y0, x0 + wall, y1),
                (x1 - wall, y0, x1, y1)):
        canvas.box(*box)
    mid = 0.5 * (y0 + y1)
    canvas.box(x1 - wall, mid - door / 2, x1, mid + door / 2, 0)            # the door
    start = (1.0, mid) if behind else (11.2, mid)
    return MapScene(f'room_door_{door:g}m_{resolution:g}', canvas.values, resolution, start,
                    (4.0, mid))


def closed_room(resolution: float = 0.05, wall: float = 0.15) -> MapScene:
    """Draw the room of :func:`room_with_door` without its door: the goal is unreachable."""
    scene = room_with_door(resolution, door=0.0, wall=wall)
    return MapScene(f'closed_room_{resolution:g}', scene.values, resolution, scene.start,
                    scene.goal)


def corridor_turn(resolution: float = 0.05, width: float = 1.6, wall: float = 0.15
                  ) -> MapScene:
    """Draw an L-shaped corridor ``width`` m wide: along x for 12 m, then up y for 8 m."""
    canvas = Canvas(16.0, 12.0, resolution, fill=100)
    canvas.box(1.0, 1.0, 13.0, 1.0 + width, 0)
    canvas.box(13.0 - width, 1.0, 13.0, 11.0, 0)
    return MapScene(f'corridor_turn_{resolution:g}', canvas.values, resolution,
                    (1.8, 1.0 + width / 2), (13.0 - width / 2, 10.2))


def aisles(resolution: float = 0.05, count: int = 5, wall: float = 0.15,
           dead_end: int = 2) -> MapScene:
    """
    Draw warehouse aisles between shelves 0.8 m deep; aisle ``dead_end`` is closed at the top.

    The start is at the bottom of the dead-end aisle's neighbour, the goal beyond the top of
    the dead-end aisle: APF is drawn into the dead end and has to come back out of it.
    """
    pitch, shelf, length = 2.0, 0.8, 8.0
    width = count * pitch + 3.0
    canvas = Canvas(width, length + 5.0, resolution)
    canvas.walls(wall)
    for k in range(count + 1):
        x = 1.5 + k * pitch - shelf / 2
        canvas.box(x, 2.0, x + shelf, 2.0 + length)
    x0 = 1.5 + dead_end * pitch + shelf / 2
    canvas.box(x0, 2.0 + length - 0.3, x0 + pitch - shelf, 2.0 + length)    # the dead end
    centre = 1.5 + dead_end * pitch + pitch / 2
    return MapScene(f'aisles_{resolution:g}', canvas.values, resolution, (centre, 1.0),
                    (centre, length + 3.5))


def maze(resolution: float = 0.05, cells: Tuple[int, int] = (6, 5), cell: float = 1.6,
         wall: float = 0.15, seed: int = 0) -> MapScene:
    """
    Carve a perfect maze of ``cells`` rooms of ``cell`` m: one way between any two rooms.

    The maze is carved by a seeded depth-first search; start in the bottom-left room, goal in the
    top-right one.
    """
    nx, ny = cells
    rng = np.random.default_rng(seed)
    canvas = Canvas(nx * cell + wall, ny * cell + wall, resolution, fill=100)
    seen = np.zeros((ny, nx), dtype=bool)
    stack: List[Tuple[int, int]] = [(0, 0)]
    seen[0, 0] = True

    def carve(i: int, j: int) -> None:
        canvas.box(i * cell + wall, j * cell + wall, (i + 1) * cell, (j + 1) * cell, 0)

    carve(0, 0)
    while stack:
        i, j = stack[-1]
        options = [(i + di, j + dj) for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1))
                   if 0 <= i + di < nx and 0 <= j + dj < ny and not seen[j + dj, i + di]]
        if not options:
            stack.pop()
            continue
        ni, nj = options[int(rng.integers(len(options)))]
        seen[nj, ni] = True
        carve(ni, nj)
        lo_i, hi_i = sorted((i, ni))
        lo_j, hi_j = sorted((j, nj))
        canvas.box(lo_i * cell + wall, lo_j * cell + wall, (hi_i + 1) * cell,
                   (hi_j + 1) * cell, 0)                                   # the opening
        stack.append((ni, nj))
    half = cell / 2 + wall / 2
    return MapScene(f'maze_{nx}x{ny}_{resolution:g}', canvas.values, resolution,
                    (half, half), ((nx - 1) * cell + half, (ny - 1) * cell + half))


def island(resolution: float = 0.05, size: float = 12.0) -> MapScene:
    """
    Draw a known free island with two pillars, in unknown space.

    With ``unknown_is_obstacle`` the unknown sea walls the island in; the plan must stay on it.
    """
    canvas = Canvas(size, size, resolution, fill=-1)
    canvas.disc(size / 2, size / 2, size * 0.4, 0)
    canvas.disc(size / 2, size / 2 + 1.0, 0.6)
    canvas.disc(size / 2 - 1.5, size / 2 - 1.0, 0.5)
    return MapScene(f'island_{resolution:g}', canvas.values, resolution,
                    (size / 2 - 3.5, size / 2), (size / 2 + 3.5, size / 2 + 0.5))


def office(seed: int = 0, width: float = 30.0, height: float = 20.0,
           resolution: float = 0.05, wall: float = 0.15, door: float = 1.0,
           clutter: int = 40) -> MapScene:
    """
    Draw an office floor: rooms along a central corridor, a door each, furniture and clutter.

    Rooms of about 5 m line both sides of a 2 m corridor; each has a door onto it at a random
    place; desks (1.4 x 0.7 m), cabinets and round bins are scattered in the rooms without
    blocking the doors. Start and goal are in two random rooms, 0.5 m clear of the
    furniture.
    """
    rng = np.random.default_rng(seed)
    canvas = Canvas(width, height, resolution)
    canvas.walls(wall)
    corridor = (height / 2 - 1.0, height / 2 + 1.0)
    canvas.box(0, corridor[0] - wall, width, corridor[0])
    canvas.box(0, corridor[1], width, corridor[1] + wall)
    rooms = []
    x = 0.0
    edges = [0.0]
    while x < width - 4.0:
        x += rng.uniform(4.0, 6.0)
        edges.append(min(x, width))
    edges[-1] = width
    for y0, y1, door_y in ((wall, corridor[0] - wall, corridor[0] - wall),
                           (corridor[1] + wall, height - wall, corridor[1])):
        for a, b in zip(edges[:-1], edges[1:]):
            if b < width:
                canvas.box(b - wall / 2, y0, b + wall / 2, y1)
            dx = rng.uniform(a + 0.5, b - door - 0.5)
            canvas.box(dx, door_y - 0.01, dx + door, door_y + wall + 0.01, 0)
            rooms.append((a, y0, b, y1, dx))
    placed = 0
    tries = 0
    while placed < clutter and tries < 50 * clutter:
        tries += 1
        a, y0, b, y1, dx = rooms[int(rng.integers(len(rooms)))]
        x = rng.uniform(a + 0.6, b - 1.8)
        y = rng.uniform(y0 + 0.6, y1 - 1.3)
        near_door = abs(x + 0.7 - (dx + door / 2)) < door + 1.2 and (
            abs(y - corridor[0]) < 2.0 or abs(y - corridor[1]) < 2.0)
        if near_door:
            continue
        kind = rng.integers(3)
        if kind == 0:
            canvas.box(x, y, x + 1.4, y + 0.7)
        elif kind == 1:
            canvas.box(x, y, x + 0.5, y + 0.5)
        else:
            canvas.disc(x + 0.2, y + 0.2, 0.2)
        placed += 1
    first, second = rng.choice(len(rooms), 2, replace=False)

    def room_point(k: int) -> Tuple[float, float]:
        a, y0, b, y1, _ = rooms[int(k)]
        for _ in range(200):        # a point 0.5 m from the furniture, so the start is free
            p = (float(rng.uniform(a + 0.8, b - 0.8)), float(rng.uniform(y0 + 0.8, y1 - 0.8)))
            if not canvas.occupied_within(p[0], p[1], 0.5):
                break
        return p

    return MapScene(f'office_{seed}_{resolution:g}', canvas.values, resolution,
                    room_point(first), room_point(second))


def rotated(scene: MapScene, yaw: float, x: float = 3.0, y: float = -2.0) -> MapScene:
    """Place the same map with an origin yaw: start and goal turned with it."""
    turn = complex(math.cos(yaw), math.sin(yaw))

    def place(p: Tuple[float, float]) -> Tuple[float, float]:
        z = complex(*p) * turn + complex(x, y)
        return (z.real, z.imag)

    return MapScene(f'{scene.name}_yaw{yaw:g}', scene.values, scene.resolution,
                    place(scene.start), place(scene.goal), (x, y, yaw))
