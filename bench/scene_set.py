"""
The seeded benchmark scene set: the paper-style scenes plus random 10 m x 10 m scenes.

Groups
------
``traps``
    The built-in trap scenes of :mod:`apf_dwa_planner.core.scenes` (Figs. 2 and 3, U trap,
    obstacles close around the goal, narrow gap): classic APF is expected to fail there.
``builtin``
    Any other built-in scene (none at the time of writing).
``paper``
    The four Fig. 13-like scenes ``paper_scene_1`` .. ``paper_scene_4``.
``random_r0.5``
    Scenes of :func:`apf_dwa_planner.core.scenes.random_scene` in the paper's 10 m x 10 m
    world, corner to corner, with 5 to 25 obstacles (cycling through the counts) of the
    paper's radius 0.5 m.
``random_r0.2-1.0``
    The same with radii drawn uniformly from 0.2 m to 1.0 m.

Only scenes where a path keeping ``safety_margin`` from every obstacle exists are kept; the
exact reference solver (:mod:`apf_dwa_planner.core.reference`) decides, and its optimum is
stored with each scene for the optimality benchmark. Run this module to print the set.

"""

from __future__ import annotations

import argparse
import dataclasses
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core.reference import ReferencePath
from apf_dwa_planner.core.reference import shortest_path
from apf_dwa_planner.core.scenes import BUILTIN_SCENES
from apf_dwa_planner.core.scenes import random_scene
from apf_dwa_planner.core.scenes import Scene
from common import add_common_arguments
from common import Progress
from common import random_count
from common import table
import numpy as np

GROUPS: Tuple[str, ...] = ('traps', 'builtin', 'paper', 'random_r0.5', 'random_r0.2-1.0')
"""Scene groups in report order."""

RANDOM_GROUPS: Dict[str, Tuple[float, float]] = {
    'random_r0.5': (0.5, 0.5),
    'random_r0.2-1.0': (0.2, 1.0),
}
"""Radius range in m of each random group."""

OBSTACLE_COUNTS: Tuple[int, ...] = tuple(range(5, 26))
"""Obstacle counts of the random scenes, used in turn (5 .. 25)."""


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
        Exact shortest path with clearance ``safety_margin`` inside the world bounds.

    """

    scene: Scene
    group: str
    reference: ReferencePath

    @property
    def name(self) -> str:
        """Scene name."""
        return self.scene.name

    @property
    def optimum(self) -> float:
        """Length in m of the exact shortest path with the safety margin."""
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
    """Exact shortest path of ``scene`` with ``clearance`` inside its world bounds."""
    bounds = scene.world_bounds if scene.world_bounds else None
    return shortest_path(scene.start, scene.goal, scene.obstacles, clearance, bounds)


def build(n_random: int = 200, seed: int = 0, clearance: Optional[float] = None,
          verbose: bool = True) -> List[BenchScene]:
    """
    Build the seeded scene set.

    Parameters
    ----------
    n_random : int
        Solvable scenes per random group (>= 200 for the quoted figures).
    seed : int
        Base seed; scene ``k`` of a group uses seed ``seed * 100000 + offset + k``.
    clearance : float, optional
        Clearance in m a path must keep; ``PlannerConfig().safety_margin`` by default.
    verbose : bool
        Print progress and the dropped built-in scenes.

    Returns
    -------
    list of BenchScene
        The built-in scenes first, then the random groups, each in seed order.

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
            kept += 1
            if progress is not None:
                progress.step()
        if verbose:
            print(f'  scene set {group}: kept {kept}, dropped {dropped} without a path',
                  flush=True)
    return out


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
    """Return ``scenes``, or build the set (20 random scenes per group when ``quick``)."""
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
        out.extend(members if name in ('traps', 'builtin', 'paper') else members[:per_group])
    return out


def describe(scenes: Sequence[BenchScene]) -> str:
    """Return a table of the groups: scene count, obstacle counts and optimum lengths."""
    rows = []
    for name, members in by_group(scenes).items():
        counts = [len(s.scene.obstacles) for s in members]
        opt = [s.optimum for s in members]
        rows.append([name, len(members), f'{min(counts)}..{max(counts)}',
                     f'{np.median(opt):.2f}', f'{min(opt):.2f}..{max(opt):.2f}'])
    return table(['group', 'scenes', 'obstacles', 'optimum median (m)', 'optimum range (m)'],
                 rows)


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
    args = parser.parse_args(argv)
    scenes = build(n_random=random_count(args), seed=args.seed)
    run(scenes, quick=args.quick, out=args.out, seed=args.seed)
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Build the scene set and print its groups."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_common_arguments(parser)
    args = parser.parse_args(argv)
    scenes = build(n_random=random_count(args), seed=args.seed)
    print(describe(scenes))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
