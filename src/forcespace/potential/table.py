"""Compiled evaluation of a tabulated anisotropic pair potential (METHODS.md 5.1).

The potential between two tiling vertices separated by h = (dx, dy) is split into
a smooth tabulated part and an analytic short-range part,

    V(h) = T(h) + c_HC [exp(h_HC^2/|h|^2) - 1]        for |h| < r_c,
    V(h) = +inf                                       for |h| < d (optional hard disk),
    V(h) = 0                                          for |h| >= r_c,

where T is interpolated bilinearly on a regular Cartesian grid of nodes
(x0 + i dx, y0 + j dy) directly in (dx, dy): no square root and no atan2 in the hot
path. For the seed potential (seed SI, "Monte Carlo sampling"),
T = F_c (V2 + V_HC) - V_HC at the nodes with F_c(|h|) = 1/(1 + exp(3(|h| - h_CO))),
so that V = F_c (V2 + V_HC) exactly at the nodes and the singular hard core is never
interpolated. The gradient is the exact derivative of the interpolant (piecewise
bilinear), so dU/dmu computed from it is the derivative of the very energy the Monte
Carlo samples.

Every kernel takes the table as one :class:`TableArgs` ``args``, produced by
:meth:`forcespace.potential.model.EffectivePotential.kernel_args`.

>>> import numpy as np
>>> args = TableArgs(-1.0, -1.0, 1.0, 1.0, np.zeros((3, 3)), 1.0, 0.0, 0.0, 0.0)
>>> float(pair_energy(0.5, 0.0, args))
0.0
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit


class TableArgs(NamedTuple):
    """The tabulated potential as the compiled kernels read it (lengths in force units)."""

    x0: float  # first node along x
    y0: float  # first node along y
    inv_dx: float  # 1 / node spacing along x
    inv_dy: float  # 1 / node spacing along y
    table: np.ndarray  # (nx, ny) C-contiguous nodes of T
    cutoff2: float  # r_c^2 (0: no pair interacts)
    h_hc2: float  # h_HC^2 of the hard core
    hc_amplitude: float  # c_HC (0: no hard core)
    disk_d2: float  # d^2 of the optional hard disk (0: none)


# exp(x) - 1 by its series below this x = h_HC^2/r^2 (error < x^5/120 < 1e-12 relative)
_SERIES_LIMIT = 0.01


@njit(cache=True, inline="always")
def _hard_core(r2: float, h_hc2: float) -> float:
    x = h_hc2 / r2
    if x < _SERIES_LIMIT:
        return x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0))))
    return np.expm1(x)


@njit(cache=True, inline="always")
def _cell(
    dx: float, dy: float, x0: float, y0: float, inv_dx: float, inv_dy: float, table: np.ndarray
) -> tuple[float, float, float, float, float, float]:
    """The bilinear cell of (dx, dy): its fractions (u, v) and its four corner nodes."""
    fx = (dx - x0) * inv_dx
    fy = (dy - y0) * inv_dy
    ix = int(fx)
    iy = int(fy)
    return (
        fx - ix, fy - iy, table[ix, iy], table[ix + 1, iy], table[ix, iy + 1],
        table[ix + 1, iy + 1],
    )  # fmt: skip


@njit(cache=True)
def pair_energy(dx: float, dy: float, args: TableArgs) -> float:
    """V(dx, dy) of one pair (see the module docstring), 0 beyond the cut-off.

    ``args.table`` is (nx, ny) C-contiguous and must cover the disk |h| < r_c with at
    least one node to spare on every side.
    """
    x0, y0, inv_dx, inv_dy, table, cutoff2, h_hc2, hc_amplitude, disk_d2 = args
    r2 = dx * dx + dy * dy
    if r2 >= cutoff2:
        return 0.0
    if r2 < disk_d2:
        return np.inf
    u, v, t00, t10, t01, t11 = _cell(dx, dy, x0, y0, inv_dx, inv_dy, table)
    e = (1.0 - v) * (t00 + u * (t10 - t00)) + v * (t01 + u * (t11 - t01))
    if hc_amplitude != 0.0:
        if r2 == 0.0:
            return np.inf
        e += hc_amplitude * _hard_core(r2, h_hc2)
    return e


@njit(cache=True)
def pair_energy_gradient(dx: float, dy: float, args: TableArgs) -> tuple[float, float]:
    """(dV/dx, dV/dy) of one pair: the exact gradient of :func:`pair_energy`.

    Zero beyond the cut-off and inside a hard disk (where V is infinite).
    """
    x0, y0, inv_dx, inv_dy, table, cutoff2, h_hc2, hc_amplitude, disk_d2 = args
    r2 = dx * dx + dy * dy
    if r2 >= cutoff2 or r2 < disk_d2:
        return 0.0, 0.0
    u, v, t00, t10, t01, t11 = _cell(dx, dy, x0, y0, inv_dx, inv_dy, table)
    gx = inv_dx * ((1.0 - v) * (t10 - t00) + v * (t11 - t01))
    gy = inv_dy * ((1.0 - u) * (t01 - t00) + u * (t11 - t10))
    if hc_amplitude != 0.0 and r2 > 0.0:
        x = h_hc2 / r2
        # d/dh [exp(x) - 1] = exp(x) * (-2 h_HC^2 / r^4) h
        f = -2.0 * hc_amplitude * np.exp(x) * x / r2
        gx += f * dx
        gy += f * dy
    return gx, gy


@njit(cache=True)
def evaluate_many(dh: np.ndarray, args: TableArgs) -> np.ndarray:
    """V at each row of ``dh`` (M, 2) -> (M,)."""
    out = np.empty(dh.shape[0])
    for k in range(dh.shape[0]):
        out[k] = pair_energy(dh[k, 0], dh[k, 1], args)
    return out


@njit(cache=True)
def gradient_many(dh: np.ndarray, args: TableArgs) -> np.ndarray:
    """dV/dh at each row of ``dh`` (M, 2) -> (M, 2)."""
    out = np.empty((dh.shape[0], 2))
    for k in range(dh.shape[0]):
        gx, gy = pair_energy_gradient(dh[k, 0], dh[k, 1], args)
        out[k, 0] = gx
        out[k, 1] = gy
    return out
