"""Neighbour pairs in a 2D periodic cell of any tilt: a numba cell list.

Every pair carries its integer image shift (STYLE.md principle 6): for pair e,

    branch_e = x_j + shift_e @ cell.matrix.T - x_i,   |branch_e| < r_cut,

with shift in the basis of the cell passed in. Each unordered pair i < j appears
once per image within r_cut, so a cutoff beyond half the cell gives several
images of the same pair (each once).

Algorithm. The lattice is Lagrange-Gauss reduced (basis b1, b2; :mod:`.box`) and
the points wrapped into the reduced cell. Cells are a regular n1 x n2 grid in the
reduced fractional coordinates; the perpendicular width of a cell along s_k is
w_k = d_k / n_k with d_k the lattice-line spacing. Two points whose (unwrapped)
cell indices differ by Delta are at least (|Delta| - 1) w_k apart, so every pair
within r_cut lies within m_k = ceil(r_cut / w_k) cells, with the image given by
the floor division of the unwrapped cell index by n_k. With n_k = floor(d_k /
r_cut) (at least 1), m_k = 1 unless the cell is thinner than r_cut, in which case
the loop runs over several images. Cost O(N rho r_cut^2).

>>> import numpy as np
>>> from forcespace.geometry.box import PeriodicCell
>>> cell = PeriodicCell.from_vectors((4.0, 0.0), (1.0, 4.0))
>>> nl = neighbor_pairs(np.array([[0.2, 0.2], [3.9, 0.2]]), cell, 1.0)
>>> nl.i.tolist(), nl.j.tolist(), nl.shift.tolist(), np.round(nl.branch, 12).tolist()
([0], [1], [[-1, 0]], [[-0.3, 0.0]])
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from forcespace.errors import ParameterError
from forcespace.geometry.box import PeriodicCell

__all__ = ["NeighborList", "brute_force_pairs", "neighbor_pairs"]

_WIDTH_MARGIN = 1.0 + 1e-9  # cells are at least r_cut * (1 + 1e-9) wide: safe against round-off


@dataclasses.dataclass(frozen=True)
class NeighborList:
    """Pairs within ``r_cut``, each with its image shift and branch vector.

    Shapes: E pairs. Arrays are read-only.
    """

    i: np.ndarray  # (E,) int64, i <= j (i == j only for self-images)
    j: np.ndarray  # (E,) int64
    shift: np.ndarray  # (E, 2) int64, image of j in the basis of ``cell``
    branch: np.ndarray  # (E, 2) float64, x_j + shift @ cell.matrix.T - x_i
    r_cut: float  # cutoff used [length]
    cell: PeriodicCell  # the cell the shifts refer to

    def __post_init__(self) -> None:
        for name in ("i", "j", "shift", "branch"):
            getattr(self, name).flags.writeable = False

    def __len__(self) -> int:
        return int(self.i.shape[0])

    @property
    def distance(self) -> np.ndarray:
        """(E,) |branch|."""
        return np.hypot(self.branch[:, 0], self.branch[:, 1])


def _check_inputs(positions: ArrayLike, cell: PeriodicCell, r_cut: float) -> np.ndarray:
    if not isinstance(cell, PeriodicCell):
        raise ParameterError(f"cell must be a PeriodicCell, got {type(cell).__name__}")
    x = np.ascontiguousarray(positions, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != 2:
        raise ParameterError(f"positions must have shape (N, 2), got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ParameterError("positions must be finite")
    if not (math.isfinite(r_cut) and r_cut > 0.0):
        raise ParameterError(f"r_cut={r_cut} must be a positive finite length")
    return x


@njit(cache=True)
def _finalize(i, j, s_red, t, unimodular, x, matrix):  # pragma: no cover - compiled
    """Shifts of the original points in the caller's basis, branch vectors, and
    (j, shift) order within each i (the search emits i in increasing order)."""
    count = i.shape[0]
    shift = np.empty((count, 2), dtype=np.int64)
    branch = np.empty((count, 2), dtype=np.float64)
    for e in range(count):
        r0 = s_red[e, 0] - t[j[e], 0] + t[i[e], 0]
        r1 = s_red[e, 1] - t[j[e], 1] + t[i[e], 1]
        n0 = unimodular[0, 0] * r0 + unimodular[0, 1] * r1
        n1 = unimodular[1, 0] * r0 + unimodular[1, 1] * r1
        shift[e, 0] = n0
        shift[e, 1] = n1
    # insertion sort of each i-segment by (j, n0, n1): segments are short
    start = 0
    while start < count:
        stop = start + 1
        while stop < count and i[stop] == i[start]:
            stop += 1
        for a in range(start + 1, stop):
            kj, k0, k1 = j[a], shift[a, 0], shift[a, 1]
            b = a - 1
            while b >= start and (
                j[b] > kj
                or (j[b] == kj and (shift[b, 0] > k0 or (shift[b, 0] == k0 and shift[b, 1] > k1)))
            ):
                j[b + 1] = j[b]
                shift[b + 1, 0] = shift[b, 0]
                shift[b + 1, 1] = shift[b, 1]
                b -= 1
            j[b + 1] = kj
            shift[b + 1, 0] = k0
            shift[b + 1, 1] = k1
        start = stop
    for e in range(count):
        n0, n1 = shift[e, 0], shift[e, 1]
        branch[e, 0] = x[j[e], 0] + matrix[0, 0] * n0 + matrix[0, 1] * n1 - x[i[e], 0]
        branch[e, 1] = x[j[e], 1] + matrix[1, 0] * n0 + matrix[1, 1] * n1 - x[i[e], 1]
    return j, shift, branch


def _finish(
    x: np.ndarray,
    cell: PeriodicCell,
    r_cut: float,
    i: np.ndarray,
    j: np.ndarray,
    s_red: np.ndarray,
    t: np.ndarray,
) -> NeighborList:
    """Convert reduced-cell search output (i nondecreasing) into a sorted NeighborList."""
    i = np.ascontiguousarray(i, dtype=np.int64)
    j, shift, branch = _finalize(
        i,
        np.array(j, dtype=np.int64),
        np.ascontiguousarray(s_red, dtype=np.int64),
        np.ascontiguousarray(t, dtype=np.int64),
        np.ascontiguousarray(cell.unimodular, dtype=np.int64),
        x,
        np.ascontiguousarray(cell.matrix),
    )
    return NeighborList(i=i, j=j, shift=shift, branch=branch, r_cut=float(r_cut), cell=cell)


@njit(cache=True)
def _cell_list_kernel(
    x, frac, red, n1, n2, m1, m2, r_cut, include_self, capacity
):  # pragma: no cover - compiled
    npts = x.shape[0]
    ncell = n1 * n2
    cell_of = np.empty(npts, dtype=np.int64)
    start = np.zeros(ncell + 1, dtype=np.int64)
    for p in range(npts):
        c1 = int(frac[p, 0] * n1)
        c2 = int(frac[p, 1] * n2)
        c1 = min(max(c1, 0), n1 - 1)
        c2 = min(max(c2, 0), n2 - 1)
        cell_of[p] = c1 * n2 + c2
        start[cell_of[p] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(npts, dtype=np.int64)
    for p in range(npts):
        c = cell_of[p]
        members[fill[c]] = p
        fill[c] += 1

    out_i = np.empty(capacity, dtype=np.int64)
    out_j = np.empty(capacity, dtype=np.int64)
    out_s = np.empty((capacity, 2), dtype=np.int64)
    rc2 = r_cut * r_cut
    count = 0
    for i in range(npts):
        c1 = cell_of[i] // n2
        c2 = cell_of[i] - c1 * n2
        for d1 in range(-m1, m1 + 1):
            u1 = c1 + d1
            k1 = u1 // n1  # floor division (Python semantics in numba)
            w1 = u1 - k1 * n1
            for d2 in range(-m2, m2 + 1):
                u2 = c2 + d2
                k2 = u2 // n2
                w2 = u2 - k2 * n2
                ix = k1 * red[0, 0] + k2 * red[0, 1]
                iy = k1 * red[1, 0] + k2 * red[1, 1]
                w = w1 * n2 + w2
                for q in range(start[w], start[w + 1]):
                    j = members[q]
                    if j < i:
                        continue
                    if j == i:
                        if not include_self:
                            continue
                        if not (k1 > 0 or (k1 == 0 and k2 > 0)):
                            continue  # k = 0 is the particle itself; keep one of +/- k
                    dx = x[j, 0] + ix - x[i, 0]
                    dy = x[j, 1] + iy - x[i, 1]
                    if dx * dx + dy * dy < rc2:
                        if count < capacity:
                            out_i[count] = i
                            out_j[count] = j
                            out_s[count, 0] = k1
                            out_s[count, 1] = k2
                        count += 1
    return count, out_i, out_j, out_s


def _grid(d: float, r_cut: float, cap: int) -> tuple[int, int]:
    n = max(1, min(cap, int(d / (r_cut * _WIDTH_MARGIN))))
    m = max(1, math.ceil(r_cut * _WIDTH_MARGIN / (d / n)))
    return n, m


def neighbor_pairs(
    positions: ArrayLike,
    cell: PeriodicCell,
    r_cut: float,
    *,
    include_self: bool = False,
) -> NeighborList:
    """All pairs (and images) with |x_j + n @ M.T - x_i| < r_cut, by a cell list.

    Parameters
    ----------
    positions
        (N, 2) points [length]; need not be wrapped.
    cell
        The periodic cell (any tilt); shifts are returned in its basis.
    r_cut
        Cutoff [length]; may exceed half the cell (several images per pair).
    include_self
        Also return self-images (i == j, shift != 0), once per +/- pair.

    Returns a :class:`NeighborList` sorted by (i, j, shift), i <= j.
    """
    x = _check_inputs(positions, cell, r_cut)
    rcell = cell.reduced()
    npts = x.shape[0]
    wrapped, t = rcell.wrap_with_shift(x)
    frac = rcell.fractional(wrapped)
    d1, d2 = rcell.plane_distances
    side_cap = max(1, int(math.sqrt(4 * npts + 16)))
    n1, m1 = _grid(float(d1), r_cut, side_cap)
    n2, m2 = _grid(float(d2), r_cut, side_cap)
    density = npts / rcell.area
    capacity = int(1.3 * npts * density * math.pi * r_cut**2 / 2 + 64)
    red = np.ascontiguousarray(rcell.matrix)
    count, pi, pj, ps = _cell_list_kernel(
        wrapped, frac, red, n1, n2, m1, m2, float(r_cut), bool(include_self), capacity
    )
    if count > capacity:
        count, pi, pj, ps = _cell_list_kernel(
            wrapped, frac, red, n1, n2, m1, m2, float(r_cut), bool(include_self), count
        )
    return _finish(x, cell, r_cut, pi[:count], pj[:count], ps[:count], t)


def brute_force_pairs(
    positions: ArrayLike,
    cell: PeriodicCell,
    r_cut: float,
    *,
    include_self: bool = False,
) -> NeighborList:
    """Reference O(N^2 n_images) NumPy search with the same output as :func:`neighbor_pairs`.

    Scans every image n = (n1, n2) of the reduced basis with
    |n_k| <= ceil(r_cut / d_k) + 1 (d_k the lattice-line spacings), which contains
    every image within r_cut of points wrapped into the reduced cell. Used by the
    tests and the benchmark as the oracle.
    """
    x = _check_inputs(positions, cell, r_cut)
    rcell = cell.reduced()
    wrapped, t = rcell.wrap_with_shift(x)
    d1, d2 = rcell.plane_distances
    k1max = math.ceil(r_cut / d1) + 1
    k2max = math.ceil(r_cut / d2) + 1
    npts = x.shape[0]
    ii, jj = np.triu_indices(npts, k=0 if include_self else 1)
    diff = wrapped[jj] - wrapped[ii]
    out_i, out_j, out_s = [], [], []
    for k1 in range(-k1max, k1max + 1):
        for k2 in range(-k2max, k2max + 1):
            img = k1 * rcell.a1 + k2 * rcell.a2
            d = diff + img
            keep = np.einsum("ij,ij->i", d, d) < r_cut * r_cut
            self_pair = ii == jj
            keep &= ~self_pair | (k1 > 0 or (k1 == 0 and k2 > 0))
            out_i.append(ii[keep])
            out_j.append(jj[keep])
            out_s.append(np.tile([k1, k2], (int(keep.sum()), 1)))
    pi = np.concatenate(out_i).astype(np.int64)
    pj = np.concatenate(out_j).astype(np.int64)
    ps = np.concatenate(out_s).astype(np.int64).reshape(-1, 2)
    order = np.argsort(pi, kind="stable")
    return _finish(x, cell, r_cut, pi[order], pj[order], ps[order], t)
