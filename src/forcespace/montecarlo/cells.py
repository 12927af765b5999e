"""Cell lists in fractional coordinates of the reduced tiling box (METHODS.md 5.3, 5.4).

The box M (columns Gamma_x, Gamma_y) is first Lagrange-Gauss reduced, R = M U with U
unimodular, and every vertex is stored by its reduced fractional coordinates
t = U^-1 s (mod 1), h = R t. The unit square of t is cut into n_a x n_b cells. A
separation |dh| < r_c implies |dt_a| < r_c / d_a, with d_a = A/|R_b| the spacing of the
lattice planes t_a = const, so the pairs within r_c are found among the cells at
offsets |da| <= k_a = ceil(r_c n_a / d_a), |db| <= k_b.

Each offset (da, db) of the home cell (c_a, c_b) maps to exactly one (cell, image)
pair: cell ((c_a + da) mod n_a, (c_b + db) mod n_b), image shift
(floor((c_a + da)/n_a), floor((c_b + db)/n_b)). Summing over all offsets therefore
counts every periodic image of every partner exactly once, also when r_c exceeds
half the shortest lattice vector (several images of one partner, and images of the
vertex itself, lie within r_c): the multi-image sum of METHODS.md 0.8 is exact.

Cells store their members' ids and coordinates contiguously (``cell_id``,
``cell_t``), with a fixed capacity that grows on overflow.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from numba import njit

from forcespace.geometry.box import lagrange_gauss_reduce
from forcespace.potential.table import pair_energy, pair_energy_gradient

# fast-math without "no infs / no NaNs": a hard disk returns inf and must propagate
_FAST = {"reassoc", "contract", "nsz", "arcp"}


class CellGeometry(NamedTuple):
    """Geometry of the cells as the kernels read it."""

    reduced: np.ndarray  # (2, 2) reduced box R (columns)
    n_a: int  # cells along a
    n_b: int  # cells along b
    offsets: np.ndarray  # (n_off, 2) int64 cell offsets (da, db) to visit


class CellStore(NamedTuple):
    """Contents of the cells as the kernels read and (in the moves) update them."""

    cell_id: np.ndarray  # (n_cells, cap) int64 member ids
    cell_t: np.ndarray  # (n_cells, cap, 2) member reduced coordinates
    cell_count: np.ndarray  # (n_cells,) members per cell
    cell_of: np.ndarray  # (N,) cell of each vertex
    slot_of: np.ndarray  # (N,) slot of each vertex in its cell


@dataclasses.dataclass
class CellGrid:
    """Mutable cell-list state of one configuration in one box (internal to the MC).

    ``t`` (N, 2) reduced fractional coordinates in [0, 1); ``reduced`` R (2, 2) and
    ``reduced_inv``; ``unimodular`` U with R = M U; ``n_a, n_b`` cells; ``k_a, k_b``
    the largest offsets; ``offsets`` (n_off, 2) int64 the cell offsets (da, db) whose
    cells come within ``cutoff`` of the home cell; ``cell_id`` (n_cells, cap) int64,
    ``cell_t`` (n_cells, cap, 2), ``cell_count`` (n_cells,), ``cell_of``, ``slot_of`` (N,).
    """

    matrix: np.ndarray
    reduced: np.ndarray
    reduced_inv: np.ndarray
    unimodular: np.ndarray
    t: np.ndarray
    n_a: int
    n_b: int
    k_a: int
    k_b: int
    cutoff: float
    offsets: np.ndarray
    cell_id: np.ndarray
    cell_t: np.ndarray
    cell_count: np.ndarray
    cell_of: np.ndarray
    slot_of: np.ndarray

    @property
    def s(self) -> np.ndarray:
        """Fractional coordinates in the box M: s = U t (mod 1), (N, 2)."""
        s = self.t @ self.unimodular.T.astype(np.float64)
        return s - np.floor(s)

    @property
    def heights(self) -> np.ndarray:
        """Cartesian positions h = M s inside the box M's unit cell, (N, 2)."""
        return self.s @ self.matrix.T

    def geometry(self) -> CellGeometry:
        """The cell geometry passed to the njit kernels."""
        return CellGeometry(self.reduced, self.n_a, self.n_b, self.offsets)

    def store(self) -> CellStore:
        """The cell contents passed to the njit kernels."""
        return CellStore(self.cell_id, self.cell_t, self.cell_count, self.cell_of, self.slot_of)


@njit(cache=True)
def fill_cells(t, n_a, n_b, cell_id, cell_t, cell_count, cell_of, slot_of):  # pragma: no cover
    """Put the reduced coordinates ``t`` (N, 2) into the cells; False if a cell overflows."""
    cap = cell_id.shape[1]
    cell_count[:] = 0
    for i in range(t.shape[0]):
        ca = min(int(t[i, 0] * n_a), n_a - 1)
        cb = min(int(t[i, 1] * n_b), n_b - 1)
        c = ca * n_b + cb
        k = cell_count[c]
        if k >= cap:
            return False
        cell_id[c, k] = i
        cell_t[c, k, 0] = t[i, 0]
        cell_t[c, k, 1] = t[i, 1]
        cell_of[i] = c
        slot_of[i] = k
        cell_count[c] = k + 1
    return True


def _cell_counts(cutoff: float, plane: float, n_vertices: int, per_cutoff: int) -> tuple[int, int]:
    if cutoff <= 0:
        return 1, 0
    n = max(1, math.floor(plane * per_cutoff / cutoff))
    n = min(n, max(1, 2 * math.isqrt(n_vertices) + 1))
    return n, math.ceil(cutoff * n / plane)


def _segment_distance(p: np.ndarray, q: np.ndarray) -> float:
    """Distance from the origin to the segment [p, q]."""
    d = q - p
    dd = float(d @ d)
    lam = 0.0 if dd == 0 else min(1.0, max(0.0, -float(p @ d) / dd))
    return float(np.hypot(*(p + lam * d)))


def cell_offsets(
    reduced: np.ndarray, n_a: int, n_b: int, k_a: int, k_b: int, cutoff: float
) -> np.ndarray:
    """Offsets (da, db), |da| <= k_a, |db| <= k_b, of the cells within ``cutoff``.

    Separations between the home cell and the cell at (da, db) fill the parallelogram
    C [da - 1, da + 1] x [db - 1, db + 1], C = R diag(1/n_a, 1/n_b); an offset is
    kept when that parallelogram comes closer than ``cutoff`` to the origin.
    """
    c = reduced @ np.diag([1.0 / n_a, 1.0 / n_b])
    keep = []
    for da in range(-k_a, k_a + 1):
        for db in range(-k_b, k_b + 1):
            if abs(da) <= 1 and abs(db) <= 1:
                keep.append((da, db))
                continue
            corners = [
                c @ np.array([da + p, db + q]) for p, q in ((-1, -1), (1, -1), (1, 1), (-1, 1))
            ]
            dist = min(_segment_distance(corners[k], corners[(k + 1) % 4]) for k in range(4))
            if dist < cutoff:
                keep.append((da, db))
    return np.array(keep, dtype=np.int64).reshape(-1, 2)


def build_grid(
    s: np.ndarray,
    matrix: np.ndarray,
    cutoff: float,
    per_cutoff: int = 3,
    capacity: int = 0,
) -> CellGrid:
    """Cell lists for fractional coordinates ``s`` (N, 2) in the box ``matrix`` (columns).

    ``per_cutoff`` cells span one cut-off length ``cutoff``; ``capacity`` 0 chooses
    twice the fullest cell plus 8.
    """
    matrix = np.asarray(matrix, dtype=np.float64)
    reduced, uni = lagrange_gauss_reduce(matrix)
    uni_inv = np.rint(np.linalg.inv(uni)).astype(np.float64)
    t = np.asarray(s, dtype=np.float64) @ uni_inv.T
    t -= np.floor(t)
    t[t >= 1.0] = 0.0
    area = float(np.linalg.det(reduced))
    d_a = area / float(np.hypot(*reduced[:, 1]))
    d_b = area / float(np.hypot(*reduced[:, 0]))
    n = t.shape[0]
    n_a, k_a = _cell_counts(cutoff, d_a, n, per_cutoff)
    n_b, k_b = _cell_counts(cutoff, d_b, n, per_cutoff)
    ca = np.minimum((t[:, 0] * n_a).astype(np.int64), n_a - 1)
    cb = np.minimum((t[:, 1] * n_b).astype(np.int64), n_b - 1)
    fullest = int(np.bincount(ca * n_b + cb, minlength=n_a * n_b).max()) if n else 0
    cap = max(capacity, 2 * fullest + 8)
    cell_id = np.empty((n_a * n_b, cap), dtype=np.int64)
    cell_t = np.empty((n_a * n_b, cap, 2), dtype=np.float64)
    cell_count = np.zeros(n_a * n_b, dtype=np.int64)
    cell_of = np.empty(n, dtype=np.int64)
    slot_of = np.empty(n, dtype=np.int64)
    fill_cells(t, n_a, n_b, cell_id, cell_t, cell_count, cell_of, slot_of)
    return CellGrid(
        matrix=matrix, reduced=reduced, reduced_inv=np.linalg.inv(reduced), unimodular=uni,
        t=t, n_a=n_a, n_b=n_b, k_a=k_a, k_b=k_b, cutoff=float(cutoff),
        offsets=cell_offsets(reduced, n_a, n_b, k_a, k_b, cutoff), cell_id=cell_id,
        cell_t=cell_t, cell_count=cell_count, cell_of=cell_of, slot_of=slot_of,
    )  # fmt: skip


def regrow(grid: CellGrid) -> CellGrid:
    """The same configuration with twice the cell capacity (after an overflow)."""
    return build_grid(grid.s, grid.matrix, grid.cutoff, capacity=2 * grid.cell_id.shape[1])


@njit(inline="always")
def _offset_cell(ca, cb, da, db, n_a, n_b):  # pragma: no cover - compiled
    """(cell, image shift a, image shift b) of the home cell (ca, cb) at offset (da, db).

    The one (cell, image) pair each offset maps to (module docstring).
    """
    a = ca + da
    sa = a // n_a
    b = cb + db
    sb = b // n_b
    return (a - sa * n_a) * n_b + (b - sb * n_b), sa, sb


@njit(cache=True, fastmath=_FAST)
def local_energy(i, t0, t1, geometry, store, kargs):  # pragma: no cover
    """Sum of V(h_j + image - h) over every partner j != i and every image, for a
    vertex at reduced fractional position (t0, t1); vertex i itself is skipped."""
    reduced, n_a, n_b, offsets = geometry
    cell_id, cell_t, cell_count = store.cell_id, store.cell_t, store.cell_count
    r00, r01, r10, r11 = reduced[0, 0], reduced[0, 1], reduced[1, 0], reduced[1, 1]
    ca = min(int(t0 * n_a), n_a - 1)
    cb = min(int(t1 * n_b), n_b - 1)
    e = 0.0
    for o in range(offsets.shape[0]):
        c, sa, sb = _offset_cell(ca, cb, offsets[o, 0], offsets[o, 1], n_a, n_b)
        b0 = sa - t0
        b1 = sb - t1
        for k in range(cell_count[c]):
            if cell_id[c, k] == i:
                continue
            u0 = cell_t[c, k, 0] + b0
            u1 = cell_t[c, k, 1] + b1
            e += pair_energy(r00 * u0 + r01 * u1, r10 * u0 + r11 * u1, kargs)
    return e


@njit(cache=True, fastmath=_FAST)
def local_energy_change(i, t0, t1, n0, n1, geometry, store, kargs):  # pragma: no cover
    """(E_i at (t0, t1), E_i at (n0, n1)) in one traversal when both positions share
    a home cell (else two traversals of :func:`local_energy`)."""
    reduced, n_a, n_b, offsets = geometry
    ca = min(int(t0 * n_a), n_a - 1)
    cb = min(int(t1 * n_b), n_b - 1)
    if ca != min(int(n0 * n_a), n_a - 1) or cb != min(int(n1 * n_b), n_b - 1):
        return (
            local_energy(i, t0, t1, geometry, store, kargs),
            local_energy(i, n0, n1, geometry, store, kargs),
        )
    cell_id, cell_t, cell_count = store.cell_id, store.cell_t, store.cell_count
    r00, r01, r10, r11 = reduced[0, 0], reduced[0, 1], reduced[1, 0], reduced[1, 1]
    # Cartesian offset of the new position from the old one
    w0 = n0 - t0
    w1 = n1 - t1
    ex = r00 * w0 + r01 * w1
    ey = r10 * w0 + r11 * w1
    e_old = 0.0
    e_new = 0.0
    for o in range(offsets.shape[0]):
        c, sa, sb = _offset_cell(ca, cb, offsets[o, 0], offsets[o, 1], n_a, n_b)
        b0 = sa - t0
        b1 = sb - t1
        home = c == ca * n_b + cb  # only the home cell (any image) can hold i itself
        for k in range(cell_count[c]):
            if home and cell_id[c, k] == i:
                continue
            u0 = cell_t[c, k, 0] + b0
            u1 = cell_t[c, k, 1] + b1
            dx = r00 * u0 + r01 * u1
            dy = r10 * u0 + r11 * u1
            e_old += pair_energy(dx, dy, kargs)
            e_new += pair_energy(dx - ex, dy - ey, kargs)
    return e_old, e_new


@njit(cache=True)
def pair_sums(geometry, store, t, kargs, dmap):  # pragma: no cover
    """(sum V, sum grad V . D h) over ordered pairs (i, j-image), self-images included.

    Half of each is the sum over unordered pairs (i < j, every image) plus the
    self-image energy (1/2) sum_i sum_{n != 0} V(R n).
    """
    reduced, n_a, n_b, offsets = geometry
    cell_id, cell_t, cell_count = store.cell_id, store.cell_t, store.cell_count
    r00, r01, r10, r11 = reduced[0, 0], reduced[0, 1], reduced[1, 0], reduced[1, 1]
    d00, d01, d10, d11 = dmap[0, 0], dmap[0, 1], dmap[1, 0], dmap[1, 1]
    want_grad = d00 != 0.0 or d01 != 0.0 or d10 != 0.0 or d11 != 0.0
    e = 0.0
    w = 0.0
    for i in range(t.shape[0]):
        t0 = t[i, 0]
        t1 = t[i, 1]
        ca = min(int(t0 * n_a), n_a - 1)
        cb = min(int(t1 * n_b), n_b - 1)
        for o in range(offsets.shape[0]):
            c, sa, sb = _offset_cell(ca, cb, offsets[o, 0], offsets[o, 1], n_a, n_b)
            for k in range(cell_count[c]):
                if cell_id[c, k] == i and sa == 0 and sb == 0:
                    continue
                u0 = cell_t[c, k, 0] + sa - t0
                u1 = cell_t[c, k, 1] + sb - t1
                dx = r00 * u0 + r01 * u1
                dy = r10 * u0 + r11 * u1
                e += pair_energy(dx, dy, kargs)
                if want_grad:
                    gx, gy = pair_energy_gradient(dx, dy, kargs)
                    w += gx * (d00 * dx + d01 * dy) + gy * (d10 * dx + d11 * dy)
    return e, w


def half_offsets(offsets: np.ndarray) -> np.ndarray:
    """The offsets (da, db) > (0, 0) in lexicographic order: one of each pair (o, -o).

    The offset set is symmetric (o and -o come equally close to the home cell), and
    the ordered pair (i, j, image n) found at offset o is the pair (j, i, -n) found
    from j's home cell at offset -o; so these offsets, plus the partners of higher id
    in the home cell itself, visit every unordered pair-image exactly once.
    """
    offsets = np.asarray(offsets, dtype=np.int64).reshape(-1, 2)
    upper = (offsets[:, 0] > 0) | ((offsets[:, 0] == 0) & (offsets[:, 1] > 0))
    return np.ascontiguousarray(offsets[upper])


@njit(cache=True, fastmath=_FAST)
def pair_energy_sum(geometry, store, t, kargs):  # pragma: no cover
    """Sum of V over unordered pairs (i < j, every image) plus the self-image energy
    (1/2) sum_i sum_{n != 0} V(R n): the total energy at c = 1, half-shell.

    ``geometry`` carries :func:`half_offsets` in place of the full offsets; each pair is
    evaluated once, half the work of :func:`pair_sums` (which it equals, halved, up to
    the order of the floating-point sum).
    """
    reduced, n_a, n_b, offsets = geometry
    cell_id, cell_t, cell_count = store.cell_id, store.cell_t, store.cell_count
    r00, r01, r10, r11 = reduced[0, 0], reduced[0, 1], reduced[1, 0], reduced[1, 1]
    e = 0.0
    for i in range(t.shape[0]):
        t0 = t[i, 0]
        t1 = t[i, 1]
        ca = min(int(t0 * n_a), n_a - 1)
        cb = min(int(t1 * n_b), n_b - 1)
        home = ca * n_b + cb
        for k in range(cell_count[home]):
            if cell_id[home, k] > i:
                u0 = cell_t[home, k, 0] - t0
                u1 = cell_t[home, k, 1] - t1
                e += pair_energy(r00 * u0 + r01 * u1, r10 * u0 + r11 * u1, kargs)
        for o in range(offsets.shape[0]):
            c, sa, sb = _offset_cell(ca, cb, offsets[o, 0], offsets[o, 1], n_a, n_b)
            for k in range(cell_count[c]):
                u0 = cell_t[c, k, 0] + sa - t0
                u1 = cell_t[c, k, 1] + sb - t1
                e += pair_energy(r00 * u0 + r01 * u1, r10 * u0 + r11 * u1, kargs)
    return e
