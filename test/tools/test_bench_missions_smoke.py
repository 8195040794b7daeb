"""
Smoke tests of ``bench/missions.py`` (issue 15's targets) and its timed planner.

The figures and their verdicts from rows made here (no mission is run), the missions drawn
on a map (seeded, at least 5 m apart, judged by the grid reference), and the child process
``bench/timed_planner.py``, which must plan like the node and report its callbacks on SIGINT.
"""

import importlib
import json
import math
from pathlib import Path
import sys

from apf_dwa_planner.ros.client import PlannerClient
from apf_dwa_planner.ros.client import PlannerProcess
from apf_dwa_planner.tools import maps
import pytest

BENCH = Path(__file__).resolve().parents[2] / 'bench'

pytestmark = pytest.mark.ros


@pytest.fixture
def missions(monkeypatch):
    """Import bench/missions.py as the scripts do (bench/ on sys.path)."""
    monkeypatch.syspath_prepend(str(BENCH))
    yield importlib.import_module('missions')
    for name in ('missions', 'map_set', 'map_prep', 'common', 'targets', 'scene_set',
                 'metrics', 'unsolvable'):
        sys.modules.pop(name, None)


def row(outcome='ARRIVED', ratio=1.1, clearance=0.2, reachable=True, paths=5, changes=0):
    return {'name': 'm', 'reachable': reachable, 'outcome': outcome, 'ratio': ratio,
            'clearance': clearance, 'paths': paths, 'way_changes': changes}


def test_the_figures_and_their_verdicts(missions):
    unknown = [row() for _ in range(19)] + [row('NO_VALID_PATH', math.nan)]
    unknown.append(row('NO_VALID_PATH', math.nan, reachable=False))   # not counted
    known = [row(paths=51, changes=1)]
    stream = {'latency_ms': {'p95': 80.0, 'median': 40.0}, 'callbacks': {'max_ms': 60.0}}
    table = {r[0]: r for r in missions.figures(unknown, known, stream)}
    assert table['unknown maps: reachable goals reached'][1].startswith('95.0 % (19 of 20')
    assert table['unknown maps: reachable goals reached'][3] == 'met'
    assert table['unknown maps: driven / reference, median'][3] == 'met'
    assert table['collisions (nearer than margin/2 to a true wall)'][3] == 'met'
    assert table['streaming maps: goal -> path p95'][3] == 'met'
    assert table['streaming maps: longest callback'][3] == 'NOT met'
    assert table['static maps: replans that change the way round'][1].startswith('2.00 %')
    unknown[0] = row(clearance=0.05)                                   # a collision
    table = {r[0]: r for r in missions.figures(unknown, known, stream)}
    assert table['collisions (nearer than margin/2 to a true wall)'][3] == 'NOT met'


def test_missions_are_drawn_far_enough_apart_and_judged_by_the_reference(missions):
    drawn = missions.worlds(maps.maze(seed=0), 3, seed=0)
    again = missions.worlds(maps.maze(seed=0), 3, seed=0)
    assert [w.start for w, _ in drawn] == [w.start for w, _ in again]      # seeded
    for world, reference in drawn:
        assert math.dist(world.start, world.goal) >= missions.MIN_DISTANCE
        assert reference.reachable and reference.length >= missions.MIN_DISTANCE


@pytest.mark.process
def test_the_timed_planner_plans_and_reports_its_callbacks(ros_domain_id):
    with PlannerProcess(domain=ros_domain_id,
                        command=[sys.executable, str(BENCH / 'timed_planner.py')]) as proc:
        with PlannerClient(domain=ros_domain_id, process=proc) as client:
            assert client.wait_for_planner(60.0)
            stamp = client.send_goal(3.0, 0.0)
            assert client.wait_for_answer(stamp, 30.0).success
        code, output = proc.stop()
    assert code == 0, output
    line = next(ln for ln in output.splitlines() if ln.startswith('CALLBACKS '))
    report = json.loads(line[len('CALLBACKS '):])
    assert report['count'] >= 1 and report['max_ms'] >= report['median_ms'] >= 0.0
    assert any(name.endswith('/goal_pose') for name in report['by_kind']), report
