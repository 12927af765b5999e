"""Total energy and dU/dmu of a vertex configuration (METHODS.md 5.1, 5.3, 6.3 B).

With pair counting ``"once"`` (decision 10, default) and c = 1, or the seed's
``"seed_double"`` (sum over i != j) and c = 2, the energy of N vertices at
fractional coordinates s in the box M(mu) is the full periodic sum

    U = c [ sum_{i<j} sum_n V(h_ij + M n) + (N/2) sum_{n != 0} V(M n) ],
    h_ij = M (s_j - s_i),

every image n within the cut-off included (exact also when r_c exceeds half the
shortest lattice vector), and its derivative along the box family at fixed s is

    dU/dmu = c [ sum_{i<j} sum_n grad V(h) . D h + (N/2) sum_{n != 0} grad V(M n) . D M n ],
    D = M' M^-1   (:func:`forcespace.montecarlo.box.box_derivative_map`).

:func:`total_energy` and :func:`du_dmu` use the cell lists of
:mod:`forcespace.montecarlo.cells`; :func:`total_energy_reference` is the plain
O(N^2 n_images) NumPy sum they are tested against.
"""

from __future__ import annotations

import math

import numpy as np

from forcespace.errors import ParameterError
from forcespace.montecarlo.box import box_derivative_map, tiling_box
from forcespace.montecarlo.cells import (
    CellGeometry,
    CellGrid,
    build_grid,
    fill_cells,
    half_offsets,
    pair_energy_sum,
    pair_sums,
)
from forcespace.params import require_choice
from forcespace.potential.model import EffectivePotential

PAIR_COUNTINGS = ("once", "seed_double")


def pair_factor(pair_counting: str) -> float:
    """c = 1 for ``"once"`` (sum over i < j), 2 for ``"seed_double"`` (i != j)."""
    require_choice("pair_counting", pair_counting, PAIR_COUNTINGS)
    return 1.0 if pair_counting == "once" else 2.0


def _check_s(s: np.ndarray) -> np.ndarray:
    s = np.asarray(s, dtype=np.float64)
    if s.ndim != 2 or s.shape[1] != 2:
        raise ParameterError(f"s must have shape (N, 2), got {s.shape}")
    return s


def grid_sums(
    grid: CellGrid, potential: EffectivePotential, dmap: np.ndarray | None = None
) -> tuple[float, float]:
    """(sum over unordered pairs of V, of grad V . D h), self-images included, c = 1."""
    if potential.cutoff <= 0 or grid.t.shape[0] == 0:
        return 0.0, 0.0
    d = np.zeros((2, 2)) if dmap is None else np.asarray(dmap, dtype=np.float64)
    e, w = pair_sums(grid.geometry(), grid.store(), grid.t, potential.kernel_args(), d)
    return 0.5 * e, 0.5 * w


def total_energy(
    s: np.ndarray,
    mu: float,
    sigma: float,
    potential: EffectivePotential,
    pair_counting: str = "once",
) -> float:
    """U of the vertices at fractional coordinates ``s`` (N, 2) in the box M(mu, sigma).

    >>> import numpy as np
    >>> from forcespace.potential.analytic import gaussian_potential
    >>> v = gaussian_potential(1.0, 1.0, 4.0)
    >>> s = np.array([[0.0, 0.0], [0.01, 0.0]])  # |h| = |0.01 Gamma_x| ~ 0.456
    >>> h = 0.01 * np.hypot(15.0, 15.0 / 0.35)
    >>> bool(np.isclose(total_energy(s, 0.35, 15.0, v), np.exp(-h**2 / 2), rtol=1e-4))
    True
    """
    s = _check_s(s)
    return float(total_energies(s[None], mu, sigma, potential, pair_counting)[0])


def total_energies(
    s_batch: np.ndarray,
    mu: float,
    sigma: float,
    potential: EffectivePotential,
    pair_counting: str = "once",
) -> np.ndarray:
    """U of many configurations ``s_batch`` (K, N, 2) in the same box M(mu, sigma), (K,).

    Equal to ``[total_energy(s, mu, sigma, potential, pair_counting) for s in s_batch]``
    (bit for bit), but the cell-list geometry is built once for the box and only
    refilled per configuration, so the cost is that of the pair sums alone (the seed's
    uniform-sampling estimator, METHODS.md 6.1, evaluates ~10^6 such configurations),
    and each pair is evaluated once (:func:`~forcespace.montecarlo.cells.pair_energy_sum`).
    """
    s_batch = np.asarray(s_batch, dtype=np.float64)
    if s_batch.ndim != 3 or s_batch.shape[2] != 2:
        raise ParameterError(f"s_batch must have shape (K, N, 2), got {s_batch.shape}")
    out = np.zeros(s_batch.shape[0])
    if potential.cutoff <= 0 or s_batch.shape[0] == 0 or s_batch.shape[1] == 0:
        return out
    factor = pair_factor(pair_counting)
    kargs = potential.kernel_args()
    grid = build_grid(s_batch[0], tiling_box(mu, sigma), potential.cutoff)
    to_reduced = np.rint(np.linalg.inv(grid.unimodular)).astype(np.float64).T
    half = half_offsets(grid.offsets)
    for k, s in enumerate(s_batch):
        if k:
            t = s @ to_reduced
            t -= np.floor(t)
            t[t >= 1.0] = 0.0
            grid.t = t
            if not fill_cells(t, grid.n_a, grid.n_b, *grid.store()):
                grid = build_grid(s, grid.matrix, grid.cutoff, capacity=2 * grid.cell_id.shape[1])
        geometry = CellGeometry(grid.reduced, grid.n_a, grid.n_b, half)
        out[k] = factor * pair_energy_sum(geometry, grid.store(), grid.t, kargs)
    return out


def du_dmu(
    s: np.ndarray,
    mu: float,
    sigma: float,
    potential: EffectivePotential,
    pair_counting: str = "once",
) -> float:
    """dU/dmu at fixed ``s`` (N, 2) along the box family (METHODS.md 6.3 B)."""
    s = _check_s(s)
    grid = build_grid(s, tiling_box(mu, sigma), potential.cutoff)
    return pair_factor(pair_counting) * grid_sums(grid, potential, box_derivative_map(mu))[1]


def _image_range(matrix: np.ndarray, cutoff: float) -> tuple[int, int]:
    area = abs(float(np.linalg.det(matrix)))
    d_a = area / float(np.hypot(*matrix[:, 1]))
    d_b = area / float(np.hypot(*matrix[:, 0]))
    return math.ceil(cutoff / d_a) + 1, math.ceil(cutoff / d_b) + 1


def total_energy_reference(
    s: np.ndarray,
    mu: float,
    sigma: float,
    potential: EffectivePotential,
    pair_counting: str = "once",
    gradient: bool = False,
) -> float:
    """The same U (or dU/dmu if ``gradient``) by brute force: all pairs, all images.

    Plain NumPy, O(N^2) per image; for tests and the benchmark reference only.
    """
    s = _check_s(s)
    m = tiling_box(mu, sigma)
    d = box_derivative_map(mu)
    n_a, n_b = _image_range(m, potential.cutoff)
    ia, ib = np.meshgrid(np.arange(-n_a, n_a + 1), np.arange(-n_b, n_b + 1), indexing="ij")
    images = np.column_stack([ia.ravel(), ib.ravel()]).astype(float) @ m.T  # (n_img, 2)
    h = s @ m.T
    n = len(s)

    def term(dh: np.ndarray) -> float:
        if gradient:
            g = potential.gradient(dh)
            return float(np.sum(g * (dh @ d.T)))
        return float(np.sum(potential.evaluate(dh)))

    total = 0.0
    for i in range(n - 1):
        dh = h[i + 1 :, None, :] - h[i] + images[None, :, :]
        total += term(dh.reshape(-1, 2))
    nonzero = np.any(images != 0.0, axis=1)
    total += 0.5 * n * term(images[nonzero])
    return pair_factor(pair_counting) * total
