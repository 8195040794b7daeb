"""
ROS round trip: goal published -> optimized_path received, through the node in another process.

Starts the node as ``bench/timed_planner.py`` (the ``planner`` executable's node, its every
callback timed, its answers' marks printed at exit: :mod:`apf_dwa_planner.ros.timings`) with a
private random ``ROS_DOMAIN_ID`` and discovery limited to localhost, and talks to it with the
project's client (:class:`~apf_dwa_planner.ros.client.PlannerClient`): publishes 25
obstacles of radius 0.5 m in a 20 m x 20 m world as a latched ``MarkerArray`` (CYLINDER
markers in ``map``), checks that the node has them (a goal inside an obstacle must come back
``GOAL_OCCUPIED``), then publishes ``goals`` goals one at a time, each with a unique
``header.stamp``, and waits for the ``optimized_path`` and the ``planning_status`` that carry
that stamp. The goals are free points whose raw path has 100 to 300 poses (planned here first
with the core and the node's parameters: the same path the node will find); whether a path
exists is known from the reference solver, and the node's answer is checked against it.

Prints the median and p95 of the latency, the node's planning share (``planning_time_ms``),
the rest (the round trip minus ``planning_time_ms``: transport, messages, executors, the
target of issue 16), and its split, from the system clock that both processes read: the
goal's transport to the node, the node's executor until the goal callback, the hand-over to
the planning thread, the plan, building the path messages, publishing them, the status, the
way back to this process's callback and reading the path there.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
from pathlib import Path
import random
import sys
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

from apf_dwa_planner.core import plan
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

SIZE = 20.0
"""Side of the square world in m."""

POSES = (100, 300)
"""Fewest and most poses of a goal's raw path."""

STAMP_BASE = 100000
"""``header.stamp.sec`` of the first goal; goal ``i`` carries ``STAMP_BASE + i``."""

TIMED_PLANNER = Path(__file__).resolve().with_name('timed_planner.py')
"""The node's process: the ``planner`` node with its answers' marks printed at exit."""

SPLIT: Tuple[Tuple[str, str, str], ...] = (
    ('goal to the node (transport)', 'sent', 'received'),
    ("node's executor to the goal callback", 'received', 'entry'),
    ('callback to the planning thread', 'entry', 'began'),
    ('planning (the core, on the thread)', 'began', 'planned'),
    ('building both path messages', 'planned', 'built'),
    ('publishing both paths', 'built', 'published'),
    ('status built and published', 'published', 'status'),
    ('paths back, to the callback here', 'published', 'path_callback'),
    ('reading the path here', 'path_callback', 'path_read'),
    ('(after the answer) the log line', 'status', 'logged'),
)
"""The split's rows: label, from mark, to mark (node marks, and this process's)."""


def bench_scene(seed: int, clearance: float) -> Scene:
    """Return a solvable 25-obstacle scene of radius 0.5 m (first solvable seed from ``seed``)."""
    for k in range(1000):
        scene = random_scene(seed + k, n_obstacles=25, radius=(0.5, 0.5), size=SIZE,
                             clearance=clearance)
        if shortest_path(scene.start, scene.goal, scene.obstacles, clearance,
                         scene.world_bounds).exists:
            return scene
    raise RuntimeError('no solvable scene found')


def random_goals(scene: Scene, count: int, config: PlannerConfig, seed: int
                 ) -> List[Tuple[float, float, bool, int]]:
    """
    Return ``count`` free goals ``(x, y, reachable, raw poses)`` drawn uniformly in the world.

    Only goals whose plan (the core with ``config``) has a raw path of :data:`POSES` poses,
    or that have no path, are kept.
    """
    rng = np.random.default_rng(seed)
    obstacles, clearance = scene.obstacles, config.safety_margin
    goals: List[Tuple[float, float, bool, int]] = []
    while len(goals) < count:
        x, y = rng.uniform(0.5, SIZE - 0.5, 2)
        surface = np.hypot(obstacles[:, 0] - x, obstacles[:, 1] - y) - obstacles[:, 2]
        if surface.min() < clearance + 0.05:
            continue
        poses = len(plan(START, (x, y), obstacles, config).raw_path)
        ref = shortest_path(START, (x, y), obstacles, clearance, scene.world_bounds)
        if ref.exists and not POSES[0] <= poses <= POSES[1]:
            continue
        goals.append((float(x), float(y), ref.exists, poses))
    return goals


def answer_marks(output: str) -> Dict[Tuple[int, int], Dict[str, Any]]:
    """Return the node's marks of its goal answers by stamp, from the ``TIMINGS`` line."""
    line = next((ln for ln in output.splitlines() if ln.startswith('TIMINGS ')), None)
    if line is None:
        return {}
    answers = json.loads(line[len('TIMINGS '):])['answers']
    return {tuple(a['stamp']): a for a in answers if a['trigger'] == 'goal'}


def split_rows(marks: List[Dict[str, Any]]) -> Tuple[List[List[str]], Dict[str, Any]]:
    """Return the table rows of the split (median, p95 in ms) and its statistics."""
    rows, figures = [], {}
    for label, begin, end in SPLIT:
        values = [(m[end] - m[begin]) / 1e6 for m in marks if begin in m and end in m]
        st = stats(values)
        figures[label] = st
        rows.append([label, fmt(st['median']), fmt(st['p95']), fmt(st['max'])])
    return rows, figures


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
        statistics, ``poses`` (raw and optimized), ``split`` (ms per step), ``domain_id``,
        ``command``, ``returncode`` and ``plots``; ``error`` when the node did not come up.

    """
    folder = out_dir(out)
    goals = goals if goals is not None else (20 if quick else 200)
    if domain_id is None:
        domain_id = random.Random(os.getpid() ^ time.time_ns()).randint(1, 101)
    bounds = (0.0, 0.0, SIZE, SIZE)
    config = dataclasses.replace(PlannerConfig(), world_bounds=bounds)
    scene = bench_scene(seed * 1000 + 4242, config.safety_margin)
    targets = random_goals(scene, goals, config, seed * 1000 + 77)
    ros_args = ['-p', f'start:=[{START[0]}, {START[1]}]',
                '-p', f'world_bounds:=[{", ".join(str(b) for b in bounds)}]']
    # Both processes: the benchmark's traffic stays on this machine unless told otherwise.
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    log_path = folder / 'ros_roundtrip_node.log'
    result: Dict[str, Any] = {'goals': goals, 'domain_id': domain_id, 'plots': []}
    client_marks: Dict[Tuple[int, int], Dict[str, int]] = {}
    with PlannerProcess(*ros_args, domain=domain_id, log=log_path,
                        command=[sys.executable, str(TIMED_PLANNER)]) as proc, \
            PlannerClient(domain=domain_id, node_name='apf_dwa_bench_roundtrip',
                          process=proc) as c:
        result['command'] = proc.command
        print(f'ros round trip: starting {proc.command[1]} in ROS_DOMAIN_ID {domain_id}, '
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
        raw_poses, optimized_poses = [], []
        answered = lost = correct = successes = 0
        wrong: List[str] = []
        last_print = time.monotonic()
        for i, (x, y, reachable, poses) in enumerate(targets):
            sent_ns = time.time_ns()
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
            if answer.success == reachable and (not reachable or len(answer.raw) == poses):
                correct += 1
            else:
                wrong.append(f'goal ({x:.2f}, {y:.2f}): {answer.status} with '
                             f'{len(answer.raw)} raw poses, reference says '
                             f'{"reachable" if reachable else "no path"}, the core here '
                             f'{poses} poses')
            if answer.success:
                raw_poses.append(len(answer.raw))
                optimized_poses.append(len(answer.optimized))
            latency.append(1e3 * (t_path - t0))
            status_latency.append(1e3 * (t_status - t0))
            try:
                plan_ms = float(answer.values.get('planning_time_ms', 'nan'))
            except ValueError:
                plan_ms = math.nan
            planning.append(plan_ms)
            overhead.append(1e3 * (max(t_path, t_status) - t0) - plan_ms)
            # (getattr: the client of an older revision, for a before/after, has no marks)
            marks_of = getattr(c, 'received_ns', lambda *_: None)
            callback_ns, read_ns = marks_of(stamp, 'optimized_path') or (0, 0)
            client_marks[stamp] = {'sent': sent_ns, 'path_callback': callback_ns,
                                   'path_read': read_ns}
            if time.monotonic() - last_print > 2.0 or i == len(targets) - 1:
                last_print = time.monotonic()
                print(f'  ros round trip: {i + 1}/{len(targets)}', flush=True)
        c.close()
        result['returncode'], output = proc.stop()
    node_marks = answer_marks(output)
    marks = [{**node_marks[s], **m} for s, m in client_marks.items() if s in node_marks]
    lat, st_lat = stats(latency), stats(status_latency)
    pl, ov = stats(planning), stats(overhead)
    share = pl['median'] / stats(max(a, b) for a, b in zip(latency, status_latency))['median']
    rows, split = split_rows(marks)
    result.update({'answered': answered, 'lost': lost, 'correct': correct,
                   'successes': successes, 'wrong': wrong, 'latency_ms': lat,
                   'status_latency_ms': st_lat, 'planning_ms': pl, 'overhead_ms': ov,
                   'node_share': share, 'split': split,
                   'poses': {'raw': stats(raw_poses), 'optimized': stats(optimized_poses)}})
    rp, op = result['poses']['raw'], result['poses']['optimized']
    print(f'\nround trip over {answered} answered goals ({lost} lost, {successes} successes, '
          f'{correct}/{answered} agree with the reference solver and the core); raw paths '
          f'of {fmt(rp["min"], 0)}-{fmt(rp["max"], 0)} poses (median {fmt(rp["median"], 0)}), '
          f'optimized {fmt(op["min"], 0)}-{fmt(op["max"], 0)}')
    print(table(['measure (ms)', 'median', 'p95', 'max'], [
        ['goal -> optimized_path received', fmt(lat['median']), fmt(lat['p95']),
         fmt(lat['max'])],
        ['goal -> planning_status received', fmt(st_lat['median']), fmt(st_lat['p95']),
         fmt(st_lat['max'])],
        ['node planning_time_ms (its share)', fmt(pl['median']), fmt(pl['p95']),
         fmt(pl['max'])],
        ['rest: round trip - planning_time_ms', fmt(ov['median']), fmt(ov['p95']),
         fmt(ov['max'])],
    ]))
    print(f'planning is {100 * share:.1f} % of the median round trip; the node exited with '
          f'code {result["returncode"]} after SIGINT (target of the rest: median <= 2 ms, '
          f'p95 <= 5 ms: {"met" if ov["median"] <= 2.0 and ov["p95"] <= 5.0 else "NOT met"})')
    print(f'\nwhere the time goes ({len(marks)} goals; the system clock of both processes):')
    print(table(['step (ms)', 'median', 'p95', 'max'], rows))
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
        ax.set_title(f'ROS round trip, {answered} goals, 25 obstacles, '
                     f'{POSES[0]}-{POSES[1]} raw poses')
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
