"""The ideal vertex gas (V = 0): the exact oracle of every free-energy estimator.

Seed Eq. 6 with eps = 0 (METHODS.md 0 finding 7 and 5.2): the free energy per vertex
along the box family A(mu) = sigma^2 (1/mu^2 - 1) is

    f(mu) = f_p* A(mu) - ln A(mu),

minimal at A* = 1/f_p*, i.e.

    mu* = (1 + 1/(f_p* sigma^2))^(-1/2)   (= 0.3572 for f_p* = 6.5e-4, sigma = 15).

NPT sampling with the flat measure dA gives the Gamma law
P(A) ~ A^N exp(-N f_p* A): mean (N+1)/(N f_p*), variance (N+1)/(N f_p*)^2, mode 1/f_p*.
The mechanical route's stationarity N A'(mu) [1/A - f_p*] = <dU/dmu> = 0 has the same
root.

>>> round(ideal_mu_star(6.5e-4, 15.0), 4)
0.3572
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from forcespace.montecarlo.box import box_area, box_area_derivative, mu_of_area
from forcespace.params import require_positive

FloatArray = NDArray[np.float64]


def box_area_array(mu: ArrayLike, sigma: float) -> FloatArray:
    """A(mu) = sigma^2 (1/mu^2 - 1) elementwise (:func:`forcespace.montecarlo.box.box_area`)."""
    return np.vectorize(box_area, otypes=[float])(mu, sigma)


def box_area_derivative_array(mu: ArrayLike, sigma: float) -> FloatArray:
    """dA/dmu = -2 sigma^2 / mu^3 elementwise (montecarlo.box.box_area_derivative)."""
    return np.vectorize(box_area_derivative, otypes=[float])(mu, sigma)


def ideal_mu_star(f_p_star: float, sigma: float) -> float:
    """mu* = (1 + 1/(f_p* sigma^2))^(-1/2), the ideal-gas minimum of seed Eq. 6."""
    require_positive("f_p_star", f_p_star)
    require_positive("sigma", sigma)
    return mu_of_area(1.0 / f_p_star, sigma)


def ideal_free_energy(mu: ArrayLike, f_p_star: float, sigma: float) -> FloatArray:
    """f_id(mu) = f_p* A(mu) - ln A(mu), the ideal part of seed Eq. 6 (per vertex)."""
    area = box_area_array(mu, sigma)
    return f_p_star * area - np.log(area)


def ideal_area_moments(n_v: int, f_p_star: float) -> tuple[float, float, float]:
    """(mean, variance, mode) of the NPT area law P(A) ~ A^N exp(-N f_p* A)."""
    require_positive("n_v", n_v)
    require_positive("f_p_star", f_p_star)
    rate = n_v * f_p_star
    return (n_v + 1) / rate, (n_v + 1) / rate**2, 1.0 / f_p_star


def stationarity_rhs(mu: ArrayLike, n_v: int, f_p_star: float, sigma: float) -> FloatArray:
    """N A'(mu) [1/A(mu) - f_p*]: the ideal-gas side of the mechanical route (METHODS.md 6.3 B).

    At the free-energy minimum it equals <dU/dmu>_NVT.
    """
    area = box_area_array(mu, sigma)
    return n_v * box_area_derivative_array(mu, sigma) * (1.0 / area - f_p_star)


def f_p_star_for(mu: float, du_dmu: float, n_v: int, sigma: float) -> float:
    """The f_p* that makes ``mu`` stationary: 1/A - <dU/dmu>/(N A'), inverse of the above.

    >>> round(f_p_star_for(ideal_mu_star(6.5e-4, 15.0), 0.0, 3000, 15.0), 12)
    0.00065
    """
    return 1.0 / box_area(mu, sigma) - du_dmu / (n_v * box_area_derivative(mu, sigma))
