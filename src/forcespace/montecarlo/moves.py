"""Metropolis moves of the vertex gas (METHODS.md 5.3).

Vertex move: pick a vertex i uniformly, displace it by a Gaussian dh (standard
deviation ``step`` per component, in force units, seed SI), and accept with
probability min{1, exp(-c [E_i(h + dh) - E_i(h)])}, where E_i is the sum of V over
every partner and image (:func:`forcespace.montecarlo.cells.local_energy`) and c the
pair-counting factor. A move into an infinite energy (hard disk) is always
rejected; a move out of one is always accepted.

Box move (NPT, affine at fixed fractional coordinates s; ``box_moves_per_sweep``
moves every ``box_move_every`` sweeps). In mu: mu' = mu + u, u ~ U(-w, w), accepted
with probability min{1, exp(Delta)},

    Delta = -[U(M(mu') s) - U(M(mu) s)] - N f_p* (A' - A) + N ln(A'/A)
            + ln(|dA/dmu|_mu' / |dA/dmu|_mu),     the last term = 3 ln(mu/mu'),

the Jacobian N ln(A'/A) from d^{2N}h = A^N d^{2N}s and 3 ln(mu/mu') from sampling
in mu with the flat measure dA (METHODS.md 0.4, 5.3). In ln A (``variable =
"log_area"``): ln A' = ln A + u, and the Jacobian is dA = A d(ln A), so

    Delta = -[U' - U] - N f_p* (A' - A) + (N + 1) ln(A'/A).

Both proposals are symmetric in their variable. Moves leaving (mu_min, mu_max) are
rejected.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from forcespace.montecarlo.cells import local_energy_change

OK = 0
OVERFLOW = 1


class VertexDraws(NamedTuple):
    """The random numbers of a chunk of M vertex moves dh = step * normals[m]."""

    picks: np.ndarray  # (M,) int64 vertex ids
    normals: np.ndarray  # (M, 2) standard normals
    uniforms: np.ndarray  # (M,) in [0, 1), the Metropolis draws
    step: float  # standard deviation of dh per component [force units]


class MoveOutcome(NamedTuple):
    """What a chunk of vertex moves did."""

    n_accepted: int  # accepted moves
    next_move: int  # first move not run (the chunk's length unless a cell overflowed)
    delta_energy: float  # sum of c Delta E_i of the accepted moves (NaN: left an infinity)
    status: int  # OK, or OVERFLOW: grow the cells and resume at ``next_move``


@njit(cache=True)
def vertex_moves(t, geometry, store, reduced_inv, kargs, draws, factor, start):  # pragma: no cover
    """Run the vertex moves ``start, start+1, ...`` of a chunk (see module docstring).

    ``t`` (N, 2) and ``store`` (a :class:`~forcespace.montecarlo.cells.CellStore`) are
    updated in place; ``geometry`` is the grid's
    :class:`~forcespace.montecarlo.cells.CellGeometry`, ``reduced_inv`` R^-1, ``kargs``
    the potential's :class:`~forcespace.potential.table.TableArgs`, ``draws`` a
    :class:`VertexDraws` and ``factor`` the pair-counting c. Returns a :class:`MoveOutcome`.
    """
    picks, normals, uniforms, step = draws
    n_a, n_b = geometry.n_a, geometry.n_b
    cell_id, cell_t, cell_count, cell_of, slot_of = store
    cap = cell_id.shape[1]
    q00, q01, q10, q11 = reduced_inv[0, 0], reduced_inv[0, 1], reduced_inv[1, 0], reduced_inv[1, 1]
    no_pairs = kargs.cutoff2 <= 0.0
    n_acc = 0
    d_energy = 0.0
    for m in range(start, picks.shape[0]):
        i = picks[m]
        dx = step * normals[m, 0]
        dy = step * normals[m, 1]
        t0 = t[i, 0] + q00 * dx + q01 * dy
        t1 = t[i, 1] + q10 * dx + q11 * dy
        t0 -= math.floor(t0)
        t1 -= math.floor(t1)
        if t0 >= 1.0:
            t0 = 0.0
        if t1 >= 1.0:
            t1 = 0.0
        if no_pairs:
            de = 0.0
        else:
            e_old, e_new = local_energy_change(i, t[i, 0], t[i, 1], t0, t1, geometry, store, kargs)
            if not math.isfinite(e_new):
                continue
            if math.isfinite(e_old):
                de = factor * (e_new - e_old)
                if de > 0.0 and uniforms[m] >= math.exp(-de):
                    continue
            else:
                de = math.nan
        # accepted: move i in the cell list
        c_new = min(int(t0 * n_a), n_a - 1) * n_b + min(int(t1 * n_b), n_b - 1)
        c_old = cell_of[i]
        if c_new != c_old:
            k_new = cell_count[c_new]
            if k_new >= cap:
                return MoveOutcome(n_acc, m, d_energy, OVERFLOW)
            k_old = slot_of[i]
            last = cell_count[c_old] - 1
            j = cell_id[c_old, last]
            cell_id[c_old, k_old] = j
            cell_t[c_old, k_old, 0] = cell_t[c_old, last, 0]
            cell_t[c_old, k_old, 1] = cell_t[c_old, last, 1]
            slot_of[j] = k_old
            cell_count[c_old] = last
            cell_id[c_new, k_new] = i
            cell_of[i] = c_new
            slot_of[i] = k_new
            cell_count[c_new] = k_new + 1
        k = slot_of[i]
        cell_t[c_new, k, 0] = t0
        cell_t[c_new, k, 1] = t1
        t[i, 0] = t0
        t[i, 1] = t1
        n_acc += 1
        d_energy += de
    return MoveOutcome(n_acc, picks.shape[0], d_energy, OK)


def box_move_log_ratio(
    delta_u: float, n: int, f_p_star: float, area_old: float, area_new: float,
    mu_old: float, mu_new: float, variable: str = "mu",
) -> float:  # fmt: skip
    """Delta of the module docstring (the log of the box-move acceptance ratio).

    ``variable`` is the one the proposal is uniform in: ``"mu"`` or ``"log_area"``.

    >>> a, b = 1000.0, 1100.0  # ideal gas: the two rules differ by ln(A'/A) + 3 ln(mu'/mu)
    >>> mu_a, mu_b = (1 + a / 225) ** -0.5, (1 + b / 225) ** -0.5
    >>> d = box_move_log_ratio(0.0, 5, 0.0, a, b, mu_a, mu_b, "log_area") - box_move_log_ratio(
    ...     0.0, 5, 0.0, a, b, mu_a, mu_b)
    >>> bool(abs(d - (math.log(b / a) + 3 * math.log(mu_b / mu_a))) < 1e-12)
    True
    """
    if not math.isfinite(delta_u):
        return -math.inf if delta_u > 0 or math.isnan(delta_u) else math.inf
    ideal = -n * f_p_star * (area_new - area_old)
    if variable == "mu":
        return (
            -delta_u + ideal + n * math.log(area_new / area_old) + 3.0 * math.log(mu_old / mu_new)
        )
    if variable == "log_area":
        return -delta_u + ideal + (n + 1) * math.log(area_new / area_old)
    raise ValueError(f"variable={variable!r} must be 'mu' or 'log_area'")


def tuned_step(step: float, acceptance: float, target: float, lo: float, hi: float) -> float:
    """Multiplicative step update exp(2 (acceptance - target)), clipped to [lo, hi]."""
    return float(np.clip(step * math.exp(2.0 * (acceptance - target)), lo, hi))
