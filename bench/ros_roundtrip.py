"""
ROS round trip: goal published -> optimized_path received, through the node in another process.

Starts the ``planner`` executable (:class:`apf_dwa_planner.ros.client.PlannerProcess`, which
finds it as ``ros2 run`` would) with a private random ``ROS_DOMAIN_ID`` and discovery limited
to localhost, and talks to it with the project's client
(:class:`~apf_dwa_planner.ros.client.PlannerClient`): publishes 25 obstacles as a latched
``MarkerArray`` (CYLINDER markers in ``map``), checks that the node has them (a goal inside an
obstacle must come back ``GOAL_OCCUPIED``), then publishes ``goals`` goals one at a time, each
with a unique ``header.stamp``, and waits for the ``optimized_path`` and the
``planning_status`` that carry that stamp. Prints the median and p95 of the latency and,
beside it, the node's own share (``planning_time_ms`` from ``planning_status``); the rest is
transport, serialisation, the node's message handling and this process's executor. The goals
are random free points of the 10 m x 10 m world; whether a path exists is known from the
reference solver, and the node's answer is checked against it.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import random
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.ros.client import PlannerClient
from apf_dwa_planner.ros.client import PlannerExited
from apf_dwa_planner.ros.client import PlannerProcess
from apf_dwa_planner.tools.reference import shortest_path
from apf_dwa_planner.tools.scenes import random_scene
from apf_dwa_planner.tools.scenes import Scene
from common import add_common_arguments
from common import fmt
from common import out_dir
from common import pyplot
from common import save
from common import stats
from common import table
import numpy as np

START = (0.5, 0.5)
"""Start of every plan (the node's ``start`` parameter) in m."""

STAMP_BASE = 100000
"""``header.stamp.sec`` of the first goal; goal ``i`` carries ``STAMP_BASE + i``."""


def bench_scene(seed: int, clearance: float) -> Scene:
    """Return a solvable 25-obstacle scene of radius 0.5 m (first solvable seed from ``seed``)."""
    for k in range(1000):
        scene = random_scene(seed + k, n_obstacles=25, radius=(0.5, 0.5), size=10.0,
                             clearance=clearance)
        if shortest_path(scene.start, scene.goal, scene.obstacles, clearance,
                         scene.world_bounds).exists:
            return scene
    raise RuntimeError('no solvable scene found')


def random_goals(scene: Scene, count: int, clearance: float, seed: int
                 ) -> List[Tuple[float, float, bool]]:
    """Return ``count`` free goals (x, y, reachable) drawn uniformly in [0.5, 9.5]^2 m."""
    rng = np.random.default_rng(seed)
    obstacles = scene.obstacles
    goals = []
    while len(goals) < count:
        x, y = rng.uniform(0.5, 9.5, 2)
        surface = np.hypot(obstacles[:, 0] - x, obstacles[:, 1] - y) - obstacles[:, 2]
        if surface.min() < clearance + 0.05 or math.hypot(x - START[0], y - START[1]) < 0.5:
            continue
        ref = shortest_path(START, (x, y), obstacles, clearance, scene.world_bounds)
        goals.append((float(x), float(y), ref.exists))
    return goals


def run(goals: Optional[int] = None, quick: bool = False, out: Optional[Path] = None,
        domain_id: Optional[int] = None, seed: int = 0,
        startup_timeout: float = 60.0, goal_timeout: float = 10.0) -> Dict[str, Any]:
    """
    Run the round-trip benchmark against a node in another process.

    Parameters
    ----------
    goals : int, optional
        Goals to send (200 by default, 20 with ``quick``).
    quick : bool
        Fewer goals.
    out : Path, optional
        Output folder (the plot and the node's log go there).
    domain_id : int, optional
        ROS domain of the node and this client; a random one in 1..101 by default.
    seed : int
        Seed of the scene and the goals.
    startup_timeout, goal_timeout : float
        Bounded waits in s for the node to come up and for each answer.

    Returns
    -------
    dict
        ``goals``, ``answered``, ``lost``, ``correct`` (success iff a path exists),
        ``latency_ms`` / ``status_latency_ms`` / ``planning_ms`` / ``overhead_ms``
        statistics, ``domain_id``, ``command``, ``returncode`` and ``plots``; ``error`` when
        the node did not come up.

    """
    folder = out_dir(out)
    goals = goals if goals is not None else (20 if quick else 200)
    if domain_id is None:
        domain_id = random.Random(os.getpid() ^ time.time_ns()).randint(1, 101)
    clearance = PlannerConfig().safety_margin
    scene = bench_scene(seed * 1000 + 4242, clearance)
    targets = random_goals(scene, goals, clearance, seed * 1000 + 77)
    ros_args = ['-p', f'start:=[{START[0]}, {START[1]}]',
                '-p', 'world_bounds:=[0.0, 0.0, 10.0, 10.0]']
    # Both processes: the benchmark's traffic stays on this machine unless told otherwise.
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    log_path = folder / 'ros_roundtrip_node.log'
    result: Dict[str, Any] = {'goals': goals, 'domain_id': domain_id, 'plots': []}
    with PlannerProcess(*ros_args, domain=domain_id, log=log_path) as proc, \
            PlannerClient(domain=domain_id, node_name='apf_dwa_bench_roundtrip',
                          process=proc) as c:
        result['command'] = proc.command
        print(f'ros round trip: starting {proc.command[0]} in ROS_DOMAIN_ID {domain_id}, '
              f'{len(scene.obstacles)} obstacles, {goals} goals (node log: {log_path})',
              flush=True)
        if not c.wait_for_planner(startup_timeout):
            result['error'] = (f'the node did not come up within {startup_timeout:g} s '
                               f'(exit code {proc.poll()}); see {log_path}')
            print(f'ros round trip: {result["error"]}', flush=True)
            return result
        c.set_obstacles(scene.obstacles, ns='bench')
        # Probe: a goal on an obstacle centre must be GOAL_OCCUPIED once the markers
        # arrived. Resend (new stamp) every 0.5 s until then.
        ox, oy = float(scene.obstacles[0, 0]), float(scene.obstacles[0, 1])
        deadline = time.monotonic() + startup_timeout
        have_obstacles = False
        probe = STAMP_BASE - 1
        while time.monotonic() < deadline and not have_obstacles:
            stamp = c.send_goal(ox, oy, stamp=(probe, 0))
            try:
                have_obstacles = c.wait_for_answer(stamp, 0.5).status == 'GOAL_OCCUPIED'
            except (TimeoutError, PlannerExited):
                pass
            probe -= 1
        if not have_obstacles:
            result['error'] = f'the node never reported the obstacles; see {log_path}'
            print(f'ros round trip: {result["error"]}', flush=True)
            return result
        latency, status_latency, planning, overhead = [], [], [], []
        answered = lost = correct = successes = 0
        wrong: List[str] = []
        last_print = time.monotonic()
        for i, (x, y, reachable) in enumerate(targets):
            t0 = time.perf_counter()
            stamp = c.send_goal(x, y, stamp=(STAMP_BASE + i, 0))
            try:
                answer = c.wait_for_answer(stamp, goal_timeout)
            except TimeoutError:
                lost += 1
                continue
            except PlannerExited:
                lost += 1
                break
            answered += 1
            t_path = c.arrival(stamp, 'optimized_path')
            t_status = c.arrival(stamp, 'planning_status')
            assert t_path is not None and t_status is not None
            successes += answer.success
            if answer.success == reachable:
                correct += 1
            else:
                wrong.append(f'goal ({x:.2f}, {y:.2f}): {answer.status}, '
                             f'reference says {"reachable" if reachable else "no path"}')
            latency.append(1e3 * (t_path - t0))
            status_latency.append(1e3 * (t_status - t0))
            try:
                plan_ms = float(answer.values.get('planning_time_ms', 'nan'))
            except ValueError:
                plan_ms = math.nan
            planning.append(plan_ms)
            overhead.append(1e3 * (max(t_path, t_status) - t0) - plan_ms)
            if time.monotonic() - last_print > 2.0 or i == len(targets) - 1:
                last_print = time.monotonic()
                print(f'  ros round trip: {i + 1}/{len(targets)}', flush=True)
        c.close()
        result['returncode'], _ = proc.stop()
    lat, st_lat = stats(latency), stats(status_latency)
    pl, ov = stats(planning), stats(overhead)
    share = pl['median'] / stats(max(a, b) for a, b in zip(latency, status_latency))['median']
    result.update({'answered': answered, 'lost': lost, 'correct': correct,
                   'successes': successes, 'wrong': wrong, 'latency_ms': lat,
                   'status_latency_ms': st_lat, 'planning_ms': pl, 'overhead_ms': ov,
                   'node_share': share})
    print(f'\nround trip over {answered} answered goals ({lost} lost, {successes} successes, '
          f'{correct}/{answered} agree with the reference solver)')
    print(table(['measure (ms)', 'median', 'p95', 'max'], [
        ['goal -> optimized_path received', fmt(lat['median']), fmt(lat['p95']),
         fmt(lat['max'])],
        ['goal -> planning_status received', fmt(st_lat['median']), fmt(st_lat['p95']),
         fmt(st_lat['max'])],
        ['node planning_time_ms (its share)', fmt(pl['median']), fmt(pl['p95']),
         fmt(pl['max'])],
        ['rest: transport, messages, executors', fmt(ov['median']), fmt(ov['p95']),
         fmt(ov['max'])],
    ]))
    print(f'planning is {100 * share:.1f} % of the median round trip; the node exited with '
          f'code {result["returncode"]} after SIGINT')
    for line in wrong[:10]:
        print(f'  disagreement: {line}')

    written: List[str] = []
    if latency:
        plt = pyplot()
        fig, ax = plt.subplots(figsize=(7, 4))
        hi = max(max(latency), 1e-3)
        bins = np.linspace(0.0, hi * 1.05, 40)
        ax.hist(latency, bins=bins, alpha=0.7, label='goal -> optimized_path')
        ax.hist([p for p in planning if math.isfinite(p)], bins=bins, alpha=0.7,
                label='planning_time_ms (node)')
        ax.set_xlabel('ms')
        ax.set_ylabel('goals')
        ax.set_title(f'ROS round trip, {answered} goals, 25 obstacles')
        ax.legend(fontsize=8)
        save(fig, folder, 'ros_roundtrip.png', written)
    result['plots'] = written
    return result


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line entry: ``python bench/ros_roundtrip.py [--quick] [--goals N]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_common_arguments(parser)
    parser.add_argument('--goals', type=int, default=None, help='goals to send (default 200)')
    parser.add_argument('--domain-id', type=int, default=None,
                        help='ROS domain (default: random in 1..101)')
    args = parser.parse_args(argv)
    result = run(goals=args.goals, quick=args.quick, out=args.out, domain_id=args.domain_id,
                 seed=args.seed)
    return 1 if 'error' in result else 0


if __name__ == '__main__':
    raise SystemExit(main())
