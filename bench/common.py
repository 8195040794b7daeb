"""
Shared helpers of the benchmarks: statistics, progress lines, plots and the output folder.

The benchmark modules are plain scripts in ``bench/`` (run ``python bench/<name>.py``, or all
of them with ``python bench/run_all.py``); they import each other by module name, so
``bench/`` must be on ``sys.path`` (it is when a script in it is run), and ``apf_dwa_planner``
must be importable (installed, or ``PYTHONPATH=.`` from the repository root).
"""

from __future__ import annotations

import math
from pathlib import Path
import time
from typing import Any, Dict, Iterable, List, Optional, Sequence

import numpy as np

REPO_ROOT = Path(__file__).resolve().parents[1]
"""Repository root (the folder holding ``bench/``)."""

BENCH_DIR = Path(__file__).resolve().parent
"""The ``bench/`` folder."""

DEFAULT_OUT = REPO_ROOT / 'out' / 'bench'
"""Where the plots and the summary go unless ``--out`` says otherwise."""


def stats(values: Iterable[float]) -> Dict[str, float]:
    """
    Return count, median, p95, mean, min and max of the finite ``values``.

    Parameters
    ----------
    values : iterable of float
        Samples (NaN and inf are ignored).

    Returns
    -------
    dict
        ``n``, ``median``, ``p95``, ``p5``, ``mean``, ``min``, ``max``; NaN when empty.

    """
    arr = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    if arr.size == 0:
        nan = float('nan')
        return {'n': 0, 'median': nan, 'p95': nan, 'p5': nan, 'mean': nan, 'min': nan,
                'max': nan}
    return {'n': int(arr.size), 'median': float(np.median(arr)),
            'p95': float(np.percentile(arr, 95)), 'p5': float(np.percentile(arr, 5)),
            'mean': float(arr.mean()), 'min': float(arr.min()), 'max': float(arr.max())}


def fmt(value: float, digits: int = 3) -> str:
    """Format a number for a table cell (``-`` for NaN)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return '-'
    return f'{value:.{digits}f}'


def pct(value: float, digits: int = 2) -> str:
    """Format a ratio as a percentage (``-`` for NaN)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return '-'
    return f'{100.0 * value:.{digits}f} %'


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """
    Render a plain-text table with aligned columns (also valid GitHub markdown).

    Parameters
    ----------
    headers : sequence of str
        Column titles.
    rows : sequence of sequence
        Cells, converted with :func:`str`.

    Returns
    -------
    str
        The table, one line per row, without a trailing newline.

    """
    cells = [[str(h) for h in headers]] + [[str(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    lines = ['| ' + ' | '.join(c.ljust(w) for c, w in zip(r, widths)) + ' |' for r in cells]
    lines.insert(1, '|' + '|'.join('-' * (w + 2) for w in widths) + '|')
    return '\n'.join(lines)


class Progress:
    """
    Print ``label: i/n`` lines about every ``every`` seconds, and a last line at the end.

    Parameters
    ----------
    label : str
        Prefix of every line.
    total : int
        Number of items.
    every : float
        Seconds between two lines.

    """

    def __init__(self, label: str, total: int, every: float = 2.0) -> None:
        self.label = label
        self.total = total
        self.every = every
        self.t0 = time.monotonic()
        self.last = self.t0
        self.done = 0

    def step(self, count: int = 1) -> None:
        """Count ``count`` finished items, printing a line when due."""
        self.done += count
        now = time.monotonic()
        if now - self.last >= self.every or self.done >= self.total:
            self.last = now
            print(f'  {self.label}: {self.done}/{self.total} ({now - self.t0:.1f} s)',
                  flush=True)


def out_dir(path: Optional[Path]) -> Path:
    """Create and return the output folder (``out/bench`` by default)."""
    folder = Path(path) if path is not None else DEFAULT_OUT
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def pyplot() -> Any:
    """Return ``matplotlib.pyplot`` with the non-interactive Agg backend."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def save(fig: Any, folder: Path, name: str, written: List[str]) -> None:
    """Save ``fig`` as ``folder/name``, close it and remember the path in ``written``."""
    path = folder / name
    fig.savefig(path, dpi=110, bbox_inches='tight')
    pyplot().close(fig)
    written.append(str(path))
    print(f'  wrote {path}', flush=True)


def add_common_arguments(parser: Any) -> None:
    """Add ``--quick``, ``--out`` and ``--seed`` to an :class:`argparse.ArgumentParser`."""
    parser.add_argument('--quick', action='store_true',
                        help='a small scene set for a fast check (figures are not for quoting)')
    parser.add_argument('--out', type=Path, default=None,
                        help=f'folder for plots and the summary (default {DEFAULT_OUT})')
    parser.add_argument('--seed', type=int, default=0, help='base seed of the scene set')
    parser.add_argument('--scenes', type=int, default=None,
                        help='solvable random scenes per random group (default 200, 20 with '
                        '--quick)')


def random_count(args: Any) -> int:
    """Random scenes per group asked for by ``--scenes`` / ``--quick`` (200 by default)."""
    if args.scenes is not None:
        return max(1, int(args.scenes))
    return 20 if args.quick else 200
