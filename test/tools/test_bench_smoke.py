"""
Smoke tests of the benchmarks in bench/: each part runs on a tiny seeded scene set.

They keep the benchmark code from rotting (the full ``make bench`` takes minutes and is not
part of the test suite). No timing is asserted; the figures' plausibility is (ratios in range,
unsolvable scenes never reported solved, plots and the summary written, the before/after table
built, the ROS round trip answered every goal).
"""

import importlib
import json
import math
from pathlib import Path
import subprocess
import sys

from apf_dwa_planner.core import plan
import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[2] / 'bench'


@pytest.fixture
def bench(monkeypatch):
    """Import a benchmark module by name, with bench/ on sys.path (as when run as a script)."""
    monkeypatch.syspath_prepend(str(BENCH))

    def load(name):
        return importlib.import_module(name)

    yield load
    for name in ('run_all', 'speed', 'local_minima', 'shortening', 'optimality', 'targets',
                 'metrics', 'compare', 'compare_worker', 'ros_roundtrip', 'scene_set',
                 'common', 'unsolvable', 'escapes', 'timeouts'):
        sys.modules.pop(name, None)


TINY_U_TRAPS = ((2, 3, 0, False, False), (3, 4, 1, True, True))
TINY_UNSOLVABLE = ('goal_ring_R1_r0.5_gap0', 'start_ring_R1.5_r0.5_gap0.3_bounded',
                   'wall_straight_bounded')


def build_tiny(scene_set):
    """Two random scenes per random group (and twins), two U traps, three unsolvable ones."""
    return scene_set.build(n_random=2, seed=3, verbose=False, u_traps=TINY_U_TRAPS,
                           unsolvable=TINY_UNSOLVABLE)


@pytest.fixture
def tiny_scenes(bench):
    """Build the tiny scene set of every group."""
    return build_tiny(bench('scene_set'))


def test_scene_set_is_seeded_and_solvable(bench, tiny_scenes):
    scene_set = bench('scene_set')
    again = build_tiny(scene_set)
    assert [s.name for s in again] == [s.name for s in tiny_scenes]
    for a, b in zip(again, tiny_scenes):
        assert (a.scene.obstacles == b.scene.obstacles).all()
        assert a.optimum == b.optimum
    groups = scene_set.by_group(tiny_scenes)
    assert len(groups['random_r0.5']) == 2 and len(groups['random_r0.2-1.0']) == 2
    assert {'paper_scene_1', 'paper_scene_4'} <= {s.name for s in groups['paper']}
    assert len(groups['u_trap']) == 2 and len(groups['unsolvable']) == 3
    for s in tiny_scenes:
        if s.group == 'unsolvable':
            assert not s.solvable and s.reference.reason == 'unreachable'
            assert s.optimum == math.inf
            continue
        assert s.solvable and s.reference.exists and math.isfinite(s.optimum)
        straight = math.dist(s.scene.start, s.scene.goal)
        assert s.optimum >= straight - 1e-9
    radii = groups['random_r0.2-1.0'][0].scene.obstacles[:, 2]
    assert radii.min() >= 0.2 and radii.max() <= 1.0
    # The unbounded twins are the bounded scenes without bounds; the optimum can only shrink.
    by_name = {s.name: s for s in tiny_scenes}
    for group in ('random_r0.5', 'random_r0.2-1.0'):
        assert len(groups[group + '_unbounded']) == 2
        for s in groups[group]:
            twin = by_name[s.name + '_unbounded']
            assert s.scene.world_bounds == (0.0, 0.0, 10.0, 10.0)
            assert twin.scene.world_bounds == ()
            assert (twin.scene.obstacles == s.scene.obstacles).all()
            assert twin.optimum <= s.optimum + 1e-9
    assert scene_set.solvable(tiny_scenes) == [s for s in tiny_scenes if s.group != 'unsolvable']


def test_every_u_trap_is_solvable_and_every_unsolvable_scene_is_not(bench):
    # build() raises when the reference disagrees with a scene's family.
    scene_set = bench('scene_set')
    scenes = scene_set.build(n_random=1, verbose=False, unbounded=False)
    groups = scene_set.by_group(scenes)
    assert len(groups['u_trap']) == 80 == len(scene_set.U_TRAPS)
    assert len({s.name for s in groups['u_trap']}) == 80
    assert sum(1 for s in groups['u_trap'] if s.scene.world_bounds) == 40
    unsolvable = groups['unsolvable']
    assert [s.name for s in unsolvable] == list(scene_set.UNSOLVABLE_NAMES)
    kinds = {k: [s for s in unsolvable if s.name.startswith(k)]
             for k in ('goal_ring', 'start_ring', 'wall')}
    for kind, members in kinds.items():
        assert len(members) >= 4, kind
    # Rings come bounded and unbounded, walls (border to border) bounded only.
    assert any(not s.scene.world_bounds for s in kinds['goal_ring'])
    assert any(s.scene.world_bounds for s in kinds['start_ring'])
    assert all(s.scene.world_bounds for s in kinds['wall'])
    assert all(not s.solvable for s in unsolvable)


def test_speed(bench, tiny_scenes, tmp_path):
    result = bench('speed').run(tiny_scenes, out=tmp_path, repeats=1, sizes=(10, 100), seeds=1,
                                profile_runs=1)
    assert result['scenes'] == 2
    assert result['improved_median_ms'] > 0.0
    assert [r['n'] for r in result['scaling']] == [10, 100]
    assert 'planner.py' in result['profile'] and 'tottime' in result['profile']
    assert (tmp_path / 'profile.txt').read_text().strip()
    for plot in result['plots']:
        assert Path(plot).stat().st_size > 1000


def test_local_minima_shortening_optimality(bench, tiny_scenes, tmp_path):
    scene_set = bench('scene_set')
    improved = scene_set.plan_all(tiny_scenes, 'improved')
    classic = scene_set.plan_all(tiny_scenes, 'classic')
    lm = bench('local_minima').run(tiny_scenes, out=tmp_path, improved=improved, classic=classic)
    rows = {r['group']: r for r in lm['groups']}
    assert rows['all']['scenes'] == len(scene_set.solvable(tiny_scenes))
    assert 'unsolvable' not in rows
    assert 0.0 <= rows['all']['classic_success'] <= 1.0
    # Classic APF never gets through a trap scene.
    assert rows['traps']['classic_success'] == 0.0

    sh = bench('shortening').run(tiny_scenes, out=tmp_path, improved=improved)
    assert len(sh['paper_scenes']) == 4 and not sh['mismatches']
    # scene, raw, the four modes (taut included), the paper's figure, optimum
    assert all(len(r) == 8 for r in sh['paper_scenes'])
    for row in sh['rows']:
        for mode in ('paper', 'farthest', 'optimal', 'taut'):
            assert 0.0 < row[f'ratio_{mode}'] <= 1.0 + 1e-12
        # The optimal subsequence is never longer than the greedy ones, nor the taut path
        # than the optimal subsequence it is pulled from.
        assert row['len_optimal'] <= min(row['len_paper'], row['len_farthest']) + 1e-9
        assert row['len_taut'] <= row['len_optimal'] + 1e-9

    op = bench('optimality').run(tiny_scenes, out=tmp_path, rows=sh['rows'])
    allg = op['groups']['all']
    assert allg['raw']['n'] == len(sh['rows'])
    # The rectangle test may cut a corner by a few cm, never more.
    assert allg['optimal']['min'] > 0.97 and allg['taut']['min'] > 0.97
    assert allg['raw']['min'] >= 1.0 - 1e-9
    assert allg['optimal']['median'] <= allg['paper']['median'] + 1e-12
    for name in ('local_minima_success.png', 'shortening_ratios.png', 'optimality_cdf.png'):
        assert (tmp_path / name).stat().st_size > 1000


def test_targets(bench, tiny_scenes, tmp_path):
    targets = bench('targets')
    scene_set = bench('scene_set')
    timing = targets.time_plans(tiny_scenes, repeats=2)
    assert set(timing) == {s.name for s in tiny_scenes}
    for t in timing.values():
        assert t['improved_s'] > 0.0 and t['classic_s'] > 0.0
    improved = {n: t['improved'] for n, t in timing.items()}
    rows = bench('shortening').shorten_all(tiny_scenes, improved)
    res = targets.run(tiny_scenes, out=tmp_path, timing=timing, rows=rows)
    # Unsolvable scenes never end in SUCCESS and are not in the ratio statistics.
    unsolvable = [s for s in tiny_scenes if not s.solvable]
    assert res['unsolvable'] == len(unsolvable) == 3
    for s in unsolvable:
        assert not improved[s.name].success, (s.name, improved[s.name].message)
    assert res['unsolvable_typed'] == 3 and not res['unsolvable_success']
    assert res['solvable'] == len(scene_set.solvable(tiny_scenes))
    assert 0.0 <= res['success'] <= 1.0
    for s in scene_set.solvable(tiny_scenes):
        if improved[s.name].success:
            assert improved[s.name].raw_length / s.optimum >= 1.0 - 1e-9
    for key in ('raw_random_p95', 'raw_u_trap_max', 'raw_max'):
        assert res[key] >= 1.0 - 1e-9, key
    for mode in ('paper', 'optimal', 'taut'):
        assert res[f'{mode}_median'] > 0.97
        assert res[f'{mode}_median'] <= res[f'{mode}_p95'] <= res[f'{mode}_max']
    assert res['taut_median'] <= res['optimal_median'] + 1e-9
    assert res['raw_max'] >= res['paper_max'] - 1e-9
    assert res['time_median_ms'] > 0.0 and res['time_max_ms'] >= res['time_p95_ms']
    assert 0.0 <= res['micro_share'] <= 1.0 and res['escapes_total'] >= res['micro']
    assert res['overshoot_scenes'] == len(res['overshoot'])
    assert not res['collisions']
    labels = [r[0] for r in res['targets']]
    assert any('typed failure' in lab for lab in labels)
    assert any('taut / optimum, p95' in lab for lab in labels)
    assert any('overshoot' in lab for lab in labels)
    assert {r[3] for r in res['targets']} <= {'met', 'NOT met', 'info', '-'}


def test_metrics_overshoot_and_clearance(bench):
    metrics = bench('metrics')
    goal = (5.0, 0.0)
    straight = np.column_stack([np.linspace(0.0, 5.0, 51), np.zeros(51)])
    assert metrics.overshoot(straight, goal, 0.1) == (0.0, -1)
    # Within 0.1 m of the goal, then 0.4 m past it (a retreat of 0.3 m), then back to it.
    past = np.vstack([straight[:-1], [[5.2, 0.0], [5.4, 0.0], [5.2, 0.0], [5.0, 0.0]]])
    retreat, index = metrics.overshoot(past, goal, 0.1)
    assert retreat == pytest.approx(0.3) and index == 51
    assert metrics.overshoot(past, goal, 0.5) == (0.0, -1)  # within the tolerance
    # A detour beyond the goal's line before the path came near the goal does not count.
    detour = np.vstack([[[0.0, 0.0], [6.0, 3.0], [6.0, 1.5]], straight[30:]])
    assert metrics.overshoot(detour, goal, 0.1) == (0.0, -1)
    # Swinging round the goal and coming back from the far side retreats from it: 0.5 m.
    swing = np.array([[4.8, -1.5], [4.8, -0.9], [5.0, -0.3], [5.5, 0.0], [5.3, 0.0],
                      [5.0, 0.0]])
    retreat, index = metrics.overshoot(swing, goal, 0.1)
    assert retreat == pytest.approx(0.5 - 0.3) and index == 3
    # Coming round an obstacle and reaching the goal from the far side, closer all the
    # while, is no overshoot.
    round_it = np.array([[0.0, 0.0], [5.5, -3.0], [5.9, -0.9], [5.6, -0.3], [5.0, 0.0]])
    assert metrics.overshoot(round_it, goal, 0.1) == (0.0, -1)
    assert metrics.approach_index(round_it, goal) == 3
    obstacles = np.array([[2.5, 1.0, 0.5]])
    assert metrics.min_clearance(straight, obstacles) == pytest.approx(0.5)
    assert metrics.min_clearance(straight, np.array([[2.5, 0.2, 0.5]])) < 0.0
    assert metrics.min_clearance(straight[:1], obstacles) == pytest.approx(
        math.hypot(2.5, 1.0) - 0.5)
    assert metrics.min_clearance(straight, np.zeros((0, 3))) == math.inf


def test_compare_table_from_in_process_records(bench, tiny_scenes):
    compare = bench('compare')
    worker = bench('compare_worker')
    from apf_dwa_planner.core import plan
    from apf_dwa_planner.core import PlannerConfig
    data = json.loads(json.dumps(compare.scene_data(tiny_scenes)))  # plain data, as passed
    records = worker.run_scenes(data, plan, PlannerConfig, ('optimal', 'taut'), repeats=1)
    assert [r['name'] for r in records] == [s.name for s in tiny_scenes]
    head = compare.headline(records, tiny_scenes)
    assert head['unsolvable_typed'] == 1.0
    assert head['raw_max'] >= 1.0 - 1e-9 and head['paper_median'] >= 0.97
    # An old revision without 'taut': its records have no taut lengths.
    old = [dict(r, short={k: v for k, v in r['short'].items() if k != 'taut'})
           for r in records]
    base = compare.headline(old, tiny_scenes)
    assert math.isnan(base['taut_median'])
    text = compare.compare_table(base, head, ('old', 'new'))
    lines = text.splitlines()
    assert 'old' in lines[0] and 'new' in lines[0] and 'target (issue 8)' in lines[0]
    for label in ('success, solvable scenes', 'raw / optimum, max on U traps',
                  'paper / optimum: p95', 'optimal / optimum: max', 'taut / optimum: median',
                  'planning time improved + paper: p95', 'unsolvable: time to failure, max',
                  'raw / optimum u_trap: median'):
        assert any(label in line for line in lines), label
    taut_row = next(line for line in lines if 'taut / optimum: median' in line)
    assert '| -' in taut_row  # not measured before


def _has_revision(revision):
    root = BENCH.parent
    try:
        return subprocess.run(['git', '-C', str(root), 'cat-file', '-e', revision + '^{commit}'],
                              capture_output=True).returncode == 0
    except OSError:
        return False


def test_compare_tool_runs_on_a_tiny_set(bench, tmp_path, capsys):
    compare = bench('compare')
    if not _has_revision(compare.DEFAULT_BASE):
        pytest.skip(f'git revision {compare.DEFAULT_BASE} not available')
    rc = compare.main(['--tiny', '--repeats', '1', '--out', str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    assert 'before/after' in out and compare.DEFAULT_BASE in out and 'working tree' in out
    result = json.loads((tmp_path / 'compare.json').read_text())
    assert result['base'] == compare.DEFAULT_BASE
    assert len(result['records_before']) == len(result['records_after']) > 0
    assert (tmp_path / 'compare.txt').read_text().startswith('before/after')


def test_module_command_lines(bench, tmp_path, capsys):
    for name in ('scene_set', 'local_minima', 'shortening', 'optimality', 'targets'):
        assert bench(name).main(['--scenes', '1', '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'random_r0.2-1.0' in out and 'Hu et al. 2019' in out and 'optimum' in out
    assert 'targets of issue 8' in out and 'u_trap' in out


def test_set_puts_a_parameter_on_every_scene(bench, tiny_scenes, tmp_path, capsys):
    """``--set`` reaches every plan; parameters the optima depend on are refused."""
    scene_set = bench('scene_set')
    changed = scene_set.with_parameters(tiny_scenes, {'escape': 'navigation'})
    assert [s.name for s in changed] == [s.name for s in tiny_scenes]
    assert {s.config().escape for s in changed} == {'navigation'}
    assert {s.config().escape for s in tiny_scenes} == {'auto'}
    routes = {e.route for s in changed if s.solvable
              for e in plan_scene(s).escapes}
    assert routes == {'navigation'}
    assert bench('targets').main(['--scenes', '1', '--out', str(tmp_path),
                                  '--set', 'escape=navigation']) == 0
    assert 'parameters set on every scene of the set: escape=navigation' in (
        capsys.readouterr().out)
    for bad in ('safety_margin=0.3', 'world_bounds=[]', 'escape=sideways', 'no_such=1',
                'step_size=0.2'):
        with pytest.raises(SystemExit) as stop:
            bench('targets').main(['--scenes', '1', '--set', bad])
        assert stop.value.code == 2
        assert bad.split('=')[0] in capsys.readouterr().err


def plan_scene(bench_scene):
    """Plan one bench scene with its configuration."""
    s = bench_scene.scene
    return plan(s.start, s.goal, s.obstacles, bench_scene.config())


def test_run_all_writes_the_summary(bench, tmp_path, capsys):
    rc = bench('run_all').main(['--quick', '--scenes', '1', '--skip-ros', '--out',
                                str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    assert 'SUMMARY' in out and 'Optimality' in out and 'improved / classic' in out
    assert 'Targets of issue 8' in out and 'taut' in out
    assert 'Targets of issue 14' in out and 'What the score G decides' in out
    assert 'timeout holds' in out
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert set(summary) == {'speed', 'local_minima', 'shortening', 'optimality', 'targets',
                            'escapes', 'timeouts'}
    assert (tmp_path / 'summary.txt').read_text().startswith('apf_dwa_planner benchmark')


@pytest.mark.process  # starts the planner as a process: not part of `make test-quick`
def test_ros_roundtrip(bench, tmp_path, ros_domain_id):
    result = bench('ros_roundtrip').run(goals=3, out=tmp_path, domain_id=ros_domain_id,
                                        startup_timeout=60.0)
    assert 'error' not in result, result.get('error')
    assert result['answered'] == 3 and result['lost'] == 0
    assert result['returncode'] == 0
    assert result['latency_ms']['n'] == 3
    assert result['latency_ms']['median'] >= result['planning_ms']['median'] > 0.0
