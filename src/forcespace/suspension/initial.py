"""Initial configurations: N bidisperse disks at area fraction phi without large overlaps.

Radii 1 and 1.4 with equal total disk area per species (METHODS.md 00, decision 2):
N_s + N_l = N and N_s ~ 1.96 N_l, i.e. N_l = round(N/2.96). The square cell has
side L = sqrt(sum(pi a_i^2)/phi). Positions are drawn uniformly from the seed's
generator, then overlaps are removed by gradient descent on the soft energy
sum max(0, (a_i + a_j)(1 + margin) - r)^2 (a few hundred sweeps at N = 2000).

>>> radii, side = bidisperse_radii(500, 0.78)
>>> int((radii == 1.0).sum()), int((radii == 1.4).sum()), round(side, 4)
(331, 169, 51.6458)
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from forcespace.errors import ConvergenceError, ParameterError
from forcespace.geometry.box import PeriodicCell
from forcespace.geometry.neighbors import neighbor_pairs

SMALL_RADIUS = 1.0
LARGE_RADIUS = 1.4


def bidisperse_radii(n_particles: int, phi: float) -> tuple[np.ndarray, float]:
    """Radii (small first) and the side of the square cell at area fraction phi."""
    if n_particles < 2:
        raise ParameterError(f"n_particles={n_particles} must be at least 2")
    ratio = LARGE_RADIUS**2  # equal total area: N_s = ratio N_l
    n_large = max(1, round(n_particles / (1.0 + ratio)))
    n_small = n_particles - n_large
    radii = np.concatenate((np.full(n_small, SMALL_RADIUS), np.full(n_large, LARGE_RADIUS)))
    side = math.sqrt(float(np.sum(np.pi * radii**2)) / phi)
    return radii, side


@njit(cache=True)
def _overlap_gradient(x, radii, pi, pj, shift, cell, margin):  # pragma: no cover - compiled
    grad = np.zeros_like(x)
    worst = 0.0
    for k in range(pi.shape[0]):
        i = pi[k]
        j = pj[k]
        rx = x[j, 0] + shift[k, 0] * cell[0, 0] + shift[k, 1] * cell[0, 1] - x[i, 0]
        ry = x[j, 1] + shift[k, 0] * cell[1, 0] + shift[k, 1] * cell[1, 1] - x[i, 1]
        r = math.sqrt(rx * rx + ry * ry)
        contact = (radii[i] + radii[j]) * (1.0 + margin)
        ov = contact - r
        if ov > 0.0:
            if ov > worst:
                worst = ov
            if r < 1e-12:
                rx, ry, r = 1e-6, 0.0, 1e-6
            gx = ov * rx / r
            gy = ov * ry / r
            grad[i, 0] += gx
            grad[i, 1] += gy
            grad[j, 0] -= gx
            grad[j, 1] -= gy
    return grad, worst


def random_configuration(
    n_particles: int,
    phi: float,
    rng: np.random.Generator,
    *,
    margin: float = 0.01,
    tolerance: float = 1e-6,
    max_sweeps: int = 20000,
    attempts: int = 5,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Positions (N, 2) in the centred square cell, radii (N,) and side L.

    Overlaps (with radii inflated by 1 + margin) are relaxed until the largest is
    below ``tolerance``, so the returned disks do not touch. A draw whose descent
    stalls in a jammed local minimum (small N close to jamming: about one start in
    eight at N = 40, phi = 0.8) is replaced by a fresh draw from the same generator,
    up to ``attempts`` draws, so the result stays a function of the seed.
    Raises ConvergenceError if every draw fails (phi too close to jamming).
    """
    radii, side = bidisperse_radii(n_particles, phi)
    cell = PeriodicCell(np.array([[side, 0.0], [0.0, side]]))
    for _ in range(attempts):
        x = _relaxed(cell, radii, rng, margin, tolerance, max_sweeps)
        if x is not None:
            return cell.wrap(x, centred=True), radii, side
    raise ConvergenceError(
        f"could not remove overlaps at phi={phi} with N={n_particles} "
        f"({attempts} draws of {max_sweeps} sweeps)"
    )


def _relaxed(
    cell: PeriodicCell,
    radii: np.ndarray,
    rng: np.random.Generator,
    margin: float,
    tolerance: float,
    max_sweeps: int,
) -> np.ndarray | None:
    """One uniform draw relaxed by gradient descent; None if it did not converge."""
    n_particles = radii.shape[0]
    side = cell.matrix[0, 0]
    x = (rng.random((n_particles, 2)) - 0.5) * side
    r_cut = 2.0 * LARGE_RADIUS * (1.0 + margin) + 1.0
    step = 0.5
    for sweep in range(max_sweeps):
        if sweep % 10 == 0:
            x = cell.wrap(x, centred=True)
            nl = neighbor_pairs(x, cell, r_cut)
            pi, pj, sh = (np.ascontiguousarray(a) for a in (nl.i, nl.j, nl.shift))
        grad, worst = _overlap_gradient(x, radii, pi, pj, sh, cell.matrix, margin)
        if worst < tolerance:
            return x
        g = np.hypot(grad[:, 0], grad[:, 1])
        limit = 0.05  # never move more than 1/10 of the skin between list rebuilds
        scale = np.minimum(1.0, limit / np.maximum(step * g, 1e-300))
        x = x - step * grad * scale[:, None]
    return None
