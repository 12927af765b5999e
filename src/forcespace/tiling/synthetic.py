"""Synthetic snapshots with known force networks, for tests, oracles and benchmarks.

* :func:`random_snapshot`: bidisperse disks (radii 1 and 1.4, equal areas,
  decision 2) relaxed to no overlap at packing fraction phi in a Lees-Edwards cell;
  every pair with reduced gap xi < ``gap_max`` interacts with a random force
  (a repulsive normal part plus a random tangential part), and the drag is
  whatever balances them, b = -B f (METHODS.md 1.2);
* :func:`triangular_snapshot`: a triangular lattice under uniform compression,
  nearest-neighbour forces of magnitude ``force`` along the bonds, no drag
  (oracle T9: regular hexagonal tiles, sigma~ = (N/A) (3/2) d f I).

Pairs are found with a k-d tree over the 3 x 3 periodic images (exact in any
sheared cell whose plane spacings exceed the cut-off).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from forcespace.errors import ParameterError
from forcespace.geometry.box import PeriodicCell
from forcespace.geometry.lees_edwards import sheared_box_cell
from forcespace.suspension.snapshot import ContactState, Snapshot

__all__ = ["periodic_pairs", "random_snapshot", "snapshot_from_forces", "triangular_snapshot"]

_IMAGES = np.array([(k1, k2) for k1 in (-1, 0, 1) for k2 in (-1, 0, 1)], dtype=np.int64)


def periodic_pairs(
    positions: np.ndarray, cell: PeriodicCell, r_cut: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (i < j, shift) with |x_j + shift @ M.T - x_i| < r_cut, one per image.

    Positions must lie in the cell (any fractional range of width 1).
    """
    if r_cut >= float(np.min(cell.plane_distances)):
        raise ParameterError(f"r_cut={r_cut} exceeds the cell's plane spacing")
    n = positions.shape[0]
    images = positions[None, :, :] + (_IMAGES @ cell.matrix.T)[:, None, :]
    tree = cKDTree(images.reshape(-1, 2))
    pairs = tree.query_ball_point(positions, r_cut, return_sorted=False)
    counts = np.array([len(p) for p in pairs])
    i = np.repeat(np.arange(n), counts)
    flat = np.concatenate([np.asarray(p, dtype=np.int64) for p in pairs]) if n else i
    j = flat % n
    shift = _IMAGES[flat // n]
    keep = i < j
    return i[keep], j[keep], shift[keep]


def _bidisperse_radii(n: int) -> np.ndarray:
    """Radii 1 and 1.4 with equal total area of each species (decision 2)."""
    n_small = round(n * 1.96 / 2.96)
    return np.concatenate([np.ones(n_small), np.full(n - n_small, 1.4)])


def _relax(pos: np.ndarray, radii: np.ndarray, cell: PeriodicCell, n_iter: int) -> np.ndarray:
    """Remove overlaps by steepest descent on a harmonic overlap energy."""
    r_cut = 2.0 * float(np.max(radii))
    for _ in range(n_iter):
        i, j, s = periodic_pairs(pos, cell, r_cut)
        d = pos[j] + s @ cell.matrix.T - pos[i]
        dist = np.hypot(d[:, 0], d[:, 1])
        overlap = radii[i] + radii[j] - dist
        sel = overlap > 0
        if not sel.any():
            break
        push = (0.5 * overlap[sel] / dist[sel])[:, None] * d[sel]
        move = np.zeros_like(pos)
        np.subtract.at(move, i[sel], push)
        np.add.at(move, j[sel], push)
        pos = cell.wrap(pos + 0.6 * move, centred=True)
    return pos


def snapshot_from_forces(
    positions: np.ndarray,
    radii: np.ndarray,
    cell: PeriodicCell,
    pair: tuple[np.ndarray, np.ndarray, np.ndarray],
    force: np.ndarray,
    *,
    shear_rate: float = 0.0,
    sigma: float = math.nan,
    contact_gap: float = 0.0,
) -> Snapshot:
    """A Snapshot whose drag balances the given pair forces exactly (b = -B f).

    Pairs with gap < ``contact_gap`` count as contacts (force_contact), the others
    as lubrication. Velocities follow from the drag: U = U_inf - b/a.
    """
    i, j, s = pair
    n = positions.shape[0]
    d = positions[j] + s @ cell.matrix.T - positions[i]
    gap = 2.0 * np.hypot(d[:, 0], d[:, 1]) / (radii[i] + radii[j]) - 2.0
    contact = gap < contact_gap
    net = np.zeros((n, 2))
    np.add.at(net, j, force)
    np.subtract.at(net, i, force)
    drag = -net
    u_inf = np.column_stack([shear_rate * positions[:, 1], np.zeros(n)])
    zero = np.zeros_like(force)
    lx, ly = float(cell.matrix[0, 0]), float(cell.matrix[1, 1])
    return Snapshot(
        positions=positions,
        radii=radii,
        velocities=u_inf - drag / radii[:, None],
        angular_velocities=np.full(n, -0.5 * shear_rate),
        box_size=np.array([lx, ly]),
        le_offset=float(cell.matrix[0, 1]),
        strain=0.0,
        time=0.0,
        shear_rate=shear_rate,
        sigma=sigma,
        pair_i=i.astype(np.int64),
        pair_j=j.astype(np.int64),
        pair_shift=s.astype(np.int64),
        gap=gap,
        contact_state=np.where(contact, int(ContactState.STICKING), 0).astype(np.int8),
        force_contact=np.where(contact[:, None], force, zero),
        force_repulsion=zero,
        force_lubrication=np.where(contact[:, None], zero, force),
        drag_force=drag,
        drag_torque=np.zeros(n),
    )


def random_snapshot(
    n: int,
    rng: np.random.Generator,
    *,
    phi: float = 0.78,
    gap_max: float = 0.5,
    le_fraction: float = 0.0,
    tangential: float = 0.3,
    shear: float = 0.5,
    relax_iter: int = 200,
) -> Snapshot:
    """Bidisperse disks at ``phi`` with random forces on all pairs with xi < gap_max.

    Normal force magnitudes are exponential (mean 1) plus a shear bias ``shear``
    along the compressive axis (1, -1) of u_x = +gamma_dot y, tangential parts
    uniform in +-``tangential``; the Lees-Edwards offset is ``le_fraction`` L_x.
    """
    radii = _bidisperse_radii(n)
    side = math.sqrt(float(np.sum(np.pi * radii**2)) / phi)
    cell = sheared_box_cell(side, side, le_fraction * side)
    pos = cell.cartesian(rng.random((n, 2)) - 0.5)
    pos = _relax(pos, radii, cell, relax_iter)
    i, j, s = periodic_pairs(pos, cell, 2.8 * (1.0 + gap_max / 2.0))
    d = pos[j] + s @ cell.matrix.T - pos[i]
    dist = np.hypot(d[:, 0], d[:, 1])
    gap = 2.0 * dist / (radii[i] + radii[j]) - 2.0
    keep = gap < gap_max
    i, j, s, d, dist = i[keep], j[keep], s[keep], d[keep], dist[keep]
    nrm = d / dist[:, None]
    tan = np.column_stack([-nrm[:, 1], nrm[:, 0]])
    comp = np.array([1.0, -1.0]) / math.sqrt(2.0)
    mag = rng.exponential(1.0, i.size) + shear * (nrm @ comp) ** 2
    f = mag[:, None] * nrm + rng.uniform(-tangential, tangential, i.size)[:, None] * tan
    return snapshot_from_forces(
        pos, radii, cell, (i, j, s), f, shear_rate=1.0, sigma=10.0, contact_gap=0.01
    )


def triangular_snapshot(nx: int, ny: int, *, spacing: float = 2.0, force: float = 1.0) -> Snapshot:
    """A triangular lattice (nx x ny, ny even) under uniform compression (oracle T9).

    Every nearest-neighbour bond carries ``force`` along the bond (repulsive), the
    drag is zero, delta_LE = 0. sigma~ = (N / (L_x L_y)) (3/2) spacing force I.
    """
    if ny % 2 or nx < 3 or ny < 4:
        raise ParameterError(f"need nx >= 3 and even ny >= 4, got nx={nx}, ny={ny}")
    h = spacing * math.sqrt(3.0) / 2.0
    cell = sheared_box_cell(nx * spacing, ny * h, 0.0)
    kx, ky = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    pos = np.column_stack([(kx + 0.5 * (ky % 2)).ravel() * spacing, ky.ravel() * h])
    pos = cell.wrap(pos, centred=True)
    i, j, s = periodic_pairs(pos, cell, 1.01 * spacing)
    d = pos[j] + s @ cell.matrix.T - pos[i]
    f = force * d / np.hypot(d[:, 0], d[:, 1])[:, None]
    radii = np.full(pos.shape[0], 0.5 * spacing)
    return snapshot_from_forces(pos, radii, cell, (i, j, s), f, contact_gap=0.01)
