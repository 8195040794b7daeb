"""
Paper-style pictures of plans: one scene (Figs. 10-13) and a summary bar chart (Fig. 14).

Colours follow Hu et al. 2019: the classic APF path is blue, the improved method's raw path
green, the shortened path red; escape points (local minima left by the Section III.B
escape) are orange triangles and the points where the escape met the boundary white circles.
A failed plan is never hidden: its partial path is drawn with an ``x`` at its end and its
status is written in the legend. A scene planned on an occupancy map gets the map under the
paths (:mod:`~apf_dwa_planner.tools.map_layer`: occupied cells dark, unknown grey, free white).

matplotlib is imported inside the functions (the package imports without it) and used
through :class:`matplotlib.figure.Figure` with the Agg canvas, so nothing here touches
pyplot's global state or needs a display.
"""

from __future__ import annotations

import math
from pathlib import Path
import textwrap
from typing import Optional, Sequence, Tuple, TYPE_CHECKING, Union

from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.tools.map_layer import as_layer
from apf_dwa_planner.tools.map_layer import draw_map_layer
from apf_dwa_planner.tools.map_layer import GridLike
from apf_dwa_planner.tools.map_layer import map_extent
from apf_dwa_planner.tools.map_layer import MapLayer
from apf_dwa_planner.tools.scenes import Scene
import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:  # matplotlib is optional at run time (the ``plot`` extra)
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

CLASSIC_COLOUR = '#1f4fd6'
"""Classic APF path (blue, like the paper)."""
IMPROVED_COLOUR = '#1a9a2a'
"""Raw path of the improved method (green)."""
SHORTENED_COLOUR = '#d62728'
"""Shortened path (red)."""
ESCAPE_COLOUR = '#ff8c00'
"""Escape points (orange)."""
OBSTACLE_COLOUR = '#3b3b3b'
"""Obstacle fill."""
PAPER_ESCAPE_COLOUR = '#8e44ad'
"""Raw path of the improved method with the paper's own escape (``escape: paper``, purple)."""
ESCAPE_ROUTES = {'boundary': 'boundary following', 'navigation': 'navigation function',
                 'paper': "the paper's best-G steps"}
"""Legend words for the routes an escape takes (``Escape.route``)."""

PathLike = Union[str, Path]


def new_figure(size: Tuple[float, float]) -> 'Figure':
    """Return a figure of ``size`` inches with an Agg canvas (no pyplot, no display)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    figure = Figure(figsize=size, dpi=110)
    FigureCanvasAgg(figure)
    return figure


def save_figure(figure: 'Figure', path: PathLike) -> Path:
    """Write ``figure`` as a PNG to ``path`` (folders created); return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, format='png')
    return path


def _as_path(points: npt.ArrayLike) -> FloatArray:
    return np.asarray(points, dtype=np.float64).reshape(-1, 2)


def _fmt(value: float, unit: str = ' m') -> str:
    return 'n/a' if value is None or not math.isfinite(value) else f'{value:.2f}{unit}'


def _draw_result(axes: 'Axes', result: Optional[PlanResult], label: str, colour: str,
                 width: float, alpha: float, zorder: float, dashed: bool = False) -> None:
    """Draw one raw path; a failure as its partial path with an ``x`` where it stopped."""
    if result is None:
        return
    path = _as_path(result.raw_path)
    if result.success:
        text = f'{label}: {_fmt(result.raw_length)}'
    else:
        text = f'{label}: {result.status}'
    style = (0, (4.0, 2.5)) if dashed else '-'
    if len(path) == 0:
        # Nothing explored (e.g. START_OCCUPIED): keep the status visible in the legend.
        axes.plot([], [], color=colour, lw=width, ls=style, label=text)
        return
    axes.plot(path[:, 0], path[:, 1], color=colour, lw=width, alpha=alpha, zorder=zorder,
              ls=style, solid_capstyle='round', label=text)
    if not result.success:
        axes.plot(path[-1, 0], path[-1, 1], marker='x', color=colour, ms=9, mew=2.4,
                  zorder=5.5, linestyle='none', label=f'where {label} stopped')


def _draw_escapes(axes: 'Axes', result: PlanResult) -> None:
    """
    Underlay the escapes (Section III.B), mark each local minimum and each hit point.

    Fields an escape may lack (``hit_index``, ``route``: escapes of other kinds) are read with
    defaults, and indices outside the raw path are ignored.
    """
    raw = _as_path(result.raw_path)
    routes = []
    for escape in result.escapes:
        first = max(0, int(escape.start_index))
        segment = raw[first:int(escape.end_index) + 1]
        route = str(getattr(escape, 'route', 'boundary') or 'boundary')
        label = None
        if route not in routes:
            routes.append(route)
            label = f'escape ({ESCAPE_ROUTES.get(route, route)})'
        if len(segment) > 1:
            axes.plot(segment[:, 0], segment[:, 1], lw=6.0, alpha=0.3, solid_capstyle='round',
                      color=IMPROVED_COLOUR if route == 'boundary' else ESCAPE_COLOUR,
                      zorder=2.5, label=label)
    hit_indices = [int(getattr(e, 'hit_index', -1)) for e in result.escapes]
    hits = np.array([raw[i] for i in hit_indices if 0 <= i < len(raw)],
                    dtype=np.float64).reshape(-1, 2)
    if len(hits):
        axes.plot(hits[:, 0], hits[:, 1], linestyle='none', marker='o', ms=6,
                  color=IMPROVED_COLOUR, mfc='white', mec=IMPROVED_COLOUR, mew=1.6, zorder=5,
                  label='hit points (boundary met)')
    points = np.array([e.point for e in result.escapes], dtype=np.float64).reshape(-1, 2)
    escaped = sum(1 for e in result.escapes if e.escaped)
    # Above the start marker: a local minimum at the start must stay visible.
    axes.plot(points[:, 0], points[:, 1], linestyle='none', marker='^', ms=12,
              mfc=ESCAPE_COLOUR, mec='black', mew=0.8, zorder=6.5,
              label=f'local minima: {len(points)}, escaped: {escaped}')


def _limits(scene: Scene, results: Sequence[Optional[PlanResult]],
            bounds: Sequence[float], layer: Optional[MapLayer] = None
            ) -> Tuple[float, float, float, float]:
    if len(bounds) == 4:
        xmin, ymin, xmax, ymax = (float(v) for v in bounds)
        return xmin, ymin, xmax, ymax
    points = [np.asarray(scene.start, dtype=np.float64).reshape(1, 2),
              np.asarray(scene.goal, dtype=np.float64).reshape(1, 2)]
    extent = map_extent(layer)
    if extent is not None:
        points.append(np.array(extent, dtype=np.float64).reshape(2, 2))
    obstacles = np.asarray(scene.obstacles, dtype=np.float64).reshape(-1, 3)
    if len(obstacles):
        r = obstacles[:, 2:3]
        points.append(obstacles[:, :2] - r)
        points.append(obstacles[:, :2] + r)
    for result in results:
        if result is not None:
            points.append(_as_path(result.raw_path))
    cloud = np.vstack(points)
    low, high = cloud.min(axis=0), cloud.max(axis=0)
    pad = 0.05 * float(max(high - low)) + (0.3 if extent is None else 0.0)
    return low[0] - pad, low[1] - pad, high[0] + pad, high[1] + pad


def plot_scene(scene: Scene, classic_result: Optional[PlanResult],
               improved_result: Optional[PlanResult], path: PathLike, *,
               safety_margin: float = 0.2, title: Optional[str] = None,
               subtitle: Optional[str] = None, note: Optional[str] = None,
               grid: Optional[GridLike] = None, paper_escape: Optional[PlanResult] = None,
               paper_pass: Optional[PlanResult] = None, shortening: str = 'taut') -> Path:
    """
    Draw one scene with the classic and improved plans, like the paper's Figs. 10-13.

    Parameters
    ----------
    scene : Scene
        The world: ``start`` (2,), ``goal`` (2,), ``obstacles`` (N, 3) circles in m,
        ``world_bounds`` (empty or [xmin, ymin, xmax, ymax] in m), ``name``.
    classic_result : PlanResult or None
        Result of ``method='classic'``, drawn in blue (None: not drawn).
    improved_result : PlanResult or None
        Result of ``method='improved'``: raw path green, shortened path red, escape points
        (``escapes[i].point``) as orange triangles (None: not drawn).
    path : str or Path
        PNG file to write; parent folders are created.
    safety_margin : float
        Clearance in m drawn as a faint ring around each obstacle.
    title : str, optional
        First title line (default: the scene name).
    subtitle : str, optional
        Second title line (default: the scene's description).
    note : str, optional
        Small footnote under the axes (e.g. where the numbers come from).
    grid : MapLayer, MapFile or OccupancyMap, optional
        The occupancy map the scene was planned on, drawn under the paths (see
        :func:`~apf_dwa_planner.tools.map_layer.as_layer`); without world bounds the axes
        span the whole map.
    paper_escape : PlanResult, optional
        The improved method with ``escape: paper`` (Section III.B as written), its raw path
        drawn in purple beside the default escape's.
    paper_pass : PlanResult, optional
        The improved plan shortened with the paper's greedy pass, drawn dotted red beside
        the shortening of ``improved_result``.
    shortening : str
        The shortening of ``improved_result``, for the legend.

    Returns
    -------
    Path
        The file written.

    """
    figure = scene_figure(scene, classic_result, improved_result,
                          safety_margin=safety_margin, title=title, subtitle=subtitle,
                          note=note, grid=grid, paper_escape=paper_escape,
                          paper_pass=paper_pass, shortening=shortening)
    return save_figure(figure, path)


def scene_figure(scene: Scene, classic_result: Optional[PlanResult],
                 improved_result: Optional[PlanResult], *, safety_margin: float = 0.2,
                 title: Optional[str] = None, subtitle: Optional[str] = None,
                 note: Optional[str] = None, grid: Optional[GridLike] = None,
                 paper_escape: Optional[PlanResult] = None,
                 paper_pass: Optional[PlanResult] = None,
                 shortening: str = 'taut') -> 'Figure':
    """
    Build the figure of :func:`plot_scene` without writing a file.

    Parameters
    ----------
    scene, classic_result, improved_result, safety_margin, title, subtitle, note, grid
        As for :func:`plot_scene`.
    paper_escape, paper_pass, shortening
        As for :func:`plot_scene`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure, with an Agg canvas.

    """
    from matplotlib.patches import Circle

    bounds = tuple(scene.world_bounds)
    layer = None if grid is None else as_layer(grid)
    xmin, ymin, xmax, ymax = _limits(scene, (classic_result, improved_result, paper_escape),
                                     bounds, layer)
    # Lay the figure out in inches so that any world aspect ratio fits without gaps.
    # The header and the footer grow with the numbers' lines and the legend's rows, so
    # nothing is cut off; the axes are placed once everything is drawn.
    width, left = 7.0, 0.75
    axes_w = width - left - 0.3
    axes_h = axes_w * (ymax - ymin) / (xmax - xmin)
    if axes_h > 6.0:
        axes_h = 6.0
        axes_w = axes_h * (xmax - xmin) / (ymax - ymin)
    axes_h = max(axes_h, 1.2)
    figure = new_figure((width, axes_h + 3.0))
    axes = figure.add_axes((0.1, 0.1, 0.8, 0.8))

    if layer is not None:
        draw_map_layer(axes, layer)
    obstacles = np.asarray(scene.obstacles, dtype=np.float64).reshape(-1, 3)
    for i, (x, y, r) in enumerate(obstacles):
        if safety_margin > 0.0:
            axes.add_patch(Circle((x, y), r + safety_margin, facecolor='#b0b0b0', alpha=0.25,
                                  edgecolor='#909090', lw=0.6, ls='--', zorder=1))
        axes.add_patch(Circle((x, y), r, facecolor=OBSTACLE_COLOUR, edgecolor='black',
                              lw=0.8, zorder=1.5, label='obstacle' if i == 0 else None))
    if len(bounds) == 4:
        axes.plot([xmin, xmax, xmax, xmin, xmin], [ymin, ymin, ymax, ymax, ymin],
                  color='black', lw=1.2, zorder=1)

    # Classic APF dashed over the improved raw path: where they coincide both show.
    _draw_result(axes, improved_result, 'improved APF (raw)', IMPROVED_COLOUR, 2.4, 1.0, 3.0)
    _draw_result(axes, classic_result, 'classic APF', CLASSIC_COLOUR, 1.6, 0.95, 3.2,
                 dashed=True)
    _draw_result(axes, paper_escape, 'improved, escape: paper (raw)', PAPER_ESCAPE_COLOUR,
                 1.4, 0.9, 3.1)
    if improved_result is not None and improved_result.success:
        short = _as_path(improved_result.optimized_path)
        if len(short):
            axes.plot(short[:, 0], short[:, 1], color=SHORTENED_COLOUR, lw=1.9, marker='o',
                      ms=3.5, zorder=4, label=f'shortened, {shortening}: '
                      f'{_fmt(improved_result.optimized_length)}')
    if paper_pass is not None and paper_pass.success:
        short = _as_path(paper_pass.optimized_path)
        axes.plot(short[:, 0], short[:, 1], color=SHORTENED_COLOUR, lw=1.1, ls=':',
                  zorder=3.9, label=f"shortened, paper's pass: "
                  f'{_fmt(paper_pass.optimized_length)}')
    if improved_result is not None and improved_result.escapes:
        _draw_escapes(axes, improved_result)

    start = np.asarray(scene.start, dtype=np.float64).reshape(2)
    goal = np.asarray(scene.goal, dtype=np.float64).reshape(2)
    axes.plot(*start, marker='o', ms=10, mfc='white', mec='black', mew=2, zorder=6,
              linestyle='none', label='start')
    axes.plot(*goal, marker='*', ms=17, mfc='gold', mec='black', mew=1, zorder=6,
              linestyle='none', label='goal')

    axes.set_xlim(xmin, xmax)
    axes.set_ylim(ymin, ymax)
    axes.set_aspect('equal', adjustable='box')
    axes.set_xlabel('x [m]')
    axes.set_ylabel('y [m]')
    axes.grid(True, color='#dddddd', lw=0.6, zorder=0)
    axes.set_axisbelow(True)
    numbers = textwrap.wrap(_scene_numbers(classic_result, improved_result, paper_escape), 100)
    entries = len(axes.get_legend_handles_labels()[1])
    header = 1.0 + 0.17 * len(numbers)
    footer = 0.55 + 0.17 * math.ceil(entries / 2) + (0.3 if note else 0.0)
    height = header + axes_h + footer
    figure.set_size_inches(width, height)
    axes.set_position((left / width + (width - left - 0.3 - axes_w) / (2 * width),
                       footer / height, axes_w / width, axes_h / height))
    figure.legend(loc='upper center', bbox_to_anchor=(0.5, (footer - 0.42) / height),
                  ncol=2, fontsize=7.5, frameon=False, handlelength=2.2, columnspacing=2.0)

    def from_top(inches: float) -> float:
        return 1.0 - inches / height

    heading = title if title is not None else scene.name
    figure.text(0.5, from_top(0.12), heading, ha='center', va='top', fontsize=13,
                fontweight='bold')
    about = subtitle if subtitle is not None else scene.description
    if about:
        figure.text(0.5, from_top(0.45), textwrap.fill(about, 112), ha='center', va='top',
                    fontsize=7.5, style='italic', color='#333333')
    figure.text(0.5, from_top(0.8), '\n'.join(numbers), ha='center', va='top', fontsize=8.5)
    if note:
        figure.text(0.5, 0.04 / height, textwrap.fill(note, 125), ha='center', va='bottom',
                    fontsize=6.5, color='#555555')
    return figure


def _scene_numbers(classic: Optional[PlanResult], improved: Optional[PlanResult],
                   paper_escape: Optional[PlanResult] = None) -> str:
    parts = []
    if classic is not None:
        if classic.success:
            parts.append(f'classic APF: {classic.raw_length:.2f} m')
        else:
            parts.append(f'classic APF: {classic.status}')
    if improved is not None:
        if improved.success:
            ratio = 100.0 * improved.shortening_ratio
            parts.append(f'improved: raw {improved.raw_length:.2f} m, shortened '
                         f'{improved.optimized_length:.2f} m ({ratio:.1f} %), '
                         f'{improved.num_escapes} escape(s)')
        else:
            parts.append(f'improved: {improved.status}')
    if paper_escape is not None:
        parts.append(f'escape paper: raw {paper_escape.raw_length:.2f} m'
                     if paper_escape.success else f'escape paper: {paper_escape.status}')
    return '   |   '.join(parts)
