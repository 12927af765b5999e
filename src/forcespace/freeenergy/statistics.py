"""Estimators and their uncertainties for the free-energy stage (METHODS.md 6.2-6.3).

* Zwanzig / uniform-sampling estimator (METHODS.md 6.1): eps = -ln <exp(-U)>_0,
  computed stably, with its effective sample size n_eff = (sum w)^2 / sum w^2,
  w_n = exp(-(U_n - min U)), and its delta-method standard error
  sqrt(Var(w)/(N mean(w)^2)) = sqrt(1/n_eff - 1/N) (valid only for n_eff >> 1;
  METHODS.md 6.2 calls n_eff < 100 unusable).
* Batch means (non-overlapping blocks) for correlated Monte Carlo series.
* The mode of a unimodal distribution from its cumulants,
  mode = mean - kappa_3/(2 kappa_2) (exact for a Gamma law, e.g. the ideal-gas area
  law of METHODS.md 5.2), optionally with weights (reweighting in f_p*).

>>> u = np.zeros(10)
>>> float(zwanzig(u)), float(effective_sample_size(u))
(0.0, 10.0)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from forcespace.errors import ParameterError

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


def effective_sample_size(u: ArrayLike) -> float:
    """n_eff = (sum w)^2 / sum w^2 with w_n = exp(-(U_n - min U)) (Kish)."""
    u = np.asarray(u, dtype=float).ravel()
    u_min = float(np.min(u))
    if not math.isfinite(u_min):
        return 0.0
    w = np.exp(-(u - u_min))
    return float(w.sum() ** 2 / np.sum(w * w))


def zwanzig_error(u: ArrayLike) -> float:
    """Delta-method standard error of :func:`zwanzig`: sqrt(1/n_eff - 1/N)."""
    u = np.asarray(u, dtype=float).ravel()
    n_eff = effective_sample_size(u)
    if n_eff <= 0:
        return math.inf
    return math.sqrt(max(1.0 / n_eff - 1.0 / u.size, 0.0))


def block_means(x: ArrayLike, n_blocks: int) -> FloatArray:
    """Means of ``n_blocks`` equal consecutive blocks (the remainder at the start is dropped)."""
    x = np.asarray(x, dtype=float).ravel()
    if n_blocks < 2 or x.size < n_blocks:
        raise ParameterError(f"n_blocks={n_blocks} needs 2 <= n_blocks <= len(series)={x.size}")
    m = x.size // n_blocks
    return x[x.size - m * n_blocks :].reshape(n_blocks, m).mean(axis=1)


def block_average(x: ArrayLike, n_blocks: int = 20) -> tuple[float, float]:
    """(mean, standard error) of a correlated series by batch means.

    >>> block_average(np.arange(40.0), n_blocks=4)[0]
    19.5
    """
    b = block_means(x, n_blocks)
    return float(b.mean()), float(b.std(ddof=1) / math.sqrt(b.size))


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


def kish_weights_ess(log_w: ArrayLike) -> float:
    """Effective sample size of importance weights given as logarithms."""
    lw = np.asarray(log_w, dtype=float).ravel()
    return effective_sample_size(-lw)
