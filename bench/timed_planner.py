"""
The planner node with every callback timed: the child process of ``bench/missions.py``.

Runs :class:`apf_dwa_planner.ros.node.PlannerNode` like the ``planner`` executable, but spins
its executor by hand: each ready callback (``wait_for_ready_callbacks``, then the handler,
which takes the message and runs the callback) is timed with :func:`time.perf_counter`. On
SIGINT it prints one line ``CALLBACKS {json}``: the number of callbacks, the longest ones
(milliseconds, kind and topic or service), the median and the p99, the longest of each kind
and topic, then one line ``TIMINGS {json}``: the node's marks of each answer
(:class:`apf_dwa_planner.ros.timings.AnswerTimes`, ns of the system clock, for
``bench/ros_roundtrip.py``'s split) and the plan jobs that raised; then exits 0. The node's
own work off the executor (the map worker and the plan worker threads) is not a callback and
is not counted; the callbacks that hand its results back are.

Run ``python bench/timed_planner.py --ros-args -p name:=value ...``.
"""

from __future__ import annotations

import json
import sys
import time
from typing import Dict, List, Tuple

from apf_dwa_planner.ros.node import PlannerNode
from apf_dwa_planner.ros.startup import raise_on_signals
import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.executors import TimeoutException
from rclpy.signals import SignalHandlerOptions


def entity_name(entity: object) -> str:
    """Name a ready entity for the report: kind and topic or service."""
    kind = type(entity).__name__
    for attribute in ('topic_name', 'srv_name'):
        name = getattr(entity, attribute, None)
        if name:
            return f'{kind} {name}'
    return kind


def main() -> int:
    """Spin the node with every callback timed until SIGINT; print the report."""
    rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    raise_on_signals()          # as the planner: SIGINT even where it started ignored
    node = PlannerNode()
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    times: List[Tuple[float, str]] = []
    try:
        while rclpy.ok():
            try:
                handler, entity, _ = executor.wait_for_ready_callbacks(timeout_sec=0.1)
            except TimeoutException:
                continue
            began = time.perf_counter()
            handler()
            times.append((1e3 * (time.perf_counter() - began), entity_name(entity)))
            if handler.exception() is not None:
                raise handler.exception()
    except KeyboardInterrupt:
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    values = np.array([t for t, _ in times]) if times else np.zeros(1)
    longest = sorted(times, reverse=True)[:5]
    by_kind: Dict[str, float] = {}
    for t, name in times:
        by_kind[name] = max(by_kind.get(name, 0.0), t)
    print('CALLBACKS ' + json.dumps({
        'count': len(times), 'max_ms': float(values.max()),
        'median_ms': float(np.median(values)), 'p99_ms': float(np.percentile(values, 99)),
        'longest': [[round(t, 3), name] for t, name in longest],
        'by_kind': {name: round(t, 3) for name, t in sorted(by_kind.items())}}), flush=True)
    # (getattr: a node of an older revision, measured for a before/after, has no marks)
    print('TIMINGS ' + json.dumps({
        'answers': [t.as_dict() for t in getattr(node, 'timings', ())],
        'plan_failures': getattr(node, 'plan_failures', 0)}), flush=True)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
