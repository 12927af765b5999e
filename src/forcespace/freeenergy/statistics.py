"""Estimators and their uncertainties for the free-energy stage (METHODS.md 6.2-6.3).

* Zwanzig / uniform-sampling estimator (METHODS.md 6.1): eps = -ln <exp(-U)>_0,
  computed stably, with the Kish effective sample size of its weights w_n = exp(-U_n)
  (:func:`energy_ess`, :func:`forcespace.stats.effective_sample_size` of -U) and its
  delta-method standard error sqrt(Var(w)/(N mean(w)^2)) = sqrt(1/n_eff - 1/N) (valid
  only for n_eff >> 1; METHODS.md 6.2 calls n_eff < 100 unusable).
* The mode of a unimodal distribution from its cumulants,
  mode = mean - kappa_3/(2 kappa_2) (exact for a Gamma law, e.g. the ideal-gas area
  law of METHODS.md 5.2), optionally with weights (reweighting in f_p*).

>>> u = np.zeros(10)
>>> float(zwanzig(u)), float(energy_ess(u))
(0.0, 10.0)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from forcespace.errors import ParameterError
from forcespace.stats import effective_sample_size

FloatArray = NDArray[np.float64]


def zwanzig(u: ArrayLike) -> float:
    """eps_hat = -ln[(1/N) sum_n exp(-U_n)], stable for large U (inf if all U = inf)."""
    u = np.asarray(u, dtype=float).ravel()
    if u.size == 0:
        raise ParameterError("zwanzig needs at least one energy")
    u_min = float(np.min(u))
    if not math.isfinite(u_min):
        return math.inf
    return u_min - math.log(float(np.mean(np.exp(-(u - u_min)))))


def energy_ess(u: ArrayLike) -> float:
    """n_eff of the weights exp(-U_n): :func:`forcespace.stats.effective_sample_size` of
    -U, and 0 when every U is infinite (every configuration overlaps)."""
    u = np.asarray(u, dtype=float).ravel()
    if not math.isfinite(float(np.min(u))):
        return 0.0
    return effective_sample_size(-u)


def zwanzig_error(u: ArrayLike) -> float:
    """Delta-method standard error of :func:`zwanzig`: sqrt(1/n_eff - 1/N)."""
    u = np.asarray(u, dtype=float).ravel()
    n_eff = energy_ess(u)
    if n_eff <= 0:
        return math.inf
    return math.sqrt(max(1.0 / n_eff - 1.0 / u.size, 0.0))


def cumulant_mode(x: ArrayLike, weights: ArrayLike | None = None) -> float:
    """mode ~ mean - kappa_3 / (2 kappa_2) of a unimodal sample (weighted if given).

    Exact for a Gamma law: for P(A) ~ A^N exp(-N f A), mean (N+1)/(N f), kappa_2 =
    (N+1)/(N f)^2, kappa_3 = 2(N+1)/(N f)^3, mode 1/f.

    >>> rng = np.random.default_rng(0)
    >>> a = rng.gamma(3001.0, 1.0 / (3000 * 6.5e-4), 200_000)
    >>> abs(cumulant_mode(a) * 6.5e-4 - 1.0) < 2e-3
    True
    """
    x = np.asarray(x, dtype=float).ravel()
    w = np.ones_like(x) if weights is None else np.asarray(weights, dtype=float).ravel()
    if x.size < 3 or w.shape != x.shape:
        raise ParameterError("cumulant_mode needs at least 3 samples and matching weights")
    w = w / w.sum()
    mean = float(np.sum(w * x))
    d = x - mean
    k2 = float(np.sum(w * d * d))
    k3 = float(np.sum(w * d**3))
    if k2 <= 0:
        return mean
    return mean - k3 / (2.0 * k2)
