"""
Potential fields and forces of the improved APF (Hu et al. 2019, Section III.A).

All functions take robot positions ``q`` of shape (K, 2) (or (2,)) and return one row per
position; they are vectorised over positions and obstacles. Units: positions in m, gains as
in :class:`~apf_dwa_planner.core.config.PlannerConfig`; forces are the negative gradients of
the potentials (the paper's "force" per unit mass).

These are the reference formulas, for field plots and analysis. The planner's walk
(:mod:`apf_dwa_planner.core.planner`) evaluates the same formulas for a single point over its
neighbour list with fewer numpy calls per step; the tests check that every APF step follows
:func:`resultant_force` and that the escape-end potential equals the sum of
:func:`attractive_potential` and :func:`repulsive_potential`.
"""

from __future__ import annotations

from apf_dwa_planner.core.geometry import FloatArray
import numpy as np


def _rows(q: FloatArray) -> FloatArray:
    return np.asarray(q, dtype=np.float64).reshape(-1, 2)


def attractive_potential(q: FloatArray, goal: FloatArray, k_att: float, d_0: float
                         ) -> FloatArray:
    """
    Bounded attractive potential U_att of eq. (1).

    Quadratic ``k_att * ||q - q_g||**2 / 2`` within ``d_0`` of the goal and conical
    beyond. The paper prints the conical branch as ``k_att * d_0 * (q - q_g)``; we use the
    continuous form ``k_att * d_0 * ||q - q_g|| - k_att * d_0**2 / 2``, whose gradient is
    exactly eq. (2).

    Parameters
    ----------
    q : ndarray, shape (K, 2) or (2,)
        Robot positions in m.
    goal : ndarray, shape (2,)
        Goal q_g in m.
    k_att : float
        Attractive gain.
    d_0 : float
        Distance in m where the field turns from quadratic to conical.

    Returns
    -------
    ndarray, shape (K,)
        Potential values.

    """
    dist = np.hypot(*(_rows(q) - goal).T)
    return np.where(dist <= d_0, 0.5 * k_att * dist ** 2,
                    k_att * d_0 * dist - 0.5 * k_att * d_0 ** 2)


def attractive_force(q: FloatArray, goal: FloatArray, k_att: float, d_0: float
                     ) -> FloatArray:
    """
    Bounded attractive force F_att of eq. (2).

    ``-k_att (q - q_g)`` within ``d_0`` of the goal, and the constant-magnitude
    ``-k_att d_0 (q - q_g) / ||q - q_g||`` beyond, so a far goal cannot overwhelm the
    repulsion (the reason for the modification, Section III.A).

    Parameters
    ----------
    q : ndarray, shape (K, 2) or (2,)
        Robot positions in m.
    goal : ndarray, shape (2,)
        Goal q_g in m.
    k_att : float
        Attractive gain.
    d_0 : float
        Largest influence distance of the goal in m.

    Returns
    -------
    ndarray, shape (K, 2)
        Force vectors; zero at the goal.

    """
    diff = _rows(q) - goal
    dist = np.hypot(diff[:, 0], diff[:, 1])
    scale = np.where(dist <= d_0, k_att, k_att * d_0 / np.maximum(dist, 1e-300))
    return -scale[:, None] * diff


def repulsive_potential(q: FloatArray, obstacles: FloatArray, k_rep: float, rho_0: float
                        ) -> FloatArray:
    """
    Classic repulsive potential summed over obstacles (the paper leaves it unstated).

    For each obstacle at surface distance ``rho = ||q - c|| - r`` the field of Khatib
    (1986) is ``k_rep / 2 * (1 / rho - 1 / rho_0)**2`` inside ``rho_0`` and zero beyond;
    the total is the sum over obstacles (Section II.A, F_rep = sum F_rep_i).

    Parameters
    ----------
    q : ndarray, shape (K, 2) or (2,)
        Robot positions in m.
    obstacles : ndarray, shape (N, 3)
        Circles (x, y, r) in m.
    k_rep : float
        Repulsive gain.
    rho_0 : float
        Influence distance of one obstacle in m, from its surface.

    Returns
    -------
    ndarray, shape (K,)
        Potential values; ``inf`` on or inside an obstacle.

    """
    q = _rows(q)
    if len(obstacles) == 0:
        return np.zeros(len(q))
    rho = np.hypot(q[:, 0, None] - obstacles[:, 0], q[:, 1, None] - obstacles[:, 1])
    rho = rho - obstacles[:, 2]
    with np.errstate(divide='ignore'):
        inv = np.where(rho > 0.0, 1.0 / np.where(rho > 0.0, rho, 1.0), np.inf)
    term = np.where(rho < rho_0, np.maximum(inv - 1.0 / rho_0, 0.0), 0.0)
    return np.sum(0.5 * k_rep * term ** 2, axis=1)


def repulsive_force(q: FloatArray, obstacles: FloatArray, k_rep: float, rho_0: float
                    ) -> FloatArray:
    """
    Classic repulsive force, the negative gradient of :func:`repulsive_potential`.

    Per obstacle ``k_rep (1/rho - 1/rho_0) / rho**2`` along the unit vector from the
    obstacle centre to ``q`` when ``rho < rho_0``; summed over obstacles.

    Parameters
    ----------
    q : ndarray, shape (K, 2) or (2,)
        Robot positions in m, outside every obstacle.
    obstacles : ndarray, shape (N, 3)
        Circles (x, y, r) in m.
    k_rep : float
        Repulsive gain.
    rho_0 : float
        Influence distance of one obstacle in m, from its surface.

    Returns
    -------
    ndarray, shape (K, 2)
        Force vectors.

    """
    q = _rows(q)
    if len(obstacles) == 0:
        return np.zeros_like(q)
    dx = q[:, 0, None] - obstacles[:, 0]
    dy = q[:, 1, None] - obstacles[:, 1]
    centre_dist = np.maximum(np.hypot(dx, dy), 1e-12)
    rho = np.maximum(centre_dist - obstacles[:, 2], 1e-12)
    magnitude = np.where(rho < rho_0, k_rep * (1.0 / rho - 1.0 / rho_0) / rho ** 2, 0.0)
    weight = magnitude / centre_dist
    return np.stack([np.sum(weight * dx, axis=1), np.sum(weight * dy, axis=1)], axis=1)


def resultant_force(q: FloatArray, goal: FloatArray, obstacles: FloatArray, k_att: float,
                    k_rep: float, d_0: float, rho_0: float) -> FloatArray:
    """
    Resultant force F = F_att + F_rep (Section II.A, Fig. 1).

    Parameters
    ----------
    q : ndarray, shape (K, 2) or (2,)
        Robot positions in m.
    goal : ndarray, shape (2,)
        Goal in m.
    obstacles : ndarray, shape (N, 3)
        Circles (x, y, r) in m.
    k_att, k_rep : float
        Attractive and repulsive gains.
    d_0, rho_0 : float
        Influence distances of the goal and of one obstacle in m.

    Returns
    -------
    ndarray, shape (K, 2)
        Force vectors.

    """
    return (attractive_force(q, goal, k_att, d_0)
            + repulsive_force(q, obstacles, k_rep, rho_0))
