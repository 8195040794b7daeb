"""
Smoke tests of the benchmarks in bench/: each part runs on a tiny seeded scene set.

They keep the benchmark code from rotting (the full ``make bench`` takes minutes and is not
part of the test suite). No timing is asserted; the figures' plausibility is (ratios in range,
plots and the summary written, the ROS round trip answered every goal).
"""

import importlib
import json
import math
from pathlib import Path
import sys

import pytest

BENCH = Path(__file__).resolve().parents[1] / 'bench'


@pytest.fixture
def bench(monkeypatch):
    """Import a benchmark module by name, with bench/ on sys.path (as when run as a script)."""
    monkeypatch.syspath_prepend(str(BENCH))

    def load(name):
        return importlib.import_module(name)

    yield load
    for name in ('run_all', 'speed', 'local_minima', 'shortening', 'optimality',
                 'ros_roundtrip', 'scene_set', 'common'):
        sys.modules.pop(name, None)


@pytest.fixture
def tiny_scenes(bench):
    """Build the built-in scenes plus two solvable random scenes per random group."""
    return bench('scene_set').build(n_random=2, seed=3, verbose=False)


def test_scene_set_is_seeded_and_solvable(bench, tiny_scenes):
    scene_set = bench('scene_set')
    again = scene_set.build(n_random=2, seed=3, verbose=False)
    assert [s.name for s in again] == [s.name for s in tiny_scenes]
    for a, b in zip(again, tiny_scenes):
        assert (a.scene.obstacles == b.scene.obstacles).all()
        assert a.optimum == b.optimum
    groups = scene_set.by_group(tiny_scenes)
    assert len(groups['random_r0.5']) == 2 and len(groups['random_r0.2-1.0']) == 2
    assert {'paper_scene_1', 'paper_scene_4'} <= {s.name for s in groups['paper']}
    for s in tiny_scenes:
        assert s.reference.exists and math.isfinite(s.optimum)
        straight = math.dist(s.scene.start, s.scene.goal)
        assert s.optimum >= straight - 1e-9
    radii = groups['random_r0.2-1.0'][0].scene.obstacles[:, 2]
    assert radii.min() >= 0.2 and radii.max() <= 1.0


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
    assert rows['all']['scenes'] == len(tiny_scenes)
    assert 0.0 <= rows['all']['classic_success'] <= 1.0
    # Classic APF never gets through a trap scene.
    assert rows['traps']['classic_success'] == 0.0

    sh = bench('shortening').run(tiny_scenes, out=tmp_path, improved=improved)
    assert len(sh['paper_scenes']) == 4 and not sh['mismatches']
    for row in sh['rows']:
        for mode in ('paper', 'farthest', 'optimal'):
            assert 0.0 < row[f'ratio_{mode}'] <= 1.0 + 1e-12
        # The optimal subsequence is never longer than the greedy ones.
        assert row['len_optimal'] <= min(row['len_paper'], row['len_farthest']) + 1e-9

    op = bench('optimality').run(tiny_scenes, out=tmp_path, rows=sh['rows'])
    allg = op['groups']['all']
    assert allg['raw']['n'] == len(sh['rows'])
    # The rectangle test may cut a corner by a few cm, never more.
    assert allg['optimal']['min'] > 0.97
    assert allg['optimal']['median'] <= allg['paper']['median'] + 1e-12
    for name in ('local_minima_success.png', 'shortening_ratios.png', 'optimality_cdf.png'):
        assert (tmp_path / name).stat().st_size > 1000


def test_module_command_lines(bench, tmp_path, capsys):
    for name in ('scene_set', 'local_minima', 'shortening', 'optimality'):
        assert bench(name).main(['--scenes', '1', '--out', str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert 'random_r0.2-1.0' in out and 'Hu et al. 2019' in out and 'optimum' in out


def test_run_all_writes_the_summary(bench, tmp_path, capsys):
    rc = bench('run_all').main(['--quick', '--scenes', '1', '--skip-ros', '--out',
                                str(tmp_path)])
    assert rc == 0
    out = capsys.readouterr().out
    assert 'SUMMARY' in out and 'Optimality' in out and 'improved / classic' in out
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert set(summary) == {'speed', 'local_minima', 'shortening', 'optimality'}
    assert (tmp_path / 'summary.txt').read_text().startswith('apf_dwa_planner benchmark')


def test_ros_roundtrip(bench, tmp_path, ros_domain_id):
    result = bench('ros_roundtrip').run(goals=3, out=tmp_path, domain_id=ros_domain_id,
                                        startup_timeout=60.0)
    assert 'error' not in result, result.get('error')
    assert result['answered'] == 3 and result['lost'] == 0
    assert result['returncode'] == 0
    assert result['latency_ms']['n'] == 3
    assert result['latency_ms']['median'] >= result['planning_ms']['median'] > 0.0
