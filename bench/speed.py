"""
Speed: planning time of improved APF + shortening against classic APF, and its scaling.

1. Per scene, on the random 10 m x 10 m scenes with 5..25 obstacles of radius 0.5 m: the wall
   time of ``plan()`` (improved method plus the paper's shortening) and of the classic method,
   interleaved, each the median of ``repeats`` runs. Medians and p95 over scenes; the ratio
   improved / classic per scene where both succeed (the paper's Fig. 14a claim: about the
   same). The core's classic method shortens its path too; the ratio against the classic walk
   alone (its shortening, timed separately, subtracted) is printed beside it.
2. Scaling with the obstacle count 10, 100, 1,000 and 10,000 at a constant density of 0.1
   obstacles per m^2 (1,000 obstacles in the issue's 100 m x 100 m world; worlds of 10, 31.6,
   100 and 316 m), radius 0.5 m, corner to corner. These scenes are not checked with the
   reference solver (too large); the success count is printed. ``timeout`` and
   ``max_iterations`` are raised for them so that the long walks can finish.
3. A cProfile of the planner on one typical scene (the one with the median time) and on a
   1,000-obstacle scene, top entries by own time.

All times come from this run only; compare ratios, never absolute times across runs.
"""

from __future__ import annotations

import cProfile
import io
import math
from pathlib import Path
import pstats
import time
from typing import Any, Dict, List, Optional, Sequence

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.shortening import shorten_path
from apf_dwa_planner.tools.scenes import random_scene
from apf_dwa_planner.tools.scenes import Scene
from common import fmt
from common import out_dir
from common import Progress
from common import pyplot
from common import save
from common import stats
from common import table
import numpy as np
import scene_set
from scene_set import BenchScene

DENSITY = 0.1
"""Obstacles per m^2 of the scaling scenes (1,000 in 100 m x 100 m)."""

SIZES = (10, 100, 1000, 10000)
"""Obstacle counts of the scaling benchmark."""


def _timed_plan(scene: Scene, config: PlannerConfig, method: str) -> Any:
    """Run ``plan`` once; return (result, wall time in s)."""
    t0 = time.perf_counter()
    result = plan(scene.start, scene.goal, scene.obstacles, config, method=method)
    return result, time.perf_counter() - t0


def time_scenes(scenes: Sequence[BenchScene], repeats: int = 3) -> List[Dict[str, Any]]:
    """
    Time both methods on every scene, interleaved.

    Parameters
    ----------
    scenes : sequence of BenchScene
        Scenes to plan.
    repeats : int
        Runs per scene and method; the median is kept.

    Returns
    -------
    list of dict
        Per scene: ``name``, ``n_obstacles``, ``improved_s``, ``classic_s``,
        ``classic_walk_s`` (classic minus its shortening), ``improved_ok``, ``classic_ok``,
        ``iterations``, ``us_per_step``.

    """
    rows = []
    progress = Progress('speed per scene', len(scenes))
    for bs in scenes:
        config = bs.config()
        imp_t, cls_t, short_t = [], [], []
        for _ in range(repeats):
            imp, t_imp = _timed_plan(bs.scene, config, 'improved')
            cls, t_cls = _timed_plan(bs.scene, config, 'classic')
            imp_t.append(t_imp)
            cls_t.append(t_cls)
            if cls.success:
                t0 = time.perf_counter()
                shorten_path(cls.raw_path, bs.scene.obstacles, config.safety_margin,
                             config.shortening)
                short_t.append(time.perf_counter() - t0)
        improved_s = float(np.median(imp_t))
        classic_s = float(np.median(cls_t))
        rows.append({
            'name': bs.name, 'n_obstacles': len(bs.scene.obstacles),
            'improved_s': improved_s, 'classic_s': classic_s,
            'classic_walk_s': classic_s - float(np.median(short_t)) if short_t else math.nan,
            'improved_ok': imp.success, 'classic_ok': cls.success,
            'iterations': imp.iterations,
            'us_per_step': 1e6 * improved_s / max(1, imp.iterations),
        })
        progress.step()
    return rows


def scaling_scene(n_obstacles: int, seed: int) -> Scene:
    """Return a corner-to-corner scene with ``n_obstacles`` of radius 0.5 m at :data:`DENSITY`."""
    size = math.sqrt(n_obstacles / DENSITY)
    return random_scene(seed, n_obstacles=n_obstacles, radius=(0.5, 0.5), size=size)


def time_scaling(sizes: Sequence[int], seeds: int, seed: int = 0) -> List[Dict[str, Any]]:
    """
    Plan ``seeds`` scaling scenes per obstacle count with both methods.

    Returns
    -------
    list of dict
        Per obstacle count: ``n``, ``world_m``, ``scenes``, ``improved_ok``, ``classic_ok``,
        ``improved_ms`` (median over successful scenes), ``classic_ms``, ``us_per_step``
        (median), ``steps`` (median), ``times_ms`` (every improved time).

    """
    rows = []
    progress = Progress('speed scaling', len(sizes) * seeds, every=0.0)
    for n in sizes:
        imp_ms, cls_ms, per_step, steps = [], [], [], []
        imp_ok = cls_ok = 0
        for k in range(seeds):
            scene = scaling_scene(n, seed * 1000 + 7 * n + k)
            side = scene.world_bounds[2]
            config = PlannerConfig(world_bounds=scene.world_bounds, timeout=120.0,
                                   max_iterations=10 * int(4 * side / 0.1) + 10000)
            imp, t_imp = _timed_plan(scene, config, 'improved')
            cls, t_cls = _timed_plan(scene, config, 'classic')
            if imp.success:
                imp_ok += 1
                imp_ms.append(1e3 * t_imp)
                per_step.append(1e6 * t_imp / max(1, imp.iterations))
                steps.append(imp.iterations)
            if cls.success:
                cls_ok += 1
                cls_ms.append(1e3 * t_cls)
            progress.step()
        rows.append({
            'n': n, 'world_m': math.sqrt(n / DENSITY), 'scenes': seeds,
            'improved_ok': imp_ok, 'classic_ok': cls_ok,
            'improved_ms': stats(imp_ms)['median'], 'classic_ms': stats(cls_ms)['median'],
            'us_per_step': stats(per_step)['median'], 'steps': stats(steps)['median'],
            'times_ms': imp_ms,
        })
    return rows


def profile(scene: Scene, config: PlannerConfig, runs: int, top: int = 20) -> str:
    """Profile ``runs`` improved plans of ``scene``; return the top entries (own, cumulative)."""
    profiler = cProfile.Profile()
    profiler.enable()
    for _ in range(runs):
        plan(scene.start, scene.goal, scene.obstacles, config, method='improved')
    profiler.disable()
    text = io.StringIO()
    st = pstats.Stats(profiler, stream=text)
    st.strip_dirs().sort_stats('tottime').print_stats(top)
    text.write('\nby cumulative time:\n')
    st.sort_stats('cumulative').print_stats(top // 2)
    lines = [line for line in text.getvalue().splitlines()
             if line.strip() and not line.lstrip().startswith(('Ordered by', 'List reduced'))]
    return '\n'.join(lines)


def _plots(rows: List[Dict[str, Any]], scaling: List[Dict[str, Any]], folder: Path,
           written: List[str]) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    imp = np.sort([1e3 * r['improved_s'] for r in rows])
    cls = np.sort([1e3 * r['classic_s'] for r in rows])
    ax[0].plot(imp, np.linspace(0, 1, len(imp)), label='improved + shortening (all scenes)')
    ax[0].plot(cls, np.linspace(0, 1, len(cls)), label='classic (all scenes)')
    ax[0].set_xscale('log')
    ax[0].set_xlabel('planning time per scene (ms)')
    ax[0].set_ylabel('fraction of scenes')
    ax[0].set_title('10 m x 10 m, 5..25 obstacles r = 0.5 m')
    ax[0].legend(fontsize=8)
    both = [r for r in rows if r['improved_ok'] and r['classic_ok']]
    if both:
        ax[1].scatter([1e3 * r['classic_s'] for r in both], [1e3 * r['improved_s'] for r in both],
                      s=8)
        hi = max(max(1e3 * r['classic_s'], 1e3 * r['improved_s']) for r in both)
        ax[1].plot([0, hi], [0, hi], 'k--', lw=0.8, label='equal')
        ax[1].plot([0, hi], [0, 1.2 * hi], 'r:', lw=0.8, label='1.2x')
        ax[1].legend(fontsize=8)
    ax[1].set_xlabel('classic (ms)')
    ax[1].set_ylabel('improved + shortening (ms)')
    ax[1].set_title('scenes where both succeed (Fig. 14a)')
    save(fig, folder, 'speed_per_scene.png', written)

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    ns = [r['n'] for r in scaling]
    ax[0].loglog(ns, [r['improved_ms'] for r in scaling], 'o-', label='improved + shortening')
    ax[0].loglog(ns, [r['classic_ms'] for r in scaling], 's--', label='classic')
    ax[0].axhline(50.0, color='r', lw=0.8, ls=':', label='50 ms target (1,000 obstacles)')
    ax[0].set_xlabel('obstacles (density 0.1 / m^2)')
    ax[0].set_ylabel('planning time, median (ms)')
    ax[0].legend(fontsize=8)
    ax[1].semilogx(ns, [r['us_per_step'] for r in scaling], 'o-')
    ax[1].set_xlabel('obstacles')
    ax[1].set_ylabel('time per planning step (us)')
    ax[1].set_ylim(bottom=0)
    save(fig, folder, 'speed_scaling.png', written)


def run(scenes: Optional[Sequence[BenchScene]] = None, quick: bool = False,
        out: Optional[Path] = None, repeats: Optional[int] = None,
        sizes: Optional[Sequence[int]] = None, seeds: Optional[int] = None,
        profile_runs: Optional[int] = None, seed: int = 0) -> Dict[str, Any]:
    """
    Run the speed benchmark, print its tables and write its plots.

    Parameters
    ----------
    scenes : sequence of BenchScene, optional
        The scene set (built with :func:`scene_set.build` when omitted); only the
        ``random_r0.5`` group is timed.
    quick : bool
        Fewer scenes, repeats and sizes (no 10,000).
    out : Path, optional
        Output folder.
    repeats, sizes, seeds, profile_runs : optional
        Override the per-scene repeats, the scaling obstacle counts, the scaling scenes per
        count and the profiled runs.
    seed : int
        Base seed.

    Returns
    -------
    dict
        The figures of the summary (times in ms) and the plot paths under ``plots``.

    """
    folder = out_dir(out)
    scenes = scene_set.scenes_or_build(scenes, quick, seed)
    repeats = repeats if repeats is not None else (1 if quick else 3)
    sizes = sizes if sizes is not None else (SIZES[:3] if quick else SIZES)
    seeds = seeds if seeds is not None else (2 if quick else 5)
    profile_runs = profile_runs if profile_runs is not None else (5 if quick else 50)
    timed = [s for s in scenes if s.group == 'random_r0.5']
    print(f'speed: {len(timed)} random 10 x 10 scenes, {repeats} runs each and method',
          flush=True)
    warm = timed[0]
    plan(warm.scene.start, warm.scene.goal, warm.scene.obstacles, warm.config())
    rows = time_scenes(timed, repeats)

    imp = stats(1e3 * r['improved_s'] for r in rows)
    imp_ok = stats(1e3 * r['improved_s'] for r in rows if r['improved_ok'])
    cls = stats(1e3 * r['classic_s'] for r in rows)
    both = [r for r in rows if r['improved_ok'] and r['classic_ok']]
    ratio = stats(r['improved_s'] / r['classic_s'] for r in both)
    ratio_walk = stats(r['improved_s'] / r['classic_walk_s'] for r in both
                       if r['classic_walk_s'] > 0)
    sum_ratio = (sum(r['improved_s'] for r in both) / sum(r['classic_s'] for r in both)
                 if both else math.nan)
    per_step = stats(r['us_per_step'] for r in rows if r['improved_ok'])
    print('\nplanning time per scene (ms), random_r0.5, median of the runs per scene')
    print(table(['method', 'scenes', 'median', 'p95', 'max'], [
        ['improved + shortening (all)', imp['n'], fmt(imp['median']), fmt(imp['p95']),
         fmt(imp['max'])],
        ['improved + shortening (success)', imp_ok['n'], fmt(imp_ok['median']),
         fmt(imp_ok['p95']), fmt(imp_ok['max'])],
        ['classic (all)', cls['n'], fmt(cls['median']), fmt(cls['p95']), fmt(cls['max'])],
    ]))
    print(f'\nimproved / classic on the {len(both)} scenes where both succeed: median '
          f'{fmt(ratio["median"])}x, p95 {fmt(ratio["p95"])}x, ratio of sums '
          f'{fmt(sum_ratio)}x (target <= 1.2x)')
    print(f'improved / classic walk without its shortening: median '
          f'{fmt(ratio_walk["median"])}x, p95 {fmt(ratio_walk["p95"])}x')
    print(f'time per planning step (improved, success): median {fmt(per_step["median"], 1)} us,'
          f' p95 {fmt(per_step["p95"], 1)} us')

    print(f'\nspeed: scaling, {seeds} scenes per obstacle count, density {DENSITY} / m^2',
          flush=True)
    scaling = time_scaling(sizes, seeds, seed)
    print(table(['obstacles', 'world (m)', 'improved ok', 'classic ok', 'improved median (ms)',
                 'classic median (ms)', 'steps', 'us / step'],
                [[r['n'], f'{r["world_m"]:.1f}', f'{r["improved_ok"]}/{r["scenes"]}',
                  f'{r["classic_ok"]}/{r["scenes"]}', fmt(r['improved_ms'], 2),
                  fmt(r['classic_ms'], 2), fmt(r['steps'], 0), fmt(r['us_per_step'], 1)]
                 for r in scaling]))
    t_1000 = next((r['improved_ms'] for r in scaling if r['n'] == 1000), math.nan)
    if math.isfinite(t_1000):
        print(f'1,000 obstacles in 100 m x 100 m: median {t_1000:.2f} ms (target <= 50 ms)')

    by_time = sorted(rows, key=lambda r: r['improved_s'])
    typical_name = by_time[len(by_time) // 2]['name']
    typical = next(s for s in timed if s.name == typical_name)
    print(f'\nspeed: cProfile of {profile_runs} improved plans of {typical_name} '
          f'({len(typical.scene.obstacles)} obstacles), top entries by own time', flush=True)
    prof_small = profile(typical.scene, typical.config(), profile_runs)
    print(prof_small)
    big = scaling_scene(1000, seed * 1000 + 7 * 1000)
    big_config = PlannerConfig(world_bounds=big.world_bounds, timeout=120.0,
                               max_iterations=100000)
    big_runs = max(1, profile_runs // 10)
    print(f'\nspeed: cProfile of {big_runs} improved plans of a 1,000-obstacle scene',
          flush=True)
    prof_big = profile(big, big_config, big_runs)
    print(prof_big)
    (folder / 'profile.txt').write_text(
        f'{typical_name}, {profile_runs} runs\n{prof_small}\n\n'
        f'1,000 obstacles, {big_runs} runs\n{prof_big}\n')
    print(f'  wrote {folder / "profile.txt"}')

    written: List[str] = []
    _plots(rows, scaling, folder, written)
    return {
        'scenes': len(rows), 'repeats': repeats,
        'improved_median_ms': imp['median'], 'improved_p95_ms': imp['p95'],
        'classic_median_ms': cls['median'], 'classic_p95_ms': cls['p95'],
        'both_succeed': len(both), 'ratio_median': ratio['median'], 'ratio_p95': ratio['p95'],
        'ratio_of_sums': sum_ratio, 'ratio_walk_median': ratio_walk['median'],
        'us_per_step_median': per_step['median'],
        'scaling': [dict(r, times_ms=None) for r in scaling], 'ms_1000': t_1000,
        'profile_scene': typical_name, 'profile': prof_small, 'profile_1000': prof_big,
        'plots': written,
    }


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line entry: ``python bench/speed.py [--quick] [--out DIR]``."""
    return scene_set.run_main(__doc__, run, argv)


if __name__ == '__main__':
    raise SystemExit(main())
