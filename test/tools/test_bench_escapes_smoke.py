"""Smoke tests of the benchmark parts of issue 14: the escapes' table, the score, timeouts."""

import sys

import apf_dwa_planner.core.boundary as boundary
import apf_dwa_planner.core.escape as escape
import pytest
from test_bench_smoke import bench  # noqa: F401 (a fixture)
from test_bench_smoke import build_tiny


@pytest.fixture
def parts(bench):  # noqa: F811
    """Return the escapes and timeouts modules and the tiny scene set."""
    scenes = build_tiny(bench('scene_set'))
    yield bench('escapes'), bench('timeouts'), scenes
    for name in ('escapes', 'timeouts', 'map_set'):
        sys.modules.pop(name, None)


def test_the_escape_table_has_a_row_per_method(parts):
    escapes, _, scenes = parts
    table = escapes.escape_table(scenes, repeats=1)
    assert [row[0] for row in table['rows']] == ['paper', 'boundary', 'navigation', 'classic']
    solvable = sum(1 for s in scenes if s.solvable)
    assert all(row[1].endswith(f'/{solvable}') for row in table['rows'])
    assert table['rows'][1][1] == f'{solvable}/{solvable}'       # the default escape
    assert len(table['rows'][0]) == len(table['headers'])


def test_the_score_changes_are_undone(parts):
    escapes, _, scenes = parts
    beta, side = escape.fuzzy_beta, boundary.turning_side
    plans = escapes.escape_table(scenes, repeats=1)['plans']
    score = escapes.score_table(scenes, plans)
    assert escape.fuzzy_beta is beta and boundary.turning_side is side
    labels = [(row[0], row[1]) for row in score['rows']]
    assert ('boundary', 'always left, no G') in labels
    assert ('paper', 'always left, no G') not in labels


def test_the_targets_of_issue_14_have_verdicts(parts):
    escapes, _, scenes = parts
    plans = escapes.escape_table(scenes, repeats=1)['plans']
    goals = escapes.issue_14_targets(scenes, plans)
    assert set(goals['values']) == set(escapes.ISSUE_14)
    assert all(row[3] in ('met', 'NOT met') for row in goals['rows'])


def test_the_timeout_sweep(parts, bench):  # noqa: F811
    _, timeouts, scenes = parts
    assert timeouts.limit(0.001) == pytest.approx(0.003)
    assert timeouts.limit(1.0) == pytest.approx(1.05)
    specs = bench('map_set').specs(quick=True)[:1]
    res = timeouts.run(scenes=scenes[:3], specs=specs)
    kinds = [row[0] for row in res['rows']]
    assert kinds == ['circles', 'maps, prepared', 'maps, unprepared']
    assert res['plans'] == sum(row[1] for row in res['rows'])
