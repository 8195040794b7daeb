"""
Shortening: shortened / raw path length per scene for every shortening mode.

Every successful improved plan's raw path is shortened with each mode of
:data:`apf_dwa_planner.core.SHORTENING_MODES` (``'paper'`` is the greedy pass of Section IV;
the others are the better variants offered beside it; ``'taut'`` pulls the path taut with
vertices off the raw points) with the planner's ``safety_margin``.
Prints medians and p95 of the ratio per group and mode, the time each mode takes, and the four
Fig. 13-like scenes beside the paper's 90.96 %, 87.70 %, 87.84 % and 93.29 %. The paper's
scenes are not published, so ours are look-alikes: compare the size of the effect, not the
digits.
"""

from __future__ import annotations

from pathlib import Path
import time
from typing import Any, Dict, List, Optional, Sequence

from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core import SHORTENING_MODES
from apf_dwa_planner.core.geometry import path_length
from apf_dwa_planner.core.shortening import shorten_path
from common import fmt
from common import out_dir
from common import pct
from common import pyplot
from common import save
from common import stats
from common import table
import numpy as np
import scene_set
from scene_set import BenchScene

PAPER_RATIOS: Dict[str, float] = {
    'paper_scene_1': 0.9096, 'paper_scene_2': 0.8770, 'paper_scene_3': 0.8784,
    'paper_scene_4': 0.9329,
}
"""Shortened / raw length the paper reports for its four Fig. 13 scenes."""


def shorten_all(scenes: Sequence[BenchScene], improved: Dict[str, PlanResult]
                ) -> List[Dict[str, Any]]:
    """
    Shorten every successful raw path of a solvable scene with every mode.

    Returns
    -------
    list of dict
        Per successful scene: ``name``, ``group``, ``raw`` (m), ``optimum`` (m), and per mode
        ``len_<mode>`` (m), ``ratio_<mode>`` (shortened / raw), ``ms_<mode>`` (time), plus
        ``path_<mode>`` (the shortened path) and ``planner_matches`` (the plan's own
        optimized path equals this module's shortening with the configured mode).

    """
    rows = []
    for bs in scenes:
        result = improved[bs.name]
        if not result.success or not bs.solvable:
            continue
        config = bs.config()
        row: Dict[str, Any] = {'name': bs.name, 'group': bs.group,
                               'raw': result.raw_length, 'optimum': bs.optimum,
                               'raw_path': result.raw_path}
        for mode in SHORTENING_MODES:
            t0 = time.perf_counter()
            short = shorten_path(result.raw_path, bs.scene.obstacles, config.safety_margin,
                                 mode)
            row[f'ms_{mode}'] = 1e3 * (time.perf_counter() - t0)
            row[f'path_{mode}'] = short
            row[f'len_{mode}'] = path_length(short)
            row[f'ratio_{mode}'] = (row[f'len_{mode}'] / result.raw_length
                                    if result.raw_length > 0 else float('nan'))
            if mode == config.shortening:
                row['planner_matches'] = bool(np.array_equal(short, result.optimized_path))
        rows.append(row)
    return rows


def _plot_paper_scenes(scenes: Sequence[BenchScene], rows: List[Dict[str, Any]],
                       folder: Path, written: List[str]) -> None:
    plt = pyplot()
    by_name = {r['name']: r for r in rows}
    names = [n for n in PAPER_RATIOS if n in by_name]
    if not names:
        return
    fig, axes = plt.subplots(2, 2, figsize=(10, 10))
    for ax, name in zip(axes.ravel(), names):
        bs = next(s for s in scenes if s.name == name)
        row = by_name[name]
        margin = bs.config().safety_margin
        for x, y, r in bs.scene.obstacles:
            ax.add_patch(plt.Circle((x, y), r, color='0.6'))
            ax.add_patch(plt.Circle((x, y), r + margin, fill=False, ls=':', color='0.5'))
        raw = row['raw_path']
        ax.plot(raw[:, 0], raw[:, 1], '-', color='tab:blue', lw=1,
                label=f'raw {row["raw"]:.2f} m')
        colours = ('tab:red', 'tab:orange', 'tab:green', 'tab:purple', 'tab:brown')
        for mode, colour in zip(SHORTENING_MODES, colours):
            p = row[f'path_{mode}']
            ax.plot(p[:, 0], p[:, 1], 'o-', ms=3, color=colour, lw=1.2,
                    label=f'{mode} {pct(row[f"ratio_{mode}"], 1)}')
        ref = bs.reference.path
        ax.plot(ref[:, 0], ref[:, 1], '--', color='k', lw=1,
                label=f'optimum {bs.optimum:.2f} m')
        if bs.scene.world_bounds:
            x0, y0, x1, y1 = bs.scene.world_bounds
            ax.set_xlim(x0, x1)
            ax.set_ylim(y0, y1)
        ax.set_aspect('equal')
        ax.set_title(f'{name} (paper: {pct(PAPER_RATIOS[name])})', fontsize=10)
        ax.legend(fontsize=7, loc='best')
    save(fig, folder, 'shortening_paper_scenes.png', written)


def run(scenes: Optional[Sequence[BenchScene]] = None, quick: bool = False,
        out: Optional[Path] = None, improved: Optional[Dict[str, PlanResult]] = None,
        seed: int = 0) -> Dict[str, Any]:
    """
    Run the shortening benchmark, print its tables and write its plots.

    Parameters
    ----------
    scenes : sequence of BenchScene, optional
        The scene set; only its solvable scenes are used.
    quick, seed
        When ``scenes`` is omitted, the set is built (:func:`scene_set.scenes_or_build`):
        20 random scenes per group with ``quick``, else 200, from base seed ``seed``.
    out : Path, optional
        Output folder (``out/bench`` when omitted).
    improved : dict of str to PlanResult, optional
        Improved plans already made, planned here when omitted.

    Returns
    -------
    dict
        ``groups`` (per group and mode: median, p95 and min of the ratio), ``paper_scenes``
        (rows of the Fig. 13 table), ``ms`` (median time per mode), ``mismatches``,
        ``plots``.

    """
    folder = out_dir(out)
    scenes = scene_set.solvable(scene_set.scenes_or_build(scenes, quick, seed))
    print(f'shortening: {len(scenes)} scenes, modes {", ".join(SHORTENING_MODES)}', flush=True)
    improved = scene_set.plans_or_make(improved, scenes, 'improved', 'shortening improved')
    rows = shorten_all(scenes, improved)
    groups: Dict[str, Dict[str, Dict[str, float]]] = {}
    names = list(scene_set.by_group([s for s in scenes if s.name in {r['name'] for r in rows}]))
    for group in names + ['all']:
        members = [r for r in rows if group in ('all', r['group'])]
        groups[group] = {m: stats(r[f'ratio_{m}'] for r in members) for m in SHORTENING_MODES}
    print('\nshortened / raw length (lower is shorter), improved APF paths')
    table_rows = []
    for group, per_mode in groups.items():
        for mode, st in per_mode.items():
            table_rows.append([group, mode, st['n'], pct(st['median']), pct(st['p95']),
                               pct(st['min'])])
    print(table(['group', 'mode', 'scenes', 'median', 'p95', 'min'], table_rows))
    ms = {m: stats(r[f'ms_{m}'] for r in rows)['median'] for m in SHORTENING_MODES}
    ms95 = {m: stats(r[f'ms_{m}'] for r in rows)['p95'] for m in SHORTENING_MODES}
    print('\nshortening time per path (ms): ' + ', '.join(
        f'{m} median {fmt(ms[m])} / p95 {fmt(ms95[m])}' for m in SHORTENING_MODES))

    by_name = {r['name']: r for r in rows}
    paper_rows = []
    for name, theirs in PAPER_RATIOS.items():
        row = by_name.get(name)
        if row is None:
            status = improved[name].status.value if name in improved else 'not in the set'
            paper_rows.append([name, '-', *(['-'] * len(SHORTENING_MODES)), pct(theirs),
                               status])
            continue
        paper_rows.append([name, f'{row["raw"]:.2f}',
                           *(pct(row[f'ratio_{m}']) for m in SHORTENING_MODES), pct(theirs),
                           f'{row["optimum"]:.2f}'])
    print('\nFig. 13-like scenes: shortened / raw')
    print(table(['scene', 'raw (m)', *SHORTENING_MODES, 'Hu et al. 2019', 'optimum (m)'],
                paper_rows))
    mismatches = [r['name'] for r in rows if not r.get('planner_matches', True)]
    if mismatches:
        print(f'warning: plan() shortened differently from shorten_path() on '
              f'{len(mismatches)} scenes: {", ".join(mismatches[:10])}')

    written: List[str] = []
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 4))
    data, labels = [], []
    for group in groups:
        members = [r for r in rows if group in ('all', r['group'])]
        for mode in SHORTENING_MODES:
            data.append([100 * r[f'ratio_{mode}'] for r in members])
            labels.append(f'{group}\n{mode}')
    ax.boxplot(data, showfliers=True)
    ax.set_xticks(np.arange(1, len(labels) + 1), labels, fontsize=6)
    ax.set_ylabel('shortened / raw (%)')
    ax.set_title('Path shortening per group and mode')
    save(fig, folder, 'shortening_ratios.png', written)
    _plot_paper_scenes(scenes, rows, folder, written)
    return {'groups': groups, 'paper_scenes': paper_rows, 'ms': ms, 'ms_p95': ms95,
            'mismatches': mismatches, 'plots': written, 'rows': rows}


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line entry: ``python bench/shortening.py [--quick] [--out DIR]``."""
    return scene_set.run_main(__doc__, run, argv)


if __name__ == '__main__':
    raise SystemExit(main())
