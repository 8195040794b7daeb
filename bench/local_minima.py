"""
Local minima: success rate of classic and improved APF per scene group, and the escapes.

Only the solvable scenes of the set are used (the ``unsolvable`` group is measured by
:mod:`targets`): each has a path that keeps ``safety_margin`` from the obstacles (checked with
the exact reference solver), so the goal is that the improved method reaches the goal on
every one of them. Classic APF stops at the first local minimum. Prints a table per group and
one line per built-in scene, lists every scene where the improved method failed, and plots the
success rates.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from apf_dwa_planner.core import PlanResult
from common import out_dir
from common import pct
from common import pyplot
from common import save
from common import stats
from common import table
import numpy as np
import scene_set
from scene_set import BenchScene


def summarise(scenes: Sequence[BenchScene], improved: Dict[str, PlanResult],
              classic: Dict[str, PlanResult]) -> List[Dict[str, Any]]:
    """Return one row per group (and ``all``) with success rates and escape counts."""
    groups = scene_set.by_group(scenes)
    groups['all'] = list(scenes)
    rows = []
    for name, members in groups.items():
        imp = [improved[s.name] for s in members]
        cls = [classic[s.name] for s in members]
        escapes = [r.num_escapes for r in imp if r.success]
        rows.append({
            'group': name, 'scenes': len(members),
            'classic_success': float(np.mean([r.success for r in cls])),
            'improved_success': float(np.mean([r.success for r in imp])),
            'improved_failures': sum(1 for r in imp if not r.success),
            'escapes_total': int(sum(escapes)),
            'escapes_mean': stats(escapes)['mean'],
            'escapes_max': int(max(escapes)) if escapes else 0,
            'scenes_with_escape': sum(1 for e in escapes if e > 0),
        })
    return rows


def run(scenes: Optional[Sequence[BenchScene]] = None, quick: bool = False,
        out: Optional[Path] = None, improved: Optional[Dict[str, PlanResult]] = None,
        classic: Optional[Dict[str, PlanResult]] = None, seed: int = 0) -> Dict[str, Any]:
    """
    Run the local-minimum benchmark, print its tables and write its plot.

    Parameters
    ----------
    scenes, quick, seed
        The scene set, or how to build it: see :func:`scene_set.scenes_or_build`. Its
        unsolvable scenes are left out.
    out : Path, optional
        Output folder (``out/bench`` when omitted).
    improved, classic : dict of str to PlanResult, optional
        Plans already made (by :func:`scene_set.plan_all`), planned here when omitted.

    Returns
    -------
    dict
        ``groups`` (the rows), ``failures`` (improved failures as name, status, message),
        ``plots``.

    """
    folder = out_dir(out)
    scenes = scene_set.solvable(scene_set.scenes_or_build(scenes, quick, seed))
    print(f'local minima: {len(scenes)} scenes, classic and improved', flush=True)
    improved = scene_set.plans_or_make(improved, scenes, 'improved', 'local minima improved')
    classic = scene_set.plans_or_make(classic, scenes, 'classic', 'local minima classic')
    rows = summarise(scenes, improved, classic)
    print('\nsuccess rate per group (every scene has a path with the safety margin)')
    print(table(['group', 'scenes', 'classic', 'improved', 'improved failures',
                 'escapes (total)', 'escapes / scene', 'max', 'scenes with escapes'],
                [[r['group'], r['scenes'], pct(r['classic_success'], 1),
                  pct(r['improved_success'], 1), r['improved_failures'], r['escapes_total'],
                  f'{r["escapes_mean"]:.2f}', r['escapes_max'], r['scenes_with_escape']]
                 for r in rows]))
    builtin = [s for s in scenes if s.group in scene_set.BUILTIN_GROUPS]
    print('\nbuilt-in scenes')
    print(table(['scene', 'trap', 'classic', 'improved', 'escapes', 'iterations'],
                [[s.name, 'yes' if s.scene.trap else 'no', classic[s.name].status.value,
                  improved[s.name].status.value, improved[s.name].num_escapes,
                  improved[s.name].iterations] for s in builtin]))
    failures = [(s.name, improved[s.name].status.value, improved[s.name].message)
                for s in scenes if not improved[s.name].success]
    if failures:
        print(f'\nimproved APF failed on {len(failures)} solvable scenes:')
        for name, status, message in failures[:30]:
            print(f'  {name}: {status}: {message}')
        if len(failures) > 30:
            print(f'  ... and {len(failures) - 30} more')
    else:
        print('\nimproved APF reached the goal on every scene')
    trap_bad = [s.name for s in scenes if s.scene.trap and classic[s.name].success]
    if trap_bad:
        print(f'classic APF succeeded on trap scenes (unexpected): {", ".join(trap_bad)}')

    written: List[str] = []
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.8))
    names = [r['group'] for r in rows]
    x = np.arange(len(rows))
    ax.bar(x - 0.2, [100 * r['classic_success'] for r in rows], 0.4, label='classic APF')
    ax.bar(x + 0.2, [100 * r['improved_success'] for r in rows], 0.4, label='improved APF')
    ax.set_xticks(x, names, fontsize=8)
    ax.set_ylabel('success (%)')
    ax.set_ylim(0, 105)
    ax.set_title('Reaching the goal on solvable scenes')
    ax.legend(fontsize=8)
    save(fig, folder, 'local_minima_success.png', written)
    return {'groups': rows, 'failures': failures, 'plots': written}


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line entry: ``python bench/local_minima.py [--quick] [--out DIR]``."""
    return scene_set.run_main(__doc__, run, argv)


if __name__ == '__main__':
    raise SystemExit(main())
