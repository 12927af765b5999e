"""How the report writes a number it is not sure of: a value with its standard error,
and phi_DST as what the grid can say (a value between grid phis, or a bound)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["phi_dst_text", "plus_minus"]


def plus_minus(value: float, error: float) -> str:
    """``"0.312 +- 0.004"``; ``"n/a"`` for NaN (the error left off when NaN)."""
    if not np.isfinite(value):
        return "n/a"
    return f"{value:.4g}" if not np.isfinite(error) else f"{value:.4g} +- {error:.2g}"


def phi_dst_text(phi_dst: float, grid_phi: Any, error: float = math.nan) -> str:
    """phi_DST as what the grid can say: a value between grid phis, or a bound.

    The threshold is the smallest phi where the largest slope d ln eta/d ln sigma reaches
    1, interpolated between the grid's phi rows; when the lowest row it can use already
    has DST, it is that row's phi, only a bound (<= that phi), and when no row has it, a
    bound the other way.

    >>> phi_dst_text(0.72, [0.72, 0.74, 0.76])
    "<= 0.72 (DST already at the grid's lowest phi)"
    >>> phi_dst_text(0.74, [0.72, 0.74, 0.76], 1e-16)
    '<= 0.74 (DST already at the lowest phi with enough values to tell)'
    >>> phi_dst_text(float("nan"), [0.72, 0.76])
    'none on the grid (no DST up to phi = 0.76)'
    >>> phi_dst_text(0.7512, [0.74, 0.76], 0.002)
    '0.7512 +- 0.002'
    """
    phis = np.asarray(grid_phi, dtype=float)
    phis = phis[np.isfinite(phis)]
    if not np.isfinite(phi_dst):
        return f"none on the grid (no DST up to phi = {phis.max():g})" if phis.size else "n/a"
    if phis.size and phi_dst <= phis.min() + 1e-9:
        return f"<= {phis.min():g} (DST already at the grid's lowest phi)"
    if np.any(np.isclose(phis, phi_dst, rtol=0.0, atol=1e-9)):  # a row, not a crossing
        return f"<= {phi_dst:g} (DST already at the lowest phi with enough values to tell)"
    return plus_minus(phi_dst, error)
