"""
Smoke tests of the maps benchmark (bench/maps.py, the targets of issue 10) on tiny maps.

They keep the benchmark from rotting (its full run takes minutes and is not part of the test
suite): the quick mode on two tiny maps prints every target line with a verdict, writes the
JSON and the picture; the map set is seeded; the sliced canvas draws what the canvas draws.
No time is asserted.
"""

import importlib
import json
import math
from pathlib import Path
import sys

from apf_dwa_planner.tools import maps as map_tools
from apf_dwa_planner.tools.grid_reference import square_clearance
import pytest

BENCH_DIR = Path(__file__).resolve().parents[2] / 'bench'
OWN_MODULES = ('maps', 'map_prep', 'map_plot', 'map_set', 'targets', 'common', 'metrics',
               'scene_set', 'shortening', 'unsolvable')

TARGET_LABELS = (
    'reachable pairs solved',
    'segments closer than safety_margin to an occupied square',
    'shortened / reference length, median',
    'shortened / reference length, p95',
    'shortened / reference length, max',
    'raw / reference length, median',
    'raw / reference length, p95',
    'raw / reference length, max',
    'plan time over reachable pairs, median',
    'plan time over reachable pairs, p95',
    'plan time on the 1,000 x 1,700 map',
    'unreachable pairs: typed failure NO_VALID_PATH',
    'unreachable pairs: max time to the failure',
    '1,000 x 1,700 map ready to plan',
    '4,000 x 4,000 map ready to plan',
    '4,000 x 4,000 map: peak memory growth',
)


@pytest.fixture
def modules(monkeypatch):
    """Return the bench modules ``maps`` and ``map_set`` (bench/ on sys.path as for a script)."""
    monkeypatch.syspath_prepend(str(BENCH_DIR))
    yield importlib.import_module('maps'), importlib.import_module('map_set')
    for name in OWN_MODULES:
        sys.modules.pop(name, None)


def tiny_specs(map_set):
    """Return a small office with a random and a far pair, the closed room with two pairs."""
    return [map_set.MapSpec('office', 'office_0_20x15_0.05', (0, 20.0, 15.0, 0.05), 1, 1),
            map_set.MapSpec('closed', 'closed_room_0.05', (0.05,), 0, 0, 2)]


def test_sketch_draws_the_cells_the_canvas_draws(modules):
    _, map_set = modules
    canvas = map_tools.Canvas(7.0, 5.0, 0.05)
    sketch = map_set.Sketch(7.0, 5.0, 0.05)
    for target in (canvas, sketch):
        target.walls(0.15)
        target.box(1.01, 0.73, 2.62, 3.38)
        target.box(6.5, 4.5, 5.91, 3.02, 50)
        target.disc(4.03, 2.51, 0.77)
        target.disc(0.2, 0.2, 0.5, -1)
    assert (canvas.values == sketch.values).all()
    assert sketch.occupied_within(4.03, 2.51, 0.1) and not sketch.occupied_within(3.0, 4.0, 0.3)


def test_map_set_is_seeded_and_the_reference_decides(modules):
    _, map_set = modules
    first = map_set.build(seed=4, verbose=False, only=tiny_specs(map_set))
    again = map_set.build(seed=4, verbose=False, only=tiny_specs(map_set))
    pairs = [p for m in first for p in m.pairs]
    assert [(p.start, p.goal) for p in pairs] == [(p.start, p.goal)
                                                  for m in again for p in m.pairs]
    assert [p.kind for p in pairs] == ['random', 'far', 'closed', 'closed']
    office, closed = first
    assert all(p.reachable and math.isfinite(p.reference.length) for p in office.pairs)
    assert all(not p.reachable and p.reference.reason == 'unreachable' for p in closed.pairs)
    for bench_map in first:
        for p in bench_map.pairs:
            assert math.dist(p.start, p.goal) >= map_set.MIN_SEPARATION
            for point in (p.start, p.goal):
                assert square_clearance(bench_map.occupancy, point, point) >= map_set.MARGIN
    far = office.pairs[1]                      # across the longer side, x: one end each
    ends = sorted((far.start[0], far.goal[0]))
    width, h = office.size_m[0], office.occupancy.resolution
    assert ends[0] < 0.2 * width + h and ends[1] > 0.8 * width - h
    warehouse = map_set.warehouse(3, 20.0, 22.0, 0.05)
    assert (warehouse.values == map_set.warehouse(3, 20.0, 22.0, 0.05).values).all()
    assert warehouse.values.shape == (440, 400) and (warehouse.values == 100).any()


def test_quick_run_prints_every_target(modules, tmp_path, capsys):
    maps, map_set = modules
    res = maps.run(quick=True, out=tmp_path, seed=1, repeats=1, only=tiny_specs(map_set))
    out = capsys.readouterr().out
    assert 'targets of issue 10' in out
    lines = [line for line in out.splitlines() if line.startswith('| ')]
    for label in TARGET_LABELS:
        row = [line for line in lines if line.startswith(f'| {label}')]
        assert len(row) == 1, label
        verdict = row[0].rstrip(' |').rsplit('|', 1)[1].strip()
        assert verdict in {'met', 'NOT met', 'info', '-', '- (other size)'}, (label, verdict)
    assert [r[0] for r in res['targets']][:3] == list(TARGET_LABELS[:3])
    assert res['reachable'] == 2 and res['unreachable'] == 2
    assert not res['unreachable_success']
    assert res['segments'] > 0 and res['segments_close'] >= 0
    assert res['prep_small']['size'] == (1000, 1700)
    assert res['prep_big']['growth_mb'] >= 0.0 and res['prep_big']['kept_mb'] > 0.0
    figures = json.loads((tmp_path / 'maps.json').read_text())
    assert len(figures['targets']) == len(TARGET_LABELS)
    drawn = {r['map'] for r in figures['pairs_rows']}
    assert drawn == {'office_0_20x15_0.05', 'closed_room_0.05'}
    assert (tmp_path / 'maps_paths.png').stat().st_size > 1000
    summary = '\n'.join(maps.summary_lines(res))
    assert 'Targets of issue 10' in summary and 'reachable pairs solved' in summary


def test_map_targets_verdicts(modules):
    maps, _ = modules
    targets = importlib.import_module('targets')
    assert targets.verdict('memory_big_mb', 1023.0, maps.MAP_TARGETS) is True
    assert targets.verdict('memory_big_mb', 1024.0, maps.MAP_TARGETS) is False
    assert targets.verdict('solved', 0.99, maps.MAP_TARGETS) is True
    assert targets.verdict('segments_close', 1, maps.MAP_TARGETS) is False
    assert targets.verdict('time_p95_ms', float('nan'), maps.MAP_TARGETS) is None
    assert targets.verdict('success', 1.0) is True                 # issue 8's table
