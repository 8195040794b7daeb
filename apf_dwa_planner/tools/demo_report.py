"""
The demo's results: what each method gave, the comparison of ROS with the core, the table.

ROS-free: :mod:`apf_dwa_planner.tools.demo` fills the reports (from the planner node through
:mod:`apf_dwa_planner.tools.demo_session`, or from the core with ``--no-ros``), this module
compares, tabulates and draws them (the drawing itself is :mod:`apf_dwa_planner.tools.plotting`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
import math
from pathlib import Path
from typing import Dict, List, Literal, Optional, Sequence, Tuple

from apf_dwa_planner.core import plan
from apf_dwa_planner.core import PlannerConfig
from apf_dwa_planner.core import PlanResult
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.grid import PreparedMap
from apf_dwa_planner.tools.map_layer import MapLayer
from apf_dwa_planner.tools.plotting import plot_scene
from apf_dwa_planner.tools.scenes import Scene
from apf_dwa_planner.tools.summary_chart import plot_summary
from apf_dwa_planner.tools.summary_chart import SummaryRow
import numpy as np

DemoMethod = Literal['classic', 'improved', 'paper_escape']
"""A run of the demo: classic APF, the improved method with the node's escape (the default
``auto``), or the improved method with ``escape: paper`` (the paper's Section III.B)."""

DEMO_METHODS: Tuple[DemoMethod, ...] = ('classic', 'improved', 'paper_escape')
"""Runs of every circle scene, in this order (the map scenes skip ``paper_escape``)."""

MAP_METHODS: Tuple[DemoMethod, ...] = ('classic', 'improved')
"""Runs of every map scene."""


def method_settings(run: DemoMethod, config: PlannerConfig) -> Tuple[str, PlannerConfig]:
    """
    Return the ``method`` and the configuration of one run of the demo.

    Parameters
    ----------
    run : str
        One of :data:`DEMO_METHODS`.
    config : PlannerConfig
        The node's configuration for the scene.

    Returns
    -------
    (str, PlannerConfig)
        ``'classic'`` or ``'improved'``, and ``config`` with ``escape: paper`` for
        ``paper_escape``.

    """
    if run == 'paper_escape':
        return 'improved', dataclasses.replace(config, escape='paper')
    return run, config


Source = Literal['ROS', 'core']
"""Where the numbers of a demo run come from."""


class PipelineError(RuntimeError):
    """The ROS pipeline broke: the node is gone or a response never came."""


def say(text: str) -> None:
    """
    Print one progress line of the demo (``[demo] ...``), flushed.

    Parameters
    ----------
    text : str
        The line without the prefix.

    """
    print(f'[demo] {text}', flush=True)


@dataclass
class MethodOutcome:
    """
    What one method gave on one scene (from ROS, or from the core with ``--no-ros``).

    Attributes
    ----------
    status : str
        ``SUCCESS`` or the failure code (the node's ``result`` value).
    message : str
        Human-readable reason.
    raw_length, optimized_length : float
        Path lengths in m (NaN where absent).
    planning_ms : float
        Planning time in ms as reported by the planner.
    iterations : int
        Planning steps.
    escapes : int
        Local minima escaped from.
    raw_path, optimized_path : ndarray, shape (N, 2)
        The paths in m (empty when not received).

    """

    status: str
    message: str
    raw_length: float
    optimized_length: float
    planning_ms: float
    iterations: int
    escapes: int
    raw_path: FloatArray
    optimized_path: FloatArray

    @property
    def success(self) -> bool:
        """Whether the status is SUCCESS."""
        return self.status == 'SUCCESS'

    @classmethod
    def from_result(cls, result: PlanResult) -> 'MethodOutcome':
        """
        Describe a core result.

        Parameters
        ----------
        result : PlanResult
            Result of :func:`apf_dwa_planner.core.plan`.

        Returns
        -------
        MethodOutcome
            The same numbers.

        """
        return cls(status=str(result.status), message=result.message,
                   raw_length=float(result.raw_length),
                   optimized_length=float(result.optimized_length),
                   planning_ms=result.planning_time * 1e3, iterations=int(result.iterations),
                   escapes=int(result.num_escapes), raw_path=np.array(result.raw_path),
                   optimized_path=np.array(result.optimized_path))


@dataclass
class SceneReport:
    """
    Everything the demo learned about one scene.

    Attributes
    ----------
    scene : Scene
        The scene.
    config : PlannerConfig
        Configuration used (the node's values, with the scene's world bounds).
    outcomes : dict
        Method name -> :class:`MethodOutcome` (the numbers shown in the table).
    core : dict
        Method name -> in-process :class:`PlanResult` (drawn in the picture).
    mismatches : list of str
        Differences between ROS and the core, empty when they agree (or with ``--no-ros``).
    picture : Path or None
        The PNG written for the scene.
    grid : MapLayer or None
        The occupancy map of a map scene (drawn under the paths), None for circles only.
    map_line : str
        One line on the map of a map scene (printed under the table), empty otherwise.
    paper_pass : PlanResult or None
        The improved plan shortened with the paper's greedy pass (in-process, for the
        picture), None where the node's shortening is that pass already.

    """

    scene: Scene
    config: PlannerConfig
    outcomes: Dict[DemoMethod, MethodOutcome] = field(default_factory=dict)
    core: Dict[DemoMethod, PlanResult] = field(default_factory=dict)
    mismatches: List[str] = field(default_factory=list)
    picture: Optional[Path] = None
    grid: Optional[MapLayer] = None
    map_line: str = ''
    paper_pass: Optional[PlanResult] = None


def paper_pass(scene: Scene, config: PlannerConfig, grid: Optional[PreparedMap] = None
               ) -> Optional[PlanResult]:
    """
    Return the improved plan shortened with the paper's pass, for the picture.

    ``None`` when ``config`` shortens with that pass already (the picture shows it then).
    """
    if config.shortening == 'paper':
        return None
    return plan(start=scene.start, goal=scene.goal, obstacles=scene.obstacles,
                config=dataclasses.replace(config, shortening='paper'), grid=grid)


def compare(ros: MethodOutcome, core: PlanResult) -> List[str]:
    """
    List the differences between a ROS outcome and the in-process core result.

    Parameters
    ----------
    ros : MethodOutcome
        Numbers and paths received over ROS.
    core : PlanResult
        The core's result for the same scene, method and configuration.

    Returns
    -------
    list of str
        Empty when they agree: the same status, and on success the same iteration and
        escape counts, the same raw and shortened paths (within 1e-9 m point by point) and
        the status lengths within their printed precision (1e-4 m).

    """
    if ros.status != str(core.status):
        return [f'status ROS {ros.status} vs core {core.status}']
    if not core.success:
        return []
    problems = []
    if ros.iterations != core.iterations:
        problems.append(f'iterations ROS {ros.iterations} vs core {core.iterations}')
    if ros.escapes != core.num_escapes:
        problems.append(f'escapes ROS {ros.escapes} vs core {core.num_escapes}')
    for name, mine, theirs in (('raw length', ros.raw_length, core.raw_length),
                               ('shortened length', ros.optimized_length,
                                core.optimized_length)):
        if not abs(mine - theirs) <= 1e-4:
            problems.append(f'{name} ROS {mine:.4f} vs core {theirs:.4f} m')
    for name, received, planned in (('raw path', ros.raw_path, core.raw_path),
                                    ('shortened path', ros.optimized_path,
                                     core.optimized_path)):
        if received.shape != planned.shape:
            problems.append(f'{name} ROS {len(received)} vs core {len(planned)} points')
        elif not np.allclose(received, planned, rtol=0.0, atol=1e-9):
            gap = float(np.max(np.abs(received - planned)))
            problems.append(f'{name} differs by up to {gap:.3g} m')
    return problems


def agreement(report: SceneReport, method: DemoMethod) -> str:
    """
    Say whether ROS and the core agreed on one method of a scene, for the progress line.

    Parameters
    ----------
    report : SceneReport
        The scene, with its mismatches so far.
    method : str
        ``'classic'`` or ``'improved'``.

    Returns
    -------
    str
        ``', core agrees'`` or ``'; MISMATCH with the core: ...'``.

    """
    mine = [m for m in report.mismatches if m.startswith(method + ':')]
    return '; MISMATCH with the core: ' + '; '.join(mine) if mine else ', core agrees'


def _cell(value: float, digits: int = 2, suffix: str = '') -> str:
    return '-' if not math.isfinite(value) else f'{value:.{digits}f}{suffix}'


def format_table(reports: Sequence[SceneReport], source: Source) -> str:
    """
    Return the results table, one line per scene.

    Parameters
    ----------
    reports : sequence of SceneReport
        The scenes planned.
    source : str
        Where the numbers come from (``'ROS'`` or ``'core'``), stated under the table.

    Returns
    -------
    str
        A fixed-width text table.

    """
    header: Tuple[str, ...] = (
        'scene', 'classic APF', 'improved', 'escapes', 'raw [m]', 'shortened [m]',
        'short/raw', 'classic ms', 'improved ms', 'escape: paper', 'paper raw [m]')
    if source == 'ROS':
        header += ('ROS = core',)
    rows = []
    for report in reports:
        classic = report.outcomes['classic']
        improved = report.outcomes['improved']
        ratio = (100.0 * improved.optimized_length / improved.raw_length
                 if improved.success and improved.raw_length > 0 else float('nan'))
        nan = float('nan')
        row: Tuple[str, ...] = (
            report.scene.name, classic.status, improved.status, str(improved.escapes),
            _cell(improved.raw_length if improved.success else nan),
            _cell(improved.optimized_length if improved.success else nan),
            _cell(ratio, 1, ' %'), _cell(classic.planning_ms), _cell(improved.planning_ms))
        paper = report.outcomes.get('paper_escape')
        row += (('-', '-') if paper is None else
                (paper.status, _cell(paper.raw_length if paper.success else nan)))
        if source == 'ROS':
            row += ('yes' if not report.mismatches else 'MISMATCH',)
        rows.append(row)
    widths = [max(len(r[i]) for r in [header] + rows) for i in range(len(header))]
    lines = ['  '.join(h.ljust(w) for h, w in zip(header, widths)).rstrip(),
             '  '.join('-' * w for w in widths)]
    lines += ['  '.join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows]
    lines.append(f'numbers from {source}; planning ms includes shortening; lengths of the '
                 'improved method with the default escape and shortening; "escape: paper" is '
                 "the improved method with the paper's own escape (Section III.B); \"-\" where "
                 'a plan failed or was not run.')
    for report in reports:
        if report.map_line:
            lines.append(f'map scene {report.map_line}')
    for report in reports:
        for mismatch in report.mismatches:
            lines.append(f'MISMATCH {report.scene.name}: {mismatch}')
    return '\n'.join(lines)


def write_pictures(reports: Sequence[SceneReport], out_dir: Path, source: Source) -> Path:
    """
    Write one PNG per scene and ``summary.png`` into ``out_dir``.

    Parameters
    ----------
    reports : sequence of SceneReport
        The scenes planned; ``picture`` is filled in.
    out_dir : Path
        Output folder (created).
    source : str
        ``'ROS'`` or ``'core'``, for the footnotes.

    Returns
    -------
    Path
        The summary chart.

    """
    rows = []
    for report in reports:
        if source == 'ROS':
            note = ('Paths and escape markers drawn from the in-process core with the '
                    "node's parameters; " + ('they match the ROS outputs.'
                                             if not report.mismatches else
                                             'MISMATCH with ROS: '
                                             + '; '.join(report.mismatches)))
        else:
            note = 'Planned in-process with the core (--no-ros).'
        report.picture = plot_scene(
            report.scene, report.core['classic'], report.core['improved'],
            out_dir / f'{report.scene.name}.png',
            safety_margin=report.config.safety_margin, note=note, grid=report.grid,
            paper_escape=report.core.get('paper_escape'), paper_pass=report.paper_pass,
            shortening=report.config.shortening)
        say(f'picture {report.picture}')
        classic = report.outcomes['classic']
        improved = report.outcomes['improved']
        nan = float('nan')
        rows.append(SummaryRow(
            scene=report.scene.name, classic_status=classic.status,
            classic_time_ms=classic.planning_ms,
            classic_length=classic.raw_length if classic.success else nan,
            improved_status=improved.status, improved_time_ms=improved.planning_ms,
            raw_length=improved.raw_length if improved.success else nan,
            shortened_length=improved.optimized_length if improved.success else nan))
    summary = plot_summary(rows, out_dir / 'summary.png',
                           note=f'Numbers from {source}, one run per scene and method.')
    say(f'picture {summary}')
    return summary
