"""
The obstacles as the planner asks about them: the :class:`Field` protocol.

Two fields answer the same questions: :class:`~apf_dwa_planner.core.obstacles.DiscField`
for circles and :class:`~apf_dwa_planner.core.gridfield.GridField` for an occupancy map (and
circles besides). The walk, every escape, the grid fallback and the shortening take a
:class:`Field` and nothing else; :func:`as_field` makes one of an array of circles.

Points of the single-point questions are complex numbers ``x + 1j * y`` in m; array
questions take complex arrays of shape (K,) or float arrays of shape (K, 2), as named.
Single-point answers are exact for the obstacles within the field's ``reach`` of points
within ``skin`` of the last :meth:`Field.update`; array answers consider every obstacle.
"""

from __future__ import annotations

from typing import (cast, List, Optional, Protocol, runtime_checkable, Set, Tuple,
                    TYPE_CHECKING, Union)

from apf_dwa_planner.core.geometry import as_obstacles
from apf_dwa_planner.core.geometry import BoolArray
from apf_dwa_planner.core.geometry import ComplexArray
from apf_dwa_planner.core.geometry import FloatArray
import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:  # grid.py does not import this module; only the type is named
    from apf_dwa_planner.core.memo import Memo

Arc = Tuple[float, float]
"""An open arc of blocked directions: (centre angle, half-width), in rad."""

Box = Tuple[float, float, float, float]
"""An axis-aligned box ``(xmin, ymin, xmax, ymax)`` in m."""


class Shortcuts(Protocol):
    """
    The shortening's questions: fans of shortcuts, the obstacles near a path, the final check.

    Attributes
    ----------
    margin : float
        The rectangle half-width in m.
    listed : list of (complex, float)
        The obstacles (centres and radii in m) that :meth:`keep_near` listed.
    chains : bool
        Whether the obstacles come as chains of many small discs (a map's cells), which the
        taut pull wraps by their contacts (:func:`~apf_dwa_planner.core.taut.taut_path`).

    """

    margin: float
    listed: List[Tuple[complex, float]]
    chains: bool

    def fan(self, anchor: complex, targets: ComplexArray) -> BoolArray:
        """Which shortcuts ``anchor -> targets[k]`` pass the rectangle test (eqs. 7-14)."""

    def keep_near(self, points: List[complex], slack: float) -> None:
        """List the obstacles within ``slack`` of the bounding box of ``points``."""

    def verify(self, path: FloatArray) -> bool:
        """Whether every segment of ``path``, shape (N, 2), passes the contract's test."""


@runtime_checkable
class Field(Protocol):
    """
    What the planner asks of its obstacles (circles, or a map with circles).

    Attributes
    ----------
    skin : float
        How far in m a single-point query may lie from :attr:`anchor`.
    anchor : complex
        Centre of the neighbour list of the single-point questions.
    reach : float
        Surface distance in m beyond which an obstacle does not matter to a single-point
        question; clearances are reported as at most this (the field's horizon).

    """

    skin: float
    anchor: complex
    reach: float

    def update(self, q: complex, radius: float = 0.0) -> None:
        """Make the single-point answers exact for queries within ``radius`` of ``q``."""

    def clearance(self, p: complex) -> float:
        """Distance in m from ``p`` to the nearest obstacle (at most ``reach``)."""

    def nearest(self, p: complex) -> Tuple[float, complex]:
        """Clearance of ``p`` and the unit direction towards the nearest obstacle (0: none)."""

    def repulsion(self, q: complex, k_rep: float, inv_rho_0: float) -> complex:
        """Repulsive force at ``q`` in m/s^2."""

    def probe(self, p: complex, k_rep: float, inv_rho_0: float) -> Tuple[float, complex]:
        """Clearance of ``p`` (m) and the repulsive force there (m/s^2), in one pass."""

    def repulsive_potential(self, q: complex, k_rep: float, inv_rho_0: float) -> float:
        """Repulsive potential at ``q``."""

    def step_clear(self, a: complex, b: complex, margin: float,
                   clearance_b: Optional[float] = None) -> bool:
        """Whether the short step ``a -> b`` keeps ``margin`` (``b`` near the anchor)."""

    def blocked_arcs(self, q: complex, length: float, margin: float) -> List[Arc]:
        """Directions in which a step of ``length`` from ``q`` would break ``margin``."""

    def blocked_arcs_pair(self, q: complex, length: float, margin: float,
                          long_length: float, long_margin: float
                          ) -> Tuple[List[Arc], List[Arc]]:
        """:meth:`blocked_arcs` for a step and a longer look-ahead, in one pass."""

    def clearances(self, points: ComplexArray) -> FloatArray:
        """Clearances in m of many points near the anchor, shape (K,) (the score's dist)."""

    def global_clearance(self, points: FloatArray, exact_below: Optional[float] = None
                         ) -> FloatArray:
        """
        Clearance in m of points, shape (K, 2), against every obstacle.

        Exact (a map's: exact below the field's reach); with ``exact_below``, values at or
        above it may be lower bounds at least as large, so that a comparison with a bound
        up to ``exact_below`` is answered as by the exact values.
        """

    def segments_clear(self, start: FloatArray, end: FloatArray, margin: float) -> BoolArray:
        """Rectangle test (eqs. 7-14) of every segment, shape (S, 2), against everything."""

    def grid_clearance(self, xs: FloatArray, ys: FloatArray, cap: float
                       ) -> Tuple[FloatArray, FloatArray]:
        """Lower and upper bounds of the clearance at grid points, shape (len(ys), len(xs))."""

    def extent(self) -> Optional[Box]:
        """Bounding box of the obstacles in m, ``None`` when there are none."""

    def shortcut_tester(self, margin: float) -> Shortcuts:
        """Return the shortening's questions for these obstacles and ``margin``."""

    def memo(self) -> Optional['Memo']:
        """
        Return the store of what plans derive from these obstacles, or ``None``.

        A prepared map's store (:attr:`~apf_dwa_planner.core.grid.PreparedMap.memo`) when
        the obstacles are that map alone; ``None`` when they are made for one plan.
        """


_FIELD_TYPES: Set[type] = set()
"""Types whose instances were found to be fields."""


def as_field(obstacles: Union[Field, npt.ArrayLike]) -> Field:
    """
    Return ``obstacles`` when it is a field, else a disc field of the circles it holds.

    Parameters
    ----------
    obstacles : Field or array_like, shape (N, 3)
        A field, or circles (x, y, r) in m (validated by
        :func:`~apf_dwa_planner.core.geometry.as_obstacles`).

    Returns
    -------
    Field

    """
    # The protocol's isinstance test is slow: its answer is kept for the type.
    kind = type(obstacles)
    if kind in _FIELD_TYPES:
        return cast(Field, obstacles)
    if not isinstance(obstacles, (np.ndarray, list, tuple)) and isinstance(obstacles, Field):
        _FIELD_TYPES.add(kind)
        return obstacles
    from apf_dwa_planner.core.obstacles import DiscField     # it imports this module
    return DiscField.of(as_obstacles(obstacles))
