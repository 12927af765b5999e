"""Analytic test potentials with known statistical mechanics (METHODS.md 5.2, 5.5).

* :func:`zero_potential`: V = 0, the ideal vertex gas (NPT area law Gamma(N + 1)).
* :func:`hard_core_potential`: the seed's V = F_c V_HC alone (V2 = 0).
* :func:`gaussian_potential`: V = epsilon exp(-|h|^2 / (2 w^2)) for |h| < r_c.
* :func:`hard_disk_potential`: V = inf for |h| < d, 0 otherwise (two particles:
  exp(-epsilon) = 1 - pi d^2 / A).

All are :class:`~forcespace.potential.model.EffectivePotential` values, so they run
through the same compiled kernels as the data potentials.

>>> v = gaussian_potential(amplitude=2.0, width=1.0, cutoff=5.0)
>>> round(float(v.evaluate([0.0, 0.0])), 6)
2.0
>>> float(hard_disk_potential(1.0).evaluate([0.5, 0.0]))
inf
"""

from __future__ import annotations

import numpy as np

from forcespace.errors import ParameterError
from forcespace.potential.model import EffectivePotential, cutoff_radius, tabulate


def zero_potential() -> EffectivePotential:
    """V = 0 everywhere (cut-off 0: no pair is ever evaluated)."""
    return EffectivePotential(
        x0=-1.0, y0=-1.0, spacing_x=1.0, spacing_y=1.0, table=np.zeros((3, 3)),
        cutoff=0.0, kind="zero",
    )  # fmt: skip


def hard_core_potential(
    h_hc: float = 0.02, h_co: float = 10.0, steepness: float = 3.0, tolerance: float = 1e-4,
    spacing: float = 0.1,
) -> EffectivePotential:  # fmt: skip
    """V = F_c(|h|) [exp((h_HC/|h|)^2) - 1], the seed's hard core with its Fermi cut-off."""
    if h_hc <= 0:
        raise ParameterError(f"h_hc={h_hc} must be > 0")
    rc = cutoff_radius(h_co, steepness, tolerance)
    return tabulate(
        lambda hx, hy: np.zeros_like(hx), rc, spacing, h_co=h_co, steepness=steepness,
        h_hc=h_hc, hard_core=True, kind="hard_core",
    )  # fmt: skip


def gaussian_potential(
    amplitude: float, width: float, cutoff: float, spacing: float | None = None
) -> EffectivePotential:
    """V = amplitude exp(-|h|^2/(2 width^2)) for |h| < cutoff (isotropic, truncated).

    The default node spacing is width/40 (bilinear error below 1e-4 amplitude).
    """
    if width <= 0 or cutoff <= 0:
        raise ParameterError(f"width={width} and cutoff={cutoff} must be > 0")
    step = width / 40.0 if spacing is None else spacing
    return tabulate(
        lambda hx, hy: amplitude * np.exp(-(hx**2 + hy**2) / (2.0 * width**2)),
        cutoff, step, kind="gaussian",
    )  # fmt: skip


def hard_disk_potential(diameter: float) -> EffectivePotential:
    """V = inf for |h| < diameter, 0 otherwise."""
    if diameter <= 0:
        raise ParameterError(f"diameter={diameter} must be > 0")
    return EffectivePotential(
        x0=-2.0 * diameter, y0=-2.0 * diameter, spacing_x=diameter, spacing_y=diameter,
        table=np.zeros((5, 5)), cutoff=float(diameter), disk_diameter=float(diameter),
        kind="hard_disk",
    )  # fmt: skip
