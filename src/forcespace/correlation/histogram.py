"""Pair counting in force space: every periodic image of every ordered vertex pair.

This is the hot loop of stage 3. For one height frame (vertices h_i, lattice
M = [Gamma_1 | Gamma_2] with the periods as columns) it counts, over all ordered
pairs i != j and **all** lattice images n = (n_1, n_2),

    dh = h_j - h_i + n_1 Gamma_1 + n_2 Gamma_2,

into three histograms at once (seed Eq. 4 before normalisation; METHODS.md 00
decision 8 and section 7.3):

* a Cartesian histogram of (dh_x, dh_y) on the square window
  [-h_max, h_max)^2 (the anisotropic g2);
* a radial histogram of |dh| on piecewise-uniform edges (fine bins near 0 for the
  clustering peak, coarser ones beyond), up to r_max;
* a folded polar histogram of the direction theta(dh) mod pi for
  r_in <= |dh| < r_out (the lobe angles).

Counting every image inside the window (rather than only the minimum image) makes
the result exact for any cell, however tilted and however small compared with
the window: the only pairs left out are self-images (i == j, n != 0), which are
lattice points and carry no correlation. For an ideal gas the expected number of
ordered pairs per unit area is then exactly N_v (N_v - 1)/A at every dh.

Method. Fractional coordinates s = M^-1 h are taken in a Lagrange-Gauss reduced
basis. For a pair, ds = s_j - s_i is wrapped to [-1/2, 1/2)^2; image n contributes
dh = M (ds + n). Because |s_k(dh)| <= |dh| |row_k(M^-1)|, only the integers n_k
with |ds_k + n_k| <= e_k can reach the window, where e_k bounds |s_k| over the
window and the disc of radius r_max; in the usual case (window inside the cell)
that is exactly one image, and vertices sorted by s_1 let the loop skip the pairs
with |ds_1| > e_1 altogether. Unordered pairs i < j are visited once and binned
as both +dh (bin (k, l)) and -dh (the mirror bin (nx-1-k, nx-1-l)), so
``counts`` holds ordered pairs and is exactly centrosymmetric, g2(h) = g2(-h).
The loop over i is split round-robin over ``n_threads`` numba threads, each with
its own histograms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numba import njit, prange

from forcespace.errors import DataFormatError
from forcespace.geometry.box import PeriodicCell

__all__ = [
    "Binning",
    "FrameCounts",
    "HeightFrameLike",
    "count_frame",
    "count_frame_numpy",
    "frame_arrays",
]


@dataclass(frozen=True)
class Binning:
    """All bin geometry of one correlation computation.

    ``x_edges``/``y_edges`` are uniform on [-h_max, h_max]; ``r_edges`` is uniform
    with width ``dr_fine`` on [0, r_fine] and ``dr`` on [r_fine, r_max];
    ``theta_edges`` is uniform on [0, pi] for the annulus [r_in, r_out).
    """

    h_max: float  # half-width of the square window [force scale]
    nx: int  # Cartesian bins per axis
    r_fine: float  # end of the fine radial bins [force scale]
    n_fine: int
    r_max: float  # end of the radial histogram [force scale]
    n_coarse: int
    r_in: float  # inner radius of the lobe annulus [force scale]
    r_out: float  # outer radius of the lobe annulus [force scale]
    n_theta: int  # folded angular bins on [0, pi)

    @property
    def x_edges(self) -> np.ndarray:
        """Cartesian edges (nx + 1,), shared by h_x and h_y."""
        return np.linspace(-self.h_max, self.h_max, self.nx + 1)

    @property
    def r_edges(self) -> np.ndarray:
        """Radial edges (n_fine + n_coarse + 1,)."""
        fine = np.linspace(0.0, self.r_fine, self.n_fine + 1)
        coarse = np.linspace(self.r_fine, self.r_max, self.n_coarse + 1)[1:]
        return np.concatenate([fine, coarse])

    @property
    def theta_edges(self) -> np.ndarray:
        """Folded angular edges (n_theta + 1,) on [0, pi] [rad]."""
        return np.linspace(0.0, np.pi, self.n_theta + 1)

    @property
    def cell_area(self) -> float:
        """Area of one Cartesian bin, (2 h_max / nx)^2 [force scale^2]."""
        return (2.0 * self.h_max / self.nx) ** 2

    @property
    def n_r(self) -> int:
        """Number of radial bins."""
        return self.n_fine + self.n_coarse


class HeightFrameLike(Protocol):
    """A height frame, what stage 3 counts (docs/contracts.md).

    ``heights`` (N_v, 2): the tiling vertices (or a Monte Carlo configuration) in one
    force scale; ``lattice`` (2, 2): columns the two true periods Gamma(a_1),
    Gamma(a_2) of the height field. :class:`forcespace.tiling.ForceTiling` and
    :class:`forcespace.montecarlo.sample.HeightFrame` are height frames.
    """

    @property
    def heights(self) -> np.ndarray: ...
    @property
    def lattice(self) -> np.ndarray: ...


@dataclass(frozen=True)
class FrameCounts:
    """Integer ordered-pair counts of one frame (before any normalisation)."""

    counts: np.ndarray  # (nx, nx) int64, Cartesian window
    radial: np.ndarray  # (n_r,) int64
    angular: np.ndarray  # (n_theta,) int64, folded theta in [0, pi)
    n_v: int  # number of vertices N_v
    area: float  # |Gamma_1 x Gamma_2| [force scale^2]


def frame_arrays(frame: HeightFrameLike, index: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(heights (N_v, 2), lattice (2, 2), det > 0)`` of a height frame.

    A left-handed basis has its second period negated (the lattice is unchanged).
    A height frame is any object with ``.heights`` (N_v, 2) and ``.lattice`` (2, 2)
    whose columns are the two true periods of the height field (docs/contracts.md).
    Raises :class:`DataFormatError` naming the frame ``index``.
    """
    try:
        heights = np.asarray(frame.heights, dtype=float)
        lattice = np.asarray(frame.lattice, dtype=float)
    except AttributeError as exc:
        raise DataFormatError(
            f"frame {index}: a height frame needs .heights and .lattice ({exc})"
        ) from exc
    if heights.ndim != 2 or heights.shape[1] != 2:
        raise DataFormatError(f"frame {index}: heights must be (N_v, 2), got {heights.shape}")
    if heights.shape[0] < 2:
        raise DataFormatError(f"frame {index}: needs at least 2 vertices, got {heights.shape[0]}")
    if lattice.shape != (2, 2):
        raise DataFormatError(f"frame {index}: lattice must be (2, 2), got {lattice.shape}")
    if not (np.all(np.isfinite(heights)) and np.all(np.isfinite(lattice))):
        raise DataFormatError(f"frame {index}: heights or lattice hold NaN or inf")
    scale = float(np.abs(lattice).max())
    if scale == 0.0 or abs(np.linalg.det(lattice)) <= 1e-12 * scale * scale:
        raise DataFormatError(f"frame {index}: lattice is degenerate (area ~ 0)")
    if np.linalg.det(lattice) < 0.0:  # same lattice, right-handed basis
        lattice = lattice * np.array([1.0, -1.0])
    return heights, lattice


def _window_extent(minv: np.ndarray, binning: Binning) -> tuple[float, float]:
    """Bounds e_k on |s_k| over the square window and the radial disc."""
    ext = []
    for k in range(2):
        row = minv[k]
        square = binning.h_max * (abs(row[0]) + abs(row[1]))
        disc = binning.r_max * math.hypot(row[0], row[1])
        ext.append(max(square, disc))
    return ext[0], ext[1]


def count_frame(
    heights: np.ndarray, lattice: np.ndarray, binning: Binning, n_threads: int
) -> FrameCounts:
    """Ordered-pair counts of one frame over all images (numba, ``n_threads`` threads).

    ``heights`` (N_v, 2) and ``lattice`` (2, 2, columns = periods, det > 0, as
    returned by :func:`frame_arrays`) in force-space units; see the module
    docstring for what is counted.
    """
    basis = PeriodicCell(lattice).reduced().matrix
    minv = np.linalg.inv(basis)
    s = heights @ minv.T
    s -= np.floor(s)
    s = np.ascontiguousarray(s[np.argsort(s[:, 0], kind="stable")])
    e0, e1 = _window_extent(minv, binning)
    counts, radial, angular = _count_kernel(
        s,
        basis[0, 0],
        basis[0, 1],
        basis[1, 0],
        basis[1, 1],
        e0,
        e1,
        binning.h_max,
        binning.nx,
        binning.r_fine,
        binning.n_fine,
        binning.r_max,
        binning.n_coarse,
        binning.r_in,
        binning.r_out,
        binning.n_theta,
        max(1, int(n_threads)),
    )
    return FrameCounts(
        counts=counts,
        radial=radial,
        angular=angular,
        n_v=int(heights.shape[0]),
        area=float(abs(np.linalg.det(lattice))),
    )


@njit(cache=True, parallel=True)
def _count_kernel(
    s,
    m00,
    m01,
    m10,
    m11,
    e0,
    e1,
    h_max,
    nx,
    r_fine,
    n_fine,
    r_max,
    n_coarse,
    r_in,
    r_out,
    n_theta,
    n_threads,
):  # pragma: no cover - compiled
    """Counts over all images; ``s`` (N, 2) fractional, in [0, 1), sorted by s[:, 0]."""
    n = s.shape[0]
    n_r = n_fine + n_coarse
    inv_dx = nx / (2.0 * h_max)
    inv_fine = n_fine / r_fine if n_fine > 0 else 0.0
    inv_coarse = n_coarse / (r_max - r_fine) if n_coarse > 0 else 0.0
    inv_dt = n_theta / np.pi
    r_max2 = r_max * r_max
    r_in2 = r_in * r_in
    r_out2 = r_out * r_out
    h2 = np.zeros((n_threads, nx, nx), dtype=np.int64)
    hr = np.zeros((n_threads, n_r), dtype=np.int64)
    ht = np.zeros((n_threads, n_theta), dtype=np.int64)
    s0 = s[:, 0].copy()
    single = e0 < 0.5 and e1 < 0.5
    disc_in_square = r_max <= h_max
    for t in prange(n_threads):
        for i in range(t, n, n_threads):
            si0 = s[i, 0]
            si1 = s[i, 1]
            if single:
                # j > i has s0_j >= s0_i; only s0_j - s0_i <= e0 or >= 1 - e0 can reach
                end_a = np.searchsorted(s0, si0 + e0, side="right")
                start_b = max(end_a, np.searchsorted(s0, si0 + 1.0 - e0, side="left"))
            else:
                end_a = n
                start_b = n
            for seg in range(2):
                j_lo = i + 1 if seg == 0 else start_b
                j_hi = end_a if seg == 0 else n
                for j in range(j_lo, j_hi):
                    d0 = s[j, 0] - si0
                    d0 -= np.floor(d0 + 0.5)
                    d1 = s[j, 1] - si1
                    d1 -= np.floor(d1 + 0.5)
                    if single:
                        # at most one image (e_k < 1/2): reject in fractional space
                        if d0 > e0 or d0 < -e0 or d1 > e1 or d1 < -e1:
                            continue
                        lo0 = hi0 = lo1 = hi1 = 0
                    else:
                        lo0 = int(np.ceil(-e0 - d0))
                        hi0 = int(np.floor(e0 - d0))
                        lo1 = int(np.ceil(-e1 - d1))
                        hi1 = int(np.floor(e1 - d1))
                    for k0 in range(lo0, hi0 + 1):
                        f0 = d0 + k0
                        for k1 in range(lo1, hi1 + 1):
                            f1 = d1 + k1
                            hx = m00 * f0 + m01 * f1
                            hy = m10 * f0 + m11 * f1
                            # closed square: a superset of the disc |dh| < r_max <= h_max
                            near = abs(hx) <= h_max and abs(hy) <= h_max
                            if near:
                                # arguments are >= 0, so int() is floor(); -dh: mirror bin
                                bx = int((hx + h_max) * inv_dx)
                                by = int((hy + h_max) * inv_dx)
                                if bx < nx and by < nx:
                                    h2[t, bx, by] += 1
                                    h2[t, nx - 1 - bx, nx - 1 - by] += 1
                            if disc_in_square and not near:
                                continue
                            r2 = hx * hx + hy * hy
                            if r2 < r_max2:
                                r = np.sqrt(r2)
                                if r < r_fine:
                                    k = min(int(r * inv_fine), n_fine - 1)
                                else:
                                    k = min(n_fine + int((r - r_fine) * inv_coarse), n_r - 1)
                                hr[t, k] += 2
                                if r_in2 <= r2 < r_out2:
                                    theta = np.arctan2(hy, hx)
                                    if theta < 0.0:
                                        theta += np.pi
                                    k = int(theta * inv_dt)
                                    if k >= n_theta:
                                        k -= n_theta
                                    ht[t, k] += 2
    return h2.sum(axis=0), hr.sum(axis=0), ht.sum(axis=0)


def count_frame_numpy(heights: np.ndarray, lattice: np.ndarray, binning: Binning) -> FrameCounts:
    """Plain NumPy reference of :func:`count_frame` (same images, same bin rule).

    Vectorised over rows i of the pair matrix; used by the tests as the oracle and
    by the benchmark as the "plain NumPy" baseline. Each ordered pair i != j is
    evaluated explicitly (no +/- symmetry trick), with images enumerated from the
    same bound e_k. (It bins -dh by its own floor rather than by the mirror bin,
    which differs only for a separation exactly on a bin edge.)
    """
    basis = PeriodicCell(lattice).reduced().matrix
    minv = np.linalg.inv(basis)
    s = heights @ minv.T
    e0, e1 = _window_extent(minv, binning)
    n = s.shape[0]
    nx, h_max = binning.nx, binning.h_max
    inv_dx = nx / (2.0 * h_max)
    r_edges = binning.r_edges
    counts = np.zeros(nx * nx, dtype=np.int64)
    radial = np.zeros(binning.n_r, dtype=np.int64)
    angular = np.zeros(binning.n_theta, dtype=np.int64)
    k0s = np.arange(-math.ceil(e0) - 1, math.ceil(e0) + 2)
    k1s = np.arange(-math.ceil(e1) - 1, math.ceil(e1) + 2)
    for i in range(n):
        d = s - s[i]
        d -= np.floor(d + 0.5)
        d = np.delete(d, i, axis=0)
        for k0 in k0s:
            for k1 in k1s:
                f = d + np.array([k0, k1])
                keep = (np.abs(f[:, 0]) <= e0) & (np.abs(f[:, 1]) <= e1)
                f = f[keep]
                h = f @ basis.T
                b = np.floor((h + h_max) * inv_dx).astype(np.int64)
                ok = ((b >= 0) & (b < nx)).all(axis=1)
                np.add.at(counts, b[ok, 0] * nx + b[ok, 1], 1)
                r = np.hypot(h[:, 0], h[:, 1])
                inr = r < binning.r_max
                kr = np.clip(np.searchsorted(r_edges, r[inr], side="right") - 1, 0, binning.n_r - 1)
                np.add.at(radial, kr, 1)
                ina = (r >= binning.r_in) & (r < binning.r_out)
                theta = np.arctan2(h[ina, 1], h[ina, 0])
                theta[theta < 0.0] += np.pi
                kt = (theta * (binning.n_theta / np.pi)).astype(np.int64)
                kt[kt >= binning.n_theta] -= binning.n_theta
                np.add.at(angular, kt, 1)
    return FrameCounts(
        counts=counts.reshape(nx, nx),
        radial=radial,
        angular=angular,
        n_v=n,
        area=float(abs(np.linalg.det(lattice))),
    )
