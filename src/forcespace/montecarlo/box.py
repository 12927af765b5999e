"""The seed's one-parameter family of tiling boxes (seed SI; METHODS.md 5.3, decision 11).

With Gamma_yy = -Gamma_xx = sigma and N1 = 0 the box is fixed by mu alone:

    Gamma_x = (-sigma, -sigma/mu),   Gamma_y = (sigma/mu, sigma),
    M(mu) = [Gamma_x Gamma_y] (columns),   h = M s = s_x Gamma_x + s_y Gamma_y,
    A(mu) = det M = sigma^2 (1/mu^2 - 1),   dA/dmu = -2 sigma^2/mu^3,
    D(mu) = M'(mu) M(mu)^-1 = [[-1/mu, 1], [1, -1/mu]] / (1 - mu^2),   Tr D = A'/A.

An affine box change at fixed s moves every separation by dh/dmu = D h.

>>> import numpy as np
>>> tiling_box(0.5, 15.0).tolist()
[[-15.0, 30.0], [-30.0, 15.0]]
>>> box_area(0.5, 15.0)
675.0
>>> bool(np.isclose(np.trace(box_derivative_map(0.5)), box_area_derivative(0.5, 15.0) / 675.0))
True
"""

from __future__ import annotations

import math

import numpy as np

from forcespace import paper
from forcespace.params import require_positive, require_range


def _check(mu: float, sigma: float) -> None:
    require_range("mu", mu, 0.0, 1.0, lo_open=True, hi_open=True)
    require_positive("sigma", sigma)


def tiling_box(mu: float, sigma: float = paper.SIGMA_BOX) -> np.ndarray:
    """M(mu) (2, 2), columns Gamma_x = (-sigma, -sigma/mu), Gamma_y = (sigma/mu, sigma)."""
    _check(mu, sigma)
    return np.array([[-sigma, sigma / mu], [-sigma / mu, sigma]])


def box_area(mu: float, sigma: float = paper.SIGMA_BOX) -> float:
    """A(mu) = sigma^2 (1/mu^2 - 1) [force units^2]."""
    _check(mu, sigma)
    return sigma**2 * (1.0 / mu**2 - 1.0)


def box_area_derivative(mu: float, sigma: float = paper.SIGMA_BOX) -> float:
    """dA/dmu = -2 sigma^2 / mu^3."""
    _check(mu, sigma)
    return -2.0 * sigma**2 / mu**3


def box_derivative_map(mu: float) -> np.ndarray:
    """D = M' M^-1 = [[-1/mu, 1], [1, -1/mu]] / (1 - mu^2) (independent of sigma)."""
    require_range("mu", mu, 0.0, 1.0, lo_open=True, hi_open=True)
    return np.array([[-1.0 / mu, 1.0], [1.0, -1.0 / mu]]) / (1.0 - mu * mu)


def mu_of_area(area: float, sigma: float = paper.SIGMA_BOX) -> float:
    """The inverse of :func:`box_area`: mu = (1 + A/sigma^2)^(-1/2)."""
    require_positive("area", area)
    return 1.0 / math.sqrt(1.0 + area / sigma**2)
