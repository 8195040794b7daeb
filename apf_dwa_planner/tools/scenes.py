"""
Built-in scenes: the situations of the paper's figures in its 10 m x 10 m world.

Every scene uses the paper's obstacle radius of 0.5 m unless it says otherwise. ``trap``
marks the scenes where classic APF is expected to stop at a local minimum; the tests check
that it does and that the improved method reaches the goal on every scene. Besides the
built-in set, :func:`random_scene` and :func:`u_trap_scene` make the seeded families of the
benchmarks. These are evaluation fixtures: the planner itself never uses them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Dict, List, Mapping, Optional, Sequence, Tuple, Union

from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.geometry import as_point
from apf_dwa_planner.core.geometry import FloatArray
import numpy as np
import numpy.typing as npt

PAPER_WORLD: Tuple[float, float, float, float] = (0.0, 0.0, 10.0, 10.0)
"""The paper's square world of width 10 m (Section V)."""

PAPER_RADIUS = 0.5
"""Obstacle radius r of Table I in m."""

ParameterValue = Union[bool, int, float, str, Tuple[float, ...]]
"""The value of one planner parameter (a :class:`~apf_dwa_planner.core.PlannerConfig` field)."""


@dataclass(frozen=True, init=False)
class Scene:
    """
    A planning problem: start, goal, circular obstacles and the world rectangle.

    Parameters
    ----------
    name : str
        Identifier (used for file names and the command line).
    description : str
        One sentence on what the scene shows.
    start, goal : array_like, shape (2,)
        Start and goal in m; stored as read-only float64 arrays.
    obstacles : array_like, shape (N, 3)
        Circles (x, y, r) in m; stored as a read-only (N, 3) float64 array.
    world_bounds : sequence of float
        ``(xmin, ymin, xmax, ymax)`` in m, or empty for an unbounded world.
    trap : bool
        Whether classic APF is expected to stop at a local minimum here.
    parameters : mapping of str to value, optional
        Planner parameters of the scene (:class:`~apf_dwa_planner.core.PlannerConfig`
        field names), e.g. from a scene file.

    """

    name: str
    description: str
    start: FloatArray
    goal: FloatArray
    obstacles: FloatArray
    world_bounds: Tuple[float, ...] = PAPER_WORLD
    trap: bool = False
    parameters: Dict[str, ParameterValue] = field(default_factory=dict)

    def __init__(self, name: str, description: str, start: npt.ArrayLike,
                 goal: npt.ArrayLike, obstacles: npt.ArrayLike,
                 world_bounds: Sequence[float] = PAPER_WORLD, trap: bool = False,
                 parameters: Optional[Mapping[str, ParameterValue]] = None) -> None:
        points = [as_point(start, 'start'), as_point(goal, 'goal')]
        for array in points:
            array.setflags(write=False)
        values = {'name': name, 'description': description, 'start': points[0],
                  'goal': points[1], 'obstacles': as_obstacles(obstacles),
                  'world_bounds': tuple(float(v) for v in world_bounds), 'trap': trap,
                  'parameters': dict(parameters or {})}
        for key, value in values.items():
            object.__setattr__(self, key, value)


def _circles(centres: Sequence[Tuple[float, float]], radius: float = PAPER_RADIUS
             ) -> FloatArray:
    return np.array([(x, y, radius) for x, y in centres], dtype=np.float64)


def _builtin() -> Dict[str, Scene]:
    scenes = [
        Scene('collinear', 'Start, obstacle and goal on one line: the resultant force '
              'vanishes in front of the obstacle (Fig. 2).',
              start=(1.0, 5.0), goal=(9.0, 5.0), obstacles=_circles([(5.0, 5.0)]),
              trap=True),
        Scene('potential_well', 'A cluster of obstacles between start and goal forms a '
              'potential well in which APF circles with a non-zero force (Fig. 3).',
              start=(1.0, 5.0), goal=(9.0, 5.0),
              obstacles=_circles([(5.0, 3.9), (5.0, 5.0), (5.0, 6.1), (4.3, 3.0),
                                  (4.3, 7.0)]),
              trap=True),
        Scene('u_trap', 'A U-shaped wall opening towards the start: the classic '
              'local-minimum trap.',
              start=(1.0, 5.0), goal=(9.0, 5.0),
              obstacles=_circles([(6.0, 3.0), (6.0, 4.0), (6.0, 5.0), (6.0, 6.0),
                                  (6.0, 7.0), (5.0, 3.0), (4.0, 3.0), (5.0, 7.0),
                                  (4.0, 7.0)]),
              trap=True),
        Scene('goal_enclosed_near', 'Obstacles close around the goal push the robot away '
              'from it (goals non-reachable with obstacles nearby).',
              start=(1.0, 5.0), goal=(8.0, 5.0),
              obstacles=_circles([(8.0, 6.1), (8.0, 3.9), (9.1, 5.0), (8.9, 6.0),
                                  (8.9, 4.0)]),
              trap=True),
        Scene('narrow_gap', 'A gap of 0.6 m between two obstacles on the straight line: the '
              'repulsion of both sides stops classic APF at the mouth.',
              start=(1.0, 5.0), goal=(9.0, 5.0),
              obstacles=_circles([(5.0, 4.2), (5.0, 5.8), (5.0, 3.2), (5.0, 6.8)]),
              trap=True),
        Scene('paper_scene_1', 'A scattered field of ten obstacles, corner to corner '
              '(like Fig. 13, first scene).',
              start=(0.5, 0.5), goal=(9.5, 9.5),
              obstacles=_circles([(2.0, 2.5), (3.5, 1.5), (4.0, 4.0), (2.5, 6.0),
                                  (6.0, 3.0), (5.5, 6.5), (7.5, 5.0), (8.0, 8.0),
                                  (6.5, 8.5), (8.5, 2.0)])),
        Scene('paper_scene_2', 'A diagonal barrier with a staggered passage (like Fig. 13, '
              'second scene).',
              start=(0.5, 0.5), goal=(9.5, 9.5),
              obstacles=_circles([(3.0, 7.0), (4.0, 6.0), (5.0, 5.0), (6.0, 4.0),
                                  (7.0, 3.0), (2.0, 3.0), (8.0, 7.0), (4.5, 8.5),
                                  (8.5, 4.5)])),
        Scene('paper_scene_3', 'Two rows of obstacles forming a corridor (like Fig. 13, '
              'third scene).',
              start=(0.5, 5.0), goal=(9.5, 5.0),
              obstacles=_circles([(2.0, 3.5), (3.5, 3.5), (5.0, 3.5), (6.5, 3.5),
                                  (2.5, 6.5), (4.0, 6.5), (5.5, 6.5), (7.0, 6.5),
                                  (8.0, 5.0), (4.5, 5.0)])),
        Scene('paper_scene_4', 'A dense random-looking field of fifteen obstacles (like '
              'Fig. 13, fourth scene).',
              start=(0.5, 9.5), goal=(9.5, 0.5),
              obstacles=_circles([(1.5, 7.5), (3.0, 8.5), (2.5, 5.5), (4.0, 7.0),
                                  (4.5, 4.5), (6.0, 6.0), (5.5, 2.5), (7.0, 4.0),
                                  (8.5, 3.0), (7.5, 1.5), (3.5, 2.0), (6.5, 8.0),
                                  (8.5, 6.5), (1.5, 3.0), (9.0, 8.5)])),
    ]
    return {scene.name: scene for scene in scenes}


BUILTIN_SCENES: Dict[str, Scene] = _builtin()
"""The built-in scenes by name."""


def get_scene(name: str) -> Scene:
    """
    Return the built-in scene called ``name``.

    Parameters
    ----------
    name : str
        A key of :data:`BUILTIN_SCENES`.

    Returns
    -------
    Scene
        The scene.

    Raises
    ------
    KeyError
        With the list of known names when there is no such scene.

    """
    try:
        return BUILTIN_SCENES[name]
    except KeyError:
        raise KeyError(f'unknown scene {name!r}; known: {", ".join(BUILTIN_SCENES)}')


def random_scene(seed: int, n_obstacles: int = 25, radius: Tuple[float, float] = (0.5, 0.5),
                 size: float = 10.0, clearance: float = 0.2) -> Scene:
    """
    Draw a seeded random scene in a ``size`` x ``size`` world, corner to corner.

    The start is at (0.5, 0.5) m and the goal at (size - 0.5, size - 0.5) m; obstacle
    centres are uniform over the world and radii uniform in ``radius``. Obstacles that
    would leave the start or the goal closer than ``clearance`` plus 0.3 m to their surface
    are drawn again. Overlaps are allowed. A path may not exist; callers that need one
    check with :mod:`apf_dwa_planner.tools.reference`.

    Parameters
    ----------
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    n_obstacles : int
        Number of obstacles.
    radius : tuple of float
        Smallest and largest radius in m.
    size : float
        World width in m.
    clearance : float
        Clearance in m kept around start and goal (besides 0.3 m of room).

    Returns
    -------
    Scene
        The scene, named ``random_<seed>``.

    """
    rng = np.random.default_rng(seed)
    start = np.array([0.5, 0.5])
    goal = np.array([size - 0.5, size - 0.5])
    rows: List[Tuple[float, float, float]] = []
    while len(rows) < n_obstacles:
        x, y = rng.uniform(0.0, size, 2)
        r = rng.uniform(radius[0], radius[1]) if radius[1] > radius[0] else radius[0]
        keep = min(np.hypot(x - start[0], y - start[1]), np.hypot(x - goal[0], y - goal[1]))
        if keep - r >= clearance + 0.3:
            rows.append((x, y, r))
    return Scene(f'random_{seed}', f'{n_obstacles} random obstacles (seed {seed})',
                 start=start, goal=goal, obstacles=np.array(rows).reshape(-1, 3),
                 world_bounds=(0.0, 0.0, size, size))


def u_trap_scene(width: float, depth: float, orientation: int = 0, start_inside: bool = False,
                 bounded: bool = False, radius: float = PAPER_RADIUS) -> Scene:
    """
    Build a U-shaped wall of overlapping discs open towards the start, the goal behind it.

    The pocket is ``width`` m wide and ``depth`` m deep (free space inside the walls' surfaces);
    the walls are discs of ``radius`` spaced 1.6 radii apart so that they overlap. Before the
    rotation the opening faces -x at x = 0 and the back wall's inner surface is at x = depth;
    the goal lies 3 m behind the back wall, the start 3 m in front of the opening or, with
    ``start_inside``, in the middle of the pocket.

    Parameters
    ----------
    width, depth : float
        Inner size of the pocket in m.
    orientation : int
        Quarter turns (0-3) of the whole scene about the origin.
    start_inside : bool
        Start in the pocket instead of in front of it.
    bounded : bool
        Give the scene world bounds 3 m around everything.
    radius : float
        Wall disc radius in m.

    Returns
    -------
    Scene
        Named ``u_trap_<width>x<depth>_<orientation>_<in|out>[_bounded]``.

    """
    spacing = 1.6 * radius
    half = 0.5 * width + radius
    back = depth + radius
    count = max(2, math.ceil(2 * half / spacing) + 1)
    centres = [(back, y) for y in np.linspace(-half, half, count)]
    arm = np.linspace(0.0, back, max(2, math.ceil(back / spacing) + 1))
    centres += [(x, sign * half) for sign in (-1.0, 1.0) for x in arm[:-1]]
    start = (0.5 * depth, 0.0) if start_inside else (-3.0, 0.0)
    goal = (back + radius + 3.0, 0.0)
    turn = complex(math.cos(0.5 * math.pi * orientation), math.sin(0.5 * math.pi * orientation))

    def rotate(p: Tuple[float, float]) -> Tuple[float, float]:
        z = complex(*p) * turn
        return (round(z.real, 12), round(z.imag, 12))

    obstacles = np.array([rotate(c) + (radius,) for c in centres])
    start, goal = rotate(start), rotate(goal)
    bounds: Tuple[float, ...] = ()
    if bounded:
        cloud = np.vstack([obstacles[:, :2], [start, goal]])
        low, high = cloud.min(axis=0) - 3.0, cloud.max(axis=0) + 3.0
        bounds = (float(low[0]), float(low[1]), float(high[0]), float(high[1]))
    name = (f'u_trap_{width:g}x{depth:g}_{orientation}_{"in" if start_inside else "out"}'
            f'{"_bounded" if bounded else ""}')
    return Scene(name, f'U trap {width:g} m wide and {depth:g} m deep', start=start,
                 goal=goal, obstacles=obstacles, world_bounds=bounds, trap=not start_inside)
