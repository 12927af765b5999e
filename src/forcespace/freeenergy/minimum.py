"""The minimum of seed Eq. 6 on a sampled curve eps(mu), with a resampled error.

    f(mu) = f_p* A(mu) - ln A(mu) + eps(mu)/N_v,     A = sigma^2 (1/mu^2 - 1).

The ideal part is exact; eps(mu)/N_v, known at grid points with standard errors, is
interpolated by a cubic spline (not-a-knot). mu* is the minimum of f on the grid's
range (bounded Brent around the best grid point) and NaN when the minimum sits on an
end of the range (not bracketed). Its error is the standard deviation of mu* over
``n_resample`` parametric resamples eps_k + err_k z_k (z standard normal).

>>> import numpy as np
>>> mu = np.linspace(0.25, 0.45, 11)
>>> round(minimize_free_energy(mu, np.zeros(11), None, 6.5e-4, 15.0, 3000)[0], 4)
0.3572
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.optimize import minimize_scalar

from forcespace.freeenergy.ideal import ideal_free_energy

FloatArray = NDArray[np.float64]


def free_energy_per_vertex(
    mu: ArrayLike, epsilon: ArrayLike, f_p_star: float, sigma: float, n_v: int
) -> FloatArray:
    """Seed Eq. 6 at the grid points: f_p* A - ln A + eps/N_v."""
    return ideal_free_energy(mu, f_p_star, sigma) + np.asarray(epsilon, dtype=float) / n_v


def _argmin(mu: FloatArray, eps_over_n: FloatArray, f_p_star: float, sigma: float) -> float:
    spline = CubicSpline(mu, eps_over_n) if mu.size > 2 else None

    def f(m: FloatArray) -> FloatArray:
        e = spline(m) if spline is not None else np.interp(m, mu, eps_over_n)
        return ideal_free_energy(m, f_p_star, sigma) + e

    fine = np.linspace(mu[0], mu[-1], 401)
    vals = f(fine)
    k = int(np.argmin(vals))
    if k == 0 or k == fine.size - 1:
        return math.nan
    res = minimize_scalar(lambda m: float(f(np.array([m]))[0]), bounds=(fine[k - 1], fine[k + 1]),
                          method="bounded", options={"xatol": 1e-10})  # fmt: skip
    return float(res.x)


def minimize_free_energy(
    mu: ArrayLike,
    epsilon: ArrayLike,
    epsilon_err: ArrayLike | None,
    f_p_star: float,
    sigma: float,
    n_v: int,
    n_resample: int = 200,
    seed: int = 0,
) -> tuple[float, float]:
    """(mu*, error) of f(mu) from eps(mu) at the points ``mu`` (increasing), see module doc."""
    mu = np.asarray(mu, dtype=float)
    eps = np.asarray(epsilon, dtype=float)
    ok = np.isfinite(eps)
    if ok.sum() < 2:
        return math.nan, math.nan
    mu, eps = mu[ok], eps[ok]
    best = _argmin(mu, eps / n_v, f_p_star, sigma)
    if epsilon_err is None or not math.isfinite(best):
        return best, (0.0 if math.isfinite(best) else math.nan)
    err = np.asarray(epsilon_err, dtype=float)[ok]
    err = np.where(np.isfinite(err), err, 0.0)
    if not np.any(err > 0):
        return best, 0.0
    rng = np.random.default_rng(seed)
    draws = [
        _argmin(mu, (eps + err * rng.standard_normal(eps.size)) / n_v, f_p_star, sigma)
        for _ in range(n_resample)
    ]
    d = np.asarray(draws)
    if np.mean(np.isfinite(d)) < 0.5:
        return best, math.inf
    return best, float(np.nanstd(d, ddof=1))
