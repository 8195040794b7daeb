"""
Potential fields and forces of the improved APF (Hu et al. 2019, Sections II.A and III.A).

Every formula is written once, as a single-point kernel on Python floats and complex numbers
(a point ``(x, y)`` is the complex number ``x + 1j * y``). The planner's walk calls the kernels
directly, one step at a time; the array functions at the bottom of this module, for field
plots and analysis, evaluate the same kernels point by point. Units: positions in m, gains
as in :class:`~apf_dwa_planner.core.config.PlannerConfig`; a force is the negative gradient
of its potential (the paper's "force" per unit mass).

The repulsive field is not printed in the paper (Section II.A only says that it is summed
over the obstacles near the robot); we use the classic field of Khatib (1986) on the distance
``rho`` from the robot to an obstacle's *surface*, zero beyond ``rho_0``.
"""

from __future__ import annotations

import math
from typing import Iterable, List, Tuple

from apf_dwa_planner.core.geometry import FloatArray
import numpy as np
import numpy.typing as npt

MIN_RHO = 1e-12
"""Smallest surface distance in m used in the repulsion (the field is infinite on contact)."""


def attractive_potential_at(offset: complex, k_att: float, d_0: float) -> float:
    """
    Bounded attractive potential U_att of eq. (1) at one point.

    Quadratic ``k_att * |q - q_g|**2 / 2`` within ``d_0`` of the goal and conical beyond.
    The paper prints the conical branch as ``k_att * d_0 * (q - q_g)``, a vector; we use the
    continuous ``k_att * d_0 * |q - q_g| - k_att * d_0**2 / 2``, whose gradient is exactly
    eq. (2).

    Parameters
    ----------
    offset : complex
        ``q - q_g``, the robot relative to the goal, in m.
    k_att : float
        Attractive gain in 1/s^2.
    d_0 : float
        Distance in m where the field turns from quadratic to conical.

    Returns
    -------
    float
        U_att in m^2/s^2.

    """
    dist = abs(offset)
    if dist <= d_0:
        return 0.5 * k_att * dist * dist
    return k_att * d_0 * (dist - 0.5 * d_0)


def attractive_force_at(offset: complex, k_att: float, d_0: float) -> complex:
    """
    Bounded attractive force F_att of eq. (2) at one point.

    ``-k_att (q - q_g)`` within ``d_0`` of the goal, and the constant-magnitude
    ``-k_att d_0 (q - q_g) / |q - q_g|`` beyond, so that a far goal cannot overwhelm the
    repulsion (the reason for the modification, Section III.A).

    Parameters
    ----------
    offset : complex
        ``q - q_g`` in m.
    k_att : float
        Attractive gain in 1/s^2.
    d_0 : float
        Largest influence distance of the goal in m.

    Returns
    -------
    complex
        The force ``fx + 1j * fy`` in m/s^2; zero at the goal.

    """
    dist = abs(offset)
    if dist <= d_0:
        return -k_att * offset
    return (-k_att * d_0 / dist) * offset


def repulsive_magnitude(rho: float, k_rep: float, inv_rho_0: float) -> float:
    """
    Magnitude of the classic repulsive force of one obstacle at surface distance ``rho``.

    ``k_rep (1/rho - 1/rho_0) / rho**2`` when ``rho < rho_0`` and 0 beyond, the negative
    derivative of :func:`repulsive_potential_term`; ``rho`` is clamped at :data:`MIN_RHO`.

    Parameters
    ----------
    rho : float
        Distance in m from the robot to the obstacle's surface.
    k_rep : float
        Repulsive gain in m^3/s^2.
    inv_rho_0 : float
        ``1 / rho_0`` in 1/m (``rho_0``: the influence distance of one obstacle).

    Returns
    -------
    float
        The magnitude in m/s^2, along the outward normal of the obstacle.

    """
    if rho < MIN_RHO:
        rho = MIN_RHO
    excess = 1.0 / rho - inv_rho_0
    if excess <= 0.0:
        return 0.0
    return k_rep * excess / (rho * rho)


def repulsive_potential_term(rho: float, k_rep: float, inv_rho_0: float) -> float:
    """
    Classic repulsive potential of one obstacle: ``k_rep / 2 (1/rho - 1/rho_0)**2``.

    Parameters
    ----------
    rho : float
        Distance in m to the obstacle's surface; 0 or less means contact (``inf``).
    k_rep : float
        Repulsive gain in m^3/s^2.
    inv_rho_0 : float
        ``1 / rho_0`` in 1/m.

    Returns
    -------
    float
        The potential in m^2/s^2; 0 beyond ``rho_0``, ``inf`` on or inside the obstacle.

    """
    if rho <= 0.0:
        return math.inf
    excess = 1.0 / rho - inv_rho_0
    if excess <= 0.0:
        return 0.0
    return 0.5 * k_rep * excess * excess


def disc_repulsion_at(q: complex, discs: Iterable[Tuple[complex, float]], k_rep: float,
                      inv_rho_0: float) -> complex:
    """
    Classic repulsive force summed over circular obstacles (Section II.A, F_rep = sum F_rep_i).

    Parameters
    ----------
    q : complex
        Robot position in m.
    discs : iterable of (complex, float)
        Obstacle centres (as complex numbers, in m) and radii in m.
    k_rep, inv_rho_0 : float
        As for :func:`repulsive_potential_term` (m^3/s^2 and 1/m).

    Returns
    -------
    complex
        The force in m/s^2, pointing away from the obstacles.

    """
    force = 0j
    for centre, radius in discs:
        away = q - centre
        dist = abs(away)
        if dist <= 0.0:
            continue                  # at a centre the direction is undefined
        magnitude = repulsive_magnitude(dist - radius, k_rep, inv_rho_0)
        if magnitude:
            force += (magnitude / dist) * away
    return force


def disc_probe_at(p: complex, discs: Iterable[Tuple[complex, float]], k_rep: float,
                  inv_rho_0: float, horizon: float) -> Tuple[float, complex]:
    """
    Clearance of ``p`` and the repulsive force there, in one pass over the obstacles.

    The force is :func:`disc_repulsion_at`; the walk evaluates both at every new point, and
    reuses the force for the next step once the point is accepted.

    Parameters
    ----------
    p : complex
        Point in m.
    discs : iterable of (complex, float)
        Obstacle centres (complex, m) and radii (m).
    k_rep : float
        Repulsive gain in m^3/s^2.
    inv_rho_0 : float
        ``1 / rho_0`` in 1/m.
    horizon : float
        Clearance in m reported when no obstacle is closer.

    Returns
    -------
    clearance : float
        Distance in m from ``p`` to the nearest surface, at most ``horizon``.
    force : complex
        The repulsive force in m/s^2.

    """
    clearance = horizon
    force = 0j
    rho_0 = 1.0 / inv_rho_0
    for centre, radius in discs:
        away = p - centre
        dist = abs(away)
        rho = dist - radius
        if rho < clearance:
            clearance = rho
        if rho < rho_0 and dist > 0.0:
            force += (repulsive_magnitude(rho, k_rep, inv_rho_0) / dist) * away
    return clearance, force


def disc_repulsive_potential_at(q: complex, discs: Iterable[Tuple[complex, float]],
                                k_rep: float, inv_rho_0: float) -> float:
    """
    Classic repulsive potential summed over circular obstacles.

    Parameters
    ----------
    q : complex
        Robot position in m.
    discs : iterable of (complex, float)
        Obstacle centres (complex, m) and radii (m).
    k_rep : float
        Repulsive gain in m^3/s^2.
    inv_rho_0 : float
        ``1 / rho_0`` in 1/m.

    Returns
    -------
    float
        The potential in m^2/s^2; ``inf`` on or inside an obstacle.

    """
    return sum(repulsive_potential_term(abs(q - centre) - radius, k_rep, inv_rho_0)
               for centre, radius in discs)


# --- Array functions: the kernels above, point by point ------------------------------------
#
# The same arguments throughout: ``q`` robot positions in m, array_like of shape (K, 2) or
# (2,); ``goal`` the goal q_g in m, shape (2,); ``obstacles`` circles (x, y, r) in m, shape
# (N, 3); gains ``k_att`` (1/s^2) and ``k_rep`` (m^3/s^2); influence distances ``d_0`` of the
# goal and ``rho_0`` of one obstacle (from its surface) in m. Potentials come back with shape
# (K,) in m^2/s^2 (``inf`` on or inside an obstacle), forces with shape (K, 2) in m/s^2.

def _points(q: npt.ArrayLike) -> npt.NDArray[np.complex128]:
    rows = np.asarray(q, dtype=np.float64).reshape(-1, 2)
    return rows[:, 0] + 1j * rows[:, 1]


def _discs(obstacles: npt.ArrayLike) -> list:
    rows = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
    return [(complex(x, y), r) for x, y, r in rows.tolist()]


def _goal(goal: npt.ArrayLike) -> complex:
    return complex(*np.asarray(goal, dtype=np.float64).reshape(2))


def _as_rows(values: List[complex]) -> FloatArray:
    array = np.array(values, dtype=np.complex128).reshape(-1)
    return np.stack([array.real, array.imag], axis=1)


def attractive_potential(q: npt.ArrayLike, goal: npt.ArrayLike, k_att: float, d_0: float
                         ) -> FloatArray:
    """Return :func:`attractive_potential_at` of eq. (1) at every point, shape (K,)."""
    g = _goal(goal)
    return np.array([attractive_potential_at(p - g, k_att, d_0) for p in _points(q)],
                    dtype=np.float64)


def attractive_force(q: npt.ArrayLike, goal: npt.ArrayLike, k_att: float, d_0: float
                     ) -> FloatArray:
    """Return :func:`attractive_force_at` of eq. (2) at every point, shape (K, 2)."""
    g = _goal(goal)
    return _as_rows([attractive_force_at(p - g, k_att, d_0) for p in _points(q)])


def repulsive_potential(q: npt.ArrayLike, obstacles: npt.ArrayLike, k_rep: float,
                        rho_0: float) -> FloatArray:
    """Return :func:`disc_repulsive_potential_at` (Khatib's field) at every point, shape (K,)."""
    discs = _discs(obstacles)
    return np.array([disc_repulsive_potential_at(p, discs, k_rep, 1.0 / rho_0)
                     for p in _points(q)], dtype=np.float64)


def repulsive_force(q: npt.ArrayLike, obstacles: npt.ArrayLike, k_rep: float, rho_0: float
                    ) -> FloatArray:
    """Return :func:`disc_repulsion_at` at every point (outside the obstacles), shape (K, 2)."""
    discs = _discs(obstacles)
    return _as_rows([disc_repulsion_at(p, discs, k_rep, 1.0 / rho_0) for p in _points(q)])


def resultant_force(q: npt.ArrayLike, goal: npt.ArrayLike, obstacles: npt.ArrayLike,
                    k_att: float, k_rep: float, d_0: float, rho_0: float) -> FloatArray:
    """Return the resultant F = F_att + F_rep (Section II.A, Fig. 1) at every point, (K, 2)."""
    return (attractive_force(q, goal, k_att, d_0)
            + repulsive_force(q, obstacles, k_rep, rho_0))
