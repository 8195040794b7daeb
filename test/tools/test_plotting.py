"""Pictures: the scene figure shows every plan as it is (failures included), PNGs are real."""

import dataclasses
import math
import subprocess
import sys

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.tools.plotting import CLASSIC_COLOUR
from apf_dwa_planner.tools.plotting import ESCAPE_COLOUR
from apf_dwa_planner.tools.plotting import IMPROVED_COLOUR
from apf_dwa_planner.tools.plotting import plot_scene
from apf_dwa_planner.tools.plotting import scene_figure
from apf_dwa_planner.tools.plotting import SHORTENED_COLOUR
from apf_dwa_planner.tools.scenes import BUILTIN_SCENES
from apf_dwa_planner.tools.scenes import Scene
from apf_dwa_planner.tools.summary_chart import plot_summary
from apf_dwa_planner.tools.summary_chart import summary_figure
from apf_dwa_planner.tools.summary_chart import SummaryRow
from matplotlib.image import imread
import numpy as np
import pytest

PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def both(scene, config=None):
    """Plan a scene with both methods."""
    config = config or PlannerConfig(world_bounds=scene.world_bounds)
    return tuple(plan(start=scene.start, goal=scene.goal, obstacles=scene.obstacles,
                      config=config, method=m) for m in ('classic', 'improved'))


@pytest.fixture(scope='module')
def trap():
    """Plan the collinear trap scene: classic fails, improved succeeds with an escape."""
    scene = BUILTIN_SCENES['collinear']
    classic, improved = both(scene)
    assert not classic.success and improved.success and improved.escapes
    return scene, classic, improved


def legend_texts(figure):
    """Return the texts of the figure's legends."""
    return [t.get_text() for legend in figure.legends for t in legend.get_texts()]


def lines(figure):
    """Return every Line2D of the figure's axes."""
    return [line for axes in figure.axes for line in axes.get_lines()]


def same_colour(a, b):
    """Compare two matplotlib colours."""
    from matplotlib.colors import to_rgba
    return np.allclose(to_rgba(a)[:3], to_rgba(b)[:3])


def assert_png(path):
    """Check that a file is a PNG picture with content."""
    assert path.read_bytes()[:8] == PNG_MAGIC
    image = imread(path)
    assert image.ndim == 3 and min(image.shape[:2]) > 200
    assert image.std() > 0.05


def test_plot_scene_writes_png(tmp_path, trap):
    """plot_scene returns the path it wrote (folders created), a real PNG."""
    scene, classic, improved = trap
    written = plot_scene(scene, classic, improved, tmp_path / 'a' / 'b' / 'trap.png',
                         note='a note')
    assert written == tmp_path / 'a' / 'b' / 'trap.png'
    assert_png(written)


def test_failed_classic_is_drawn_with_x_and_status(trap):
    """The failed classic path is drawn as its partial path, with an x at its end."""
    scene, classic, improved = trap
    figure = scene_figure(scene, classic, improved)
    assert 'classic APF: NO_VALID_PATH' in legend_texts(figure)
    blue = [line for line in lines(figure) if same_colour(line.get_color(), CLASSIC_COLOUR)]
    path_line = [line for line in blue if len(line.get_xdata()) == len(classic.raw_path)]
    assert path_line, 'the partial classic path is missing'
    np.testing.assert_allclose(np.column_stack(path_line[0].get_data()), classic.raw_path)
    crosses = [line for line in blue if line.get_marker() == 'x']
    assert len(crosses) == 1
    np.testing.assert_allclose(np.column_stack(crosses[0].get_data())[0], classic.raw_path[-1])


def test_improved_paths_and_escapes_are_drawn(trap):
    """Green raw path, red shortened path, one orange marker per escape point."""
    scene, classic, improved = trap
    figure = scene_figure(scene, classic, improved)
    drawn = lines(figure)
    green = [line for line in drawn if same_colour(line.get_color(), IMPROVED_COLOUR)
             and len(line.get_xdata()) == len(improved.raw_path)]
    assert green
    np.testing.assert_allclose(np.column_stack(green[0].get_data()), improved.raw_path)
    red = [line for line in drawn if same_colour(line.get_color(), SHORTENED_COLOUR)]
    assert len(red) == 1
    np.testing.assert_allclose(np.column_stack(red[0].get_data()), improved.optimized_path)
    escapes = [line for line in drawn if line.get_marker() == '^'
               and same_colour(line.get_markerfacecolor(), ESCAPE_COLOUR)]
    assert len(escapes) == 1
    np.testing.assert_allclose(np.column_stack(escapes[0].get_data()),
                               [e.point for e in improved.escapes])
    texts = legend_texts(figure)
    assert any(t.startswith('shortened, taut: ') for t in texts)
    numbers = ' '.join(t.get_text() for t in figure.texts)
    ratio = 100.0 * improved.shortening_ratio
    assert f'({ratio:.1f} %)' in numbers
    assert f'{improved.num_escapes} escape(s)' in numbers
    assert 'classic APF: NO_VALID_PATH' in numbers


def test_world_bounds_are_the_view(trap):
    """The axes show exactly the world rectangle, with equal aspect."""
    scene, classic, improved = trap
    axes = scene_figure(scene, classic, improved).axes[0]
    xmin, ymin, xmax, ymax = scene.world_bounds
    assert axes.get_xlim() == (xmin, xmax)
    assert axes.get_ylim() == (ymin, ymax)
    assert axes.get_aspect() == 1.0


def test_failed_improved_is_shown_failed(tmp_path):
    """A failed improved plan: its status in the legend, an x, no shortened path."""
    scene = BUILTIN_SCENES['u_trap']
    config = PlannerConfig(world_bounds=scene.world_bounds, max_iterations=20)
    classic, improved = both(scene, config)
    assert not improved.success
    figure = scene_figure(scene, classic, improved)
    assert f'improved APF (raw): {improved.status}' in legend_texts(figure)
    green_x = [line for line in lines(figure) if line.get_marker() == 'x'
               and same_colour(line.get_color(), IMPROVED_COLOUR)]
    assert len(green_x) == 1
    assert not [line for line in lines(figure)
                if same_colour(line.get_color(), SHORTENED_COLOUR)]
    assert_png(plot_scene(scene, classic, improved, tmp_path / 'fail.png'))


def test_occupied_start_and_unbounded_world(tmp_path):
    """A start inside an obstacle: the status still shows; the view covers the scene."""
    scene = Scene('occupied', 'start inside', start=(0.0, 0.0), goal=(6.0, 2.0),
                  obstacles=[(0.1, 0.0, 0.5), (3.0, 1.0, 0.4)], world_bounds=())
    classic, improved = both(scene)
    assert str(improved.status) == 'START_OCCUPIED'
    figure = scene_figure(scene, classic, improved)
    assert 'improved APF (raw): START_OCCUPIED' in legend_texts(figure)
    assert 'classic APF: START_OCCUPIED' in legend_texts(figure)
    axes = figure.axes[0]
    (x0, x1), (y0, y1) = axes.get_xlim(), axes.get_ylim()
    assert x0 < -0.4 and x1 > 6.0 and y0 < -0.5 and y1 > 2.0
    assert_png(plot_scene(scene, classic, improved, tmp_path / 'occupied.png'))


def test_only_one_method(tmp_path, trap):
    """Either result may be missing (apf-dwa-plan --method classic or improved)."""
    scene, classic, improved = trap
    only_classic = scene_figure(scene, classic, None)
    assert not any(t.startswith('improved') for t in legend_texts(only_classic))
    only_improved = scene_figure(scene, None, improved)
    assert not any(t.startswith('classic') for t in legend_texts(only_improved))
    assert_png(plot_scene(scene, None, None, tmp_path / 'empty.png'))


def rows():
    """Summary rows with a classic failure, a success on both and an improved failure."""
    nan = float('nan')
    return [
        SummaryRow('trap', 'NO_VALID_PATH', 0.4, nan, 'SUCCESS', 6.0, 9.0, 8.4),
        SummaryRow('open', 'SUCCESS', 0.8, 10.0, 'SUCCESS', 1.0, 10.0, 9.5),
        SummaryRow('hopeless', 'NO_VALID_PATH', 0.3, nan, 'TIMEOUT', 1000.0, nan, nan),
    ]


def test_plot_summary_writes_png(tmp_path):
    """plot_summary returns the PNG path it wrote."""
    written = plot_summary(rows(), tmp_path / 'out' / 'summary.png', note='n')
    assert written == tmp_path / 'out' / 'summary.png'
    assert_png(written)


def test_summary_marks_failures_and_shows_ratios():
    """Failed methods get 'failed' marks; ratios appear under the scene names."""
    figure = summary_figure(rows())
    time_axes, length_axes = figure.axes
    failed = [t for t in length_axes.texts if t.get_text() == 'failed']
    assert len(failed) == 2 + 2  # classic twice, improved raw and shortened once
    labels = [t.get_text() for t in length_axes.get_xticklabels()]
    assert labels == ['trap\n93.3 %', 'open\n95.0 %', 'hopeless\n-']
    assert time_axes.get_yscale() == 'log'  # 0.3 ms to 1000 ms
    hatched = [p for p in time_axes.patches if p.get_hatch()]
    assert len(hatched) == 3  # classic on trap and hopeless, improved on hopeless
    heights = sorted(p.get_height() for p in length_axes.patches)
    assert heights.count(0.0) == 4 and max(heights) == 10.0


def test_summary_from_results(trap):
    """SummaryRow.from_results turns a classic failure into NaN length and keeps times."""
    scene, classic, improved = trap
    row = SummaryRow.from_results(scene.name, classic, improved)
    assert row.classic_status == 'NO_VALID_PATH' and math.isnan(row.classic_length)
    assert row.classic_time_ms == pytest.approx(classic.planning_time * 1e3)
    assert row.shortened_length == improved.optimized_length
    same = dataclasses.replace(row, classic_status='SUCCESS', classic_length=1.0)
    assert summary_figure([same]).axes[0].get_yscale() in ('linear', 'log')


def test_package_imports_without_matplotlib():
    """Importing the plotting module (and the CLI) does not import matplotlib."""
    code = ('import sys, apf_dwa_planner.tools.plotting, apf_dwa_planner.tools.cli; '
            'sys.exit(1 if "matplotlib" in sys.modules else 0)')
    done = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr


def test_the_paper_escape_and_the_paper_pass_are_drawn_and_named():
    """Beside the default plan: the paper's escape in purple and the paper's pass dotted."""
    from apf_dwa_planner.tools.plotting import PAPER_ESCAPE_COLOUR
    scene = BUILTIN_SCENES['u_trap']
    config = PlannerConfig(world_bounds=scene.world_bounds)
    classic, improved = both(scene, config)
    paper = plan(scene.start, scene.goal, scene.obstacles,
                 dataclasses.replace(config, escape='paper'))
    greedy = plan(scene.start, scene.goal, scene.obstacles,
                  dataclasses.replace(config, shortening='paper'))
    assert not paper.success and greedy.success
    figure = scene_figure(scene, classic, improved, paper_escape=paper, paper_pass=greedy)
    texts = legend_texts(figure)
    assert f'improved, escape: paper (raw): {paper.status}' in texts
    assert any(t.startswith("shortened, paper's pass: ") for t in texts)
    assert 'where classic APF stopped' in texts
    assert 'where improved, escape: paper (raw) stopped' in texts
    purple = [line for line in lines(figure) if same_colour(line.get_color(), PAPER_ESCAPE_COLOUR)
              and len(line.get_xdata()) == len(paper.raw_path)]
    np.testing.assert_allclose(np.column_stack(purple[0].get_data()), paper.raw_path)
    dotted = [line for line in lines(figure) if same_colour(line.get_color(), SHORTENED_COLOUR)
              and line.get_linestyle() == ':']
    np.testing.assert_allclose(np.column_stack(dotted[0].get_data()), greedy.optimized_path)
    assert 'escape paper: NO_VALID_PATH' in ' '.join(t.get_text() for t in figure.texts)


def test_markers_that_coincide_stay_visible(trap):
    """Local minima above the start marker; classic dashed above the improved raw path."""
    scene, classic, improved = trap
    drawn = lines(scene_figure(scene, classic, improved))
    start = [line for line in drawn if line.get_marker() == 'o' and line.get_label() == 'start']
    minima = [line for line in drawn if line.get_marker() == '^']
    assert minima[0].get_zorder() > start[0].get_zorder()
    blue = [line for line in drawn if same_colour(line.get_color(), CLASSIC_COLOUR)
            and line.get_marker() != 'x']
    green = [line for line in drawn if same_colour(line.get_color(), IMPROVED_COLOUR)
             and len(line.get_xdata()) == len(improved.raw_path)]
    assert blue[0].get_zorder() > green[0].get_zorder() and blue[0].get_linestyle() == '--'
