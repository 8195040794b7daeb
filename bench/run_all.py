"""
Run every benchmark in order and print the summary the README quotes (``make bench``).

Order: speed, local minima, shortening, optimality, the targets of issue 8, the escapes side
by side with what the score G decides and the targets of issue 14 (:mod:`escapes`), the
timeout sweep (:mod:`timeouts`), the targets of issue 10 on occupancy maps (:mod:`maps`;
``--skip-maps`` leaves them out), ROS round trip, the targets of issue 15 for a moving robot
(:mod:`missions`; ``--skip-missions`` leaves them out).
The scene set is built once (seeded; 200 solvable random scenes per random group and as many
unbounded twins, 20 with ``--quick``; 80 U traps; the unsolvable scenes). The improved and
classic plans are made once, each timed as the minimum of ``--repeats`` runs (3), and shared
by the local-minimum, shortening, optimality and target parts; the speed part times its own
runs. The summary (the targets tables first) is printed at the end and written to
``out/bench/summary.txt`` (and ``summary.json``; the maps' figures are in ``maps.json``)
beside the plots. Times are from this run
only: quote ratios measured in one run, never compare absolute times across runs.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
import traceback
from typing import Any, Callable, Dict, List, Optional, Sequence

from apf_dwa_planner.core import SHORTENING_MODES
from common import add_common_arguments
from common import fmt
from common import out_dir
from common import pct
from common import random_count
from common import table
import escapes
import local_minima
import maps
import metrics
import optimality
import scene_set
import shortening
import speed
import targets
import timeouts


def _section(title: str) -> None:
    print(f'\n{"=" * 78}\n{title}\n{"=" * 78}', flush=True)


def _guard(name: str, fn: Callable[[], Dict[str, Any]], failed: List[str]) -> Dict[str, Any]:
    """Run one benchmark; on an exception print it and go on with the next."""
    try:
        return fn()
    except Exception:  # a broken part must not hide the others' figures
        traceback.print_exc()
        failed.append(name)
        return {'error': traceback.format_exc(limit=1).strip().splitlines()[-1]}


def summary_text(results: Dict[str, Dict[str, Any]], n_random: int, quick: bool,
                 map_results: Optional[Dict[str, Any]] = None) -> str:
    """Format the final summary block from the parts' results (and the maps' part)."""
    lines = [f'apf_dwa_planner benchmark summary ({"QUICK, not for quoting" if quick else "full"}'
             f', {n_random} random scenes per group, {platform.python_version()}, '
             f'{platform.machine()})']
    tg = results.get('targets', {})
    if tg and 'error' not in tg:
        lines += ['', f'Targets of issue 8 ({tg["solvable"]} solvable scenes: built-in, random '
                  f'with and without bounds, U traps; {tg["unsolvable"]} unsolvable scenes; '
                  f'times are the min of {tg.get("repeats", 3)} runs):']
        lines.append(table(['figure', 'value', 'target', 'verdict'], tg['targets']))
        lines.append(f'  overshoot: after the raw path first comes within '
                     f'{metrics.APPROACH_RADIUS:g} m of the goal, a later point farther from it '
                     f'than the closest approach so far by more than goal_tolerance '
                     f'(bench/metrics.py)')
        lines.append(f'  raw path clearance min {fmt(tg["clearance_min"], 4)} m (below '
                     f'safety_margin in {len(tg["margin_violations"])} scenes, inside an '
                     f'obstacle in {len(tg["collisions"])}); local minima near the goal in '
                     f'{len(tg["minima_near_goal"])} scenes; Bug2 fallback in '
                     f'{len(tg["fallback_scenes"])} scenes; repeated plans disagree in '
                     f'{len(tg["inconsistent"])}')
        if tg['failures']:
            lines.append('  improved failed on: ' + ', '.join(
                f'{n} ({s})' for n, s, _ in tg['failures'][:8])
                + (' ...' if len(tg['failures']) > 8 else ''))
    es = results.get('escapes', {})
    if es and 'error' not in es:
        lines += ['', 'The escapes on the same circle scenes (issue 14; default shortening):',
                  table(es['escapes']['headers'], es['escapes']['rows']),
                  'What the score G decides (every plan again with G changed):',
                  table(es['score']['headers'], es['score']['rows']),
                  'Targets of issue 14 (default settings):',
                  table(['figure', 'value', 'target', 'verdict'], es['targets']['rows'])]
    to = results.get('timeouts', {})
    if to and 'error' not in to:
        lines += ['', f'timeout holds: {to["within"]} of {to["plans"]} plans within timeout + '
                  f'max(2 ms, 5 %) (budgets 1 ms to 1 s; target 100 %):',
                  table(['plans on', 'plans', 'within', 'worst overrun, ms', 'statuses'],
                        to['rows'])]
    if map_results:
        lines.append('')
        if 'error' in map_results:
            lines.append(f'Targets of issue 10 (maps): not measured: {map_results["error"]}')
        else:
            lines += maps.summary_lines(map_results)
    sp = results.get('speed', {})
    if 'error' not in sp and sp:
        lines += [
            '',
            f'Speed (random 10 x 10 m, 5..25 obstacles r = 0.5 m, {sp["scenes"]} scenes, '
            f'median of {sp["repeats"]} runs each):',
            f'  improved + shortening: median {fmt(sp["improved_median_ms"])} ms, '
            f'p95 {fmt(sp["improved_p95_ms"])} ms (targets 1 ms / 5 ms)',
            f'  classic:               median {fmt(sp["classic_median_ms"])} ms, '
            f'p95 {fmt(sp["classic_p95_ms"])} ms',
            f'  improved / classic where both succeed ({sp["both_succeed"]} scenes): median '
            f'{fmt(sp["ratio_median"], 2)}x, p95 {fmt(sp["ratio_p95"], 2)}x, ratio of sums '
            f'{fmt(sp["ratio_of_sums"], 2)}x (target <= 1.2x); vs the classic walk without '
            f'shortening {fmt(sp["ratio_walk_median"], 2)}x',
            '  scaling (density 0.1 obstacles / m^2, improved + shortening, median ms; '
            'us per step):',
        ]
        for r in sp['scaling']:
            lines.append(f'    {r["n"]:>6} obstacles, {r["world_m"]:6.1f} m world: '
                         f'{fmt(r["improved_ms"], 2):>9} ms, {fmt(r["us_per_step"], 1):>7} us'
                         f'/step, {r["improved_ok"]}/{r["scenes"]} reached the goal')
        lines.append(f'  1,000 obstacles in 100 x 100 m: {fmt(sp["ms_1000"], 2)} ms '
                     f'(target <= 50 ms)')
    lm = results.get('local_minima', {})
    if lm and 'error' not in lm:
        lines += ['', 'Local minima (success rate on solvable scenes; escapes per scene):']
        lines.append(table(['group', 'scenes', 'classic', 'improved', 'escapes / scene'],
                           [[r['group'], r['scenes'], pct(r['classic_success'], 1),
                             pct(r['improved_success'], 1), f'{r["escapes_mean"]:.2f}']
                            for r in lm['groups']]))
        if lm['failures']:
            lines.append('  improved failed on: ' + ', '.join(
                f'{n} ({s})' for n, s, _ in lm['failures'][:12])
                + (' ...' if len(lm['failures']) > 12 else ''))
    sh = results.get('shortening', {})
    if sh and 'error' not in sh:
        lines += ['', 'Shortening (shortened / raw, median over all successful scenes):']
        allg = sh['groups']['all']
        lines.append('  ' + ', '.join(
            f'{m} {pct(st["median"])} (p95 {pct(st["p95"])}, {fmt(sh["ms"][m], 2)} ms)'
            for m, st in allg.items()))
        lines.append(table(['scene', 'raw (m)', *SHORTENING_MODES, 'Hu et al. 2019',
                            'optimum (m)'], sh['paper_scenes']))
    op = results.get('optimality', {})
    if op and 'error' not in op:
        allg = op['groups']['all']
        lines += ['', 'Optimality (length / exact optimum with clearance = safety_margin, '
                  'all scenes):']
        lines.append(table(['path', 'median', 'p95', '<= 1.05', '<= 1.02'],
                           [[k, fmt(st['median'], 4), fmt(st['p95'], 4),
                             pct(st['within_5'], 1), pct(st['within_2'], 1)]
                            for k, st in allg.items()]))
        lines.append(f'  paper pass within 5 % at the median: '
                     f'{"met" if op["paper_ok"] else "NOT met"}; best variant '
                     f'({op["best_mode"]}) within 2 %: {"met" if op["best_ok"] else "NOT met"}')
    rt = results.get('ros_roundtrip', {})
    if rt:
        lines.append('')
        if 'error' in rt:
            lines.append(f'ROS round trip: not measured: {rt["error"]}')
        else:
            ov = rt['overhead_ms']
            ov_met = ov['median'] <= 2.0 and ov['p95'] <= 5.0
            lines += [
                f'ROS round trip ({rt["answered"]} goals, 25 obstacles, node in another '
                f'process; {rt["lost"]} lost, {rt["correct"]}/{rt["answered"]} agree with the '
                f'reference):',
                f'  goal -> optimized_path: median {fmt(rt["latency_ms"]["median"], 2)} ms, '
                f'p95 {fmt(rt["latency_ms"]["p95"], 2)} ms',
                f'  of which planning (planning_time_ms): median '
                f'{fmt(rt["planning_ms"]["median"], 2)} ms, p95 '
                f'{fmt(rt["planning_ms"]["p95"], 2)} ms; the rest (transport, messages, '
                f'executors): median {fmt(rt["overhead_ms"]["median"], 2)} ms, p95 '
                f'{fmt(rt["overhead_ms"]["p95"], 2)} ms (target of issue 16: median <= 2 ms, '
                f'p95 <= 5 ms: {"met" if ov_met else "NOT met"})',
                f'  round trip p95 target of issue 8 (<= 15 ms with 25 obstacles): '
                f'{targets.verdict_text(targets.verdict("ros_p95_ms", rt["latency_ms"]["p95"]))}',
            ]
            split = rt.get('split', {})
            counted = max((st['n'] for st in split.values()), default=0)
            if counted:
                lines.append(f'  where the time goes ({counted} goals; marks of the node and '
                             f'the client, from the system clock both read):')
                lines.append(table(['step (ms)', 'median', 'p95', 'max'],
                                   [[label, fmt(st['median']), fmt(st['p95']), fmt(st['max'])]
                                    for label, st in split.items()]))
            else:
                lines.append('  where the time goes: no marks (the node printed no TIMINGS '
                             'line; it did not exit cleanly)')
    return '\n'.join(lines)


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()
                if not str(k).startswith('path_') and k not in ('raw_path', 'rows')}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, 'tolist'):
        return value.tolist()
    return value


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run all benchmarks; return 1 when one of them raised, else 0."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_common_arguments(parser)
    parser.add_argument('--goals', type=int, default=None,
                        help='goals of the ROS round trip (default 200, 20 with --quick)')
    parser.add_argument('--skip-ros', action='store_true',
                        help='skip the parts that run the node: the ROS round trip and the '
                             'missions of issue 15')
    parser.add_argument('--skip-maps', action='store_true',
                        help='skip the targets of issue 10 on occupancy maps')
    parser.add_argument('--skip-missions', action='store_true',
                        help='skip the targets of issue 15 (a robot in a world being mapped)')
    parser.add_argument('--repeats', type=int, default=3,
                        help='runs per timed plan of the targets, the minimum is kept (3)')
    args = parser.parse_args(argv)
    t0 = time.monotonic()
    folder = out_dir(args.out)
    n_random = random_count(args)
    failed: List[str] = []
    results: Dict[str, Dict[str, Any]] = {}

    _section(f'scene set: built-in scenes, {n_random} solvable random scenes per group with '
             f'and without bounds, U traps, unsolvable scenes')
    scenes = scene_set.build(n_random=n_random, seed=args.seed)
    print(scene_set.describe(scenes))

    _section('a. speed (issue 2)')
    results['speed'] = _guard('speed', lambda: speed.run(
        scenes, quick=args.quick, out=folder, seed=args.seed), failed)

    _section('b. local minima')
    timing = targets.time_plans(scenes, args.repeats,
                                label=f'planning improved and classic (min of {args.repeats})')
    improved = {name: t['improved'] for name, t in timing.items()}
    classic = {name: t['classic'] for name, t in timing.items()}
    results['local_minima'] = _guard('local_minima', lambda: local_minima.run(
        scenes, out=folder, improved=improved, classic=classic), failed)

    _section('c. shortening')
    results['shortening'] = _guard('shortening', lambda: shortening.run(
        scenes, out=folder, improved=improved), failed)

    _section('d. optimality')
    rows = results['shortening'].get('rows')
    results['optimality'] = _guard('optimality', lambda: optimality.run(
        scenes, out=folder, improved=improved, rows=rows), failed)

    _section('e. targets of issue 8')
    rows = results['shortening'].get('rows')
    results['targets'] = _guard('targets', lambda: dict(targets.run(
        scenes, out=folder, timing=timing, rows=rows), repeats=args.repeats), failed)

    _section('e2. the escapes side by side, the score G, the targets of issue 14')
    results['escapes'] = _guard('escapes', lambda: escapes.run(
        scenes, out=folder, repeats=args.repeats), failed)

    _section('e3. timeout holds (issue 14)')

    def timeout_part() -> Dict[str, Any]:
        done = timeouts.run(quick=args.quick, seed=args.seed, n_random=n_random)
        timeouts.print_report(done)
        return done

    results['timeouts'] = _guard('timeouts', timeout_part, failed)

    map_results: Dict[str, Any] = {}
    if not args.skip_maps:
        _section('f. targets of issue 10 on occupancy maps')
        map_results = _guard('maps', lambda: maps.run(
            quick=args.quick, out=folder, seed=args.seed), failed)

    if not args.skip_ros:
        _section('g. ROS round trip')

        def round_trip() -> Dict[str, Any]:
            import ros_roundtrip  # rclpy is imported only when the round trip runs
            return ros_roundtrip.run(goals=args.goals, quick=args.quick, out=folder,
                                     seed=args.seed)

        results['ros_roundtrip'] = _guard('ros_roundtrip', round_trip, failed)
        if 'error' in results['ros_roundtrip'] and 'ros_roundtrip' not in failed:
            failed.append('ros_roundtrip')

    # Issue 15's part: its own module, its summary after the others'.
    mission_lines: List[str] = []
    if not (args.skip_missions or args.skip_ros):
        _section('h. targets of issue 15: a robot in a world being mapped')

        def mission_part() -> Dict[str, Any]:
            import missions  # rclpy and the simulation are imported only when it runs
            done = missions.run(quick=args.quick, out=folder, seed=args.seed)
            mission_lines.extend(missions.summary_lines(done))
            return done

        outcome = _guard('missions', mission_part, failed)
        if 'error' in outcome:
            mission_lines.append(f'Targets of issue 15: not measured: {outcome["error"]}')

    text = summary_text(results, n_random, args.quick, map_results)
    if mission_lines:
        text += '\n\n' + '\n'.join(mission_lines)
    _section('SUMMARY')
    print(text)
    (folder / 'summary.txt').write_text(text + '\n')
    (folder / 'summary.json').write_text(json.dumps(_jsonable(results), indent=1) + '\n')
    plots = [p for r in (*results.values(), map_results) for p in r.get('plots', [])]
    print(f'\nplots ({len(plots)}) in {folder}:')
    for p in plots:
        print(f'  {p}')
    print(f'summary: {folder / "summary.txt"} and summary.json; cProfile: '
          f'{folder / "profile.txt"}')
    print(f'total {time.monotonic() - t0:.0f} s')
    if failed:
        print(f'FAILED parts: {", ".join(failed)}')
        return 1
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
