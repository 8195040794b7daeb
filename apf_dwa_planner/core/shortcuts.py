"""
Circles as the shortening queries them: shortcut fans and single segments.

:class:`DiscShortcuts` is the tester that
:meth:`~apf_dwa_planner.core.obstacles.DiscField.shortcut_tester` returns, and the base of the
map's (:class:`~apf_dwa_planner.core.mapshortcuts.GridShortcuts`).
"""

from __future__ import annotations

import math
from typing import List, Optional, Tuple

from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.geometry import fan_clear
from apf_dwa_planner.core.geometry import FloatArray
from apf_dwa_planner.core.geometry import segments_clear
from apf_dwa_planner.core.geometry import TIE
import numpy as np

_FAN_CHUNK = 128
_SMALL_FAN = 4096
SQRT2 = math.sqrt(2.0)


class DiscShortcuts:
    """The circles as the shortening queries them: shortcut fans and single segments."""

    chains = False

    def __init__(self, obstacles: FloatArray, margin: float) -> None:
        obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
        self.obstacles = obstacles
        self.centres = obstacles[:, 0] + 1j * obstacles[:, 1]
        self.radii = obstacles[:, 2]
        self.margin = margin
        self.listed: List[Tuple[complex, float]] = []

    def fan(self, anchor: complex, targets: ComplexArray) -> BoolArray:
        """
        Which shortcuts ``anchor -> targets[k]`` pass the rectangle test.

        A large fan is taken in chunks of consecutive points (neighbours along a path lie
        close together), and each chunk is tested against the obstacles that can touch the
        bounding box of its segments and the cone from the anchor round them
        (:meth:`_by_the_cone`) only; a small one is tested at once.
        """
        out = np.ones(len(targets), dtype=bool)
        if len(self.radii) == 0 or len(targets) == 0:
            return out
        if len(targets) * len(self.radii) <= _SMALL_FAN:
            return fan_clear(anchor, targets, self.centres, self.radii, self.margin)
        reach = self.radii + self.margin
        for start in range(0, len(targets), _FAN_CHUNK):
            chunk = targets[start:start + _FAN_CHUNK]
            low_x = min(anchor.real, float(chunk.real.min()))
            high_x = max(anchor.real, float(chunk.real.max()))
            low_y = min(anchor.imag, float(chunk.imag.min()))
            high_y = max(anchor.imag, float(chunk.imag.max()))
            near = ((self.centres.real + reach >= low_x) & (self.centres.real - reach <= high_x)
                    & (self.centres.imag + reach >= low_y)
                    & (self.centres.imag - reach <= high_y))
            if near.any():
                near[near] = self._by_the_cone(anchor, chunk, near)
            if near.any():
                out[start:start + _FAN_CHUNK] = fan_clear(anchor, chunk, self.centres[near],
                                                          self.radii[near], self.margin)
        return out

    def fan_rows(self, anchors: ComplexArray, targets: ComplexArray) -> Optional[BoolArray]:
        """
        Which shortcuts ``anchors[i] -> targets[k]`` pass, shape (A, K), in one test.

        Row ``i`` is :meth:`fan` of ``anchors[i]`` where every such fan is small (tested at
        once, not in chunks): the segments of all rows go through one :func:`fan_clear`, and
        each segment's answer is computed as in its own fan. ``None`` for larger fans.
        """
        if len(self.radii) == 0 or len(targets) * len(self.radii) > _SMALL_FAN:
            return None
        count = len(targets)
        if count == 0 or len(anchors) == 0:
            return np.ones((len(anchors), count), dtype=bool)
        clear = fan_clear(np.repeat(anchors, count), np.tile(targets, len(anchors)),
                          self.centres, self.radii, self.margin)
        return clear.reshape(len(anchors), count)

    def _by_the_cone(self, anchor: complex, chunk: ComplexArray, near: BoolArray) -> BoolArray:
        """
        Which of the ``near`` obstacles can touch a rectangle of ``anchor -> chunk[k]``.

        The chunk lies within ``spread`` of its mean ``c``, so every shortcut from the anchor
        to it lies within ``spread`` of the segment ``anchor -> c`` (the two segments part
        linearly from the anchor), and its rectangle within ``spread + sqrt(2) * margin``.
        An obstacle farther than that plus its radius from the segment cannot enter any of
        them: for a far chunk the cone is much thinner than the box round it.
        """
        centre = complex(chunk.mean())
        spread = float(np.abs(chunk - centre).max())
        centres = self.centres[near]
        axis = centre - anchor
        length2 = abs(axis) ** 2
        if length2 == 0.0:
            return np.ones(len(centres), dtype=bool)
        t = np.clip(((centres - anchor) * np.conj(axis)).real / length2, 0.0, 1.0)
        gap = np.abs(centres - (anchor + t * axis))
        return gap < spread + SQRT2 * self.margin + self.radii[near] + TIE

    def keep_near(self, points: List[complex], slack: float) -> None:
        """List the obstacles within ``slack`` of the bounding box of ``points`` (a new list)."""
        if len(self.radii) == 0:                       # a map without circles
            self.listed = []
            return
        xs = [p.real for p in points]
        ys = [p.imag for p in points]
        low = complex(min(xs), min(ys))
        high = complex(max(xs), max(ys))
        near = ((self.centres.real + self.radii + slack >= low.real)
                & (self.centres.real - self.radii - slack <= high.real)
                & (self.centres.imag + self.radii + slack >= low.imag)
                & (self.centres.imag - self.radii - slack <= high.imag))
        self.listed = list(zip(self.centres[near].tolist(), self.radii[near].tolist()))

    def verify(self, path: FloatArray) -> bool:
        """Whether every segment of ``path`` passes the array test of the path's contract."""
        return bool(segments_clear(path[:-1], path[1:], self.obstacles, self.margin).all())
