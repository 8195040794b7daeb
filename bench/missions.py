"""
Targets of issue 15: the planner of a robot that moves through a world being mapped.

Three parts, each against the ``planner`` node in a process of its own (the robot's side,
the test tooling's simulation, runs in this process on the project's client):

* **Missions in unknown maps**: offices, mazes and warehouses (seeded, drawn in code: the
  bench's map set, :mod:`map_set`), a few start/goal pairs on each at least 5 m apart. The
  simulated robot (:mod:`apf_dwa_planner.tools.sim_robot`) follows the newest
  ``optimized_path``; the mapper (:mod:`apf_dwa_planner.tools.sim_mapper`, sensor range
  4 m, line of sight) reveals the hidden map and publishes it; the node plans with
  ``unknown_is_obstacle: false``. Figures: the share of reachable goals reached (the grid
  reference on the full map says which are reachable; target >= 95 %), driven length / the
  reference's length (median <= 1.35), collisions (a trajectory that comes nearer than half
  ``safety_margin`` to a true occupied cell's square; target 0).
* **Maps that stream**: a 4,000 x 4,000 map (tiled offices) every 2 s, each a little
  different, while goals come every 0.25 s; the node runs in ``bench/timed_planner.py``,
  which times every callback. Figures: goal -> ``optimized_path`` latency over the goals
  answered (p95 <= 100 ms; the previous map is in use while the next is prepared), the
  longest callback (<= 50 ms); beside them the latency less each goal's own
  ``planning_time_ms`` (what the node adds to the core's plan: waiting behind a plan in
  progress, messages, transport).
* **Path stability**: the same missions on fully known, static maps (the robot still
  follows the path, the node replans every period). Figure: the share of replans whose
  published path goes another way round than the rest of the previous one
  (:func:`apf_dwa_planner.ros.replanning.way_changed`: length off by more than 15 % or
  midpoints more than 1 m apart; target <= 2 %).

The simulation runs at ``--time-scale`` (2 by default) times real time: the robot at 2 m/s,
maps and replans every 0.5 s, poses at 40 Hz: the same metres between two maps and two
replans as 1 m/s with 1 s periods, while the node's planning latency counts twice as many
metres (so the run is harder than real time, not easier). ``--time-scale 1`` runs real time.

Run ``python bench/missions.py [--quick]`` (``make bench-missions``); figures go to
``out/bench/missions.json``. Times come from this run only, on a machine that may be busy:
quote ratios and medians, never compare absolute times across runs or machines.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import random
import sys
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core.grid import OccupancyMap
from apf_dwa_planner.ros.client import PlannerClient
from apf_dwa_planner.ros.client import PlannerProcess
from apf_dwa_planner.ros.plan_worker import HANDOVER_S
from apf_dwa_planner.ros.replanning import way_changed
from apf_dwa_planner.ros.status import status_values
from apf_dwa_planner.tools import maps
from apf_dwa_planner.tools.grid_reference import shortest_on_map
from apf_dwa_planner.tools.grid_reference import square_clearance
from apf_dwa_planner.tools.sim_mission import MissionResult
from apf_dwa_planner.tools.sim_mission import MissionRun
from apf_dwa_planner.tools.sim_mission import World
from common import fmt
from common import out_dir
from common import pct
from common import stats
from common import table
from map_prep import big_values
import map_set
import numpy as np
import targets

MARGIN = PlannerConfig().safety_margin
"""The planner's default ``safety_margin`` in m."""

MISSION_TARGETS: Dict[str, Tuple[str, float]] = {
    'reached': ('>=', 0.95), 'driven_median': ('<=', 1.35), 'collisions': ('<=', 0),
    'latency_p95_ms': ('<=', 100.0), 'longest_callback_ms': ('<=', 50.0),
    'way_changes': ('<=', 0.02)}
"""Target of issue 15 per figure: comparison and bound (for :func:`targets.verdict`)."""

TIMED_PLANNER = Path(__file__).resolve().with_name('timed_planner.py')
"""The child process of the streaming part."""

MIN_DISTANCE = 5.0
"""Least distance in m between the start and the goal of a mission."""


# --- the worlds ------------------------------------------------------------------------------

def scenes(quick: bool) -> List[maps.MapScene]:
    """Return the hidden maps: offices, mazes, warehouses (one of each with ``quick``)."""
    if quick:
        return [maps.office(0), maps.maze(seed=0), map_set.warehouse(0, 30.0, 20.0)]
    return [maps.office(0), maps.office(1), maps.office(2), maps.maze(seed=0),
            maps.maze(seed=1, cells=(8, 6)), map_set.warehouse(0, 40.0, 30.0),
            map_set.warehouse(1, 30.0, 20.0)]


def worlds(scene: maps.MapScene, count: int, seed: int) -> List[Tuple[World, Any]]:
    """Draw ``count`` missions on a map, each with the grid reference on the full map."""
    grid = scene.occupancy()
    free = np.argwhere(map_set.drawable(grid))
    rng = np.random.default_rng([seed, sum(map(ord, scene.name))])
    out = []
    for k in range(count):
        for _ in range(50):
            pair = map_set._pair(rng, free, free, scene.resolution)
            if pair and math.dist(*pair) >= MIN_DISTANCE:
                break
        start, goal = pair
        reference = shortest_on_map(grid, start, goal, MARGIN)
        out.append((World(f'{scene.name}/{k}', scene.values, scene.resolution, scene.origin,
                          start, goal), reference))
    return out


def trajectory_clearance(grid: OccupancyMap, trajectory: np.ndarray) -> float:
    """Return the least distance in m from a driven trajectory to a true occupied square."""
    points = np.asarray(trajectory).reshape(-1, 2)
    if len(points) < 2:
        return square_clearance(grid, points[0], points[0], MARGIN)
    return min(square_clearance(grid, a, b, MARGIN) for a, b in zip(points[:-1], points[1:]))


# --- missions (unknown and static maps) ------------------------------------------------------

def planner_process(domain: int, scale: float, log: Path) -> PlannerProcess:
    """Start the planner for exploration (replans every 1 s / ``scale``)."""
    return PlannerProcess('-p', 'unknown_is_obstacle:=false', '-p',
                          f'replan_period:={1.0 / scale}', domain=domain, log=log)


def run_missions(quick: bool, seed: int, scale: float, known: bool, folder: Path
                 ) -> List[Dict[str, Any]]:
    """Run every mission (on unknown or, with ``known``, static known maps); one row each."""
    domain = random.Random().randint(120, 200)
    log = folder / f'missions_{"known" if known else "unknown"}_planner.log'
    rows: List[Dict[str, Any]] = []
    with planner_process(domain, scale, log) as proc, PlannerClient(
            domain=domain, process=proc, node_name='bench_missions') as client:
        if not client.wait_for_planner(30.0):
            raise RuntimeError(f'the planner did not come up (log {log})')
        missions = [m for s in scenes(quick) for m in worlds(s, 1 if quick else 3, seed)]
        if known:
            missions = [m for m in missions if 'office' in m[0].name or 'warehouse' in
                        m[0].name][:2 if quick else 8]
        for k, (world, reference) in enumerate(missions):
            run = MissionRun(client, world, speed=scale, rate=20.0 * scale,
                             map_period=1.0 / scale, known=known)
            budget = 60.0 + (5.0 * reference.length if reference.reachable else 60.0) / scale
            try:
                result = run.run(budget)
            finally:
                run.close()
            row = mission_row(world, reference, result)
            rows.append(row)
            print(f'  [{k + 1}/{len(missions)}] {world.name}: {result.outcome}, driven '
                  f'{fmt(row["driven"], 2)} m, reference {fmt(row["reference"], 2)} m, '
                  f'{result.replans} replans ({result.kept} kept), {fmt(result.seconds, 1)} s,'
                  f' clearance {fmt(row["clearance"], 3)} m', flush=True)
    return rows


def mission_row(world: World, reference: Any, result: MissionResult) -> Dict[str, Any]:
    """Measure one mission against the truth and the reference."""
    grid = maps.MapScene('truth', world.truth, world.resolution, world.start, world.goal,
                         world.origin).occupancy()
    paths = result.paths
    changes = sum(way_changed(a, b) for a, b in zip(paths[:-1], paths[1:]))
    return {'name': world.name, 'reachable': reference.reachable,
            'reference': reference.length if reference.reachable else math.nan,
            'outcome': result.outcome, 'message': result.message, 'driven': result.driven,
            'ratio': result.driven / reference.length if reference.reachable
            and result.outcome == 'ARRIVED' else math.nan,
            'clearance': trajectory_clearance(grid, result.trajectory),
            'replans': result.replans, 'kept': result.kept, 'paths': len(paths),
            'way_changes': changes, 'seconds': result.seconds, 'maps': result.maps}


# --- maps that stream -------------------------------------------------------------------------

def streaming(quick: bool, seed: int, folder: Path) -> Dict[str, Any]:
    """Send goals while big maps arrive every 2 s; time the answers and the callbacks."""
    size = (1000, 1000) if quick else (4000, 4000)
    values, resolution = big_values(size)
    tile = maps.office(4, 50.0, 40.0, 0.05)
    free = np.argwhere(map_set.drawable(tile.occupancy()))
    rng = np.random.default_rng(seed)
    start = tile.start
    goals = []
    while len(goals) < 40:
        row, col = free[int(rng.integers(len(free)))]
        goal = ((col + 0.5) * resolution, (row + 0.5) * resolution)
        if 2.0 <= math.dist(goal, start) <= 8.0:
            goals.append(goal)
    duration = 8.0 if quick else 24.0
    domain = random.Random().randint(120, 200)
    log = folder / 'missions_stream_planner.log'
    sent: Dict[Tuple[int, int], float] = {}
    with PlannerProcess('-p', f'start:=[{start[0]}, {start[1]}]', domain=domain, log=log,
                        command=[sys.executable, str(TIMED_PLANNER)]) as proc:
        with PlannerClient(domain=domain, process=proc, node_name='bench_stream') as client:
            if not client.wait_for_planner(30.0):
                raise RuntimeError(f'the planner did not come up (log {log})')
            first = client.set_map(values, resolution)
            ready = client.uses_map(first)
            deadline = time.monotonic() + 120.0
            while not ready(client.plan(None, goals[0], 60.0)):
                if time.monotonic() > deadline:
                    raise RuntimeError('the first big map was never ready')
            calm: List[float] = []                # the same goals, no map in preparation
            for goal in goals[:20]:
                stamp = client.send_goal(*goal)
                sent_at = time.perf_counter()
                client.wait_for_answer(stamp, 30.0)
                client.spin_until(lambda: client.arrival(stamp, 'optimized_path') is not None,
                                  30.0, 'the path')
                calm.append(1e3 * (client.arrival(stamp, 'optimized_path') - sent_at))
            began = time.monotonic()
            next_map, next_goal, variant, published = began + 2.0, began, 0, [first]
            while time.monotonic() - began < duration:
                now = time.monotonic()
                if now >= next_map:
                    variant += 1
                    changed = values.copy()
                    changed[variant % 50::50, 7] = 100 if variant % 2 else 0   # a new map
                    published.append(client.set_map(changed, resolution))
                    next_map += 2.0
                if now >= next_goal:
                    stamp = client.send_goal(*goals[len(sent) % len(goals)])
                    sent[stamp] = time.perf_counter()
                    next_goal += 0.25
                client.spin_until(lambda: time.monotonic() >= min(next_map, next_goal), 1.0,
                                  'the next send')
            last = list(sent)[-1]
            try:
                client.spin_until(lambda: client.arrival(last, 'optimized_path') is not None,
                                  10.0, 'the last answer')
            except TimeoutError:
                pass
            answers = [client.answer(s) for s in sent]
            arrivals = {s: client.arrival(s, 'optimized_path') for s in sent}
            own = {s: client.statuses_for(s, 'goal') for s in sent}   # each goal's answer
        code, output = proc.stop()
    line = next((ln for ln in output.splitlines() if ln.startswith('CALLBACKS ')), None)
    callbacks = json.loads(line[len('CALLBACKS '):]) if line else {}
    latency = [1e3 * (arrivals[s] - t) for s, t in sent.items() if arrivals[s] is not None]
    # Beside the plan: the latency less the goal's own planning_time_ms (the wait behind a
    # plan in progress, the transport and the node's messages).
    beside = [1e3 * (arrivals[s] - t) - float(status_values(own[s][0])['planning_time_ms'])
              for s, t in sent.items() if arrivals[s] is not None and own[s]]
    planning = [float(a.values['planning_time_ms']) for a in answers if a is not None]
    on_maps = {a.values.get('map_stamp') for a in answers if a is not None}
    return {'size': size, 'goals': len(sent), 'answered': len(latency),
            'maps_published': len(published), 'maps_used': len(on_maps),
            'latency_ms': stats(latency), 'planning_ms': stats(planning),
            'calm_latency_ms': stats(calm), 'beside_planning_ms': stats(beside),
            'callbacks': callbacks, 'exit_code': code,
            'successes': sum(1 for a in answers if a is not None and a.success)}


# --- figures -----------------------------------------------------------------------------------

def figures(unknown: List[Dict[str, Any]], known: List[Dict[str, Any]],
            stream: Dict[str, Any]) -> List[List[str]]:
    """Return the rows of the targets table: figure, value, target, verdict."""
    reachable = [r for r in unknown if r['reachable']]
    reached = sum(1 for r in reachable if r['outcome'] == 'ARRIVED')
    ratios = stats(r['ratio'] for r in reachable)
    collisions = sum(1 for r in unknown + known if r['clearance'] < MARGIN / 2)
    replans = sum(max(r['paths'] - 1, 0) for r in known)
    changes = sum(r['way_changes'] for r in known)
    values = {
        'reached': reached / len(reachable) if reachable else math.nan,
        'driven_median': ratios['median'], 'collisions': collisions,
        'latency_p95_ms': stream.get('latency_ms', {}).get('p95', math.nan),
        'longest_callback_ms': stream.get('callbacks', {}).get('max_ms', math.nan),
        'way_changes': changes / replans if replans else math.nan}
    shown = {
        'reached': f'{pct(values["reached"], 1)} ({reached} of {len(reachable)} reachable)',
        'driven_median': f'{fmt(ratios["median"])} (p95 {fmt(ratios["p95"])}, max '
                         f'{fmt(ratios["max"])})',
        'collisions': f'{collisions} of {len(unknown) + len(known)} missions',
        'latency_p95_ms': f'{fmt(values["latency_p95_ms"], 1)} ms (median '
                          f'{fmt(stream.get("latency_ms", {}).get("median", math.nan), 1)})',
        'longest_callback_ms': f'{fmt(values["longest_callback_ms"], 1)} ms',
        'way_changes': f'{pct(values["way_changes"], 2)} ({changes} of {replans} replans)'}
    names = {'reached': 'unknown maps: reachable goals reached',
             'driven_median': 'unknown maps: driven / reference, median',
             'collisions': 'collisions (nearer than margin/2 to a true wall)',
             'latency_p95_ms': 'streaming maps: goal -> path p95',
             'longest_callback_ms': 'streaming maps: longest callback',
             'way_changes': 'static maps: replans that change the way round'}
    rows = []
    for key, (op, bound) in MISSION_TARGETS.items():
        rows.append([names[key], shown[key], f'{op} {bound:g}',
                     targets.verdict_text(targets.verdict(key, values[key], MISSION_TARGETS))])
    return rows


def summary_lines(res: Dict[str, Any]) -> List[str]:
    """Lines for the summary: the targets table of issue 15 and what is behind it."""
    stream = res['stream']
    lines = [f'Targets of issue 15 (a robot in a world being mapped; simulation at '
             f'{res["time_scale"]:g} x real time, sensor range 4 m; '
             f'{len(res["unknown"])} missions on unknown maps, {len(res["known"])} on known '
             f'ones; {stream.get("size", ("-", "-"))[0]} x {stream.get("size", ("-", "-"))[1]}'
             f' maps every 2 s):',
             table(['figure', 'value', 'target', 'verdict'], res['targets'])]
    missed = [f'{r["name"]} ({r["outcome"]})' for r in res['unknown']
              if r['reachable'] and r['outcome'] != 'ARRIVED']
    if missed:
        lines.append('  not reached: ' + ', '.join(missed))
    if stream:
        longest = stream.get('callbacks', {}).get('longest', [])
        lines.append(f'  streaming: {stream["answered"]} of {stream["goals"]} goals answered '
                     f'({stream["successes"]} SUCCESS) on {stream["maps_used"]} of '
                     f'{stream["maps_published"]} maps; planning median '
                     f'{fmt(stream["planning_ms"]["median"], 1)} ms, p95 '
                     f'{fmt(stream["planning_ms"]["p95"], 1)} ms; longest callbacks: '
                     + ', '.join(f'{t:.1f} ms {n}' for t, n in longest[:3]))
        beside = stream.get('beside_planning_ms', {})
        lines.append(f"  goal -> path less the goal's own planning_time_ms (waiting for a plan "
                     f'in progress, transport, messages): median '
                     f'{fmt(beside.get("median", math.nan), 1)} ms, p95 '
                     f'{fmt(beside.get("p95", math.nan), 1)} ms')
        calm = stream.get('calm_latency_ms', {})
        lines.append(f'  the same goals on the same map with no map in preparation: goal -> '
                     f'path median {fmt(calm.get("median", math.nan), 1)} ms, p95 '
                     f'{fmt(calm.get("p95", math.nan), 1)} ms')
        kinds = stream.get('callbacks', {}).get('by_kind', {})
        lines.append(f"  longest callback of each kind (plans run on the node's planning "
                     f'thread, a callback waits for its plan up to {1e3 * HANDOVER_S:g} ms; '
                     f'maps are prepared off the executor too): '
                     + ', '.join(f'{n} {t:.1f} ms' for n, t in kinds.items()))
    return lines


def run(quick: bool = False, out: Optional[Path] = None, seed: int = 0,
        time_scale: float = 2.0, parts: Sequence[str] = ('unknown', 'stream', 'known')
        ) -> Dict[str, Any]:
    """Measure the targets of issue 15, print them and write ``missions.json``."""
    folder = out_dir(out)
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    res: Dict[str, Any] = {'time_scale': time_scale, 'quick': quick, 'unknown': [],
                           'known': [], 'stream': {}}
    if 'unknown' in parts:
        print('missions on unknown maps', flush=True)
        res['unknown'] = run_missions(quick, seed, time_scale, False, folder)
    if 'stream' in parts:
        print('maps that stream', flush=True)
        res['stream'] = streaming(quick, seed, folder)
    if 'known' in parts:
        print('missions on static known maps', flush=True)
        res['known'] = run_missions(quick, seed, time_scale, True, folder)
    res['targets'] = figures(res['unknown'], res['known'], res['stream'])
    text = '\n'.join(summary_lines(res))
    print(text, flush=True)
    (folder / 'missions.json').write_text(json.dumps(res, indent=1, default=float) + '\n')
    return res


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line: ``python bench/missions.py [--quick] [--time-scale S] [--only PART]``."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--quick', action='store_true',
                        help='three maps, one mission each, 1,000 x 1,000 maps (not for '
                             'quoting)')
    parser.add_argument('--out', type=Path, default=None, help='output folder')
    parser.add_argument('--seed', type=int, default=0, help='base seed of the missions')
    parser.add_argument('--time-scale', type=float, default=2.0,
                        help='simulated time per real second (2)')
    parser.add_argument('--only', choices=('unknown', 'stream', 'known'), action='append',
                        help='run only this part (repeatable)')
    args = parser.parse_args(argv)
    run(args.quick, args.out, args.seed, args.time_scale,
        tuple(args.only) if args.only else ('unknown', 'stream', 'known'))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
