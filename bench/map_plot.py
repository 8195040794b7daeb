"""
The picture of the maps benchmark (issue 10): a few maps with their paths, the length ratios.

:func:`plot` draws the maps of :data:`PICTURE_MAPS` (those of the run that exist) with the
raw, shortened and reference paths of a few pairs each, and the CDF of the length ratios, to
``maps_paths.png``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Sequence

from common import fmt
from common import pyplot
from common import save
from map_set import BenchMap
import numpy as np

PICTURE_MAPS = ('office_5_50x40_0.03', 'warehouse_7_30x51_0.03', 'maze_15x12_0.04',
                'warehouse_8_50x40_0.04', 'office_closed_11_30x20_0.05')
"""Maps drawn in the picture (those of the set that exist; the quick set has others)."""


def plot(bench_maps: Sequence[BenchMap], rows: Sequence[Dict[str, Any]],
         res: Dict[str, Any], folder: Path) -> List[str]:
    """Draw a few maps with their paths and the CDF of the length ratios (one picture)."""
    plt = pyplot()
    chosen = [m for m in bench_maps if m.spec.name in PICTURE_MAPS] or list(bench_maps[:5])
    fig, axes = plt.subplots(2, 3, figsize=(17, 11))
    by_map: Dict[str, List[Dict[str, Any]]] = {}
    for r in rows:
        by_map.setdefault(r['map'], []).append(r)
    for ax, bench_map in zip(axes.flat, chosen[:5]):
        width, height = bench_map.size_m
        ax.imshow(bench_map.occupancy.occupied, origin='lower', cmap='Greys',
                  extent=(0.0, width, 0.0, height), interpolation='nearest', vmin=0, vmax=1.4)
        mine = by_map.get(bench_map.spec.name, [])
        shown = ([r for r in mine if r['kind'] == 'far'][:2]
                 + [r for r in mine if r['kind'] == 'closed'][:2]
                 + [r for r in mine if r['kind'] == 'random'])[:5]
        for k, r in enumerate(shown):
            colour = f'C{k}'
            if len(r['path_reference']):
                ax.plot(*np.asarray(r['path_reference']).T, color='0.3', lw=1.0, ls='--')
            if r['status'] == 'SUCCESS':
                ax.plot(*np.asarray(r['raw_path']).T, color=colour, lw=0.7, alpha=0.6)
                ax.plot(*np.asarray(r['path_optimized']).T, color=colour, lw=1.8)
            ax.plot(*r['start'], 'o', color=colour, ms=5)
            ax.plot(*r['goal'], '*' if r['reachable'] else 'X', color=colour, ms=9)
        ax.set_title(f'{bench_map.spec.name} ({bench_map.occupancy.shape[1]} x '
                     f'{bench_map.occupancy.shape[0]} cells)', fontsize=9)
        ax.set_aspect('equal')
    ax = axes.flat[5]
    for key, label in (('short', 'shortened / reference'), ('raw', 'raw / reference')):
        ratios = res[f'{key}_ratios']
        if ratios:
            ax.step(ratios, np.arange(1, len(ratios) + 1) / len(ratios), where='post',
                    label=f'{label} (median {fmt(res[f"{key}_median"])})')
    ax.axvline(1.10, color='k', ls=':', lw=1.0, label='target median 1.10')
    ax.set_xlabel('length / grid reference')
    ax.set_ylabel('share of solved reachable pairs')
    ax.set_title('CDF of the length ratios', fontsize=9)
    ax.grid(True, color='#dddddd')
    ax.legend(fontsize=8, loc='lower right')
    fig.suptitle('issue 10: plans on maps (thin: raw, thick: shortened, dashed: grid '
                 'reference; X: unreachable goal)', fontsize=11)
    written: List[str] = []
    save(fig, folder, 'maps_paths.png', written)
    return written
