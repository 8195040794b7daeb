"""
The summary bar chart of the demo, like the paper's Fig. 14: computation time and path length.

One pair of bars per scene and method; the drawing conventions (colours, failed plans shown,
never hidden) are those of :mod:`~apf_dwa_planner.tools.plotting`, whose figure helpers it
uses. matplotlib is imported only when a figure is made.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Callable, Optional, Sequence, TYPE_CHECKING

from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.tools.plotting import CLASSIC_COLOUR
from apf_dwa_planner.tools.plotting import IMPROVED_COLOUR
from apf_dwa_planner.tools.plotting import new_figure
from apf_dwa_planner.tools.plotting import PathLike
from apf_dwa_planner.tools.plotting import save_figure
from apf_dwa_planner.tools.plotting import SHORTENED_COLOUR
import numpy as np

if TYPE_CHECKING:  # matplotlib is optional at run time (the ``plot`` extra)
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


@dataclass(frozen=True)
class SummaryRow:
    """
    Numbers of one scene for :func:`plot_summary` (NaN where a number does not exist).

    Attributes
    ----------
    scene : str
        Scene name (bar label).
    classic_status : str
        Outcome of the classic APF method, e.g. ``'SUCCESS'`` or ``'NO_VALID_PATH'``.
    classic_time_ms : float
        Planning time of the classic method in ms.
    classic_length : float
        Length of the classic path in m (NaN unless it succeeded).
    improved_status : str
        Outcome of the improved method.
    improved_time_ms : float
        Planning time of the improved method including shortening, in ms.
    raw_length : float
        Length of the improved raw path in m (NaN unless it succeeded).
    shortened_length : float
        Length of the shortened path in m (NaN unless it succeeded).

    """

    scene: str
    classic_status: str
    classic_time_ms: float
    classic_length: float
    improved_status: str
    improved_time_ms: float
    raw_length: float
    shortened_length: float

    @classmethod
    def from_results(cls, scene: str, classic: PlanResult,
                     improved: PlanResult) -> 'SummaryRow':
        """
        Build a row from two core results.

        Parameters
        ----------
        scene : str
            Scene name.
        classic, improved : PlanResult
            Results of ``method='classic'`` and ``method='improved'``.

        Returns
        -------
        SummaryRow
            Lengths are NaN for a method that did not succeed.

        """
        nan = float('nan')
        return cls(
            scene=scene, classic_status=str(classic.status),
            classic_time_ms=classic.planning_time * 1e3,
            classic_length=classic.raw_length if classic.success else nan,
            improved_status=str(improved.status),
            improved_time_ms=improved.planning_time * 1e3,
            raw_length=improved.raw_length if improved.success else nan,
            shortened_length=improved.optimized_length if improved.success else nan)


def _short(value: float) -> str:
    """Format a bar label with two significant digits and no exponent."""
    return f'{value:.0f}' if value >= 10.0 else f'{value:.2g}'


def plot_summary(rows: Sequence[SummaryRow], path: PathLike, *,
                 title: str = 'Computation time and path length of the methods',
                 note: Optional[str] = None) -> Path:
    """
    Draw a two-panel bar chart like the paper's Fig. 14.

    Panel (a) is the planning time in ms of classic APF and of the improved method
    (shortening included) per scene; panel (b) the path length in m of classic APF (when it
    succeeded), of the improved raw path and of the shortened path. A method that failed
    gets no length bar but a ``failed`` mark, and a hatched time bar (the time until it
    stopped). The time axis is logarithmic when the times span more than a factor 30.

    Parameters
    ----------
    rows : sequence of SummaryRow
        One row per scene, in display order.
    path : str or Path
        PNG file to write; parent folders are created.
    title : str
        Figure title.
    note : str, optional
        Small footnote under the panels.

    Returns
    -------
    Path
        The file written.

    """
    return save_figure(summary_figure(rows, title=title, note=note), path)


def summary_figure(rows: Sequence[SummaryRow], *,
                   title: str = 'Computation time and path length of the methods',
                   note: Optional[str] = None) -> 'Figure':
    """
    Build the figure of :func:`plot_summary` without writing a file.

    Parameters
    ----------
    rows, title, note
        As for :func:`plot_summary`.

    Returns
    -------
    matplotlib.figure.Figure
        The figure, with an Agg canvas.

    """
    rows = list(rows)
    width = max(7.0, 0.95 * len(rows) + 2.0)
    figure = new_figure((width, 8.6))
    time_axes = figure.add_axes((0.9 / width, 0.60, 1.0 - 1.2 / width, 0.32))
    length_axes = figure.add_axes((0.9 / width, 0.16, 1.0 - 1.2 / width, 0.32))
    index = np.arange(len(rows), dtype=np.float64)
    names = [row.scene for row in rows]

    def bars(axes: 'Axes', offset: float, bar_width: float, values: Sequence[float],
             failed: Sequence[bool], colour: str, label: str, floor: float,
             fmt: Callable[[float], str] = _short) -> None:
        heights = [v if math.isfinite(v) else 0.0 for v in values]
        drawn = axes.bar(index + offset, heights, bar_width, color=colour, label=label,
                         edgecolor='black', lw=0.5, zorder=2)
        for patch, value, fail in zip(drawn, values, failed):
            centre = patch.get_x() + patch.get_width() / 2
            if fail:
                patch.set_hatch('////')
                patch.set_facecolor('white')
                patch.set_edgecolor(colour)
            if math.isfinite(value) and value > 0.0:
                axes.text(centre, value, fmt(value), ha='center',
                          va='bottom', fontsize=6.5, color='#222222', zorder=3)
            else:
                axes.text(centre, floor, 'failed', rotation=90, ha='center', va='bottom',
                          fontsize=7, color=colour, zorder=3)

    classic_failed = [row.classic_status != 'SUCCESS' for row in rows]
    improved_failed = [row.improved_status != 'SUCCESS' for row in rows]
    times = [v for row in rows for v in (row.classic_time_ms, row.improved_time_ms)
             if math.isfinite(v) and v > 0.0]
    log_time = bool(times) and max(times) / min(times) > 30.0
    floor = min(times) / 3.0 if log_time else 0.0
    bars(time_axes, -0.19, 0.38, [row.classic_time_ms for row in rows], classic_failed,
         CLASSIC_COLOUR, 'classic APF', floor)
    bars(time_axes, 0.19, 0.38, [row.improved_time_ms for row in rows], improved_failed,
         SHORTENED_COLOUR, 'improved APF + shortening', floor)
    time_axes.set_ylabel('planning time [ms]' + (' (log scale)' if log_time else ''))
    time_axes.set_title('(a) computation time; hatched: the method failed (time until it '
                        'stopped)', fontsize=10)

    bars(length_axes, -0.27, 0.27, [row.classic_length for row in rows], classic_failed,
         CLASSIC_COLOUR, 'classic APF', 0.0, '{:.1f}'.format)
    bars(length_axes, 0.0, 0.27, [row.raw_length for row in rows], improved_failed,
         IMPROVED_COLOUR, 'improved APF, raw', 0.0, '{:.1f}'.format)
    bars(length_axes, 0.27, 0.27, [row.shortened_length for row in rows], improved_failed,
         SHORTENED_COLOUR, 'improved APF, shortened', 0.0, '{:.1f}'.format)
    ratios = []
    for row in rows:
        if math.isfinite(row.raw_length) and math.isfinite(row.shortened_length) \
                and row.raw_length > 0.0:
            ratios.append(f'{100.0 * row.shortened_length / row.raw_length:.1f} %')
        else:
            ratios.append('-')
    length_axes.set_ylabel('path length [m]')
    length_axes.set_title('(b) path length; shortened / raw under the scene name',
                          fontsize=10)

    for axes in (time_axes, length_axes):
        axes.set_xticks(index)
        axes.set_xlim(-0.6, len(rows) - 0.4)
        axes.grid(True, axis='y', color='#dddddd', lw=0.6, zorder=0)
        axes.set_axisbelow(True)
        axes.legend(fontsize=7.5, loc='upper left', frameon=False, ncol=3)
    time_axes.set_xticklabels(names, rotation=25, ha='right', fontsize=8)
    length_axes.set_xticklabels([f'{n}\n{r}' for n, r in zip(names, ratios)], rotation=25,
                                ha='right', fontsize=8)
    if log_time:
        time_axes.set_yscale('log')
        time_axes.set_ylim(floor, max(times) * 6.0)
    else:
        time_axes.set_ylim(0.0, (max(times) if times else 1.0) * 1.3)
    lengths = [v for row in rows
               for v in (row.classic_length, row.raw_length, row.shortened_length)
               if math.isfinite(v)]
    length_axes.set_ylim(0.0, (max(lengths) if lengths else 1.0) * 1.3)
    figure.suptitle(title, fontsize=12, fontweight='bold', y=0.985)
    if note:
        figure.text(0.5, 0.01, note, ha='center', va='bottom', fontsize=7, color='#555555')
    return figure
