"""
The seeded benchmark scene set: built-in, random, U-trap and unsolvable scenes.

The paper-style built-in scenes, random 10 m x 10 m scenes with and without world bounds, a
U-trap family and scenes without any path, in the groups below.

Groups
------
``traps``
    The built-in trap scenes of :mod:`apf_dwa_planner.tools.scenes` (Figs. 2 and 3, U trap,
    obstacles close around the goal, narrow gap): classic APF is expected to fail there.
``builtin``
    Any other built-in scene (none at the time of writing).
``paper``
    The four Fig. 13-like scenes ``paper_scene_1`` .. ``paper_scene_4``.
``random_r0.5``
    Scenes of :func:`apf_dwa_planner.tools.scenes.random_scene` in the paper's 10 m x 10 m
    world (``world_bounds`` set to it), corner to corner, with 5 to 25 obstacles (cycling
    through the counts) of the paper's radius 0.5 m.
``random_r0.2-1.0``
    The same with radii drawn uniformly from 0.2 m to 1.0 m.
``random_r0.5_unbounded``, ``random_r0.2-1.0_unbounded``
    The very scenes of the two groups above (same obstacles, start and goal) without
    ``world_bounds``: the planner and the reference may leave the 10 m x 10 m square. A
    path inside the bounds is a path in the plane, so they are solvable too; the optimum is
    solved again without bounds (it may be shorter).
``u_trap``
    :func:`apf_dwa_planner.tools.scenes.u_trap_scene` of inner size 2x3, 3x4, 4x5, 5x6 and 6x7
    m (width x depth), four orientations, start in front of the pocket and inside it, with and
    without world bounds (80 scenes).
``unsolvable``
    Scenes the reference solver proves to have no path with ``safety_margin``: the goal
    enclosed by a closed ring of discs, the start enclosed by a ring (several ring sizes,
    rings with surface gaps narrower than twice the margin, rings of small discs, a ring
    amid random clutter; each bounded and unbounded), and walls of discs from world border
    to border between start and goal (bounded only: without bounds a wall can be walked
    round); see :mod:`unsolvable`.

Every scene of the solvable groups has a path keeping ``safety_margin`` from every obstacle;
the exact reference solver (:mod:`apf_dwa_planner.tools.reference`) decides, and its optimum is
stored with each scene. Random draws without a path are dropped; a built-in, U-trap or
unsolvable scene that the reference classifies otherwise than intended raises (or, for a
built-in scene, is dropped with a message). Run this module to print the set.

"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.tools.cli import parse_assignments
from apf_dwa_planner.tools.cli import UsageError
from apf_dwa_planner.tools.reference import ReferencePath
from apf_dwa_planner.tools.reference import shortest_path
from apf_dwa_planner.tools.scenes import BUILTIN_SCENES
from apf_dwa_planner.tools.scenes import ParameterValue
from apf_dwa_planner.tools.scenes import random_scene
from apf_dwa_planner.tools.scenes import Scene
from apf_dwa_planner.tools.scenes import u_trap_scene
from common import add_common_arguments
from common import Progress
from common import random_count
from common import table
import numpy as np
from unsolvable import unsolvable_scenes

RANDOM_GROUPS: Dict[str, Tuple[float, float]] = {
    'random_r0.5': (0.5, 0.5),
    'random_r0.2-1.0': (0.2, 1.0),
}
"""Radius range in m of each random group (bounded by the 10 m x 10 m world)."""

UNBOUNDED_SUFFIX = '_unbounded'
"""Suffix of the unbounded twin of a random group and of its scenes' names."""

RANDOM_UNBOUNDED_GROUPS: Tuple[str, ...] = tuple(g + UNBOUNDED_SUFFIX for g in RANDOM_GROUPS)
"""The random groups without world bounds."""

ALL_RANDOM_GROUPS: Tuple[str, ...] = tuple(RANDOM_GROUPS) + RANDOM_UNBOUNDED_GROUPS
"""Every random group, bounded and unbounded ("the random scenes" of the targets)."""

BUILTIN_GROUPS: Tuple[str, ...] = ('traps', 'builtin', 'paper')
"""Groups of the built-in scenes."""

U_TRAP_GROUP = 'u_trap'
"""Group of the U-trap family."""

UNSOLVABLE_GROUP = 'unsolvable'
"""Group of the scenes without a path."""

GROUPS: Tuple[str, ...] = BUILTIN_GROUPS + ALL_RANDOM_GROUPS + (U_TRAP_GROUP, UNSOLVABLE_GROUP)
"""Scene groups in report order."""

OBSTACLE_COUNTS: Tuple[int, ...] = tuple(range(5, 26))
"""Obstacle counts of the random scenes, used in turn (5 .. 25)."""

U_TRAP_SIZES: Tuple[Tuple[float, float], ...] = ((2, 3), (3, 4), (4, 5), (5, 6), (6, 7))
"""Inner width x depth in m of the U traps."""

U_TRAPS: Tuple[Tuple[float, float, int, bool, bool], ...] = tuple(
    (w, d, orientation, inside, bounded) for w, d in U_TRAP_SIZES for orientation in range(4)
    for inside in (False, True) for bounded in (False, True))
"""Arguments ``(width, depth, orientation, start_inside, bounded)`` of the 80 U traps."""


UNSOLVABLE_NAMES: Tuple[str, ...] = tuple(unsolvable_scenes(0))
"""Names of the unsolvable variants (bounded ones end in ``_bounded``)."""


@dataclass(frozen=True)
class BenchScene:
    """
    A scene of the benchmark set with its group and exact optimum.

    Attributes
    ----------
    scene : Scene
        The planning problem.
    group : str
        One of :data:`GROUPS`.
    reference : ReferencePath
        Exact shortest path with clearance ``safety_margin`` inside the world bounds (when
        the scene has them); ``exists`` is false for the ``unsolvable`` group.

    """

    scene: Scene
    group: str
    reference: ReferencePath

    @property
    def name(self) -> str:
        """Scene name."""
        return self.scene.name

    @property
    def solvable(self) -> bool:
        """Whether a path with the safety margin exists."""
        return bool(self.reference.exists)

    @property
    def optimum(self) -> float:
        """Length in m of the exact shortest path with the safety margin (inf if none)."""
        return self.reference.length

    def config(self, base: Optional[PlannerConfig] = None, **changes: object) -> PlannerConfig:
        """
        Return ``base`` (Table I by default) with the scene's bounds and parameters.

        Parameters
        ----------
        base : PlannerConfig, optional
            Starting configuration.
        **changes
            Further field changes, applied last.

        Returns
        -------
        PlannerConfig

        """
        base = base if base is not None else PlannerConfig()
        fields = dict(self.scene.parameters)
        fields['world_bounds'] = self.scene.world_bounds
        fields.update(changes)
        return dataclasses.replace(base, **fields)


def solve_reference(scene: Scene, clearance: float) -> ReferencePath:
    """Exact shortest path of ``scene`` with ``clearance``, inside its world bounds if any."""
    bounds = scene.world_bounds if scene.world_bounds else None
    return shortest_path(scene.start, scene.goal, scene.obstacles, clearance, bounds)


def build(n_random: int = 200, seed: int = 0, clearance: Optional[float] = None,
          verbose: bool = True, unbounded: bool = True,
          u_traps: Optional[Sequence[Tuple[float, float, int, bool, bool]]] = None,
          unsolvable: Optional[Sequence[str]] = None) -> List[BenchScene]:
    """
    Build the seeded scene set.

    Parameters
    ----------
    n_random : int
        Solvable scenes per bounded random group (>= 200 for the quoted figures); the
        unbounded groups hold the same scenes.
    seed : int
        Base seed; scene ``k`` of a group uses seed ``seed * 100000 + offset + k``.
    clearance : float, optional
        Clearance in m a path must keep; ``PlannerConfig().safety_margin`` by default.
    verbose : bool
        Print progress and the dropped built-in scenes.
    unbounded : bool
        Add the random groups' unbounded twins.
    u_traps : sequence of tuple, optional
        ``(width, depth, orientation, start_inside, bounded)`` of the U traps; all of
        :data:`U_TRAPS` when omitted, none when empty.
    unsolvable : sequence of str, optional
        Names (from :data:`UNSOLVABLE_NAMES`) of the unsolvable scenes; all when omitted,
        none when empty.

    Returns
    -------
    list of BenchScene
        The built-in scenes first, then the random groups, each in seed order, then the
        U traps and the unsolvable scenes (in :data:`GROUPS` order).

    Raises
    ------
    RuntimeError
        When a U trap has no path, an unsolvable scene has one (or fails for another
        reason than ``unreachable``), or a random group cannot be filled.

    """
    if clearance is None:
        clearance = PlannerConfig().safety_margin
    out: List[BenchScene] = []
    for name, scene in BUILTIN_SCENES.items():
        if name.startswith('paper_scene'):
            group = 'paper'
        else:
            group = 'traps' if scene.trap else 'builtin'
        ref = solve_reference(scene, scene.parameters.get('safety_margin', clearance))
        if ref.exists:
            out.append(BenchScene(scene, group, ref))
        elif verbose:
            print(f'  scene set: dropped built-in {name}: no path with the safety margin '
                  f'({ref.reason})', flush=True)
    twins: List[BenchScene] = []
    for g, (group, radius) in enumerate(RANDOM_GROUPS.items()):
        progress = Progress(f'scene set {group}', n_random) if verbose else None
        kept = 0
        k = 0
        dropped = 0
        while kept < n_random:
            if k > 20 * n_random + 100:
                raise RuntimeError(f'too few solvable scenes in {group}: {kept} of {k}')
            n_obs = OBSTACLE_COUNTS[k % len(OBSTACLE_COUNTS)]
            scene = random_scene(seed * 100000 + 10000 * (g + 1) + k, n_obstacles=n_obs,
                                 radius=radius, size=10.0, clearance=clearance)
            scene = dataclasses.replace(scene, name=f'{group}_{k:03d}')
            k += 1
            ref = solve_reference(scene, clearance)
            if not ref.exists:
                dropped += 1
                continue
            out.append(BenchScene(scene, group, ref))
            if unbounded:
                free = dataclasses.replace(scene, name=scene.name + UNBOUNDED_SUFFIX,
                                           world_bounds=())
                free_ref = solve_reference(free, clearance)
                if not free_ref.exists:  # cannot happen: the bounded path is a path
                    raise RuntimeError(f'{free.name}: no path without bounds but one with')
                twins.append(BenchScene(free, group + UNBOUNDED_SUFFIX, free_ref))
            kept += 1
            if progress is not None:
                progress.step()
        if verbose:
            print(f'  scene set {group}: kept {kept}, dropped {dropped} without a path'
                  + (' (and as many unbounded twins)' if unbounded else ''), flush=True)
    out.extend(twins)
    for args in (U_TRAPS if u_traps is None else u_traps):
        scene = u_trap_scene(*args)
        ref = solve_reference(scene, clearance)
        if not ref.exists:
            raise RuntimeError(f'{scene.name}: the U trap has no path ({ref.reason})')
        out.append(BenchScene(scene, U_TRAP_GROUP, ref))
    variants = unsolvable_scenes(seed)
    names = UNSOLVABLE_NAMES if unsolvable is None else tuple(unsolvable)
    for name in names:
        scene = variants[name]
        ref = solve_reference(scene, clearance)
        if ref.exists or ref.reason != 'unreachable':
            raise RuntimeError(f'{name}: meant to be unsolvable, but the reference says '
                               f'{ref.reason} (length {ref.length:.3f} m)')
        out.append(BenchScene(scene, UNSOLVABLE_GROUP, ref))
    if verbose and (u_traps is None or u_traps or names):
        print(f'  scene set: {sum(s.group == U_TRAP_GROUP for s in out)} U traps, '
              f'{len(names)} unsolvable scenes (checked with the reference)', flush=True)
    return out


def solvable(scenes: Sequence[BenchScene]) -> List[BenchScene]:
    """Return the scenes that have a path (every group but ``unsolvable``)."""
    return [s for s in scenes if s.solvable]


def plan_all(scenes: Sequence[BenchScene], method: str = 'improved',
             base: Optional[PlannerConfig] = None, label: str = '') -> Dict[str, PlanResult]:
    """
    Plan every scene once with ``method``; return the results by scene name.

    Parameters
    ----------
    scenes : sequence of BenchScene
        Scenes to plan.
    method : {'improved', 'classic'}
        Planning method.
    base : PlannerConfig, optional
        Configuration before the scene's bounds and parameters are applied.
    label : str
        Progress label.

    Returns
    -------
    dict of str to PlanResult

    """
    progress = Progress(label or f'planning {method}', len(scenes))
    results = {}
    for bs in scenes:
        results[bs.name] = plan(bs.scene.start, bs.scene.goal, bs.scene.obstacles,
                                bs.config(base), method=method)
        progress.step()
    return results


def scenes_or_build(scenes: Optional[Sequence[BenchScene]], quick: bool, seed: int
                    ) -> Sequence[BenchScene]:
    """
    Return ``scenes``, or build the set: what the parts' ``run(scenes, quick, seed)`` take.

    Parameters
    ----------
    scenes : sequence of BenchScene, optional
        A scene set already built, returned as it is.
    quick : bool
        Build 20 random scenes per group instead of 200.
    seed : int
        Base seed of the set to build.

    Returns
    -------
    sequence of BenchScene
        The scenes.

    """
    return scenes if scenes is not None else build(n_random=20 if quick else 200, seed=seed)


def plans_or_make(plans: Optional[Dict[str, PlanResult]], scenes: Sequence[BenchScene],
                  method: str, label: str) -> Dict[str, PlanResult]:
    """Return ``plans``, or plan every scene with ``method`` (see :func:`plan_all`)."""
    return plans if plans is not None else plan_all(scenes, method, label=label)


def by_group(scenes: Sequence[BenchScene]) -> Dict[str, List[BenchScene]]:
    """Split ``scenes`` by group, in :data:`GROUPS` order (empty groups left out)."""
    groups: Dict[str, List[BenchScene]] = {}
    for name in GROUPS:
        members = [s for s in scenes if s.group == name]
        if members:
            groups[name] = members
    return groups


def subset(scenes: Sequence[BenchScene], per_group: int) -> List[BenchScene]:
    """Return the first ``per_group`` scenes of each group (all built-in ones are kept)."""
    out: List[BenchScene] = []
    for name, members in by_group(scenes).items():
        out.extend(members if name in BUILTIN_GROUPS else members[:per_group])
    return out


def describe(scenes: Sequence[BenchScene]) -> str:
    """Return a table of the groups: scene count, obstacle counts, bounds and optima."""
    rows = []
    for name, members in by_group(scenes).items():
        counts = [len(s.scene.obstacles) for s in members]
        opt = [s.optimum for s in members if s.solvable]
        bounded = sum(1 for s in members if s.scene.world_bounds)
        rows.append([name, len(members), f'{min(counts)}..{max(counts)}', bounded,
                     f'{np.median(opt):.2f}' if opt else '-',
                     f'{min(opt):.2f}..{max(opt):.2f}' if opt else 'no path'])
    return table(['group', 'scenes', 'obstacles', 'with bounds', 'optimum median (m)',
                  'optimum range (m)'], rows)


def run_main(doc: str, run: Callable[..., object], argv: Optional[Sequence[str]]) -> int:
    """
    Parse the common options, build the scene set and call ``run`` (a module's ``main``).

    Parameters
    ----------
    doc : str
        The module docstring; its first line is the help text.
    run : callable
        The module's ``run(scenes, quick=, out=, seed=)``.
    argv : sequence of str, optional
        Arguments without the program name.

    Returns
    -------
    int
        0.

    """
    parser = argparse.ArgumentParser(description=doc.strip().splitlines()[0])
    add_common_arguments(parser)
    parser.add_argument('--set', dest='assignments', action='append', default=[],
                        metavar='NAME=VALUE',
                        help='set a planner parameter on every scene of the set, e.g. --set '
                        'escape=navigation (repeatable; not safety_margin or world_bounds, '
                        'which the references depend on; the scaling scenes of speed.py '
                        'keep Table I)')
    args = parser.parse_args(argv)
    try:
        changes = parse_assignments(args.assignments)
    except UsageError as error:
        parser.error(str(error))
    fixed = sorted(set(changes) & set(FIXED_BY_THE_SET))
    if fixed:
        parser.error(f'--set {fixed[0]}: the scene set and its optima are built for it')
    try:
        dataclasses.replace(PlannerConfig(), **changes)
    except ValueError as error:
        parser.error(f'--set: {error}')
    scenes = with_parameters(build(n_random=random_count(args), seed=args.seed), changes)
    if changes:
        print('planner parameters set on every scene of the set: '
              + ', '.join(f'{k}={v}' for k, v in changes.items()), flush=True)
    run(scenes, quick=args.quick, out=args.out, seed=args.seed)
    return 0


FIXED_BY_THE_SET = ('safety_margin', 'world_bounds')
"""Parameters that ``--set`` may not change: the references were solved with them."""


def with_parameters(scenes: Sequence[BenchScene], changes: Dict[str, ParameterValue]
                    ) -> List[BenchScene]:
    """
    Return the scenes with planner parameters set on each (``--set NAME=VALUE``).

    Parameters
    ----------
    scenes : sequence of BenchScene
        The scene set.
    changes : dict of str to value
        :class:`~apf_dwa_planner.core.PlannerConfig` fields, applied over each scene's own
        parameters; :data:`FIXED_BY_THE_SET` must not be among them.

    Returns
    -------
    list of BenchScene

    """
    return [dataclasses.replace(bs, scene=dataclasses.replace(
        bs.scene, parameters={**bs.scene.parameters, **changes})) for bs in scenes]


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Build the scene set and print its groups."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    add_common_arguments(parser)
    args = parser.parse_args(argv)
    scenes = build(n_random=random_count(args), seed=args.seed)
    print(describe(scenes))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
